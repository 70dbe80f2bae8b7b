"""The augmented EKF (mpdlib.estimation.ekf.AugmentedEKF) against appendix A.

The reference is tests/textbook_ekf.py: the same equations written out with plain
numpy on the physical state, with the model re-typed from the thesis.
"""

import numpy as np
import pytest

from mpdlib.estimation.ekf import AugmentedEKF
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams

from conftest import (FRICTIONS, PWL_BREAKPOINTS, assert_jacobian, central_fd, friction_by_name,
                      rel_err_cov, rel_err_vec)
from textbook_ekf import TextbookEKF

SIG_POUT, SIG_BHP = 0.05e5, 0.2e5


def setup(system, friction, scaled, rng, dt=1.0):
    fr = friction_by_name(friction)
    m = SimplifiedModel(system, WellParams(), fr)
    Fa = 3.41e7 if system == "agr" else 1.3e8
    x0 = np.r_[rng.uniform(1900.0, 2100.0), rng.uniform(1800.0, 1900.0), fr.from_linear(Fa)]
    x0[2:] += rng.uniform(0.5, 2.0, fr.n) * fr.scale        # no parameter exactly zero
    P0_std = np.r_[rng.uniform(5, 30), rng.uniform(5, 40), rng.uniform(1.0, 5.0, fr.n) * fr.scale]
    q_std = np.r_[rng.uniform(1e-4, 1e-2), rng.uniform(1e-4, 1e-2), rng.uniform(1e-4, 1e-2, fr.n) * fr.scale]
    ekf = AugmentedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP, dt=dt, scaled=scaled)
    ekf.test_args = (x0, P0_std, q_std)
    ref = TextbookEKF(system, friction, x0, P0_std, q_std, SIG_POUT, SIG_BHP, dt,
                      breakpoints=PWL_BREAKPOINTS if friction == "piecewise" else None)
    return m, ekf, ref


# ---------------------------------------------------------------- construction / scaling
@pytest.mark.parametrize("scaled", [True, False])
def test_initial_state_and_covariance(scaled, rng):
    m, ekf, _ = setup("agr", "full_quadratic", scaled, rng, dt=2.0)
    fr = m.friction
    S = np.r_[1.0, 1.0, fr.scale] if scaled else np.ones(m.n)
    np.testing.assert_array_equal(ekf.scale, S)
    assert ekf.x.shape == (m.n, 1)
    x0, P0_std, q_std = ekf.test_args
    np.testing.assert_allclose(ekf.x_phys, x0, rtol=1e-15)
    np.testing.assert_allclose(ekf.x[:, 0], x0 / S, rtol=1e-15)
    # P_phys = diag(P0_std^2); Q = Q_c dt = diag(q_std^2) * 2 s, both in the filter's scaled units
    np.testing.assert_allclose(ekf.P_phys, np.diag(P0_std ** 2), rtol=1e-14)
    np.testing.assert_allclose(ekf.P, np.diag((P0_std / S) ** 2), rtol=1e-14)
    np.testing.assert_allclose(ekf.Q, np.diag((q_std / S) ** 2 * 2.0), rtol=1e-14)


@pytest.mark.parametrize("scaled", [True, False])
def test_predict_is_euler_step_and_adds_q_dt(scaled, rng):
    m, ekf, _ = setup("ors", "linear", scaled, rng, dt=5.0)
    x_before, P_before = ekf.x_phys.copy(), ekf.P_phys.copy()
    u = (0.015, 0.018, 0.004)
    ekf.predict(u)
    dh = 5.0 * (0.015 + 0.004 - 0.018) / 0.652
    np.testing.assert_allclose(ekf.x_phys, x_before + [dh, 0, 0], rtol=1e-14)
    q_std = ekf.test_args[2]
    np.testing.assert_allclose(ekf.P_phys, P_before + np.diag(q_std ** 2 * 5.0), rtol=1e-13)


# ---------------------------------------------------------------- scaled Jacobian the EKF uses
@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("friction", FRICTIONS)
@pytest.mark.parametrize("scaled", [True, False])
def test_internal_jacobian_against_fd_in_filter_coordinates(system, friction, scaled, rng):
    """_rows (dh/ds = dh/dx S) against central differences of _hx in the filter's own coordinates."""
    m, ekf, _ = setup(system, friction, scaled, rng)
    kinds = ["pout", "bhp", "bhp", "pout"]
    for _ in range(5):
        s = ekf.x[:, 0] * rng.uniform(0.9, 1.1, m.n)
        ekf.x = s.reshape(-1, 1)
        q_ins = list(rng.uniform(0.0, 0.035, len(kinds)))
        step = 1e-4 * np.r_[10.0, 10.0, m.friction.scale / ekf.scale[2:]]   # 1e-3 m, 1e-3 kg/m3, 1e-4 bar-size
        J, tol = central_fd(lambda ss: ekf._hx(ss.reshape(-1, 1), kinds, q_ins)[:, 0], s, step)
        rows = ekf._rows(kinds, q_ins)
        assert rows.shape == (len(kinds), m.n)
        assert_jacobian(rows, J, tol)


# ---------------------------------------------------------------- against the textbook EKF
def drive(system, friction, scaled, rng, n_steps=200, dt=2.0):
    m, ekf, ref = setup(system, friction, scaled, rng, dt=dt)
    ekf.P0_phys = ekf.P_phys.copy()
    fr = m.friction
    # a truth near the estimate, so that the measurements are plausible
    x_true = ekf.x_phys * np.r_[1.0, 1.0, np.ones(fr.n)] + np.r_[rng.normal(0, 10), rng.normal(0, 15),
                                                                 rng.normal(0, 1.0, fr.n) * fr.scale]
    kinds_seen = set()
    for k in range(n_steps):
        qi, qo = rng.uniform(0.0, 0.033), rng.uniform(0.0, 0.033)
        qf = rng.uniform(0.0, 0.01) if system == "ors" else 0.0
        u = (qi, qo, qf)
        if k > 0:
            ekf.predict(u)
            ref.predict(u)
        x_true[0] += dt * (qi + qf - qo) / 0.652
        r = rng.random()
        meas = []
        if r < 0.8:     # p_out most steps
            meas.append(("pout", m.p_out(x_true) + rng.normal(0, SIG_POUT), qi))
        if r < 0.3 or r > 0.9:   # joint p_out + BHP, and BHP alone
            meas.append(("bhp", m.bhp(x_true, qi) + rng.normal(0, SIG_BHP), qi))
        kinds_seen.add(tuple(k for k, _, _ in meas))
        ekf.update_many(meas)
        ref.update(meas)
        # compare along the way, not only at the end
        if k % 20 == 0 or k == n_steps - 1:
            sd = np.sqrt(np.diag(ref.P))
            assert rel_err_vec(ekf.x_phys, ref.x, np.abs(ref.x) + sd) < 1e-9, k
            assert rel_err_cov(ekf.P_phys, ref.P) < 1e-9, k
    assert kinds_seen >= {("pout",), ("pout", "bhp"), ("bhp",), ()}
    return ekf, ref


@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("scaled", [True, False])
@pytest.mark.parametrize("friction", FRICTIONS)
def test_matches_textbook_ekf_on_random_inputs(system, scaled, friction, rng):
    ekf, ref = drive(system, friction, scaled, rng)
    # the states are of order 1e3 (h, rho) and 1e5-1e9 (friction): a plain relative check too
    np.testing.assert_allclose(ekf.x_phys, ref.x, rtol=1e-9)
    assert rel_err_cov(ekf.P_phys, ref.P) < 1e-9
    # the filter also learns something (the test is not comparing two idle filters)
    assert np.all(np.diag(ekf.P_phys)[:2] < 0.9 * np.diag(ekf.P0_phys)[:2])


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_scaled_and_unscaled_filters_agree(system):
    a, _ = drive(system, "linear", True, np.random.default_rng(5))
    b, _ = drive(system, "linear", False, np.random.default_rng(5))
    np.testing.assert_allclose(a.x_phys, b.x_phys, rtol=1e-9)
    assert rel_err_cov(a.P_phys, b.P_phys) < 1e-9


def test_one_scalar_pout_update_by_hand():
    """One p_out measurement on a diagonal prior: K and the Joseph update written out as scalars."""
    m = SimplifiedModel("agr", WellParams(), friction_by_name("linear"))
    h, rho, Fa = 2120.0, 1850.0, 3.41e7
    sh, sr, sf = 20.0, 30.0, 1.7e7
    ekf = AugmentedEKF(m, [h, rho, Fa], [sh, sr, sf], [1e-3, 1e-3, 1.0], SIG_POUT, SIG_BHP, scaled=True)
    g, rw = 9.81, 1000.0
    y = 388.9e5
    H = np.array([(rho - rw) * g, g * h, 0.0])
    P = np.diag([sh ** 2, sr ** 2, sf ** 2])
    s = H[0] ** 2 * sh ** 2 + H[1] ** 2 * sr ** 2 + SIG_POUT ** 2            # innovation variance
    K = np.array([H[0] * sh ** 2, H[1] * sr ** 2, 0.0]) / s
    pred = rw * g * (2150.0 - h) + rho * g * h + 1e5
    x_hand = np.array([h, rho, Fa]) + K * (y - pred)
    P_hand = (np.eye(3) - np.outer(K, H)) @ P @ (np.eye(3) - np.outer(K, H)).T + np.outer(K, K) * SIG_POUT ** 2
    # the two scalar entries that matter, in closed form
    assert P_hand[0, 1] == pytest.approx(-H[0] * H[1] * sh ** 2 * sr ** 2 / s, rel=1e-12)
    assert P_hand[0, 0] == pytest.approx(sh ** 2 * (1 - H[0] ** 2 * sh ** 2 / s), rel=1e-12)
    ekf.update_many([("pout", y, 0.0167)])
    np.testing.assert_allclose(ekf.x_phys, x_hand, rtol=1e-12)
    np.testing.assert_allclose(ekf.P_phys, P_hand, rtol=1e-9, atol=1e-9 * sh * sr)
    assert ekf.P_phys[2, 2] == pytest.approx(sf ** 2, rel=1e-12)    # friction untouched by p_out
    np.testing.assert_allclose(ekf.P, ekf.P.T, rtol=0, atol=0)       # symmetrised


def test_predict_helpers_and_empty_update(rng):
    m, ekf, _ = setup("agr", "linear", True, rng)
    x = ekf.x_phys
    assert ekf.predict_bhp(0.0123) == m.bhp(x, 0.0123)
    assert ekf.predict_pout() == m.p_out(x)
    x0, P0 = ekf.x.copy(), ekf.P.copy()
    ekf.update_many([])
    np.testing.assert_array_equal(ekf.x, x0)
    np.testing.assert_array_equal(ekf.P, P0)


def test_bad_construction_refused(rng):
    m = SimplifiedModel("agr", WellParams(), friction_by_name("linear"))
    good = dict(x0=[2120, 1850, 3.41e7], P0_std=[20, 30, 1e7], q_std=[1e-3, 1e-3, 1e3],
                sigma_pout=5e3, sigma_bhp=2e4)
    with pytest.raises(ValueError, match=r"x0 has shape \(2,\); expected \(3,\)"):
        AugmentedEKF(m, **{**good, "x0": [2120, 1850]})
    with pytest.raises(ValueError, match=r"dt = -1 s is out of range; allowed range \(0, inf\]"):
        AugmentedEKF(m, **good, dt=-1.0)
    with pytest.raises(ValueError, match=r"sigma_bhp = 0 Pa is out of range; allowed range \(0, inf\]"):
        AugmentedEKF(m, **{**good, "sigma_bhp": 0.0})
