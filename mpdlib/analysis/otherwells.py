"""The thesis's "other wells" question (section 9.2), across the shipped wells.

"Test the model against other wells to see if the model will give better
approximations in wells where the bottom hole pressure alter more when the flow
is increased." For each well and each system it runs, this module takes the
well's **friction share**, the friction at 1000 l/min of its high-fidelity model
over its hydrostatic BHP at rest, and runs the thesis's estimation cases on it:

* ``continuous``: BHP every second;
* ``delayed``: BHP every 30 s, 30 s late;
* ``gated``: as delayed, and no BHP below 400 l/min.

Each case runs against the well's high-fidelity model (the realistic test: the
friction has no "true" linear factor there, so the estimate is compared with
the well's own friction at 1000 l/min) and against its design model (the
thesis's chapter-6 test, where the friction factor has a truth). The Cramér–Rao
bound of the friction after ``t_id_s`` (:func:`mpdlib.analysis.identifiability.friction_bound`)
says what any estimator could reach on that well's design model.

Convergence of ``F_a`` at normal flow: the filter's friction at 1000 l/min ends
within :data:`CONVERGED_REL` of the truth (design plant) or of the well's own
friction (high-fidelity well), with a relative standard deviation below the same.
"""

from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.analysis.identifiability import friction_bound
from mpdlib.studies.estimation import run_study
from mpdlib.studies.schema import Schema, param
from mpdlib.wells import load_well, shipped
from mpdlib.wells.derive import static_numbers

CASES = {"continuous": dict(bhp_interval_s=1.0, bhp_delay_s=0.0),
         "delayed": dict(bhp_interval_s=30.0, bhp_delay_s=30.0),
         "gated": dict(bhp_interval_s=30.0, bhp_delay_s=30.0, bhp_min_flow_lpm=400.0)}
"""The thesis's estimation cases (7.1, 7.2.1 and figure 7.8)."""

CONVERGED_REL = 0.05
"""Relative error and relative standard deviation below which ``F_a`` counts as converged."""


@dataclass(frozen=True)
class OtherWellsChapter(Schema):
    """Parameters of the ``other-wells`` chapter."""

    KIND = "other-wells"

    wells: list = param(list(shipped()), "the wells: shipped names or paths to well files", kind="any")
    t_end_s: float = param(3000.0, "length of every run (the nominal profile)", "s", lo=600.0, hi=1e5)
    t_id_s: float = param(1800.0, "horizon of the Cramér–Rao bound", "s", lo=60.0, hi=1e5)
    seed: int = param(1, "seed of the sensor (and design-plant) noise", lo=0)
    wellsim_cells: int = param(100, "control volumes of the high-fidelity wells", lo=4, hi=5000)

    def check(self):
        if isinstance(self.wells, str) or not self.wells:
            raise ValueError(f"wells = {self.wells!r} must be a non-empty list of well names or paths")
        for w in self.wells:
            load_well(w)


def friction_share(spec, system, n_cells=100):
    """The well's friction at 1000 l/min, its hydrostatic BHP at rest (bar) and their ratio, at its start level."""
    s = static_numbers(spec, system, n_cells)
    fric, bhp0 = units.pa_to_bar(s["friction"]), units.pa_to_bar(s["bhp_rest"])
    return {"friction_bar": float(fric), "bhp_static_bar": float(bhp0), "share": float(fric / bhp0)}


def _case_metrics(r, ref_bar):
    m = r.metrics
    est, sd = m["fqref_est_final_bar"], m["fqref_std_final_bar"]
    err = (est - ref_bar) / ref_bar
    return {"bhp_rmse_after_300s_bar": _rmse_after(r.table, 300.0), "bhp_max_steady_bar": m["bhp_max_steady_bar"],
            "bhp_max_low_flow_bar": m["bhp_max_low_flow_bar"], "bhp_max_high_flow_bar": m["bhp_max_high_flow_bar"],
            "fqref_est_final_bar": est, "fqref_std_final_bar": sd, "fqref_err_final_rel": float(err),
            "fqref_std_final_rel": float(sd / ref_bar),
            "fa_converged": bool(abs(err) < CONVERGED_REL and sd / ref_bar < CONVERGED_REL)}


def _rmse_after(tab, t0):
    e = (tab["bhp_est_bar"] - tab["bhp_true_bar"])[tab["t_s"] >= min(t0, tab["t_s"][-1])]
    return float(np.sqrt(np.mean(e ** 2)))


def run_well(name, system, t_end_s=3000.0, t_id_s=1800.0, seed=1, wellsim_cells=100):
    """Every case on one well and system: its friction share, the runs' metrics and the friction's bound.

    Returns a dict with ``well``, ``system``, ``share`` (:func:`friction_share`),
    ``wellsim`` and ``design`` (case -> metrics: BHP errors, the final friction at
    1000 l/min against the well's own friction or the design plant's truth, and
    whether it converged) and ``crlb_rel`` (case -> the relative bound after
    ``t_id_s`` on the design model, continuous and delayed).
    """
    spec = load_well(name)
    spec.check_system(system)
    share = friction_share(spec, system, wellsim_cells)
    base = dict(well=name, system=system, t_end_s=t_end_s, seed=seed)
    out = {"well": spec.name, "system": system, "share": share, "wellsim": {}, "design": {}, "crlb_rel": {}}
    cache = {}
    for case, tel in CASES.items():
        r = run_study(**base, **tel, plant="wellsim", wellsim_cells=wellsim_cells, cache=cache)
        out["wellsim"][case] = _case_metrics(r, share["friction_bar"])
        d = run_study(**base, **tel)
        out["design"][case] = _case_metrics(d, d.metrics["fqref_true_final_bar"])
    for case in ("continuous", "delayed"):
        b = friction_bound(process_noise="plant", times=[t_id_s], **{**base, "t_end_s": t_id_s}, **CASES[case])
        out["crlb_rel"][case] = float(b.friction_rel()[-1])
    return out


def run_chapter(cfg):
    """:func:`run_well` for every well of the chapter and every system each runs, in order."""
    rows = []
    for name in cfg.wells:
        for system in load_well(name).systems():
            rows.append(run_well(name, system, cfg.t_end_s, cfg.t_id_s, cfg.seed, cfg.wellsim_cells))
    return rows


def answer(rows):
    """The numbers behind the page's answer: how errors and convergence move with the friction share.

    Returns a dict: ``by_share`` (the rows' labels sorted by share), the rank
    correlation (Spearman) between share and the delayed-case BHP error on the
    high-fidelity well and the delayed-case friction error there, the wells whose
    ``F_a`` converges on each plant (delayed BHP), and the largest and smallest share.
    """
    from scipy.stats import spearmanr
    label = [f"{r['well']} ({r['system'].upper()})" for r in rows]
    share = np.array([r["share"]["share"] for r in rows])
    bhp = np.array([r["wellsim"]["delayed"]["bhp_rmse_after_300s_bar"] for r in rows])
    ferr = np.array([abs(r["wellsim"]["delayed"]["fqref_err_final_rel"]) for r in rows])
    crlb = np.array([r["crlb_rel"]["delayed"] for r in rows])
    rho = lambda a, b: float(spearmanr(a, b).statistic) if len(a) > 2 else float("nan")  # noqa: E731
    order = np.argsort(share)
    return {"by_share": [label[i] for i in order], "share_pct": {label[i]: 100 * share[i] for i in order},
            "spearman_share_vs_bhp_rmse": rho(share, bhp), "spearman_share_vs_friction_err": rho(share, ferr),
            "spearman_share_vs_crlb": rho(share, crlb),
            "converged_wellsim": [lab for lab, r in zip(label, rows) if r["wellsim"]["delayed"]["fa_converged"]],
            "converged_design": [lab for lab, r in zip(label, rows) if r["design"]["delayed"]["fa_converged"]]}

