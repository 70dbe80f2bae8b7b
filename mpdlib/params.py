"""Validated parameters with the thesis's defaults (tables 6.1, 6.2 and 6.3).

All fields are SI. Build them from edge units (bar, l/min) with the
``from_edge`` constructors, which convert through :mod:`mpdlib.units`.
"""

from dataclasses import dataclass, fields, replace

from mpdlib import units
from mpdlib.validate import check_choice, check_positive, check_real, reject_unknown

SYSTEMS = ("agr", "ors")


@dataclass(frozen=True)
class WellParams:
    """Well and riser constants of the simplified model (thesis table 6.1).

    Attributes
    ----------
    g : float
        Gravity, m/s^2 (9.81).
    rho_w : float
        Density of the seawater above the mud in the AGR riser, kg/m^3 (1000).
    h_r : float
        Depth of the subsea extraction pump below the rig, m (2150).
    A : float
        Riser annulus area (riser minus drill string), m^2 (0.652).
    d : float
        Well depth from the rig, m (9220).
    p0 : float
        Pressure above the riser column, Pa (1 bar).
    q_max : float
        Pump limit, m^3/s (2000 l/min).
    """

    g: float = 9.81
    rho_w: float = 1000.0
    h_r: float = 2150.0
    A: float = 0.652
    d: float = 9220.0
    p0: float = 1.0e5
    q_max: float = 2000.0 * units.M3S_PER_LPM

    def __post_init__(self):
        check_positive("g", self.g, "m/s^2")
        check_positive("rho_w", self.rho_w, "kg/m^3")
        check_positive("h_r", self.h_r, "m")
        check_positive("A", self.A, "m^2")
        check_positive("d", self.d, "m")
        check_real("p0", self.p0, lo=0.0, unit="Pa")
        check_positive("q_max", self.q_max, "m^3/s")
        check_real("h_r", self.h_r, lo=0.0, hi=self.d, lo_open=True, hi_open=True, unit="m (must lie inside (0, d))")

    @classmethod
    def from_edge(cls, **kw):
        """Build from edge units: ``p0_bar`` and ``q_max_lpm`` instead of ``p0`` and ``q_max``.

        Unknown names are refused with a :class:`ValueError`.
        """
        known = {f.name for f in fields(cls)} - {"p0", "q_max"} | {"p0_bar", "q_max_lpm"}
        reject_unknown("well parameter", kw, known)
        kw = dict(kw)
        if "p0_bar" in kw:
            kw["p0"] = units.bar_to_pa(check_real("p0_bar", kw.pop("p0_bar"), lo=0.0, unit="bar"))
        if "q_max_lpm" in kw:
            kw["q_max"] = units.lpm_to_m3s(check_positive("q_max_lpm", kw.pop("q_max_lpm"), "l/min"))
        return cls(**kw)

    def with_(self, **kw):
        """Return a copy with some fields replaced (SI); unknown names are refused."""
        reject_unknown("well parameter", kw, {f.name for f in fields(self)})
        return replace(self, **kw)


@dataclass(frozen=True)
class MudState:
    """Riser mud level, mean annulus density and linear friction factor.

    This is the state ``x = [h, rho_a, F_a]`` of thesis section 5.1, used both for
    the initial estimates (tables 6.2, 6.3) and for the design plant's truth.

    Attributes
    ----------
    h : float
        Mud level above the extraction pump, m. Must lie in (0, h_r).
    rho_a : float
        Mean annulus mud density, kg/m^3.
    F_a : float
        Linear friction factor, Pa per m^3/s (F_a * q_in is a pressure).
    """

    h: float
    rho_a: float
    F_a: float

    def __post_init__(self):
        check_positive("h", self.h, "m")
        check_positive("rho_a", self.rho_a, "kg/m^3")
        check_real("F_a", self.F_a, lo=0.0, unit="Pa/(m^3/s)")

    def check_against(self, well):
        """Check that ``h`` lies strictly between the pump (0) and the rig (``h_r``)."""
        check_real("h", self.h, lo=0.0, hi=well.h_r, lo_open=True, hi_open=True,
                   unit="m (mud level above the pump must lie inside (0, h_r))")
        return self


THESIS_INITIAL_ESTIMATE = {
    # table 6.2 (AGR) and table 6.3 (ORS)
    "agr": MudState(h=2120.0, rho_a=1850.0, F_a=3.41e7),
    "ors": MudState(h=2020.0, rho_a=1880.0, F_a=1.3e8),
}
"""Initial estimates of the thesis (tables 6.2 and 6.3)."""

RECONSTRUCTED_TRUTH = {
    # The thesis does not print the true values of its design-model runs. These are
    # our reconstruction: BHP in the 1635-1680 bar band, truth different from the
    # initial estimate in every state, and (as in figure 6.11) an estimate that starts
    # with h too low and rho_a too high.
    "agr": MudState(h=2130.0, rho_a=1840.0, F_a=4.0e7),
    "ors": MudState(h=2040.0, rho_a=1865.0, F_a=1.1e8),
}
"""True states of the design plant, reconstructed (the thesis does not list them)."""


def check_system(system):
    """Check that ``system`` is ``"agr"`` or ``"ors"``."""
    return check_choice("system", system, SYSTEMS)
