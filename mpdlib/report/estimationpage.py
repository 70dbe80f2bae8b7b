"""The text of an estimation chapter's page, from its parameters and results.

Every number in these sentences and tables comes from the run (or from
:mod:`mpdlib.analysis.comparisons`); the functions only word them. Each returns
Markdown.
"""

import numpy as np

from mpdlib import units
from mpdlib.analysis.claims import LOW_FLOW_LARGE
from mpdlib.analysis.comparisons import VARIANT_LABELS, own_filter
from mpdlib.analysis.metrics import maxabs, rmse
from mpdlib.params import WellParams
from mpdlib.report.tables import markdown_table
from mpdlib.studies.tuning import resolve as resolve_tuning


def _f3(a, b, none="— (no step in that band)"):
    """``a / b`` with three decimals, or ``none`` where there is no value (the run never entered that band)."""
    if a is None or b is None or not (np.isfinite(a) and np.isfinite(b)):
        return none
    return f"{a:.3f} / {b:.3f}"


def _f2(v):
    """Two decimals, or "—" where there is no value (no step in that band)."""
    return "—" if v is None or not np.isfinite(v) else f"{v:.2f}"


COVERAGE_OK = 0.90
"""The BHP ±2σ coverage below which a page calls the filter's band over-confident (consistent: 0.954)."""


def coverage_verdict(p, m):
    """Can the operator trust the filter's ±2σ band on this run? One sentence from the coverages."""
    c = m["bhp_coverage_2sigma"]
    where = "against the high-fidelity well" if p["plant"] == "wellsim" else "against its own design model"
    ok = c >= COVERAGE_OK
    return (f"**Can the BHP band be trusted?** {'Yes' if ok else 'No'}: {where}, the true BHP lies inside the filter's "
            f"own ±2σ band {100 * c:.0f} % of the time after 300 s (a consistent filter: 95 %; over-confident below "
            f"{100 * COVERAGE_OK:.0f} %); for h it is {100 * m['h_coverage_2sigma']:.0f} %, for ρ_a "
            f"{100 * m['rho_coverage_2sigma']:.0f} %.")


KICK_VOLUME_M3 = 1.0
"""The kick-detection guideline the level is judged against: an influx of 1 m³ (SPE-170756)."""
WINDOW_BAR = 2.5
"""The MPD pressure window the density is judged against: ±2.5 bar."""


def states_usable(p, tab, m, riser_area_m2, tvd_m):
    """Are h and ρ_a usable as state estimates? Judged by their error and their coverage together (thesis 7.1).

    The level is usable where its RMS error (after 300 s) is below the level change of a 1 m³ influx in the
    riser (``1 m³ / A``) *and* its ±2σ holds the truth at least 90 % of the time; the density where its RMS error
    times ``g`` times the bit depth is below the ±2.5 bar window and its coverage holds.
    """
    after = tab["t_s"] >= min(300.0, tab["t_s"][-1])
    eh = rmse((tab["h_est_m"] - tab["h_true_m"])[after])
    er = rmse((tab["rho_est_kgm3"] - tab["rho_true_kgm3"])[after])
    dh = KICK_VOLUME_M3 / riser_area_m2
    dp = units.pa_to_bar(er * WellParams().g * tvd_m)
    h_ok = eh < dh and m["h_coverage_2sigma"] >= COVERAGE_OK
    r_ok = dp < WINDOW_BAR and m["rho_coverage_2sigma"] >= COVERAGE_OK
    yes = lambda ok: "**yes**" if ok else "**no**"  # noqa: E731
    return (f"**Are h and ρ_a usable as state estimates?** The level: {yes(h_ok)}; its RMS error after 300 s is "
            f"{eh:.2f} m against the {dh:.2f} m that a {KICK_VOLUME_M3:g} m³ influx raises the riser level, and its "
            f"±2σ holds the truth {100 * m['h_coverage_2sigma']:.0f} % of the time. The density: {yes(r_ok)}; its RMS "
            f"error is {er:.2f} kg/m³, {dp:.2f} bar of hydrostatic pressure at the bit against the ±{WINDOW_BAR:g} bar "
            f"window, with a coverage of {100 * m['rho_coverage_2sigma']:.0f} %.")


def noise_text(m):
    """Where the model-error state's noise of this run comes from, and its values (empty without one)."""
    n = m.get("tuning_noise")
    if not n:
        return ""
    parts = [f"random walk {n['rw_bar']:.3g} bar/√s"]
    if n.get("kappa_bar"):
        parts.append(f"{n['kappa_bar']:.3g} bar per √(1000 l/min) of flow change")
    if n.get("rw_low_bar"):
        parts.append(f"{n['rw_low_bar']:.3g} bar/√s more below 400 l/min")
    if n.get("sigma_bar"):
        parts.append(f"a flow-correlated part of {n['sigma_bar']:.3g} bar over {n['qcorr_lpm']:.3g} l/min")
    return f"The model-error state's noise ({n['source']}): " + ", ".join(parts) + "."


def tuning_text(extra, p=None):
    """The table of the ``tuning`` comparison and one sentence on it; with the study ``p``, its own filter marked."""
    comp = extra.get("tuning_comparison") or {}
    if not comp:
        return ""
    mine = None if p is None else own_filter(p)
    rows = [[f"**{label}** (this chapter's)" if label == mine else label, _f2(v["bhp_rmse_high_flow_bar"]), _f2(v["bhp_rmse_low_flow_bar"]), _f2(v["bhp_coverage_2sigma"]),
             _f2(v["h_coverage_2sigma"]), _f2(v["rho_coverage_2sigma"]), _f2(v["nis_bhp_mean"])]
            for label, v in comp.items()]
    table = markdown_table(["filter", "BHP RMSE, q_in ≥ 400 [bar]", "BHP RMSE, q_in < 400 [bar]", "BHP in ±2σ",
                            "h in ±2σ", "ρ_a in ±2σ", "BHP NIS (consistent: 1)"], rows)
    th = comp.get("thesis's filter")
    lead = ""
    if th is not None:
        lead = (f"The thesis's filter on this run holds the true BHP inside its ±2σ "
                f"{100 * th['bhp_coverage_2sigma']:.0f} % of the time; the filters with a model-error state, whose "
                f"noise is identified from training runs on the rig's own data (`mpdlib.studies.tuning`), are these:\n\n")
    return "**Which tuning tells the truth on this run?** " + lead + table


def what_we_ran(p, run_s):
    """The "What we ran" paragraph: plant, sensors, flows, estimator and telemetry of the study ``p`` (a dict)."""
    friction, fit = p["friction"], p["friction_init"] == "fit"
    fr = {"linear": "F_a·q_in (section 5.1)"}.get(friction, f"`{friction}`")
    if p["fric_std_rel"] == 0:
        fr += " held fixed at " + ("the friction chapter's fit" if fit else "its initial value")
    elif fit:
        fr += ", started from the friction chapter's fit"
    if p["estimator_kind"] == "switched":
        est = (f"a bank of linear-friction EKFs switched at q_in = {', '.join(f'{e:g}' for e in p['switch_edges_lpm'])}"
               f" l/min (`mpdlib.estimation.switched` states the switching and hand-over rule)")
    else:
        est = "one augmented EKF" + (
            " on the compressible design model of `mpdlib.model.compressible` (density ρ(p, T) with the mud's bulk "
            "modulus and thermal expansion in closed-form columns, and a first-order lag between q_in and the bit "
            "flow, whose state q_bit the friction and the level see)" if p["design_model"] == "compressible" else "")
    delayed = p["bhp_delay_s"] > 0 or p["bhp_interval_s"] > 1.0
    bhp = ("continuously, every second" if not delayed else
           f"every {p['bhp_interval_s']:g} s and {p['bhp_delay_s']:g} s late, fused in mode `{p['fusion']}`"
           + (" (exactly, by rolling back to each sample's time stamp)" if p["fusion"] == "rollback" else ""))
    if p["bhp_min_flow_lpm"] > 0:
        bhp += f", and not at all while q_in is below {p['bhp_min_flow_lpm']:g} l/min"
    for name, w in (("p_out", p["pout_outages_s"]), ("BHP", p["bhp_outages_s"])):
        if w:
            bhp += f"; {name} is absent in " + ", ".join(f"{a:g}–{b:g} s" for a, b in w)
    plant = (f"the high-fidelity well of {{doc}}`well-model` ({p['wellsim_cells']} volumes), whose physics differ "
             f"from the filter's: compressible Herschel–Bulkley mud, geothermal temperature, transients"
             if p["plant"] == "wellsim" else
             f"the {p['system'].upper()} design model (eqs 3.2–3.4 / 3.5–3.7) with our reconstructed truth and a flow "
             f"disturbance of 5 l/min on the level")
    est += {"thesis": ", tuned as the thesis's (no model-error state)",
            "bias": ", with a BHP model-error state whose random walk was identified by covariance matching "
                    "(`mpdlib.studies.tuning`)",
            "flow_bias": ", with a BHP model-error state whose noise grows with the flow change and at low flow, "
                         "identified by maximum likelihood from training runs on the rig's own data "
                         "(`mpdlib.studies.tuning`)"}[resolve_tuning(p)]
    return (f"The plant is {plant}. The sensors add Gaussian noise (σ = {p['sigma_pout_bar']:g} bar on p_out, "
            f"{p['sigma_bhp_bar']:g} bar on BHP). The flows are the reconstructed `{p['flow_profile']}` profile "
            f"×{p['flow_scale']:g} (the thesis's figures are not in its text; see `mpdlib.studies.profiles`). The "
            f"estimator is {est}, with friction {fr}, p_out every second and BHP {bhp}. The run of "
            f"{p['t_end_s']:g} s took {run_s:.2f} s.")


def results_table(m):
    """The "What came out" table of a run's metrics ``m``."""
    fq_true = m["fqref_true_final_bar"]
    rows = [
        ["BHP error, whole run: RMSE / max [bar]", _f3(m["bhp_rmse_bar"], m["bhp_max_bar"])],
        ["BHP error at steady flow: RMSE / max [bar]", _f3(m["bhp_rmse_steady_bar"], m["bhp_max_steady_bar"])],
        ["BHP error at q_in ≥ 400 l/min (after 300 s): RMSE / max [bar]",
         _f3(m["bhp_rmse_high_flow_bar"], m["bhp_max_high_flow_bar"])],
        ["BHP error at q_in < 400 l/min (after 300 s): RMSE / max [bar]",
         _f3(m["bhp_rmse_low_flow_bar"], m["bhp_max_low_flow_bar"])],
        ["BHP error at q_in < 80 l/min (after 300 s): RMSE / max [bar]",
         _f3(m["bhp_rmse_below_80lpm_bar"], m["bhp_max_below_80lpm_bar"])],
        ["time for the BHP error to stay within ±1 bar [s]", f"{m['t_bhp_below_1bar_s']:g}"],
        ["final error of h [m]", f"{m['h_err_final_m']:.3f}"],
        ["final error of ρ_a [kg/m³]", f"{m['rho_err_final_kgm3']:.3f}"],
        ["friction at 1000 l/min: estimate ± σ / truth [bar]",
         f"{m['fqref_est_final_bar']:.3f} ± {m['fqref_std_final_bar']:.3f} / "
         + (f"{fq_true:.3f}" if np.isfinite(fq_true or np.nan) else "—")],
        ["BHP samples received / rollbacks", f"{m['n_bhp_arrivals']} / {m['n_rollbacks']}"],
        ["time inside the filter's ±2σ (after 300 s): BHP / h / ρ_a (consistent: 0.954)",
         f"{m['bhp_coverage_2sigma']:.2f} / {m['h_coverage_2sigma']:.2f} / {m['rho_coverage_2sigma']:.2f}"],
        ["BHP inside ±2σ at q_in ≥ 400 / < 400 l/min", f"{_f2(m['bhp_coverage_2sigma_high_flow'])} / "
                                                         f"{_f2(m['bhp_coverage_2sigma_low_flow'])}"],
        ["mean NEES of (h, ρ_a) (consistent: 2) / mean NIS per measurement (consistent: 1) / BHP NIS",
         f"{m['nees_mean']:.3g} / {m['nis_mean_per_dim']:.3g} / {_f2(m.get('nis_bhp_mean'))}"],
    ]
    for o in m["outages"]:
        rows.append([f"during the {o['sensor']} outage {o['t0_s']:g}–{o['t1_s']:g} s: BHP RMSE / max [bar]",
                     _f3(o["bhp_rmse_bar"], o["bhp_max_bar"])])
    return markdown_table(["quantity", "value"], rows)


def verdicts(p, tab, m):
    """The yes/no checks of the run: convergence on the design model, the error between BHP arrivals, low flow."""
    yes = lambda ok: "**yes**" if ok else "**no**"  # noqa: E731
    lines = []
    hifi = p["plant"] == "wellsim"
    if not hifi:
        h_ok = abs(m["h_err_final_m"]) < 0.5 and abs(m["rho_err_final_kgm3"]) < 0.5
        lines.append(f"Do h and ρ_a converge (final errors below 0.5 m and 0.5 kg/m³)? {yes(h_ok)}.")
        lines.append(f"Is the BHP estimate within 0.5 bar of the truth at steady flow? "
                     f"{yes(m['bhp_max_steady_bar'] < 0.5)} (max {m['bhp_max_steady_bar']:.3f} bar).")
        lines.append(f"Does the friction converge (within 5 % at 1000 l/min)? "
                     f"{yes(abs(m['fqref_err_final_rel']) < 0.05)} (error {100 * m['fqref_err_final_rel']:.2f} %).")
    if p["bhp_delay_s"] > 0 or p["bhp_interval_s"] > 1.0:
        between = np.isnan(tab["bhp_meas_bar"]) & (tab["t_s"] >= min(300.0, p["t_end_s"]))
        e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
        lines.append(f"Between BHP arrivals (after 300 s) the estimate runs on p_out and the model alone: there the BHP "
                     f"error has RMSE {rmse(e[between]):.3f} bar and maximum {maxabs(e[between]):.3f} bar.")
    if hifi and np.any(tab["q_in_lpm"] < 80) and m["bhp_max_high_flow_bar"] > 0:
        lo, hi = m["bhp_max_below_80lpm_bar"], m["bhp_max_high_flow_bar"]
        lines.append(f"Thesis: large BHP errors below about 80 l/min from the linear friction model. Here the largest "
                     f"error below 80 l/min is {lo:.2f} bar against {hi:.2f} bar at 400 l/min and above: "
                     + low_flow_verdict(lo, hi))
    return "\n\n".join(lines)


def low_flow_verdict(lo, hi):
    """The verdict on the thesis's "large BHP errors below 80 l/min", from the largest errors below 80 l/min
    (``lo``) and at 400 l/min and above (``hi``), bar.

    Confirmed above 1.25 x :data:`LOW_FLOW_LARGE`, not confirmed below 0.75 x it, and partly confirmed between:
    there the verdict would tip with the well's low-flow friction law.
    """
    r = lo / hi
    if r > 1.25 * LOW_FLOW_LARGE:
        return f"**confirmed**, the low-flow error is the larger by {r:.1f}×."
    if r < 0.75 * LOW_FLOW_LARGE:
        return ("**not confirmed** at this scale: p_out every second keeps h and ρ_a in check, and the "
                "friction the linear model gets wrong at low flow is a few bar at most in this well.")
    return (f"**partly confirmed**: the low-flow error is {r:.1f}× the high-flow error, close to the "
            f"{LOW_FLOW_LARGE:g}× this page calls large; this near the line, which side it falls on depends on the "
            f"well's low-flow friction (its yield stress and laminar law, {{doc}}`well-model`) more than on the filter.")


def high_flow_text(extra):
    mx = extra["bhp_max_at_800lpm_and_above_bar"]
    return (f"Thesis: at high flow the BHP estimate stays within 4 bar. Here, at q_in ≥ 800 l/min after the "
            f"first 300 s, the largest error is {mx:.2f} bar: **{'confirmed' if mx < 4 else 'contradicted'}**.")


def flow_levels_text(extra, rows):
    levels = extra["long_outage_levels"]
    out = "BHP error at each flow level held during the BHP outage:\n\n" + markdown_table(
        ["q_in [l/min]", "seconds", "RMSE [bar]", "max [bar]"], rows)
    low = [v for q, v in levels.items() if q < 400]
    high = [v for q, v in levels.items() if q >= 800]
    if low and high:
        out += (f"\n\nThesis: about 10 bar at low flow during the long BHP outage, better at higher flow. Here the "
                f"largest error is {max(low):.2f} bar below 400 l/min and {max(high):.2f} bar at 800 l/min and above: "
                f"the pattern (worse at low flow) is **{'confirmed' if max(low) > max(high) else 'not seen'}**, the "
                f"size is {'close to' if 5 < max(low) < 20 else 'far from'} the thesis's 10 bar.")
    return out


def outage_swap_text(extra):
    c = extra["outage_comparison"]
    mine, theirs, other = c["this_max_bar"], c["other_max_bar"], c["other_sensor"]
    pout_worse = (mine > theirs) if other == "bhp" else (theirs > mine)
    return (f"The same windows with the other sensor ({'BHP' if other == 'bhp' else 'p_out'}) absent instead give a "
            f"largest BHP error of {theirs:.3f} bar in the windows, against {mine:.3f} bar here. Thesis: a p_out "
            f"outage hurts more than a BHP outage: **{'confirmed' if pout_worse else 'contradicted'}**.")


def switched_text(p, m, extra):
    sm = extra["single_filter"]
    edges = [0] + list(p["switch_edges_lpm"])
    rows = [[f"band {i}: " + ("< " if i == 0 else "≥ ") + f"{edges[i]:g} l/min", fa, sd, 100 * sd / fa]
            for i, (fa, sd) in enumerate(zip(m["fa_bands_final"], m["fa_bands_std_final"]))]
    conv = max(100 * sd / fa for fa, sd in zip(m["fa_bands_final"], m["fa_bands_std_final"]))
    return ("Final friction factor of each filter of the bank (Pa·s/m³):\n\n"
            + markdown_table(["filter", "F_a", "σ", "σ/F_a [%]"], rows) + "\n\n"
            + markdown_table(["estimator", "BHP RMSE [bar]", "BHP max (after 300 s, q ≥ 400) [bar]",
                              "BHP max (after 300 s, q < 400) [bar]", "switches"],
                             [["switched bank", m["bhp_rmse_bar"], m["bhp_max_high_flow_bar"], m["bhp_max_low_flow_bar"],
                               m["n_switches"]],
                              ["single EKF", sm["bhp_rmse_bar"], sm["bhp_max_high_flow_bar"], sm["bhp_max_low_flow_bar"],
                               0]])
            + f"\n\nThesis: the switched filters do not make the friction converge. Here the least certain band "
              f"ends with σ/F_a = {conv:.1f} %: "
            + ("**confirmed** for that band: it is visited too briefly, with too little change of flow inside it, to "
               "learn its factor." if conv > 5 else "**contradicted**: every band's factor is known to within 5 %.")
            + f" The bank's BHP RMSE is {m['bhp_rmse_bar']:.3f} bar against {sm['bhp_rmse_bar']:.3f} bar for the "
              f"single filter.")


def compressible_text(extra, rows):
    comp = extra["compressible_comparison"]
    d_i, d_c = comp["incompressible, BHP every 30 s, 30 s late"], comp["compressible, BHP every 30 s, 30 s late"]
    return ("The compressible filter against the thesis's incompressible one on the same runs (same plant, flows and "
            "noise; flow-band figures after the first 300 s):\n\n"
            + markdown_table(["telemetry", "design model", "BHP RMSE [bar]", "RMSE q ≥ 400", "max q ≥ 400",
                              "RMSE q < 400", "max q < 400", "p_out RMSE [bar]"], rows)
            + f"\n\nWith BHP every 30 s and 30 s late, the compressible model changes the BHP RMSE from "
              f"{d_i['bhp_rmse_bar']:.3f} to {d_c['bhp_rmse_bar']:.3f} bar and the largest error below 400 l/min from "
              f"{d_i['bhp_max_low_flow_bar']:.3f} to {d_c['bhp_max_low_flow_bar']:.3f} bar. Our reading (not a "
              f"separate experiment): the gain comes where the flow changes, from the lag of the bit flow behind the "
              f"pump (about half a minute, `mpdlib.model.compressible.default_tau`), which the incompressible filter "
              f"cannot follow between BHP samples. The hydrostatic part of compressibility (tens of bar over the "
              f"well, see {{doc}}`pressure-drop`) is largely absorbed by ρ_a in either model, which is why the two "
              f"differ far less than that.")


VARIANTS_INTRO = (
    "## Does the friction factor converge, and why did the thesis find it would not?\n\n"
    "The thesis blames a lack of excitation: the friction is a few bar against about 1670 bar of hydrostatic "
    "pressure. We test that by re-running this chapter's case with the filter changed in one respect at a "
    "time: unscaled state; an initial standard deviation of the friction state of 0.1 % of its initial value "
    "instead of 50 %, which is what an EKF has when its initial covariance for F_a is set without regard to "
    "F_a's size (an identity-like P₀ means σ(F_a) ≈ 1 Pa·s/m³ on a value of 3.4·10⁷); and, removing the "
    "excitation itself, q_in held at 1000 l/min while only the extraction pump moves the level.")


def variants_text(m, runs):
    """The friction-variants table and what it shows."""
    rows = [[VARIANT_LABELS[k], v.metrics["fqref_est_final_bar"], v.metrics["fqref_std_final_bar"],
             100 * v.metrics["fqref_err_final_rel"], v.metrics["h_err_final_m"], v.metrics["rho_err_final_kgm3"],
             v.metrics["bhp_rmse_bar"]] for k, v in runs.items()]
    table = markdown_table(["filter", "friction @1000 l/min [bar]", "its σ [bar]", "error [%]", "h error [m]",
                            "ρ_a error [kg/m³]", "BHP RMSE [bar]"], rows)
    fv = runs["tiny_friction_prior"].metrics
    txt = (f"With an initial covariance sized to the friction's uncertainty, the friction at 1000 l/min ends "
           f"{abs(100 * m['fqref_err_final_rel']):.2f} % from the truth. With the tiny initial covariance it ends "
           f"{abs(100 * fv['fqref_err_final_rel']):.1f} % off, and the other states absorb the error: h is "
           f"{fv['h_err_final_m']:+.2f} m and ρ_a {fv['rho_err_final_kgm3']:+.2f} kg/m³ off"
           + (", the pattern the thesis describes in section 6.4 (h too low, ρ_a too high)."
              if fv["h_err_final_m"] < 0 < fv["rho_err_final_kgm3"] else
              ": the two trade against each other to keep BHP and p_out right."))
    if "unscaled" in runs:
        txt += (f" Scaling the state changes the final friction estimate by "
                f"{abs(runs['unscaled'].metrics['fqref_est_final_bar'] - m['fqref_est_final_bar']):.2g} bar: in "
                f"float64 it is a matter of conditioning, not of the answer.")
    if "level_steps" in runs:
        nv = runs["level_steps"].metrics
        txt += (f"\n\nWithout changes of q_in the friction ends {abs(100 * nv['fqref_err_final_rel']):.1f} % "
                f"off with σ = {nv['fqref_std_final_bar']:.2f} bar (against {m['fqref_std_final_bar']:.3f} bar "
                f"with the profile's changes of q_in): friction and density are then told apart only through the "
                f"level changes seen in p_out, which carry little information. So the friction factor is excited by "
                f"the ordinary flow changes of the profile, including the ramp to zero; what the thesis's filter "
                f"lacked was, most likely, an initial covariance that let it move.")
    return table + "\n\n" + txt
