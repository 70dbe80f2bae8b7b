"""The estimation chapters' comparisons (mpdlib.analysis.comparisons) and page text (mpdlib.report.estimationpage)."""

import numpy as np
import pytest

from mpdlib.analysis.comparisons import COMPARISONS, VARIANT_LABELS, EstimationChapter, run_comparisons
from mpdlib.report import estimationpage as page
from mpdlib.studies.estimation import StudyResult, run_study


def _table(t, q, err):
    """A hand-made results table: flows and a BHP error, everything else irrelevant."""
    return {"t_s": np.asarray(t, float), "q_in_lpm": np.asarray(q, float),
            "bhp_true_bar": np.zeros(len(t)), "bhp_est_bar": np.asarray(err, float)}


def test_high_flow_takes_the_largest_error_at_800_lpm_after_300_s():
    t = np.arange(0, 1000.0)
    q = np.where(t < 500, 1200.0, 600.0)
    err = np.where(t < 300, 9.0, np.where(t < 500, -2.5, 7.0))   # 9 bar before 300 s, 7 bar at 600 l/min: ignored
    res = StudyResult(_table(t, q, err), {}, {})
    m, _ = COMPARISONS["high_flow"](EstimationChapter(), res)
    assert m == {"bhp_max_at_800lpm_and_above_bar": 2.5}


def test_flow_levels_per_level_inside_the_first_bhp_outage():
    t = np.arange(0, 600.0)
    q = np.where(t < 200, 1200.0, np.where(t < 400, 400.0, 150.0))
    err = np.where(q == 1200.0, 1.0, np.where(q == 400.0, -3.0, 6.0))
    err[450] = 8.0
    chapter = EstimationChapter(bhp_outages_s=[[100.0, 500.0]], compare=["flow_levels"])
    m, rows = COMPARISONS["flow_levels"](chapter, StudyResult(_table(t, q, err), {}, {}))
    assert m["long_outage_levels"] == {150.0: 8.0, 400.0: 3.0, 1200.0: 1.0}
    assert [r[:2] for r in rows] == [[150.0, 100], [400.0, 200], [1200.0, 100]]
    assert rows[1][2] == pytest.approx(3.0)
    text = page.flow_levels_text(m, rows)
    assert "8.00 bar below 400 l/min and 1.00 bar at 800 l/min" in text and "**reproduced in our well**" in text


def test_outage_swap_runs_the_same_windows_on_the_other_sensor():
    kw = dict(t_end_s=400.0, pout_outages_s=[[100.0, 200.0]], bhp_interval_s=30.0, bhp_delay_s=30.0)
    chapter = EstimationChapter(**kw, compare=["outage_swap"])
    res = run_study(**kw)
    m, alt = COMPARISONS["outage_swap"](chapter, res)
    c = m["outage_comparison"]
    assert c["other_sensor"] == "bhp" and alt.params["bhp_outages_s"] == [[100.0, 200.0]]
    assert alt.params["pout_outages_s"] == []
    assert c["this_max_bar"] == res.metrics["outages"][0]["bhp_max_bar"]
    assert c["other_max_bar"] == alt.metrics["outages"][0]["bhp_max_bar"]


def test_friction_variants_change_one_thing_each_and_have_stable_keys():
    chapter = EstimationChapter(t_end_s=600.0, compare=["friction_variants"])
    res = run_study(**chapter.study_params())
    data, extra = run_comparisons(chapter, res)
    runs = data["friction_variants"]
    assert list(runs) == ["this", "unscaled", "tiny_friction_prior", "level_steps"]
    assert runs["this"] is res
    assert runs["unscaled"].params["scaled"] is False and runs["tiny_friction_prior"].params["fric_std_rel"] == 1e-3
    assert runs["level_steps"].params["flow_profile"] == "level_steps"
    assert extra["variant_labels"] == VARIANT_LABELS and set(extra["variants"]) == set(runs)
    # scaling changes the conditioning, not the answer
    assert abs(runs["unscaled"].metrics["fqref_est_final_bar"] - res.metrics["fqref_est_final_bar"]) < 1e-6
    assert "σ₀(friction) = 0.1 %" in page.variants_text(res.metrics, runs)


def test_no_variants_against_the_well_and_no_comparison_unless_asked():
    chapter = EstimationChapter(plant="wellsim", compare=["friction_variants"], t_end_s=20.0, wellsim_cells=20)
    res = run_study(**chapter.study_params())
    data, extra = run_comparisons(chapter, res)
    assert data["friction_variants"] == {} and extra["variants"] == {}
    # every high-fidelity chapter adds the tuning comparison: the thesis's filter and the model-error states
    assert set(data) == {"friction_variants", "tuning"}
    comp = extra["tuning_comparison"]
    assert "thesis's filter" in comp and all(0.0 <= v["bhp_coverage_2sigma"] <= 1.0 for v in comp.values())
    # and the thesis's own filter's full metrics, which the claims ledger reads
    assert extra["thesis_filter"]["tuning"] == "thesis"
    assert extra["thesis_filter"]["bhp_coverage_2sigma"] == comp["thesis's filter"]["bhp_coverage_2sigma"]
    assert run_comparisons(EstimationChapter(t_end_s=20.0), res) == ({}, {"variants": {}})


def test_a_chapter_refuses_an_unknown_comparison():
    with pytest.raises(ValueError, match=r"compare\[0\] = 'everything' is not allowed"):
        EstimationChapter(compare=["everything"])


def test_page_text_reports_the_run():
    r = run_study(t_end_s=300.0, bhp_interval_s=30.0, bhp_delay_s=30.0)
    p = r.params
    text = page.what_we_ran(p, 1.23)
    assert "every 30 s and 30 s late, fused in mode `rollback`" in text and "took 1.23 s" in text
    table = page.results_table(r.metrics)
    assert f"{r.metrics['n_bhp_arrivals']} / {r.metrics['n_rollbacks']}" in table
    # a band the run never entered says so, never "nan"; and every row keeps its two cells
    m = {**r.metrics, "bhp_rmse_below_80lpm_bar": float("nan"), "bhp_max_below_80lpm_bar": float("nan")}
    table = page.results_table(m)
    assert "nan" not in table and "— (no step in that band)" in table
    assert {ln.count("|") for ln in table.splitlines() if ln.startswith("|")} == {3}
    assert "Between BHP arrivals" in page.verdicts(p, r.table, r.metrics)
