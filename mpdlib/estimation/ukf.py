"""The augmented unscented Kalman filter that thesis appendix A announces, on filterpy.

Appendix A presents the EKF and names the unscented filter as the alternative
for strongly nonlinear models, but the thesis never runs one. :class:`AugmentedUKF`
is that filter. It is a drop-in for :class:`mpdlib.estimation.ekf.AugmentedEKF`: the same
constructor, the same scaled state ``s = S^-1 x``, the same ``Q = Q_c dt``
(A.15) and ``R``, and the same interface towards :mod:`mpdlib.estimation.fusion` and
:mod:`mpdlib.studies.estimation`. Only the way the mean and covariance pass through ``f``
and ``h`` changes. There are no Jacobians: ``2n + 1`` sigma points are pushed
through the model.

Propagation
    ``fx`` is the model's own step ``fd(x, u, dt)`` in scaled coordinates: the
    forward-Euler step of eq. A.21 for the simplified model, the exact one for
    :class:`~mpdlib.model.compressible.CompressibleModel`. Both are linear in the
    state for the models of this project. The unscented transform of a linear map
    is exact, so the UKF's prior equals the EKF's (A.19) to rounding.
Update
    The measurements of one step, p_out and/or BHP, are fused jointly. ``hx`` and
    ``R`` are built per call for the kinds present, so ``dim_z`` varies from step
    to step. filterpy's ``update(z, R=..., hx=...)`` recreates its measurement
    sigma points every call and uses its stored ``dim_z`` only when ``z`` is
    None or ``R`` a scalar, neither of which happens here. The covariance update
    is filterpy's ``P - K S K^T``, followed by ``P <- (P + P^T)/2``.

Sigma points (:class:`filterpy.kalman.MerweScaledSigmaPoints`)
    ``alpha = 1, beta = 2, kappa = 0``, so ``lambda = 0``. The points sit at
    ``x +- sqrt(n) sigma`` along the columns of the Cholesky factor, with mean
    weights ``W_0 = 0`` and ``W_i = 1/(2n)``, and covariance weight
    ``W_0^c = 2``. Every weight is non-negative for any ``n``, so the transformed
    covariance cannot lose definiteness through the weights. The measurement
    functions are polynomials of degree 2 (bilinear in ``h`` and ``rho_a``, linear in
    the friction parameters), for which the unscented mean is exact at any spread.
    So there is nothing to gain from the usual small ``alpha`` (1e-3), which gives
    ``W_0 ~ -1/alpha^2 = -1e6`` and cancellation in float64. ``beta = 2`` is
    the optimum for a Gaussian prior. ``kappa = 0`` equals Julier's ``3 - n`` for
    the three-state filter of chapter 5, and unlike ``3 - n`` it stays
    non-negative for the larger states.

Known parameters
    A zero in ``P0_std`` and ``q_std`` keeps a state fixed (as in the EKF). Its
    row and column of ``P`` are then exactly zero, and the matrix square root is the
    Cholesky factor of the free block, embedded with zeros. Any other covariance
    that is not positive definite raises ``numpy.linalg.LinAlgError`` with the
    eigenvalues.

Relation to the EKF
    The measurements of :class:`~mpdlib.model.simplified.SimplifiedModel` are
    ``c + H x + g x_h x_rho``. With these points, and ``h`` the first state, the
    unscented update differs from the EKF's (A.20, A.24) in two ways. The
    predicted measurement is larger by ``g P_{h rho}``, and every entry of the
    innovation covariance is larger by ``(n + 1) (g P_{h rho})^2``. The
    cross-covariance is ``P H^T`` in both. From an uncorrelated ``P`` the two
    updates coincide (``tests/test_ukf.py``; the ``ukf-vs-ekf`` chapter).

Rollback
    :meth:`AugmentedUKF.update_many` draws its sigma points from the current
    ``(x, P)``. It does not use those that a ``predict`` leaves in ``sigmas_f``.
    A :meth:`~AugmentedUKF.snapshot` therefore needs only ``(x, P)``, and after
    :meth:`~AugmentedUKF.restore` no stale sigma points remain. This also covers
    step 0, where :class:`~mpdlib.estimation.fusion.DelayedFusion` updates before any
    predict.
"""

import numpy as np
from filterpy.kalman import MerweScaledSigmaPoints, UnscentedKalmanFilter, unscented_transform

from mpdlib.estimation.ekf import AugmentedEKF, ScaledFilter

ALPHA, BETA, KAPPA = 1.0, 2.0, 0.0
"""Sigma-point parameters of :class:`filterpy.kalman.MerweScaledSigmaPoints` (see module docstring)."""


def _sqrt_psd(M, c=1.0):
    """Upper Cholesky factor ``U`` (``U^T U = M``) of ``M = c P``, allowing exactly-zero rows of fixed states."""
    free = np.diag(M) != 0.0
    if free.all():
        blk = M
    else:
        if np.any(M[~free] != 0.0):
            raise np.linalg.LinAlgError("AugmentedUKF: a state with zero variance has non-zero covariances "
                                        f"(rows {np.flatnonzero(~free).tolist()}); P is not positive semi-definite")
        blk = M[np.ix_(free, free)]
    try:
        L = np.linalg.cholesky(blk)
    except np.linalg.LinAlgError:
        ev = np.linalg.eigvalsh(0.5 * (M + M.T)) / c
        raise np.linalg.LinAlgError(
            f"AugmentedUKF: covariance not positive definite (eigenvalues of P in scaled units: "
            f"{np.array2string(ev, precision=3)}); no sigma points. Check P0_std, q_std and the noise.") from None
    if free.all():
        return L.T
    U = np.zeros_like(M)
    U[np.ix_(free, free)] = L.T
    return U


class AugmentedUKF(ScaledFilter, UnscentedKalmanFilter):
    """Augmented UKF for ``[h, rho_a, theta]``, a drop-in for :class:`~mpdlib.estimation.ekf.AugmentedEKF`.

    Parameters are those of :class:`~mpdlib.estimation.ekf.AugmentedEKF`. They are
    validated by it, and its scaled initial state, initial covariance and ``Q``
    are taken over unchanged, so the two filters start from identical numbers.

    Parameters
    ----------
    model : mpdlib.model.simplified.SimplifiedModel or mpdlib.model.compressible.CompressibleModel
    x0 : array_like
        Initial estimate, physical units.
    P0_std : array_like
        Initial standard deviations, physical units (0 with ``q_std`` 0: a known, fixed state).
    q_std : array_like
        Process-noise intensities, physical units per sqrt(s).
    sigma_pout, sigma_bhp : float
        Measurement-noise standard deviations, Pa.
    dt : float
        Filter step, s.
    scaled : bool
        Run on the scaled state (see :mod:`mpdlib.estimation.ekf`).
    """

    def __init__(self, model, x0, P0_std, q_std, sigma_pout, sigma_bhp, dt=1.0, scaled=True):
        ref = AugmentedEKF(model, x0, P0_std, q_std, sigma_pout, sigma_bhp, dt=dt, scaled=scaled)
        n = model.n
        c = ALPHA ** 2 * (n + KAPPA)  # n + lambda: the points are the rows of sqrt(c P)
        points = MerweScaledSigmaPoints(n, alpha=ALPHA, beta=BETA, kappa=KAPPA,
                                        sqrt_method=lambda M: _sqrt_psd(M, c))
        super().__init__(dim_x=n, dim_z=1, dt=ref.dt, hx=None, fx=self._fx, points=points)
        self.model, self.scale = model, ref.scale
        self.sigma_pout, self.sigma_bhp = ref.sigma_pout, ref.sigma_bhp
        self.x, self.P, self.Q = ref.x[:, 0].copy(), ref.P.copy(), ref.Q.copy()

    # --- propagation (A.19, A.21 through sigma points) ----------------------
    def _fx(self, s, dt, u):
        """One step of the augmented model for one sigma point, in scaled coordinates."""
        return self._decay(self.model.fd(s * self.scale, u, dt) / self.scale)

    def predict(self, u=0):
        """Propagate state and covariance one step with inputs ``u = (q_in, q_out, q_fill)``.

        filterpy's ``predict`` without its final re-draw of ``sigmas_f``, which
        :meth:`update_many` does itself.
        """
        self._step_noise(u)
        self.compute_process_sigmas(self._dt, u=u)
        x, P = unscented_transform(self.sigmas_f, self.Wm, self.Wc, self.Q)
        self.x, self.P = x, 0.5 * (P + P.T)
        self.x_prior, self.P_prior = self.x.copy(), self.P.copy()

    # --- measurement update ----------------------------------------------
    def _hx(self, s, kinds, q_ins):
        return self._predicted(s * self.scale, kinds, q_ins)

    def update_many(self, meas):
        """Fuse several measurements taken at this step in one joint unscented update.

        Parameters
        ----------
        meas : list of tuple
            Entries ``("pout", z, q_in)`` or ``("bhp", z, q_in)``: kind, value in Pa,
            and the main-pump flow at the measurement's time stamp (m^3/s).
        """
        self.last_kinds = ()
        if not meas:
            return
        kinds, z, q_ins, R = self._unpack(meas)
        self.sigmas_f = self.points_fn.sigma_points(self.x, self.P)  # from the current (x, P), see module doc
        self.update(z, R=R, hx=lambda s: self._hx(s, kinds, q_ins))
        self.P = 0.5 * (self.P + self.P.T)
        self.P_post = self.P.copy()
        self.last_kinds = tuple(kinds)
