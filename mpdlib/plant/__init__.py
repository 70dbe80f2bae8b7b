"""Plants: the truth a study runs against.

* :mod:`~mpdlib.plant.design` -- the thesis's own simplified model as the truth (chapter 6);
* :mod:`~mpdlib.plant.wellsim` -- the high-fidelity transient well in place of WeMod (chapter 7);
* :mod:`~mpdlib.plant.cache` -- record an open-loop plant once, replay it for other seeds.
"""
