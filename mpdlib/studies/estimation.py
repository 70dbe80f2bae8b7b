"""Study runner: plant -> sensors -> estimator on a fixed 1 s grid.

:func:`run_study` takes the notebook parameters (edge units: bar, l/min, s),
validates them (:class:`StudyConfig`), runs the loop and returns a
:class:`StudyResult` holding a tidy table of time series (edge units, one
column per quantity, unit in the column name) and a dict of metrics.
:func:`save_result` writes ``<id>.results.csv`` and ``<id>.metrics.json``.

Loop order at step ``k`` (``t_k = k dt``), with ``u_k`` the flows held over
``(t_{k-1}, t_k]``, taken from the profile at ``t_{k-1}`` (zero-order hold):

1. the plant advances to ``t_k`` under ``u_k`` (``reset`` at ``k = 0``);
2. the sensors sample the true pressures at ``t_k`` and deliver what arrives;
3. the estimator predicts to ``t_k`` with the flows the pumps delivered (the
   plant's applied rates: equal to ``u_k`` for the design plant, saturated and
   rate-limited for the high-fidelity well) and fuses p_out and every BHP sample
   that arrived (rolled back to its stamp when late).
"""

import json
import math
import os
from dataclasses import asdict, dataclass, field, fields

import numpy as np

from mpdlib import units
from mpdlib.estimation.fusion import FUSION_MODES, DelayedFusion
from mpdlib.estimation.ekf import AugmentedEKF
from mpdlib.model.friction import FRICTION_MODELS, Q_REF, make_friction
from mpdlib.analysis.metrics import estimation_metrics
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import RECONSTRUCTED_TRUTH, THESIS_INITIAL_ESTIMATE, MudState, WellParams, check_system
from mpdlib.plant.design import DesignPlant
from mpdlib.studies.profiles import PROFILE_NAMES, make_profile
from mpdlib.sensors.telemetry import SensorConfig, Telemetry, check_windows
from mpdlib.estimation.switched import SwitchedEKF
from mpdlib.validate import check_choice, check_int, check_positive, check_real, reject_unknown

PLANTS = ("design", "wellsim")
ESTIMATORS = ("ekf", "switched", "ukf")
DESIGN_MODELS = ("incompressible", "compressible")


@dataclass
class StudyConfig:
    """Every parameter of an estimation study, in edge units, validated on construction.

    ``None`` for an initial estimate or truth value means the thesis's table value
    (initial estimate, tables 6.2/6.3) or our reconstruction (truth,
    :data:`mpdlib.params.RECONSTRUCTED_TRUTH`).
    """

    system: str = "agr"
    plant: str = "design"
    t_end_s: float = 3000.0
    dt_s: float = 1.0
    seed: int = 1
    # telemetry (thesis 6.4, 7.2)
    bhp_interval_s: float = 1.0
    bhp_delay_s: float = 0.0
    bhp_min_flow_lpm: float = 0.0
    pout_outages_s: list = field(default_factory=list)
    bhp_outages_s: list = field(default_factory=list)
    sigma_pout_bar: float = 0.05
    sigma_bhp_bar: float = 0.2
    fusion: str = "rollback"
    # flows
    flow_profile: str = "nominal"
    flow_scale: float = 1.0
    q_max_lpm: float = 2000.0
    # estimator
    estimator_kind: str = "ekf"
    design_model: str = "incompressible"
    model_beta_pa: float = None
    model_alpha_per_k: float = None
    model_tau_s: float = None
    switch_edges_lpm: list = field(default_factory=lambda: [400.0, 1100.0])
    friction: str = "linear"
    friction_init: str = "table"
    pwl_breakpoints_lpm: list = None
    scaled: bool = True
    h_est_m: float = None
    rho_est_kgm3: float = None
    fa_est: float = None
    h_std_m: float = 20.0
    rho_std_kgm3: float = 30.0
    fric_std_rel: float = 0.5
    q_h_m: float = 2e-4
    q_rho_kgm3: float = 1e-3
    q_fric_bar: float = 1e-3
    # design plant (truth)
    h_true_m: float = None
    rho_true_kgm3: float = None
    fa_true: float = None
    plant_sigma_q_lpm: float = 5.0
    plant_sigma_rho_kgm3: float = 0.0
    # high-fidelity plant
    wellsim_cells: int = 100

    def __post_init__(self):
        check_system(self.system)
        check_choice("plant", self.plant, PLANTS)
        check_real("t_end_s", self.t_end_s, lo=0.0, hi=1e6, lo_open=True, unit="s")
        check_real("dt_s", self.dt_s, lo=0.0, hi=60.0, lo_open=True, unit="s")
        self.seed = check_int("seed", self.seed, lo=0)
        self.wellsim_cells = check_int("wellsim_cells", self.wellsim_cells, lo=4, hi=5000)
        check_real("bhp_min_flow_lpm", self.bhp_min_flow_lpm, lo=0.0, unit="l/min")
        check_positive("sigma_pout_bar", self.sigma_pout_bar, "bar")
        check_positive("sigma_bhp_bar", self.sigma_bhp_bar, "bar")
        check_choice("fusion", self.fusion, FUSION_MODES)
        check_choice("flow_profile", self.flow_profile, PROFILE_NAMES)
        check_positive("q_max_lpm", self.q_max_lpm, "l/min")
        check_choice("friction", self.friction, FRICTION_MODELS)
        check_choice("estimator_kind", self.estimator_kind, ESTIMATORS)
        check_choice("friction_init", self.friction_init, ("table", "fit"))
        check_choice("design_model", self.design_model, DESIGN_MODELS)
        if self.design_model == "compressible" and self.estimator_kind == "switched":
            raise ValueError("design_model = 'compressible' is not combined with estimator_kind = 'switched'; "
                             "allowed: estimator_kind = 'ekf'")
        if self.model_beta_pa is not None:
            check_real("model_beta_pa", self.model_beta_pa, lo=1e8, unit="Pa")
        if self.model_alpha_per_k is not None:
            check_real("model_alpha_per_k", self.model_alpha_per_k, lo=0.0, hi=5e-3, unit="1/K")
        if self.model_tau_s is not None:
            check_real("model_tau_s", self.model_tau_s, lo=0.0, lo_open=True, unit="s")
        if self.estimator_kind == "switched":
            if self.friction != "linear":
                raise ValueError(f"friction = {self.friction!r}: the switched bank uses linear friction per band; "
                                 f"allowed value 'linear'")
            edges = [check_real(f"switch_edges_lpm[{i}]", e, lo=0.0, hi=self.q_max_lpm, lo_open=True, unit="l/min")
                     for i, e in enumerate(self.switch_edges_lpm)]
            if not edges or any(b <= a for a, b in zip(edges[:-1], edges[1:])):
                raise ValueError(f"switch_edges_lpm = {self.switch_edges_lpm!r} must be a non-empty, strictly "
                                 f"increasing list of flows in (0, q_max_lpm] l/min")
        if not isinstance(self.scaled, bool):
            raise ValueError(f"scaled = {self.scaled!r} must be True or False")
        for name in ("h_std_m", "rho_std_kgm3", "q_h_m", "q_rho_kgm3", "q_fric_bar"):
            check_positive(name, getattr(self, name))
        check_real("fric_std_rel", self.fric_std_rel, lo=0.0, unit="(0 keeps the friction fixed)")
        check_real("plant_sigma_q_lpm", self.plant_sigma_q_lpm, lo=0.0, unit="l/min")
        check_real("plant_sigma_rho_kgm3", self.plant_sigma_rho_kgm3, lo=0.0, unit="kg/m^3/sqrt(s)")
        check_real("bhp_delay_s", self.bhp_delay_s, lo=0.0, hi=3600.0, unit="s")
        check_real("bhp_interval_s", self.bhp_interval_s, lo=0.0, hi=3600.0, lo_open=True, unit="s")
        n = self.t_end_s / self.dt_s
        if abs(n - round(n)) > 1e-9:
            raise ValueError(f"t_end_s = {self.t_end_s:g} s must be a whole multiple of dt_s = {self.dt_s:g} s")
        self.pout_outages_s = [list(w) for w in check_windows("pout_outages_s", self.pout_outages_s)]
        self.bhp_outages_s = [list(w) for w in check_windows("bhp_outages_s", self.bhp_outages_s)]
        if self.friction == "piecewise" and self.pwl_breakpoints_lpm is None:
            raise ValueError("pwl_breakpoints_lpm = None: friction = 'piecewise' needs at least two "
                             "breakpoints in l/min, e.g. [0, 500, 1000, 1500]")
        if self.friction != "piecewise" and self.pwl_breakpoints_lpm is not None:
            raise ValueError(f"pwl_breakpoints_lpm = {self.pwl_breakpoints_lpm!r} is only used by "
                             f"friction = 'piecewise', not {self.friction!r}")
        self.friction_model()
        h_r = self.well().h_r
        for name in ("h_est_m", "h_true_m"):
            if getattr(self, name) is not None:
                check_real(name, getattr(self, name), lo=0.0, hi=h_r, lo_open=True, hi_open=True,
                           unit="m (mud level above the pump, inside (0, h_r))")
        for name in ("rho_est_kgm3", "rho_true_kgm3"):
            if getattr(self, name) is not None:
                check_positive(name, getattr(self, name), "kg/m^3")
        for name in ("fa_est", "fa_true"):
            if getattr(self, name) is not None:
                check_real(name, getattr(self, name), lo=0.0, unit="Pa/(m^3/s)")
        Telemetry(self.sensors(), self.dt_s, None)  # interval and delay must be multiples of dt

    @classmethod
    def from_params(cls, **params):
        """Build from keyword parameters; unknown names are refused."""
        reject_unknown("study parameter", params, [f.name for f in fields(cls)])
        return cls(**params)

    # --- pieces --------------------------------------------------------
    def well(self):
        """Well constants (table 6.1) with this study's pump limit."""
        return WellParams.from_edge(q_max_lpm=self.q_max_lpm)

    def initial_estimate(self):
        """Initial estimate (tables 6.2/6.3 unless overridden)."""
        d = THESIS_INITIAL_ESTIMATE[self.system]
        return MudState(h=d.h if self.h_est_m is None else self.h_est_m,
                        rho_a=d.rho_a if self.rho_est_kgm3 is None else self.rho_est_kgm3,
                        F_a=d.F_a if self.fa_est is None else self.fa_est)

    def truth(self):
        """True initial state of the design plant."""
        d = RECONSTRUCTED_TRUTH[self.system]
        return MudState(h=d.h if self.h_true_m is None else self.h_true_m,
                        rho_a=d.rho_a if self.rho_true_kgm3 is None else self.rho_true_kgm3,
                        F_a=d.F_a if self.fa_true is None else self.fa_true)

    def friction_model(self):
        """The estimator's friction model."""
        bp = None if self.pwl_breakpoints_lpm is None else units.lpm_to_m3s(np.asarray(self.pwl_breakpoints_lpm, float))
        return make_friction(self.friction, bp)

    def sensors(self):
        """Sensor configuration in SI."""
        return SensorConfig(
            sigma_pout=units.bar_to_pa(self.sigma_pout_bar), sigma_bhp=units.bar_to_pa(self.sigma_bhp_bar),
            pout_interval_s=self.dt_s, bhp_interval_s=self.bhp_interval_s, bhp_delay_s=self.bhp_delay_s,
            bhp_min_flow=units.lpm_to_m3s(self.bhp_min_flow_lpm),
            pout_outages=tuple(map(tuple, self.pout_outages_s)), bhp_outages=tuple(map(tuple, self.bhp_outages_s)))

    def _fit(self):
        """The friction fits of the high-fidelity well (the ``friction`` chapter's numbers)."""
        from mpdlib.analysis.frictionfit import DEFAULT_BREAKPOINTS_LPM, fit_family
        bp = DEFAULT_BREAKPOINTS_LPM if self.pwl_breakpoints_lpm is None else self.pwl_breakpoints_lpm
        return fit_family(self.system, breakpoints_lpm=bp)

    def design(self, well):
        """The estimator's design model: eqs 3.2-3.7, or :class:`~mpdlib.model.compressible.CompressibleModel`.

        The compressible model's bulk modulus and thermal expansion default to the
        high-fidelity mud's (known from the mud's lab data), or to 2 GPa and no
        temperature effect against the design plant.
        """
        fr = self.friction_model()
        if self.design_model == "incompressible":
            return SimplifiedModel(self.system, well, fr)
        from mpdlib.model.compressible import DEFAULT_BETA, CompressibleModel
        beta, alpha = DEFAULT_BETA, 0.0
        if self.plant == "wellsim":
            from mpdlib.plant.wellsim import get_mud
            mud = get_mud(self.system)
            beta, alpha = mud.beta, mud.alpha
        beta = beta if self.model_beta_pa is None else self.model_beta_pa
        alpha = alpha if self.model_alpha_per_k is None else self.model_alpha_per_k
        return CompressibleModel(self.system, well, fr, beta=beta, tau=self.model_tau_s, alpha=alpha)

    def _ekf(self, model, theta0, fric_bar, q0):
        """One augmented EKF; friction std and noise are in bar at Q_REF (0 = a known, fixed friction)."""
        fr = model.friction
        est = self.initial_estimate().check_against(model.well)
        fixed = self.fric_std_rel == 0.0
        x0 = np.r_[est.h, est.rho_a, theta0]
        P0_std = np.r_[self.h_std_m, self.rho_std_kgm3, self.fric_std_rel * fric_bar * fr.scale]
        q_std = np.r_[self.q_h_m, self.q_rho_kgm3, (0.0 if fixed else self.q_fric_bar) * fr.scale]
        if hasattr(model, "i_qbit"):  # compressible: rho_a is the pit density, plus the bit-flow state
            from mpdlib.model.compressible import Q_BIT_NOISE, Q_BIT_STD
            x0 = model.x0(est.h, model.reference_density(est.h, est.rho_a), theta0, q0)
            P0_std, q_std = model.extend(P0_std, Q_BIT_STD), model.extend(q_std, Q_BIT_NOISE)
        sc = self.sensors()
        cls = AugmentedEKF
        if self.estimator_kind == "ukf":
            from mpdlib.estimation.ukf import AugmentedUKF as cls
        return cls(model, x0, P0_std, q_std, sc.sigma_pout, sc.sigma_bhp, dt=self.dt_s, scaled=self.scaled)

    def estimator(self, model, q0):
        """The estimator of this study, started at main-pump flow ``q0`` (m^3/s).

        ``estimator = "ekf"``: one augmented EKF (chapter 5). ``"switched"``: a
        :class:`~mpdlib.estimation.switched.SwitchedEKF` of linear-friction filters, one per
        band between ``switch_edges_lpm``. ``friction_init = "table"`` starts the
        friction from the thesis's F_a (tables 6.2/6.3); ``"fit"`` from the fit
        of this friction model to the high-fidelity well's friction curve.
        """
        est = self.initial_estimate()
        fric_bar = units.pa_to_bar(est.F_a * Q_REF)  # the friction's size at Q_REF, for its std
        if self.estimator_kind == "switched":
            edges = units.lpm_to_m3s(np.asarray(self.switch_edges_lpm, float))
            filters = []
            fit = self._fit()["samples"] if self.friction_init == "fit" else None
            for lo, hi in zip(np.r_[0.0, edges], np.r_[edges, np.inf]):
                if fit is None:
                    fa = est.F_a
                else:  # the effective linear friction at the band's middle flow
                    qm = units.m3s_to_lpm(0.5 * (lo + min(hi, 2 * lo if np.isinf(hi) else hi)))
                    fa = units.bar_to_pa(np.interp(qm, fit["q_lpm"], fit["friction_bar"])) / units.lpm_to_m3s(qm)
                filters.append(self._ekf(model, np.array([fa]), fric_bar, q0))
            return SwitchedEKF(filters, edges, q0)
        if self.friction_init == "fit":
            theta0 = np.asarray(self._fit()["fits"][self.friction]["theta"])
        else:
            theta0 = model.friction.from_linear(est.F_a)
        return self._ekf(model, theta0, fric_bar, q0)


@dataclass
class StudyResult:
    """A run's tidy table (dict of equal-length arrays, edge units), metrics and parameters."""

    table: dict
    metrics: dict
    params: dict


def _plant(cfg, well, rng):
    if cfg.plant == "wellsim":
        from mpdlib.plant.wellsim.plant import WellSimPlant
        return WellSimPlant(cfg.system, n_cells=cfg.wellsim_cells, h0=cfg.truth().h)
    return DesignPlant(cfg.system, well, cfg.truth(), rng,
                       sigma_q=units.lpm_to_m3s(cfg.plant_sigma_q_lpm), sigma_rho=cfg.plant_sigma_rho_kgm3)


def _true_friction(model, out):
    """The plant's friction in the sense of eq. 3.4/3.7: BHP minus the hydrostatic part.

    The design plant reports it; for the high-fidelity well it is BHP minus the
    hydrostatic BHP of the simplified model with the well's depth-weighted mean
    density ``rho_a_hyd`` (which makes eq. 3.4/3.7 exact at zero flow).
    """
    if "friction" in out:
        return out["friction"]
    if "rho_a_hyd" in out:
        return out["bhp"] - model.hydrostatic_bhp(np.array([out["h"], out["rho_a_hyd"]]))
    return np.nan


def run_study(*, cache=None, **params):
    """Run one estimation study; see :class:`StudyConfig` for the parameters.

    ``cache`` (a dict, optional) records the high-fidelity well of a configuration
    once and replays it for later runs that differ only in seed or estimator
    (:mod:`mpdlib.plant.cache`); the design plant, whose flow noise depends on the
    seed, is never cached.
    """
    cfg = StudyConfig.from_params(**params)
    well = cfg.well()
    profile = make_profile(cfg.flow_profile, cfg.system, well.q_max, cfg.flow_scale)
    fr = cfg.friction_model()
    model = cfg.design(well)
    simple = SimplifiedModel(cfg.system, well, fr)  # for the plant's friction "truth"
    nf = fr.n
    i_q = getattr(model, "i_qbit", None)
    ekf = cfg.estimator(model, profile.at(0.0)[0])
    seq = np.random.SeedSequence(cfg.seed).spawn(2)
    if cache is not None and cfg.plant == "wellsim":
        from mpdlib.plant.cache import cached
        key = (cfg.system, cfg.wellsim_cells, cfg.truth().h, cfg.flow_profile, cfg.flow_scale, cfg.q_max_lpm,
               cfg.t_end_s, cfg.dt_s)
        plant = cached(cache, key, lambda: _plant(cfg, well, np.random.default_rng(seq[0])))
    else:
        plant = _plant(cfg, well, np.random.default_rng(seq[0]))
    tel = Telemetry(cfg.sensors(), cfg.dt_s, np.random.default_rng(seq[1]))
    horizon = int(math.ceil(cfg.bhp_delay_s / cfg.dt_s)) + 1
    fusion = DelayedFusion(ekf, horizon, cfg.fusion)

    n = int(round(cfg.t_end_s / cfg.dt_s)) + 1
    cols = ("t_s q_in_lpm q_out_lpm q_fill_lpm h_true_m h_est_m h_std_m rho_true_kgm3 rho_est_kgm3 "
            "rho_std_kgm3 fric_true_bar fric_est_bar fqref_true_bar fqref_est_bar fqref_std_bar "
            "pout_true_bar pout_est_bar pout_meas_bar bhp_true_bar bhp_est_bar bhp_std_bar "
            "bhp_meas_bar bhp_meas_stamp_s").split()
    tab = {c: np.full(n, np.nan) for c in cols}
    thetas = np.full((n, fr.n), np.nan)
    active = np.zeros(n)
    qbit_est = np.full(n, np.nan)
    g_ref = fr.grad(Q_REF)
    for k in range(n):
        t = k * cfg.dt_s
        u = profile.at(max(t - cfg.dt_s, 0.0))
        out = plant.reset(*u) if k == 0 else plant.step(cfg.dt_s, *u)
        u = (out["q_in"], out["q_out"], out["q_fill"])  # the flows the pumps delivered
        z_pout, arrivals = tel.sample(k, out["p_out"], out["bhp"], u[0])
        fusion.step(u, z_pout, arrivals)
        x, P = ekf.x_phys, ekf.P_phys
        th = x[2:2 + nf]
        q_f = u[0] if i_q is None else x[i_q]  # the flow the friction sees
        Hb = model.H_bhp(x, u[0])
        row = {
            "t_s": t, "q_in_lpm": units.m3s_to_lpm(u[0]), "q_out_lpm": units.m3s_to_lpm(u[1]),
            "q_fill_lpm": units.m3s_to_lpm(u[2]),
            "h_true_m": out["h"], "h_est_m": x[0], "h_std_m": math.sqrt(P[0, 0]),
            "rho_true_kgm3": out["rho_a"],
            "rho_est_kgm3": x[1] if i_q is None else model.mean_density(x), "rho_std_kgm3": math.sqrt(P[1, 1]),
            "fric_true_bar": units.pa_to_bar(_true_friction(simple, out)),
            "fric_est_bar": units.pa_to_bar(fr.value(q_f, th)),
            "fqref_true_bar": units.pa_to_bar(out["theta"][0] * Q_REF) if "theta" in out else np.nan,
            "fqref_est_bar": units.pa_to_bar(fr.value(Q_REF, th)),
            "fqref_std_bar": units.pa_to_bar(math.sqrt(g_ref @ P[2:2 + nf, 2:2 + nf] @ g_ref)),
            "pout_true_bar": units.pa_to_bar(out["p_out"]), "pout_est_bar": units.pa_to_bar(model.p_out(x)),
            "bhp_true_bar": units.pa_to_bar(out["bhp"]), "bhp_est_bar": units.pa_to_bar(model.bhp(x, u[0])),
            "bhp_std_bar": units.pa_to_bar(math.sqrt(Hb @ P @ Hb)),
        }
        if z_pout is not None:
            row["pout_meas_bar"] = units.pa_to_bar(z_pout)
        if arrivals:
            stamp, z = arrivals[-1]
            row["bhp_meas_bar"], row["bhp_meas_stamp_s"] = units.pa_to_bar(z), stamp * cfg.dt_s
        for c, v in row.items():
            tab[c][k] = v
        thetas[k] = th
        if i_q is not None:
            qbit_est[k] = x[i_q]
        if isinstance(ekf, SwitchedEKF):
            active[k] = ekf.active
    for i, name in enumerate(fr.names):
        tab[f"theta_{name}_est"] = thetas[:, i]
    if i_q is not None:
        tab["q_bit_est_lpm"] = units.m3s_to_lpm(qbit_est)
    if isinstance(ekf, SwitchedEKF):
        tab["active_filter"] = active
        for i, f in enumerate(ekf.filters):
            tab[f"fa_band{i}_est"] = np.full(n, f.x_phys[2])  # final value of each band's factor
    if cfg.plant == "wellsim":
        # no friction "truth" at 1000 l/min in the well: leave it NaN rather than invent one
        tab["fqref_true_bar"][:] = np.nan
    windows = [("pout", *w) for w in cfg.pout_outages_s] + [("bhp", *w) for w in cfg.bhp_outages_s]
    metrics = estimation_metrics(tab, windows=windows)
    metrics["n_rollbacks"] = fusion.rollbacks
    metrics["n_bhp_arrivals"] = int(np.isfinite(tab["bhp_meas_bar"]).sum())
    if isinstance(ekf, SwitchedEKF):
        metrics["n_switches"] = ekf.switches
        metrics["fa_bands_final"] = [float(f.x_phys[2]) for f in ekf.filters]
        metrics["fa_bands_std_final"] = [float(np.sqrt(f.P_phys[2, 2])) for f in ekf.filters]
    return StudyResult(tab, metrics, asdict(cfg))


def _jsonable(v):
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, dict):
        return {k: _jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_jsonable(x) for x in v]
    return v


def save_result(result, out_dir, chapter_id, extra_metrics=None):
    """Write ``<chapter_id>.results.csv`` and ``<chapter_id>.metrics.json`` into ``out_dir``.

    Returns the two paths. ``extra_metrics`` (a dict) is merged into the JSON.
    """
    os.makedirs(out_dir, exist_ok=True)
    csv_path = os.path.join(out_dir, f"{chapter_id}.results.csv")
    json_path = os.path.join(out_dir, f"{chapter_id}.metrics.json")
    cols = list(result.table)
    data = np.column_stack([result.table[c] for c in cols])
    np.savetxt(csv_path, data, delimiter=",", header=",".join(cols), comments="", fmt="%.10g")
    doc = {"chapter": chapter_id, "metrics": result.metrics, "parameters": result.params}
    if extra_metrics:
        doc["metrics"] = {**doc["metrics"], **extra_metrics}
    with open(json_path, "w") as f:
        json.dump(_jsonable(doc), f, indent=2, sort_keys=True)
    return csv_path, json_path
