"""The closed-loop runner of chapter 8 (mpdlib.studies.control): a short smoke run and its rules."""

import numpy as np
import pytest

from mpdlib.control.allocation import split
from mpdlib.control.reference import tracking_reference
from mpdlib.studies.control import ControlConfig, run_control


def test_tracking_reference_staircase():
    ref = [tracking_reference(t, 1680, 1635, 1670, 5, 1000) for t in np.arange(0, 17000, 1000.0)]
    assert ref[:10] == [1680, 1675, 1670, 1665, 1660, 1655, 1650, 1645, 1640, 1635]
    assert ref[10:17] == [1640, 1645, 1650, 1655, 1660, 1665, 1670]
    assert ControlConfig().t_end_s == 17 * 1000.0   # 9 down, 7 up, and the first interval


def test_ors_split_runs_one_pump_at_a_time():
    assert split("ors", 0.01) == (0.01, 0.0)
    assert split("ors", -0.01) == (0.0, 0.01)
    assert split("agr", 0.01) == (0.01, 0.0)


@pytest.mark.parametrize("system, scenario, feedback", [
    ("agr", "tracking", "measured"), ("ors", "tracking", "estimated"), ("ors", "connection", "estimated")])
def test_closed_loop_smoke(system, scenario, feedback):
    kw = dict(mud_rho_ref_kgm3=1840.0) if system == "agr" else {}
    r = run_control(system=system, scenario=scenario, feedback=feedback, t_end_s=400.0, wellsim_cells=30,
                    warmup_s=60.0, **kw)
    t = r.table
    n = len(t["t_s"])
    assert all(len(v) == n for v in t.values())
    # the pumps honour their limits and rate limits at every step
    for q in ("q_out_lpm", "q_fill_lpm", "q_in_lpm"):
        assert np.all(t[q] >= -1e-9) and np.all(t[q] <= 2000.0 + 1e-9)
        assert np.max(np.abs(np.diff(t[q]))) <= 1000.0 / 60.0 + 1e-6
    # the run starts on the set point (the initial level is solved for it)
    assert abs(t["bhp_true_bar"][0] - t["ref_bar"][0]) < 0.05
    m = r.metrics
    for k in ("max_abs_dev_bar", "iae_bar_s", "ise_bar2_s", "time_outside_2p5_bar_s", "time_outside_5_bar_s",
              "travel_q_out_lpm", "travel_q_fill_lpm", "time_at_pump_limit_s", "est_rmse_bar", "duration_s", "rmse_bar"):
        assert np.isfinite(m[k]) and m[k] >= 0.0
    assert m["iae_bar_s"] == pytest.approx(np.sum(np.abs(t["bhp_true_bar"] - t["ref_bar"])))


def test_tracking_step_saturates_and_moves_bhp_at_the_riser_rate():
    """A -5 bar set-point step (ORS): q_out runs to its 2000 l/min limit and BHP then falls at the rate
    the riser balance allows, rho_a g (q_out - q_in) / A, within the few per cent of compressibility."""
    r = run_control(system="ors", scenario="tracking", feedback="measured", step_every_s=500.0, t_end_s=1000.0,
                    wellsim_cells=30, warmup_s=0.0)
    t = r.table
    e = t["bhp_true_bar"] - t["ref_bar"]
    assert e[505] > 4.5                                   # just after the step
    assert np.all(t["q_out_lpm"][700:901] > 1999.0)       # saturated
    slope = (t["bhp_true_bar"][900] - t["bhp_true_bar"][700]) / 200.0   # bar/s
    expected = -1872.0 * 9.81 * (1000.0 / 60000.0) / 0.652 / 1e5         # rho_a g dq / A, bar/s
    assert slope == pytest.approx(expected, rel=0.1)
    assert r.metrics["time_at_pump_limit_s"] > 200.0


def test_bad_control_inputs_refused():
    with pytest.raises(ValueError, match=r"scenario = 'kick' is not allowed"):
        ControlConfig(scenario="kick")
    with pytest.raises(ValueError, match=r"feedforward = True is ignored with scenario = 'tracking'"):
        ControlConfig.from_params(feedforward=True)
    with pytest.raises(ValueError, match=r"warmup_s = 0.7 s must be a whole multiple of Ts_s = 0.5 s"):
        ControlConfig(Ts_s=0.5, warmup_s=0.7)
    with pytest.raises(ValueError, match=r"unknown control parameter name\(s\) \['Kp'\]"):
        run_control(Kp=1.0)
    with pytest.raises(ValueError, match=r"initial set point 1680 bar is out of reach"):
        run_control(system="agr", t_end_s=10.0, wellsim_cells=20, warmup_s=0.0)   # calibrated AGR mud: too light


@pytest.mark.parametrize("feedback", ["measured", "estimated"])
def test_sample_time_is_honoured_by_every_part(feedback):
    """The same ORS set-point step at Ts = 0.5, 1 and 2 s: plant, sensors, filter and PI all step Ts.

    The SIMC tuning is continuous-time (tau_c = 300 s >> Ts), so the true BHP follows
    nearly the same path at every sample time; a part stuck at 1 s (the telemetry or
    the rollback horizon, as before this test existed) would change the estimated-BHP
    run's arrivals and its error by far more than this.
    """
    runs = {Ts: run_control(system="ors", scenario="tracking", feedback=feedback, step_every_s=500.0,
                            t_end_s=800.0, wellsim_cells=30, warmup_s=60.0, Ts_s=Ts) for Ts in (0.5, 1.0, 2.0)}
    ref = runs[1.0].table
    for Ts, r in runs.items():
        t = r.table
        assert t["t_s"][1] - t["t_s"][0] == Ts and t["t_s"][-1] == 800.0
        on_t = np.isin(t["t_s"], ref["t_s"])
        on_ref = np.isin(ref["t_s"], t["t_s"])
        dev = np.abs(t["bhp_true_bar"][on_t] - ref["bhp_true_bar"][on_ref])
        assert dev.max() < 0.2, (Ts, dev.max())
        # the pumps' rate limit holds per second, whatever the step
        assert np.max(np.abs(np.diff(t["q_out_lpm"]))) <= 1000.0 / 60.0 * Ts + 1e-6
        if feedback == "estimated":
            assert r.metrics["est_max_bar"] < 0.5, (Ts, r.metrics["est_max_bar"])
