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
from mpdlib.analysis.metrics import maxabs
from mpdlib.control.allocation import net_range
from mpdlib.control.pi import ANTI_WINDUP, PIController
from mpdlib.control.reference import tracking_reference
from mpdlib.control.regulator import FEEDBACK, PressureControl
from mpdlib.control.tuning import pi_tuning_integrator
from mpdlib.estimation.fusion import DelayedFusion, horizon_steps
from mpdlib.noise import spawn
from mpdlib.params import SYSTEMS
from mpdlib.sensors.telemetry import Telemetry
from mpdlib.studies import build
from mpdlib.studies.estimation import StudyConfig
from mpdlib.studies.loop import Recorder, simulate
from mpdlib.studies.profiles import FlowProfile
from mpdlib.studies.schema import Schema, param

SCENARIOS = ("tracking", "connection")
_TRACK, _CONN = {"scenario": ("tracking",)}, {"scenario": ("connection",)}


@dataclass(frozen=True)
class ControlConfig(Schema):
    """Parameters of a closed-loop study (edge units), validated on construction."""

    KIND = "control"

    system: str = param("agr", "agr: q_out manipulated; ors: q_out and the fill pump", choices=SYSTEMS)
    well: str = param("thesis", "the well: a shipped name (mpdlib/wells) or a path to a well file", kind="any")
    well_overrides: dict = param({}, "fields of the well file changed for this study (make chapter: P entries well.<field>)",
                                 kind="any")
    scenario: str = param("tracking", "tracking (set-point steps) or connection (q_in to zero and back)",
                          choices=SCENARIOS)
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
    step_every_s: float = param(1000.0, "time between set-point steps", "s", lo=0.0, lo_open=True, used_if=_TRACK)
    # connection (thesis 8.2): q_in ramps down, holds at zero, ramps back
    conn_q_lpm: float = param(500.0, "main-pump flow before and after the connection", "l/min", lo=0.0,
                              lo_open=True, used_if=_CONN)
    conn_start_s: float = param(500.0, "start of the ramp down", "s", lo=0.0, used_if=_CONN)
    conn_ramp_s: float = param(60.0, "ramp time", "s", lo=0.0, lo_open=True, used_if=_CONN)
    conn_hold_s: float = param(1000.0, "time at zero flow", "s", lo=0.0, lo_open=True, used_if=_CONN)
    conn_ref_bar: float = param(1660.0, "set point through the connection", "bar", lo=1.0, used_if=_CONN)
    feedforward: bool = param(False, "friction feed-forward from the known q_in schedule", used_if=_CONN)
    ff_lead_s: float = param(300.0, "feed-forward look-ahead", "s", lo=0.0, hi=3600.0, lo_open=True,
                             used_if={"feedforward": (True,)})
    warmup_s: float = param(600.0, "open-loop circulation before the controller starts", "s", lo=0.0, hi=1e5)
    # controller
    tau_c_s: float = param(300.0, "desired closed-loop time constant (SIMC)", "s", lo=0.0, lo_open=True)
    Ts_s: float = param(1.0, "sample time of controller, sensors, filter and plant steps", "s", lo=0.0,
                        hi=60.0, lo_open=True)
    anti_windup: str = param("clamping", "anti-windup rule of the PI", choices=ANTI_WINDUP)
    # sensors and estimator
    bhp_interval_s: float = param(30.0, "mud-pulse BHP interval (estimated feedback)", "s", lo=0.0, lo_open=True)
    bhp_delay_s: float = param(30.0, "mud-pulse BHP delay (estimated feedback)", "s", lo=0.0)
    bhp_min_flow_lpm: float = param(0.0, "no mud-pulse BHP below this main-pump flow", "l/min", lo=0.0)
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
        if self.ref_low_bar > min(self.ref_start_bar, self.ref_end_bar):
            raise ValueError(f"ref_low_bar = {self.ref_low_bar:g} bar is out of range; allowed range "
                             f"[1, {min(self.ref_start_bar, self.ref_end_bar):g}] bar")
        if self.t_end_s is None:
            object.__setattr__(self, "t_end_s", default_t_end(self))
        for name in ("t_end_s", "warmup_s", "bhp_interval_s", "bhp_delay_s"):
            v = getattr(self, name)
            n = v / self.Ts_s
            if abs(n - round(n)) > 1e-9 or (name == "bhp_interval_s" and round(n) < 1):
                raise ValueError(f"{name} = {v:g} s must be a whole multiple of Ts_s = {self.Ts_s:g} s "
                                 f"(every part of the loop steps Ts_s)")


def default_t_end(cfg):
    """Length of the scenario: all reference steps plus one interval, or the connection plus 1500 s."""
    if cfg.scenario == "tracking":
        n = round((cfg.ref_start_bar - cfg.ref_low_bar) / cfg.ref_step_bar) + \
            round((cfg.ref_end_bar - cfg.ref_low_bar) / cfg.ref_step_bar) + 1
        return float(n * cfg.step_every_s)
    return float(cfg.conn_start_s + 2 * cfg.conn_ramp_s + cfg.conn_hold_s + 1500.0)


def reference_bar(cfg, t):
    """Set point at controller time ``t``, bar."""
    if cfg.scenario == "connection":
        return cfg.conn_ref_bar
    return tracking_reference(t, cfg.ref_start_bar, cfg.ref_low_bar, cfg.ref_end_bar, cfg.ref_step_bar,
                              cfg.step_every_s)


def main_pump_profile(cfg):
    """The main-pump schedule as a :class:`~mpdlib.studies.profiles.FlowProfile` (q_out, q_f columns unused)."""
    if cfg.scenario == "tracking":
        table = [(0.0, cfg.q_in_lpm, 0, 0), (cfg.t_end_s, cfg.q_in_lpm, 0, 0)]
    else:
        a, r, hld, q = cfg.conn_start_s, cfg.conn_ramp_s, cfg.conn_hold_s, cfg.conn_q_lpm
        table = [(0.0, q, 0, 0), (a, q, 0, 0), (a + r, 0, 0, 0), (a + r + hld, 0, 0, 0),
                 (a + 2 * r + hld, q, 0, 0), (max(cfg.t_end_s, a + 2 * r + hld + 1), q, 0, 0)]
        if a == 0.0:
            table = table[1:]
    return FlowProfile(table, units.lpm_to_m3s(pump_limit_lpm(cfg)), "ors", 1.0)


def well_spec(cfg):
    """The study's well (:mod:`mpdlib.wells`)."""
    from mpdlib.wells import load_well
    return load_well(cfg.well, cfg.well_overrides)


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
    conf = spec.wellsim_config().with_(main_pump=pumps, extraction_pump=pumps, fill_pump=pumps)
    mud = spec.mud(cfg.system)
    if cfg.mud_rho_ref_kgm3 is not None:
        mud = mud.with_(rho_ref=cfg.mud_rho_ref_kgm3)
    return WellSimPlant(cfg.system, config=conf, mud=mud, n_cells=cfg.wellsim_cells)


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


def run_control(**params):
    """Run one closed-loop study; see :class:`ControlConfig` for the parameters."""
    cfg = ControlConfig.from_params(**params)
    Ts = cfg.Ts_s
    q_max = units.lpm_to_m3s(pump_limit_lpm(cfg))
    prof = main_pump_profile(cfg)
    plant = _plant(cfg)
    q_in0 = prof.at(0.0)[0]
    plant.h0 = level_for_bhp(plant, units.bar_to_pa(reference_bar(cfg, 0.0)), q_in0)
    out0 = plant.sim.steady_state(q_in0, q_in0, 0.0, h=plant.h0)

    # the estimator runs in both cases (the controller reads it only with feedback = "estimated"): the
    # thesis's initial density and friction (tables 6.2, 6.3), and the level that makes eq. 3.3/3.6 match the
    # first p_out reading; BHP every step for measured feedback, by mud pulse for estimated feedback
    delayed = cfg.feedback == "estimated"
    est = StudyConfig(system=cfg.system, well=cfg.well, well_overrides=cfg.well_overrides, dt_s=Ts, t_end_s=Ts,
                      q_max_lpm=pump_limit_lpm(cfg),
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

    # PI on the net extraction n: SIMC tuning on the integrating level dynamics dBHP/dt = -K (n - q_in),
    # K = dp/dh / A; reverse acting (Kp < 0)
    sim = plant.sim
    dpdh = (out0["rho_a"] - (sim.config.rho_w if cfg.system == "agr" else 0.0)) * sim.config.g
    Kp, Ti = pi_tuning_integrator(-dpdh / sim.A, cfg.tau_c_s, Ts)
    n_min, n_max = net_range(cfg.system, q_max)
    pi = PIController(Kp=Kp, Ti=Ti, Ts=Ts, u_min=n_min, u_max=n_max,
                      rate_max=pump_rate(cfg), u0=q_in0, anti_windup=cfg.anti_windup)
    ff = None
    if cfg.feedforward:
        from mpdlib.analysis.frictionfit import fit_family
        from mpdlib.control.feedforward import FrictionFeedForward
        s = fit_family(cfg.system, n_cells=cfg.wellsim_cells, well=well_spec(cfg))["samples"]
        ff = FrictionFeedForward(units.lpm_to_m3s(s["q_lpm"]), units.bar_to_pa(s["friction_bar"]), prof, sim.A,
                                 dpdh, cfg.ff_lead_s)
    n_warm = int(round(cfg.warmup_s / Ts))
    ctrl = PressureControl(pi, lambda t: units.bar_to_pa(reference_bar(cfg, t)), prof, cfg.system, cfg.feedback,
                           units.bar_to_pa(cfg.sigma_bhp_bar), rng_meas, Ts, n_warm=n_warm, feedforward=ff)
    n_steps = n_warm + int(round(cfg.t_end_s / Ts)) + 1
    rec = simulate(plant, tel, fusion, ctrl, n_steps, Ts, Recorder(store_P=False))
    tab = control_table(rec, ctrl.log, n_warm)
    params = {**cfg.asdict(), "q_max_lpm": pump_limit_lpm(cfg),          # the values used, resolved from the well
              "pump_rate_lpm_per_s": pump_rate_lpm_per_s(cfg)}
    if not isinstance(params["well"], str):
        params["well"] = well_spec(cfg).name
    return ControlResult(tab, control_metrics(tab, cfg), params, well_spec(cfg).edge())


CONTROL_COLUMNS = ("t_s ref_bar bhp_true_bar bhp_meas_bar bhp_est_bar bhp_used_bar pout_true_bar h_true_m h_est_m "
                   "q_in_lpm q_out_lpm q_fill_lpm q_out_cmd_lpm q_fill_cmd_lpm u_p_lpm u_i_lpm u_ff_lpm "
                   "sat_out sat_fill ctrl_saturated").split()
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


def control_metrics(tab, cfg):
    """KPIs of the open MPD choke-control benchmark (REFERENCE §3), from the true BHP."""
    t = tab["t_s"]
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    e = tab["bhp_true_bar"] - tab["ref_bar"]
    est = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    m = {
        "max_abs_dev_bar": maxabs(e),
        "iae_bar_s": float(np.sum(np.abs(e)) * dt),
        "ise_bar2_s": float(np.sum(e ** 2) * dt),
        "time_outside_2p5_bar_s": float(np.sum(np.abs(e) > 2.5) * dt),
        "time_outside_5_bar_s": float(np.sum(np.abs(e) > 5.0) * dt),
        "travel_q_out_lpm": float(np.sum(np.abs(np.diff(tab["q_out_lpm"])))),
        "travel_q_fill_lpm": float(np.sum(np.abs(np.diff(tab["q_fill_lpm"])))),
        "time_saturated_s": float(np.sum(tab["ctrl_saturated"] > 0) * dt),
        "est_rmse_bar": float(np.sqrt(np.mean(est ** 2))),
        "est_max_bar": maxabs(est),
    }
    if cfg.scenario == "connection":
        a = cfg.conn_start_s + cfg.conn_ramp_s + cfg.conn_hold_s   # the main pump starts ramping up
        after = t >= a
        m["max_abs_dev_after_ramp_up_bar"] = maxabs(e[after])
        m["max_abs_dev_during_hold_bar"] = maxabs(e[(t >= cfg.conn_start_s) & (t < a)])
    return m
