"""Gain and phase margins of the sampled BHP loop (mpdlib.control.margins) against hand-derived cases.

References: closed forms for the discrete integrator under P control (derived
below), a brute-force dense-grid evaluation written out here independently of
the module, and the design models' equations (eqs 3.2-3.7 and the compressible
column) for the linearisation.
"""

import math

import numpy as np
import pytest

from mpdlib.control.margins import (Margins, bhp_loop_margins, linearise, margins, margins_of,
                                    pi_frequency_response, ss_frequency_response)
from mpdlib.control.tuning import pi_tuning_integrator
from mpdlib.studies import build
from mpdlib.studies.estimation import StudyConfig

Q = 1000.0 / 60000.0          # 1000 l/min, m^3/s


def design(system, design_model):
    """Model, well constants and operating point built as the studies build them (tables 6.2/6.3 estimate)."""
    cfg = StudyConfig(system=system, design_model=design_model)
    well = build.well(cfg)
    model = build.design_model(cfg, well)
    est = build.initial_estimate(cfg)
    theta = model.friction.from_linear(est.F_a)
    if design_model == "incompressible":
        x = np.r_[est.h, est.rho_a, theta]
    else:
        x = model.x0(est.h, model.reference_density(est.h, est.rho_a), theta, Q)
    return model, well, x


def integrator_loop(Kp, K, Ts, d=0):
    """L(w) of P control ``Kp`` on ``G(z) = K Ts/(z - 1) z^-d``, through the module's responses."""
    return lambda w: (pi_frequency_response(Kp, None, Ts, w) * ss_frequency_response([[1.0]], [K * Ts], [1.0], Ts, w)
                      * np.exp(-1j * w * Ts * d))


# Hand derivation, a = Kp K Ts, theta = w Ts:
#   L = a/(e^{j theta} - 1) = a e^{-j theta/2} / (2 j sin(theta/2))
#   |L| = a / (2 sin(theta/2)),  arg L = -90 deg - theta/2   (falls monotonically from -90 to -180 deg)
#   phase crossover: arg L = -180 deg at theta = pi (w = pi/Ts), |L| = a/2, so GM = 2/a (stable for a < 2)
#   gain crossover: sin(theta/2) = a/2, theta_gc = 2 asin(a/2), PM = 180 - 90 - theta_gc/2 = 90 deg - asin(a/2)
# With z^-d the phase is -90 deg - theta/2 - d theta: PM drops by w_gc d Ts rad (|L| and w_gc are unchanged),
# and -180 deg is reached at theta (1/2 + d) = pi/2, theta_pc = pi/(1 + 2d), GM = 2 sin(theta_pc/2)/a.
@pytest.mark.parametrize("a", [0.2, 1.0, 1.9])
def test_integrator_p_control_closed_form(a):
    Ts, K = 2.0, -1.28e4                  # K < 0 like BHP per q_out, so Kp < 0 (reverse acting)
    Kp = a / (K * Ts)
    m = margins_of(integrator_loop(Kp, K, Ts), 1e-6 * math.pi / Ts, math.pi / Ts)
    assert isinstance(m, Margins)
    assert m.gm_db == pytest.approx(20.0 * math.log10(2.0 / a), rel=1e-6)
    assert m.w_pc == pytest.approx(math.pi / Ts, rel=1e-6)
    assert m.pm_deg == pytest.approx(90.0 - math.degrees(math.asin(a / 2.0)), rel=1e-6)
    assert m.w_gc == pytest.approx(2.0 * math.asin(a / 2.0) / Ts, rel=1e-6)
    # the sampled form (linear interpolation between 4000 log-spaced points) agrees closely
    w = np.geomspace(1e-6 * math.pi / Ts, math.pi / Ts, 4000)
    ms = margins(integrator_loop(Kp, K, Ts)(w), w)
    for f in ("gm_db", "w_pc", "pm_deg", "w_gc"):
        assert getattr(ms, f) == pytest.approx(getattr(m, f), rel=1e-4)


@pytest.mark.parametrize("d", [1, 3])
def test_integrator_with_delay_loses_w_gc_d_Ts(d):
    Ts, K, a = 1.0, -1.28e4, 0.2
    Kp = a / (K * Ts)
    w_lo, w_hi = 1e-6 * math.pi / Ts, math.pi / Ts
    m0 = margins_of(integrator_loop(Kp, K, Ts), w_lo, w_hi)
    md = margins_of(integrator_loop(Kp, K, Ts, d), w_lo, w_hi)
    assert md.w_gc == pytest.approx(m0.w_gc, rel=1e-9)
    assert md.pm_deg == pytest.approx(m0.pm_deg - math.degrees(m0.w_gc * d * Ts), rel=1e-6)
    th_pc = math.pi / (1 + 2 * d)
    assert md.w_pc == pytest.approx(th_pc / Ts, rel=1e-6)
    assert md.gm_db == pytest.approx(20.0 * math.log10(2.0 * math.sin(th_pc / 2.0) / a), rel=1e-6)


def brute_force(Lfun_direct, w_lo, w_hi, n=1_000_000):
    """Independent margins: dense grid, |L| = 1 and (Im L = 0, Re L < 0) by sign change + linear interpolation."""
    w = np.geomspace(w_lo, w_hi, n)
    L = Lfun_direct(w)
    g = np.abs(L) - 1.0
    i = np.flatnonzero(g[:-1] * g[1:] <= 0)[0]
    w_gc = w[i] - g[i] * (w[i + 1] - w[i]) / (g[i + 1] - g[i])
    im = L.imag
    j = np.flatnonzero((im[:-1] * im[1:] <= 0) & (L.real[:-1] < 0))[0]
    w_pc = w[j] - im[j] * (w[j + 1] - w[j]) / (im[j + 1] - im[j])
    pm = (np.degrees(np.angle(Lfun_direct(np.array([w_gc]))[0])) + 360.0) % 360.0 - 180.0
    gm = -20.0 * math.log10(abs(Lfun_direct(np.array([w_pc]))[0]))
    return gm, w_pc, pm, w_gc


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_pi_loop_against_brute_force(system):
    """PI (SIMC for the delay) on the incompressible riser integrator with a 10-sample delay."""
    model, well, x = design(system, "incompressible")
    Ts, d = 1.0, 10
    dpdh = (x[1] - (well.rho_w if system == "agr" else 0.0)) * well.g       # eq. 3.4 / 3.7
    K = -dpdh / well.A                                                       # dBHP/dt per m^3/s of q_out
    Kp, Ti = pi_tuning_integrator(K, 20.0, Ts, theta=d * Ts)

    def L(w):        # Kp (1 + (Ts/Ti)/(z - 1)) * K Ts/(z - 1) * z^-d, written out
        z = np.exp(1j * w * Ts)
        return Kp * (1.0 + Ts / Ti / (z - 1.0)) * K * Ts / (z - 1.0) * z ** (-d)

    m = bhp_loop_margins(model, x, Q, Kp, Ti, Ts, delay_s=d * Ts)
    gm, w_pc, pm, w_gc = brute_force(L, 1e-6 * math.pi / Ts, math.pi / Ts)
    assert 0.0 < m.pm_deg < 90.0 and m.gm_db > 0.0 and m.w_gc < m.w_pc < math.pi / Ts   # an interior crossover
    assert m.gm_db == pytest.approx(gm, rel=1e-3)
    assert m.w_pc == pytest.approx(w_pc, rel=1e-3)
    assert m.pm_deg == pytest.approx(pm, rel=1e-3)
    assert m.w_gc == pytest.approx(w_gc, rel=1e-3)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_linearise_incompressible_is_analytic(system):
    model, well, x = design(system, "incompressible")
    dt = 2.0
    A, B, C = linearise(model, x, (Q, Q, 0.0), dt)
    dpdh = (x[1] - (well.rho_w if system == "agr" else 0.0)) * well.g      # (rho_a - rho_w) g  /  rho_a g
    np.testing.assert_allclose(A, [[1.0]], rtol=1e-6)
    np.testing.assert_allclose(B, [[-dt / well.A]], rtol=1e-6)
    np.testing.assert_allclose(C, [[dpdh]], rtol=1e-6)
    if system == "ors":                                       # the fill pump adds to the level
        np.testing.assert_allclose(linearise(model, x, (Q, Q, 0.0), dt, wrt="q_fill")[1], [[dt / well.A]], rtol=1e-6)


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_linearise_compressible_integrates_at_dpdh_over_A(system):
    """States [h, q_bit]; a q_out step leaves q_bit alone, so BHP ramps at -(dp/dh)/A_r per m^3/s.

    For the compressible column (alpha = 0, rho = rho_a (1 + (p - p0)/beta)) a level change adds mud of
    density rho_top at the top and a pressure change at the top grows with depth as rho: so
    dp_bhp/dh = g (rho_top - rho_w) rho_bit/rho_top.
    """
    model, well, x = design(system, "compressible")
    assert model.alpha == 0.0
    Ts, N, dq = 1.0, 600, 1e-4
    A, B, C = linearise(model, x, (Q, Q, 0.0), Ts)
    assert A.shape == (2, 2) and B.shape == (2, 1) and C.shape == (1, 2)
    rho_w = well.rho_w if system == "agr" else 0.0
    p_top = well.p0 + rho_w * well.g * (well.h_r - x[0])
    rho_top = x[1] * (1.0 + (p_top - well.p0) / model.beta)
    rho_bit = x[1] * (1.0 + (model.hydrostatic_bhp(x) - well.p0) / model.beta)
    rate = -well.g * (rho_top - rho_w) * rho_bit / rho_top / well.A

    xl = np.zeros(2)                      # linear model, deviation from the steady point
    for _ in range(N):
        xl = A @ xl + B[:, 0] * dq
    assert (C @ xl)[0] / (N * Ts * dq) == pytest.approx(rate, rel=1e-6)   # 8 % above (rho_a - rho_w) g / A_r
    xa, xb = x.copy(), x.copy()           # the nonlinear step itself, for comparison
    for _ in range(N):
        xa, xb = model.fd(xa, (Q, Q, 0.0), Ts), model.fd(xb, (Q, Q + dq, 0.0), Ts)
    assert (model.bhp(xb, Q) - model.bhp(xa, Q)) / (N * Ts * dq) == pytest.approx(rate, rel=1e-5)
    # q_bit is not moved by q_out, so under P control the loop is the integrator above: GM = 2/(Kp rate Ts)
    a = 0.5
    m = bhp_loop_margins(model, x, Q, a / (rate * Ts), None, Ts)
    assert m.gm_db == pytest.approx(20.0 * math.log10(2.0 / a), rel=1e-5)


def test_bad_inputs_name_the_parameter():
    model, well, x = design("agr", "incompressible")
    Kp, Ti = pi_tuning_integrator(-8338.5 / well.A, 300.0, 1.0)
    w = np.array([0.1, 1.0])
    for Ts in (0.0, -1.0):
        with pytest.raises(ValueError, match="Ts"):
            pi_frequency_response(Kp, Ti, Ts, w)
        with pytest.raises(ValueError, match="Ts"):
            ss_frequency_response([[1.0]], [1.0], [1.0], Ts, w)
        with pytest.raises(ValueError, match="Ts"):
            bhp_loop_margins(model, x, Q, Kp, Ti, Ts)
    with pytest.raises(ValueError, match="w = .*Nyquist"):
        pi_frequency_response(Kp, Ti, 1.0, [4.0])
    with pytest.raises(ValueError, match="delay_s = 1.5 s must be a whole multiple of Ts"):
        bhp_loop_margins(model, x, Q, Kp, Ti, 1.0, delay_s=1.5)
    with pytest.raises(ValueError, match="Kp = .* must lie in \\(-inf, 0\\)"):       # direct acting on q_out
        bhp_loop_margins(model, x, Q, -Kp, Ti, 1.0)
    with pytest.raises(ValueError, match="wrt"):
        linearise(model, x, (Q, Q, 0.0), 1.0, wrt="q_fill")                          # AGR has no fill pump
    with pytest.raises(ValueError, match="states"):
        linearise(model, x, (Q, Q, 0.0), 1.0, states=[7])
    with pytest.raises(ValueError, match="n = 100"):                                 # 300-sample delay, coarse grid
        margins_of(integrator_loop(0.2 / 1.28e4, 1.28e4, 1.0, 300), 1e-3, math.pi, n=100)


def test_no_crossover():
    m = margins_of(lambda w: np.full(np.shape(w), 0.5 + 0j), 1e-3, math.pi)
    assert m.gm_db == math.inf and math.isnan(m.w_pc) and math.isnan(m.pm_deg) and math.isnan(m.w_gc)
