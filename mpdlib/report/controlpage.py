"""Text and tables of the control chapters (``notebooks/control.md``) that are more than a line.

Each function takes the chapter's schema (:class:`~mpdlib.studies.controlchapter.ControlChapter`), its runs
(``{run key: ControlResult}``) and numbers the notebook already has, and returns Markdown.
"""

from mpdlib import units
from mpdlib.analysis.controlmargins import BENCHMARK, margins_table
from mpdlib.report.tables import markdown_table


def _well_value(well, field, system):
    """A field of a run's resolved well (edge units), the value of ``system`` where it is per system."""
    v = (well or {}).get(field)
    return v.get(system) if isinstance(v, dict) else v


def mud_text(cfg, well, first_bar=None):
    """The plant's mud, when the chapter sets its pit density (``mud_rho_ref_kgm3``) away from the well file's.

    The well box of the page shows the run's well (:func:`mpdlib.studies.control.run_well`, ``mud_rho_ref_kgm3``
    applied); the text names the well file's density beside it. ``first_bar``: the
    first set point of the thesis's staircase (a tracking chapter), named as the reason on the thesis's own AGR
    well. Empty when the chapter keeps the file's mud.
    """
    if cfg.mud_rho_ref_kgm3 is None:
        return ""
    from mpdlib.studies.control import well_spec
    rho_file = _well_value(well_spec(cfg).edge(), "mud_density_kgm3", cfg.system)
    text = f" with the mud's pit density set to {cfg.mud_rho_ref_kgm3:g} kg/m³ (`mud_rho_ref_kgm3`)"
    if rho_file is not None and rho_file != cfg.mud_rho_ref_kgm3:
        text += (f" instead of the well file's {rho_file:g} kg/m³; every run on this page, and the well box above, "
                 f"use {cfg.mud_rho_ref_kgm3:g} kg/m³")
    if (first_bar is not None and cfg.scenario == "tracking" and cfg.system == "agr" and cfg.well == "thesis"
            and not cfg.well_overrides):
        text += (f": with the calibrated AGR mud even a full riser gives less BHP than the thesis's first set point "
                 f"of {first_bar:g} bar at {cfg.q_in_lpm:g} l/min")
    return text


def what_we_ran(cfg, runs, gain):
    """The "What we ran" section: plant, controller, tuning, feedback; the followable reference or the plan."""
    p0 = runs["measured"].params
    split = ("the extraction pump q_out (n = q_out below)" if cfg.system == "agr" else
             "the net extraction n = q_out − q_f, split so that one pump runs at a time: q_out = n for n ≥ 0, "
             "q_f = −n for n < 0 (`mpdlib.control.allocation`)")
    text = (
        f"The plant is the high-fidelity well ({{doc}}`well-model`, {cfg.wellsim_cells} volumes)"
        + mud_text(cfg, runs["measured"].well,
                   runs["thesis_steps"].params["ref_start_bar"] if "thesis_steps" in runs else None)
        + f". The PI controller (`mpdlib.control.pi`, sample time {p0['Ts_s']:g} s, anti-windup by "
        f"{p0['anti_windup']}) manipulates {split}. It is tuned by the SIMC rule for the integrating level "
        f"dynamics, dBHP/dt = −G · (n − q_in), with the level gain G = (dp/dh)/A = {units.pa_to_bar(gain):.3f} bar "
        f"per m³ of mud in the riser and τ_c = {cfg.tau_c_s:g} s. Every pump runs from 0 to {p0['q_max_lpm']:g} "
        f"l/min and changes by at most {p0['pump_rate_lpm_per_s'] * 60:g} l/min per minute. On measured BHP the "
        f"controller sees BHP every second with σ = {p0['sigma_bhp_bar']:g} bar; on estimated BHP it sees the "
        f"EKF's BHP ({p0['tuning']} tuning, `mpdlib.studies.tuning`), which gets p_out every second and BHP every "
        f"{p0['bhp_interval_s']:g} s, {p0['bhp_delay_s']:g} s late, fused by rollback. Each run starts at the riser "
        f"level that gives the first set point, after {p0['warmup_s']:g} s of open-loop circulation for the "
        f"estimator.")
    if cfg.scenario == "tracking":
        pf, pt = p0, runs["thesis_steps"].params      # the followable runs' and the thesis's staircase
        text += (f"\n\nThe thesis's staircase (run on measured BHP) goes from {pt['ref_start_bar']:g} down to "
                 f"{pt['ref_low_bar']:g} and up to {pt['ref_end_bar']:g} bar in {pt['ref_step_bar']:g} bar steps every "
                 f"{pt['step_every_s']:g} s. The followable reference takes the same steps from "
                 f"{pf['ref_start_bar']:g} down to {pf['ref_low_bar']:g} and up to {pf['ref_end_bar']:g} bar (fewer of "
                 f"them, so that the run stays short), each reached by a ramp at {cfg.ref_rate_fraction:g} of the slew "
                 f"rate in its direction and then held {cfg.ref_dwell_s:g} s; the reference's known rate is fed "
                 f"forward, n = q_in − (dr/dt)/G. Measured and estimated BHP follow the same reference.")
    elif cfg.plan_compare:
        pp = runs["planned_estimated_gated"].params
        text += (f"\n\nThe planned connection (`mpdlib.control.connection`) is a linear programme solved by HiGHS "
                 f"(in scipy): on the design model's level dynamics and the well's friction curve (the steady friction "
                 f"of our well at each flow, as a fingerprint test would give it; below, what an error in it costs), "
                 f"the extraction "
                 f"{'and fill pumps keep' if cfg.system == 'ors' else 'pump keeps'} |BHP − ref| within "
                 f"{100 * pp['plan_margin']:.0f} % of the ±{cfg.conn_band_bar:g} bar band (the rest is left to the "
                 f"feedback), within the pump limits and rate limits. The fastest main-pump ramp for which such a "
                 f"plan exists is found by a scan of the ramp time and a bisection of the lead (the time the "
                 f"{'extraction and fill pumps pre-charge' if cfg.system == 'ors' else 'extraction pump pre-charges'} "
                 f"the riser before the main pump moves). Here: lead {pp['plan_lead_s']:g} s, ramps "
                 f"of {pp['plan_ramp_s']:g} s, a connection of {pp['plan_duration_s'] / 60:.1f} min with the "
                 f"{pp['conn_hold_s']:g} s hold. The plan's pump flows are fed forward and the PI acts around the "
                 f"plan's BHP. While the main pump stands the feedback pauses (the gelled mud holds BHP, so feedback "
                 f"would only hide level); on estimated BHP it pauses below the mud-pulse cutoff of "
                 f"{cfg.bhp_min_flow_lpm:g} l/min. The trip stops the main pump with no ramp and no warning; the PI "
                 f"handles it, with the same pauses, and the main pump restarts after {pp['conn_hold_s']:g} s with a "
                 f"{pp['conn_ramp_s']:g} s ramp.")
    return text


def sweep_section(sweep, runs):
    """The price of a tight band: connection time and the flown deviation at each band of the sweep."""
    pp = runs["planned_estimated_gated"].params
    rows = [[f"±{r['band_bar']:g}", "no plan", "—", "—", "—", "—"] if "infeasible" in r else
            [f"±{r['band_bar']:g}", f"{r['duration_min']:.1f}", f"{r['lead_s']:g}", f"{r['ramp_s']:g}",
             f"{r['max_abs_dev_bar']:.2f}", "yes" if r["within"] else "**no**"] for r in sweep]
    return ("## The price of a tight band\n\nThe planned connection at each band (planned within "
            f"{100 * pp['plan_margin']:.0f} % of it), flown on gated estimated BHP against the high-fidelity well. "
            f"The connection time runs from the first pump move to the main pump back at full flow and includes "
            f"the {pp['conn_hold_s']:g} s hold.\n\n"
            + markdown_table(["band", "connection [min]", "lead [s]", "ramp [s]", "max abs(BHP − ref) [bar]",
                              "within the band"], rows))


def margins_section(margins, tau_c_s):
    """The stability-margins paragraph and table (:func:`mpdlib.analysis.controlmargins.loop_margins` rows)."""
    direct = [m for m in margins if m["delay_s"] == 0.0]
    gm, pm = min(m["gm_db"] for m in direct), min(m["pm_deg"] for m in direct)
    period = direct[0]["crossover_period_s"] / 60.0
    return ("Gain and phase margins of the sampled PI loop on the compressible design model, linearised at three "
            "operating points (`mpdlib.analysis.controlmargins`). The well's pumps are rate limited with no lag, so "
            "the small-signal pump is a unit gain. With no delay the loop reads measured BHP or the estimator's BHP "
            "(p_out every second); the 30 s rows feed back raw mud-pulse BHP, which no run does, for contrast. The "
            "level loop is an integrator whose gain depends on the density contrast alone, so the operating point "
            f"hardly moves the margins. The gain margin, at least {gm:.0f} dB, is far above the benchmark "
            f"baseline's {BENCHMARK['gm_db']:g} dB because τ_c = {tau_c_s:g} s puts the crossover at a period of "
            f"about {period:.0f} min, slow against every delay in the loop; the phase margin, at least {pm:.0f}°, "
            f"is set by the SIMC rule (the baseline's: {BENCHMARK['pm_deg']:g}°).\n\n"
            + markdown_table(*margins_table(margins)))


def robustness_section(rows, band_bar):
    """Does the planned connection's verdict hang on the seed, the plan margin or the grid? (empty without rows)"""
    if not rows:
        return ""
    n = sum(r["within"] for r in rows)
    worst = max(r["max_abs_dev_bar"] for r in rows)
    return (f"\n\n**Does the verdict hang on a knob?** The planned connection on gated estimated BHP again with "
            f"other sensor-noise seeds, with no margin left to the feedback, on a grid twice as fine, and with the "
            f"plan made on a friction curve 10 % and 20 % off the well's (a fingerprint error; the feedback still "
            f"acts on the well): within ±{band_bar:g} bar in {n} of {len(rows)} runs, at worst {worst:.2f} bar.\n\n"
            + markdown_table(["variant", "max abs(BHP − ref) [bar]", f"within ±{band_bar:g} bar"],
                             [[r["variant"], f"{r['max_abs_dev_bar']:.2f}", "yes" if r["within"] else "**no**"]
                              for r in rows]))


def summary_items(chapter_id, cfg, metrics, book_dir):
    """The chapter's summary box: its own ledger claims, else one item of its own from the runs' KPIs.

    ``metrics`` is the chapter's metrics (:func:`mpdlib.studies.controlchapter.chapter_document`'s ``metrics``).
    """
    from mpdlib.analysis.claims import SETUPS, evaluate_page
    from mpdlib.analysis.controlkpis import TRACKING_OUTSIDE_MAX
    from mpdlib.report.summary import item
    rows = evaluate_page(chapter_id, metrics, book_dir)
    if rows:
        return rows
    runs, well = metrics["runs"], SETUPS["well"]
    if cfg.scenario == "tracking":
        e = runs["estimated"]
        ok = e["fraction_outside_2p5_bar"] <= TRACKING_OUTSIDE_MAX
        sec = "8.1" if cfg.system == "agr" else "8.2"
        return [item(f"Beyond the thesis's steps (section {sec}): does a PI loop on estimated BHP track set-point "
                     f"changes the pumps can follow ({cfg.system.upper()}), outside ±2.5 bar at most "
                     f"{100 * TRACKING_OUTSIDE_MAX:.0f} % of the time?",
                     f"outside ±2.5 bar {100 * e['fraction_outside_2p5_bar']:.1f} % of the run "
                     f"({e['time_outside_2p5_bar_s']:.0f} s), max deviation {e['max_abs_dev_bar']:.2f} bar",
                     "it tracks" if ok else "it does not track",
                     well, "The thesis's own steps ask more than the pumps can give; see below.")]
    key = "planned_estimated_gated" if "planned_estimated_gated" in runs else "estimated_gated"
    d = runs[key]["max_abs_dev_bar"]
    ok = d <= cfg.conn_band_bar
    how = "the planned connection" if key.startswith("planned") else "the thesis's PI"
    return [item(f"Does a pipe connection (the main pump to zero and back) on estimated BHP, with no mud pulse below "
                 f"{cfg.bhp_min_flow_lpm:g} l/min, stay within ±{cfg.conn_band_bar:g} bar ({cfg.system.upper()})?",
                 f"{how}: at most {d:.2f} bar off the set point", "within the band" if ok else "outside the band",
                 well, "The thesis ran its connection (section 8.2) on ORS only, with no band to keep; the band is "
                       "this book's test.")]
