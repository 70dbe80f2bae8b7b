"""The connection planner (control.connection): feasible plans keep their limits, infeasible bands are refused
with a clear message, and the trip bound matches a case worked by hand."""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.control.connection import (ConnectionProblem, fastest_by_band, main_pump_schedule, plan_fastest,
                                       smallest_band, solve)
from mpdlib.control.slew import level_gain

BAR, LPM = units.bar_to_pa(1.0), units.lpm_to_m3s(1.0)
G = level_gain("agr", 1862.0, 1025.0, 9.81, 0.652)        # 1.26e4 Pa/m^3, the thesis's AGR riser


def problem(system="agr", dF_bar=2.0, band_bar=1.5, hold=300.0, q0_lpm=500.0):
    """A friction curve that is dF below q0 at any flow under 100 l/min and linear up to q0."""
    q = np.array([1.0, 100.0, q0_lpm, 2000.0]) * LPM
    F = np.array([0.0, 0.0, dF_bar, dF_bar + 1.0]) * BAR
    return ConnectionProblem(system, G if system == "agr" else level_gain("ors", 1872.0, 1025.0, 9.81, 0.652),
                             q0_lpm * LPM, 2000 * LPM, 1000 / 60 * LPM, 1000 / 60 * LPM, tuple(q), tuple(F), hold,
                             band_bar * BAR)


def check_limits(p, plan):
    """Everything the LP promises, checked on the returned plan."""
    rate = p.rate_max * p.dt * (1 + 1e-6) + 1e-9
    for q, first in ((plan.q_out, p.q0), (plan.q_fill, 0.0)):
        assert np.all(q >= -1e-9) and np.all(q <= p.q_max + 1e-9)
        assert np.all(np.abs(np.diff(np.r_[first, q])) <= rate)
    assert np.max(np.abs(plan.dev)) <= p.band * (1 + 1e-6)
    assert plan.q_out[-1] == pytest.approx(p.q0) and plan.q_fill[-1] == pytest.approx(0.0, abs=1e-12)
    # the level is back where it started: the summed imbalance is zero, so the last deviation is zero
    assert np.sum(plan.q_in - plan.q_out + plan.q_fill) == pytest.approx(0.0, abs=1e-9)
    assert plan.dev[-1] == pytest.approx(0.0, abs=1e-6 * BAR)
    # the predicted deviation is the model's: y_k + F(q_in,k) - F(q0)
    y = np.r_[0.0, np.cumsum(p.gain * p.dt * (plan.q_in - plan.q_out + plan.q_fill))]
    F = p.F(np.r_[plan.q_in[1:], p.q0]) - p.F(p.q0)
    assert np.allclose(plan.dev[1:], y[1:] + F, atol=1e-6 * BAR)


def test_no_friction_change_needs_no_lead_and_the_fastest_ramp():
    p = problem(dF_bar=0.0).with_(friction=(0.0, 0.0, 0.0, 0.0))
    plan = plan_fastest(p)
    assert plan.lead == 0.0 and plan.ramp == pytest.approx(30.0)      # 500 l/min at 1000 l/min per minute
    assert plan.duration == pytest.approx(2 * 30.0 + p.hold)
    assert np.max(np.abs(plan.dev)) < 1e-6 * BAR
    check_limits(p, plan)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_a_feasible_plan_keeps_the_band_and_every_pump_limit(system):
    p = problem(system, dF_bar=2.4, band_bar=1.5)
    plan = plan_fastest(p)
    check_limits(p, plan)
    if system == "agr":
        assert np.all(plan.q_fill == 0.0)           # AGR has no fill pump
        assert plan.lead > 0.0                      # the riser must be charged before the main pump stops
        shorter = solve(p, plan.lead - p.dt, plan.ramp)
        assert shorter is None                      # the lead is the shortest (to one plan step)
    else:
        assert plan.q_fill.max() > 0.0              # the fill pump replaces the friction


def test_agr_cannot_keep_a_band_narrower_than_half_the_friction_with_a_fast_ramp():
    """With the main pump stopped the AGR level cannot rise, so a fast stop needs dF <= 2 band: the level may sit
    at most +band before and must leave BHP at least -band after. A slow ramp buys time to add mud."""
    p = problem("agr", dF_bar=3.5, band_bar=1.5)
    with pytest.raises(ValueError, match=r"band = 1.5 bar: no connection keeps \|BHP - ref\| within it .*"
                                         r"the friction to replace is 3.50 bar.*Widen the band"):
        plan_fastest(p, ramp_max=60.0)
    assert plan_fastest(p, ramp_max=3600.0).ramp > 60.0
    assert solve(problem("agr", dF_bar=2.9, band_bar=1.5), 7200.0, 30.0) is not None     # 2.9 < 2 x 1.5


def test_the_trip_bound_is_the_lost_friction_in_agr():
    """A stop with no warning and no way to raise the level: BHP falls by the friction, whatever the pumps do."""
    p = problem("agr", dF_bar=2.0)
    band, plan = smallest_band(p, 0.0, p.dt, ramp_up=60.0)
    assert 1.9 * BAR <= band <= 2.0 * BAR + units.bar_to_pa(0.01)
    check_limits(p.with_(band=band), plan)
    ors, _ = smallest_band(problem("ors", dF_bar=2.0), 0.0, p.dt, ramp_up=60.0)
    assert ors <= band + units.bar_to_pa(0.01)                      # the fill pump can only help


def test_the_band_sweep_prices_a_tight_band_and_reports_an_impossible_one():
    p = problem("agr", dF_bar=2.4)
    sweep = fastest_by_band(p, [0.5 * BAR, 1.5 * BAR, 3.0 * BAR], ramp_max=600.0)
    assert isinstance(sweep[0.5 * BAR], str) and "no connection keeps" in sweep[0.5 * BAR]
    assert sweep[1.5 * BAR].duration > sweep[3.0 * BAR].duration


def test_the_schedule_and_the_plan_accessors():
    t, q = main_pump_schedule(500.0, 20.0, 40.0, 100.0, 10.0)
    assert t[-1] == 230.0 and q.size == 23 and q[-1] == 500.0
    assert q[:2].tolist() == [500.0, 500.0] and q[2] == pytest.approx(437.5) and q[8] == 0.0
    p = problem("ors")
    plan = plan_fastest(p)
    assert plan.at(-5.0) == (p.q0, p.q0, 0.0) and plan.at(plan.duration + 5.0) == (p.q0, p.q0, 0.0)
    k = 7
    assert plan.at(k * p.dt + 1.0) == (plan.q_in[k], plan.q_out[k], plan.q_fill[k])
    assert plan.net(-100.0) == pytest.approx(p.q0) and plan.deviation(-1.0) == 0.0


@pytest.mark.parametrize("kw, message", [
    (dict(q0=3000 * LPM), r"q0 = .* is out of range"),
    (dict(band=0.0), r"band = 0 Pa"),
    (dict(friction=(0.0, 1.0)), r"friction_q, friction: need two equal-length"),
    (dict(system="xyz"), r"system = 'xyz'"),
])
def test_bad_problems_are_refused_by_name(kw, message):
    with pytest.raises(ValueError, match=message):
        problem().with_(**kw)
