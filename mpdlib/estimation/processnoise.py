"""Dynamics and noise of the BHP model-error state, driven by the flow (:class:`FlowNoise`).

The BHP model-error state ``b`` of :class:`~mpdlib.model.friction.WithBias` is
the error of the design model's friction (and of whatever else eq. 3.4/3.7
leaves out) at the present flow. Seen as a function of the main-pump flow ``q``,
that error is modelled as a Gauss-Markov process *in the flow*: the errors at two
flows correlate as ``σ_b² exp(-|q_1 - q_2| / q_c)``. On top of that there is a
slow random walk in time (``q_b``), a larger one at low flow (``q_low``, below
:attr:`FlowNoise.q_split`, where the mud's yield stress and gel make the
simplified friction most wrong), and optionally a Brownian part in the flow
(``κ``). Over one step with flow change ``Δq = q_k - q_{k-1}``:

.. math::

    φ_k = \\exp(-|Δq| / q_c), \\qquad b_k = φ_k \\, b_{k-1} + w_k,

    E[w_k^2] = σ_b^2 (1 - φ_k^2) + κ^2 |Δq| + q_b^2 Δt + [q_k < q_{split}] \\, q_{low}^2 Δt

so at steady flow only the drift remains; a flow change forgets part of what
the filter learned about ``b`` (after a change of ``q_c`` it keeps ``1/e``) and
brings its variance back toward ``σ_b²``, whatever the number of steps the
change is split into (tested). The transition is ``F_k = I`` except ``F_bb = φ_k``.

:class:`FlowNoise` gives ``φ_k`` and ``Q_k`` for a step, in the filter's scaled
coordinates; the filters (:class:`~mpdlib.estimation.ekf.AugmentedEKF`,
:class:`~mpdlib.estimation.ukf.AugmentedUKF`, :class:`~mpdlib.estimation.batched.BatchedEKF`)
call it in ``predict`` and keep the last flow in their snapshots.
"""

import numpy as np

from mpdlib.validate import check_int, check_real


class FlowNoise:
    """``φ_k`` and ``Q_k`` of the model-error state for one step (module docstring), scaled coordinates.

    Parameters
    ----------
    Q : ndarray (n, n)
        The constant part ``Q_c dt`` (scaled), which already holds ``q_b^2 dt`` at the bias.
    index : int
        Index of the bias ``b`` in the state.
    kappa : float
        Brownian intensity in the flow, scaled units of ``b`` per sqrt(m^3/s).
    low : float
        Extra variance per step below ``q_split`` (scaled units squared).
    q_split : float
        Flow below which ``low`` is added, m^3/s.
    sigma : float
        Stationary std ``σ_b`` of the flow-correlated part (scaled units); 0: none.
    q_corr : float or None
        Correlation length ``q_c`` in the flow, m^3/s (> 0); needed when ``sigma > 0``.
    """

    def __init__(self, Q, index, kappa=0.0, low=0.0, q_split=0.0, sigma=0.0, q_corr=None):
        self.Q = np.asarray(Q, dtype=float)
        n = self.Q.shape[0]
        self.index = check_int("index", index, lo=0, hi=n - 1)
        self.kappa = check_real("kappa", kappa, lo=0.0)
        self.low = check_real("low", low, lo=0.0)
        self.q_split = check_real("q_split", q_split, lo=0.0, unit="m^3/s")
        self.sigma = check_real("sigma", sigma, lo=0.0)
        if self.sigma > 0.0 and q_corr is None:
            raise ValueError(f"q_corr = None with sigma = {sigma:g}: the flow-correlated part needs its correlation "
                             f"length in m^3/s, allowed range (0, inf)")
        self.q_corr = None if q_corr is None else check_real("q_corr", q_corr, lo=0.0, lo_open=True, unit="m^3/s")
        self.diag = np.diag(self.Q).copy()

    def phi(self, dq):
        """The bias's decay ``exp(-|Δq| / q_c)`` over a flow change ``dq`` (1 without a flow-correlated part)."""
        if self.sigma == 0.0:
            return np.ones_like(np.asarray(dq, dtype=float)) if np.ndim(dq) else 1.0
        return np.exp(-np.abs(dq) / self.q_corr)

    def extra(self, q, dq):
        """The variance added at the bias at flow ``q`` after a change ``dq`` (scalars, or per run for arrays)."""
        phi = self.phi(dq)
        return (self.sigma ** 2 * (1.0 - phi ** 2) + self.kappa ** 2 * np.abs(dq)
                + np.where(np.asarray(q) < self.q_split, self.low, 0.0))

    def __call__(self, q, dq):
        """``(φ_k, Q_k)`` at flow ``q`` after a flow change ``dq`` (m^3/s, scalars)."""
        Q = self.Q.copy()
        Q[self.index, self.index] += float(self.extra(q, dq))
        return float(self.phi(dq)), Q

    def diagonal(self, q, dq):
        """``(φ (R,), diag(Q_k) (n, R))`` per run for flows ``q`` and changes ``dq`` (``Q`` diagonal)."""
        q, dq = np.broadcast_arrays(np.ravel(q), np.ravel(dq))
        d = np.repeat(self.diag[:, None], q.size, axis=1)
        d[self.index] += self.extra(q, dq)
        return np.asarray(self.phi(dq), dtype=float), d
