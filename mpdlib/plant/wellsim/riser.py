"""The riser mud column above the extraction pump: a static compressible column.

Mud in the riser moves only with the level (a few mm/s), so it is taken in
hydrostatic equilibrium with the local static temperature; no friction. Its
state is its mass ``M`` (the conserved quantity). For a column of constant
area ``A`` the hydrostatics give, whatever the density distribution,

    p_out = p_top(h) + g M / A                                  (1)

with ``p_top = p0 + rho_w g (h_r - h)`` under seawater (AGR, eq. 3.3) or
``p_top = p0`` under air (ORS, eq. 3.6). The level ``h`` is the height of a
column of mass ``M`` in equilibrium: along depth, ``dp/dz = g rho`` with the
linearised ``rho(p, T)`` of :mod:`mpdlib.plant.wellsim.fluid` and ``T`` linear on each
piece, so ``rho' = k rho - c`` with ``k = g rho_ref/beta`` and
``c = rho_ref alpha dT/dz``. Integrated exactly over a piece of length ``L``
starting at density ``rho_1``:

    int rho dz = rho_1 (e^{kL} - 1)/k - c (e^{kL} - 1 - kL)/k^2     (2)

and the pressure rises by ``g`` times that. The column mass is ``A`` times the
integral over ``[h_r - h, h_r]``. In the incompressible limit ``M = rho A h``
and ``dh/dt = (q_arriving - q_out)/A`` (eqs 3.2, 3.5).
"""

import math

from mpdlib.validate import check_choice


def _e1(x):
    """(e^x - 1)/x."""
    return math.expm1(x) / x if abs(x) > 1e-8 else 1.0 + x / 2.0 + x * x / 6.0


def _f1(x):
    """(e^x - 1 - x)/x^2."""
    return (math.expm1(x) - x) / (x * x) if abs(x) > 1e-4 else 0.5 + x / 6.0 + x * x / 24.0 + x ** 3 / 120.0


class RiserColumn:
    """Static mud column of height ``h`` above the pump at depth ``h_r``.

    Parameters
    ----------
    system : {"agr", "ors"}
    mud : Mud
    temperature : TemperatureProfile
    area, pump_depth : float
        Riser annulus area A (m^2) and pump depth h_r (m).
    p0, rho_w, g : float
        Rig pressure (Pa), seawater density (kg/m^3, AGR only), gravity.
    """

    def __init__(self, system, mud, temperature, area, pump_depth, p0, rho_w, g):
        self.system = check_choice("system", system, ("agr", "ors"))
        self.mud, self.temp = mud, temperature
        self.A, self.h_r, self.p0, self.rho_w, self.g = area, pump_depth, p0, rho_w, g
        self.k = g * mud.rho_ref / mud.beta
        self.dptop_dh = -rho_w * g if system == "agr" else 0.0

    def top_pressure(self, h):
        """Pressure on the mud surface: ``p0 + rho_w g (h_r - h)`` (AGR) or ``p0`` (ORS)."""
        return self.p0 + self.rho_w * self.g * (self.h_r - h) if self.system == "agr" else self.p0

    def _integrate(self, z_top, z_bot, p_top):
        """Mass per area and bottom pressure of a column from z_top to z_bot with top pressure p_top, eq. (2)."""
        mud, k, g = self.mud, self.k, self.g
        p, I = p_top, 0.0
        for z1, z2, slope in self.temp.pieces(z_top, z_bot):
            L = z2 - z1
            rho1 = mud.rho_ref * (1.0 + (p - mud.p_ref) / mud.beta - mud.alpha * (self.temp.at(z1) - mud.T_ref))
            c = mud.rho_ref * mud.alpha * slope
            x = k * L
            dI = rho1 * L * _e1(x) - c * L * L * _f1(x)
            I += dI
            p += g * dI
        return I, p

    def state(self, h):
        """Column at level ``h``: ``(M, p_out, dM/dh, dp_out/dh)``.

        ``dp_out/dh = e^{kh} (dp_top/dh + g rho_s)`` exactly (linear ODE: a
        pressure change at the surface propagates down with factor ``e^{kh}``),
        with ``rho_s`` the density at the surface; ``dM/dh = (A/g)(dp_out/dh - dp_top/dh)``.

        For ``h <= 0`` (no column; only met by Newton iterates and by a level that
        has left the riser, which the simulator then reports) the mass is extended
        linearly, ``M = A rho(p_top, T(h_r)) h``, so the equations stay solvable.
        """
        if h <= 0.0:
            mud, p_top = self.mud, self.top_pressure(h)
            rho_s = mud.rho_ref * (1.0 + (p_top - mud.p_ref) / mud.beta
                                   - mud.alpha * (self.temp.at(self.h_r) - mud.T_ref))
            dp_out = self.dptop_dh + self.g * rho_s
            return self.A * rho_s * h, p_top + self.g * rho_s * h, self.A * rho_s, dp_out
        z_s = self.h_r - h
        p_top = self.top_pressure(h)
        I, p_out = self._integrate(z_s, self.h_r, p_top)
        mud = self.mud
        rho_s = mud.rho_ref * (1.0 + (p_top - mud.p_ref) / mud.beta - mud.alpha * (self.temp.at(z_s) - mud.T_ref))
        dp_out = math.exp(self.k * h) * (self.dptop_dh + self.g * rho_s)
        return self.A * I, p_out, self.A / self.g * (dp_out - self.dptop_dh), dp_out

    def level(self, M, h_guess):
        """Level ``h`` of a column of mass ``M`` (Newton from ``h_guess``; monotone, converges quadratically)."""
        h = h_guess
        for _ in range(50):
            m, _, dm, _ = self.state(h)
            dh = (M - m) / dm
            h += dh
            if abs(dh) < 1e-11 * (1.0 + abs(h)):
                return h
        raise RuntimeError(f"riser level inversion did not converge (M = {M:g} kg, h = {h:g} m)")

    def profile(self, h, n=50):
        """Depths (m) and pressures (Pa) from the mud surface down to the pump, ``n`` points."""
        z_s = self.h_r - h
        p_top = self.top_pressure(h)
        zs = [z_s + (self.h_r - z_s) * i / (n - 1) for i in range(n)]
        ps = [p_top] + [self._integrate(z_s, z, p_top)[1] for z in zs[1:]]
        return zs, ps
