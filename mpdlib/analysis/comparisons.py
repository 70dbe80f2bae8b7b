"""The comparisons an estimation chapter can add to its one run: variants, outages, flow levels, filters, models.

An estimation chapter (``notebooks/estimation.md``) runs one study and, for the
names in its ``compare`` parameter (set per chapter in ``notebooks/studies.yml``),
the comparisons of :data:`COMPARISONS`. Each comparison takes the chapter's
:class:`EstimationChapter` and its :class:`~mpdlib.studies.estimation.StudyResult`
and returns plain data: a dict of metrics (written to the chapter's metrics
file under a stable key) and, for the page, the runs or rows it made. The page's
text is :mod:`mpdlib.report.estimationpage`'s. Every run a comparison makes is
unguarded (:func:`variant_params`).

========================  ==================================================================
name                      what it compares
========================  ==================================================================
``friction_variants``     the chapter's filter against the same filter with one change:
                          unscaled state, a tiny initial friction covariance, no change
                          of q_in (does F_a converge, and why did the thesis find not?)
``high_flow``             the largest BHP error at q_in >= 800 l/min after 300 s (7.2.2/7.2.3)
``flow_levels``           the BHP error at each flow level held during the first BHP outage
``outage_swap``           the same windows with the other sensor absent (figs 7.15/7.16)
``switched_vs_single``    the switched bank against a single EKF (7.3)
``compressible``          compressible against incompressible design model, continuous and
                          delayed BHP (assignment item 2)
``tuning``                the chapter's filter against the thesis's and the other tunings of
                          :mod:`mpdlib.studies.tuning` (every high-fidelity chapter adds it)
``fusion_modes``          rollback, drop, fresh and the pseudo-measurement reading of 6.4
========================  ==================================================================
"""

from dataclasses import dataclass

import numpy as np

from mpdlib.analysis.metrics import maxabs, rmse
from mpdlib.studies.estimation import StudyConfig, run_study
from mpdlib.studies.schema import param

def variant_params(p, **changes):
    """The study parameters of a comparison run: ``p`` with ``changes``, without the live-data guard.

    The comparisons reproduce the thesis's filters and readings, some of them over-confident on
    purpose (the thesis's tuning against the high-fidelity well, a tiny friction prior, the fresh
    and pseudo readings of late BHP). The guard's gate and covariance inflation
    (:mod:`mpdlib.estimation.guard`) would repair the very behaviour they are there to show, so they
    run unguarded, as the thesis's filter did, and without the chapter's injected faults. The
    chapter's own run keeps its guard; where a comparison reuses it as a row, in a fault-free chapter
    it is the same run (the guard refuses nothing there: ``tests/test_faults.py``).
    """
    from mpdlib.studies.estimation import GUARD_PARAMS
    q = {k: v for k, v in {**p, **changes}.items() if k not in GUARD_PARAMS}
    return {**q, "guard": "off", "faults": []}


VARIANT_LABELS = {
    "this": "this chapter's filter",
    "unscaled": "unscaled state",
    "tiny_friction_prior": "σ₀(friction) = 0.1 %",
    "level_steps": "q_in held at 1000 l/min (level_steps profile)",
}
"""Display labels of the friction variants; the metrics and the claims use the keys."""


def friction_variants(chapter, res):
    """The chapter's filter against itself with one change (design plant, single EKF only).

    Returns ``(metrics, runs)``: ``metrics`` holds ``variants`` (key -> run metrics) and
    ``variant_labels``; ``runs`` maps the same keys to the runs (for the page).
    """
    p = chapter.study_params()
    if p["plant"] != "design" or p["estimator_kind"] != "ekf":
        return {}, {}
    runs = {"this": res}
    if p["scaled"]:
        runs["unscaled"] = run_study(**variant_params(p, scaled=False))
    runs["tiny_friction_prior"] = run_study(**variant_params(p, fric_std_rel=1e-3))
    if p["t_end_s"] >= 600:
        runs["level_steps"] = run_study(**variant_params(p, flow_profile="level_steps", flow_scale=1.0))
    return ({"variants": {k: r.metrics for k, r in runs.items()},
             "variant_labels": {k: VARIANT_LABELS[k] for k in runs}}, runs)


def high_flow(chapter, res, q_min_lpm=800.0, after_s=300.0):
    """Largest BHP error at ``q_in >= q_min_lpm`` after the first ``after_s`` seconds, bar."""
    tab = res.table
    e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    sel = (tab["q_in_lpm"] >= q_min_lpm) & (tab["t_s"] >= after_s)
    return {"bhp_max_at_800lpm_and_above_bar": maxabs(e[sel])}, None


def flow_levels(chapter, res, min_seconds=30):
    """BHP error at each flow level held at least ``min_seconds`` during the chapter's first BHP outage.

    Returns ``({"long_outage_levels": {q_lpm: max error}}, rows)`` with rows
    ``[q_lpm, seconds, rmse, max]`` (bar). Empty without a BHP outage.
    """
    p, tab = chapter.study_params(), res.table
    if not p["bhp_outages_s"]:
        return {"long_outage_levels": {}}, []
    e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    a, b = p["bhp_outages_s"][0]
    w = (tab["t_s"] >= a) & (tab["t_s"] < b)
    rows, levels = [], {}
    for q in np.unique(np.round(tab["q_in_lpm"][w])):
        sel = w & (np.abs(tab["q_in_lpm"] - q) < 0.5)
        if sel.sum() >= min_seconds:
            levels[float(q)] = float(np.max(np.abs(e[sel])))
            rows.append([q, int(sel.sum()), rmse(e[sel]), levels[float(q)]])
    return {"long_outage_levels": levels}, rows


def outage_swap(chapter, res):
    """The same outage windows with the other sensor absent instead; the largest BHP error in the windows, bar."""
    p = chapter.study_params()
    other = "bhp" if p["pout_outages_s"] else "pout"
    wins = p["pout_outages_s"] or p["bhp_outages_s"]
    alt = run_study(**variant_params(p, pout_outages_s=wins if other == "pout" else [],
                                     bhp_outages_s=wins if other == "bhp" else []))
    mine = max(o["bhp_max_bar"] for o in res.metrics["outages"])
    theirs = max(o["bhp_max_bar"] for o in alt.metrics["outages"])
    return {"outage_comparison": {"this_max_bar": mine, "other_sensor": other, "other_max_bar": theirs}}, alt


def switched_vs_single(chapter, res):
    """The switched bank against a single EKF on the same run."""
    single = run_study(**variant_params(chapter.study_params(), estimator_kind="ekf",
                                        switch_edges_lpm=[400.0, 1100.0]))
    return {"single_filter": single.metrics}, single


def compressible(chapter, res):
    """Compressible against incompressible design model, with continuous and with delayed BHP (same noise)."""
    p = chapter.study_params()
    rows, comp = [], {}
    for label, bi, bd in (("continuous BHP", 1.0, 0.0), ("BHP every 30 s, 30 s late", 30.0, 30.0)):
        for dm in ("incompressible", "compressible"):
            same = dm == p["design_model"] and bi == p["bhp_interval_s"] and bd == p["bhp_delay_s"]
            kw = {} if dm == "compressible" else {"model_beta_pa": None, "model_alpha_per_k": None,
                                                  "model_tau_s": None}
            r = res if same else run_study(**variant_params(p, **kw, design_model=dm, bhp_interval_s=bi,
                                                            bhp_delay_s=bd))
            mm = r.metrics
            comp[f"{dm}, {label}"] = mm
            rows.append([label, dm, mm["bhp_rmse_bar"], mm["bhp_rmse_high_flow_bar"], mm["bhp_max_high_flow_bar"],
                         mm["bhp_rmse_low_flow_bar"], mm["bhp_max_low_flow_bar"], mm["pout_rmse_bar"]])
    return {"compressible_comparison": comp}, rows


TUNING_RUNS = {
    "thesis's filter": {"design_model": "incompressible", "tuning": "thesis"},
    "model-error state, constant noise (covariance matching)": {"design_model": "incompressible", "tuning": "bias"},
    "model-error state, flow-dependent noise (maximum likelihood)": {"design_model": "incompressible",
                                                                    "tuning": "flow_bias"},
    "compressible model, flow-dependent noise": {"design_model": "compressible", "tuning": "flow_bias"},
}
"""The filters of the ``tuning`` comparison: label -> the study parameters that differ (mpdlib.studies.tuning)."""

TUNING_KEYS = ("bhp_rmse_high_flow_bar", "bhp_rmse_low_flow_bar", "bhp_coverage_2sigma", "h_coverage_2sigma",
               "rho_coverage_2sigma", "nis_bhp_mean", "nees_mean")
"""The metrics the ``tuning`` comparison keeps per filter."""


def tuning(chapter, res):
    """The chapter's run against the same run with each filter of :data:`TUNING_RUNS` (high-fidelity well only).

    A filter the chapter cannot run (the compressible model with the switched bank) is left out; one
    that equals the chapter's own run reuses it. The runs share one recording of the well.
    """
    p = chapter.study_params()
    if p["plant"] != "wellsim":
        return {}, {}
    cache, runs, mine = {}, {}, own_filter(p)
    for label, kw in TUNING_RUNS.items():
        if kw["design_model"] == "compressible" and (p["estimator_kind"] == "switched" or p["well"] != "thesis"):
            continue
        runs[label] = res if label == mine else run_study(**variant_params(tuning_params(p, label)), cache=cache)
    metrics = {label: {k: r.metrics[k] for k in TUNING_KEYS} for label, r in runs.items()}
    out = {"tuning_comparison": metrics}
    th = runs.get(THESIS_FILTER)
    if th is not None and th is not res:     # the thesis's filter with the chapter's other comparisons, for the ledger
        tchapter = chapter.replace(**tuning_params({}, THESIS_FILTER))
        extra = {}
        for name, fn in COMPARISONS.items():
            if name in chapter.compare and name in LEDGER_COMPARISONS:
                extra.update(fn(tchapter, th)[0])
        out["thesis_filter"] = {**th.metrics, **extra}
    return out, {label: r.table for label, r in runs.items()}


THESIS_FILTER = "thesis's filter"
"""The label of the thesis's own filter in :data:`TUNING_RUNS`."""

LEDGER_COMPARISONS = ("high_flow", "flow_levels", "outage_swap", "switched_vs_single")
"""The comparisons whose metrics the claims ledger reads; the ``tuning`` comparison repeats them on the
thesis's filter (``thesis_filter`` in the metrics), so the ledger judges the thesis's claims on its own filter."""


def tuning_params(p, label):
    """Study parameters ``p`` changed to the filter ``label`` of :data:`TUNING_RUNS` (other filters' knobs reset)."""
    from mpdlib.studies.tuning import unset_params
    kw = TUNING_RUNS[label]
    extra = {} if kw["design_model"] == "compressible" else {"model_beta_pa": None, "model_alpha_per_k": None,
                                                             "model_tau_s": None}
    return {**p, **extra, **unset_params(kw["tuning"]), **kw}


def own_filter(p):
    """The label in :data:`TUNING_RUNS` of the filter study ``p`` (a dict) runs, or None if it is none of them."""
    from mpdlib.studies.tuning import resolve
    tun = resolve(p)
    return next((label for label, kw in TUNING_RUNS.items()
                 if kw["design_model"] == p["design_model"] and kw["tuning"] == tun), None)


def fusion_modes(chapter, res):
    """The four fusion modes of late BHP on the chapter's run (:mod:`mpdlib.analysis.fusioncompare`)."""
    from mpdlib.analysis.fusioncompare import best_match, compare_fusion
    p = variant_params(tuning_params(chapter.study_params(), THESIS_FILTER))   # the thesis's filter: what 6.4 describes
    p.pop("fusion")
    rows = compare_fusion(p, cache={})
    return {"fusion_comparison": rows, "fusion_best_match": best_match(rows)}, rows


COMPARISONS = {
    "high_flow": high_flow,
    "flow_levels": flow_levels,
    "outage_swap": outage_swap,
    "switched_vs_single": switched_vs_single,
    "compressible": compressible,
    "friction_variants": friction_variants,
    "tuning": tuning,
    "fusion_modes": fusion_modes,
}
"""The comparisons by name, in the order a page shows them."""


@dataclass(frozen=True)
class EstimationChapter(StudyConfig):
    """An estimation chapter: its study's parameters and the comparisons its page adds."""

    KIND = "chapter"

    compare: list = param([], "comparisons the page adds (mpdlib.analysis.comparisons)", kind="names",
                          choices=tuple(COMPARISONS))

    def study_params(self):
        """The parameters of the chapter's study (without ``compare``)."""
        p = self.asdict()
        p.pop("compare")
        return p


def run_comparisons(chapter, res):
    """Every comparison the chapter asks for, in page order: ``({name: data}, extra metrics)``.

    ``variants`` is always among the metrics (empty without the friction variants).
    """
    data, extra = {}, {"variants": {}}
    for name, fn in COMPARISONS.items():
        if name in chapter.compare or (name == "tuning" and chapter.plant == "wellsim"):
            metrics, data[name] = fn(chapter, res)
            extra.update(metrics)
    return data, extra
