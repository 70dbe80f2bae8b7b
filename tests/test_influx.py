"""The kick and loss detector (mpdlib.estimation.influx) and the chapter's bookkeeping (mpdlib.studies.kicks)."""

import numpy as np
import pytest
from filterpy.kalman import KalmanFilter

from mpdlib.estimation.influx import (DetectorTuning, VolumeBalanceFilter, alarm_count, cusum, excursions,
                                      first_alarm, inflow_fit, peaks, tail_threshold)
from mpdlib.model.friction import Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.studies import kicks
from mpdlib.studies import kickscenarios as ks
from mpdlib.units import lpm_to_m3s
from mpdlib.wells.load import load_well

SIGMA = 5000.0      # Pa
RHO = 1840.0


def model(system="agr"):
    return SimplifiedModel(system, load_well("thesis").design(), Linear())


def synthetic(system, T, q_x=0.0, t_on=0.0, seed=0, R=1):
    """A riser that obeys eq. 3.2/3.5 exactly (no lag: tau tiny), with an inflow from ``t_on``; noisy p_out."""
    m = model(system)
    q = lpm_to_m3s(1000.0)
    t = np.arange(T + 1.0)
    h = 2000.0 + q_x * np.maximum(t - t_on, 0.0) / m.well.A
    p = m.p_out(np.stack([h, np.full(h.shape, RHO)], axis=-1))
    z = p[:, None] + SIGMA * np.random.default_rng(seed).standard_normal((len(t), R))
    rec = {"t": t, "p_out": p, "q_in": np.full(t.shape, q), "q_out": np.full(t.shape, q), "q_fill": np.zeros(t.shape)}
    return m, rec, z


def test_the_batched_filter_is_filterpy_run_by_run():
    m, rec, z = synthetic("ors", 400, q_x=lpm_to_m3s(100.0), t_on=200.0, R=3)
    tun = DetectorTuning()
    f = VolumeBalanceFilter(m, RHO, 20.0, 1.0, SIGMA, m.level_from_pout(z[0], RHO), rec["q_in"][0], tun)
    singles = []
    for r in range(3):
        g = VolumeBalanceFilter(m, RHO, 20.0, 1.0, SIGMA, m.level_from_pout(z[0, r], RHO), rec["q_in"][0], tun)
        kf = KalmanFilter(dim_x=3, dim_z=1, dim_u=2)
        kf.F, kf.B, kf.H, kf.R, kf.P = g.kf.F, g.kf.B, g.kf.H, g.kf.R, g.kf.P.copy()
        kf.x = g.x[:, :1].copy()
        singles.append((g, kf))
    for k in range(len(z)):
        u = (rec["q_in"][k], rec["q_out"][k], 0.0)
        if k:
            f.predict(*u)
            for g, kf in singles:
                g.predict(*u)                      # for its Q of this step
                kf.Q = g.kf.Q
                kf.predict(u=np.array([[u[0]], [-u[1]]]))
        f.update(z[k])
        for r, (g, kf) in enumerate(singles):
            kf.update(np.array([[z[k, r] - f.c]]))
    for r, (_, kf) in enumerate(singles):
        assert np.allclose(f.x[:, r], kf.x[:, 0], rtol=1e-10, atol=1e-12)
        assert np.allclose(f.kf.P, kf.P, rtol=1e-10)


def test_cusum_hand_worked():
    gp, gm = cusum(np.array([1.0, 1.0, -0.5, np.nan, 2.0, -3.0]), drift=0.5)
    assert np.allclose(gp, [0.5, 1.0, 0.0, 0.0, 1.5, 0.0])
    assert np.allclose(gm, [0.0, 0.0, 0.0, 0.0, 0.0, 2.5])
    g = np.array([0, 1, 3, 0, 0, 2, 5, 1, 0, 4.0])
    assert excursions(g) == [(1, 3, 3.0), (5, 8, 5.0), (9, 10, 4.0)]
    assert alarm_count(g, [0.5, 3.5, 4.5, 6.0]).tolist() == [3, 2, 1, 0]
    assert alarm_count(g, [0.5], start=2).tolist() == [2] and peaks(g, start=5).tolist() == [5.0, 4.0]
    assert first_alarm(g, 3.5) == (6, 4) and first_alarm(g, 3.5, start=7) == (9, 8)
    assert first_alarm(g, 10.0) == (None, None)


def test_no_inflow_no_alarm_and_a_kick_raises_one():
    m, rec, z = synthetic("agr", 3000, R=4, seed=1)
    det = kicks.detect(m, RHO, 1e-3, SIGMA, rec, [0], DetectorTuning(), z=z)
    assert alarm_count(det["g_kick"], [12.0])[0] == 0 and alarm_count(det["g_loss"], [12.0])[0] == 0
    q_x = lpm_to_m3s(100.0)
    m, rec, z = synthetic("agr", 3000, q_x=q_x, t_on=1000.0, R=4, seed=2)
    det = kicks.detect(m, RHO, 1e-3, SIGMA, rec, [0], DetectorTuning(), z=z)
    for r in range(4):
        k, k0 = first_alarm(det["g_kick"][:, r], 12.0, start=1000)
        assert k is not None and 1000 < k < 1600
        assert (k - 1000) * q_x < 0.5                     # m^3 at the alarm: the issue's target
        assert first_alarm(det["g_loss"][:, r], 12.0)[0] is None


def test_the_inflow_fit_recovers_a_ramp_within_its_std():
    q_x = lpm_to_m3s(200.0)
    m, rec, z = synthetic("ors", 1200, q_x=q_x, t_on=800.0, R=20, seed=3)
    det = kicks.detect(m, RHO, 1e-3, SIGMA, rec, [0], DetectorTuning(), z=z)
    errs = []
    for r in range(20):
        j, k = 200, 1000
        u = np.stack([rec["q_in"][j:k + 1], -rec["q_out"][j:k + 1]], axis=1)
        fit = inflow_fit(det["test"], z[j:k + 1, r], u, det["x_test"][j, :, r], float(det["h_test_std"][j]))
        errs.append((fit["volume"] - q_x * 200.0) / fit["volume_std"])
        assert abs(fit["rate"] - q_x) < 4 * fit["rate_std"]
    assert np.mean(np.abs(errs) < 2.0) >= 0.8                  # about 95 % within 2 sigma


def test_the_tail_fit_finds_the_threshold_of_an_exponential_tail():
    rng = np.random.default_rng(4)
    pk = rng.exponential(1.0, 20000)                   # 2000 excursions a day for 10 days, exp(-H) tail
    H, theta, h_b = tail_threshold(pk, 10.0, 0.5, n_tail=200)
    assert theta == pytest.approx(1.0, rel=0.2)
    assert H == pytest.approx(np.log(2000.0 / 0.5), abs=0.3)      # analytic: rate 2000 exp(-H) = 0.5
    with pytest.raises(ValueError, match="n_tail"):
        tail_threshold(pk[:10], 1.0, 0.5)


def test_calibration_sets_the_threshold_from_the_tail_with_a_margin():
    rng = np.random.default_rng(5)
    g = np.zeros(60 * 500)
    for i, p in enumerate(rng.exponential(1.0, 500)):      # 500 triangular excursions in 1 day
        g[60 * i + 1:60 * i + 11] = p * np.r_[np.linspace(0.1, 1.0, 5), np.linspace(0.8, 0.1, 5)]
    grid = np.arange(2.0, 20.01, 0.5)
    H, counts, tail = kicks.calibrate(g[:, None], 24.0, 1.0, thresholds=grid)
    want = np.log(500.0 / (1.0 / kicks.FA_MARGIN))                     # rate 500 exp(-H) = 0.5 per day
    assert abs(tail["tail_threshold"] - want) < 1.5 and H >= tail["tail_threshold"] and H - 0.5 < max(
        tail["tail_threshold"], grid[np.flatnonzero(counts <= 0.5)[0]])
    assert counts[grid.tolist().index(H)] == 0
    with pytest.raises(ValueError, match="fa_per_day"):
        kicks.calibrate(g[:, None], 24.0, 0.0, thresholds=grid)


def test_scenarios_are_sized_against_the_well_and_refused_when_they_cannot_be_shut():
    rec = {"t": np.arange(0.0, 1500.0), "bhp": np.r_[np.full(600, 1.700e8), np.full(900, 1.699e8)],
           "q_in": np.r_[np.full(700, 0.02), np.zeros(800)]}
    ref = ks.reference_bhp("kick", "flow_change", rec)
    assert ref == (pytest.approx(1.700e8), pytest.approx(1.699e8))
    z = ks.zone("kick", "flow_change", (10.0, 0.5), ref, 9000.0)
    assert z.p_res == pytest.approx(1.699e8 + 0.5e5) and z.t_open == 0.0
    with pytest.raises(ValueError, match="allowed range"):
        ks.zone("kick", "flow_change", (10.0, 2.0), ref, 9000.0)   # 2 bar > the 1 bar the change moves
    z = ks.zone("loss", "steady", (10.0, 3.0), (1.7e8, 1.7e8), 9000.0)
    assert z.p_frac == pytest.approx(1.7e8 - 3e5) and z.t_open == ks.T_EVENT
    tab = ks.scenario_table("kick", "connection", "agr", 2500.0)
    assert [r[1] for r in tab] == [1300.0, 1300.0, 0.0, 0.0, 1300.0, 1300.0]
    with pytest.raises(ValueError, match="timing"):
        ks.scenario_table("loss", "connection", "agr", 2500.0)


def test_chapter_parameters_are_checked():
    with pytest.raises(ValueError, match="v_stop_m3"):
        kicks.KickChapter(v_stop_m3=0.5)
    with pytest.raises(ValueError, match="event"):
        kicks.KickChapter(event="gas")
    with pytest.raises(ValueError, match="lag_s"):
        kicks.SystemRun(kicks.KickChapter(well="shallow-water", systems=["agr"]), "agr")


def test_a_short_detection_run_on_the_high_fidelity_well():
    """A kick of 50 l/min per bar at 5 bar while drilling: detected before 1 m^3 in every seed, the threshold from
    a kick-free cycle, and the estimate at the alarm."""
    cfg = kicks.KickChapter(systems=["agr"], index_lpm_per_bar=[50.0], dp_steady_bar=[5.0], seeds=3,
                            calibration_seeds=1, validation_seeds=1, wellsim_cells=20)
    sr = kicks.SystemRun(cfg, "agr")
    rec = sr.record(ks.scenario_table("kick", "steady", "agr", 1500.0),
                    (ks.zone("kick", "steady", (50.0, 5.0), (1.67e8, 1.67e8), sr.depth),), cfg.v_stop_m3)
    assert rec["influx_volume"][-1] > cfg.v_miss_m3
    det = sr.detect(rec, kicks.seeds_of(cfg, 0, 3))
    rows = kicks.evaluate(rec, det, "kick", 15.0, cfg.v_miss_m3)
    k = kicks.summarize(rows)
    assert k["n_detected"] == 3 and k["n_missed"] == 0 and k["median_volume_at_detection_m3"] < 0.5
    assert all(abs(r["volume_est_m3"] - r["volume_m3"]) < 3 * r["volume_std_m3"] for r in rows)


def test_the_chapter_metrics_hold_the_issue_keys_and_the_page_judges_them():
    from mpdlib.report import kickpage
    cfg = kicks.KickChapter(event="loss", systems=["agr"], index_lpm_per_bar=[50.0], dp_steady_bar=[5.0],
                            dp_flow_change_bar=[1.0], seeds=2, calibration_seeds=1, validation_seeds=1,
                            wellsim_cells=20, estimator_run=False)
    M = kicks.chapter_metrics(kicks.run_chapter(cfg), cfg)
    e = M["agr"]
    for key in ("median_volume_at_detection_m3", "median_delay_s", "missed_fraction", "false_alarms_per_day"):
        assert np.isfinite(e[key]), key
    assert e["n_events"] == 4 and len(e["by_scenario"]) == 2 and set(e["by_timing"]) == {"steady", "flow_change"}
    assert len(e["roc"]["threshold"]) == len(e["roc"]["false_alarms_per_day"]) == len(kicks.THRESHOLDS)
    assert e["threshold"] in e["roc"]["threshold"] and e["hours_calibration"] > 3.0
    ok = kickpage.targets_met(e)
    assert ok == (e["median_volume_at_detection_m3"] <= 0.5 and e["n_missed"] == 0
                  and e["false_alarms_per_day"] <= 1.0)
    (it,) = kickpage.summary_items(M, ["agr"], "loss")
    assert it["verdict"] == ("targets met" if ok else "targets not met in AGR") and it["section"] == "9.2"
    assert kickpage.targets_met({**e, "n_missed": 1}) is False
