"""Herschel–Bulkley pressure loss in pipe and annulus (API RP 13D style) and bit nozzles.

The recipe follows REFERENCE §2, which is the SI form of the Herschel–Bulkley
method of API RP 13D (2010), "Rheology and Hydraulics of Oil-well Drilling
Fluids", section 7:

* geometry index ``alpha`` = 0 for a pipe, 1 for an annulus; hydraulic
  diameter ``D_h = D_pipe_ID`` (pipe) or ``D_hole - D_pipe_OD`` (annulus);
* geometry factor ``G = ((3 - alpha) n + 1) / ((4 - alpha) n) * (1 + alpha/2)``;
* wall shear rate ``gamma_w = 8 G V / D_h``;
* wall shear stress ``tau_w = ((4 - alpha)/(3 - alpha))**n tau_y + K gamma_w**n``;
* generalised Reynolds number ``Re_G = 8 rho V**2 / tau_w``;
* Fanning friction factors ``f_lam = 16/Re_G``,
  ``f_trans = 16 Re_G / (3470 - 1370 n)**2``, ``f_turb = a / Re_G**b`` with
  ``a = (log10 n + 3.93)/50`` and ``b = (1.75 - log10 n)/7``;
* blend ``f_i = (f_trans**-8 + f_turb**-8)**(-1/8)``,
  ``f = (f_i**12 + f_lam**12)**(1/12)``;
* pressure gradient ``dp/dL = 2 f rho V**2 / D_h``.

Evaluation form.  Because ``f_lam rho V**2 = 16 rho V**2 / Re_G = 2 tau_w``,
the gradient is, identically,

    dp/dL = (4 tau_w / D_h) * phi,   phi = f / f_lam = (1 + (f_i/f_lam)**12)**(1/12),

which stays finite as ``V -> 0`` (``phi -> 1``, ``tau_w -> ((4-alpha)/(3-alpha))**n tau_y``).
This is the form evaluated here; it removes the 0/0 of the textbook form at
low velocity but is the same number.

Zero flow.  A gelled mud at rest carries no friction: :func:`pressure_gradient`
returns exactly 0 at ``V = 0``.  For ``V -> 0+`` it tends to the finite
yield-stress value ``4 ((4-alpha)/(3-alpha))**n tau_y / D_h`` -- the jump at the
first flow.  The transient simulator needs a continuous curve, so it uses
:func:`regularised_pressure_gradient`, which multiplies by
``q / sqrt(q**2 + q_eps**2)`` (a smooth sign with a documented width ``q_eps``).

Bit nozzles: ``dp = rho q |q| / (2 C_d**2 A_n**2)`` (Bernoulli with discharge
coefficient, REFERENCE §2; API RP 13D section 8).
"""

import numpy as np

RE_FLOOR = 1e-8
"""Smallest Reynolds number used inside the blend (keeps powers finite; phi = 1 there)."""


def geometry_factor(n, alpha):
    """Geometry factor ``G = ((3 - alpha) n + 1)/((4 - alpha) n) * (1 + alpha/2)`` (API RP 13D)."""
    n = np.asarray(n, dtype=float)
    alpha = np.asarray(alpha, dtype=float)
    return ((3.0 - alpha) * n + 1.0) / ((4.0 - alpha) * n) * (1.0 + alpha / 2.0)


def yield_factor(n, alpha):
    """Yield-stress factor ``((4 - alpha)/(3 - alpha))**n`` of the wall stress (API RP 13D)."""
    return ((4.0 - np.asarray(alpha, dtype=float)) / (3.0 - np.asarray(alpha, dtype=float))) ** np.asarray(n, float)


def wall_shear_rate(V, D_h, G):
    """Newtonian-equivalent wall shear rate ``gamma_w = 8 G V / D_h`` (1/s)."""
    return 8.0 * G * np.asarray(V, dtype=float) / D_h


def wall_shear_stress(gamma_w, tau_y, K, n, alpha):
    """Wall shear stress ``tau_w = ((4-alpha)/(3-alpha))**n tau_y + K gamma_w**n`` (Pa)."""
    return yield_factor(n, alpha) * tau_y + K * np.asarray(gamma_w, dtype=float) ** n


def generalised_reynolds(rho, V, tau_w):
    """Generalised Reynolds number ``Re_G = 8 rho V**2 / tau_w``."""
    return 8.0 * rho * np.asarray(V, dtype=float) ** 2 / tau_w


def turbulent_coefficients(n):
    """``a = (log10 n + 3.93)/50`` and ``b = (1.75 - log10 n)/7`` of the turbulent friction factor."""
    ln = np.log10(n)
    return (ln + 3.93) / 50.0, (1.75 - ln) / 7.0


def friction_factors(Re, n):
    """Laminar, transitional and turbulent Fanning friction factors.

    ``f_lam = 16/Re``, ``f_trans = 16 Re/(3470 - 1370 n)**2``, ``f_turb = a/Re**b``.
    """
    Re = np.asarray(Re, dtype=float)
    a, b = turbulent_coefficients(n)
    return 16.0 / Re, 16.0 * Re / (3470.0 - 1370.0 * n) ** 2, a / Re ** b


def friction_factor(Re, n):
    """Blended Fanning friction factor ``f = (f_i**12 + f_lam**12)**(1/12)``,
    ``f_i = (f_trans**-8 + f_turb**-8)**(-1/8)`` (REFERENCE §2, API RP 13D)."""
    f_lam, f_trans, f_turb = friction_factors(Re, n)
    f_i = (f_trans ** -8 + f_turb ** -8) ** (-1.0 / 8.0)
    return (f_i ** 12 + f_lam ** 12) ** (1.0 / 12.0)


def blend_ratio(Re, n):
    """``phi = f / f_lam`` computed without overflow for any ``Re >= 0``.

    With ``r = f_i / f_lam``:
    ``r**-8 = (f_lam/f_trans)**8 + (f_lam/f_turb)**8 = (c**2/Re**2)**8 + (16 Re**(b-1)/a)**8``,
    ``c = 3470 - 1370 n``, and ``phi = (1 + r**12)**(1/12)``.
    """
    Re = np.maximum(np.asarray(Re, dtype=float), RE_FLOOR)
    a, b = turbulent_coefficients(n)
    c2 = (3470.0 - 1370.0 * n) ** 2
    r_m8 = (c2 / Re ** 2) ** 8 + (16.0 * Re ** (b - 1.0) / a) ** 8
    return (1.0 + r_m8 ** -1.5) ** (1.0 / 12.0)


def pressure_gradient_magnitude(speed, rho, D_h, alpha, tau_y, K, n):
    """``dp/dL`` (Pa/m) for a flow speed ``|V| >= 0``, as the limit from positive speeds.

    Returns ``(4 tau_w / D_h) * phi`` (identical to ``2 f rho V**2 / D_h``); at
    ``speed = 0`` this is the finite yield-stress value ``4 ((4-alpha)/(3-alpha))**n tau_y / D_h``.
    """
    speed = np.abs(np.asarray(speed, dtype=float))
    G = geometry_factor(n, alpha)
    tau_w = wall_shear_stress(wall_shear_rate(speed, D_h, G), tau_y, K, n, alpha)
    Re = generalised_reynolds(rho, speed, tau_w)
    return 4.0 * tau_w / D_h * blend_ratio(Re, n)


def pressure_gradient(V, rho, D_h, alpha, tau_y, K, n):
    """Frictional pressure gradient (Pa/m), signed with the flow, exactly 0 at ``V = 0``.

    Parameters
    ----------
    V : array_like
        Mean velocity ``q/A`` (m/s); the sign is the flow direction.
    rho : array_like
        Density (kg/m^3).
    D_h : array_like
        Hydraulic diameter (m): pipe ID, or hole diameter minus pipe OD.
    alpha : {0, 1}
        0 for a pipe, 1 for an annulus.
    tau_y, K, n : float
        Herschel–Bulkley yield stress (Pa), consistency (Pa s^n), flow index.

    Notes
    -----
    API RP 13D Herschel–Bulkley method (module docstring). The gradient jumps
    from 0 at rest to the yield value ``4 ((4-alpha)/(3-alpha))**n tau_y / D_h`` at
    the first flow.
    """
    V = np.asarray(V, dtype=float)
    return np.sign(V) * pressure_gradient_magnitude(V, rho, D_h, alpha, tau_y, K, n)


def smooth_sign(q, q_eps):
    """Smooth sign ``q / sqrt(q**2 + q_eps**2)``: 0 at rest, within 1e-4 of +-1 beyond ~70 q_eps."""
    q = np.asarray(q, dtype=float)
    return q / np.sqrt(q * q + q_eps * q_eps)


def regularised_pressure_gradient(q, A, rho, D_h, alpha, tau_y, K, n, q_eps):
    """Continuous version of :func:`pressure_gradient` for the transient solver.

    ``dp/dL = smooth_sign(q, q_eps) * pressure_gradient_magnitude(q/A, ...)``; 0 at
    ``q = 0``, and within 0.5 % of the API RP 13D value for ``|q| > 10 q_eps``.
    """
    q = np.asarray(q, dtype=float)
    return smooth_sign(q, q_eps) * pressure_gradient_magnitude(q / A, rho, D_h, alpha, tau_y, K, n)


def nozzle_pressure_drop(q, rho, area, cd):
    """Bit nozzle loss ``dp = rho q |q| / (2 C_d**2 A_n**2)`` (Pa), signed with the flow."""
    q = np.asarray(q, dtype=float)
    return rho * q * np.abs(q) / (2.0 * cd * cd * area * area)


class SegmentFriction:
    """Precomputed Herschel–Bulkley friction over a set of flow segments.

    Each segment has a length ``L``, flow area ``A``, hydraulic diameter
    ``D_h`` and geometry index ``alpha``; the mud has ``tau_y, K, n``. The
    constant parts of the API RP 13D recipe (``G``, yield term, blend
    constants) are evaluated once; :meth:`loss` then evaluates, per segment,

        dp = L * smooth_sign(q, q_eps) * (4 tau_w / D_h) * phi(Re_G)

    which is :func:`regularised_pressure_gradient` times ``L`` (the tests check
    the two agree).
    """

    def __init__(self, L, A, D_h, alpha, tau_y, K, n, q_eps):
        self.L = np.asarray(L, dtype=float)
        self.A = np.asarray(A, dtype=float)
        self.D_h = np.asarray(D_h, dtype=float)
        alpha = np.asarray(alpha, dtype=float)
        self.n = float(n)
        self.K = float(K)
        self.q_eps2 = float(q_eps) ** 2
        G = geometry_factor(n, alpha)
        self.shear_per_q = 8.0 * G / (self.D_h * self.A)          # gamma_w = 8 G V / D_h, V = q/A
        self.tau_yield = yield_factor(n, alpha) * tau_y            # ((4-a)/(3-a))^n tau_y
        self.four_L_over_D = 4.0 * self.L / self.D_h
        a, b = turbulent_coefficients(n)
        self.c2 = (3470.0 - 1370.0 * n) ** 2
        self.bm1 = b - 1.0
        self.sixteen_over_a = 16.0 / a
        self.inv_A2 = 1.0 / (self.A * self.A)

    def loss(self, q, rho):
        """Friction pressure loss (Pa) over each segment for flows ``q`` (m^3/s) and densities ``rho``."""
        aq = np.abs(q)
        tau_w = self.tau_yield + self.K * (self.shear_per_q * aq) ** self.n
        Re = np.maximum(8.0 * rho * (aq * aq) * self.inv_A2 / tau_w, RE_FLOOR)
        r_m8 = (self.c2 / (Re * Re)) ** 8 + (self.sixteen_over_a * Re ** self.bm1) ** 8
        phi = (1.0 + r_m8 ** -1.5) ** (1.0 / 12.0)
        return q / np.sqrt(q * q + self.q_eps2) * self.four_L_over_D * tau_w * phi
