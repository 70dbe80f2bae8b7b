"""Page helpers of mpdlib.report: glue, the well-model's pump-stop sentences, the identifiability tables."""

import numpy as np
import pytest

from mpdlib.analysis.identsweeps import CONSTANT
from mpdlib.report import glue as G
from mpdlib.report import identpage as page
from mpdlib.report.wellpage import pump_stop_sentences


@pytest.fixture
def glued(monkeypatch):
    import myst_nb
    got = {}
    monkeypatch.setattr(myst_nb, "glue", lambda name, v, display=True: got.__setitem__(name, (v, display)))
    return got


def test_glue_tree_names_nested_values_and_skips_metrics_and_arrays(glued):
    G.glue_tree("p", {"a": np.float64(1.5), "b": {"c": "x", "metrics": {"m": 1}}, "arr": np.zeros(2), "n": 3})
    assert glued == {"p.a": (1.5, False), "p.b.c": ("x", False), "p.n": (3, False)}
    assert type(glued["p.a"][0]) is float                      # numpy scalars as Python numbers
    G.glue(x=np.int64(2))
    assert glued["x"] == (2, False)
    G.glue_table("t", ["h"], [[1.23456]], nd=2)
    assert glued["t"][0].data == "| h |\n|---|\n| 1.2 |"      # nd significant digits


def _stop(min_bar, after_bar):
    return {"standpipe_min_bar": min_bar, "bhp_after_bar": after_bar}


def test_pump_stop_sentences_follow_the_numbers():
    s = pump_stop_sentences({"agr": _stop(0.02, 1e-4), "ors": _stop(5.0, -2e-3)}, 3000.0, 1800.0, 1.013)
    assert "falls below the rig pressure (1.013 bar)" in s["standpipe"]
    assert "back at its value before the stop" in s["tail"]
    s = pump_stop_sentences({"agr": _stop(2.0, 0.5), "ors": _stop(5.0, 0.0)}, 3000.0, 1800.0, 1.013)
    assert s["standpipe"] == "stays above the rig pressure"
    assert "1200 s after the restart command" in s["tail"] and "+0.500" in s["tail"]


def test_identifiability_rows_by_hand():
    cases = {"names": ["a", "b"], "table": {"continuous": [(0.5, 0.05, None), (2.0, 0.2, None)],
                                            "delayed": [(1.0, 0.1, None), (3.0, 0.3, None)]}}
    assert page.case_rows(cases, 0.1) == [["a", "0.5", "5.00 %", "**yes**", "1", "10.00 %", "**yes**"],
                                          ["b", "2", "20.00 %", "**no**", "3", "30.00 %", "**no**"]]
    models = {"linear": {"continuous_F1000_bar": 0.5, "continuous_increment_bar": 0.4, "delayed_F1000_bar": 1.0,
                         "delayed_increment_bar": 0.9}}
    assert page.friction_model_rows(models, 5.0) == [["linear", 0.5, 10.0, 0.4, 1.0, 20.0, 0.9]]
    ratio = {"needed_pct": {(CONSTANT, "continuous"): float("nan")},
             "rel": {(CONSTANT, "continuous"): np.array([0.5, 0.3])}}
    nq, hf = page.ratio_texts(ratio, 0.004, None)
    assert "stays above the target" in nq and "30.0 %" in nq and hf == ""
    ratio["needed_pct"][(CONSTANT, "continuous")] = 2.0
    nq, hf = page.ratio_texts(ratio, 0.004, {"continuous": 0.001, "delayed": 0.002})
    assert "from a ratio of 2 %, 5× the design plant's" in nq and "0.100 % (continuous)" in hf


def test_low_flow_verdict_has_a_band_around_its_threshold():
    """The one low-flow rule (mpdlib.analysis.claims): reproduced above 2.5×, not below 1.5×, partly between."""
    from mpdlib.analysis.claims import _low_flow_in
    ev = _low_flow_in("x")
    word = lambda r: ev({"x": {"bhp_max_below_80lpm_bar": r, "bhp_max_high_flow_bar": 1.0}})[1]  # noqa: E731
    assert word(2.6) == "confirmed" and word(1.4) == "contradicted"
    for r in (1.6, 2.0, 2.05, 2.4):          # the ratios on both sides of 2 that flipped with the laminar law
        assert word(r) == "differs"


def test_pump_stop_page_tables_and_metrics_follow_the_study():
    from mpdlib.analysis.verification import pumpstop
    from mpdlib.plant.wellsim import WellSimulator
    from mpdlib.report.wellpage import pump_stop_page
    q = 1000.0 / 60000
    study = pumpstop.pump_stop_study(("agr", "ors"), 12, q, 400, 50.0, 300.0, 1000.0)
    info = {s: WellSimulator(s, n_cells=12).info() for s in ("agr", "ors")}
    page = pump_stop_page(study, info, 400.0, 1.0)
    heads, rows, nd = page["tables"]["sens.table"]
    assert len(heads) == 5 and [r[0] for r in rows] == [v[1] for v in pumpstop.SENSITIVITY] and nd == 4
    trapped = [r[3] for r in rows[:3]]                       # ORS, default and the two smoothing widths
    assert page["metrics"]["trapped_q_eps_spread_ors_bar"] == max(trapped) - min(trapped)
    assert page["values"]["spread"]["ors"] == page["metrics"]["trapped_q_eps_spread_ors_bar"]
    heads, rows, _ = page["tables"]["conn.table"]
    assert [r[1] for r in rows[:3]] == ["DSV", "no valve", "no valve, h = 1000 m"] and len(rows) == 6
    assert rows[2][4] == page["metrics"]["string_drained_max_low_level_agr_m"] > 100.0
    assert page["tables"]["stop.table"][1][1][0] == "ORS"
    assert page["values"]["h_low"] == 1000.0 and "standpipe" in page["values"] and "tail" in page["values"]
    assert "pump_stop_bit_flow_lag_down_agr_s" in page["metrics"]


def test_identifiability_values_by_hand():
    from mpdlib.report.identpage import excitation_values, telemetry_values
    emap = {"worst_period_s": 60.0, "period_spread": 3.0, "worst_period_rel": 0.2, "best_period_rel": 0.05}
    line = {"no_excitation_rel": {"continuous": 0.5}, "min_amplitude_lpm": {
        ("continuous", "sine"): 10.0, ("continuous", "square"): 8.0, ("delayed", "sine"): 20.0, ("delayed", "square"): 15.0}}
    op = {"point": {"continuous": {"sigma_bar": 0.1, "rel": 0.02}, "delayed": {"sigma_bar": 0.3, "rel": 0.06}}}
    v = excitation_values(emap, line, op, {"friction_rel": 0.3})
    assert v["r0_c_pct"] == 50.0 and v["fric_prior_pct"] == 30.0 and v["amin_d_square"] == 15.0
    assert v["thesis_d_pct"] == 6.0 and v["thesis_c_bar"] == 0.1 and v["alias"].startswith("A period of twice")
    assert excitation_values({**emap, "worst_period_s": 90.0}, line, op, {"friction_rel": 0.3})["alias"] == ""
    rel = {("nom", 0.0): [0.01, 0, 0, 0.03, 0.5], ("nom", 30.0): [0, 0, 0, 0.04], ("nom", 600.0): [0, 0, 0, 0.2]}
    gate = {"rel": {"nom": {"ungated": 0.1, "gated": 0.2}, "sine": {"ungated": 0.05, "gated": 0.07}}}
    t = telemetry_values({"rel": rel, "intervals_s": [1.0, 300.0]}, gate,
                         {"curves": {0.0: {"t_to_target": 600.0}, 30.0: {"t_to_target": 900.0}}}, "nom", "sine")
    assert (t["tel_1"], t["tel_30"], t["tel_last"], t["tel_30_30"], t["tel_30_600"]) == (1.0, 3.0, 50.0, 4.0, 20.0)
    assert t["last_interval"] == 300.0 and t["t_cross"] == "600 s (delay 0 s), 900 s (delay 30 s)"
    assert (t["gate_nom_on"], t["gate_sine_off"]) == (20.0, 5.0)


def test_tuning_table_marks_the_chapters_own_filter():
    from mpdlib.report.estimationpage import tuning_text
    row = {"bhp_rmse_high_flow_bar": 0.2, "bhp_rmse_low_flow_bar": 1.0, "bhp_coverage_2sigma": 0.5,
           "h_coverage_2sigma": 0.1, "rho_coverage_2sigma": float("nan"), "nis_bhp_mean": 3.0}
    extra = {"tuning_comparison": {"thesis's filter": row, "compressible model, flow-dependent noise": row}}
    p = {"plant": "wellsim", "design_model": "compressible", "tuning": "auto"}
    text = tuning_text(extra, p)
    assert "**compressible model, flow-dependent noise** (this chapter's)" in text
    assert "holds the true BHP inside its ±2σ 50 % of the time" in text and "nan" not in text
    assert tuning_text({}) == ""
