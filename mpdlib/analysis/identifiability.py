"""Fisher information and Cramér–Rao bounds for level, density and friction of the design model.

The question is the thesis's: can the friction of the annulus be learned from
p_out and BHP at normal flows? An estimator's covariance answers it only for that
estimator and its tuning. The Cramér–Rao lower bound (CRLB) answers it for *any*
unbiased estimator, from the information the measurements carry.

Model and sensitivities
-----------------------
The design model of chapter 3 (:class:`~mpdlib.model.simplified.SimplifiedModel`) has the
state ``x = [h, rho_a, theta_f]`` (level, mean annulus density, friction
parameters). Its dynamics do not depend on the state::

    h(t_k) = h0 + sum_{j<=k} dt (q_in + q_f - q_out)_j / A,   rho_a, theta_f constant,

so ``x_k = x_0 + (a known function of the flows)`` and ``dx_k/dx_0 = I``
exactly. A measurement ``y_k = g(x_k, q_k) + v_k`` therefore has the
sensitivity ``dy_k/dx_0 = H(x_k, q_k)``, the measurement Jacobian of sections
5.1/5.2 evaluated on the true trajectory: exact, not a linearisation of the
dynamics (``tests/test_identifiability.py`` checks it by finite differences).
The measurements are bilinear in ``(h, rho_a)``, so the bound is the one of the
model linearised about the true trajectory, the usual CRLB of a nonlinear
regression.

Fisher information (constant parameters)
----------------------------------------
With Gaussian noise of standard deviation ``sigma_c`` on channel ``c``::

    I(t) = P0^-1 + sum_{c} sum_{k in S_c(t)} H_ck^T H_ck / sigma_c^2,     CRLB(t) = I(t)^-1

``S_c(t)`` is the set of samples of channel ``c`` that count at ``t``: sampled
on the channel's interval, not gated off (mud-pulse BHP needs ``q_in >=
min_flow``), not in an outage, and -- for the *real-time* bound -- already
arrived, i.e. stamped at or before ``t - delay_c``. For a batch estimate made
after the run (the *on-time* bound) the delay does not matter; for a real-time
estimate at ``t`` it does. ``P0^-1`` is the prior information (none for a
flat prior, the Fisher information proper). A known state (prior std 0) is left
out of the inversion and has zero bound.

Process noise (random-walk states)
----------------------------------
When states are random walks (``x_k = x_{k-1} + w_k``, ``w_k ~ N(0, Q dt)``)
the posterior CRLB of Tichavský, Muravchik and Nehorai (IEEE Trans. Signal
Process. 46(5), 1998) for a linear(ised) Gaussian system is the covariance of
the Kalman filter along the true trajectory::

    P_k^- = F P_{k-1}^+ F^T + Q_k      (k >= 1; P_0^- = P0)
    P_k^+ = (P_k^-^-1 + sum_c H_ck^T H_ck / sigma_c^2)^-1

(:func:`kalman_covariance`; the update is done one measurement row at a time,
which is the same in exact arithmetic). Step 0 is fused without a prediction,
as the runner's filter does. The real-time bound with delayed channels is that
recursion with every sample fused at its own stamp, but only once it has
arrived (:func:`realtime_covariance`) -- what the rollback fusion of
:mod:`mpdlib.estimation.fusion` computes.

Standpipe pressure
------------------
A third measurement is the pump (standpipe) pressure. Kaasa et al. (SPE Drilling
& Completion 27(1), 2012) use it in their simplified MPD hydraulics: the pump
pressure is the bottom-hole pressure plus the friction down the drill string and
through the bit, minus the hydrostatic column in the string. In the design model,
with the string full of the same mud (density ``rho_a``)::

    p_sp = p_bhp(x, q_in) - rho_a g d + F_s(q_in; theta_s)

``F_s`` (string and bit nozzles, a :class:`~mpdlib.model.friction.FrictionModel`,
linear by default) is unknown in general: its parameters ``theta_s`` join the
state (:class:`IdentModel`). The high-fidelity well outputs ``p_standpipe``.

Units: SI inside (Pa, m, m^3/s, kg/m^3); :func:`from_study` takes the runner's
edge-unit parameters.
"""

import math
from dataclasses import dataclass, field

import numpy as np

from mpdlib import units
from mpdlib.model.friction import Q_REF, FrictionModel, Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.studies.profiles import FlowProfile, make_profile
from mpdlib.sensors.telemetry import check_windows
from mpdlib.validate import check_choice, check_positive, check_real

CHANNEL_KINDS = ("pout", "bhp", "sp")
"""Measurement channels: extraction-pump pressure, bottom-hole pressure, standpipe pressure."""

NOISE_MODES = ("ekf", "plant", "none")


# --------------------------------------------------------------------------- channels
@dataclass(frozen=True)
class Channel:
    """One pressure measurement stream (SI).

    Parameters
    ----------
    kind : {"pout", "bhp", "sp"}
    sigma : float
        Noise standard deviation, Pa.
    interval_s : float
        Sampling interval, s (a whole multiple of the grid step).
    delay_s : float
        Delay between sampling and arrival, s (a whole multiple of the grid step).
    min_flow : float
        The sample is not sent when ``q_in`` at its sampling time is below this, m^3/s.
    outages : tuple of (t0, t1)
        Samples stamped in ``[t0, t1)`` are lost.
    """

    kind: str
    sigma: float
    interval_s: float = 1.0
    delay_s: float = 0.0
    min_flow: float = 0.0
    outages: tuple = ()

    def __post_init__(self):
        check_choice("channel kind", self.kind, CHANNEL_KINDS)
        check_positive(f"sigma ({self.kind})", self.sigma, "Pa")
        check_positive(f"interval_s ({self.kind})", self.interval_s, "s")
        check_real(f"delay_s ({self.kind})", self.delay_s, lo=0.0, unit="s")
        check_real(f"min_flow ({self.kind})", self.min_flow, lo=0.0, unit="m^3/s")
        object.__setattr__(self, "outages", check_windows(f"outages ({self.kind})", self.outages))

    def steps(self, dt):
        """``(interval, delay)`` in grid steps; refuses values that are not whole multiples of ``dt``."""
        out = []
        for name, v, lo in (("interval_s", self.interval_s, 1), ("delay_s", self.delay_s, 0)):
            n = v / dt
            if abs(n - round(n)) > 1e-9 or round(n) < lo:
                raise ValueError(f"{name} = {v:g} s of channel {self.kind!r} must be a whole multiple "
                                 f"(>= {lo}) of the step dt = {dt:g} s")
            out.append(int(round(n)))
        return tuple(out)


# --------------------------------------------------------------------------- model
class IdentModel:
    """The design model's measurements as functions of the (augmented) state.

    State ``x = [h, rho_a, theta_f, theta_s]``: level (m), mean annulus density
    (kg/m^3), the annulus friction parameters of ``model.friction`` and, when
    ``string_friction`` is given, the parameters of the drill-string and bit
    friction seen in the standpipe pressure (module docstring).

    Parameters
    ----------
    model : mpdlib.model.simplified.SimplifiedModel
    string_friction : mpdlib.model.friction.FrictionModel, optional
        Needed for the ``"sp"`` channel.
    """

    def __init__(self, model, string_friction=None):
        if not isinstance(model, SimplifiedModel):
            raise ValueError(f"model = {model!r} must be a mpdlib.model.simplified.SimplifiedModel")
        if string_friction is not None and not isinstance(string_friction, FrictionModel):
            raise ValueError(f"string_friction = {string_friction!r} must be a mpdlib.model.friction.FrictionModel")
        self.model = model
        self.well = model.well
        self.friction = model.friction
        self.string = string_friction
        self.nf = self.friction.n
        self.ns = 0 if string_friction is None else string_friction.n
        self.n = 2 + self.nf + self.ns
        self.i_fric = slice(2, 2 + self.nf)
        self.i_string = slice(2 + self.nf, self.n)
        self.names = (("h", "rho_a") + tuple(self.friction.names)
                      + (() if string_friction is None else tuple(f"s_{n}" for n in string_friction.names)))
        self.scale = np.r_[1.0, 1.0, self.friction.scale,
                           [] if string_friction is None else string_friction.scale]

    def _need_string(self, kind):
        if kind == "sp" and self.string is None:
            raise ValueError("channel 'sp' (standpipe) needs an IdentModel with string_friction")

    def measure(self, kind, x, q_in):
        """Noise-free measurement of channel ``kind`` at state ``x`` and main-pump flow ``q_in``, Pa."""
        check_choice("channel kind", kind, CHANNEL_KINDS)
        self._need_string(kind)
        x = np.asarray(x, dtype=float)
        xm = x[:2 + self.nf]
        if kind == "pout":
            return self.model.p_out(xm)
        bhp = self.model.bhp(xm, q_in)
        if kind == "bhp":
            return bhp
        return bhp - x[1] * self.well.g * self.well.d + self.string.value(q_in, x[self.i_string])

    def rows(self, kind, x, q_in):
        """Measurement Jacobians ``d y / d x`` along a trajectory ``x`` (``(N, n)``), shape ``(N, n)``.

        The p_out and BHP rows are the design model's own
        (:meth:`SimplifiedModel.H_pout <mpdlib.model.simplified.SimplifiedModel.H_pout>`,
        :meth:`~mpdlib.model.simplified.SimplifiedModel.H_bhp`); the standpipe row is
        the BHP row minus ``g d`` in the density column, plus ``phi_s(q)``.
        """
        check_choice("channel kind", kind, CHANNEL_KINDS)
        self._need_string(kind)
        x = np.atleast_2d(np.asarray(x, dtype=float))
        q = np.broadcast_to(np.asarray(q_in, dtype=float), x.shape[:1])
        R = np.zeros((x.shape[0], self.n))
        xm = x[:, :2 + self.nf]
        if kind == "pout":
            R[:, :2 + self.nf] = self.model.H_pout(xm)
            return R
        R[:, :2 + self.nf] = self.model.H_bhp(xm, q)
        if kind == "sp":
            R[:, 1] -= self.well.g * self.well.d
            R[:, self.i_string] = self.string.basis(q)
        return R


# --------------------------------------------------------------------------- trajectory
@dataclass
class Trajectory:
    """True trajectory on the grid ``t_k = k dt`` (SI).

    ``u[k]`` are the flows ``(q_in, q_out, q_fill)`` held over ``(t_{k-1}, t_k]``,
    taken from the profile at ``t_{k-1}`` (``u[0]`` at ``t = 0``), and the
    measurements at ``t_k`` see ``u[k, 0]`` -- the runner's convention.
    """

    t: np.ndarray
    u: np.ndarray
    x: np.ndarray
    dt: float


def profile_flows(profile, t):
    """Flows ``(q_in, q_out, q_fill)`` of a :class:`FlowProfile` at times ``t`` (vectorised ``at``), m^3/s."""
    return np.column_stack([np.interp(t, profile.t, profile.q[:, j]) for j in range(3)])


def trajectory(ident, x0, profile, t_end, dt=1.0):
    """Integrate the design model's level from ``x0`` under ``profile`` (exact for zero-order-hold flows).

    Raises
    ------
    ValueError
        If the level leaves the riser ``(0, h_r)``, or the grid does not fit ``t_end``.
    """
    if not isinstance(profile, FlowProfile):
        raise ValueError(f"profile = {profile!r} must be a mpdlib.studies.profiles.FlowProfile")
    dt = check_real("dt", dt, lo=0.0, hi=60.0, lo_open=True, unit="s")
    t_end = check_real("t_end", t_end, lo=0.0, hi=1e6, lo_open=True, unit="s")
    n = t_end / dt
    if abs(n - round(n)) > 1e-9:
        raise ValueError(f"t_end = {t_end:g} s must be a whole multiple of dt = {dt:g} s")
    x0 = np.asarray(x0, dtype=float)
    if x0.shape != (ident.n,):
        raise ValueError(f"x0 has shape {x0.shape}; expected ({ident.n},) for states {ident.names}")
    N = int(round(n)) + 1
    t = np.arange(N) * dt
    u = profile_flows(profile, np.maximum(t - dt, 0.0))
    if ident.model.system == "agr" and np.any(u[:, 2] != 0):
        raise ValueError("q_fill is not zero in an AGR profile; allowed value 0 (no fill pump)")
    dh = dt * (u[:, 0] + u[:, 2] - u[:, 1]) / ident.well.A
    dh[0] = 0.0
    x = np.tile(x0, (N, 1))
    x[:, 0] = x0[0] + np.cumsum(dh)
    bad = np.flatnonzero((x[:, 0] <= 0.0) | (x[:, 0] >= ident.well.h_r))
    if bad.size:
        k = int(bad[0])
        raise ValueError(f"mud level h = {x[k, 0]:.2f} m at t = {t[k]:g} s leaves the riser; allowed range "
                         f"(0, {ident.well.h_r:g}) m above the extraction pump")
    return Trajectory(t, u, x, dt)


def sensitivities(ident, traj, kinds):
    """``dy_k / dx_0`` for each channel kind: array ``(N, m, n)``; exact for the design model.

    Because ``dx_k/dx_0 = I`` (module docstring), this is ``H(x_k, q_k)``.
    """
    return np.stack([ident.rows(k, traj.x, traj.u[:, 0]) for k in kinds], axis=1)


def sample_weights(channels, traj):
    """Weights ``1/sigma^2`` of the samples taken at each step (0 where none), ``(N, m)``, and delays in steps."""
    N = traj.t.size
    W = np.zeros((N, len(channels)))
    delays = []
    k = np.arange(N)
    for j, c in enumerate(channels):
        every, delay = c.steps(traj.dt)
        take = (k % every == 0) & (traj.u[:, 0] >= c.min_flow)
        for t0, t1 in c.outages:
            take &= ~((traj.t >= t0) & (traj.t < t1))
        W[take, j] = 1.0 / c.sigma ** 2
        delays.append(delay)
    return W, np.array(delays, dtype=int)


# --------------------------------------------------------------------------- core (generic, SI or scaled)
def information_increments(H, w):
    """Per-step information ``sum_m w_km H_km^T H_km``: ``H (..., N, m, n)``, ``w (..., N, m)`` -> ``(..., N, n, n)``."""
    return np.einsum("...kmi,...km,...kmj->...kij", H, w, H)


def fisher_information(H, w, prior_info=None, delays=None):
    """Cumulative Fisher information ``I_k`` after each step, ``(..., N, n, n)``.

    With ``delays`` (steps, one per channel) the information at step ``t`` holds
    only the samples that have arrived by then: channel ``c``'s samples stamped
    at or before ``t - delays[c]`` (the real-time information; without process
    noise it is the on-time information shifted by each channel's delay).
    ``prior_info`` (``(..., n, n)``) is added to every step.
    """
    H, w = np.asarray(H, float), np.asarray(w, float)
    if delays is None or not np.any(np.asarray(delays)):
        I = np.cumsum(information_increments(H, w), axis=-3)
    else:
        delays = np.asarray(delays, dtype=int)
        N = H.shape[-3]
        I = 0.0
        for c, d in enumerate(delays):
            Ic = np.cumsum(information_increments(H[..., c:c + 1, :], w[..., c:c + 1]), axis=-3)
            if d:
                Ic = np.concatenate([np.zeros_like(Ic[..., :min(d, N), :, :]), Ic[..., :N - min(d, N), :, :]],
                                    axis=-3)
            I = I + Ic
    if prior_info is not None:
        I = I + np.asarray(prior_info, float)[..., None, :, :]
    return I


def crlb(I, rcond=1e-12):
    """``I^-1`` for a stack of information matrices; NaN where ``I`` is singular (relative ``rcond``)."""
    I = np.asarray(I, dtype=float)
    d = np.sqrt(np.clip(np.einsum("...ii->...i", I), 0.0, None))
    ok_d = d > 0
    s = np.where(ok_d, d, 1.0)
    J = I / (s[..., :, None] * s[..., None, :])  # unit diagonal: the condition is that of the correlation
    ev = np.linalg.eigvalsh(J)
    ok = np.all(ok_d, axis=-1) & (ev[..., 0] > rcond * ev[..., -1])
    Jr = np.where(ok[..., None, None], J, np.eye(I.shape[-1]))
    C = np.linalg.inv(Jr) / (s[..., :, None] * s[..., None, :])
    return np.where(ok[..., None, None], C, np.nan)


def _scalar_updates(P, H, w):
    """Fuse the rows ``H (..., m, n)`` with weights ``w (..., m)`` one at a time (w = 0 skips)."""
    for j in range(H.shape[-2]):
        h, ww = H[..., j, :], w[..., j]
        Ph = np.einsum("...ij,...j->...i", P, h)
        s = 1.0 + ww * np.einsum("...i,...i->...", h, Ph)
        P = P - (ww / s)[..., None, None] * (Ph[..., :, None] * Ph[..., None, :])
    return 0.5 * (P + np.swapaxes(P, -1, -2))


def _predict(P, F, Q):
    if F is not None:
        P = F @ P @ np.swapaxes(F, -1, -2)
    return P + Q


def kalman_covariance(P0, Q, H, w, F=None):
    """Kalman-filter covariance after each step's update, ``(..., N, n, n)`` (the posterior CRLB).

    Step ``k``: predict ``P <- F P F^T + Q`` (only for ``k >= 1``), then fuse
    the rows ``H[..., k, :, :]`` with weights ``w[..., k, :]`` (``1/sigma^2``,
    0 for no sample).

    Parameters
    ----------
    P0 : array (..., n, n)
        Prior covariance at step 0, before its measurements.
    Q : array (..., n, n)
        Process-noise covariance per step.
    H : array (..., N, m, n)
    w : array (..., N, m)
    F : array (..., n, n), optional
        State-transition matrix (identity when omitted, as for the design model).
    """
    H, w = np.asarray(H, float), np.asarray(w, float)
    N = H.shape[-3]
    P = np.broadcast_to(np.asarray(P0, float), H.shape[:-3] + H.shape[-1:] * 2).copy()
    Q = np.asarray(Q, float)
    out = np.empty(H.shape[:-3] + (N,) + H.shape[-1:] * 2)
    for k in range(N):
        if k:
            P = _predict(P, F, Q)
        P = _scalar_updates(P, H[..., k, :, :], w[..., k, :])
        out[..., k, :, :] = P
    return out


def realtime_covariance(P0, Q, H, w, delays, F=None, full=None, at=None):
    """Covariance at each step ``t`` from the samples that have arrived by ``t`` (the real-time bound).

    A sample of channel ``c`` stamped at step ``s`` counts at ``t`` when
    ``s + delays[c] <= t``; it is fused at its stamp ``s``. With ``D`` the
    largest delay, the covariance at ``t`` is the full (on-time) one at ``t - D``,
    which every channel's samples up to then have reached, propagated over
    ``t - D + 1 .. t`` with only the samples that have arrived. ``full`` is the
    on-time covariance if already computed. ``at`` (step indices) restricts the
    result to those steps, ``(..., len(at), n, n)``.
    """
    delays = np.asarray(delays, dtype=int)
    H, w = np.asarray(H, float), np.asarray(w, float)
    if full is None:
        full = kalman_covariance(P0, Q, H, w, F)
    D = int(delays.max()) if delays.size else 0
    N, n = H.shape[-3], H.shape[-1]
    steps = np.arange(N) if at is None else np.asarray(at, dtype=int)
    if steps.ndim != 1 or np.any((steps < 0) | (steps >= N)):
        raise ValueError(f"at = {at!r} must be step indices in [0, {N - 1}]")
    if D == 0:
        return full if at is None else full[..., steps, :, :]
    Q = np.asarray(Q, float)
    idx = steps - D
    P0b = np.broadcast_to(np.asarray(P0, float), full.shape[:-3] + (n, n))
    P = np.where((idx >= 0)[:, None, None], full[..., np.clip(idx, 0, None), :, :], P0b[..., None, :, :])
    Qe = Q[..., None, :, :] if Q.ndim > 2 else Q
    Fe = None if F is None else (np.asarray(F, float)[..., None, :, :] if np.ndim(F) > 2 else F)
    for i in range(1, D + 1):
        j = idx + i
        jc = np.clip(j, 0, None)
        Pp = _predict(P, Fe, Qe)
        P = np.where((j >= 1)[:, None, None], Pp, P)
        use = np.flatnonzero(i <= D - delays)
        if use.size:
            Hj = H[..., jc, :, :][..., use, :]
            wj = np.where((j >= 0)[:, None], w[..., jc, :], 0.0)[..., use]
            P = _scalar_updates(P, Hj, wj)
    return P


# --------------------------------------------------------------------------- experiments
@dataclass
class Bound:
    """The bound on the state ``x(t)`` along a run, physical units.

    Attributes
    ----------
    t : array (K,)
        Times of the bound: every grid step, or those asked for (``times``).
    P : array (K, n, n)
        CRLB of ``x(t)`` (the covariance below which no unbiased estimator's can
        lie); NaN where the information is singular.
    ident : IdentModel
    traj : Trajectory
    realtime : bool
        Whether only arrived samples count at each ``t``.
    steps : array (K,)
        Grid-step index of each time.
    """

    t: np.ndarray
    P: np.ndarray
    ident: IdentModel
    traj: Trajectory
    realtime: bool = True
    steps: np.ndarray = None

    def std(self, name):
        """Bound on the standard deviation of one state, ``(N,)``."""
        if name not in self.ident.names:
            raise ValueError(f"state {name!r} is not one of {self.ident.names}")
        i = self.ident.names.index(name)
        return np.sqrt(self.P[:, i, i])

    def friction_std(self, q=Q_REF, q0=None):
        """Bound on the std of the annulus friction ``F(q)`` at flow ``q`` (m^3/s), Pa, ``(N,)``.

        With ``q0``, the bound on the friction increment ``F(q) - F(q0)`` instead.
        """
        phi = self.ident.friction.basis(q)
        if q0 is not None:
            phi = phi - self.ident.friction.basis(q0)
        C = self.P[:, self.ident.i_fric, self.ident.i_fric]
        return np.sqrt(np.einsum("i,kij,j->k", phi, C, phi))

    def friction_true(self, q=Q_REF):
        """True annulus friction at ``q``, Pa (constant along the run)."""
        return self.ident.friction.value(q, self.traj.x[0, self.ident.i_fric])

    def friction_rel(self, q=Q_REF):
        """Bound on the std of ``F(q)`` relative to its true value, ``(N,)``."""
        return self.friction_std(q) / self.friction_true(q)

    def index(self, t):
        """Index of the grid step at (or just before) time ``t``."""
        return int(np.clip(np.searchsorted(self.t, t + 1e-9 * self.traj.dt, side="right") - 1, 0, self.t.size - 1))

    def time_to(self, rel, q=Q_REF):
        """First time after which the relative friction bound stays at or below ``rel``; NaN if never."""
        r = self.friction_rel(q)
        above = np.flatnonzero(~(r <= rel))
        if above.size == 0:
            return float(self.t[0])
        k = int(above[-1]) + 1
        return float(self.t[k]) if k < self.t.size else math.nan


@dataclass
class Experiment:
    """An identification experiment: truth, flows, measurements, prior and process noise (SI).

    Parameters
    ----------
    ident : IdentModel
    x0 : array (n,)
        True initial state.
    profile : FlowProfile
    channels : sequence of Channel
    t_end, dt : float
        Horizon and grid step, s.
    P0_std : array (n,), optional
        Prior standard deviations; 0 makes a state known, ``inf`` (or ``None``
        for all) gives it a flat prior. A flat prior needs zero process noise.
    q_std : array (n,), optional
        Random-walk intensities per sqrt(s) (``Q = diag(q_std^2) dt``); ``None`` or
        zeros: the states are constant, and the bound is the Fisher information's.
    """

    ident: IdentModel
    x0: np.ndarray
    profile: FlowProfile
    channels: tuple
    t_end: float
    dt: float = 1.0
    P0_std: np.ndarray = None
    q_std: np.ndarray = None
    _cache: dict = field(default_factory=dict, repr=False, compare=False)

    def __post_init__(self):
        n = self.ident.n
        self.channels = tuple(self.channels)
        if not self.channels:
            raise ValueError("channels is empty; give at least one Channel")
        for c in self.channels:
            if not isinstance(c, Channel):
                raise ValueError(f"channel {c!r} is not a mpdlib.analysis.identifiability.Channel")
            self.ident._need_string(c.kind)
        self.x0 = np.asarray(self.x0, dtype=float)
        p = np.full(n, np.inf) if self.P0_std is None else np.asarray(self.P0_std, dtype=float)
        q = np.zeros(n) if self.q_std is None else np.asarray(self.q_std, dtype=float)
        for name, v in (("P0_std", p), ("q_std", q)):
            if v.shape != (n,):
                raise ValueError(f"{name} has shape {v.shape}; expected ({n},) for states {self.ident.names}")
            if np.any(np.isnan(v)) or np.any(v < 0):
                raise ValueError(f"{name} = {v.tolist()} must hold non-negative values (inf: flat prior)")
        if np.any(np.isinf(q)):
            raise ValueError(f"q_std = {q.tolist()} must be finite")
        if np.any(np.isinf(p)) and np.any(q > 0):
            raise ValueError("a flat prior (P0_std = inf) needs q_std = 0 on every state; give a finite P0_std")
        self.P0_std, self.q_std = p, q

    # pieces -------------------------------------------------------------------------
    def arrays(self):
        """``(traj, H, w, delays)``: trajectory, sensitivities, weights and delays (cached)."""
        if "arrays" not in self._cache:
            traj = trajectory(self.ident, self.x0, self.profile, self.t_end, self.dt)
            H = sensitivities(self.ident, traj, [c.kind for c in self.channels])
            w, delays = sample_weights(self.channels, traj)
            self._cache["arrays"] = (traj, H, w, delays)
        return self._cache["arrays"]

    @property
    def stochastic(self):
        """Whether any state is a random walk (the Kalman recursion is then needed)."""
        return bool(np.any(self.q_std > 0))

    def run(self, realtime=True, times=None):
        """The bound along the run; see :func:`evaluate`."""
        return evaluate([self], realtime, times)[0]


def _steps(traj, times):
    if times is None:
        return np.arange(traj.t.size)
    t = np.atleast_1d(np.asarray(times, dtype=float))
    k = np.rint(t / traj.dt).astype(int)
    if np.any(np.abs(k * traj.dt - t) > 1e-9 * max(1.0, traj.dt)) or np.any((k < 0) | (k >= traj.t.size)):
        raise ValueError(f"times = {t.tolist()} must be grid times in [0, {traj.t[-1]:g}] s (steps of "
                         f"{traj.dt:g} s)")
    return k


def _bounds_constant(exps, realtime, times):
    """Fisher information path (no process noise), one experiment at a time (exact for flat priors)."""
    out = []
    for e in exps:
        traj, H, w, delays = e.arrays()
        ks = _steps(traj, times)
        S = e.ident.scale
        free = e.P0_std > 0
        Hs = (H * S)[..., free]
        prior = np.diag(np.where(np.isinf(e.P0_std), 0.0, 1.0 / np.where(free, e.P0_std / S, 1.0) ** 2)[free])
        I = fisher_information(Hs, w, prior, delays if realtime else None)[ks]
        Cf = crlb(I)
        C = np.zeros(I.shape[:-2] + (e.ident.n, e.ident.n))
        C[np.ix_(np.arange(C.shape[0]), free, free)] = Cf
        C = C * np.outer(S, S)
        out.append(Bound(traj.t[ks], C, e.ident, traj, realtime, ks))
    return out


def _bounds_stochastic(exps, realtime, times):
    """Kalman-covariance path, batched over experiments of equal shape."""
    arrs = [e.arrays() for e in exps]
    ks = _steps(arrs[0][0], times)
    S = np.stack([e.ident.scale for e in exps])
    H = np.stack([a[1] for a in arrs]) * S[:, None, None, :]
    w = np.stack([a[2] for a in arrs])
    delays = arrs[0][3]
    P0 = np.stack([np.diag((e.P0_std / e.ident.scale) ** 2) for e in exps])
    Q = np.stack([np.diag((e.q_std / e.ident.scale) ** 2 * e.dt) for e in exps])
    full = kalman_covariance(P0, Q, H, w)
    P = realtime_covariance(P0, Q, H, w, delays, full=full, at=ks) if realtime else full[:, ks]
    P = P * (S[:, None, :, None] * S[:, None, None, :])
    return [Bound(a[0].t[ks], P[i], e.ident, a[0], realtime, ks) for i, (e, a) in enumerate(zip(exps, arrs))]


def evaluate(experiments, realtime=True, times=None):
    """Bounds of several experiments (a list of :class:`Bound`).

    ``realtime=True``: at each ``t`` only the samples that have arrived count;
    ``False``: every sample counts from its stamp (the on-time / batch bound).
    ``times`` (grid times, s) limits the result to those times, which makes a
    real-time bound with long delays much cheaper; default every step.
    Experiments with random-walk states are batched together when they share
    the grid, the state size, the channel kinds and the delays.
    """
    experiments = list(experiments)
    result = [None] * len(experiments)
    groups = {}
    for i, e in enumerate(experiments):
        if not isinstance(e, Experiment):
            raise ValueError(f"experiments[{i}] = {e!r} is not an Experiment")
        if not e.stochastic:
            result[i] = _bounds_constant([e], realtime, times)[0]
            continue
        traj, H, w, delays = e.arrays()
        key = (H.shape, tuple(delays), tuple(c.kind for c in e.channels))
        groups.setdefault(key, []).append(i)
    for idx in groups.values():
        for i, b in zip(idx, _bounds_stochastic([experiments[i] for i in idx], realtime, times)):
            result[i] = b
    return result


# --------------------------------------------------------------------------- from the runner's parameters
def from_study(process_noise="ekf", profile=None, sigma_sp_bar=None, sp_interval_s=1.0, string_fa=None,
               string_std_rel=0.5, **params):
    """The experiment behind :func:`mpdlib.studies.estimation.run_study` with the same parameters.

    The truth, flows, sensors and the EKF's prior come from
    :class:`~mpdlib.studies.estimation.StudyConfig` (edge units); only the design plant is
    supported. The prior is the EKF's initial covariance (its ``P0``).

    Parameters
    ----------
    process_noise : {"ekf", "plant", "none"}
        ``"ekf"``: the EKF's random walks (``q_h_m``, ``q_rho_kgm3``,
        ``q_fric_bar``), so the bound is the EKF's own covariance along the true
        trajectory; ``"plant"``: the design plant's (its flow disturbance
        ``plant_sigma_q_lpm`` on the level and ``plant_sigma_rho_kgm3`` on the
        density; constant friction), the bound for the true system; ``"none"``.
    profile : FlowProfile, optional
        Flows instead of the named ``flow_profile``.
    sigma_sp_bar : float, optional
        Adds the standpipe channel (every ``sp_interval_s``, by cable, no delay)
        with this noise; needs ``string_fa``.
    string_fa : float, optional
        True linear drill-string and bit friction factor, Pa/(m^3/s).
    string_std_rel : float
        Prior std of ``string_fa`` relative to its value (0: known).
    **params
        :func:`~mpdlib.studies.estimation.run_study` parameters.
    """
    from mpdlib.studies.estimation import StudyConfig

    check_choice("process_noise", process_noise, NOISE_MODES)
    cfg = StudyConfig.from_params(**params)
    if cfg.plant != "design" or cfg.design_model != "incompressible" or cfg.estimator_kind != "ekf":
        raise ValueError("from_study supports plant = 'design', design_model = 'incompressible' and "
                         "estimator_kind = 'ekf' only")
    well = cfg.well()
    if profile is None:
        profile = make_profile(cfg.flow_profile, cfg.system, well.q_max, cfg.flow_scale)
    elif not isinstance(profile, FlowProfile):
        raise ValueError(f"profile = {profile!r} must be a mpdlib.studies.profiles.FlowProfile or None")
    fr = cfg.friction_model()
    model = SimplifiedModel(cfg.system, well, fr)
    ekf = cfg.estimator(model, profile.at(0.0)[0])
    P0_std = np.sqrt(np.diag(ekf.P_phys))
    q_ekf = np.sqrt(np.diag(ekf.Q) / cfg.dt_s) * ekf.scale
    truth = cfg.truth()
    x0 = np.r_[truth.h, truth.rho_a, fr.from_linear(truth.F_a)]
    q_plant = np.r_[units.lpm_to_m3s(cfg.plant_sigma_q_lpm) * math.sqrt(cfg.dt_s) / well.A,
                    cfg.plant_sigma_rho_kgm3, np.zeros(fr.n)]
    q_std = {"ekf": q_ekf, "plant": q_plant, "none": np.zeros(model.n)}[process_noise]
    sc = cfg.sensors()
    channels = [Channel("pout", sc.sigma_pout, cfg.dt_s, 0.0, 0.0, sc.pout_outages),
                Channel("bhp", sc.sigma_bhp, sc.bhp_interval_s, sc.bhp_delay_s, sc.bhp_min_flow, sc.bhp_outages)]
    string = None
    if sigma_sp_bar is not None:
        if string_fa is None:
            raise ValueError("sigma_sp_bar is given but string_fa is None: the standpipe channel needs the "
                             "drill-string and bit friction factor in Pa/(m^3/s)")
        check_positive("string_fa", string_fa, "Pa/(m^3/s)")
        check_real("string_std_rel", string_std_rel, lo=0.0)
        string = Linear()
        channels.append(Channel("sp", units.bar_to_pa(check_positive("sigma_sp_bar", sigma_sp_bar, "bar")),
                                sp_interval_s))
        x0 = np.r_[x0, string_fa]
        P0_std = np.r_[P0_std, string_std_rel * string_fa]
        q_s = {"ekf": units.bar_to_pa(cfg.q_fric_bar) / Q_REF if string_std_rel > 0 else 0.0,
               "plant": 0.0, "none": 0.0}[process_noise]
        q_std = np.r_[q_std, q_s]
    elif string_fa is not None:
        raise ValueError("string_fa is only used with sigma_sp_bar (the standpipe channel)")
    return Experiment(IdentModel(model, string), x0, profile, channels, cfg.t_end_s, cfg.dt_s, P0_std, q_std)


def friction_bound(realtime=True, times=None, **kw):
    """:func:`from_study` followed by :meth:`Experiment.run`."""
    return from_study(**kw).run(realtime, times)


# --------------------------------------------------------------------------- excitation profiles
EXCITATIONS = ("sine", "square")


def excitation_profile(kind, amplitude_lpm, period_s, t_end_s, q_mean_lpm=1000.0, level="hold",
                       system="agr", q_max_lpm=2000.0, dt_s=1.0):
    """A :class:`FlowProfile` with ``q_in`` oscillating about ``q_mean_lpm``.

    Parameters
    ----------
    kind : {"sine", "square"}
        Sinusoid, or a square wave (steps of one grid step, first half-period up).
    amplitude_lpm, period_s : float
        Amplitude (0 holds ``q_in`` constant) and period.
    level : {"hold", "free"}
        ``"hold"``: ``q_out = q_in``, the level stays put (friction excitation
        only); ``"free"``: ``q_out`` stays at ``q_mean_lpm`` and the level swings.
    """
    check_choice("excitation", kind, EXCITATIONS)
    check_choice("level", level, ("hold", "free"))
    a = check_real("amplitude_lpm", amplitude_lpm, lo=0.0, unit="l/min")
    P = check_positive("period_s", period_s, "s")
    T = check_positive("t_end_s", t_end_s, "s")
    qm = check_real("q_mean_lpm", q_mean_lpm, lo=a, unit="l/min (at least the amplitude)")
    dt = check_positive("dt_s", dt_s, "s")
    if P < 4 * dt:
        raise ValueError(f"period_s = {P:g} s is shorter than four steps of dt_s = {dt:g} s")
    if kind == "sine":
        t = np.arange(0.0, T + dt / 2, dt)
        q = qm + a * np.sin(2 * np.pi * t / P)
    else:
        edges = np.arange(0.0, T + P / 2, P / 2)
        t, q = [0.0], [qm + a]
        for i, e in enumerate(edges[1:], start=1):
            lvl = qm + (a if i % 2 == 0 else -a)
            t += [e, e + dt]
            q += [q[-1], lvl]
        t, q = np.array(t), np.array(q)
        keep = np.r_[True, np.diff(t) > 0]
        t, q = t[keep], q[keep]
    q_out = q if level == "hold" else np.full_like(q, qm)
    table = np.column_stack([t, q, q_out, np.zeros_like(q)])
    return FlowProfile(table, units.lpm_to_m3s(q_max_lpm), system)
