"""Unit helpers: the only place where bar and l/min meet the SI library.

The library works in Pa, m^3/s, kg/m^3, m and s. Parameters, plots and tables
use bar and l/min; convert with these helpers at the edges, nowhere else.
"""

import numpy as np

PA_PER_BAR = 1.0e5
"""Pascal per bar."""

M3S_PER_LPM = 1.0e-3 / 60.0
"""Cubic metres per second per litre per minute."""


def bar_to_pa(p_bar):
    """Convert a pressure from bar to Pa."""
    return np.asarray(p_bar, dtype=float) * PA_PER_BAR if np.ndim(p_bar) else float(p_bar) * PA_PER_BAR


def pa_to_bar(p_pa):
    """Convert a pressure from Pa to bar."""
    return np.asarray(p_pa, dtype=float) / PA_PER_BAR if np.ndim(p_pa) else float(p_pa) / PA_PER_BAR


def lpm_to_m3s(q_lpm):
    """Convert a flow from l/min to m^3/s."""
    return np.asarray(q_lpm, dtype=float) * M3S_PER_LPM if np.ndim(q_lpm) else float(q_lpm) * M3S_PER_LPM


def m3s_to_lpm(q_m3s):
    """Convert a flow from m^3/s to l/min."""
    return np.asarray(q_m3s, dtype=float) / M3S_PER_LPM if np.ndim(q_m3s) else float(q_m3s) / M3S_PER_LPM
