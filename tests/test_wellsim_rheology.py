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
    """API RP 13D: 0 at rest, and its own (3/2)^n or (4/3)^n yield jump at the first flow."""
    rho, D, ty, K, n = 1850.0, 0.2, 5.0, 1.0, 0.6
    for alpha in (0, 1):
        assert r.pressure_gradient(0.0, rho, D, alpha, ty, K, n) == 0.0
        jump = 4 * ((4 - alpha) / (3 - alpha)) ** n * ty / D
        assert r.pressure_gradient(1e-9, rho, D, alpha, ty, K, n) == pytest.approx(jump, rel=1e-4)
        assert r.pressure_gradient(-1e-9, rho, D, alpha, ty, K, n) == pytest.approx(-jump, rel=1e-4)
        # the exact law reaches the force balance 4 tau_y / D_h at rest
        assert r.exact_pressure_gradient_magnitude(0.0, rho, D, alpha, ty, K, n) == pytest.approx(4 * ty / D, rel=1e-12)
        assert r.exact_pressure_gradient_magnitude(1e-9, rho, D, alpha, ty, K, n) == pytest.approx(4 * ty / D, rel=1e-3)


def _slot_speed(tau_w, tau_y, K, n, D_h):
    """Narrow-slot HB mean speed by numerical quadrature of the shear rate (independent of the closed form)."""
    from scipy.integrate import quad
    H = D_h / 2
    xi = tau_y / tau_w
    # V = (2/H) int_0^{H/2} y gamma(y) dy, tau(y) = tau_w y / (H/2)
    f = lambda y: y * max(tau_w * y / (H / 2) - tau_y, 0.0) ** (1 / n) / K ** (1 / n)
    return 2 / H * quad(f, xi * H / 2, H / 2, epsabs=0, epsrel=1e-13, limit=200)[0]


def _pipe_speed(tau_w, tau_y, K, n, D):
    """HB pipe mean speed by quadrature: ``V = (1/R^2) int_0^R r^2 gamma(r) dr``."""
    from scipy.integrate import quad
    R = D / 2
    f = lambda x: x * x * max(tau_w * x / R - tau_y, 0.0) ** (1 / n) / K ** (1 / n)
    return quad(f, tau_y / tau_w * R, R, epsabs=0, epsrel=1e-13, limit=200)[0] / R ** 2


@pytest.mark.parametrize("alpha", [0, 1])
@pytest.mark.parametrize("tau_y, K, n", [(5.0, 0.9, 0.6), (1.0, 0.2, 0.75), (6.0, 0.03, 1.0), (10.0, 2.0, 0.4)])
def test_exact_laminar_law_against_quadrature(alpha, tau_y, K, n):
    """The tabulated exact wall stress against the flow integral done by quadrature, xi from 0.05 to 0.99."""
    D = 0.15
    law = r.ExactLaminar(n, alpha)
    speed = _pipe_speed if alpha == 0 else _slot_speed
    for xi in (0.05, 0.2, 0.5, 0.8, 0.95, 0.99):
        tau_w = tau_y / xi
        V = speed(tau_w, tau_y, K, n, D)
        tau_N = K * r.wall_shear_rate(V, D, r.geometry_factor(n, alpha)) ** n
        assert law.wall_stress(tau_N, tau_y) == pytest.approx(tau_w, rel=1e-6)
    # tau_y = 0: the power law, where API RP 13D is exact
    assert law.wall_stress(3.7, 0.0) == pytest.approx(3.7, rel=1e-12)


def test_exact_law_is_below_api_at_low_flow_and_meets_it_at_high_flow():
    """API's additive form overstates the laminar wall stress near rest ((3/2)^n for the slot)."""
    ty, K, n, D = 5.0, 0.9, 0.6, 0.17
    law = r.ExactLaminar(n, 1)
    for V, lo, hi in ((1e-9, 1.27, 1.5 ** 0.6), (1.0, 0.97, 1.0), (0.1, 1.0, 1.02)):
        tN = K * r.wall_shear_rate(V, D, r.geometry_factor(n, 1)) ** n
        ratio = (r.yield_factor(n, 1) * ty + tN) / law.wall_stress(tN, ty)
        assert lo < ratio < hi


@pytest.mark.parametrize("law", ["exact", "api"])
def test_segment_friction_splits_into_capacity_and_viscous(law):
    L = np.array([10.0, 35.0, 70.0])
    A = np.array([0.0116, 0.0628, 0.0436])
    Dh = np.array([0.1214, 0.1756, 0.108])
    al = np.array([0.0, 1.0, 1.0])
    ty, K, n = 4.0, 0.9, 0.65
    seg = r.SegmentFriction(L, A, Dh, al, ty, K, n, 1.6e-5, law=law)
    c = np.ones(3) if law == "exact" else r.yield_factor(n, al)
    assert np.allclose(seg.capacity, 4 * L * c * ty / Dh, rtol=1e-14)
    rho = np.array([1800.0, 1850.0, 1900.0])
    for q in (-0.03, 1e-3, 0.0167, 0.033):          # above q_eps: the whole API/exact gradient
        grad = (r.pressure_gradient_magnitude if law == "api" else r.exact_pressure_gradient_magnitude)(
            q / A, rho, Dh, al, ty, K, n) if law == "api" else np.array(
            [r.exact_pressure_gradient_magnitude(q / A[i], rho[i], Dh[i], al[i], ty, K, n) for i in range(3)])
        assert np.allclose(seg.loss(np.full(3, q), rho), np.sign(q) * L * grad, rtol=1e-9)
    assert np.all(seg.loss(np.zeros(3), rho) == 0.0)
    # below q_eps the viscous part goes linearly to zero; it is odd in q
    v1, v2 = seg.viscous(np.full(3, 4e-6), rho), seg.viscous(np.full(3, 8e-6), rho)
    assert np.allclose(v2, 2 * v1, rtol=1e-12) and np.all(v1 > 0)
    assert np.allclose(seg.viscous(np.full(3, -8e-6), rho), -v2, rtol=1e-14)


@pytest.mark.parametrize("tau_y, K, n", [(0.0, 0.05, 1.0), (0.0, 0.8, 0.6), (3.0, 0.02, 1.0), (0.0, 5.0, 0.4)])
def test_any_mud_friction_is_finite_at_rest(tau_y, K, n):
    """Newtonian, power-law and Bingham muds: finite everywhere, exactly 0 at rest (no 0/0)."""
    seg = r.SegmentFriction(np.array([100.0, 100.0]), np.array([0.0116, 0.06]), np.array([0.1214, 0.17]),
                            np.array([0.0, 1.0]), tau_y, K, n, 1.6e-5)
    rho = np.full(2, 1500.0)
    for q in (0.0, 1e-12, 1e-6, 1e-3, 0.05):
        f = seg.loss(np.full(2, q), rho)
        assert np.all(np.isfinite(f)) and np.all(f >= 0.0)
    assert np.all(seg.loss(np.zeros(2), rho) == 0.0)
    assert r.exact_pressure_gradient_magnitude(0.0, 1500.0, 0.17, 1, tau_y, K, n) == 4 * tau_y / 0.17


def test_nozzle_loss():
    assert r.nozzle_pressure_drop(0.0167, 1850.0, 3.8e-4, 0.95) == pytest.approx(
        1850 * 0.0167 ** 2 / (2 * 0.95 ** 2 * 3.8e-4 ** 2))
    assert r.nozzle_pressure_drop(-0.01, 1000.0, 3e-4, 0.9) < 0


def test_temperature_dependent_rheology():
    """K(T) = K exp(-a_K (T - T_ref)), tau_y likewise; zero coefficients change nothing."""
    from mpdlib.plant.wellsim import WellSimulator, get_mud
    mud = get_mud("ors")
    hot = mud.with_(k_temp=0.01, tau_y_temp=0.005)
    ty, K = hot.rheology(120.0)
    assert ty == pytest.approx(5.0 * np.exp(-0.5), rel=1e-14) and K == pytest.approx(mud.K * np.exp(-1.0), rel=1e-14)
    assert mud.rheology(120.0) == (mud.tau_y, mud.K)
    base, warm = WellSimulator("ors", n_cells=40), WellSimulator("ors", mud=hot, n_cells=40)
    T = base.hyd.T_cell[base.hyd.seg_node]
    # the yield capacity of each segment follows tau_y(T) at its node
    assert np.allclose(warm.hyd.fric.capacity, base.hyd.fric.capacity * np.exp(-0.005 * (T - 20.0)), rtol=1e-12)
    q = np.array([0.0, 1000.0 / 60000])
    fb, fw = base.friction_curve(q)["friction"][1], warm.friction_curve(q)["friction"][1]
    assert 0.3 * fb < fw < 0.9 * fb                       # the hot annulus thins the mud
    same = WellSimulator("ors", mud=mud.with_(k_temp=0.0, tau_y_temp=0.0), n_cells=40)
    assert same.friction_curve(q)["friction"][1] == fb
