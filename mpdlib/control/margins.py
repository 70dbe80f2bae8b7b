r"""Gain and phase margins of the sampled BHP pressure-control loop.

At sample ``k`` the controller reads the BHP ``y_k`` (Pa) and sets a pump flow
``u_k`` (m^3/s), held over ``[t_k, t_{k+1})``, which first moves ``y_{k+1}``.
With the linearised design-model step (:func:`linearise`), an optional delay
of ``d`` whole samples and the PI of :mod:`mpdlib.control.pi`::

    x_{k+1} = A x_k + B u_k,  y_k = C x_k      G(z)    = C (z I - A)^{-1} B + D
    u_k = Kp e_k + I_k,  I_{k+1} = I_k + Kp Ts/Ti e_k   C_PI(z) = Kp (1 + (Ts/Ti)/(z - 1))
    L(z) = C_PI(z) G(z) z^{-d},   z = exp(j w Ts),   0 < w <= pi/Ts (Nyquist)

Negative feedback, closed loop ``L/(1 + L)``. With the unwrapped phase
``phi(w) = arg L(w)``: the phase crossover ``w_pc`` is the first ``w`` with
``phi = -180 deg (mod 360)``, ``GM = -20 log10 |L(w_pc)|`` dB; the gain
crossover ``w_gc`` the first with ``|L| = 1``, ``PM = 180 deg + phi(w_gc)``
wrapped into (-180, 180]. A crossover exactly at ``pi/Ts`` counts (``L`` is
real there). Crossovers are refined by :func:`scipy.optimize.brentq`.
"""

import math
from dataclasses import dataclass

import numpy as np
from scipy.optimize import brentq

from mpdlib.validate import check_choice, check_int, check_positive, check_real

_TOL_PHASE, _TOL_MAG = 1e-9, 1e-12        # rad, ln|L|: a grid point this close to a crossover is on it


@dataclass(frozen=True)
class Margins:
    """Stability margins of a loop (module docstring).

    Attributes
    ----------
    gm_db : float
        Gain margin at the first phase crossover, dB; ``math.inf`` if there is none.
    w_pc : float
        First phase crossover, rad/s; ``nan`` if none.
    pm_deg : float
        Phase margin at the first gain crossover, deg; ``nan`` if none.
    w_gc : float
        First gain crossover, rad/s; ``nan`` if none.
    """

    gm_db: float
    w_pc: float
    pm_deg: float
    w_gc: float


def _freqs(w, Ts, positive):
    Ts = check_positive("Ts", Ts, "s")
    w, wn = np.asarray(w, dtype=float), math.pi / Ts
    if w.size and not (np.all(np.isfinite(w)) and (w.min() > 0.0 if positive else w.min() >= 0.0)
                       and w.max() <= wn * (1.0 + 1e-12)):
        raise ValueError(f"w = [{w.min():g} .. {w.max():g}] rad/s is out of range; allowed range "
                         f"{'(' if positive else '['}0, {wn:g}] rad/s (up to the Nyquist frequency pi/Ts)")
    return w, Ts


def pi_frequency_response(Kp, Ti, Ts, w):
    """Frequency response ``C_PI(e^{j w Ts}) = Kp (1 + (Ts/Ti)/(e^{j w Ts} - 1))`` of the discrete PI.

    Parameters
    ----------
    Kp, Ti, Ts : float
        Gain (m^3/s per Pa, sign = direction of action), integral time (s, in
        (0, inf); ``None`` or ``inf``: P only, ``C_PI = Kp``), sample time (s, > 0).
    w : array_like
        Frequencies, rad/s, in (0, pi/Ts] ([0, pi/Ts] for P only).

    Returns
    -------
    ndarray of complex, the shape of ``w``
    """
    Kp = check_real("Kp", Kp)
    p_only = Ti is None or Ti == math.inf
    Ti = None if p_only else check_real("Ti", Ti, lo=0.0, lo_open=True, unit="s (or None / inf for P only)")
    w, Ts = _freqs(w, Ts, positive=not p_only)
    if p_only:
        return np.full(w.shape, complex(Kp))
    return Kp * (1.0 + (Ts / Ti) / (np.exp(1j * w * Ts) - 1.0))


def ss_frequency_response(A, B, C, Ts, w, D=0.0):
    """Frequency response ``G(e^{j w Ts}) = C (e^{j w Ts} I - A)^{-1} B + D`` of a SISO discrete system.

    Parameters
    ----------
    A, B, C, D : array_like
        ``(n, n)``; ``n`` entries (input column); ``n`` entries (output row); float, default 0.
    Ts : float
        Sample time, s, > 0.
    w : array_like
        Frequencies, rad/s, in [0, pi/Ts]; ``e^{j w Ts}`` must not be an eigenvalue of ``A``.

    Returns
    -------
    ndarray of complex, the shape of ``w``
    """
    A = np.atleast_2d(np.asarray(A, dtype=float))
    n = A.shape[0]
    B, C = np.asarray(B, dtype=float).reshape(-1), np.asarray(C, dtype=float).reshape(-1)
    if A.shape != (n, n) or B.shape != (n,) or C.shape != (n,):
        raise ValueError(f"A, B, C have shapes {A.shape}, {B.shape}, {C.shape}; expected (n, n), n and n entries")
    D = check_real("D", D)
    w, Ts = _freqs(w, Ts, positive=False)
    z = np.exp(1j * w.reshape(-1) * Ts)
    try:                                   # one solve per frequency, batched
        X = np.linalg.solve(z[:, None, None] * np.eye(n) - A, np.broadcast_to(B[:, None], (z.size, n, 1)))
    except np.linalg.LinAlgError:
        raise ValueError("w: exp(j w Ts) is an eigenvalue of A (a pole on the unit circle, e.g. an integrator "
                         "at w = 0); allowed: w away from the poles") from None
    return (X[..., 0] @ C + D).reshape(w.shape)


def _first(w, g_lo, g_hi, tol, root):
    """First zero of ``g`` (its values at each interval's ends); ``root(i)`` finds it inside interval ``i``."""
    if abs(g_lo[0]) <= tol:
        return w[0]
    hit = (g_lo * g_hi < 0.0) | (np.abs(g_hi) <= tol)
    if not hit.any():
        return math.nan
    i = int(np.argmax(hit))
    return w[i + 1] if abs(g_hi[i]) <= tol else root(i)


def margins_of(Lfun, w_lo, w_hi, n=4000):
    """Margins of a loop given as a callable, crossovers refined on ``L`` itself.

    Parameters
    ----------
    Lfun : callable
        ``Lfun(w) -> L(e^{j w Ts})``, complex, vectorised over an array ``w`` of rad/s.
    w_lo, w_hi : float
        Frequency range, rad/s, ``0 < w_lo < w_hi``; ``w_hi = pi/Ts`` for a sampled loop.
    n : int
        Log-spaced grid points, >= 16. Refused if the phase moves more than
        pi/4 between neighbours; a crossing pair inside one grid step is not seen.

    Returns
    -------
    Margins
        Each crossover bracketed on the grid and refined by ``brentq`` on
        ``ln|L(w)|`` and on ``phi(w) = phi(w_i) + arg(L(w)/L(w_i))`` in its interval.
    """
    w_lo = check_positive("w_lo", w_lo, "rad/s")
    w_hi = check_real("w_hi", w_hi, lo=w_lo, lo_open=True, unit="rad/s")
    w = np.geomspace(w_lo, w_hi, check_int("n", n, lo=16))
    w[-1] = w_hi
    Lw = np.asarray(Lfun(w), dtype=complex)
    if Lw.shape != w.shape or not np.all(np.isfinite(Lw)) or np.any(Lw == 0.0):
        raise ValueError("Lfun: L must be finite and nonzero on the grid (no pole or zero on the unit circle), "
                         "one value per frequency")
    phi = np.unwrap(np.angle(Lw))
    jump = np.max(np.abs(np.diff(phi)))
    if jump > math.pi / 4.0:
        raise ValueError(f"n = {w.size} is too small: the phase of L moves {jump:.3g} rad between grid points; "
                         f"allowed at most pi/4, use a larger n")

    def L1(v):
        return complex(np.asarray(Lfun(np.array([v])), dtype=complex)[0])

    def logmag(v):
        return math.log(abs(L1(v)))

    def phase(v):            # continuous phase: from the grid point below v
        i = int(np.clip(np.searchsorted(w, v) - 1, 0, w.size - 2))
        return phi[i] + np.angle(L1(v) / Lw[i])

    s = phi + math.pi                                          # s = 0 (mod 2 pi) <=> phase crossover
    lev = 2.0 * math.pi * np.round(0.25 * (s[:-1] + s[1:]) / math.pi)    # the level interval i can cross
    xt = 1e-14 * w_hi
    w_pc = _first(w, s[:-1] - lev, s[1:] - lev, _TOL_PHASE,
                  lambda i: brentq(lambda v: phase(v) + math.pi - lev[i], w[i], w[i + 1], xtol=xt))
    m = np.log(np.abs(Lw))
    w_gc = _first(w, m[:-1], m[1:], _TOL_MAG, lambda i: brentq(logmag, w[i], w[i + 1], xtol=xt))
    gm = math.inf if math.isnan(w_pc) else -20.0 / math.log(10.0) * logmag(w_pc)
    pm = math.nan if math.isnan(w_gc) else (math.degrees(phase(w_gc)) + 360.0) % 360.0 - 180.0
    return Margins(gm_db=float(gm), w_pc=float(w_pc), pm_deg=180.0 if pm == -180.0 else float(pm), w_gc=float(w_gc))


def margins(L, w):
    """Margins from samples ``L(w)``: :func:`margins_of` on their linear interpolation.

    Parameters
    ----------
    L : array_like of complex
        Loop response ``L(e^{j w Ts})`` at ``w``.
    w : array_like
        Strictly increasing frequencies, rad/s, ``w[0] > 0``, >= 2 points, dense
        enough that the phase moves less than pi/4 between neighbours.

    Returns
    -------
    Margins
    """
    w, L = np.asarray(w, dtype=float), np.asarray(L, dtype=complex)
    if w.ndim != 1 or w.size < 2 or L.shape != w.shape or not (np.all(np.diff(w) > 0.0) and w[0] > 0.0):
        raise ValueError(f"w (shape {w.shape}) must be strictly increasing from w[0] > 0 rad/s with >= 2 points, "
                         f"and L (shape {L.shape}) of its shape")
    lm, ph = np.log(np.abs(L)), np.unwrap(np.angle(L))
    return margins_of(lambda v: np.exp(np.interp(v, w, lm) + 1j * np.interp(v, w, ph)), w[0], w[-1],
                      n=max(16, 2 * w.size))


def linearise(model, x, u, dt, states=None, eps=None, wrt="q_out"):
    """Discrete linear model ``(A, B, C)`` of ``model.fd`` and ``model.bhp`` at ``(x, u)``, by central differences.

    ``A = d fd/dx``, ``B = d fd/d u_wrt``, ``C = d bhp/dx``, over the moving
    states only: ``rho_a`` and the friction parameters are random walks (rows of
    the identity, untouched by ``u``) and are held fixed. ``bhp`` does not depend
    on ``q_out`` or ``q_fill``, so ``D = 0``. For eqs 3.2-3.7: ``A = [[1]]``,
    ``B = [[-dt/A_r]]`` (``q_out``; ``+dt/A_r`` for ``q_fill``), ``C = [[(rho_a - rho_w) g]]``
    (AGR) or ``[[rho_a g]]`` (ORS).

    Parameters
    ----------
    model : SimplifiedModel or CompressibleModel
        Uses ``n``, ``state_names``, ``system``, ``extra_states()``, ``fd(x, u, dt)``, ``bhp(x, q_in)``.
    x, u, dt : array_like, (q_in, q_out, q_fill), float
        Operating state (SI, shape ``(model.n,)``), flows (m^3/s), step (s, > 0; the sample time).
    states : sequence of int or str, optional
        States kept; default ``h`` and ``model.extra_states()`` (``q_bit``).
    eps : array_like, optional
        Absolute steps for the kept states, then the input (SI), > 0; default
        ``eps_machine^(1/3) max(|v|, 1)`` per variable ``v``.
    wrt : {"q_out", "q_fill"}
        The input of ``B``; ``q_fill`` for ORS only.

    Returns
    -------
    (A, B, C) : ndarrays of shapes (m, m), (m, 1), (1, m)
    """
    wrt = check_choice("wrt", wrt, ("q_out", "q_fill"))
    if wrt == "q_fill" and model.system == "agr":
        raise ValueError("wrt = 'q_fill': the AGR system has no fill pump; allowed value 'q_out'")
    dt = check_positive("dt", dt, "s")
    x = np.asarray(x, dtype=float)
    if x.shape != (model.n,):
        raise ValueError(f"x has shape {x.shape}; expected ({model.n},) = {model.state_names}")
    u = np.array([check_real(k, v, unit="m^3/s") for k, v in zip(("q_in", "q_out", "q_fill"), u)])
    states = [0, *sorted(model.extra_states().values())] if states is None else list(states)
    idx = [model.state_names.index(s) if isinstance(s, str) and s in model.state_names
           else check_int("states", s, 0, model.n - 1) for s in states]
    if not idx or len(set(idx)) != len(idx):
        raise ValueError(f"states = {states!r}: need distinct indices in [0, {model.n - 1}] or names in "
                         f"{model.state_names}")
    m, j = len(idx), (1 if wrt == "q_out" else 2)
    v0 = np.r_[x[idx], u[j]]
    h = np.cbrt(np.finfo(float).eps) * np.maximum(np.abs(v0), 1.0) if eps is None else np.asarray(eps, float)
    if h.shape != v0.shape or not np.all(np.isfinite(h) & (h > 0.0)):
        raise ValueError(f"eps = {eps!r}: need {v0.size} finite steps > 0 (states {idx}, then {wrt})")
    A, B, C = np.zeros((m, m)), np.zeros((m, 1)), np.zeros((1, m))
    for k in range(m):
        xp, xm = x.copy(), x.copy()
        xp[idx[k]] += h[k]
        xm[idx[k]] -= h[k]
        A[:, k] = (model.fd(xp, tuple(u), dt)[idx] - model.fd(xm, tuple(u), dt)[idx]) / (2.0 * h[k])
        C[0, k] = (model.bhp(xp, u[0]) - model.bhp(xm, u[0])) / (2.0 * h[k])
    up, um = u.copy(), u.copy()
    up[j] += h[m]
    um[j] -= h[m]
    B[:, 0] = (model.fd(x, tuple(up), dt)[idx] - model.fd(x, tuple(um), dt)[idx]) / (2.0 * h[m])
    return A, B, C


def bhp_loop_margins(model, x, q_in, Kp, Ti, Ts, delay_s=0.0):
    """Margins of the PI loop on ``q_out`` about the steady point ``u = (q_in, q_in, 0)``.

    ``L(z) = C_PI(z) G(z) z^{-d}``, ``G`` from :func:`linearise` with ``dt = Ts``,
    on ``[1e-6, 1] pi/Ts`` (:func:`margins_of`). BHP falls when ``q_out``
    rises; negative feedback needs ``Kp`` of the sign of the plant's
    low-frequency gain ``k0 = lim_{z->1} ((z - 1)/Ts)^N G(z)`` (``N``
    eigenvalues of ``A`` at 1), i.e. ``Kp < 0`` (reverse acting).

    Parameters
    ----------
    model, x : SimplifiedModel or CompressibleModel, array_like
        Design model and operating state, SI (``q_bit = q_in`` for the compressible model).
    q_in : float
        Main-pump flow, m^3/s.
    Kp, Ti, Ts : float
        PI gain (m^3/s per Pa), integral time (s; None: P only), sample time (s, > 0).
    delay_s : float
        Transport / measurement delay, s: ``d Ts`` with ``d = 0, 1, 2, ...``.

    Returns
    -------
    Margins

    Raises
    ------
    ValueError
        ``Kp`` zero or of the wrong sign, ``delay_s`` not a whole multiple of ``Ts``, ``Ts <= 0``.
    """
    Ts = check_positive("Ts", Ts, "s")
    delay_s = check_real("delay_s", delay_s, lo=0.0, unit="s")
    d = round(delay_s / Ts)
    if abs(delay_s / Ts - d) > 1e-9 * max(1.0, d):
        raise ValueError(f"delay_s = {delay_s:g} s must be a whole multiple of Ts = {Ts:g} s; allowed values "
                         f"0, {Ts:g}, {2 * Ts:g}, ... s")
    Kp = check_real("Kp", Kp, unit="m^3/s per Pa")
    A, B, C = linearise(model, x, (q_in, q_in, 0.0), Ts)
    w_hi = math.pi / Ts
    w0 = 1e-9 * w_hi
    N = int(np.sum(np.abs(np.linalg.eigvals(A) - 1.0) < 1e-9))
    k0 = float(np.real(ss_frequency_response(A, B, C, Ts, w0) * ((np.exp(1j * w0 * Ts) - 1.0) / Ts) ** N))
    if not Kp * k0 > 0.0:
        raise ValueError(f"Kp = {Kp:g} m^3/s per Pa gives no negative-feedback loop: the plant's low-frequency gain "
                         f"from q_out to BHP is {k0:.4g} Pa/s^{N} per m^3/s, so Kp must lie in "
                         f"{'(-inf, 0)' if k0 < 0 else '(0, inf)'}")
    return margins_of(lambda w: pi_frequency_response(Kp, Ti, Ts, w) * ss_frequency_response(A, B, C, Ts, w)
                      * np.exp(-1j * w * Ts * d), 1e-6 * w_hi, w_hi)
