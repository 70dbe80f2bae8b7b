"""The UKF-against-EKF analysis (mpdlib.analysis.filtercompare) and the replay of a run (mpdlib.analysis.replay).

Hand-made numbers for the statistics (paired differences, two-standard-error
rule, the phases of the linearisation gap), and the replay of real short runs,
which must reproduce the run's estimate and covariance to rounding.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from mpdlib.analysis import filtercompare as fc
from mpdlib.analysis.replay import recorded_steps, replay
from mpdlib.studies.estimation import StudyConfig, run_study

SHORT = dict(system="agr", t_end_s=200.0)


# --------------------------------------------------------------------------- replay
@pytest.mark.parametrize("kind", ["ekf", "ukf"])
@pytest.mark.parametrize("telemetry", [dict(bhp_interval_s=1.0, bhp_delay_s=0.0),
                                       dict(bhp_interval_s=30.0, bhp_delay_s=30.0)])
def test_replay_reproduces_the_run(kind, telemetry):
    res = run_study(**SHORT, **telemetry, estimator_kind=kind, seed=3)
    rp = replay(res, n_timed=50, repeats=2)
    tab = res.table
    n = len(tab["t_s"])
    assert rp.x.shape == (n, 3) and rp.P.shape == (n, 3, 3)
    np.testing.assert_allclose(rp.x[:, 0], tab["h_est_m"], rtol=0, atol=1e-9)
    np.testing.assert_allclose(rp.x[:, 1], tab["rho_est_kgm3"], rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(rp.x[:, 2], tab["theta_Fa_est"], rtol=1e-9)
    np.testing.assert_allclose(np.sqrt(rp.P[:, 0, 0]), tab["h_std_m"], rtol=1e-9)
    np.testing.assert_allclose(np.sqrt(rp.P[:, 1, 1]), tab["rho_std_kgm3"], rtol=1e-9)
    assert np.all(np.abs(rp.P[1:, 0, 1]) > 0)          # the update correlates h and rho at once
    assert 0.0 < rp.s_per_step < 0.1


def test_replay_of_a_different_filter_departs():
    """The replay rebuilds the run's own filter: a run with another tuning is not reproduced."""
    res = run_study(**SHORT, seed=2)
    other = SimpleNamespace(table=res.table, params={**res.params, "q_h_m": 1e-2})
    rp = replay(other, n_timed=10, repeats=1)
    assert np.max(np.abs(rp.x[:, 0] - res.table["h_est_m"])) > 1e-3


def test_replay_without_the_full_pass_only_times():
    res = run_study(**{**SHORT, "t_end_s": 20.0})
    rp = replay(res, n_timed=5, repeats=1, full=False)
    assert rp.x is None and rp.P is None and rp.s_per_step > 0


def test_recorded_steps_by_hand():
    nan = np.nan
    tab = {"q_in_lpm": np.array([600.0, 1200.0, 0.0]), "q_out_lpm": np.array([600.0, 600.0, 60.0]),
           "q_fill_lpm": np.zeros(3), "pout_meas_bar": np.array([20.0, nan, 21.5]),
           "bhp_meas_bar": np.array([nan, nan, 300.0]), "bhp_meas_stamp_s": np.array([nan, nan, 2.0])}
    steps = recorded_steps(tab, dt=2.0)
    assert steps[0] == ((0.01, 0.01, 0.0), 2.0e6, [])
    assert steps[1][1] is None and steps[1][0][0] == pytest.approx(0.02)
    assert steps[2][1] == pytest.approx(2.15e6) and steps[2][2] == [(1, pytest.approx(3.0e7))]
    with pytest.raises(ValueError, match="dt"):
        recorded_steps(tab, dt=0.0)


def test_replay_refuses_bad_counts():
    res = run_study(**{**SHORT, "t_end_s": 10.0})
    with pytest.raises(ValueError, match="n_timed"):
        replay(res, n_timed=0)
    with pytest.raises(ValueError, match="repeats"):
        replay(res, repeats=0)


# --------------------------------------------------------------------------- the chapter's schema and grid
def test_chapter_schema():
    cfg = fc.UKFChapter.from_params(first_seed=4, n_seeds=3)
    assert cfg.seeds == [4, 5, 6] and cfg.ex_seed == 4
    assert fc.UKFChapter.from_params(first_seed=4, n_seeds=3, example_seed=6).ex_seed == 6
    with pytest.raises(ValueError, match="example_seed = 7"):
        fc.UKFChapter.from_params(first_seed=4, n_seeds=3, example_seed=7)
    with pytest.raises(ValueError, match="n_seeds"):
        fc.UKFChapter.from_params(n_seeds=0)
    with pytest.raises(ValueError, match="delayed_delay_s"):   # not a whole number of grid steps
        fc.UKFChapter.from_params(delayed_delay_s=0.5)
    p = cfg.study_params("design", "delayed", "ukf", 5)
    assert "wellsim_cells" not in p and p["bhp_delay_s"] == 30.0 and p["estimator_kind"] == "ukf"
    assert cfg.study_params("wellsim", "continuous", "ekf", 5)["wellsim_cells"] == 100
    StudyConfig.from_params(**fc.UKFChapter.from_params(wellsim_cells=40).study_params("design", "delayed", "ekf", 1))


def test_grid_pairs_the_filters_and_replays_the_well():
    cfg = fc.UKFChapter.from_params(t_end_s=40.0, n_seeds=2, wellsim_cells=10)
    res = fc.run_grid(cfg)
    assert len(res) == 2 * 2 * 2 * 2
    for pl in fc.PLANTS:
        for tl in fc.TELEMETRY:
            for s in cfg.seeds:
                e, u = res[pl, tl, "ekf", s], res[pl, tl, "ukf", s]
                assert e.params["estimator_kind"] == "ekf" and u.params["estimator_kind"] == "ukf"
                np.testing.assert_array_equal(e.table["pout_meas_bar"], u.table["pout_meas_bar"])  # same noise
                np.testing.assert_array_equal(e.table["bhp_true_bar"], u.table["bhp_true_bar"])
    np.testing.assert_array_equal(res["wellsim", "continuous", "ekf", 1].table["bhp_true_bar"],
                                  res["wellsim", "delayed", "ukf", 2].table["bhp_true_bar"])
    assert not np.array_equal(res["design", "continuous", "ekf", 1].table["h_true_m"],
                              res["design", "continuous", "ekf", 2].table["h_true_m"])
    timing, phr, err = fc.replay_cases(res, 2)
    assert set(timing) == {(pl, tl, fk) for pl in fc.PLANTS for tl in fc.TELEMETRY for fk in fc.FILTERS}
    assert set(phr) == {(pl, tl) for pl in fc.PLANTS for tl in fc.TELEMETRY} and err < 1e-9
    assert phr["design", "continuous"].shape == (41,)


# --------------------------------------------------------------------------- statistics on hand-made numbers
def _table(e_bhp, t):
    z = np.zeros_like(t)
    return {"t_s": t, "bhp_true_bar": z + 100.0, "bhp_est_bar": 100.0 + np.asarray(e_bhp, float)}


def test_run_stats_splits_at_the_warm_up():
    t = np.arange(5) * 100.0                         # 0..400 s
    tab = _table([3.0, -4.0, 0.0, 1.0, -1.0], t)     # before 300 s: 3, -4, 0; from 300 s: 1, -1
    m = dict(bhp_rmse_bar=9.0, bhp_max_low_flow_bar=1.5, bhp_max_high_flow_bar=2.5, fqref_est_final_bar=7.0,
             fqref_std_final_bar=0.1, fqref_true_final_bar=6.5)
    s = fc.run_stats(tab, m)
    assert set(s) == set(fc.STAT_KEYS)
    assert s["bhp_rmse_first300_bar"] == pytest.approx(math.sqrt(25.0 / 3.0))
    assert s["bhp_rmse_after300_bar"] == pytest.approx(1.0)
    assert s["fqref_err_final_bar"] == pytest.approx(0.5) and s["bhp_rmse_bar"] == 9.0
    assert math.isnan(fc.run_stats(tab, {**m, "fqref_true_final_bar": float("nan")})["fqref_err_final_bar"])
    short = fc.run_stats(_table([2.0, 4.0], np.array([0.0, 100.0])), m)   # shorter than the warm-up
    assert short["bhp_rmse_after300_bar"] == pytest.approx(4.0) and short["bhp_rmse_first300_bar"] == 2.0


def test_mean_sd_by_hand():
    assert fc.mean_sd([1.0, 2.0, 6.0]) == (3.0, pytest.approx(math.sqrt(7.0)))
    assert fc.mean_sd([np.nan, 5.0]) == (5.0, 0.0)
    assert fc.mean_sd([np.nan]) == (None, None)


def _stats(ekf, ukf, key="bhp_rmse_after300_bar", case=("design", "delayed")):
    out = {}
    for fk, vals in (("ekf", ekf), ("ukf", ukf)):
        for s, v in enumerate(vals, start=1):
            out[(*case, fk, s)] = {key: v, "other": 1.0}
    return out


def test_paired_differences_by_hand():
    stats = _stats(ekf=[1.0, 2.0, 3.0, 4.0], ukf=[0.9, 2.1, 2.7, 4.1])   # d = -0.1, 0.1, -0.3, 0.1
    per_filter, paired = fc.compare(stats, [1, 2, 3, 4])
    p = paired["design-delayed"]
    assert p["bhp_rmse_after300_bar"]["mean"] == pytest.approx(-0.05)
    assert p["bhp_rmse_after300_bar"]["sd"] == pytest.approx(math.sqrt(0.11 / 3))   # sum (d - mean)^2 = 0.11
    assert p["ukf_better_after300_seeds"] == 2
    assert p["other"] == {"mean": 0.0, "sd": 0.0}
    assert per_filter["ekf"]["design-delayed"]["bhp_rmse_after300_bar"]["mean"] == pytest.approx(2.5)
    assert per_filter["ukf"]["design-delayed"]["bhp_rmse_after300_bar"]["sd"] == pytest.approx(
        np.std([0.9, 2.1, 2.7, 4.1], ddof=1))


def _paired(mean, sd, ekf_mean=1.0, case="design-delayed", key="bhp_rmse_after300_bar"):
    return ({"ekf": {case: {key: {"mean": ekf_mean, "sd": 0.1}}}}, {case: {key: {"mean": mean, "sd": sd}}})


def test_conclusion_two_standard_errors():
    timing = {("design", "delayed", "ekf"): 1.0, ("design", "delayed", "ukf"): 3.0}
    # 4 seeds: 2 SE = sd; a mean just beyond it counts, just inside it does not
    c = fc.conclusion(*_paired(-0.101, 0.1), timing, 4)
    assert c["better"] == ["design-delayed"] and c["worse"] == [] and c["helps"]
    assert c["rel"]["design-delayed"] == pytest.approx(-0.101) and c["max_rel"] == pytest.approx(0.101)
    assert c["slow"] == pytest.approx(3.0)
    c = fc.conclusion(*_paired(-0.099, 0.1), timing, 4)
    assert c["better"] == [] and not c["helps"]
    c = fc.conclusion(*_paired(0.3, 0.1, ekf_mean=2.0), timing, 4)
    assert c["worse"] == ["design-delayed"] and not c["helps"] and c["max_rel"] == pytest.approx(0.15)
    assert fc.conclusion(*_paired(-5.0, 0.0), timing, 1)["better"] == []   # one seed: no standard error


def test_gap_phases_by_hand():
    t = np.arange(500.0)
    q = np.full(500, 1000.0)
    q[100:] = 1500.0                                   # the first flow change is at step 100
    a = np.full(500, 1e-3)
    a[10], a[80], a[350], a[-1] = 0.5, 0.2, 0.01, 2e-4
    b = np.zeros(500)
    b[20], b[420] = 0.7, 0.02                          # a second case sets the first-minute and settled maxima
    g = fc.gap_phases({"a": a, "b": b}, t, q)
    assert g["flow_changed"] and g["t_first_change"] == 100.0
    assert g["max_first_60s"] == 0.7 and g["max_60s_to_first_flow_change"] == 0.2
    assert g["max_from_300s_after_flow_change"] == 0.02 and g["end"] == 2e-4
    g = fc.gap_phases({"a": a}, t, np.full(500, 1000.0))
    assert not g["flow_changed"] and g["t_first_change"] == 499.0 and g["max_60s_to_first_flow_change"] == 0.2


def test_linearisation_gap_scale():
    """|g P_{h rho}| / sigma(p_out) with g = 9.81 m/s^2 and sigma(p_out) = 0.05 bar: P = 1000 gives 1.962."""
    params = StudyConfig().asdict()
    tab = {"t_s": np.arange(3.0), "q_in_lpm": np.full(3, 1000.0), "theta_Fa_est": np.zeros(3)}
    g = fc.linearisation_gap({"c": np.array([1000.0, -500.0, 0.0])}, SimpleNamespace(table=tab, params=params))
    np.testing.assert_allclose(g["ratio"]["c"], [1.962, 0.981, 0.0])
    assert g["n_states"] == 3 and g["sigma_pout"] == pytest.approx(5000.0)
