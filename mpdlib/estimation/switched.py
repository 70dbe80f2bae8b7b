"""Switched filters: one augmented EKF per band of main-pump flow (thesis section 7.3).

The thesis tries three EKFs, each with its own linear friction factor, and
switches between them by q_in, hoping the bank learns a piecewise-linear
friction. This module makes the rule and the hand-over explicit.

Switching rule
    At each step the active filter is the one whose band ``[edges[i],
    edges[i+1])`` contains the main-pump flow ``u[0]`` of that step. Bands
    cover ``[0, inf)``.

Hand-over (filter ``i`` -> filter ``j``)
    The new filter takes the old filter's level and density and their 2x2
    covariance block, ``x_j[:2] = x_i[:2]``, ``P_j[:2, :2] = P_i[:2, :2]``: the
    well has one level and one density, whatever filter tracks them. It keeps
    its own friction state and variance, ``x_j[2:]``, ``P_j[2:, 2:]``, frozen
    since it was last active (an inactive friction factor is not propagated:
    nothing measures it). The cross-covariance between (h, rho_a) and filter
    ``j``'s friction is set to zero: filter ``j``'s old correlations describe a
    level and density that have since moved on, and a zero keeps ``P_j``
    positive semi-definite.

The bank behaves like one filter towards :class:`~mpdlib.estimation.fusion.DelayedFusion`
(``predict``, ``update_many``, ``snapshot``/``restore`` of all filters and the
active index), so late BHP samples are fused by rollback across switches.
"""

import numpy as np

from mpdlib.validate import check_real


class SwitchedEKF:
    """A bank of :class:`~mpdlib.estimation.ekf.AugmentedEKF`, one per flow band.

    Parameters
    ----------
    filters : list of AugmentedEKF
        One filter per band; they must share the model's level/density layout.
    edges : sequence of float
        Interior band edges in m^3/s, strictly increasing, ``len(filters) - 1``
        of them; band ``i`` is ``[edges[i-1], edges[i])`` with ``edges[-1] = 0``
        and ``edges[n] = inf``.
    q0 : float
        Main-pump flow at the start (m^3/s): it picks the first active filter.
    """

    def __init__(self, filters, edges, q0):
        if len(filters) < 2:
            raise ValueError(f"a switched bank needs at least two filters, got {len(filters)}")
        edges = [check_real(f"edges[{i}]", e, lo=0.0, lo_open=True, unit="m^3/s") for i, e in enumerate(edges)]
        if len(edges) != len(filters) - 1:
            raise ValueError(f"edges has {len(edges)} entries; expected {len(filters) - 1} for {len(filters)} filters")
        if any(b <= a for a, b in zip(edges[:-1], edges[1:])):
            raise ValueError(f"edges = {edges} must be strictly increasing")
        self.filters = list(filters)
        self.edges = np.asarray(edges, dtype=float)
        self.active = self.band(check_real("q0", q0, lo=0.0, unit="m^3/s"))
        self.switches = 0

    def band(self, q_in):
        """Index of the band that contains ``q_in``."""
        return int(np.searchsorted(self.edges, q_in, side="right"))

    def _hand_over(self, j):
        i = self.active
        if i == j:
            return
        src, dst = self.filters[i], self.filters[j]
        dst.x[:2] = src.x[:2]
        dst.P[:2, :2] = src.P[:2, :2]
        dst.P[:2, 2:] = 0.0
        dst.P[2:, :2] = 0.0
        self.active = j
        self.switches += 1

    @property
    def ekf(self):
        """The active filter."""
        return self.filters[self.active]

    # --- the filter interface DelayedFusion uses ---------------------------
    def predict(self, u):
        """Switch to the band of ``u[0]`` (with hand-over), then predict that filter."""
        self._hand_over(self.band(u[0]))
        self.ekf.predict(u)
        for f in self.filters:             # every filter's flow noise counts the change from the same last flow
            f._q_last = self.ekf._q_last

    def update_many(self, meas):
        """Fuse measurements in the active filter."""
        self.ekf.update_many(meas)

    def inflate(self, A):
        """Inflate the active filter's covariance by ``A`` (physical units; :meth:`ScaledFilter.inflate
        <mpdlib.estimation.ekf.ScaledFilter.inflate>`)."""
        self.ekf.inflate(A)

    def shift(self, dx):
        """Add ``dx`` (physical units) to the active filter's state."""
        self.ekf.shift(dx)

    def snapshot(self):
        """Active index, switch count and every filter's state and covariance."""
        return self.active, self.switches, [f.snapshot() for f in self.filters]

    def restore(self, snap):
        """Reset the bank to a :meth:`snapshot`."""
        self.active, self.switches, snaps = snap
        for f, s in zip(self.filters, snaps):
            f.restore(s)

    # --- views the loop and the recorder read --------------------------------
    model = property(lambda self: self.ekf.model, doc="The active filter's design model.")
    dt = property(lambda self: self.ekf.dt, doc="The filter step, s.")
    x_phys = property(lambda self: self.ekf.x_phys, doc="The active filter's estimate, physical units.")
    P_phys = property(lambda self: self.ekf.P_phys, doc="The active filter's covariance, physical units.")

    def innovation(self):
        """The active filter's last innovation (see :meth:`mpdlib.estimation.ekf.ScaledFilter.innovation`)."""
        return self.ekf.innovation()

    def trace(self):
        """Per-step record: the index of the active filter."""
        return {"active_filter": self.active}

    def summary(self):
        """Final friction factor of each band's filter and its standard deviation, Pa/(m^3/s)."""
        return {"n_switches": self.switches,
                "fa_bands_final": [float(f.x_phys[2]) for f in self.filters],
                "fa_bands_std_final": [float(np.sqrt(f.P_phys[2, 2])) for f in self.filters]}
