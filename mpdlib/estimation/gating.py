"""Innovation gating, the policy for a run of rejections, the NIS monitor, and covariance inflation.

Gate
    Each p_out or BHP row is tested alone, before the update, on its normalised
    innovation squared ``NIS = y^2 / S`` with ``y = z - h(x^-)`` and
    ``S = H P^- H^T + R`` (the EKF's linearisation of eq. 3.3-3.4 / 3.6-3.7; for
    the UKF too, whose predicted mean differs from ``h(x^-)`` by ``g P_{h rho}``,
    a few Pa). A row with ``NIS > threshold`` is not fused. The default threshold
    16 is a 4 sigma gate: a healthy row is refused with probability 6e-5
    (chi-square, one degree of freedom), about once in five 3000-s runs of p_out
    (measured: 24 refusals in the 64 fault-free runs of the ``ukf-vs-ekf`` grid,
    none in the runs of the estimation chapters).
Run of rejections (real changes are not gated away)
    A sudden real change (the level or density of the well moves, the friction
    changes) is refused by the gate like a faulty sample, but it keeps coming.
    After ``run_n`` consecutive refusals of the same sensor (default 5 p_out
    samples, 5 s; 2 BHP samples, 30 s apart) the row is fused anyway, after the
    covariance of the states the sensor sees has been inflated so that its
    innovation is one sigma: ``P_ii += lambda P_ii`` for the states ``i`` of
    :func:`support` with ``lambda = (y^2 - S) / sum_i H_i^2 P_ii``, so that
    ``H P' H^T + R = y^2``. The gain in that direction is then
    ``(y^2 - R) / y^2``, close to 1: the estimate moves to the new value at once
    and the next samples pass. A single outlier (a 50-bar spike) is refused
    alone and the count starts again with the next accepted sample.
NIS monitor
    The mean NIS of the last ``window`` fused rows of a sensor (30 p_out rows,
    10 BHP rows) is compared with the upper bound of its chi-square band,
    ``chi2.ppf(1 - p, window) / window`` (``p = 1e-6``: 2.73 for 30 p_out rows; the
    windows overlap, so a fault-free 3000-s run against the high-fidelity well
    still alarms about once in 60 runs). Above it the filter is
    over-confident: ``nis_alarm`` is raised and the covariance is inflated by
    covariance matching, ``H P' H^T + R = m (H P H^T + R)`` with ``m`` the window's
    mean NIS (again on :func:`support`), once when the alarm rises and again
    after every further ``window`` rows while it lasts. A low mean NIS (a
    conservative filter, or a sensor that follows the filter) does not alarm;
    a stuck sensor is caught by its flat line (:mod:`mpdlib.estimation.validation`).

All quantities are physical (SI); :meth:`~mpdlib.estimation.ekf.ScaledFilter.inflate`
applies an inflation to a filter's scaled covariance.
"""

from collections import deque

import numpy as np
from scipy.stats import chi2

from mpdlib.validate import check_int, check_positive

NIS_GATE = 16.0
"""Default gate: a row with NIS above this (4 sigma) is refused."""

RUN_N = {"pout": 5, "bhp": 2}
"""Default number of consecutive refusals of a sensor after which its row is fused with inflation."""

MONITOR_WINDOW = {"pout": 30, "bhp": 10}
"""Rows in the NIS monitor's moving window, per sensor."""

MONITOR_P = 1e-6
"""False-alarm probability of one window of the NIS monitor (upper tail of its chi-square band)."""


def row_innovation(filt, kind, z, q_in):
    """``(y, HPH^T, H)`` of one measurement row on the filter's current ``(x, P)``, physical units.

    Parameters
    ----------
    filt : filter
        Anything with ``model``, ``x_phys`` and ``P_phys`` (a single filter).
    kind : {"pout", "bhp"}
    z : float
        The sample, Pa.
    q_in : float
        Main-pump flow at the sample's stamp, m^3/s (the BHP friction).
    """
    model, x, P = filt.model, filt.x_phys, filt.P_phys
    if kind == "pout":
        H, h = model.H_pout(x), model.p_out(x)
    else:
        H, h = model.H_bhp(x, q_in), model.bhp(x, q_in)
    H = np.asarray(H, dtype=float)
    return float(z - h), float(H @ P @ H), H


def nis(y, hph, r):
    """Normalised innovation squared ``y^2 / (H P H^T + R)``."""
    return y * y / (hph + r)


def support(kind, H, bias_index=None):
    """The states an inflation for sensor ``kind`` acts on: where ``H`` is not zero; for BHP the model-error state.

    BHP with a model-error state ``b`` (:class:`~mpdlib.model.friction.WithBias`) inflates ``b`` alone: a
    BHP surprise that p_out does not share is the model's error, and a real change of level or density
    also moves p_out, whose own run of refusals inflates those states.
    """
    if kind == "bhp" and bias_index is not None:
        return np.array([bias_index])
    return np.flatnonzero(np.asarray(H) != 0.0)


def inflation(P_diag, H, idx, extra):
    """The variances to add, ``(n,)``, so that ``H P H^T`` grows by ``extra`` (Pa^2) through the states ``idx``.

    ``P_ii += lambda P_ii`` on ``idx`` (diagonal, so ``P`` stays positive definite); a state with zero
    variance (a known parameter) is never inflated. Zero when ``extra <= 0`` or nothing can carry it.
    """
    add = np.zeros(len(P_diag))
    idx = [i for i in idx if P_diag[i] > 0.0]
    w = sum(H[i] ** 2 * P_diag[i] for i in idx)
    if extra <= 0.0 or w <= 0.0:
        return add
    lam = extra / w
    for i in idx:
        add[i] = lam * P_diag[i]
    return add


class Gate:
    """The innovation gate and its run-of-rejections policy for the two sensors (module docstring).

    Parameters
    ----------
    threshold : float
        NIS above which a row is refused.
    run_n : dict
        ``{"pout": n, "bhp": n}``: consecutive refusals after which a row is fused with inflation.
    """

    def __init__(self, threshold=NIS_GATE, run_n=None):
        self.threshold = check_positive("gate_nis", threshold)
        run_n = dict(RUN_N, **(run_n or {}))
        self.run_n = {s: check_int(f"run_n[{s}]", n, lo=1) for s, n in run_n.items()}
        self.count = {"pout": 0, "bhp": 0}

    def decide(self, kind, value):
        """``(accept, inflate)`` for a row of sensor ``kind`` with NIS ``value``.

        ``inflate`` is True for the row that ends a run of ``run_n`` refusals: it is fused after inflating.
        """
        if value <= self.threshold:
            self.count[kind] = 0
            return True, False
        self.count[kind] += 1
        if self.count[kind] >= self.run_n[kind]:
            self.count[kind] = 0
            return True, True
        return False, False


class NisMonitor:
    """Moving-window mean NIS of one sensor's fused rows against the upper bound of its chi-square band.

    Parameters
    ----------
    window : int
        Rows in the window.
    p : float
        False-alarm probability of one window.
    """

    def __init__(self, window, p=MONITOR_P):
        self.window = check_int("window", window, lo=2)
        self.upper = float(chi2.ppf(1.0 - p, self.window) / self.window)
        self.values = deque(maxlen=self.window)
        self.alarm = False
        self._since = 0           # rows since the last inflation while alarmed

    def mean(self):
        """The window's mean NIS (NaN before it is full)."""
        return float(np.mean(self.values)) if len(self.values) == self.window else float("nan")

    def add(self, value):
        """Add a fused row's NIS; return the mean NIS to match by inflation now (alarm rising or lasting), else None."""
        self.values.append(float(value))
        m = self.mean()
        was, self.alarm = self.alarm, bool(m > self.upper)
        if not self.alarm:
            return None
        self._since = 0 if not was else self._since + 1
        if self._since % self.window == 0:
            return m
        return None
