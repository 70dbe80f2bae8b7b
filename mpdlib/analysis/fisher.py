"""Fisher information, Cramér–Rao bounds and the Kalman covariance recursions (generic, linear(ised) Gaussian).

These functions know nothing of wells: they take measurement rows ``H`` and
weights ``w`` on a grid of steps and return information or covariance matrices.
:mod:`~mpdlib.analysis.sensitivity` makes ``H`` and ``w`` for the design model,
:mod:`~mpdlib.analysis.bounds` puts the pieces together for an experiment.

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
out of the inversion and has zero bound (:mod:`~mpdlib.analysis.bounds`).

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

Units: whatever the caller's ``H`` and ``w`` are in (SI, or scaled states).
"""

import numpy as np


def information_increments(H, w):
    """Per-step information ``sum_m w_km H_km^T H_km``.

    ``H (..., N, m, n)`` and ``w (..., N, m)`` give ``(..., N, n, n)``.
    """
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
