"""The augmented extended Kalman filter of thesis chapter 5 and appendix A, on filterpy.

Discretisation (appendix A.1): forward Euler over the filter step ``dt``::

    x_k = x_{k-1} + dt * f(x_{k-1}, u_{k-1})              (A.9, A.21)
    F_{k-1} = I + dt * df/dx,   L = I,   Q_k = Q_c * dt    (A.13, A.15)
    P_k^- = F P^+ F^T + L Q L^T                            (A.19)
    K_k = P^- H^T (H P^- H^T + M R M^T)^-1,  M = I         (A.20)
    x_k^+ = x_k^- + K [y_k - h(x_k^-)]                     (A.24)
    P_k^+ = (I - K H) P^- (I - K H)^T + K R K^T            (Joseph form of A.25)

Every design model provides its own step ``fd(x, u, dt)`` and its Jacobian
``Fd``. For the models of chapter 3 the dynamics are linear (``df/dx = 0``), so
the Euler step above is exact under zero-order-hold flows and is what
:meth:`SimplifiedModel.fd <mpdlib.model.simplified.SimplifiedModel.fd>` returns;
:class:`~mpdlib.model.compressible.CompressibleModel`, whose bit-flow lag Euler
would integrate poorly, returns its exact discretisation. The Joseph update is filterpy's own; after each
step ``P`` is also symmetrised, ``P <- (P + P^T)/2``.

State scaling
-------------
The filter's state is ``s = S^-1 x`` with ``S = diag(1 m, 1 kg/m^3, scale_i)``:
level in m, density in kg/m^3 and each friction parameter in the size that gives
1 bar of friction at 1000 l/min (``mpdlib.model.friction``). Then every state's
uncertainty is O(1-100) in its unit, the covariance is well conditioned, and the
friction state reads directly as "bar of friction at 1000 l/min". With
``scaled=False`` the filter runs on the physical state (F_a ~ 1e7-1e8), to show
what scaling changes (the ``nominal-*`` chapters do).
"""

import numpy as np
from filterpy.kalman import ExtendedKalmanFilter

from mpdlib.validate import check_positive, check_real


SLOTS = ("pout", "bhp")
"""The measurement slots of :meth:`ScaledFilter.innovation`: p_out, then BHP."""


class ScaledFilter:
    """What every single-run filter of this package shares: the scaled state and its views.

    The filter keeps ``x`` (scaled, shape ``(n, 1)`` or ``(n,)``), ``P`` (scaled),
    ``scale`` and ``model``; after :meth:`update_many` it keeps filterpy's
    innovation ``y`` and its covariance ``S`` for the kinds in ``last_kinds``.
    """

    last_kinds = ()
    noise = None      # a FlowNoise (mpdlib.estimation.processnoise): Q per step from the flow change
    _q_last = None    # the main-pump flow of the last predict, m^3/s (for the flow change)

    def set_flow_noise(self, noise, q0):
        """Let ``Q`` follow the flow change (:class:`~mpdlib.estimation.processnoise.FlowNoise`), from flow ``q0``."""
        self.noise, self._q_last = noise, float(q0)

    _phi = 1.0        # this step's decay of the model-error state (FlowNoise), 1 without

    def _step_noise(self, u):
        """Set ``Q`` and the model-error state's decay of this step from the flow change of ``u``."""
        if self.noise is None:
            return
        q = float(np.ravel(u)[0])
        self._phi, self.Q = self.noise(q, q - self._q_last)
        self._q_last = q

    def _decay(self, x_scaled):
        """The model-error state's transition ``b <- φ b`` on a scaled state (a no-op without flow noise)."""
        if self.noise is not None and self._phi != 1.0:
            x_scaled = np.array(x_scaled, dtype=float)
            x_scaled[self.noise.index] *= self._phi
        return x_scaled

    # --- snapshots for rollback (mpdlib.estimation.fusion) ------------------
    def snapshot(self):
        """Copy of the filter's state and covariance (and the last flow, which the flow noise needs)."""
        return self.x.copy(), self.P.copy(), self._q_last

    def restore(self, snap):
        """Reset the filter to a :meth:`snapshot`."""
        self.x, self.P, self._q_last = snap[0].copy(), snap[1].copy(), snap[2]

    def inflate(self, A):
        """Add ``A`` (physical units: a covariance ``(n, n)`` or variances ``(n,)``) to the covariance.

        For :mod:`mpdlib.estimation.guard`: the covariance inflation when a fault is flagged.
        """
        A = np.asarray(A, dtype=float)
        A = np.diag(A) if A.ndim == 1 else A
        self.P = self.P + A / np.outer(self.scale, self.scale)
        self.P = 0.5 * (self.P + self.P.T)

    def shift(self, dx):
        """Add ``dx`` (physical units, ``(n,)``) to the state (:mod:`mpdlib.estimation.guard`)."""
        self.x = self.x + (np.asarray(dx, dtype=float) / self.scale).reshape(np.shape(self.x))

    # --- physical views -------------------------------------------------
    @property
    def x_phys(self):
        """Current estimate in physical units (1-D)."""
        return np.ravel(self.x) * self.scale

    @property
    def P_phys(self):
        """Current covariance in physical units."""
        return self.P * np.outer(self.scale, self.scale)

    def predict_bhp(self, q_in):
        """BHP estimate from the current state at main-pump flow ``q_in``, Pa."""
        return self.model.bhp(self.x_phys, q_in)

    def predict_pout(self):
        """p_out estimate from the current state, Pa."""
        return self.model.p_out(self.x_phys)

    def innovation(self):
        """Innovation and its covariance of the last update over the slots :data:`SLOTS`, Pa and Pa^2.

        Returns ``(y (2,), S (2, 2))``, NaN where that measurement was not fused
        (all NaN after a step without measurements).
        """
        y, S = np.full(2, np.nan), np.full((2, 2), np.nan)
        kinds = self.last_kinds
        if kinds:
            yv, Sv = np.ravel(self.y), self.S
            for a, ka in enumerate(kinds):
                i = SLOTS.index(ka)
                y[i] = yv[a]
                for b, kb in enumerate(kinds):
                    S[i, SLOTS.index(kb)] = Sv[a, b]
        return y, S

    def trace(self):
        """Per-step quantities beyond the state to record (none for a single filter)."""
        return {}

    # --- the measurements of one step (both filters) --------------------------
    def _predicted(self, x, kinds, q_ins):
        """The model's measurements ``h(x)`` (eqs 3.3-3.4 / 3.6-3.7) of the kinds fused at a step, Pa, 1-D."""
        return np.array([self.model.p_out(x) if k == "pout" else self.model.bhp(x, q) for k, q in zip(kinds, q_ins)])

    def _unpack(self, meas):
        """``(kinds, z, q_ins, R)`` of a list of ``(kind, value, q_in)`` entries."""
        kinds = [m[0] for m in meas]
        z = np.array([m[1] for m in meas], dtype=float)
        R = np.diag([self.sigma_pout ** 2 if k == "pout" else self.sigma_bhp ** 2 for k in kinds])
        return kinds, z, [m[2] for m in meas], R

    def summary(self):
        """Final quantities beyond the state for the run's metrics (none for a single filter)."""
        return {}


class AugmentedEKF(ScaledFilter, ExtendedKalmanFilter):
    """Augmented EKF for ``[h, rho_a, theta]`` of a :class:`~mpdlib.model.simplified.SimplifiedModel`.

    Parameters
    ----------
    model : mpdlib.model.simplified.SimplifiedModel
        The design model, including its friction model.
    x0 : array_like
        Initial estimate, physical units (m, kg/m^3, friction parameters in SI).
    P0_std : array_like
        Initial standard deviations, physical units. A zero (with a zero in
        ``q_std``) keeps that state fixed at its initial value: a known parameter.
    q_std : array_like
        Process-noise intensities, physical units per sqrt(s) (random walks).
    sigma_pout, sigma_bhp : float
        Measurement-noise standard deviations, Pa.
    dt : float
        Filter step, s.
    scaled : bool
        Run on the scaled state (see module docstring).
    """

    def __init__(self, model, x0, P0_std, q_std, sigma_pout, sigma_bhp, dt=1.0, scaled=True):
        n = model.n
        super().__init__(dim_x=n, dim_z=1)
        self.model = model
        self.dt = check_positive("dt", dt, "s")
        for name, v, lo, lo_open in (("x0", x0, None, False), ("P0_std", P0_std, 0.0, False),
                                     ("q_std", q_std, 0.0, False)):
            if np.shape(v) != (n,):
                raise ValueError(f"{name} has shape {np.shape(v)}; expected ({n},) for this model")
            for i, vi in enumerate(np.asarray(v, dtype=float)):
                check_real(f"{name}[{i}]", float(vi), lo=lo, lo_open=lo_open)
        scale = np.ones(n)
        if scaled:
            nf = model.friction.n
            scale[2:2 + nf] = model.friction.scale
            # states after the friction parameters (e.g. q_bit of CompressibleModel) bring their own scale
            scale[2 + nf:] = getattr(model, "extra_scale", np.ones(n - 2 - nf))
        self.scale = scale
        self.x = (np.asarray(x0, dtype=float) / scale).reshape(n, 1)
        self.P = np.diag((np.asarray(P0_std, dtype=float) / scale) ** 2)
        self.Q = np.diag((np.asarray(q_std, dtype=float) / scale) ** 2 * self.dt)
        self.sigma_pout = check_positive("sigma_pout", sigma_pout, "Pa")
        self.sigma_bhp = check_positive("sigma_bhp", sigma_bhp, "Pa")

    # --- propagation (A.19, A.21) -----------------------------------------
    def predict_x(self, u=0):
        """The model's own step ``fd`` over ``dt`` (eq. A.21; exact for the models here), in scaled coordinates."""
        self.x = self._decay(self.model.fd(self.x_phys, u, self.dt) / self.scale).reshape(-1, 1)

    def predict(self, u=0):
        """Propagate state and covariance one step with inputs ``u = (q_in, q_out, q_fill)``."""
        S = np.outer(1.0 / self.scale, self.scale)  # chain rule to the scaled state
        self.F = self.model.Fd(self.x_phys, u, self.dt) * S
        self._step_noise(u)
        if self.noise is not None:           # F_bb = φ (mpdlib.estimation.processnoise)
            self.F[self.noise.index, :] *= self._phi
        super().predict(u)
        self.P = 0.5 * (self.P + self.P.T)
        self.P_prior = self.P.copy()

    # --- measurement update (A.20, A.24, A.25) -----------------------------
    def _rows(self, kinds, q_ins):
        x = self.x_phys
        rows = [self.model.H_pout(x) if k == "pout" else self.model.H_bhp(x, q)
                for k, q in zip(kinds, q_ins)]
        return np.array(rows) * self.scale  # chain rule: dh/ds = dh/dx * S

    def _hx(self, x_scaled, kinds, q_ins):
        return self._predicted(x_scaled[:, 0] * self.scale, kinds, q_ins).reshape(-1, 1)

    def update_many(self, meas):
        """Fuse several measurements taken at this step in one joint update.

        Parameters
        ----------
        meas : list of tuple
            Entries ``("pout", z, q_in)`` or ``("bhp", z, q_in)``: kind, value in Pa,
            and the main-pump flow at the measurement's time stamp (m^3/s; the BHP
            friction depends on it).
        """
        self.last_kinds = ()
        if not meas:
            return
        kinds, z, q_ins, R = self._unpack(meas)
        z = z.reshape(-1, 1)
        self.dim_z = len(meas)
        self.update(z, lambda xs: self._rows(kinds, q_ins), lambda xs: self._hx(xs, kinds, q_ins), R=R)
        self.P = 0.5 * (self.P + self.P.T)
        self.P_post = self.P.copy()
        self.last_kinds = tuple(kinds)
