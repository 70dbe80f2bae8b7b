"""The summary-box items of the chapters that are not estimation or control runs: verdicts follow the numbers."""

import pytest

from mpdlib.report import chaptersummaries as cs


def _well(mass=1e-15, grid=0.01, cal=1670.0):
    return {"mass_rel_err_agr": mass, "mass_rel_err_ors": -mass, "grid_bhp_diff_max_agr_bar": grid,
            "grid_bhp_diff_max_ors_bar": grid / 2, "calibration_bhp_agr_bar": cal, "calibration_bhp_ors_bar": 1670.0}


@pytest.mark.parametrize("kw, verdict", [({}, "verified"), ({"mass": 1e-6}, "a check failed"),
                                         ({"grid": 0.6}, "a check failed"), ({"cal": 1672.0}, "a check failed")])
def test_the_well_model_is_verified_only_when_every_check_holds(kw, verdict):
    (it,) = cs.well_model(_well(**kw), 1670.0)
    assert it["verdict"] == verdict and it["section"] == "7" and "1670 bar" in it["number"]


def test_pressure_drop_names_both_riser_fluids_and_the_window():
    side = {"q_lpm": 1000.0, "dbhp_mudlog_bar": -1.0, "max_abs_dbhp_fitted_bar": 0.5, "compressibility_bar": -60.0,
            "temperature_bar": 44.0}
    (it,) = cs.pressure_drop({"agr": side, "ors": {**side, "dbhp_mudlog_bar": 2.0}})
    assert "-1.0 bar (seawater) and +2.0 bar (air)" in it["number"]
    assert it["verdict"] == "the mud-log model is inside the window" and "±2.5 bar" in it["why"]
    (it,) = cs.pressure_drop({"agr": side, "ors": {**side, "dbhp_mudlog_bar": 6.3}})
    assert it["verdict"] == "the mud-log model misses the window"


def test_monte_carlo_uses_the_one_efficiency_rule():
    s = {"friction_rmse_final_bar": 0.0187, "crlb_plant_final_bar": 0.0108, "nis_mean_per_dim": 1.0}
    (it,) = cs.monte_carlo({"nominal (continuous BHP) / default": s, "nominal (continuous BHP) / matched": s})
    assert "(1.73×)" in it["number"] and it["verdict"].startswith("not efficient")
    (it,) = cs.monte_carlo({"x / default": {**s, "friction_rmse_final_bar": 0.0110}})
    assert it["verdict"] == "close to efficient"


def test_consistency_names_the_tunings_and_refuses_an_empty_summary():
    summ = {("agr", "mud pulse", "thesis"): {"all": {"bhp_coverage_2sigma": 0.42}},
            ("agr", "mud pulse", "flow_bias"): {"all": {"bhp_coverage_2sigma": 0.96}},
            ("agr", "continuous", "thesis"): {"all": {"bhp_coverage_2sigma": 0.99}}}
    (it,) = cs.consistency(summ)
    assert "42 % of the time with the thesis's filter" in it["number"]
    assert it["verdict"] == "the band holds with the flow-dependent model-error state"
    with pytest.raises(ValueError, match="telemetry='mud pulse'"):
        cs.consistency({k: v for k, v in summ.items() if k[1] == "continuous"})


def test_the_ledger_box_counts_outcomes():
    rows = [{"verdict": "reproduced in our well", "outcome": "confirmed"},
            {"verdict": "contradicted", "outcome": "contradicted"},
            {"verdict": "partly reproduced in our well", "outcome": "differs"}]
    (it,) = cs.claims_ledger(rows)
    assert it["verdict"] == "1 of 3 hold, 1 in part, 1 do not" and it["number"].startswith("3 claims: ")


def test_control_summary_counts_targets_met():
    docs = {"a": {"parameters": {"scenario": "connection", "conn_band_bar": 2.5},
                  "metrics": {"runs": {"planned_estimated_gated": {"max_abs_dev_bar": 1.2}}}},
            "b": {"parameters": {"scenario": "tracking"},
                  "metrics": {"runs": {"estimated": {"fraction_outside_2p5_bar": 0.5}}}}}
    (it,) = cs.control_summary(docs, "**On our own high-fidelity well:** x")
    assert it["verdict"] == "1 of 2 control chapters meet their target" and it["number"] == "x"
