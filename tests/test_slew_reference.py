"""How fast the pumps can move BHP (control.slew), the followable reference (control.reference), the settling
KPIs (analysis.controlkpis) and the paused feedback (control.regulator), against numbers worked by hand."""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.analysis import controlkpis as kp
from mpdlib.control.pi import PIController
from mpdlib.control.reference import RampedReference, staircase_levels, tracking_reference
from mpdlib.control.slew import dp_dh, level_gain, slew_rates

LPM = units.lpm_to_m3s(1.0)


def test_the_level_gain_and_the_slew_rates_by_hand():
    # AGR: (1862 - 1025) * 9.81 / 0.652 = 12593.4 Pa/m^3; 1000 l/min of spare flow either way at q_in = 1000
    G = level_gain("agr", 1862.0, 1025.0, 9.81, 0.652)
    assert G == pytest.approx(837 * 9.81 / 0.652)
    up, down = slew_rates("agr", G, 1000 * LPM, 2000 * LPM)
    assert up == pytest.approx(G * 1000 * LPM) and down == pytest.approx(up)
    assert units.pa_to_bar(up) * 1000 == pytest.approx(2.099, abs=1e-3)       # bar per 1000 s
    # ORS: air above, and the fill pump adds up to q_max while the extraction pump stands still
    Go = level_gain("ors", 1872.0, 1025.0, 9.81, 0.652)
    assert Go == pytest.approx(1872 * 9.81 / 0.652)
    up, down = slew_rates("ors", Go, 1000 * LPM, 2000 * LPM)
    assert up == pytest.approx(Go * 3000 * LPM) and down == pytest.approx(Go * 1000 * LPM)
    assert slew_rates("agr", G, 0.0, 2000 * LPM) == (0.0, pytest.approx(G * 2000 * LPM))  # at rest: only down
    with pytest.raises(ValueError, match=r"rho_a = 1000 kg/m\^3 must exceed the seawater density"):
        dp_dh("agr", 1000.0, 1025.0, 9.81)
    with pytest.raises(ValueError, match=r"q_in = .* is out of range"):
        slew_rates("agr", G, 3000 * LPM, 2000 * LPM)


def test_the_followable_reference_ramps_at_its_rates_and_dwells():
    levels = staircase_levels(1680.0, 1670.0, 1675.0, 5.0)
    assert levels == [1680.0, 1675.0, 1670.0, 1675.0]
    r = RampedReference(levels, rate_up=0.01, rate_down=0.005, dwell_s=100.0)
    # dwell 100, down 5 bar at 0.005 bar/s = 1000 s, dwell, down 1000 s, dwell, up 5 bar at 0.01 = 500 s, dwell
    assert r.duration == pytest.approx(4 * 100 + 1000 + 1000 + 500)
    assert r(0.0) == 1680.0 and r(600.0) == pytest.approx(1677.5) and r(r.duration + 10) == 1675.0
    assert r.rate(600.0) == pytest.approx(-0.005) and r.rate(50.0) == 0.0 and r.rate(r.duration - 50) == 0.0
    assert r.rate(2400.0) == pytest.approx(0.01)
    assert tracking_reference(2500.0, 1680, 1635, 1670, 5, 1000) == 1670.0
    with pytest.raises(ValueError, match="rate_up"):
        RampedReference(levels, 0.0, 0.01, 10.0)


def test_settling_time_and_overshoot_by_hand():
    t = np.arange(0.0, 300.0)
    # a step from 0 to 10 bar at t = 0: overshoots to 12 at t = 20, then falls 0.06 bar/s: 12 - 0.06 * 25 = 10.5,
    # so it is inside 0.5 bar from t = 45 on, and settles there at 10.2
    bhp = np.where(t < 20, t * 0.6, np.where(t < 50, 12 - (t - 20) * 0.06, 10.2))
    err = bhp - 10.0
    assert kp.settling_time(t, err, 0.0) == 45.0
    k = kp.step_kpis(t, bhp, err, [(0.0, 0.0, 0.0, 10.0)])
    assert k["settling_time_s"] == 45.0 and k["overshoot_pct"] == pytest.approx(20.0) and k["unsettled_changes"] == 0
    err[-1] = 1.0                                      # still outside at the end: never settled
    assert kp.settling_time(t, err, 0.0) is None
    k = kp.step_kpis(t, bhp, err, [(0.0, 0.0, 0.0, 10.0)])
    assert k["settling_time_s"] is None and k["unsettled_changes"] == 1


def test_a_paused_pi_outputs_bias_plus_feedforward_and_restarts_without_a_bump():
    pi = PIController(Kp=-1e-6, Ti=100.0, Ts=1.0, u_min=0.0, u_max=0.05, rate_max=0.001, u0=0.01)
    for _ in range(50):
        pi.step(1.0e5, 0.0)                           # a large error winds the integral
    assert pi.integral != 0.0
    pi.clear_integral()
    u = pi.step(1.0e5, 1.0e5, ff=0.002, u_bias=0.008)
    assert pi.integral == 0.0
    assert abs(u - pi.terms.u) == 0 and pi.terms.u_unsat == pytest.approx(0.010)


def test_a_schema_lists_only_the_parameters_its_set_up_uses():
    from mpdlib.studies.controlchapter import ControlChapter
    conn = ControlChapter.from_params(system="ors", scenario="connection").used()
    assert "q_in_lpm" not in conn and "step_every_s" not in conn and "bhp_min_flow_lpm" in conn
    assert "conn_band_bar" not in conn                       # only with plan_compare
    assert "conn_band_bar" in ControlChapter.from_params(system="ors", scenario="connection",
                                                         plan_compare=True).used()
    track = ControlChapter.from_params(system="ors").used()
    assert "q_in_lpm" in track and "bhp_min_flow_lpm" not in track


def test_the_pressure_control_pauses_its_feedback_below_the_given_main_pump_flow():
    from mpdlib.control.regulator import PressureControl
    from mpdlib.studies.profiles import FlowProfile

    class Filt:      # an estimate 5 bar below the set point: a large error the PI would act on
        def predict_bhp(self, q_in):
            return 1.0e7 - 5e5

    prof = FlowProfile([(0, 500, 0, 0), (10, 500, 0, 0), (11, 0, 0, 0), (100, 0, 0, 0)], 2000 * LPM, "ors")
    pi = PIController(Kp=-2.6e-7, Ti=1200.0, Ts=1.0, u_min=-2000 * LPM, u_max=2000 * LPM,
                      rate_max=1000 / 60 * LPM, u0=500 * LPM)
    ctl = PressureControl(pi, lambda t: 1.0e7, prof, "ors", "estimated", 2e4, np.random.default_rng(0), 1.0,
                          feedforward=lambda t: 100 * LPM, pause_below=1 * LPM)
    out = {"q_in": 500 * LPM, "bhp": 1.0e7}
    for k in range(30):
        q_in, q_out, q_fill = ctl.command(k, out, Filt())
    rows = ctl.log
    assert [r["paused"] for r in rows[:11]] == [0.0] * 11 and all(r["paused"] == 1.0 for r in rows[12:])
    assert rows[5]["u_p_lpm"] != 0.0                        # at flow the error acts
    last = rows[-1]
    # paused: no proportional or integral action; the net extraction is the bias (0) plus the feed-forward
    assert last["u_p_lpm"] == 0.0 and last["u_i_lpm"] == 0.0
    assert last["q_out_cmd_lpm"] == pytest.approx(100.0) and last["q_fill_cmd_lpm"] == 0.0
