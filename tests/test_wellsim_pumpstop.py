"""Pump stops and connections: the string side at rest, the yield stress as static friction.

What is checked, against analytic limits where there are any:

* no pressure in the well goes below the gas pressure above a drained string (the
  vapour-pressure floor), with or without the drill-string valve, for every stop;
* mass is conserved through U-tubing and refilling;
* a Newtonian string U-tubes to the exact hydrostatic balance with the annulus;
* the DSV holds the string full and leaves BHP and p_out as they are;
* the trapped pressure does not depend on the width ``q_eps`` and stays within what
  the yield stress can hold;
* any mud a well file allows runs (tau_y = 0, n = 1, large or small K);
* the semismooth Newton Jacobian against finite differences.
"""

import numpy as np
import pytest

from mpdlib.plant.wellsim import Mud, WellSimConfig, WellSimulator
from mpdlib.plant.wellsim.stringend import P_VAPOUR, StringEnd
from mpdlib.units import lpm_to_m3s

from conftest import assert_banded_jacobian

Q = lpm_to_m3s(1000.0)


def stop_run(sim, q=Q, t_stop=20, t_restart=320, T=500):
    """Both pumps from q to zero at t_stop and back at t_restart; the outputs each second."""
    sim.reset(q, q)
    out = []
    for k in range(T):
        qc = 0.0 if t_stop <= k < t_restart else q
        out.append(sim.step(1.0, qc, qc))
        out[-1]["profile_min"] = float(np.min(sim.pressure_profile()["p_string"]))
    return out


CASES = [(s, v, g, h) for s in ("agr", "ors") for v in ("dsv", "none") for g in ("vacuum", "air")
         for h in (None, 1000.0)]


@pytest.mark.parametrize("system, valve, gas, h0", CASES)
def test_no_pressure_below_the_floor_and_mass_conserved(system, valve, gas, h0):
    sim = WellSimulator(system, config=WellSimConfig(string=StringEnd(valve=valve, top_gas=gas)), n_cells=40, h0=h0)
    floor = sim.hyd.p_gas
    assert floor >= P_VAPOUR
    m0 = sim.reset(Q, Q)["mud_mass"]
    out = stop_run(sim)
    sp = np.array([o["p_standpipe"] for o in out])
    assert np.all(sp >= floor) and np.all(np.array([o["profile_min"] for o in out]) >= floor - 1.0)
    # the physical string cells (below the drained length) are above the floor
    drained = sim.drained_length()
    full = sim.grid.z_cell[:sim.grid.n_string] > drained + 1e-6
    assert np.all(sim.p[:sim.grid.n_string][full] >= floor - 1.0)
    o = out[-1]
    assert abs(o["mud_mass"] - m0 - (o["mass_in_total"] - o["mass_out_total"])) < 1e-10 * m0
    if valve == "none" and h0 == 1000.0:           # a low riser level: the string U-tubes
        assert max(x["string_drained_m"] for x in out) > 100.0
        assert np.all(sp[20:300] == floor) if gas == "vacuum" else True


def test_newtonian_string_u_tubes_to_the_hydrostatic_balance():
    """tau_y = 0: at rest the string level settles where its column equals BHP (no capacity to hold more)."""
    mud = Mud(name="newtonian", rho_ref=1800.0, beta=2.2e9, alpha=4e-4, tau_y=0.0, K=0.05, n=1.0)
    sim = WellSimulator("agr", mud=mud, config=WellSimConfig(string=StringEnd(valve="none")), n_cells=60, h0=1500.0)
    sim.reset(Q, Q)
    for k in range(3000):
        q = Q if k < 10 else 0.0
        o = sim.step(1.0, q, q)
    ell = o["string_drained_m"]
    assert 100.0 < ell < 2000.0 and abs(o["q_bit"]) < lpm_to_m3s(0.5)
    # inside the string above the nozzles = p_gas + weight of the mud below the drained length = BHP
    assert o["p_bit_string"] == pytest.approx(o["bhp"], abs=2e4)            # 0.2 bar of 1500 bar
    # mud fell into the annulus and raised the riser level by the drained volume over the riser area
    # (plus what the well gave up as it decompressed after the stop, a few per cent)
    assert 1.0 < (o["h"] - 1500.0) / (ell * sim.hyd.A_s / sim.A) < 1.1


def test_dsv_holds_the_string_and_leaves_bhp_and_p_out_alone():
    with_dsv = WellSimulator("ors", n_cells=60)
    without = WellSimulator("ors", config=WellSimConfig(string=StringEnd(valve="none")), n_cells=60)
    assert with_dsv.outputs()["p_standpipe"] >= with_dsv.config.p0          # full at rest, at least p0
    assert with_dsv.info()["dsv_crack"] % 5e5 == 0.0
    a, b = with_dsv.reset(Q, Q), without.reset(Q, Q)
    assert a["bhp"] == pytest.approx(b["bhp"], abs=1.0) and a["p_out"] == b["p_out"]
    # circulating, the standpipe carries the valve's cracking pressure and open loss
    assert a["p_bit_string"] - b["p_bit_string"] == pytest.approx(with_dsv.info()["dsv_crack"] + 1e5, rel=2e-3)
    # after a stop the valve shuts, so no mud leaves the string
    out = stop_run(with_dsv, T=300)
    assert not out[-1]["dsv_open"] and out[-1]["q_bit"] == 0.0


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_trapped_pressure_converges_in_q_eps_and_stays_within_the_yield_capacity(system):
    trapped = []
    for q_eps in (0.25, 1.0, 4.0):
        sim = WellSimulator(system, config=WellSimConfig(q_eps=lpm_to_m3s(q_eps)), n_cells=40)
        out = stop_run(sim, t_restart=1200, T=1201)
        static = sim.friction_curve([0.0], h=sim.h)["bhp_static"][0]
        trapped.append(out[-2]["bhp"] - static)
        held = sim.friction_curve([0.0, lpm_to_m3s(1e-3)], h=sim.h)["friction"][1]   # yield capacity in the BHP
        assert 0.0 < trapped[-1] < held + 0.05e5
    assert max(trapped) - min(trapped) < 0.5e5


@pytest.mark.parametrize("tau_y, K, n", [(0.0, 0.02, 1.0), (0.0, 0.9, 0.6), (8.0, 0.05, 1.0), (2.0, 3.0, 0.5),
                                         (0.0, 0.005, 1.0)])
def test_any_mud_runs(tau_y, K, n):
    mud = Mud(name="test", rho_ref=1800.0, beta=2.0e9, alpha=5e-4, tau_y=tau_y, K=K, n=n)
    for valve in ("dsv", "none"):
        sim = WellSimulator("ors", mud=mud, config=WellSimConfig(string=StringEnd(valve=valve)), n_cells=30)
        out = stop_run(sim, q=lpm_to_m3s(800.0), t_restart=200, T=300)
        assert all(np.isfinite(o["bhp"]) and o["p_standpipe"] >= sim.hyd.p_gas for o in out)


def test_gel_raises_the_capacity_of_faces_at_rest():
    cfg = WellSimConfig(string=StringEnd(gel_ratio=3.0, gel_time=100.0))
    sim = WellSimulator("ors", config=cfg, n_cells=30)
    rest = np.full(sim.grid.n_cells, 1e6)
    Cp, Cm = sim.hyd.thresholds(rest)
    assert np.allclose(Cm[:-1][np.arange(sim.grid.n_cells - 1) != sim.grid.bit_face],
                       3.0 * sim.hyd.C[:-1][np.arange(sim.grid.n_cells - 1) != sim.grid.bit_face])
    half = sim.hyd.thresholds(np.full(sim.grid.n_cells, 100.0 * np.log(2.0)))[1]
    assert half[0] == pytest.approx(2.0 * sim.hyd.C[0], rel=1e-12)          # half way after t_g ln 2
    assert np.isinf(Cm[sim.grid.bit_face])                                # the DSV never passes reverse flow


@pytest.mark.parametrize("valve, h0", [("dsv", None), ("none", 1000.0)])
def test_semismooth_jacobian_against_finite_differences(valve, h0):
    """The banded Jacobian equals the finite-difference Jacobian of the residual (density in friction aside)."""
    sim = WellSimulator("agr", config=WellSimConfig(string=StringEnd(valve=valve)), n_cells=12, h0=h0)
    sim.reset(0.6 * Q, 0.6 * Q)
    sim.step(1.0, 0.5 * Q, 0.55 * Q)
    hyd, P = sim.hyd, sim.grid.n_cells
    x = np.concatenate([[sim.y, sim.w_t], np.ravel(np.column_stack([sim.p, sim.w])), [sim.h]])
    x[3:2 * P + 2:2] *= 1.01                     # off the solution, all faces slipping
    Cp, Cm = hyd.thresholds()
    args = (sim.m, sim.w, sim.M, 1.0, sim.rho_pit * 0.5 * Q, 0.0, sim.rho_pit * 0.55 * Q, (sim.y, sim.w_t), Cp, Cm)
    s = assert_banded_jacobian(hyd, x, args)
    assert np.all(s == 1.0)


def test_nozzle_loss_converges_with_the_grid():
    """The nozzle loss uses the density at the bit (reconstructed over the half cell): grid-independent to 1e-5 bar.

    With the last string cell's density it moved by 0.01 bar (first order) between 50 and 100 volumes.
    """
    losses = []
    for n in (25, 50, 100, 200):
        sim = WellSimulator("agr", n_cells=n)
        o = sim.reset(Q, Q)
        rho_bit = sim.hyd._c0_bit + sim.hyd.c1 * o["p_bit_string"]          # rho(p, T) at the bit
        # the bit loss is Bernoulli's at that density, plus the open valve's
        bernoulli = sim.hyd.k_noz * sim.w[sim.grid.bit_face] ** 2 / rho_bit
        valve = sim.hyd.crack + sim.config.string.dsv_open_loss * sim.rho_pit / rho_bit
        assert o["p_bit_string"] - o["bhp"] == pytest.approx(bernoulli + valve, abs=1.0)
        losses.append(o["p_bit_string"] - o["bhp"])
    assert max(losses) - min(losses) < 1.0                                    # Pa: 1e-5 bar over 25-200 volumes
