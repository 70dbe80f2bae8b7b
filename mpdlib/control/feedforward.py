"""Friction feed-forward for pipe connections (beyond the thesis).

During a connection the main-pump flow ``q_in`` is known in advance. The friction
the main pump is about to stop supplying, ``F(q_in)`` from the well's friction
curve (the ``friction`` chapter), must be replaced by hydrostatic head, i.e. by
level. Over the coming ``lead`` seconds of the known schedule the friction
changes by ``dF = F(q_in(t + lead)) - F(q_in(t))``; the feed-forward spreads the
matching level change over that window,

    dh/dt = -dF / (dp/dh) / lead,

and adds ``-A dh/dt`` to the net extraction. The level so starts to move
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
    area : float
        Riser annulus area, m^2.
    dpdh : float
        BHP change per metre of level, Pa/m (``(rho_a - rho_w) g``).
    lead : float
        Look-ahead window, s.
    """

    def __init__(self, q, friction, schedule, area, dpdh, lead):
        self.q, self.F = np.asarray(q, dtype=float), np.asarray(friction, dtype=float)
        self.schedule = schedule
        self.area = check_positive("area", area, "m^2")
        self.dpdh = check_positive("dpdh", dpdh, "Pa/m")
        self.lead = check_positive("lead", lead, "s")

    def __call__(self, t):
        """Feed-forward on the net extraction at time ``t``, m^3/s."""
        dF = (np.interp(self.schedule.at(t + self.lead)[0], self.q, self.F)
              - np.interp(self.schedule.at(t)[0], self.q, self.F))
        return self.area * dF / self.dpdh / self.lead  # -A dh/dt with dh/dt = -dF / (dp/dh) / lead
