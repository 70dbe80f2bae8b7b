"""Transient verification: conservation, grid convergence, level response, zero flow, level errors."""

import numpy as np
import pytest

from mpdlib.units import lpm_to_m3s
from mpdlib.plant.wellsim import PumpSpec, WellLevelError, WellSimConfig, WellSimulator, agr_mud

Q = lpm_to_m3s(1000.0)
LPM = lpm_to_m3s(1.0)


def flow_program(system, k):
    """Commanded (q_in, q_out, q_fill) at second k: steps of every pump, a stop of the main pump."""
    q_in = Q if k < 1200 else (0.0 if k < 1800 else lpm_to_m3s(700.0))
    q_out = q_in + (60 * LPM if (k // 300) % 2 else -60 * LPM)
    q_fill = 0.0
    if system == "ors":
        q_fill = 100 * LPM if (k // 400) % 2 else 0.0
        q_out += q_fill
    return q_in, q_out, q_fill


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_mass_conservation_3000_s(system):
    sim = WellSimulator(system, n_cells=100)
    o = sim.reset(*flow_program(system, 0))
    m0 = o["mud_mass"]
    rho_pit = sim.mud.density(sim.config.p0, sim.config.temperature.t_surface)
    pumped = 0.0
    for k in range(3000):
        o = sim.step(1.0, *flow_program(system, k))
        # implicit Euler: the end-of-step applied rates are the ones integrated
        pumped += 1.0 * rho_pit * (o["q_in"] + o["q_fill"] - o["q_out"])
    err = (o["mud_mass"] - m0) - pumped
    assert abs(err) / o["mud_mass"] < 1e-9
    assert o["mass_in_total"] > 5e4           # not vacuous: tens of tonnes moved in and out
    assert abs((o["mass_in_total"] - o["mass_out_total"]) - pumped) / o["mud_mass"] < 1e-12


def _bhp_series(system, n, T=400):
    sim = WellSimulator(system, n_cells=n)
    out = [sim.reset(Q, Q)["bhp"]]
    for k in range(T):
        q_in = Q if k < 100 else lpm_to_m3s(300.0)
        out.append(sim.step(1.0, q_in, Q if k < 250 else q_in)["bhp"])
    return np.array(out)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_grid_convergence(system):
    """Doubling the volumes changes BHP by < 0.1 bar at steady flow and through a transient."""
    a, b = _bhp_series(system, 100), _bhp_series(system, 200)
    assert abs(a[0] - b[0]) < 0.1e5
    assert np.max(np.abs(a - b)) < 0.1e5
    assert np.ptp(a) > 2e5           # the transient moves BHP by several bar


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


def _dhdt(sim, q_in, q_out, t_settle=200, t_meas=100):
    sim.reset(Q, Q)
    for _ in range(t_settle):
        o = sim.step(1.0, q_in, q_out)
    h1 = o["h"]
    for _ in range(t_meas):
        o = sim.step(1.0, q_in, q_out)
    return (o["h"] - h1) / t_meas


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_level_follows_flow_imbalance_incompressible_limit(system):
    """beta -> inf, alpha = 0: dh/dt = (q_in - q_out)/A (eqs 3.2, 3.5) within 0.1 %."""
    mud = agr_mud().with_(beta=1e13, alpha=0.0)
    sim = WellSimulator(system, mud=mud, n_cells=40)
    for dq in (200 * LPM, -150 * LPM):
        rate = _dhdt(sim, Q, Q - dq)
        assert rate == pytest.approx(dq / sim.A, rel=1e-3)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_level_follows_flow_imbalance_compressible(system):
    """Real mud: the imbalance rho_pit dq fills the riser column (dM/dh per metre) and compresses
    the well below it, whose pressure rises with p_out (sum V rho_ref/beta * dp_out/dh per metre):
    dh/dt = rho_pit dq / (dM/dh + C_well dp_out/dh) within 0.1 %. That is (q_in - q_out)/A to
    within the compressibility of riser and well (< 3 %: 1.2 % AGR, 2.8 % ORS)."""
    sim = WellSimulator(system, n_cells=40)
    dq = 200 * LPM
    rate = _dhdt(sim, Q, Q - dq)
    _, _, dMdh, dpdh = sim.riser.state(sim.h - 0.5 * rate * 100)
    assert rate == pytest.approx(sim.rho_pit * dq / (dMdh + sim.hyd.cap.sum() * dpdh), rel=1e-3)
    assert rate == pytest.approx(dq / sim.A, rel=0.03)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_zero_flow_zero_friction(system):
    sim = WellSimulator(system, n_cells=60)
    o = sim.reset(0.0, 0.0)
    c = sim.friction_curve([0.0, LPM * 5, LPM * 80, Q])
    assert c["friction"][0] == 0.0
    assert o["bhp"] == pytest.approx(c["bhp_static"][0], abs=1e-6)
    # the yield-stress jump: 5 l/min already gives a large part of the friction at 1000 l/min
    assert 0.2 < c["friction"][1] / c["friction"][3] < 0.8
    assert np.all(np.diff(c["friction"]) > 0)
    # static: nothing moves
    for _ in range(10):
        o2 = sim.step(1.0, 0.0, 0.0)
    assert abs(o2["bhp"] - o["bhp"]) < 1e-3 and o2["h"] == pytest.approx(o["h"], abs=1e-12)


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
    out = {}
    for n in (1, 8):
        sim = WellSimulator("agr", n_cells=40, config=WellSimConfig(substeps=n))
        sim.reset(Q, Q)
        out[n] = np.array([sim.step(1.0, 0.3 * Q if k > 5 else Q, Q)["bhp"] for k in range(150)])
    assert np.max(np.abs(out[1] - out[8])) < 0.2e5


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
    assert 15e5 < ps[-1] - o["bhp"] < 25e5
