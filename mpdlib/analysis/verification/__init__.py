"""Verification of the high-fidelity well (:mod:`mpdlib.plant.wellsim`), as plain data.

The ``well-model`` chapter shows these checks and ``tests/test_wellsim_*.py`` and
``tests/test_verification.py`` assert them, from the same functions, so the page
and the tests cannot drift apart. Every function returns dicts of numbers and
arrays (SI, or edge units named in the key: ``_bar``, ``_lpm``); the chapter
formats and plots them. Modules, one role each:

* :mod:`~mpdlib.analysis.verification.rheology` -- the API RP 13D friction against
  exact laminar solutions and the smooth-pipe turbulent laws;
* :mod:`~mpdlib.analysis.verification.static` -- the column at rest against an ODE
  reference and, in the incompressible limit, the thesis's static equations;
* :mod:`~mpdlib.analysis.verification.transient` -- mass conservation, grid and time-step
  convergence, zero flow and the level rate;
* :mod:`~mpdlib.analysis.verification.pumpstop` -- a stop of the main pump: bit-flow lag and
  trapped pressure.
"""
