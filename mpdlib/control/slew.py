"""How fast the pumps can move BHP: the level gain and the slew rates (beyond the thesis).

At fixed density and friction, eqs 3.2/3.5 with 3.4/3.7 give the BHP rate for
the main-pump flow ``q_in`` and the net extraction ``n = q_out - q_f``
(:mod:`mpdlib.control.allocation`)::

    dp/dh   = (rho_a - rho_w) g   (AGR: seawater above the mud)
            = rho_a g             (ORS: air above the mud)
    G       = (dp/dh) / A                                   (level gain, Pa/m^3)
    dBHP/dt = G (q_in - n)

With ``n`` limited to ``[n_min, n_max]``, the fastest rise and fall are::

    up   = G (q_in - n_min)
    down = G (n_max - q_in)

This is the one copy of the level gain: the SIMC tuning, the feed-forwards and
the slew rates of the tracking chapters all call :func:`level_gain`.
"""

from mpdlib.control.allocation import net_range
from mpdlib.params import check_system
from mpdlib.validate import check_positive, check_real


def dp_dh(system, rho_a, rho_w, g):
    """BHP change per metre of riser level, Pa/m: ``(rho_a - rho_w) g`` (AGR) or ``rho_a g`` (ORS)."""
    rho_above = rho_w if check_system(system) == "agr" else 0.0
    d = (check_positive("rho_a", rho_a, "kg/m^3") - rho_above) * check_positive("g", g, "m/s^2")
    if d <= 0.0:
        raise ValueError(f"rho_a = {rho_a:g} kg/m^3 must exceed the seawater density rho_w = {rho_w:g} kg/m^3 "
                         f"in AGR: the level then has no effect on BHP; allowed range ({rho_w:g}, inf) kg/m^3")
    return d


def level_gain(system, rho_a, rho_w, g, area):
    """``G = (dp/dh) / A``, Pa per m^3 of mud in the riser."""
    return dp_dh(system, rho_a, rho_w, g) / check_positive("area", area, "m^2")


def slew_rates(system, gain, q_in, q_max):
    """The fastest BHP rise and fall the pumps allow at main-pump flow ``q_in``, Pa/s.

    Parameters
    ----------
    system : {"agr", "ors"}
    gain : float
        The level gain ``G`` (:func:`level_gain`), Pa/m^3.
    q_in : float
        Main-pump flow, m^3/s, in ``[0, q_max]``.
    q_max : float
        Limit of each pump, m^3/s.

    Returns
    -------
    (float, float)
        ``(up, down)``: the largest ``dBHP/dt`` and the largest ``-dBHP/dt``, both ``>= 0``.
    """
    q_max = check_positive("q_max", q_max, "m^3/s")
    q_in = check_real("q_in", q_in, lo=0.0, hi=q_max, unit="m^3/s")
    gain = check_positive("gain", gain, "Pa/m^3")
    n_min, n_max = net_range(system, q_max)
    return gain * (q_in - n_min), gain * (n_max - q_in)
