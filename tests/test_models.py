"""The simplified models of thesis chapter 3 and their Jacobians (chapter 5).

Expected numbers are computed here by hand from eqs 3.2-3.7 with the thesis
constants (table 6.1), independently of mpdlib, and checked against the rounded
figures in REFERENCE.md section 1.
"""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.model.friction import Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams

from conftest import FRICTIONS, assert_jacobian, central_fd, friction_by_name

# thesis table 6.1, typed in again
G, RHO_W, H_R, A, D, P0 = 9.81, 1000.0, 2150.0, 0.652, 9220.0, 1.0e5
Q1000 = 1000.0 / 1000.0 / 60.0          # 1000 l/min in m^3/s


def model(system, friction="linear"):
    return SimplifiedModel(system, WellParams(), friction_by_name(friction) if isinstance(friction, str) else friction)


# ---------------------------------------------------------------- thesis defaults
def test_well_defaults_are_table_6_1():
    w = WellParams()
    assert (w.g, w.rho_w, w.h_r, w.A, w.d, w.p0) == (G, RHO_W, H_R, A, D, P0)
    assert w.q_max == pytest.approx(2000.0 / 60000.0, rel=1e-15)


# ---------------------------------------------------------------- worked numbers
def test_agr_worked_numbers_reference_1():
    """AGR, h = 2120 m, rho_a = 1850 kg/m^3, no friction (eqs 3.3, 3.4)."""
    h, rho = 2120.0, 1850.0
    p_out_hand = RHO_W * G * (H_R - h) + rho * G * h + P0               # 38 869 120 Pa
    bhp_hand = RHO_W * G * (H_R - h) + P0 + rho * G * (D + h - H_R)     # 167 179 015 Pa
    m = model("agr")
    x = np.array([h, rho, 0.0])
    assert m.p_out(x) == pytest.approx(p_out_hand, rel=1e-13)
    assert m.bhp(x, Q1000) == pytest.approx(bhp_hand, rel=1e-13)
    assert m.hydrostatic_bhp(x) == pytest.approx(bhp_hand, rel=1e-13)
    # the published, rounded figures
    assert round(units.pa_to_bar(m.p_out(x)), 1) == 388.7
    assert round(units.pa_to_bar(m.bhp(x, Q1000)), 1) == 1671.8


def test_ors_worked_numbers_eqs_3_6_3_7():
    """ORS, table 6.3 initial estimate h = 2020 m, rho_a = 1880, F_a = 1.3e8."""
    h, rho, Fa = 2020.0, 1880.0, 1.3e8
    p_out_hand = rho * G * h + P0                                       # 37 354 456 Pa = 373.5 bar
    hydro_hand = P0 + rho * G * (D + h - H_R)                           # 167 745 052 Pa = 1677.5 bar
    m = model("ors")
    x = np.array([h, rho, Fa])
    assert m.p_out(x) == pytest.approx(p_out_hand, rel=1e-13)
    assert m.hydrostatic_bhp(x) == pytest.approx(hydro_hand, rel=1e-13)
    assert m.bhp(x, Q1000) == pytest.approx(hydro_hand + Fa * Q1000, rel=1e-13)
    assert round(units.pa_to_bar(m.p_out(x)), 1) == 373.5
    assert round(units.pa_to_bar(m.hydrostatic_bhp(x)), 1) == 1677.5
    assert round(units.pa_to_bar(m.bhp(x, Q1000)), 1) == 1699.1     # + 21.7 bar friction
    # no seawater term in ORS: changing rho_w must not change anything
    m2 = SimplifiedModel("ors", WellParams(rho_w=1030.0), Linear())
    assert m2.p_out(x) == m.p_out(x) and m2.bhp(x, Q1000) == m.bhp(x, Q1000)


@pytest.mark.parametrize("system, rho, expected_pa_per_m, rounded, ndig", [
    ("agr", 1850.0, (1850.0 - RHO_W) * G, 0.083, 3),     # (rho_a - rho_w) g
    ("ors", 1880.0, 1880.0 * G, 0.18, 2),                # rho_a g
])
def test_bhp_sensitivity_to_level(system, rho, expected_pa_per_m, rounded, ndig):
    m = model(system)
    h, dh = 2000.0, 1.0
    x_hi, x_lo = np.array([h + dh, rho, 3.41e7]), np.array([h - dh, rho, 3.41e7])
    slope = (m.bhp(x_hi, Q1000) - m.bhp(x_lo, Q1000)) / (2 * dh)    # exact: BHP is affine in h
    assert slope == pytest.approx(expected_pa_per_m, rel=1e-9)
    assert round(units.pa_to_bar(slope), ndig) == rounded


@pytest.mark.parametrize("system, Fa, bar", [("agr", 3.41e7, 5.7), ("ors", 1.3e8, 21.7)])
def test_linear_friction_at_1000_lpm(system, Fa, bar):
    m = model(system)
    x = np.array([2100.0, 1850.0, Fa])
    fric = m.bhp(x, Q1000) - m.hydrostatic_bhp(x)
    assert fric == pytest.approx(Fa * Q1000, rel=1e-12)
    assert round(units.pa_to_bar(fric), 1) == bar
    assert m.bhp(x, 0.0) == m.hydrostatic_bhp(x)


# ---------------------------------------------------------------- analytic limits
@pytest.mark.parametrize("system", ["agr", "ors"])
def test_bhp_minus_pout_is_mud_column_below_pump(system, rng):
    """Zero friction: BHP - p_out = rho_a g (d - h_r), whatever the level (both systems)."""
    m = model(system)
    for _ in range(20):
        h, rho = rng.uniform(10.0, 2140.0), rng.uniform(1000.0, 2200.0)
        x = np.array([h, rho, 0.0])
        assert m.bhp(x, rng.uniform(0, 0.03)) - m.p_out(x) == pytest.approx(rho * G * (D - H_R), rel=1e-12)


def test_level_rate_agr(rng):
    m = model("agr")
    for _ in range(20):
        qi, qo = rng.uniform(0, 0.033, 2)
        assert m.dhdt(qi, qo) == pytest.approx((qi - qo) / A, rel=1e-14, abs=1e-18)
        assert m.dhdt(qi, qo, 0.0) == pytest.approx((qi - qo) / A, rel=1e-14, abs=1e-18)
        np.testing.assert_allclose(m.f(np.array([2000.0, 1850.0, 3e7]), (qi, qo, 0.0)),
                                   [(qi - qo) / A, 0.0, 0.0], rtol=1e-14, atol=1e-18)


def test_level_rate_ors(rng):
    m = model("ors", "full_quadratic")
    for _ in range(20):
        qi, qo, qf = rng.uniform(0, 0.033, 3)
        assert m.dhdt(qi, qo, qf) == pytest.approx((qi + qf - qo) / A, rel=1e-14, abs=1e-18)
        np.testing.assert_allclose(m.f(np.ones(5), (qi, qo, qf)), [(qi + qf - qo) / A, 0, 0, 0, 0],
                                   rtol=1e-14, atol=1e-18)


def test_agr_refuses_fill_pump():
    with pytest.raises(ValueError, match=r"q_fill = 0\.001.*allowed value 0"):
        model("agr").dhdt(0.01, 0.01, 0.001)


def test_measure_stacks_both_outputs():
    m = model("agr")
    x = np.array([2100.0, 1860.0, 3.5e7])
    np.testing.assert_array_equal(m.measure(x, 0.012), [m.p_out(x), m.bhp(x, 0.012)])


# ---------------------------------------------------------------- Jacobians vs central FD
def random_state(rng, fr):
    theta = fr.from_linear(rng.uniform(2e7, 1.5e8)) * rng.uniform(0.5, 1.5, fr.n) + rng.uniform(0.1, 1.0, fr.n) * fr.scale
    return np.r_[rng.uniform(100.0, 2100.0), rng.uniform(1100.0, 2100.0), theta]


def steps_for(fr, x):
    """FD steps: 1e-3 m, 1e-3 kg/m^3 and 1e-4 of each parameter's 1-bar size (affine in each)."""
    return np.r_[1e-3, 1e-3, 1e-4 * np.abs(fr.scale)]


@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("friction", FRICTIONS)
def test_measurement_jacobians_against_fd(system, friction, rng):
    m = model(system, friction)
    fr = m.friction
    for _ in range(6):
        x = random_state(rng, fr)
        q = rng.uniform(0.0, 0.035)       # also beyond the last breakpoint (extrapolation)
        st = steps_for(fr, x)
        J, tol = central_fd(m.p_out, x, st)
        assert_jacobian(m.H_pout(x), J, tol)
        J, tol = central_fd(lambda xx: m.bhp(xx, q), x, st)
        assert_jacobian(m.H_bhp(x, q), J, tol)
        J, tol = central_fd(lambda xx: m.measure(xx, q), x, st)
        assert_jacobian(m.H(x, q), J, tol)
        assert m.H(x, q).shape == (2, m.n)


@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("friction", FRICTIONS)
def test_dynamics_jacobian_against_fd(system, friction, rng):
    m = model(system, friction)
    for _ in range(4):
        x = random_state(rng, m.friction)
        u = (rng.uniform(0, 0.03), rng.uniform(0, 0.03), rng.uniform(0, 0.01) if system == "ors" else 0.0)
        J, tol = central_fd(lambda xx: m.f(xx, u), x, steps_for(m.friction, x))
        assert_jacobian(m.dfdx(x, u), J, tol + 1e-15)
        assert m.dfdx(x, u).shape == (m.n, m.n)


def test_thesis_H_matrix_agr_section_5_1():
    """H of section 5.1 written out: [[(rho_a-rho_w)g, gh, 0], [(rho_a-rho_w)g, (d+h-h_r)g, q_in]]."""
    m = model("agr")
    h, rho, q = 2111.0, 1844.0, 0.0123
    expected = [[(rho - RHO_W) * G, G * h, 0.0], [(rho - RHO_W) * G, (D + h - H_R) * G, q]]
    np.testing.assert_allclose(m.H(np.array([h, rho, 4e7]), q), expected, rtol=1e-14)


def test_thesis_H_matrix_ors_section_5_2():
    m = model("ors")
    h, rho, q = 2011.0, 1877.0, 0.0211
    expected = [[rho * G, G * h, 0.0], [rho * G, (D + h - H_R) * G, q]]
    np.testing.assert_allclose(m.H(np.array([h, rho, 1e8]), q), expected, rtol=1e-14)


def test_unknown_system_refused():
    with pytest.raises(ValueError, match=r"system = 'xyz' is not allowed; choose one of \['agr', 'ors'\]"):
        SimplifiedModel("xyz", WellParams(), Linear())
