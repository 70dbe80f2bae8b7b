"""The Monte-Carlo chapter: its parameters, cases and tunings, the batches, the bounds and the end-of-run summary.

The ``monte-carlo`` chapter runs the nominal and the delayed design-plant
study for many seeds at once (:func:`mpdlib.studies.montecarlo.run_batch`),
each with two tunings of the EKF: the thesis-like default and one matched to
the design plant (its level noise the plant's flow disturbance, near-zero
random walks on the constant density and friction). It asks whether the
filter is consistent (:mod:`mpdlib.analysis.consistency`), how close its
friction error comes to the Cramér–Rao bound
(:func:`mpdlib.analysis.identifiability.friction_bound`) and how wide the
run-to-run spread of the BHP error is.

:class:`MCChapter` is the schema of the chapter's parameters; :func:`run_cases`,
:func:`bounds` and :func:`end_summary` give the chapter's data;
:func:`mc_point` is one point of the tuning sweep (a module-level function, so
that sweep workers can import it; :data:`SWEEP_GRID`, :data:`SWEEP_RUNS`).
Pressures are in Pa inside; :func:`end_summary` gives its numbers in bar, as
its keys say.
"""

from dataclasses import dataclass

from mpdlib import units
from mpdlib.analysis.consistency import consistency, friction_rmse, per_run_rmse, spread, state_rmse
from mpdlib.studies import build
from mpdlib.studies.estimation import StudyConfig
from mpdlib.studies.montecarlo import run_batch
from mpdlib.studies.schema import Schema, field_of, param

CASES = {"nominal (continuous BHP)": dict(bhp_interval_s=1.0, bhp_delay_s=0.0),
         "delayed (BHP every 30 s, 30 s late)": dict(bhp_interval_s=30.0, bhp_delay_s=30.0)}
"""The telemetry cases: BHP every second; BHP every 30 s, 30 s late (thesis 6.4)."""
SWEEP_RUNS = 50
"""Runs (seeds) behind each point of the tuning sweep."""
SWEEP_GRID = {"q_fric_bar": [1e-5, 1e-4, 1e-3, 1e-2], ("bhp_interval_s", "bhp_delay_s"): [(1.0, 0.0), (30.0, 30.0)]}
"""The tuning sweep: the friction's random walk against the two telemetry cases."""
WARMUP_S = 300.0
"""Start of the window of the mean NEES and of the per-run BHP RMSE, s."""


@dataclass(frozen=True)
class MCChapter(Schema):
    """The parameters of the ``monte-carlo`` chapter (edge units)."""

    KIND = "monte-carlo chapter"

    system: str = field_of(StudyConfig, "system")
    well: str = field_of(StudyConfig, "well")
    well_overrides: dict = field_of(StudyConfig, "well_overrides")
    n_seeds: int = param(200, "Monte-Carlo runs per case (seeds first_seed .. first_seed + n_seeds - 1)", lo=1)
    t_end_s: float = param(3000.0, "length of every run (at least the 300 s warm-up)", "s", lo=WARMUP_S, hi=1e6)
    first_seed: int = param(1, "the first seed", lo=0)

    @property
    def seeds(self):
        """The seeds of every case."""
        return list(range(self.first_seed, self.first_seed + self.n_seeds))

    def base(self):
        """The study parameters shared by every run."""
        return dict(system=self.system, well=self.well, well_overrides=self.well_overrides, t_end_s=self.t_end_s)


def tunings(system="agr"):
    """The EKF tunings: ``{"default": {}, "matched to the plant": {...}}`` (StudyConfig parameters).

    The matched tuning's level random walk is the design plant's flow disturbance
    (``plant_sigma_q_lpm``) over the riser area; its density and friction walks
    are near zero, as the plant's density and friction are constant.
    """
    cfg = StudyConfig.from_params(system=system)
    q_h = units.lpm_to_m3s(cfg.plant_sigma_q_lpm) / build.well(cfg).A
    return {"default": {}, "matched to the plant": dict(q_h_m=q_h, q_rho_kgm3=1e-5, q_fric_bar=1e-5)}


def run_cases(cfg):
    """Every batch of the chapter: ``{(case, tuning): BatchResult}`` over ``cfg.seeds``."""
    return {(c, tn): run_batch(seeds=cfg.seeds, **cfg.base(), **cp, **tp)
            for c, cp in CASES.items() for tn, tp in tunings(cfg.system).items()}


def bounds(cfg):
    """The friction's Cramér–Rao bounds: ``{(case, tuning): (with the EKF's walks, of the true plant)}``.

    Each is a :class:`~mpdlib.analysis.bounds.Bound` of
    :func:`~mpdlib.analysis.identifiability.friction_bound`: with the filter's
    random walks, and with the design plant's own process noise (constant friction).
    """
    from mpdlib.analysis.identifiability import friction_bound
    out = {}
    for c, cp in CASES.items():
        for tn, tp in tunings(cfg.system).items():
            out[c, tn] = tuple(friction_bound(process_noise=mode, **cfg.base(), **cp, **tp)
                               for mode in ("ekf", "plant"))
    return out


def bhp_spread(r, after_s=WARMUP_S):
    """5th, 50th and 95th percentile over the runs of each run's BHP RMSE from ``after_s`` on, bar."""
    return spread(per_run_rmse(r.bhp_err_bar, r.t_s >= after_s))


def end_summary(res, cons, bnds):
    """The end-of-run numbers per ``"<case> / <tuning>"`` (the chapter's metrics).

    Parameters
    ----------
    res, cons, bnds : dict
        Keyed ``(case, tuning)``: the batches (:func:`run_cases`), their
        :func:`~mpdlib.analysis.consistency.consistency` and their :func:`bounds`.

    Returns
    -------
    dict
        ``friction_rmse_final_bar``, ``friction_sigma_final_bar`` (the filter's RMS σ),
        ``crlb_ekf_final_bar``, ``crlb_plant_final_bar``, ``h_rmse_final_m``,
        ``bhp_rmse_p5_p50_p95_bar`` and the consistency's ``nees_mean_after_300s``,
        ``nees_inside_frac``, ``nis_mean_per_dim``.
    """
    out = {}
    for (c, tn), r in res.items():
        e, s = friction_rmse(r)
        b, bp = bnds[c, tn]
        eh, _ = state_rmse(r, "h")
        out[f"{c} / {tn}"] = {
            "friction_rmse_final_bar": units.pa_to_bar(e[-1]), "friction_sigma_final_bar": units.pa_to_bar(s[-1]),
            "crlb_ekf_final_bar": units.pa_to_bar(b.friction_std()[-1]),
            "crlb_plant_final_bar": units.pa_to_bar(bp.friction_std()[-1]), "h_rmse_final_m": float(eh[-1]),
            "bhp_rmse_p5_p50_p95_bar": bhp_spread(r),
            **{k: cons[c, tn][k] for k in ("nees_mean_after_300s", "nees_inside_frac", "nis_mean_per_dim")}}
    return out


def mc_point(q_fric_bar, bhp_interval_s, bhp_delay_s, seed, n=SWEEP_RUNS, system="agr", t_end_s=3000.0,
             well="thesis", well_overrides=None):
    """One point of the tuning sweep: ``n`` runs from ``seed`` on; consistency and friction RMSE at the end.

    Returns the metrics dict of :func:`mpdlib.studies.sweep.run_sweep`: ``nees_mean_after_300s``,
    ``nees_inside_frac``, ``friction_rmse_final_bar``, ``friction_sigma_final_bar``.
    """
    r = run_batch(seeds=list(range(seed, seed + n)), system=system, well=well, well_overrides=well_overrides or {},
                  t_end_s=t_end_s, bhp_interval_s=bhp_interval_s,
                  bhp_delay_s=bhp_delay_s, q_fric_bar=q_fric_bar)
    cs = consistency(r, WARMUP_S)
    e, s = friction_rmse(r)
    return {"nees_mean_after_300s": cs["nees_mean_after_300s"], "nees_inside_frac": cs["nees_inside_frac"],
            "friction_rmse_final_bar": units.pa_to_bar(e[-1]), "friction_sigma_final_bar": units.pa_to_bar(s[-1])}


def run_tuning_sweep(cfg, path):
    """Run the tuning sweep (:data:`SWEEP_GRID`, :func:`mc_point`, here in this process) into the table ``path``.

    Returns the :class:`~mpdlib.studies.sweep.SweepReport` and the per-point summary
    (:func:`~mpdlib.studies.sweep.summarize`, a pandas DataFrame).
    """
    from mpdlib.studies.sweep import register_study, run_sweep, summarize
    register_study("mc-point", mc_point)
    rep = run_sweep("mc-point", path, base=cfg.base(), grid=SWEEP_GRID, seeds=[cfg.first_seed], executor="local")
    return rep, summarize(path)
