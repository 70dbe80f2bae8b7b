"""Plants: the truth a study runs against.

* :mod:`~mpdlib.plant.design` -- the thesis's own simplified model as the truth (chapter 6);
* :mod:`~mpdlib.plant.wellsim` -- the high-fidelity transient well in place of WeMod (chapter 7);
* :mod:`~mpdlib.plant.cache` -- record an open-loop plant once, replay it for other seeds.

Every plant has the same step interface: ``reset(q_in, q_out, q_fill)`` at the
first grid point, then ``step(dt, q_in, q_out, q_fill)`` with the commanded flows
held over the step; both return a dict of outputs (SI) with at least the keys
of :data:`OUTPUT_KEYS`.
"""

OUTPUT_KEYS = ("t", "p_out", "bhp", "h", "rho_a", "rho_a_hyd", "fqref", "q_in", "q_out", "q_fill")
"""Keys every plant's output dict contains: time (s), the two pressures (Pa), the level (m), the mean annulus
density ``rho_a`` and the density that makes the static BHP of eq. 3.4/3.7 exact, ``rho_a_hyd`` (kg/m^3),
the true friction at 1000 l/min when the plant has one (Pa, else NaN), and the flows the pumps delivered (m^3/s).
"""
