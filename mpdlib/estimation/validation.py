"""Checks of raw live data before fusion: pressure ranges, flow readings, packet stamps, a stuck sensor.

Every rule here looks at the data alone, not at the filter (the innovation gate
is :mod:`mpdlib.estimation.gating`; :mod:`mpdlib.estimation.guard` puts both
between the sensors and the filter). A refused value is treated as missing and
counted with its reason code (:data:`REASONS`).

Pressures (p_out, BHP)
    A sample must be finite and inside :data:`PRESSURE_RANGE_PA`, ``0 < p < 2000
    bar``: a gauge pressure sensor at the pump or downhole reads above vacuum,
    and no well here comes near 2000 bar (the BHP is about 1670 bar).
Flows (``q_in, q_out, q_fill``)
    Each flow reading must be finite, non-negative (the pumps here never run
    backwards; ``-1e-9 q_max`` is allowed for rounding), at most
    ``FLOW_LIMIT_MARGIN q_max`` (the pump limit plus 5 %), and within
    ``rate_max (n dt)`` of the last good reading, ``n`` steps ago (default
    ``rate_max = q_max / RAMP_MIN_S``: no pump goes from stop to full in less than
    10 s). A refused reading is replaced by the last good one (zero before any),
    and flagged at once (:class:`FlowCheck`). Because the rate allowance grows
    with the steps held, a real fast change is accepted as soon as it is
    reachable at ``rate_max`` from the held value.
Packet stamps
    A BHP packet must be stamped at a whole step in ``[k - horizon, k]`` (as
    :func:`~mpdlib.estimation.fusion.check_stamp` demands); a live packet stamped
    in the future or older than the horizon is dropped and counted
    (:func:`packet_reason`). A stamp that is not a whole number is a mistake of
    the caller, not of the data, and still raises ``ValueError``.
Stuck sensor (flat line)
    A live sensor with noise ``sigma`` never repeats itself: the sample variance
    of ``window`` consecutive p_out samples below ``(STUCK_FRACTION sigma)^2``
    (a one-in-1e16 event for 20 healthy samples) flags the sensor stuck, and its
    samples are refused until one differs from the stuck value by more than
    ``3 STUCK_FRACTION sigma`` (:class:`StuckDetector`). The ``window`` samples
    before the flag were fused; with 20 samples a stuck p_out is flagged 19 s
    after it freezes.
"""

from collections import deque

import numpy as np

from mpdlib import units
from mpdlib.validate import check_int, check_positive

PRESSURE_RANGE_PA = (0.0, units.bar_to_pa(2000.0))
"""The physical range of a pressure sample, Pa (open at both ends): ``0 < p < 2000`` bar."""

FLOW_LIMIT_MARGIN = 1.05
"""A flow reading above this multiple of the pump limit is refused."""

RAMP_MIN_S = 10.0
"""Default rate limit of a flow reading: the pump limit per this many seconds."""

STUCK_FRACTION = 0.1
"""A window of p_out samples whose standard deviation is below this fraction of sigma_pout is a flat line."""

REASONS = {0: "ok", 1: "nonfinite", 2: "out_of_range", 3: "stuck", 4: "gate", 5: "future_stamp",
           6: "old_stamp", 7: "negative_flow", 8: "above_pump_limit", 9: "flow_rate"}
"""Reason codes of a refused sample, packet or flow reading (0: accepted)."""

CODE = {v: k for k, v in REASONS.items()}
"""Reason name -> code."""


def pressure_reason(z):
    """The reason code (:data:`REASONS`) of a pressure sample ``z`` in Pa: 0 if it may be fused."""
    z = float(z)
    if not np.isfinite(z):
        return CODE["nonfinite"]
    lo, hi = PRESSURE_RANGE_PA
    return 0 if lo < z < hi else CODE["out_of_range"]


def packet_reason(stamp, k, horizon, mode):
    """The reason code of a live BHP packet stamped at step ``stamp`` that arrives at step ``k``.

    ``future_stamp`` if it lies after ``k``, ``old_stamp`` if ``mode`` looks the
    stamp up in the history (``"rollback"``, ``"pseudo"``) and it is older than
    ``min(horizon, k)`` steps; else 0.

    Raises
    ------
    ValueError
        If the stamp is not a whole step number (a caller's mistake, not live data).
    """
    from mpdlib.estimation.fusion import _HORIZON_MODES
    if isinstance(stamp, bool) or not float(stamp).is_integer():
        raise ValueError(f"BHP stamp {stamp!r} is not a whole step number")
    age = k - int(stamp)
    if age < 0:
        return CODE["future_stamp"]
    if mode in _HORIZON_MODES and age > min(horizon, k):
        return CODE["old_stamp"]
    return 0


class FlowCheck:
    """Checks of the flow readings ``(q_in, q_out, q_fill)`` with hold of the last good value (module docstring).

    Parameters
    ----------
    q_max : float
        The pump limit, m^3/s (every pump).
    dt : float
        Grid step, s.
    rate_max : float, optional
        Largest rate of change of a reading, m^3/s per s (default ``q_max / RAMP_MIN_S``).
    """

    def __init__(self, q_max, dt, rate_max=None):
        self.q_max = check_positive("q_max", q_max, "m^3/s")
        self.dt = check_positive("dt", dt, "s")
        self.rate_max = self.q_max / RAMP_MIN_S if rate_max is None else check_positive("rate_max", rate_max,
                                                                                          "m^3/s per s")
        self.good = None          # last good reading of each flow, (3,)
        self.held = np.zeros(3, dtype=int)   # steps since each flow's last good reading

    def reason(self, j, q):
        """The reason code of reading ``q`` of flow ``j`` against the rules (0: good)."""
        if not np.isfinite(q):
            return CODE["nonfinite"]
        if q < -1e-9 * self.q_max:
            return CODE["negative_flow"]
        if q > FLOW_LIMIT_MARGIN * self.q_max:
            return CODE["above_pump_limit"]
        if self.good is not None and abs(q - self.good[j]) > self.rate_max * self.dt * (self.held[j] + 1) \
                + 1e-9 * self.q_max:
            return CODE["flow_rate"]
        return 0

    def screen(self, u):
        """``(u_used (3,), reasons (3,) int)``: each refused reading replaced by its flow's last good one."""
        u = np.asarray(u, dtype=float).reshape(3)
        reasons = np.array([self.reason(j, q) for j, q in enumerate(u)], dtype=int)
        if self.good is None:
            self.good = np.where(reasons == 0, u, 0.0)
        bad = reasons != 0
        self.good = np.where(bad, self.good, u)
        self.held = np.where(bad, self.held + 1, 0)
        return self.good.copy(), reasons


class StuckDetector:
    """Flat-line detection on one sensor's samples (module docstring).

    Parameters
    ----------
    sigma : float
        The sensor's noise standard deviation, Pa.
    window : int
        Consecutive samples whose spread is tested (>= 3).
    """

    def __init__(self, sigma, window=20):
        self.sigma = check_positive("sigma", sigma, "Pa")
        self.window = check_int("window", window, lo=3)
        self.recent = deque(maxlen=self.window)
        self.stuck_at = None      # the stuck value while flagged, else None

    @property
    def stuck(self):
        """Whether the sensor is flagged stuck."""
        return self.stuck_at is not None

    def update(self, z):
        """Take a finite, in-range sample ``z`` (Pa); return whether the sensor is (now) flagged stuck."""
        tol = STUCK_FRACTION * self.sigma
        if self.stuck_at is not None:
            if abs(z - self.stuck_at) <= 3.0 * tol:
                return True
            self.stuck_at = None  # moved: recovered; the window starts again
            self.recent.clear()
        self.recent.append(float(z))
        if len(self.recent) == self.window and np.std(self.recent, ddof=1) < tol:
            self.stuck_at = float(np.mean(self.recent))
        return self.stuck_at is not None
