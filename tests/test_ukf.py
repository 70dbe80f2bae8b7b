"""The augmented UKF (mpdlib.estimation.ukf.AugmentedUKF) against the augmented EKF and under rollback.

What the tests rely on: the dynamics of every design model are linear in the state,
so the unscented prior equals the EKF's to rounding. The measurements are
bilinear, ``h(x) = c + H x + g x_h x_rho``. With the sigma points of
``mpdlib.estimation.ukf`` (alpha = 1, beta = 2, kappa = 0) the UKF's update then differs from
the EKF's in exactly two places: the predicted measurement carries ``g P_{h rho}``,
and every entry of the innovation covariance gains ``(n + 1) (g P_{h rho})^2``. The cross-covariance is
``P H^T`` in both filters. When ``P_{h rho} = 0`` (a diagonal prior) the two
updates coincide.
"""

import numpy as np
import pytest

from mpdlib.model.compressible import CompressibleModel
from mpdlib.estimation.fusion import DelayedFusion
from mpdlib.estimation.ekf import AugmentedEKF
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams
from mpdlib.studies.estimation import run_study
from mpdlib.estimation.ukf import AugmentedUKF

from conftest import FRICTIONS, friction_by_name, rel_err_cov, rel_err_vec

SIG_POUT, SIG_BHP = 0.05e5, 0.2e5
G = 9.81


def args(model, rng=None):
    fr = model.friction
    Fa = 3.41e7 if model.system == "agr" else 1.3e8
    x0 = np.r_[2120.0, 1850.0, fr.from_linear(Fa)]
    P0_std = np.r_[20.0, 30.0, 0.5 * fr.scale * 3.41]
    q_std = np.r_[2e-4, 1e-3, 1e-3 * fr.scale]
    if rng is not None:
        x0[2:] += rng.uniform(0.5, 2.0, fr.n) * fr.scale
    if isinstance(model, CompressibleModel):
        x0 = model.x0(x0[0], x0[1], x0[2:], 0.0167)
        P0_std, q_std = model.extend(P0_std, 1e-4), model.extend(q_std, 1e-5)
    return x0, P0_std, q_std


def pair(model, rng=None, **kw):
    a = args(model, rng)
    return (AugmentedEKF(model, *a, SIG_POUT, SIG_BHP, **kw),
            AugmentedUKF(model, *a, SIG_POUT, SIG_BHP, **kw))


def correlated_P(n, rng, scale=1.0):
    A = rng.normal(size=(n, n))
    return scale * (A @ A.T + n * np.eye(n))


def scenario(system, n, rng):
    """Flows with occasional steps, a true state near the estimate, noisy p_out (mostly) and BHP."""
    m = SimplifiedModel(system, WellParams(), friction_by_name("linear"))
    x = np.array([2130.0, 1840.0, 4.0e7] if system == "agr" else [2040.0, 1865.0, 1.1e8])
    q_in = q_out = 0.0167
    q_f = 0.0
    steps = []
    for k in range(n):
        if rng.random() < 0.05:
            q_in = rng.uniform(0.003, 0.03)
            q_out = q_in + rng.uniform(-0.004, 0.004)
            q_f = rng.uniform(0.0, 0.004) if system == "ors" else 0.0
        if k > 0:
            x[0] += (q_in + q_f - q_out) / m.well.A
        zp = m.p_out(x) + rng.normal(0, SIG_POUT) if rng.random() < 0.9 else None
        zb = m.bhp(x, q_in) + rng.normal(0, SIG_BHP)
        steps.append(((q_in, q_out, q_f), zp, zb))
    return m, steps


def drive_fusion(filt, steps, bhp_every, delay, horizon=40):
    """Run ``filt`` through DelayedFusion; BHP stamped every ``bhp_every`` steps, arriving ``delay`` late."""
    fus = DelayedFusion(filt, horizon, "rollback")
    pending = {}
    out = []
    for k, (u, zp, zb) in enumerate(steps):
        if k % bhp_every == 0:
            pending.setdefault(k + delay, []).append((k, zb))
        fus.step(u, zp, pending.pop(k, []))
        out.append((filt.x_phys.copy(), filt.P_phys.copy()))
    return out, fus


# ---------------------------------------------------------------- construction
@pytest.mark.parametrize("scaled", [True, False])
@pytest.mark.parametrize("friction", FRICTIONS)
def test_same_scaled_state_covariance_and_noise_as_the_ekf(friction, scaled, rng):
    ekf, ukf = pair(SimplifiedModel("ors", WellParams(), friction_by_name(friction)), rng, dt=2.0, scaled=scaled)
    np.testing.assert_array_equal(ukf.scale, ekf.scale)
    np.testing.assert_array_equal(ukf.x, ekf.x[:, 0])
    np.testing.assert_array_equal(ukf.P, ekf.P)
    np.testing.assert_array_equal(ukf.Q, ekf.Q)
    np.testing.assert_array_equal(ukf.x_phys, ekf.x_phys)
    np.testing.assert_allclose(ukf.P_phys, ekf.P_phys, rtol=1e-15)
    assert (ukf.sigma_pout, ukf.sigma_bhp, ukf._dt) == (ekf.sigma_pout, ekf.sigma_bhp, 2.0)
    # alpha = 1, beta = 2, kappa = 0: no negative weight, W_0 = 0 for the mean and 2 for the covariance
    n = ukf.model.n
    assert ukf.Wm[0] == 0.0 and ukf.Wc[0] == 2.0
    np.testing.assert_allclose(ukf.Wm[1:], 1.0 / (2 * n), rtol=1e-15)
    assert ukf.model is ekf.model


def test_bad_construction_refused_like_the_ekf():
    m = SimplifiedModel("agr", WellParams(), friction_by_name("linear"))
    good = dict(x0=[2120, 1850, 3.41e7], P0_std=[20, 30, 1e7], q_std=[1e-3, 1e-3, 1e3],
                sigma_pout=5e3, sigma_bhp=2e4)
    bad = [({"x0": [2120, 1850]}, r"x0 has shape \(2,\); expected \(3,\)"),
           ({"dt": -1.0}, r"dt = -1 s is out of range; allowed range \(0, inf\]"),
           ({"sigma_bhp": 0.0}, r"sigma_bhp = 0 Pa is out of range; allowed range \(0, inf\]"),
           ({"P0_std": [20, -30, 1e7]}, r"P0_std\[1\]"),
           ({"q_std": [1e-3, np.nan, 1e3]}, r"q_std\[1\]")]
    for change, msg in bad:
        with pytest.raises(ValueError, match=msg):
            AugmentedEKF(m, **{**good, **change})
        with pytest.raises(ValueError, match=msg):
            AugmentedUKF(m, **{**good, **change})


def test_covariance_not_positive_definite_refused_with_a_clear_error():
    ekf, ukf = pair(SimplifiedModel("agr", WellParams(), friction_by_name("linear")))
    ukf.P = np.diag([1.0, -1.0, 1.0])
    with pytest.raises(np.linalg.LinAlgError, match="covariance not positive definite"):
        ukf.predict((0.0167, 0.0167, 0.0))
    ukf.P = np.array([[1.0, 2.0, 0.0], [2.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    with pytest.raises(np.linalg.LinAlgError, match=r"eigenvalues .*-1"):
        ukf.update_many([("pout", 3.9e7, 0.0167)])
    ukf.P = np.array([[1.0, 0.5, 0.0], [0.5, 0.0, 0.0], [0.0, 0.0, 1.0]])  # zero variance, non-zero covariance
    with pytest.raises(np.linalg.LinAlgError, match=r"zero variance .*rows \[1\]"):
        ukf.update_many([("pout", 3.9e7, 0.0167)])


def test_known_friction_stays_fixed():
    """P0_std = q_std = 0 for the friction (piecewise-friction chapter): a singular P is allowed."""
    m, steps = scenario("agr", 200, np.random.default_rng(3))
    x0, P0_std, q_std = args(m)
    P0_std[2] = q_std[2] = 0.0
    ekf = AugmentedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP)
    ukf = AugmentedUKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP)
    A, _ = drive_fusion(ekf, steps, 1, 0)
    B, _ = drive_fusion(ukf, steps, 1, 0)
    assert ukf.x_phys[2] == x0[2] and np.all(ukf.P[2] == 0.0) and np.all(ukf.P[:, 2] == 0.0)
    assert abs(B[-1][0][0] - A[-1][0][0]) < 0.05 * np.sqrt(A[-1][1][0, 0])


# ---------------------------------------------------------------- the unscented transform, step by step
@pytest.mark.parametrize("compressible", [False, True])
def test_predict_equals_the_ekf_for_linear_dynamics(compressible, rng):
    fr = friction_by_name("affine")
    m = (CompressibleModel("agr", WellParams(), fr) if compressible else SimplifiedModel("agr", WellParams(), fr))
    ekf, ukf = pair(m, rng, dt=5.0)
    P = correlated_P(m.n, rng)
    ekf.P, ukf.P = P.copy(), P.copy()
    for u in [(0.02, 0.015, 0.0), (0.01, 0.018, 0.0), (0.0, 0.0, 0.0)]:
        ekf.predict(u)
        ukf.predict(u)
        assert rel_err_vec(ukf.x_phys, ekf.x_phys, np.abs(ekf.x_phys) + np.sqrt(np.diag(ekf.P_phys))) < 1e-12
        assert rel_err_cov(ukf.P_phys, ekf.P_phys) < 1e-12
        np.testing.assert_array_equal(ukf.P, ukf.P.T)


@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("friction", FRICTIONS)
@pytest.mark.parametrize("kinds", [("pout",), ("bhp",), ("pout", "bhp"), ("bhp", "pout", "bhp")])
def test_update_from_a_diagonal_prior_equals_the_ekf(system, friction, kinds, rng):
    """P_{h rho} = 0: the unscented update of a bilinear measurement is the EKF update, exactly."""
    m = SimplifiedModel(system, WellParams(), friction_by_name(friction))
    ekf, ukf = pair(m, rng)
    x = ekf.x_phys + np.r_[rng.normal(0, 10), rng.normal(0, 15), rng.normal(0, 1.0, m.friction.n) * m.friction.scale]
    meas = [(k, (m.p_out(x) if k == "pout" else m.bhp(x, q)) + rng.normal(0, 1e4), q)
            for k, q in zip(kinds, rng.uniform(0.0, 0.035, len(kinds)))]
    ekf.update_many(meas)
    ukf.update_many(meas)      # before any predict, as DelayedFusion does at k = 0
    assert rel_err_vec(ukf.x_phys, ekf.x_phys, np.abs(ekf.x_phys) + np.sqrt(np.diag(ekf.P_phys))) < 1e-10
    assert rel_err_cov(ukf.P_phys, ekf.P_phys) < 1e-9


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_update_with_correlation_differs_by_the_bilinear_terms(system, rng):
    """Correlated prior: innovation = EKF innovation - g P_{h rho}; gain = P H^T S_ukf^-1."""
    m = SimplifiedModel(system, WellParams(), friction_by_name("linear"))
    ekf, ukf = pair(m, rng)
    P = correlated_P(m.n, rng, scale=50.0)
    ekf.P, ukf.P = P.copy(), P.copy()
    meas = [("pout", m.p_out(ekf.x_phys) + 3e4, 0.02), ("bhp", m.bhp(ekf.x_phys, 0.02) - 5e4, 0.02)]
    x_prior = ukf.x.copy()
    H = ekf._rows([k for k, _, _ in meas], [q for _, _, q in meas])
    ekf.update_many(meas)
    ukf.update_many(meas)
    shift = G * P[0, 1]                                     # g P_{h rho}, Pa, in both p_out and BHP
    np.testing.assert_allclose(ukf.y, ekf.y[:, 0] - shift, rtol=0, atol=1e-6 * np.abs(ekf.y).max())
    S_ekf = H @ P @ H.T + np.diag([SIG_POUT ** 2, SIG_BHP ** 2])
    # h is the first state, so only the first Cholesky column mixes h and rho: S grows by (n + 1)(g P_{h rho})^2
    np.testing.assert_allclose(ukf.S - S_ekf, (m.n + 1) * shift ** 2 * np.ones((2, 2)), rtol=1e-6)
    np.testing.assert_allclose(ukf.K, P @ H.T @ np.linalg.inv(ukf.S), rtol=1e-9)
    np.testing.assert_allclose(ukf.x, x_prior + ukf.K @ ukf.y, rtol=1e-14)
    assert shift != 0 and abs(shift) < 0.2 * np.abs(ekf.y).max()   # a real but small difference


# ---------------------------------------------------------------- runs
@pytest.mark.parametrize("system", ["agr", "ors"])
def test_ukf_and_ekf_agree_on_the_design_model(system):
    """A few hundred steps with p_out every second and BHP every 5 s: states within a few % of a sigma."""
    m, steps = scenario(system, 400, np.random.default_rng(11))
    ekf, ukf = pair(m)
    A, _ = drive_fusion(ekf, steps, 5, 0)
    B, _ = drive_fusion(ukf, steps, 5, 0)
    for k in range(100, 400, 25):
        (xa, Pa), (xb, Pb) = A[k], B[k]
        sd = np.sqrt(np.diag(Pa))
        assert np.max(np.abs(xb - xa) / sd) < 0.05, k
        assert rel_err_cov(Pb, Pa) < 1e-3, k
    # the filters did learn: h and rho_a are far better known than at the start
    assert np.all(np.sqrt(np.diag(B[-1][1]))[:2] < 0.2 * np.array([20.0, 30.0]))


@pytest.mark.parametrize("system, delay, every", [("agr", 30, 30), ("ors", 20, 7)])
def test_rollback_equals_on_time_fusion(system, delay, every):
    """DelayedFusion with the UKF: at step k, the rollback filter equals an on-time UKF that got the
    samples stamped up to k - delay (those received by k)."""
    m, steps = scenario(system, 300, np.random.default_rng(7))
    A, fus = drive_fusion(AugmentedUKF(m, *args(m), SIG_POUT, SIG_BHP), steps, every, delay)
    assert fus.rollbacks > 5
    for k in (delay + 3 * every + 1, 200, len(steps) - 1):
        B = on_time(m, steps, every, last_stamp=k - delay)
        assert rel_err_vec(A[k][0], B[k][0], np.abs(B[k][0]) + np.sqrt(np.diag(B[k][1]))) < 1e-9, k
        assert rel_err_cov(A[k][1], B[k][1]) < 1e-9, k
    # not vacuous: the BHP samples moved the estimate
    C = on_time(m, steps, every, last_stamp=-1)
    assert np.sqrt(A[-1][1][2, 2]) < 0.5 * np.sqrt(C[-1][1][2, 2])


def on_time(m, steps, every, last_stamp):
    """An on-time UKF: BHP stamped every ``every`` steps up to ``last_stamp``, fused at its own step."""
    filt = AugmentedUKF(m, *args(m), SIG_POUT, SIG_BHP)
    fus = DelayedFusion(filt, 0, "rollback")
    out = []
    for k, (u, zp, zb) in enumerate(steps):
        fus.step(u, zp, [(k, zb)] if (k % every == 0 and k <= last_stamp) else [])
        out.append((filt.x_phys.copy(), filt.P_phys.copy()))
    return out


def test_restore_leaves_no_stale_sigma_points(rng):
    """predict, snapshot, predict again (new sigma points), restore, update == update straight after predict."""
    m = SimplifiedModel("agr", WellParams(), friction_by_name("linear"))
    _, a = pair(m)
    _, b = pair(m)
    u1, u2 = (0.02, 0.015, 0.0), (0.005, 0.03, 0.0)
    meas = [("pout", 3.9e7, 0.02), ("bhp", 4.3e8, 0.02)]
    for f in (a, b):
        f.predict(u1)
        f.update_many(meas)
        f.predict(u1)
    snap = b.snapshot()
    b.predict(u2)
    b.update_many(meas)
    b.restore(snap)
    a.update_many(meas)
    b.update_many(meas)
    np.testing.assert_array_equal(a.x, b.x)
    np.testing.assert_array_equal(a.P, b.P)


def test_helpers_and_empty_update():
    m = SimplifiedModel("agr", WellParams(), friction_by_name("linear"))
    _, ukf = pair(m)
    x = ukf.x_phys
    assert ukf.predict_bhp(0.0123) == m.bhp(x, 0.0123)
    assert ukf.predict_pout() == m.p_out(x)
    x0, P0 = ukf.x.copy(), ukf.P.copy()
    ukf.update_many([])
    np.testing.assert_array_equal(ukf.x, x0)
    np.testing.assert_array_equal(ukf.P, P0)


@pytest.mark.parametrize("extra", [
    {},
    {"bhp_interval_s": 30.0, "bhp_delay_s": 30.0},
    {"system": "ors", "plant": "wellsim", "wellsim_cells": 40, "bhp_interval_s": 30.0, "bhp_delay_s": 30.0},
    {"plant": "wellsim", "wellsim_cells": 40, "design_model": "compressible"},
])
def test_run_study_with_the_ukf(extra):
    r = run_study(estimator_kind="ukf", t_end_s=300.0, **extra)
    e = run_study(estimator_kind="ekf", t_end_s=300.0, **extra)
    assert r.params["estimator_kind"] == "ukf"
    for c in ("h_est_m", "rho_est_kgm3", "bhp_est_bar", "fqref_std_bar"):
        assert np.all(np.isfinite(r.table[c])), c
    # close to the EKF after the start-up (the runs share plant, noise and flows)
    late = r.table["t_s"] >= 200.0
    assert np.max(np.abs(r.table["bhp_est_bar"] - e.table["bhp_est_bar"])[late]) < 0.1
    assert r.metrics["bhp_rmse_bar"] < 1.5 * e.metrics["bhp_rmse_bar"] + 0.05
