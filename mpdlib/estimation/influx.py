"""Kick and loss detection from the riser volume balance: a Kalman filter with an unknown inflow, and a CUSUM.

Why the riser level. In a dual-gradient well the riser mud level is measured
every second through p_out (eq. 3.3 / 3.6 is linear in ``h``), and the pumps give
what the level should do (eq. 3.2 / 3.5). Fluid that enters or leaves the open
hole shows up as a level that moves against the pumps: "it is relatively easy to
detect ... by monitoring the volume of the riser fluid" (thesis, chapter 2). The
mud-pulse BHP is no help for speed: it arrives 30 s late, every 30 s, and not at
all below 400 l/min, so during a connection, when a kick is most likely, it is
silent. The detector therefore uses the pump flows and p_out only; the BHP stays
with the estimator of chapters 5-7.

The filter. A linear Kalman filter (filterpy's ``KalmanFilter``) on the state
``s = [h, q_r, q_x]``: the level, the return flow that reaches the riser, and an
unknown inflow (influx positive, loss negative). Over a step ``dt`` with the pump
flows held,

.. math::

    q_{r,k+1} &= a\\,q_{r,k} + (1 - a)\\,q_{in,k}, \\qquad a = e^{-dt/τ} \\\\
    h_{k+1} &= h_k + \\frac{dt}{A}\\Big(\\tfrac{q_{r,k} + q_{r,k+1}}{2} + q_{x,k} + q_{f,k} - q_{out,k}\\Big) \\\\
    q_{x,k+1} &= q_{x,k} + w_k

with eq. 3.2 / 3.5 (:meth:`~mpdlib.model.simplified.SimplifiedModel.dhdt`) for the
level and the first-order bit-flow lag ``τ`` of the compressible model
(:func:`~mpdlib.model.compressible.default_tau`), which is what the well's
compressibility does to the return flow after a change of the main pump. The
measurement is p_out by eq. 3.3 / 3.6 at the riser mud's density.

The test. A two-sided CUSUM (Page's test) on the normalised p_out innovations
``e_k = ν_k / sqrt(S_k)``: ``g+ = max(0, g+ + e - ν0)`` for a kick (the level rises
faster than the pumps say), ``g- = max(0, g- - e - ν0)`` for a loss. An alarm is
raised when ``g`` crosses the threshold ``H``, and cleared when ``g`` is back at zero
(so one excursion is one alarm). ``H`` is set on kick-free runs for a false-alarm
rate, never on kick runs. At an alarm the filter reports the inflow rate ``q_x``
with its std, and the volume since the onset (the last time ``g`` was zero) from
the level: ``V = A (h_t - h_t0) - \\int (q_r + q_f - q_out) dt``.

The gain does not depend on the data (the model is linear with constant ``F``,
``H``, ``Q`` and ``R``), so one covariance recursion serves any number of noise
realisations: :class:`VolumeBalanceFilter` runs ``R`` of them at once, with the
covariance from filterpy and the states updated together (``tests/test_influx.py``
checks every run against a plain filterpy filter).
"""

from dataclasses import dataclass

import numpy as np
from filterpy.kalman import KalmanFilter

from mpdlib.units import lpm_to_m3s
from mpdlib.validate import check_positive, check_real


@dataclass(frozen=True)
class DetectorTuning:
    """Noise and test parameters of the volume-balance detector (SI).

    Attributes
    ----------
    q_h : float
        Random walk of the level, m per sqrt(s): what the volume balance leaves out slowly.
    q_r : float
        Random walk of the return flow, m^3/s per sqrt(s).
    lag_error : float
        Relative error ``ε`` of the lag model after a change of the main pump: each step adds
        ``ε² Δq_ref |Δq_in|`` to the return flow's variance (``Δq_ref`` = 1000 l/min), so that a
        change of ``Δq_ref`` leaves the return flow uncertain by ``ε Δq_ref``, which dies out with the lag.
    q_x : float
        Random walk of the inflow, m^3/s per sqrt(s), in the rate estimator (the test's filter holds
        ``q_x = 0``).
    drift : float
        CUSUM reference value ``ν0`` (in innovation stds): the textbook half of the smallest mean shift to
        detect, here one innovation std.
    """

    q_h: float = 5.0e-4
    q_r: float = 1.0e-5
    lag_error: float = 0.5
    q_x: float = 1.0e-5
    drift: float = 0.5

    def __post_init__(self):
        for name in ("q_h", "q_r", "q_x"):
            check_real(name, getattr(self, name), lo=0.0, hi=1.0)
        check_real("lag_error", self.lag_error, lo=0.0, hi=5.0)
        check_real("drift", self.drift, lo=0.0, hi=10.0)


class VolumeBalanceFilter:
    """The riser volume-balance Kalman filter of the module docstring, for ``R`` noise realisations at once.

    Parameters
    ----------
    model : SimplifiedModel
        The design model: eq. 3.2 / 3.5 (``dhdt``) and eq. 3.3 / 3.6 (``p_out``, ``H_pout``).
    rho_riser : float
        Density of the riser mud in eq. 3.3 / 3.6, kg/m^3.
    tau : float
        Bit-flow lag, s.
    dt : float
        Step, s.
    sigma_pout : float
        p_out noise std, Pa.
    h0 : float or ndarray (R,)
        Initial level, m.
    q0 : float
        Initial (steady) main-pump flow, m^3/s.
    tuning : DetectorTuning
    inflow : bool
        Whether ``q_x`` is estimated (the rate estimator) or held at zero (the test's filter, hypothesis
        "no influx, no loss").
    h_std : float
        Initial std of the level, m.
    """

    Q_REF = lpm_to_m3s(1000.0)
    """``Δq_ref`` of :attr:`DetectorTuning.lag_error`, m^3/s (1000 l/min)."""

    def __init__(self, model, rho_riser, tau, dt, sigma_pout, h0, q0, tuning=None, inflow=True, h_std=1.0):
        self.model = model
        self.tuning = DetectorTuning() if tuning is None else tuning
        self.dt = check_positive("dt", dt, "s")
        self.tau = check_positive("tau", tau, "s")
        self.rho = check_real("rho_riser", rho_riser, lo=500.0, hi=3000.0, unit="kg/m^3")
        A = model.well.A
        a = np.exp(-self.dt / self.tau)
        # p_out = c + k h (eq. 3.3 / 3.6 at the riser density): the model's own value and row
        self.c = float(model.p_out(np.array([0.0, self.rho])))
        self.k = float(model.H_pout(np.array([0.0, self.rho]))[0])
        kf = KalmanFilter(dim_x=3, dim_z=1, dim_u=2)
        kf.F = np.array([[1.0, dt * (1.0 + a) / (2.0 * A), dt / A], [0.0, a, 0.0], [0.0, 0.0, 1.0]])
        kf.B = np.array([[dt * (1.0 - a) / (2.0 * A), dt / A], [1.0 - a, 0.0], [0.0, 0.0]])
        kf.H = np.array([[self.k, 0.0, 0.0]])
        kf.R = np.array([[float(sigma_pout) ** 2]])
        t = self.tuning
        qx = t.q_x if inflow else 0.0
        self.Q0 = np.diag([t.q_h ** 2, t.q_r ** 2, qx ** 2]) * dt
        kf.Q = self.Q0.copy()
        kf.P = np.diag([h_std ** 2, (1e-3 * max(q0, 1e-3)) ** 2, qx ** 2 * dt])
        self.kf = kf
        self.q_last = float(q0)
        h0 = np.atleast_1d(np.asarray(h0, dtype=float))
        self.x = np.vstack([h0, np.full(h0.shape, float(q0)), np.zeros(h0.shape)])   # (3, R)

    def _u(self, q_in, q_out, q_fill):
        """Input ``[q_in, q_fill - q_out]``; eq. 3.2 / 3.5 checks the fill pump (none in AGR)."""
        self.model.dhdt(0.0, 0.0, q_fill)
        return np.array([float(q_in), float(q_fill) - float(q_out)])

    def predict(self, q_in, q_out, q_fill=0.0):
        """Advance one step with the pump flows (m^3/s) held."""
        u = self._u(q_in, q_out, q_fill)
        self.kf.Q = self.Q0.copy()
        self.kf.Q[1, 1] += self.tuning.lag_error ** 2 * self.Q_REF * abs(float(q_in) - self.q_last)
        self.q_last = float(q_in)
        self.kf.predict(u=u)
        self.x = self.kf.F @ self.x + (self.kf.B @ u)[:, None]

    def update(self, p_out):
        """Fuse p_out (Pa, shape ``(R,)``; NaN: no sample in that run). Returns the normalised innovations."""
        z = np.atleast_1d(np.asarray(p_out, dtype=float))
        kf = self.kf
        S = float((kf.H @ kf.P @ kf.H.T + kf.R)[0, 0])
        nu = z - self.c - self.k * self.x[0]
        ok = np.isfinite(nu)
        if not ok.any():
            return np.full(nu.shape, np.nan)
        K = (kf.P @ kf.H.T)[:, 0] / S
        self.x[:, ok] += K[:, None] * nu[ok]
        kf.update(np.array([[float(z[ok][0])]]))    # the covariance (the state of kf is not used)
        return nu / np.sqrt(S)

    def std(self):
        """Std of ``[h, q_r, q_x]`` (shared by all runs)."""
        return np.sqrt(np.diag(self.kf.P))


def cusum(e, drift):
    """Two-sided CUSUM of normalised innovations ``e`` (shape ``(N,)`` or ``(N, R)``): ``(g+, g-)``.

    ``g+_k = max(0, g+_{k-1} + e_k - drift)``, ``g-_k = max(0, g-_{k-1} - e_k - drift)``; a NaN
    (no sample) leaves both unchanged.
    """
    e = np.asarray(e, dtype=float)
    gp, gm = np.zeros(e.shape), np.zeros(e.shape)
    a = b = np.zeros(e.shape[1:])
    for k in range(e.shape[0]):
        ek = e[k]
        fin = np.isfinite(ek)
        a = np.where(fin, np.maximum(0.0, a + np.where(fin, ek, 0.0) - drift), a)
        b = np.where(fin, np.maximum(0.0, b - np.where(fin, ek, 0.0) - drift), b)
        gp[k], gm[k] = a, b
    return gp, gm


def excursions(g):
    """Excursions of a CUSUM path ``g`` (N,): list of ``(start, end, peak)`` steps; start = last zero before.

    An excursion runs from a step where ``g`` is zero to the next step where it is zero again (or to the end).
    """
    g = np.asarray(g, dtype=float)
    pos = g > 0.0
    if not pos.any():
        return []
    d = np.diff(np.r_[0, pos.astype(int), 0])
    starts, ends = np.flatnonzero(d == 1), np.flatnonzero(d == -1)
    return [(int(s), int(e), float(g[s:e].max())) for s, e in zip(starts, ends)]


def peaks(g, start=0):
    """Peaks of the excursions of CUSUM path(s) ``g`` (N,) or (N, R) that begin at step ``start`` or later."""
    g = np.asarray(g, dtype=float)
    cols = g.reshape(g.shape[0], -1).T
    return np.array([p for c in cols for s, _, p in excursions(c) if s >= start], dtype=float)


def alarm_count(g, thresholds, start=0):
    """Number of alarms of CUSUM path(s) ``g`` for each threshold: excursions from ``start`` on that cross it."""
    pk = peaks(g, start)
    th = np.atleast_1d(np.asarray(thresholds, dtype=float))
    return np.array([(pk > h).sum() for h in th], dtype=int)


def tail_threshold(pk, days, rate, n_tail=20):
    """The threshold at which the excursion peaks ``pk`` of ``days`` of alarm-free data cross at ``rate`` per day.

    A CUSUM's excursion peaks have an exponential tail (for white innovations with drift ``ν0`` the
    exceedance rate falls as ``exp(-2 ν0 H)``). Above the level ``H_b`` of the ``n_tail``-th largest peak the
    excesses are fitted by maximum likelihood (their mean is ``1/θ``), and the rate extrapolated:
    ``λ(H) = (n_tail / days) exp(-θ (H - H_b))``, so ``H = H_b + ln(n_tail / (days rate)) / θ`` (never below
    ``H_b``). This uses the whole tail, not the one largest peak, so a rate lower than the data's span
    can be reached.

    Returns ``(H, theta, H_b)``.
    """
    pk = np.sort(np.asarray(pk, dtype=float))[::-1]
    if len(pk) <= n_tail:
        raise ValueError(f"{len(pk)} excursion peaks in the kick-free runs; the tail fit needs more than "
                         f"n_tail = {n_tail}: give more kick-free runs")
    h_b = float(pk[n_tail])
    theta = 1.0 / float(np.mean(pk[:n_tail] - h_b))
    return h_b + max(0.0, np.log(n_tail / (days * rate)) / theta), theta, h_b


def first_alarm(g, threshold, start=0):
    """First step ``k >= start`` with ``g_k > threshold``, its onset (last zero before it), or ``(None, None)``."""
    g = np.asarray(g, dtype=float)
    above = np.flatnonzero(g[start:] > threshold)
    if above.size == 0:
        return None, None
    k = start + int(above[0])
    zeros = np.flatnonzero(g[:k] <= 0.0)
    return k, (int(zeros[-1]) if zeros.size else 0)


def inflow_fit(flt, z, u, x_ref, h_std, onset_max=None, n_onsets=120):
    """Estimate a constant inflow since an unknown onset from the p_out samples after a reference step.

    The generalised-likelihood-ratio estimate that goes with the alarm. From the reference step (state ``x_ref``
    of the test's filter, level std ``h_std``) the pumps alone predict the level open loop (the filter's ``F`` and
    ``B`` with ``q_x = 0``); the p_out residuals ``r_j = z_j - c - k h_j`` are fitted, by least squares with
    white noise ``sigma_pout``, as ``k (b + q max(t_j - t_0, 0) / A)``: a level error ``b`` at the reference
    (prior std ``h_std``) and a ramp of rate ``q`` from the onset ``t_0``. The onset is unknown: the fit is made
    for ``n_onsets`` onsets spread over the samples and averaged with the weights of their likelihoods
    (``exp(-chi^2/2)``, a flat prior on the onset), so the stds hold the onset's uncertainty as well. Each
    change of the main pump in the window adds one more unknown: the error of the lag model's return flow,
    a level error ``e_c (1 - exp(-(t - t_c)/tau)) / A`` from the change's end ``t_c`` on, with the prior std
    ``ε sqrt(Δq_ref |Δq|) tau`` of the filter's own lag noise (:attr:`DetectorTuning.lag_error`). Where the
    best fit leaves more residual than the sensor noise explains (chi^2 per degree of freedom above 1), the
    variances and the chi^2 are scaled by it.

    Parameters
    ----------
    flt : VolumeBalanceFilter
        Gives ``F``, ``B``, ``c``, ``k``, ``R``, ``A`` and ``dt``.
    z : ndarray (n,)
        p_out from the reference step to the alarm, Pa (NaN: no sample).
    u : ndarray (n, 2)
        Inputs ``[q_in, q_fill - q_out]`` of the steps into each sample (row 0 unused).
    x_ref : ndarray (3,)
        State of the test's filter at the reference step.
    h_std : float
        Its level std, m.
    onset_max : int, optional
        Latest onset considered (index into ``z``); default the last sample but one. The CUSUM's own onset (its
        last zero before the alarm) bounds it: a change that starts later cannot have raised the statistic.

    Returns
    -------
    dict
        ``rate`` and ``rate_std`` (m^3/s), ``volume`` and ``volume_std`` (m^3, since the onset), ``onset``
        (index into ``z``).
    """
    F, B = flt.kf.F, flt.kf.B
    n = len(z)
    x = np.array(x_ref, dtype=float)
    x[2] = 0.0
    pred = np.empty(n)
    pred[0] = x[0]
    for j in range(1, n):
        x = F @ x + B @ u[j]
        pred[j] = x[0]
    ok = np.isfinite(z)
    r = (z - flt.c - flt.k * pred)[ok]
    t = flt.dt * np.arange(n)[ok]
    var = float(flt.kf.R[0, 0])
    A = flt.model.well.A
    # the lag model's errors after each change of the main pump (a ramp is one change, ending at its last step)
    dq = np.diff(u[:, 0])
    moving = np.abs(dq) > 0.0
    ends = np.flatnonzero(moving & ~np.r_[moving[1:], False]) + 1
    starts = np.flatnonzero(moving & ~np.r_[False, moving[:-1]]) + 1
    size = np.array([abs(u[e, 0] - u[b - 1, 0]) for b, e in zip(starts, ends)])
    t_all = flt.dt * np.arange(n)
    lag = [np.where(t_all >= t_all[e], 1.0 - np.exp(-(t_all - t_all[e]) / flt.tau), 0.0)[ok] / A for e in ends]
    prior = [1.0 / h_std ** 2] + [1.0 / (flt.tuning.lag_error ** 2 * flt.Q_REF * max(c, 1e-9) * flt.tau ** 2)
                                  for c in size]
    fits = []
    last = len(t) - 2 if onset_max is None else int(np.searchsorted(np.flatnonzero(ok), onset_max))
    for i0 in np.unique(np.linspace(0, max(min(last, len(t) - 2), 0), n_onsets).astype(int)):
        Phi = flt.k * np.stack([np.maximum(t - t[i0], 0.0) / A, np.ones(len(t)), *lag], axis=1)
        P0 = np.diag([0.0, *prior])
        J = Phi.T @ Phi / var + P0
        theta = np.linalg.solve(J, Phi.T @ r / var)
        chi2 = float(np.sum((r - Phi @ theta) ** 2) / var + theta @ P0 @ theta)
        span = t[-1] - t[i0]
        q_var = float(np.linalg.inv(J)[0, 0])
        fits.append((chi2, i0, theta[0], q_var, theta[0] * span, q_var * span ** 2))
    chi2, i0, q, q_var, v, v_var = (np.array(c) for c in zip(*fits))
    # a ramp that bends (a kick that grows), or a well that is not white noise about the model, leaves more
    # residual than the sensor's noise: the variances are scaled by the best fit's chi^2 per degree of freedom
    scale = max(1.0, float(chi2.min()) / max(len(t) - 2, 1))
    q_var, v_var = q_var * scale, v_var * scale
    w = np.exp(-(chi2 - chi2.min()) / (2.0 * scale))
    w /= w.sum()
    q_m, v_m = float(w @ q), float(w @ v)
    best = int(i0[np.argmax(w)])
    return {"rate": q_m, "rate_std": float(np.sqrt(w @ (q_var + (q - q_m) ** 2))), "volume": v_m,
            "volume_std": float(np.sqrt(w @ (v_var + (v - v_m) ** 2))), "onset": int(np.flatnonzero(ok)[best])}
