"""Estimation studies (thesis chapters 6 and 7): the parameters, and the preset that runs one.

:class:`StudyConfig` is the schema of an estimation study: every parameter's
name, default, edge unit and allowed range, in one place (the chapters'
``parameters`` cells are generated from it). :func:`run_study` builds the
study's components (:mod:`mpdlib.studies.build`), runs them through the one
simulation loop (:func:`mpdlib.studies.loop.simulate`: plant -> sensors ->
estimator, the pumps following the flow profile) and returns a
:class:`StudyResult`: the tidy table of :mod:`mpdlib.studies.columns` and the
metrics of :func:`mpdlib.analysis.metrics.estimation_metrics`.
:func:`save_result` writes ``<id>.results.csv`` and ``<id>.metrics.json``.
"""

import os
from dataclasses import asdict, dataclass

import numpy as np

from mpdlib import units
from mpdlib.analysis.metrics import (consistency_metrics, estimation_metrics, fault_metrics, guard_metrics,
                                     normalised_errors, normalised_innovations)
from mpdlib.estimation.fusion import FUSION_MODES
from mpdlib.params import SYSTEMS
from mpdlib.registry import DESIGN_MODELS, ESTIMATORS, FRICTION_MODELS, PLANTS
from mpdlib.report.metricsjson import atomic_open, write_metrics
from mpdlib.sensors.faults import FAULT_KINDS, check_faults
from mpdlib.sensors.telemetry import SensorConfig, Telemetry
from mpdlib.studies import build
from mpdlib.studies.columns import estimation_table
from mpdlib.studies.loop import Recorder, simulate
from mpdlib.studies.profiles import PROFILE_NAMES
from mpdlib.studies.schema import Schema, param
from mpdlib.studies.tuning import TUNINGS, noise as tuning_noise, resolve as resolve_tuning

_DESIGN = {"plant": ("design",)}
GUARD_MODES = ("auto", "on", "off")
_GUARDED = {"guard": ("auto", "on")}
_WHY_GUARD = "the live data go to the filter unchecked"
GUARD_PARAMS = ("gate_nis", "gate_run_pout", "gate_run_bhp", "stuck_window_s")
"""The parameters only a guarded run uses."""
_WHY_DESIGN = "the high-fidelity well's density and friction come from its mud, and it has no flow disturbance"


@dataclass(frozen=True)
class StudyConfig(Schema):
    """Every parameter of an estimation study, in edge units, validated on construction.

    ``None`` for an initial estimate or truth value means the well's
    (:mod:`mpdlib.wells`): for the thesis's well the tables 6.2/6.3 and our
    reconstructed truth, for any other well values derived from it
    (:mod:`mpdlib.wells.derive`).
    """

    KIND = "study"

    system: str = param("agr", "agr: seawater above the mud; ors: air above the mud and a fill pump", choices=SYSTEMS)
    plant: str = param("design", "design: the thesis's model (ch. 6); wellsim: the high-fidelity well (ch. 7)",
                       choices=tuple(PLANTS))
    well: str = param("thesis", "the well: a shipped name (mpdlib/wells) or a path to a well file", kind="any")
    well_overrides: dict = param({}, "fields of the well file changed for this study (make chapter: P entries well.<field>)",
                                 kind="any")
    t_end_s: float = param(3000.0, "length of the run", "s", lo=0.0, hi=1e6, lo_open=True)
    dt_s: float = param(1.0, "grid step of plant, sensors and filter", "s", lo=0.0, hi=60.0, lo_open=True)
    seed: int = param(1, "seed of the plant and sensor noise", lo=0)
    # telemetry (thesis 6.4, 7.2)
    bhp_interval_s: float = param(1.0, "BHP sampling interval (1 s with 0 s delay: continuous)", "s",
                                  lo=0.0, hi=3600.0, lo_open=True)
    bhp_delay_s: float = param(0.0, "BHP delay (mud pulse)", "s", lo=0.0, hi=3600.0)
    bhp_min_flow_lpm: float = param(0.0, "no mud-pulse BHP below this main-pump flow", "l/min", lo=0.0)
    pout_outages_s: list = param([], "windows [[t0, t1], ...] without p_out", "s", kind="windows")
    bhp_outages_s: list = param([], "windows [[t0, t1], ...] without BHP", "s", kind="windows")
    sigma_pout_bar: float = param(0.05, "p_out noise std", "bar", lo=0.0, lo_open=True)
    sigma_bhp_bar: float = param(0.2, "BHP noise std", "bar", lo=0.0, lo_open=True)
    fusion: str = param("rollback", "how late BHP is fused", choices=FUSION_MODES)
    # flows
    flow_profile: str = param("nominal", "reconstructed pump profile (mpdlib.studies.profiles)", choices=PROFILE_NAMES)
    flow_scale: float = param(1.0, "multiplies every flow (6.2: unphysically high flow)", lo=0.0, lo_open=True)
    q_max_lpm: float = param(None, "pump limit of every pump (None: the well's; table 6.1: 2000)", "l/min", lo=0.0,
                             lo_open=True, kind="float")
    # estimator
    estimator_kind: str = param("ekf", "ekf | ukf | switched (one EKF per band of q_in, 7.3)", choices=tuple(ESTIMATORS))
    design_model: str = param("incompressible", "the filter's model: eqs 3.2-3.7 or mpdlib.model.compressible",
                              choices=tuple(DESIGN_MODELS))
    model_beta_pa: float = param(None, "compressible model: bulk modulus (None: the mud's)", "Pa", lo=1e8,
                                 kind="float", used_if={"design_model": ("compressible",)})
    model_alpha_per_k: float = param(None, "compressible model: thermal expansion (None: the mud's)", "1/K",
                                     lo=0.0, hi=5e-3, kind="float", used_if={"design_model": ("compressible",)})
    model_tau_s: float = param(None, "compressible model: bit-flow lag (None: from beta)", "s", lo=0.0,
                               lo_open=True, kind="float", used_if={"design_model": ("compressible",)})
    switch_edges_lpm: list = param([400.0, 1100.0], "switched bank: band edges of q_in", "l/min", lo=0.0,
                                   lo_open=True, kind="floats", used_if={"estimator_kind": ("switched",)})
    friction: str = param("linear", "friction model of the filter (chapter 4)", choices=tuple(FRICTION_MODELS))
    friction_init: str = param("table", "table: the well's initial F_a (thesis: tables 6.2/6.3); fit: the fit to the well",
                               choices=("table", "fit"))
    pwl_breakpoints_lpm: list = param(None, "breakpoints of the piecewise friction", "l/min", lo=0.0,
                                      kind="floats", used_if={"friction": ("piecewise",)})
    scaled: bool = param(True, "run the filter on the scaled state")
    h_est_m: float = param(None, "initial level estimate (None: the well's; thesis: tables 6.2/6.3)", "m", lo=0.0, lo_open=True,
                           kind="float")
    rho_est_kgm3: float = param(None, "initial density estimate (None: the well's; thesis: tables 6.2/6.3)", "kg/m^3", lo=0.0,
                                lo_open=True, kind="float")
    fa_est: float = param(None, "initial linear friction factor (None: the well's; thesis: tables 6.2/6.3)", "Pa/(m^3/s)", lo=0.0,
                          kind="float")
    h_std_m: float = param(20.0, "initial std of the level", "m", lo=0.0, lo_open=True)
    rho_std_kgm3: float = param(30.0, "initial std of the density", "kg/m^3", lo=0.0, lo_open=True)
    fric_std_rel: float = param(0.5, "initial std of the friction, relative; 0 keeps it fixed", lo=0.0)
    q_h_m: float = param(2e-4, "random walk of the level", "m/sqrt(s)", lo=0.0, lo_open=True)
    q_rho_kgm3: float = param(1e-3, "random walk of the density", "kg/m^3/sqrt(s)", lo=0.0, lo_open=True)
    q_fric_bar: float = param(1e-3, "random walk of the friction at 1000 l/min", "bar/sqrt(s)", lo=0.0,
                              lo_open=True)
    tuning: str = param("auto", "thesis: chapter 5's filter; bias / flow_bias: with a BHP model-error state, "
                        "identified from rig data (mpdlib.studies.tuning); auto: thesis on the design plant, "
                        "flow_bias on the high-fidelity well", choices=TUNINGS)
    bias_rw_bar: float = param(None, "model-error state: random walk (None: identified)", "bar/sqrt(s)", lo=0.0,
                               hi=10.0, lo_open=True, kind="float", used_if={"tuning": ("auto", "bias", "flow_bias")})
    bias_flow_bar: float = param(None, "model-error state: its Brownian part, change per sqrt(1000 l/min) of "
                                 "flow change (None: identified)", "bar", lo=0.0, hi=100.0, kind="float",
                                 used_if={"tuning": ("auto", "flow_bias")})
    bias_sigma_bar: float = param(None, "model-error state: its std across flows (None: identified)", "bar",
                                  lo=0.0, hi=100.0, kind="float", used_if={"tuning": ("auto", "flow_bias")})
    bias_qcorr_lpm: float = param(None, "model-error state: its correlation length in the flow (None: identified)",
                                  "l/min", lo=0.0, hi=1e5, lo_open=True, kind="float",
                                  used_if={"tuning": ("auto", "flow_bias")})
    bias_rw_low_bar: float = param(None, "model-error state: extra random walk below 400 l/min (None: identified)",
                                   "bar/sqrt(s)", lo=0.0, hi=10.0, kind="float",
                                   used_if={"tuning": ("auto", "flow_bias")})
    bias_std_bar: float = param(1.0, "model-error state: initial std", "bar", lo=0.0, hi=100.0, lo_open=True,
                                used_if={"tuning": ("auto", "bias", "flow_bias")})
    # design plant (truth)
    h_true_m: float = param(None, "true initial level (None: the well's mud level)", "m", lo=0.0, lo_open=True,
                            kind="float")
    rho_true_kgm3: float = param(None, "true density of the design plant (None: the well's)", "kg/m^3",
                                 lo=0.0, lo_open=True, kind="float", used_if=_DESIGN, why=_WHY_DESIGN)
    fa_true: float = param(None, "true friction factor of the design plant (None: the well's)", "Pa/(m^3/s)",
                           lo=0.0, kind="float", used_if=_DESIGN, why=_WHY_DESIGN)
    plant_sigma_q_lpm: float = param(5.0, "design plant: flow disturbance on the level", "l/min", lo=0.0,
                                     used_if=_DESIGN, why=_WHY_DESIGN)
    plant_sigma_rho_kgm3: float = param(0.0, "design plant: density random walk", "kg/m^3/sqrt(s)", lo=0.0,
                                        used_if=_DESIGN, why=_WHY_DESIGN)
    # live data: validation, innovation gate, health flags (mpdlib.estimation.guard); injected faults
    guard: str = param("auto", "validate, gate and flag the live data before fusion (mpdlib.estimation.guard); "
                       "auto: on in a single run, off in a batch (run_batch)", choices=GUARD_MODES)
    gate_nis: float = param(16.0, "innovation gate: a p_out or BHP row with NIS above this is not fused (16: 4 sigma)",
                            lo=1.0, used_if=_GUARDED, why=_WHY_GUARD)
    gate_run_pout: int = param(5, "consecutive refused p_out samples after which one is fused with inflated "
                               "covariance (a real change is tracked)", lo=1, hi=10000, used_if=_GUARDED, why=_WHY_GUARD)
    gate_run_bhp: int = param(2, "the same for BHP samples", lo=1, hi=10000, used_if=_GUARDED, why=_WHY_GUARD)
    stuck_window_s: float = param(20.0, "p_out flagged stuck when flat over this window", "s", lo=0.0, hi=3600.0,
                                  lo_open=True, used_if=_GUARDED, why=_WHY_GUARD)
    faults: list = param([], "faults injected between plant and estimator (mpdlib.sensors.faults): "
                         "[[kind, t0_s, t1_s(, sensor)], ...], kind one of " + ", ".join(FAULT_KINDS), kind="any")
    # high-fidelity plant
    wellsim_cells: int = param(100, "control volumes of the high-fidelity well", lo=4, hi=5000,
                               used_if={"plant": ("wellsim",)}, why="the design plant has no grid")

    def check(self):
        """Rules between parameters, and the well must be one well that has this system."""
        if not isinstance(self.well_overrides, dict):
            raise ValueError(f"well_overrides = {self.well_overrides!r} must be a mapping of well-file field -> value")
        if self.design_model == "compressible" and self.estimator_kind == "switched":
            raise ValueError("design_model = 'compressible' is not combined with estimator_kind = 'switched'; "
                             "allowed: estimator_kind = 'ekf' or 'ukf'")
        if self.estimator_kind == "switched":
            if self.friction != "linear":
                raise ValueError(f"friction = {self.friction!r}: the switched bank uses linear friction per band; "
                                 f"allowed value 'linear'")
            e = self.switch_edges_lpm
            q_max = units.m3s_to_lpm(build.well(self).q_max)
            if not e or any(b <= a for a, b in zip(e[:-1], e[1:])) or max(e) > q_max:
                raise ValueError(f"switch_edges_lpm = {e!r} must be a non-empty, strictly increasing list of flows "
                                 f"in (0, q_max = {q_max:g}] l/min")
        if self.friction == "piecewise" and self.pwl_breakpoints_lpm is None:
            raise ValueError("pwl_breakpoints_lpm = None: friction = 'piecewise' needs at least two "
                             "breakpoints in l/min, e.g. [0, 500, 1000, 1500]")
        if self.friction != "piecewise" and self.pwl_breakpoints_lpm is not None:
            raise ValueError(f"pwl_breakpoints_lpm = {self.pwl_breakpoints_lpm!r} is only used by "
                             f"friction = 'piecewise', not {self.friction!r}")
        n = self.t_end_s / self.dt_s
        if abs(n - round(n)) > 1e-9:
            raise ValueError(f"t_end_s = {self.t_end_s:g} s must be a whole multiple of dt_s = {self.dt_s:g} s")
        for name in ("pout_outages_s", "bhp_outages_s"):       # an outage must fall inside the run
            for t0, t1 in getattr(self, name):
                if not 0.0 <= t0 < t1 <= self.t_end_s:
                    raise ValueError(f"{name} window [{t0:g}, {t1:g}] s is out of range; allowed: 0 <= t0 < t1 <= "
                                     f"t_end_s = {self.t_end_s:g} s (an outage inside the run)")
        check_faults("faults", self.faults, self.t_end_s)
        w = self.stuck_window_s / self.dt_s
        if abs(w - round(w)) > 1e-9 or round(w) < 3:
            raise ValueError(f"stuck_window_s = {self.stuck_window_s:g} s must be a whole multiple (>= 3) of "
                             f"dt_s = {self.dt_s:g} s (the p_out samples of the flat-line test)")
        spec = build.well_spec(self)          # refuses a bad well before any run
        spec.check_system(self.system)
        h_r = spec.pump_depth_m
        for name in ("h_est_m", "h_true_m"):
            v = getattr(self, name)
            if v is not None and not 0.0 < v < h_r:
                raise ValueError(f"{name} = {v:g} m is out of range; allowed range (0, {h_r:g}) m "
                                 f"(mud level above the pump, inside (0, h_r))")
        build.friction_model(self)
        # interval and delay must be whole multiples of the grid step
        Telemetry(SensorConfig(bhp_interval_s=self.bhp_interval_s, bhp_delay_s=self.bhp_delay_s,
                               pout_interval_s=self.dt_s), self.dt_s, None)


@dataclass
class StudyResult:
    """A run's tidy table (dict of equal-length arrays, edge units), metrics, parameters and resolved well."""

    table: dict
    metrics: dict
    params: dict
    well: dict = None


def run_study(*, cache=None, **params):
    """Run one estimation study; see :class:`StudyConfig` for the parameters.

    ``cache`` (a dict, optional) records the high-fidelity well of a configuration
    once and replays it for later runs that differ only in seed or estimator
    (:mod:`mpdlib.plant.cache`); the design plant, whose flow noise depends on the
    seed, is never cached.
    """
    cfg = StudyConfig.from_params(**params)
    s = build.build_study(cfg, cache=cache)
    rec = simulate(s.plant, s.sensors, s.fusion, s.controller, s.n_steps, cfg.dt_s, Recorder())
    tab = estimation_table(rec, s.model, s.simple, cfg.dt_s)
    summary = s.filter.summary()
    for i, fa in enumerate(summary.get("fa_bands_final", ())):
        tab[f"fa_band{i}_est"] = np.full(s.n_steps, fa)   # final value of each band's factor
    windows = [("pout", *w) for w in cfg.pout_outages_s] + [("bhp", *w) for w in cfg.bhp_outages_s]
    metrics = estimation_metrics(tab, windows=windows)
    metrics.update(run_consistency(rec, tab))
    noise = tuning_noise(cfg)
    metrics["tuning"] = resolve_tuning(cfg)
    metrics["tuning_noise"] = None if noise is None else asdict(noise)
    metrics["n_rollbacks"] = int(s.fusion.rollbacks)
    metrics["n_bhp_arrivals"] = int(np.isfinite(tab["bhp_meas_bar"]).sum())
    metrics.update(summary)
    metrics["guarded"] = s.fusion.guard is not None
    if s.fusion.guard is not None:
        metrics.update(s.fusion.guard.summary())
        metrics.update(guard_metrics(tab))
    if cfg.faults:
        metrics["faults"] = fault_metrics(tab, [f.edge() for f in check_faults("faults", cfg.faults)])
        metrics["first_flag_s"] = {f"{m['kind']}_{m['sensor']}": m["first_flag_s"] for m in metrics["faults"]}
    spec = build.well_spec(cfg)
    params = {**cfg.asdict(), "q_max_lpm": spec.pump_q_max_lpm if cfg.q_max_lpm is None else cfg.q_max_lpm}
    if not isinstance(params["well"], str):     # a WellSpec given in Python: the parameters name it
        params["well"] = spec.name
    return StudyResult(tab, metrics, params, spec.edge())


def run_consistency(rec, tab, after_s=300.0):
    """Time-averaged NEES over (h, rho_a) and NIS of a single run (:func:`~mpdlib.analysis.metrics.consistency_metrics`).

    The NEES uses the level and density errors of the table against the
    recorded covariance of those two states (for the compressible design model
    the density's variance is that of its pit density), the NIS the innovation
    of each step's update (after a rollback, that of its last re-run).
    """
    X, P = rec.states()
    err = np.column_stack([tab["h_est_m"] - tab["h_true_m"], tab["rho_est_kgm3"] - tab["rho_true_kgm3"]])
    nees = normalised_errors(err, P[:, :2, :2])
    y, S = rec.innovations()
    nis, dim = normalised_innovations(y, S)
    return consistency_metrics(tab["t_s"], nees, 2, nis, dim, after_s, nis_bhp=y[:, 1] ** 2 / S[:, 1, 1])


def save_result(result, out_dir, chapter_id, extra_metrics=None):
    """Write ``<chapter_id>.results.csv`` and ``<chapter_id>.metrics.json`` into ``out_dir``.

    Returns the two paths. ``extra_metrics`` (a dict) is merged into the JSON. Each file is written
    all or nothing (:func:`mpdlib.report.metricsjson.atomic_open`): a failure mid-way leaves the previous one.
    """
    os.makedirs(out_dir, exist_ok=True)
    csv_path = os.path.join(out_dir, f"{chapter_id}.results.csv")
    cols = list(result.table)
    data = np.column_stack([result.table[c] for c in cols])
    with atomic_open(csv_path) as fh:
        np.savetxt(fh, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
    json_path = write_metrics(out_dir, chapter_id, result.params, {**result.metrics, **(extra_metrics or {})},
                              well=result.well)
    return csv_path, json_path
