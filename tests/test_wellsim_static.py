"""Static equilibrium of the compressible, thermally expanded mud column against an ODE reference."""

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mpdlib.plant.wellsim import WellSimulator, agr_mud, ors_mud
from mpdlib.plant.wellsim.config import WellSimConfig

TOL = 100.0  # Pa = 0.001 bar (the brief asks for ~0.01 bar; the scheme is second order)


def ode_column(sim, z0, p0, z_eval):
    """p(z) from dp/dz = rho(p, T(z)) g through (z0, p0), by solve_ivp at tight tolerance.

    Integrated piecewise so the kink of T(z) at the seabed is a node.
    """
    mud, temp, g = sim.mud, sim.config.temperature, sim.config.g
    rhs = lambda z, p: [g * mud.density(p[0], temp(z))]
    z_eval = np.asarray(z_eval, float)
    out = np.empty_like(z_eval)
    kinks = [temp.seabed_depth]
    for i, z in enumerate(z_eval):
        lo, hi = sorted((z0, z))
        nodes = [z0] + [k for k in kinks if lo < k < hi] + [z]
        if z < z0:
            nodes = [z0] + sorted([k for k in kinks if lo < k < hi], reverse=True) + [z]
        p = p0
        for a, b in zip(nodes[:-1], nodes[1:]):
            if a != b:
                p = solve_ivp(rhs, (a, b), [p], method="DOP853", rtol=1e-13, atol=1e-6).y[0, -1]
        out[i] = p
    return out


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_static_pressures_match_ode(system):
    sim = WellSimulator(system, n_cells=100)
    o = sim.reset(0.0, 0.0)
    cfg = sim.config
    z_s = sim.h_r - sim.h
    p_top = cfg.p0 + (cfg.rho_w * cfg.g * z_s if system == "agr" else 0.0)
    ns = sim.grid.n_string
    z_ann = sim.grid.z_cell[ns:]
    ref = ode_column(sim, z_s, p_top, np.concatenate([[sim.h_r, sim.d], z_ann]))
    assert abs(o["p_out"] - ref[0]) < 1.0                  # riser column is exact (closed form)
    assert abs(o["bhp"] - ref[1]) < TOL
    assert np.max(np.abs(sim.p[ns:] - ref[2:])) < TOL
    # the drill string balances the annulus at the bit
    ref_s = ode_column(sim, sim.d, ref[1], np.concatenate([[0.0], sim.grid.z_cell[:ns]]))
    assert np.max(np.abs(sim.p[:ns] - ref_s[1:])) < TOL
    assert abs(o["p_standpipe"] - ref_s[0]) < TOL
    # the pressure profile agrees too, riser included
    prof = sim.pressure_profile()
    zr = prof["z_annulus"]
    mud_part = (zr >= z_s - 1e-9)
    ref_p = ode_column(sim, z_s, p_top, zr[mud_part])
    assert np.max(np.abs(prof["p_annulus"][mud_part] - ref_p)) < TOL


def test_compression_and_expansion_both_matter():
    """The in-situ density differs from the pit density by several percent, in opposite senses."""
    sim = WellSimulator("agr")
    sim.reset(0.0, 0.0)
    rho = sim.hyd.density(sim.p)
    mud = sim.mud
    assert np.max(sim.p) / mud.beta > 0.07                       # > 7 % compression at the bit
    assert mud.alpha * (np.max(sim.hyd.T_cell) - mud.T_ref) > 0.07    # > 7 % thermal expansion
    assert abs(rho[sim.grid.n_string] / mud.rho_ref - 1) < 0.02  # they nearly cancel at the bottom


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_incompressible_limit_is_thesis_model(system):
    """beta -> inf, alpha = 0: p_out and BHP at rest are eqs 3.3/3.4 (AGR) and 3.6/3.7 (ORS)."""
    mud = (agr_mud() if system == "agr" else ors_mud()).with_(beta=1e18, alpha=0.0, rho_ref=1850.0)
    sim = WellSimulator(system, mud=mud, n_cells=40, h0=2100.0)
    o = sim.reset(0.0, 0.0)
    g, rho_w, p0, h, h_r, d = 9.81, 1000.0, 1e5, 2100.0, 2150.0, 9220.0
    if system == "agr":
        p_out = rho_w * g * (h_r - h) + 1850.0 * g * h + p0
        bhp = rho_w * g * (h_r - h) + p0 + 1850.0 * g * (d + h - h_r)
    else:
        p_out = 1850.0 * g * h + p0
        bhp = p0 + 1850.0 * g * (d + h - h_r)
    assert o["p_out"] == pytest.approx(p_out, abs=1e-3)
    assert o["bhp"] == pytest.approx(bhp, abs=0.1)
    assert o["rho_a"] == pytest.approx(1850.0, rel=1e-9)
    assert o["rho_riser"] == pytest.approx(1850.0, rel=1e-9)


def test_riser_column_closed_form_matches_ode_for_any_level():
    sim = WellSimulator("agr", n_cells=20, config=WellSimConfig())
    for h in (5.0, 700.0, 2149.0):
        M, p_out, dM, dp = sim.riser.state(h)
        z_s = sim.h_r - h
        p_top = sim.riser.top_pressure(h)
        assert p_out == pytest.approx(ode_column(sim, z_s, p_top, [sim.h_r])[0], abs=1e-3)
        assert p_out == pytest.approx(p_top + 9.81 * M / sim.A, rel=1e-14)
        # analytic derivatives against central differences
        e = 1e-3
        Mp, pp, _, _ = sim.riser.state(h + e)
        Mm, pm, _, _ = sim.riser.state(h - e)
        assert dM == pytest.approx((Mp - Mm) / (2 * e), rel=1e-7)
        assert dp == pytest.approx((pp - pm) / (2 * e), rel=1e-7)
        assert sim.riser.level(M, h + 3.0) == pytest.approx(h, abs=1e-9)
