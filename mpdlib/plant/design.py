"""The design plant: the thesis's own simplified model used as the truth (chapter 6).

The true level follows eq. 3.2 / 3.5 exactly under zero-order-hold flows, plus
an optional flow disturbance (process noise) of standard deviation
``sigma_q`` (m^3/s) held over each step. Density and friction are constants of
the run, or slow random walks when ``sigma_rho`` > 0. The friction is linear,
``F_a q_in``, as in section 5.1.

The plant refuses to let the level leave the riser: the level reaching the
rig (``h >= h_r``) or falling to the pump (``h <= 0``) raises
:class:`WellLevelError`.
"""

import numpy as np

from mpdlib.model.friction import Q_REF, Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.noise import NoiseStream
from mpdlib.validate import check_positive, check_real


class WellLevelError(RuntimeError):
    """The riser mud level left (0, h_r): the well would overflow or the pump run dry."""


class DesignPlant:
    """Truth from the simplified model of chapter 3, for one run or a batch of runs.

    Parameters
    ----------
    system : {"agr", "ors"}
    well : mpdlib.params.WellParams
    truth : mpdlib.params.MudState
        Initial level, density and linear friction factor (the same for every run).
    rng : numpy.random.Generator or sequence of Generator
        The plant's noise: one generator, or one per run (a batch; the state then
        has a leading runs axis and every output is an array ``(R,)``).
    sigma_q : float
        Flow-disturbance standard deviation, m^3/s (0 = none).
    sigma_rho : float
        Density random-walk intensity, kg/m^3 per sqrt(s) (0 = constant).

    Notes
    -----
    Per step ``k >= 1`` the plant draws, from its generator, one flow-disturbance
    value if ``sigma_q > 0`` and then one density value if ``sigma_rho > 0``.
    """

    def __init__(self, system, well, truth, rng, sigma_q=0.0, sigma_rho=0.0):
        truth.check_against(well)
        self.model = SimplifiedModel(system, well, Linear())
        self.system = self.model.system
        self.noise = NoiseStream(rng)
        x = np.array([truth.h, truth.rho_a, truth.F_a], dtype=float)
        self.x = x if self.noise.n_runs is None else np.tile(x, (self.noise.n_runs, 1))
        self.sigma_q = check_real("sigma_q", sigma_q, lo=0.0, unit="m^3/s")
        self.sigma_rho = check_real("sigma_rho", sigma_rho, lo=0.0, unit="kg/m^3/sqrt(s)")
        self.t = 0.0
        self.u = (0.0, 0.0, 0.0)

    def reset(self, q_in, q_out, q_fill=0.0):
        """Start at ``t = 0`` with these flows and return the outputs there."""
        self.u = (q_in, q_out, q_fill)
        self.model.dhdt(*self.u)  # refuses q_fill != 0 for AGR
        return self.outputs()

    def step(self, dt, q_in, q_out, q_fill=0.0):
        """Advance ``dt`` s with the flows ``(q_in, q_out, q_fill)`` held (zero-order hold).

        Returns the outputs at the end of the step; the BHP there sees this ``q_in``.
        """
        check_positive("dt", dt, "s")
        w = self.model.well
        self.u = (q_in, q_out, q_fill)
        dq = self.sigma_q * self.noise.draw() if self.sigma_q > 0 else 0.0
        self.x[..., 0] += dt * (self.model.dhdt(*self.u) + dq / w.A)
        if self.sigma_rho > 0:
            self.x[..., 1] += self.sigma_rho * np.sqrt(dt) * self.noise.draw()
        self.t += dt
        h = self.x[..., 0]
        bad = ~((0.0 < h) & (h < w.h_r))
        if np.any(bad):
            r = int(np.flatnonzero(np.atleast_1d(bad))[0])
            run = "" if np.ndim(h) == 0 else f" (run {r})"
            raise WellLevelError(f"mud level h = {np.atleast_1d(h)[r]:.2f} m at t = {self.t:g} s left the riser{run}; "
                                 f"allowed range (0, {w.h_r:g}) m above the extraction pump")
        return self.outputs()

    def outputs(self):
        """True outputs at the current time (SI); see :data:`mpdlib.plant.OUTPUT_KEYS`."""
        q_in, q_out, q_fill = self.u
        m, x = self.model, self.x
        return {
            "t": self.t, "p_out": m.p_out(x), "bhp": m.bhp(x, q_in),
            "h": x[..., 0].copy(), "rho_a": x[..., 1].copy(), "rho_a_hyd": x[..., 1].copy(),
            "friction": m.friction.value(q_in, x[..., 2:]), "fqref": m.friction.value(Q_REF, x[..., 2:]),
            "q_in": q_in, "q_out": q_out, "q_fill": q_fill, "q_bit": q_in,
        }
