"""Exact fusion of late measurements by rollback and re-propagation (thesis section 6.4).

The filter runs on a fixed grid ``t_k = k * dt``. The input ``u_k`` is the flow
held over ``(t_{k-1}, t_k]`` (zero-order hold): it propagates the state into
step ``k`` and it is the flow the measurements at ``t_k`` see. At every step
the filter keeps, for a horizon of past steps, the prior ``(x_k^-, P_k^-)``,
the input ``u_k`` and the measurements fused at step ``k``. When a
BHP sample stamped at step ``s < k`` arrives at step ``k``, it is added to the
measurements of step ``s``, the filter is reset to the stored prior of step
``s`` and steps ``s .. k`` are re-run with their stored inputs and
measurements. The result equals, to rounding, a filter that received the
sample on time at step ``s`` (``tests/test_delayed.py`` checks this).

The same class drives a single filter (:class:`~mpdlib.estimation.ekf.AugmentedEKF`,
:class:`~mpdlib.estimation.ukf.AugmentedUKF`, :class:`~mpdlib.estimation.switched.SwitchedEKF`)
and the batched one (:class:`~mpdlib.estimation.batched.BatchedEKF`, many runs at once):
a filter only needs ``predict(u)``, ``update_many(meas)``, ``snapshot()`` and
``restore(snap)``. For a batch, the flows ``u`` may differ per run (shape
``(R, 3)``), a p_out value is absent in a run where it is NaN, and a BHP sample
may carry a mask of the runs that have it (gating per run).

Two naive alternatives are kept for comparison:

``"drop"``
    late samples are ignored (only on-time samples are fused);
``"fresh"``
    a late sample is fused at its arrival step as if it were current.
"""

import math
from collections import deque

import numpy as np

from mpdlib.validate import check_choice, check_int, check_positive, check_real

FUSION_MODES = ("rollback", "drop", "fresh")


def horizon_steps(bhp_delay_s, dt):
    """The late-sample horizon of a run: the steps a BHP sample ``bhp_delay_s`` late is old, plus one.

    The only place the horizon is computed (estimation studies, Monte Carlo and
    the closed loop all call it).
    """
    delay = check_real("bhp_delay_s", bhp_delay_s, lo=0.0, unit="s")
    dt = check_positive("dt", dt, "s")
    return int(math.ceil(delay / dt - 1e-9)) + 1


def check_stamp(stamp, k, horizon, mode):
    """Refuse a BHP stamp that is not a whole step in ``[k - horizon, k]`` (and not before 0); return it as int.

    Only ``mode = "rollback"`` needs the sample inside the horizon; every mode refuses a future stamp.
    """
    if isinstance(stamp, bool) or not float(stamp).is_integer():
        raise ValueError(f"BHP stamp {stamp!r} is not a whole step number")
    stamp = int(stamp)
    age = k - stamp
    if age < 0:
        raise ValueError(f"BHP stamp {stamp} lies in the future of step {k}")
    if mode == "rollback" and age > min(horizon, k):
        raise ValueError(f"BHP sample is {age} steps old; horizon_steps = {horizon} "
                         f"(allowed age 0..{min(horizon, k)}), stamp step {stamp}")
    return stamp


def _q_in(u):
    """The main-pump flow of ``u``: a float for one run, an array ``(R,)`` for per-run flows ``(R, 3)``."""
    a = np.asarray(u, dtype=float)
    return float(a[0]) if a.ndim == 1 else a[:, 0]


def _runs_with(zm):
    """Which runs a sample ``(value[, mask])`` reaches: its mask, else where its value is finite (True for one run)."""
    if len(zm) > 1 and zm[1] is not None:
        return np.asarray(zm[1], dtype=bool)
    return np.isfinite(zm[0]) if np.ndim(zm[0]) else True


class _Step:
    __slots__ = ("prior", "u", "meas")

    def __init__(self, prior, u):
        self.prior, self.u = prior, u  # prior: the filter's snapshot() after predicting into this step
        self.meas = []


class DelayedFusion:
    """Drive a filter step by step with late measurements.

    Parameters
    ----------
    filt : filter
        The filter it drives (:attr:`filter`): anything with ``predict(u)``, ``update_many(meas)``, ``snapshot()`` and
        ``restore(snap)`` (module docstring).
    horizon_steps : int
        How many past steps are kept; samples older than this are refused
        (see :func:`horizon_steps`).
    mode : {"rollback", "drop", "fresh"}
    on_update : callable, optional
        ``on_update(step, filter)`` after every measurement update, including
        the re-runs of a rollback (for innovation statistics).

    Attributes
    ----------
    rollbacks : int or numpy.ndarray of int
        Steps at which the filter rolled back; for a batch with masked samples,
        per run.
    """

    def __init__(self, filt, horizon_steps, mode="rollback", on_update=None):
        self.filter = filt
        self.mode = check_choice("fusion", mode, FUSION_MODES)
        self.horizon = check_int("horizon_steps", horizon_steps, lo=0)
        self.on_update = on_update
        self.k = -1
        self.hist = deque(maxlen=self.horizon + 1)
        self.rollbacks = 0

    def step(self, u, z_pout=None, bhp=()):
        """Advance to the next grid step and fuse what arrived there.

        Parameters
        ----------
        u : array_like, shape (3,) or (R, 3)
            Flows ``(q_in, q_out, q_fill)`` held since the previous step, m^3/s.
            They propagate the state into this step, and the BHP friction at
            this step uses ``q_in``.
        z_pout : float, array (R,) or None
            p_out sample at this step, Pa (NaN entries of an array: absent in that run).
        bhp : iterable of (stamp, value) or (stamp, value, mask)
            BHP samples that arrive at this step: stamp step, value(s) in Pa and,
            for a batch, the runs that have the sample (``None``: all).
        """
        filt = self.filter
        k = self.k + 1
        bhp = [(check_stamp(b[0], k, self.horizon, self.mode),) + tuple(b[1:]) for b in bhp]
        if self.k >= 0:
            filt.predict(u)
        self.k = k
        rec = _Step(filt.snapshot(), u)
        self.hist.append(rec)
        q = _q_in(u)
        if z_pout is not None:
            rec.meas.append(("pout", z_pout, q))
        late = []
        for stamp, *zm in bhp:
            age = self.k - stamp
            if age == 0 or self.mode == "fresh":
                rec.meas.append(("bhp", zm[0], q, *zm[1:]))
            elif self.mode == "rollback":
                late.append((age, zm))
        self._update(k, rec.meas)
        if late:
            self._rollback(late)

    def _update(self, k, meas):
        self.filter.update_many(meas)
        if self.on_update is not None:
            self.on_update(k, self.filter)

    def _rollback(self, late):
        filt = self.filter
        n = len(self.hist)
        oldest = max(a for a, _ in late)
        involved = False
        for age, zm in late:
            old = self.hist[n - 1 - age]
            old.meas.append(("bhp", zm[0], _q_in(old.u), *zm[1:]))
            involved = involved | _runs_with(zm)
        first = n - 1 - oldest
        rec = self.hist[first]
        filt.restore(rec.prior)
        self._update(self.k - oldest, rec.meas)
        for j in range(first + 1, n):
            filt.predict(self.hist[j].u)
            rec = self.hist[j]
            rec.prior = filt.snapshot()
            self._update(self.k - (n - 1 - j), rec.meas)
        self.rollbacks = self.rollbacks + np.asarray(involved, dtype=int) if np.ndim(involved) else \
            self.rollbacks + int(involved)
