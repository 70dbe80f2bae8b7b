"""Closed-loop runner for thesis chapter 8: PI pressure control on measured or estimated BHP.

Loop order at every 1 s step ``k``:

1. **plant**: the high-fidelity well advances to ``t_k`` with the pump commands of step ``k-1``;
2. **sensors**: p_out (every second) and BHP (continuous, or by mud pulse: every 30 s,
   30 s late, gated at low flow) are sampled;
3. **estimator**: the augmented EKF predicts with the applied flows and fuses what arrived
   (late BHP by rollback, :mod:`mpdlib.estimation.fusion`);
4. **controller**: a :class:`~mpdlib.control.pi.PIController` acts on the measured BHP
   or on the estimator's BHP;
5. **pumps**: the command is split between the pumps (ORS: extraction and fill pump)
   and sent to the plant, which saturates and rate-limits it.

Manipulated variables: AGR, the extraction pump q_out, with q_in fixed by the
scenario. ORS, the *net* extraction ``n = q_out - q_f``; split rule: for
``n >= 0`` the extraction pump runs at ``n`` and the fill pump stands still,
for ``n < 0`` the extraction pump stands still and the fill pump runs at
``-n``. One pump at a time, so the two never work against each other, and the
range of ``n`` is ``[-q_max, q_max]``.

The controller's output is the deviation of the net extraction from the main-pump
flow: ``n = q_in + q_f,ff + u``, where ``u`` is the PI output. BHP rises when ``n``
falls, so the controller is reverse acting (``Kp < 0`` in these units).

Friction feed-forward (beyond the thesis): during a connection q_in is known in
advance. The friction the main pump is about to stop supplying, ``F(q_in)``
from the high-fidelity well's friction curve (the ``friction`` chapter), must
be replaced by hydrostatic head, i.e. by level. Over the coming ``ff_lead_s``
seconds of the known q_in schedule the friction changes by
``dF = F(q_in(t + lead)) - F(q_in(t))``; the feed-forward spreads the matching
level change over that window, ``dh/dt = -dF / (dp/dh) / lead``, and adds
``-A dh/dt`` to the net extraction. The level so starts to move ``lead``
seconds before the friction is lost, at a rate the pumps can deliver.

Before ``t = 0`` the loop is open for ``warmup_s`` seconds at the initial steady
flows, so that the estimator has converged when the controller starts, as it
would have on a rig that circulates before a connection.
"""

import math
from dataclasses import asdict, dataclass, fields

import numpy as np

from mpdlib import units
from mpdlib.control.pi import PIController, pi_tuning_integrator
from mpdlib.estimation.fusion import DelayedFusion
from mpdlib.model.friction import make_friction
from mpdlib.analysis.metrics import maxabs
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import THESIS_INITIAL_ESTIMATE, WellParams, check_system
from mpdlib.studies.profiles import FlowProfile
from mpdlib.studies.estimation import StudyConfig
from mpdlib.sensors.telemetry import Telemetry
from mpdlib.validate import check_choice, check_int, check_positive, check_real, reject_unknown

SCENARIOS = ("tracking", "connection")
FEEDBACK = ("measured", "estimated")


def tracking_reference(t, start_bar, low_bar, end_bar, step_bar, every_s):
    """Set point of the tracking study: ``start`` down to ``low`` in ``-step`` steps every
    ``every_s``, then up to ``end`` in ``+step`` steps (bar)."""
    down = int(round((start_bar - low_bar) / step_bar))
    up = int(round((end_bar - low_bar) / step_bar))
    n = int(t // every_s)
    if n <= down:
        return start_bar - n * step_bar
    return low_bar + min(n - down, up) * step_bar


@dataclass
class ControlConfig:
    """Parameters of a closed-loop study (edge units), validated on construction."""

    system: str = "agr"
    scenario: str = "tracking"
    feedback: str = "measured"
    t_end_s: float = None
    seed: int = 1
    # tracking (thesis 8.1, 8.2)
    q_in_lpm: float = 1000.0
    ref_start_bar: float = 1680.0
    ref_low_bar: float = 1635.0
    ref_end_bar: float = 1670.0
    ref_step_bar: float = 5.0
    step_every_s: float = 1000.0
    # connection (thesis 8.2): q_in ramps down, holds at zero, ramps back
    conn_q_lpm: float = 500.0
    conn_start_s: float = 500.0
    conn_ramp_s: float = 60.0
    conn_hold_s: float = 1000.0
    conn_ref_bar: float = 1660.0
    feedforward: bool = False
    ff_lead_s: float = 300.0
    warmup_s: float = 600.0
    # controller
    tau_c_s: float = 300.0
    Ts_s: float = 1.0
    anti_windup: str = "clamping"
    # sensors and estimator
    bhp_interval_s: float = 30.0
    bhp_delay_s: float = 30.0
    bhp_min_flow_lpm: float = 0.0
    sigma_pout_bar: float = 0.05
    sigma_bhp_bar: float = 0.2
    # plant
    wellsim_cells: int = 100
    mud_rho_ref_kgm3: float = None
    pump_rate_lpm_per_s: float = 1000.0 / 60.0
    q_max_lpm: float = 2000.0

    def __post_init__(self):
        check_system(self.system)
        check_choice("scenario", self.scenario, SCENARIOS)
        check_choice("feedback", self.feedback, FEEDBACK)
        self.seed = check_int("seed", self.seed, lo=0)
        self.wellsim_cells = check_int("wellsim_cells", self.wellsim_cells, lo=4, hi=5000)
        check_positive("q_max_lpm", self.q_max_lpm, "l/min")
        check_real("q_in_lpm", self.q_in_lpm, lo=0.0, hi=self.q_max_lpm, unit="l/min")
        check_real("conn_q_lpm", self.conn_q_lpm, lo=0.0, hi=self.q_max_lpm, lo_open=True, unit="l/min")
        for name in ("step_every_s", "conn_ramp_s", "conn_hold_s", "tau_c_s", "Ts_s", "pump_rate_lpm_per_s",
                     "sigma_pout_bar", "sigma_bhp_bar"):
            check_positive(name, getattr(self, name))
        check_real("conn_start_s", self.conn_start_s, lo=0.0, unit="s")
        check_real("ff_lead_s", self.ff_lead_s, lo=0.0, hi=3600.0, lo_open=True, unit="s")
        check_real("warmup_s", self.warmup_s, lo=0.0, hi=1e5, unit="s")
        check_positive("ref_step_bar", self.ref_step_bar, "bar")
        check_real("ref_low_bar", self.ref_low_bar, lo=1.0, hi=min(self.ref_start_bar, self.ref_end_bar), unit="bar")
        if self.mud_rho_ref_kgm3 is not None:
            check_real("mud_rho_ref_kgm3", self.mud_rho_ref_kgm3, lo=800.0, hi=2500.0, unit="kg/m^3")
        if not isinstance(self.feedforward, bool):
            raise ValueError(f"feedforward = {self.feedforward!r} must be True or False")
        if self.feedforward and self.scenario != "connection":
            raise ValueError("feedforward = True is only defined for scenario = 'connection'")
        check_choice("anti_windup", self.anti_windup, ("back-calculation", "clamping", "none"))
        if self.t_end_s is None:
            self.t_end_s = self.default_t_end()
        check_real("t_end_s", self.t_end_s, lo=0.0, hi=1e6, lo_open=True, unit="s")
        n = self.t_end_s / self.Ts_s
        if abs(n - round(n)) > 1e-9:
            raise ValueError(f"t_end_s = {self.t_end_s:g} s must be a whole multiple of Ts_s = {self.Ts_s:g} s")

    @classmethod
    def from_params(cls, **params):
        """Build from keyword parameters; unknown names are refused."""
        reject_unknown("control parameter", params, [f.name for f in fields(cls)])
        return cls(**params)

    def default_t_end(self):
        """Length of the scenario: all reference steps plus one interval, or the connection plus 1500 s."""
        if self.scenario == "tracking":
            n = round((self.ref_start_bar - self.ref_low_bar) / self.ref_step_bar) + \
                round((self.ref_end_bar - self.ref_low_bar) / self.ref_step_bar) + 1
            return float(n * self.step_every_s)
        return float(self.conn_start_s + 2 * self.conn_ramp_s + self.conn_hold_s + 1500.0)

    def reference(self, t):
        """Set point at time ``t``, bar."""
        if self.scenario == "connection":
            return self.conn_ref_bar
        return tracking_reference(t, self.ref_start_bar, self.ref_low_bar, self.ref_end_bar,
                                  self.ref_step_bar, self.step_every_s)

    def main_pump_profile(self):
        """The main-pump schedule as a :class:`~mpdlib.studies.profiles.FlowProfile` (q_out, q_f columns unused)."""
        if self.scenario == "tracking":
            table = [(0.0, self.q_in_lpm, 0, 0), (self.t_end_s, self.q_in_lpm, 0, 0)]
        else:
            a, r, hld, q = self.conn_start_s, self.conn_ramp_s, self.conn_hold_s, self.conn_q_lpm
            table = [(0.0, q, 0, 0), (a, q, 0, 0), (a + r, 0, 0, 0), (a + r + hld, 0, 0, 0),
                     (a + 2 * r + hld, q, 0, 0), (max(self.t_end_s, a + 2 * r + hld + 1), q, 0, 0)]
            if a == 0.0:
                table = table[1:]
        return FlowProfile(table, units.lpm_to_m3s(self.q_max_lpm), "ors", 1.0)


def _plant(cfg):
    from mpdlib.plant.wellsim import WellSimConfig, get_mud
    from mpdlib.plant.wellsim.config import PumpSpec
    from mpdlib.plant.wellsim.plant import WellSimPlant
    spec = PumpSpec(q_max=units.lpm_to_m3s(cfg.q_max_lpm), rate_max=units.lpm_to_m3s(cfg.pump_rate_lpm_per_s))
    conf = WellSimConfig(main_pump=spec, extraction_pump=spec, fill_pump=spec)
    mud = get_mud(cfg.system)
    if cfg.mud_rho_ref_kgm3 is not None:
        mud = mud.with_(rho_ref=cfg.mud_rho_ref_kgm3)
    return WellSimPlant(cfg.system, config=conf, mud=mud, n_cells=cfg.wellsim_cells)


def _level_for_bhp(plant, bhp_target, q_in):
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


def _split(system, n):
    """Split the net extraction ``n`` (m^3/s) into (q_out, q_fill); see the module docstring."""
    if system == "agr":
        return n, 0.0
    return (n, 0.0) if n >= 0 else (0.0, -n)


@dataclass
class ControlResult:
    """Table (edge units), metrics and parameters of a closed-loop run."""

    table: dict
    metrics: dict
    params: dict


def run_control(**params):
    """Run one closed-loop study; see :class:`ControlConfig` for the parameters."""
    cfg = ControlConfig.from_params(**params)
    q_max = units.lpm_to_m3s(cfg.q_max_lpm)
    prof = cfg.main_pump_profile()
    plant = _plant(cfg)
    sim = plant.sim
    q_in0 = prof.at(0.0)[0]
    h0 = _level_for_bhp(plant, units.bar_to_pa(cfg.reference(0.0)), q_in0)
    out = plant.sim.steady_state(q_in0, q_in0, 0.0, h=h0)

    # estimator (runs in both cases; the controller reads it only with feedback = "estimated"):
    # the thesis's initial density and friction (tables 6.2, 6.3), and the level that makes
    # eq. 3.3/3.6 match the first p_out reading
    well = WellParams(q_max=q_max)
    model = SimplifiedModel(cfg.system, well, make_friction("linear"))
    est0 = THESIS_INITIAL_ESTIMATE[cfg.system]
    rho_w = well.rho_w if cfg.system == "agr" else 0.0
    h_est = (out["p_out"] - well.p0 - rho_w * well.g * well.h_r) / ((est0.rho_a - rho_w) * well.g)
    delayed = cfg.feedback == "estimated"
    study = StudyConfig(system=cfg.system, bhp_interval_s=cfg.bhp_interval_s if delayed else 1.0,
                        bhp_delay_s=cfg.bhp_delay_s if delayed else 0.0, bhp_min_flow_lpm=cfg.bhp_min_flow_lpm,
                        sigma_pout_bar=cfg.sigma_pout_bar, sigma_bhp_bar=cfg.sigma_bhp_bar,
                        h_est_m=float(np.clip(h_est, 1.0, well.h_r - 1.0)), q_max_lpm=cfg.q_max_lpm)
    ekf = study.estimator(model, q_in0)
    fusion = DelayedFusion(ekf, int(math.ceil(study.bhp_delay_s)) + 1, "rollback")
    seq = np.random.SeedSequence(cfg.seed).spawn(2)
    tel = Telemetry(study.sensors(), 1.0, np.random.default_rng(seq[1]))

    # controller on the net extraction n: SIMC tuning on the integrating level dynamics
    # dBHP/dt = -K (n - q_in), K = dp/dh / A; reverse acting (Kp < 0)
    dpdh = (out["rho_a"] - (sim.config.rho_w if cfg.system == "agr" else 0.0)) * sim.config.g
    K = dpdh / sim.A
    Kp, Ti = pi_tuning_integrator(-K, cfg.tau_c_s, cfg.Ts_s)
    n_min = 0.0 if cfg.system == "agr" else -q_max       # AGR: q_out only; ORS: fill pump below zero
    ctrl = PIController(Kp=Kp, Ti=Ti, Ts=cfg.Ts_s, u_min=n_min, u_max=q_max,
                        rate_max=units.lpm_to_m3s(cfg.pump_rate_lpm_per_s), u0=q_in0, anti_windup=cfg.anti_windup)

    ff_curve = None
    if cfg.feedforward:
        from mpdlib.analysis.frictionfit import fit_family
        fit = fit_family(cfg.system, n_cells=cfg.wellsim_cells)
        s = fit["samples"]
        ff_curve = (units.lpm_to_m3s(s["q_lpm"]), units.bar_to_pa(s["friction_bar"]))

    # open-loop warm-up at the initial flows: the estimator converges before the loop closes
    n_warm = int(round(cfg.warmup_s / cfg.Ts_s))
    for k in range(n_warm):
        if k > 0:
            out = plant.step(cfg.Ts_s, q_in0, q_in0, 0.0)
        u = (out["q_in"], out["q_out"], out["q_fill"])
        fusion.step(u, *tel.sample(k, out["p_out"], out["bhp"], u[0]))
    if n_warm:
        out = plant.step(cfg.Ts_s, q_in0, q_in0, 0.0)

    n_steps = int(round(cfg.t_end_s / cfg.Ts_s)) + 1
    cols = ("t_s ref_bar bhp_true_bar bhp_meas_bar bhp_est_bar bhp_used_bar pout_true_bar h_true_m h_est_m "
            "q_in_lpm q_out_lpm q_fill_lpm q_out_cmd_lpm q_fill_cmd_lpm u_p_lpm u_i_lpm u_ff_lpm "
            "sat_out sat_fill ctrl_saturated").split()
    tab = {c: np.full(n_steps, np.nan) for c in cols}
    cmd = (q_in0, q_in0, 0.0)
    rng_meas = np.random.default_rng(seq[0])
    for k in range(n_steps):
        t = k * cfg.Ts_s
        if k > 0:
            out = plant.step(cfg.Ts_s, *cmd)
        u = (out["q_in"], out["q_out"], out["q_fill"])
        z_pout, arrivals = tel.sample(n_warm + k, out["p_out"], out["bhp"], u[0])
        fusion.step(u, z_pout, arrivals)
        bhp_est = model.bhp(ekf.x_phys, u[0])
        bhp_meas = out["bhp"] + units.bar_to_pa(cfg.sigma_bhp_bar) * rng_meas.standard_normal()
        y = bhp_meas if cfg.feedback == "measured" else bhp_est
        r = units.bar_to_pa(cfg.reference(t))
        q_in_next = prof.at(t + cfg.Ts_s)[0]
        ff = 0.0
        if ff_curve is not None:
            dF = np.interp(prof.at(t + cfg.ff_lead_s)[0], *ff_curve) - np.interp(prof.at(t)[0], *ff_curve)
            ff = sim.A * dF / dpdh / cfg.ff_lead_s  # -A dh/dt with dh/dt = -dF / (dp/dh) / lead
        n_net = ctrl.step(r, y, ff=ff, u_bias=q_in_next)
        q_out_c, q_fill_c = _split(cfg.system, n_net)
        terms = ctrl.terms
        cmd = (q_in_next, q_out_c, q_fill_c)
        row = {"t_s": t, "ref_bar": units.pa_to_bar(r), "bhp_true_bar": units.pa_to_bar(out["bhp"]),
               "bhp_meas_bar": units.pa_to_bar(bhp_meas), "bhp_est_bar": units.pa_to_bar(bhp_est),
               "bhp_used_bar": units.pa_to_bar(y), "pout_true_bar": units.pa_to_bar(out["p_out"]),
               "h_true_m": out["h"], "h_est_m": ekf.x_phys[0],
               "q_in_lpm": units.m3s_to_lpm(u[0]), "q_out_lpm": units.m3s_to_lpm(u[1]),
               "q_fill_lpm": units.m3s_to_lpm(u[2]), "q_out_cmd_lpm": units.m3s_to_lpm(q_out_c),
               "q_fill_cmd_lpm": units.m3s_to_lpm(q_fill_c), "u_p_lpm": units.m3s_to_lpm(terms.p),
               "u_i_lpm": units.m3s_to_lpm(terms.i), "u_ff_lpm": units.m3s_to_lpm(ff),
               "sat_out": float(out["sat_out"]), "sat_fill": float(out["sat_fill"]),
               "ctrl_saturated": float(terms.saturated)}
        for c, v in row.items():
            tab[c][k] = v
    return ControlResult(tab, control_metrics(tab, cfg), asdict(cfg))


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
