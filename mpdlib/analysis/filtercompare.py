"""UKF against EKF (thesis appendix A): the grid of paired runs, their statistics and the chapter's conclusion.

The ``ukf-vs-ekf`` chapter runs the augmented EKF and the augmented UKF on
the same seeds over a grid of plants (the design model, the high-fidelity
well) and telemetry (BHP every second; BHP late by mud pulse). This module
holds its parameters (:class:`UKFChapter`) and its analysis, each step
returning plain data:

* :func:`run_grid` -- every run of the grid (:func:`~mpdlib.studies.estimation.run_study`,
  the well recorded once and replayed, :mod:`mpdlib.plant.cache`);
* :func:`run_stats` -- the statistics of one run (BHP RMSE over the whole run,
  before and after the warm-up, the largest BHP errors by flow band, the final
  friction at 1000 l/min);
* :func:`compare` -- mean and sd over the seeds per filter, and the *paired*
  differences UKF - EKF seed by seed (same noise for both filters);
* :func:`replay_cases` -- the filters' own time per step and the EKF's covariance
  path (:func:`mpdlib.analysis.replay.replay`);
* :func:`linearisation_gap` -- ``|g P_{h rho}| / sigma(p_out)``, the one number that
  separates the two filters' updates for these bilinear measurements;
* :func:`conclusion` -- which cases the UKF improves or worsens beyond two
  standard errors of the paired difference, and the UKF's cost.

Statistics are in the results table's edge units (bar, l/min, s), as
:mod:`mpdlib.analysis.metrics`.
"""

import math
from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.analysis.metrics import rmse
from mpdlib.analysis.replay import replay
from mpdlib.estimation.fusion import FUSION_MODES
from mpdlib.studies import build
from mpdlib.studies.estimation import StudyConfig, run_study
from mpdlib.studies.profiles import PROFILE_NAMES
from mpdlib.studies.schema import Schema, field_of, param

FILTERS = {"ekf": "EKF", "ukf": "UKF"}
"""The filters compared (``estimator_kind``) and their labels."""
PLANTS = {"design": "design model", "wellsim": "high-fidelity well"}
"""The plants of the grid and their labels."""
TELEMETRY = ("continuous", "delayed")
"""The telemetry cases: BHP every second, on time; BHP late by mud pulse."""
STAT_KEYS = ("bhp_rmse_bar", "bhp_rmse_first300_bar", "bhp_rmse_after300_bar", "bhp_max_low_flow_bar",
             "bhp_max_high_flow_bar", "fqref_est_final_bar", "fqref_std_final_bar", "fqref_err_final_bar")
"""The per-run statistics of :func:`run_stats`."""


@dataclass(frozen=True)
class UKFChapter(Schema):
    """The parameters of the ``ukf-vs-ekf`` chapter (edge units)."""

    KIND = "ukf-vs-ekf chapter"

    system: str = field_of(StudyConfig, "system")
    well: str = field_of(StudyConfig, "well")
    well_overrides: dict = field_of(StudyConfig, "well_overrides")
    t_end_s: float = param(3000.0, "length of every run", "s", lo=0.0, hi=1e6, lo_open=True)
    n_seeds: int = param(8, "seeds first_seed .. first_seed + n_seeds - 1, the same for both filters", lo=1)
    first_seed: int = param(1, "the first seed", lo=0)
    example_seed: int = param(None, "the seed of the figures and timings (None: first_seed)", lo=0, kind="int")
    delayed_interval_s: float = param(30.0, "delayed telemetry: BHP sampling interval (thesis 6.4, 7.2)", "s",
                                      lo=0.0, hi=3600.0, lo_open=True)
    delayed_delay_s: float = param(30.0, "delayed telemetry: BHP delay", "s", lo=0.0, hi=3600.0)
    fusion: str = param("rollback", "how late BHP samples are fused, for both filters", choices=FUSION_MODES)
    flow_profile: str = param("nominal", "reconstructed pump profile (mpdlib.studies.profiles)",
                              choices=PROFILE_NAMES)
    wellsim_cells: int = param(100, "control volumes of the high-fidelity well", lo=4, hi=5000)

    def check(self):
        """The example seed is one of the seeds; every run of the grid is a valid study."""
        if self.example_seed is not None and self.example_seed not in self.seeds:
            raise ValueError(f"example_seed = {self.example_seed!r} is not among the seeds "
                             f"{self.seeds[0]}..{self.seeds[-1]}; allowed: None or a seed in that range")
        for pl in PLANTS:
            for tl in TELEMETRY:
                try:
                    StudyConfig.from_params(**self.study_params(pl, tl, "ekf", self.first_seed))
                except ValueError as e:
                    raise ValueError(f"the {tl}-telemetry runs on the {PLANTS[pl]} are not valid studies "
                                     f"(delayed_interval_s = {self.delayed_interval_s:g} s, delayed_delay_s = "
                                     f"{self.delayed_delay_s:g} s, t_end_s = {self.t_end_s:g} s): {e}") from None

    @property
    def seeds(self):
        """The seeds of every grid cell."""
        return list(range(self.first_seed, self.first_seed + self.n_seeds))

    @property
    def ex_seed(self):
        """The seed of the figures, the timings and the covariance path."""
        return self.first_seed if self.example_seed is None else self.example_seed

    def telemetry(self):
        """``{case: {bhp_interval_s, bhp_delay_s}}`` of the telemetry cases."""
        return {"continuous": dict(bhp_interval_s=1.0, bhp_delay_s=0.0),
                "delayed": dict(bhp_interval_s=self.delayed_interval_s, bhp_delay_s=self.delayed_delay_s)}

    def base(self):
        """The study parameters shared by every run."""
        return dict(system=self.system, well=self.well, well_overrides=self.well_overrides, t_end_s=self.t_end_s,
                    flow_profile=self.flow_profile, fusion=self.fusion, wellsim_cells=self.wellsim_cells)

    def study_params(self, plant, telemetry, filt, seed):
        """The :class:`~mpdlib.studies.estimation.StudyConfig` parameters of one run of the grid.

        ``wellsim_cells`` goes to the high-fidelity well only (the design plant refuses it).
        """
        p = {**self.base(), **self.telemetry()[telemetry], "plant": plant, "seed": seed, "estimator_kind": filt}
        if plant != "wellsim":
            del p["wellsim_cells"]
        return p


def run_grid(cfg):
    """Every run of the chapter: ``{(plant, telemetry, filter, seed): StudyResult}``.

    The high-fidelity well of a configuration is simulated once and replayed for
    the other seeds and filters (its flows follow the profile, open loop).
    """
    tapes, results = {}, {}
    for pl in PLANTS:
        for tl in TELEMETRY:
            for seed in cfg.seeds:
                for fk in FILTERS:
                    results[pl, tl, fk, seed] = run_study(**cfg.study_params(pl, tl, fk, seed), cache=tapes)
    return results


def run_stats(tab, m, warmup_s=300.0):
    """The statistics :data:`STAT_KEYS` of one run from its table ``tab`` and metrics ``m`` (bar).

    ``*_first300``/``*_after300``: before / from ``warmup_s`` (or the run's end if
    shorter); the flow-band maxima are :func:`~mpdlib.analysis.metrics.estimation_metrics`'.
    ``fqref_err_final_bar`` is NaN where the plant has no friction truth (the well).
    """
    after = tab["t_s"] >= min(warmup_s, tab["t_s"][-1])
    e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    true = m["fqref_true_final_bar"]
    return {"bhp_rmse_bar": m["bhp_rmse_bar"], "bhp_rmse_first300_bar": rmse(e[~after]),
            "bhp_rmse_after300_bar": rmse(e[after]),
            "bhp_max_low_flow_bar": m["bhp_max_low_flow_bar"], "bhp_max_high_flow_bar": m["bhp_max_high_flow_bar"],
            "fqref_est_final_bar": m["fqref_est_final_bar"], "fqref_std_final_bar": m["fqref_std_final_bar"],
            "fqref_err_final_bar": m["fqref_est_final_bar"] - true
            if true is not None and np.isfinite(true) else np.nan}


def mean_sd(a):
    """Mean and sample sd (``ddof=1``) of the finite entries of ``a``; ``(None, None)`` if none, sd 0 for one."""
    a = np.asarray(a, dtype=float)
    a = a[np.isfinite(a)]
    if not a.size:
        return None, None
    return float(a.mean()), float(a.std(ddof=1)) if a.size > 1 else 0.0


def _msd(a):
    return dict(zip(("mean", "sd"), mean_sd(a)))


def compare(stats, seeds):
    """Mean and sd over the seeds per filter, and the paired differences UKF - EKF.

    Parameters
    ----------
    stats : dict
        ``{(plant, telemetry, filter, seed): {key: value}}`` (e.g. :func:`run_stats` of every run).
    seeds : list of int

    Returns
    -------
    per_filter : dict
        ``{filter: {"<plant>-<telemetry>": {key: {"mean", "sd"}}}}``.
    paired : dict
        ``{"<plant>-<telemetry>": {key: {"mean", "sd"}, "ukf_better_after300_seeds": int}}``: the
        statistics of ``ukf - ekf`` seed by seed, and the seeds where the UKF's BHP RMSE
        after the warm-up is lower.
    """
    cases = sorted({(pl, tl) for pl, tl, _, _ in stats}, key=lambda c: (list(PLANTS).index(c[0]),
                                                                         list(TELEMETRY).index(c[1])))
    keys = list(next(iter(stats.values())))

    def arr(pl, tl, fk, k):
        return np.array([stats[pl, tl, fk, s][k] for s in seeds], dtype=float)

    per_filter = {fk: {f"{pl}-{tl}": {k: _msd(arr(pl, tl, fk, k)) for k in keys} for pl, tl in cases}
                  for fk in FILTERS}
    paired = {}
    for pl, tl in cases:
        d = {k: arr(pl, tl, "ukf", k) - arr(pl, tl, "ekf", k) for k in keys}
        paired[f"{pl}-{tl}"] = {k: _msd(v) for k, v in d.items()}
        paired[f"{pl}-{tl}"]["ukf_better_after300_seeds"] = int(np.sum(d["bhp_rmse_after300_bar"] < 0))
    return per_filter, paired


def replay_cases(results, seed, tol_m=1e-6):
    """Replay the runs of ``seed`` (:func:`~mpdlib.analysis.replay.replay`): times per step and the EKF's P_{h rho}.

    Returns ``timing`` (``{(plant, telemetry, filter): s per step}``), ``phr``
    (``{(plant, telemetry): the EKF's P_{h rho} per step}``, m kg/m^3) and the largest
    difference in ``h`` between a replayed EKF and its run, m; a difference above
    ``tol_m`` raises a :class:`RuntimeError` (the replay would not be that run's filter).
    """
    timing, phr, err = {}, {}, 0.0
    for pl, tl, fk, s in results:
        if s != seed:
            continue
        rp = replay(results[pl, tl, fk, s], full=fk == "ekf")
        timing[pl, tl, fk] = rp.s_per_step
        if rp.P is not None:
            phr[pl, tl] = rp.P[:, 0, 1]
            err = max(err, float(np.max(np.abs(rp.x[:, 0] - results[pl, tl, fk, s].table["h_est_m"]))))
    if err > tol_m:
        raise RuntimeError(f"the replayed EKF departs from its run by {err:.3g} m in h (tolerance {tol_m:g} m)")
    return timing, phr, err


def gap_phases(ratio, t, q_in_lpm, first_s=60.0, settle_s=300.0, flow_step_lpm=1.0):
    """The size of ``ratio`` (``{case: array over the grid t}``) in the phases of the run, largest over the cases.

    Parameters
    ----------
    ratio : dict
        ``{case: ndarray (N,)}``, e.g. ``|g P_{h rho}| / sigma(p_out)``.
    t, q_in_lpm : ndarray (N,)
        Grid times (s) and main-pump flow (l/min).
    first_s, settle_s, flow_step_lpm : float
        The first phase's length (s), the wait after the first flow change (s), and
        the smallest step of ``q_in`` (l/min) that counts as a change.

    Returns
    -------
    dict
        The largest value before ``first_s`` (``max_first_60s``), from there
        to the first flow change (``max_60s_to_first_flow_change``), from ``settle_s``
        after it (``max_from_300s_after_flow_change``) and at the end (``end``);
        ``t_first_change`` (s; the run's end if the flow never changes) and ``flow_changed``.
    """
    steps = np.abs(np.diff(q_in_lpm)) > flow_step_lpm
    changed = bool(np.any(steps))
    i_chg = int(np.flatnonzero(steps)[0]) + 1 if changed else len(t) - 1
    n0 = int(np.searchsorted(t, first_s))        # the steps before first_s
    r = list(ratio.values())
    return {"flow_changed": changed, "t_first_change": float(t[i_chg]),
            "max_first_60s": max(float(np.max(a[:min(n0, len(a))])) for a in r),
            "max_60s_to_first_flow_change": max(float(np.max(a[min(n0, len(a) - 1):i_chg + 1])) for a in r),
            "max_from_300s_after_flow_change": max(float(np.max(a[t >= min(settle_s + t[i_chg], t[-1])]))
                                                   for a in r),
            "end": max(float(a[-1]) for a in r)}


def linearisation_gap(phr, result, **kw):
    """``|g P_{h rho}| / sigma(p_out)`` along the runs and its phases (:func:`gap_phases`).

    ``phr`` is ``{case: P_{h rho} per step}`` (m kg/m^3, e.g. from :func:`replay_cases`);
    ``result`` a run on the same grid (a :class:`~mpdlib.studies.estimation.StudyResult`)
    giving the times, the main-pump flow, the p_out noise and the well's gravity.
    Returns the :func:`gap_phases` dict with ``ratio`` (``{case: array}``), ``n_states`` (the
    filter's) and ``sigma_pout`` (Pa).
    """
    cfg = StudyConfig.from_params(**result.params)
    g = build.well(cfg).g
    sig = units.bar_to_pa(cfg.sigma_pout_bar)
    ratio = {key: np.abs(g * v) / sig for key, v in phr.items()}
    tab = result.table
    n = 2 + sum(c.startswith("theta_") for c in tab)
    phases = gap_phases(ratio, tab["t_s"], tab["q_in_lpm"], **kw)
    return {"ratio": ratio, "n_states": n, "sigma_pout": sig, **phases}


def conclusion(per_filter, paired, timing, n_seeds, key="bhp_rmse_after300_bar"):
    """Does the UKF help? The cases it improves or worsens, and its cost.

    A case counts as *better* (*worse*) when the paired difference UKF - EKF of
    ``key`` is below (above) zero by more than two standard errors,
    ``2 sd / sqrt(n_seeds)``; with one seed no case counts.

    Returns
    -------
    dict
        ``better``, ``worse`` (case names), ``helps`` (some better, none worse),
        ``rel`` (``{case: paired mean / EKF mean}``), ``max_rel`` (the largest ``|rel|``),
        ``slow`` (mean over the cases of UKF time / EKF time per step).
    """
    def beyond(c, sign):
        p = paired[c][key]
        return sign * p["mean"] > 2 * p["sd"] / math.sqrt(max(n_seeds, 1)) and n_seeds > 1

    rel = {c: paired[c][key]["mean"] / per_filter["ekf"][c][key]["mean"] for c in paired}
    better = [c for c in paired if beyond(c, -1)]
    worse = [c for c in paired if beyond(c, +1)]
    slow = np.mean([timing[pl, tl, "ukf"] / timing[pl, tl, "ekf"] for pl, tl, fk in timing if fk == "ukf"])
    return {"better": better, "worse": worse, "helps": bool(better) and not worse, "rel": rel,
            "max_rel": float(max(abs(v) for v in rel.values())), "slow": float(slow)}


def chapter_metrics(cfg, per_filter, paired, timing, gap, replay_err, concl):
    """The chapter's ``metrics`` (the keys of ``<chapter_id>.metrics.json``; times per step in µs)."""
    return {
        "n_seeds": cfg.n_seeds, "ukf_minus_ekf": paired, **per_filter,
        "filter_us_per_step": {f"{pl}-{tl}-{fk}": 1e6 * v for (pl, tl, fk), v in timing.items()},
        "ukf_time_over_ekf": concl["slow"],
        "g_Phrho_over_sigma_pout": {k: gap[k] for k in ("max_first_60s", "max_60s_to_first_flow_change",
                                                         "max_from_300s_after_flow_change", "end")},
        "redrive_max_h_diff_m": replay_err, "ukf_helps": concl["helps"], "ukf_better_cases": concl["better"],
        "ukf_worse_cases": concl["worse"], "max_rel_rmse_change_after300": concl["max_rel"]}
