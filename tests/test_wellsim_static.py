"""Static equilibrium of the compressible, thermally expanded mud column against an ODE reference.

The reference and the comparison are :func:`~mpdlib.analysis.verification.static.ode_pressure`
and :func:`~mpdlib.analysis.verification.static.static_column_errors`, the functions the
well-model chapter shows; ``tests/test_verification.py`` checks the reference itself
against closed-form columns.
"""

import numpy as np
import pytest

from mpdlib.analysis.verification.static import incompressible_limit, ode_pressure, static_column_errors
from mpdlib.plant.wellsim import WellSimulator, agr_mud
from mpdlib.plant.wellsim.config import THESIS_LEVEL, WellSimConfig

TOL = 100.0  # Pa = 0.001 bar (the brief asks for ~0.01 bar; the scheme is second order)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_static_pressures_match_ode(system):
    sim = WellSimulator(system, n_cells=100)
    r = static_column_errors(sim, THESIS_LEVEL[system])
    e = r["errors"]
    assert e["p_out"] < 1.0                        # riser column is exact (closed form)
    assert e["bhp"] < TOL and e["standpipe"] < TOL
    assert e["cells"] < TOL                        # every cell centre, string and annulus
    assert e["riser"] < TOL                        # the pressure profile, riser included
    assert 1600e5 < r["bhp"] < 1700e5              # not vacuous: the column is there
    assert r["metrics"][f"static_vs_ode_max_err_{system}_bar"] == pytest.approx(max(e.values()) / 1e5, rel=1e-15)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_static_error_is_second_order_in_the_grid(system):
    """Halving the cells' size divides the error by about four (2nd-order half-cell integrals)."""
    e20, e40 = (static_column_errors(WellSimulator(system, n_cells=n), THESIS_LEVEL[system])["errors"]["bhp"]
                for n in (20, 40))
    assert 3.0 < e20 / e40 < 5.0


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
    r = incompressible_limit(system, n_cells=40, rho_a=1850.0, h=2100.0, mud=agr_mud())
    g, rho_w, p0, h, h_r, d = 9.81, 1000.0, 1e5, 2100.0, 2150.0, 9220.0
    if system == "agr":
        p_out = rho_w * g * (h_r - h) + 1850.0 * g * h + p0
        bhp = rho_w * g * (h_r - h) + p0 + 1850.0 * g * (d + h - h_r)
    else:
        p_out = 1850.0 * g * h + p0
        bhp = p0 + 1850.0 * g * (d + h - h_r)
    assert r["p_out_thesis"] == pytest.approx(p_out, rel=1e-14)
    assert r["bhp_thesis"] == pytest.approx(bhp, rel=1e-14)
    assert r["p_out"] == pytest.approx(p_out, abs=1e-3)
    assert r["bhp"] == pytest.approx(bhp, abs=0.1)
    assert r["max_err"] < 0.1
    mud = agr_mud().with_(beta=1e18, alpha=0.0, rho_ref=1850.0)
    o = WellSimulator(system, mud=mud, n_cells=40, h0=2100.0).outputs()
    assert o["rho_a"] == pytest.approx(1850.0, rel=1e-9)
    assert o["rho_riser"] == pytest.approx(1850.0, rel=1e-9)


def test_riser_column_closed_form_matches_ode_for_any_level():
    sim = WellSimulator("agr", n_cells=20, config=WellSimConfig())
    for h in (5.0, 700.0, 2149.0):
        M, p_out, dM, dp = sim.riser.state(h)
        p_top = sim.riser.top_pressure(h)
        assert p_out == pytest.approx(ode_pressure(sim, [sim.h_r], h=h)[0], abs=1e-3)
        assert p_out == pytest.approx(p_top + 9.81 * M / sim.A, rel=1e-14)
        # analytic derivatives against central differences
        e = 1e-3
        Mp, pp, _, _ = sim.riser.state(h + e)
        Mm, pm, _, _ = sim.riser.state(h - e)
        assert dM == pytest.approx((Mp - Mm) / (2 * e), rel=1e-7)
        assert dp == pytest.approx((pp - pm) / (2 * e), rel=1e-7)
        assert sim.riser.level(M, h + 3.0) == pytest.approx(h, abs=1e-9)
