"""Fault injection (mpdlib.sensors.faults) and guarded studies that meet them (run_study, metrics)."""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.analysis.metrics import fault_metrics
from mpdlib.sensors.faults import FUTURE_STEPS, FaultySensors, check_faults
from mpdlib.sensors.telemetry import SensorConfig, Telemetry
from mpdlib.studies.estimation import StudyConfig, run_study
from mpdlib.studies.montecarlo import run_batch


def tel(seed=7, **kw):
    cfg = SensorConfig(bhp_interval_s=30.0, bhp_delay_s=30.0, **kw)
    return Telemetry(cfg, 1.0, np.random.default_rng(seed))


def feed(sensors, n, flows=(0.0167, 0.0167, 0.0)):
    """What a telemetry delivers over ``n`` steps of a steady well: (flows read, p_out, arrivals) per step."""
    out = []
    for k in range(n):
        out.append((np.asarray(sensors.flows(k, flows)),) + sensors.sample(k, 388e5, 1670e5, flows[0]))
    return out


# ---------------------------------------------------------------- the fault list
def test_faults_are_checked_with_the_field_value_and_allowed_kinds():
    f = check_faults("faults", [["spike", 10, 11], {"kind": "nan", "t0_s": 5, "t1_s": 9, "sensor": "bhp"},
                                ["negative_flow", 0, 100, "q_out"]], t_end=300.0)
    assert [x.kind for x in f] == ["spike", "nan", "negative_flow"]
    assert f[0].sensor == "pout" and f[0].size == units.bar_to_pa(50.0) and f[2].sensor == "q_out"
    assert f[0].edge() == {"kind": "spike", "t0_s": 10.0, "t1_s": 11.0, "sensor": "pout", "size_bar": 50.0}
    for bad, msg in [([["boom", 1, 2]], r"faults\[0\].kind = 'boom' is not a fault kind; allowed kinds \['nan'"),
                     ([["stuck", 1, 2, "bhp"]], r"faults\[0\].sensor = 'bhp' is not allowed for kind 'stuck'"),
                     ([["nan", 5, 5]], r"faults\[0\].t1_s = 5 s is out of range"),
                     ([["nan", 400, 500]], r"faults\[0\].t0_s = 400 s is out of range"),
                     ([{"kind": "nan", "t0_s": 1}], r"faults\[0\] has no t1_s"),
                     ([{"kind": "nan", "t0_s": 1, "t1_s": 2, "where": 3}], r"unknown field\(s\) \['where'\]"),
                     ([{"kind": "nan", "t0_s": 1, "t1_s": 2, "size_bar": 3}], "only used by kind 'spike'"),
                     ("spike", "must be a list of faults")]:
        with pytest.raises(ValueError, match=msg):
            check_faults("faults", bad, t_end=300.0)


def test_the_study_refuses_a_bad_fault_naming_the_parameter():
    with pytest.raises(ValueError, match=r"faults\[1\].kind = 'glitch'.*allowed kinds"):
        StudyConfig.from_params(faults=[["nan", 1, 2], ["glitch", 3, 4]])
    with pytest.raises(ValueError, match=r"faults\[0\].t0_s = 3000 s is out of range"):
        StudyConfig.from_params(faults=[["spike", 3000, 3001]])
    with pytest.raises(ValueError, match="stuck_window_s = 2.5 s must be a whole multiple"):
        StudyConfig.from_params(stuck_window_s=2.5)
    with pytest.raises(ValueError, match="gate_nis = 32 is ignored with guard = 'off'"):
        StudyConfig.from_params(guard="off", gate_nis=32.0)


# ---------------------------------------------------------------- what each kind does to the data
def test_each_kind_corrupts_only_its_window_and_sensor():
    healthy = feed(tel(), 200)
    faults = check_faults("faults", [["nan", 10, 12], ["inf", 20, 21], ["spike", 30, 31], ["stuck", 40, 50],
                                     ["negative_flow", 60, 63], ["nan", 90, 91, "bhp"], ["bad_stamp", 150, 200]])
    got = feed(FaultySensors(tel(), faults, horizon=31), 200)
    for k, ((u0, z0, a0), (u1, z1, a1)) in enumerate(zip(healthy, got)):
        if k in (10, 11):
            assert np.isnan(z1)
        elif k == 20:
            assert z1 == np.inf
        elif k == 30:
            assert z1 - z0 == pytest.approx(50e5)
        elif 40 <= k < 50:
            assert z1 == healthy[40][1]                      # frozen at the first sample of the window
        else:
            assert z1 == z0, k
        if 60 <= k < 63:
            np.testing.assert_array_equal(u1, [-0.0167, 0.0167, 0.0])
        else:
            np.testing.assert_array_equal(u1, u0)
        if k == 120:                                         # the sample stamped 90 arrives at 120
            assert [s for s, _ in a1] == [90] and np.isnan(a1[0][1])
        elif k == 150:                                       # the first arrival in the bad_stamp window
            assert [s for s, _ in a1] == [150 + FUTURE_STEPS, 150 - 31 - FUTURE_STEPS]
        else:
            assert [s for s, _ in a1] == [s for s, _ in a0] and all(b[1] == c[1] for b, c in zip(a1, a0)), k


# ---------------------------------------------------------------- guarded runs with faults
FAULTS = [["nan", 100, 110], ["inf", 120, 130, "pout"], ["spike", 200, 201], ["stuck", 300, 400],
          ["negative_flow", 500, 560], ["bad_stamp", 600, 700], ["nan", 700, 760, "bhp"]]
DELAYED = dict(system="agr", bhp_interval_s=30.0, bhp_delay_s=30.0, t_end_s=900.0)


def test_a_guarded_run_completes_through_every_fault_and_counts_them():
    r = run_study(faults=FAULTS, **DELAYED)
    m, tab = r.metrics, r.table
    assert m["guarded"] and np.all(np.isfinite(tab["bhp_est_bar"]))
    c = m["guard_counts"]
    assert c["pout_nonfinite"] == 20 and c["pout_gate"] == 1 and c["pout_stuck"] == 81
    assert c["q_in_negative_flow"] == 60 and m["flow_flagged_steps"] == 60
    assert m["dropped_packets_n"] == 2 and c["bhp_nonfinite"] == 2         # stamps 720 and 750
    first = m["first_flag_s"]
    assert first == {"nan_pout": 100.0, "inf_pout": 120.0, "spike_pout": 200.0, "stuck_pout": 319.0,
                     "negative_flow_q_in": 500.0, "bad_stamp_bhp": 600.0, "nan_bhp": 750.0}
    # the plant never saw the flow fault: the table's q_in is the pumps', the filter was given the held one
    w = (tab["t_s"] >= 500) & (tab["t_s"] < 560)
    assert np.all(tab["q_in_lpm"][w] > 0) and np.all(tab["q_in_used_lpm"][w] == tab["q_in_lpm"][499])
    assert tab["pout_reason"][200] == 4 and tab["pout_stuck"][319] == 1 and tab["packets_dropped"][600] == 2


def test_the_same_faults_without_the_guard_kill_the_run_or_shift_the_estimate():
    with pytest.raises(ValueError):
        run_study(guard="off", faults=[["nan", 100, 110]], **DELAYED)
    with pytest.raises(ValueError, match="lies in the future"):
        run_study(guard="off", faults=[["bad_stamp", 100, 200]], **DELAYED)
    clean = run_study(guard="off", **DELAYED).table
    raw = run_study(guard="off", faults=[["spike", 200, 201]], **DELAYED).table
    guarded = run_study(faults=[["spike", 200, 201]], **DELAYED).table
    shift = lambda t: np.max(np.abs(t["bhp_est_bar"] - clean["bhp_est_bar"]))
    assert shift(raw) > 1.0 and shift(guarded) < 0.05


def test_fault_metrics_by_hand():
    t = np.arange(10.0)
    tab = {"t_s": t, "bhp_est_bar": np.r_[0, 0, 0, 3, 3, 3, 0, 0, 0, 0.0], "bhp_true_bar": np.zeros(10),
           "bhp_std_bar": np.ones(10), "pout_stuck": np.r_[0, 0, 0, 0, 1, 1, 1, 0, 0, 0.0]}
    clean = {**tab, "bhp_est_bar": np.zeros(10)}
    (row,) = fault_metrics(tab, [{"kind": "stuck", "sensor": "pout", "t0_s": 2.0, "t1_s": 6.0}], follow_s=2.0,
                           cover_s=1.0, clean=clean)
    assert row["flagged"] and row["first_flag_s"] == 4.0 and row["flag_delay_s"] == 2.0
    assert row["bhp_max_after_bar"] == 3.0 and row["bhp_shift_max_bar"] == 3.0
    assert row["outside_2sigma_after_flag_s"] == 2.0                        # steps 4, 5 of 4..7
    assert row["bhp_coverage_2sigma_after"] == 0.5 and row["clean_outside_2sigma_s"] == 0.0
    (none,) = fault_metrics({k: v for k, v in tab.items() if k != "pout_stuck"},
                            [{"kind": "stuck", "sensor": "pout", "t0_s": 2.0, "t1_s": 6.0}])
    assert not none["flagged"] and np.isnan(none["first_flag_s"])


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_against_the_well_a_spike_and_a_sign_flipped_flow_leave_the_bhp_close(system):
    """Against the high-fidelity well (40 cells, 1000 s): the fault's own effect on the BHP estimate."""
    p = dict(system=system, plant="wellsim", design_model="compressible", bhp_interval_s=30.0, bhp_delay_s=30.0,
             wellsim_cells=40, t_end_s=1000.0)
    cache = {}
    clean = run_study(cache=cache, **p)
    faults = [["spike", 300, 301], ["negative_flow", 400, 600]]
    r = run_study(faults=faults, cache=cache, **p)
    rows = fault_metrics(r.table, r.metrics["faults"], clean=clean.table)
    assert all(x["flagged"] for x in rows) and [x["flag_delay_s"] for x in rows] == [0.0, 0.0]
    assert rows[0]["bhp_shift_max_bar"] < 0.5 and rows[1]["bhp_shift_max_bar"] < 2.0
    assert clean.metrics["rejected_pout_n"] == clean.metrics["rejected_bhp_n"] == 0


# ---------------------------------------------------------------- fault-free runs and the batch
def test_a_fault_free_guarded_run_equals_the_unguarded_one():
    p = dict(system="ors", t_end_s=1200.0, bhp_interval_s=30.0, bhp_delay_s=30.0, bhp_min_flow_lpm=400.0)
    on, off = run_study(**p), run_study(guard="off", **p)
    assert on.metrics["guarded"] and not off.metrics["guarded"]
    assert on.metrics["rejected_pout_n"] == on.metrics["rejected_bhp_n"] == on.metrics["cov_inflated_steps"] == 0
    for c, v in off.table.items():
        np.testing.assert_array_equal(on.table[c], v, err_msg=c)
    assert {"pout_rejected", "bhp_reason", "pout_stuck", "nis_alarm", "q_in_used_lpm"} <= set(on.table)
    assert "pout_rejected" not in off.table


def test_a_batch_runs_unguarded_and_refuses_the_guard():
    b = run_batch(seeds=[1, 2], system="agr", t_end_s=50.0)
    assert "pout_rejected" not in b.columns
    with pytest.raises(ValueError, match="guard = 'on': a batch of runs"):
        run_batch(seeds=[1, 2], system="agr", t_end_s=50.0, guard="on")


def test_the_comparisons_run_the_thesis_filters_unguarded():
    """A chapter's comparison runs reproduce the thesis's filters: no gate, no inflation, no injected fault."""
    from mpdlib.analysis.comparisons import variant_params
    p = StudyConfig.from_params(gate_nis=25.0, faults=[["spike", 10, 11]]).asdict()
    q = variant_params(p, fric_std_rel=1e-3)
    assert q["guard"] == "off" and q["faults"] == [] and q["fric_std_rel"] == 1e-3
    assert "gate_nis" not in q and "stuck_window_s" not in q
    StudyConfig.from_params(**q)                 # a valid study
