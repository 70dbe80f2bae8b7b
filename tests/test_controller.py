"""Discrete PI controller (mpdlib.control.pi): step response, integral action,
anti-windup, limits, feed-forward, bumpless reset, validation and SIMC tuning.

Plants are discretised exactly with a zero-order hold (the controller output is
held over each sample):

* first order ``T dy/dt = -y + Kpl (u + d)``: ``y_{k+1} = a y_k + (1 - a) Kpl (u_k + d_k)``,
  ``a = exp(-Ts/T)``;
* integrator ``dy/dt = K (u + d)``: ``y_{k+1} = y_k + K Ts (u_k + d_k)``.
"""

import math

import numpy as np
import pytest
from scipy import signal
from scipy.optimize import brentq

from mpdlib.control.pi import PIController, PITerms
from mpdlib.control.tuning import pi_tuning_first_order, pi_tuning_integrator

# first-order test plant and the pole-zero-cancelling tuning Ti = T, Kp = T / (Kpl tau_c)
T_PL, K_PL = 20.0, 2.0
TAU_C = 5.0


def first_order(T, Kpl, Ts):
    a = math.exp(-Ts / T)
    return a, (1.0 - a) * Kpl


def settle_time(t, y, target, band, t0):
    """Time after ``t0`` from which ``|y - target| <= band`` for good (``inf`` if never)."""
    bad = np.nonzero((np.abs(y - target) > band) & (t >= t0))[0]
    if bad.size == 0:
        return 0.0
    if bad[-1] == len(t) - 1:
        return math.inf
    return t[bad[-1] + 1] - t0


def run_first_order(ctrl, n, r_of_t, T=T_PL, Kpl=K_PL, y0=0.0, d_of_t=None, ff_of_t=None):
    """Closed loop on the first-order plant; returns t, r, y, u and the integrator state arrays."""
    a, b = first_order(T, Kpl, ctrl.Ts)
    t = np.arange(n) * ctrl.Ts
    out = np.zeros((n, 4))
    y = y0
    for k in range(n):
        r = r_of_t(t[k])
        ff = 0.0 if ff_of_t is None else ff_of_t(t[k])
        u = ctrl.step(r, y, ff=ff)
        out[k] = (r, y, u, ctrl.integral)
        d = 0.0 if d_of_t is None else d_of_t(t[k])
        y = a * y + b * (u + d)
    return (t, *out.T)


# --------------------------------------------------------------- 1. step response
def _cancelling(Ts, **kw):
    return PIController(Kp=T_PL / (K_PL * TAU_C), Ti=T_PL, Ts=Ts, **kw)


def _unit_step(Ts, t_end=40.0):
    n = int(round(t_end / Ts))
    t, _, y, _, _ = run_first_order(_cancelling(Ts), n, lambda t: 1.0)
    return t, y


def test_step_response_matches_exact_discrete_closed_loop():
    """Same sequence as the closed loop built independently as a transfer function.

    C(z) = Kp (z - c)/(z - 1) with c = 1 - Ts/Ti (forward-Euler integral),
    G(z) = b/(z - a); Y/R = Kp b (z - c) / ((z - 1)(z - a) + Kp b (z - c)).
    """
    Ts = 0.1
    t, y = _unit_step(Ts)
    a, b = first_order(T_PL, K_PL, Ts)
    Kp, c = T_PL / (K_PL * TAU_C), 1.0 - Ts / T_PL
    num = [Kp * b, -Kp * b * c]
    den = np.polyadd(np.polymul([1.0, -1.0], [1.0, -a]), num)
    _, yd = signal.dlsim((num, den, Ts), np.ones(t.size))
    assert np.max(np.abs(y - yd[:, 0])) < 1e-9


def test_step_response_is_first_order_with_tau_c():
    """Continuous closed loop: 1 - exp(-t/tau_c). The sampled loop deviates by O(Ts/tau_c).

    Measured: max |y - (1 - exp(-t/tau_c))| = 0.147 Ts/tau_c, near t = tau_c; the
    bound 0.25 Ts/tau_c is 0.005 here. The error is first order in Ts: halving Ts
    halves it.
    """
    errs = []
    for Ts in (0.1, 0.05):
        t, y = _unit_step(Ts)
        err = np.max(np.abs(y - (1.0 - np.exp(-t / TAU_C))))
        assert err <= 0.25 * Ts / TAU_C, (Ts, err)
        errs.append(err)
    assert 1.9 < errs[0] / errs[1] < 2.1
    # and it is a real first-order response: 63.2 % within one sample of tau_c
    t, y = _unit_step(0.1)
    k63 = int(np.argmax(y >= 1.0 - math.exp(-1.0)))
    assert abs(t[k63] - TAU_C) <= 0.1 + 1e-12
    assert y.max() < 1.0 + 1e-9    # no overshoot


@pytest.mark.parametrize("aw", ["back-calculation", "clamping", "none"])
def test_anti_windup_inactive_inside_the_limits(aw):
    """Limits never reached: every anti-windup mode gives the unlimited sequence, bit for bit."""
    ref = run_first_order(_cancelling(0.1), 400, lambda t: 1.0)[3]
    got = run_first_order(_cancelling(0.1, u_min=-100.0, u_max=100.0, rate_max=1e3, anti_windup=aw),
                          400, lambda t: 1.0)[3]
    assert np.array_equal(got, ref)


# ------------------------------------------------------------ 2. integral action
def test_zero_steady_state_error_to_step_and_load():
    ctrl = _cancelling(0.5)
    d = -0.3                                     # constant load at the plant input from t = 200 s
    t, r, y, u, _ = run_first_order(ctrl, 1600, lambda t: 1.0, d_of_t=lambda t: d if t >= 200.0 else 0.0)
    k_step = int(199.0 / 0.5)
    assert abs(y[k_step] - 1.0) < 1e-6           # reference step: no offset
    assert abs(y[-1] - 1.0) < 1e-6               # load: no offset
    assert abs(u[-1] - (1.0 / K_PL - d)) < 1e-6  # the integrator holds the load
    assert abs(y[k_step + 20] - 1.0) > 1e-3      # (the load did disturb the loop)


def test_p_only_keeps_the_derived_offset():
    """Ti = None: y_ss = Kpl (Kp r + d)/(1 + Kpl Kp), so the error stays; this is what I removes."""
    Kp, d = T_PL / (K_PL * TAU_C), -0.3
    for Ti in (None, math.inf):
        ctrl = PIController(Kp=Kp, Ti=Ti, Ts=0.5)
        y = run_first_order(ctrl, 800, lambda t: 1.0, d_of_t=lambda t: d)[2]
        y_ss = K_PL * (Kp * 1.0 + d) / (1.0 + K_PL * Kp)
        assert abs(y[-1] - y_ss) < 1e-9
        assert 1.0 - y[-1] > 0.05


# ---------------------------------------------------------------- 3. anti-windup
# Unreachable reference: u in [0, 1], so y <= Kpl = 2; r = 3 for 300 s, then r = 1 (needs u = 0.5).
AW_T, AW_TAU = 50.0, 10.0
AW_KP, AW_TI = AW_T / (K_PL * AW_TAU), AW_T          # 2.5, 50 s


def _aw_run(aw, r_of_t, n, **kw):
    ctrl = PIController(Kp=AW_KP, Ti=AW_TI, Ts=1.0, u_min=0.0, u_max=1.0, anti_windup=aw, **kw)
    res = run_first_order(ctrl, n, r_of_t, T=AW_T)
    return ctrl, res


def _unreachable(t):
    return 3.0 if t < 300.0 else 1.0


def test_back_calculation_integral_bounded_at_its_equilibrium():
    """During saturation I converges to I* = u_max - Kp e (1 - Tt/Ti), default Tt = Ti/2."""
    ctrl, (t, r, y, u, I) = _aw_run("back-calculation", _unreachable, 300)
    assert ctrl.Tt == 25.0
    assert np.all(u[5:] == 1.0)                             # saturated throughout
    e = 3.0 - y[-1]
    I_star = 1.0 - AW_KP * e * (1.0 - ctrl.Tt / AW_TI)
    # I_{k+1} = I*_k + lam (I_k - I*_k), lam = 1 - Ts/Tt. As y creeps up geometrically
    # (ratio rho = exp(-Ts/T), u fixed) I* drifts by delta_k = delta_0 rho^k per step, which
    # leaves x_k = I*_k - I_k = delta_k / (rho - lam); the last row holds I_{k+1}:
    # I*_k - I_{k+1} = lam x_k.
    lam, rho = 1.0 - 1.0 / ctrl.Tt, math.exp(-1.0 / AW_T)
    delta = AW_KP * (1.0 - ctrl.Tt / AW_TI) * (y[-1] - y[-2]) * rho
    assert I_star - I[-1] == pytest.approx(lam * delta / (rho - lam), rel=0.01)
    assert abs(I[-1] - I_star) < 1e-2
    # bounded all along by the equilibrium at the largest error (e = 3 at the start): 2.75,
    # against I_300 > 15 without anti-windup (next test)
    assert np.max(np.abs(I)) <= abs(1.0 - AW_KP * 3.0 * (1.0 - ctrl.Tt / AW_TI))
    # the unlimited output sits (Tt/Ti) Kp e beyond the limit
    assert ctrl.u_unsat - 1.0 == pytest.approx(ctrl.Tt / AW_TI * AW_KP * (3.0 - y[-2]), rel=1e-2)


def test_no_anti_windup_winds_up_and_recovers_late():
    """Without anti-windup I grows by Kp Ts/Ti e >= 0.05 per step (e >= 1): I_300 >= 15.

    After r returns to 1 the output stays at u_max while p + I > 1, with p >= -2.5 and
    I falling by at most 0.05 per step, i.e. for at least (I_300 - 3.5)/0.05 steps.
    """
    _, (t, r, y, u, I) = _aw_run("none", _unreachable, 1200)
    I300 = I[299]
    assert I300 >= 15.0
    k = 300
    while u[k] == 1.0:
        k += 1
    stuck = k - 300
    assert stuck >= (I300 - 3.5) / 0.05 - 1 and stuck >= 300
    assert settle_time(t, y, 1.0, 0.02, 300.0) > 450.0


@pytest.mark.parametrize("aw, kw, t_settle_max, y_min", [
    ("back-calculation", {}, 130.0, 0.93),                   # default Tt = Ti/2: 121 s, y >= 0.941
    ("back-calculation", {"Tt": math.sqrt(50.0)}, 140.0, 0.99),   # sqrt(Ti Ts): 130 s, no undershoot
    ("clamping", {}, 170.0, 0.80)])                          # 160 s, y >= 0.864
def test_anti_windup_recovery_after_saturation_is_bounded(aw, kw, t_settle_max, y_min):
    """Recovery into +-2 % after r comes back (measured values in the parameters), against
    > 450 s without anti-windup. Clamping froze I at 0 (the P kick saturated from the first
    step), so it undershoots to 0.86 before I reaches 0.5; back-calculation with Tt = Ti/2
    cancels half the P kick (I* = -0.26) and undershoots by 6 %."""
    _, (t, r, y, u, I) = _aw_run(aw, _unreachable, 1200, **kw)
    ts = settle_time(t, y, 1.0, 0.02, 300.0)
    assert ts <= t_settle_max
    assert y[t >= 300.0].min() >= y_min
    _, (tn, _, yn, _, _) = _aw_run("none", _unreachable, 1200)
    assert settle_time(tn, yn, 1.0, 0.02, 300.0) > 3.0 * ts
    if aw == "clamping":
        assert np.all(I[:300] == 0.0)


def test_anti_windup_removes_overshoot_on_a_reachable_step():
    """r: 0 -> 1.8 (needs u = 0.9 of u_max = 1). Windup: overshoot 0.198; anti-windup: none."""
    over = {}
    for aw in ("none", "clamping", "back-calculation"):
        _, (t, r, y, u, I) = _aw_run(aw, lambda t: 1.8, 600)
        over[aw] = y.max() - 1.8
        assert abs(y[-1] - 1.8) < 0.02
    assert over["none"] > 0.15
    assert over["clamping"] < 0.01 and over["back-calculation"] < 0.01


# -------------------------------------------------------------------- 4. limits
@pytest.mark.parametrize("aw", ["back-calculation", "clamping", "none"])
def test_limits_honoured_and_flags_exact(aw, rng):
    u_min, u_max, rate, Ts = -0.5, 1.0, 0.2, 0.5
    ctrl = PIController(Kp=3.0, Ti=8.0, Ts=Ts, u_min=u_min, u_max=u_max, rate_max=rate, u0=0.2, anti_windup=aw)
    a, b = first_order(10.0, 1.0, Ts)
    y, u_prev = 0.0, 0.2
    counts = {"sat": 0, "rate": 0, "free": 0}
    r = 0.0
    for k in range(3000):
        if k % 60 == 0:
            r = rng.uniform(-1.5, 2.0)
        ff = rng.normal(0.0, 0.3) if k % 200 < 100 else 0.0
        bias = 0.2 if k % 500 < 250 else None
        u = ctrl.step(r, y + rng.normal(0.0, 0.02), ff=ff, u_bias=bias)
        tr = ctrl.terms
        assert isinstance(tr, PITerms) and tr.u == u == ctrl.u
        assert u_min <= u <= u_max
        assert abs(u - u_prev) <= rate * Ts * (1 + 1e-12)
        assert tr.u_unsat == pytest.approx(tr.u_bias + tr.p + tr.i + tr.ff, abs=1e-12)
        s = min(max(tr.u_unsat, u_min), u_max)
        assert tr.saturated == (tr.u_unsat < u_min or tr.u_unsat > u_max)
        assert tr.rate_limited == (abs(s - u_prev) > rate * Ts)
        if tr.rate_limited:
            assert u == pytest.approx(u_prev + math.copysign(rate * Ts, s - u_prev), abs=1e-15)
            counts["rate"] += 1
        elif tr.saturated:
            assert u == s
            counts["sat"] += 1
        else:
            assert u == tr.u_unsat
            counts["free"] += 1
        u_prev = u
        y = a * y + b * u
    assert min(counts.values()) >= 50, counts


# -------------------------------------------------------------- 5. feed-forward
def _textbook_step(state, Kp, Ti, Ts, Tt, lo_hi, r, y, ff):
    """The literal rule I += Kp Ts/Ti e + Ts/Tt (u - v), v including ff (reference only)."""
    e = r - y
    v = Kp * e + state["I"] + ff
    lo = max(lo_hi[0], state["u"] - lo_hi[2] * Ts)
    hi = min(lo_hi[1], state["u"] + lo_hi[2] * Ts)
    u = min(max(v, lo), hi)
    state["I"] += Kp * Ts / Ti * e + Ts / Tt * (u - v)
    state["u"] = u
    return u


@pytest.mark.parametrize("Ti, aw", [(None, "back-calculation"), (10.0, "back-calculation"),
                                    (10.0, "clamping"), (10.0, "none")])
def test_feedforward_passes_through_with_zero_gain(Ti, aw, rng):
    """Kp = 0: u_k is ff_k clipped to [u_min, u_max] and to u_{k-1} +- rate_max Ts, whatever r and y."""
    u_min, u_max, rate, Ts = 0.0, 2.0, 0.5, 1.0
    ctrl = PIController(Kp=0.0, Ti=Ti, Ts=Ts, u_min=u_min, u_max=u_max, rate_max=rate, anti_windup=aw)
    ff = np.concatenate([np.linspace(0.0, 4.0, 30), np.full(30, 4.0), rng.uniform(-3.0, 5.0, 60),
                         np.linspace(3.0, 0.5, 40)])
    expect, prev = [], 0.0
    for f in ff:
        prev = min(max(f, u_min, prev - rate * Ts), u_max, prev + rate * Ts)
        expect.append(prev)
    got = [ctrl.step(rng.normal(), rng.normal(), ff=f) for f in ff]
    assert np.array_equal(got, expect)
    assert ctrl.integral == 0.0
    if Ti is not None:
        # the literal textbook rule would have absorbed the feed-forward's excess for good
        st = {"I": 0.0, "u": 0.0}
        tb = [_textbook_step(st, 0.0, Ti, Ts, max(Ti / 2.0, Ts), (u_min, u_max, rate), 0.0, 0.0, f) for f in ff]
        assert abs(tb[-1] - 0.5) >= 0.25 and abs(got[-1] - 0.5) < 1e-12


@pytest.mark.parametrize("aw", ["back-calculation", "clamping", "none"])
def test_feedforward_never_moves_the_integrator_at_zero_error(aw, rng):
    """e = 0 and I holding the operating point (bumpless reset): saturating and fast ff leaves I alone."""
    ctrl = PIController(Kp=-4.0, Ti=30.0, Ts=1.0, u_min=0.0, u_max=1.0, rate_max=0.05, anti_windup=aw)
    ctrl.reset(u=0.6, r=5.0, y=5.0)
    I0 = ctrl.integral
    assert I0 == pytest.approx(0.6)
    for f in np.concatenate([rng.uniform(-3, 3, 100), np.full(50, 2.0), np.full(50, -2.0), np.zeros(30)]):
        ctrl.step(5.0, 5.0, ff=f)
        assert ctrl.integral == I0
    assert ctrl.u == pytest.approx(0.6)        # back at the operating point once ff = 0 (ramped back)


def test_rate_limited_feedforward_does_not_wind_the_integrator():
    """Perfect feed-forward of a feasible load (u: 0.5 -> 0.8) that steps faster than the rate
    limit (0.01/s). Measured: I stays in [0.484, 0.517] and the loop settles in 51 s after the
    load goes; the literal textbook rule (same Tt = Ti/2) absorbs the ff step into I (down to
    0.33) and takes 86 s (with Tt = sqrt(Ti Ts): 0.15 and 121 s)."""
    Ts, rate, dload = 1.0, 0.01, -0.3
    a, b = first_order(AW_T, K_PL, Ts)

    def load(t):
        return dload if 100.0 <= t < 300.0 else 0.0

    ctrl = PIController(Kp=AW_KP, Ti=AW_TI, Ts=Ts, u_min=0.0, u_max=1.0, rate_max=rate)
    ctrl.reset(u=0.5, r=1.0, y=1.0)
    st = {"I": 0.5, "u": 0.5}
    res = {}
    for name in ("pi", "textbook"):
        y, ys, Is = 1.0, [], []
        for k in range(700):
            t = k * Ts
            if name == "pi":
                u = ctrl.step(1.0, y, ff=-load(t))
                Is.append(ctrl.integral)
            else:
                u = _textbook_step(st, AW_KP, AW_TI, Ts, AW_TI / 2.0, (0.0, 1.0, rate), 1.0, y, -load(t))
                Is.append(st["I"])
            ys.append(y)
            y = a * y + b * (u + load(t))
        tt = np.arange(700) * Ts
        res[name] = (np.array(Is), settle_time(tt, np.array(ys), 1.0, 0.02, 300.0))
    I_pi, ts_pi = res["pi"]
    I_tb, ts_tb = res["textbook"]
    assert 0.47 <= I_pi.min() and I_pi.max() <= 0.53
    assert ts_pi <= 60.0
    assert I_tb.min() < 0.4 and ts_tb > 80.0


# ---------------------------------------------------------------- bumpless reset
def test_bumpless_reset_and_bias():
    ctrl = PIController(Kp=2.0, Ti=10.0, Ts=1.0, u_min=0.0, u_max=5.0, rate_max=0.5, u0=1.0)
    ctrl.reset(u=3.2, r=4.0, y=3.5, ff=0.3)
    assert ctrl.u == 3.2 and ctrl.integral == pytest.approx(3.2 - 1.0 - 2.0 * 0.5 - 0.3)
    assert ctrl.step(4.0, 3.5, ff=0.3) == pytest.approx(3.2, abs=1e-15)
    assert not ctrl.saturated and not ctrl.rate_limited
    # the rate limit counts from the reset output
    assert ctrl.step(10.0, 3.5, ff=0.3) == pytest.approx(3.7)
    assert ctrl.rate_limited
    # per-step bias, and reset() back to the constructed state
    ctrl.reset()
    assert ctrl.integral == 0.0 and ctrl.u == 1.0
    assert ctrl.step(0.0, 0.0, u_bias=1.25) == 1.25 and ctrl.u_bias == 1.25
    assert ctrl.step(0.0, 0.0) == 1.0


def test_documented_example_and_terms():
    c = PIController(Kp=2.0, Ti=10.0, Ts=1.0, u_min=0.0, u_max=5.0)
    assert c.step(1.0, 0.0) == 2.0 and (c.e, c.p, c.i) == (1.0, 2.0, 0.0)
    assert c.step(1.0, 0.0) == pytest.approx(2.2) and c.i == pytest.approx(0.2)
    assert c.Tt == 5.0                                          # Ti/2
    assert PIController(Kp=1.0, Ti=0.2, Ts=1.0).Tt == 1.0      # floor Ts
    assert PIController(Kp=1.0, Ti=None, Ts=1.0).Tt is None


# --------------------------------------------------------------- 6. bad inputs
GOOD = dict(Kp=1.0, Ti=10.0, Ts=1.0, u_min=0.0, u_max=2.0)

BAD_CTOR = [
    (dict(Kp=math.nan), "Kp"),
    (dict(Kp="1"), "Kp"),
    (dict(Ti=0.0), "Ti"),
    (dict(Ti=-5.0), "Ti"),
    (dict(Ti=math.nan), "Ti"),
    (dict(Ti=True), "Ti"),
    (dict(Ts=0.0), "Ts"),
    (dict(Ts=-1.0), "Ts"),
    (dict(Ts=None), "Ts"),
    (dict(u_min=-math.inf), "u_min"),
    (dict(u_min=2.0), "u_max"),
    (dict(u_max=-1.0), "u_max"),
    (dict(rate_max=0.0), "rate_max"),
    (dict(rate_max=-1.0), "rate_max"),
    (dict(u0=3.0), "u0"),
    (dict(u0=-0.1), "u0"),
    (dict(Tt=0.5), "Tt"),
    (dict(Tt=math.inf), "Tt"),
    (dict(Ti=None, Tt=5.0), "Tt"),
    (dict(anti_windup="clamping", Tt=5.0), "Tt"),
    (dict(anti_windup="conditional"), "anti_windup"),
]


@pytest.mark.parametrize("bad, name", BAD_CTOR)
def test_bad_constructor_arguments(bad, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b") as exc:
        PIController(**{**GOOD, **bad})
    msg = str(exc.value)
    assert "allowed" in msg or "choose" in msg or "only used" in msg or "no integrator" in msg


@pytest.mark.parametrize("kw, name", [
    (dict(r=math.nan, y=0.0), "r"), (dict(r=0.0, y=math.inf), "y"), (dict(r="1", y=0.0), "r"),
    (dict(r=0.0, y=0.0, ff=math.nan), "ff"), (dict(r=0.0, y=0.0, u_bias=-math.inf), "u_bias"),
])
def test_bad_step_inputs(kw, name):
    ctrl = PIController(**GOOD)
    with pytest.raises(ValueError, match=rf"^{name} = .*allowed range"):
        ctrl.step(**kw)
    assert ctrl.integral == 0.0 and ctrl.u == 0.0      # state untouched


@pytest.mark.parametrize("kw, name", [(dict(u=3.0), "u"), (dict(u=1.0, r=1.0), "r and y"),
                                      (dict(r=1.0, y=1.0), "needs u"), (dict(u=1.0, ff=math.nan), "ff")])
def test_bad_reset_inputs(kw, name):
    with pytest.raises(ValueError, match=name):
        PIController(**GOOD).reset(**kw)


@pytest.mark.parametrize("fun, kw, name", [
    (pi_tuning_integrator, dict(K=0.0, tau_c=10.0, Ts=1.0), "K"),
    (pi_tuning_integrator, dict(K=1.0, tau_c=0.0, Ts=1.0), "tau_c"),
    (pi_tuning_integrator, dict(K=1.0, tau_c=10.0, Ts=-1.0), "Ts"),
    (pi_tuning_integrator, dict(K=1.0, tau_c=10.0, Ts=1.0, theta=-1.0), "theta"),
    (pi_tuning_integrator, dict(K=math.nan, tau_c=10.0, Ts=1.0), "K"),
    (pi_tuning_first_order, dict(K=1.0, T=0.0, tau_c=10.0, Ts=1.0), "T"),
    (pi_tuning_first_order, dict(K=0.0, T=5.0, tau_c=10.0, Ts=1.0), "K"),
])
def test_bad_tuning_inputs(fun, kw, name):
    with pytest.raises(ValueError, match=rf"^{name} = .*allowed range"):
        fun(**kw)


# ------------------------------------------------------------ 7. SIMC tuning
K_AGR = 0.083e5 / 0.652      # dBHP/dt per net inflow, Pa/m^3 (AGR riser)


def _simc_closed_loop_63():
    """t63 / tau of 1 - (1 - x/2) exp(-x/2), the delay-free SIMC loop on an integrator."""
    return brentq(lambda x: 1.0 - (1.0 - x / 2.0) * math.exp(-x / 2.0) - (1.0 - math.exp(-1.0)), 0.1, 3.0)


@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_pi_tuning_integrator_closed_loop(sign):
    """dy/dt = K u with K = +-0.083e5/0.652 Pa/m^3 (-: q_out as input, reverse acting).

    Derived for the continuous loop with tau = tau_c + Ts/2: y/r = (4 tau s + 1)/(2 tau s + 1)^2,
    63.2 % at 0.866 tau, peak 1 + exp(-2) = 1.135 at 4 tau. Sampled loop (measured):
    t63 = 0.862 tau, peak 1.136 at 3.98 tau.
    """
    K, tau_c, Ts = sign * K_AGR, 100.0, 1.0
    Kp, Ti = pi_tuning_integrator(K, tau_c, Ts)
    tau = tau_c + Ts / 2.0
    assert Kp == pytest.approx(1.0 / (K * tau), rel=1e-15) and Ti == pytest.approx(4.0 * tau, rel=1e-15)
    assert math.copysign(1.0, Kp) == sign
    ctrl = PIController(Kp=Kp, Ti=Ti, Ts=Ts)
    dr, n = 5e5, 3000                      # a 5 bar step
    y, ys = 0.0, []
    for k in range(n):
        ys.append(y)
        d = 1e-2 * sign if k >= 2000 else 0.0      # constant load, 600 l/min, from t = 2000 s
        y += K * Ts * (ctrl.step(dr, y) + d)
    ys = np.array(ys) / dr
    k63 = int(np.argmax(ys >= 1.0 - math.exp(-1.0)))
    t63 = (k63 - 1) + (1.0 - math.exp(-1.0) - ys[k63 - 1]) / (ys[k63] - ys[k63 - 1])
    x63 = _simc_closed_loop_63()
    assert x63 == pytest.approx(0.8657, abs=1e-4)
    assert t63 == pytest.approx(x63 * tau, rel=0.02)
    assert 0.75 * tau_c < t63 < tau_c                 # loosely: the 63 % time is about tau_c
    peak = ys[:2000].max()
    assert peak - 1.0 == pytest.approx(math.exp(-2.0), abs=0.01)
    assert int(np.argmax(ys[:2000])) == pytest.approx(4.0 * tau, rel=0.03)
    assert abs(ys[1999] - 1.0) < 5e-3
    assert abs(ys[-1] - 1.0) < 5e-3 and abs(ys[2100] - 1.0) > 1e-2   # load rejected without offset


def test_pi_tuning_first_order_rule():
    Kp, Ti = pi_tuning_first_order(2.0, 20.0, 5.0, 0.1)
    tau = 5.0 + 0.05
    assert (Kp, Ti) == (pytest.approx(20.0 / (2.0 * tau)), 20.0)        # Ti = T (cancellation)
    Kp, Ti = pi_tuning_first_order(-2.0, 100.0, 5.0, 0.1, theta=1.0)
    tau = 5.0 + 1.0 + 0.05
    assert (Kp, Ti) == (pytest.approx(-100.0 / (2.0 * tau)), pytest.approx(4.0 * tau))   # slow lag: 4 tau
    # the tuned loop on the first-order plant is first order with time constant tau_c + Ts/2
    Kp, Ti = pi_tuning_first_order(K_PL, T_PL, TAU_C, 0.1)
    y = run_first_order(PIController(Kp=Kp, Ti=Ti, Ts=0.1), 400, lambda t: 1.0)[2]
    t = np.arange(400) * 0.1
    assert np.max(np.abs(y - (1.0 - np.exp(-t / (TAU_C + 0.05))))) < 0.25 * 0.1 / TAU_C
