"""Page sentences and table cells that must add up: human number formatting (report.tables), the control pages'
durations and shares (analysis.controlkpis, analysis.controlsummary, report.controlpage), the estimation pages'
set-ups and horizons (report.estimationpage, report.fusionpage), the Monte-Carlo efficiency rule (report.mcpage),
and the other pages' numbers (frictionsummary, ukfpage, wcpage). Every expected string is worked by hand."""

import math
import re
from types import SimpleNamespace

import numpy as np
import pytest

from mpdlib.analysis import controlkpis as kp
from mpdlib.report.tables import fmt, markdown_table


# --------------------------------------------------------------------------- numbers for people
@pytest.mark.parametrize("v, nd, want", [
    (16563.2, 4, "16560"),        # nd significant digits, no "1.656e+04"
    (16563.2, 3, "16600"),
    (83067.5, 4, "83070"),
    (1000.0, 3, "1000"),          # not "1e+03"
    (8501.0, 4, "8501"),
    (12540.0, 3, "12540"),        # not "1.254e+04"
    (182090.4, 4, "182100"),
    (435276.4, 3, "435000"),      # not "4.35e+05"
    (15704.0, 3, "15704"),        # a whole number of seconds: exactly
    (17001.0, 4, "17001"),
    (12.334665, 4, "12.33"),
    (0.0309332, 4, "0.03093"),
    (0.5, 3, "0.5"),              # no trailing zeros
    (1.0, 3, "1"),
    (-18.077, 5, "-18.077"),
    (0.001, 3, "0.001"),          # the lower end of the fixed range
    (0.00099996, 3, "0.001"),     # rounds into it
    (999999.7, 3, "1000000"),     # just below the upper end
    (1.293e6, 4, "1.293e+06"),    # very large: a power of ten
    (3.41e7, 3, "3.41e+07"),
    (1e-5, 3, "1e-05"),           # very small: a power of ten, no "1.00e-05"
    (1e-4, 3, "1e-04"),
    (-6.7522e-05, 5, "-6.7522e-05"),
    (0.0, 3, "0"),
    (-0.0, 3, "0"),               # never "-0"
    (np.float64(2.5), 3, "2.5"),
    (7, 3, "7"),                  # integers exactly
    (np.int64(123456789), 3, "123456789"),
    (None, 3, "—"),
    (float("nan"), 3, "—"),
    (np.float64("inf"), 3, "—"),
    (True, 3, "True"),
    ("band", 3, "band"),
])
def test_fmt_writes_numbers_for_people(v, nd, want):
    assert fmt(v, nd) == want


def test_fmt_never_uses_an_exponent_between_1e_minus_3_and_1e6():
    for x in np.r_[np.geomspace(1e-3, 9.99e5, 400), -np.geomspace(1e-3, 9.99e5, 37)]:
        for nd in (1, 2, 3, 4, 6):
            s = fmt(float(x), nd)
            assert "e" not in s, (x, nd, s)
            decimals = nd - 1 - math.floor(math.log10(abs(x)))              # nd significant digits
            assert abs(float(s) - x) <= 0.5 * 10.0 ** -decimals * (1 + 1e-9), (x, nd, s)


def test_a_table_shows_the_rounding_noise_of_a_difference_as_zero():
    rows = [[0.0, 2.2737e-13, 6.7e-05], [100.0, 16.06, 3.2e-05], [2000, -4.5475e-13, -1.0e-05]]
    lines = markdown_table(["q [l/min]", "Δ fitted [bar]", "Δ friction [bar]"], rows, nd=5).splitlines()
    assert lines[2:] == ["| 0 | 0 | 6.7e-05 |", "| 100 | 16.06 | 3.2e-05 |", "| 2000 | 0 | -1e-05 |"]
    # a column of tiny values keeps them: they are the data, not noise next to a large value
    assert markdown_table(["err"], [[2.22e-16], [6.66e-16]]).splitlines()[2:] == ["| 2.22e-16 |", "| 6.66e-16 |"]


# --------------------------------------------------------------------------- control: durations add up
def _kpis(duration, limit, outside, rmse=1.0, dev=2.0):
    return {"duration_s": duration, "time_at_pump_limit_s": limit, "time_outside_2p5_bar_s": outside,
            "fraction_outside_2p5_bar": outside / duration, "rmse_bar": rmse, "max_abs_dev_bar": dev}


def test_the_tracking_lead_states_shares_of_one_run_that_add_up():
    m = {"thesis_steps": _kpis(8501.0, 6474.0, 6689.0, 12.3, 25.4), "measured": _kpis(12540.0, 10.0, 0.0, 0.12, 0.61),
         "estimated": _kpis(12540.0, 0.0, 188.1, 0.16, 0.82)}
    lead = kp.tracking_verdict(m, 0.014, 0.0047, 5.0, 500.0)
    assert "at a pump limit 76 % of the time (6474 s)" in lead[0]          # 6474 / 8501 = 0.7616
    assert "outside ±2.5 bar 79 % of the time (6689 s)" in lead[0]         # 6689 / 8501 = 0.7868
    assert "2.1× the slower of the two" in lead[0]                         # (5 / 500) / 0.0047 = 2.13
    assert "estimated BHP is outside ±2.5 bar 1.5 % of the time (188 s;" in lead[1]   # 188.1 / 12540 = 1.50 %
    assert "measured BHP 0.0 % (0 s;" in lead[1] and "**within the 15 % target**" in lead[1]
    # every "<n> s" the lead states is at most the run it belongs to
    for text, d in ((lead[0], 8501.0), (lead[1], 12540.0)):
        assert all(float(s) <= d for s in re.findall(r"\((\d+) s", text))


def test_a_time_kpi_longer_than_its_run_is_refused():
    # the slip the reviewer found: "8685 s of the 8500 s run" (a pump-limit time summed over both pumps)
    with pytest.raises(ValueError, match=r"time_at_pump_limit_s = 8685 s is out of range; allowed range "
                                         r"\[0, duration_s = 8501\] s"):
        kp.share(_kpis(8501.0, 8685.0, 100.0), "time_at_pump_limit_s")
    assert kp.share(_kpis(8501.0, 8501.0, 0.0), "time_at_pump_limit_s") == (8501.0, 1.0)
    assert kp.saturation({"thesis_steps": _kpis(1000.0, 250.0, 0.0)}) == {
        "limit_s": 250.0, "fraction": 0.25, "duration_s": 1000.0, "seen": True}


def test_the_summary_claims_state_shares_of_the_run(tmp_path):
    from mpdlib.analysis import controlsummary as cs
    doc = {"parameters": {"system": "ors", "scenario": "tracking"},
           "metrics": {"runs": {"thesis_steps": {**_kpis(8501.0, 6474.0, 6689.0), "iae_bar_s": 1.0,
                                                 "time_outside_5_bar_s": 0.0},
                                "measured": {**_kpis(12540.0, 10.0, 0.0), "iae_bar_s": 785.0,
                                             "time_outside_5_bar_s": 0.0},
                                "estimated": {**_kpis(12540.0, 0.0, 0.0), "iae_bar_s": 999.0,
                                              "time_outside_5_bar_s": 0.0}}}}
    rows = {c[0]: c[1] for c in cs.claims({"control-tracking-ors": doc})}
    assert rows["the pumps saturate (ORS tracking; 8, 9.1)"] == ("thesis's steps, measured BHP: at a pump limit 76 % "
                                                                 "of the run (6474 s)")
    assert rows["beyond the thesis: followable reference on estimated BHP outside ±2.5 bar at most 15 % of the run "
                "(ORS)"] == "0.0 % of the run (0 s)"


def _run(params, well=None):
    return SimpleNamespace(params=params, well=well or {"mud_density_kgm3": {"agr": 1821.66, "ors": 1854.43}})


def test_the_control_page_names_both_mud_densities():
    from mpdlib.report import controlpage
    from mpdlib.studies.controlchapter import ControlChapter
    cfg = ControlChapter.from_params(system="agr", scenario="connection", mud_rho_ref_kgm3=1840.0)
    text = controlpage.mud_text(cfg, _run({}).well)
    assert "pit density set to 1840 kg/m³" in text and "instead of the well file's 1821.66 kg/m³" in text
    assert "the well box above, use 1840 kg/m³" in text and "1680 bar" not in text   # no tracking reason here
    track = ControlChapter.from_params(system="agr", mud_rho_ref_kgm3=1840.0)
    assert "first set point of 1680 bar at 1000 l/min" in controlpage.mud_text(track, _run({}).well, 1680.0)
    assert controlpage.mud_text(ControlChapter.from_params(system="ors"), _run({}).well) == ""


# --------------------------------------------------------------------------- estimation pages
P_SWITCHED = {"switch_edges_lpm": [400.0, 1100.0], "design_model": "incompressible", "tuning": "auto",
              "plant": "wellsim", "friction_init": "fit", "t_end_s": 3000.0}


def _bank(fa, sd, rmse):
    return {"fa_bands_final": fa, "fa_bands_std_final": sd, "bhp_rmse_bar": rmse, "bhp_max_high_flow_bar": 4.6,
            "bhp_max_low_flow_bar": 6.5, "n_switches": 6}


def test_the_switched_page_labels_its_bands_and_the_single_filters_set_up():
    from mpdlib.report.estimationpage import switched_text
    m = _bank([5.28e7, 1.73e7, 1.11e7], [1.02e7, 1.89e6, 2.51e6], 1.05)
    extra = {"single_filter": _bank([], [], 0.411),
             "thesis_filter": {**_bank([3.6e7, 2.2e7, 2.0e7], [3.6e6, 4.4e5, 4.0e5], 0.965),
                               "single_filter": {"bhp_rmse_bar": 0.440}}}
    text = switched_text(P_SWITCHED, m, extra)
    assert "| band 0: q_in < 400 l/min | 5.28e+07 |" in text and "| band 1: 400–1100 l/min |" in text
    assert "| band 2: q_in ≥ 1100 l/min |" in text and "< 0 l/min" not in text
    assert ("incompressible design model, flow_bias tuning, friction started from the friction chapter's fit, "
            "3000 s") in text
    assert "σ/F_a = 22.6 %" in text                              # 2.51e6 / 1.11e7
    assert "1.050 bar against 0.411 bar for the single filter (flow_bias tuning)" in text
    assert "With the thesis's tuning" in text and "σ/F_a = 10.0 %" in text and "0.965 bar against 0.440 bar" in text


def test_the_outage_page_gives_the_thesis_filters_verdict_too():
    from mpdlib.report.estimationpage import outage_swap_text
    extra = {"outage_comparison": {"this_max_bar": 2.031, "other_sensor": "bhp", "other_max_bar": 1.419},
             "thesis_filter": {"outage_comparison": {"this_max_bar": 1.98, "other_sensor": "bhp",
                                                     "other_max_bar": 2.27}}}
    text = outage_swap_text(extra)
    assert "1.419 bar in the windows, against 2.031 bar here (this chapter's filter)" in text
    assert "**reproduced in our well**" in text                               # without p_out 2.031 > without BHP 1.419
    assert "1.980 bar without p_out, 2.270 bar without BHP: not reproduced in our well" in text
    assert "thesis's filter" not in outage_swap_text({"outage_comparison": extra["outage_comparison"]})


def test_the_high_flow_and_flow_level_verdicts_name_their_filter():
    from mpdlib.report.estimationpage import flow_levels_text, high_flow_text
    text = high_flow_text({"bhp_max_at_800lpm_and_above_bar": 4.90,
                           "thesis_filter": {"bhp_max_at_800lpm_and_above_bar": 7.94}})
    assert "4.90 bar with this chapter's filter: **not reproduced in our well**" in text and \
        "it is 7.94 bar: not reproduced in our well" in text
    extra = {"long_outage_levels": {150.0: 4.05, 800.0: 3.85, 1600.0: 4.90},
             "thesis_filter": {"long_outage_levels": {"150.0": 10.19, "800.0": 7.94}}}    # JSON keys are text
    text = flow_levels_text(extra, [[150.0, 371, 3.84, 4.05], [1000.0, 249, 1.54, 3.26]])
    assert "| 1000 | 249 | 1.54 | 3.26 |" in text                 # not "1e+03"
    assert "this chapter's filter, the largest error is 4.05 bar below 400 l/min and 4.90 bar" in text
    assert "thesis's filter on the same run (the claims ledger's numbers), the largest error is 10.19 bar" in text


def _variant(err_rel, h, rho, t_end, std=0.03, est=6.68):
    return SimpleNamespace(params={"t_end_s": t_end}, metrics={
        "fqref_est_final_bar": est, "fqref_std_final_bar": std, "fqref_err_final_rel": err_rel, "h_err_final_m": h,
        "rho_err_final_kgm3": rho, "bhp_rmse_bar": 0.02})


def test_the_friction_variants_state_the_horizon_of_every_figure():
    from mpdlib.report.estimationpage import variants_text
    runs = {"this": _variant(0.0024, 0.07, -0.03, 3000.0), "tiny_friction_prior": _variant(-0.0709, -1.51, 0.57, 3000.0),
            "level_steps": _variant(-0.0257, -0.6, 0.24, 3000.0, std=2.29)}
    text = variants_text(runs["this"].metrics, runs)
    assert "ends 0.24 % from the truth after 3000 s" in text
    assert "it ends 7.1 % off after 3000 s" in text and "section 6.4.1 (h too low, ρ_a too high)" in text
    assert "ends 2.6 % off after 3000 s with σ = 2.29 bar" in text


def test_the_design_model_page_cites_its_own_systems_equations():
    from mpdlib.report.estimationpage import what_we_ran
    from mpdlib.studies.estimation import StudyConfig
    for system, eqs, other in (("agr", "eqs 3.2–3.4", "3.5–3.7"), ("ors", "eqs 3.5–3.7", "3.2–3.4")):
        text = what_we_ran(StudyConfig(system=system).asdict(), 1.0)
        assert eqs in text and other not in text


def test_the_fusion_text_says_whose_filter_the_modes_run():
    from mpdlib.report.fusionpage import fusion_text
    row = {"bhp_jump_ratio": 3.0, "h_err_final_m": -1.0, "rho_err_final_kgm3": 0.5, "bhp_max_steady_bar": 0.1,
           "bhp_coverage_2sigma": 0.9, "bhp_std_mean_bar": 0.07}
    text = fusion_text({"rollback": row}, "wellsim")
    assert "These runs use the thesis's own filter (the incompressible design model, no model-error state" in text


# --------------------------------------------------------------------------- Monte Carlo: a stated efficiency rule
def _batch(final_rel_errors):
    e = np.asarray(final_rel_errors, float)
    x_true = np.zeros((e.size, 2, 3))
    x_true[:, :, 2] = 4e7
    x = x_true.copy()
    x[:, -1, 2] = 4e7 * (1 + e)
    return SimpleNamespace(x=x, x_true=x_true, n_runs=e.size)


def _summary(rmse, crlb, crlb_ekf=0.0251):
    return {"friction_rmse_final_bar": rmse, "crlb_plant_final_bar": crlb, "crlb_ekf_final_bar": crlb_ekf,
            "bhp_rmse_p5_p50_p95_bar": [0.0125, 0.0158, 0.021]}


def test_close_to_efficient_means_within_1_2_times_the_bound():
    from mpdlib.report import mcpage
    assert mcpage.efficiency_word(1.0) == mcpage.efficiency_word(1.2) == "close to efficient"
    assert mcpage.efficiency_word(1.73).startswith("not efficient") and mcpage.efficiency_word(2.5) == "far from efficient"
    summary = {"nominal (continuous BHP) / default": _summary(0.0187, 0.0108),
               "nominal (continuous BHP) / matched to the plant": _summary(0.0107, 0.0108),
               "delayed (BHP every 30 s, 30 s late) / default": {"bhp_rmse_p5_p50_p95_bar": [0.052, 0.08, 0.125]}}
    res = {("nominal (continuous BHP)", "default"): _batch([0.001, -0.02, 0.049, 0.07])}
    text = mcpage.efficiency_text(summary, res)
    assert "(1.73×); we call an RMSE within 1.2× the bound close to efficient" in text     # 0.0187 / 0.0108
    assert "the filter is **not efficient, though within a factor 2 of the bound**" in text
    assert "close to efficient, and" not in text
    assert "Tuned to the plant it ends at 0.99× the bound: close to efficient" in text       # 0.0107 / 0.0108
    assert "in 3 of the 4 runs" in text                          # |error| ≤ 5 %: 0.1 %, 2 %, 4.9 %; not 7 %
    assert "0.013–0.021 bar with continuous BHP and 0.052–0.125 bar with mud-pulse telemetry" in text


# --------------------------------------------------------------------------- other pages
def test_the_piecewise_fit_is_judged_over_the_whole_curve():
    from mpdlib.analysis.frictionsummary import whole_curve_max_bar
    assert whole_curve_max_bar({"max_above_bar": 0.0479, "max_below_bar": 0.042}) == 0.0479    # not 0.042
    assert whole_curve_max_bar({"max_above_bar": 0.1, "max_below_bar": 0.2}) == 0.2


def test_the_ukf_cost_sentence_labels_each_ratio():
    from mpdlib.report.ukfpage import cost_text
    us = {("design", "continuous"): (77, 195), ("design", "delayed"): (107, 322),
          ("wellsim", "continuous"): (95, 266), ("wellsim", "delayed"): (135, 390)}
    timing = {}
    for (pl, tl), (e, u) in us.items():
        timing[pl, tl, "ekf"], timing[pl, tl, "ukf"] = 1e-6 * e, 1e-6 * u
    text = cost_text(timing)
    # 195/77 = 2.53, 322/107 = 3.01, 266/95 = 2.80, 390/135 = 2.89; mean 2.81
    assert text.startswith("The UKF costs 2.5–3.0× the EKF's time per step")
    assert "2.8× on average over the 4 cases; on the design model with continuous BHP 195 against 77 µs, 2.5×" in text


def test_the_wellsim_consistency_tables_write_large_anees_without_exponents():
    from mpdlib.report.wcpage import summary_table
    band = {"bhp_coverage_2sigma": 0.5, "anees_bhp_mean": 2290.4, "anees_bhp_inside_frac": 0.08,
            "anees_hr_mean": 1.82e6, "anis_per_dim_mean": 9.02, "anis_inside_frac": 0.51}
    table = summary_table({("ors", "continuous", "thesis"): {"all": band}})
    assert "| ORS, continuous | thesis's | 0.50 | 2290 (8 %) | 1.82e+06 | 9.02 (51 %) |" in table


def test_the_friction_variants_say_when_the_runs_differ_in_flow_scale_too():
    from mpdlib.report.estimationpage import variants_text
    runs = {"this": _variant(0.0001, 0.01, 0.0, 3000.0, std=0.004),
            "tiny_friction_prior": _variant(-0.006, -2.36, 0.93, 3000.0),
            "level_steps": _variant(-0.0257, -0.6, 0.24, 3000.0, std=2.29)}
    runs["this"].params["flow_scale"], runs["level_steps"].params["flow_scale"] = 20.0, 1.0     # thesis 6.2's page
    text = variants_text(runs["this"].metrics, runs)
    assert "(against 0.004 bar with the profile's changes of q_in, at ×20 flow, while the run without changes" in text
    runs["this"].params["flow_scale"] = 1.0
    assert "at ×" not in variants_text(runs["this"].metrics, runs)


def test_the_compressible_comparison_names_the_filter_both_models_run():
    from mpdlib.report.estimationpage import compressible_text
    run = {"bhp_rmse_bar": 0.48, "bhp_max_low_flow_bar": 1.567, "tuning": "flow_bias"}
    extra = {"compressible_comparison": {"incompressible, BHP every 30 s, 30 s late": run,
                                         "compressible, BHP every 30 s, 30 s late": {**run, "bhp_rmse_bar": 0.298,
                                                                                     "bhp_max_low_flow_bar": 1.64}}}
    text = compressible_text(extra, [])
    assert "in the same filter (this chapter's flow_bias tuning and its initial estimate, `friction_init`" in text
    assert "from 0.480 to 0.298 bar" in text and "the thesis's incompressible one" in text


def test_the_well_box_shows_the_density_the_run_uses():
    from mpdlib.studies.control import ControlConfig, run_well
    well = run_well(ControlConfig.from_params(system="agr", mud_rho_ref_kgm3=1840.0))
    assert well["mud_density_kgm3"]["agr"] == 1840.0 and well["mud_density_kgm3"]["ors"] == 1854.43
    assert run_well(ControlConfig.from_params(system="agr"))["mud_density_kgm3"]["agr"] == 1821.66
