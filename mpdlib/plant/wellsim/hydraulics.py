"""Transient hydraulics: the implicit-Euler residual, its banded Jacobian, and steady states.

Unknowns on the grid of :mod:`mpdlib.plant.wellsim.grid` (``P`` volumes): the
string-top variable ``y``, the mass flow ``w_t`` into the string at the rig,
pressures ``p_k`` at the cell centres, mass flows ``w_f`` (kg/s) on the faces,
and the riser level ``h``. Ordered ``[y, w_t, p_0, w_0, ..., p_{P-1}, w_{P-1}, h]``
the Jacobian is tridiagonal.

Equations (Kaasa et al. 2012 lumped hydraulics written for mass; REFERENCE §2),
discretised with implicit (backward) Euler over a step ``dt``:

* mass balance of volume ``k`` with the linearised density
  ``m_k = V_k rho(p_k, T_k)``::

      (m_k(p_k) - m_k^old)/dt = w_{k-1} - w_k,        w_{-1} = w_t

  plus, in the cell of an influx or loss zone (:mod:`mpdlib.plant.wellsim.zones`), the zone's
  mass rate ``s_k(p_k)``; with influx in the well the cell's mass is ``V_k rho(p_k, T_k) - kappa
  m_x,k``, its influx mass ``m_x,k`` carried at the upwind faces' mass fractions (of the
  step's start) and solved with the step, so the influx takes its own volume exactly

* momentum balance of face ``f`` from node ``u`` to node ``d`` (``(L/A) dw/dt``),
  with the driving pressure difference ``D_f = p_u - p_d + g int_u^d rho dz``::

      I_f (w_f - w_f^old)/dt = D_f - F_f(w_f)

  The friction ``F_f = sign(w) (C_f + F_v,f(|w|))`` is the Herschel–Bulkley
  friction of the face's segments (:class:`~mpdlib.plant.wellsim.rheology.SegmentFriction`)
  plus, on the bit face, the nozzle loss and, with a drill-string valve, the
  valve's law. ``C_f`` is the yield capacity: at zero flow the face holds any
  ``|D_f| <= C_f`` (static friction). The set-valued law is solved exactly in the
  form ::

      I_f w_f/dt + F_v,f(w_f) = S(D_f + I_f w_f^old/dt; C+_f, C-_f),
      S(x; a, b) = max(x - a, 0) - max(-x - b, 0),

  which is the momentum balance while the face slips and gives ``w_f = 0``
  exactly while ``-C-_f <= D_f + I_f w_f^old/dt <= C+_f`` (it sticks); no
  smoothing width enters the yield stress. ``C+ = C- = C`` for mud; on the bit
  face a drill-string valve (DSV) adds its cracking pressure to ``C+`` and makes
  ``C-`` infinite (a check valve). A face at rest holds up to its static
  (gel) capacity. The half cell above the first node carries viscous friction
  only: a closed top cannot pass flow, and with a yield stress there the
  standpipe pressure at rest would be statically indeterminate. On the last
  face ``p_d = p_out(h)``. The hydrostatic integral is taken over the two half
  cells, each with its node's density and the static
  density gradient ``rho' = (rho_ref/beta) g rho - rho_ref alpha dT/dz``:
  ``int rho dz = rho_n L + (rho_ref/beta) g rho_n L^2/2 - rho_ref alpha int (T - T_n) dz``
  over a half cell of length ``L`` from its node (second-order at every face);

* the string top. The rig end of the string is a face from the top boundary,
  whose pressure is ``p_gas + y``, to the first cell. While ``y >= 0`` the
  string is full and ``p_gas + y`` is the standpipe pressure; while ``y < 0`` the
  mud has fallen below the rig (U-tubing, with vacuum at the vapour pressure or
  air above it), ``p_gas + y`` is the pressure the drained length would exert if
  it were full, and the drained mass ``-(A_s/g) min(y, 0)`` is the content of a
  top compartment::

      ((A_s/g) (min(y, 0) - min(y^old, 0)))/dt = w_in - w_t

  so the pump first refills the drained length. The grid cells of the drained
  length keep a virtual column whose weight is exactly ``-y`` (so its mass is
  exactly the drained mass); their pressures are not physical and are reported
  as ``p_gas``. The friction, yield capacity and inertia of each face are scaled
  by the wet fraction of its path, with the drained length predicted to the end
  of the step from the last top flow (:meth:`Hydraulics.drained_faces`), so the
  virtual column only transmits pressure;

* the riser column (:mod:`mpdlib.plant.wellsim.riser`)::

      (M(h) - M^old)/dt = w_last + rho_pit q_fill - rho_pit q_out

  which is eq. 3.2 / 3.5 in mass form.

The convective momentum flux ``d(rho v^2 A)/ds`` is neglected (Mach number
below 1e-3). The residual is solved by a semismooth Newton method with a
banded LAPACK solve (``dgbsv``); the friction slope is a finite difference,
and its weak density dependence is left out of the Jacobian. Newton stops
when the update is below 0.5 Pa, 1e-6 kg/s and 1e-7 m; the simulator then
advances the masses with the converged fluxes, so mass is conserved to
round-off whatever the tolerance.
"""

import numpy as np
from scipy.linalg import get_lapack_funcs, solve_banded

from mpdlib.plant.wellsim.rheology import SegmentFriction
from mpdlib.plant.wellsim.stringend import StringEnd
from mpdlib.plant.wellsim.zones import ZoneExchange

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
        Width (m^3/s) below which the viscous friction is continued linearly to zero
        (:class:`~mpdlib.plant.wellsim.rheology.SegmentFriction`); the yield capacity is exact.
    string : StringEnd, optional
        Drill-string valve, gas above a drained string, gel; default ``StringEnd()`` (a DSV whose
        cracking pressure the simulator sizes, vacuum at the vapour pressure, no gel).
    law : {"exact", "api"}
        Laminar wall-stress law.
    zones : sequence of InfluxZone or LossZone, optional
        Influx and loss zones in the annulus (:mod:`mpdlib.plant.wellsim.zones`).
    """

    TOL_P = 0.5      # Pa
    TOL_W = 1e-6     # kg/s
    TOL_H = 1e-7     # m
    MAX_ITER = 100

    def __init__(self, grid, mud, temperature, riser, geometry, g, q_eps, string=None, law="exact", zones=()):
        self.grid, self.mud, self.riser, self.g = grid, mud, riser, g
        self.string = StringEnd() if string is None else string
        P = self.P = grid.n_cells
        self.T_cell = temperature(grid.z_cell)
        self.c1 = mud.drho_dp
        self.c0 = mud.rho_ref * (1.0 - mud.p_ref / mud.beta - mud.alpha * (self.T_cell - mud.T_ref))
        self.V = grid.volume
        self.cap = self.V * self.c1
        self.c0_mix = self.c0.copy()     # with the influx tracer: c0 - kappa m_x / V (zones module)
        self.zx = ZoneExchange(zones, grid, lambda p, z: mud.density(p, temperature.at(z)), g, self.c1)
        self.I = grid.inertia
        # hydrostatic half-cell integrals: g int rho dz = ga rho_u + gb rho_d + g0 (see module docstring)
        z_c, a, b = grid.z_cell, grid.grav_up, grid.grav_dn
        z_f = z_c + a
        M_u = np.array([temperature.moment(z_c[f], z_f[f]) for f in range(P)])
        M_d = np.array([temperature.moment(z_c[f + 1], z_f[f]) if f < P - 1 else 0.0 for f in range(P)])
        self.ga = g * (a + self.c1 * g * a * a / 2.0)
        self.gb = g * (b - self.c1 * g * b * b / 2.0)
        self.g0 = -g * mud.rho_ref * mud.alpha * (M_u - M_d)
        top = grid.half_top
        n_top = len(top[0])
        # the face segments, then the top half cell's as face P (from the top boundary to node 0),
        # each with the rheology at its node's temperature
        self.seg_face = np.concatenate([grid.seg_face, np.full(n_top, P)])
        self.seg_node = np.concatenate([grid.seg_node, np.zeros(n_top, dtype=int)])
        self.fric = SegmentFriction(*(np.concatenate([a, t]) for a, t in zip(
            (grid.seg_L, grid.seg_A, grid.seg_Dh, grid.seg_alpha), top)),
            *mud.rheology(self.T_cell[self.seg_node]), mud.n, q_eps, law=law)
        self._w_ext = np.empty(P + 1)
        self.q_eps = q_eps
        # yield capacity per face (Pa): what the face holds at rest, force balance over its segments
        self.C = np.bincount(self.seg_face, weights=self.fric.capacity, minlength=P + 1)[:P]
        # end reconstructions: string top (0), inside the string above the nozzles (1), BHP (2)
        self._end_cells = np.array([0, grid.n_string - 1, grid.n_string])
        z_e = np.array([0.0, geometry.total_depth, geometry.total_depth])
        z_n = grid.z_cell[self._end_cells]
        self._end_L = z_e - z_n
        self._end_thermal = -mud.rho_ref * mud.alpha * np.array(
            [temperature.moment(zn, ze) for zn, ze in zip(z_n, z_e)])
        halves = (grid.half_top, grid.half_bit_string, grid.half_bit_annulus)
        self._end_idx = np.concatenate([np.full(len(h[0]), i) for i, h in enumerate(halves)])
        self._ends = SegmentFriction(*(np.concatenate([h[j] for h in halves]) for j in range(4)),
                                     *mud.rheology(self.T_cell[self._end_cells[self._end_idx]]), mud.n, q_eps, law=law)
        self._end_cap = np.where(self._end_idx == 0, 0.0, self._ends.capacity)   # top half: viscous only
        # the top face: from the top boundary (z = 0) to the first cell
        self.I_top = float(np.sum(top[0] / top[1]))
        self.A_s = float(top[1][0])
        self.L0 = self._end_L[0]
        self.th0 = self._end_thermal[0]
        self.p_gas = self.string.gas_pressure(riser.p0)
        self.rho_pit_g = float(mud.density(riser.p0, temperature.t_surface)) * g
        self.k_dsv = self.string.dsv_k(mud.rho_ref) if self.string.valve == "dsv" else 0.0
        # bit face: nozzles, the DSV and the density at the bit (half cell below the last string node)
        self.fb = grid.bit_face
        self._bit_half = np.where((self.seg_face == self.fb) & (self.seg_node == self.fb))[0]  # string side of the bit face
        self._C_bit_half = float(self.fric.capacity[self._bit_half].sum())
        self.k_noz = 1.0 / (2.0 * geometry.nozzle_cd ** 2 * geometry.nozzle_area ** 2)
        T_bit = temperature.at(geometry.total_depth)
        self._c0_bit = mud.rho_ref * (1.0 - mud.p_ref / mud.beta - mud.alpha * (T_bit - mud.T_ref))
        self._L_bit = self._end_L[1]
        self.dsv = self.string.valve == "dsv"
        self.crack = 0.0 if self.string.dsv_crack is None else self.string.dsv_crack
        self.d = geometry.total_depth
        N = self.N = 2 * P + 3
        ab = np.zeros((4, N))
        ab[1, 3:2 * P + 2:2] = 1.0                          # d(mass_k)/d(w_k)
        ab[3, 1:2 * P + 2:2] = -1.0                         # d(mass_k)/d(w_{k-1}), d(riser)/d(w_last)
        ab[1, 1] = 1.0                                      # d(top compartment)/d(w_t)
        ab[3, 0] = -1.0                                     # d(top face)/d(y)
        self._ab0 = ab
        self._p_d = np.empty(P)
        self._rho_d = np.zeros(P)
        self._w_up = np.empty(P)

    # ---- pieces -----------------------------------------------------------------
    def density(self, p):
        """Cell (mixture) densities ``rho_k = rho(p_k, T_k) - kappa m_x,k / V_k`` (no influx: the mud's)."""
        return self.c0_mix + self.c1 * p

    def mass(self, p):
        """Cell masses ``V_k rho_k`` (:meth:`density`)."""
        return self.V * (self.c0_mix + self.c1 * p)

    def pressure_from_mass(self, m):
        """Inverse of :meth:`mass`."""
        return (m / self.V - self.c0_mix) / self.c1

    def set_tracer(self, m_x):
        """Set the influx mass ``m_x`` of each cell (kg): the mixture law ``m = V rho_mud(p) - kappa m_x``."""
        self.c0_mix = self.c0 - self.zx.kappa * np.asarray(m_x, dtype=float) / self.V

    def upwind_fractions(self, X, X_riser, w):
        """Influx mass fraction carried by each face: the upstream cell's for the direction of ``w``."""
        X_d = np.append(X[1:], X_riser)
        return np.where(w >= 0.0, X, X_d)

    def top_mass(self, y):
        """Content of the string-top compartment: minus the drained mass, ``(A_s/g) min(y, 0)`` (kg)."""
        return self.A_s / self.g * min(y, 0.0)

    def bit_density(self, rho, F_half):
        """Mud density inside the string at the bit: ``rho(p, T_bit)`` with ``p`` reconstructed from the last
        string node over its half cell (hydrostatics and the friction ``F_half`` of that half cell), as
        :meth:`end_pressures` does; so the nozzle loss converges with the grid at second order."""
        r = rho[self.fb]
        L = self._L_bit
        p_bit = (r - self.c0[self.fb]) / self.c1 + self.g * (r * L + self.c1 * self.g * r * L * L / 2.0
                                                              + self._end_thermal[1]) - F_half
        return self._c0_bit + self.c1 * p_bit

    def thresholds(self, rest_time=None, dsv_shut=False):
        """Stick thresholds ``C+`` and ``C-`` of every face (Pa), with the gel of faces at rest.

        ``rest_time`` (s per face, ``NaN`` or ``None`` = moving) raises a face's capacity from the
        yield stress to the gel strength (:meth:`StringEnd.gel_factor`). A shut DSV holds
        ``dsv_open_margin`` more than an open one.
        """
        Cp = self.C.copy()
        if rest_time is not None and self.string.gel_ratio != 1.0:
            resting = np.isfinite(rest_time)
            Cp[resting] = self.C[resting] * self.string.gel_factor(rest_time[resting])
        Cm = Cp.copy()
        if self.dsv:
            Cp[self.fb] += self.crack + (self.string.dsv_open_margin if dsv_shut else 0.0)
            Cm[self.fb] = np.inf
        return Cp, Cm

    def friction(self, w, rho, slope=False, w_t=0.0):
        """Viscous face friction ``sign(w) F_v`` (Pa), and optionally its slope (Pa s/kg).

        The nozzle loss and the DSV's open-flow loss are part of the bit face's ``F_v``.
        Element ``P`` of the arrays is the top face (half cell above node 0) at the flow ``w_t``.
        """
        rs = rho[self.seg_node]
        w_ext = self._w_ext
        w_ext[:-1] = w
        w_ext[-1] = w_t
        qs = w_ext[self.seg_face] / rs
        if not slope:
            v = self.fric.viscous(qs, rs)
            F = np.bincount(self.seg_face, weights=v, minlength=self.P + 1)
        else:
            dq = 1e-6 * (np.abs(qs) + self.q_eps)
            f01 = self.fric.viscous(np.stack((qs, qs + dq)), rs)     # value and forward difference at once
            v = f01[0]
            F = np.bincount(self.seg_face, weights=v, minlength=self.P + 1)
            dF = np.bincount(self.seg_face, weights=(f01[1] - f01[0]) / (dq * rs), minlength=self.P + 1)
        w_b = w[self.fb]
        rho_b = self.bit_density(rho, v[self._bit_half].sum() + np.sign(w_b) * self._C_bit_half)
        k = self.k_noz + self.k_dsv
        F[self.fb] += k * w_b * abs(w_b) / rho_b
        if not slope:
            return F
        dF[self.fb] += 2.0 * k * abs(w_b) / rho_b
        return F, dF

    def _top_column(self, p0):
        """``g int_0^{z_0} rho dz`` down the top half cell, and its slope in ``p_0``."""
        rho0 = self.c0[0] + self.c1 * p0
        L = self.L0                                      # negative: from node 0 up to z = 0
        col = rho0 * L + self.c1 * self.g * rho0 * L * L / 2.0 + self.th0
        return -self.g * col, -self.g * self.c1 * (L + self.c1 * self.g * L * L / 2.0)

    # ---- implicit Euler step ---------------------------------------------------------
    def drained_faces(self, y):
        """Wet fraction of each face's path, and of the top face's, for the string-top variable ``y``.

        The part of a face's path in the drained length holds only virtual mud: the face's
        friction and yield capacity are scaled by its wet fraction, and its inertia too
        (down to a thousandth), so that the virtual column only transmits pressure.
        """
        ell = max(-y, 0.0) / self.rho_pit_g
        z = self.grid.z_cell
        ns = self.grid.n_string
        frac = np.ones(self.P)
        frac[:ns - 1] = np.clip((z[1:ns] - ell) / (z[1:ns] - z[:ns - 1]), 0.0, 1.0)
        return frac, float(np.clip((z[0] - ell) / z[0], 0.0, 1.0))

    def _residual_jacobian(self, x, m_old, w_old, M_old, inv_dt, w_in, w_fill, w_out, old_top, Cp, Cm, drained=None,
                           exchange=None):
        """Residual ``R(x)``, banded Jacobian and stick flags of the implicit-Euler equations at ``x``.

        ``exchange = (X, Xu, t)``: the cells' influx mass fractions, the faces' upwind fractions and the
        time at the end of the step, when the well has zones (:mod:`mpdlib.plant.wellsim.zones`).
        """
        P = self.P
        y, w_t = x[0], x[1]
        p, w, h = x[2:2 * P + 2:2], x[3:2 * P + 2:2], x[2 * P + 2]
        y_old, wt_old = old_top
        rho = self.c0_mix + self.c1 * p
        M, p_out, dM, dpout = self.riser.state(h)
        F, dF = self.friction(w, rho, slope=True, w_t=w_t)
        Ft, dFt = F[-1], dF[-1]
        F, dF = F[:-1], dF[:-1]
        I, I_top = self.I, self.I_top
        if drained is not None:
            frac, frac_top = drained
            F *= frac
            dF *= frac
            I = np.maximum(frac, 1e-3) * self.I
            I_top = max(frac_top, 1e-3) * self.I_top
        R = np.empty(self.N)
        ab = self._ab0.copy()
        # string top: compartment and top face
        R[0] = (self.top_mass(y) - self.top_mass(y_old)) * inv_dt - (w_in - w_t)
        ab[2, 0] = self.A_s / self.g * inv_dt if y < 0.0 else 0.0
        col, dcol = self._top_column(p[0])
        if drained is not None:
            Ft, dFt = drained[1] * Ft, drained[1] * dFt
        R[1] = I_top * (w_t - wt_old) * inv_dt + Ft - (self.p_gas + y - p[0] + col)
        ab[2, 1] = I_top * inv_dt + dFt
        ab[1, 2] = 1.0 - dcol
        # cells
        w_up = self._w_up
        w_up[0] = w_t
        w_up[1:] = w[:-1]
        R[2:2 * P + 2:2] = (self.V * rho - m_old) * inv_dt - (w_up - w)
        ab[2, 2:2 * P + 2:2] = self.cap * inv_dt
        if exchange is not None:       # zones: sources, and the influx's own volume (m = V rho_mud - kappa m_x)
            X, Xu, t = exchange
            kap = self.zx.kappa
            s, s_x, ds, ds_x, _ = self.zx.sources(p, rho, X, t)
            Xu_up = np.empty(P)
            Xu_up[0] = 0.0
            Xu_up[1:] = Xu[:-1]
            R[2:2 * P + 2:2] -= s + kap * (s_x + Xu_up * w_up - Xu * w)
            ab[2, 2:2 * P + 2:2] -= ds + kap * ds_x
            ab[3, 1:2 * P + 1:2] -= kap * Xu_up                 # d(mass_k)/d(w_{k-1})
            ab[1, 3:2 * P + 2:2] += kap * Xu                    # d(mass_k)/d(w_k)
        # faces: I w/dt + F_v(w) = S(D + I w_old/dt; C+, C-)
        p_d, rho_d = self._p_d, self._rho_d
        p_d[:-1] = p[1:]
        p_d[-1] = p_out
        rho_d[:-1] = rho[1:]                                # rho_d[-1] = 0 (b = 0 on the last face)
        Dp = p - p_d + self.ga * rho + self.gb * rho_d + self.g0 + I * w_old * inv_dt
        S = np.maximum(Dp - Cp, 0.0) - np.maximum(-Dp - Cm, 0.0)
        s = ((Dp > Cp) | (Dp < -Cm)).astype(float)
        R[3:2 * P + 2:2] = I * w * inv_dt + F - S
        ab[3, 2:2 * P + 2:2] = -s * (1.0 + self.ga * self.c1)          # d(mom_f)/d(p_f)
        ab[2, 3:2 * P + 2:2] = I * inv_dt + dF
        ab[1, 4:2 * P + 2:2] = -s[:-1] * (-1.0 + self.gb[:-1] * self.c1)  # d(mom_f)/d(p_{f+1})
        ab[1, 2 * P + 2] = s[-1] * dpout                                   # d(mom_last)/d(h)
        # riser
        R[2 * P + 2] = (M - M_old) * inv_dt - (w[-1] + w_fill - w_out)
        ab[2, 2 * P + 2] = dM * inv_dt
        return R, ab, s

    def solve_step(self, state, old, dt, w_in, w_fill, w_out, rest_time=None, dsv_shut=False, exchange=None):
        """Solve the implicit-Euler equations for the end of a step.

        Semismooth Newton with a backtracking line search on the residual scaled to
        pressure units (mass rows times ``dt / cap``, the level rows times ``g dt / A``).

        Parameters
        ----------
        state : tuple ``(y, w_t, p, w, h)``
            Initial guess; not modified.
        old : tuple ``(y, w_t, m, w, M)``
            String-top variable, top flow, cell masses, face flows and riser mass at the start of the step.
        dt : float
        w_in, w_fill, w_out : pump mass flows (kg/s) at the end of the step.
        rest_time : array, optional
            Time at rest of each face (s, ``NaN`` if moving) for the gel.
        dsv_shut : bool
            The DSV is shut at the start of the step.
        exchange : tuple ``(X, Xu, t)``, optional
            Influx mass fractions of the cells and faces and the time at the end of the step (wells with zones).

        Returns
        -------
        y, w_t, p, w, h, stuck, iterations
            ``stuck`` flags the faces that stick (their flow is exactly 0).
        """
        P = self.P
        y0, wt0, p, w, h = state
        y_old, wt_old, m_old, w_old, M_old = old
        x = np.empty(self.N)
        x[0], x[1], x[2:2 * P + 2:2], x[3:2 * P + 2:2], x[2 * P + 2] = y0, wt0, p, w, h
        inv_dt = 1.0 / dt
        Cp, Cm = self.thresholds(rest_time, dsv_shut)
        drained = None
        # the drained length, predicted to the end of the step with the top flow of the last step
        y_pred = y_old + dt * self.g / self.A_s * (w_in - wt_old)
        if min(y_old, y_pred) < 0.0:
            drained = self.drained_faces(min(y_pred, 0.0))
            finite = np.isfinite(Cm)                     # the DSV's reverse side stays closed
            Cp, Cm = Cp * drained[0], Cm.copy()
            Cm[finite] *= drained[0][finite]
        args = (m_old, w_old, M_old, inv_dt, w_in, w_fill, w_out, (y_old, wt_old), Cp, Cm, drained, exchange)
        scale = np.ones(self.N)
        scale[2:2 * P + 2:2] = dt / self.cap
        scale[0] = self.g * dt / self.A_s
        scale[2 * P + 2] = self.g * dt / self.riser.A
        R, ab, s = self._residual_jacobian(x, *args)
        merit = np.dot(scale * R, scale * R)
        for it in range(1, self.MAX_ITER + 1):
            dx = solve_tridiagonal(ab, -R)
            lam = 1.0
            while True:
                step = lam * dx
                if (np.max(np.abs(step[2:2 * P + 2:2])) < self.TOL_P and abs(step[0]) < self.TOL_P
                        and np.max(np.abs(step[1:2 * P + 2:2])) < self.TOL_W and abs(step[2 * P + 2]) < self.TOL_H):
                    x += step
                    _, _, s = self._residual_jacobian(x, *args)
                    w = x[3:2 * P + 2:2].copy()
                    stuck = s == 0.0
                    w[stuck] = 0.0
                    return float(x[0]), float(x[1]), x[2:2 * P + 2:2].copy(), w, float(x[2 * P + 2]), stuck, it
                x_try = x + step
                R_try, ab_try, _ = self._residual_jacobian(x_try, *args)
                m_try = np.dot(scale * R_try, scale * R_try)
                if m_try < merit or lam < 1.0 / 64.0:
                    break
                lam *= 0.5
            x, R, ab, merit = x_try, R_try, ab_try, m_try
        raise ConvergenceError(f"implicit step did not converge in {self.MAX_ITER} Newton iterations "
                               f"(last |dp| = {np.max(np.abs(dx[2:2 * P + 2:2])):.3g} Pa, "
                               f"|dw| = {np.max(np.abs(dx[3:2 * P + 2:2])):.3g} kg/s)")

    # ---- steady state ----------------------------------------------------------------
    def steady_pressures(self, w, p_out, p_guess=None):
        """Cell pressures of the steady state with face mass flows ``w`` and riser-bottom pressure ``p_out``.

        Solves the momentum equations without the time terms,
        ``0 = p_u - p_d + g (a rho_u + b rho_d) - F(w)``, with the whole friction
        ``F = sign(w) (C + F_v)`` (0 at rest) and, with a DSV, the valve holding its
        cracking pressure at rest and while it passes flow. Newton with an
        upper-bidiagonal Jacobian.
        """
        P = self.P
        p = np.full(P, p_out) if p_guess is None else p_guess.copy()
        ab = np.zeros((2, P))
        ab[1] = -(1.0 + self.ga * self.c1)
        ab[0, 1:] = 1.0 - self.gb[:-1] * self.c1
        Cs = np.sign(w) * self.C
        if self.dsv and w[self.fb] >= 0.0:
            Cs[self.fb] += self.crack
        for _ in range(self.MAX_ITER):
            rho = self.c0 + self.c1 * p
            F = self.friction(w, rho)[:-1] + Cs
            p_d = np.append(p[1:], p_out)
            rho_d = np.append(rho[1:], 0.0)
            R = -(p - p_d + self.ga * rho + self.gb * rho_d + self.g0 - F)
            dp = solve_banded((0, 1), ab, -R, check_finite=False)
            p += dp
            if np.max(np.abs(dp)) < 1e-4:
                return p
        raise ConvergenceError("steady pressure solve did not converge")

    def steady_top(self, p, w_in):
        """String-top variable ``y`` of a steady state: ``p_virtual - p_gas`` (negative if the string has drained)."""
        col, _ = self._top_column(p[0])
        F_top = self.friction(np.zeros(self.P), self.density(p), w_t=w_in)[-1]
        return p[0] - col + F_top - self.p_gas

    # ---- reconstructions at the ends -----------------------------------------------------
    def end_pressures(self, p, w, w_in):
        """Virtual string-top pressure, pressure inside the string above the nozzles, and BHP (Pa).

        Each is reconstructed from the nearest cell centre ``z_n`` over the half
        cell to the end point ``z_e``, with the half-cell integral of the module
        docstring and the friction of that half cell at the face flow through it:

        * string top (``z_e = 0``): ``p_0 + g int_{z_0}^{0} rho dz + F_half(w_in)``; it is
          ``p_gas + y`` in steady flow; the standpipe pressure is ``max(p_gas, ...)``;
        * string bottom (``z_e = d``): ``p_k + g int rho dz - F_half(w_bit)``, k the last string cell;
        * BHP (bit depth, annulus side): ``p_k + g int rho dz + F_half(w_bit)``, k the lowest annulus cell.
        """
        idx = self._end_cells
        rho = self.c0[idx] + self.c1 * p[idx]
        w3 = np.array([w_in, w[self.fb], w[self.fb]])
        rs = rho[self._end_idx]
        qs = w3[self._end_idx] / rs
        F = np.bincount(self._end_idx, weights=self._ends.viscous(qs, rs) + np.sign(qs) * self._end_cap, minlength=3)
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
        """Standpipe pressure of a full string (Pa): ``max(p_gas, virtual top pressure)``."""
        return max(self.p_gas, self.end_pressures(p, np.zeros(self.P), w_in)[0])
