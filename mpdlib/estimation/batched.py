"""The augmented EKF vectorised over many runs, for Monte-Carlo work (issue 6, item 4).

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

"To rounding" means what it says, and no more: the arithmetic is the same but
in another order (einsum contractions instead of BLAS products, a written-out
2 x 2 inverse instead of LAPACK's, the measurement functions regrouped as
``p_out = (rho_a - rho_w) g h + rho_w g h_r + p0`` and
``BHP = p_out + rho_a g (d - h_r) + F``). The filter amplifies rounding by the
conditioning of ``P`` (h and rho_a correlate to about -0.99999), so the two
filters agree to 1e-12-1e-10 in most studies and to about 1e-9 in the worst
one tested (ORS, full quadratic friction, late BHP), where filterpy's filter
differs from itself by as much when one initial standard deviation changes by
one ulp.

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

Late BHP: :class:`BatchedDelayedFusion`
--------------------------------------
The vectorised :class:`~mpdlib.estimation.fusion.DelayedFusion`: a ring buffer of the
last ``horizon + 1`` steps' priors, inputs and measurements for all runs; when
late BHP samples arrive, the runs that received one are reset to the stored
prior of the oldest stamp and re-run to the current step. All runs share one
telemetry schedule (interval and delay), so every late sample at a step has
the same stamp and all those runs roll back together; gating (which runs
actually got the sample) may differ per run. When most runs have a late
sample, all runs are re-run: a run re-run from its own stored prior with
unchanged data comes out bit for bit the same (the tests check this), and
whole arrays are faster than a gathered subset.

Design-plant Monte-Carlo: :func:`run_batch`
-------------------------------------------
:func:`run_batch` runs ``R`` seeds of a :class:`~mpdlib.studies.estimation.StudyConfig`
against the design plant, vectorised: the plant's level and density, the
sensors and the filter. Its noise streams are exactly those of
:func:`~mpdlib.studies.estimation.run_study`: for seed ``s``,
``np.random.SeedSequence(s).spawn(2)`` gives the plant's generator (child 0:
per step ``k >= 1`` one flow-disturbance draw if ``plant_sigma_q_lpm > 0``,
then one density draw if ``plant_sigma_rho_kgm3 > 0``) and the telemetry's
(child 1: per step ``k`` one p_out draw when p_out is sampled, then one BHP
draw when BHP is sampled, drawn whether or not the sample is lost to gating or
an outage). Each seed's whole stream is drawn up front (a block of
``standard_normal`` values equals the same number of single draws), so run
``r`` of ``run_batch(cfg, seeds)`` equals ``run_study(seed=seeds[r])`` to
rounding.
"""

import math
from dataclasses import asdict, dataclass

import numpy as np

from mpdlib import units
from mpdlib.estimation.fusion import FUSION_MODES, check_stamp
from mpdlib.model.friction import Q_REF, Affine, FullQuadratic, Linear, PiecewiseLinear, Quadratic
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.validate import check_choice, check_int, check_positive

__all__ = ["BatchedEKF", "BatchedDelayedFusion", "BatchResult", "run_batch", "friction_basis"]


def friction_basis(friction, q):
    """Basis ``phi(q)`` of a friction model for an array of flows: shape ``(n_params, len(q))``.

    The same numbers as ``friction.basis(qi)`` for each ``qi``; the models of
    :mod:`mpdlib.model.friction` are vectorised, any other one is evaluated flow by flow.
    """
    q = np.asarray(q, dtype=float)
    t = type(friction)
    if t is Linear:
        return q[None, :]
    one = np.ones_like(q)
    if t is Affine:
        return np.stack([q, one])
    if t is Quadratic:
        return np.stack([q * q, one])
    if t is FullQuadratic:
        return np.stack([q * q, q, one])
    if t is PiecewiseLinear:
        b = friction.breakpoints
        j = np.clip(np.searchsorted(b, q, side="right") - 1, 0, b.size - 2)
        w = (q - b[j]) / (b[j + 1] - b[j])
        phi = np.zeros((b.size, q.size))
        cols = np.arange(q.size)
        phi[j, cols] = 1.0 - w
        phi[j + 1, cols] = w
        return phi
    return np.array([friction.basis(qi) for qi in q]).reshape(q.size, friction.n).T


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
        self._consts()
        self.last = None
        return self

    def _set_Q(self, Q):
        self.Q = Q
        self._q_diag = np.diag(Q).copy()[:, None] if np.count_nonzero(Q - np.diag(np.diag(Q))) == 0 else None

    def _consts(self):
        m, w = self.model, self.model.well
        self._agr = m.system == "agr"
        self._rho_w = m._rho_w
        self._w = w
        self._r_pout, self._r_bhp = self.sigma_pout ** 2, self.sigma_bhp ** 2
        self._unit_hr = bool(np.all(self.scale[:2] == 1.0))
        self._linear = type(m.friction) is Linear
        self._c_pout = self._rho_w * w.g * w.h_r + w.p0     # rho_w g h_r + p0
        self._c_dh = w.g * (w.d - w.h_r)                     # g (d - h_r)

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

    def snapshot(self):
        """Copy of all runs' state and covariance."""
        return self._x.copy(), self._P.copy()

    def restore(self, snap):
        """Reset all runs to a :meth:`snapshot`."""
        self._x, self._P = snap[0].copy(), snap[1].copy()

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
        # eq. 3.2 / 3.5 as SimplifiedModel.dhdt, then x + dt dhdt / S_0; AGR's q_fill is 0 (checked in _u),
        # and multiplying or dividing by a 1 is skipped: both are exact
        dh = ((u[0] - u[1]) if self._agr else (u[0] + u[2] - u[1])) / self._w.A
        if self.scale[0] != 1.0:
            dh = dh / self.scale[0]
        x[0] += dh if self.dt == 1.0 else self.dt * dh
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
        g, s = self._w.g, self.scale
        m, n, R = len(rows), self.n, x.shape[1]
        if self._unit_hr:   # h and rho_a are not scaled (always so for SimplifiedModel)
            h, rho = x[0], x[1]
        else:
            h, rho = x[0] * s[0], x[1] * s[1]
        # eqs 3.3-3.4 / 3.6-3.7 and their rows, regrouped around (rho_a - rho_w) g:
        #   p_out = (rho_a - rho_w) g h + rho_w g h_r + p0,  BHP = p_out + rho_a g (d - h_r) + F(q; theta)
        col0 = (rho - self._rho_w) * g
        gh = g * h
        H = np.empty((m, n, R))
        y = np.empty((m, R))
        H[:, 0] = col0
        pout = col0 * h + self._c_pout
        masks, rs = [], []
        for i, row in enumerate(rows):
            if row == 0:
                H[i, 1] = gh
                H[i, 2:] = 0.0
                np.subtract(zp, pout, out=y[i])
                masks.append(mp), rs.append(self._r_pout)
            else:
                H[i, 1] = gh + self._c_dh
                if self._linear:   # phi(q) = q
                    np.multiply(qb, s[2], out=H[i, 2])
                else:
                    phi = friction_basis(self.model.friction, np.broadcast_to(qb, (R,)))
                    np.multiply(phi, s[2:, None], out=H[i, 2:])   # chain rule: dh/ds = dh/dx S
                # F = phi(q) . theta = (phi S) . s
                fric = H[i, 2] * x[2] if n == 3 else np.einsum("ir,ir->r", H[i, 2:], x[2:])
                y[i] = zb - (pout + rho * self._c_dh + fric)
                masks.append(mb), rs.append(self._r_bhp)
        if not self._unit_hr:
            H[:, :2] *= s[None, :2, None]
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

    def innovation(self):
        """Innovations and their covariances of the last update of this filter.

        (Under :class:`BatchedDelayedFusion` that is the in-order update of the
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
        return _bhp(self.model, self._x * self.scale[:, None], np.broadcast_to(np.asarray(q_in, float), (self.n_runs,)))

    def predict_pout(self):
        """p_out estimates, Pa, shape ``(R,)``."""
        return _pout(self.model, self._x * self.scale[:, None])


def _pout(model, xp):
    w = model.well
    return model._rho_w * w.g * (w.h_r - xp[0]) + xp[1] * w.g * xp[0] + w.p0


def _hydrostatic(model, xp):
    w = model.well
    return model._rho_w * w.g * (w.h_r - xp[0]) + w.p0 + xp[1] * w.g * (w.d + xp[0] - w.h_r)


def _bhp(model, xp, q):
    return _hydrostatic(model, xp) + np.einsum("ir,ir->r", friction_basis(model.friction, q), xp[2:])


class BatchedDelayedFusion:
    """Drive a :class:`BatchedEKF` step by step with late BHP samples (vectorised DelayedFusion).

    Parameters
    ----------
    ekf : BatchedEKF
    horizon_steps : int
        How many past steps are kept; older samples are refused.
    mode : {"rollback", "drop", "fresh"}
        As :class:`~mpdlib.estimation.fusion.DelayedFusion`.
    on_update : callable, optional
        ``on_update(step, idx, y, S)`` after every update, including the
        re-runs of a rollback: ``idx`` is ``slice(None)`` or an index array of
        the runs updated, ``y`` ``(2, len(idx))`` and ``S`` ``(2, 2, len(idx))``
        the innovations over (p_out, BHP), NaN where absent (runs-last).

    Attributes
    ----------
    rollbacks : numpy.ndarray of int, shape (R,)
        Per run, the number of steps at which it rolled back (as ``DelayedFusion.rollbacks``).
    """

    def __init__(self, ekf, horizon_steps, mode="rollback", on_update=None):
        self.ekf = ekf
        self.mode = check_choice("fusion", mode, FUSION_MODES)
        self.horizon = check_int("horizon_steps", horizon_steps, lo=0)
        self.on_update = on_update
        self.k = -1
        L, n, R = self.horizon + 1, ekf.n, ekf.n_runs
        self._L = L
        self._xb = np.empty((L, n, R))
        self._Pb = np.empty((L, n, n, R))
        self._ub = np.empty((L, 3, R))
        self._zp = np.zeros((L, R))
        self._mp = np.zeros((L, R), dtype=bool)
        self._zb = np.zeros((L, R))
        self._mb = np.zeros((L, R), dtype=bool)
        self.rollbacks = np.zeros(R, dtype=int)
        self.all_runs_above = 0.5   # fraction of runs with a late sample above which all runs are re-run


    def _meas(self, slot, idx):
        """The stored measurements of a ring slot for runs ``idx``, as _update_arrays arguments."""
        mp, mb = self._mp[slot][idx], self._mb[slot][idx]
        zp = self._zp[slot][idx] if mp.any() else None
        zb = self._zb[slot][idx] if mb.any() else None
        return zp, (mp if zp is not None else None), zb, (mb if zb is not None else None), self._ub[slot, 0][idx]

    @staticmethod
    def _gather(a, idx):
        """The runs ``idx`` of a runs-last array, as a C-contiguous copy."""
        return a.copy() if isinstance(idx, slice) else np.take(a, idx, axis=-1)

    def _add_bhp(self, slot, z, m):
        if np.any(self._mb[slot] & m):
            raise ValueError("two BHP samples for the same step of the same run; one telemetry schedule "
                             "delivers at most one sample per stamp")
        self._zb[slot] = np.where(m, z, self._zb[slot])
        self._mb[slot] |= m

    def _record(self, step, idx, info, R):
        if self.on_update is None:
            return
        if info is None:
            self.on_update(step, idx, np.full((2, R), np.nan), np.full((2, 2, R), np.nan))
        else:
            self.on_update(step, idx, *info.full(R))

    def step(self, u, z_pout=None, pout_mask=None, bhp=()):
        """Advance every run to the next grid step and fuse what arrived there.

        Parameters
        ----------
        u : array_like, shape (3,) or (R, 3)
            Flows ``(q_in, q_out, q_fill)`` held since the previous step, m^3/s.
        z_pout : array_like, shape (R,), optional
            p_out samples at this step, Pa.
        pout_mask : array_like of bool, shape (R,), optional
            Which runs have a p_out sample (default: where ``z_pout`` is finite).
        bhp : iterable of (stamp, z, mask)
            BHP samples arriving at this step: stamp step (shared by the runs),
            values ``(R,)`` in Pa and mask ``(R,)`` (``None``: where ``z`` is finite).
        """
        ekf, R = self.ekf, self.ekf.n_runs
        k = self.k + 1
        arrivals = []
        for stamp, z, m in bhp:
            stamp = check_stamp(stamp, k, self.horizon, self.mode)
            z, m = ekf._mask("bhp", z, m, R)
            if z is not None:
                arrivals.append((k - stamp, z, m))
        uk = np.broadcast_to(ekf._u(u), (3, R))
        if self.k >= 0:
            ekf._predict_arrays(ekf._x, ekf._P, uk, inplace=True)  # the ring buffer keeps copies
        self.k = k
        slot = k % self._L
        self._xb[slot], self._Pb[slot], self._ub[slot] = ekf._x, ekf._P, uk
        zp, mp = ekf._mask("z_pout", z_pout, pout_mask, R)
        self._zp[slot] = 0.0 if zp is None else zp
        self._mp[slot] = False if mp is None else mp
        self._mb[slot] = False
        late = []
        for age, z, m in arrivals:
            if age == 0 or self.mode == "fresh":
                self._add_bhp(slot, z, m)
            elif self.mode == "rollback":
                late.append((age, z, m))
        all_runs = slice(None)
        ekf._x, ekf._P, ekf.last = ekf._update_arrays(ekf._x, ekf._P, *self._meas(slot, all_runs))
        self._record(k, all_runs, ekf.last, R)
        if late:
            self._rollback(k, late)

    def _rollback(self, k, late):
        ekf, L, R = self.ekf, self._L, self.ekf.n_runs
        involved = np.zeros(R, dtype=bool)
        for age, z, m in late:
            self._add_bhp((k - age) % L, z, m)
            involved |= m
        oldest = max(age for age, _, _ in late)
        # re-running a run from its own stored prior with unchanged data gives the same numbers, so when
        # most runs are involved all are re-run (contiguous arrays, no gather/scatter of a subset)
        idx = slice(None) if involved.mean() >= self.all_runs_above else np.flatnonzero(involved)
        Rs = R if isinstance(idx, slice) else idx.size
        first = k - oldest
        slot = first % L
        x, P = self._gather(self._xb[slot], idx), self._gather(self._Pb[slot], idx)
        x, P, info = ekf._update_arrays(x, P, *self._meas(slot, idx))
        self._record(first, idx, info, Rs)
        for j in range(first + 1, k + 1):   # x, P are this loop's own arrays: predict in place
            slot = j % L
            x, P = ekf._predict_arrays(x, P, self._ub[slot][:, idx], inplace=True)
            self._xb[slot][:, idx], self._Pb[slot][..., idx] = x, P
            x, P, info = ekf._update_arrays(x, P, *self._meas(slot, idx))
            self._record(j, idx, info, Rs)
        ekf._x[:, idx], ekf._P[..., idx] = x, P
        self.rollbacks += involved


# ----------------------------------------------------------------------------- design-plant Monte-Carlo
_COLUMNS = ("t_s q_in_lpm q_out_lpm q_fill_lpm h_true_m h_est_m h_std_m rho_true_kgm3 rho_est_kgm3 "
            "rho_std_kgm3 fric_true_bar fric_est_bar fqref_true_bar fqref_est_bar fqref_std_bar "
            "pout_true_bar pout_est_bar pout_meas_bar bhp_true_bar bhp_est_bar bhp_std_bar "
            "bhp_meas_bar bhp_meas_stamp_s").split()


@dataclass
class BatchResult:
    """The runs of :func:`run_batch`: per-run tables and the ingredients of NEES and NIS.

    Shapes use ``R`` runs, ``N`` grid steps and ``n`` states. Arrays are in
    physical units (SI) unless named otherwise; ``R``-first arrays may be views.

    Attributes
    ----------
    seeds : ndarray (R,)
    t_s : ndarray (N,)
        Grid times, s.
    u : ndarray (N, 3)
        Flows ``(q_in, q_out, q_fill)`` held into each step, m^3/s (shared by the runs).
    state_names : tuple of str
        ``("h", "rho_a", <friction parameter names>)``.
    x : ndarray (R, N, n)
        The filter's real-time estimate after fusing what arrived at each step.
    P_diag : ndarray (R, N, n)
        Its variances.
    P : ndarray (R, N, n, n) or None
        Its full covariance (``store_P=True``).
    x_true : ndarray (R, N, n)
        The truth in the filter's state: the design plant's level and density, and
        the friction parameters that reproduce its linear friction ``F_a q``
        (``friction.from_linear(F_a)``), NaN when the friction model cannot
        reproduce it exactly (``quadratic``).
    nees : ndarray (R, N)
        ``e^T P^-1 e`` with ``e = x - x_true``, over the states that are
        estimated (those with a non-zero initial or process variance);
        ``nees_dim`` states. NaN where the truth is NaN.
    nees_hr : ndarray (R, N)
        The same over (h, rho_a) alone (2 degrees of freedom).
    innov : ndarray (R, N, 2)
        Innovation of the update at each step's stamp, over (p_out, BHP), Pa;
        NaN where that measurement was absent. With late BHP and rollback it is
        the innovation of the last re-run of that step, which is the one a filter
        that received every sample on time would have had.
    innov_S : ndarray (R, N, 2, 2)
        Its covariance ``H P^- H^T + R``, Pa^2; NaN rows/columns where absent.
    nis : ndarray (R, N)
        ``y^T S^-1 y`` over the measurements present; ``nis_dim`` (R, N) of them (NaN if none).
    columns : dict
        Run-study columns (edge units): ``(R, N)`` arrays, or ``(N,)`` ones shared by the runs.
    n_rollbacks, n_bhp_arrivals : ndarray (R,)
    params : dict
        The study's parameters (``StudyConfig``); ``seed`` there is not used (see ``seeds``).
    """

    seeds: np.ndarray
    t_s: np.ndarray
    u: np.ndarray
    state_names: tuple
    x: np.ndarray
    P_diag: np.ndarray
    P: object
    x_true: np.ndarray
    nees: np.ndarray
    nees_dim: int
    nees_hr: np.ndarray
    innov: np.ndarray
    innov_S: np.ndarray
    nis: np.ndarray
    nis_dim: np.ndarray
    columns: dict
    n_rollbacks: np.ndarray
    n_bhp_arrivals: np.ndarray
    params: dict

    @property
    def n_runs(self):
        return self.seeds.size

    @property
    def err(self):
        """State error ``x - x_true``, shape (R, N, n)."""
        return self.x - self.x_true

    @property
    def bhp_err_bar(self):
        """BHP estimate error, bar, shape (R, N)."""
        return self.columns["bhp_est_bar"] - self.columns["bhp_true_bar"]

    def table(self, r):
        """Run ``r``'s table: the columns of :func:`~mpdlib.studies.estimation.run_study` (plus ``bhp_err_bar``)."""
        tab = {}
        for c, v in self.columns.items():
            tab[c] = np.array(v[r] if v.ndim == 2 else v)
        tab["bhp_err_bar"] = tab["bhp_est_bar"] - tab["bhp_true_bar"]
        return tab

    def metrics(self, r):
        """Run ``r``'s metrics, as :func:`~mpdlib.studies.estimation.run_study`'s (``estimation_metrics`` and counts)."""
        from mpdlib.analysis.metrics import estimation_metrics
        p = self.params
        windows = [("pout", *w) for w in p["pout_outages_s"]] + [("bhp", *w) for w in p["bhp_outages_s"]]
        m = estimation_metrics(self.table(r), windows=windows)
        m["n_rollbacks"] = int(self.n_rollbacks[r])
        m["n_bhp_arrivals"] = int(self.n_bhp_arrivals[r])
        return m


def _exact_linear(friction, F_a):
    """``friction.from_linear(F_a)`` if it reproduces ``F_a q`` at every flow, else None."""
    theta = np.asarray(friction.from_linear(F_a), dtype=float)
    q = np.array([0.0, 0.3, 1.0, 1.7, 3.0]) * Q_REF
    F = np.einsum("ir,i->r", friction_basis(friction, q), theta)
    return theta if np.allclose(F, F_a * q, rtol=1e-12, atol=1e-9 * abs(F_a) * Q_REF) else None


def _nis(y, S):
    """``y^T S^-1 y`` over the finite entries of ``y`` (N, 2, R) / ``S`` (N, 2, 2, R), and their number."""
    m = np.isfinite(y)
    dim = m.sum(axis=1)
    yz = np.where(m, y, 0.0)
    mm = m[:, :, None] & m[:, None, :]
    eye = np.eye(2)[None, :, :, None]
    Sz = np.where(mm, S, eye)
    a, b, c, d = Sz[:, 0, 0], Sz[:, 0, 1], Sz[:, 1, 0], Sz[:, 1, 1]
    det = a * d - b * c
    y0, y1 = yz[:, 0], yz[:, 1]
    nis = (y0 * (d * y0 - b * y1) + y1 * (a * y1 - c * y0)) / det
    return np.where(dim > 0, nis, np.nan), dim


def run_batch(cfg=None, seeds=None, progress=False, store_P=True, **params):
    """Run one design-plant study for many seeds at once (vectorised plant, sensors and filter).

    Parameters
    ----------
    cfg : mpdlib.studies.estimation.StudyConfig or dict, optional
        The study; keyword ``params`` build or override it (as :func:`~mpdlib.studies.estimation.run_study`'s).
        It must use ``plant="design"``, ``estimator_kind="ekf"`` and
        ``design_model="incompressible"``.
    seeds : sequence of int, optional
        One run per seed (default: ``[cfg.seed]``). Run ``r`` uses seed
        ``seeds[r]``'s noise streams exactly as ``run_study(seed=seeds[r])`` does
        (see the module docstring), so it equals that run to rounding.
    progress : bool
        Show a tqdm progress bar over the grid steps.
    store_P : bool
        Keep the full covariance of every step (``R N n^2`` floats: 216 MB for
        1000 runs of 3000 steps with 3 states); the variances are always kept.
        The rest of the result holds about ``(3 n + 22) R N`` floats (740 MB
        for 1000 runs of 3000 steps, 150 MB for 200).

    Returns
    -------
    BatchResult
    """
    from mpdlib.plant.design import WellLevelError
    from mpdlib.studies.profiles import make_profile
    from mpdlib.studies.estimation import StudyConfig
    from mpdlib.sensors.telemetry import Telemetry

    if cfg is None:
        cfg = StudyConfig.from_params(**params)
    else:
        base = asdict(cfg) if isinstance(cfg, StudyConfig) else dict(cfg)
        cfg = StudyConfig.from_params(**{**base, **params})
    for name, allowed in (("plant", "design"), ("estimator_kind", "ekf"), ("design_model", "incompressible")):
        if getattr(cfg, name) != allowed:
            raise ValueError(f"{name} = {getattr(cfg, name)!r}: run_batch runs the design plant with the augmented "
                             f"EKF on the simplified model; allowed value {allowed!r} (use run_study otherwise)")
    seeds = np.array([cfg.seed] if seeds is None else [check_int("seed", s, lo=0) for s in seeds], dtype=np.int64)
    if seeds.size == 0:
        raise ValueError("seeds is empty; give at least one seed")
    R, dt = seeds.size, cfg.dt_s
    well = cfg.well()
    profile = make_profile(cfg.flow_profile, cfg.system, well.q_max, cfg.flow_scale)
    model = cfg.design(well)
    fr = model.friction
    nf, n = fr.n, model.n
    ekf = BatchedEKF.from_ekf(cfg.estimator(model, profile.at(0.0)[0]), R)
    sc = cfg.sensors()
    tel = Telemetry(sc, dt, None)
    horizon = int(math.ceil(cfg.bhp_delay_s / dt)) + 1

    N = int(round(cfg.t_end_s / dt)) + 1
    t = np.arange(N) * dt
    U = np.array([profile.at(max(tk - dt, 0.0)) for tk in t])  # zero-order hold, as run_study

    # --- each seed's noise streams, exactly as run_study draws them (module docstring)
    truth = cfg.truth().check_against(well)
    sigma_q, sigma_rho = units.lpm_to_m3s(cfg.plant_sigma_q_lpm), cfg.plant_sigma_rho_kgm3
    n_pl = int(sigma_q > 0) + int(sigma_rho > 0)
    pout_at = np.arange(N) % tel.pout_every == 0
    bhp_at = np.arange(N) % tel.bhp_every == 0
    per_step = pout_at.astype(int) + bhp_at
    start = np.concatenate([[0], np.cumsum(per_step)[:-1]])
    i_pout, i_bhp = start, start + pout_at  # position of each step's draws in the telemetry stream
    plant_draws = np.zeros((N, 2, R))       # [flow, density] disturbance draws per step (0 if not drawn)
    tel_pout = np.zeros((N, R))
    tel_bhp = np.zeros((N, R))
    for r, s in enumerate(seeds):
        ch = np.random.SeedSequence(int(s)).spawn(2)
        if n_pl:
            d = np.random.default_rng(ch[0]).standard_normal((N - 1) * n_pl).reshape(N - 1, n_pl)
            j = 0
            if sigma_q > 0:
                plant_draws[1:, 0, r] = d[:, j]
                j += 1
            if sigma_rho > 0:
                plant_draws[1:, 1, r] = d[:, j]
        draws = np.random.default_rng(ch[1]).standard_normal(int(per_step.sum()))
        tel_pout[pout_at, r] = draws[i_pout[pout_at]]
        tel_bhp[bhp_at, r] = draws[i_bhp[bhp_at]]

    def lost(tk, windows):
        return any(t0 <= tk < t1 for t0, t1 in windows)

    # --- the truth in the filter's state, and which states NEES covers
    theta_true = _exact_linear(fr, truth.F_a)
    theta_true = np.full(nf, np.nan) if theta_true is None else theta_true
    active = np.flatnonzero((np.diag(ekf._P[:, :, 0]) > 0) | (np.diag(ekf.Q) > 0))
    hr = np.array([i for i in (0, 1) if i in active])
    g_ref = fr.grad(Q_REF)

    # --- storage, runs last during the loop
    X = np.empty((N, n, R))
    XT = np.empty((N, n, R))
    XT[:, 2:] = theta_true[None, :, None]
    PD = np.empty((N, n, R))
    PF = np.empty((N, n, n, R)) if store_P else None
    INN = np.full((N, 2, R), np.nan)
    INS = np.full((N, 2, 2, R), np.nan)
    NEES = np.empty((N, R))
    NEES_HR = np.empty((N, R))
    col = {c: np.full((N, R), np.nan) for c in ("pout_true_bar", "bhp_true_bar", "bhp_std_bar", "fqref_std_bar",
                                                 "pout_meas_bar", "bhp_meas_bar", "bhp_meas_stamp_s")}

    def record(step, idx, y, S):
        INN[step][:, idx] = y
        INS[step][..., idx] = S

    fusion = BatchedDelayedFusion(ekf, horizon, cfg.fusion, on_update=record)
    h = np.full(R, truth.h)
    rho = np.full(R, truth.rho_a)
    F_a = truth.F_a
    pm, w = SimplifiedModel(cfg.system, well, Linear()), well
    pending = {}
    SS = np.outer(ekf.scale, ekf.scale)[:, :, None]
    steps = range(N)
    if progress:
        from tqdm import tqdm
        steps = tqdm(steps, desc=f"run_batch ({R} runs)", unit="step")
    for k in steps:
        uk = U[k]
        q_in = uk[0]
        if k > 0:  # the design plant (DesignPlant.step), all runs at once
            dq = sigma_q * plant_draws[k, 0] if sigma_q > 0 else 0.0
            h = h + dt * ((uk[0] + uk[2] - uk[1]) / w.A + dq / w.A)
            if sigma_rho > 0:
                rho = rho + sigma_rho * np.sqrt(dt) * plant_draws[k, 1]
            bad = ~((0.0 < h) & (h < w.h_r))
            if bad.any():
                r = int(np.flatnonzero(bad)[0])
                raise WellLevelError(f"mud level h = {h[r]:.2f} m at t = {t[k]:g} s left the riser (seed "
                                     f"{seeds[r]}); allowed range (0, {w.h_r:g}) m above the extraction pump")
        xt = np.stack([h, rho, np.full(R, F_a)])
        p_out = _pout(pm, xt)
        bhp = _bhp(pm, xt, np.full(R, q_in))
        # --- telemetry (Telemetry.sample)
        z_pout = None
        if pout_at[k] and not lost(t[k], sc.pout_outages):
            z_pout = p_out + sc.sigma_pout * tel_pout[k]
        if bhp_at[k] and q_in >= sc.bhp_min_flow and not lost(t[k], sc.bhp_outages):
            pending[k + tel.delay] = (k, bhp + sc.sigma_bhp * tel_bhp[k])
        arrivals = []
        if k in pending:
            stamp, z = pending.pop(k)
            arrivals.append((stamp, z, None))
        fusion.step(uk, z_pout, None, arrivals)
        # --- record
        xp = ekf._x * ekf.scale[:, None]
        Pp = ekf._P * SS
        X[k], XT[k, 0], XT[k, 1] = xp, h, rho
        PD[k] = _diag(Pp)
        if store_P:
            PF[k] = Pp
        Hb = np.empty((n, R))
        Hb[0] = (xp[1] - model._rho_w) * w.g
        Hb[1] = (w.d + xp[0] - w.h_r) * w.g
        Hb[2:] = friction_basis(fr, np.full(R, q_in))
        col["bhp_std_bar"][k] = np.sqrt(np.einsum("ir,ijr,jr->r", Hb, Pp, Hb)) / units.PA_PER_BAR
        Pf = Pp[2:2 + nf, 2:2 + nf]
        col["fqref_std_bar"][k] = np.sqrt(np.einsum("i,ijr,j->r", g_ref, Pf, g_ref)) / units.PA_PER_BAR
        e = (xp - XT[k]) / ekf.scale[:, None]
        for out, sel in ((NEES, active), (NEES_HR, hr)):
            es = e[sel]
            Ps = ekf._P[np.ix_(sel, sel)].transpose(2, 0, 1)
            out[k] = np.einsum("ri,ri->r", es.T, np.linalg.solve(Ps, es.T[:, :, None])[:, :, 0])
        col["pout_true_bar"][k], col["bhp_true_bar"][k] = p_out / units.PA_PER_BAR, bhp / units.PA_PER_BAR
        if z_pout is not None:
            col["pout_meas_bar"][k] = z_pout / units.PA_PER_BAR
        if arrivals:
            col["bhp_meas_bar"][k] = arrivals[-1][1] / units.PA_PER_BAR
            col["bhp_meas_stamp_s"][k] = arrivals[-1][0] * dt

    # --- the remaining columns, vectorised over (N, R)
    q_in = U[:, 0]
    th = X[:, 2:]                                          # (N, nf, R)
    phi = friction_basis(fr, q_in)                         # (nf, N)
    columns = {"t_s": t, "q_in_lpm": units.m3s_to_lpm(U[:, 0]), "q_out_lpm": units.m3s_to_lpm(U[:, 1]),
               "q_fill_lpm": units.m3s_to_lpm(U[:, 2])}
    hydro = _hydrostatic(model, X.transpose(1, 0, 2))     # (N, R)
    fric_est = np.einsum("in,nir->nr", phi, th)
    est = {
        "h_true_m": XT[:, 0], "rho_true_kgm3": XT[:, 1],
        "h_est_m": X[:, 0], "h_std_m": np.sqrt(PD[:, 0]), "rho_est_kgm3": X[:, 1], "rho_std_kgm3": np.sqrt(PD[:, 1]),
        "fric_true_bar": np.broadcast_to((F_a * q_in / units.PA_PER_BAR)[:, None], (N, R)),
        "fric_est_bar": fric_est / units.PA_PER_BAR,
        "fqref_true_bar": np.broadcast_to(F_a * Q_REF / units.PA_PER_BAR, (N, R)),
        "fqref_est_bar": np.einsum("i,nir->nr", g_ref, th) / units.PA_PER_BAR,
        "pout_est_bar": _pout(model, X.transpose(1, 0, 2)) / units.PA_PER_BAR,
        "bhp_est_bar": (hydro + fric_est) / units.PA_PER_BAR,
    }
    for c in _COLUMNS:
        if c not in columns:
            columns[c] = (est[c] if c in est else col[c]).T
    for i, name in enumerate(fr.names):
        columns[f"theta_{name}_est"] = th[:, i].T
    nis, nis_dim = _nis(INN, INS)
    return BatchResult(
        seeds=seeds, t_s=t, u=U, state_names=("h", "rho_a") + tuple(fr.names),
        x=np.moveaxis(X, -1, 0), P_diag=np.moveaxis(PD, -1, 0), P=None if PF is None else np.moveaxis(PF, -1, 0),
        x_true=np.moveaxis(XT, -1, 0), nees=NEES.T, nees_dim=int(active.size), nees_hr=NEES_HR.T,
        innov=np.moveaxis(INN, -1, 0), innov_S=np.moveaxis(INS, -1, 0), nis=nis.T, nis_dim=nis_dim.T,
        columns=columns, n_rollbacks=fusion.rollbacks.copy(),
        n_bhp_arrivals=np.isfinite(col["bhp_meas_bar"]).sum(axis=0), params=asdict(cfg))
