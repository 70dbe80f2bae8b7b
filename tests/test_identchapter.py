"""The identifiability chapter's analyses (mpdlib.analysis.identsweeps, identcases) and its page helpers.

* analytic limits: a sine of large amplitude has the straight-line-fit bound; the
  relative bound falls as 1/F_a when friction and its prior are scaled; the gated
  sine (never below the gate) loses nothing; hand-worked interpolation, counts
  and the zero-flow BHP;
* every grid entry is the direct bound of its point (no transposed or shifted grid);
* the Monte-Carlo summary is recomputed from run_study by hand;
* the figures draw from small results, and the metrics file is valid JSON.
"""

import json
import math

import matplotlib

matplotlib.use("Agg")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mpdlib import units  # noqa: E402
from mpdlib.analysis import identcases as ic, identsweeps as isw  # noqa: E402
from mpdlib.analysis.identifiability import TELEMETRY, Setup, friction_bound, profile_flows  # noqa: E402
from mpdlib.model.friction import Q_REF  # noqa: E402
from mpdlib.params import RECONSTRUCTED_TRUTH, THESIS_INITIAL_ESTIMATE  # noqa: E402
from mpdlib.report import identpage  # noqa: E402
from mpdlib.studies.estimation import run_study  # noqa: E402
from mpdlib.studies.profiles import make_profile  # noqa: E402

S = Setup()                      # the chapter's defaults (30 minutes)
SHORT = Setup(t_end_s=600.0)     # for the figures and the Monte-Carlo runs


def direct_rel(setup, **kw):
    return setup.experiment(**kw).run(times=[setup.t_end_s]).friction_rel()[-1]


@pytest.fixture(scope="module")
def small():
    """Small results of every sweep on the short setup (for the figures)."""
    D = isw.designs(SHORT, 50.0, 300.0)
    return dict(
        D=D, mc=ic.monte_carlo(SHORT, 2),
        emap=isw.excitation_map(SHORT, [20.0, 200.0], [120.0, 300.0]),
        line=isw.amplitude_line(SHORT, [0.0, 10.0, 100.0], 300.0),
        noise=isw.noise_sweep(SHORT, D, [0.05, 0.1, 0.2, 0.4], [0.01, 0.05], list(D)[1]),
        tele=isw.telemetry_sweep(SHORT, D, [1.0, 30.0], [0.0, 30.0]),
        rt=isw.realtime_curves(SHORT, delays_s=(0.0, 30.0)),
        ratio=isw.ratio_sweep(SHORT, isw.designs(SHORT, 50.0, 300.0, constant=True), [0.5, 2.0]))


# ----------------------------------------------------------------- hand-worked and analytic
def test_smallest_amplitude_hand_worked():
    a, r = [0.0, 1.0, 10.0, 100.0], [1.0, 0.5, 0.05, 0.005]      # rel = 0.5 / a between 1 and 10
    assert isw.smallest_amplitude(a, r, 0.1) == pytest.approx(5.0, rel=1e-12)
    assert isw.smallest_amplitude(a, r, 2.0) == 0.0               # already met without excitation
    assert math.isnan(isw.smallest_amplitude(a, r, 1e-3))
    assert isw.smallest_amplitude(a, r, 0.05) == pytest.approx(10.0, rel=1e-12)


def test_design_plant_ratio_is_friction_over_zero_flow_bhp():
    for system in ("agr", "ors"):
        tr = RECONSTRUCTED_TRUTH[system]
        p = isw.design_plant(S, system)
        m = S.design_model(system)
        assert p["friction_bar"] == pytest.approx(tr.F_a * Q_REF / 1e5, rel=1e-14)
        assert p["hydrostatic_bar"] == pytest.approx(m.bhp(np.array([tr.h, tr.rho_a, tr.F_a]), 0.0) / 1e5, rel=1e-14)
        assert p["ratio"] == pytest.approx(p["friction_bar"] / p["hydrostatic_bar"], rel=1e-15)
    assert isw.design_plant(S)["metrics"]["friction_to_hydrostatic"] == isw.design_plant(S, "agr")["ratio"]


def test_large_sine_has_the_straight_line_fit_bound():
    """sigma(F q_ref) = sigma_BHP q_ref / (rms(q - mean) sqrt(N_BHP)) once the data outweigh the priors."""
    line = isw.amplitude_line(S, [0.0, 100.0, 400.0], 600.0)
    assert line["n_bhp"] == {"continuous": 1801, "delayed": 61}     # 1800 s every 1 s / every 30 s, plus t = 0
    for key, tol in (("continuous", 1e-3), ("delayed", 1e-2)):
        np.testing.assert_allclose(line["rel"][key, "sine"][1:], line["line_fit"][key], rtol=tol)
        assert line["rel"][key, "square"][2] < line["rel"][key, "sine"][2]   # a square wave has the larger rms
    assert line["no_excitation_rel"]["continuous"] == direct_rel(S, profile=S.wave(0.0, 600.0))
    with pytest.raises(ValueError, match="start with 0"):
        isw.amplitude_line(S, [5.0, 10.0], 600.0)


def test_relative_bound_falls_as_one_over_the_friction():
    r = isw.ratio_sweep(S, isw.designs(S, 50.0, 600.0), [1.0, 2.0, 4.0])
    for key in TELEMETRY:
        np.testing.assert_allclose(r["rel"][isw.NOMINAL, key][1:] / r["rel"][isw.NOMINAL, key][:-1], 0.5, rtol=1e-3)
    np.testing.assert_allclose(r["ratio_pct"], 100 * np.array([1.0, 2.0, 4.0]) * isw.design_plant(S)["ratio"])
    assert r["rel"][isw.NOMINAL, "continuous"][0] == direct_rel(S)   # scale 1 is the base study
    for (d, key), v in r["needed_pct"].items():                      # the first ratio of the grid that meets it
        hit = np.flatnonzero(r["rel"][d, key] <= S.target_rel)
        if hit.size:
            assert v == r["ratio_pct"][hit[0]]
        else:
            assert math.isnan(v)


# ----------------------------------------------------------------- grids are the direct bounds of their points
def test_excitation_map_entries_are_the_direct_bounds():
    amps, periods = [20.0, 200.0], [120.0, 600.0]
    m = isw.excitation_map(SHORT, amps, periods)
    for key, tel in TELEMETRY.items():
        assert m["rel"][key].shape == (2, 2)
        for i, a in enumerate(amps):
            for j, p in enumerate(periods):
                assert m["rel"][key][i, j] == direct_rel(SHORT, profile=SHORT.wave(a, p), **tel)
    g = m["rel"]["continuous"]
    assert m["period_spread"] == max(g[i].max() / g[i].min() for i in range(2))
    assert m["worst_period_rel"] == m["rel"]["delayed"][-1].max() and m["worst_period_s"] in periods


def test_noise_and_telemetry_sweeps_and_gating():
    D = isw.designs(S, 50.0, 600.0)
    nominal, sine = D
    n = isw.noise_sweep(S, D, [0.1, 0.2, 0.4, 0.8, 1.6], [0.01, 0.05], sine)
    assert n["rel"][sine, "delayed", 0.01][2] == direct_rel(S, sigma_bhp_bar=0.4, sigma_pout_bar=0.01,
                                                            **D[sine], **TELEMETRY["delayed"])
    assert n["metrics"]["noise"]["slope_vs_sigma_bhp"] == n["slope"][sine] and 0.5 < n["slope"][sine] <= 1.0
    with pytest.raises(ValueError, match="must hold"):
        isw.noise_sweep(S, D, [0.1, 0.2, 0.4, 0.8], [0.01, 0.2], sine)
    t = isw.telemetry_sweep(S, D, [1.0, 30.0, 120.0], [0.0, 60.0])
    assert t["rel"][nominal, 60.0][1] == direct_rel(S, bhp_interval_s=30.0, bhp_delay_s=60.0)
    assert np.all(np.diff(t["rel"][nominal, 0.0]) > 0)              # fewer samples, larger bound
    assert t["metrics"]["telemetry"][nominal]["delay_60s"]["120s"] == t["rel"][nominal, 60.0][2]
    g = isw.gating(S, D)["rel"]
    assert g[sine]["gated"] == g[sine]["ungated"]                   # the sine never drops below 400 l/min
    assert g[nominal]["gated"] > g[nominal]["ungated"]              # the ramp to zero is lost
    rt = isw.realtime_curves(S, delays_s=(0.0, 120.0))
    assert rt["curves"][0.0]["t_to_target"] < rt["curves"][120.0]["t_to_target"]
    b = friction_bound(process_noise="plant", bhp_interval_s=30.0, bhp_delay_s=120.0, **S.params())
    np.testing.assert_array_equal(rt["curves"][120.0]["rel"], b.friction_rel())


def test_friction_models_constant_term_is_not_identifiable():
    fm = ic.friction_models(S, ["linear", "affine"])
    lin, aff = fm["models"]["linear"], fm["models"]["affine"]
    assert fm["with_constant"] == ["affine"] and fm["min_F1000_bar"] == aff["continuous_F1000_bar"]
    assert aff["continuous_F1000_bar"] > 50 * lin["continuous_F1000_bar"]
    assert lin["continuous_increment_bar"] == pytest.approx(lin["continuous_F1000_bar"], rel=1e-12)  # F(0) = 0


# ----------------------------------------------------------------- cases, standpipe, the EKF
def test_design_cases_hold_q_in_and_their_bounds():
    cases = ic.design_cases(S, 50.0, 600.0, 0.5, 4e8)
    assert len(cases) == 9 and cases[4] == ("thesis's nominal profile", {})
    t = np.arange(0.0, S.t_end_s + 1.0)
    for name, kw in cases[:3]:                                          # q_in held in the first three
        prof = kw.get("profile") or make_profile(kw["flow_profile"], "agr", units.lpm_to_m3s(2000.0))
        q = profile_flows(prof, t)
        assert np.ptp(q[:, 0]) == 0, name
        assert np.ptp(q[:, 1]) > 0 or name == cases[0][0]                # only the first holds q_out too
    assert np.allclose(profile_flows(cases[2][1]["profile"], t)[:, 0], units.lpm_to_m3s(1000.0))
    dh = float(cases[1][0].split("level ")[1].split(" m")[0])
    assert 1.0 < dh < 100.0
    res = ic.case_bounds(S, cases[:2] + cases[5:6])
    b = S.experiment(**cases[5][1], **TELEMETRY["delayed"]).run()
    assert res["table"]["delayed"][2] == (units.pa_to_bar(b.friction_std()[-1]), b.friction_rel()[-1],
                                          b.time_to(S.target_rel))
    assert res["metrics"]["cases"]["continuous"][cases[0][0]]["rel"] == res["table"]["continuous"][0][1]


def test_standpipe_needs_the_string_friction_known():
    sp = ic.standpipe(SHORT, 0.5, 10, 300.0)
    assert sp["string_bar"] == pytest.approx(sp["standpipe_rise_bar"] - sp["annulus_bar"], rel=1e-12)
    assert sp["string_fa"] * Q_REF == pytest.approx(units.bar_to_pa(sp["string_bar"]), rel=1e-12)
    assert sp["string_bar"] > 5 * sp["annulus_bar"] > 0
    flat = {"profile": SHORT.wave(0.0, 300.0), "sigma_sp_bar": 0.5, "string_fa": sp["string_fa"]}
    need = sp["string_prior_rel_needed"]
    assert direct_rel(SHORT, **flat, string_std_rel=need) <= SHORT.target_rel
    assert direct_rel(SHORT, **flat, string_std_rel=need * 1.5) > SHORT.target_rel
    pr = ic.priors(SHORT)
    # the EKF's default priors: 30 kg/m^3, and half the initial estimate of the friction
    assert pr["rho_kgm3"] == pytest.approx(30.0, rel=1e-12)
    est, tr = THESIS_INITIAL_ESTIMATE["agr"], RECONSTRUCTED_TRUTH["agr"]
    assert pr["friction_rel"] == pytest.approx(0.5 * est.F_a / tr.F_a, rel=1e-12)
    assert pr["rho_bhp_bar"] == pytest.approx(pr["rho_kgm3"] * pr["bhp_per_rho_bar"], rel=1e-12)


def test_monte_carlo_summary_by_hand(small):
    mc = small["mc"]
    runs = [run_study(seed=s, **SHORT.params(**TELEMETRY["delayed"])) for s in (1, 2)]
    err = np.array([r.table["fqref_est_bar"] - r.table["fqref_true_bar"] for r in runs])
    d = mc["curves"]["delayed"]
    np.testing.assert_allclose(d["rms"], np.sqrt((err ** 2).mean(axis=0)), rtol=1e-14)
    np.testing.assert_array_equal(d["ekf"], runs[0].table["fqref_std_bar"])
    b = friction_bound(process_noise="plant", **SHORT.params(**TELEMETRY["delayed"]))
    np.testing.assert_allclose(d["plant"], units.pa_to_bar(b.friction_std()), rtol=1e-14)
    assert mc["final"]["delayed"]["mc_rms_bar"] == d["rms"][-1] and mc["final"]["delayed"]["n_seeds"] == 2
    assert math.isnan(mc["t_first_change_s"]) and math.isnan(mc["initial_error_bar"])  # q_in steady for 600 s
    assert ic.relation(1.1, 1.0, 30) == "above" and ic.relation(0.9, 1.0, 30) == "within"
    assert ic.relation(0.5, 1.0, 30) == "below"


def test_thesis_point_tiny_prior_and_the_claim():
    op = ic.thesis_operating_point(S)
    assert op["point"]["delayed"]["n_bhp"] == 61 and op["point"]["continuous"]["n_bhp"] == 1801
    assert op["point"]["continuous"]["rel"] == friction_bound(process_noise="plant", **S.params()).friction_rel()[-1]
    assert set(op["metrics"]["thesis_operating_point"]["delayed"]) == {"sigma_bar", "rel", "within_target"}
    tiny = ic.tiny_prior(S)
    assert tiny["bound_rel"] < 0.01 < abs(tiny["ekf_error_rel"])   # the prior is wrong, not the data poor
    assert ic.ekf_bound(S)["t_end_s"] == 3000.0
    # the claim from hand-made results
    line = {"no_excitation_rel": {"continuous": 0.3, "delayed": 0.05},
            "min_amplitude_lpm": {("continuous", "sine"): 9.0, ("delayed", "sine"): 50.0}}
    point = {"point": {"continuous": {"rel": 0.02}, "delayed": {"rel": 0.2}}}
    F = isw.design_plant(S)["friction_bar"]
    models = {"models": {"affine": {"continuous_F1000_bar": 0.5 * F}, "quadratic": {"continuous_F1000_bar": 0.05 * F}},
              "with_constant": ["affine", "quadratic"]}
    c = ic.claim_holds(S, point, line, models)
    assert c["thesis_profile"] == {"continuous": False, "delayed": True}
    assert c["constant_q_in"] == {"continuous": True, "delayed": False}
    assert c["models_with_constant_term"] == {"affine": True, "quadratic": False}
    assert c["below_amplitude_lpm"] == {"continuous": 9.0, "delayed": 50.0}


# ----------------------------------------------------------------- the page
def test_figures_draw(small):
    import matplotlib.pyplot as plt

    nominal, sine = small["D"]
    marks = {nominal: {"continuous": 0.1, "delayed": 0.2}, sine: {"continuous": 0.1, "delayed": 0.2}}
    figs = [identpage.bound_vs_ekf(small["mc"], 1.0, 0.1, 2),
            identpage.excitation_map(small["emap"], 50.0, 300.0, 0.1),
            identpage.amplitude_line(small["line"], {"continuous": 0.01, "delayed": 0.02}, 0.1),
            identpage.noise(small["noise"], 0.2, marks, 0.1),
            identpage.telemetry(small["tele"], small["rt"], {nominal: 0.2, sine: 0.3}, 0.1),
            identpage.ratio(small["ratio"], {"agr": 0.004, "ors": 0.002}, 0.1)]
    assert [len(f.axes) for f in figs] == [2, 3, 2, 2, 3, 1]        # the map has its colour bar
    assert len(figs[5].axes[0].get_lines()) == 2 * 3 + 2 + 1        # 3 designs x 2 telemetries, 2 plants, target
    plt.close("all")


def test_metrics_file(tmp_path):
    M = {"a": np.float64(1.5), "nan": math.nan, "flag": np.bool_(True), "n": np.int64(3), (1, 2): [np.float64(2.0)]}
    from mpdlib.report.metricsjson import write_metrics
    path = write_metrics(tmp_path, "x", {"p": 1}, M)
    doc = json.loads(open(path).read())
    assert doc == {"chapter": "x", "parameters": {"p": 1},
                   "metrics": {"a": 1.5, "nan": None, "flag": True, "n": 3, "(1, 2)": [2.0]}}
