"""Process noise of the model-error state that grows with the flow change (:class:`FlowNoise`).

The BHP model-error state ``b`` of :class:`~mpdlib.model.friction.WithBias` is
the error of the design model's friction (and what else eq. 3.4/3.7 leaves out)
at the present flow. As a function of the flow, that error is modelled as a
Brownian motion in the main-pump flow ``q`` with intensity ``kappa``, plus a slow
random walk in time with intensity ``q_b``:

.. math::

    E\\,[(b_k - b_{k-1})^2] = q_b^2 \\, \\Delta t + \\kappa^2 \\, |q_{in,k} - q_{in,k-1}|

so a flow change of ``Δq`` lets the bias move by ``κ sqrt(|Δq|)``, however the
change is split into steps (a ramp of many small steps and one jump of the same
size add the same variance), and at constant flow only the slow drift remains.
The filter's covariance at the bias is then wide through ramps and at flows it
has not seen, and narrow at steady flow: where, against a realistic well, the
simplified model is wrong and where it is right.

:class:`FlowNoise` gives ``Q_k`` for a step from the flow change over it, in the
filter's scaled coordinates; the filters (:class:`~mpdlib.estimation.ekf.AugmentedEKF`,
:class:`~mpdlib.estimation.ukf.AugmentedUKF`, :class:`~mpdlib.estimation.batched.BatchedEKF`)
call it in ``predict`` and keep the last flow in their snapshots.
"""

import numpy as np

from mpdlib.validate import check_int, check_real


class FlowNoise:
    """``Q_k = Q_c dt + (kappa^2 |Δq_in| + [q_in < q_low] q_low^2 dt) e_b e_b^T`` in scaled coordinates.

    Parameters
    ----------
    Q : ndarray (n, n)
        The constant part ``Q_c dt`` (scaled), which already holds ``q_b^2 dt`` at the bias.
    index : int
        Index of the bias ``b`` in the state.
    kappa : float
        Intensity of the bias's Brownian motion in the flow, in scaled units of
        ``b`` per sqrt(m^3/s) (``kappa_SI / scale_b``).
    low : float
        Extra random-walk variance of the bias per step at low flow (scaled units squared): the
        simplified friction is known to be wrong where the mud's yield stress and gel dominate.
    q_low : float
        Main-pump flow below which ``low`` is added, m^3/s.
    """

    def __init__(self, Q, index, kappa, low=0.0, q_low=0.0):
        self.Q = np.asarray(Q, dtype=float)
        n = self.Q.shape[0]
        self.index = check_int("index", index, lo=0, hi=n - 1)
        self.kappa = check_real("kappa", kappa, lo=0.0)
        self.low = check_real("low", low, lo=0.0)
        self.q_low = check_real("q_low", q_low, lo=0.0, unit="m^3/s")
        self.diag = np.diag(self.Q).copy()

    def extra(self, q, dq):
        """The flow part at flow ``q`` after a change ``dq`` (scalars, or per run for arrays)."""
        return self.kappa ** 2 * np.abs(dq) + np.where(np.asarray(q) < self.q_low, self.low, 0.0)

    def __call__(self, q, dq):
        """``Q_k`` at flow ``q`` after a flow change ``dq`` (m^3/s, scalars)."""
        Q = self.Q.copy()
        Q[self.index, self.index] += float(self.extra(q, dq))
        return Q

    def diagonal(self, q, dq):
        """Diagonal of ``Q_k`` per run for flows ``q`` and changes ``dq`` (R,): shape ``(n, R)`` (``Q`` diagonal)."""
        q, dq = np.broadcast_arrays(np.ravel(q), np.ravel(dq))
        d = np.repeat(self.diag[:, None], q.size, axis=1)
        d[self.index] += self.extra(q, dq)
        return d
