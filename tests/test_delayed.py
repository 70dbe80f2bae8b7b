"""Fusion of late BHP samples (mpdlib.estimation.fusion.DelayedFusion): rollback, drop, fresh."""

import numpy as np
import pytest

from mpdlib.estimation.fusion import DelayedFusion
from mpdlib.estimation.ekf import AugmentedEKF
from mpdlib.model.friction import Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams
from mpdlib.studies.estimation import run_study

from conftest import rel_err_cov, rel_err_vec

SIG_POUT, SIG_BHP = 0.05e5, 0.2e5


def make_ekf(system):
    m = SimplifiedModel(system, WellParams(), Linear())
    x0 = [2120.0, 1850.0, 3.41e7] if system == "agr" else [2020.0, 1880.0, 1.3e8]
    Fa_std = 0.5 * x0[2]
    return AugmentedEKF(m, x0, [20.0, 30.0, Fa_std], [2e-4, 1e-3, 1e-3 * x0[2] / 1e3],
                        SIG_POUT, SIG_BHP, dt=1.0, scaled=True)


def scenario(system, n, interval, seed):
    """Flows, p_out samples (some missing) and BHP samples (some gated away) on a 1 s grid."""
    rng = np.random.default_rng(seed)
    m = make_ekf(system).model
    x = np.array([2130.0, 1840.0, 4.0e7] if system == "agr" else [2040.0, 1865.0, 1.1e8])
    us, pouts, bhps = [], [], {}
    q_in = q_out = 0.0167
    q_f = 0.0
    for k in range(n):
        if rng.random() < 0.05:               # occasional flow changes (steps) ...
            q_in = rng.uniform(0.003, 0.03)
            q_out = q_in + rng.uniform(-0.004, 0.004)
            q_f = rng.uniform(0.0, 0.004) if system == "ors" else 0.0
        u = (q_in, q_out, q_f)
        if k > 0:
            x[0] += (q_in + q_f - q_out) / 0.652
        us.append(u)
        pouts.append(m.p_out(x) + rng.normal(0, SIG_POUT) if rng.random() < 0.9 else None)
        z = m.bhp(x, q_in) + rng.normal(0, SIG_BHP)
        if k % interval == 0 and rng.random() < 0.85:   # ... and some samples lost (gating)
            bhps[k] = z
    return us, pouts, bhps


def run(system, us, pouts, arrivals, mode="rollback", horizon=60):
    """Drive a fresh filter; return the (x_phys, P_phys) after every step."""
    fus = DelayedFusion(make_ekf(system), horizon, mode)
    out = []
    for k, (u, zp) in enumerate(zip(us, pouts)):
        fus.step(u, zp, arrivals.get(k, []))
        out.append((fus.filter.x_phys.copy(), fus.filter.P_phys.copy()))
    return out, fus


def late(bhps, delay):
    arr = {}
    for s, z in bhps.items():
        arr.setdefault(s + delay, []).append((s, z))
    return arr


def on_time(bhps, last_stamp):
    return {s: [(s, z)] for s, z in bhps.items() if s <= last_stamp}


def assert_same(a, b, tol, where):
    (xa, Pa), (xb, Pb) = a, b
    assert rel_err_vec(xa, xb, np.abs(xb) + np.sqrt(np.diag(Pb))) < tol, where
    assert rel_err_cov(Pa, Pb) < tol, where


# ---------------------------------------------------------------- (a) equivalence
@pytest.mark.parametrize("system, delay, interval, seed, horizon", [
    ("agr", 30, 30, 1, 30),      # the thesis's mud pulse: every 30 s, 30 s old; age = horizon
    ("ors", 30, 30, 2, 31),      # the runner's horizon, delay + 1
    ("agr", 45, 30, 3, 45),      # delay not a multiple of the interval
    ("ors", 20, 7, 4, 33),       # several samples in flight at once
])
def test_rollback_equals_on_time_fusion(system, delay, interval, seed, horizon):
    """At every step k, the rollback filter equals a filter that got, on time, the same samples
    it has received by k (those stamped <= k - delay)."""
    n = 400
    us, pouts, bhps = scenario(system, n, interval, seed)
    A, fus = run(system, us, pouts, late(bhps, delay), horizon=horizon)
    arrival_steps = sorted({s + delay for s in bhps if s + delay < n})
    assert fus.rollbacks == len(arrival_steps) > 5
    # before the first arrival: no BHP at all
    B, _ = run(system, us, pouts, {})
    for k in range(arrival_steps[0]):
        assert_same(A[k], B[k], 1e-10, k)
    # after each arrival, up to the next: the on-time filter with the samples received so far
    bounds = arrival_steps + [n]
    for a0, a1 in zip(bounds[:-1], bounds[1:]):
        B, _ = run(system, us, pouts, on_time(bhps, a0 - delay))
        for k in range(a0, a1):
            assert_same(A[k], B[k], 1e-10, k)
    # and the final state differs from a filter that never saw BHP (the test is not vacuous)
    C, _ = run(system, us, pouts, {})
    assert abs(A[-1][0][1] - C[-1][0][1]) > 10 * np.sqrt(A[-1][1][1, 1]) or \
        np.sqrt(A[-1][1][2, 2]) < 0.5 * np.sqrt(C[-1][1][2, 2])


def test_rollback_stored_priors_are_rewritten():
    """Two successive late samples: the second rollback must start from the priors the first
    rollback rewrote (else it would forget the first sample)."""
    us, pouts, bhps = scenario("agr", 120, 10, 9)
    bhps = {10: bhps.get(10, 1.67e8), 20: bhps.get(20, 1.67e8)}
    A, _ = run("agr", us, pouts, {30: [(10, bhps[10])], 35: [(20, bhps[20])]}, horizon=40)
    B, _ = run("agr", us, pouts, on_time(bhps, 20))
    for k in range(35, 120):
        assert_same(A[k], B[k], 1e-10, k)


# ---------------------------------------------------------------- drop / fresh semantics
def test_drop_ignores_late_samples_but_fuses_on_time_ones():
    us, pouts, bhps = scenario("agr", 200, 30, 5)
    mixed = late(bhps, 30)
    mixed.setdefault(100, []).append((100, 1.671e8))        # one on-time sample
    A, fus = run("agr", us, pouts, mixed, mode="drop")
    B, _ = run("agr", us, pouts, {100: [(100, 1.671e8)]})
    for k in range(200):
        np.testing.assert_array_equal(A[k][0], B[k][0])
    assert fus.rollbacks == 0


def test_fresh_fuses_late_samples_as_current():
    us, pouts, bhps = scenario("ors", 200, 30, 6)
    A, _ = run("ors", us, pouts, late(bhps, 30), mode="fresh")
    relabelled = {k: [(k, z) for _, z in v] for k, v in late(bhps, 30).items()}
    B, _ = run("ors", us, pouts, relabelled)
    for k in range(200):
        np.testing.assert_array_equal(A[k][0], B[k][0])
        np.testing.assert_array_equal(A[k][1], B[k][1])


# ---------------------------------------------------------------- (b) rollback is better
def test_rollback_beats_drop_and_fresh_in_studies():
    """AGR, BHP every 30 s and 30 s late (thesis 6.4), seeds 1-5 at the default settings.

    Measured (bhp_rmse_bar, seeds 1-5): rollback 0.11-0.30, fresh 0.39-0.49, drop 0.46-2.8
    bar; over seeds 1-10 the largest ratio rollback/fresh is 0.69 and rollback/drop 0.24.
    (A larger initial error does not help: it only inflates the first 30 s, before any
    sample has arrived, which all three modes share.) The bounds below keep a margin.
    """
    for seed in range(1, 6):
        r = {mode: run_study(system="agr", bhp_interval_s=30, bhp_delay_s=30, fusion=mode, seed=seed).metrics
             for mode in ("rollback", "drop", "fresh")}
        rb, dr, fr = (r[m]["bhp_rmse_bar"] for m in ("rollback", "drop", "fresh"))
        assert rb < 0.85 * fr, (seed, rb, fr)
        assert rb < 0.5 * dr, (seed, rb, dr)
        assert r["rollback"]["n_rollbacks"] == 100 and r["drop"]["n_rollbacks"] == 0


# ---------------------------------------------------------------- (c) refusals
def test_sample_older_than_horizon_refused():
    fus = DelayedFusion(make_ekf("agr"), 30, "rollback")
    for _ in range(40):
        fus.step((0.0167, 0.0167, 0.0), 3.9e7)
    fus.step((0.0167, 0.0167, 0.0), 3.9e7, [(10, 1.67e8)])      # age 30 = horizon: accepted
    with pytest.raises(ValueError, match=r"BHP sample is 31 steps old; horizon_steps = 30 \(allowed age 0\.\.30\)"):
        fus.step((0.0167, 0.0167, 0.0), 3.9e7, [(10, 1.67e8)])     # step 41: age 31


def test_future_stamp_refused():
    fus = DelayedFusion(make_ekf("ors"), 30, "rollback")
    for _ in range(5):
        fus.step((0.0167, 0.0167, 0.0), 3.9e7)
    with pytest.raises(ValueError, match=r"BHP stamp 7 lies in the future of step 5"):
        fus.step((0.0167, 0.0167, 0.0), 3.9e7, [(7, 1.67e8)])


def test_stamp_before_the_first_step_refused():
    """A stamp before step 0 (here -2, at step 6) lies within the horizon by age but has no
    stored step. It must be refused; it must not be fused into some other step.

    Regression test: ``_rollback`` indexed ``hist[n - 1 - age]`` with a negative index and
    silently fused the sample at step 5 while the age check only compared with the horizon.
    """
    fus = DelayedFusion(make_ekf("agr"), 30, "rollback")
    for _ in range(6):
        fus.step((0.0167, 0.0167, 0.0), 3.9e7)
    with pytest.raises(ValueError, match=r"-2"):
        fus.step((0.0167, 0.0167, 0.0), 3.9e7, [(-2, 1.67e8)])


def test_bad_mode_and_horizon_refused():
    with pytest.raises(ValueError, match=r"fusion = 'smooth' is not allowed; choose one of \['drop', 'fresh', 'pseudo', 'rollback'\]"):
        DelayedFusion(make_ekf("agr"), 30, "smooth")
    with pytest.raises(ValueError, match=r"horizon_steps = -1 is out of range; allowed range \[0, inf\]"):
        DelayedFusion(make_ekf("agr"), -1)
