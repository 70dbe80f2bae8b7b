"""Table and text of the fusion-mode comparison (:mod:`mpdlib.analysis.fusioncompare`).

Both take the ``{mode: row}`` of :func:`~mpdlib.analysis.fusioncompare.compare_fusion`;
every number they show is one of the rows' (edge units: bar, m, kg/m^3),
formatted to 3 significant digits, "—" where a run has none.
"""

import math

from mpdlib.analysis.fusioncompare import best_match, thesis_features
from mpdlib.registry import PLANTS
from mpdlib.report.tables import fmt, markdown_table
from mpdlib.validate import check_choice

PLANT_LABELS = {"design": "design model", "wellsim": "high-fidelity well"}
"""How the text names each plant."""

CONSISTENT_COVERAGE_2SIGMA = math.erf(2.0 / math.sqrt(2.0))
"""The ``±2σ`` coverage of a consistent filter with Gaussian errors (0.954)."""

TABLE_COLUMNS = [
    ("bhp_rmse_bar", "BHP RMSE [bar]"), ("bhp_rmse_high_flow_bar", "BHP RMSE, q ≥ 400 [bar]"),
    ("bhp_coverage_2sigma", "BHP ±2σ coverage"), ("bhp_std_mean_bar", "mean BHP σ [bar]"),
    ("bhp_jump_arrival_bar", "BHP jump at arrivals [bar]"), ("bhp_jump_other_bar", "BHP change elsewhere [bar]"),
    ("bhp_jump_ratio", "ratio"), ("h_err_final_m", "final h error [m]"),
    ("rho_err_final_kgm3", "final ρ_a error [kg/m³]"), ("bhp_max_steady_bar", "max BHP error, steady flow [bar]"),
    ("bhp_err_ramp_down_bar", "mean BHP error, ramp-down [bar]"),
]
"""The row keys the table shows and their headers, in column order."""


def fusion_table(results):
    """A Markdown table, one row per mode: the numbers of :data:`TABLE_COLUMNS` and the features matched.

    Parameters
    ----------
    results : dict
        ``{mode: row}`` (:func:`~mpdlib.analysis.fusioncompare.compare_fusion`).
    """
    headers = ["fusion"] + [h for _, h in TABLE_COLUMNS] + ["thesis features matched"]
    rows = []
    for mode, row in results.items():
        feats = thesis_features(row)
        n = sum(f["match"] for f in feats.values())
        vals = [_num(row.get(k)) for k, _ in TABLE_COLUMNS]
        rows.append([f"`{mode}`"] + vals + [f"{n} of {len(feats)}"])
    return markdown_table(headers, rows)


def _num(v):
    """A row value as a float for :func:`~mpdlib.report.tables.fmt` (NaN for None)."""
    return float("nan") if v is None else float(v)


def _feature(f):
    """``"label (value unit)"``; the jump ratio reads ``"(3.95×)"``."""
    sep = "" if f["unit"] == "×" else " "
    return f"{f['label']} ({fmt(f['value'])}{sep}{f['unit']})"


def fusion_text(results, plant):
    """A short paragraph: which reading matches section 6.4.1's description best, and the pseudo mode's coverage.

    Parameters
    ----------
    results : dict
        ``{mode: row}`` (:func:`~mpdlib.analysis.fusioncompare.compare_fusion`).
    plant : {"design", "wellsim"}
        The plant the runs were against (named in the text).
    """
    check_choice("plant", plant, tuple(PLANTS))
    best = best_match(results)
    modes = best["modes"]
    feats = thesis_features(results[modes[0]])
    hit = [_feature(f) for f in feats.values() if f["match"]]
    miss = [_feature(f) for f in feats.values() if not f["match"]]
    names = " and ".join(f"`{m}`" for m in modes)
    verb = "matches" if len(modes) == 1 else "match equally"
    text = (f"Against the {PLANT_LABELS.get(plant, plant)}, {names} {verb} the thesis's description of its "
            f"section 6.4 results best: {best['n_matched']} of {best['n_features']} features")
    if len(modes) == 1:
        text += (f" ({'; '.join(hit)}" if hit else " (none") + (f"; not: {'; '.join(miss)})" if miss else ")")
    others = [f"`{m}` {c}" for m, c in best["counts"].items() if m not in modes]
    if others:
        text += f"; the other modes match {', '.join(others)}"
    text += "."
    if "pseudo" in results:
        p = results["pseudo"]
        cov = [f"`{m}` {fmt(_num(r.get('bhp_coverage_2sigma')))}" for m, r in results.items() if m != "pseudo"]
        sd = [f"`{m}` {fmt(_num(r.get('bhp_std_mean_bar')))} bar" for m, r in results.items() if m != "pseudo"]
        text += (f" The pseudo-measurements of `pseudo` leave the estimate where it is but shrink its covariance "
                 f"at every step without a sample: the filter's mean BHP σ is "
                 f"{fmt(_num(p.get('bhp_std_mean_bar')))} bar" + (f" ({', '.join(sd)})" if sd else "")
                 + f", and its ±2σ interval covers the true BHP at a fraction "
                 f"{fmt(_num(p.get('bhp_coverage_2sigma')))} of the steps after the warm-up"
                 + (f" ({', '.join(cov)}" if cov else " (") + (", " if cov else "")
                 + f"a consistent filter {fmt(CONSISTENT_COVERAGE_2SIGMA)}).")
    text += (" These runs use the thesis's own filter (the incompressible design model, no model-error state; "
             "`mpdlib.analysis.comparisons.fusion_modes`), the filter whose results that section describes, "
             "whatever filter the page's own run uses: where the two differ, the `rollback` row is not the page's "
             "run, and its numbers are not those of the page's other tables.")
    return text

