"""Fusion mode "pseudo" (mpdlib.estimation.fusion): the literal reading of thesis section 6.4.

Between BHP arrivals the filter fuses its own predicted BHP as a measurement
(zero innovation: x unchanged, P shrinks); a late sample is moved forward to its
arrival step by the change of the filter's BHP estimate since its stamp.
"""

import numpy as np
import pytest

from mpdlib.estimation.batched import BatchedEKF
from mpdlib.estimation.ekf import AugmentedEKF
from mpdlib.estimation.fusion import FUSION_MODES, DelayedFusion
from mpdlib.estimation.switched import SwitchedEKF
from mpdlib.estimation.ukf import AugmentedUKF
from mpdlib.model.friction import Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams
from mpdlib.studies.estimation import run_study

SIG_POUT, SIG_BHP = 0.05e5, 0.2e5
U = (0.0167, 0.0167, 0.0)


def make_filter(system="agr", cls=AugmentedEKF, x0=None):
    m = SimplifiedModel(system, WellParams(), Linear())
    x0 = ([2120.0, 1850.0, 3.41e7] if system == "agr" else [2020.0, 1880.0, 1.3e8]) if x0 is None else x0
    return cls(m, x0, [20.0, 30.0, 0.5 * x0[2]], [2e-4, 1e-3, 1e-3 * x0[2] / 1e3], SIG_POUT, SIG_BHP, dt=1.0)


def copy_of(filt):
    """A fresh filter of the same kind in the same state."""
    g = make_filter(cls=type(filt))
    g.restore(filt.snapshot())
    return g


def bhp_var(filt, q):
    """Variance of the filter's BHP estimate, H P H^T, Pa^2."""
    H = filt.model.H_bhp(filt.x_phys, q)
    return float(H @ filt.P_phys @ H)


def test_pseudo_is_a_fusion_mode():
    assert "pseudo" in FUSION_MODES


# ---------------------------------------------------------------- 1. the pseudo-measurement
def test_pseudo_measurement_keeps_x_and_shrinks_bhp_variance_by_the_scalar_kalman_formula():
    """A step without p_out and without BHP: the only row is the pseudo-measurement z = h(x^-).

    Innovation 0, so x^+ = x^- exactly; in the BHP direction the variance s^2 = H P^- H^T
    becomes s^2 R / (s^2 + R) with R = sigma_bhp^2 (the Joseph form is exact for the optimal gain).
    """
    fus = DelayedFusion(make_filter(), 30, "pseudo")
    for k in range(4):
        ref = copy_of(fus.filter)
        if k > 0:
            ref.predict(U)                                 # the prior of step k
        x_prior, s2 = ref.x_phys.copy(), bhp_var(ref, U[0])
        fus.step(U)                                        # no p_out, no BHP: a pseudo step
        f = fus.filter
        np.testing.assert_array_equal(f.x_phys, x_prior)
        assert f.innovation()[0][1] == 0.0                # the BHP slot holds the pseudo row, innovation 0
        R = SIG_BHP ** 2
        assert bhp_var(f, U[0]) == pytest.approx(s2 * R / (s2 + R), rel=1e-9)
        assert bhp_var(f, U[0]) < s2
    assert fus.rollbacks == 0


def test_pseudo_is_added_to_the_p_out_update_of_the_step():
    """With p_out present, the step's update is the joint update [p_out, pseudo BHP] on the prior."""
    fus = DelayedFusion(make_filter(), 30, "pseudo")
    fus.step(U, 3.9e7)
    ref = copy_of(fus.filter)
    ref.predict(U)
    ref.update_many([("pout", 3.91e7, U[0]), ("bhp", ref.predict_bhp(U[0]), U[0])])
    fus.step(U, 3.91e7)
    np.testing.assert_array_equal(fus.filter.x_phys, ref.x_phys)
    np.testing.assert_array_equal(fus.filter.P_phys, ref.P_phys)


# ---------------------------------------------------------------- 2. the forward-predicted sample
@pytest.mark.parametrize("age", [1, 7, 30])
def test_late_sample_is_predicted_forward_to_its_arrival(age):
    """z_fwd = z_s + (BHP_hat_k^- - BHP_hat_s), fused at step k at q_k with no pseudo row; age 0: as it is."""
    rng = np.random.default_rng(age)
    flows = [(q, q + rng.uniform(-0.003, 0.003), 0.0) for q in rng.uniform(0.005, 0.03, 60)]
    fus = DelayedFusion(make_filter(), 30, "pseudo")
    k = 40
    s = k - age
    bhp_hat = {}
    for j in range(k):
        fus.step(flows[j], 3.9e7 + 1e3 * j)
        bhp_hat[j] = fus.filter.predict_bhp(flows[j][0])         # the posterior BHP estimate of step j
    z_s = bhp_hat[s] + 0.7e5                                       # a sample 0.7 bar above the estimate at s
    ref = copy_of(fus.filter)
    ref.predict(flows[k])
    prior_bhp = ref.predict_bhp(flows[k][0])
    z_fwd = z_s + (prior_bhp - bhp_hat[s])
    ref.update_many([("pout", 3.9e7 + 1e3 * k, flows[k][0]), ("bhp", z_fwd, flows[k][0])])
    fus.step(flows[k], 3.9e7 + 1e3 * k, [(s, z_s)])
    assert fus.hist[-1].meas == [("pout", 3.9e7 + 1e3 * k, flows[k][0]), ("bhp", z_fwd, flows[k][0])]
    np.testing.assert_array_equal(fus.filter.x_phys, ref.x_phys)
    np.testing.assert_array_equal(fus.filter.P_phys, ref.P_phys)
    # its innovation is the sample's surprise against the estimate at its stamp
    assert fus.filter.innovation()[0][1] == pytest.approx(z_s - bhp_hat[s], rel=1e-9)
    assert fus.rollbacks == 0
    # an on-time sample (age 0) is fused as it is
    ref = copy_of(fus.filter)
    ref.predict(flows[k + 1])
    ref.update_many([("bhp", 1.68e8, flows[k + 1][0])])
    fus.step(flows[k + 1], None, [(k + 1, 1.68e8)])
    np.testing.assert_array_equal(fus.filter.x_phys, ref.x_phys)


# ---------------------------------------------------------------- 3. continuous BHP: pseudo = rollback
@pytest.mark.parametrize("system", ["agr", "ors"])
def test_continuous_bhp_pseudo_equals_rollback(system):
    """BHP every 1 s, 0 s late: every step has a sample of age 0, so there is no pseudo step."""
    a = run_study(system=system, t_end_s=300.0, fusion="pseudo")
    b = run_study(system=system, t_end_s=300.0, fusion="rollback")
    assert a.table.keys() == b.table.keys()
    for c in a.table:
        np.testing.assert_array_equal(a.table[c], b.table[c], err_msg=c)
    assert a.metrics["n_rollbacks"] == b.metrics["n_rollbacks"] == 0


def test_thesis_telemetry_study_runs_without_rollback():
    """BHP every 30 s, 30 s late: arrivals are fused forward, pseudo rows shrink the BHP std below the rollback's."""
    a = run_study(system="agr", t_end_s=300.0, bhp_interval_s=30.0, bhp_delay_s=30.0, fusion="pseudo")
    b = run_study(system="agr", t_end_s=300.0, bhp_interval_s=30.0, bhp_delay_s=30.0, fusion="rollback")
    assert a.metrics["n_rollbacks"] == 0 and b.metrics["n_rollbacks"] > 0
    assert a.metrics["n_bhp_arrivals"] == b.metrics["n_bhp_arrivals"] > 0
    assert np.mean(a.table["bhp_std_bar"][100:]) < 0.5 * np.mean(b.table["bhp_std_bar"][100:])


def test_pseudo_with_the_ukf():
    """The UKF has predict_bhp too; its pseudo innovation is -g P_h_rho (module docstring): small, not zero."""
    fus = DelayedFusion(make_filter(cls=AugmentedUKF), 30, "pseudo")
    s2 = bhp_var(fus.filter, U[0])
    fus.step(U)
    y = fus.filter.innovation()[0][1]
    assert np.isfinite(y) and abs(y) < 1e-3 * SIG_BHP
    assert bhp_var(fus.filter, U[0]) < 0.5 * s2


# ---------------------------------------------------------------- 4. batched
def test_batched_run_equals_single_filter_on_its_data():
    """Run r of a BatchedEKF in pseudo mode equals an AugmentedEKF driven alone on run r's data (1e-9).

    Per-run flows, p_out missing at random, BHP every 10 s and 10 s late, lost at random per run
    (NaN) and one sample carrying an explicit mask (its unmasked values are garbage that must not be used).
    """
    R, n, every, delay = 4, 160, 10, 10
    rng = np.random.default_rng(3)
    x0 = np.array([[2120.0 + rng.uniform(-10, 10), 1850.0 + rng.uniform(-20, 20), 3.41e7 * rng.uniform(0.8, 1.2)]
                   for _ in range(R)])
    us = np.empty((n, R, 3))
    q = np.tile([0.0167, 0.0167, 0.0], (R, 1))
    zp = np.full((n, R), np.nan)
    zb = np.full((n, R), np.nan)
    truth = SimplifiedModel("agr", WellParams(), Linear())
    xt = np.array([2130.0, 1840.0, 4.0e7])
    for k in range(n):
        for r in range(R):
            if rng.random() < 0.05:
                q[r, 0] = rng.uniform(0.003, 0.03)
                q[r, 1] = q[r, 0] + rng.uniform(-0.003, 0.003)
            if rng.random() < 0.9:
                zp[k, r] = truth.p_out(xt) + rng.normal(0, SIG_POUT)
            if k % every == 0 and rng.random() < 0.8:
                zb[k, r] = truth.bhp(xt, q[r, 0]) + rng.normal(0, SIG_BHP)
        us[k] = q
    masked_stamp = 50
    mask = np.array([True, False, True, False])
    m = SimplifiedModel("agr", WellParams(), Linear())
    P0_std, q_std = [20.0, 30.0, 1.7e7], [2e-4, 1e-3, 3.41e4]
    singles = [DelayedFusion(AugmentedEKF(m, x0[r], P0_std, q_std, SIG_POUT, SIG_BHP), delay + 1, "pseudo")
               for r in range(R)]
    batch = DelayedFusion(BatchedEKF(m, x0, P0_std, q_std, SIG_POUT, SIG_BHP), delay + 1, "pseudo")
    worst = 0.0
    for k in range(n):
        s = k - delay
        if s == masked_stamp:
            vals = np.where(mask, truth.bhp(xt, us[s, :, 0]), 1e12)   # garbage where the mask is False
            arr_b = [(s, vals, mask)]
            arr_r = [[(s, vals[r])] if mask[r] else [] for r in range(R)]
        elif s >= 0 and np.isfinite(zb[s]).any():
            arr_b = [(s, zb[s])]
            arr_r = [[(s, zb[s, r])] if np.isfinite(zb[s, r]) else [] for r in range(R)]
        else:
            arr_b, arr_r = [], [[]] * R
        batch.step(us[k], zp[k], arr_b)
        for r, f in enumerate(singles):
            f.step(tuple(us[k, r]), zp[k, r] if np.isfinite(zp[k, r]) else None, arr_r[r])
            xs, Ps, xb, Pb = f.filter.x_phys, f.filter.P_phys, batch.filter.x_phys[r], batch.filter.P_phys[r]
            sd = np.sqrt(np.diag(Ps))
            worst = max(worst, np.max(np.abs(xb - xs) / (np.abs(xs) + sd)), np.max(np.abs(Pb - Ps) / np.outer(sd, sd)))
    assert worst < 1e-9, worst
    assert np.all(batch.rollbacks == 0)


def test_batched_two_samples_for_one_run_at_one_step_refused():
    m = SimplifiedModel("agr", WellParams(), Linear())
    b = BatchedEKF(m, [2120.0, 1850.0, 3.41e7], [20.0, 30.0, 1.7e7], [2e-4, 1e-3, 3.41e4], SIG_POUT, SIG_BHP,
                   n_runs=3)
    fus = DelayedFusion(b, 10, "pseudo")
    for _ in range(5):
        fus.step(U, 3.9e7)
    with pytest.raises(ValueError, match=r"fusion = 'pseudo': two BHP samples arrive at step 5 in the same run"):
        fus.step(U, 3.9e7, [(2, np.full(3, 1.67e8)), (3, np.full(3, 1.67e8), np.array([True, False, False]))])


# ---------------------------------------------------------------- 5. refusals
def test_sample_older_than_horizon_refused():
    fus = DelayedFusion(make_filter(), 30, "pseudo")
    for _ in range(40):
        fus.step(U, 3.9e7)
    fus.step(U, 3.9e7, [(10, 1.67e8)])                 # age 30 = horizon: accepted
    with pytest.raises(ValueError, match=r"BHP sample is 31 steps old; horizon_steps = 30 \(allowed age 0\.\.30\)"):
        fus.step(U, 3.9e7, [(10, 1.67e8)])


def test_future_and_negative_stamps_refused():
    fus = DelayedFusion(make_filter(), 30, "pseudo")
    for _ in range(6):
        fus.step(U, 3.9e7)
    with pytest.raises(ValueError, match=r"BHP stamp 8 lies in the future of step 6"):
        fus.step(U, 3.9e7, [(8, 1.67e8)])
    with pytest.raises(ValueError, match=r"-2"):
        fus.step(U, 3.9e7, [(-2, 1.67e8)])
    with pytest.raises(ValueError, match=r"not a whole step number"):
        fus.step(U, 3.9e7, [(2.5, 1.67e8)])


def test_switched_bank_refused_with_a_clear_error():
    bank = SwitchedEKF([make_filter(), make_filter()], [0.01], 0.0167)
    with pytest.raises(ValueError, match=r"fusion = 'pseudo' needs the filter's own BHP prediction predict_bhp"):
        DelayedFusion(bank, 30, "pseudo")
    with pytest.raises(ValueError, match=r"SwitchedEKF"):
        run_study(system="agr", t_end_s=10.0, estimator_kind="switched", fusion="pseudo")
    DelayedFusion(bank, 30, "rollback")                # the other modes still take it
