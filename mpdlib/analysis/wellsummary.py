"""What the high-fidelity well is: its parameters, its calibration and its steady pressures.

The descriptive half of the ``well-model`` chapter (its verification is in
:mod:`mpdlib.analysis.verification`), as plain data:

* :func:`well_parameters` -- geometry, flow sections, muds, pumps, grid and constants;
* :func:`steady_profiles` -- pressure along depth at rest and at a flow, and the split
  of the in-situ density into compression and thermal expansion;
* :func:`circulation_pressures` -- what circulation adds: annulus and string friction,
  the bit nozzles, the standpipe pressure;
* :func:`calibration_summary`, :func:`calibration_row` -- the calibrated muds against the thesis's targets.

SI unless a key names an edge unit (``_bar``, ``_lpm``).
"""

from dataclasses import dataclass, fields

from mpdlib.plant.wellsim import WellSimConfig, WellSimulator
from mpdlib.plant.wellsim.calibration import BHP_TARGET, FA_TARGET, Q_REF, calibration_report
from mpdlib.plant.wellsim.stringend import DSV_Q_REF
from mpdlib.plant.wellsim.config import SYSTEMS, THESIS_LEVEL, check_system
from mpdlib.units import lpm_to_m3s, m3s_to_lpm, pa_to_bar
from mpdlib.validate import check_real
from mpdlib.studies.schema import Schema, param

GEOMETRY_TEXT = {
    "pump_depth": "extraction pump depth h_r (thesis)", "total_depth": "well depth d (thesis)",
    "riser_area": "riser annulus area A (thesis)", "casing_id": "casing inner diameter",
    "casing_shoe_depth": "casing shoe depth", "hole_diameter": "open-hole diameter",
    "pipe_od": "drill-pipe outer diameter", "pipe_id": "drill-pipe inner diameter",
    "bha_length": "bottom-hole assembly length", "bha_od": "BHA outer diameter", "bha_id": "BHA inner diameter",
    "nozzle_area": "total nozzle area A_n", "nozzle_cd": "nozzle discharge coefficient C_d"}
"""What each :class:`~mpdlib.plant.wellsim.WellGeometry` field is (and whether the thesis gives it)."""

GEOMETRY_UNITS = {"nozzle_cd": "–", "riser_area": "m²", "nozzle_area": "m²"}
"""Units of the geometry fields that are not lengths in m."""


def well_parameters(n_cells=100, config=None):
    """Every parameter of the simulated well, for both systems.

    Returns
    -------
    dict
        ``geometry``: rows ``(description, field, value, unit)``; ``sections``: rows
        ``(section, z_top, z_bottom, area, D_h)`` of the string, the annulus and the
        riser at the AGR thesis level (``D_h`` None); ``pumps``: rows ``(pump, q_max_lpm,
        rate limit in l/min per min or None)``; ``muds`` and ``info``: per system, the
        :class:`~mpdlib.plant.wellsim.Mud` and :meth:`~mpdlib.plant.wellsim.WellSimulator.info`
        at the thesis level on ``n_cells`` volumes; ``config``; and ``values``: the
        scalars the chapter quotes (grid of the AGR well, temperatures, constants).
    """
    cfg = WellSimConfig() if config is None else config
    geo, temp = cfg.geometry, cfg.temperature
    sims = {s: WellSimulator(s, config=cfg, n_cells=n_cells) for s in SYSTEMS}
    muds = {s: sims[s].mud for s in SYSTEMS}
    info = {s: sims[s].info() for s in SYSTEMS}
    geometry = [(GEOMETRY_TEXT.get(f.name, f.name), f.name, getattr(geo, f.name), GEOMETRY_UNITS.get(f.name, "m"))
                for f in fields(geo)]
    sections = [("drill string", z1, z2, A, Dh) for z1, z2, A, Dh in geo.string_sections()]
    sections += [("annulus", z1, z2, A, Dh) for z1, z2, A, Dh in geo.annulus_sections()]
    sections += [("riser (static column)", geo.pump_depth - THESIS_LEVEL["agr"], geo.pump_depth, geo.riser_area, None)]
    pumps = [(name, m3s_to_lpm(p.q_max), m3s_to_lpm(p.rate_max) * 60.0 if p.rate_max else None)
             for name, p in (("main pump", cfg.main_pump), ("extraction pump", cfg.extraction_pump),
                             ("fill pump (ORS)", cfg.fill_pump))]
    i0 = info["agr"]
    values = dict(n_cells=n_cells, total_depth=geo.total_depth, level_agr=THESIS_LEVEL["agr"],
                  level_ors=THESIS_LEVEL["ors"], p_ref_bar=pa_to_bar(muds["agr"].p_ref), T_ref=muds["agr"].T_ref,
                  t_surface=temp.t_surface, t_seabed=temp.t_seabed, seabed_depth=temp.seabed_depth,
                  gradient=temp.gradient, T_bit=i0["T_bit"], q_max_lpm=m3s_to_lpm(cfg.main_pump.q_max),
                  n_string=i0["n_string"], dz_string=i0["dz_string"], n_annulus=i0["n_annulus"],
                  dz_annulus=i0["dz_annulus"], volume_string=i0["volume_string"],
                  volume_annulus=i0["volume_annulus"], volume_riser=i0["volume_riser"],
                  wave_transit_agr=i0["wave_transit_time"], wave_transit_ors=info["ors"]["wave_transit_time"],
                  q_eps_lpm=m3s_to_lpm(cfg.q_eps), p0_bar=pa_to_bar(cfg.p0), rho_w=cfg.rho_w, g=cfg.g,
                  substeps=cfg.substeps, crack_agr=pa_to_bar(info["agr"]["dsv_crack"] or 0.0),
                  crack_ors=pa_to_bar(info["ors"]["dsv_crack"] or 0.0))
    return {"geometry": geometry, "sections": sections, "pumps": pumps, "muds": muds, "info": info,
            "config": cfg, "values": values}


def steady_profiles(system, n_cells, q, h=None):
    """Pressure profiles at rest and at the steady flow ``q`` (m^3/s), at level ``h``.

    Parameters
    ----------
    system : {"agr", "ors"}
    n_cells : int
    q : float
        Main- and extraction-pump rate of the steady flow (m^3/s).
    h : float, optional
        Riser level (m above the pump); default the thesis level.

    Returns
    -------
    dict
        ``static``, ``steady``: the simulator outputs at rest and at ``q``;
        ``profile_rest``, ``profile``: :meth:`~mpdlib.plant.wellsim.WellSimulator.pressure_profile`
        of each; for the annulus cells at ``q``, from the bit up: ``z``, ``p`` (Pa),
        ``T`` (deg C), and the departure of the density from the pit density split into
        ``compression_pct`` = 100 (p - p_ref)/beta and ``thermal_pct`` = -100 alpha_T (T - T_ref);
        ``mud``.
    """
    system = check_system(system)
    check_real("q", q, lo=0.0, unit="m^3/s")
    h = THESIS_LEVEL[system] if h is None else h
    sim = WellSimulator(system, n_cells=n_cells)
    static = sim.steady_state(0.0, 0.0, 0.0, h=h)
    profile_rest = sim.pressure_profile()
    steady = sim.steady_state(q, q, 0.0, h=h)
    profile = sim.pressure_profile()
    ns, m = sim.grid.n_string, sim.mud
    z, p, T = sim.grid.z_cell[ns:], sim.p[ns:].copy(), sim.hyd.T_cell[ns:].copy()
    dsv = sim.hyd.crack + sim.config.string.dsv_open_loss * (q / DSV_Q_REF) ** 2 if sim.hyd.dsv else 0.0
    return {"static": static, "steady": steady, "profile_rest": profile_rest, "profile": profile,
            "dsv_loss": dsv, "dsv_crack": sim.hyd.crack if sim.hyd.dsv else 0.0, "z": z, "p": p, "T": T, "compression_pct": (p - m.p_ref) / m.beta * 100,
            "thermal_pct": -m.alpha * (T - m.T_ref) * 100, "mud": m, "system": system, "h": h}


def temperature_thinning(system, n_cells, q, k_temp, tau_y_temp):
    """Annulus friction at ``q`` (m^3/s) and the yield capacity at rest, with the rheology thinning with
    temperature (``Mud.rheology``) and without, at the thesis level.

    Returns
    -------
    dict
        ``friction_bar``, ``friction_thin_bar``, ``held_bar``, ``held_thin_bar`` (BHP rise at ``q`` and at
        0.001 l/min) and ``T_bit`` (deg C).
    """
    sim = WellSimulator(system, n_cells=n_cells)
    thin = WellSimulator(system, n_cells=n_cells, mud=sim.mud.with_(k_temp=k_temp, tau_y_temp=tau_y_temp))
    qs = [0.0, lpm_to_m3s(1e-3), q]
    f0, f1 = (pa_to_bar(s.friction_curve(qs)["friction"]) for s in (sim, thin))
    return {"friction_bar": f0[2], "friction_thin_bar": f1[2], "held_bar": f0[1], "held_thin_bar": f1[1],
            "T_bit": sim.info()["T_bit"], "k_temp": k_temp, "tau_y_temp": tau_y_temp}


def circulation_pressures(profiles):
    """What the flow of :func:`steady_profiles` adds to the pressures at rest (bar).

    Returns
    -------
    dict
        ``standpipe_bar`` and ``standpipe_rest_bar`` (string top with flow and at rest),
        ``bit_inside_bar`` (inside the string above the nozzles), ``bhp_bar``,
        ``annulus_friction_bar`` (BHP with flow minus at rest), ``nozzle_bar`` (bit
        nozzles), ``dsv_bar`` (the open drill-string valve: cracking pressure and open-flow
        loss) and ``string_friction_bar``: the rise of the standpipe pressure minus
        the nozzle and valve losses and the annulus friction, plus what the valve held at rest.
    """
    p1, p0 = profiles["profile"], profiles["profile_rest"]
    r = dict(standpipe_bar=pa_to_bar(p1["p_string"][0]), bit_inside_bar=pa_to_bar(p1["p_string"][-1]),
             bhp_bar=pa_to_bar(p1["p_annulus"][0]), standpipe_rest_bar=pa_to_bar(p0["p_string"][0]),
             annulus_friction_bar=pa_to_bar(p1["p_annulus"][0] - p0["p_annulus"][0]))
    r["dsv_bar"] = pa_to_bar(profiles["dsv_loss"])
    r["nozzle_bar"] = r["bit_inside_bar"] - r["bhp_bar"] - r["dsv_bar"]
    r["string_friction_bar"] = ((r["standpipe_bar"] - r["standpipe_rest_bar"]) - r["nozzle_bar"] - r["dsv_bar"]
                                - r["annulus_friction_bar"] + pa_to_bar(profiles["dsv_crack"]))
    return r


CALIBRATION_COLUMNS = ("h", "bhp_target_bar", "bhp_ref_bar", "F_a_target", "F_a", "friction_target_bar",
                       "friction_ref_bar", "bhp_static_bar", "p_out_bar", "p_standpipe_ref_bar", "rho_a")
"""Columns of :func:`calibration_row`: level, BHP target and result, F_a target and result, friction
target and result at the reference flow, BHP at rest, p_out, standpipe pressure, mean annulus density."""


def calibration_row(summary):
    """The values of a :func:`calibration_summary` in the order of :data:`CALIBRATION_COLUMNS`
    (targets, and the report on the calibration grid)."""
    return [summary[k] if k in summary else summary["report"][k] for k in CALIBRATION_COLUMNS]


def calibration_summary(system, n_cells=100):
    """The calibrated mud of ``system`` against the thesis's targets.

    :func:`~mpdlib.plant.wellsim.calibration.calibration_report` on the calibration
    grid (200 volumes) and on ``n_cells`` volumes.

    Returns
    -------
    dict
        ``report`` and ``report_grid`` (the two reports), the targets
        ``bhp_target_bar``, ``F_a_target`` (Pa s/m^3), ``friction_target_bar`` (F_a
        target times the reference flow) and ``q_ref_lpm``, and ``metrics``.
    """
    system = check_system(system)
    cal, cal_n = calibration_report(system), calibration_report(system, n_cells=n_cells)
    return {"report": cal, "report_grid": cal_n, "bhp_target_bar": pa_to_bar(BHP_TARGET),
            "F_a_target": FA_TARGET[system], "friction_target_bar": pa_to_bar(FA_TARGET[system] * Q_REF),
            "q_ref_lpm": m3s_to_lpm(Q_REF),
            "metrics": {f"calibration_bhp_{system}_bar": float(cal["bhp_ref_bar"]),
                        f"calibration_F_a_{system}": float(cal["F_a"]),
                        f"calibration_friction_{system}_bar": float(cal["friction_ref_bar"])}}


@dataclass(frozen=True)
class WellModelChapter(Schema):
    """Parameters of the ``well-model`` chapter (the verification of the high-fidelity well)."""

    KIND = "well-model"

    n_cells: int = param(100, "control volumes along string and annulus together", lo=4, hi=5000)
    t_end_s: float = param(3000.0, "length of the transient checks (mass, grid, pump stop, speed)", "s",
                           lo=200.0, hi=1e5)
    q_ref_lpm: float = param(1000.0, "main-pump flow of the calibration and of the pressure profiles", "l/min",
                             lo=0.0, lo_open=True)
    dq_level_lpm: float = param(200.0, "flow imbalance of the level-rate check", "l/min", lo=0.0, lo_open=True)
    h_low_m: float = param(1000.0, "riser level of the U-tube case of the pump stop (no drill-string valve)", "m",
                           lo=0.0, hi=2150.0, lo_open=True, hi_open=True)
