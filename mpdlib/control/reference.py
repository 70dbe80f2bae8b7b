"""Set-point schedules of the chapter-8 studies (bar, at the edge).

* :func:`tracking_reference` -- the thesis's staircase (sections 8.1, 8.2): steps
  of ``step_bar`` every ``every_s`` seconds, whether or not the pumps can follow;
* :class:`RampedReference` -- the same set points, each reached by a ramp at a
  rate the pumps can follow (a fraction of the slew rate,
  :mod:`mpdlib.control.slew`) and then held for a dwell time.
"""

import numpy as np

from mpdlib.validate import check_positive, check_real


def staircase_levels(start_bar, low_bar, end_bar, step_bar):
    """The set points of the staircase: ``start_bar`` down to ``low_bar`` and up to ``end_bar``, bar."""
    down = int(round((start_bar - low_bar) / step_bar))
    up = int(round((end_bar - low_bar) / step_bar))
    return [start_bar - n * step_bar for n in range(down + 1)] + [low_bar + n * step_bar for n in range(1, up + 1)]


def tracking_reference(t, start_bar, low_bar, end_bar, step_bar, every_s):
    """Set point of the tracking study (thesis 8.1, 8.2), bar.

    From ``start_bar`` down to ``low_bar`` in ``-step_bar`` steps every
    ``every_s`` seconds, then up to ``end_bar`` in ``+step_bar`` steps.
    """
    levels = staircase_levels(start_bar, low_bar, end_bar, step_bar)
    return levels[min(int(t // every_s), len(levels) - 1)]


class RampedReference:
    """A staircase the pumps can follow: ramps at given rates between the set points, each then held.

    Set point ``i`` (``levels[i]``) is held for ``dwell_s``; the move to
    ``levels[i+1]`` is a ramp at ``rate_up`` (rising) or ``rate_down``
    (falling). The run starts with a dwell at ``levels[0]``.

    Parameters
    ----------
    levels : sequence of float
        Set points, bar (e.g. :func:`staircase_levels`).
    rate_up, rate_down : float
        Ramp rates, bar/s, ``> 0``.
    dwell_s : float
        Hold at each set point, s, ``>= 0``.
    """

    def __init__(self, levels, rate_up, rate_down, dwell_s):
        levels = [check_real(f"levels[{i}]", v, unit="bar") for i, v in enumerate(levels)]
        if not levels:
            raise ValueError("levels = []: a reference needs at least one set point")
        rate_up = check_positive("rate_up", rate_up, "bar/s")
        rate_down = check_positive("rate_down", rate_down, "bar/s")
        dwell_s = check_real("dwell_s", dwell_s, lo=0.0, unit="s")
        t, r = [0.0, dwell_s], [levels[0], levels[0]]
        for a, b in zip(levels[:-1], levels[1:]):
            t.append(t[-1] + abs(b - a) / (rate_up if b > a else rate_down))
            r.append(b)
            t.append(t[-1] + dwell_s)
            r.append(b)
        self.t, self.r = np.array(t), np.array(r)

    @property
    def duration(self):
        """Time of the last breakpoint (the end of the last dwell), s."""
        return float(self.t[-1])

    def __call__(self, t):
        """Set point at ``t``, bar."""
        return float(np.interp(t, self.t, self.r))

    def rate(self, t):
        """``dr/dt`` at ``t``, bar/s (of the segment that starts at or before ``t``; 0 outside the ramps)."""
        i = int(np.searchsorted(self.t, t, side="right")) - 1
        if i < 0 or i >= len(self.t) - 1 or self.t[i + 1] == self.t[i]:
            return 0.0
        return float((self.r[i + 1] - self.r[i]) / (self.t[i + 1] - self.t[i]))
