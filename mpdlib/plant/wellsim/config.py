"""Validated run configuration of the well simulator: system, pumps, constants.

Systems (thesis chapter 3):

* ``"agr"`` -- seawater (``rho_w``, incompressible, thesis value 1000 kg/m^3)
  fills the riser from the mud level up to the sea surface at the rig, where
  the pressure is ``p0``;
* ``"ors"`` -- air at ``p0`` above the mud (its weight is neglected), and a
  fill pump that injects mud into the riser at the extraction-pump depth.

Pump rates are volumetric flows at pit conditions (``p_ref``, ``t_surface``):
a pump moving ``q`` carries the mass flow ``rho_pit * q`` whatever the local
pressure and temperature. This keeps "q_in = q_out" a mass balance, as in the
thesis's incompressible eqs 3.2 and 3.5.
"""

from dataclasses import dataclass, field, fields, replace

from mpdlib.units import lpm_to_m3s
from mpdlib.validate import check_choice, check_int, check_positive, check_real, reject_unknown
from mpdlib.plant.wellsim.fluid import TemperatureProfile
from mpdlib.plant.wellsim.geometry import WellGeometry
from mpdlib.plant.wellsim.rheology import LAMINAR_LAWS
from mpdlib.plant.wellsim.stringend import StringEnd
from mpdlib.plant.wellsim.zones import check_zones

SYSTEMS = ("agr", "ors")

THESIS_LEVEL = {"agr": 2120.0, "ors": 2020.0}
"""Riser mud levels of the thesis's initial estimates (tables 6.2, 6.3), m above the pump."""

Q_MAX = lpm_to_m3s(2000.0)
"""Pump limit of the thesis (table 7.1), m^3/s."""

RATE_MAX = lpm_to_m3s(1000.0) / 60.0
"""Default pump rate limit: 1000 l/min per minute, in m^3/s per s.

Our choice (the thesis gives none): a mud pump is brought from 0 to 1000 l/min
in about a minute; the subsea pumps are given the same limit."""


def check_system(system):
    """Check that ``system`` is ``"agr"`` or ``"ors"``."""
    return check_choice("system", system, SYSTEMS)


@dataclass(frozen=True)
class PumpSpec:
    """Actuator limits of one pump.

    Attributes
    ----------
    q_max : float
        Saturation: the applied rate lies in [0, q_max] (m^3/s).
    rate_max : float or None
        Largest rate of change of the applied rate (m^3/s per s); ``None`` = no limit.
    """

    q_max: float = Q_MAX
    rate_max: float = RATE_MAX

    def __post_init__(self):
        check_positive("q_max", self.q_max, "m^3/s")
        if self.rate_max is not None:
            check_positive("rate_max", self.rate_max, "m^3/s per s")


@dataclass(frozen=True)
class WellSimConfig:
    """Everything but the mud and the grid: geometry, temperature, pumps, constants.

    Attributes
    ----------
    geometry : WellGeometry
    temperature : TemperatureProfile
    main_pump, extraction_pump, fill_pump : PumpSpec
    p0 : float
        Pressure at the rig (sea surface / air above the ORS mud), Pa (1 bar).
    rho_w : float
        Seawater density above the AGR mud, kg/m^3 (1000).
    g : float
        Gravity, m/s^2 (9.81).
    q_eps : float
        Flow below which the viscous part of the friction is continued linearly to
        zero (m^3/s; default 1 l/min). The yield stress is not smoothed: it is
        static friction (:mod:`mpdlib.plant.wellsim.hydraulics`), so this width only
        shapes the last creep to rest.
    substeps : int
        Implicit-Euler substeps per call of ``step``.
    string : StringEnd
        Drill-string valve, gas above a drained string, gel
        (:mod:`mpdlib.plant.wellsim.stringend`); default a DSV of automatic size.
    laminar : {"exact", "api"}
        Laminar wall-stress law: the exact Herschel–Bulkley solution (default) or
        API RP 13D's additive approximation (:mod:`mpdlib.plant.wellsim.rheology`).
    zones : tuple of InfluxZone or LossZone
        Influx and loss zones in the annulus (:mod:`mpdlib.plant.wellsim.zones`); default none.
    """

    geometry: WellGeometry = field(default_factory=WellGeometry)
    temperature: TemperatureProfile = field(default_factory=TemperatureProfile)
    main_pump: PumpSpec = field(default_factory=PumpSpec)
    extraction_pump: PumpSpec = field(default_factory=PumpSpec)
    fill_pump: PumpSpec = field(default_factory=PumpSpec)
    p0: float = 1.0e5
    rho_w: float = 1000.0
    g: float = 9.81
    q_eps: float = lpm_to_m3s(1.0)
    substeps: int = 1
    string: StringEnd = field(default_factory=StringEnd)
    laminar: str = "exact"
    zones: tuple = ()

    def __post_init__(self):
        for name, cls in (("geometry", WellGeometry), ("temperature", TemperatureProfile),
                          ("main_pump", PumpSpec), ("extraction_pump", PumpSpec), ("fill_pump", PumpSpec),
                          ("string", StringEnd)):
            if not isinstance(getattr(self, name), cls):
                raise ValueError(f"{name} = {getattr(self, name)!r} is not a {cls.__name__}")
        check_real("p0", self.p0, lo=0.0, hi=1.0e7, unit="Pa")
        check_real("rho_w", self.rho_w, lo=500.0, hi=1500.0, unit="kg/m^3")
        check_positive("g", self.g, "m/s^2")
        check_real("q_eps", self.q_eps, lo=0.0, hi=lpm_to_m3s(50.0), lo_open=True, unit="m^3/s")
        check_int("substeps", self.substeps, lo=1, hi=1000)
        check_choice("laminar", self.laminar, LAMINAR_LAWS)
        object.__setattr__(self, "zones", check_zones(self.zones))

    def with_(self, **kw):
        """Copy with fields replaced (validated again); unknown names are refused."""
        reject_unknown("config field", kw, {f.name for f in fields(self)})
        return replace(self, **kw)
