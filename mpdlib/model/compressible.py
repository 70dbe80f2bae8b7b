"""A compressible design model for the estimator (assignment item 2).

:class:`CompressibleModel` has the interface of
:class:`mpdlib.model.simplified.SimplifiedModel` (``n``, ``f``, ``dfdx``, ``p_out``,
``hydrostatic_bhp``, ``bhp``, ``H_pout``, ``H_bhp``, ``measure``, ``H``,
``friction``, ``well``, ``system``) and adds three effects of the mud's
compressibility that the incompressible eqs 3.2-3.7 leave out, each with a
fixed, known parameter (none is a new state except ``q_bit``).

State ``x = [h, rho_a, theta_1 .. theta_m, q_bit]`` (SI), ``n = 3 + m``:
riser mud level above the extraction pump (m), mud density at the rig (kg/m^3,
see 1.), the ``m`` parameters of a :mod:`mpdlib.model.friction` model, and the flow
through the bit (m^3/s at pit conditions). Input ``u = (q_in, q_out, q_fill)``.

1. Pressure-dependent density (REFERENCE section 2; Kaasa et al. 2012)
----------------------------------------------------------------------
``rho(p, z) = rho_a (1 + (p - p0)/beta - alpha (T(z) - T_s))``: ``rho_a`` is the
density at the rig (``p0``, surface temperature ``T_s``), the mud weight measured
in the pit (``Mud.rho_ref`` in :mod:`mpdlib.plant.wellsim`); ``beta`` is a known
constant. A static column of such mud integrates exactly
(:func:`mpdlib.model.column.static_column`). Two columns use it:

* riser, from the mud surface (``p_top = p0 + rho_w g (h_r - h)`` under
  seawater, AGR; ``p0`` under air, ORS) down a height ``h`` to the pump:
  ``p_out`` (compressible eqs 3.3 / 3.6);
* well annulus, from the pump down ``d - h_r`` to the bit: the hydrostatic BHP
  (compressible eqs 3.4 / 3.7 without friction).

As ``beta -> inf`` and ``alpha = 0`` eqs 3.3-3.7 are recovered. The first
correction is ``(g rho_a L)^2 / (2 beta)`` (14 Pa at beta = 1e15, so the tests
use 1e18 to reach 1e-6 bar).

The effect is large at these depths. :meth:`CompressibleModel.effect_table` gives
the following at the thesis's states, with ``rho_a`` read as the rig density
and beta = 2.0 GPa, no temperature. All values are compressible minus
incompressible with the same density (eqs 3.3/3.4, 3.6/3.7):

======  ==========================  ==============  ===============
system  state                       p_out           hydrostatic BHP
======  ==========================  ==============  ===============
AGR     h = 2120 m, rho_a = 1850    +3.78 bar       +71.8 bar
ORS     h = 2020 m, rho_a = 1880    +3.49 bar       +72.3 bar
======  ==========================  ==============  ===============

The mud is 2 % denser than at the rig at the pump and 8 % denser at the bit.
A free ``rho_a`` absorbs the mean but not the change of gradient with depth.
Choose ``rho_a`` so that both models give the same hydrostatic BHP
(:meth:`CompressibleModel.reference_density`: 1776.6 / 1805.4 kg/m^3). The
compressible p_out is then still 11.8 bar (AGR) / 11.6 bar (ORS) lower. The
riser mud is lighter than the annulus mud, and an incompressible filter can
only explain that with a wrong level.

Temperature is optional, fixed and known, and not a state. ``alpha`` is the
thermal expansion in 1/K; the default 0 turns it off. The static profile of
REFERENCE section 2 puts the mudline at the pump depth ``h_r``, as in
:mod:`mpdlib.plant.wellsim`: ``T`` falls linearly from ``t_surface`` at the rig to
``t_seabed`` at the pump (riser) and rises by ``gradient`` K/m below it
(annulus, 216 degC at the bit). The thermal effect is as large as the
compression and has the opposite sign. Thermal expansion alone (beta -> inf)
lowers the hydrostatic BHP by 45.0 bar (AGR state, alpha = 4e-4) and 80.0 bar
(ORS state, alpha = 7e-4). With the muds of :mod:`mpdlib.plant.wellsim` (AGR beta
2.2 GPa, alpha 4e-4; ORS 1.9 GPa, 7e-4) the net changes are +19.4 bar and
-5.4 bar. So against a well that has both effects, use both or neither.

2. The lag between ``q_in`` and the bit flow
---------------------------------------------
The drill string is a compressible volume ``V_s`` between the pump and the
bit. Its mass balance is ``(dV/beta) dp/dt = q_in - q_bit``, integrated over
the string. Linearised about a steady flow, each element's pressure change is
``dp(z) = R(z) dq`` with ``R(z) = dp(z)/dq``. That is the slope of the steady
pressure-flow curve at that depth: annulus friction + bit nozzles + the string
friction below ``z``. So a step ``dq`` in ``q_in`` stores
``dq * int R dV / beta`` in the string. That stored volume is the first moment
of the bit-flow response. The first-order lag with the same moment is

    d q_bit/dt = (q_in - q_bit)/tau,   tau = (V_s/beta) R_eff,   R_eff = int R dV / V_s

For a uniform string with lumped bit and annulus,
``R_eff = R_bit + R_ann + R_string/2``. ``tau`` is a constructor argument.
Its default uses ``V_s`` = :data:`STRING_VOLUME` (105.2 m^3: 9020 m of
0.1214 m ID pipe plus 200 m of 0.0714 m ID collars) and ``R_eff`` =
:data:`R_EFF` at 1000 l/min. ``R_EFF`` was taken from the steady hydraulics
of the default well in :mod:`mpdlib.plant.wellsim` (exact laminar Herschel–Bulkley
law, API RP 13D blend, and the open drill-string valve's loss; on a rig, from the
standpipe and bit pressure-loss curves). That gives 28.5 s (AGR, beta
2.2 GPa) and 26.5 s (ORS, 1.9 GPa); the tests check these against the
first moment of the simulated bit-flow step response. With the default
beta = 2.0 GPa the defaults are 31.4 s and 25.1 s. ``tau`` depends on the flow:
the same sums give 12.1 / 37.5 s (AGR) and 16.8 / 48.1 s (ORS) at
500 / 1500 l/min. The model keeps one constant value.

Consequences in the model. Friction in the BHP acts at ``q_bit``. The level
receives ``q_bit``, not ``q_in``: ``dh/dt = (q_bit + q_fill - q_out)/A``
(eqs 3.2/3.5 with the string's storage taken out, so that mass is conserved).
In the steady state ``q_bit = q_in`` and eqs 3.2/3.5 hold.
The annulus mud accelerates with the bit flow: this is the ``M dq/dt`` term of
Kaasa et al. 2012, with ``M = rho_a I_a`` and ``I_a = int dz/A`` over the
annulus. It adds ``rho_a I_a (q_in - q_bit)/tau`` to the BHP, 0.6 bar just
after a sudden 500 l/min step (AGR). ``I_a`` = :data:`ANNULUS_INERTIA`
(1.159e5 1/m for the default geometry); pass ``annulus_inertia=0`` to leave it
out.

What the lag buys was measured against :mod:`mpdlib.plant.wellsim` with the well's own
steady friction curve, so that only the dynamics differ. The table gives the
BHP error of ``F(q_in)`` against ``F(q_bit)`` + acceleration, RMS / max in bar,
400 s:

====================================  =======================  =======================
case (default pump rate limits)       AGR                      ORS
====================================  =======================  =======================
step 500 -> 1000 l/min                0.08/0.33 -> 0.06/0.30   0.46/1.80 -> 0.08/0.36
connection 1000 -> 0 -> 1000 l/min    1.02/2.50 -> 0.68/1.55   7.50/16.2 -> 2.41/9.37
====================================  =======================  =======================

Neglected, with the reason for each:

* the annulus's own compressibility: 433 m^3, but its pressure rises only by
  the annulus friction, so the lumped ``C_a R_a`` is 3 s (AGR) and 9 s (ORS),
  an upper bound on the extra lag of the annulus flow;
* pressure waves: 8-9 s from the pump to the bit, already inside the
  moment-matched ``tau``;
* the 1-2 % between pit and riser volumes in ``dh/dt``;
* riser friction, as in the thesis.

Discretisation
--------------
The dynamics are linear with constant coefficients. :meth:`CompressibleModel.fd`
and :meth:`CompressibleModel.Fd` give the exact zero-order-hold step and its
Jacobian for any ``dt`` and ``tau``. The forward-Euler step of
:class:`mpdlib.estimation.ekf.AugmentedEKF` (``x + dt f``, ``F = I + dt df/dx``) is
stable only for ``dt < 2 tau``. Its lag has the time constant
``-dt/ln(1 - dt/tau)``, which is 10 % short at ``tau = 5 dt``. Use the
``fd``/``Fd`` hook, or call :meth:`CompressibleModel.check_euler_step`
(ValueError if ``tau < 5 dt``).

Scaling
-------
:attr:`CompressibleModel.extra_scale` is the estimator scale of the states
after the friction parameters: ``q_bit`` in l/min.
"""

import math

import numpy as np

from mpdlib import units
from mpdlib.model.column import static_column
from mpdlib.model.friction import FrictionModel, Linear, scalar_or_array
from mpdlib.params import check_system
from mpdlib.validate import check_real

DEFAULT_BETA = 2.0e9
"""Default bulk modulus of the mud, Pa (REFERENCE section 2: 1.4-2.3 GPa)."""

STRING_VOLUME = math.pi / 4.0 * (0.1214 ** 2 * 9020.0 + 0.0714 ** 2 * 200.0)
"""Inner volume of the default drill string (:class:`mpdlib.plant.wellsim.WellGeometry`), m^3 (105.2)."""

ANNULUS_INERTIA = 3350.0 / (math.pi / 4.0 * (0.3153 ** 2 - 0.1397 ** 2)) \
    + 3520.0 / (math.pi / 4.0 * (0.3112 ** 2 - 0.1397 ** 2)) \
    + 200.0 / (math.pi / 4.0 * (0.3112 ** 2 - 0.2032 ** 2))
"""``int dz/A`` over the default well annulus (casing, open hole, collars), 1/m (1.159e5)."""

R_EFF = {"agr": 5.968e8, "ors": 4.780e8}
"""Volume-weighted pressure-flow slope ``int (dp/dq) dV / V_s`` of the string at 1000 l/min, Pa/(m^3/s).

From the steady pressure profiles of the default :mod:`mpdlib.plant.wellsim` well with
its calibrated muds (central difference +-5 l/min, 1600 volumes)."""

Q_BIT_STD = units.lpm_to_m3s(5.0)
"""Suggested initial std of ``q_bit`` when it starts at the steady value ``q_in``, m^3/s (5 l/min)."""

Q_BIT_NOISE = units.lpm_to_m3s(0.5)
"""Suggested process-noise intensity of ``q_bit``, m^3/s per sqrt(s) (0.5 l/min)."""


def default_tau(system, beta=DEFAULT_BETA):
    """Lag time constant ``tau = STRING_VOLUME * R_EFF[system] / beta`` (s); see module docstring, 2."""
    check_system(system)
    return STRING_VOLUME * R_EFF[system] / check_real("beta", beta, lo=0.0, lo_open=True, unit="Pa")


class CompressibleModel:
    """Compressible design model of the AGR or ORS system (see module docstring).

    Parameters
    ----------
    system : {"agr", "ors"}
    well : mpdlib.params.WellParams
    friction : mpdlib.model.friction.FrictionModel
    beta : float
        Bulk modulus of the mud, Pa, in [1e8, inf). Default 2.0e9.
    tau : float or None
        Time constant of the bit-flow lag, s, in (0, inf). ``None``:
        :func:`default_tau` for this system and ``beta``.
    alpha : float
        Thermal expansion of the mud, 1/K, in [0, 5e-3]. Default 0 (no temperature).
    t_surface, t_seabed : float
        Static temperature at the rig (also the reference of ``rho_a``) and at the
        mudline (= pump depth), deg C. Default 20 and 4.
    gradient : float
        Geothermal gradient below the mudline, K/m, in [0, 0.1]. Default 0.03.
    annulus_inertia : float
        ``I_a = int dz/A`` over the annulus, 1/m, >= 0. Default :data:`ANNULUS_INERTIA`.

    Attributes
    ----------
    n : int
        State dimension ``3 + friction.n``.
    i_qbit : int
        Index of ``q_bit`` in the state (the last one).
    extra_scale : ndarray
        Estimator scale of the states after the friction parameters (``q_bit`` in l/min).
    state_names : tuple of str
    """

    def __init__(self, system, well, friction, beta=DEFAULT_BETA, tau=None, alpha=0.0,
                 t_surface=20.0, t_seabed=4.0, gradient=0.03, annulus_inertia=ANNULUS_INERTIA):
        self.system = check_system(system)
        if not isinstance(friction, FrictionModel):
            raise ValueError(f"friction = {friction!r} is not an mpdlib.model.friction.FrictionModel")
        self.well, self.friction = well, friction
        self.beta = check_real("beta", beta, lo=1.0e8, unit="Pa")
        self.tau = default_tau(system, self.beta) if tau is None else \
            check_real("tau", tau, lo=0.0, lo_open=True, unit="s")
        self.alpha = check_real("alpha", alpha, lo=0.0, hi=5.0e-3, unit="1/K")
        self.t_surface = check_real("t_surface", t_surface, lo=-2.0, hi=60.0, unit="degC")
        self.t_seabed = check_real("t_seabed", t_seabed, lo=-2.0, hi=40.0, unit="degC")
        self.gradient = check_real("gradient", gradient, lo=0.0, hi=0.1, unit="K/m")
        self.annulus_inertia = check_real("annulus_inertia", annulus_inertia, lo=0.0, unit="1/m")
        self.n = 3 + friction.n
        self.i_qbit = 2 + friction.n
        self.extra_scale = np.array([units.M3S_PER_LPM])
        self.state_names = ("h", "rho_a", *friction.names, "q_bit")
        self._rho_w = well.rho_w if self.system == "agr" else 0.0
        self._s_riser = (self.t_seabed - self.t_surface) / well.h_r    # dT/dz in the riser, K/m

    # --- state helpers ----------------------------------------------------
    def x0(self, h, rho_a, theta, q_in):
        """State at the steady flow ``q_in`` (``q_bit = q_in``), physical units."""
        return np.r_[float(h), float(rho_a), np.asarray(theta, dtype=float), float(q_in)]

    def extend(self, v, v_qbit):
        """Append the ``q_bit`` entry to a vector laid out for :class:`SimplifiedModel`.

        For ``P0_std`` and ``q_std``, e.g. ``extend(P0_std, Q_BIT_STD)``.
        """
        v = np.asarray(v, dtype=float)
        if v.shape != (self.n - 1,):
            raise ValueError(f"v has shape {v.shape}; expected ({self.n - 1},) = [h, rho_a, theta]")
        return np.r_[v, float(v_qbit)]

    # --- dynamics -----------------------------------------------------------
    def _check_fill(self, q_fill):
        if self.system == "agr" and np.any(np.asarray(q_fill) != 0.0):
            raise ValueError(f"q_fill = {q_fill!r}: the AGR system has no fill pump; allowed value 0")

    def f(self, x, u):
        """``[dh/dt, 0, 0 .., dq_bit/dt]``: eq. 3.2/3.5 with ``q_bit`` for ``q_in``, and the lag."""
        q_in, q_out, q_fill = u
        self._check_fill(q_fill)
        dx = np.zeros(np.shape(x))
        dx[..., 0] = (x[..., self.i_qbit] + q_fill - q_out) / self.well.A
        dx[..., self.i_qbit] = (q_in - x[..., self.i_qbit]) / self.tau
        return dx

    def dfdx(self, x, u):
        """``df/dx``: constant, ``[0, i_qbit] = 1/A`` and ``[i_qbit, i_qbit] = -1/tau``."""
        J = np.zeros(np.shape(x) + (self.n,))
        J[..., 0, self.i_qbit] = 1.0 / self.well.A
        J[..., self.i_qbit, self.i_qbit] = -1.0 / self.tau
        return J

    def fd(self, x, u, dt):
        """Exact state after ``dt`` s with ``u`` held (zero-order hold), physical units."""
        q_in, q_out, q_fill = u
        self._check_fill(q_fill)
        i, A, tau = self.i_qbit, self.well.A, self.tau
        x = np.asarray(x, dtype=float)
        dq = x[..., i] - q_in
        xn = np.array(x, dtype=float)
        xn[..., 0] = x[..., 0] + dt * (q_in + q_fill - q_out) / A - dq * tau * math.expm1(-dt / tau) / A
        xn[..., i] = q_in + dq * math.exp(-dt / tau)
        return xn

    def Fd(self, x, u, dt):
        """Jacobian of :meth:`fd`: ``expm(dt df/dx)``; ``I + dt df/dx`` to first order in ``dt``."""
        a = math.exp(-dt / self.tau)
        F = np.broadcast_to(np.eye(self.n), np.shape(x)[:-1] + (self.n, self.n)).copy()
        F[..., 0, self.i_qbit] = -self.tau * math.expm1(-dt / self.tau) / self.well.A
        F[..., self.i_qbit, self.i_qbit] = a
        return F

    def friction_flow(self, x, q_in):
        """The flow the friction sees: the bit flow ``q_bit`` of the state (m^3/s)."""
        return np.asarray(x, dtype=float)[..., self.i_qbit]

    def extra_states(self):
        """States after the friction parameters, ``{name: index}``: the bit flow."""
        return {"q_bit": self.i_qbit}

    def check_euler_step(self, dt):
        """Refuse forward Euler with step ``dt`` unless ``tau >= 5 dt`` (lag within ~10 %)."""
        if not self.tau >= 5.0 * dt:
            raise ValueError(f"tau = {self.tau:g} s is out of range for forward Euler with dt = {dt:g} s; "
                             f"allowed range [{5.0 * dt:g}, inf) s (tau >= 5 dt); or use fd/Fd")
        return dt

    # --- hydrostatics ---------------------------------------------------------
    def _column(self, p1, tau1, s, L, rho_a):
        """Static column of this model's mud: ``p_2`` and ``dp_2/d(p_1, tau_1, L, rho_a)``."""
        w = self.well
        return static_column(p1, tau1, s, L, rho_a, w.g, w.p0, self.beta, self.alpha)

    def _riser(self, x):
        """``p_out`` and its derivatives in ``h`` and ``rho_a``."""
        w = self.well
        h, rho_a = x[..., 0], x[..., 1]
        p_top = self._rho_w * w.g * (w.h_r - h) + w.p0
        tau1 = self._s_riser * (w.h_r - h)
        p, d_p1, d_tau1, d_L, d_rho = self._column(p_top, tau1, self._s_riser, h, rho_a)
        dh = -d_p1 * self._rho_w * w.g - d_tau1 * self._s_riser + d_L
        return p, dh, d_rho

    def _annulus(self, x):
        """Hydrostatic BHP and its derivatives in ``h`` and ``rho_a``."""
        w = self.well
        p_out, dh_out, drho_out = self._riser(x)
        p, d_p1, _, _, d_rho = self._column(p_out, self.t_seabed - self.t_surface, self.gradient,
                                            w.d - w.h_r, x[..., 1])
        return p, d_p1 * dh_out, d_p1 * drho_out + d_rho

    def p_out(self, x):
        """Pressure at the extraction pump: compressible eq. 3.3 (AGR) / 3.6 (ORS), Pa."""
        return scalar_or_array(self._riser(x)[0])

    def hydrostatic_bhp(self, x):
        """Bottom-hole pressure without friction and acceleration, Pa."""
        return scalar_or_array(self._annulus(x)[0])

    def _accel(self, x, q_in):
        """Annulus acceleration pressure ``rho_a I_a dq_bit/dt``, Pa."""
        return x[..., 1] * self.annulus_inertia * (q_in - x[..., self.i_qbit]) / self.tau

    def bhp(self, x, q_in):
        """BHP: hydrostatic + ``F(q_bit; theta)`` + acceleration, compressible eq. 3.4/3.7, Pa."""
        i = self.i_qbit
        return scalar_or_array(self.hydrostatic_bhp(x) + self.friction.value(x[..., i], x[..., 2:i])
                               + self._accel(x, q_in))

    def mean_density(self, x):
        """Depth-mean mud density from the mud surface to the bit (the ``rho_a`` of eq. 3.4), kg/m^3."""
        w = self.well
        p_top = self._rho_w * w.g * (w.h_r - x[..., 0]) + w.p0
        return scalar_or_array((self.hydrostatic_bhp(x) - p_top) / (w.g * (w.d - w.h_r + x[..., 0])))

    def reference_density(self, h, rho_mean):
        """Rig density ``rho_a`` whose column has the depth-mean density ``rho_mean`` at level ``h``.

        Converts a density of the incompressible model (e.g. tables 6.2/6.3) into
        this model's ``rho_a`` (Newton; the mean is increasing in ``rho_a``).
        """
        w = self.well
        x = np.zeros(self.n)
        x[0], x[1] = h, rho_mean
        scale = w.g * (w.d - w.h_r + h)
        for _ in range(50):
            r = self.mean_density(x) - rho_mean
            step = r * scale / self._annulus(x)[2]
            x[1] -= step
            if abs(step) < 1e-10 * rho_mean:
                return float(x[1])
        raise RuntimeError(f"reference_density did not converge for h = {h:g}, rho_mean = {rho_mean:g}")

    # --- measurement Jacobians ------------------------------------------------
    def H_pout(self, x):
        """Row ``d p_out/dx``: ``[dp_out/dh, dp_out/drho_a, 0 .., 0]``."""
        row = np.zeros(np.shape(x))
        _, row[..., 0], row[..., 1] = self._riser(x)
        return row

    def H_bhp(self, x, q_in):
        """Row ``d p_bhp/dx``: hydrostatic terms, ``dF/dtheta = phi(q_bit)``, ``dF/dq_bit - rho_a I_a/tau``."""
        i = self.i_qbit
        x = np.asarray(x, dtype=float)
        row = np.zeros(np.broadcast_shapes(np.shape(x)[:-1], np.shape(q_in)) + (self.n,))
        _, row[..., 0], row[..., 1] = self._annulus(x)
        row[..., 1] += self.annulus_inertia * (q_in - x[..., i]) / self.tau
        row[..., 2:i] = self.friction.grad(x[..., i])
        row[..., i] = self.friction.slope(x[..., i], x[..., 2:i]) - x[..., 1] * self.annulus_inertia / self.tau
        return row

    def measure(self, x, q_in):
        """Both measurements ``[p_out, p_bhp]``, Pa, shape ``(..., 2)``."""
        return np.stack(np.broadcast_arrays(self.p_out(x), self.bhp(x, q_in)), axis=-1)

    def H(self, x, q_in):
        """Measurement Jacobian, shape ``(..., 2, n)``."""
        return np.stack(np.broadcast_arrays(self.H_pout(x), self.H_bhp(x, q_in)), axis=-2)

    # --- the size of the effect ----------------------------------------------------
    @staticmethod
    def effect_table(well, beta=DEFAULT_BETA, alpha=0.0, states=None):
        """Compressible minus incompressible ``p_out`` and hydrostatic BHP at given states, Pa.

        ``states``: dict system -> (h, rho_a); default the thesis's initial
        estimates (tables 6.2/6.3). ``rho_a`` is used as the rig density here and
        as the (constant) density of eqs 3.3-3.7. Also returned: the BHP
        difference when ``rho_a`` of this model is chosen so that both models
        give the same hydrostatic BHP, and the p_out difference left then.
        """
        from mpdlib.model.simplified import SimplifiedModel
        states = states or {"agr": (2120.0, 1850.0), "ors": (2020.0, 1880.0)}
        out = {}
        for system, (h, rho) in states.items():
            cm = CompressibleModel(system, well, Linear(), beta=beta, alpha=alpha)
            sm = SimplifiedModel(system, well, Linear())
            x = cm.x0(h, rho, [0.0], 0.0)
            xs = np.array([h, rho, 0.0])
            x_match = cm.x0(h, cm.reference_density(h, rho), [0.0], 0.0)
            out[system] = {
                "dp_out": cm.p_out(x) - sm.p_out(xs),
                "dbhp": cm.hydrostatic_bhp(x) - sm.hydrostatic_bhp(xs),
                "rho_a_matched": float(x_match[1]),
                "dp_out_matched": cm.p_out(x_match) - sm.p_out(xs),
            }
        return out
