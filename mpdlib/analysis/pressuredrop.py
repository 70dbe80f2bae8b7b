"""Pressure drop of the simplified model against the high-fidelity well (assignment items 4, 5).

The simplified model (eqs 3.3–3.4 for AGR with seawater above the mud, 3.6–3.7 for
ORS with air) is set up in two ways and compared with the steady high-fidelity
well of :mod:`mpdlib.plant.wellsim` at the same riser level and flow:

* **from the mud log**: ``rho_a`` the pit density, ``F_a`` the thesis's value;
* **fitted**: ``rho_a`` the depth-averaged density of the well's column at rest
  (``rho_a_hyd``, which makes eq. 3.4/3.7 exact at zero flow), the same ``F_a``.

:func:`high_fidelity_steady` also splits the hydrostatic error of the mud-log set-up
into the compression of the mud and its thermal expansion, integrated over the mud
column. :func:`pressure_drop_curves` sweeps the flow, :func:`flow_table` and
:func:`summary` give the chapter's tables and metrics, :func:`profile_comparison`
the pressures along depth. Pressures in Pa inside; the curves are in bar and l/min,
as their keys say.
"""

from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.model.friction import Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import THESIS_INITIAL_ESTIMATE, WellParams
from mpdlib.plant.wellsim import WellSimulator
from mpdlib.plant.wellsim.config import check_system
from mpdlib.analysis.wellchapter import BothSystems, well_fields
from mpdlib.studies.schema import Schema, param
from mpdlib.wells import derive
from mpdlib.validate import check_real

CURVE_KEYS = ("q", "bhp_hifi", "bhp_pit", "bhp_fit", "pout_hifi", "pout_pit", "pout_fit", "comp", "temp", "fric_hifi")
"""Columns of a :func:`pressure_drop_curves` result: flow (l/min); BHP and p_out of the
high-fidelity well, the mud-log and the fitted set-up; the compression and temperature
parts of the hydrostatic pressure at the bit; the high-fidelity friction (all bar)."""


def high_fidelity_steady(system, h, q_lpm, n_cells=100, spec=None):
    """Steady state of the high-fidelity well at level ``h`` (m) and flow ``q_lpm`` (l/min).

    Returns
    -------
    dict
        ``out`` (simulator outputs), ``prof`` (pressure profile), ``rho_pit``;
        ``comp_bar`` = ``g int rho_ref (p - p_ref)/beta dz`` and ``temp_bar`` =
        ``-g int rho_ref alpha_T (T - T_ref) dz`` over the mud column from the riser
        surface to the bit (trapezoidal rule on the profile): what compression and
        thermal expansion add to the hydrostatic pressure of the pit density at the
        bit (the linearised density of REFERENCE §2); ``z_mud``, ``p_mud``, that column.
    """
    system = check_system(system)
    check_real("q_lpm", q_lpm, lo=0.0, unit="l/min")
    sim = WellSimulator(system, h0=h, n_cells=n_cells, **_well_kw(spec, system))
    q = units.lpm_to_m3s(q_lpm)
    out = sim.steady_state(q, q, 0.0, h=h)
    prof = sim.pressure_profile()
    mud, T, g = sim.mud, sim.config.temperature, sim.config.g
    z, p = prof["z_annulus"], prof["p_annulus"]
    keep = z >= sim.h_r - h - 1e-9                     # the mud column, below its surface
    order = np.argsort(z[keep])
    zm, pm = z[keep][order], p[keep][order]
    Tm = T(zm)
    comp = g * np.trapezoid(mud.rho_ref * (pm - mud.p_ref) / mud.beta, zm)
    temp = -g * np.trapezoid(mud.rho_ref * mud.alpha * (Tm - mud.T_ref), zm)
    return {"out": out, "prof": prof, "rho_pit": sim.rho_pit, "comp_bar": units.pa_to_bar(comp),
            "temp_bar": units.pa_to_bar(temp), "z_mud": zm, "p_mud": pm}


def _well_kw(spec, system):
    """The simulator's mud and configuration of ``spec`` (nothing: the thesis's defaults)."""
    return {} if spec is None else spec.wellsim_kwargs(system)


def simplified_pressures(system, rho_a, F_a, h, q_lpm, well=None):
    """``(p_out, BHP)`` (Pa) of eqs 3.3/3.4 (AGR) or 3.6/3.7 (ORS) with linear friction ``F_a q``."""
    m = SimplifiedModel(system, WellParams() if well is None else well, Linear())
    x = np.array([h, rho_a, F_a])
    return m.p_out(x), m.bhp(x, units.lpm_to_m3s(q_lpm))


def pressure_drop_curves(system, h, flows_lpm, n_cells=100, F_a=None, well=None, spec=None):
    """BHP and p_out of the well and of both simplified set-ups at the steady flows ``flows_lpm``.

    Parameters
    ----------
    system : {"agr", "ors"}
    h : float
        Riser mud level (m above the pump).
    flows_lpm : sequence of float
        Steady main-pump flows (l/min).
    n_cells : int
        Control volumes of the high-fidelity well.
    F_a : float, optional
        Linear friction factor (Pa s/m^3) of both set-ups; default the thesis's
        initial estimate (tables 6.2, 6.3).
    well : WellParams, optional
        The simplified model's constants (default: ``spec``'s, or table 6.1).
    spec : mpdlib.wells.WellSpec, optional
        The well (default the thesis's); its initial estimate gives the default ``F_a``.

    Returns
    -------
    dict
        One array per :data:`CURVE_KEYS`, and ``rho_pit``, ``rho_fit`` (kg/m^3),
        ``F_a``, ``h``, ``system``.
    """
    system = check_system(system)
    if len(flows_lpm) == 0:
        raise ValueError("flows_lpm = []: give at least one flow (l/min)")
    well = (WellParams() if spec is None else spec.design()) if well is None else well
    if F_a is None:
        F_a = THESIS_INITIAL_ESTIMATE[system].F_a if spec is None else \
            derive.initial_estimate(spec, system, h=h).F_a
    F_a = check_real("F_a", F_a, lo=0.0, unit="Pa s/m^3")
    base = high_fidelity_steady(system, h, 0.0, n_cells, spec)
    rho_fit = base["out"]["rho_a_hyd"]      # the density that makes eq. 3.4/3.7 exact at rest
    c = {k: [] for k in CURVE_KEYS}
    bar = units.pa_to_bar
    for q in flows_lpm:
        r = high_fidelity_steady(system, h, q, n_cells, spec)
        po_pit, bh_pit = simplified_pressures(system, r["rho_pit"], F_a, h, q, well)
        po_fit, bh_fit = simplified_pressures(system, rho_fit, F_a, h, q, well)
        c["q"].append(q)
        c["bhp_hifi"].append(bar(r["out"]["bhp"]))
        c["pout_hifi"].append(bar(r["out"]["p_out"]))
        c["bhp_pit"].append(bar(bh_pit))
        c["pout_pit"].append(bar(po_pit))
        c["bhp_fit"].append(bar(bh_fit))
        c["pout_fit"].append(bar(po_fit))
        c["comp"].append(r["comp_bar"])
        c["temp"].append(r["temp_bar"])
        c["fric_hifi"].append(bar(r["out"]["bhp"]) - bar(base["out"]["bhp"]))
    curves = {k: np.array(v) for k, v in c.items()}
    curves.update(rho_pit=base["rho_pit"], rho_fit=rho_fit, F_a=F_a, h=h, system=system)
    return curves


def _nearest(cv, q_lpm):
    return int(np.argmin(abs(cv["q"] - q_lpm)))


def flow_table(cv):
    """Rows of the chapter's table per flow: q, high-fidelity BHP, the three differences, friction (bar).

    Each row: ``[q_lpm, BHP hifi, BHP mud log − hifi, BHP fitted − hifi, p_out mud log − hifi,
    friction hifi, F_a q − friction hifi]``.
    """
    fric_lin = units.pa_to_bar(cv["F_a"] * units.lpm_to_m3s(cv["q"]))
    return [[q, cv["bhp_hifi"][k], cv["bhp_pit"][k] - cv["bhp_hifi"][k], cv["bhp_fit"][k] - cv["bhp_hifi"][k],
             cv["pout_pit"][k] - cv["pout_hifi"][k], cv["fric_hifi"][k], fric_lin[k] - cv["fric_hifi"][k]]
            for k, q in enumerate(cv["q"])]


def summary(cv, q_lpm):
    """The differences at the sampled flow nearest ``q_lpm``, and over all flows (bar).

    Returns
    -------
    dict
        The chapter's metrics: ``q_lpm``, ``dbhp_mudlog_bar``, ``dbhp_fitted_bar``,
        ``dpout_mudlog_bar``, ``compressibility_bar``, ``temperature_bar``,
        ``friction_shape_bar`` (F_a q minus the well's friction), ``max_abs_dbhp_fitted_bar``
        and the same at or above 80 l/min (NaN without such flows), ``rho_pit``, ``rho_fitted``.
    """
    i = _nearest(cv, q_lpm)
    fric_lin = units.pa_to_bar(cv["F_a"] * units.lpm_to_m3s(cv["q"]))
    d_fit = cv["bhp_fit"] - cv["bhp_hifi"]
    above = cv["q"] >= 80
    return {
        "q_lpm": float(cv["q"][i]), "dbhp_mudlog_bar": float(cv["bhp_pit"][i] - cv["bhp_hifi"][i]),
        "dbhp_fitted_bar": float(cv["bhp_fit"][i] - cv["bhp_hifi"][i]),
        "dpout_mudlog_bar": float(cv["pout_pit"][i] - cv["pout_hifi"][i]),
        "compressibility_bar": float(cv["comp"][i]), "temperature_bar": float(cv["temp"][i]),
        "friction_shape_bar": float(fric_lin[i] - cv["fric_hifi"][i]),
        "max_abs_dbhp_fitted_bar": float(np.max(np.abs(d_fit))),
        "max_abs_dbhp_fitted_above_80_bar": float(np.max(np.abs(d_fit[above]))) if above.any() else float("nan"),
        "rho_pit": float(cv["rho_pit"]), "rho_fitted": float(cv["rho_fit"]),
    }


def decomposition(s):
    """Split of the mud-log BHP error of a :func:`summary` (bar).

    Returns ``[total, compressibility, temperature, friction shape, rest]`` with the
    hydrostatic parts as the simplified model sees them (minus what the well adds)
    and the rest (grid, riser) what the three do not explain.
    """
    return [s["dbhp_mudlog_bar"], -s["compressibility_bar"], -s["temperature_bar"], s["friction_shape_bar"],
            s["dbhp_mudlog_bar"] - (-s["compressibility_bar"] - s["temperature_bar"] + s["friction_shape_bar"])]


def side_numbers(cv, s, q_lpm, well=None):
    """Derived numbers the chapter quotes, from the curves ``cv`` and their :func:`summary` ``s`` at ``q_lpm``.

    Returns
    -------
    dict
        ``net_hydrostatic_bar`` (compression plus temperature), ``net_over_friction``
        (its size against the well's friction at the same flow), ``dpout_fitted_rest_bar``
        (p_out of the fitted set-up minus the well's at the first flow), and
        ``bhp_per_metre_bar``: how much BHP moves per metre of riser level,
        ``(rho_a - rho_w) g`` with seawater above the mud (AGR) and ``rho_a g`` with air (ORS),
        with the fitted density.
    """
    well = WellParams() if well is None else well
    net = s["compressibility_bar"] + s["temperature_bar"]
    rho_above = well.rho_w if cv["system"] == "agr" else 0.0
    return {"net_hydrostatic_bar": net,
            "net_over_friction": abs(net) / abs(cv["fric_hifi"][_nearest(cv, q_lpm)]),
            "dpout_fitted_rest_bar": cv["pout_fit"][0] - cv["pout_hifi"][0],
            "bhp_per_metre_bar": units.pa_to_bar((s["rho_fitted"] - rho_above) * well.g)}


def simplified_profile(system, rho_a, F_a, h, q_lpm, well=None):
    """Pressure along depth of the simplified model (Pa): the column above the mud, the mud, friction.

    The simplified model gives only its two ends; the friction ``F_a q`` is spread
    evenly over the well annulus, from the pump (zero) to the bit. Returns ``(z, p)``
    on 400 depths plus the mud surface and the pump depth.
    """
    well = WellParams() if well is None else well
    z = np.unique(np.r_[np.linspace(0, well.d, 400), well.h_r - h, well.h_r])  # kinks on the grid
    model = SimplifiedModel(system, well, Linear())
    return z, model.profile(np.array([h, rho_a, F_a]), units.lpm_to_m3s(q_lpm), z)


def profile_comparison(system, cv, q_lpm, n_cells=100, well=None, spec=None):
    """The well's profile at ``q_lpm`` against the mud-log simplified profile of the curves ``cv``.

    Returns
    -------
    dict
        ``profile`` (the well's pressure profile), ``z_simplified``, ``p_simplified``,
        ``difference`` (simplified minus well along the annulus and riser, Pa, at the
        well's depths), ``pump_depth`` and ``surface_depth`` (the riser mud surface), m.
    """
    well = WellParams() if well is None else well
    pr = high_fidelity_steady(system, cv["h"], q_lpm, n_cells, spec)["prof"]
    z, p_s = simplified_profile(system, cv["rho_pit"], cv["F_a"], cv["h"], q_lpm, well)
    return {"profile": pr, "z_simplified": z, "p_simplified": p_s,
            "difference": np.interp(pr["z_annulus"], z, p_s) - pr["p_annulus"],
            "pump_depth": well.h_r, "surface_depth": well.h_r - cv["h"]}


_WELL = well_fields()


@dataclass(frozen=True)
class PressureDropChapter(BothSystems, Schema):
    """Parameters of the ``pressure-drop`` chapter."""

    KIND = "pressure-drop"

    flows_lpm: list = param([0.0, 100.0, 250.0, 500.0, 750.0, 1000.0, 1250.0, 1500.0, 1750.0, 2000.0],
                            "steady main-pump flows compared", "l/min", lo=0.0, kind="floats")
    profile_flow_lpm: float = param(1000.0, "flow of the along-depth comparison", "l/min", lo=0.0)
    n_cells: int = param(100, "control volumes of the high-fidelity well", lo=4, hi=5000)
    well: str = _WELL[0]
    well_overrides: dict = _WELL[1]
    h_agr_m: float = _WELL[2]
    h_ors_m: float = _WELL[3]
