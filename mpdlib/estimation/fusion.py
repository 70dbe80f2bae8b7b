"""Fusion of late BHP samples on a fixed grid (thesis section 6.4): exact rollback, and the readings to compare.

The filter runs on a fixed grid ``t_k = k * dt``. The input ``u_k`` is the flow
held over ``(t_{k-1}, t_k]`` (zero-order hold): it propagates the state into
step ``k`` and it is the flow the measurements at ``t_k`` see. At every step
the filter keeps, for a horizon of past steps, the prior ``(x_k^-, P_k^-)``,
the input ``u_k`` and the measurements fused at step ``k``.

``"rollback"`` (the default: exact)
    When a BHP sample stamped at step ``s < k`` arrives at step ``k``, it is
    added to the measurements of step ``s``, the filter is reset to the stored
    prior of step ``s`` and steps ``s .. k`` are re-run with their stored inputs
    and measurements. The result equals, to rounding, a filter that received
    the sample on time at step ``s`` (``tests/test_delayed.py`` checks this).

The same class drives a single filter (:class:`~mpdlib.estimation.ekf.AugmentedEKF`,
:class:`~mpdlib.estimation.ukf.AugmentedUKF`, :class:`~mpdlib.estimation.switched.SwitchedEKF`)
and the batched one (:class:`~mpdlib.estimation.batched.BatchedEKF`, many runs at once):
a filter only needs ``predict(u)``, ``update_many(meas)``, ``snapshot()`` and
``restore(snap)`` (and ``predict_bhp(q_in)`` for ``"pseudo"``). For a batch, the
flows ``u`` may differ per run (shape ``(R, 3)``), a p_out value is absent in a
run where it is NaN, and a BHP sample may carry a mask of the runs that have it
(gating per run).

Three other readings are kept for comparison (:mod:`mpdlib.analysis.fusioncompare`):

``"drop"``
    late samples are ignored (only on-time samples are fused);
``"fresh"``
    a late sample is fused at its arrival step as if it were current;
``"pseudo"``
    the literal reading of section 6.4: "the kalman filter must use one
    measurement and one estimated measurement based on the estimated states
    between each measurement", the measurements being "estimates of the
    measurements, predicted forward in time from the last measurement was
    obtained". Between arrivals the filter fuses its own predicted BHP as a
    measurement; a late sample is moved forward to its arrival step by the
    change of the filter's BHP estimate since its stamp, and fused there
    without rollback.

Pseudo mode, one to one
-----------------------
With ``h_bhp(x, q)`` the BHP of the design model (eq. 3.4 / 3.7), ``q_k`` the
main-pump flow of step ``k``, ``R_bhp = sigma_bhp^2`` and ``x_k^-`` the prior
of step ``k`` (after predict, before the update of step ``k``):

1. at a step ``k`` at which no BHP sample arrives, the update of step ``k``
   (with the p_out sample, if any) also fuses the pseudo-measurement ::

       z_k = h_bhp(x_k^-, q_k)            with noise variance R_bhp

   (``predict_bhp(q_k)`` evaluated on the prior). For the EKF its innovation
   ``z_k - h_bhp(x_k^-, q_k)`` is exactly zero: ``x`` is left unchanged, but
   ``P`` shrinks as if a real BHP sample had been fused; in the BHP direction
   ``H P^+ H^T = s^2 R_bhp / (s^2 + R_bhp)`` with ``s^2 = H P^- H^T``. That
   over-confidence is the known flaw of the scheme, and it is what the thesis
   most likely ran. (The UKF predicts the mean of ``h`` over its sigma points,
   larger by ``g P_{h rho}`` than ``h(x^-)``; its pseudo innovation is
   ``-g P_{h rho}``, small but not zero.)
2. a sample ``z_s`` stamped at step ``s`` that arrives at step ``k > s`` is
   predicted forward in time and fused at step ``k`` at flow ``q_k``::

       z_fwd = z_s + (h_bhp(x_k^-, q_k) - BHP_hat_s),
       BHP_hat_s = h_bhp(x_s^+, q_s)

   where ``BHP_hat_s`` is the filter's posterior BHP estimate of step ``s``
   (kept in the history, so the stamp must lie inside the horizon). Its
   innovation at step ``k`` is ``z_s - BHP_hat_s``: the surprise the sample
   carries against what the filter believed at its stamp. A sample of age 0
   is fused as it is.
3. at a step where a real sample is fused, no pseudo-measurement is added
   (for a batch: in the runs that have the sample; the other runs get theirs,
   so every run fuses one BHP value, ``where(mask, z_fwd, z_k)``).

Stamps obey :func:`check_stamp` as for ``"rollback"``; the filter never rolls
back (``rollbacks`` stays 0). With BHP at every step and on time there is no
pseudo step, and ``"pseudo"`` equals ``"rollback"`` exactly
(``tests/test_fusion_pseudo.py`` checks this and the equations above).

Live data
---------
Given a :class:`~mpdlib.estimation.guard.Guard` (``guard=``), every step's flows,
p_out sample and BHP packets are screened before the prediction (bad flows
held, bad samples treated as missing, mis-stamped packets dropped instead of
raising), and every real row is gated on its NIS at its own step, once (for a
late sample: in the rollback's re-run of its stamp step); the step keeps the
rows fused and the covariance inflations of that step, so a later rollback
re-runs exactly what the live filter did. Without a guard nothing changes: the
update with a guard that refuses nothing equals the update without one
(``tests/test_guard.py``).
"""

import math
from collections import deque

import numpy as np

from mpdlib.validate import check_choice, check_int, check_positive, check_real

FUSION_MODES = ("rollback", "drop", "fresh", "pseudo")

_HORIZON_MODES = ("rollback", "pseudo")
"""The modes that look a late sample up in the history, so need its stamp inside the horizon."""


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

    Only ``mode = "rollback"`` and ``"pseudo"`` need the sample inside the horizon (they look its step up in
    the history); every mode refuses a future stamp.
    """
    if isinstance(stamp, bool) or not float(stamp).is_integer():
        raise ValueError(f"BHP stamp {stamp!r} is not a whole step number")
    stamp = int(stamp)
    age = k - stamp
    if age < 0:
        raise ValueError(f"BHP stamp {stamp} lies in the future of step {k}")
    if mode in _HORIZON_MODES and age > min(horizon, k):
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
    __slots__ = ("prior", "u", "meas", "bhp_post", "pending", "requests", "inflate", "shift")

    def __init__(self, prior, u, requests=()):
        self.prior, self.u = prior, u  # prior: the filter's snapshot() after predicting into this step
        self.meas = []
        self.bhp_post = None           # pseudo mode: the posterior BHP estimate at this step's q_in, Pa
        self.pending = []              # with a guard: rows of meas the gate has not decided yet
        self.requests = requests       # with a guard: this step's inflation requests (Guard.screen)
        self.inflate = None            # with a guard: the inflation of this step, added again in re-runs
        self.shift = None              # with a guard: the state correction of this step, likewise


class DelayedFusion:
    """Drive a filter step by step with late measurements.

    Parameters
    ----------
    filt : filter
        The filter it drives (:attr:`filter`): anything with ``predict(u)``, ``update_many(meas)``, ``snapshot()`` and
        ``restore(snap)``, and for ``mode = "pseudo"`` also ``predict_bhp(q_in)`` (module docstring).
    horizon_steps : int
        How many past steps are kept; samples older than this are refused
        (see :func:`horizon_steps`).
    mode : {"rollback", "drop", "fresh", "pseudo"}
    on_update : callable, optional
        ``on_update(step, filter)`` after every measurement update, including
        the re-runs of a rollback (for innovation statistics).
    guard : mpdlib.estimation.guard.Guard, optional
        Screens each step's live data and gates each row before it is fused
        (:mod:`mpdlib.estimation.guard`; a single filter only). Without it the
        data are fused as they come and a mis-stamped packet raises ``ValueError``.

    Attributes
    ----------
    rollbacks : int or numpy.ndarray of int
        Steps at which the filter rolled back; for a batch with masked samples,
        per run (always 0 except in ``"rollback"``).
    """

    def __init__(self, filt, horizon_steps, mode="rollback", on_update=None, guard=None):
        self.filter = filt
        self.mode = check_choice("fusion", mode, FUSION_MODES)
        if self.mode == "pseudo" and not callable(getattr(filt, "predict_bhp", None)):
            raise ValueError(f"fusion = 'pseudo' needs the filter's own BHP prediction predict_bhp(q_in), which "
                             f"{type(filt).__name__} does not provide (e.g. estimator_kind = 'switched'); "
                             f"allowed: fusion = 'pseudo' with an AugmentedEKF, AugmentedUKF or BatchedEKF, "
                             f"or fusion in {[m for m in FUSION_MODES if m != 'pseudo']} with this filter")
        self.horizon = check_int("horizon_steps", horizon_steps, lo=0)
        self.on_update = on_update
        if guard is not None and getattr(filt, "n_runs", None) is not None:
            raise ValueError(f"guard = {type(guard).__name__}: the live-data guard drives a single filter, not "
                             f"{type(filt).__name__} (runs of a batch are not gated; mpdlib.studies.montecarlo); "
                             f"allowed: guard = None with a batched filter")
        self.guard = guard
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
        requests = ()
        if self.guard is not None:       # live data: bad flows held, bad samples and mis-stamped packets out
            u, z_pout, bhp, requests = self.guard.screen(k, u, z_pout, bhp)
        bhp = [(check_stamp(b[0], k, self.horizon, self.mode),) + tuple(b[1:]) for b in bhp]
        if self.k >= 0:
            filt.predict(u)
        self.k = k
        rec = _Step(filt.snapshot(), u, requests)
        self.hist.append(rec)
        q = _q_in(u)
        if z_pout is not None:
            self._add(rec, ("pout", z_pout, q))
        if self.mode == "pseudo":
            self._add_pseudo(rec, q, bhp)
            self._update(k, rec)
            rec.bhp_post = filt.predict_bhp(q)      # BHP_hat_k, for samples stamped at this step
            return
        late = []
        for stamp, *zm in bhp:
            age = self.k - stamp
            if age == 0 or self.mode == "fresh":
                self._add(rec, ("bhp", zm[0], q, *zm[1:]))
            elif self.mode == "rollback":
                late.append((age, zm))
        self._update(k, rec)
        if late:
            self._rollback(late)

    def _add(self, rec, row):
        """Add a real measurement row to a step (with a guard, to be gated at that step's next update)."""
        rec.meas.append(row)
        if self.guard is not None:
            rec.pending.append(row)

    def _add_pseudo(self, rec, q, bhp):
        """Add this step's BHP rows in pseudo mode: forwarded real samples, else the pseudo-measurement.

        Evaluated on the prior of this step (after predict, before the update); see the module docstring.
        """
        prior = self.filter.predict_bhp(q)          # h_bhp(x_k^-, q_k), Pa: float, or (R,) for a batch
        n = len(self.hist)
        have = False
        for stamp, *zm in bhp:
            age = self.k - stamp
            z = zm[0]
            if age > 0:                             # z_fwd = z_s + (BHP_hat_k^- - BHP_hat_s)
                z = np.asarray(z, dtype=float) + (prior - self.hist[n - 1 - age].bhp_post)
                if np.ndim(z) == 0:
                    z = float(z)
            runs = _runs_with(zm)
            if np.ndim(prior) and np.any(np.logical_and(have, runs)):
                raise ValueError(f"fusion = 'pseudo': two BHP samples arrive at step {self.k} in the same run of "
                                 f"the batch; allowed: at most one BHP sample per run and step")
            self._add(rec, ("bhp", z, q, *zm[1:]))
            have = have | runs
        if not np.all(have):                        # runs without a real sample: the pseudo-measurement
            mask = None if np.ndim(have) == 0 else ~np.asarray(have)
            rec.meas.append(("bhp", prior, q) if mask is None else ("bhp", prior, q, mask))

    def _update(self, k, rec):
        if self.guard is not None:
            self.guard.prepare(k, rec, self.filter)
        self.filter.update_many(rec.meas)
        if self.on_update is not None:
            self.on_update(k, self.filter)

    def _rollback(self, late):
        filt = self.filter
        n = len(self.hist)
        oldest = max(a for a, _ in late)
        involved = False
        for age, zm in late:
            old = self.hist[n - 1 - age]
            self._add(old, ("bhp", zm[0], _q_in(old.u), *zm[1:]))
            involved = involved | _runs_with(zm)
        first = n - 1 - oldest
        rec = self.hist[first]
        filt.restore(rec.prior)
        self._update(self.k - oldest, rec)
        for j in range(first + 1, n):
            filt.predict(self.hist[j].u)
            rec = self.hist[j]
            rec.prior = filt.snapshot()
            self._update(self.k - (n - 1 - j), rec)
        self.rollbacks = self.rollbacks + np.asarray(involved, dtype=int) if np.ndim(involved) else \
            self.rollbacks + int(involved)
