"""The augmented EKF vectorised over many runs, for Monte-Carlo work.

:class:`BatchedEKF` is :class:`~mpdlib.estimation.ekf.AugmentedEKF` for ``R`` runs at
once, for a :class:`~mpdlib.model.simplified.SimplifiedModel` with any friction model of
:mod:`mpdlib.model.friction`. It keeps the same scaled state, the same discretisation
and the same measurement update, so that run ``r`` of a batch equals, to
rounding, an :class:`~mpdlib.estimation.ekf.AugmentedEKF` fed run ``r``'s inputs and
measurements (``tests/test_batched.py`` checks 1e-9 relative at every step):

* state ``s = S^-1 x`` with ``S = diag(1, 1, friction scale)`` (or ``S = I``
  with ``scaled=False``);
* predict: ``s[0] += dt dh/dt(u) / S_0``, ``P <- F P F^T + Q`` with ``F = I``
  (``df/dx = 0`` for these models, so Euler is exact under zero-order-hold
  flows) and ``Q = diag(q_std / S)^2 dt``;
* update: one joint update of the measurements present at this step, p_out
  and/or BHP, ``K = P H^T S^-1``, ``x += K y`` and the Joseph form
  ``P <- (I - K H) P (I - K H)^T + K R K^T``, then ``P <- (P + P^T) / 2``.

Runs may differ in which measurements they have at a step (per-run masks), in
their inputs ``u`` (shape ``(R, 3)``) and in their initial estimate. They share
the model, the noise levels and ``Q``.

"To rounding" means what it says, and no more: the measurement functions and
their rows are the model's own (:class:`~mpdlib.model.simplified.SimplifiedModel`
evaluates on arrays with a runs axis), but the linear algebra runs in another
order (einsum contractions instead of BLAS products, a written-out 2 x 2 inverse
instead of LAPACK's). The filter amplifies rounding by the conditioning of ``P``
(h and rho_a correlate to about -0.99999), so the two filters agree to
1e-12-1e-10 in most studies and to about 1e-9 in the worst one tested (ORS,
full quadratic friction, late BHP), where filterpy's filter differs from itself
by as much when one initial standard deviation changes by one ulp.

Masked joint update
-------------------
A step's update always works on the same rows for all runs: ``[p_out]``,
``[BHP]`` or ``[p_out, BHP]``, whichever any run has. A run without a row gets
that row of ``H`` and of the innovation set to zero and its noise variance set
to 1. That row's column of ``P H^T`` is then exactly zero, ``S`` is block
diagonal (exactly), the row's column of ``K`` is exactly zero and the row
changes neither ``x`` nor ``P``: the update is, to rounding, the update over
the rows that are present (and exactly the identity when none is). ``S^-1`` is
written out (1 x 1 and 2 x 2), so no batched LAPACK call is needed. The Joseph
form is evaluated as one contraction, ``[(I - KH) P | K R] [I - KH | K]^T``.

Layout and speed
----------------
Internally the runs are the *last* axis (``x`` is ``(n, R)``, ``P`` is
``(n, n, R)``), so every operation is one numpy call on long contiguous runs
of numbers, and the small ``n x n`` products are ``np.einsum`` contractions
over the first axes. ``x``/``P`` (and ``x_phys``/``P_phys``) are views in the
public ``(R, n)`` / ``(R, n, n)`` shapes. The symmetrisation after ``predict``
of :class:`~mpdlib.estimation.ekf.AugmentedEKF` is left out here because it is an
exact no-op: ``P`` is exactly symmetric after every update (``(A + A^T)/2`` is)
and ``Q`` is diagonal, so ``P + Q`` is exactly symmetric too.

Late BHP
--------
:class:`~mpdlib.estimation.fusion.DelayedFusion` drives this filter as it drives
the single one (:meth:`BatchedEKF.update_many` takes its measurement lists, with
NaN or a mask where a run has no sample): one rollback re-runs every run from
its own stored prior. A run without a late sample comes out of the re-run bit
for bit as it went in (the tests check this).
"""

import numpy as np

from mpdlib.model.simplified import SimplifiedModel
from mpdlib.validate import check_int, check_positive

__all__ = ["BatchedEKF"]


def _diag(A):
    """Writeable view of the diagonals of a runs-last stack ``(m, m, R)``, shape ``(m, R)``, for any memory layout."""
    return np.einsum("iir->ir", A)


def _inv_small(S):
    """Inverse of a stack ``(m, m, R)`` of 1 x 1 or 2 x 2 matrices, written out: ``[[d, -b], [-c, a]] / det``."""
    if S.shape[0] == 1:
        return 1.0 / S
    det = S[0, 0] * S[1, 1] - S[0, 1] * S[1, 0]
    return S[::-1, ::-1].transpose(1, 0, 2) * _SIGN2 / det


_SIGN2 = np.array([[1.0, -1.0], [-1.0, 1.0]])[:, :, None]


def _as_runs(name, v, n, R):
    """``v`` of shape ``(n,)`` or ``(R, n)`` as a runs-last ``(n, R)`` float array."""
    a = np.asarray(v, dtype=float)
    if a.shape == (n,):
        a = np.repeat(a[:, None], R, axis=1)
    elif a.shape == (R, n):
        a = a.T.copy()
    else:
        raise ValueError(f"{name} has shape {a.shape}; expected ({n},) or ({R}, {n}) for this model and batch")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"{name} holds a non-finite value; allowed: finite numbers")
    return a


class _Innovation:
    """The rows of one masked update: which measurements, their innovations and ``S``."""

    __slots__ = ("rows", "masks", "y", "S")

    def __init__(self, rows, masks, y, S):
        self.rows, self.masks, self.y, self.S = rows, masks, y, S

    def full(self, n_runs):
        """``(y (2, R), S (2, 2, R))`` over the slots (p_out, BHP); NaN where a run has no such row."""
        y2 = np.full((2, n_runs), np.nan)
        S2 = np.full((2, 2, n_runs), np.nan)
        for i, (ri, mi) in enumerate(zip(self.rows, self.masks)):
            y2[ri] = np.where(mi, self.y[i], np.nan)
            for j, (rj, mj) in enumerate(zip(self.rows, self.masks)):
                S2[ri, rj] = np.where(mi & mj, self.S[i, j], np.nan)
        return y2, S2


class BatchedEKF:
    """The augmented EKF of :class:`~mpdlib.estimation.ekf.AugmentedEKF` for ``R`` runs at once.

    Parameters
    ----------
    model : mpdlib.model.simplified.SimplifiedModel
        The design model (eqs 3.2-3.7) with any friction model of :mod:`mpdlib.model.friction`.
    x0 : array_like, shape (n,) or (R, n)
        Initial estimate(s), physical units.
    P0_std : array_like, shape (n,) or (R, n)
        Initial standard deviations, physical units (0 with a 0 in ``q_std``: a known, fixed state).
    q_std : array_like, shape (n,)
        Process-noise intensities, physical units per sqrt(s); shared by all runs.
    sigma_pout, sigma_bhp : float
        Measurement-noise standard deviations, Pa; shared by all runs.
    dt : float
        Filter step, s.
    scaled : bool
        Run on the scaled state (see :mod:`mpdlib.estimation.ekf`).
    n_runs : int, optional
        Number of runs ``R``; needed only when no argument is per-run (then 1 by default).
    """

    def __init__(self, model, x0, P0_std, q_std, sigma_pout, sigma_bhp, dt=1.0, scaled=True, n_runs=None):
        if not isinstance(model, SimplifiedModel):
            raise TypeError(f"model is a {type(model).__name__}; BatchedEKF supports mpdlib.model.simplified.SimplifiedModel "
                            f"(the compressible model has its own discretisation: use AugmentedEKF)")
        n = model.n
        shapes = [np.shape(v) for v in (x0, P0_std)]
        runs = {s[0] for s in shapes if len(s) == 2}
        if n_runs is not None:
            runs.add(check_int("n_runs", n_runs, lo=1))
        if len(runs) > 1:
            raise ValueError(f"x0, P0_std and n_runs disagree on the number of runs: {sorted(runs)}")
        R = runs.pop() if runs else 1
        if np.shape(q_std) != (n,):
            raise ValueError(f"q_std has shape {np.shape(q_std)}; expected ({n},) (shared by all runs)")
        x0 = _as_runs("x0", x0, n, R)
        P0_std = _as_runs("P0_std", P0_std, n, R)
        q_std = np.asarray(q_std, dtype=float)
        for name, v in (("P0_std", P0_std), ("q_std", q_std)):
            if np.any(v < 0) or not np.all(np.isfinite(v)):
                raise ValueError(f"{name} must be finite and >= 0 (standard deviations)")
        self.model = model
        self.dt = check_positive("dt", dt, "s")
        self.sigma_pout = check_positive("sigma_pout", sigma_pout, "Pa")
        self.sigma_bhp = check_positive("sigma_bhp", sigma_bhp, "Pa")
        scale = np.ones(n)
        if scaled:
            scale[2:] = model.friction.scale
        self.scale = scale
        self.n, self.n_runs = n, R
        self._x = x0 / scale[:, None]
        self._P = np.zeros((n, n, R))
        self._P[np.arange(n), np.arange(n)] = (P0_std / scale[:, None]) ** 2
        self._set_Q(np.diag((q_std / scale) ** 2 * self.dt))
        self._consts()
        self.last = None

    @classmethod
    def from_ekf(cls, ekf, n_runs):
        """``n_runs`` copies of an :class:`~mpdlib.estimation.ekf.AugmentedEKF` (its current x, P and Q)."""
        n = ekf.dim_x
        self = cls.__new__(cls)
        if not isinstance(ekf.model, SimplifiedModel):
            raise TypeError(f"the filter's model is a {type(ekf.model).__name__}; BatchedEKF supports SimplifiedModel")
        self.model, self.dt = ekf.model, float(ekf.dt)
        self.sigma_pout, self.sigma_bhp = float(ekf.sigma_pout), float(ekf.sigma_bhp)
        self.scale = np.asarray(ekf.scale, dtype=float).copy()
        self.n, self.n_runs = n, check_int("n_runs", n_runs, lo=1)
        self._x = np.repeat(np.asarray(ekf.x, dtype=float).reshape(n, 1), self.n_runs, axis=1)
        self._P = np.repeat(np.asarray(ekf.P, dtype=float)[:, :, None], self.n_runs, axis=2)
        self._set_Q(np.asarray(ekf.Q, dtype=float))
        if ekf.noise is not None:
            self.set_flow_noise(ekf.noise, ekf._q_last)
        self._consts()
        self.last = None
        return self

    def _set_Q(self, Q):
        self.Q = Q
        self._q_diag = np.diag(Q).copy()[:, None] if np.count_nonzero(Q - np.diag(np.diag(Q))) == 0 else None

    def _consts(self):
        self._agr = self.model.system == "agr"
        self._r_pout, self._r_bhp = self.sigma_pout ** 2, self.sigma_bhp ** 2

    # --- views in the public (R, ...) shapes --------------------------------
    @property
    def x(self):
        """Scaled states, shape ``(R, n)`` (a view)."""
        return self._x.T

    @x.setter
    def x(self, value):
        self._x = np.array(np.broadcast_to(np.asarray(value, dtype=float), (self.n_runs, self.n)).T)

    @property
    def P(self):
        """Scaled covariances, shape ``(R, n, n)`` (a view)."""
        return self._P.transpose(2, 0, 1)

    @P.setter
    def P(self, value):
        P = np.broadcast_to(np.asarray(value, dtype=float), (self.n_runs, self.n, self.n)).transpose(1, 2, 0)
        self._P = np.ascontiguousarray(0.5 * (P + P.transpose(1, 0, 2)))  # exactly symmetric (module docstring)

    @property
    def x_phys(self):
        """Estimates in physical units, shape ``(R, n)``."""
        return (self._x * self.scale[:, None]).T

    @property
    def P_phys(self):
        """Covariances in physical units, shape ``(R, n, n)``."""
        return (self._P * np.outer(self.scale, self.scale)[:, :, None]).transpose(2, 0, 1)

    def trace(self):
        """Per-step quantities beyond the state to record (none)."""
        return {}

    def summary(self):
        """Final quantities beyond the state for the metrics (none)."""
        return {}

    noise = None      # a FlowNoise (mpdlib.estimation.processnoise): Q per step from the flow change
    _q_last = None    # main-pump flow of the last predict, (1,) or (R,), m^3/s

    def set_flow_noise(self, noise, q0):
        """Let ``Q`` follow the flow change (:class:`~mpdlib.estimation.processnoise.FlowNoise`), from flow ``q0``."""
        if np.count_nonzero(noise.Q - np.diag(np.diag(noise.Q))):
            raise ValueError("the flow noise's constant Q must be diagonal for BatchedEKF")
        self.noise, self._q_last = noise, np.atleast_1d(np.asarray(q0, dtype=float)).copy()

    def snapshot(self):
        """Copy of all runs' state and covariance (and the last flow, which the flow noise needs)."""
        return self._x.copy(), self._P.copy(), None if self._q_last is None else self._q_last.copy()

    def restore(self, snap):
        """Reset all runs to a :meth:`snapshot`."""
        self._x, self._P = snap[0].copy(), snap[1].copy()
        self._q_last = None if snap[2] is None else snap[2].copy()

    # --- inputs ------------------------------------------------------------
    def _u(self, u, R=None):
        """Inputs ``(3,)`` or ``(R, 3)`` as a runs-last ``(3, R)`` or ``(3, 1)`` array."""
        R = self.n_runs if R is None else R
        u = np.asarray(u, dtype=float)
        if u.shape == (3,):
            u = u[:, None]
        elif u.shape == (R, 3):
            u = u.T
        else:
            raise ValueError(f"u has shape {u.shape}; expected (3,) or ({R}, 3): (q_in, q_out, q_fill) in m^3/s")
        if self._agr and u[2].any():
            raise ValueError("q_fill != 0 in u: the AGR system has no fill pump; allowed value 0")
        return u

    def _mask(self, name, z, mask, R):
        """Values and mask of one measurement row, or ``(None, None)`` when no run has it."""
        if z is None:
            return None, None
        z = np.asarray(z, dtype=float)
        if z.shape != (R,):
            z = np.broadcast_to(z, (R,))
        m = np.isfinite(z) if mask is None else np.broadcast_to(np.asarray(mask, dtype=bool), (R,))
        if mask is not None and not np.all(np.isfinite(z) | ~m):
            raise ValueError(f"{name} is not finite where its mask says the measurement is present")
        if not m.any():
            return None, None
        return z, m

    # --- the filter on runs-last arrays (any subset of runs) -----------------
    def _predict_arrays(self, x, P, u, inplace=False):
        """Euler step (eq. A.21) and ``P + Q`` (``F = I``) for runs-last arrays.

        Returns new arrays, or ``x`` and ``P`` themselves updated with ``inplace=True``.
        """
        if not inplace:
            x, P = x.copy(), P.copy()
        # eq. 3.2 / 3.5 of the model, then x + dt dh/dt / S_0 (F = I: df/dx = 0 for this model)
        dh = self.model.dhdt(u[0], u[1], u[2])
        if self.scale[0] != 1.0:
            dh = dh / self.scale[0]
        x[0] += dh if self.dt == 1.0 else self.dt * dh
        if self.noise is not None:        # φ and Q of this step from the flow change (mpdlib.estimation.processnoise)
            phi, self._q_diag = self.noise.diagonal(u[0], u[0] - self._q_last)
            self._q_last = np.array(u[0], dtype=float)
            if np.any(phi != 1.0):        # F = I except F_bb = φ: scale the bias's state, row and column
                i = self.noise.index
                x[i] *= phi
                P[i] *= phi
                P[:, i] *= phi
        if self._q_diag is not None:
            if P.flags.c_contiguous:
                P.reshape(self.n * self.n, -1)[::self.n + 1] += self._q_diag
            else:
                _diag(P)[...] += self._q_diag
        else:
            P += self.Q[:, :, None]
            P[...] = 0.5 * (P + P.transpose(1, 0, 2))
        return x, P

    def _update_arrays(self, x, P, zp, mp, zb, mb, qb):
        """Masked joint update of runs-last arrays (see the module docstring).

        ``zp``/``mp``: p_out values and mask, ``zb``/``mb``: BHP values and mask
        (``None`` when no run has that row), ``qb``: main-pump flow for the BHP
        friction. Returns ``(x, P, innovation)``; ``innovation`` is None if no row.
        """
        rows = [r for r, z in ((0, zp), (1, zb)) if z is not None]
        if not rows:
            return x, P, None
        s = self.scale
        m, n, R = len(rows), self.n, x.shape[1]
        model = self.model
        xr = (x * s[:, None]).T                   # physical state, runs first: the model's layout
        H = np.empty((m, n, R))
        y = np.empty((m, R))
        masks, rs = [], []
        for i, row in enumerate(rows):
            if row == 0:   # eq. 3.3 / 3.6 and its row
                H[i] = model.H_pout(xr).T
                np.subtract(zp, model.p_out(xr), out=y[i])
                masks.append(mp), rs.append(self._r_pout)
            else:          # eq. 3.4 / 3.7 and its row
                H[i] = model.H_bhp(xr, qb).T
                np.subtract(zb, model.bhp(xr, qb), out=y[i])
                masks.append(mb), rs.append(self._r_bhp)
        H *= s[None, :, None]                     # chain rule: dh/ds = dh/dx S
        r = np.empty((m, R))
        for i, mi in enumerate(masks):
            if mi.all():
                r[i] = rs[i]
            else:                                   # rows a run does not have: H = 0, y = 0, R = 1
                H[i] *= mi
                y[i] = np.where(mi, y[i], 0.0)     # (an absent value may be NaN)
                r[i] = np.where(mi, rs[i], 1.0)
        # M = [I - K H | K] and MD = [(I - K H) P | K R] in one buffer each, so that the Joseph form
        # ((I - KH) P) (I - KH)^T + (K R) K^T is the single contraction MD M^T
        M = np.empty((n, n + m, R))
        MD = np.empty((n, n + m, R))
        IKH, K = M[:, :n], M[:, n:]
        if m == 1:   # one row: products of single terms, written as broadcasts (the same numbers)
            h0 = H[0]
            PHT = np.einsum("ijr,jr->ir", P, h0)
            S = (np.einsum("jr,jr->r", h0, PHT) + r[0])[None, None]
            np.multiply(PHT, 1.0 / S[0, 0], out=K[:, 0])
            x = x + K[:, 0] * y[0]
            np.multiply(K, h0[None], out=IKH)
        else:
            PHT = np.einsum("ijr,mjr->imr", P, H)      # P H^T, (n, m, R)
            S = np.einsum("mjr,jkr->mkr", H, PHT)
            _diag(S)[...] += r
            np.einsum("imr,mkr->ikr", PHT, _inv_small(S), out=K)
            x = x + np.einsum("imr,mr->ir", K, y)
            np.einsum("imr,mjr->ijr", K, H, out=IKH)
        np.negative(IKH, out=IKH)
        # I - K H (the same numbers as filterpy's); M is C-contiguous, so this is a view of IKH's diagonal
        M.reshape(n * (n + m), R)[:n * (n + m + 1):n + m + 1] += 1.0
        # P is exactly symmetric, so (I - KH) P is contracted with P's rows (the faster einsum, same numbers)
        np.einsum("ijr,kjr->ikr", IKH, P, out=MD[:, :n])
        np.multiply(K, r[None], out=MD[:, n:])
        P = np.einsum("ikr,lkr->ilr", MD, M)
        P += P.transpose(1, 0, 2)                  # numpy buffers the overlapping operand
        P *= 0.5
        return x, P, _Innovation(rows, masks, y, S)

    # --- public step functions ------------------------------------------------
    def predict(self, u):
        """Propagate every run one step with inputs ``u``, shape ``(3,)`` or ``(R, 3)`` (m^3/s)."""
        self._predict_arrays(self._x, self._P, self._u(u), inplace=True)

    def update(self, z_pout=None, z_bhp=None, q_bhp=None, pout_mask=None, bhp_mask=None):
        """Joint update with the p_out and BHP samples present at this step.

        Parameters
        ----------
        z_pout, z_bhp : array_like, shape (R,) or scalar, optional
            Measurement values, Pa; ``None`` when no run has one.
        q_bhp : array_like, shape (R,) or scalar
            Main-pump flow at the BHP sample's time stamp, m^3/s (needed with ``z_bhp``).
        pout_mask, bhp_mask : array_like of bool, shape (R,), optional
            Which runs have the measurement; by default the runs whose value is finite.
        """
        R = self.n_runs
        zp, mp = self._mask("z_pout", z_pout, pout_mask, R)
        zb, mb = self._mask("z_bhp", z_bhp, bhp_mask, R)
        if zb is not None and q_bhp is None:
            raise ValueError("z_bhp given without q_bhp (the main-pump flow at the sample's stamp, m^3/s)")
        self._x, self._P, self.last = self._update_arrays(self._x, self._P, zp, mp, zb, mb, q_bhp)

    def update_many(self, meas):
        """Joint update with the measurements of one step, as :class:`~mpdlib.estimation.fusion.DelayedFusion` passes them.

        Parameters
        ----------
        meas : list of tuple
            ``("pout", z, q_in)`` or ``("bhp", z, q_in[, mask])``: values ``(R,)``
            (or scalar) in Pa, NaN where a run has no sample, the main-pump flow
            at the sample's stamp, and optionally the runs that have the sample.
            Several BHP entries of one step must not overlap in their runs.
        """
        R = self.n_runs
        zp = mp = zb = mb = qb = None
        for kind, z, q, *mask in meas:
            m = mask[0] if mask else None
            if kind == "pout":
                if zp is not None:
                    raise ValueError("two p_out samples at one step; one telemetry delivers at most one")
                zp, mp = self._mask("z_pout", z, m, R)
                continue
            z, m = self._mask("z_bhp", z, m, R)
            if z is None:
                continue
            if zb is None:
                zb, mb, qb = z, m, q
            else:
                if np.any(mb & m):
                    raise ValueError("two BHP samples for the same step of the same run; one telemetry "
                                     "schedule delivers at most one sample per stamp")
                zb, qb, mb = np.where(m, z, zb), np.where(m, q, qb), mb | m
        self._x, self._P, self.last = self._update_arrays(self._x, self._P, zp, mp, zb, mb, qb)

    def innovation(self):
        """Innovations and their covariances of the last update of this filter.

        (Under :class:`~mpdlib.estimation.fusion.DelayedFusion` that is the in-order update of the
        current step; the re-runs of a rollback are reported by its ``on_update``.)

        Returns ``(y, S)`` of shapes ``(R, 2)`` and ``(R, 2, 2)`` over the slots
        (p_out, BHP), NaN where a run had no such measurement.
        """
        if self.last is None:
            return np.full((self.n_runs, 2), np.nan), np.full((self.n_runs, 2, 2), np.nan)
        y, S = self.last.full(self.n_runs)
        return y.T, S.transpose(2, 0, 1)

    # --- outputs ------------------------------------------------------------
    def predict_bhp(self, q_in):
        """BHP estimates at main-pump flow ``q_in`` (scalar or ``(R,)``), Pa, shape ``(R,)``."""
        return self.model.bhp(self.x_phys, q_in)

    def predict_pout(self):
        """p_out estimates, Pa, shape ``(R,)``."""
        return self.model.p_out(self.x_phys)
