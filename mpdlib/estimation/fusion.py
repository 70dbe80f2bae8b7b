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

Two naive alternatives are kept for comparison:

``"drop"``
    late samples are ignored (only on-time samples are fused);
``"fresh"``
    a late sample is fused at its arrival step as if it were current.
"""

from collections import deque

from mpdlib.validate import check_choice, check_int

FUSION_MODES = ("rollback", "drop", "fresh")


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


class _Step:
    __slots__ = ("prior", "u", "meas")

    def __init__(self, prior, u):
        self.prior, self.u = prior, u  # prior: the filter's snapshot() after predicting into this step
        self.meas = []


class DelayedFusion:
    """Drive an :class:`~mpdlib.estimation.ekf.AugmentedEKF` step by step with late measurements.

    Parameters
    ----------
    ekf : mpdlib.estimation.ekf.AugmentedEKF or mpdlib.estimation.switched.SwitchedEKF
        Anything with ``predict(u)``, ``update_many(meas)``, ``snapshot()`` and
        ``restore(snap)``.
    horizon_steps : int
        How many past steps are kept; samples older than this are refused.
    mode : {"rollback", "drop", "fresh"}
    """

    def __init__(self, ekf, horizon_steps, mode="rollback"):
        self.ekf = ekf
        self.mode = check_choice("fusion", mode, FUSION_MODES)
        self.horizon = check_int("horizon_steps", horizon_steps, lo=0)
        self.k = -1
        self.hist = deque(maxlen=self.horizon + 1)
        self.rollbacks = 0

    def step(self, u, z_pout=None, bhp=()):
        """Advance to the next grid step and fuse what arrived there.

        Parameters
        ----------
        u : tuple of float
            Flows ``(q_in, q_out, q_fill)`` held since the previous step, m^3/s.
            They propagate the state into this step, and the BHP friction at
            this step uses ``u[0]``.
        z_pout : float or None
            p_out sample at this step, Pa.
        bhp : iterable of (int, float)
            BHP samples that arrive at this step, as (stamp step, value in Pa).
        """
        ekf = self.ekf
        k = self.k + 1
        bhp = [(check_stamp(stamp, k, self.horizon, self.mode), z) for stamp, z in bhp]
        if self.k >= 0:
            ekf.predict(u)
        self.k = k
        rec = _Step(ekf.snapshot(), tuple(u))
        self.hist.append(rec)
        if z_pout is not None:
            rec.meas.append(("pout", float(z_pout), u[0]))
        late = []
        for stamp, z in bhp:
            age = self.k - stamp
            if age == 0:
                rec.meas.append(("bhp", float(z), u[0]))
            elif self.mode == "fresh":
                rec.meas.append(("bhp", float(z), u[0]))
            elif self.mode == "rollback":
                late.append((age, float(z)))
        ekf.update_many(rec.meas)
        if late:
            self._rollback(late)

    def _rollback(self, late):
        ekf = self.ekf
        n = len(self.hist)
        oldest = max(a for a, _ in late)
        for age, z in late:
            old = self.hist[n - 1 - age]
            old.meas.append(("bhp", z, old.u[0]))
        first = n - 1 - oldest
        rec = self.hist[first]
        ekf.restore(rec.prior)
        ekf.update_many(rec.meas)
        for j in range(first + 1, n):
            ekf.predict(self.hist[j].u)
            rec = self.hist[j]
            rec.prior = ekf.snapshot()
            ekf.update_many(rec.meas)
        self.rollbacks += 1
