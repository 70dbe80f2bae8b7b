"""The switched bank of thesis section 7.3 (mpdlib.estimation.switched.SwitchedEKF)."""

import numpy as np
import pytest

from mpdlib.estimation.fusion import DelayedFusion
from mpdlib.studies.estimation import run_study
from mpdlib.estimation.switched import SwitchedEKF

from conftest import rel_err_cov, rel_err_vec
from test_delayed import late, make_ekf, on_time, scenario

EDGES = [0.010, 0.020]  # m^3/s: bands [0, 600), [600, 1200), [1200, inf) l/min


def bank(system, q0):
    return SwitchedEKF([make_ekf(system) for _ in range(3)], EDGES, q0)


def test_band_rule():
    b = bank("agr", 0.0)
    assert [b.band(q) for q in (0.0, 0.00999, 0.010, 0.0199, 0.020, 1.0)] == [0, 0, 1, 1, 2, 2]
    assert b.active == 0 and bank("agr", 0.015).active == 1


def test_hand_over_copies_level_and_density_keeps_own_friction():
    b = bank("agr", 0.005)
    f0, f1 = b.filters[0], b.filters[1]
    f1.x[2] = 7.0                                 # filter 1's own friction state (scaled)
    f1.P[2, 2] = 0.3
    f1.P[0, 2] = f1.P[2, 0] = 5.0                 # a stale correlation
    f0.x[:2] = [[2100.0], [1830.0]]
    f0.P[:2, :2] = [[4.0, 0.5], [0.5, 2.0]]
    b.predict((0.015, 0.015, 0.0))                # q_in now in band 1: switch, then predict
    assert b.active == 1 and b.switches == 1
    np.testing.assert_allclose(f1.x[:2, 0], [2100.0, 1830.0])     # level rate is zero: balanced flows
    np.testing.assert_allclose(f1.x[2, 0], 7.0)
    Q = f1.Q
    np.testing.assert_allclose(f1.P[:2, :2], np.array([[4.0, 0.5], [0.5, 2.0]]) + Q[:2, :2])
    np.testing.assert_allclose(f1.P[:2, 2], 0.0)
    np.testing.assert_allclose(f1.P[2, 2], 0.3 + Q[2, 2])


def test_bank_in_one_band_equals_a_single_filter():
    us, pouts, bhps = scenario("agr", 200, 30, 3)
    us = [(0.015, 0.015 + (u[1] - u[0]), 0.0) for u in us]   # keep q_in inside band 1 throughout
    single = DelayedFusion(make_ekf("agr"), 40)
    b = DelayedFusion(bank("agr", 0.015), 40)
    arr = late(bhps, 30)
    for k, (u, zp) in enumerate(zip(us, pouts)):
        single.step(u, zp, arr.get(k, []))
        b.step(u, zp, arr.get(k, []))
    assert b.filter.switches == 0
    np.testing.assert_allclose(b.filter.x_phys, single.filter.x_phys, rtol=1e-12)
    np.testing.assert_allclose(b.filter.P_phys, single.filter.P_phys, rtol=1e-10, atol=1e-12)


def test_rollback_across_switches_equals_on_time_bank():
    """Late BHP fused by rollback through the bank gives the bank that got the same samples on time."""
    us, pouts, bhps = scenario("agr", 400, 30, 4)
    n = len(us)
    a = DelayedFusion(bank("agr", us[0][0]), 31)
    arr_late = late(bhps, 30)
    # the on-time bank gets exactly the samples that reached the late one by the last step
    c = DelayedFusion(bank("agr", us[0][0]), 31)
    arr_c = on_time({s: z for s, z in bhps.items() if s + 30 <= n - 1}, 10 ** 9)
    for k, (u, zp) in enumerate(zip(us, pouts)):
        a.step(u, zp, arr_late.get(k, []))
        c.step(u, zp, arr_c.get(k, []))
    assert a.filter.switches > 0
    assert rel_err_vec(a.filter.x_phys, c.filter.x_phys, np.abs(c.filter.x_phys)) < 1e-10
    assert rel_err_cov(a.filter.P_phys, c.filter.P_phys) < 1e-10
    for fa, fc in zip(a.filter.filters, c.filter.filters):
        np.testing.assert_allclose(fa.x, fc.x, rtol=1e-10)


def test_bad_bank_refused():
    with pytest.raises(ValueError, match=r"edges has 1 entries; expected 2"):
        SwitchedEKF([make_ekf("agr") for _ in range(3)], [0.01], 0.0)
    with pytest.raises(ValueError, match=r"strictly increasing"):
        SwitchedEKF([make_ekf("agr") for _ in range(3)], [0.02, 0.01], 0.0)
    with pytest.raises(ValueError, match=r"switch_edges_lpm"):
        run_study(t_end_s=10.0, estimator_kind="switched", switch_edges_lpm=[1100.0, 400.0])
    with pytest.raises(ValueError, match=r"friction = 'affine': the switched bank uses linear friction"):
        run_study(t_end_s=10.0, estimator_kind="switched", friction="affine")


def test_switched_study_and_fixed_friction_run():
    r = run_study(t_end_s=1600.0, estimator_kind="switched")
    assert r.metrics["n_switches"] >= 2            # the nominal profile ramps to zero and back
    assert set(np.unique(r.table["active_filter"])) == {0.0, 1.0, 2.0}
    f = run_study(t_end_s=300.0, fric_std_rel=0.0)  # a known, fixed friction
    th = f.table["theta_Fa_est"]
    assert np.all(th == th[0])
