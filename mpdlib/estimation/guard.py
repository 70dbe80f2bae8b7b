"""The live-data guard between the sensors and a single filter: validation, gating, health flags, inflation.

:class:`Guard` is what :class:`~mpdlib.estimation.fusion.DelayedFusion` calls when
it is given one (``guard=``); without it the fusion behaves as before (raw data, a
mis-stamped packet raises). Per step ``k`` it

1. **screens the raw data** (:meth:`Guard.screen`, before the prediction):
   flow readings (:class:`~mpdlib.estimation.validation.FlowCheck`: a refused
   reading is replaced by the last good one and ``flow_flagged`` is raised at
   once), the p_out sample (non-finite, out of range, or stuck by its flat line:
   treated as missing) and the BHP packets (mis-stamped: dropped and counted; a
   non-finite or out-of-range value: treated as missing);
2. **gates each row** (:meth:`Guard.prepare`, at the row's own step, just before
   the filter's update; for a late BHP sample that is inside the rollback) on
   its NIS, with the run-of-rejections policy and the NIS monitor of
   :mod:`mpdlib.estimation.gating`. Each row is decided once, when it is first
   fused; a refused row is never fused in a later re-run;
3. **inflates the covariance when a fault is flagged**, so that the reported
   sigma warns the operator:

   * p_out flagged stuck (the rising edge): the states p_out sees get
     ``FLAG_INFLATE_BAR^2`` more variance in the p_out direction (as
     :func:`~mpdlib.estimation.gating.inflation`), and the BHP model-error state, if
     any, ``FLAG_INFLATE_BAR^2``: the samples fused before the flag were frozen;
   * a flow reading held: the held flow may be off the truth by
     ``sigma_q = min(HOLD_RATE tau, q_max)`` after ``tau`` s held (pumps ramp at
     about ``HOLD_RATE``), so each held step adds ``(dt sigma_q / A)^2`` to the
     level's variance (eq. 3.2/3.5, a random-walk approximation: p_out keeps the
     level), and, for ``q_in`` with a model-error state, keeps that state's
     variance at least ``(dF/dq min(HOLD_RATE tau', q_max))^2``, ``tau'`` the
     time since the hold began or since the stamp of the last BHP sample fused,
     whichever is shorter (``dF/dq`` the friction's slope at the held flow: a BHP
     sample tells where the friction was, and the flow may have moved at the
     pumps' rate since). The other states (the bit flow of the compressible
     model) are left alone: freed, they would absorb every innovation;
   * a held ``q_in`` released (the first good reading after a hold): the bit
     flow of the compressible model, which followed the held value, takes the
     new reading, and the model-error state takes up the jump this makes in the
     BHP estimate, ``b -= BHP(x', q_new) - BHP(x, q_held)``, with that jump
     squared as its added variance. The BHP estimate stays where the samples
     of the hold put it, and the next samples share the jump out between the
     friction and the model error;
   * the run-of-rejections policy and the NIS alarm (:mod:`~mpdlib.estimation.gating`).

   Every inflation and state correction of step ``k`` is stored with the step
   and applied again in the re-runs of a rollback, so a rollback reproduces the
   live filter.

The flags of the current step are in :attr:`Guard.flags` (keys :data:`FLAG_KEYS`;
the recorder keeps them per step, :mod:`mpdlib.studies.columns` makes them
columns), the counts by sensor and reason in :meth:`Guard.summary`. Works with a
single filter (:class:`~mpdlib.estimation.ekf.AugmentedEKF`,
:class:`~mpdlib.estimation.ukf.AugmentedUKF`,
:class:`~mpdlib.estimation.switched.SwitchedEKF`); the batched EKF is run without
(:mod:`mpdlib.studies.montecarlo`).
"""

from collections import Counter

import numpy as np

from mpdlib import units
from mpdlib.estimation.gating import MONITOR_WINDOW, NIS_GATE, Gate, NisMonitor, inflation, nis, row_innovation, support
from mpdlib.estimation.validation import (CODE, REASONS, FlowCheck, StuckDetector, packet_reason,
                                          pressure_reason)
from mpdlib.validate import check_int, check_positive

FLAG_INFLATE_BAR = 0.5
"""Standard deviation added in the p_out direction (and to the model-error state) when p_out is flagged stuck, bar."""

HOLD_RATE = units.lpm_to_m3s(10.0)
"""How fast a held flow reading may drift from the truth, m^3/s per s (10 l/min per s: 1000 l/min in 100 s)."""

FLAG_KEYS = ("pout_rejected", "pout_reason", "bhp_rejected", "bhp_reason", "packets_dropped", "flow_flagged",
             "flow_reason", "pout_stuck", "nis_alarm", "cov_inflated", "q_in_used")
"""The per-step flags: refusals (counts at this step) and their last reason code
(:data:`~mpdlib.estimation.validation.REASONS`), packets dropped, the flow flag and the reason of the first
refused flow, the stuck and NIS-alarm states, whether the covariance was inflated, and the main-pump
flow the filter was given (m^3/s)."""

_FLOWS = ("q_in", "q_out", "q_fill")


class Guard:
    """Validation, gating and health of a single filter's live data (module docstring).

    Parameters
    ----------
    sigma_pout, sigma_bhp : float
        The sensors' noise standard deviations, Pa (the rows' ``R``).
    dt : float
        Grid step, s.
    q_max : float
        The pump limit, m^3/s.
    horizon : int
        The fusion's late-sample horizon, steps.
    mode : str
        The fusion mode (which stamps the history can take).
    bias_index : int, optional
        Index of the BHP model-error state in the filter's state, if it has one.
    gate_nis : float
        NIS gate (:class:`~mpdlib.estimation.gating.Gate`).
    run_n : dict, optional
        Consecutive refusals per sensor before a row is fused with inflation.
    stuck_window : int
        p_out samples of the flat-line test.
    gating : bool
        Gate the rows on their NIS (False: validation and health flags only).
    rate_max : float, optional
        Largest rate of change of a flow reading, m^3/s per s (:class:`~mpdlib.estimation.validation.FlowCheck`).
    """

    def __init__(self, sigma_pout, sigma_bhp, dt, q_max, horizon, mode="rollback", bias_index=None,
                 gate_nis=NIS_GATE, run_n=None, stuck_window=20, gating=True, rate_max=None):
        self.r = {"pout": check_positive("sigma_pout", sigma_pout, "Pa") ** 2,
                  "bhp": check_positive("sigma_bhp", sigma_bhp, "Pa") ** 2}
        self.dt = check_positive("dt", dt, "s")
        self.q_max = check_positive("q_max", q_max, "m^3/s")
        self.horizon, self.mode = check_int("horizon", horizon, lo=0), mode
        self.bias_index, self.gating = bias_index, bool(gating)
        self.flow_check = FlowCheck(self.q_max, self.dt, rate_max)
        self.stuck = StuckDetector(sigma_pout, stuck_window)
        self.gate = Gate(gate_nis, run_n)
        self.monitor = {s: NisMonitor(MONITOR_WINDOW[s]) for s in ("pout", "bhp")}
        self.counts = Counter()
        self.flags = self._blank()
        self._q_in_held = None    # the q_in value held at the last step (None: not held), m^3/s
        self._bhp_step = None     # the latest step a BHP row was fused at

    def _blank(self):
        f = dict.fromkeys(FLAG_KEYS, 0)
        f["q_in_used"] = np.nan
        f["nis_alarm"] = int(any(m.alarm for m in getattr(self, "monitor", {}).values()))
        return f

    def _count(self, what, code):
        self.counts[f"{what}_{REASONS[code]}"] += 1

    # --- 1. the raw data of a step ----------------------------------------------------
    def screen(self, k, u, z_pout, bhp):
        """Screen step ``k``'s flows, p_out sample and BHP packets; return ``(u, z_pout, bhp, requests)``.

        ``u`` with refused readings held, ``z_pout`` None when refused, ``bhp`` without the dropped or
        refused packets, and the inflation requests of this step (for :meth:`prepare`).
        """
        self.flags = f = self._blank()
        requests = []
        u_used, reasons = self.flow_check.screen(u)
        for j in np.flatnonzero(reasons):
            self._count(_FLOWS[j], reasons[j])
        if reasons.any():
            f["flow_flagged"], f["flow_reason"] = 1, int(reasons[np.flatnonzero(reasons)[0]])
        for j in np.flatnonzero(self.flow_check.held):
            requests.append(("hold", int(j), int(self.flow_check.held[j])))
        if self._q_in_held is not None and not self.flow_check.held[0]:
            requests.append(("release", 0, self._q_in_held))
        self._q_in_held = float(u_used[0]) if self.flow_check.held[0] else None
        f["q_in_used"] = float(u_used[0])
        if z_pout is not None:
            code = pressure_reason(z_pout)
            if code == 0:
                was = self.stuck.stuck
                if self.stuck.update(float(z_pout)):
                    code = CODE["stuck"]
                    if not was:
                        requests.append(("stuck", "pout"))
            if code:
                f["pout_rejected"], f["pout_reason"] = 1, code
                self._count("pout", code)
                z_pout = None
        f["pout_stuck"] = int(self.stuck.stuck)
        kept = []
        for b in bhp:
            code = packet_reason(b[0], k, self.horizon, self.mode) or pressure_reason(b[1])
            if code in (CODE["future_stamp"], CODE["old_stamp"]):
                f["packets_dropped"] += 1
            elif code:
                f["bhp_rejected"] += 1
            if code:
                f["bhp_reason"] = code
                self._count("bhp", code)
            else:
                kept.append(b)
        return u_used, z_pout, kept, tuple(requests)

    # --- 2. and 3. at the update of a step -------------------------------------------------
    def prepare(self, k, rec, filt):
        """Before the update of step ``k``: its inflations, then the gate on its rows not yet decided.

        ``rec`` is the fusion's record of the step (``u``, ``meas``, ``pending``, ``requests``,
        ``inflate``, ``shift``); refused rows are taken out of ``rec.meas``.
        """
        if rec.shift is not None:
            filt.shift(rec.shift)
        if rec.inflate is not None:
            filt.inflate(rec.inflate)
        if rec.requests:
            A, dx = self._requested(k, rec.requests, filt, rec.u)
            if np.any(dx):
                filt.shift(dx)
                rec.shift = dx
            self._add(rec, filt, A)
            rec.requests = ()
        for row in rec.pending:
            kind, z, q = row[0], float(row[1]), float(row[2])
            r = self.r[kind]
            y, hph, H = row_innovation(filt, kind, z, q)
            value = nis(y, hph, r)
            if self.gating:
                ok, inflate = self.gate.decide(kind, value)
                if inflate:                       # the end of a run of refusals: inflate, then fuse
                    self._add(rec, filt, np.diag(inflation(np.diag(filt.P_phys), H,
                                                           support(kind, H, self.bias_index), y * y - (hph + r))))
                    self.counts[f"{kind}_run_inflated"] += 1
                    y, hph, H = row_innovation(filt, kind, z, q)
                    value = nis(y, hph, r)
                if not ok:
                    rec.meas = [m for m in rec.meas if m is not row]
                    self.flags[f"{kind}_rejected"] += 1
                    self.flags[f"{kind}_reason"] = CODE["gate"]
                    self._count(kind, CODE["gate"])
                    continue
            self._monitor(rec, filt, kind, value, hph, r, H)
            if kind == "bhp":
                self._bhp_step = k if self._bhp_step is None else max(self._bhp_step, k)
        rec.pending = []

    def _monitor(self, rec, filt, kind, value, hph, r, H):
        m = self.monitor[kind].add(value)
        if self.monitor[kind].alarm:
            self.flags["nis_alarm"] = 1
        if m is not None:
            self.counts[f"{kind}_nis_alarm_inflated"] += 1
            self._add(rec, filt, np.diag(inflation(np.diag(filt.P_phys), H, support(kind, H, self.bias_index),
                                                   (m - 1.0) * (hph + r))))

    def _add(self, rec, filt, A):
        """Inflate the filter by ``A`` (physical, ``(n, n)``) and keep it with the step for re-runs."""
        if not np.any(A):
            return
        filt.inflate(A)
        rec.inflate = A if rec.inflate is None else rec.inflate + A
        self.flags["cov_inflated"] = 1

    def _requested(self, k, requests, filt, u):
        """The inflation ``(n, n)`` and state shift ``(n,)`` of a step's requests (module docstring), physical units."""
        model, x = filt.model, filt.x_phys
        P_diag = np.diag(filt.P_phys)
        n = len(x)
        A, dx = np.zeros((n, n)), np.zeros(n)
        b = self.bias_index
        flag = units.bar_to_pa(FLAG_INFLATE_BAR) ** 2
        for req in requests:
            if req[0] == "stuck":
                H = np.asarray(model.H_pout(x), dtype=float)
                A += np.diag(inflation(P_diag, H, support("pout", H), flag))
                if self.bias_index is not None:
                    A[self.bias_index, self.bias_index] += flag
                continue
            if req[0] == "release":           # the true flow is back: the bit flow takes it, the BHP stays put
                q_new, q_held = float(u[0]), req[2]
                x_new = np.array(x, dtype=float)
                i = model.extra_states().get("q_bit")
                if i is not None:
                    x_new[i] = q_new
                    dx[i] = q_new - x[i]
                if b is not None:
                    jump = float(model.bhp(x_new, q_new) - model.bhp(x, q_held))
                    dx[b] = -jump
                    A[b, b] += jump ** 2
                continue
            _, j, held = req
            s_q = min(HOLD_RATE * held * self.dt, self.q_max)
            A[0, 0] += (self.dt * s_q / model.well.A) ** 2          # eq. 3.2/3.5: dh/dt = (q_in + q_fill - q_out)/A
            if j == 0 and b is not None:                           # since the hold began or the last BHP sample
                since = held if self._bhp_step is None else min(held, k - self._bhp_step)
                fr = model.friction
                floor = (float(fr.slope(float(u[0]), x[2:2 + fr.n])) * min(HOLD_RATE * since * self.dt,
                                                                            self.q_max)) ** 2
                A[b, b] += max(0.0, floor - P_diag[b])
        return A, dx

    def summary(self):
        """Counts for the run's metrics: refusals by sensor and reason, inflations, and the totals."""
        c = self.counts
        out = {"guard_counts": dict(sorted(c.items())),
               "rejected_pout_n": sum(c[f"pout_{r}"] for r in ("nonfinite", "out_of_range", "stuck", "gate")),
               "rejected_bhp_n": sum(c[f"bhp_{r}"] for r in ("nonfinite", "out_of_range", "gate")),
               "dropped_packets_n": c["bhp_future_stamp"] + c["bhp_old_stamp"],
               "flow_refused_n": sum(c[f"{q}_{r}"] for q in _FLOWS for r in REASONS.values()),
               "run_inflations_n": c["pout_run_inflated"] + c["bhp_run_inflated"],
               "nis_alarm_inflations_n": c["pout_nis_alarm_inflated"] + c["bhp_nis_alarm_inflated"]}
        return out
