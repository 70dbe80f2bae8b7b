"""Transient verification: conservation, grid convergence, level response, zero flow, level errors.

The mass, grid, time-step, zero-flow and level-rate checks run the functions of
:mod:`mpdlib.analysis.verification.transient` that the well-model chapter shows.
"""

import numpy as np
import pytest

from mpdlib.analysis.verification.transient import (grid_difference, level_rate, level_rate_check, mass_balance,
                                                     run_flow_program, timestep_difference, zero_flow_check)
from mpdlib.units import lpm_to_m3s
from mpdlib.plant.wellsim import PumpSpec, WellLevelError, WellSimConfig, WellSimulator, agr_mud

Q = lpm_to_m3s(1000.0)
LPM = lpm_to_m3s(1.0)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_mass_conservation_3000_s(system):
    """The flow program of the chapter (steps of every pump, a stop of the main pump), 3000 s."""
    run = run_flow_program(system, 100, 3000, Q)
    mb = mass_balance(run)
    assert mb["rel_err"] < 1e-9
    assert run["m_in"] > 5e4                  # not vacuous: tens of tonnes moved in and out
    assert abs((run["m_in"] - run["m_out"]) - run["pumped"]) / run["mass"] < 1e-12


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_grid_convergence(system):
    """Doubling the volumes changes BHP by < 0.1 bar at steady flow and through a transient."""
    g = grid_difference(*(run_flow_program(system, n, 400, Q) for n in (100, 200)))
    assert g["diff_steady_bar"] < 0.1
    assert g["diff_max_bar"] < 0.1
    assert g["range_bar"] > 2.0          # the transient moves BHP by several bar


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_steady_state_is_a_fixed_point(system):
    sim = WellSimulator(system, n_cells=60)
    o0 = sim.reset(Q, Q + (lpm_to_m3s(100.0) if system == "ors" else 0.0),
                   lpm_to_m3s(100.0) if system == "ors" else 0.0)
    for _ in range(20):
        o = sim.step(1.0, o0["q_in"], o0["q_out"], o0["q_fill"])
    assert abs(o["bhp"] - o0["bhp"]) < 1.0          # Pa
    assert abs(o["h"] - o0["h"]) < 1e-9
    assert abs(o["q_bit"] * sim.hyd.density(sim.p)[sim.grid.n_string - 1] / sim.rho_pit - Q) < 1e-12


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_level_follows_flow_imbalance_incompressible_limit(system):
    """beta -> inf, alpha = 0: dh/dt = (q_in - q_out)/A (eqs 3.2, 3.5) within 0.1 %."""
    mud = agr_mud().with_(beta=1e13, alpha=0.0)
    sim = WellSimulator(system, mud=mud, n_cells=40)
    for dq in (200 * LPM, -150 * LPM):
        rate = level_rate(sim, Q, Q, Q - dq)
        assert rate == pytest.approx(dq / sim.A, rel=1e-3)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_level_follows_flow_imbalance_compressible(system):
    """Real mud: the imbalance rho_pit dq fills the riser column (dM/dh per metre) and compresses
    the well below it, whose pressure rises with p_out (sum V rho_ref/beta * dp_out/dh per metre):
    dh/dt = rho_pit dq / (dM/dh + C_well dp_out/dh) within 0.1 %. That is (q_in - q_out)/A to
    within the compressibility of riser and well (< 3 %: 1.2 % AGR, 2.8 % ORS)."""
    r = level_rate_check(system, Q, 200 * LPM, n_cells=40)
    assert r["ideal"] == pytest.approx(200 / 60000 / 0.652, rel=1e-12)     # (q_in - q_out)/A by hand
    assert abs(r["incompressible_rel_err"]) < 1e-3
    assert abs(r["compressible_vs_prediction"]) < 1e-3
    assert -0.03 < r["compressible_vs_ideal"] < -0.005     # slower than (q_in - q_out)/A, by the compression


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_zero_flow_zero_friction(system):
    z = zero_flow_check(system, 60, 1000.0)
    assert z["friction_0"] == 0.0 and z["gradient_at_rest"] == 0.0
    # the yield-stress jump: 5 l/min already gives a large part of the friction at 1000 l/min
    assert 0.2 < z["friction_5_bar"] / z["friction_ref_bar"] < 0.8
    assert z["friction_5_bar"] < z["friction_80_bar"] < z["friction_ref_bar"]
    # static: nothing moves
    assert z["bhp_drift_bar"] < 1e-8 and z["level_drift"] < 1e-12
    sim = WellSimulator(system, n_cells=60)
    o = sim.reset(0.0, 0.0)
    c = sim.friction_curve([0.0, LPM * 5, LPM * 80, Q])
    assert o["bhp"] == pytest.approx(c["bhp_static"][0], abs=1e-6)
    assert np.all(np.diff(c["friction"]) > 0)


def test_level_leaving_the_riser_raises():
    free = PumpSpec(rate_max=None)
    cfg = WellSimConfig(main_pump=free, extraction_pump=free, fill_pump=free)
    sim = WellSimulator("agr", n_cells=40, h0=2149.0, config=cfg)
    sim.reset(Q, Q)
    with pytest.raises(WellLevelError, match=r"h = .* allowed range \(0, 2150\) m"):
        for _ in range(200):
            sim.step(1.0, Q, 0.0)
    assert sim.h < 2150.0                      # state left at the last valid substep
    t, q_in = sim.t, sim.pumps["in"].q
    with pytest.raises(WellLevelError):
        sim.step(1.0, Q, 0.0)
    assert sim.t == t and sim.pumps["in"].q == q_in
    o = sim.step(1.0, Q, 2 * Q)                # and it can be steered back
    assert o["h"] < 2150.0 and o["t"] == t + 1.0
    sim = WellSimulator("ors", n_cells=40, h0=1.0)
    sim.reset(Q, Q)
    with pytest.raises(WellLevelError, match="fell to the extraction pump"):
        for _ in range(200):
            sim.step(1.0, 0.0, Q)
    assert isinstance(WellLevelError("x"), RuntimeError)


def test_pumps_saturate_and_rate_limit():
    sim = WellSimulator("ors", n_cells=40)
    o = sim.reset(Q, Q)
    assert not (o["sat_in"] or o["sat_out"] or o["sat_fill"])
    o = sim.step(1.0, lpm_to_m3s(2500.0), -1.0, lpm_to_m3s(100.0))
    assert o["sat_in"] and o["sat_out"] and not o["sat_fill"]
    rate = sim.config.main_pump.rate_max
    assert o["q_in"] == pytest.approx(Q + rate * 1.0)                  # rate limited towards 2000 l/min
    assert o["q_out"] == pytest.approx(Q - sim.config.extraction_pump.rate_max)
    for _ in range(200):
        o = sim.step(1.0, lpm_to_m3s(2500.0), Q, 0.0)
    assert o["q_in"] == pytest.approx(lpm_to_m3s(2000.0)) and o["sat_in"]
    o = sim.step(1.0, Q, Q, 0.0)
    assert not o["sat_in"]
    o = sim.reset(lpm_to_m3s(3000.0), Q)
    assert o["sat_in"] and o["q_in"] == pytest.approx(lpm_to_m3s(2000.0))


def test_bad_commands_and_agr_fill_are_refused():
    sim = WellSimulator("agr", n_cells=40)
    with pytest.raises(ValueError, match="q_in"):
        sim.step(1.0, float("nan"), Q)
    with pytest.raises(ValueError, match="q_fill"):
        sim.step(1.0, Q, Q, 0.001)
    with pytest.raises(ValueError, match="dt"):
        sim.step(0.0, Q, Q)


def test_substeps_agree_with_single_step():
    """Implicit Euler at 1 s against 8 substeps: through a 700 l/min ramp of the main pump the
    BHP agrees to 0.2 bar (first-order time error; 0.05 bar through a 500 l/min ramp at 100 volumes)."""
    r = timestep_difference(40, Q, substeps=8, T=150)
    assert r["max_diff"] < 0.2e5
    assert r["max_diff"] > 1e3                      # not vacuous: the ramp does make a time error
    assert np.ptp(r["bhp_1"]) > 1.5e5               # and moves BHP by bar


def test_pressure_profile_shape():
    sim = WellSimulator("agr", n_cells=60)
    sim.reset(Q, Q)
    prof = sim.pressure_profile()
    za, pa = prof["z_annulus"], prof["p_annulus"]
    assert za[0] == sim.d and za[-1] == 0.0 and pa[-1] == sim.config.p0
    assert np.all(np.diff(za) < 0) and np.all(np.diff(pa) < 0)
    o = sim.outputs()
    assert pa[0] == o["bhp"]
    zs, ps = prof["z_string"], prof["p_string"]
    assert zs[0] == 0.0 and zs[-1] == sim.d and ps[0] == o["p_standpipe"]
    # with flow, the string above the nozzles is above BHP by the bit loss (about 20 bar here)
    dsv = sim.hyd.crack + sim.config.string.dsv_open_loss * (Q / (1000 / 60000)) ** 2   # the open DSV
    assert 15e5 < ps[-1] - o["bhp"] - dsv < 25e5
