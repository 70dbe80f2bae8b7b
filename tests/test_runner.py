"""Study runner, telemetry and metrics (mpdlib.studies.estimation, mpdlib.sensors.telemetry, mpdlib.analysis.metrics)."""

import json

import numpy as np
import pytest

from mpdlib import units
from mpdlib.analysis.metrics import maxabs, rmse, settle_time, steady_mask
from mpdlib.studies import build
from mpdlib.studies.estimation import StudyConfig, run_study, save_result
from mpdlib.sensors.telemetry import SensorConfig, Telemetry


# ---------------------------------------------------------------- units
def test_unit_helpers_round_trip(rng):
    p = rng.uniform(-1e3, 2e3, 50)
    q = rng.uniform(0, 3e3, 50)
    np.testing.assert_allclose(units.pa_to_bar(units.bar_to_pa(p)), p, rtol=1e-15)
    np.testing.assert_allclose(units.m3s_to_lpm(units.lpm_to_m3s(q)), q, rtol=1e-15)
    assert units.bar_to_pa(1.0) == 1.0e5 and isinstance(units.bar_to_pa(1), float)
    assert units.pa_to_bar(1671.8e5) == pytest.approx(1671.8, rel=1e-15)
    assert units.lpm_to_m3s(1000.0) == pytest.approx(1.0 / 60.0, rel=1e-15)   # 1000 l/min = 1/60 m^3/s
    assert units.m3s_to_lpm(0.001) == pytest.approx(60.0, rel=1e-15)
    assert isinstance(units.lpm_to_m3s([1.0, 2.0]), np.ndarray)


# ---------------------------------------------------------------- telemetry
def collect(cfg, n, bhp_of_k=lambda k: 1.6e8 + k, q_of_k=lambda k: 0.0167, seed=0, dt=1.0):
    tel = Telemetry(cfg, dt, np.random.default_rng(seed))
    pouts, arrivals = {}, {}
    for k in range(n):
        zp, arr = tel.sample(k, 3.9e7 + k, bhp_of_k(k), q_of_k(k))
        if zp is not None:
            pouts[k] = zp
        if arr:
            arrivals[k] = arr
    return pouts, arrivals


def test_mud_pulse_every_30s_arrives_30s_late():
    cfg = SensorConfig(sigma_bhp=1e-9, bhp_interval_s=30.0, bhp_delay_s=30.0)
    pouts, arrivals = collect(cfg, 301)
    assert sorted(arrivals) == list(range(30, 301, 30))
    for k, arr in arrivals.items():
        assert len(arr) == 1
        stamp, z = arr[0]
        assert stamp == k - 30
        assert z == pytest.approx(1.6e8 + stamp, abs=1e-6)       # the value of the stamp step
    assert sorted(pouts) == list(range(301))                      # p_out every step, no delay
    assert all(abs(pouts[k] - (3.9e7 + k)) < 0.05e5 * 6 for k in pouts)


def test_delay_longer_than_interval_keeps_order():
    cfg = SensorConfig(bhp_interval_s=10.0, bhp_delay_s=25.0)
    _, arrivals = collect(cfg, 200)
    assert sorted(arrivals) == list(range(25, 200, 10))
    assert [a[0][0] for _, a in sorted(arrivals.items())] == list(range(0, 175, 10))


def test_bhp_gated_below_min_flow():
    q_min = units.lpm_to_m3s(400.0)
    q = lambda k: units.lpm_to_m3s(1000.0 if (k < 100 or k >= 200) else 300.0)
    cfg = SensorConfig(bhp_interval_s=10.0, bhp_delay_s=30.0, bhp_min_flow=q_min)
    _, arrivals = collect(cfg, 400, q_of_k=q)
    stamps = [s for arr in arrivals.values() for s, _ in arr]
    assert stamps and all(q(s) >= q_min for s in stamps)
    assert set(stamps) == set(range(0, 100, 10)) | set(range(200, 361, 10))   # 370 would arrive at 400
    # exactly at the threshold is delivered (q_in >= bhp_min_flow)
    _, arr2 = collect(SensorConfig(bhp_min_flow=q_min), 5, q_of_k=lambda k: q_min)
    assert sorted(arr2) == [0, 1, 2, 3, 4]


def test_gating_does_not_shift_the_noise_stream():
    """BHP noise is drawn for every sample, sent or not: the delivered samples are identical."""
    base = SensorConfig(bhp_interval_s=5.0)
    _, a = collect(base, 200, seed=3)
    _, b = collect(SensorConfig(bhp_interval_s=5.0, bhp_min_flow=0.01), 200, seed=3,
                   q_of_k=lambda k: 0.02 if k % 20 < 10 else 0.0)
    assert b and all(b[k] == a[k] for k in b)


def test_outage_windows_for_both_sensors():
    cfg = SensorConfig(bhp_interval_s=30.0, bhp_delay_s=30.0,
                       pout_outages=((100.0, 130.0), (200.0, 230.0)),
                       bhp_outages=((1000.0, 2800.0),))
    pouts, arrivals = collect(cfg, 3300)
    missing = set(range(3300)) - set(pouts)
    assert missing == set(range(100, 130)) | set(range(200, 230))   # [t0, t1): 130 and 230 present
    stamps = {s for arr in arrivals.values() for s, _ in arr}
    assert stamps == set(range(0, 1000, 30)) | set(range(2820, 3270, 30))


@pytest.mark.parametrize("cfg", [SensorConfig(), SensorConfig(bhp_interval_s=30.0, bhp_delay_s=30.0)])
def test_same_seed_same_samples_different_seed_different(cfg):
    a, b, c = collect(cfg, 120, seed=7), collect(cfg, 120, seed=7), collect(cfg, 120, seed=8)
    assert a == b
    assert a[0] != c[0] and a[1] != c[1]
    # noise has the configured size
    e = np.array([a[0][k] - (3.9e7 + k) for k in a[0]])
    assert 0.5 * cfg.sigma_pout < e.std() < 1.5 * cfg.sigma_pout


# ---------------------------------------------------------------- metrics
def test_settle_time_hand_made():
    t = np.arange(10.0)
    assert settle_time(t, [5, 4, 3, 2, 0.5, 0.2, 0.1, 0.1, 0.1, 0.1], 1.0) == 4.0
    assert settle_time(t, [5, 0.1, 0.1, 3, 0.5, 0.2, 0.1, 0.1, 0.1, 0.1], 1.0) == 4.0   # re-excursion
    assert settle_time(t, np.zeros(10), 1.0) == 0.0                                      # always good
    assert np.isnan(settle_time(t, [0, 0, 0, 0, 0, 0, 0, 0, 0, 2.0], 1.0))               # bad at the end
    assert settle_time(t, [0, 0, np.nan, 0, 0, 0, 0, 0, 0, 0], 1.0) == 3.0               # NaN counts as bad
    assert settle_time(t, [0, 0, 0, 0, 0, 1.0, 0, 0, 0, 0], 1.0) == 6.0                  # |e| < tol is strict
    assert settle_time(t, -np.array([5, 4, 3, 2, 0.5, 0.2, 0.1, 0.1, 0.1, 0.1]), 1.0) == 4.0


def test_steady_mask_hand_made():
    t = np.arange(0.0, 12.0, 1.0)
    q1 = [1, 1, 1, 2, 2, 2, 2, 2, 2, 2, 2, 2]
    q2 = [0, 0, 0, 0, 0, 0, 5, 5, 5, 5, 5, 5]
    m = steady_mask(t, [q1, q2], 3.0)
    # changes at t = 3 (q1) and t = 6 (q2); steady again 3 s after each; the start of the run
    # counts as a change (the initial transient is not steady flow)
    expected = [0, 0, 0, 0, 0, 0, 0, 0, 0, 1, 1, 1]
    np.testing.assert_array_equal(m, np.array(expected, bool))
    np.testing.assert_array_equal(steady_mask(t, q1, 0.0), np.ones(12, bool))
    np.testing.assert_array_equal(steady_mask(t, q1, 2.0), np.array([0, 0, 1, 0, 0, 1, 1, 1, 1, 1, 1, 1], bool))


def test_rmse_and_maxabs_skip_nan():
    assert rmse([3.0, -4.0, np.nan]) == pytest.approx(np.sqrt(12.5))
    assert maxabs([3.0, -4.0, np.nan]) == 4.0
    assert np.isnan(rmse([np.nan])) and np.isnan(maxabs([]))


# ---------------------------------------------------------------- run_study
@pytest.fixture(scope="module")
def default_run():
    return run_study()


def test_table_columns_have_equal_length(default_run):
    tab = default_run.table
    n = len(tab["t_s"])
    assert n == 3001
    assert all(len(v) == n for v in tab.values())
    np.testing.assert_array_equal(tab["t_s"], np.arange(3001.0))
    assert "theta_Fa_est" in tab


def test_table_is_consistent_with_its_own_columns(default_run):
    """Metrics recomputed from the table; the truth columns obey the model."""
    tab, m = default_run.table, default_run.metrics
    e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    assert m["bhp_rmse_bar"] == pytest.approx(np.sqrt(np.mean(e ** 2)), rel=1e-12)
    assert m["h_err_final_m"] == pytest.approx(tab["h_est_m"][-1] - tab["h_true_m"][-1], rel=1e-12)
    # AGR truth: BHP - p_out = rho_a g (d - h_r) + F_a q_in (thesis eqs 3.3, 3.4), truth F_a = 4e7
    q = units.lpm_to_m3s(tab["q_in_lpm"])
    lhs = units.bar_to_pa(tab["bhp_true_bar"] - tab["pout_true_bar"])
    np.testing.assert_allclose(lhs, tab["rho_true_kgm3"] * 9.81 * (9220 - 2150) + 4.0e7 * q, rtol=1e-12)
    assert np.all(np.isfinite(tab["bhp_meas_bar"]))          # continuous BHP: every step
    assert m["n_bhp_arrivals"] == 3001 and m["n_rollbacks"] == 0


def test_same_seed_identical_different_seed_different(default_run):
    again = run_study(seed=1)
    for c in default_run.table:
        assert np.array_equal(default_run.table[c], again.table[c], equal_nan=True), c
    assert default_run.metrics == again.metrics
    other = run_study(seed=2, t_end_s=300.0)
    assert not np.array_equal(other.table["bhp_meas_bar"], default_run.table["bhp_meas_bar"][:301])
    assert not np.array_equal(other.table["h_true_m"], default_run.table["h_true_m"][:301])


def test_save_result_writes_csv_and_json(default_run, tmp_path):
    csv_path, json_path = save_result(default_run, tmp_path / "out", "nominal-agr", extra_metrics={"note": 1.5})
    with open(csv_path) as f:
        header = f.readline().strip().split(",")
    assert header == list(default_run.table)
    data = np.loadtxt(csv_path, delimiter=",", skiprows=1)
    assert data.shape == (3001, len(header))
    for j, c in enumerate(header):
        np.testing.assert_allclose(data[:, j], default_run.table[c], rtol=1e-9, equal_nan=True)
    rec = np.genfromtxt(csv_path, delimiter=",", names=True)
    assert list(rec.dtype.names) == header
    doc = json.loads(open(json_path).read())
    assert doc["chapter"] == "nominal-agr"
    assert doc["metrics"]["note"] == 1.5
    for k, v in default_run.metrics.items():
        assert doc["metrics"][k] == (None if isinstance(v, float) and not np.isfinite(v) else pytest.approx(v))
    assert doc["parameters"]["system"] == "agr" and doc["parameters"]["seed"] == 1
    assert set(doc["parameters"]) == set(default_run.params)


@pytest.mark.parametrize("system, seed", [("agr", 1), ("agr", 2), ("ors", 1), ("ors", 2)])
def test_continuous_bhp_design_model_converges(system, seed, default_run):
    """Continuous BHP (defaults) against the design model.

    Thresholds from the physics: BHP moves by g (d - h_r + h) ~ 0.9 bar per kg/m^3 and by
    0.08-0.18 bar per m of level, against a BHP noise of 0.2 bar fused every second; 0.5 m
    and 0.5 kg/m^3 are each a fraction of a bar, well above the ~0.1 m / 0.05 kg/m^3 seen.
    """
    r = default_run if (system, seed) == ("agr", 1) else run_study(system=system, seed=seed)
    m = r.metrics
    assert abs(m["h_err_final_m"]) < 0.5
    assert abs(m["rho_err_final_kgm3"]) < 0.5
    assert m["bhp_max_steady_bar"] < 0.5
    assert abs(m["fqref_err_final_rel"]) < 0.05
    # the initial estimate is off (table 6.2/6.3 vs the truth): convergence is real
    c = StudyConfig(system=system)
    est, tru = build.initial_estimate(c), build.truth(c)
    assert abs(est.h - tru.h) >= 10.0 and abs(est.rho_a - tru.rho_a) >= 10.0


def test_outages_reach_the_table():
    r = run_study(t_end_s=2500.0, pout_outages_s=[(1000, 1300), (2000, 2300)],
                  bhp_outages_s=[(1000, 1300), (2000, 2300)])
    t, tab = r.table["t_s"], r.table
    out = ((t >= 1000) & (t < 1300)) | ((t >= 2000) & (t < 2300))
    assert np.all(np.isnan(tab["pout_meas_bar"][out])) and np.all(np.isfinite(tab["pout_meas_bar"][~out]))
    assert np.all(np.isnan(tab["bhp_meas_bar"][out])) and np.all(np.isfinite(tab["bhp_meas_bar"][~out]))


def test_mud_pulse_study_stamps_and_gating():
    """BHP every 30 s, 30 s late, gated at 400 l/min (thesis 7.2): stamps and gaps in the table."""
    r = run_study(bhp_interval_s=30, bhp_delay_s=30, bhp_min_flow_lpm=400.0)
    tab = r.table
    got = np.isfinite(tab["bhp_meas_bar"])
    np.testing.assert_array_equal(tab["bhp_meas_stamp_s"][got], tab["t_s"][got] - 30.0)
    stamps = tab["bhp_meas_stamp_s"][got].astype(int)
    assert np.all(stamps % 30 == 0)
    assert np.all(tab["q_in_lpm"][stamps] >= 400.0)             # never a gated sample
    low = [s for s in range(0, 2971, 30) if tab["q_in_lpm"][s] < 400.0]
    assert low and not set(low) & set(stamps)
    assert len(stamps) + len(low) == len(range(0, 2971, 30))
    assert r.metrics["n_rollbacks"] == len(stamps)


def test_config_defaults_are_the_thesis_tables():
    c = StudyConfig()
    est = build.initial_estimate(c)
    assert (est.h, est.rho_a, est.F_a) == (2120.0, 1850.0, 3.41e7)
    est = build.initial_estimate(StudyConfig(system="ors"))
    assert (est.h, est.rho_a, est.F_a) == (2020.0, 1880.0, 1.3e8)
    assert build.well(c).q_max == pytest.approx(2000.0 / 60000.0)


def test_pout_outage_does_not_shift_later_noise():
    """Studies that differ only by a p_out outage see the same noise after it:
    noise is drawn for every sample, delivered or not."""
    a = run_study(t_end_s=300.0)
    b = run_study(t_end_s=300.0, pout_outages_s=[(100, 130)])
    np.testing.assert_array_equal(a.table["bhp_meas_bar"][150:], b.table["bhp_meas_bar"][150:])


# ---------------------------------------------------------------- profiles
def test_nominal_profile_gating_window_matches_figure_7_8():
    """The reconstructed AGR profile drops below 400 l/min at ~1240 s and is back at ~1460 s."""
    from mpdlib.studies.profiles import make_profile
    p = make_profile("nominal", "agr", units.lpm_to_m3s(2000.0))
    q400 = units.lpm_to_m3s(400.0)
    assert p.at(1239.0)[0] > q400 > p.at(1241.0)[0]
    assert p.at(1459.0)[0] < q400 < p.at(1461.0)[0]
    assert p.at(0.0) == pytest.approx((units.lpm_to_m3s(1000.0),) * 2 + (0.0,))
    assert p.at(1e6) == p.at(3000.0)                                      # last row holds
    # linear interpolation between breakpoints (700 s: 1000 l/min, 800 s: 1500 l/min)
    assert units.m3s_to_lpm(p.at(750.0)[0]) == pytest.approx(1250.0)
    p2 = make_profile("nominal", "agr", units.lpm_to_m3s(2000.0), scale=0.5)
    assert p2.at(750.0)[0] == pytest.approx(0.5 * p.at(750.0)[0], rel=1e-14)


def test_loop_order_zero_order_hold():
    """Row k logs u_k = profile(t_{k-1}), the flows held over (t_{k-1}, t_k]; the true level
    obeys eq. 3.5 exactly with them when the plant has no flow disturbance."""
    from mpdlib.studies.profiles import make_profile
    r = run_study(system="ors", plant_sigma_q_lpm=0.0, t_end_s=2500.0)
    tab = r.table
    p = make_profile("nominal", "ors", units.lpm_to_m3s(2000.0))
    t = tab["t_s"]
    expected = np.array([p.at(max(tk - 1.0, 0.0)) for tk in t])
    np.testing.assert_allclose(units.lpm_to_m3s(tab["q_in_lpm"]), expected[:, 0], rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(units.lpm_to_m3s(tab["q_fill_lpm"]), expected[:, 2], rtol=1e-12, atol=1e-15)
    q = units.lpm_to_m3s(np.c_[tab["q_in_lpm"], tab["q_out_lpm"], tab["q_fill_lpm"]])
    dh = (q[1:, 0] + q[1:, 2] - q[1:, 1]) / 0.652
    np.testing.assert_allclose(np.diff(tab["h_true_m"]), dh, rtol=1e-6, atol=1e-9)
    assert np.ptp(tab["h_true_m"]) > 1.0       # the level does move in this profile


# ---------------------------------------------------------------- high-fidelity plant
def test_wellsim_plant_runs_through_the_same_runner():
    """plant="wellsim" is accepted wherever plant="design" is; truth columns come from the well."""
    r = run_study(plant="wellsim", t_end_s=120.0, wellsim_cells=40)
    t = r.table
    assert np.all(np.isfinite(t["bhp_true_bar"])) and np.all(np.isfinite(t["h_true_m"]))
    # BHP at the thesis's level band, and the friction "truth" is BHP minus the hydrostatic part
    assert 1600.0 < t["bhp_true_bar"][0] < 1700.0
    assert 3.0 < t["fric_true_bar"][0] < 9.0          # AGR calibration: about 5.7 bar at 1000 l/min
    assert np.all(np.isnan(t["fqref_true_bar"]))       # no friction factor exists in the well
    # continuous BHP: the estimate tracks the well's BHP
    assert r.metrics["bhp_rmse_steady_bar"] < 0.5


def test_wellsim_plant_refuses_bad_cell_count():
    with pytest.raises(ValueError, match=r"wellsim_cells = 2 is out of range; allowed range \[4, 5000\]"):
        StudyConfig(plant="wellsim", wellsim_cells=2)


def test_compressible_design_model_through_the_runner():
    """design_model="compressible" runs end to end; its bit-flow state follows the pump."""
    r = run_study(plant="wellsim", design_model="compressible", t_end_s=400.0, wellsim_cells=40)
    t = r.table
    assert np.all(np.isfinite(t["q_bit_est_lpm"]))
    # after the q_out step the main pump holds 1000 l/min: the estimated bit flow is there too
    assert abs(t["q_bit_est_lpm"][150] - 1000.0) < 20.0
    assert r.metrics["bhp_rmse_steady_bar"] < 0.5
    with pytest.raises(ValueError, match=r"design_model = 'compressible' is not combined"):
        StudyConfig(design_model="compressible", estimator_kind="switched")
    with pytest.raises(ValueError, match=r"model_beta_pa = 1e\+06 Pa is out of range"):
        StudyConfig(design_model="compressible", model_beta_pa=1e6)


def test_plant_cache_replays_the_well_and_refuses_a_different_call():
    from mpdlib.plant.cache import Recorder, Replay
    cache = {}
    a = run_study(plant="wellsim", t_end_s=60.0, wellsim_cells=20, seed=1, cache=cache)
    b = run_study(plant="wellsim", t_end_s=60.0, wellsim_cells=20, seed=2, cache=cache)
    c = run_study(plant="wellsim", t_end_s=60.0, wellsim_cells=20, seed=2)
    assert len(cache) == 1
    for col in b.table:   # replayed run == fresh run, bit for bit
        np.testing.assert_array_equal(b.table[col], c.table[col])
    np.testing.assert_array_equal(a.table["bhp_true_bar"], b.table["bhp_true_bar"])
    rec = next(iter(cache.values()))
    assert isinstance(rec, Recorder)
    rp = Replay(rec)
    rp.reset(*rec.calls[0][0][1:])
    with pytest.raises(RuntimeError, match="replayed plant: call 1"):
        rp.step(1.0, 0.0, 0.0, 0.0)
