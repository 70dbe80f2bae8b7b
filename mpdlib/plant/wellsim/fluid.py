"""Drilling mud: density rho(p, T), Herschel–Bulkley rheology, geothermal temperature.

Density (REFERENCE §2, the linearised form used in lumped MPD models, e.g.
Kaasa et al. 2012, SPE Drilling & Completion 27(1)):

    rho(p, T) = rho_ref * (1 + (p - p_ref)/beta - alpha*(T - T_ref))

with bulk modulus ``beta`` (Pa) and volumetric thermal expansion ``alpha``
(1/K). Typical values (REFERENCE §2): beta 1.4 GPa (oil) to 2.3 GPa (water),
about 1.9 GPa for a 70/20/10 oil/water/solids mud; alpha 3–5e-4 1/K for
water-based and 6–8e-4 1/K for oil-based muds.

Temperatures are in degrees Celsius throughout this subpackage (only
differences enter the physics). The rheology (``tau_y``, ``K``, ``n``) is taken
independent of temperature and pressure -- a simplification against WeMod,
whose friction also depended on temperature.

The two mud sets :func:`agr_mud` and :func:`ors_mud` are calibrated; see
:mod:`mpdlib.plant.wellsim.calibration` for how and to what.
"""

from dataclasses import dataclass, replace

import numpy as np

from mpdlib.validate import check_choice, check_positive, check_real


@dataclass(frozen=True)
class Mud:
    """A drilling mud: linearised density and Herschel–Bulkley rheology (SI).

    Attributes
    ----------
    name : str
        Label.
    rho_ref : float
        Density at ``p_ref``, ``T_ref`` (kg/m^3); the pit density.
    beta : float
        Bulk modulus (Pa).
    alpha : float
        Volumetric thermal expansion coefficient (1/K).
    tau_y : float
        Yield stress (Pa).
    K : float
        Consistency index (Pa s^n).
    n : float
        Flow-behaviour index, 0 < n <= 1 (the API RP 13D correlations are fitted
        for shear-thinning muds; n = 1, tau_y = 0 is Newtonian).
    p_ref : float
        Reference pressure (Pa), default 1 bar.
    T_ref : float
        Reference temperature (deg C), default 20.
    k_temp, tau_y_temp : float
        Temperature coefficients (1/K) of the rheology, ``K(T) = K exp(-k_temp (T - T_ref))``
        and ``tau_y(T) = tau_y exp(-tau_y_temp (T - T_ref))`` (:meth:`rheology`); default 0.
    """

    name: str
    rho_ref: float
    beta: float
    alpha: float
    tau_y: float
    K: float
    n: float
    p_ref: float = 1.0e5
    T_ref: float = 20.0
    k_temp: float = 0.0
    tau_y_temp: float = 0.0

    def __post_init__(self):
        check_real("rho_ref", self.rho_ref, lo=500.0, hi=3000.0, unit="kg/m^3")
        check_real("beta", self.beta, lo=1.0e8, lo_open=False, unit="Pa")
        check_real("alpha", self.alpha, lo=0.0, hi=5.0e-3, unit="1/K")
        check_real("tau_y", self.tau_y, lo=0.0, hi=100.0, unit="Pa")
        check_positive("K", self.K, "Pa s^n")
        check_real("n", self.n, lo=0.0, hi=1.0, lo_open=True, unit="")
        check_real("p_ref", self.p_ref, lo=0.0, unit="Pa")
        check_real("T_ref", self.T_ref, lo=-50.0, hi=300.0, unit="degC")
        check_real("k_temp", self.k_temp, lo=0.0, hi=0.05, unit="1/K")
        check_real("tau_y_temp", self.tau_y_temp, lo=0.0, hi=0.05, unit="1/K")

    def rheology(self, T):
        """Herschel–Bulkley ``(tau_y, K)`` at temperature ``T`` (deg C); ``n`` does not change.

        ``K(T) = K exp(-k_temp (T - T_ref))`` and ``tau_y(T) = tau_y exp(-tau_y_temp (T - T_ref))``:
        the exponential (Arrhenius-type, linearised in T) thinning commonly fitted to HTHP
        viscometer data of drilling muds (e.g. Alderman et al. 1988, SPE 18035, for water-based
        muds). The coefficients come from the user's mud; the shipped muds set them to 0.
        """
        dT = np.asarray(T, dtype=float) - self.T_ref
        return self.tau_y * np.exp(-self.tau_y_temp * dT), self.K * np.exp(-self.k_temp * dT)

    def density(self, p, T):
        """``rho = rho_ref (1 + (p - p_ref)/beta - alpha (T - T_ref))`` (kg/m^3)."""
        return self.rho_ref * (1.0 + (np.asarray(p, float) - self.p_ref) / self.beta
                               - self.alpha * (np.asarray(T, float) - self.T_ref))

    def pressure(self, rho, T):
        """Inverse of :meth:`density`: ``p = p_ref + beta (rho/rho_ref - 1 + alpha (T - T_ref))`` (Pa)."""
        return self.p_ref + self.beta * (np.asarray(rho, float) / self.rho_ref - 1.0
                                         + self.alpha * (np.asarray(T, float) - self.T_ref))

    @property
    def drho_dp(self):
        """``d rho / d p = rho_ref / beta`` (s^2/m^2)."""
        return self.rho_ref / self.beta

    @property
    def sound_speed(self):
        """Pressure-wave speed ``sqrt(beta / rho_ref)`` (m/s)."""
        return float(np.sqrt(self.beta / self.rho_ref))

    def with_(self, **kw):
        """Copy with fields replaced (validated again)."""
        return replace(self, **kw)


@dataclass(frozen=True)
class TemperatureProfile:
    """Static temperature along depth (deg C): sea water above the mud line, geotherm below.

    ``T(z) = t_surface + (t_seabed - t_surface) z / seabed_depth`` for
    ``z <= seabed_depth``, and ``t_seabed + gradient (z - seabed_depth)`` below
    (REFERENCE §2: seabed near 4 deg C, geothermal gradient near 0.03 K/m).
    The mud in the string, the annulus and the riser is taken at this static
    temperature (no heat-transfer model). ``t_surface`` is also the pit
    temperature of the pumped mud.
    """

    t_surface: float = 20.0
    t_seabed: float = 4.0
    seabed_depth: float = 2150.0
    gradient: float = 0.03

    def __post_init__(self):
        check_real("t_surface", self.t_surface, lo=-2.0, hi=60.0, unit="degC")
        check_real("t_seabed", self.t_seabed, lo=-2.0, hi=40.0, unit="degC")
        check_positive("seabed_depth", self.seabed_depth, "m")
        check_real("gradient", self.gradient, lo=0.0, hi=0.1, unit="K/m")

    def __call__(self, z):
        """Temperature (deg C) at depth ``z`` (m below the rig)."""
        z = np.asarray(z, dtype=float)
        sea = self.t_surface + (self.t_seabed - self.t_surface) * z / self.seabed_depth
        rock = self.t_seabed + self.gradient * (z - self.seabed_depth)
        out = np.where(z <= self.seabed_depth, sea, rock)
        return float(out) if out.ndim == 0 else out

    def moment(self, z_from, z_to):
        """``int_{z_from}^{z_to} (T(z) - T(z_from)) dz`` (K m, signed), exact for the piecewise-linear profile."""
        t0 = self.at(z_from)
        nodes = [z_from, z_to]
        if min(z_from, z_to) < self.seabed_depth < max(z_from, z_to):
            nodes.insert(1, self.seabed_depth)
        return sum((b - a) * ((self.at(a) - t0) + (self.at(b) - t0)) / 2.0 for a, b in zip(nodes[:-1], nodes[1:]))

    def at(self, z):
        """Temperature (deg C) at a scalar depth ``z`` (pure-Python fast path of ``__call__``)."""
        if z <= self.seabed_depth:
            return self.t_surface + (self.t_seabed - self.t_surface) * z / self.seabed_depth
        return self.t_seabed + self.gradient * (z - self.seabed_depth)

    def pieces(self, z_top, z_bot):
        """Split ``[z_top, z_bot]`` into pieces where T is linear: list of (z1, z2, dT/dz)."""
        sea_slope = (self.t_seabed - self.t_surface) / self.seabed_depth
        out = []
        if z_top < self.seabed_depth:
            out.append((z_top, min(z_bot, self.seabed_depth), sea_slope))
        if z_bot > self.seabed_depth:
            out.append((max(z_top, self.seabed_depth), z_bot, self.gradient))
        return out


# Calibrated mud sets. Rheology shapes (tau_y, n) and the compressibility and
# thermal expansion are chosen as typical of the mud type (REFERENCE §2); K and
# rho_ref were then fitted by mpdlib.plant.wellsim.calibration.calibrate_mud with the
# default geometry and temperature profile, 200 volumes, so that at the thesis
# levels the BHP at 1000 l/min is 1670 bar and the BHP rise from 0 to 1000 l/min
# equals F_a * 1000 l/min with F_a from tables 6.2 and 6.3. The fitted values
# are rounded; calibration_report() gives what they actually produce.

def agr_mud():
    """AGR mud: water-based, beta 2.2 GPa, alpha 4e-4 1/K, low yield stress (calibrated).

    Calibration targets: BHP(1000 l/min) = 1670 bar at h = 2120 m and
    F_a = 3.41e7 Pa/(m^3/s) (table 6.2), i.e. 5.68 bar of annulus friction.
    """
    return Mud(name="agr", rho_ref=1821.66, beta=2.2e9, alpha=4.0e-4,
               tau_y=1.0, K=0.19527, n=0.75)


def ors_mud():
    """ORS mud: oil-based, beta 1.9 GPa, alpha 7e-4 1/K, higher yield stress (calibrated).

    Calibration targets: BHP(1000 l/min) = 1670 bar at h = 2020 m and
    F_a = 1.3e8 Pa/(m^3/s) (table 6.3), i.e. 21.7 bar of annulus friction.
    """
    return Mud(name="ors", rho_ref=1854.43, beta=1.9e9, alpha=7.0e-4,
               tau_y=5.0, K=0.9082, n=0.6)


MUDS = {"agr": agr_mud, "ors": ors_mud}


def get_mud(name):
    """Return the named calibrated mud set (``"agr"`` or ``"ors"``)."""
    check_choice("mud", name, MUDS)
    return MUDS[name]()
