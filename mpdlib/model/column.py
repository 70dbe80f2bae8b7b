"""A static column of compressible, thermally expanding mud, integrated exactly.

The density of the mud is ``rho(p, z) = rho_a (1 + (p - p0)/beta - alpha (T(z) - T_s))``
(REFERENCE section 2; Kaasa et al. 2012), with ``rho_a`` the density at the rig
(pressure ``p0``, surface temperature ``T_s``). Along a static column
``dp/dz = g rho(p, z)`` is linear in ``p``; with ``T - T_s = tau_1 + s u`` on a piece
``u in [0, L]`` below its top (pressure ``p_1``) and ``k = g rho_a/beta``, ``x = k L``,
it integrates exactly to

    p_2 = p_1 + (p_1 - p0)(e^x - 1) + g rho_a [(1 - alpha tau_1) L e1(x) - alpha s L^2 f1(x)]

with ``e1(x) = (e^x - 1)/x`` and ``f1(x) = (e^x - 1 - x)/x^2`` (both -> 1, 1/2 as
``x -> 0``). As ``beta -> inf`` and ``alpha = 0``, ``x -> 0`` and
``p_2 = p_1 + g rho_a L``: the incompressible column of eqs 3.3-3.7.
"""

import math

import numpy as np


def _series(x):
    """Taylor series of ``e1`` and ``f1`` for ``|x| < 1e-2`` (floats or arrays)."""
    return (1.0 + x * (1 / 2 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x / 720)))),
            1 / 2 + x * (1 / 6 + x * (1 / 24 + x * (1 / 120 + x * (1 / 720 + x / 5040)))))


def e1_f1(x):
    """``e1 = (e^x - 1)/x`` and ``f1 = (e^x - 1 - x)/x^2``, without cancellation near 0 (arrays too)."""
    if np.ndim(x) == 0:   # one column: plain floats (the filter's case, called every step)
        x = float(x)
        if abs(x) < 1e-2:
            return _series(x)
        em = math.expm1(x)
        return em / x, (em - x) / (x * x)
    x = np.asarray(x, dtype=float)
    small = np.abs(x) < 1e-2
    e1s, f1s = _series(x)
    xs = np.where(small, 1.0, x)                  # no 0/0 where the series is used
    em = np.expm1(xs)
    return np.where(small, e1s, em / xs), np.where(small, f1s, (em - xs) / (xs * xs))


def static_column(p1, tau1, s, L, rho_a, g, p0, beta, alpha):
    """Pressure at the foot of a static column and its derivatives (module docstring).

    Parameters
    ----------
    p1 : float or array
        Pressure at the top, Pa.
    tau1 : float
        Temperature above the surface's at the top, K.
    s : float
        Temperature gradient down the column, K/m.
    L : float or array
        Height of the column, m.
    rho_a : float or array
        Density at the rig, kg/m^3.
    g, p0, beta, alpha : float
        Gravity, rig pressure (Pa), bulk modulus (Pa) and thermal expansion (1/K).

    Returns
    -------
    tuple
        ``p_2`` and its derivatives ``d/dp_1``, ``d/dtau_1``, ``d/dL``, ``d/drho_a``.
    """
    kl = g * rho_a / beta * L          # the x = k L of the module docstring
    e1, f1 = e1_f1(kl)
    ekl = 1.0 + kl * e1                # e^{kL}
    q1 = p1 - p0
    p2 = p1 + q1 * kl * e1 + g * rho_a * ((1.0 - alpha * tau1) * L * e1 - alpha * s * L * L * f1)
    d_p1 = ekl
    d_tau1 = -alpha * g * rho_a * L * e1
    d_L = g * rho_a * (1.0 + (p2 - p0) / beta - alpha * (tau1 + s * L))   # g rho at the bottom
    # d(kl)/d(rho_a) = kl/rho_a, d(x e1)/dx = e^x, d(x f1)/dx = e1 - f1
    d_rho = q1 * kl * ekl / rho_a + g * (1.0 - alpha * tau1) * L * ekl - alpha * s * g * L * L * (e1 - f1)
    return p2, d_p1, d_tau1, d_L, d_rho
