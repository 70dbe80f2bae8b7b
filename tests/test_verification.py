"""The check functions of mpdlib.analysis.verification, against hand-worked numbers and analytic limits.

Coarse grids and short runs: the properties on the chapter's grid are asserted by
``tests/test_wellsim_*.py`` through the same functions.
"""

import numpy as np
import pytest

from mpdlib.analysis.verification import pumpstop, rheology, static, transient
from mpdlib.plant.wellsim import WellSimConfig, WellSimulator, agr_mud, get_mud
from mpdlib.units import lpm_to_m3s

Q = lpm_to_m3s(1000.0)
LPM = lpm_to_m3s(1.0)
MUDS = {"agr": get_mud("agr"), "ors": get_mud("ors")}


# ---- rheology ------------------------------------------------------------------------------
def test_exact_laminar_laws_in_their_newtonian_and_bingham_cases():
    mu, D, V = 0.04, 0.1, 0.3
    # Newtonian: 8V/D = tau_w / mu, so tau_w = 8 mu V / D = 0.96 Pa
    assert rheology.hb_exact_shear_rate(2.0, 0.0, mu, 1.0) == pytest.approx(2.0 / mu, rel=1e-14)
    assert rheology.hb_exact_wall_stress(V, D, 0.0, mu, 1.0) == pytest.approx(0.96, rel=1e-12)
    # Bingham: Buckingham–Reiner 8V/D = tau_w/mu (1 - 4/3 xi + xi^4/3), xi = tau_y/tau_w
    tau_w, tau_y = 10.0, 4.0
    xi = tau_y / tau_w
    assert rheology.hb_exact_shear_rate(tau_w, tau_y, mu, 1.0) == pytest.approx(
        tau_w / mu * (1 - 4 / 3 * xi + xi ** 4 / 3), rel=1e-13)
    with pytest.raises(ValueError, match="V = 0"):
        rheology.hb_exact_wall_stress(0.0, D, 1.0, mu, 1.0)


def test_concentric_annulus_tends_to_slot_flow():
    """A narrow annulus of gap H and mean circumference W carries Q = G H^3 W / (12 mu)."""
    G, mu, Ro, Ri = 100.0, 0.05, 0.1, 0.099
    H, W = Ro - Ri, np.pi * (Ro + Ri)
    assert rheology.concentric_annulus_flow(G, mu, Ro, Ri) == pytest.approx(G * H ** 3 * W / (12 * mu), rel=1e-4)
    with pytest.raises(ValueError, match="r_outer"):
        rheology.concentric_annulus_flow(G, mu, 0.05, 0.1)


def test_turbulent_references():
    assert rheology.blasius_fanning(1e4) == pytest.approx(0.00791, rel=1e-12)      # 0.0791 / 10
    # smooth-pipe Colebrook at Re = 1e5: Darcy 0.01799 (Moody chart), Fanning a quarter of it
    assert rheology.colebrook_fanning(1e5) == pytest.approx(0.01799 / 4, rel=2e-3)
    with pytest.raises(ValueError, match="Re = 1000"):
        rheology.colebrook_fanning(1000.0)


def test_laminar_checks_of_the_two_muds():
    lam = rheology.laminar_checks(MUDS, WellSimConfig().geometry)
    assert [r["case"] for r in lam["rows"]][-1] == "Newtonian annulus vs exact concentric annulus"
    assert len(lam["rows"]) == 6 + 3 * len(MUDS)
    # the simulator's own (tabulated exact) laminar law agrees with the root-found exact solution
    assert all(v < 1e-6 for v in lam["exact_law"].values())
    assert lam["hagen_poiseuille"] < 1e-8          # the blend is laminar below Re ~ 900
    assert lam["creeping"] < 1e-12
    assert lam["power_law"] < 1e-9                 # the method is exact for a power law
    # Bingham: the error is exactly xi^4/3, largest at the slowest speed
    assert lam["bingham_minus_xi4_over_3"] < 1e-8
    assert lam["bingham"] == pytest.approx(np.max(lam["bingham_xi"]) ** 4 / 3, rel=1e-6)
    for s in MUDS:
        assert lam["hb"][s]["max_xi_055"] < 0.025 < lam["hb"][s]["max"] < 0.1
    assert 0.005 < lam["annulus_slot"] < 0.012     # slot approximation at D_i/D_o = 0.44
    assert lam["diameter_ratio"] == pytest.approx(0.1397 / 0.3153, rel=1e-12)
    assert set(lam["metrics"]) == {"hagen_poiseuille_max_rel_err", "power_law_max_rel_err", "bingham_max_rel_err",
                                   "bingham_err_minus_xi4_over_3", "hb_agr_pipe_max_rel_err", "hb_ors_pipe_max_rel_err",
                                   "annulus_slot_rel_err", "exact_law_agr_pipe_max_rel_err",
                                   "exact_law_ors_pipe_max_rel_err"}
    with pytest.raises(ValueError, match="muds"):
        rheology.laminar_checks({}, WellSimConfig().geometry)


def test_turbulent_checks():
    t = rheology.turbulent_checks(np.array([5e3, 2e4, 8e4]))
    assert t["f_blasius"] == pytest.approx(0.0791 * np.array([5e3, 2e4, 8e4]) ** -0.25, rel=1e-14)
    assert t["blasius_max_rel_err"] == pytest.approx(np.max(np.abs(t["f_api"] / t["f_blasius"] - 1)), rel=1e-14)
    assert t["blasius_max_rel_err"] < 0.02 and t["colebrook_max_rel_err"] < 0.05
    assert len(rheology.turbulent_checks()["Re"]) == 200


# ---- static -------------------------------------------------------------------------------
def test_ode_reference_is_the_closed_form_isothermal_column():
    """alpha_T = 0: dp/dz = g rho_ref (1 + (p - p_ref)/beta) gives p - p_ref + beta growing as
    exp(g rho_ref (z - z_s) / beta) from the mud surface, up and down."""
    mud = agr_mud().with_(alpha=0.0)
    sim = WellSimulator("agr", mud=mud, n_cells=20)
    h = 2000.0
    z_s, p_top, g = sim.h_r - h, sim.riser.top_pressure(h), 9.81
    z = np.array([0.0, 10.0, z_s, 2150.0, 5000.0, 9220.0])
    exact = mud.p_ref - mud.beta + (p_top - mud.p_ref + mud.beta) * np.exp(g * mud.rho_ref * (z - z_s) / mud.beta)
    assert np.max(np.abs(static.ode_pressure(sim, z, h=h) - exact)) < 1e-2       # Pa, on up to 1700 bar
    assert p_top == pytest.approx(1e5 + 1000.0 * g * z_s, rel=1e-14)            # seawater above the mud
    with pytest.raises(ValueError, match="z_eval"):
        static.ode_pressure(sim, [9300.0])
    with pytest.raises(ValueError, match="h = 2200"):
        static.ode_pressure(sim, [100.0], h=2200.0)


def test_static_column_errors_on_a_coarse_grid():
    sim = WellSimulator("ors", n_cells=20)
    r = static.static_column_errors(sim, 1500.0)
    assert sim.h == 1500.0 and sim.outputs()["q_in"] == 0.0       # left at rest at that level
    assert r["errors"]["p_out"] < 1.0                             # the riser column is exact
    assert 10.0 < r["errors"]["bhp"] < 1000.0                     # second order: ~ 1e2 Pa on 20 cells
    assert set(r["errors"]) == {"p_out", "bhp", "standpipe", "cells", "riser"}


def test_incompressible_limit_by_hand():
    # ORS, rho_a = 1850, h = 2100: p_out = 1850 g 2100 + p0, BHP = p0 + 1850 g (9220 + 2100 - 2150)
    r = static.incompressible_limit("ors", n_cells=20)
    assert r["p_out_thesis"] == pytest.approx(38_211_850.0, rel=1e-14)
    assert r["bhp_thesis"] == pytest.approx(166_521_745.0, rel=1e-14)
    assert r["max_err"] < 0.1
    a = static.incompressible_limit("agr", n_cells=20, rho_a=1800.0, h=1000.0)
    assert a["p_out_thesis"] == pytest.approx(1000 * 9.81 * 1150 + 1800 * 9.81 * 1000 + 1e5, rel=1e-14)
    with pytest.raises(ValueError, match="rho_a"):
        static.incompressible_limit("agr", rho_a=100.0)


# ---- transient ----------------------------------------------------------------------------
def test_transient_duration():
    assert transient.transient_duration(199.6) == 200
    with pytest.raises(ValueError, match=r"t_end_s = 199\.4: .* at least 200 s"):
        transient.transient_duration(199.4)


def test_flow_program_by_hand():
    T = 1000
    assert transient.flow_program("agr", 0, T, Q) == (Q, Q - 60 * LPM, 0.0)
    assert transient.flow_program("agr", 150, T, Q) == (Q, Q + 60 * LPM, 0.0)
    assert transient.flow_program("agr", 450, T, Q)[0] == 0.0                 # stopped over 400–600 s
    assert transient.flow_program("agr", 700, T, Q)[0] == pytest.approx(0.7 * Q)
    q_in, q_out, q_fill = transient.flow_program("ors", 150, T, Q)            # fill pump on over 133–267 s
    assert q_fill == 100 * LPM and q_out == pytest.approx(Q + 160 * LPM)


def test_mass_balance_and_grid_difference_on_coarse_grids():
    runs = [transient.run_flow_program("ors", n, 300, Q) for n in (20, 40)]
    assert runs[0]["series"].shape == (301, 5) and runs[0]["series"][0, 0] == 0.0
    mb = transient.mass_balance(runs[0])
    assert mb["rel_err"] < 1e-12 and mb["m_in"] > 5e3         # tonnes moved in (and out)
    assert mb["change"] == pytest.approx(mb["pumped"], rel=1e-9)
    g = transient.grid_difference(*runs)
    assert g["diff_max_bar"] == pytest.approx(np.max(np.abs(g["diff"])) / 1e5, rel=1e-14)
    assert g["diff_steady_bar"] <= g["diff_max_bar"] < 0.1
    assert set(g["metrics"]) == {"grid_bhp_diff_steady_ors_bar", "grid_bhp_diff_max_ors_bar"}
    with pytest.raises(ValueError, match="run_fine has 251 samples"):
        transient.grid_difference(runs[0], transient.run_flow_program("ors", 20, 250, Q))


def test_grid_difference_by_hand():
    # columns t, BHP, q_in: the pump stopped at t = 1 s
    a = {"system": "agr", "series": np.array([[0.0, 1670e5, 0.01], [1.0, 1672e5, 0.0], [2.0, 1669e5, 0.01]])}
    b = {"system": "agr", "series": np.array([[0.0, 1670.5e5, 0.01], [1.0, 1671e5, 0.0], [2.0, 1669e5, 0.01]])}
    g = transient.grid_difference(a, b)
    assert g["diff_steady_bar"] == pytest.approx(0.5) and g["diff_max_bar"] == pytest.approx(1.0)
    assert g["range_bar"] == pytest.approx(3.0) and g["bhp0_bar"] == pytest.approx(1670.0)
    assert g["diff_max_stopped_bar"] == pytest.approx(1.0) and g["diff_max_flowing_bar"] == pytest.approx(0.5)
    a["series"][2, 1], b["series"][2, 1] = 1669e5, 1667e5          # 2 bar apart, 1 s after the restart
    assert transient.grid_difference(a, b, restart_window_s=1.0)["diff_max_stopped_bar"] == pytest.approx(2.0)
    assert transient.grid_difference(a, b, restart_window_s=0.5)["diff_max_flowing_bar"] == pytest.approx(2.0)


def test_timestep_difference_is_first_order():
    """Halving the largest step (1 s -> 2 substeps against 8) about halves the time error."""
    r2 = transient.timestep_difference(20, Q, substeps=2, T=60)
    r8 = transient.timestep_difference(20, Q, substeps=8, T=60)
    e12 = np.max(np.abs(r2["bhp_1"] - r8["bhp_sub"]))       # 1 s against 1/8 s
    e22 = np.max(np.abs(r2["bhp_sub"] - r8["bhp_sub"]))     # 1/2 s against 1/8 s
    assert 1.5 < e12 / e22 < 3.0
    assert "timestep_bhp_diff_1s_vs_8sub_bar" in r8["metrics"]
    with pytest.raises(ValueError, match="substeps"):
        transient.timestep_difference(20, Q, substeps=1)


def test_zero_flow_yield_limit_by_hand():
    z = transient.zero_flow_check("agr", 20, 1000.0)
    # annulus sections (L, D_h): 3350 m x 0.1756, 3520 m x 0.1715, 200 m x 0.108; tau_y = 1 Pa, n = 0.75
    hand = 4 * 1.0 * (3350 / 0.1756 + 3520 / 0.1715 + 200 / 0.108) / 1e5       # force balance
    assert z["yield_limit_bar"] == pytest.approx(hand, rel=1e-12)
    assert z["api_limit_bar"] == pytest.approx(1.5 ** 0.75 * hand, rel=1e-12)   # API keeps (3/2)^n at rest
    # the simulator's annulus capacity is the force balance (its half-cell split differs only in rounding)
    assert z["capacity_bar"] == pytest.approx(hand, rel=1e-9)
    # the friction at 0.001 l/min is the capacity, plus the compression of the annulus by it (~3 %)
    assert z["capacity_bar"] < z["friction_0plus_bar"] < 1.04 * z["capacity_bar"]
    assert z["friction_0plus_bar"] < z["friction_5_bar"] < z["friction_ref_bar"]
    assert z["friction_0"] == 0.0 and z["bhp_drift_bar"] < 1e-8
    with pytest.raises(ValueError, match="q_ref_lpm"):
        transient.zero_flow_check("agr", 20, 0.0)


def test_level_rate_check_on_a_coarse_grid():
    r = transient.level_rate_check("ors", Q, 200 * LPM, n_cells=20, t_settle=100, t_meas=50)
    assert r["ideal"] == pytest.approx(200 / 60000 / 0.652, rel=1e-12)
    assert abs(r["incompressible_rel_err"]) < 1e-3 and abs(r["compressible_vs_prediction"]) < 1e-3
    assert r["compressible"] < r["incompressible"]          # part of the imbalance compresses the well
    with pytest.raises(ValueError, match="dq = 0"):
        transient.level_rate_check("ors", Q, 0.0, n_cells=20)


# ---- pump stop ----------------------------------------------------------------------------
def test_crossing_by_hand():
    t = np.arange(5.0)
    assert pumpstop.crossing(t, [10, 10, 8, 4, 0], 7.0, 0.5, True) == pytest.approx(2.25)
    assert pumpstop.crossing(t, [0, 0, 2, 6, 10], 3.0, 0.5, False) == pytest.approx(2.25)
    assert pumpstop.crossing(t, [10, 6, 10, 8, 4], 7.0, 1.5, True) == pytest.approx(3.25)    # only t > after
    with pytest.raises(ValueError, match="does not cross"):
        pumpstop.crossing(t, [10, 10, 8, 4, 0], 6.0, 3.0, False)


@pytest.fixture(scope="module")
def stop_run():
    return pumpstop.pump_stop_run("ors", 20, Q, 300, 30.0, 180.0)


def test_pump_stop_summary(stop_run):
    r = pumpstop.pump_stop_summary(stop_run, Q, 30.0, 180.0)
    zero = transient.zero_flow_check("ors", 20, 1000.0)
    assert len(stop_run["t"]) == 300 and np.all(np.isfinite(stop_run["bhp_static_i"]))
    assert 60.0 <= r["t_zero"] - 30.0 <= 62.0               # 1000 l/min at 1000 l/min per minute
    assert 0.0 < r["lag_down_s"] < 60.0 and 0.0 < r["lag_up_s"] < 60.0
    assert 0.0 < r["trapped_end_bar"] < r["trapped_a_bar"] < zero["friction_ref_bar"]
    assert r["decay_bar_per_100s"] > 0.0 and r["q_bit_end_lpm"] > 0.0
    assert r["standpipe_min_bar"] < stop_run["p_sp"][0] / 1e5
    # the trapped pressure is BHP minus the static BHP at the same level (computed every 10 s and
    # at the last step with the pump off, which ends at t = 180 s), read at t = 179 s
    t, i = stop_run["t"], int(np.searchsorted(stop_run["t"], 180.0))
    assert r["t_end"] == 179.0 and t[i] == 180.0 and np.isfinite(stop_run["bhp_static"][i])
    static_there = WellSimulator("ors", n_cells=20).friction_curve([0.0], h=stop_run["h"][i])["bhp_static"][0]
    assert stop_run["bhp_static"][i] == pytest.approx(static_there, rel=1e-12)
    w = (179.0 - 171.0) / (180.0 - 171.0)
    static_179 = (1 - w) * stop_run["bhp_static"][i - 9] + w * stop_run["bhp_static"][i]
    assert r["trapped_end_bar"] == pytest.approx((stop_run["bhp"][i - 1] - static_179) / 1e5, rel=1e-9)
    assert set(r["metrics"]) == {f"{k}_ors_{u}" for k, u in (
        ("pump_stop_bit_flow_lag_down", "s"), ("pump_stop_bit_flow_lag_up", "s"),
        ("trapped_pressure_after_stop", "bar"),
        ("trapped_pressure_before_restart", "bar"), ("standpipe_min", "bar"))}


def test_pump_stop_run_refuses_a_restart_before_the_stop():
    with pytest.raises(ValueError, match="t_restart"):
        pumpstop.pump_stop_run("agr", 20, Q, 300, 100.0, 50.0)


def test_connection_summary_and_trapped_sensitivity_on_a_coarse_grid():
    c = pumpstop.connection_cases("agr", 12, Q, 400, 50.0, 300.0, 1000.0)
    s = pumpstop.connection_summary(c, 300.0)
    assert set(s) == {"dsv", "none", "none_low"}
    assert s["dsv"]["dsv_crack_bar"] % 5.0 == 0.0 and s["none"]["dsv_crack_bar"] is None
    assert s["none"]["reopenings"] == 0 and s["dsv"]["reopenings"] >= 0
    assert s["none_low"]["drained_max_m"] > 100.0 and s["none_low"]["standpipe_rest_bar"] == s["none_low"]["floor_bar"]
    assert s["dsv"]["standpipe_min_bar"] >= 1.0 and s["dsv"]["drained_max_m"] == 0.0
    i = int(np.searchsorted(c["dsv"]["t"], 300.0)) - 1
    assert s["dsv"]["standpipe_rest_bar"] == pytest.approx(c["dsv"]["p_sp"][i] / 1e5, rel=1e-12)
    rows = pumpstop.trapped_sensitivity("agr", 12, Q, 400, 50.0, 300.0, variants=pumpstop.SENSITIVITY[:2],
                                        base=c["dsv"])
    assert [r["label"] for r in rows] == [v[1] for v in pumpstop.SENSITIVITY[:2]]
    assert all(0.0 < r["trapped_end_bar"] < r["held_bar"] + 0.05 for r in rows)
