"""The text of an estimation chapter's page, from its parameters and results.

Every number in these sentences and tables comes from the run (or from
:mod:`mpdlib.analysis.comparisons`); the functions only word them. Each returns
Markdown.
"""

import numpy as np

from mpdlib import units
from mpdlib.analysis.claims import SETUPS, evaluate_page, verdict_word
from mpdlib.analysis.comparisons import VARIANT_LABELS, own_filter
from mpdlib.analysis.metrics import maxabs, rmse
from mpdlib.params import WellParams
from mpdlib.report.tables import fmt, markdown_table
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


def summary_items(chapter_id, p, m, extra, book_dir):
    """The chapter's summary box: its own ledger claims (:func:`mpdlib.analysis.claims.evaluate_page`), else one
    item of its own (the compressible model's gain, or how good the BHP estimate and its band are)."""
    from mpdlib.report.summary import item
    rows = evaluate_page(chapter_id, {**m, **extra}, book_dir)
    if rows:
        return rows
    setup = SETUPS["well" if p["plant"] == "wellsim" else "design"]
    comp = extra.get("compressible_comparison")
    if comp:
        d_i, d_c = comp["incompressible, BHP every 30 s, 30 s late"], comp["compressible, BHP every 30 s, 30 s late"]
        gain = d_c["bhp_rmse_bar"] < 0.9 * d_i["bhp_rmse_bar"]
        return [item("The assignment asks for compressibility in the filter's model: does it improve the BHP estimate "
                     "(BHP every 30 s, 30 s late)?",
                     f"BHP RMSE {d_i['bhp_rmse_bar']:.3f} bar with the incompressible model, {d_c['bhp_rmse_bar']:.3f} "
                     f"bar with the compressible one; max below 400 l/min {_f2(d_i['bhp_max_low_flow_bar'])} → "
                     f"{_f2(d_c['bhp_max_low_flow_bar'])} bar", "it improves" if gain else "no clear gain", setup,
                     "Improves means a BHP RMSE at least 10 % lower on the same runs.")]
    c = m["bhp_coverage_2sigma"]
    return [item("A run of your own: how good is the BHP estimate, and can its ±2σ band be trusted?",
                 f"after the first 300 s, BHP error RMSE {_f2(m['bhp_rmse_high_flow_bar'])} bar at ≥ 400 l/min and "
                 f"{_f2(m['bhp_rmse_low_flow_bar'])} bar below; the true BHP is inside ±2σ {100 * c:.0f} % of the time",
                 "the band holds" if c >= COVERAGE_OK else "the band is over-confident", setup,
                 f"A consistent filter covers 95 %; below {100 * COVERAGE_OK:.0f} % the band is over-confident.")]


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
    parts = [f"random walk {fmt(n['rw_bar'])} bar/√s"]
    if n.get("kappa_bar"):
        parts.append(f"{fmt(n['kappa_bar'])} bar per √(1000 l/min) of flow change")
    if n.get("rw_low_bar"):
        parts.append(f"{fmt(n['rw_low_bar'])} bar/√s more below 400 l/min")
    if n.get("sigma_bar"):
        parts.append(f"a flow-correlated part of {fmt(n['sigma_bar'])} bar over {fmt(n['qcorr_lpm'])} l/min")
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
             f"the {p['system'].upper()} design model (eqs {'3.2–3.4' if p['system'] == 'agr' else '3.5–3.7'}) with "
             f"our reconstructed truth and a flow disturbance of 5 l/min on the level")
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
         f"{fmt(m['nees_mean'])} / {fmt(m['nis_mean_per_dim'])} / {_f2(m.get('nis_bhp_mean'))}"],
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
        lines.append(f"After the first 300 s, the largest BHP error below 80 l/min is {lo:.2f} bar, against {hi:.2f} "
                     f"bar at 400 l/min and above ({lo / hi:.1f}×).")
    return "\n\n".join(lines)


def high_flow_text(extra):
    """The thesis's "within 4 bar at high flow": this chapter's filter, and the thesis's filter where the chapter
    re-ran it for the claims ledger (``extra["thesis_filter"]``), so the page and the ledger show the same numbers."""
    verdict = lambda mx: verdict_word("well", "confirmed" if mx < 4 else "contradicted")  # noqa: E731
    mx = extra["bhp_max_at_800lpm_and_above_bar"]
    out = (f"Thesis: at high flow the BHP estimate stays within 4 bar. Here, at q_in ≥ 800 l/min after the "
           f"first 300 s, the largest error is {mx:.2f} bar with this chapter's filter: **{verdict(mx)}**.")
    th = (extra.get("thesis_filter") or {}).get("bhp_max_at_800lpm_and_above_bar")
    if th is not None:
        out += (f" With the thesis's filter on the same run (no model-error state; the claims ledger's number) it "
                f"is {th:.2f} bar: {verdict(th)}.")
    return out


def flow_levels_text(extra, rows):
    """The BHP error at each flow level of the long BHP outage, and the thesis's "about 10 bar at low flow", for
    this chapter's filter and, where the chapter re-ran it (``extra["thesis_filter"]``), the thesis's filter."""
    def verdict(levels):
        low = [v for q, v in levels.items() if float(q) < 400]
        high = [v for q, v in levels.items() if float(q) >= 800]
        if not (low and high):
            return None
        return (f"the largest error is {max(low):.2f} bar below 400 l/min and {max(high):.2f} bar at 800 l/min and "
                f"above: the pattern (worse at low flow) is **{verdict_word('well', 'confirmed' if max(low) > max(high) else 'contradicted')}**, "
                f"the size is {'close to' if 5 < max(low) < 20 else 'far from'} the thesis's 10 bar")

    out = "BHP error at each flow level held during the BHP outage (this chapter's filter):\n\n" + markdown_table(
        ["q_in [l/min]", "seconds", "RMSE [bar]", "max [bar]"], rows)
    mine = verdict(extra["long_outage_levels"])
    if mine:
        out += (f"\n\nThesis: about 10 bar at low flow during the long BHP outage, better at higher flow. Here, with "
                f"this chapter's filter, {mine}.")
        th = verdict((extra.get("thesis_filter") or {}).get("long_outage_levels") or {})
        if th:
            out += f" With the thesis's filter on the same run (the claims ledger's numbers), {th}."
    return out


def outage_swap_text(extra):
    """The thesis's "a p_out outage hurts more than a BHP outage", for this chapter's filter and, where the chapter
    re-ran it (``extra["thesis_filter"]``), the thesis's filter (the claims ledger's numbers)."""
    def judged(c):
        mine, theirs, other = c["this_max_bar"], c["other_max_bar"], c["other_sensor"]
        no_pout, no_bhp = (theirs, mine) if other == "pout" else (mine, theirs)
        return no_pout, no_bhp, verdict_word("well", "confirmed" if no_pout > no_bhp else "contradicted")

    c = extra["outage_comparison"]
    other = c["other_sensor"]
    no_pout, no_bhp, v = judged(c)
    out = (f"The same windows with the other sensor ({'BHP' if other == 'bhp' else 'p_out'}) absent instead give a "
           f"largest BHP error of {c['other_max_bar']:.3f} bar in the windows, against {c['this_max_bar']:.3f} bar "
           f"here (this chapter's filter). Thesis: a p_out outage hurts more than a BHP outage: **{v}**.")
    th = (extra.get("thesis_filter") or {}).get("outage_comparison")
    if th:
        tp, tb, tv = judged(th)
        out += (f" With the thesis's filter on the same runs (the claims ledger's numbers): {tp:.3f} bar without "
                f"p_out, {tb:.3f} bar without BHP: {tv}.")
    return out


def switched_text(p, m, extra):
    """The bank's friction factors per band of q_in, the bank against one EKF of the same set-up, the thesis's
    claim; with the thesis's filter's numbers where the chapter re-ran it for the claims ledger."""
    sm = extra["single_filter"]
    edges = [float(e) for e in p["switch_edges_lpm"]]

    def band(i):
        if i == 0:
            return f"band 0: q_in < {edges[0]:g} l/min"
        if i == len(edges):
            return f"band {i}: q_in ≥ {edges[-1]:g} l/min"
        return f"band {i}: {edges[i - 1]:g}–{edges[i]:g} l/min"

    def worst(mm):
        return max(100 * sd / fa for fa, sd in zip(mm["fa_bands_final"], mm["fa_bands_std_final"]))

    rows = [[band(i), fa, sd, 100 * sd / fa]
            for i, (fa, sd) in enumerate(zip(m["fa_bands_final"], m["fa_bands_std_final"]))]
    conv = worst(m)
    tun = resolve_tuning(p)
    init = "the friction chapter's fit" if p["friction_init"] == "fit" else "the well's initial F_a (tables 6.2/6.3)"
    setup = (f"{p['design_model']} design model, {tun} tuning, friction started from {init}, "
             f"{p['t_end_s']:g} s")
    out = ("Final friction factor of each filter of the bank (Pa·s/m³):\n\n"
           + markdown_table(["filter", "F_a", "σ", "σ/F_a [%]"], rows) + "\n\n"
           + f"The single EKF below is the bank's set-up with one filter for all flows ({setup}). An EKF of another "
             f"chapter that starts from another friction value, or runs another design model or tuning, has another "
             f"BHP RMSE: compare set-ups, not numbers alone.\n\n"
           + markdown_table(["estimator", "BHP RMSE [bar]", "BHP max (after 300 s, q ≥ 400) [bar]",
                             "BHP max (after 300 s, q < 400) [bar]", "switches"],
                            [["switched bank", m["bhp_rmse_bar"], m["bhp_max_high_flow_bar"], m["bhp_max_low_flow_bar"],
                              m["n_switches"]],
                             ["single EKF", sm["bhp_rmse_bar"], sm["bhp_max_high_flow_bar"], sm["bhp_max_low_flow_bar"],
                              0]])
           + f"\n\nThesis: the switched filters do not make the friction converge. Here the least certain band "
             f"ends with σ/F_a = {conv:.1f} %: "
           + (f"**{verdict_word('well', 'confirmed')}** for that band: it is visited too briefly, with too little "
              "change of flow inside it, to learn its factor." if conv > 5 else
              f"**{verdict_word('well', 'contradicted')}**: every band's factor is known to within 5 %.")
           + f" The bank's BHP RMSE is {m['bhp_rmse_bar']:.3f} bar against {sm['bhp_rmse_bar']:.3f} bar for the "
             f"single filter ({tun} tuning).")
    th = extra.get("thesis_filter") or {}
    if th.get("fa_bands_final") and th.get("single_filter"):
        out += (f" With the thesis's tuning (no model-error state; the claims ledger's numbers) the least certain "
                f"band ends with σ/F_a = {worst(th):.1f} %, and the bank's BHP RMSE is {th['bhp_rmse_bar']:.3f} bar "
                f"against {th['single_filter']['bhp_rmse_bar']:.3f} bar for the single filter.")
    return out


def compressible_text(extra, rows):
    comp = extra["compressible_comparison"]
    d_i, d_c = comp["incompressible, BHP every 30 s, 30 s late"], comp["compressible, BHP every 30 s, 30 s late"]
    tun = d_i.get("tuning")
    return ("The compressible design model against the thesis's incompressible one, in the same filter (this "
            f"chapter's{f' {tun}' if tun else ''} tuning and its initial estimate, `friction_init` in the parameter "
            "box; the thesis's own filter is in the tuning table below) on the same runs (same plant, flows and "
            "noise; flow-band figures after the first 300 s). Other chapters' incompressible EKFs may start from "
            "another friction (the switched-filter chapter's from the friction chapter's fit) and so end with "
            "another BHP RMSE.\n\n"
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
    "The thesis blames a lack of excitation: at its normal flows the friction is a few bar against about 1670 bar of hydrostatic "
    "pressure. We test that by re-running this chapter's case with the filter changed in one respect at a "
    "time: unscaled state; an initial standard deviation of the friction state of 0.1 % of its initial value "
    "instead of 50 %, which is what an EKF has when its initial covariance for F_a is set without regard to "
    "F_a's size (an identity-like P₀ means σ(F_a) ≈ 1 Pa·s/m³ on a value of 3.4·10⁷); and, removing the "
    "excitation itself, q_in held at 1000 l/min while only the extraction pump moves the level.")


def variants_text(m, runs):
    """The friction-variants table and what it shows; every "ends ... off" is at the end of the variant's run,
    whose length the text states (the identifiability chapter's figures are at its own horizon)."""
    rows = [[VARIANT_LABELS[k], v.metrics["fqref_est_final_bar"], v.metrics["fqref_std_final_bar"],
             100 * v.metrics["fqref_err_final_rel"], v.metrics["h_err_final_m"], v.metrics["rho_err_final_kgm3"],
             v.metrics["bhp_rmse_bar"]] for k, v in runs.items()]
    table = markdown_table(["filter", "friction @1000 l/min [bar]", "its σ [bar]", "error [%]", "h error [m]",
                            "ρ_a error [kg/m³]", "BHP RMSE [bar]"], rows)
    t_end = lambda k: runs[k].params["t_end_s"]  # noqa: E731
    fv = runs["tiny_friction_prior"].metrics
    txt = (f"Every figure below is at the end of the variant's run. With an initial covariance sized to the "
           f"friction's uncertainty, the friction at 1000 l/min ends {abs(100 * m['fqref_err_final_rel']):.2f} % from "
           f"the truth after {t_end('this'):g} s. With the tiny initial covariance it ends "
           f"{abs(100 * fv['fqref_err_final_rel']):.1f} % off after {t_end('tiny_friction_prior'):g} s, and the other "
           f"states absorb the error: h is "
           f"{fv['h_err_final_m']:+.2f} m and ρ_a {fv['rho_err_final_kgm3']:+.2f} kg/m³ off"
           + (", the pattern the thesis describes in section 6.4.1 (h too low, ρ_a too high)."
              if fv["h_err_final_m"] < 0 < fv["rho_err_final_kgm3"] else
              ": the two trade against each other to keep BHP and p_out right."))
    if "unscaled" in runs:
        txt += (f" Scaling the state changes the final friction estimate by "
                f"{fmt(abs(runs['unscaled'].metrics['fqref_est_final_bar'] - m['fqref_est_final_bar']), 2)} bar: in "
                f"float64 it is a matter of conditioning, not of the answer.")
    if "level_steps" in runs:
        nv = runs["level_steps"].metrics
        scale = lambda k: runs[k].params.get("flow_scale", 1.0)  # noqa: E731
        other = ("" if scale("this") == scale("level_steps") else
                 f", at ×{scale('this'):g} flow, while the run without changes of q_in is at "
                 f"×{scale('level_steps'):g}: the two differ in the flows' size too")
        txt += (f"\n\nWithout changes of q_in the friction ends {abs(100 * nv['fqref_err_final_rel']):.1f} % "
                f"off after {t_end('level_steps'):g} s with σ = {nv['fqref_std_final_bar']:.2f} bar (against "
                f"{m['fqref_std_final_bar']:.3f} bar with the profile's changes of q_in{other}): friction and "
                f"density are "
                f"then told apart only through the level changes seen in p_out, which carry little information. So "
                f"the friction factor is excited by the ordinary flow changes of the profile, including the ramp to "
                f"zero; what the thesis's filter lacked was, most likely, an initial covariance that let it move.")
    return table + "\n\n" + txt
