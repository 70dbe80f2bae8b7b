"""Transient hydraulics: the implicit-Euler residual, its banded Jacobian, and steady states.

Unknowns on the grid of :mod:`mpdlib.plant.wellsim.grid` (``P`` volumes):
pressures ``p_k`` at the cell centres, mass flows ``w_f`` (kg/s) on the faces,
and the riser level ``h``. Ordered ``[p_0, w_0, p_1, w_1, ..., p_{P-1}, w_{P-1}, h]``
the Jacobian is tridiagonal.

Equations (Kaasa et al. 2012 lumped hydraulics written for mass; REFERENCE §2),
discretised with implicit (backward) Euler over a step ``dt``:

* mass balance of volume ``k`` with the linearised density
  ``m_k = V_k rho(p_k, T_k)``, i.e. ``(V_k/beta) rho_ref dp_k/dt = w_{k-1} - w_k``::

      (m_k(p_k) - m_k^old)/dt = w_{k-1} - w_k,        w_{-1} = rho_pit q_in

* momentum balance of face ``f`` from node ``u`` to node ``d`` (``M dq/dt``
  with ``M = rho L / A``, i.e. ``(L/A) dw/dt``)::

      I_f (w_f - w_f^old)/dt = p_u - p_d + g int_u^d rho dz - F_f(w_f)

  with ``F_f`` the Herschel–Bulkley friction over the face's segments
  (:mod:`mpdlib.plant.wellsim.rheology`, regularised at zero flow) plus, on the bit
  face, the nozzle loss; on the last face ``p_d = p_out(h)``. The hydrostatic
  integral is taken over the two half cells, each with its node's density and
  the static density gradient ``rho' = (rho_ref/beta) g rho - rho_ref alpha dT/dz``
  (the linearised rho(p, T) along dp/dz = rho g): over a half cell from its
  node at ``z_n`` to the face at ``z_f``, ``L = z_f - z_n``,
  ``int rho dz = rho_n L + (rho_ref/beta) g rho_n L^2/2 - rho_ref alpha int (T - T_n) dz``,
  the last integral exact for the piecewise-linear temperature (which has a
  kink at the seabed). This is second-order accurate at
  every face, including the bit and the riser bottom, and the end-point
  reconstructions (BHP, standpipe) use the same half-cell integrals;

* the riser column (:mod:`mpdlib.plant.wellsim.riser`)::

      (M(h) - M^old)/dt = w_last + rho_pit q_fill - rho_pit q_out

  which is eq. 3.2 / 3.5 in mass form.

The convective momentum flux ``d(rho v^2 A)/ds`` is neglected (Mach number
below 1e-3). The residual is solved by Newton's method with a banded LAPACK
solve (``dgbsv``, the routine behind :func:`scipy.linalg.solve_banded`); the
friction slope is a finite difference, and its weak density dependence is
left out of the Jacobian (the converged answer does not depend on it).
Newton stops when the update is below 0.5 Pa, 1e-6 kg/s and 1e-7 m; the
simulator then advances the masses with the converged fluxes, so mass is
conserved to round-off whatever the tolerance.
"""

import numpy as np
from scipy.linalg import get_lapack_funcs, solve_banded

from mpdlib.plant.wellsim.rheology import SegmentFriction

_GBSV = get_lapack_funcs("gbsv", (np.zeros(1),))


def solve_tridiagonal(ab, rhs):
    """Solve the banded system ``ab`` (LAPACK band storage with one spare row on top,
    ``kl = ku = 1``) with LAPACK ``dgbsv``; the lean core of :func:`scipy.linalg.solve_banded`."""
    _, _, x, info = _GBSV(1, 1, ab, rhs, overwrite_ab=1, overwrite_b=1)
    if info != 0:
        raise np.linalg.LinAlgError(f"singular Jacobian (dgbsv info = {info})")
    return x


class ConvergenceError(RuntimeError):
    """Newton's method did not converge within the iteration limit."""


class Hydraulics:
    """Residual, Jacobian and Newton solver for one well (see module docstring).

    Parameters
    ----------
    grid : Grid
    mud : Mud
    temperature : TemperatureProfile
    riser : RiserColumn
    geometry : WellGeometry
    g : float
    q_eps : float
        Friction regularisation width (m^3/s).
    """

    TOL_P = 0.5      # Pa
    TOL_W = 1e-6     # kg/s
    TOL_H = 1e-7     # m
    MAX_ITER = 30

    def __init__(self, grid, mud, temperature, riser, geometry, g, q_eps):
        self.grid, self.mud, self.riser, self.g = grid, mud, riser, g
        P = self.P = grid.n_cells
        self.T_cell = temperature(grid.z_cell)
        self.c1 = mud.drho_dp
        self.c0 = mud.rho_ref * (1.0 - mud.p_ref / mud.beta - mud.alpha * (self.T_cell - mud.T_ref))
        self.V = grid.volume
        self.cap = self.V * self.c1
        self.I = grid.inertia
        # hydrostatic half-cell integrals: g int rho dz = ga rho_u + gb rho_d + g0 (see module docstring)
        z_c, a, b = grid.z_cell, grid.grav_up, grid.grav_dn
        z_f = z_c + a
        M_u = np.array([temperature.moment(z_c[f], z_f[f]) for f in range(P)])
        M_d = np.array([temperature.moment(z_c[f + 1], z_f[f]) if f < P - 1 else 0.0 for f in range(P)])
        self.ga = g * (a + self.c1 * g * a * a / 2.0)
        self.gb = g * (b - self.c1 * g * b * b / 2.0)
        self.g0 = -g * mud.rho_ref * mud.alpha * (M_u - M_d)
        hb = (mud.tau_y, mud.K, mud.n, q_eps)
        self.fric = SegmentFriction(grid.seg_L, grid.seg_A, grid.seg_Dh, grid.seg_alpha, *hb)
        self.seg_face, self.seg_node = grid.seg_face, grid.seg_node
        self.q_eps = q_eps
        self._end_cells = np.array([0, grid.n_string - 1, grid.n_string])
        z_e = np.array([0.0, geometry.total_depth, geometry.total_depth])
        z_n = grid.z_cell[self._end_cells]
        self._end_L = z_e - z_n
        self._end_thermal = -mud.rho_ref * mud.alpha * np.array(
            [temperature.moment(zn, ze) for zn, ze in zip(z_n, z_e)])
        halves = (grid.half_top, grid.half_bit_string, grid.half_bit_annulus)
        self._end_idx = np.concatenate([np.full(len(h[0]), i) for i, h in enumerate(halves)])
        self._ends = SegmentFriction(*(np.concatenate([h[j] for h in halves]) for j in range(4)), *hb)
        self.fb = grid.bit_face
        self.k_noz = 1.0 / (2.0 * geometry.nozzle_cd ** 2 * geometry.nozzle_area ** 2)
        self.d = geometry.total_depth
        # constant part of the banded Jacobian: LAPACK band storage, l = u = 1,
        # row 0 spare (fill-in), row 1 upper, row 2 diagonal, row 3 lower diagonal
        N = self.N = 2 * P + 1
        ab = np.zeros((4, N))
        ab[1, 1::2] = 1.0                                   # d(mass_k)/d(w_k)
        ab[1, 2:2 * P:2] = 1.0 - self.gb[:-1] * self.c1     # d(mom_f)/d(p_{f+1})
        ab[3, 0:2 * P:2] = -(1.0 + self.ga * self.c1)       # d(mom_f)/d(p_f)
        ab[3, 1::2] = -1.0                                  # d(mass_{f+1}), d(riser) / d(w_f)
        self._ab0 = ab
        self._p_d = np.empty(P)
        self._rho_d = np.zeros(P)
        self._w_up = np.empty(P)

    # ---- pieces -----------------------------------------------------------------
    def density(self, p):
        """Cell densities ``rho_k = rho(p_k, T_k)``."""
        return self.c0 + self.c1 * p

    def mass(self, p):
        """Cell masses ``V_k rho(p_k, T_k)``."""
        return self.V * (self.c0 + self.c1 * p)

    def pressure_from_mass(self, m):
        """Inverse of :meth:`mass`."""
        return (m / self.V - self.c0) / self.c1

    def friction(self, w, rho, slope=False):
        """Face friction ``F_f`` (Pa) and optionally ``dF_f/dw_f`` (Pa s/kg)."""
        rs = rho[self.seg_node]
        qs = w[self.seg_face] / rs
        if not slope:
            F = np.bincount(self.seg_face, weights=self.fric.loss(qs, rs), minlength=self.P)
        else:
            dq = 1e-6 * (np.abs(qs) + self.q_eps)
            f01 = self.fric.loss(np.stack((qs, qs + dq)), rs)     # value and forward difference at once
            F = np.bincount(self.seg_face, weights=f01[0], minlength=self.P)
            dF = np.bincount(self.seg_face, weights=(f01[1] - f01[0]) / (dq * rs), minlength=self.P)
        rho_b = rho[self.fb]
        F[self.fb] += self.k_noz * w[self.fb] * abs(w[self.fb]) / rho_b
        if not slope:
            return F
        dF[self.fb] += 2.0 * self.k_noz * abs(w[self.fb]) / rho_b
        return F, dF

    # ---- implicit Euler step ---------------------------------------------------------
    def _residual_jacobian(self, x, m_old, w_old, M_old, inv_dt, w_in, w_fill, w_out):
        """Residual ``R(x)`` and banded Jacobian of the implicit-Euler equations at ``x``."""
        P = self.P
        p, w, h = x[0:2 * P:2], x[1:2 * P:2], x[2 * P]
        rho = self.c0 + self.c1 * p
        M, p_out, dM, dpout = self.riser.state(h)
        F, dF = self.friction(w, rho, slope=True)
        R = np.empty(self.N)
        w_up, p_d, rho_d = self._w_up, self._p_d, self._rho_d
        w_up[0] = w_in
        w_up[1:] = w[:-1]
        R[0:2 * P:2] = (self.V * rho - m_old) * inv_dt - (w_up - w)
        p_d[:-1] = p[1:]
        p_d[-1] = p_out
        rho_d[:-1] = rho[1:]                                # rho_d[-1] = 0 (b = 0 on the last face)
        R[1:2 * P:2] = self.I * (w - w_old) * inv_dt - (p - p_d + self.ga * rho + self.gb * rho_d + self.g0 - F)
        R[2 * P] = (M - M_old) * inv_dt - (w[-1] + w_fill - w_out)
        ab = self._ab0.copy()
        ab[2, 0:2 * P:2] = self.cap * inv_dt
        ab[2, 1:2 * P:2] = self.I * inv_dt + dF
        ab[2, 2 * P] = dM * inv_dt
        ab[1, 2 * P] = dpout
        return R, ab, dM

    def solve_step(self, p, w, h, m_old, w_old, M_old, dt, w_in, w_fill, w_out):
        """Solve the implicit-Euler equations for the end of a step.

        Newton's method with a backtracking line search on the residual scaled
        to pressure units (mass rows times ``dt beta / (V rho_ref)``, the riser
        row times ``g dt / A``): the smooth sign of the yield stress makes the
        friction steep near zero flow, where plain Newton can cycle.

        Parameters
        ----------
        p, w, h : initial guess (pressures Pa, face mass flows kg/s, level m); not modified.
        m_old, w_old, M_old : cell masses, face flows and riser mass at the start of the step.
        dt : float
        w_in, w_fill, w_out : pump mass flows (kg/s) at the end of the step.

        Returns
        -------
        p, w, h, iterations
        """
        P = self.P
        x = np.empty(self.N)
        x[0:2 * P:2], x[1:2 * P:2], x[2 * P] = p, w, h
        inv_dt = 1.0 / dt
        args = (m_old, w_old, M_old, inv_dt, w_in, w_fill, w_out)
        scale = np.ones(self.N)
        scale[0:2 * P:2] = dt / self.cap
        R, ab, dM = self._residual_jacobian(x, *args)
        scale[2 * P] = self.g * dt / self.riser.A
        merit = np.dot(scale * R, scale * R)
        for it in range(1, self.MAX_ITER + 1):
            dx = solve_tridiagonal(ab, -R)
            lam = 1.0
            while True:
                step = lam * dx
                if (np.max(np.abs(step[0:2 * P:2])) < self.TOL_P and np.max(np.abs(step[1:2 * P:2])) < self.TOL_W
                        and abs(step[2 * P]) < self.TOL_H):
                    x += step
                    return x[0:2 * P:2].copy(), x[1:2 * P:2].copy(), float(x[2 * P]), it
                x_try = x + step
                R_try, ab_try, _ = self._residual_jacobian(x_try, *args)
                m_try = np.dot(scale * R_try, scale * R_try)
                if m_try < merit or lam < 1.0 / 64.0:
                    break
                lam *= 0.5
            x, R, ab, merit = x_try, R_try, ab_try, m_try
        raise ConvergenceError(f"implicit step did not converge in {self.MAX_ITER} Newton iterations "
                               f"(last |dp| = {np.max(np.abs(dx[0:2 * P:2])):.3g} Pa, "
                               f"|dw| = {np.max(np.abs(dx[1:2 * P:2])):.3g} kg/s)")

    # ---- steady state ----------------------------------------------------------------
    def steady_pressures(self, w, p_out, p_guess=None):
        """Cell pressures of the steady state with face mass flows ``w`` and riser-bottom pressure ``p_out``.

        Solves the momentum equations without the time terms,
        ``0 = p_u - p_d + g (a rho_u + b rho_d) - F(w)``, by Newton with an
        upper-bidiagonal Jacobian.
        """
        P = self.P
        p = np.full(P, p_out) if p_guess is None else p_guess.copy()
        ab = np.zeros((2, P))
        ab[1] = -(1.0 + self.ga * self.c1)
        ab[0, 1:] = 1.0 - self.gb[:-1] * self.c1
        for _ in range(self.MAX_ITER):
            rho = self.c0 + self.c1 * p
            F = self.friction(w, rho)
            p_d = np.append(p[1:], p_out)
            rho_d = np.append(rho[1:], 0.0)
            R = -(p - p_d + self.ga * rho + self.gb * rho_d + self.g0 - F)
            dp = solve_banded((0, 1), ab, -R, check_finite=False)
            p += dp
            if np.max(np.abs(dp)) < 1e-4:
                return p
        raise ConvergenceError("steady pressure solve did not converge")

    # ---- reconstructions at the ends -----------------------------------------------------
    def end_pressures(self, p, w, w_in):
        """Standpipe pressure, pressure inside the string above the nozzles, and BHP (Pa).

        Each is reconstructed from the nearest cell centre ``z_n`` over the half
        cell to the end point ``z_e``, with the half-cell integral of the module
        docstring and the friction of that half cell at the face flow through it:

        * standpipe (string top, ``z_e = 0``): ``p_0 + g int_{z_0}^{0} rho dz + F_half(w_in)``;
        * string bottom (``z_e = d``): ``p_k + g int rho dz - F_half(w_bit)``, k the last string cell;
        * BHP (bit depth, annulus side): ``p_k + g int rho dz + F_half(w_bit)``, k the lowest annulus cell.

        These are the same half-cell terms the momentum equations of the end faces
        contain, so the reconstruction is consistent with the scheme.
        """
        idx = self._end_cells
        rho = self.c0[idx] + self.c1 * p[idx]
        w3 = np.array([w_in, w[self.fb], w[self.fb]])
        rs = rho[self._end_idx]
        F = np.bincount(self._end_idx, weights=self._ends.loss(w3[self._end_idx] / rs, rs), minlength=3)
        L = self._end_L
        col = rho * L + self.c1 * self.g * rho * L * L / 2.0 + self._end_thermal
        g = self.g
        return (p[idx[0]] + g * col[0] + F[0],
                p[idx[1]] + g * col[1] - F[1],
                p[idx[2]] + g * col[2] + F[2])

    def bhp(self, p, w):
        """Bottom-hole pressure at the bit depth (Pa); see :meth:`end_pressures`."""
        return self.end_pressures(p, w, 0.0)[2]

    def standpipe(self, p, w_in):
        """Standpipe (string-top) pressure (Pa); see :meth:`end_pressures`."""
        return self.end_pressures(p, np.zeros(self.P), w_in)[0]
