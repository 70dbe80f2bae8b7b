"""Transient checks of the well: mass, grid and time step, zero flow and the level rate.

* :func:`run_flow_program` runs a flow program that moves every pump
  (:func:`flow_program`); :func:`mass_balance` checks that the mud inventory changes
  by exactly what the pumps moved, and :func:`grid_difference` compares two such
  runs on different grids.
* :func:`timestep_difference`: 1 s implicit-Euler steps against substeps.
* :func:`zero_flow_check`: no friction and no drift at rest, the yield-stress jump.
* :func:`level_rate_check`: the riser level against the flow imbalance, in the
  incompressible limit ``(q_in - q_out)/A`` (eqs 3.2, 3.5) and with the real mud.

All runs step the simulator once per second, as the study runner does. Results
are SI unless a key names an edge unit (``_bar``, ``_lpm``).
"""

import numpy as np

from mpdlib.plant.wellsim import WellSimConfig, WellSimulator, get_mud
from mpdlib.plant.wellsim import rheology as rh
from mpdlib.plant.wellsim.config import check_system
from mpdlib.units import lpm_to_m3s, pa_to_bar
from mpdlib.validate import check_int, check_positive, check_real

LPM = lpm_to_m3s(1.0)
"""One l/min in m^3/s."""

MIN_DURATION_S = 200
"""Shortest transient check (s): the pump ramps take 60 s."""


def transient_duration(t_end_s):
    """``t_end_s`` rounded to whole seconds; refused below :data:`MIN_DURATION_S`.

    Raises
    ------
    ValueError
        If the rounded duration is shorter than 200 s.
    """
    T = int(round(check_real("t_end_s", t_end_s, unit="s")))
    if T < MIN_DURATION_S:
        raise ValueError(f"t_end_s = {t_end_s!r}: the transient checks need at least {MIN_DURATION_S} s "
                         f"(the pump ramps take 60 s)")
    return T


def flow_program(system, k, T, q_ref):
    """Commanded ``(q_in, q_out, q_fill)`` (m^3/s) at second ``k`` of a run of ``T`` s.

    The main pump at ``q_ref``, stopped over 0.4T–0.6T, then at 70 %; the
    extraction pump 60 l/min off balance, alternately below and above, switched
    every 0.1T; for ORS the fill pump at 0 or 100 l/min, switched every 0.4T/3.
    """
    q_in = q_ref if k < 0.4 * T else (0.0 if k < 0.6 * T else 0.7 * q_ref)
    q_out = q_in + (60 * LPM if int(k // (0.1 * T)) % 2 else -60 * LPM)
    q_fill = 0.0
    if system == "ors":
        q_fill = 100 * LPM if int(k // (0.4 * T / 3)) % 2 else 0.0
        q_out += q_fill
    return q_in, q_out, q_fill


def run_flow_program(system, n_cells, T, q_ref):
    """Run :func:`flow_program` for ``T`` s in 1 s steps from its steady state.

    Returns
    -------
    dict
        ``series`` (rows of t, BHP, q_in, q_out, h, one per second from t = 0), the
        mud inventory ``m0`` at the start and ``mass`` at the end, the pumped
        ``m_in`` and ``m_out`` the simulator counted, ``pumped``: the sum of
        ``rho_pit (q_in + q_fill - q_out)`` over the applied end-of-step rates (the
        ones implicit Euler integrates), and ``err`` = inventory change − pumped (kg).
    """
    system = check_system(system)
    n_cells = check_int("n_cells", n_cells, lo=4)
    T = check_int("T", T, lo=1)
    check_positive("q_ref", q_ref, "m^3/s")
    sim = WellSimulator(system, n_cells=n_cells)
    o = sim.reset(*flow_program(system, 0, T, q_ref))
    m0 = o["mud_mass"]
    pumped = 0.0
    rows = [(0.0, o["bhp"], o["q_in"], o["q_out"], o["h"])]
    for k in range(T):
        o = sim.step(1.0, *flow_program(system, k, T, q_ref))
        pumped += sim.rho_pit * (o["q_in"] + o["q_fill"] - o["q_out"])
        rows.append((o["t"], o["bhp"], o["q_in"], o["q_out"], o["h"]))
    return dict(series=np.array(rows), err=(o["mud_mass"] - m0) - pumped, mass=o["mud_mass"], m0=m0,
                m_in=o["mass_in_total"], m_out=o["mass_out_total"], pumped=pumped, system=system, n_cells=n_cells)


def mass_balance(run):
    """Mass conservation of a :func:`run_flow_program` run.

    Returns
    -------
    dict
        ``m0``, ``m_in``, ``m_out``, ``change`` (inventory change), ``pumped``,
        ``err`` (kg) and ``rel_err`` = ``|err| / inventory``; ``metrics``:
        ``mass_rel_err_<system>``.
    """
    rel_err = abs(run["err"]) / run["mass"]
    return {"m0": run["m0"], "m_in": run["m_in"], "m_out": run["m_out"], "change": run["mass"] - run["m0"],
            "pumped": run["pumped"], "err": run["err"], "rel_err": float(rel_err),
            "metrics": {f"mass_rel_err_{run['system']}": float(rel_err)}}


def grid_difference(run, run_fine, restart_window_s=200.0):
    """BHP of two :func:`run_flow_program` runs of the same program on different grids.

    Returns
    -------
    dict
        ``bhp0_bar`` (BHP at t = 0 on the first grid), ``diff_steady_bar`` (absolute
        difference at t = 0), ``range_bar`` (BHP range of the first run),
        ``diff_max_bar`` (largest absolute difference over the run), ``diff_max_stopped_bar`` and
        ``diff_max_flowing_bar`` (the same while the main pump is stopped or restarted less than
        ``restart_window_s`` ago, and the rest of the time), ``diff`` (Pa, the difference series)
        and ``metrics``.
    """
    a, b = run["series"][:, 1], run_fine["series"][:, 1]
    if a.shape != b.shape:
        raise ValueError(f"run_fine has {b.size} samples, run {a.size}: the two runs must be of the same "
                         f"program and length")
    s = run["system"]
    d_steady, d_max = pa_to_bar(abs(a[0] - b[0])), pa_to_bar(np.max(np.abs(a - b)))
    t, stopped = run["series"][:, 0], run["series"][:, 2] == 0.0
    last_stop = np.maximum.accumulate(np.where(stopped, t, -np.inf))
    rest = t - last_stop <= restart_window_s          # stopped, or restarted less than the window ago
    d_stop = pa_to_bar(np.max(np.abs(a - b)[rest])) if rest.any() else 0.0
    d_flow = pa_to_bar(np.max(np.abs(a - b)[~rest]))
    return {"bhp0_bar": pa_to_bar(a[0]), "diff_steady_bar": d_steady, "range_bar": pa_to_bar(np.ptp(a)),
            "diff_max_bar": d_max, "diff_max_stopped_bar": d_stop, "diff_max_flowing_bar": d_flow, "diff": a - b,
            "metrics": {f"grid_bhp_diff_steady_{s}_bar": float(d_steady), f"grid_bhp_diff_max_{s}_bar": float(d_max)}}


def timestep_difference(n_cells, q_ref, substeps=8, T=150, q_low_fraction=0.3, system="agr"):
    """BHP through a main-pump ramp, 1 s steps against ``substeps`` implicit substeps per second.

    From the steady state at ``q_ref`` the main pump is commanded to
    ``q_low_fraction * q_ref`` after 6 s (the extraction pump stays at ``q_ref``).

    Returns
    -------
    dict
        ``bhp_1``, ``bhp_sub`` (Pa, one per second), ``max_diff`` (Pa) and ``metrics``:
        ``timestep_bhp_diff_1s_vs_8sub_bar`` for 8 substeps.
    """
    substeps = check_int("substeps", substeps, lo=2, hi=1000)
    ts = {}
    for nsub in (1, substeps):
        sim = WellSimulator(system, n_cells=n_cells, config=WellSimConfig(substeps=nsub))
        sim.reset(q_ref, q_ref)
        ts[nsub] = np.array([sim.step(1.0, q_low_fraction * q_ref if k > 5 else q_ref, q_ref)["bhp"]
                             for k in range(T)])
    max_diff = np.max(np.abs(ts[1] - ts[substeps]))
    return {"bhp_1": ts[1], "bhp_sub": ts[substeps], "max_diff": float(max_diff),
            "metrics": {f"timestep_bhp_diff_1s_vs_{substeps}sub_bar": float(pa_to_bar(max_diff))}}


def zero_flow_check(system, n_cells, q_ref_lpm):
    """Friction and drift at rest, and the yield-stress jump of the friction.

    Returns
    -------
    dict
        ``friction_0`` (Pa, steady friction at zero flow), ``friction_5_bar``,
        ``friction_80_bar``, ``friction_ref_bar`` (at 5, 80 and ``q_ref_lpm`` l/min),
        ``bhp_drift_bar`` and ``level_drift`` (m) over ten 1 s steps at rest,
        ``gradient_at_rest`` (the API gradient at V = 0, Pa/m), ``yield_limit_bar``:
        the force-balance limit ``sum 4 tau_y L / D_h`` over the annulus, ``api_limit_bar``:
        API RP 13D's zero-flow value ``sum 4 (3/2)^n tau_y L / D_h``, ``friction_0plus_bar``
        (the friction at 0.001 l/min), ``capacity_bar`` (the simulator's yield capacity of
        the annulus, bit half cell included), and ``metrics``.
    """
    system = check_system(system)
    check_positive("q_ref_lpm", q_ref_lpm, "l/min")
    sim = WellSimulator(system, n_cells=n_cells)
    mud, geo = sim.mud, sim.config.geometry
    o = sim.reset(0.0, 0.0)
    c = sim.friction_curve(lpm_to_m3s(np.array([0.0, 5.0, 80.0, q_ref_lpm])))
    for _ in range(10):
        o2 = sim.step(1.0, 0.0, 0.0)
    yield_limit = sum((z2 - z1) * 4 * mud.tau_y / Dh for z1, z2, _, Dh in geo.annulus_sections())
    api_limit = sum((z2 - z1) * 4 * rh.yield_factor(mud.n, 1) * mud.tau_y / Dh
                    for z1, z2, _, Dh in geo.annulus_sections())
    ns = sim.grid.n_string
    c0 = sim.friction_curve(lpm_to_m3s(np.array([0.0, 1e-3])))
    r = dict(friction_0=float(c["friction"][0]), friction_5_bar=pa_to_bar(c["friction"][1]),
             friction_80_bar=pa_to_bar(c["friction"][2]), friction_ref_bar=pa_to_bar(c["friction"][3]),
             friction_0plus_bar=pa_to_bar(c0["friction"][1]),
             capacity_bar=pa_to_bar(sim.hyd.C[ns:].sum() + sim.hyd._end_cap[sim.hyd._end_idx == 2].sum()),
             bhp_drift_bar=pa_to_bar(abs(o2["bhp"] - o["bhp"])), level_drift=abs(o2["h"] - o["h"]),
             gradient_at_rest=float(rh.pressure_gradient(0.0, 1800.0, 0.17, 1, mud.tau_y, mud.K, mud.n)),
             yield_limit_bar=pa_to_bar(yield_limit), api_limit_bar=pa_to_bar(api_limit))
    r["metrics"] = {f"friction_at_zero_flow_{system}_bar": pa_to_bar(r["friction_0"]),
                    f"static_bhp_drift_10s_{system}_bar": float(r["bhp_drift_bar"])}
    return r


def level_rate(sim, q_reset, q_in, q_out, t_settle=200, t_meas=100):
    """Riser level rate (m/s) with the pumps held at ``q_in``, ``q_out``.

    ``sim`` is reset to the steady state at ``q_reset``, run ``t_settle`` s, and the
    rate is the level change over the next ``t_meas`` s divided by ``t_meas``.
    """
    check_int("t_settle", t_settle, lo=1)
    check_int("t_meas", t_meas, lo=1)
    sim.reset(q_reset, q_reset)
    for _ in range(t_settle):
        o = sim.step(1.0, q_in, q_out)
    h1 = o["h"]
    for _ in range(t_meas):
        o = sim.step(1.0, q_in, q_out)
    return (o["h"] - h1) / t_meas


def level_rate_check(system, q_ref, dq, n_cells, t_settle=200, t_meas=100):
    """Level rate with the extraction pump ``dq`` below the main pump at ``q_ref``.

    Three numbers are compared: the thesis's ``(q_in - q_out)/A`` (``ideal``); the
    rate of an incompressible, isothermal mud (``beta`` = 1e13 Pa, ``alpha_T`` = 0),
    which must equal it; and the rate of the real mud, part of whose imbalance
    compresses the well below the riser as p_out rises, predicted as
    ``rho_pit dq / (dM/dh + sum_k V_k rho_ref/beta dp_out/dh)`` at the mid-level of
    the measurement.

    Returns
    -------
    dict
        ``ideal``, ``incompressible``, ``compressible``, ``predicted`` (m/s), the
        relative errors ``incompressible_rel_err``, ``compressible_vs_ideal``,
        ``compressible_vs_prediction``, and ``metrics``.
    """
    system = check_system(system)
    check_positive("q_ref", q_ref, "m^3/s")
    if check_real("dq", dq, lo=-q_ref, hi=q_ref, unit="m^3/s (within ±q_ref)") == 0.0:
        raise ValueError("dq = 0: the level-rate check needs a flow imbalance; allowed range [-q_ref, q_ref] "
                         "without 0 m^3/s")
    sim_i = WellSimulator(system, mud=get_mud(system).with_(beta=1e13, alpha=0.0), n_cells=n_cells)
    r_inc = level_rate(sim_i, q_ref, q_ref, q_ref - dq, t_settle, t_meas)
    sim_c = WellSimulator(system, n_cells=n_cells)
    r_c = level_rate(sim_c, q_ref, q_ref, q_ref - dq, t_settle, t_meas)
    _, _, dMdh, dpdh = sim_c.riser.state(sim_c.h - 0.5 * r_c * t_meas)
    r_pred = sim_c.rho_pit * dq / (dMdh + sim_c.hyd.cap.sum() * dpdh)
    ideal = dq / sim_c.A
    r = dict(ideal=ideal, incompressible=r_inc, compressible=r_c, predicted=r_pred,
             incompressible_rel_err=float(r_inc / ideal - 1), compressible_vs_ideal=float(r_c / ideal - 1),
             compressible_vs_prediction=float(r_c / r_pred - 1))
    r["metrics"] = {f"level_rate_incompressible_rel_err_{system}": r["incompressible_rel_err"],
                    f"level_rate_compressible_vs_qA_{system}": r["compressible_vs_ideal"],
                    f"level_rate_compressible_vs_prediction_{system}": r["compressible_vs_prediction"]}
    return r
