"""Closed-loop studies (thesis chapter 8): PI pressure control on measured or estimated BHP.

:class:`ControlConfig` is the schema of a closed-loop study. :func:`run_control`
builds the high-fidelity well, the sensors, the augmented EKF (from the same
builders as the estimation studies, :mod:`mpdlib.studies.build`) and the
pressure control (:class:`mpdlib.control.regulator.PressureControl`), and runs
them through the one simulation loop (:func:`mpdlib.studies.loop.simulate`),
every part at the controller's sample time ``Ts_s``: plant -> sensors ->
estimator -> controller -> pumps.

Manipulated variables: AGR, the extraction pump q_out, with q_in fixed by the
scenario; ORS, the net extraction ``q_out - q_f`` split between the extraction
and the fill pump (:mod:`mpdlib.control.allocation`). The PI is tuned by the
SIMC rule for the integrating level dynamics, ``dBHP/dt = -(dp/dh)/A (n - q_in)``
(:func:`mpdlib.control.tuning.pi_tuning_integrator`). The friction feed-forward
(:mod:`mpdlib.control.feedforward`) is beyond the thesis.

Before ``t = 0`` the loop is open for ``warmup_s`` seconds at the initial
steady flows, so that the estimator has converged when the controller starts.
The run starts at the riser level at which the steady BHP equals the first set
point. The table holds the controlled part (``t >= 0``).
"""

from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.analysis import controlkpis as kp
from mpdlib.analysis.metrics import maxabs
from mpdlib.control.allocation import net_range
from mpdlib.control.pi import ANTI_WINDUP, PIController
from mpdlib.control.connection import ConnectionProblem, plan_fastest
from mpdlib.control.reference import RampedReference, staircase_levels, tracking_reference
from mpdlib.control.regulator import FEEDBACK, PressureControl
from mpdlib.control.slew import level_gain, slew_rates
from mpdlib.control.tuning import pi_tuning_integrator
from mpdlib.estimation.fusion import DelayedFusion, horizon_steps
from mpdlib.noise import spawn
from mpdlib.params import SYSTEMS
from mpdlib.sensors.telemetry import Telemetry
from mpdlib.studies import build
from mpdlib.studies.estimation import StudyConfig
from mpdlib.studies.loop import Recorder, simulate
from mpdlib.studies.profiles import FlowProfile
from mpdlib.studies.schema import Schema, field_of, param

SCENARIOS = ("tracking", "connection", "trip")
REFERENCES = ("thesis", "followable")
_TRACK, _CONN = {"scenario": ("tracking",)}, {"scenario": ("connection",)}
_STOP = {"scenario": ("connection", "trip")}
_PLAN = {"conn_plan": (True,)}


def _as_in_estimation(name):
    """The :class:`~mpdlib.studies.estimation.StudyConfig` field ``name`` (the estimator's)."""
    return field_of(StudyConfig, name)


@dataclass(frozen=True)
class ControlConfig(Schema):
    """Parameters of a closed-loop study (edge units), validated on construction."""

    KIND = "control"

    system: str = param("agr", "agr: q_out manipulated; ors: q_out and the fill pump", choices=SYSTEMS)
    well: str = param("thesis", "the well: a shipped name (mpdlib/wells) or a path to a well file", kind="any")
    well_overrides: dict = param({}, "fields of the well file changed for this study (make chapter: P entries well.<field>)",
                                 kind="any")
    scenario: str = param("tracking", "tracking (set-point steps), connection (q_in to zero and back) or trip "
                          "(the main pump stops with no ramp)", choices=SCENARIOS)
    feedback: str = param("measured", "the BHP the controller acts on", choices=FEEDBACK)
    t_end_s: float = param(None, "length of the controlled run (None: the whole scenario)", "s", lo=0.0, hi=1e6,
                           lo_open=True, kind="float")
    seed: int = param(1, "seed of the sensor noise", lo=0)
    # tracking (thesis 8.1, 8.2)
    q_in_lpm: float = param(1000.0, "main-pump flow of the tracking runs", "l/min", lo=0.0, used_if=_TRACK)
    ref_start_bar: float = param(1680.0, "first set point", "bar", lo=1.0, used_if=_TRACK)
    ref_low_bar: float = param(1635.0, "lowest set point", "bar", lo=1.0, used_if=_TRACK)
    ref_end_bar: float = param(1670.0, "last set point", "bar", lo=1.0, used_if=_TRACK)
    ref_step_bar: float = param(5.0, "set-point step", "bar", lo=0.0, lo_open=True, used_if=_TRACK)
    reference: str = param("thesis", "thesis: steps every step_every_s; followable: each step a ramp at "
                           "ref_rate_fraction of the slew rate the pumps allow, then held ref_dwell_s",
                           choices=REFERENCES, used_if=_TRACK)
    step_every_s: float = param(1000.0, "time between set-point steps (thesis reference)", "s", lo=0.0,
                                lo_open=True, used_if={"scenario": ("tracking",), "reference": ("thesis",)})
    ref_rate_fraction: float = param(0.6, "followable reference: ramp rate as a fraction of the slew rate", lo=0.0,
                                     hi=1.0, lo_open=True, used_if={"reference": ("followable",)})
    ref_dwell_s: float = param(300.0, "followable reference: hold at each set point", "s", lo=0.0,
                               used_if={"reference": ("followable",)})
    # connection (thesis 8.2): q_in ramps down, holds at zero, ramps back; trip: q_in stops at once
    conn_q_lpm: float = param(500.0, "main-pump flow before and after the connection or trip", "l/min", lo=0.0,
                              lo_open=True, used_if=_STOP)
    conn_start_s: float = param(500.0, "start of the ramp down (the trip; with conn_plan, of the plan)", "s",
                                lo=0.0, used_if=_STOP)
    conn_ramp_s: float = param(60.0, "ramp time (trip: of the restart)", "s", lo=0.0, lo_open=True, used_if=_STOP)
    conn_hold_s: float = param(1000.0, "time at zero flow", "s", lo=0.0, lo_open=True, used_if=_STOP)
    conn_ref_bar: float = param(1660.0, "set point through the connection or trip", "bar", lo=1.0, used_if=_STOP)
    conn_plan: bool = param(False, "plan the connection by linear programming (fastest main-pump ramp within "
                            "conn_band_bar; mpdlib.control.connection) and fly the plan: PI around it plus its "
                            "pump flows as feed-forward", used_if=_CONN)
    conn_band_bar: float = param(2.5, "the band the planned connection must keep |BHP - ref| within", "bar",
                                 lo=0.0, lo_open=True, hi=50.0, used_if=_PLAN)
    plan_margin: float = param(0.6, "the plan uses this fraction of the band, leaving the rest to the feedback",
                               lo=0.0, hi=1.0, lo_open=True, used_if=_PLAN)
    plan_friction_scale: float = param(1.0, "the plan's friction curve is the well's times this (a fingerprint "
                                       "error)", lo=0.5, hi=2.0, used_if=_PLAN)
    pause_below_lpm: float = param(0.0, "the feedback pauses while the main pump is below this flow (0: never; "
                                   "mpdlib.control.regulator)", "l/min", lo=0.0, used_if=_STOP)
    feedforward: bool = param(False, "friction feed-forward from the known q_in schedule",
                              used_if={"scenario": ("connection",), "conn_plan": (False,)})
    ff_lead_s: float = param(300.0, "feed-forward look-ahead", "s", lo=0.0, hi=3600.0, lo_open=True,
                             used_if={"feedforward": (True,)})
    warmup_s: float = param(600.0, "open-loop circulation before the controller starts", "s", lo=0.0, hi=1e5)
    # controller
    tau_c_s: float = param(300.0, "desired closed-loop time constant (SIMC)", "s", lo=0.0, lo_open=True)
    Ts_s: float = param(1.0, "sample time of controller, sensors, filter and plant steps", "s", lo=0.0,
                        hi=60.0, lo_open=True)
    anti_windup: str = param("clamping", "anti-windup rule of the PI", choices=ANTI_WINDUP)
    # sensors and estimator
    tuning: str = param("flow_bias", "the estimator's tuning (mpdlib.studies.tuning): flow_bias or bias, identified "
                        "against model mismatch; thesis: chapter 5's filter", choices=("thesis", "bias", "flow_bias"))
    bhp_interval_s: float = param(30.0, "mud-pulse BHP interval (estimated feedback)", "s", lo=0.0, lo_open=True)
    bhp_delay_s: float = param(30.0, "mud-pulse BHP delay (estimated feedback)", "s", lo=0.0)
    bhp_min_flow_lpm: float = param(0.0, "no mud-pulse BHP below this main-pump flow", "l/min", lo=0.0)
    friction: str = _as_in_estimation("friction")
    friction_init: str = _as_in_estimation("friction_init")
    pwl_breakpoints_lpm: list = _as_in_estimation("pwl_breakpoints_lpm")
    sigma_pout_bar: float = param(0.05, "p_out noise std", "bar", lo=0.0, lo_open=True)
    sigma_bhp_bar: float = param(0.2, "BHP noise std (measured and mud pulse)", "bar", lo=0.0, lo_open=True)
    # plant
    wellsim_cells: int = param(100, "control volumes of the high-fidelity well", lo=4, hi=5000)
    mud_rho_ref_kgm3: float = param(None, "pit density of the well's mud (None: the well file's)", "kg/m^3",
                                    lo=800.0, hi=2500.0, kind="float")
    pump_rate_lpm_per_s: float = param(None, "rate limit of every pump (None: the well's)", "l/min per s", lo=0.0,
                                       lo_open=True, kind="float")
    q_max_lpm: float = param(None, "pump limit of every pump (None: the well's)", "l/min", lo=0.0, lo_open=True,
                             kind="float")

    def check(self):
        """Rules between parameters; fills ``t_end_s`` from the scenario when it is None."""
        if not isinstance(self.well_overrides, dict):
            raise ValueError(f"well_overrides = {self.well_overrides!r} must be a mapping of well-file field -> value")
        well_spec(self).check_system(self.system)
        q_max = pump_limit_lpm(self)
        if self.q_in_lpm > q_max or self.conn_q_lpm > q_max:
            raise ValueError(f"q_in_lpm = {self.q_in_lpm:g} / conn_q_lpm = {self.conn_q_lpm:g} l/min exceed "
                             f"the pump limit; allowed range [0, {q_max:g}] l/min")
        if self.scenario == "tracking" and self.ref_low_bar > min(self.ref_start_bar, self.ref_end_bar):
            raise ValueError(f"ref_low_bar = {self.ref_low_bar:g} bar is out of range; allowed range "
                             f"[1, {min(self.ref_start_bar, self.ref_end_bar):g}] bar")
        if self.t_end_s is None and not self.conn_plan:
            object.__setattr__(self, "t_end_s", default_t_end(self))
        for name in ("t_end_s", "warmup_s", "bhp_interval_s", "bhp_delay_s"):
            v = getattr(self, name)
            if v is None:                  # a planned connection's length is known once it is planned
                continue
            n = v / self.Ts_s
            if abs(n - round(n)) > 1e-9 or (name == "bhp_interval_s" and round(n) < 1):
                raise ValueError(f"{name} = {v:g} s must be a whole multiple of Ts_s = {self.Ts_s:g} s "
                                 f"(every part of the loop steps Ts_s)")


AFTER_S = 1500.0
"""Controlled time after a connection or trip, s."""


def staircase(cfg):
    """The set points of the tracking staircase, bar."""
    return staircase_levels(cfg.ref_start_bar, cfg.ref_low_bar, cfg.ref_end_bar, cfg.ref_step_bar)


def default_t_end(cfg, plan=None):
    """Length of the scenario: the whole reference (the thesis's: plus one interval), or the connection
    (its ``plan`` when planned) or trip plus :data:`AFTER_S`."""
    if cfg.scenario == "tracking":
        if cfg.reference == "followable":
            return float(np.ceil(followable_reference(cfg).duration / cfg.Ts_s) * cfg.Ts_s)
        return float(len(staircase(cfg)) * cfg.step_every_s)
    if plan is not None:
        return float(cfg.conn_start_s + plan.duration + AFTER_S)
    return float(cfg.conn_start_s + 2 * cfg.conn_ramp_s + cfg.conn_hold_s + AFTER_S)


def gain_of(cfg):
    """The level gain ``(dp/dh)/A`` of the study's well and mud, Pa/m^3 (:mod:`mpdlib.control.slew`).

    ``rho_a`` is the high-fidelity well's mean annulus density in steady circulation at the study's first
    main-pump flow, with the riser half full (it hardly depends on the level). The PI's tuning, the
    feed-forwards, the slew rates and the connection plan all use this one number.
    """
    return _gain(_plant(cfg), cfg)


def _gain(plant, cfg):
    sim = plant.sim
    rho_a = sim.steady_state(*(2 * [units.lpm_to_m3s(_q0_lpm(cfg))]), 0.0, h=sim.h_r / 2)["rho_a"]
    return level_gain(cfg.system, rho_a, sim.config.rho_w, sim.config.g, sim.A)


def _q0_lpm(cfg):
    return cfg.q_in_lpm if cfg.scenario == "tracking" else cfg.conn_q_lpm


def slew_bar_per_s(cfg, gain=None):
    """``(up, down)``: the fastest BHP rise and fall the pumps allow at the study's main-pump flow, bar/s."""
    gain = gain_of(cfg) if gain is None else gain
    up, down = slew_rates(cfg.system, gain, units.lpm_to_m3s(_q0_lpm(cfg)), units.lpm_to_m3s(pump_limit_lpm(cfg)))
    return units.pa_to_bar(up), units.pa_to_bar(down)


def followable_reference(cfg, gain=None):
    """The staircase as a :class:`~mpdlib.control.reference.RampedReference` at ``ref_rate_fraction`` of the
    slew rates (:func:`slew_bar_per_s`)."""
    up, down = slew_bar_per_s(cfg, gain)
    return RampedReference(staircase(cfg), cfg.ref_rate_fraction * up, cfg.ref_rate_fraction * down, cfg.ref_dwell_s)


def reference_bar(cfg, t, ramped=None):
    """Set point at controller time ``t``, bar (``ramped``: the followable reference, when used)."""
    if cfg.scenario != "tracking":
        return cfg.conn_ref_bar
    if ramped is not None:
        return ramped(t)
    return tracking_reference(t, cfg.ref_start_bar, cfg.ref_low_bar, cfg.ref_end_bar, cfg.ref_step_bar,
                              cfg.step_every_s)


def setpoint_changes(cfg, ramped=None):
    """``[(t_start, t_done, before, after), ...]``: each set-point change (bar), from the start of the move to
    the time the reference is at its new value (a thesis step: the same time)."""
    if cfg.scenario != "tracking":
        return []
    if ramped is not None:
        t, r = ramped.t, ramped.r
        return [(t[i], t[i + 1], r[i], r[i + 1]) for i in range(len(t) - 1) if r[i + 1] != r[i]]
    lv = staircase(cfg)
    return [(k * cfg.step_every_s, k * cfg.step_every_s, lv[k - 1], lv[k]) for k in range(1, len(lv))]


def main_pump_knots(cfg, plan=None):
    """Breakpoints ``(t, q_in)`` of the main pump (s, l/min): constant; ramp down, hold, ramp up (a planned
    connection: its lead, ramps and tail); or a trip (a stop within one second, a ramped restart)."""
    q, a, hld = _q0_lpm(cfg), cfg.conn_start_s, cfg.conn_hold_s
    if cfg.scenario == "tracking":
        return [(0.0, q), (cfg.t_end_s, q)]
    if plan is not None:
        a, r = a + plan.lead, plan.ramp
    else:
        r = cfg.conn_ramp_s
    down = 1.0 if cfg.scenario == "trip" else r
    up = cfg.conn_ramp_s if cfg.scenario == "trip" else r
    knots = [(0.0, q), (a, q), (a + down, 0.0), (a + down + hld, 0.0), (a + down + hld + up, q)]
    knots.append((max(cfg.t_end_s, knots[-1][0] + 1.0), q))
    return knots[1:] if a == 0.0 else knots


def main_pump_profile(cfg, plan=None):
    """The main-pump schedule as a :class:`~mpdlib.studies.profiles.FlowProfile` (q_out, q_f columns unused)."""
    table = [(t, q, 0, 0) for t, q in main_pump_knots(cfg, plan)]
    return FlowProfile(table, units.lpm_to_m3s(pump_limit_lpm(cfg)), "ors", 1.0)


def well_spec(cfg):
    """The study's well (:mod:`mpdlib.wells`)."""
    from mpdlib.wells import load_well
    return load_well(cfg.well, cfg.well_overrides)


def run_well(cfg):
    """The well's fields as the run uses them (edge units): the well file's, with ``mud_rho_ref_kgm3`` applied."""
    edge = well_spec(cfg).edge()
    if cfg.mud_rho_ref_kgm3 is not None:
        rho = edge["mud_density_kgm3"]
        edge["mud_density_kgm3"] = ({**rho, cfg.system: cfg.mud_rho_ref_kgm3} if isinstance(rho, dict)
                                    else cfg.mud_rho_ref_kgm3)
    return edge


def pump_limit_lpm(cfg):
    """Pump limit of the study, l/min: ``q_max_lpm``, else the well's."""
    return well_spec(cfg).pump_q_max_lpm if cfg.q_max_lpm is None else cfg.q_max_lpm


def pump_rate_lpm_per_s(cfg):
    """Rate limit of every pump, l/min per s: ``pump_rate_lpm_per_s``, else the well's."""
    if cfg.pump_rate_lpm_per_s is None:
        return well_spec(cfg).pump_rate_lpm_per_min / 60.0
    return cfg.pump_rate_lpm_per_s


def pump_rate(cfg):
    """Rate limit of every pump, m^3/s per s."""
    return units.lpm_to_m3s(pump_rate_lpm_per_s(cfg))


def _plant(cfg):
    from mpdlib.plant.wellsim import PumpSpec
    from mpdlib.plant.wellsim.plant import WellSimPlant
    spec = well_spec(cfg)
    pumps = PumpSpec(q_max=units.lpm_to_m3s(pump_limit_lpm(cfg)), rate_max=pump_rate(cfg))
    main = PumpSpec(q_max=pumps.q_max, rate_max=None) if cfg.scenario == "trip" else pumps   # a trip: no ramp
    conf = spec.wellsim_config().with_(main_pump=main, extraction_pump=pumps, fill_pump=pumps)
    mud = spec.mud(cfg.system)
    if cfg.mud_rho_ref_kgm3 is not None:
        mud = mud.with_(rho_ref=cfg.mud_rho_ref_kgm3)
    return WellSimPlant(cfg.system, config=conf, mud=mud, n_cells=cfg.wellsim_cells)


def friction_curve(cfg):
    """The well's steady friction curve for the plan and the feed-forward: ``(q, F)`` at ``q > 0`` (m^3/s, Pa).

    The sample at zero flow is left out, so that interpolation holds the friction of the smallest flow down to
    zero: when the pump stops, the gelled mud's yield stress keeps the friction it had as static friction
    (the ``well-model`` chapter), it does not fall to the steady zero-flow value.
    """
    from mpdlib.analysis.frictionfit import fit_family
    s = fit_family(cfg.system, n_cells=cfg.wellsim_cells, well=well_spec(cfg))["samples"]
    keep = s["q_lpm"] > 0
    return units.lpm_to_m3s(s["q_lpm"][keep]), units.bar_to_pa(s["friction_bar"][keep])


def connection_problem(cfg, gain, band_bar=None):
    """The study's :class:`~mpdlib.control.connection.ConnectionProblem` (band ``band_bar``, default
    ``conn_band_bar`` x ``plan_margin``; the friction curve scaled by ``plan_friction_scale``)."""
    q, F = friction_curve(cfg)
    F = F * cfg.plan_friction_scale
    band = cfg.conn_band_bar * cfg.plan_margin if band_bar is None else band_bar
    return ConnectionProblem(cfg.system, gain, units.lpm_to_m3s(cfg.conn_q_lpm), units.lpm_to_m3s(pump_limit_lpm(cfg)),
                             pump_rate(cfg), pump_rate(cfg), tuple(q), tuple(F), cfg.conn_hold_s,
                             units.bar_to_pa(band))


def level_for_bhp(plant, bhp_target, q_in):
    """Riser level at which the steady BHP at main-pump flow ``q_in`` equals ``bhp_target`` (Pa)."""
    from scipy.optimize import brentq
    sim = plant.sim

    def f(h):
        return sim.steady_state(q_in, q_in, 0.0, h=h)["bhp"] - bhp_target

    lo, hi = 1.0, sim.h_r - 1.0
    if f(lo) > 0 or f(hi) < 0:
        b_lo, b_hi = units.pa_to_bar(f(lo) + bhp_target), units.pa_to_bar(f(hi) + bhp_target)
        raise ValueError(f"initial set point {units.pa_to_bar(bhp_target):g} bar is out of reach of the riser "
                         f"level at {units.m3s_to_lpm(q_in):g} l/min; reachable range [{b_lo:.1f}, {b_hi:.1f}] bar "
                         f"(change mud_rho_ref_kgm3 or the reference)")
    return brentq(f, lo, hi, xtol=1e-6)


@dataclass
class ControlResult:
    """Table (edge units), metrics, parameters and resolved well of a closed-loop run."""

    table: dict
    metrics: dict
    params: dict
    well: dict = None
    plan: object = None


def run_control(**params):
    """Run one closed-loop study; see :class:`ControlConfig` for the parameters."""
    cfg = ControlConfig.from_params(**params)
    Ts = cfg.Ts_s
    q_max = units.lpm_to_m3s(pump_limit_lpm(cfg))
    plant = _plant(cfg)
    gain = _gain(plant, cfg)
    plan = plan_fastest(connection_problem(cfg, gain)) if cfg.conn_plan else None
    if plan is not None and cfg.t_end_s is None:
        cfg = cfg.replace(t_end_s=float(np.ceil(default_t_end(cfg, plan) / Ts) * Ts))
    ramped = followable_reference(cfg, gain) if cfg.scenario == "tracking" and cfg.reference == "followable" else None
    prof = main_pump_profile(cfg, plan)
    q_in0 = prof.at(0.0)[0]
    plant.h0 = level_for_bhp(plant, units.bar_to_pa(reference_bar(cfg, 0.0, ramped)), q_in0)
    out0 = plant.sim.steady_state(q_in0, q_in0, 0.0, h=plant.h0)

    # the estimator runs in both cases (the controller reads it only with feedback = "estimated"): the
    # thesis's initial density and friction (tables 6.2, 6.3), and the level that makes eq. 3.3/3.6 match the
    # first p_out reading; BHP every step for measured feedback, by mud pulse for estimated feedback
    delayed = cfg.feedback == "estimated"
    est = StudyConfig(system=cfg.system, well=cfg.well, well_overrides=cfg.well_overrides, dt_s=Ts, t_end_s=Ts,
                      q_max_lpm=pump_limit_lpm(cfg), plant="wellsim", tuning=cfg.tuning, friction=cfg.friction,
                      friction_init=cfg.friction_init, pwl_breakpoints_lpm=cfg.pwl_breakpoints_lpm,
                      bhp_interval_s=cfg.bhp_interval_s if delayed else Ts,
                      bhp_delay_s=cfg.bhp_delay_s if delayed else 0.0, bhp_min_flow_lpm=cfg.bhp_min_flow_lpm,
                      sigma_pout_bar=cfg.sigma_pout_bar, sigma_bhp_bar=cfg.sigma_bhp_bar)
    well = build.well(est)
    model = build.design_model(est, well)
    h_est = model.level_from_pout(out0["p_out"], build.initial_estimate(est, out0["p_out"]).rho_a)
    est = est.replace(h_est_m=float(np.clip(h_est, 1.0, well.h_r - 1.0)))
    filt = build.estimator(est, model, q_in0)
    fusion = DelayedFusion(filt, horizon_steps(est.bhp_delay_s, Ts), "rollback")
    rng_meas, rng_sensors = spawn(cfg.seed, 2)
    tel = Telemetry(build.sensors(est), Ts, rng_sensors)

    # PI on the net extraction n: SIMC tuning on the integrating level dynamics dBHP/dt = -G (n - q_in),
    # G = (dp/dh) / A (mpdlib.control.slew); reverse acting (Kp < 0)
    Kp, Ti = pi_tuning_integrator(-gain, cfg.tau_c_s, Ts)
    n_min, n_max = net_range(cfg.system, q_max)
    pi = PIController(Kp=Kp, Ti=Ti, Ts=Ts, u_min=n_min, u_max=n_max,
                      rate_max=pump_rate(cfg), u0=q_in0, anti_windup=cfg.anti_windup)
    ffs = []
    if cfg.feedforward:
        from mpdlib.control.feedforward import FrictionFeedForward
        ffs.append(FrictionFeedForward(*friction_curve(cfg), prof, gain, cfg.ff_lead_s))
    if ramped is not None:      # the reference's known rate: n = q_in - (dr/dt) / G
        ffs.append(lambda t: -units.bar_to_pa(ramped.rate(t)) / gain)
    if plan is not None:        # the plan's net extraction, around which the PI acts
        t0 = cfg.conn_start_s
        ffs.append(lambda t: plan.net(t - t0) - prof.at(t + Ts)[0])
    ff = (lambda t: sum(f(t) for f in ffs)) if ffs else None

    def reference(t):
        r = units.bar_to_pa(reference_bar(cfg, t, ramped))
        return r if plan is None else r + plan.deviation(t - cfg.conn_start_s)

    n_warm = int(round(cfg.warmup_s / Ts))
    ctrl = PressureControl(pi, reference, prof, cfg.system, cfg.feedback,
                           units.bar_to_pa(cfg.sigma_bhp_bar), rng_meas, Ts, n_warm=n_warm, feedforward=ff,
                           setpoint=lambda t: units.bar_to_pa(reference_bar(cfg, t, ramped)),
                           pause_below=units.lpm_to_m3s(cfg.pause_below_lpm))
    n_steps = n_warm + int(round(cfg.t_end_s / Ts)) + 1
    rec = simulate(plant, tel, fusion, ctrl, n_steps, Ts, Recorder(store_P=False))
    tab = control_table(rec, ctrl.log, n_warm)
    params = {**cfg.asdict(), "q_max_lpm": pump_limit_lpm(cfg),          # the values used, resolved from the well
              "pump_rate_lpm_per_s": pump_rate_lpm_per_s(cfg)}
    if not isinstance(params["well"], str):
        params["well"] = well_spec(cfg).name
    if plan is not None:
        params.update(plan_lead_s=plan.lead, plan_ramp_s=plan.ramp, plan_duration_s=plan.duration)
    m = control_metrics(tab, cfg, setpoint_changes(cfg, ramped), main_pump_knots(cfg, plan))
    return ControlResult(tab, m, params, run_well(cfg), plan)


CONTROL_COLUMNS = ("t_s ref_bar target_bar bhp_true_bar bhp_meas_bar bhp_est_bar bhp_used_bar pout_true_bar h_true_m h_est_m "
                   "q_in_lpm q_out_lpm q_fill_lpm q_out_cmd_lpm q_fill_cmd_lpm u_p_lpm u_i_lpm u_ff_lpm "
                   "sat_out sat_fill ctrl_saturated paused").split()
"""The columns of a closed-loop table, in order (edge units)."""


def control_table(rec, log, n_warm):
    """The closed-loop table from the loop's recorder and the controller's log (controlled steps only)."""
    sl = slice(n_warm, None)
    plant = {"bhp_true_bar": units.pa_to_bar(rec.series("bhp")[sl]),
             "pout_true_bar": units.pa_to_bar(rec.series("p_out")[sl]),
             "h_true_m": rec.series("h")[sl], "h_est_m": np.array(rec.x)[sl, 0],
             "q_in_lpm": units.m3s_to_lpm(rec.series("q_in")[sl]), "q_out_lpm": units.m3s_to_lpm(rec.series("q_out")[sl]),
             "q_fill_lpm": units.m3s_to_lpm(rec.series("q_fill")[sl]),
             "sat_out": rec.series("sat_out")[sl], "sat_fill": rec.series("sat_fill")[sl]}
    return {c: (plant[c] if c in plant else np.array([row[c] for row in log], dtype=float)) for c in CONTROL_COLUMNS}


def control_metrics(tab, cfg, changes=(), knots=None):
    """KPIs of the open MPD choke-control benchmark (REFERENCE §3), from the true BHP against the set point.

    Parameters
    ----------
    tab : dict
        The run's table (:func:`control_table`).
    cfg : ControlConfig
    changes : sequence
        The set-point changes (:func:`setpoint_changes`), for the settling time and overshoot of a tracking run.
    knots : sequence, optional
        The main pump's breakpoints (:func:`main_pump_knots`); default from ``cfg`` (an unplanned schedule).
    """
    t = tab["t_s"]
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    e = tab["bhp_true_bar"] - tab["ref_bar"]
    est = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    m = {
        "duration_s": float(t.size * dt),
        "rmse_bar": float(np.sqrt(np.mean(e ** 2))),
        "max_abs_dev_bar": maxabs(e),
        "iae_bar_s": float(np.sum(np.abs(e)) * dt),
        "ise_bar2_s": float(np.sum(e ** 2) * dt),
        "time_outside_2p5_bar_s": float(np.sum(np.abs(e) > 2.5) * dt),
        "time_outside_5_bar_s": float(np.sum(np.abs(e) > 5.0) * dt),
        "travel_q_out_lpm": float(np.sum(np.abs(np.diff(tab["q_out_lpm"])))),
        "travel_q_fill_lpm": float(np.sum(np.abs(np.diff(tab["q_fill_lpm"])))),
        "time_at_pump_limit_s": float(np.sum(tab["ctrl_saturated"] > 0) * dt),
        "est_rmse_bar": float(np.sqrt(np.mean(est ** 2))),
        "est_max_bar": maxabs(est),
    }
    m["fraction_outside_2p5_bar"] = m["time_outside_2p5_bar_s"] / m["duration_s"]
    if cfg.scenario == "tracking":
        m.update(kp.step_kpis(t, tab["bhp_true_bar"], e, changes))
        return m
    knots = main_pump_knots(cfg) if knots is None else knots
    stop, up_start, up_end = knots[-5][0], knots[-3][0], knots[-2][0]   # first pump move; restart; back at q0
    after = t >= up_start
    m["max_abs_dev_after_ramp_up_bar"] = maxabs(e[after])
    m["max_abs_dev_during_hold_bar"] = maxabs(e[(t >= stop) & (t < up_start)])
    m["settling_time_s"] = kp.settling_time(t, e, up_end)
    return m
