r"""Pipe connections planned by linear programming (beyond the thesis).

A connection stops the main pump: ``q_in`` ramps from ``q0`` to zero, holds
there for ``hold`` seconds while a stand is added, and ramps back. The friction
``F(q_in)`` the flow supplied must be replaced by hydrostatic head, i.e. by
riser level, moved by the extraction pump (and in ORS the fill pump) within
their limits. This module finds the fastest main-pump ramp for which a pump plan
exists that keeps BHP within ``band`` of its set point.

**Model.** The design model linearised at the start of the connection
(eqs 3.2/3.5 with 3.4/3.7, density fixed; :mod:`mpdlib.control.slew`), sampled with
step ``dt``, inputs held over each step::

    y_{k+1} = y_k + G dt (q_in,k - q_out,k + q_f,k)      (level head, Pa; y_0 = 0)
    e_k     = y_k + F(q_in,k) - F(q0)                   (BHP - set point, Pa)

with the level gain ``G = (dp/dh)/A``. ``q_in`` is given (the candidate
schedule), so the friction enters through the known numbers ``F(q_in,k)``: any
friction curve serves, the fitted or the well's own, without linearising it.

**Linear programme** for one schedule, decision variables ``q_out,k``, ``q_f,k``
(ORS; zero in AGR), ``y_k`` and ``s_k``::

    minimise   sum_k s_k dt  +  w sum_k q_f,k dt                  (IAE + a little fill)
    subject to s_k >= |e_k|,  0 <= s_k <= band                   (|BHP - ref| <= band)
               0 <= q_out,k, q_f,k <= q_max                       (pump limits)
               |q_out,k - q_out,k-1| <= r dt, same for q_f       (rate limits; q_out,-1 = q0, q_f,-1 = 0)
               y_N = 0,  q_out,N-1 = q0,  q_f,N-1 = 0             (back to steady drilling)

solved by HiGHS through :func:`scipy.optimize.linprog`: it ships with scipy (no
further dependency), and the problem is linear -- an L1 objective with box
and rate constraints -- so a QP solver adds nothing. Feasibility is the test: a
schedule is possible within the band when the LP has a solution.

**Time-optimal search.** The schedule (:func:`main_pump_schedule`) is a lead
``L`` (main pump still at ``q0`` while the other pumps pre-charge the riser), a
ramp down of ``T`` seconds, the hold, a ramp up of ``T``, and a tail ``L``
(the level returns). The connection takes ``2 L + 2 T + hold``.
:func:`plan_fastest` finds the shortest feasible ramp (from the main pump's own
rate limit up), scans the ramps upwards from there and, for each, the shortest
lead (in whole plan steps); it returns the fastest feasible plan. :func:`smallest_band` turns the question
round for a fixed schedule, e.g. a trip with no warning: the least band any
pump plan can keep. The feasibility of a longer lead or ramp is never worse (a
plan can wait), so the bisection is sound.
"""

from dataclasses import dataclass, replace

import numpy as np
from scipy import sparse
from scipy.optimize import linprog

from mpdlib import units
from mpdlib.params import check_system
from mpdlib.validate import check_positive, check_real

FILL_WEIGHT = 1e-3
"""Weight of the fill-pump flow in the objective, per unit of IAE (band x s per q_max x s)."""


@dataclass(frozen=True)
class ConnectionProblem:
    """What the planner needs (SI).

    Attributes
    ----------
    system : {"agr", "ors"}
    gain : float
        Level gain ``G = (dp/dh)/A``, Pa/m^3 (:func:`mpdlib.control.slew.level_gain`).
    q0 : float
        Main-pump flow before and after the connection, m^3/s.
    q_max : float
        Limit of the extraction and fill pumps, m^3/s.
    rate_max : float
        Rate limit of the extraction and fill pumps, m^3/s per s.
    main_rate_max : float
        Rate limit of the main pump, m^3/s per s: the fastest ramp is ``q0 / main_rate_max``.
    friction_q, friction : array_like
        The friction curve ``F(q)``: flows (m^3/s, increasing) and friction (Pa), interpolated linearly.
    hold : float
        Time at zero main-pump flow, s.
    band : float
        Allowed ``|BHP - ref|``, Pa.
    dt : float
        Plan step, s.
    """

    system: str
    gain: float
    q0: float
    q_max: float
    rate_max: float
    main_rate_max: float
    friction_q: tuple
    friction: tuple
    hold: float
    band: float
    dt: float = 10.0

    def __post_init__(self):
        check_system(self.system)
        for name, unit in (("gain", "Pa/m^3"), ("q_max", "m^3/s"), ("rate_max", "m^3/s per s"),
                           ("main_rate_max", "m^3/s per s"), ("hold", "s"), ("band", "Pa"), ("dt", "s")):
            check_positive(name, getattr(self, name), unit)
        check_real("q0", self.q0, lo=0.0, hi=self.q_max, lo_open=True, unit="m^3/s")
        q, F = np.asarray(self.friction_q, float), np.asarray(self.friction, float)
        if q.ndim != 1 or q.shape != F.shape or q.size < 2 or np.any(np.diff(q) <= 0):
            raise ValueError(f"friction_q, friction: need two equal-length 1-D arrays (>= 2 points, friction_q "
                             f"increasing); got shapes {q.shape} and {F.shape}")

    def F(self, q):
        """Friction at flow ``q`` (m^3/s), Pa."""
        return np.interp(q, self.friction_q, self.friction)

    def with_(self, **kw):
        """A copy with some fields changed (validated again)."""
        return replace(self, **kw)


@dataclass(frozen=True)
class ConnectionPlan:
    """A feasible connection: the schedule, the pump plan and the BHP the model predicts (SI).

    Attributes
    ----------
    t : ndarray
        Times of the plan, s (``N + 1`` points, step ``dt``).
    q_in, q_out, q_fill : ndarray
        Flows held over ``[t_k, t_k+1)``, m^3/s (``N`` values).
    dev : ndarray
        Predicted ``BHP - ref`` at ``t``, Pa (``dev[0] = 0``).
    lead, ramp : float
        The schedule's lead (and tail) and ramp time, s.
    duration : float
        ``2 lead + 2 ramp + hold`` (a different ramp up: ``2 lead + ramp + ramp_up + hold``), s.
    band : float
        The band it was planned in, Pa.
    """

    t: np.ndarray
    q_in: np.ndarray
    q_out: np.ndarray
    q_fill: np.ndarray
    dev: np.ndarray
    lead: float
    ramp: float
    duration: float
    band: float

    def at(self, t):
        """``(q_in, q_out, q_fill)`` held at time ``t`` (s); before and after the plan, the steady flows."""
        k = int(np.floor(t / (self.t[1] - self.t[0]) + 1e-9))
        if k < 0 or k >= self.q_in.size:
            return self.q_in[0], self.q_in[0], 0.0                  # steady drilling before and after
        return self.q_in[k], self.q_out[k], self.q_fill[k]

    def net(self, t):
        """Planned net extraction ``q_out - q_fill`` at ``t`` (linear between step midpoints), m^3/s."""
        dt = self.t[1] - self.t[0]
        n = self.q_out - self.q_fill
        return float(np.interp(t, np.r_[-dt, self.t[:-1] + dt / 2, self.t[-1] + dt],
                               np.r_[self.q_in[0], n, self.q_in[0]]))

    def deviation(self, t):
        """Planned ``BHP - ref`` at ``t`` (linear between plan points; 0 outside), Pa."""
        return float(np.interp(t, self.t, self.dev, left=0.0, right=0.0))


def main_pump_schedule(q0, lead, ramp, hold, dt, ramp_up=None):
    """Main-pump flow held over each plan step: lead at ``q0``, ramp to 0, hold, ramp back, tail ``lead``.

    ``ramp_up`` (default ``ramp``) is the time of the ramp back.

    Returns
    -------
    (ndarray, ndarray)
        ``t`` (``N + 1`` times from 0, step ``dt``) and ``q_in`` (``N`` values, the mean over each step
        rounded to the grid: the value at the step's midpoint). The grid covers the schedule and one more
        step at ``q0``, so that the plan can end with the other pumps at their steady flows.
    """
    up = ramp if ramp_up is None else ramp_up
    total = 2 * lead + ramp + up + hold
    n = int(np.ceil(total / dt - 1e-9)) + 1
    t = np.arange(n + 1) * dt
    knots_t = [0.0, lead, lead + ramp, lead + ramp + hold, lead + ramp + hold + up, total]
    knots_q = [q0, q0, 0.0, 0.0, q0, q0]
    return t, np.interp(t[:-1] + dt / 2, knots_t, knots_q)


def solve(problem, lead, ramp, ramp_up=None):
    """The best pump plan for one schedule (see the module's LP), or None when none keeps the band.

    Parameters
    ----------
    problem : ConnectionProblem
    lead, ramp : float
        The schedule's lead (= tail) and ramp time, s (``lead >= 0``, ``ramp > 0``).
    ramp_up : float, optional
        Time of the ramp back, s (default ``ramp``).

    Returns
    -------
    ConnectionPlan or None
    """
    p = problem
    lead = check_real("lead", lead, lo=0.0, unit="s")
    ramp = check_positive("ramp", ramp, "s")
    up = ramp if ramp_up is None else check_positive("ramp_up", ramp_up, "s")
    t, q_in = main_pump_schedule(p.q0, lead, ramp, p.hold, p.dt, up)
    n = q_in.size
    ors = p.system == "ors"
    # scaled unknowns: flows / q_max, pressures / band; columns [q_out (n), q_f (n), y (n), s (n)]
    g = p.gain * p.dt * p.q_max / p.band
    dF = (p.F(np.r_[q_in[1:], p.q0]) - p.F(p.q0)) / p.band     # F at t_1..t_N (q_in after the last step: q0)
    qi = q_in / p.q_max
    I, Z = sparse.identity(n, format="csr"), sparse.csr_matrix((n, n))
    S = sparse.eye(n, k=-1, format="csr")                       # shift: (S v)_k = v_{k-1}
    # level: y_k - y_{k-1} + g q_out,k-1 - g q_f,k-1 = g q_in,k-1 (y indexed 1..N, y_0 = 0)
    A_eq = sparse.hstack([g * I, -g * I, I - S, Z])
    b_eq = g * qi
    # |e_k| <= s_k with e_k = y_k + dF_k; rate limits of q_out and q_f
    D = I - S
    rho = p.rate_max * p.dt / p.q_max
    A_ub = sparse.vstack([sparse.hstack([Z, Z, I, -I]), sparse.hstack([Z, Z, -I, -I]),
                          sparse.hstack([D, Z, Z, Z]), sparse.hstack([-D, Z, Z, Z]),
                          sparse.hstack([Z, D, Z, Z]), sparse.hstack([Z, -D, Z, Z])])
    first = np.zeros(n)
    first[0] = p.q0 / p.q_max                                  # q_out,-1 = q0 (steady), q_f,-1 = 0
    b_ub = np.r_[-dF, dF, rho + first, rho - first, np.full(n, rho), np.full(n, rho)]
    q0s = p.q0 / p.q_max
    bounds = ([(0.0, 1.0)] * (n - 1) + [(q0s, q0s)]                                 # q_out, back at q0
              + ([(0.0, 1.0)] * (n - 1) if ors else [(0.0, 0.0)] * (n - 1)) + [(0.0, 0.0)]   # q_f
              + [(None, None)] * (n - 1) + [(0.0, 0.0)]                             # y, back at 0
              + [(0.0, 1.0)] * n)                                                   # s <= band
    c = np.r_[np.zeros(n), np.full(n, FILL_WEIGHT), np.zeros(n), np.ones(n)]
    res = linprog(c, A_ub=A_ub, b_ub=b_ub, A_eq=A_eq, b_eq=b_eq, bounds=bounds, method="highs")
    if res.status == 2:                                        # infeasible
        return None
    if res.status != 0:
        raise RuntimeError(f"connection LP (lead {lead:g} s, ramp {ramp:g} s): HiGHS status {res.status}, "
                           f"{res.message}")
    x = res.x
    y = x[2 * n:3 * n]
    dev = np.r_[0.0, (y + dF) * p.band]
    q_out, q_fill = x[:n] * p.q_max, (x[n:2 * n] * p.q_max if ors else np.zeros(n))
    return ConnectionPlan(t, q_in, np.clip(q_out, 0.0, p.q_max), np.clip(q_fill, 0.0, p.q_max), dev, lead, ramp,
                          2 * lead + ramp + up + p.hold, p.band)


def _shortest_lead(problem, ramp, lead_max):
    """The plan of the shortest feasible lead (a whole number of plan steps, at most ``lead_max``) for one
    ramp, or None. Doubling from one step brackets the lead with small programmes; bisection closes it."""
    top = int(np.ceil(lead_max / problem.dt))
    plan = solve(problem, 0.0, ramp)
    if plan is not None:
        return plan
    lo, hi = 0, 1                                              # infeasible at lo; try hi
    while True:
        plan = solve(problem, hi * problem.dt, ramp)
        if plan is not None:
            break
        if hi >= top:
            return None
        lo, hi = hi, min(2 * hi, top)
    best = plan
    while hi - lo > 1:
        mid = (lo + hi) // 2
        plan = solve(problem, mid * problem.dt, ramp)
        if plan is None:
            lo = mid
        else:
            hi, best = mid, plan
    return best


def plan_fastest(problem, ramp_max=3600.0, lead_max=3600.0, n_ramps=12):
    """The fastest connection that keeps BHP within the band: scan of the ramp time, bisection of the lead.

    Parameters
    ----------
    problem : ConnectionProblem
    ramp_max : float
        Longest ramp tried, s.
    lead_max : float
        Longest lead (and tail) tried, s.
    n_ramps : int
        Ramp times tried, geometrically spaced from the main pump's fastest ramp to ``ramp_max``.

    Returns
    -------
    ConnectionPlan
        The feasible plan of least duration.

    Raises
    ------
    ValueError
        When no ramp up to ``ramp_max`` with a lead up to ``lead_max`` keeps the band, naming the band
        and what limits it.

    Notes
    -----
    The shortest ramp that is feasible with the longest lead is found first, by bisection over the ramps
    (a slower ramp leaves more time at flow, where the level reaches the bit, so it does not make a plan
    impossible); from there the ramps are scanned upwards with the shortest lead of each, until a longer
    ramp cannot beat the best duration.
    """
    p = problem
    fastest = max(p.q0 / p.main_rate_max, p.dt)
    ramp_max = check_real("ramp_max", ramp_max, lo=fastest, unit="s")
    lead_max = check_positive("lead_max", lead_max, "s")
    ramps = np.unique(np.maximum(np.round(np.geomspace(fastest, ramp_max, int(n_ramps)) / p.dt) * p.dt, p.dt))
    lo, hi = -1, len(ramps) - 1                                # ramps[lo] infeasible (virtually), ramps[hi] to test
    if solve(p, lead_max, ramps[hi]) is None:
        dF = units.pa_to_bar(p.F(p.q0) - p.F(0.0))
        raise ValueError(f"band = {units.pa_to_bar(p.band):g} bar: no connection keeps |BHP - ref| within it with a "
                         f"ramp of at most ramp_max = {ramp_max:g} s and a lead of at most lead_max = {lead_max:g} s; "
                         f"the friction to replace is {dF:.2f} bar, the pumps give at most "
                         f"{units.m3s_to_lpm(p.q_max):g} l/min changing by {units.m3s_to_lpm(p.rate_max):g} l/min "
                         f"per s. Widen the band, lengthen ramp_max or lead_max, or raise the pump limits")
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if solve(p, lead_max, ramps[mid]) is None:
            lo = mid
        else:
            hi = mid
    best = None
    for ramp in ramps[hi:]:
        if best is not None and 2 * ramp + p.hold >= best.duration:
            break                                              # longer ramps cannot beat the best plan
        plan = _shortest_lead(p, ramp, lead_max)
        if plan is not None and (best is None or plan.duration < best.duration):
            best = plan
    return best


def smallest_band(problem, lead, ramp, ramp_up=None, hi=None, tol=None):
    """The smallest band a plan can keep for one fixed schedule (bisection; the band of a trip with no warning:
    ``lead = 0``, ``ramp`` one plan step). Returns ``(band, plan)``, Pa.

    ``hi`` (default 50 bar) must be feasible; ``tol`` is the resolution (default 0.01 bar).
    """
    hi = units.bar_to_pa(50.0) if hi is None else check_positive("hi", hi, "Pa")
    tol = units.bar_to_pa(0.01) if tol is None else check_positive("tol", tol, "Pa")
    plan = solve(problem.with_(band=hi), lead, ramp, ramp_up)
    if plan is None:
        raise ValueError(f"hi = {units.pa_to_bar(hi):g} bar: no plan keeps even this band for lead {lead:g} s, "
                         f"ramp {ramp:g} s; allowed: a feasible upper bound")
    lo = 0.0
    while hi - lo > tol:
        mid = 0.5 * (lo + hi)
        trial = solve(problem.with_(band=mid), lead, ramp, ramp_up)
        if trial is None:
            lo = mid
        else:
            hi, plan = mid, trial
    return hi, plan


def fastest_by_band(problem, bands, **kw):
    """``{band (Pa): ConnectionPlan or the ValueError's message}`` of :func:`plan_fastest` for each band."""
    out = {}
    for b in bands:
        try:
            out[float(b)] = plan_fastest(problem.with_(band=float(b)), **kw)
        except ValueError as exc:
            out[float(b)] = str(exc)
    return out
