"""The well file's fields: :class:`WellSpec`, everything that makes a well, in edge units.

Every field has a stated default: the thesis's well (the values of
:class:`~mpdlib.params.WellParams`, :class:`~mpdlib.plant.wellsim.geometry.WellGeometry`,
the calibrated muds :func:`~mpdlib.plant.wellsim.fluid.agr_mud` /
:func:`~mpdlib.plant.wellsim.fluid.ors_mud`, :class:`~mpdlib.plant.wellsim.fluid.TemperatureProfile`
and :class:`~mpdlib.plant.wellsim.config.PumpSpec`), except the initial estimate and
the design-plant truth, which are derived from the well unless the file gives
them (only the thesis's file does: tables 6.2/6.3 and our reconstruction).
Mud fields, the mud level and the estimate may hold one value or one per system
(``{agr: ..., ors: ...}``).

The spec turns into what the rest of the library takes: the design model's
:class:`~mpdlib.params.WellParams` (:meth:`WellSpec.design`), the high-fidelity
well's :class:`~mpdlib.plant.wellsim.config.WellSimConfig` and
:class:`~mpdlib.plant.wellsim.fluid.Mud` (:meth:`WellSpec.wellsim_config`,
:meth:`WellSpec.mud`), and the riser level of a system (:meth:`WellSpec.level`).
"""

import json
from dataclasses import dataclass

from mpdlib import units
from mpdlib.params import SYSTEMS, WellParams
from mpdlib.plant.wellsim.config import PumpSpec, WellSimConfig
from mpdlib.plant.wellsim.fluid import Mud, TemperatureProfile, get_mud
from mpdlib.plant.wellsim.geometry import WellGeometry
from mpdlib.plant.wellsim.rheology import LAMINAR_LAWS
from mpdlib.plant.wellsim.stringend import GASES, VALVES, StringEnd
from mpdlib.plant.wellsim.zones import zones_from_edge
from mpdlib.studies.schema import Schema, param
from mpdlib.wells.fann import herschel_bulkley

_G, _P, _T, _W, _S = WellGeometry(), PumpSpec(), TemperatureProfile(), WellParams(), StringEnd()
_MUD = {s: get_mud(s) for s in SYSTEMS}


def _per_system(attr):
    return {s: getattr(_MUD[s], attr) for s in SYSTEMS}


@dataclass(frozen=True)
class WellSpec(Schema):
    """A well: geometry, fluids, temperature, pumps and levels (edge units; defaults: the thesis's well)."""

    KIND = "well"

    name: str = param("thesis", "short name of the well")
    description: str = param("", "what the well is and why it is here")
    source: str = param("", "where its typical values come from")
    system: str = param(None, "agr or ors if the well has one system; empty: both", choices=SYSTEMS, kind="str")
    # geometry
    pump_depth_m: float = param(_G.pump_depth, "h_r: depth of the subsea extraction pump", "m", lo=0.0, lo_open=True)
    total_depth_m: float = param(_G.total_depth, "d: depth of the bit", "m", lo=0.0, lo_open=True)
    riser_area_m2: float = param(_G.riser_area, "A: riser annulus area (riser minus drill pipe)", "m^2", lo=0.0,
                                 lo_open=True)
    casing_id_m: float = param(_G.casing_id, "casing inner diameter", "m", lo=0.0, lo_open=True)
    casing_shoe_m: float = param(_G.casing_shoe_depth, "casing shoe depth", "m", lo=0.0, lo_open=True)
    hole_diameter_m: float = param(_G.hole_diameter, "open-hole diameter below the shoe", "m", lo=0.0, lo_open=True)
    pipe_od_m: float = param(_G.pipe_od, "drill-pipe outer diameter", "m", lo=0.0, lo_open=True)
    pipe_id_m: float = param(_G.pipe_id, "drill-pipe inner diameter", "m", lo=0.0, lo_open=True)
    bha_length_m: float = param(_G.bha_length, "bottom-hole assembly length", "m", lo=0.0)
    bha_od_m: float = param(_G.bha_od, "bottom-hole assembly outer diameter", "m", lo=0.0, lo_open=True)
    bha_id_m: float = param(_G.bha_id, "bottom-hole assembly inner diameter", "m", lo=0.0, lo_open=True)
    nozzle_area_m2: float = param(_G.nozzle_area, "total flow area of the bit nozzles", "m^2", lo=0.0, lo_open=True)
    nozzle_cd: float = param(_G.nozzle_cd, "nozzle discharge coefficient", lo=0.0, hi=1.0, lo_open=True)
    # fluids
    riser_fluid_density_kgm3: float = param(_W.rho_w, "seawater above the mud in the AGR riser", "kg/m^3",
                                            lo=500.0, hi=1500.0)
    mud_density_kgm3: dict = param(_per_system("rho_ref"), "mud density at pit conditions", "kg/m^3", lo=500.0,
                                   hi=3000.0, kind="per_system")
    mud_tau_y_pa: dict = param(_per_system("tau_y"), "Herschel–Bulkley yield stress", "Pa", lo=0.0, hi=100.0,
                               kind="per_system")
    mud_k_pasn: dict = param(_per_system("K"), "Herschel–Bulkley consistency", "Pa s^n", lo=0.0, lo_open=True,
                             kind="per_system")
    mud_n: dict = param(_per_system("n"), "Herschel–Bulkley flow index", lo=0.0, hi=1.0, lo_open=True,
                        kind="per_system")
    mud_fann: dict = param(None, "Fann 600/300/200/100/6/3 readings (dial degrees) instead of tau_y, K, n",
                           kind="any")
    mud_k_temp_per_k: dict = param(0.0, "thinning of K with temperature: K(T) = K exp(-a (T - 20 degC))", "1/K",
                                   lo=0.0, hi=0.05, kind="per_system")
    mud_tau_y_temp_per_k: dict = param(0.0, "the same for the yield stress", "1/K", lo=0.0, hi=0.05,
                                       kind="per_system")
    mud_bulk_modulus_pa: dict = param(_per_system("beta"), "mud bulk modulus", "Pa", lo=1e8, kind="per_system")
    mud_expansion_per_k: dict = param(_per_system("alpha"), "mud thermal expansion", "1/K", lo=0.0, hi=5e-3,
                                      kind="per_system")
    # temperature
    surface_temperature_c: float = param(_T.t_surface, "temperature at the rig and in the pit", "degC", lo=-2.0,
                                         hi=60.0)
    seabed_temperature_c: float = param(_T.t_seabed, "temperature at the seabed", "degC", lo=-2.0, hi=40.0)
    seabed_depth_m: float = param(None, "depth of the seabed (empty: the pump depth)", "m", lo=0.0, lo_open=True,
                                  kind="float")
    geothermal_gradient_k_per_m: float = param(_T.gradient, "geothermal gradient below the seabed", "K/m", lo=0.0,
                                               hi=0.1)
    # pumps
    pump_q_max_lpm: float = param(round(units.m3s_to_lpm(_P.q_max), 6), "pump limit of every pump", "l/min", lo=0.0,
                                  lo_open=True)
    pump_rate_lpm_per_min: float = param(round(units.m3s_to_lpm(_P.rate_max * 60.0), 6), "rate limit of every pump",
                                         "l/min per minute", lo=0.0, lo_open=True)
    # the string side at rest (mpdlib.plant.wellsim.stringend)
    string_valve: str = param(_S.valve, "drill-string valve near the bit (dsv), or none: the string U-tubes at rest",
                              choices=VALVES)
    dsv_crack_bar: float = param(None, "DSV cracking pressure (empty: sized to hold the U-tube at the start level)",
                                 "bar", lo=0.0, hi=1000.0, kind="float")
    string_top_gas: str = param(_S.top_gas, "above a drained string: vacuum (closed pump line) or air (open top)",
                                choices=GASES)
    mud_gel_ratio: float = param(_S.gel_ratio, "gel strength after a long rest over the yield stress", lo=1.0, hi=20.0)
    mud_gel_time_s: float = param(_S.gel_time, "time constant of the gel build-up at rest", "s", lo=0.0, hi=1e6,
                                  lo_open=True)
    # influx and loss zones in the open annulus (mpdlib.plant.wellsim.zones)
    influx_zones: list = param(None, "reservoir zones: depth_m, p_res_bar, pi_lpm_per_bar, rho_kgm3, t_open_s",
                               kind="any")
    loss_zones: list = param(None, "loss zones: depth_m, p_frac_bar, ii_lpm_per_bar, t_open_s", kind="any")
    # settings of the high-fidelity simulator for this well (model choices, not the well's physics)
    sim_q_eps_lpm: float = param(round(units.m3s_to_lpm(WellSimConfig().q_eps), 6), "flow below which the viscous "
                                 "friction is continued linearly to zero", "l/min", lo=0.0, hi=50.0, lo_open=True)
    sim_laminar_law: str = param(WellSimConfig().laminar, "laminar wall stress: exact Herschel–Bulkley, or API RP "
                                 "13D's approximation", choices=LAMINAR_LAWS)
    # levels, initial estimate and design-plant truth
    mud_surface_depth_m: dict = param({"agr": 20.0, "ors": 110.0}, "riser mud surface below the rig (the start "
                                      "and design-plant truth level)", "m", lo=0.0, lo_open=True, kind="per_system")
    estimate_surface_depth_m: dict = param(None, "initial estimate of the mud surface (empty: from the first p_out)",
                                           "m", lo=0.0, lo_open=True, kind="per_system")
    estimate_rho_kgm3: dict = param(None, "initial estimate of rho_a (empty: the well's mean mud density at rest)", "kg/m^3",
                                    lo=500.0, hi=3000.0, kind="per_system")
    estimate_fa: dict = param(None, "initial linear friction factor (empty: the well's, at 1000 l/min)",
                              "Pa/(m^3/s)", lo=0.0, kind="per_system")
    truth_rho_kgm3: dict = param(None, "design-plant density (empty: the well's mean mud density at rest)", "kg/m^3", lo=500.0,
                                 hi=3000.0, kind="per_system")
    truth_fa: dict = param(None, "design-plant friction factor (empty: the well's, at 1000 l/min)", "Pa/(m^3/s)",
                           lo=0.0, kind="per_system")

    def check(self):
        """The well must be one well: depths in order, pipes inside holes, levels inside the riser."""
        if not self.pump_depth_m < self.total_depth_m:
            raise ValueError(f"pump_depth_m = {self.pump_depth_m:g} m must lie above total_depth_m = "
                             f"{self.total_depth_m:g} m; allowed range (0, {self.total_depth_m:g}) m")
        if not self.pump_depth_m < self.casing_shoe_m <= self.total_depth_m:
            raise ValueError(f"casing_shoe_m = {self.casing_shoe_m:g} m is out of range; allowed range "
                             f"({self.pump_depth_m:g}, {self.total_depth_m:g}] m (between the pump and the bit)")
        for name in ("mud_surface_depth_m", "estimate_surface_depth_m"):
            for s, v in self._items(name):
                if not 0.0 < v < self.pump_depth_m:
                    raise ValueError(f"{name}{'.' + s if s else ''} = {v:g} m puts the riser mud level outside "
                                     f"the riser; allowed range (0, {self.pump_depth_m:g}) m (above the pump)")
        if self.mud_fann is not None:
            explicit = [f for f in ("mud_tau_y_pa", "mud_k_pasn", "mud_n") if getattr(self, f) != self.defaults()[f]]
            if explicit:
                raise ValueError(f"mud_fann is given together with {explicit}; give the rheology one way")
            for s in self._systems_of_fann():
                herschel_bulkley(self._fann(s))
        self.geometry()       # the geometry's own rules (pipes inside holes, BHA above the bit, ...)
        for z in self.zones():
            if not self.pump_depth_m < z.depth <= self.total_depth_m:
                raise ValueError(f"a zone's depth_m = {z.depth:g} m is outside the open annulus; allowed range "
                                 f"({self.pump_depth_m:g}, {self.total_depth_m:g}] m")
        self.temperature()

    # --- per-system values -------------------------------------------------------
    def _items(self, name):
        v = getattr(self, name)
        if v is None:
            return []
        return list(v.items()) if isinstance(v, dict) else [(None, v)]

    def value(self, name, system):
        """The value of field ``name`` for ``system`` (a per-system field may hold one value for both)."""
        v = getattr(self, name)
        if isinstance(v, dict):
            if system not in v:
                raise ValueError(f"{name} = {v!r} has no value for system {system!r}; give {name}.{system}")
            return v[system]
        return v

    def _fann(self, system):
        f = self.mud_fann
        return f[system] if isinstance(f, dict) and set(f) <= set(SYSTEMS) and f and system in f else f

    def _systems_of_fann(self):
        f = self.mud_fann
        if isinstance(f, dict) and f and set(f) <= set(SYSTEMS):
            return list(f)
        return [None]

    def systems(self):
        """The systems this well can run: its ``system``, or both."""
        return (self.system,) if self.system else SYSTEMS

    def check_system(self, system):
        """Refuse a system the well does not have; return it."""
        if system not in self.systems():
            raise ValueError(f"system = {system!r}: well {self.name!r} is an {self.system.upper()} well; "
                             f"allowed value {self.system!r}")
        return system

    # --- what the rest of the library takes --------------------------------------
    def design(self, q_max_lpm=None):
        """The design model's constants (table 6.1 form); ``q_max_lpm`` overrides the pump limit."""
        q = self.pump_q_max_lpm if q_max_lpm is None else q_max_lpm
        return WellParams(g=_W.g, rho_w=self.riser_fluid_density_kgm3, h_r=self.pump_depth_m, A=self.riser_area_m2,
                          d=self.total_depth_m, p0=_W.p0, q_max=units.lpm_to_m3s(q))

    def geometry(self):
        """The high-fidelity well's geometry."""
        return WellGeometry(pump_depth=self.pump_depth_m, total_depth=self.total_depth_m,
                            riser_area=self.riser_area_m2, casing_id=self.casing_id_m,
                            casing_shoe_depth=self.casing_shoe_m, hole_diameter=self.hole_diameter_m,
                            pipe_od=self.pipe_od_m, pipe_id=self.pipe_id_m, bha_length=self.bha_length_m,
                            bha_od=self.bha_od_m, bha_id=self.bha_id_m, nozzle_area=self.nozzle_area_m2,
                            nozzle_cd=self.nozzle_cd)

    def temperature(self):
        """The static temperature profile (the mudline at the seabed, by default the pump depth)."""
        return TemperatureProfile(t_surface=self.surface_temperature_c, t_seabed=self.seabed_temperature_c,
                                  seabed_depth=self.pump_depth_m if self.seabed_depth_m is None else self.seabed_depth_m,
                                  gradient=self.geothermal_gradient_k_per_m)

    def wellsim_config(self, q_max_lpm=None, rate_lpm_per_min=None):
        """The high-fidelity well's configuration: geometry, temperature, pumps, seawater density."""
        rate = self.pump_rate_lpm_per_min if rate_lpm_per_min is None else rate_lpm_per_min
        spec = PumpSpec(q_max=units.lpm_to_m3s(self.pump_q_max_lpm if q_max_lpm is None else q_max_lpm),
                        rate_max=units.lpm_to_m3s(rate) / 60.0)
        return WellSimConfig(geometry=self.geometry(), temperature=self.temperature(), main_pump=spec,
                             extraction_pump=spec, fill_pump=spec, p0=_W.p0, rho_w=self.riser_fluid_density_kgm3,
                             g=_W.g, string=self.string_end(), q_eps=units.lpm_to_m3s(self.sim_q_eps_lpm),
                             laminar=self.sim_laminar_law, zones=self.zones())

    def zones(self):
        """The influx and loss zones of the file (SI; none by default)."""
        return zones_from_edge(self.influx_zones, self.loss_zones)

    def string_end(self):
        """The drill-string valve, the gas above a drained string and the gel (SI)."""
        crack = None if self.dsv_crack_bar is None else units.bar_to_pa(self.dsv_crack_bar)
        return StringEnd(valve=self.string_valve, dsv_crack=crack, top_gas=self.string_top_gas,
                         gel_ratio=self.mud_gel_ratio, gel_time=self.mud_gel_time_s)

    def wellsim_kwargs(self, system, q_max_lpm=None):
        """``mud`` and ``config`` of the high-fidelity well of ``system`` (for ``WellSimulator`` and ``friction_curve``)."""
        return {"mud": self.mud(system), "config": self.wellsim_config(q_max_lpm)}

    def mud(self, system):
        """The mud of ``system``: density, compressibility and Herschel–Bulkley rheology (SI)."""
        self.check_system(system)
        if self.mud_fann is not None:
            tau_y, K, n = herschel_bulkley(self._fann(system))
        else:
            tau_y, K, n = (self.value(f, system) for f in ("mud_tau_y_pa", "mud_k_pasn", "mud_n"))
        return Mud(name=system, rho_ref=self.value("mud_density_kgm3", system),
                   beta=self.value("mud_bulk_modulus_pa", system), alpha=self.value("mud_expansion_per_k", system),
                   tau_y=tau_y, K=K, n=n, k_temp=self.value("mud_k_temp_per_k", system),
                   tau_y_temp=self.value("mud_tau_y_temp_per_k", system))

    def level(self, system, which="truth"):
        """Riser mud level above the pump (m): ``"truth"`` (the start and design-plant level) or ``"estimate"``.

        ``None`` for the estimate when the file does not give it (then it is derived).
        """
        name = "mud_surface_depth_m" if which == "truth" else "estimate_surface_depth_m"
        if getattr(self, name) is None:
            return None
        return self.pump_depth_m - self.value(name, system)

    def reference_level(self, system):
        """The level steady studies use (m): the initial-estimate level where the file gives one, else the start level.

        The thesis's: 2120 m (AGR) and 2020 m (ORS), tables 6.2 and 6.3.
        """
        h = self.level(system, "estimate")
        return self.level(system) if h is None else h

    def edge(self):
        """The resolved well for metrics files and parameter boxes (edge units), every field."""
        return self.asdict()

    def key(self, events=True):
        """A text that identifies the well exactly (for caches and the plant-cache key).

        Without zones (``influx_zones``, ``loss_zones``) they are left out, so a well's key is the same as before
        zones existed; ``events=False`` leaves them out always: the well of normal operation, which the
        estimator's stored tuning belongs to (:mod:`mpdlib.studies.tuning`).
        """
        d = self.asdict()
        if not events or (d["influx_zones"] is None and d["loss_zones"] is None):
            del d["influx_zones"], d["loss_zones"]
        return json.dumps(d, sort_keys=True, default=str)


FIELDS = tuple(WellSpec.defaults())
"""Every field a well file may hold."""
