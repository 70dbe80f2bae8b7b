"""The compressible design model (mpdlib.model.compressible) against independent references.

References used here: central finite differences for the Jacobians; the thesis
model (SimplifiedModel) as beta -> inf; scipy's solve_ivp of dp/dz = g rho(p, z)
for the compressible column; closed-form numbers typed in by hand; the exact
solution of the first-order lag; and the high-fidelity well (mpdlib.plant.wellsim)
for the default time constant.
"""

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from mpdlib import units
from mpdlib.model.compressible import (ANNULUS_INERTIA, DEFAULT_BETA, Q_BIT_NOISE, Q_BIT_STD, R_EFF, STRING_VOLUME,
                                 CompressibleModel, default_tau)
from mpdlib.estimation.ekf import AugmentedEKF
from mpdlib.model.friction import Q_REF, Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams

from conftest import FRICTIONS, PWL_BREAKPOINTS, assert_jacobian, central_fd, friction_by_name

G, RHO_W, H_R, A, D, P0 = 9.81, 1000.0, 2150.0, 0.652, 9220.0, 1.0e5
LPM = 1.0e-3 / 60.0


def cmodel(system, friction="linear", **kw):
    fr = friction_by_name(friction) if isinstance(friction, str) else friction
    return CompressibleModel(system, WellParams(), fr, **kw)


def random_state(rng, m):
    fr = m.friction
    theta = fr.from_linear(rng.uniform(2e7, 1.5e8)) * rng.uniform(0.5, 1.5, fr.n) \
        + rng.uniform(0.1, 1.0, fr.n) * fr.scale
    while True:   # keep q_bit away from the piecewise breakpoints (the FD would straddle a kink)
        q_bit = rng.uniform(50.0, 2100.0) * LPM
        if np.min(np.abs(q_bit - PWL_BREAKPOINTS)) > 1e-5:
            break
    return m.x0(rng.uniform(100.0, 2100.0), rng.uniform(1100.0, 2100.0), theta, q_bit)


def steps_for(m):
    """FD steps: 1e-3 m, 1e-3 kg/m^3, 1e-4 of each parameter's 1-bar size, 1e-7 m^3/s."""
    return np.r_[1e-3, 1e-3, 1e-4 * np.abs(m.friction.scale), 1e-7]


# ---------------------------------------------------------------- Jacobians vs central FD
MODEL_VARIANTS = [dict(), dict(alpha=7e-4), dict(beta=1.9e9, alpha=4e-4, annulus_inertia=0.0, tau=12.0)]


@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("friction", FRICTIONS)
@pytest.mark.parametrize("variant", range(len(MODEL_VARIANTS)))
def test_measurement_jacobians_against_fd(system, friction, variant, rng):
    m = cmodel(system, friction, **MODEL_VARIANTS[variant])
    for _ in range(5):
        x = random_state(rng, m)
        q = rng.uniform(0.0, 2100.0) * LPM
        st = steps_for(m)
        J, tol = central_fd(m.p_out, x, st)
        assert_jacobian(m.H_pout(x), J, tol, rtol=1e-6)
        J, tol = central_fd(lambda xx: m.bhp(xx, q), x, st)
        assert_jacobian(m.H_bhp(x, q), J, tol, rtol=1e-6)
        J, tol = central_fd(lambda xx: m.measure(xx, q), x, st)
        assert_jacobian(m.H(x, q), J, tol, rtol=1e-6)
        assert m.H(x, q).shape == (2, m.n)
        # p_out does not see friction or the bit flow
        assert np.all(m.H_pout(x)[2:] == 0.0)


@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("friction", FRICTIONS)
def test_dynamics_jacobian_against_fd(system, friction, rng):
    m = cmodel(system, friction)
    for _ in range(4):
        x = random_state(rng, m)
        u = (rng.uniform(0, 0.03), rng.uniform(0, 0.03), rng.uniform(0, 0.01) if system == "ors" else 0.0)
        J, tol = central_fd(lambda xx: m.f(xx, u), x, steps_for(m))
        assert_jacobian(m.dfdx(x, u), J, tol + 1e-15)
        J, tol = central_fd(lambda xx: m.fd(xx, u, 1.0), x, steps_for(m))
        assert_jacobian(m.Fd(x, u, 1.0), J, tol + 1e-12)


def test_state_layout_and_helpers():
    m = cmodel("agr", "full_quadratic")
    assert m.n == 6 and m.i_qbit == 5
    assert m.state_names == ("h", "rho_a", "Fa1", "Fa2", "Fa3", "q_bit")
    np.testing.assert_array_equal(m.x0(2100.0, 1800.0, [1.0, 2.0, 3.0], 0.01), [2100, 1800, 1, 2, 3, 0.01])
    np.testing.assert_array_equal(m.extend(np.ones(5), 7.0), [1, 1, 1, 1, 1, 7])
    with pytest.raises(ValueError, match=r"shape \(3,\); expected \(5,\)"):
        m.extend(np.ones(3), 1.0)
    np.testing.assert_allclose(m.extra_scale, [LPM], rtol=1e-15)


# ---------------------------------------------------------------- beta -> inf: the thesis model
@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("friction", FRICTIONS)
def test_infinite_beta_recovers_simplified_model(system, friction, rng):
    """beta = 1e18 (first correction (g rho L)^2/(2 beta) ~ 0.01 Pa): eqs 3.3-3.7 to 1e-6 bar."""
    cm = cmodel(system, friction, beta=1e18)
    sm = SimplifiedModel(system, WellParams(), cm.friction)
    for _ in range(5):
        x = random_state(rng, cm)
        q = x[cm.i_qbit]                     # steady state: q_bit = q_in
        xs = x[:-1]
        assert abs(cm.p_out(x) - sm.p_out(xs)) < 1e-6 * units.PA_PER_BAR
        assert abs(cm.hydrostatic_bhp(x) - sm.hydrostatic_bhp(xs)) < 1e-6 * units.PA_PER_BAR
        assert abs(cm.bhp(x, q) - sm.bhp(xs, q)) < 1e-6 * units.PA_PER_BAR
        np.testing.assert_allclose(cm.H_pout(x)[:-1], sm.H_pout(xs), rtol=1e-9)
        np.testing.assert_allclose(cm.H_bhp(x, q)[:-1], sm.H_bhp(xs, q), rtol=1e-9)
        assert cm.mean_density(x) == pytest.approx(x[1], rel=1e-9)


def test_first_correction_is_quadratic_over_beta():
    """ORS, no seawater: BHP - incompressible BHP = (g rho L)^2/(2 beta) + O(1/beta^2)."""
    h, rho = 2020.0, 1880.0
    Ltot = h + D - H_R
    sm = SimplifiedModel("ors", WellParams(), Linear())
    for beta in (1e12, 1e13):
        cm = cmodel("ors", beta=beta)
        d = cm.hydrostatic_bhp(cm.x0(h, rho, [0.0], 0.0)) - sm.hydrostatic_bhp(np.array([h, rho, 0.0]))
        assert d * beta == pytest.approx((G * rho * Ltot) ** 2 / 2.0, rel=1e-3)


# ---------------------------------------------------------------- the compressible column
def test_hand_worked_ors_column():
    """ORS, h = 2020 m, rho_a = 1880 kg/m^3, beta = 2 GPa, no temperature.

    With air at p0 on top, p(z) = p0 + beta (exp(g rho_a z'/beta) - 1), z' below the surface:
    x = 9.81*1880*2020/2e9 = 0.018627228 -> p_out = 377.0359 bar;
    over the whole column 2020 + 7070 m -> BHP = 1749.7177 bar (vs 1677.4505 incompressible).
    """
    m = cmodel("ors", beta=2.0e9)
    x = m.x0(2020.0, 1880.0, [0.0], 0.0)
    assert m.p_out(x) == pytest.approx(1e5 + 2e9 * math.expm1(0.018627228), rel=1e-12)
    assert units.pa_to_bar(m.p_out(x)) == pytest.approx(377.0359, abs=1e-4)
    assert units.pa_to_bar(m.hydrostatic_bhp(x)) == pytest.approx(1749.7177, abs=1e-4)
    assert units.pa_to_bar(m.bhp(x, 0.0)) == pytest.approx(1749.7177, abs=1e-4)


def column_by_ode(system, h, rho_a, beta, alpha, t_s=20.0, t_sb=4.0, grad=0.03):
    """p_out and hydrostatic BHP by solve_ivp of dp/dz = g rho(p, T(z)), depth z below the rig."""
    def T(z):
        return t_s + (t_sb - t_s) * z / H_R if z <= H_R else t_sb + grad * (z - H_R)

    def rhs(z, p):
        return [G * rho_a * (1.0 + (p[0] - P0) / beta - alpha * (T(z) - t_s))]

    p_top = P0 + (RHO_W * G * (H_R - h) if system == "agr" else 0.0)
    kw = dict(rtol=1e-12, atol=1e-6, method="DOP853")
    s1 = solve_ivp(rhs, (H_R - h, H_R), [p_top], **kw)
    s2 = solve_ivp(rhs, (H_R, D), [s1.y[0, -1]], **kw)
    return s1.y[0, -1], s2.y[0, -1]


@pytest.mark.parametrize("system, h, rho", [("agr", 2120.0, 1850.0), ("ors", 2020.0, 1880.0), ("agr", 300.0, 1400.0)])
@pytest.mark.parametrize("beta, alpha", [(2.0e9, 0.0), (2.2e9, 4e-4), (1.9e9, 7e-4), (1e8, 0.0)])
def test_column_against_solve_ivp(system, h, rho, beta, alpha):
    m = cmodel(system, beta=beta, alpha=alpha)
    x = m.x0(h, rho, [0.0], 0.0)
    p_out, bhp = column_by_ode(system, h, rho, beta, alpha)
    assert m.p_out(x) == pytest.approx(p_out, rel=1e-10)
    assert m.hydrostatic_bhp(x) == pytest.approx(bhp, rel=1e-10)


def test_reference_density_round_trip():
    for system, h, rho in (("agr", 2120.0, 1850.0), ("ors", 2020.0, 1880.0)):
        m = cmodel(system, alpha=4e-4)
        rho_ref = m.reference_density(h, rho)
        x = m.x0(h, rho_ref, [0.0], 0.0)
        assert m.mean_density(x) == pytest.approx(rho, rel=1e-12)
        sm = SimplifiedModel(system, WellParams(), Linear())
        assert m.hydrostatic_bhp(x) == pytest.approx(sm.hydrostatic_bhp(np.array([h, rho, 0.0])), rel=1e-12)


def test_effect_table_matches_docstring_numbers():
    """The numbers quoted in the module docstring (beta = 2.0 GPa, no temperature)."""
    t = CompressibleModel.effect_table(WellParams())
    bar = units.pa_to_bar
    assert round(bar(t["agr"]["dp_out"]), 2) == 3.78 and round(bar(t["agr"]["dbhp"]), 1) == 71.8
    assert round(bar(t["ors"]["dp_out"]), 2) == 3.49 and round(bar(t["ors"]["dbhp"]), 1) == 72.3
    assert round(t["agr"]["rho_a_matched"], 1) == 1776.6 and round(t["ors"]["rho_a_matched"], 1) == 1805.4
    assert round(bar(t["agr"]["dp_out_matched"]), 1) == -11.8 and round(bar(t["ors"]["dp_out_matched"]), 1) == -11.6
    th = CompressibleModel.effect_table(WellParams(), beta=1e15, alpha=4e-4)
    assert round(bar(th["agr"]["dbhp"]), 1) == -45.0
    th = CompressibleModel.effect_table(WellParams(), beta=1e15, alpha=7e-4)
    assert round(bar(th["ors"]["dbhp"]), 1) == -80.0
    assert round(bar(CompressibleModel.effect_table(WellParams(), 2.2e9, 4e-4)["agr"]["dbhp"]), 1) == 19.4
    assert round(bar(CompressibleModel.effect_table(WellParams(), 1.9e9, 7e-4)["ors"]["dbhp"]), 1) == -5.4


# ---------------------------------------------------------------- the lag
def test_steady_state_bit_flow_equals_pump_flow():
    m = cmodel("ors", "quadratic")
    u = (1200.0 * LPM, 1100.0 * LPM, 50.0 * LPM)
    x = m.x0(2000.0, 1800.0, [1e8, 1e5], 400.0 * LPM)
    for _ in range(100):
        x = m.fd(x, u, 0.5 * m.tau)           # 50 tau
    assert x[m.i_qbit] == pytest.approx(u[0], rel=1e-8)
    assert m.f(x, u)[m.i_qbit] == pytest.approx(0.0, abs=1e-12)
    assert m.f(x, u)[0] == pytest.approx((u[0] + u[2] - u[1]) / A, rel=1e-7)    # eq. 3.5 again
    # at q_bit = q_in there is no acceleration term: friction at q_in as in eq. 3.7
    xs = x.copy()
    xs[m.i_qbit] = u[0]
    assert m.bhp(xs, u[0]) - m.hydrostatic_bhp(xs) == pytest.approx(m.friction.value(u[0], xs[2:4]), rel=1e-12)


@pytest.mark.parametrize("tau", [0.4, 3.0, 28.0])
def test_lag_step_response_is_exponential(tau):
    """q_in steps 500 -> 1000 l/min: q_bit - q1 = (q0 - q1) e^{-t/tau}; the level integrates q_bit."""
    m = cmodel("agr", tau=tau)
    q0, q1, q_out = 500.0 * LPM, 1000.0 * LPM, 900.0 * LPM
    u = (q1, q_out, 0.0)
    x = m.x0(2000.0, 1800.0, [4e7], q0)
    x_fine = x.copy()
    n_fine = 2000
    for k in range(1, 61):
        x = m.fd(x, u, 1.0)
        for _ in range(n_fine):                       # forward Euler with tiny steps on f (independent of fd)
            x_fine = x_fine + (1.0 / n_fine) * m.f(x_fine, u)
        t = float(k)
        q_exact = q1 + (q0 - q1) * math.exp(-t / tau)
        h_exact = 2000.0 + ((q1 - q_out) * t + (q0 - q1) * tau * (1.0 - math.exp(-t / tau))) / A
        assert x[m.i_qbit] == pytest.approx(q_exact, rel=1e-12)
        assert x[0] == pytest.approx(h_exact, rel=1e-13)
        assert x_fine[m.i_qbit] == pytest.approx(q_exact, rel=1e-4)
        assert x_fine[0] == pytest.approx(h_exact, rel=1e-9)


def test_exact_step_reduces_to_euler_for_small_dt():
    m = cmodel("agr")
    x = m.x0(2000.0, 1800.0, [4e7], 0.01)
    u = (0.02, 0.015, 0.0)
    dt = 1e-4
    np.testing.assert_allclose(m.Fd(x, u, dt), np.eye(m.n) + dt * m.dfdx(x, u), rtol=0, atol=1e-9)
    np.testing.assert_allclose(m.fd(x, u, dt), x + dt * m.f(x, u), rtol=1e-10)   # O((dt/tau)^2)


def test_acceleration_term():
    """BHP gains rho_a I_a (q_in - q_bit)/tau while the string fills (Kaasa et al. 2012, M dq/dt)."""
    m = cmodel("agr")
    x = m.x0(2100.0, 1800.0, [4e7], 500.0 * LPM)
    q_in = 1000.0 * LPM
    fric = m.friction.value(x[m.i_qbit], x[2:3])
    expected = 1800.0 * ANNULUS_INERTIA * (q_in - x[m.i_qbit]) / m.tau
    assert m.bhp(x, q_in) - m.hydrostatic_bhp(x) - fric == pytest.approx(expected, rel=1e-12)
    m0 = cmodel("agr", annulus_inertia=0.0)
    assert m0.bhp(x, q_in) - m0.hydrostatic_bhp(x) == pytest.approx(fric, rel=1e-12)


def test_default_constants():
    assert STRING_VOLUME == pytest.approx(math.pi / 4 * (0.1214 ** 2 * 9020 + 0.0714 ** 2 * 200), rel=1e-15)
    assert STRING_VOLUME == pytest.approx(105.21, abs=0.01)
    assert ANNULUS_INERTIA == pytest.approx(1.1593e5, rel=1e-4)
    assert DEFAULT_BETA == 2.0e9
    assert cmodel("agr").tau == pytest.approx(STRING_VOLUME * R_EFF["agr"] / 2.0e9, rel=1e-15)
    assert round(default_tau("agr"), 1) == 31.4 and round(default_tau("ors"), 1) == 25.1
    assert round(default_tau("agr", 2.2e9), 1) == 28.5 and round(default_tau("ors", 1.9e9), 1) == 26.5


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_default_tau_against_wellsim(system):
    """R_EFF from the well's steady profiles, and tau = first moment of its bit-flow step response."""
    from mpdlib.plant.wellsim import PumpSpec, WellSimConfig, WellSimulator
    cfg = WellSimConfig(main_pump=PumpSpec(rate_max=None), extraction_pump=PumpSpec(rate_max=None))
    sim = WellSimulator(system, config=cfg, n_cells=200)
    ns = sim.grid.n_string
    V = sim.grid.volume[:ns]
    _, p_out, _, _ = sim.riser.state(sim.h)
    dq = 5.0 * LPM
    p = [sim.hyd.steady_pressures(np.full(sim.grid.n_cells, sim.rho_pit * q), p_out)
         for q in (1000.0 * LPM - dq, 1000.0 * LPM + dq)]
    r_eff = np.dot(V, (p[1] - p[0])[:ns] / (2 * dq)) / V.sum()
    assert r_eff == pytest.approx(R_EFF[system], rel=2e-3)
    assert V.sum() == pytest.approx(STRING_VOLUME, rel=1e-9)
    # first moment of the bit-flow response to a 990 -> 1010 l/min step
    sim.steady_state(990.0 * LPM, 990.0 * LPM)
    w = [sim.outputs()["w_bit"]]
    for _ in range(600):
        w.append(sim.step(1.0, 1010.0 * LPM, 1010.0 * LPM)["w_bit"])
    w = np.array(w)
    z = (w - w[-1]) / (w[0] - w[-1])
    moment = np.trapezoid(z, dx=1.0)
    assert moment == pytest.approx(default_tau(system, sim.mud.beta), rel=0.03)


# ---------------------------------------------------------------- validation
@pytest.mark.parametrize("kw, pattern", [
    (dict(beta=0.0), r"beta = 0 Pa is out of range; allowed range \[1e\+08, inf\] Pa"),
    (dict(beta=-2e9), r"beta = -2e\+09 Pa is out of range; allowed range \[1e\+08, inf\] Pa"),
    (dict(beta=5e7), r"beta = 5e\+07 Pa is out of range; allowed range \[1e\+08, inf\]"),
    (dict(beta=float("nan")), r"beta = nan is not finite; allowed range \[1e\+08, inf\] Pa"),
    (dict(beta=float("inf")), r"beta = inf is not finite; allowed range \[1e\+08, inf\] Pa"),
    (dict(beta="2e9"), r"beta = '2e9' is not a real number"),
    (dict(tau=0.0), r"tau = 0 s is out of range; allowed range \(0, inf\] s"),
    (dict(tau=-5.0), r"tau = -5 s is out of range; allowed range \(0, inf\] s"),
    (dict(tau=float("nan")), r"tau = nan is not finite; allowed range \(0, inf\] s"),
    (dict(tau=float("inf")), r"tau = inf is not finite; allowed range \(0, inf\] s"),
    (dict(alpha=-1e-4), r"alpha = -0.0001 1/K is out of range; allowed range \[0, 0.005\] 1/K"),
    (dict(alpha=float("nan")), r"alpha = nan is not finite"),
    (dict(annulus_inertia=-1.0), r"annulus_inertia = -1 1/m is out of range; allowed range \[0, inf\]"),
    (dict(gradient=0.5), r"gradient = 0.5 K/m is out of range; allowed range \[0, 0.1\]"),
    (dict(t_surface=float("inf")), r"t_surface = inf is not finite"),
])
def test_bad_constructor_inputs(kw, pattern):
    with pytest.raises(ValueError, match=pattern):
        cmodel("agr", **kw)


def test_other_bad_inputs():
    with pytest.raises(ValueError, match=r"system = 'xyz' is not allowed"):
        CompressibleModel("xyz", WellParams(), Linear())
    with pytest.raises(ValueError, match=r"friction = .* is not an mpdlib.model.friction.FrictionModel"):
        CompressibleModel("agr", WellParams(), "linear")
    m = cmodel("agr")
    with pytest.raises(ValueError, match=r"q_fill = 0\.001.*allowed value 0"):
        m.f(m.x0(2000.0, 1800.0, [4e7], 0.01), (0.01, 0.01, 0.001))
    with pytest.raises(ValueError, match=r"q_fill = 0\.001.*allowed value 0"):
        m.fd(m.x0(2000.0, 1800.0, [4e7], 0.01), (0.01, 0.01, 0.001), 1.0)
    with pytest.raises(ValueError, match=r"beta = 0 Pa is out of range"):
        default_tau("agr", 0.0)


def test_euler_step_guard():
    m = cmodel("agr", tau=4.0)
    assert m.check_euler_step(0.8) == 0.8
    with pytest.raises(ValueError, match=r"tau = 4 s is out of range for forward Euler with dt = 1 s; "
                                         r"allowed range \[5, inf\) s"):
        m.check_euler_step(1.0)


# ---------------------------------------------------------------- the filter on this model
def flow_profile(t):
    q_in = (1000.0 if t < 60 else 1500.0 if t < 160 else 700.0) * LPM
    q_out = q_in + (100.0 * LPM if 100 <= t < 200 else 0.0)
    return q_in, q_out, 0.0


def run_filter(system, make_ekf, seed, n_steps=300, sub=100):
    """Truth: the same CompressibleModel integrated with ``sub`` Euler steps per second."""
    m = cmodel(system)
    rng = np.random.default_rng(seed)
    agr = system == "agr"
    x_true = m.x0(2130.0 if agr else 2040.0, 1780.0, [4.0e7 if agr else 1.1e8], flow_profile(0)[0])
    x0 = m.x0(2110.0 if agr else 2020.0, 1800.0, [3.41e7 if agr else 1.3e8], flow_profile(0)[0])
    fr = m.friction
    P0_std = m.extend(np.r_[20.0, 30.0, 0.5 * units.pa_to_bar(x0[2] * Q_REF) * fr.scale], Q_BIT_STD)
    q_std = m.extend(np.r_[2e-4, 1e-3, 1e-3 * fr.scale], Q_BIT_NOISE)
    ekf = make_ekf(m, x0, P0_std, q_std)
    for k in range(1, n_steps + 1):
        u = flow_profile(k - 1)
        for _ in range(sub):
            x_true = x_true + (1.0 / sub) * m.f(x_true, u)
        ekf.predict(u)
        z_pout = m.p_out(x_true) + 0.05e5 * rng.standard_normal()
        z_bhp = m.bhp(x_true, u[0]) + 0.2e5 * rng.standard_normal()
        ekf.update_many([("pout", z_pout, u[0]), ("bhp", z_bhp, u[0])])
    x = ekf.x_phys
    return m, x - x_true, m.bhp(x, u[0]) - m.bhp(x_true, u[0]), np.sqrt(np.diag(ekf.P_phys))


EKFS = {  # AugmentedEKF steps the model's exact fd/Fd; scaled and unscaled state
    "scaled": lambda m, x0, P0, q: AugmentedEKF(m, x0, P0, q, 0.05e5, 0.2e5, dt=1.0, scaled=True),
    "unscaled": lambda m, x0, P0, q: AugmentedEKF(m, x0, P0, q, 0.05e5, 0.2e5, dt=1.0, scaled=False),
}


@pytest.mark.parametrize("system", ["agr", "ors"])
@pytest.mark.parametrize("kind", list(EKFS))
def test_ekf_converges_on_compressible_truth(system, kind):
    for seed in (1, 2):
        m, err, bhp_err, std = run_filter(system, EKFS[kind], seed)
        assert abs(err[0]) < 1.5, f"h error {err[0]:.3f} m"            # starts 20 m off
        assert abs(err[1]) < 1.0, f"rho_a error {err[1]:.3f} kg/m^3"   # starts 20 kg/m^3 off
        assert abs(bhp_err) < 0.3e5, f"BHP error {bhp_err / 1e5:.3f} bar"
        assert abs(err[m.i_qbit]) < 2.0 * LPM
        assert std[0] < 1.0 and std[1] < 0.5


def test_ekf_scales_states_after_the_friction_with_extra_scale():
    """AugmentedEKF scales the friction with ``friction.scale`` and later states with ``extra_scale``."""
    m = cmodel("agr", "full_quadratic")
    x0 = m.x0(2100.0, 1800.0, m.friction.from_linear(3.41e7) + m.friction.scale, 0.01)
    ekf = AugmentedEKF(m, x0, np.ones(m.n), np.ones(m.n), 0.05e5, 0.2e5, scaled=True)
    np.testing.assert_allclose(ekf.scale, np.r_[1.0, 1.0, m.friction.scale, m.extra_scale], rtol=1e-15)
