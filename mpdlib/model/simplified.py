"""The simplified (design) models of thesis chapter 3 and their Jacobians (chapter 5).

State ``x = [h, rho_a, theta_1 .. theta_n]`` (SI): mud level above the extraction
pump (m), mean annulus density (kg/m^3) and the parameters of a friction model
from :mod:`mpdlib.model.friction`. Input ``u = (q_in, q_out, q_fill)`` in m^3/s.

AGR, seawater above the mud in the riser:

    dh/dt = (q_in - q_out) / A                                        (3.2)
    p_out = rho_w g (h_r - h) + rho_a g h + p0                        (3.3)
    p_bhp = rho_w g (h_r - h) + p0 + rho_a g (d + h - h_r) + F(q_in)  (3.4)

ORS, air at p0 above the mud, plus a fill pump:

    dh/dt = (q_in + q_f - q_out) / A                                  (3.5)
    p_out = rho_a g h + p0                                            (3.6)
    p_bhp = p0 + rho_a g (d + h - h_r) + F(q_in)                      (3.7)

Eq. 3.1 of the thesis prints ``q_in + q_out``; eq. 3.2, which follows from it,
and the rest of the thesis use ``q_in - q_out``, as here.
"""

import numpy as np

from mpdlib.model.friction import scalar_or_array
from mpdlib.params import check_system


class SimplifiedModel:
    """Design model of the AGR or ORS system with a given friction model.

    Every function evaluates on arrays: a state ``x`` of shape ``(n,)`` or
    ``(..., n)`` (a leading runs or time axis) gives pressures of shape ``(...)``
    and Jacobian rows of shape ``(..., n)``; flows broadcast against the leading
    axes. This is the only copy of eqs 3.2-3.7 in the library: the single and
    batched filters, the design plant and the Fisher information all call it.

    Parameters
    ----------
    system : {"agr", "ors"}
    well : mpdlib.params.WellParams
    friction : mpdlib.model.friction.FrictionModel
    """

    def __init__(self, system, well, friction):
        self.system = check_system(system)
        self.well = well
        self.friction = friction
        self.n = 2 + friction.n
        self.state_names = ("h", "rho_a", *friction.names)
        # seawater column above the mud only in AGR; in ORS it is air at p0
        self._rho_w = well.rho_w if self.system == "agr" else 0.0

    def dhdt(self, q_in, q_out, q_fill=0.0):
        """Level rate, eq. 3.2 (AGR) / 3.5 (ORS); AGR has no fill pump."""
        if self.system == "agr" and (q_fill != 0.0 if isinstance(q_fill, float) else np.any(np.asarray(q_fill) != 0.0)):
            raise ValueError(f"q_fill = {q_fill!r}: the AGR system has no fill pump; allowed value 0")
        return (q_in + q_fill - q_out) / self.well.A

    def f(self, x, u):
        """Augmented state derivative ``f(x, u)`` of sections 5.1/5.2: ``[dh/dt, 0, 0, ...]``."""
        dx = np.zeros(np.shape(x))
        dx[..., 0] = self.dhdt(*u)
        return dx

    def dfdx(self, x, u):
        """Jacobian ``F = df/dx`` of sections 5.1/5.2 (all zeros for this model)."""
        return np.zeros(np.shape(x) + (self.n,))

    def fd(self, x, u, dt):
        """State after ``dt`` s with ``u`` held: ``x + dt f(x, u)``, exact for this model (eq. A.21)."""
        return np.asarray(x, dtype=float) + dt * self.f(x, u)

    def Fd(self, x, u, dt):
        """Jacobian of :meth:`fd`: ``I + dt df/dx`` (eq. A.13; the identity here)."""
        return np.eye(self.n) + dt * self.dfdx(x, u)

    # --- what the estimate means ----------------------------------------------
    def mean_density(self, x):
        """Mean annulus density of eq. 3.4/3.7: the state ``rho_a`` itself, kg/m^3."""
        return np.asarray(x, dtype=float)[..., 1]

    def friction_flow(self, x, q_in):
        """The flow the friction sees: the main-pump flow ``q_in`` (m^3/s)."""
        return q_in

    def extra_states(self):
        """States after the friction parameters, ``{name: index}`` (none here)."""
        return {}

    # --- measurements -----------------------------------------------------------
    def p_out(self, x):
        """Pressure at the extraction pump, eq. 3.3 (AGR) / 3.6 (ORS), Pa."""
        w = self.well
        h, rho_a = x[..., 0], x[..., 1]
        return scalar_or_array(self._rho_w * w.g * (w.h_r - h) + rho_a * w.g * h + w.p0)

    def level_from_pout(self, p_out, rho_a):
        """The level at which eq. 3.3 / 3.6 gives ``p_out`` with density ``rho_a``, m (its inverse in ``h``)."""
        w = self.well
        return (p_out - w.p0 - self._rho_w * w.g * w.h_r) / ((rho_a - self._rho_w) * w.g)

    def hydrostatic_bhp(self, x):
        """Bottom-hole pressure without friction, Pa."""
        w = self.well
        h, rho_a = x[..., 0], x[..., 1]
        return scalar_or_array(self._rho_w * w.g * (w.h_r - h) + w.p0 + rho_a * w.g * (w.d + h - w.h_r))

    def bhp(self, x, q_in):
        """Bottom-hole pressure, eq. 3.4 (AGR) / 3.7 (ORS), Pa."""
        return self.hydrostatic_bhp(x) + self.friction.value(q_in, x[..., 2:])

    def profile(self, x, q_in, z):
        """Pressure at depths ``z`` below the rig (m), Pa: the static columns of eqs 3.3/3.4 (3.6/3.7).

        Above the mud surface (depth ``h_r - h``) the seawater (AGR) or the air
        (ORS, at ``p0``), then the mud of density ``rho_a``; the friction ``F(q_in)``
        is spread evenly over the well annulus, from the pump (zero) to the bit. Its
        value at ``z = h_r`` is ``p_out`` and at ``z = d`` the BHP, to rounding.
        """
        w = self.well
        z = np.asarray(z, dtype=float)
        zs = w.h_r - x[..., 0]
        top = self._rho_w * w.g * np.minimum(z, zs)
        mud = x[..., 1] * w.g * np.clip(z - zs, 0, None)
        return w.p0 + top + mud + self.friction.value(q_in, x[..., 2:]) * np.clip((z - w.h_r) / (w.d - w.h_r), 0, 1)

    def H_pout(self, x):
        """Row ``d p_out / dx``: ``[(rho_a - rho_w) g, g h, 0 ...]`` (sections 5.1/5.2)."""
        w = self.well
        row = np.zeros(np.shape(x))
        row[..., 0] = (x[..., 1] - self._rho_w) * w.g
        row[..., 1] = w.g * x[..., 0]
        return row

    def H_bhp(self, x, q_in):
        """Row ``d p_bhp / dx``: ``[(rho_a - rho_w) g, (d + h - h_r) g, dF/dtheta]`` (5.1/5.2)."""
        w = self.well
        phi = self.friction.grad(q_in)
        row = np.zeros(np.broadcast_shapes(np.shape(x)[:-1], phi.shape[:-1]) + (self.n,))
        row[..., 0] = (x[..., 1] - self._rho_w) * w.g
        row[..., 1] = (w.d + x[..., 0] - w.h_r) * w.g
        row[..., 2:] = phi
        return row

    def measure(self, x, q_in):
        """Both measurements ``h(x) = [p_out, p_bhp]`` of section 5.1, Pa, shape ``(..., 2)``."""
        return np.stack(np.broadcast_arrays(self.p_out(x), self.bhp(x, q_in)), axis=-1)

    def H(self, x, q_in):
        """Measurement Jacobian ``H = dh/dx``, shape ``(..., 2, n)``, of section 5.1/5.2."""
        return np.stack(np.broadcast_arrays(self.H_pout(x), self.H_bhp(x, q_in)), axis=-2)
