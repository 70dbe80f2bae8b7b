"""Pump actuators: saturation to [0, q_max] and a rate limit.

Commanded rates outside ``[0, q_max]`` are clipped by the pump -- actuator
physics, not input validation -- and reported with a saturation flag. The
applied rate then moves towards the clipped command by at most
``rate_max * dt`` per (sub)step. A non-finite command is a caller's bug and is
refused with a ValueError.
"""

import math

from mpdlib.validate import check_real


class Pump:
    """One pump with saturation and rate limit (see :class:`~mpdlib.plant.wellsim.config.PumpSpec`).

    Attributes
    ----------
    q : float
        Applied rate (m^3/s, pit conditions).
    saturated : bool
        Whether the last command was outside ``[0, q_max]``.
    rate_limited : bool
        Whether the rate limit held the applied rate back on the last advance.
    """

    def __init__(self, name, spec):
        self.name, self.spec = name, spec
        self.q, self.target, self.saturated, self.rate_limited = 0.0, 0.0, False, False

    def command(self, q_cmd):
        """Take a new command: clip it to ``[0, q_max]`` and set the saturation flag."""
        q_cmd = check_real(self.name, q_cmd, unit="m^3/s (commanded pump rate)")
        self.target = min(max(q_cmd, 0.0), self.spec.q_max)
        self.saturated = not (0.0 <= q_cmd <= self.spec.q_max)
        return self.target

    def set(self, q_cmd):
        """Command and apply at once (no rate limit): the initial steady state."""
        self.q = self.command(q_cmd)
        self.rate_limited = False
        return self.q

    def advance(self, dt):
        """Move the applied rate towards the target over ``dt`` seconds; return the new applied rate."""
        r = self.spec.rate_max
        dq = self.target - self.q
        if r is not None and abs(dq) > r * dt:
            self.q += math.copysign(r * dt, dq)
            self.rate_limited = True
        else:
            self.q = self.target
            self.rate_limited = False
        return self.q
