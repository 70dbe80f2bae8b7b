"""Identifiability of level, density and friction: Cramér–Rao bounds for the runner's studies.

The question is the thesis's: can the friction of the annulus be learned from
p_out and BHP at normal flows? An estimator's covariance answers it only for that
estimator and its tuning. The Cramér–Rao lower bound (CRLB) answers it for *any*
unbiased estimator, from the information the measurements carry.

The method lives in four modules, one role each; everything public is
re-exported here, so ``from mpdlib.analysis import identifiability as idf``
reaches all of it:

* :mod:`~mpdlib.analysis.sensitivity` -- measurement channels
  (:class:`Channel`), the design model's measurements as functions of the
  (augmented) state (:class:`IdentModel`, with the standpipe pressure), the true
  trajectory and the exact sensitivities ``dy_k/dx_0 = H(x_k, q_k)``
  (section *Model and sensitivities* there), and the sample weights;
* :mod:`~mpdlib.analysis.fisher` -- the generic core: Fisher information and
  CRLB (constant parameters), the Kalman covariance as the posterior CRLB with
  random-walk states, and the real-time recursion for delayed channels;
* :mod:`~mpdlib.analysis.bounds` -- an :class:`Experiment` (truth, flows,
  channels, prior, process noise) and its :class:`Bound` along the run
  (:func:`evaluate`);
* this module -- the study-facing layer: :func:`from_study` builds the
  experiment behind :func:`mpdlib.studies.estimation.run_study` from the same
  parameters, :func:`friction_bound` evaluates it, :func:`excitation_profile`
  makes oscillating flows, and :class:`Setup` holds the identifiability
  chapter's base study.

The chapter's analyses (grids and sweeps of the bound, the design cases, the
comparison with the EKF) are :mod:`~mpdlib.analysis.identsweeps` and
:mod:`~mpdlib.analysis.identcases`.

Units: SI inside (Pa, m, m^3/s, kg/m^3); :func:`from_study`, :func:`excitation_profile`
and :class:`Setup` take the runner's edge-unit parameters (bar, l/min, s).
"""

import math
from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.analysis.bounds import Bound, Experiment, evaluate
from mpdlib.analysis.fisher import (crlb, fisher_information, information_increments, kalman_covariance,
                                    realtime_covariance)
from mpdlib.analysis.sensitivity import (CHANNEL_KINDS, Channel, IdentModel, Trajectory, profile_flows,
                                         sample_weights, sensitivities, trajectory)
from mpdlib.model.friction import Q_REF, Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams, check_system
from mpdlib.studies.profiles import FlowProfile
from mpdlib.studies.schema import Schema, field_of, param
from mpdlib.studies.estimation import StudyConfig
from mpdlib.validate import check_choice, check_positive, check_real

__all__ = [
    "CHANNEL_KINDS", "Channel", "IdentModel", "Trajectory", "profile_flows", "trajectory", "sensitivities",
    "sample_weights", "information_increments", "fisher_information", "crlb", "kalman_covariance",
    "realtime_covariance", "Bound", "Experiment", "evaluate", "NOISE_MODES", "from_study", "friction_bound",
    "EXCITATIONS", "excitation_profile", "TELEMETRY", "Setup",
]

NOISE_MODES = ("ekf", "plant", "none")
"""Process-noise models of :func:`from_study`."""


# --------------------------------------------------------------------------- from the runner's parameters
def from_study(process_noise="ekf", profile=None, sigma_sp_bar=None, sp_interval_s=1.0, string_fa=None,
               string_std_rel=0.5, **params):
    """The experiment behind :func:`mpdlib.studies.estimation.run_study` with the same parameters.

    The truth, flows, sensors and the EKF's prior come from
    :class:`~mpdlib.studies.estimation.StudyConfig` (edge units) and the builders of
    :mod:`mpdlib.studies.build`; only the design plant is
    supported. The prior is the EKF's initial covariance (its ``P0``). This is the
    only place in the identifiability modules that reads the runner's configuration.

    Parameters
    ----------
    process_noise : {"ekf", "plant", "none"}
        ``"ekf"``: the EKF's random walks (``q_h_m``, ``q_rho_kgm3``,
        ``q_fric_bar``), so the bound is the EKF's own covariance along the true
        trajectory; ``"plant"``: the design plant's (its flow disturbance
        ``plant_sigma_q_lpm`` on the level and ``plant_sigma_rho_kgm3`` on the
        density; constant friction), the bound for the true system; ``"none"``.
    profile : FlowProfile, optional
        Flows instead of the named ``flow_profile``.
    sigma_sp_bar : float, optional
        Adds the standpipe channel (every ``sp_interval_s``, by cable, no delay)
        with this noise; needs ``string_fa``.
    string_fa : float, optional
        True linear drill-string and bit friction factor, Pa/(m^3/s).
    string_std_rel : float
        Prior std of ``string_fa`` relative to its value (0: known).
    **params
        :func:`~mpdlib.studies.estimation.run_study` parameters.
    """
    from mpdlib.studies import build
    from mpdlib.studies.estimation import StudyConfig

    check_choice("process_noise", process_noise, NOISE_MODES)
    cfg = StudyConfig.from_params(**params)
    if cfg.plant != "design" or cfg.design_model != "incompressible" or cfg.estimator_kind != "ekf":
        raise ValueError("from_study supports plant = 'design', design_model = 'incompressible' and "
                         "estimator_kind = 'ekf' only")
    well = build.well(cfg)
    if profile is None:
        profile = build.profile(cfg, well)
    elif not isinstance(profile, FlowProfile):
        raise ValueError(f"profile = {profile!r} must be a mpdlib.studies.profiles.FlowProfile or None")
    fr = build.friction_model(cfg)
    model = SimplifiedModel(cfg.system, well, fr)
    truth = build.truth(cfg)
    x0 = np.r_[truth.h, truth.rho_a, fr.from_linear(truth.F_a)]
    p_out0 = model.p_out(np.r_[truth.h, truth.rho_a, x0[2:]])     # the design plant's p_out at the start
    ekf = build.estimator(cfg, model, profile.at(0.0)[0], p_out0)
    P0_std = np.sqrt(np.diag(ekf.P_phys))
    q_ekf = np.sqrt(np.diag(ekf.Q) / cfg.dt_s) * ekf.scale
    q_plant = np.r_[units.lpm_to_m3s(cfg.plant_sigma_q_lpm) * math.sqrt(cfg.dt_s) / well.A,
                    cfg.plant_sigma_rho_kgm3, np.zeros(fr.n)]
    q_std = {"ekf": q_ekf, "plant": q_plant, "none": np.zeros(model.n)}[process_noise]
    sc = build.sensors(cfg)
    channels = [Channel("pout", sc.sigma_pout, cfg.dt_s, 0.0, 0.0, sc.pout_outages),
                Channel("bhp", sc.sigma_bhp, sc.bhp_interval_s, sc.bhp_delay_s, sc.bhp_min_flow, sc.bhp_outages)]
    string = None
    if sigma_sp_bar is not None:
        if string_fa is None:
            raise ValueError("sigma_sp_bar is given but string_fa is None: the standpipe channel needs the "
                             "drill-string and bit friction factor in Pa/(m^3/s)")
        check_positive("string_fa", string_fa, "Pa/(m^3/s)")
        check_real("string_std_rel", string_std_rel, lo=0.0)
        string = Linear()
        channels.append(Channel("sp", units.bar_to_pa(check_positive("sigma_sp_bar", sigma_sp_bar, "bar")),
                                sp_interval_s))
        x0 = np.r_[x0, string_fa]
        P0_std = np.r_[P0_std, string_std_rel * string_fa]
        q_s = {"ekf": units.bar_to_pa(cfg.q_fric_bar) / Q_REF if string_std_rel > 0 else 0.0,
               "plant": 0.0, "none": 0.0}[process_noise]
        q_std = np.r_[q_std, q_s]
    elif string_fa is not None:
        raise ValueError("string_fa is only used with sigma_sp_bar (the standpipe channel)")
    return Experiment(IdentModel(model, string), x0, profile, channels, cfg.t_end_s, cfg.dt_s, P0_std, q_std)


def friction_bound(realtime=True, times=None, **kw):
    """:func:`from_study` followed by :meth:`Experiment.run`."""
    return from_study(**kw).run(realtime, times)


# --------------------------------------------------------------------------- excitation profiles
EXCITATIONS = ("sine", "square")


def excitation_profile(kind, amplitude_lpm, period_s, t_end_s, q_mean_lpm=1000.0, level="hold",
                       system="agr", q_max_lpm=2000.0, dt_s=1.0):
    """A :class:`FlowProfile` with ``q_in`` oscillating about ``q_mean_lpm``.

    Parameters
    ----------
    kind : {"sine", "square"}
        Sinusoid, or a square wave (steps of one grid step, first half-period up).
    amplitude_lpm, period_s : float
        Amplitude (0 holds ``q_in`` constant) and period.
    level : {"hold", "free"}
        ``"hold"``: ``q_out = q_in``, the level stays put (friction excitation
        only); ``"free"``: ``q_out`` stays at ``q_mean_lpm`` and the level swings.
    """
    check_choice("excitation", kind, EXCITATIONS)
    check_choice("level", level, ("hold", "free"))
    a = check_real("amplitude_lpm", amplitude_lpm, lo=0.0, unit="l/min")
    P = check_positive("period_s", period_s, "s")
    T = check_positive("t_end_s", t_end_s, "s")
    qm = check_real("q_mean_lpm", q_mean_lpm, lo=a, unit="l/min (at least the amplitude)")
    dt = check_positive("dt_s", dt_s, "s")
    if P < 4 * dt:
        raise ValueError(f"period_s = {P:g} s is shorter than four steps of dt_s = {dt:g} s")
    if kind == "sine":
        t = np.arange(0.0, T + dt / 2, dt)
        q = qm + a * np.sin(2 * np.pi * t / P)
    else:
        edges = np.arange(0.0, T + P / 2, P / 2)
        t, q = [0.0], [qm + a]
        for i, e in enumerate(edges[1:], start=1):
            lvl = qm + (a if i % 2 == 0 else -a)
            t += [e, e + dt]
            q += [q[-1], lvl]
        t, q = np.array(t), np.array(q)
        keep = np.r_[True, np.diff(t) > 0]
        t, q = t[keep], q[keep]
    q_out = q if level == "hold" else np.full_like(q, qm)
    table = np.column_stack([t, q, q_out, np.zeros_like(q)])
    return FlowProfile(table, units.lpm_to_m3s(q_max_lpm), system)


# --------------------------------------------------------------------------- the chapter's base study
TELEMETRY = {"continuous": {}, "delayed": {"bhp_interval_s": 30.0, "bhp_delay_s": 30.0}}
"""The two BHP telemetries of the identifiability chapter, as runner parameters: every second
(thesis 6.1), and every 30 s and 30 s late (mud pulse, thesis 6.4)."""


@dataclass(frozen=True)
class Setup:
    """The question of the identifiability chapter and its base study (edge units).

    Parameters
    ----------
    system : {"agr", "ors"}
    t_end_s : float
        Horizon of the question, s (also the runs' length).
    target_rel : float
        The friction at 1000 l/min should be known to within this fraction (one sigma).
    q_mean_lpm : float
        Mean main-pump flow of the excitation profiles, l/min.
    q_max_lpm : float
        Pump limit, l/min (table 6.1).
    sigma_pout_bar, sigma_bhp_bar : float
        Sensor noise, bar.
    well, well_overrides : str or WellSpec, dict
        The well (:mod:`mpdlib.wells`), default the thesis's.
    """

    system: str = "agr"
    t_end_s: float = 1800.0
    target_rel: float = 0.10
    q_mean_lpm: float = 1000.0
    q_max_lpm: float = 2000.0
    sigma_pout_bar: float = 0.05
    sigma_bhp_bar: float = 0.2
    well: object = "thesis"
    well_overrides: dict = None

    def __post_init__(self):
        check_system(self.system)
        check_positive("t_end_s", self.t_end_s, "s")
        check_real("target_rel", self.target_rel, lo=0.0, lo_open=True, unit="(fraction of the friction)")
        check_positive("q_max_lpm", self.q_max_lpm, "l/min")
        check_real("q_mean_lpm", self.q_mean_lpm, lo=0.0, hi=self.q_max_lpm, unit="l/min (at most q_max_lpm)")
        check_positive("sigma_pout_bar", self.sigma_pout_bar, "bar")
        check_positive("sigma_bhp_bar", self.sigma_bhp_bar, "bar")

    def params(self, **kw):
        """:func:`~mpdlib.studies.estimation.run_study` parameters of the base study, overridden by ``kw``.

        The runs are unguarded (``guard = "off"``): they set the plain EKF against its Cramér-Rao bound,
        and the live-data guard's gate and inflations (:mod:`mpdlib.estimation.guard`) would truncate the
        errors compared and repair the wrong prior the chapter shows.
        """
        base = dict(system=self.system, t_end_s=self.t_end_s, q_max_lpm=self.q_max_lpm,
                    sigma_pout_bar=self.sigma_pout_bar, sigma_bhp_bar=self.sigma_bhp_bar, well=self.well,
                    well_overrides=dict(self.well_overrides or {}), guard="off")
        return {**base, **kw}

    def experiment(self, process_noise="plant", **kw):
        """:func:`from_study` of the base study with ``kw`` (``"plant"`` noise: the bound of the true system)."""
        return from_study(process_noise=process_noise, **self.params(**kw))

    def wave(self, amplitude_lpm, period_s, kind="sine", level="hold"):
        """:func:`excitation_profile` about ``q_mean_lpm`` over the horizon."""
        return excitation_profile(kind, amplitude_lpm, period_s, self.t_end_s, self.q_mean_lpm, level,
                                  self.system, self.q_max_lpm)

    def design_model(self, system=None):
        """The design model of chapter 3 with linear friction (of ``system``, default this one's)."""
        return SimplifiedModel(system or self.system, WellParams(q_max=units.lpm_to_m3s(self.q_max_lpm)), Linear())


@dataclass(frozen=True)
class IdentifiabilityChapter(Schema):
    """Parameters of the ``identifiability`` chapter."""

    KIND = "identifiability"

    system: str = param("agr", "the system", choices=("agr", "ors"))
    well: str = field_of(StudyConfig, "well")
    well_overrides: dict = field_of(StudyConfig, "well_overrides")
    t_id_s: float = param(1800.0, "horizon of the question: identifiable within 30 minutes", "s", lo=0.0,
                          lo_open=True)
    target_rel: float = param(0.10, "friction at 1000 l/min known to within this fraction (one sigma)", lo=0.0,
                              lo_open=True)
    q_mean_lpm: float = param(1000.0, "mean main-pump flow of the excitation profiles", "l/min", lo=0.0)
    q_max_lpm: float = param(2000.0, "pump limit (table 6.1)", "l/min", lo=0.0, lo_open=True)
    amp_min_lpm: float = param(5.0, "smallest excitation amplitude of the grid (log-spaced)", "l/min", lo=0.0,
                               lo_open=True)
    amp_max_lpm: float = param(800.0, "largest excitation amplitude of the grid", "l/min", lo=0.0, lo_open=True)
    n_amp: int = param(9, "amplitudes of the grid", lo=2)
    period_min_s: float = param(60.0, "shortest excitation period of the grid", "s", lo=0.0, lo_open=True)
    period_max_s: float = param(1200.0, "longest excitation period of the grid", "s", lo=0.0, lo_open=True)
    n_period: int = param(9, "periods of the grid, log-spaced", lo=2)
    n_fine: int = param(40, "amplitudes of the fine line used to find the smallest amplitude", lo=2)
    base_amp_lpm: float = param(50.0, "a modest q_in oscillation (the base case of the later sweeps)", "l/min",
                                lo=0.0)
    base_period_s: float = param(600.0, "its period", "s", lo=0.0, lo_open=True)
    sigma_pout_bar: float = param(0.05, "p_out noise (as in the estimation chapters)", "bar", lo=0.0, lo_open=True)
    sigma_bhp_bar: float = param(0.2, "BHP noise", "bar", lo=0.0, lo_open=True)
    sigma_sp_bar: float = param(0.5, "standpipe-pressure noise", "bar", lo=0.0, lo_open=True)
    n_seeds: int = param(30, "Monte-Carlo runs of the EKF per telemetry case", lo=1)
    wellsim_cells: int = param(40, "control volumes of the high-fidelity well (for its standpipe pressure)", lo=4,
                               hi=5000)
