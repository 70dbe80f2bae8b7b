"""Monte-Carlo statistics (mpdlib.analysis.consistency) and the Monte-Carlo chapter's data (mpdlib.analysis.mcchapter).

NEES and NIS of Gaussian samples with a known covariance must average to their
degrees of freedom and lie inside their 95 % chi-square bands about 95 % of the
time; a covariance twice too large must be seen as pessimistic. The RMSE over
runs, the spread and the chapter's tunings are checked on hand-worked numbers.
"""

import math
from types import SimpleNamespace

import numpy as np
import pytest
from scipy.stats import chi2

from mpdlib.analysis import consistency as cs
from mpdlib.analysis import mcchapter as mcc
from mpdlib.model.friction import Q_REF
from mpdlib.studies.montecarlo import run_batch


def _nees_sample(R, N, P_true, P_filter, seed=0):
    """NEES e^T P_filter^-1 e of errors e ~ N(0, P_true), shape (R, N)."""
    rng = np.random.default_rng(seed)
    e = rng.multivariate_normal(np.zeros(len(P_true)), P_true, size=(R, N))
    return np.einsum("rki,ij,rkj->rk", e, np.linalg.inv(P_filter), e)


def test_chi2_band_by_hand():
    lo, hi = cs.chi2_band(3, 1)
    assert lo == pytest.approx(0.2157953, rel=1e-6) and hi == pytest.approx(9.3484036, rel=1e-6)
    lo, hi = cs.chi2_band(200 * 3, 200)        # the chapter's band for 200 runs of 3 states
    assert (round(lo, 2), round(hi, 2)) == (2.67, 3.35)
    lo, hi = cs.chi2_band(np.array([1, 2]), 1)
    np.testing.assert_allclose(lo, chi2.ppf(0.025, [1, 2]))
    with pytest.raises(ValueError, match="total_dof"):
        cs.chi2_band(0, 5)
    with pytest.raises(ValueError, match="n_runs"):
        cs.chi2_band(3, 0)


def test_nees_of_a_consistent_gaussian_sample():
    P = np.array([[4.0, 1.0, 0.0], [1.0, 2.0, 0.3], [0.0, 0.3, 1.0]])
    R, N = 50, 600
    t = np.arange(N, dtype=float)
    c = cs.nees_consistency(_nees_sample(R, N, P, P), t, 3)
    # the mean over 300 steps of the average of 50 chi2(3): sd sqrt(6 / (50 * 300)) = 0.02
    assert c["nees_mean_after_300s"] == pytest.approx(3.0, abs=0.1)
    assert c["nees_inside_frac"] == pytest.approx(0.95, abs=0.05)   # binomial sd over 300 steps: 0.013
    assert c["anees"].shape == (N,) and c["n_states"] == 3
    assert c["nees_band"] == pytest.approx(tuple(chi2.ppf([0.025, 0.975], R * 3) / R))


def test_nees_of_a_pessimistic_filter():
    P = np.diag([1.0, 1.0, 1.0])
    c = cs.nees_consistency(_nees_sample(50, 400, P, 2 * P), np.arange(400.0), 3)
    assert c["nees_mean_after_300s"] == pytest.approx(1.5, abs=0.1)        # E[e^T (2P)^-1 e] = n / 2
    assert c["nees_mean_after_300s"] < c["nees_band"][0] and c["nees_inside_frac"] == 0.0


def test_nees_ignores_the_start_and_refuses_a_short_run():
    nees = np.full((4, 5), 3.0)
    nees[:, 0] = 1e6                          # the fixed initial error: before after_s
    c = cs.nees_consistency(nees, np.arange(5.0) * 100.0, 3, after_s=100.0)
    assert c["nees_mean_after_300s"] == 3.0 and c["nees_inside_frac"] == 1.0
    with pytest.raises(ValueError, match="after_s"):
        cs.nees_consistency(nees, np.arange(5.0), 3, after_s=300.0)


def test_nis_of_a_consistent_gaussian_sample():
    rng = np.random.default_rng(1)
    R, N = 40, 500
    dim = rng.integers(0, 3, size=(R, N))     # 0, 1 or 2 measurements per step and run
    y = rng.standard_normal((R, N, 2)) * np.array([2.0, 0.5])
    nis = np.where(dim == 2, (y[..., 0] / 2.0) ** 2 + (y[..., 1] / 0.5) ** 2, (y[..., 0] / 2.0) ** 2)
    nis = np.where(dim == 0, np.nan, nis)
    c = cs.nis_consistency(nis, dim)
    assert c["nis_mean_per_dim"] == pytest.approx(1.0, abs=0.03)
    assert c["nis_inside_frac"] == pytest.approx(0.95, abs=0.04)
    np.testing.assert_array_equal(c["nis_dims"], dim.sum(axis=0))
    assert c["anis"][0] == pytest.approx(np.nansum(nis[:, 0]) / R)
    c2 = cs.nis_consistency(4 * nis, dim)     # innovations twice their predicted sd: optimistic
    assert c2["nis_mean_per_dim"] == pytest.approx(4.0, abs=0.15) and c2["nis_inside_frac"] < 0.01


def test_consistency_of_a_batch_uses_every_state():
    r = run_batch(seeds=range(1, 9), t_end_s=400.0)
    c = cs.consistency(r)
    assert c["n_states"] == r.x.shape[2] == 3
    assert c["nees_mean_after_300s"] == pytest.approx(np.nanmean(np.nanmean(r.nees, axis=0)[r.t_s >= 300.0]))
    assert c["nis_mean_per_dim"] == pytest.approx(1.0, abs=0.1)    # the predicted measurements are right


def test_rmse_over_runs_by_hand():
    err = np.array([[1.0, 2.0], [3.0, np.nan]])
    var = np.array([[4.0, 1.0], [16.0, 9.0]])
    e, s = cs.rmse_over_runs(err, var)
    np.testing.assert_allclose(e, [math.sqrt(5.0), 2.0])
    np.testing.assert_allclose(s, [math.sqrt(10.0), math.sqrt(5.0)])


def test_friction_rmse_is_at_1000_lpm():
    r = SimpleNamespace(state_names=("h", "rho_a", "Fa"), err=np.zeros((2, 3, 3)), P_diag=np.ones((2, 3, 3)))
    r.err[:, :, 2] = [[3e5, 0.0, 1e6], [4e5, 0.0, -1e6]]
    e, s = cs.friction_rmse(r)
    np.testing.assert_allclose(e, np.array([math.sqrt(12.5e10), 0.0, 1e6]) * Q_REF)
    np.testing.assert_allclose(s, Q_REF)
    with pytest.raises(ValueError, match="linear"):
        cs.friction_rmse(SimpleNamespace(state_names=("h", "rho_a", "a", "b")))
    with pytest.raises(ValueError, match="name = 'q'"):
        cs.state_rmse(r, "q")


def test_per_run_rmse_and_spread_by_hand():
    err = np.array([[9.0, 3.0, 4.0], [9.0, 1.0, 1.0], [9.0, 0.0, 0.0]])
    v = cs.per_run_rmse(err, np.array([False, True, True]))
    np.testing.assert_allclose(v, [math.sqrt(12.5), 1.0, 0.0])
    assert cs.spread([1.0, 2.0, 3.0, 4.0, 5.0]) == [1.2, 3.0, 4.8]
    with pytest.raises(ValueError, match="mask"):
        cs.per_run_rmse(err, np.zeros(3, bool))


# --------------------------------------------------------------------------- the chapter
def test_chapter_schema_and_tunings():
    cfg = mcc.MCChapter.from_params(n_seeds=3, first_seed=5)
    assert cfg.seeds == [5, 6, 7]
    assert cfg.base() == {"system": "agr", "well": "thesis", "well_overrides": {}, "t_end_s": 3000.0}
    with pytest.raises(ValueError, match="t_end_s"):
        mcc.MCChapter.from_params(t_end_s=200.0)       # shorter than the 300 s warm-up
    matched = mcc.tunings("agr")["matched to the plant"]
    assert matched["q_h_m"] == pytest.approx(5.0 / 60000.0 / 0.652)   # 5 l/min over the riser area 0.652 m^2
    assert mcc.tunings("ors")["default"] == {}


def test_end_summary_and_sweep_point():
    cfg = mcc.MCChapter.from_params(n_seeds=6, t_end_s=400.0)
    res = mcc.run_cases(cfg)
    assert set(res) == {(c, tn) for c in mcc.CASES for tn in mcc.tunings()}
    cons = {k: cs.consistency(r) for k, r in res.items()}
    bnds = mcc.bounds(cfg)
    summ = mcc.end_summary(res, cons, bnds)
    key = ("nominal (continuous BHP)", "default")
    s = summ[" / ".join(key)]
    r = res[key]
    e_bar = np.sqrt(np.mean((r.err[:, -1, 2] * Q_REF / 1e5) ** 2))
    assert s["friction_rmse_final_bar"] == pytest.approx(e_bar, rel=1e-12)
    assert s["crlb_plant_final_bar"] == pytest.approx(bnds[key][1].friction_std()[-1] / 1e5, rel=1e-12)
    per_run = np.sqrt(np.mean(r.bhp_err_bar[:, r.t_s >= 300.0] ** 2, axis=1))
    assert s["bhp_rmse_p5_p50_p95_bar"][1] == pytest.approx(np.median(per_run))
    assert s["nees_mean_after_300s"] == cons[key]["nees_mean_after_300s"]
    m = mcc.mc_point(1e-3, 1.0, 0.0, seed=1, n=6, t_end_s=400.0)
    assert m["nees_mean_after_300s"] == pytest.approx(s["nees_mean_after_300s"], rel=1e-12)   # the same 6 runs
    assert m["friction_sigma_final_bar"] == pytest.approx(s["friction_sigma_final_bar"], rel=1e-12)
