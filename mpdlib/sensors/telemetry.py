"""Sensors and telemetry: p_out by cable, BHP by mud pulse (thesis 6.4, 7.2).

* ``p_out`` is sampled every ``pout_interval_s`` (1 s) and arrives at once.
* BHP is either continuous (``bhp_interval_s`` equal to the step, ``bhp_delay_s``
  0) or sampled every ``bhp_interval_s`` and delivered ``bhp_delay_s`` later
  (30 s and 30 s in the thesis).
* Mud-pulse telemetry needs flow: a BHP sample is not sent when the main-pump
  flow at its sampling time is below ``bhp_min_flow`` (400 l/min in figure 7.8).
* Either sensor can be absent in a list of windows ``[(t0, t1), ...]`` (s): a
  sample whose sampling time lies in ``[t0, t1)`` is lost.
* Gaussian noise with standard deviations ``sigma_pout`` and ``sigma_bhp`` (Pa) is
  drawn from a seeded :class:`numpy.random.Generator` (one per run for a batch).
"""

from collections import deque
from dataclasses import dataclass, field

import numpy as np

from mpdlib.noise import NoiseStream
from mpdlib.validate import check_positive, check_real


def check_windows(name, windows):
    """Check a list of time windows ``[(t0, t1), ...]`` with ``0 <= t0 < t1`` (s) and return it as tuples."""
    out = []
    if isinstance(windows, (str, bytes)) or not hasattr(windows, "__iter__"):
        raise ValueError(f"{name} = {windows!r} must be a list of [t0, t1] windows in s")
    for i, w in enumerate(windows):
        if not hasattr(w, "__len__") or len(w) != 2:
            raise ValueError(f"{name}[{i}] = {w!r} must be a pair (t0, t1) in s")
        t0 = check_real(f"{name}[{i}][0]", w[0], lo=0.0, unit="s")
        t1 = check_real(f"{name}[{i}][1]", w[1], lo=t0, lo_open=True, unit="s")
        out.append((t0, t1))
    return tuple(out)


@dataclass(frozen=True)
class SensorConfig:
    """Sampling, delay, gating, outages and noise of the two pressure sensors (SI)."""

    sigma_pout: float = 0.05e5
    sigma_bhp: float = 0.2e5
    pout_interval_s: float = 1.0
    bhp_interval_s: float = 1.0
    bhp_delay_s: float = 0.0
    bhp_min_flow: float = 0.0
    pout_outages: tuple = field(default_factory=tuple)
    bhp_outages: tuple = field(default_factory=tuple)

    def __post_init__(self):
        check_positive("sigma_pout", self.sigma_pout, "Pa")
        check_positive("sigma_bhp", self.sigma_bhp, "Pa")
        check_positive("pout_interval_s", self.pout_interval_s, "s")
        check_positive("bhp_interval_s", self.bhp_interval_s, "s")
        check_real("bhp_delay_s", self.bhp_delay_s, lo=0.0, unit="s")
        check_real("bhp_min_flow", self.bhp_min_flow, lo=0.0, unit="m^3/s")
        object.__setattr__(self, "pout_outages", check_windows("pout_outages", self.pout_outages))
        object.__setattr__(self, "bhp_outages", check_windows("bhp_outages", self.bhp_outages))


def _in_windows(t, windows):
    return any(t0 <= t < t1 for t0, t1 in windows)


class Telemetry:
    """Turns the true pressures at each grid step into what reaches the rig.

    Parameters
    ----------
    cfg : SensorConfig
    dt : float
        Grid step, s. Intervals and delays must be whole multiples of it.
    rng : numpy.random.Generator or sequence of Generator
        The sensor noise: one generator, or one per run for a batch (the
        pressures are then arrays ``(R,)``; see :class:`mpdlib.noise.NoiseStream`).

    Notes
    -----
    Per step ``k`` the telemetry draws one p_out noise value when p_out is
    sampled, then one BHP noise value when BHP is sampled, whether or not the
    sample is then lost to an outage or to gating: a lost sample never shifts the
    noise of the later ones.
    """

    def __init__(self, cfg, dt, rng):
        self.cfg = cfg
        self.dt = check_positive("dt", dt, "s")
        self.noise = NoiseStream(rng)
        self.pout_every = self._steps("pout_interval_s", cfg.pout_interval_s, lo=1)
        self.bhp_every = self._steps("bhp_interval_s", cfg.bhp_interval_s, lo=1)
        self.delay = self._steps("bhp_delay_s", cfg.bhp_delay_s, lo=0)
        self.queue = deque()

    def _steps(self, name, value, lo):
        n = value / self.dt
        if abs(n - round(n)) > 1e-9 or round(n) < lo:
            raise ValueError(f"{name} = {value:g} s must be a whole multiple (>= {lo}) of the step dt = {self.dt:g} s")
        return int(round(n))

    def flows(self, k, u):
        """The flows ``(q_in, q_out, q_fill)`` the rig's flow meters read at step ``k``: exact, ``u`` itself."""
        return u

    def sample(self, k, p_out, bhp, q_in):
        """Sample step ``k`` and return ``(z_pout or None, arrivals)``.

        ``arrivals`` lists the BHP samples that reach the rig at step ``k`` as
        ``(stamp_step, value)``; values are in Pa. For a batch, the values are
        arrays ``(R,)``, NaN in the runs whose sample was gated off (``q_in`` may
        then differ per run).
        """
        cfg, t = self.cfg, k * self.dt
        z_pout = None
        if k % self.pout_every == 0:
            noise = cfg.sigma_pout * self.noise.draw()  # drawn always: outages never shift the stream
            if not _in_windows(t, cfg.pout_outages):
                z_pout = p_out + noise
        if k % self.bhp_every == 0:
            noise = cfg.sigma_bhp * self.noise.draw()  # drawn always: gating never shifts the stream
            sent = np.asarray(q_in) >= cfg.bhp_min_flow
            if np.any(sent) and not _in_windows(t, cfg.bhp_outages):
                z = bhp + noise
                self.queue.append((k + self.delay, k, z if sent.all() else np.where(sent, z, np.nan)))
        arrivals = []
        while self.queue and self.queue[0][0] <= k:
            _, stamp, z = self.queue.popleft()
            arrivals.append((stamp, z))
        return z_pout, arrivals
