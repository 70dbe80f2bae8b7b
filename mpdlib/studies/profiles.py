"""Flow profiles of the studies, reconstructed from the thesis text.

The thesis's flow figures (6.1, 6.4, 6.7, 7.9a, 7.13a) are not in its text, so
the profiles here are **reconstructions** from what the text says about them:

``nominal`` (AGR: figure 6.1, used again in 6.4, 7.1 and 7.2.1)
    1000 l/min, steps of q_out and q_in that make the level fall and rise,
    ramps up to 1500 l/min and back, and a ramp of both pumps to zero and back.
    BHP telemetry gated at 400 l/min is lost at about 1240 s and returns at
    about 1460 s (+30 s delay), matching "lost after 1250 s, back at 1500 s"
    of figure 7.8.
``nominal`` (ORS: figure 6.7)
    the same shape, plus periods where the fill pump q_f raises the level,
    one of them at zero main-pump flow.
``high_flow``
    the thesis's 7.2.2 profile: steps and ramps, never below 800 l/min.
``level_steps``
    not in the thesis: q_in held at 1000 l/min while q_out steps move the
    level, to show what the filter learns without any change of q_in.
``levels``
    figure 7.17's "different flows": 1200 l/min, then 1600, 800, 400, 150
    and 1000 l/min, each held 270-370 s, all inside the 1000-2800 s BHP outage.

A profile is a table of breakpoints ``(t, q_in, q_out, q_fill)`` in s and l/min,
linearly interpolated; ``flow_scale`` multiplies every flow (thesis 6.2 uses
"far higher than physically possible" flows). Flows are returned in m^3/s.
"""

import numpy as np

from mpdlib import units
from mpdlib.params import check_system
from mpdlib.validate import check_choice, check_positive

_AGR_NOMINAL = [  # t [s], q_in, q_out, q_fill [l/min]
    (0, 1000, 1000, 0), (200, 1000, 1000, 0), (210, 1000, 1300, 0), (500, 1000, 1300, 0),
    (510, 1000, 1000, 0), (700, 1000, 1000, 0), (800, 1500, 1500, 0), (1000, 1500, 1500, 0),
    (1100, 1000, 1000, 0), (1150, 1000, 1000, 0), (1300, 0, 0, 0), (1400, 0, 0, 0),
    (1550, 1000, 1000, 0), (1800, 1000, 1000, 0), (1810, 1300, 1000, 0), (2100, 1300, 1000, 0),
    (2110, 1300, 1300, 0), (2400, 1300, 1300, 0), (2500, 800, 800, 0), (3000, 800, 800, 0),
]

_ORS_NOMINAL = [
    (0, 1000, 1000, 0), (200, 1000, 1000, 0), (210, 1000, 1300, 0), (500, 1000, 1300, 0),
    (510, 1000, 1000, 0), (700, 1000, 1000, 0), (710, 1000, 1400, 400), (1000, 1000, 1400, 400),
    (1010, 1000, 1000, 0), (1150, 1000, 1000, 0), (1300, 0, 0, 0), (1400, 0, 0, 0),
    (1410, 0, 0, 300), (1600, 0, 0, 300), (1610, 0, 0, 0), (1750, 1000, 1000, 0),
    (2000, 1000, 1000, 0), (2010, 1000, 1000, 400), (2300, 1000, 1000, 400), (2310, 1000, 1000, 0),
    (2500, 800, 800, 0), (3000, 800, 800, 0),
]

_HIGH_FLOW = [  # both systems: never below 800 l/min (thesis 7.2.2, figures 7.9a / 7.13a)
    (0, 1200, 1200, 0), (300, 1200, 1200, 0), (310, 1200, 1500, 0), (600, 1200, 1500, 0),
    (610, 1200, 1200, 0), (800, 1200, 1200, 0), (900, 1800, 1800, 0), (1200, 1800, 1800, 0),
    (1300, 900, 900, 0), (1600, 900, 900, 0), (1610, 1300, 900, 0), (1900, 1300, 900, 0),
    (1910, 1300, 1300, 0), (2200, 1300, 1300, 0), (2300, 1600, 1600, 0), (2600, 1600, 1600, 0),
    (2700, 1000, 1000, 0), (3000, 1000, 1000, 0),
]

_LEVEL_STEPS = [  # q_in held at 1000 l/min; only q_out moves the level (no friction excitation)
    (0, 1000, 1000, 0), (200, 1000, 1000, 0), (210, 1000, 1300, 0), (500, 1000, 1300, 0),
    (510, 1000, 1000, 0), (1800, 1000, 1000, 0), (1810, 1000, 700, 0), (2100, 1000, 700, 0),
    (2110, 1000, 1000, 0), (3000, 1000, 1000, 0),
]

_LEVELS = [  # several flow levels, each held for 300-400 s (for the long BHP outage of figure 7.17)
    (0, 1200, 1200, 0), (1000, 1200, 1200, 0), (1030, 1600, 1600, 0), (1300, 1600, 1600, 0),
    (1330, 800, 800, 0), (1700, 800, 800, 0), (1730, 400, 400, 0), (2100, 400, 400, 0),
    (2130, 150, 150, 0), (2500, 150, 150, 0), (2530, 1000, 1000, 0), (3000, 1000, 1000, 0),
]

PROFILES = {
    ("nominal", "agr"): _AGR_NOMINAL,
    ("nominal", "ors"): _ORS_NOMINAL,
    ("high_flow", "agr"): _HIGH_FLOW,
    ("high_flow", "ors"): _HIGH_FLOW,
    ("level_steps", "agr"): _LEVEL_STEPS,
    ("level_steps", "ors"): _LEVEL_STEPS,
    ("levels", "agr"): _LEVELS,
    ("levels", "ors"): _LEVELS,
}
PROFILE_NAMES = sorted({name for name, _ in PROFILES})


class FlowProfile:
    """Piecewise-linear pump flows ``q(t)``; the last row holds after its time.

    Parameters
    ----------
    table : sequence of (t_s, q_in_lpm, q_out_lpm, q_fill_lpm)
        Breakpoints with strictly increasing times, flows in l/min.
    q_max : float
        Pump limit, m^3/s; a flow above it is refused.
    system : {"agr", "ors"}
        AGR has no fill pump, so its q_fill column must be zero.
    scale : float
        Multiplies every flow.
    """

    def __init__(self, table, q_max, system, scale=1.0):
        check_system(system)
        scale = check_positive("flow_scale", scale)
        arr = np.asarray(table, dtype=float)
        if arr.ndim != 2 or arr.shape[1] != 4 or arr.shape[0] < 1:
            raise ValueError(f"flow table has shape {arr.shape}; expected (N, 4) rows (t, q_in, q_out, q_fill)")
        if not np.all(np.isfinite(arr)):
            bad = arr[~np.isfinite(arr)][0]
            raise ValueError(f"flow table holds the non-finite value {bad}; allowed: finite numbers")
        if np.any(np.diff(arr[:, 0]) <= 0):
            i = int(np.flatnonzero(np.diff(arr[:, 0]) <= 0)[0])
            raise ValueError(f"flow table times must be strictly increasing; t = {arr[i + 1, 0]:g} s "
                             f"follows t = {arr[i, 0]:g} s")
        self.t = arr[:, 0]
        self.q = units.lpm_to_m3s(arr[:, 1:] * scale)
        for j, name in enumerate(("q_in", "q_out", "q_fill")):
            col = self.q[:, j]
            if np.any(col < 0):
                raise ValueError(f"{name} = {units.m3s_to_lpm(col.min()):g} l/min is negative; "
                                 f"allowed range [0, {units.m3s_to_lpm(q_max):g}] l/min")
            if np.any(col > q_max * (1 + 1e-12)):
                raise ValueError(f"{name} = {units.m3s_to_lpm(col.max()):g} l/min exceeds the pump limit; "
                                 f"allowed range [0, {units.m3s_to_lpm(q_max):g}] l/min (raise q_max_lpm "
                                 f"explicitly for an unphysical study)")
        if system == "agr" and np.any(self.q[:, 2] != 0):
            raise ValueError(f"q_fill = {units.m3s_to_lpm(self.q[:, 2].max()):g} l/min in an AGR profile; "
                             f"allowed value 0 (the AGR system has no fill pump)")

    def at(self, t):
        """Flows ``(q_in, q_out, q_fill)`` at time ``t``, m^3/s."""
        return tuple(float(np.interp(t, self.t, self.q[:, j])) for j in range(3))


def make_profile(name, system, q_max, scale=1.0):
    """Build the named reconstructed profile for ``system``."""
    check_choice("flow_profile", name, PROFILE_NAMES)
    return FlowProfile(PROFILES[(name, check_system(system))], q_max, system, scale)
