"""The BHP model-error state, its flow-dependent noise, the coverage metric and the tuning's identification."""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.analysis.metrics import consistency_metrics, coverage
from mpdlib.estimation.processnoise import FlowNoise
from mpdlib.model.friction import Linear, PiecewiseLinear, WithBias
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams
from mpdlib.studies import tuning
from mpdlib.studies.estimation import StudyConfig, run_study


def test_coverage_by_hand():
    t = np.arange(10.0) * 100.0                      # steps at 0..900 s; from 300 s on: 7 steps
    tab = {"t_s": t, "bhp_est_bar": np.zeros(10), "bhp_true_bar": np.array([9, 9, 9, 0.1, 0.3, 0.5, 1.0, 1.9, 2.1, 5.0]),
           "bhp_std_bar": np.ones(10)}
    assert coverage(tab, "bhp") == pytest.approx(5 / 7)          # |e| <= 2: 0.1 .. 1.9
    assert coverage(tab, "bhp", k=1.0) == pytest.approx(4 / 7)
    assert coverage(tab, "bhp", mask=t >= 800) == pytest.approx(0.0)
    with pytest.raises(ValueError, match="name = 'p'"):
        coverage(tab, "p")


def test_consistency_metrics_by_hand():
    t = np.arange(4.0) * 200.0                      # after 300 s: steps 2, 3
    m = consistency_metrics(t, np.array([9.0, 9.0, 1.0, 3.0]), 2, np.array([np.nan, 1.0, 2.0, 4.0]),
                            np.array([0, 1, 1, 2]), nis_bhp=np.array([np.nan, np.nan, 0.5, np.nan]))
    assert m["nees_mean"] == pytest.approx(2.0)
    assert m["nis_mean_per_dim"] == pytest.approx(6.0 / 3.0)
    assert m["nis_bhp_mean"] == pytest.approx(0.5)
    assert m["nees_inside_frac"] == pytest.approx(1.0)          # both inside chi2_2's [0.0506, 7.38]


@pytest.mark.parametrize("base", [Linear(), PiecewiseLinear([0.0, 0.01, 0.03])])
def test_with_bias_is_the_base_plus_b_and_its_jacobian_is_right(base):
    fr = WithBias(base)
    assert fr.names[-1] == "b" and fr.n == base.n + 1 and fr.scale[-1] == units.PA_PER_BAR
    theta = np.r_[base.from_linear(3e7), 2.5e5]
    q = 0.02
    assert fr.value(q, theta) == pytest.approx(base.value(q, theta[:-1]) + 2.5e5)
    model = SimplifiedModel("agr", WellParams(), fr)
    x = np.r_[1900.0, 1850.0, theta]
    H = model.H_bhp(x, q)
    eps = np.maximum(np.abs(x), 1.0) * 1e-6
    fd = [(model.bhp(x + e, q) - model.bhp(x - e, q)) / (2 * ei) for e, ei in zip(np.diag(eps), eps)]
    np.testing.assert_allclose(H, fd, rtol=1e-6, atol=1e-9)
    assert model.H_pout(x)[-1] == 0.0                            # the model error is in BHP only
    with pytest.raises(ValueError, match="already a WithBias"):
        WithBias(fr)


def _propagate(noise, v, b, steps):
    """The bias's mean and variance through flow steps ``[(q, dq), ...]`` of a FlowNoise (F_bb = φ)."""
    for q, dq in steps:
        phi, Q = noise(q, dq)
        b, v = phi * b, phi ** 2 * v + (Q[noise.index, noise.index] - noise.Q[noise.index, noise.index])
    return b, v


def test_flow_noise_forgets_the_same_for_a_ramp_and_a_jump():
    n = FlowNoise(np.diag([1.0, 2.0, 3.0]), 2, sigma=2.0, q_corr=0.01, low=0.7, q_split=0.001)
    jump = _propagate(n, 0.5, 1.0, [(0.05, 0.04)])
    ramp = _propagate(n, 0.5, 1.0, [(0.05, 0.004)] * 10)
    phi = np.exp(-4.0)
    assert jump[0] == pytest.approx(phi) and jump[1] == pytest.approx(phi ** 2 * 0.5 + 4.0 * (1 - phi ** 2))
    assert ramp == pytest.approx(jump)
    assert _propagate(n, 0.5, 1.0, [(0.05, 0.0)] * 7) == pytest.approx((1.0, 0.5))   # steady flow: nothing
    assert n(0.0005, 0.0)[1][2, 2] == pytest.approx(3.7)                              # low flow: the extra walk
    k = FlowNoise(np.diag([1.0, 2.0, 3.0]), 2, kappa=0.5)                            # the Brownian part
    assert _propagate(k, 0.0, 0.0, [(0.05, 0.004)] * 10)[1] == pytest.approx(0.25 * 0.04)
    phis, d = n.diagonal(np.array([0.0005, 0.05]), np.array([0.0, 0.04]))
    np.testing.assert_allclose(phis, [1.0, phi])
    np.testing.assert_allclose(d[2], [3.7, 3.0 + 4.0 * (1 - phi ** 2)])
    with pytest.raises(ValueError, match="q_corr = 0"):
        FlowNoise(np.eye(3), 2, sigma=1.0, q_corr=0.0)
    with pytest.raises(ValueError, match="q_corr = None with sigma = 1"):
        FlowNoise(np.eye(3), 2, sigma=1.0)


def test_the_ekf_step_decays_the_bias_by_phi():
    from mpdlib.studies.build import build_study
    cfg = StudyConfig.from_params(system="agr", t_end_s=10.0, tuning="flow_bias", bias_rw_bar=0.01, bias_flow_bar=0.0,
                                  bias_sigma_bar=2.0, bias_qcorr_lpm=300.0, bias_rw_low_bar=0.1)
    f = build_study(cfg).filter
    i = f.noise.index
    f.x[i] = 1.5
    P0, q0 = f.P.copy(), f._q_last
    u = (q0 + units.lpm_to_m3s(150.0), q0, 0.0)
    f.predict(u)
    phi = np.exp(-0.5)
    assert f.x[i, 0] == pytest.approx(phi * 1.5)
    dQ = (2.0 ** 2) * (1 - phi ** 2) + 0.01 ** 2 * cfg.dt_s          # bar^2: the state reads in bar
    assert f.P[i, i] == pytest.approx(phi ** 2 * P0[i, i] + dQ, rel=1e-9)
    assert f.P[0, i] == pytest.approx(phi * P0[0, i], abs=1e-12)


def test_batched_flow_noise_equals_the_single_filter():
    from mpdlib.studies.build import build_study
    from mpdlib.studies.loop import Recorder, simulate
    p = dict(system="agr", t_end_s=400.0, bhp_interval_s=30.0, bhp_delay_s=30.0, tuning="flow_bias",
             bias_rw_bar=0.01, bias_flow_bar=0.5, bias_sigma_bar=2.0, bias_qcorr_lpm=300.0, bias_rw_low_bar=0.1)
    cfg = StudyConfig.from_params(**p)
    st = build_study(cfg, seeds=[3, 4])
    rec = Recorder(store_P=False)
    simulate(st.plant, st.sensors, st.fusion, st.controller, st.n_steps, cfg.dt_s, rec)
    single = run_study(**p, seed=4)
    np.testing.assert_allclose(np.array(rec.x)[:, 1, 0], single.table["h_est_m"], rtol=1e-9)
    np.testing.assert_allclose(np.array(rec.x)[:, 1, 3], single.table["theta_b_est"], rtol=1e-7, atol=1e-3)
    assert single.table["theta_b_est"].std() > 1e3                  # the bias moves (Pa)


def test_tuning_resolves_by_plant_and_thesis_has_no_model_error_state():
    assert tuning.resolve(StudyConfig.from_params(plant="design")) == "thesis"
    assert tuning.resolve(StudyConfig.from_params(plant="wellsim")) == "flow_bias"
    assert tuning.noise(StudyConfig.from_params(tuning="thesis")) is None
    n = tuning.noise(StudyConfig.from_params(tuning="flow_bias", bias_rw_bar=0.02, bias_flow_bar=0.4,
                                             bias_rw_low_bar=0.0, bias_sigma_bar=0.3, bias_qcorr_lpm=200.0))
    assert (n.rw_bar, n.kappa_bar, n.sigma_bar, n.qcorr_lpm, n.source) == (0.02, 0.4, 0.3, 200.0, "set by the study")
    stored = tuning.noise(StudyConfig.from_params(plant="wellsim", system="ors"))
    assert stored.source.startswith("stored") and stored.kappa_bar > 0 and stored.sigma_bar == 0.0
    part = tuning.noise(StudyConfig.from_params(plant="wellsim", system="ors", bias_flow_bar=1.5))
    assert part.kappa_bar == 1.5 and part.rw_bar == stored.rw_bar and part.source.endswith("partly set by the study")
    with pytest.raises(ValueError, match="bias_sigma_bar = 0.3 bar needs bias_qcorr_lpm"):
        tuning.noise(StudyConfig.from_params(plant="wellsim", bias_sigma_bar=0.3))


def test_the_stored_tunings_belong_to_the_shipped_wells_as_they_are():
    """tools/identify_tuning.py wrote them: a well file changed since would silently lose its tuning."""
    import json
    from mpdlib.wells.load import load_well, shipped
    with open(tuning.STORE) as f:
        table = json.load(f)
    assert set(table) == set(shipped())
    for name, entry in table.items():
        spec = load_well(name)
        assert entry["well_key"] == spec.key(), f"{name}: re-run tools/identify_tuning.py {name}"
        for system in ("agr", "ors"):
            if spec.system in (None, system):
                for method in ("bias", "flow_bias"):
                    v = entry[system][tuning.store_key(method, "incompressible")]
                    assert v["rw_bar"] > 0 and v["n_evaluations"] >= 1


def test_identification_runs_for_a_filter_the_batch_does_not_have():
    cfg = StudyConfig.from_params(system="agr", plant="wellsim", wellsim_cells=30)
    got = tuning.identify(cfg, "bias", seeds=(9001,), t_end_s=700.0, design_model="compressible")
    assert got["criterion"].startswith("covariance matching") and got["rw_bar"] > 0


def test_covariance_matching_finds_the_random_walk_where_the_bhp_nis_is_one():
    """The identification on a short run: at the identified q_b the BHP innovations are as large as predicted."""
    cfg = StudyConfig.from_params(system="agr", plant="wellsim", wellsim_cells=30)
    cache = {}
    got = tuning.identify(cfg, "bias", seeds=(9001, 9002), cache=cache, t_end_s=1500.0)
    assert got["criterion"].startswith("covariance matching") and got["n_evaluations"] <= 12
    base = {**tuning.training_params(cfg, "bias"), "t_end_s": 1500.0}
    at = tuning.innovation_stats({**base, "bias_rw_bar": got["rw_bar"]}, (9001, 9002), cache)
    assert at["nis_bhp_mean"] == pytest.approx(1.0, abs=0.05)
    # and the thesis's filter on the same data is over-confident: its BHP NIS is far above 1
    thesis = tuning.innovation_stats({**base, "tuning": "thesis"}, (9001, 9002), cache)
    assert thesis["nis_bhp_mean"] > 1.5


def test_the_model_error_state_makes_the_band_hold_on_a_short_run():
    p = dict(system="agr", plant="wellsim", wellsim_cells=30, t_end_s=1500.0, bhp_interval_s=30.0, bhp_delay_s=30.0)
    thesis = run_study(**p, tuning="thesis").metrics["bhp_coverage_2sigma"]
    ours = run_study(**p).metrics["bhp_coverage_2sigma"]
    assert thesis < 0.8 < 0.9 <= ours


def test_wellconsistency_case_runs_and_its_flow_disturbance_moves_the_level():
    from mpdlib.analysis import wellconsistency as wc
    c = wc.run_case("agr", "mud pulse", "flow_bias", [1, 2, 3], t_end_s=400.0, wellsim_cells=30)
    assert c["bhp_err"].shape == (401, 3) and np.all(np.isfinite(c["bhp_std"]))
    s = wc.summary(c)
    assert 0.0 <= s["all"]["bhp_coverage_2sigma"] <= 1.0 and s["n_runs"] == 3
    c0 = wc.run_case("agr", "mud pulse", "flow_bias", [1, 2, 3], t_end_s=400.0, wellsim_cells=30, sigma_q_lpm=0.0)
    assert np.std(c["h_err"][-1]) > np.std(c0["h_err"][-1])


def test_consistency_page_words_the_summaries():
    from mpdlib.analysis import wellconsistency as wc
    from mpdlib.report import wcpage
    cases = {("agr", "mud pulse", t): wc.run_case("agr", "mud pulse", t, [1, 2], t_end_s=400.0, wellsim_cells=30)
             for t in ("thesis", "flow_bias")}
    summ = {k: wc.summary(c) for k, c in cases.items()}
    table = wcpage.summary_table(summ)
    assert "| AGR, mud pulse | flow_bias (ML) |" in table and "nan" not in table
    lead = wcpage.verdict(summ, 2)
    b = summ[("agr", "mud pulse", "flow_bias")]["all"]
    assert f"model-error state {100 * b['bhp_coverage_2sigma']:.0f} %" in lead
    assert "mismatch RMS" in wcpage.error_table(summ)
    assert wcpage.why_not(summ).startswith("**Why the step-by-step averages")
