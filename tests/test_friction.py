"""The friction family of thesis chapter 4 (mpdlib.model.friction)."""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.model.friction import Q_REF, PiecewiseLinear
from mpdlib.registry import make_friction

from conftest import FRICTIONS, PWL_BREAKPOINTS, assert_jacobian, central_fd, friction_by_name


def test_q_ref_is_1000_lpm():
    assert Q_REF == pytest.approx(1000.0 / 60000.0, rel=1e-15)


@pytest.mark.parametrize("name, phi", [
    ("linear", lambda q: [q]),
    ("affine", lambda q: [q, 1.0]),
    ("quadratic", lambda q: [q * q, 1.0]),
    ("full_quadratic", lambda q: [q * q, q, 1.0]),
])
def test_closed_form_values(name, phi, rng):
    fr = make_friction(name)
    for _ in range(10):
        q = rng.uniform(0, 0.035)
        theta = rng.uniform(-1e8, 1e8, fr.n)
        assert fr.value(q, theta) == pytest.approx(float(np.dot(phi(q), theta)), rel=1e-13, abs=1e-6)


def test_piecewise_interpolates_node_values():
    b = np.array([0.0, 0.005, 0.0133, 0.0233])
    th = np.array([0.0, 2e5, 6e5, 8e5])     # node values, Pa
    fr = PiecewiseLinear(b)
    for bi, ti in zip(b, th):
        assert fr.value(bi, th) == pytest.approx(ti, rel=1e-14, abs=1e-9)
    # midpoint of the second segment
    assert fr.value(0.5 * (b[1] + b[2]), th) == pytest.approx(4e5, rel=1e-13)
    # extrapolation with the end slopes
    slope_hi = (th[3] - th[2]) / (b[3] - b[2])
    assert fr.value(0.03, th) == pytest.approx(th[3] + slope_hi * (0.03 - b[3]), rel=1e-13)
    slope_lo = (th[1] - th[0]) / (b[1] - b[0])
    b2 = PiecewiseLinear(b + 0.002)
    assert b2.value(0.0, th) == pytest.approx(th[0] - slope_lo * 0.002, rel=1e-12)
    assert fr.names == ("F0", "F1", "F2", "F3")


@pytest.mark.parametrize("friction", FRICTIONS)
def test_grad_against_fd(friction, rng):
    fr = friction_by_name(friction)
    for _ in range(8):
        q = rng.uniform(0, 0.035)
        theta = rng.uniform(0.2, 20.0, fr.n) * fr.scale
        J, tol = central_fd(lambda th: fr.value(q, th), theta, 1e-4 * fr.scale)
        assert_jacobian(fr.grad(q, theta), J, tol)
        assert fr.grad(q).shape == (fr.n,)


@pytest.mark.parametrize("friction", ["linear", "affine", "quadratic", "full_quadratic"])
def test_scale_gives_one_bar_at_q_ref(friction):
    """Each parameter at its 'scale' contributes 1 bar at 1000 l/min (unless its basis is 0 there)."""
    fr = friction_by_name(friction)
    phi = fr.basis(Q_REF)
    for i in range(fr.n):
        e = np.zeros(fr.n)
        e[i] = fr.scale[i]
        if phi[i] != 0:
            assert fr.value(Q_REF, e) == pytest.approx(units.PA_PER_BAR, rel=1e-12)
    assert np.all(np.isfinite(fr.scale)) and np.all(fr.scale > 0)


def test_piecewise_scale_is_one_bar_per_node():
    """Piecewise node values are pressures themselves: their scale is 1 bar (documented exception)."""
    fr = friction_by_name("piecewise")
    np.testing.assert_array_equal(fr.scale, np.full(fr.n, units.PA_PER_BAR))


@pytest.mark.parametrize("friction", FRICTIONS)
def test_from_linear_matches_value_and_slope_at_q_ref(friction):
    Fa = 3.41e7
    fr = friction_by_name(friction)
    th = fr.from_linear(Fa)
    assert fr.value(Q_REF, th) == pytest.approx(Fa * Q_REF, rel=1e-12)
    dq = 1e-5
    slope = (fr.value(Q_REF + dq, th) - fr.value(Q_REF - dq, th)) / (2 * dq)
    assert slope == pytest.approx(Fa, rel=1e-6)


@pytest.mark.parametrize("friction", FRICTIONS)
def test_fit_recovers_parameters(friction, rng):
    fr = friction_by_name(friction)
    theta = rng.uniform(1.0, 10.0, fr.n) * fr.scale
    q = np.linspace(0.0, 0.03, 41)
    F = [fr.value(qi, theta) for qi in q]
    np.testing.assert_allclose(fr.fit(q, F), theta, rtol=1e-7)


def test_make_friction_choices():
    with pytest.raises(ValueError, match=r"friction = 'cubic' is not allowed; choose one of \["):
        make_friction("cubic")
    with pytest.raises(ValueError, match=r"piecewise.*needs breakpoints"):
        make_friction("piecewise")
    with pytest.raises(ValueError, match=r"breakpoints are only used by friction = 'piecewise', not 'linear'"):
        make_friction("linear", PWL_BREAKPOINTS)
    assert isinstance(make_friction("piecewise", PWL_BREAKPOINTS), PiecewiseLinear)
