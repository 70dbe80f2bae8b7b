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


# ---- the exact laminar Herschel–Bulkley law ------------------------------------------------

LAMINAR_LAWS = ("exact", "api")
"""``"exact"``: the exact laminar Herschel–Bulkley solution (pipe, narrow slot); ``"api"``: API RP 13D's additive form."""


def laminar_flow_integral(xi, n, alpha):
    """Dimensionless flow integral ``I(xi)`` of exact laminar Herschel–Bulkley flow, ``xi = tau_y/tau_w``.

    With ``m = 1/n`` the mean speed is ``V = l (tau_w/K)**m I(xi)`` where, integrating the
    shear rate ``((tau - tau_y)/K)**m`` over the linear stress profile (plug where
    ``tau < tau_y``):

    * pipe (``alpha = 0``, ``l = D/2``):
      ``I = (1-xi)**(m+3)/(m+3) + 2 xi (1-xi)**(m+2)/(m+2) + xi**2 (1-xi)**(m+1)/(m+1)``;
    * narrow slot of gap ``H = D_h/2`` (``alpha = 1``, the annulus, ``l = H/2 = D_h/4``):
      ``I = (1-xi)**(m+2)/(m+2) + xi (1-xi)**(m+1)/(m+1)``.

    ``xi = 0`` gives the power law, ``n = 1`` Buckingham–Reiner (pipe) and the Bingham slot.
    """
    xi = np.asarray(xi, dtype=float)
    m = 1.0 / n
    r = 1.0 - xi
    if alpha == 0:
        return r ** (m + 3) / (m + 3) + 2 * xi * r ** (m + 2) / (m + 2) + xi * xi * r ** (m + 1) / (m + 1)
    return r ** (m + 2) / (m + 2) + xi * r ** (m + 1) / (m + 1)


class ExactLaminar:
    """The exact laminar wall stress of Herschel–Bulkley flow in a pipe or a narrow slot, by table.

    In terms of the power-law wall stress ``tau_N = K gamma_w**n`` (``gamma_w = 8 G V/D_h``,
    for which API RP 13D is exact at ``tau_y = 0``) and ``u = tau_y/(tau_N + tau_y)`` in [0, 1],
    the exact wall stress is

        tau_w = tau_y + (tau_N + tau_y) Omega(u),     Omega = (1 - xi)/(J + xi),  u = xi/(J + xi),

    with ``J(xi) = (I(xi)/I(0))**n = tau_N/tau_w`` from :func:`laminar_flow_integral`.
    ``Omega`` runs from 1 (``u = 0``: power law) to 0 (``u = 1``: rest, ``tau_w = tau_y``).
    Near ``u = 1`` it behaves as ``(1-u)**(1/(n+1))``; the table holds the smooth
    ``Omega / (1-u)**(1/(n+1))`` on 4001 points of ``xi`` and is interpolated linearly in ``u``
    (relative error below 1e-6 of ``tau_w``, tested against a root-found solution).
    """

    def __init__(self, n, alpha, points=4001):
        self.n, self.alpha = float(n), int(alpha)
        xi = np.linspace(0.0, 1.0, points)[:-1]
        J = (laminar_flow_integral(xi, n, alpha) / laminar_flow_integral(0.0, n, alpha)) ** n
        u = xi / (J + xi)
        self.e = 1.0 / (n + 1.0)
        omega = (1.0 - xi) / (J + xi)
        self.u_tab = np.append(u, 1.0)
        # the limit of Omega/(1-u)**e at u -> 1, from the last two table points
        om = omega / (1.0 - u) ** self.e
        self.om_tab = np.append(om, om[-1] + (om[-1] - om[-2]) / (u[-1] - u[-2]) * (1.0 - u[-1]))

    def omega(self, u):
        """``Omega(u)`` (see the class docstring)."""
        u = np.asarray(u, dtype=float)
        return np.interp(u, self.u_tab, self.om_tab) * (1.0 - u) ** self.e

    def wall_stress(self, tau_N, tau_y):
        """Exact laminar wall stress (Pa) for the power-law stress ``tau_N`` (Pa) and yield stress ``tau_y``."""
        tau_N = np.asarray(tau_N, dtype=float)
        s = tau_N + tau_y
        u = np.where(s > 0.0, tau_y / np.where(s > 0.0, s, 1.0), 0.0)
        return tau_y + s * self.omega(u)


def exact_pressure_gradient_magnitude(speed, rho, D_h, alpha, tau_y, K, n, law=None):
    """``dp/dL`` (Pa/m) at ``|V| >= 0`` with the exact laminar wall stress and API RP 13D's blend.

    ``(4 tau_w / D_h) * phi(Re_G)`` as :func:`pressure_gradient_magnitude`, with ``tau_w``
    from :class:`ExactLaminar`; at zero speed it is the force-balance value ``4 tau_y / D_h``.
    """
    speed = np.abs(np.asarray(speed, dtype=float))
    law = ExactLaminar(n, alpha) if law is None else law
    tau_N = K * wall_shear_rate(speed, D_h, geometry_factor(n, alpha)) ** n
    tau_w = law.wall_stress(tau_N, tau_y)
    Re = np.where(tau_w > 0.0, 8.0 * rho * speed ** 2 / np.where(tau_w > 0.0, tau_w, 1.0), 0.0)
    return 4.0 * tau_w / D_h * blend_ratio(Re, n)


def nozzle_pressure_drop(q, rho, area, cd):
    """Bit nozzle loss ``dp = rho q |q| / (2 C_d**2 A_n**2)`` (Pa), signed with the flow."""
    q = np.asarray(q, dtype=float)
    return rho * q * np.abs(q) / (2.0 * cd * cd * area * area)


class SegmentFriction:
    """Herschel–Bulkley friction over a set of flow segments, split into yield capacity and viscous part.

    Each segment has a length ``L``, flow area ``A``, hydraulic diameter ``D_h`` and geometry
    index ``alpha``; the mud has ``tau_y, K, n`` (``tau_y`` and ``K`` may be arrays, one value per
    segment, for a temperature-dependent rheology). The friction of a segment at flow ``q`` is

        F(q) = sign(q) * (C + F_v(|q|)),     C = 4 L c tau_y / D_h,

    with ``F_v(0) = 0``. ``C`` (:attr:`capacity`) is the largest pressure difference the
    mud at rest can hold across the segment (force balance, ``c = 1``) for the exact law;
    for ``law = "api"`` it is API RP 13D's zero-flow limit (``c = ((4-alpha)/(3-alpha))**n``).
    The solver treats ``C`` as static (Coulomb-like) friction: a face sticks at zero flow
    while the pressure difference across it is within its capacity.

    ``F_v`` is ``(4 L / D_h) (tau_w phi - c tau_y)`` from the laminar wall stress of the law
    and API RP 13D's blend ``phi``. Below ``q_eps`` it is continued linearly to zero (the
    exact ``F_v`` has an infinite slope at rest, ``|q|**(n/(n+1))``); this width changes only
    how a flow creeps to rest, not the yield capacity.
    """

    def __init__(self, L, A, D_h, alpha, tau_y, K, n, q_eps, law="exact"):
        if law not in LAMINAR_LAWS:
            raise ValueError(f"laminar law = {law!r}; allowed values {LAMINAR_LAWS}")
        self.L = np.asarray(L, dtype=float)
        self.A = np.asarray(A, dtype=float)
        self.D_h = np.asarray(D_h, dtype=float)
        alpha = np.asarray(alpha, dtype=float)
        self.law, self.n = law, float(n)
        self.tau_y = np.broadcast_to(np.asarray(tau_y, dtype=float), self.L.shape).copy()
        self.K = np.broadcast_to(np.asarray(K, dtype=float), self.L.shape).copy()
        self.q_eps = float(q_eps)
        G = geometry_factor(n, alpha)
        self.shear_per_q = 8.0 * G / (self.D_h * self.A)          # gamma_w = 8 G V / D_h, V = q/A
        self.c_yield = np.ones_like(alpha) if law == "exact" else yield_factor(n, alpha)
        self.four_L_over_D = 4.0 * self.L / self.D_h
        self.capacity_per_stress = self.four_L_over_D * self.c_yield
        self.capacity = self.capacity_per_stress * self.tau_y
        self.slot = alpha > 0.5
        self._laws = (ExactLaminar(n, 0), ExactLaminar(n, 1)) if law == "exact" else None
        a, b = turbulent_coefficients(n)
        self.c2 = (3470.0 - 1370.0 * n) ** 2
        self.bm1 = b - 1.0
        self.sixteen_over_a = 16.0 / a
        self.inv_A2 = 1.0 / (self.A * self.A)

    def _wall_stress(self, aq):
        tau_N = self.K * (self.shear_per_q * aq) ** self.n
        if self._laws is None:
            return self.c_yield * self.tau_y + tau_N
        out = np.empty_like(tau_N)
        for law, idx in zip(self._laws, (~self.slot, self.slot)):
            out[..., idx] = law.wall_stress(tau_N[..., idx], self.tau_y[idx])
        return out

    def _viscous_magnitude(self, aq, rho):
        tau_w = self._wall_stress(aq)
        Re = np.maximum(8.0 * rho * (aq * aq) * self.inv_A2 / np.maximum(tau_w, 1e-300), RE_FLOOR)
        r_m8 = (self.c2 / (Re * Re)) ** 8 + (self.sixteen_over_a * Re ** self.bm1) ** 8
        phi = (1.0 + r_m8 ** -1.5) ** (1.0 / 12.0)
        return self.four_L_over_D * (tau_w * phi - self.c_yield * self.tau_y)

    def viscous(self, q, rho):
        """Viscous part ``sign(q) F_v(|q|)`` (Pa) per segment, continuous through zero flow."""
        q = np.asarray(q, dtype=float)
        aq = np.abs(q)
        if self.q_eps <= 0.0:
            return np.sign(q) * self._viscous_magnitude(aq, rho)
        return (q / np.maximum(aq, self.q_eps)) * self._viscous_magnitude(np.maximum(aq, self.q_eps), rho)

    def loss(self, q, rho):
        """Whole friction ``sign(q) (C + F_v(|q|))`` (Pa) per segment; exactly 0 at ``q = 0``."""
        q = np.asarray(q, dtype=float)
        return self.viscous(q, rho) + np.sign(q) * self.capacity
