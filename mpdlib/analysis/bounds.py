"""Identification experiments and their Cramér–Rao bounds along a run (physical units).

An :class:`Experiment` is the truth, the flows, the measurement channels, the
prior and the process noise of one run of the design model. :func:`evaluate`
turns experiments into :class:`Bound` objects, the CRLB of the state ``x(t)`` at
every grid step (or at chosen times):

* without process noise, through the Fisher information
  (:func:`~mpdlib.analysis.fisher.fisher_information`, :func:`~mpdlib.analysis.fisher.crlb`),
  one experiment at a time; this is exact for flat priors, and a known state
  (prior std 0) is left out of the inversion and has zero bound;
* with random-walk states, through the Kalman covariance
  (:func:`~mpdlib.analysis.fisher.kalman_covariance`,
  :func:`~mpdlib.analysis.fisher.realtime_covariance`), batched over
  experiments that share the grid, the state size, the channel kinds and the
  delays.

Both work in the scaled states ``x / scale`` of :class:`~mpdlib.analysis.sensitivity.IdentModel`
(friction parameters are ~1e7 in SI) and return the bound in SI. *Real-time*
(the default): at each ``t`` only the samples that have arrived count; *on-time*:
every sample counts from its stamp (a batch estimate after the run).

Units: SI (Pa, m, m^3/s, kg/m^3, s).
"""

import math
from dataclasses import dataclass, field

import numpy as np

from mpdlib.analysis.fisher import crlb, fisher_information, kalman_covariance, realtime_covariance
from mpdlib.analysis.sensitivity import Channel, IdentModel, Trajectory, sample_weights, sensitivities, trajectory
from mpdlib.model.friction import Q_REF
from mpdlib.studies.profiles import FlowProfile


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
                raise ValueError(f"channel {c!r} is not a mpdlib.analysis.sensitivity.Channel")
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
