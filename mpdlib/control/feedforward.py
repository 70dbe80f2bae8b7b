"""Friction feed-forward for pipe connections (beyond the thesis).

During a connection the main-pump flow ``q_in`` is known in advance. The friction
the main pump is about to stop supplying, ``F(q_in)`` from the well's friction
curve (the ``friction`` chapter), must be replaced by hydrostatic head, i.e. by
mud volume in the riser. Over the coming ``lead`` seconds of the known schedule
the friction changes by ``dF = F(q_in(t + lead)) - F(q_in(t))``; the feed-forward
spreads the matching volume change over that window,

    dV/dt = -dF / G / lead,      G = (dp/dh) / A   (mpdlib.control.slew),

and adds ``-dV/dt`` to the net extraction. The level so starts to move
``lead`` seconds before the friction is lost, at a rate the pumps can deliver.
"""

import numpy as np

from mpdlib.validate import check_positive


class FrictionFeedForward:
    """Net-extraction feed-forward from a friction curve and the known main-pump schedule.

    Parameters
    ----------
    q, friction : array_like
        The friction curve: flows (m^3/s, increasing) and friction (Pa).
    schedule : mpdlib.studies.profiles.FlowProfile
        The main-pump schedule (its ``q_in``).
    gain : float
        Level gain ``G = (dp/dh) / A``, Pa/m^3 (:func:`mpdlib.control.slew.level_gain`).
    lead : float
        Look-ahead window, s.
    """

    def __init__(self, q, friction, schedule, gain, lead):
        self.q, self.F = np.asarray(q, dtype=float), np.asarray(friction, dtype=float)
        self.schedule = schedule
        self.gain = check_positive("gain", gain, "Pa/m^3")
        self.lead = check_positive("lead", lead, "s")

    def __call__(self, t):
        """Feed-forward on the net extraction at time ``t``, m^3/s."""
        dF = (np.interp(self.schedule.at(t + self.lead)[0], self.q, self.F)
              - np.interp(self.schedule.at(t)[0], self.q, self.F))
        return dF / self.gain / self.lead  # -dV/dt with dV/dt = -dF / G / lead
