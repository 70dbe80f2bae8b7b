"""The live-data guard (mpdlib.estimation.guard, validation, gating) on its own and inside DelayedFusion."""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.estimation.ekf import AugmentedEKF
from mpdlib.estimation.fusion import DelayedFusion
from mpdlib.estimation.gating import Gate, NisMonitor, inflation
from mpdlib.estimation.guard import Guard
from mpdlib.estimation.switched import SwitchedEKF
from mpdlib.estimation.ukf import AugmentedUKF
from mpdlib.estimation.validation import CODE, FlowCheck, StuckDetector, packet_reason, pressure_reason
from mpdlib.model.friction import Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams

SIG_POUT, SIG_BHP = 0.05e5, 0.2e5
Q = 0.0167                                   # 1000 l/min
X_TRUE = np.array([2130.0, 1840.0, 4.0e7])
Q_MAX = units.lpm_to_m3s(2000.0)


def make_filter(kind="ekf"):
    m = SimplifiedModel("agr", WellParams(), Linear())
    x0, P0, qs = [2125.0, 1845.0, 3.8e7], [20.0, 30.0, 1.7e7], [2e-4, 1e-3, 3.4e4]
    if kind == "switched":
        return SwitchedEKF([AugmentedEKF(m, x0, P0, qs, SIG_POUT, SIG_BHP) for _ in range(2)],
                           [units.lpm_to_m3s(500.0)], Q)
    cls = AugmentedUKF if kind == "ukf" else AugmentedEKF
    return cls(m, x0, P0, qs, SIG_POUT, SIG_BHP)


def make_guard(horizon=31, **kw):
    return Guard(SIG_POUT, SIG_BHP, 1.0, Q_MAX, horizon, **kw)


def samples(n, seed=1, x=X_TRUE):
    """p_out samples of a steady well (flows equal, level constant), and BHP samples every 30 s."""
    m = SimplifiedModel("agr", WellParams(), Linear())
    rng = np.random.default_rng(seed)
    zp = m.p_out(x) + SIG_POUT * rng.standard_normal(n)
    zb = m.bhp(x, Q) + SIG_BHP * rng.standard_normal(n)
    return zp, zb


def drive(fus, zp, zb, delay=30, interval=30, u=(Q, Q, 0.0), extra=None):
    """Step ``fus`` through the samples (BHP every ``interval`` steps, ``delay`` late); return its states."""
    out = []
    for k in range(len(zp)):
        s = k - delay
        arr = [(s, zb[s])] if s >= 0 and s % interval == 0 else []
        if extra and k in extra:
            arr = arr + extra[k]
        fus.step(u, zp[k], arr)
        out.append((fus.filter.x_phys.copy(), fus.filter.P_phys.copy()))
    return out


# ---------------------------------------------------------------- validation of raw data
def test_pressure_range_and_nonfinite_values_are_refused():
    assert pressure_reason(388e5) == 0
    assert pressure_reason(np.nan) == pressure_reason(np.inf) == pressure_reason(-np.inf) == CODE["nonfinite"]
    assert pressure_reason(0.0) == pressure_reason(-1e5) == CODE["out_of_range"]
    assert pressure_reason(2000e5) == pressure_reason(2500e5) == CODE["out_of_range"]
    assert pressure_reason(1999.9e5) == 0


@pytest.mark.parametrize("bad", [np.nan, np.inf])
def test_nan_and_inf_samples_become_missing_and_are_counted(bad):
    zp, zb = samples(120)
    zp[60:70] = bad
    zb[60] = bad                                 # the BHP sample stamped 60 arrives at 90
    ref_zp = np.where(np.isfinite(zp), zp, np.nan)
    guarded = DelayedFusion(make_filter(), 31, guard=make_guard())
    plain = DelayedFusion(make_filter(), 31)
    a = drive(guarded, zp, zb)
    b = []
    for k in range(120):                         # the same data with the bad values absent
        s = k - 30
        arr = [(s, zb[s])] if s >= 0 and s % 30 == 0 and np.isfinite(zb[s]) else []
        plain.step((Q, Q, 0.0), None if not np.isfinite(ref_zp[k]) else zp[k], arr)
        b.append((plain.filter.x_phys.copy(), plain.filter.P_phys.copy()))
    for (xa, Pa), (xb, Pb) in zip(a, b):
        np.testing.assert_array_equal(xa, xb)
        np.testing.assert_array_equal(Pa, Pb)
    assert np.all(np.isfinite(a[-1][0]))
    s = guarded.guard.summary()
    assert s["rejected_pout_n"] == 10 and s["rejected_bhp_n"] == 1
    assert s["guard_counts"] == {"pout_nonfinite": 10, "bhp_nonfinite": 1}


def test_packet_stamps():
    assert packet_reason(10, 10, 31, "rollback") == 0
    assert packet_reason(11, 10, 31, "rollback") == CODE["future_stamp"]
    assert packet_reason(50 - 32, 50, 31, "rollback") == CODE["old_stamp"]
    assert packet_reason(50 - 31, 50, 31, "rollback") == 0
    assert packet_reason(0, 50, 31, "fresh") == 0          # "fresh" never looks the stamp up
    with pytest.raises(ValueError, match="not a whole step"):
        packet_reason(10.5, 11, 31, "rollback")


def test_misstamped_packets_are_dropped_counted_and_flagged_not_raised():
    zp, zb = samples(100)
    bad = {70: [(75, zb[40]), (70 - 40, zb[30])]}          # one in the future, one older than the horizon
    guarded = DelayedFusion(make_filter(), 31, guard=make_guard())
    a = drive(guarded, zp, zb, extra=bad)
    b = drive(DelayedFusion(make_filter(), 31), zp, zb)
    for (xa, Pa), (xb, Pb) in zip(a, b):
        np.testing.assert_array_equal(xa, xb)
        np.testing.assert_array_equal(Pa, Pb)
    s = guarded.guard.summary()
    assert s["dropped_packets_n"] == 2 and s["guard_counts"] == {"bhp_future_stamp": 1, "bhp_old_stamp": 1}
    # without the guard the same packets are a clear error, as before
    with pytest.raises(ValueError, match="lies in the future"):
        drive(DelayedFusion(make_filter(), 31), zp, zb, extra=bad)
    # a stamp that is not a whole step is a caller's mistake, guard or not
    with pytest.raises(ValueError, match="not a whole step"):
        DelayedFusion(make_filter(), 31, guard=make_guard()).step((Q, Q, 0.0), zp[0], [(0.5, zb[0])])


def test_the_flags_of_the_step_name_the_dropped_packet():
    fus = DelayedFusion(make_filter(), 31, guard=make_guard())
    fus.step((Q, Q, 0.0), 388e5, [(3, 1670e5)])
    assert fus.guard.flags["packets_dropped"] == 1 and fus.guard.flags["bhp_reason"] == CODE["future_stamp"]


# ---------------------------------------------------------------- flows
def test_a_negative_flow_is_refused_at_once_and_the_last_good_value_held():
    fc = FlowCheck(Q_MAX, 1.0)
    u, r = fc.screen((Q, Q, 0.0))
    assert list(r) == [0, 0, 0]
    u, r = fc.screen((-Q, Q, 0.0))
    assert list(r) == [CODE["negative_flow"], 0, 0] and u[0] == Q
    u, r = fc.screen((np.nan, Q, 0.0))
    assert r[0] == CODE["nonfinite"] and u[0] == Q
    u, r = fc.screen((1.1 * Q_MAX, Q, 0.0))
    assert r[0] == CODE["above_pump_limit"] and u[0] == Q
    u, r = fc.screen((Q, Q, 0.0))
    assert list(r) == [0, 0, 0] and list(fc.held) == [0, 0, 0]


def test_a_flow_faster_than_the_pumps_is_held_until_the_change_is_reachable():
    fc = FlowCheck(Q_MAX, 1.0)                   # rate_max = q_max / 10 s = 200 l/min per s
    fc.screen((Q, Q, 0.0))
    target = Q + units.lpm_to_m3s(700.0)         # +700 l/min in one step: 3.5 steps at the pumps' rate
    got = [fc.screen((target, Q, 0.0)) for _ in range(5)]
    assert [int(r[0]) for _, r in got] == [CODE["flow_rate"]] * 3 + [0, 0]
    assert got[2][0][0] == Q and got[3][0][0] == target


def test_a_held_flow_inflates_the_level_and_is_flagged_at_once():
    zp, zb = samples(80)
    fus = DelayedFusion(make_filter(), 31, guard=make_guard())
    for k in range(40):
        fus.step((Q, Q, 0.0), zp[k], [])
    P_before = fus.filter.P_phys[0, 0]
    fus.step((-Q, Q, 0.0), zp[40], [])
    f = fus.guard.flags
    assert f["flow_flagged"] == 1 and f["flow_reason"] == CODE["negative_flow"] and f["q_in_used"] == Q
    assert f["cov_inflated"] == 1
    A = fus.filter.model.well.A
    s_q = units.lpm_to_m3s(10.0)                 # HOLD_RATE for one held second
    # the level's variance grew by (dt s_q / A)^2 more than it does without the fault (before the update)
    assert fus.hist[-1].inflate[0, 0] == pytest.approx((s_q / A) ** 2)
    assert fus.filter.P_phys[0, 0] > 0 and P_before > 0


# ---------------------------------------------------------------- gate and its policy
def test_gate_decisions():
    g = Gate(16.0, {"pout": 3, "bhp": 2})
    assert g.decide("pout", 15.9) == (True, False)
    assert g.decide("pout", 1e6) == (False, False)
    assert g.decide("pout", 1.0) == (True, False)            # an accepted row ends the run
    assert [g.decide("pout", 100.0) for _ in range(3)] == [(False, False), (False, False), (True, True)]
    assert g.decide("bhp", 100.0) == (False, False) and g.decide("bhp", 100.0) == (True, True)


def test_inflation_adds_exactly_the_asked_variance_in_the_measured_direction():
    P_diag = np.array([4.0, 9.0, 0.0, 1.0])
    H = np.array([2.0, -1.0, 5.0, 0.0])
    add = inflation(P_diag, H, [0, 1, 2], 50.0)              # state 2 has no variance: never inflated
    assert add[2] == 0.0 and add[3] == 0.0
    # lambda = 50 / (2^2 4 + 1 9) = 2: P_00 += 8, P_11 += 18; H dP H^T = 4 8 + 18 = 50
    np.testing.assert_allclose(add, [8.0, 18.0, 0.0, 0.0])
    assert H @ np.diag(add) @ H == pytest.approx(50.0)
    assert not inflation(P_diag, H, [0], -1.0).any()


@pytest.mark.parametrize("kind", ["ekf", "ukf", "switched"])
def test_a_1000_sigma_spike_is_refused_and_a_normal_sample_accepted(kind):
    zp, zb = samples(100)
    spiked = zp.copy()
    spiked[60] += 1000 * SIG_POUT                            # +50 bar
    fus = DelayedFusion(make_filter(kind), 31, guard=make_guard())
    twin = DelayedFusion(make_filter(kind), 31)
    for k in range(100):
        fus.step((Q, Q, 0.0), spiked[k], [])
        twin.step((Q, Q, 0.0), None if k == 60 else zp[k], [])
        if k == 60:
            assert fus.guard.flags["pout_rejected"] == 1 and fus.guard.flags["pout_reason"] == CODE["gate"]
        if k == 61:
            assert fus.guard.flags["pout_rejected"] == 0
        np.testing.assert_allclose(fus.filter.x_phys, twin.filter.x_phys, rtol=1e-12)
    assert fus.guard.summary()["rejected_pout_n"] == 1 and fus.guard.summary()["run_inflations_n"] == 0


def test_a_real_step_of_the_level_is_tracked_after_n_refusals():
    m = SimplifiedModel("agr", WellParams(), Linear())
    x_after = X_TRUE + np.array([5.0, 0.0, 0.0])             # the level jumps 5 m at step 100: ~8 sigma of p_out
    zp0, _ = samples(100)
    zp1, _ = samples(60, seed=2, x=x_after)
    zp = np.r_[zp0, zp1]
    fus = DelayedFusion(make_filter(), 31, guard=make_guard(run_n={"pout": 5}))
    est = []
    for k in range(len(zp)):
        fus.step((Q, Q, 0.0), zp[k], [])
        est.append(fus.filter.predict_pout())
        if 100 <= k <= 103:
            assert fus.guard.flags["pout_rejected"] == 1, k
        if k == 104:                                         # the 5th refusal: inflated and fused
            assert fus.guard.flags["pout_rejected"] == 0 and fus.guard.flags["cov_inflated"] == 1
    err = np.abs(np.array(est[105:]) - m.p_out(x_after))
    assert err.max() < 3 * SIG_POUT                          # tracked from the next sample on
    s = fus.guard.summary()
    assert s["rejected_pout_n"] == 4 and s["run_inflations_n"] == 1
    # without the policy (a run longer than the data) the change is gated away for good
    stuck = DelayedFusion(make_filter(), 31, guard=make_guard(run_n={"pout": 1000}))
    for k in range(len(zp)):
        stuck.step((Q, Q, 0.0), zp[k], [])
    assert abs(stuck.filter.predict_pout() - m.p_out(x_after)) > 5 * SIG_POUT


def test_gating_off_keeps_validation_and_flags():
    zp, zb = samples(80)
    zp[50] += 1000 * SIG_POUT
    zp[60] = np.nan
    fus = DelayedFusion(make_filter(), 31, guard=make_guard(gating=False))
    drive(fus, zp, zb)
    # the spike is fused (no gate), and the NIS monitor notices it: one alarm, one covariance matching
    assert fus.guard.summary()["guard_counts"] == {"pout_nonfinite": 1, "pout_nis_alarm_inflated": 1}


# ---------------------------------------------------------------- stuck sensor and NIS monitor
def test_a_flat_line_is_flagged_after_the_window_and_cleared_when_the_sensor_moves():
    det = StuckDetector(SIG_POUT, window=20)
    rng = np.random.default_rng(3)
    assert not any(det.update(388e5 + SIG_POUT * rng.standard_normal()) for _ in range(2000))
    flags = [det.update(388.1e5) for _ in range(25)]
    assert flags.index(True) == 19 - 0 and all(flags[19:])  # the 20th equal sample (the window) flags it
    assert not det.update(388.1e5 + 2 * SIG_POUT)            # it moved: recovered
    assert not det.stuck


def test_a_stuck_pout_is_refused_once_flagged_and_inflates_the_covariance():
    zp, zb = samples(200)
    zp[100:160] = zp[100]
    fus = DelayedFusion(make_filter(), 31, guard=make_guard())
    for k in range(200):
        fus.step((Q, Q, 0.0), zp[k], [])
        f = fus.guard.flags
        if k == 118:
            assert f["pout_stuck"] == 0 and f["pout_rejected"] == 0
        if k == 119:                                         # the 20th frozen sample: flagged, inflated
            assert f["pout_stuck"] == 1 and f["pout_reason"] == CODE["stuck"] and f["cov_inflated"] == 1
        if 120 <= k < 160:
            assert f["pout_stuck"] == 1 and f["cov_inflated"] == 0
        if k == 160:
            assert f["pout_stuck"] == 0 and f["pout_rejected"] == 0
    assert fus.guard.summary()["guard_counts"]["pout_stuck"] == 41


def test_the_nis_monitor_alarms_on_an_overconfident_filter_only():
    mon = NisMonitor(30, p=1e-4)
    from scipy.stats import chi2
    assert mon.upper == pytest.approx(chi2.ppf(1 - 1e-4, 30) / 30)
    rng = np.random.default_rng(4)
    assert all(mon.add(v) is None for v in rng.standard_normal(3000) ** 2)
    assert not mon.alarm
    got = [mon.add(9.0 * v) for v in rng.standard_normal(60) ** 2]  # innovations 3x their sigma
    assert mon.alarm and sum(g is not None for g in got) >= 1
    for _ in range(30):                          # the window refills with small values: the alarm ends
        mon.add(0.01)
    assert not mon.alarm
    assert all(mon.add(0.01) is None for _ in range(300)) and not mon.alarm   # a low NIS never alarms


# ---------------------------------------------------------------- a guard that refuses nothing changes nothing
@pytest.mark.parametrize("mode", ["rollback", "fresh", "drop"])
def test_the_update_with_a_guard_that_refuses_nothing_equals_the_update_without(mode):
    rng = np.random.default_rng(5)
    zp, zb = samples(300)
    u = [(Q, Q, 0.0)] * 100 + [(Q + 0.002, Q, 0.0)] * 100 + [(Q, Q + 0.001, 0.0)] * 100
    m = SimplifiedModel("agr", WellParams(), Linear())
    x = X_TRUE.copy()
    for k in range(300):                                     # a moving level, so the filter has work to do
        x[0] += (u[k][0] - u[k][1]) / m.well.A if k else 0.0
        zp[k] = m.p_out(x) + SIG_POUT * rng.standard_normal()
        zb[k] = m.bhp(x, u[k][0]) + SIG_BHP * rng.standard_normal()
    a = DelayedFusion(make_filter(), 31, mode, guard=make_guard(mode=mode))
    b = DelayedFusion(make_filter(), 31, mode)
    for k in range(300):
        s = k - 30
        arr = [(s, zb[s])] if s >= 0 and s % 30 == 0 else []
        a.step(u[k], zp[k], arr)
        b.step(u[k], zp[k], arr)
        np.testing.assert_array_equal(a.filter.x, b.filter.x)
        np.testing.assert_array_equal(a.filter.P, b.filter.P)
    assert a.guard.summary()["guard_counts"] == {}


def test_pseudo_fusion_is_overconfident_enough_for_the_gate():
    """The literal reading of 6.4 shrinks P without information: its first real BHP sample fails the gate."""
    zp, zb = samples(120)
    fus = DelayedFusion(make_filter(), 31, "pseudo", guard=make_guard(mode="pseudo"))
    drive(fus, zp, zb)
    c = fus.guard.summary()["guard_counts"]
    assert c["bhp_gate"] >= 1 and c["bhp_run_inflated"] >= 1


def test_a_guard_refuses_a_batched_filter():
    from mpdlib.estimation.batched import BatchedEKF
    with pytest.raises(ValueError, match="single filter"):
        DelayedFusion(BatchedEKF.from_ekf(make_filter(), 3), 31, guard=make_guard())


def test_a_run_of_refused_bhp_samples_inflates_the_model_error_state_only():
    """With a model-error state, the BHP policy inflates that state alone (gating.support)."""
    from mpdlib.estimation.gating import support
    H = np.array([8e3, 2e4, 1e5, 1.0])
    assert list(support("bhp", H, bias_index=3)) == [3]
    assert list(support("bhp", H)) == [0, 1, 2, 3]
    assert list(support("pout", np.array([8e3, 2e4, 0.0, 0.0]), bias_index=3)) == [0, 1]


def test_a_real_step_of_the_bhp_model_error_is_tracked_after_two_refusals():
    from mpdlib.model.friction import WithBias
    m = SimplifiedModel("agr", WellParams(), WithBias(Linear()))
    x0 = [2125.0, 1845.0, 3.8e7, 0.0]
    filt = AugmentedEKF(m, x0, [20.0, 30.0, 1.7e7, 1e5], [2e-4, 1e-3, 3.4e4, 100.0], SIG_POUT, SIG_BHP)
    fus = DelayedFusion(filt, 1, guard=make_guard(horizon=1, bias_index=3))
    rng = np.random.default_rng(8)
    x = np.r_[X_TRUE, 0.0]
    refused = []
    for k in range(1200):
        if k == 600:
            x[3] = 3e5                                       # the BHP's model error steps by 3 bar (15 sigma)
        zb = [(k, m.bhp(x, Q) + SIG_BHP * rng.standard_normal())] if k % 30 == 0 else []
        fus.step((Q, Q, 0.0), m.p_out(x) + SIG_POUT * rng.standard_normal(), zb)
        if fus.guard.flags["bhp_rejected"]:
            refused.append(k)
    assert refused == [600]                                  # the first sample after the step; the second is fused
    assert fus.guard.summary()["guard_counts"]["bhp_run_inflated"] == 1
    assert abs(fus.filter.predict_bhp(Q) - m.bhp(x, Q)) < 3 * SIG_BHP
