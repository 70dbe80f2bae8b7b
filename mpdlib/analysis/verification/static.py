"""The well at rest: the compressible, thermally expanded column against an ODE reference.

At rest the pressure must be the integral of ``rho(p, T(z)) g`` along depth.
:func:`ode_pressure` integrates ``dp/dz = g rho(p, T(z))`` from the riser mud
surface with :func:`scipy.integrate.solve_ivp` (DOP853, relative tolerance 1e-13),
with the seabed kink of ``T(z)`` as a node; :func:`static_column_errors` sets a
simulator to rest and compares it with that reference. In the incompressible,
isothermal limit the simulator must give the thesis's static equations 3.3/3.4
(AGR) and 3.6/3.7 (ORS): :func:`incompressible_limit`. Pressures in Pa.
"""

import numpy as np
from scipy.integrate import solve_ivp

from mpdlib.model.friction import Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import WellParams
from mpdlib.plant.wellsim import WellSimulator, get_mud
from mpdlib.plant.wellsim.config import check_system
from mpdlib.units import pa_to_bar
from mpdlib.validate import check_int, check_real

RTOL = 1e-13
"""Relative tolerance of the ODE reference."""


def ode_pressure(sim, z_eval, h=None):
    """Reference pressure (Pa) at depths ``z_eval`` of the column at rest with riser level ``h``.

    Parameters
    ----------
    sim : WellSimulator
        Supplies the mud, the temperature profile, the geometry and the pressure on
        top of the riser mud (seawater for AGR, air for ORS); its state is not used.
    z_eval : array_like
        Depths (m below the rig) between the rig and the bit. Above the mud surface the
        column is mud too (the string is full of mud).
    h : float, optional
        Riser mud level above the pump (m); default ``sim.h``.

    Returns
    -------
    numpy.ndarray
        ``p(z)`` from ``dp/dz = g rho(p, T(z))`` through ``p(h_r - h) = p_top(h)``,
        integrated upwards to the rig and downwards to the bit piece by piece.
    """
    mud, g, temp = sim.mud, sim.config.g, sim.config.temperature
    h = sim.h if h is None else check_real("h", h, lo=0.0, hi=sim.h_r, lo_open=True, hi_open=True, unit="m")
    z_eval = np.atleast_1d(np.asarray(z_eval, dtype=float))
    if z_eval.size and (z_eval.min() < -1e-9 or z_eval.max() > sim.d + 1e-9):
        raise ValueError(f"z_eval spans {z_eval.min():g}–{z_eval.max():g} m; allowed range [0, {sim.d:g}] m")
    z_s = sim.h_r - h
    p_top = sim.riser.top_pressure(h)
    rhs = lambda z, p: [g * mud.density(p[0], temp.at(z))]
    nodes = sorted({0.0, z_s, temp.seabed_depth, sim.d})
    sols = []
    p, z_from = p_top, z_s
    for z_to in [n for n in nodes if n > z_s]:              # downwards from the surface
        sol = solve_ivp(rhs, (z_from, z_to), [p], method="DOP853", rtol=RTOL, atol=1e-6, dense_output=True)
        sols.append((z_from, z_to, sol.sol))
        p, z_from = sol.y[0, -1], z_to
    p, z_from = p_top, z_s
    for z_to in sorted([n for n in nodes if n < z_s], reverse=True):   # upwards to the rig
        sol = solve_ivp(rhs, (z_from, z_to), [p], method="DOP853", rtol=RTOL, atol=1e-6, dense_output=True)
        sols.append((z_to, z_from, sol.sol))
        p, z_from = sol.y[0, -1], z_to
    out = np.empty(len(z_eval))
    for i, z in enumerate(z_eval):
        for lo, hi, f in sols:
            if lo - 1e-9 <= z <= hi + 1e-9:
                out[i] = f(z)[0]
                break
    return out


def ode_string_pressure(sim, z_eval, p_bit):
    """Reference pressure (Pa) inside a full string at rest, from ``p_bit`` at the bit up to ``z_eval``.

    ``dp/dz = g rho(p, T(z))`` integrated upwards from ``p(d) = p_bit``: the string's own
    column, which a drill-string valve holding ``dp`` puts ``dp`` above the annulus at the bit.
    """
    mud, g, temp = sim.mud, sim.config.g, sim.config.temperature
    z_eval = np.atleast_1d(np.asarray(z_eval, dtype=float))
    rhs = lambda z, p: [g * mud.density(p[0], temp.at(z))]
    nodes = sorted({0.0, temp.seabed_depth, sim.d}, reverse=True)
    sols, p = [], p_bit
    for z_from, z_to in zip(nodes[:-1], nodes[1:]):
        sol = solve_ivp(rhs, (z_from, z_to), [p], method="DOP853", rtol=RTOL, atol=1e-6, dense_output=True)
        sols.append((z_to, z_from, sol.sol))
        p = sol.y[0, -1]
    out = np.empty(len(z_eval))
    for i, z in enumerate(z_eval):
        out[i] = next(f(z)[0] for lo, hi, f in sols if lo - 1e-9 <= z <= hi + 1e-9)
    return out


def static_column_errors(sim, h):
    """Set ``sim`` to rest at level ``h`` and compare it with :func:`ode_pressure`.

    Returns
    -------
    dict
        ``errors``: absolute errors (Pa) of ``p_out``, ``bhp``, ``standpipe``, the
        largest over all cell centres (``cells``) and over the riser mud profile of
        :meth:`~mpdlib.plant.wellsim.WellSimulator.pressure_profile` (``riser``);
        ``bhp`` (Pa), the BHP itself; ``metrics``:
        ``static_vs_ode_max_err_<system>_bar``. The simulator is left at rest.
    """
    o = sim.steady_state(0.0, 0.0, 0.0, h=h)
    ns = sim.grid.n_string
    ref = ode_pressure(sim, np.concatenate([[sim.h_r, sim.d], sim.grid.z_cell[ns:]]))
    # the string: its own column from the bit, above BHP by what a DSV holds at rest
    held = sim.hyd.crack if sim.hyd.dsv else 0.0
    ref_s = ode_string_pressure(sim, np.concatenate([[0.0], sim.grid.z_cell[:ns]]), ref[1] + held)
    full = sim.grid.z_cell[:ns] > sim.drained_length()
    prof = sim.pressure_profile()
    za = prof["z_annulus"]
    mud_part = za >= sim.h_r - sim.h - 1e-9
    ref_prof = ode_pressure(sim, za[mud_part])
    e = dict(p_out=abs(o["p_out"] - ref[0]), bhp=abs(o["bhp"] - ref[1]),
             standpipe=abs(o["p_standpipe"] - max(sim.hyd.p_gas, ref_s[0])),
             cells=max(np.max(np.abs(sim.p[ns:] - ref[2:])), np.max(np.abs(sim.p[:ns][full] - ref_s[1:][full]))),
             riser=np.max(np.abs(prof["p_annulus"][mud_part] - ref_prof)))
    errors = {k: float(v) for k, v in e.items()}
    return {"errors": errors, "bhp": float(o["bhp"]),
            "metrics": {f"static_vs_ode_max_err_{sim.system}_bar": max(pa_to_bar(v) for v in errors.values())}}


def incompressible_limit(system, n_cells=100, rho_a=1850.0, h=2100.0, mud=None, config=None):
    """p_out and BHP at rest of a mud with ``beta -> inf`` and ``alpha_T = 0`` against eqs 3.3/3.4, 3.6/3.7.

    Parameters
    ----------
    system : {"agr", "ors"}
    n_cells : int
        Control volumes of the simulator.
    rho_a : float
        The constant mud density (kg/m^3).
    h : float
        Riser mud level above the pump (m).
    mud : Mud, optional
        Rheology to start from (default the system's mud; irrelevant at rest).
    config : WellSimConfig, optional

    Returns
    -------
    dict
        ``p_out_thesis``, ``p_out``, ``bhp_thesis``, ``bhp`` (Pa), ``max_err`` (Pa), the inputs
        ``rho_a`` and ``h``, and
        ``metrics``: ``incompressible_vs_thesis_eqs_err_<system>_bar``. The thesis's
        equations are :class:`~mpdlib.model.simplified.SimplifiedModel`'s, with the
        well's geometry and constants.
    """
    system = check_system(system)
    n_cells = check_int("n_cells", n_cells, lo=4)
    rho_a = check_real("rho_a", rho_a, lo=500.0, hi=3000.0, unit="kg/m^3")
    base = get_mud(system) if mud is None else mud
    sim = WellSimulator(system, mud=base.with_(beta=1e18, alpha=0.0, rho_ref=rho_a), config=config,
                        n_cells=n_cells, h0=h)
    o = sim.outputs()
    c, geo = sim.config, sim.config.geometry
    thesis = SimplifiedModel(system, WellParams(g=c.g, rho_w=c.rho_w, h_r=geo.pump_depth, d=geo.total_depth,
                                                p0=c.p0), Linear())
    x = np.array([h, rho_a, 0.0])
    p_out_th, bhp_th = thesis.p_out(x), thesis.bhp(x, 0.0)
    err = max(abs(o["p_out"] - p_out_th), abs(o["bhp"] - bhp_th))
    return {"p_out_thesis": p_out_th, "p_out": float(o["p_out"]), "bhp_thesis": bhp_th, "bhp": float(o["bhp"]),
            "max_err": float(err), "rho_a": rho_a, "h": h,
            "metrics": {f"incompressible_vs_thesis_eqs_err_{system}_bar": pa_to_bar(err)}}
