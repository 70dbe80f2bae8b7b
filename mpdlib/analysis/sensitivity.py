"""Measurement channels, the design model's measurements and their sensitivities along the true trajectory.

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
regression (:mod:`~mpdlib.analysis.fisher`).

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

Sampling
--------
A :class:`Channel` is one pressure stream: its noise, sampling interval, delay,
flow gate (mud-pulse BHP needs ``q_in >= min_flow``) and outages.
:func:`sample_weights` turns the channels into the weights ``1/sigma^2`` of the
samples taken at each grid step (0 where none) and the delays in steps.

Units: SI (Pa, m, m^3/s, kg/m^3, s).
"""

from dataclasses import dataclass

import numpy as np

from mpdlib.model.friction import FrictionModel
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.studies.profiles import FlowProfile
from mpdlib.sensors.telemetry import check_windows
from mpdlib.validate import check_choice, check_positive, check_real

CHANNEL_KINDS = ("pout", "bhp", "sp")
"""Measurement channels: extraction-pump pressure, bottom-hole pressure, standpipe pressure."""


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
