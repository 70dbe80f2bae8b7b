"""Adapter exposing :class:`~mpdlib.plant.wellsim.simulator.WellSimulator` to the study runner.

Same calling convention as :class:`mpdlib.plant.design.DesignPlant`: ``reset`` at the
first grid point, then ``step(dt, q_in, q_out, q_fill)`` with flows held over
the step (zero-order hold), each returning a dict of outputs (SI). The
outputs always carry the keys of :data:`OUTPUT_KEYS`; extra keys may follow.
"""

import math

from mpdlib.plant.wellsim.config import WellSimConfig
from mpdlib.plant.wellsim.simulator import WellSimulator

OUTPUT_KEYS = ("t", "p_out", "bhp", "h", "rho_a", "rho_a_hyd", "fqref", "p_standpipe", "q_bit", "mud_mass",
               "q_in", "q_out", "q_fill", "sat_in", "sat_out", "sat_fill")
"""Keys every output dict of :class:`WellSimPlant` contains (stable); a superset of :data:`mpdlib.plant.OUTPUT_KEYS`."""


class WellSimPlant:
    """The high-fidelity well as a plant for :func:`mpdlib.studies.estimation.run_study`.

    Parameters
    ----------
    system : {"agr", "ors"}
    config : WellSimConfig, optional
    mud : Mud or str, optional
        Default: the calibrated mud of the system.
    n_cells : int
        Control volumes along string and annulus (default 100).
    h0 : float, optional
        Initial riser level (m above the pump); default the thesis level.
    **kw
        Overrides of :class:`WellSimConfig` fields (e.g. ``substeps=2``); unknown
        names raise a ValueError.
    """

    def __init__(self, system="agr", config=None, mud=None, n_cells=100, h0=None, **kw):
        config = WellSimConfig() if config is None else config
        if kw:
            if not isinstance(config, WellSimConfig):
                raise ValueError(f"config = {config!r} is not a WellSimConfig")
            config = config.with_(**kw)
        self.sim = WellSimulator(system, mud=mud, config=config, n_cells=n_cells, h0=h0)
        self.system = self.sim.system
        self.h0 = self.sim.h

    def reset(self, q_in, q_out, q_fill=0.0):
        """Initial steady state at these flows (m^3/s) and level ``h0``; returns the outputs at t = 0."""
        return _outputs(self.sim.steady_state(q_in, q_out, q_fill, h=self.h0))

    def step(self, dt, q_in, q_out, q_fill=0.0):
        """Advance ``dt`` s with these commanded flows (m^3/s, zero-order hold); return the outputs."""
        return _outputs(self.sim.step(dt, q_in, q_out, q_fill))


def _outputs(out):
    """The simulator's outputs with the plant keys the well has no value for: ``fqref`` (NaN).

    The well's friction is a Herschel-Bulkley curve, not a linear factor: there is
    no true "friction at 1000 l/min" parameter to compare a filter's estimate with.
    """
    out["fqref"] = math.nan
    return out
