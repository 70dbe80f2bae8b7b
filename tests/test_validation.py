"""Bad input is refused at the boundary with a ValueError whose message names the
parameter, shows the value and the allowed range (mpdlib.validate and its callers)."""

import math
import re

import numpy as np
import pytest

from mpdlib import units
from mpdlib.model.friction import Linear, PiecewiseLinear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import MudState, WellParams
from mpdlib.plant.design import DesignPlant, WellLevelError
from mpdlib.studies.profiles import FlowProfile, make_profile
from mpdlib.studies.estimation import StudyConfig, run_study
from mpdlib.sensors.telemetry import SensorConfig, Telemetry
from mpdlib.validate import check_int, check_real

QMAX = 2000.0 * units.M3S_PER_LPM


def rx(*parts):
    """Regex matching the literal parts in this order, anything in between."""
    return ".*".join(re.escape(p) for p in parts)


def _short(**kw):
    return run_study(t_end_s=5.0, **kw)


CASES = [
    # --- well constants (table 6.1) ---------------------------------------
    ("d negative", lambda: WellParams(d=-1.0), rx("d = -1 m", "allowed range (0, inf]")),
    ("d zero", lambda: WellParams(d=0.0), rx("d = 0 m", "allowed range (0, inf]")),
    ("d nan", lambda: WellParams(d=float("nan")), rx("d = nan is not finite", "allowed range (0, inf]")),
    ("A zero", lambda: WellParams(A=0.0), rx("A = 0 m^2", "allowed range (0, inf]")),
    ("A inf", lambda: WellParams(A=math.inf), rx("A = inf is not finite", "allowed range (0, inf]")),
    ("A string", lambda: WellParams(A="0.652"), rx("A = '0.652' is not a real number", "allowed range (0, inf]")),
    ("rho_w negative", lambda: WellParams(rho_w=-1000.0), rx("rho_w = -1000 kg/m^3", "allowed range (0, inf]")),
    ("h_r at d", lambda: WellParams(h_r=9220.0), rx("h_r = 9220 m", "allowed range (0, 9220)")),
    ("h_r beyond d", lambda: WellParams(d=2000.0), rx("h_r = 2150 m", "allowed range (0, 2000)")),
    ("p0 negative", lambda: WellParams(p0=-1.0), rx("p0 = -1 Pa", "allowed range [0, inf]")),
    ("from_edge q_max", lambda: WellParams.from_edge(q_max_lpm=-5.0), rx("q_max_lpm = -5 l/min", "allowed range (0, inf]")),
    ("from_edge unknown", lambda: WellParams.from_edge(depth=9000.0),
     rx("unknown well parameter name(s) ['depth']", "known names are [", "'d'", "'q_max_lpm'")),
    ("with_ unknown", lambda: WellParams().with_(hr=1.0), rx("unknown well parameter name(s) ['hr']", "known names")),
    # --- mud state -----------------------------------------------------------
    ("rho_a zero", lambda: MudState(h=2000.0, rho_a=0.0, F_a=3e7), rx("rho_a = 0 kg/m^3", "allowed range (0, inf]")),
    ("rho_a nan", lambda: MudState(h=2000.0, rho_a=float("nan"), F_a=3e7), rx("rho_a = nan is not finite", "(0, inf]")),
    ("h negative", lambda: MudState(h=-3.0, rho_a=1850.0, F_a=3e7), rx("h = -3 m", "allowed range (0, inf]")),
    ("F_a negative", lambda: MudState(h=2000.0, rho_a=1850.0, F_a=-1.0), rx("F_a = -1 Pa/(m^3/s)", "allowed range [0, inf]")),
    ("h at h_r", lambda: MudState(h=2150.0, rho_a=1850.0, F_a=3e7).check_against(WellParams()),
     rx("h = 2150 m", "allowed range (0, 2150)")),
    ("h beyond h_r", lambda: MudState(h=2500.0, rho_a=1850.0, F_a=3e7).check_against(WellParams()),
     rx("h = 2500 m", "allowed range (0, 2150)")),
    # --- flows -------------------------------------------------------------
    ("q_in above pump limit", lambda: FlowProfile([(0, 1000, 1000, 0), (10, 2500, 1000, 0)], QMAX, "ors"),
     rx("q_in = 2500 l/min exceeds the pump limit", "allowed range [0, 2000] l/min")),
    ("q_out negative", lambda: FlowProfile([(0, 1000, -5, 0)], QMAX, "ors"),
     rx("q_out = -5 l/min is negative", "allowed range [0, 2000] l/min")),
    ("flow_scale pushes above limit", lambda: _short(flow_scale=2.0),
     rx("q_in = 3000 l/min exceeds the pump limit", "allowed range [0, 2000] l/min")),
    ("flow_scale zero", lambda: make_profile("nominal", "agr", QMAX, 0.0), rx("flow_scale = 0", "allowed range (0, inf]")),
    ("q_fill in AGR model", lambda: SimplifiedModel("agr", WellParams(), Linear()).dhdt(0.01, 0.01, 0.002),
     rx("q_fill = 0.002", "allowed value 0")),
    ("q_fill in AGR plant", lambda: DesignPlant("agr", WellParams(), MudState(2130.0, 1840.0, 4e7),
                                                np.random.default_rng(0)).reset(0.01, 0.01, 0.002),
     rx("q_fill = 0.002", "allowed value 0")),
    # --- unknown names / choices -------------------------------------------
    ("study unknown name", lambda: StudyConfig.from_params(bogus=1), rx("unknown study parameter name(s) ['bogus']", "known names are [")),
    ("run_study unknown name", lambda: run_study(h_est=2100.0), rx("unknown study parameter name(s) ['h_est']", "'h_est_m'")),
    ("unknown system", lambda: _short(system="mpd"), rx("system = 'mpd' is not allowed; choose one of ['agr', 'ors']")),
    ("unknown plant", lambda: _short(plant="wemod"), rx("plant = 'wemod' is not allowed; choose one of ['design', 'wellsim']")),
    ("unknown friction", lambda: _short(friction="cubic"), rx("friction = 'cubic' is not allowed; choose one of [", "'piecewise'")),
    ("unknown flow_profile", lambda: _short(flow_profile="trip"), rx("flow_profile = 'trip' is not allowed; choose one of [", "'nominal'")),
    ("unknown fusion", lambda: _short(fusion="smooth"), rx("fusion = 'smooth' is not allowed; choose one of ['drop', 'fresh', 'pseudo', 'rollback']")),
    # --- friction breakpoints ------------------------------------------------
    ("breakpoints non-increasing", lambda: PiecewiseLinear([0.0, 0.01, 0.005]),
     rx("breakpoints = [", "0.01", "0.005", "must be strictly increasing")),
    ("breakpoints repeated", lambda: _short(friction="piecewise", pwl_breakpoints_lpm=[0, 500, 500, 1000]),
     rx("breakpoints = [", "must be strictly increasing")),
    ("breakpoints negative", lambda: PiecewiseLinear([-0.001, 0.01]), rx("breakpoints[0] = -0.001 m^3/s", "allowed range [0, inf]")),
    ("breakpoints too few", lambda: PiecewiseLinear([0.01]), rx("breakpoints = [0.01] must hold at least two flows")),
    ("piecewise without breakpoints", lambda: _short(friction="piecewise"), rx("pwl_breakpoints_lpm = None", "friction = 'piecewise' needs at least two breakpoints")),
    # --- sensors -------------------------------------------------------------
    ("outage t1 == t0", lambda: SensorConfig(bhp_outages=((100.0, 100.0),)),
     rx("bhp_outages[0][1] = 100 s", "allowed range (100, inf]")),
    ("outage t1 < t0 in study", lambda: _short(pout_outages_s=[(0, 1), (300.0, 200.0)]),
     rx("pout_outages_s[1][1] = 200 s", "allowed range (300, inf]")),
    ("outage t0 negative", lambda: SensorConfig(pout_outages=((-5.0, 10.0),)), rx("pout_outages[0][0] = -5 s", "allowed range [0, inf]")),
    ("outage not a pair", lambda: SensorConfig(pout_outages=((1.0, 2.0, 3.0),)), rx("pout_outages[0] = (1.0, 2.0, 3.0) must be a pair")),
    ("bhp interval not multiple", lambda: _short(bhp_interval_s=45.5), rx("bhp_interval_s = 45.5 s", "whole multiple", "dt = 1 s")),
    ("bhp delay not multiple", lambda: Telemetry(SensorConfig(bhp_delay_s=2.5), 1.0, np.random.default_rng(0)),
     rx("bhp_delay_s = 2.5 s", "whole multiple (>= 0)", "dt = 1 s")),
    ("sigma_bhp negative", lambda: SensorConfig(sigma_bhp=-1.0), rx("sigma_bhp = -1 Pa", "allowed range (0, inf]")),
    ("sigma_pout_bar negative", lambda: _short(sigma_pout_bar=-0.05), rx("sigma_pout_bar = -0.05 bar", "allowed range (0, inf]")),
    ("bhp_min_flow negative", lambda: _short(bhp_min_flow_lpm=-400.0), rx("bhp_min_flow_lpm = -400 l/min", "allowed range [0, inf]")),
    ("bhp_delay too long", lambda: _short(bhp_delay_s=7200.0), rx("bhp_delay_s = 7200 s", "allowed range [0, 3600]")),
    # --- study ---------------------------------------------------------------
    ("seed non-integer", lambda: StudyConfig(seed=1.5), rx("seed = 1.5 is not an integer", "allowed range [0, inf]")),
    ("seed negative", lambda: StudyConfig(seed=-1), rx("seed = -1 is out of range", "allowed range [0, inf]")),
    ("seed bool", lambda: StudyConfig(seed=True), rx("seed = True is not an integer", "[0, inf]")),
    ("t_end_s zero", lambda: StudyConfig(t_end_s=0.0), rx("t_end_s = 0 s", "allowed range (0, 1e+06]")),
    ("t_end_s negative", lambda: StudyConfig(t_end_s=-10.0), rx("t_end_s = -10 s", "allowed range (0, 1e+06]")),
    ("dt_s zero", lambda: StudyConfig(dt_s=0.0), rx("dt_s = 0 s", "allowed range (0, 60]")),
    ("scaled not bool", lambda: StudyConfig(scaled="yes"), rx("scaled = 'yes' must be True or False")),
    ("h_std_m zero", lambda: StudyConfig(h_std_m=0.0), rx("h_std_m = 0", "allowed range (0, inf]")),
    ("q_max_lpm zero", lambda: StudyConfig(q_max_lpm=0.0), rx("q_max_lpm = 0 l/min", "allowed range (0, inf]")),
    ("plant sigma_q negative", lambda: StudyConfig(plant_sigma_q_lpm=-1.0), rx("plant_sigma_q_lpm = -1 l/min", "allowed range [0, inf]")),
    ("initial estimate above h_r", lambda: _short(h_est_m=2200.0), rx("h_est_m = 2200 m", "allowed range (0, 2150)")),
    ("truth density negative", lambda: _short(rho_true_kgm3=-1.0), rx("rho_true_kgm3 = -1 kg/m^3", "allowed range (0, inf]")),
    ("plant dt", lambda: DesignPlant("ors", WellParams(), MudState(2040.0, 1865.0, 1.1e8),
                                     np.random.default_rng(0)).step(0.0, 0.01, 0.01), rx("dt = 0 s", "allowed range (0, inf]")),
]


@pytest.mark.parametrize("make, pattern", [c[1:] for c in CASES], ids=[c[0] for c in CASES])
def test_bad_input_refused_with_informative_message(make, pattern):
    with pytest.raises(ValueError, match=pattern):
        make()


def test_at_least_twenty_cases():
    assert len(CASES) >= 20


def test_q_fill_in_agr_profile_refused():
    """The AGR profile check names q_fill and the allowed value 0.

    Its message does not show the offending value (questionable, see report); only the
    parts that are there are asserted.
    """
    with pytest.raises(ValueError, match=r"q_fill = 300 l/min in an AGR profile; allowed value 0"):
        FlowProfile([(0, 1000, 1000, 0), (10, 1000, 1000, 300)], QMAX, "agr")


def test_integral_float_seed_runs_like_the_int_seed():
    """check_int accepts an integral float (2.0) as 2, so StudyConfig accepts seed=2.0;
    run_study must then either refuse it with ValueError or run exactly as seed=2.

    Regression test: StudyConfig.__post_init__ discarded check_int's converted value, and
    numpy.random.SeedSequence(2.0) then raised TypeError inside run_study.
    """
    try:
        r = run_study(seed=2.0, t_end_s=20.0)
    except ValueError:
        return
    ref = run_study(seed=2, t_end_s=20.0)
    for c in ref.table:
        np.testing.assert_array_equal(r.table[c], ref.table[c])


def test_validators_accept_good_values():
    assert check_real("x", 3, lo=0, hi=3) == 3.0 and isinstance(check_real("x", 3), float)
    assert check_real("x", np.float64(2.5), lo=0.0, lo_open=True) == 2.5
    assert check_int("n", 4.0, lo=0) == 4
    with pytest.raises(ValueError, match=rx("x = 3", "allowed range [0, 3)")):
        check_real("x", 3.0, lo=0.0, hi=3.0, hi_open=True)


# ---------------------------------------------------------------- the plant keeps the level in the riser
@pytest.mark.parametrize("system", ["agr", "ors"])
def test_plant_level_leaving_the_riser_raises(system):
    well = WellParams()
    truth = MudState(2130.0, 1840.0, 4e7)
    # over-filling: q_in - q_out = 2000 l/min raises the level 0.051 m/s: 20 m to the rig in ~390 s
    p = DesignPlant(system, well, truth, np.random.default_rng(0))
    p.reset(QMAX, 0.0)
    with pytest.raises(WellLevelError, match=r"left the riser; allowed range \(0, 2150\) m"):
        for _ in range(1000):
            p.step(1.0, QMAX, 0.0)
    assert 380.0 <= p.t <= 400.0       # 20 m / (0.0333 / 0.652 m/s) = 391 s
    # draining: a long imbalance the other way empties the riser to the pump
    p = DesignPlant(system, well, truth, np.random.default_rng(0))
    p.reset(0.0, QMAX)
    with pytest.raises(WellLevelError, match=r"mud level h = -?[0-9.]+ m"):
        for _ in range(100):
            p.step(1000.0, 0.0, QMAX)
    assert 41000.0 <= p.t <= 43000.0   # 2130 m / 0.0511 m/s = 41 672 s
    assert issubclass(WellLevelError, RuntimeError)


def test_plant_start_outside_riser_refused():
    with pytest.raises(ValueError, match=rx("h = 2150 m", "allowed range (0, 2150)")):
        DesignPlant("agr", WellParams(), MudState(2150.0, 1840.0, 4e7), np.random.default_rng(0))
