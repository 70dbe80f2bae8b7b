"""Influx and loss zones of the high-fidelity well (mpdlib.plant.wellsim.zones): sign, threshold, mass, Jacobian."""

import numpy as np
import pytest

from mpdlib.plant.wellsim.config import WellSimConfig
from mpdlib.plant.wellsim.simulator import WellSimulator
from mpdlib.plant.wellsim.zones import InfluxZone, LossZone, zones_from_edge
from mpdlib.units import lpm_to_m3s

from conftest import assert_banded_jacobian

Q = lpm_to_m3s(1300.0)
PI = lpm_to_m3s(20.0) / 1e5          # 20 l/min per bar


def well(system, zones, n=30):
    return WellSimulator(system, config=WellSimConfig(zones=tuple(zones)), n_cells=n)


def run(sim, T=300, q=Q):
    o0 = sim.reset(q, q)
    out = [sim.step(1.0, q, q) for _ in range(T)]
    return o0, out


def bhp0(system, n=30):
    return WellSimulator(system, n_cells=n).reset(Q, Q)["bhp"]


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_zero_below_the_threshold_is_exactly_the_zone_free_well(system):
    b = bhp0(system)
    d = WellSimulator(system, n_cells=30).d
    free = run(well(system, ()))[1]
    shut = run(well(system, (InfluxZone(d, b - 2e5, PI), LossZone(d, b + 2e5, PI))))[1]
    assert all(o["q_influx"] == 0.0 and o["q_loss"] == 0.0 for o in shut)
    assert shut[-1]["influx_volume"] == 0.0 and shut[-1]["loss_volume"] == 0.0
    for key in ("h", "p_out", "bhp", "mud_mass"):
        assert shut[-1][key] == free[-1][key]


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_influx_raises_the_level_and_loss_lowers_it(system):
    b = bhp0(system)
    d = WellSimulator(system, n_cells=30).d
    free = run(well(system, ()))[1][-1]
    kick = run(well(system, (InfluxZone(d, b + 5e5, PI),)))[1]
    loss = run(well(system, (LossZone(d, b - 5e5, PI),)))[1]
    A = WellSimulator(system, n_cells=30).A
    assert kick[-1]["q_influx"] > 0.0 and kick[-1]["h"] > free["h"]
    assert loss[-1]["q_loss"] > 0.0 and loss[-1]["h"] < free["h"]
    # the riser takes nearly all of the volume (the rest compresses the well)
    assert A * (kick[-1]["h"] - free["h"]) == pytest.approx(kick[-1]["influx_volume"], rel=0.1)
    assert A * (free["h"] - loss[-1]["h"]) == pytest.approx(loss[-1]["loss_volume"], rel=0.1)
    # the rate law at the first step: PI times the pressure difference at the zone, which the flow itself
    # narrows within the step (the implicit step's pressure at its end): at most PI dp, and most of it
    for q in (kick[0]["q_influx"], loss[0]["q_loss"]):
        assert 0.75 * PI * 5e5 < q <= 1.05 * PI * 5e5
    # the lighter influx lightens the annulus
    assert kick[-1]["rho_a"] < free["rho_a"]


@pytest.mark.parametrize("zone", ["influx", "loss"])
def test_mass_is_conserved_counting_the_zones(zone):
    b = bhp0("ors")
    d = WellSimulator("ors", n_cells=30).d
    z = InfluxZone(d, b + 8e5, PI, t_open=20.0) if zone == "influx" else LossZone(d, b - 8e5, PI, t_open=20.0)
    sim = well("ors", (z,))
    o0 = sim.reset(Q, Q)
    q = [Q] * 100 + [0.6 * Q] * 100 + [Q] * 100
    for qk in q:
        o = sim.step(1.0, qk, qk, 0.1 * qk)
    gain = o["mass_in_total"] - o["mass_out_total"] + o["mass_influx_total"] - o["mass_loss_total"]
    assert o["mud_mass"] - o0["mud_mass"] == pytest.approx(gain, abs=1e-9 * o0["mud_mass"])
    assert (o["mass_influx_total"] if zone == "influx" else o["mass_loss_total"]) > 500.0
    if zone == "influx":      # the tracer holds all the influx (none has reached the riser)
        assert o["influx_annulus_kg"] == pytest.approx(o["mass_influx_total"], rel=1e-9)
        assert o["influx_riser_kg"] < 1e-6      # the upwind scheme's diffusion only


def test_a_zone_is_shut_before_it_opens():
    b = bhp0("agr")
    d = WellSimulator("agr", n_cells=30).d
    _, out = run(well("agr", (InfluxZone(d, b + 5e5, PI, t_open=100.0),)), T=150)
    assert all(o["q_influx"] == 0.0 for o in out[:99]) and out[100]["q_influx"] > 0.0


def test_jacobian_with_zones_and_influx_against_finite_differences():
    q = 0.5 * Q            # the nozzle loss's density slope, left out of the Jacobian, stays small
    b = WellSimulator("agr", n_cells=12).reset(q, q)["bhp"]
    sim = WellSimulator("agr", config=WellSimConfig(zones=(InfluxZone(sim_d := 9000.0, b + 5e5, PI),
                                                           LossZone(5000.0, 1.0e5, 1e-10))), n_cells=12)
    sim.reset(q, q)
    for _ in range(30):
        sim.step(1.0, q, q)
    assert sim.m_x.sum() > 0.0 and sim_d < sim.d
    hyd, P = sim.hyd, sim.grid.n_cells
    X = sim.m_x / sim.m
    Xu = hyd.upwind_fractions(X, 0.0, sim.w)
    x = np.concatenate([[sim.y, sim.w_t], np.ravel(np.column_stack([sim.p, sim.w])), [sim.h]])
    x[3:2 * P + 2:2] *= 1.01
    Cp, Cm = hyd.thresholds()
    args = (sim.m, sim.w, sim.M, 1.0, sim.rho_pit * q, 0.0, sim.rho_pit * q, (sim.y, sim.w_t), Cp, Cm, None,
            (X, Xu, sim.t + 1.0))
    assert_banded_jacobian(hyd, x, args)


@pytest.mark.parametrize("make, match", [
    (lambda: InfluxZone(-1.0, 1e7, PI), "depth"), (lambda: InfluxZone(9000.0, 1e7, -PI), "pi"),
    (lambda: InfluxZone(9000.0, 1e7, PI, rho=3000.0), "rho"), (lambda: LossZone(9000.0, -1.0, PI), "p_frac"),
    (lambda: WellSimulator("agr", config=WellSimConfig(zones=(InfluxZone(100.0, 1e7, PI),)), n_cells=12), "depth"),
    (lambda: WellSimulator("agr", config=WellSimConfig(zones=(InfluxZone(9000.0, 1.6e8, PI, rho=1900.0),)),
                           n_cells=12), "heavier"),
    (lambda: WellSimConfig(zones=("a kick",)), "InfluxZone"),
    (lambda: zones_from_edge(influx=[{"depth_m": 9000.0, "p_res": 1680.0}]), "required"),
    (lambda: zones_from_edge(loss=[{"depth_m": 9000.0, "p_frac_bar": "high", "ii_lpm_per_bar": 1.0}]), "number"),
])
def test_bad_zones_are_refused_by_name(make, match):
    with pytest.raises(ValueError, match=match):
        make()


def test_zones_from_a_well_file():
    from mpdlib.wells.load import load_well
    spec = load_well("thesis", {"influx_zones": [{"depth_m": 9000.0, "p_res_bar": 1680.0, "pi_lpm_per_bar": 10.0,
                                                  "t_open_s": 60.0}],
                                "loss_zones": [{"depth_m": 8000.0, "p_frac_bar": 1700.0, "ii_lpm_per_bar": 5.0}]})
    z = spec.wellsim_config().zones
    assert isinstance(z[0], InfluxZone) and z[0].p_res == pytest.approx(1.68e8) and z[0].t_open == 60.0
    assert z[0].pi == pytest.approx(lpm_to_m3s(10.0) / 1e5) and z[0].rho == 1030.0
    assert isinstance(z[1], LossZone) and z[1].ii == pytest.approx(lpm_to_m3s(5.0) / 1e5)
    with pytest.raises(ValueError, match="open annulus"):
        load_well("thesis", {"loss_zones": [{"depth_m": 100.0, "p_frac_bar": 10.0, "ii_lpm_per_bar": 5.0}]})
