"""Verification of the API RP 13D Herschel–Bulkley friction against analytic limits.

The exact references (Rabinowitsch–Mooney, concentric annulus, Blasius, Colebrook)
are those of :mod:`mpdlib.analysis.verification.rheology`, which the well-model
chapter shows; the closed form is checked against quadrature here.
"""

import numpy as np
import pytest
from scipy.integrate import quad
from scipy.optimize import brentq

from mpdlib.analysis.verification.rheology import (api_wall_stress, blasius_fanning, colebrook_fanning,
                                                    concentric_annulus_flow, hb_exact_shear_rate,
                                                    hb_exact_wall_stress)
from mpdlib.plant.wellsim import rheology as r


def test_closed_form_matches_quadrature():
    tau_w, tau_y, K, n = 12.0, 4.0, 0.7, 0.6
    f = lambda t: t * t * ((t - tau_y) / K) ** (1.0 / n)
    assert hb_exact_shear_rate(tau_w, tau_y, K, n) == pytest.approx(
        4.0 / tau_w ** 3 * quad(f, tau_y, tau_w)[0], rel=1e-10)


def test_hagen_poiseuille_newtonian_pipe():
    mu, D, rho = 0.05, 0.1, 1000.0
    A = np.pi * D ** 2 / 4
    q = np.linspace(1e-5, 3.5e-3, 40)          # Re up to ~ 900
    V = q / A
    assert np.max(rho * V * D / mu) < 1000.0
    dpdl = r.pressure_gradient(V, rho, D, 0, 0.0, mu, 1.0)
    hp = 128.0 * mu * q / (np.pi * D ** 4)
    assert np.max(np.abs(dpdl / hp - 1.0)) < 1e-2
    # and in the creeping limit the blend is exactly laminar
    assert r.pressure_gradient(1e-4, rho, D, 0, 0.0, mu, 1.0) == pytest.approx(32 * mu * 1e-4 / D ** 2, rel=1e-12)


def test_generalised_reynolds_is_newtonian_reynolds():
    mu, D, rho, V = 0.01, 0.2, 1200.0, 1.3
    tau_w = r.wall_shear_stress(r.wall_shear_rate(V, D, r.geometry_factor(1.0, 0)), 0.0, mu, 1.0, 0)
    assert r.generalised_reynolds(rho, V, tau_w) == pytest.approx(rho * V * D / mu, rel=1e-12)


def test_power_law_pipe_is_exact():
    """tau_y = 0: the API wall stress equals the exact power-law (Rabinowitsch–Mooney) value."""
    K, n, D = 0.8, 0.6, 0.12
    for V in (1e-3, 0.05, 0.7, 2.0):
        assert api_wall_stress(V, D, 0.0, K, n) == pytest.approx(hb_exact_wall_stress(V, D, 0.0, K, n), rel=1e-9)
        # and the exact law itself: tau_w = K ((3n + 1)/(4n) 8V/D)^n for a power-law fluid
        assert hb_exact_wall_stress(V, D, 0.0, K, n) == pytest.approx(K * ((3 * n + 1) / (4 * n) * 8 * V / D) ** n,
                                                                      rel=1e-9)


def test_bingham_pipe_matches_buckingham_reiner_to_its_known_order():
    """Bingham (n = 1): API tau_w = (4/3) tau_y + mu 8V/D is Buckingham–Reiner without its quartic term.

    Exact: 8V/D = (tau_w/mu)(1 - 4/3 xi + xi^4/3), xi = tau_y/tau_w. Then
    tau_api/tau_exact - 1 = xi^4/3 exactly, so the method tends to the exact law
    as xi -> 0 (error below 1e-3 for xi < 0.23).
    """
    tau_y, mu, D = 6.0, 0.03, 0.1
    for V in np.geomspace(1e-3, 5.0, 12):
        g = 8 * V / D
        tau_exact = brentq(lambda t: t / mu * (1 - 4 * tau_y / (3 * t) + (tau_y / t) ** 4 / 3) - g,
                           tau_y * (1 + 1e-12), 1e5, xtol=1e-15, rtol=1e-15)
        xi = tau_y / tau_exact
        tau_api = r.wall_shear_stress(r.wall_shear_rate(V, D, r.geometry_factor(1.0, 0)), tau_y, mu, 1.0, 0)
        assert tau_api / tau_exact - 1.0 == pytest.approx(xi ** 4 / 3.0, rel=1e-8, abs=1e-13)
    # with the exact numerical HB integral too (n = 1 is Buckingham–Reiner)
    V = 0.5
    tau_exact = hb_exact_wall_stress(V, D, tau_y, mu, 1.0)
    tau_api = api_wall_stress(V, D, tau_y, mu, 1.0)
    assert tau_api / tau_exact - 1 == pytest.approx((tau_y / tau_exact) ** 4 / 3, rel=1e-6)


def test_herschel_bulkley_pipe_within_method_accuracy():
    """n < 1 with yield stress: API within 2.5 % of the exact HB law for tau_y/tau_w <= 0.55,
    and converging to it as the yield stress vanishes."""
    K, n, D = 0.8, 0.6, 0.1
    errs = []
    for tau_y in (5.0, 1.0, 0.1, 0.0):
        for V in (0.1, 0.5, 1.0, 3.0):
            tau_exact = hb_exact_wall_stress(V, D, tau_y, K, n)
            tau_api = api_wall_stress(V, D, tau_y, K, n)
            if tau_y / tau_exact <= 0.55:
                assert abs(tau_api / tau_exact - 1) < 0.025
            errs.append((tau_y, abs(tau_api / tau_exact - 1)))
    worst = {ty: max(e for t, e in errs if t == ty) for ty in (5.0, 1.0, 0.1, 0.0)}
    assert worst[0.0] < 1e-9 < worst[0.1] < worst[1.0] < worst[5.0]


def test_newtonian_annulus_tends_to_exact_concentric_annulus():
    """alpha = 1 is the slot approximation; against the exact concentric-annulus law
    it is within 1.1 % at the well's diameter ratio 0.44 and exact as D_i/D_o -> 1."""
    mu, G = 0.05, 1.0
    prev = np.inf
    for kappa, tol in ((0.44, 0.012), (0.6, 0.005), (0.8, 1e-3), (0.9, 2e-4), (0.97, 2e-5)):
        Ro, Ri = 0.15, 0.15 * kappa
        V = concentric_annulus_flow(G, mu, Ro, Ri) / (np.pi * (Ro ** 2 - Ri ** 2))
        dpdl = r.pressure_gradient(V, 1.0, 2 * (Ro - Ri), 1, 0.0, mu, 1.0)   # rho = 1: laminar
        err = abs(dpdl / G - 1)
        assert err < tol and err < prev
        prev = err


def test_power_law_annulus_is_exact_slot_flow():
    """Power-law slot flow of gap H (D_h = 2H): tau_w = K ((2n+1)/n * 2V/H)^n."""
    K, n, H = 0.5, 0.7, 0.05
    for V in (0.01, 0.3, 1.0):
        tau_api = r.wall_shear_stress(r.wall_shear_rate(V, 2 * H, r.geometry_factor(n, 1)), 0.0, K, n, 1)
        assert tau_api == pytest.approx(K * ((2 * n + 1) / n * 2 * V / H) ** n, rel=1e-12)


@pytest.mark.parametrize("Re", np.geomspace(4e3, 1e5, 15))
def test_turbulent_newtonian_close_to_blasius(Re):
    f = r.friction_factor(Re, 1.0)
    assert abs(f / blasius_fanning(Re) - 1) < 0.02


def test_turbulent_close_to_colebrook_smooth():
    for Re in (1e4, 3e4, 1e5):
        f = colebrook_fanning(Re)
        # it solves the smooth-pipe Colebrook law, Darcy: 1/sqrt(fd) = -2 log10(2.51/(Re sqrt(fd)))
        assert 1 / np.sqrt(4 * f) == pytest.approx(-2 * np.log10(2.51 / (Re * np.sqrt(4 * f))), rel=1e-10)
        assert abs(r.friction_factor(Re, 1.0) / f - 1) < 0.05


def test_blend_is_smooth_and_monotone_through_transition():
    Re = np.geomspace(100, 1e5, 2000)
    for n in (0.5, 0.75, 1.0):
        f = r.friction_factor(Re, n)
        assert np.all(np.isfinite(f))
        assert np.allclose(r.blend_ratio(Re, n), f / (16 / Re), rtol=1e-12)
        dpdl = f * Re ** 2          # proportional to dp/dL at fixed fluid and pipe
        assert np.all(np.diff(dpdl) > 0)


def test_evaluation_form_equals_textbook_form():
    V = np.geomspace(1e-3, 5, 50)
    rho, D, ty, K, n = 1850.0, 0.1756, 3.0, 0.4, 0.7
    for alpha in (0, 1):
        G = r.geometry_factor(n, alpha)
        tau_w = r.wall_shear_stress(r.wall_shear_rate(V, D, G), ty, K, n, alpha)
        Re = r.generalised_reynolds(rho, V, tau_w)
        textbook = 2 * r.friction_factor(Re, n) * rho * V ** 2 / D
        assert np.allclose(r.pressure_gradient(V, rho, D, alpha, ty, K, n), textbook, rtol=1e-12)


def test_zero_flow_zero_friction_and_yield_jump():
    rho, D, ty, K, n = 1850.0, 0.2, 5.0, 1.0, 0.6
    for alpha in (0, 1):
        assert r.pressure_gradient(0.0, rho, D, alpha, ty, K, n) == 0.0
        jump = 4 * ((4 - alpha) / (3 - alpha)) ** n * ty / D
        assert r.pressure_gradient(1e-9, rho, D, alpha, ty, K, n) == pytest.approx(jump, rel=1e-4)
        assert r.pressure_gradient(-1e-9, rho, D, alpha, ty, K, n) == pytest.approx(-jump, rel=1e-4)
        # the regularised form: 0 at rest, the API value beyond ~10 q_eps
        A = 0.05
        assert r.regularised_pressure_gradient(0.0, A, rho, D, alpha, ty, K, n, 1e-5) == 0.0
        q = 2e-4
        assert r.regularised_pressure_gradient(q, A, rho, D, alpha, ty, K, n, 1e-5) == pytest.approx(
            r.pressure_gradient(q / A, rho, D, alpha, ty, K, n), rel=5e-3)


def test_segment_friction_equals_regularised_gradient():
    L = np.array([10.0, 35.0, 70.0])
    A = np.array([0.0116, 0.0628, 0.0436])
    Dh = np.array([0.1214, 0.1756, 0.108])
    al = np.array([0.0, 1.0, 1.0])
    seg = r.SegmentFriction(L, A, Dh, al, 4.0, 0.9, 0.65, 1.6e-5)
    for q in (-0.03, -1e-5, 0.0, 2e-6, 1e-3, 0.0167, 0.033):
        rho = np.array([1800.0, 1850.0, 1900.0])
        ref = L * r.regularised_pressure_gradient(q, A, rho, Dh, al, 4.0, 0.9, 0.65, 1.6e-5)
        assert np.allclose(seg.loss(np.full(3, q), rho), ref, rtol=1e-12, atol=0.0)


def test_nozzle_loss():
    assert r.nozzle_pressure_drop(0.0167, 1850.0, 3.8e-4, 0.95) == pytest.approx(
        1850 * 0.0167 ** 2 / (2 * 0.95 ** 2 * 3.8e-4 ** 2))
    assert r.nozzle_pressure_drop(-0.01, 1000.0, 3e-4, 0.9) < 0
