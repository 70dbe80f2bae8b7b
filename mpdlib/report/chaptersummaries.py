"""The summary-box items of the chapters that are not estimation or control runs.

Each function takes the numbers its chapter already has (mostly the metrics it writes) and returns a list of
:func:`mpdlib.report.summary.item` dicts: what the thesis says or what is asked, what we find, the verdict and
the set-up it rests on. The estimation and control chapters have theirs in
:func:`mpdlib.report.estimationpage.summary_items` and :func:`mpdlib.report.controlpage.summary_items`.
"""

from mpdlib.analysis.claims import SETUPS
from mpdlib.report.summary import item

WELL, DESIGN, ANALYTIC = SETUPS["well"], SETUPS["design"], SETUPS["analytic"]

MASS_OK, GRID_OK_BAR, CALIBRATION_OK_BAR = 1e-9, 0.5, 1.0
"""The well-model checks: relative mass error, BHP change between grids, distance of the calibrated BHP from the
thesis's (bar)."""


def well_model(m, target_bar):
    """The well-model chapter: mass balance, grid convergence and calibration against the thesis's BHP level."""
    mass = max(abs(m["mass_rel_err_agr"]), abs(m["mass_rel_err_ors"]))
    grid = max(m["grid_bhp_diff_max_agr_bar"], m["grid_bhp_diff_max_ors_bar"])
    cal = {s: m[f"calibration_bhp_{s}_bar"] for s in ("agr", "ors")}
    ok = mass < MASS_OK and grid < GRID_OK_BAR and all(abs(v - target_bar) < CALIBRATION_OK_BAR for v in cal.values())
    return [item("WeMod, the thesis's test well (chapter 7), is proprietary: does our stand-in conserve mass, converge "
                 "on its grid and meet the thesis's pressure level?",
                 f"relative mass error {mass:.1e}; BHP moves at most {grid:.2f} bar when the grid is halved; BHP at "
                 f"1000 l/min {cal['agr']:.1f} bar (AGR) and {cal['ors']:.1f} bar (ORS) against the thesis's "
                 f"{target_bar:g} bar", "verified" if ok else "a check failed",
                 "our high-fidelity well against analytic limits",
                 f"Verified means a mass error below {MASS_OK:.0e}, less than {GRID_OK_BAR:g} bar between grids and a "
                 f"calibrated BHP within {CALIBRATION_OK_BAR:g} bar.", "7")]


def pressure_drop(summary, window_bar=None):
    """The pressure-drop chapter: the simplified model's BHP against our well's, seawater and air in the riser."""
    from mpdlib.report.estimationpage import WINDOW_BAR
    window_bar = WINDOW_BAR if window_bar is None else window_bar
    a, o = summary["agr"], summary["ors"]
    worst = max(abs(a["dbhp_mudlog_bar"]), abs(o["dbhp_mudlog_bar"]))
    fitted = max(a["max_abs_dbhp_fitted_bar"], o["max_abs_dbhp_fitted_bar"])
    return [item("The assignment asks how the pressure drop of the simplified model (eqs 3.3–3.7) compares with that "
                 "of a high-fidelity well, with seawater (AGR) and with air (ORS) in the riser",
                 f"at {a['q_lpm']:g} l/min the simplified model set up from the mud log puts BHP "
                 f"{a['dbhp_mudlog_bar']:+.1f} bar (seawater) and {o['dbhp_mudlog_bar']:+.1f} bar (air) off our well's "
                 f"(simplified minus high-fidelity); with ρ_a fitted, at most {fitted:.1f} bar off over all flows",
                 "the mud-log model misses the window" if worst > window_bar else "the mud-log model is inside the window",
                 WELL, f"Compressibility ({abs(a['compressibility_bar']):.0f} / {abs(o['compressibility_bar']):.0f} bar) "
                       f"and temperature ({abs(a['temperature_bar']):.0f} / {abs(o['temperature_bar']):.0f} bar) act in "
                       f"opposite directions and largely cancel; the window is ±{window_bar:g} bar.")]


def other_wells(A, n_rows):
    """The other-wells chapter: does the model do better where BHP changes more with flow (thesis 9.2)?"""
    rho = A["spearman_share_vs_bhp_rmse"]
    lo, hi = A["by_share"][0], A["by_share"][-1]
    return [item("The model should do better in a well whose BHP changes more with flow",
                 f"across {n_rows} wells and systems (friction {A['share_pct'][lo]:.2f}–{A['share_pct'][hi]:.2f} % of "
                 f"BHP), rank correlation of the friction share with the BHP error {rho:+.1f}",
                 "not reproduced in our wells" if rho > 0.3 else "reproduced in our wells" if rho < -0.3 else
                 "no clear trend in our wells", WELL,
                 "A line through zero carries the same relative bias on a Herschel–Bulkley curve; more friction makes "
                 "that bias more bar." if rho > 0.3 else "", "9.2")]


def ukf_vs_ekf(h):
    """The UKF chapter: does the unscented filter improve on the EKF (beyond the thesis)?"""
    worse, better = h["ukf_worse_cases"], h["ukf_better_cases"]
    return [item("Beyond the thesis: does an unscented Kalman filter estimate BHP better than the thesis's EKF?",
                 f"over {h['n_seeds']} seeds per case, the largest relative change of the BHP RMSE after 300 s is "
                 f"{100 * h['max_rel_rmse_change_after300']:.1f} %; the UKF costs {h['ukf_time_over_ekf']:.1f}× the "
                 f"EKF's time per step", "the UKF helps" if h["ukf_helps"] else "no gain from the UKF",
                 f"{DESIGN} and {WELL}",
                 f"Worse in {len(worse)}, better in {len(better)} of the cases (paired over seeds): the model is "
                 "nearly linear over one step, so the EKF's linearisation loses nothing.")]


def monte_carlo(summary):
    """The Monte-Carlo chapter: is the EKF's friction error near the Cramér–Rao bound (the rule of
    :func:`mpdlib.report.mcpage.efficiency_word`)?"""
    from mpdlib.report.mcpage import EFFICIENT_RATIO, efficiency_word
    out = []
    for case, s in summary.items():
        if "/ default" not in case:
            continue
        r = s["friction_rmse_final_bar"] / s["crlb_plant_final_bar"]
        out.append(item(f"Beyond the thesis: is the EKF's friction error near the best possible, {case.split(' / ')[0]}?",
                        f"friction RMSE at the end {s['friction_rmse_final_bar']:.4f} bar over the seeds, Cramér–Rao "
                        f"bound of the true plant {s['crlb_plant_final_bar']:.4f} bar ({r:.2f}×); mean NIS per "
                        f"dimension {s['nis_mean_per_dim']:.2f}", efficiency_word(r), ANALYTIC + " and " + DESIGN,
                        f"Close to efficient means within {EFFICIENT_RATIO:g}× the bound."))
    return out


TUNING_NAMES = {"thesis": "the thesis's filter", "bias": "the model-error state",
                "flow_bias": "the flow-dependent model-error state"}


def consistency(summ, telemetry="mud pulse"):
    """The consistency chapter: does the BHP ±2σ band hold against our well, per system and tuning (mud pulse)?"""
    from mpdlib.report.estimationpage import COVERAGE_OK
    out = []
    for system in ("agr", "ors"):
        cases = {tun: c["all"]["bhp_coverage_2sigma"] for (s, tel, tun), c in summ.items()
                 if s == system and tel == telemetry}
        if not cases:
            continue
        best = max(cases, key=cases.get)
        out.append(item(f"Can the operator trust the BHP ±2σ band against the well ({system.upper()}, BHP every 30 s, "
                        f"30 s late)?", "true BHP inside ±2σ " + ", ".join(
                            f"{100 * c:.0f} % of the time with {TUNING_NAMES.get(tun, tun)}" for tun, c in cases.items()),
                        f"the band holds with {TUNING_NAMES.get(best, best)}" if cases[best] >= COVERAGE_OK else "the band does not hold",
                        WELL, f"A consistent band covers 95 %; below {100 * COVERAGE_OK:.0f} % it is over-confident."))
    if not out:
        raise ValueError(f"consistency summary: no case with telemetry={telemetry!r} in {sorted(summ)}")
    return out


def control_summary(docs, lead):
    """The control summary: how many control chapters meet their target (the planned connection within its band,
    the followable tracking within the outside-time target), with the lead sentence as the number."""
    from mpdlib.analysis.controlkpis import TRACKING_OUTSIDE_MAX
    met = []
    for d in docs.values():
        runs, par = d["metrics"]["runs"], d["parameters"]
        if par["scenario"] == "connection" and "planned_estimated_gated" in runs:
            met.append(runs["planned_estimated_gated"]["max_abs_dev_bar"] <= par["conn_band_bar"])
        elif par["scenario"] == "tracking" and "estimated" in runs:
            met.append(runs["estimated"]["fraction_outside_2p5_bar"] <= TRACKING_OUTSIDE_MAX)
    verdict = (f"{sum(met)} of {len(met)} control chapters meet their target" if met else
               "no control chapter with a target has run")
    return [item("A PI loop on measured or estimated BHP holds BHP through set-point changes and a pipe connection",
                 lead.replace("**On our own high-fidelity well:** ", "") or "no control chapter has run", verdict, WELL,
                 f"Targets: a planned connection within its band; tracking outside ±2.5 bar at most "
                 f"{100 * TRACKING_OUTSIDE_MAX:.0f} % of the time.", "8")]


def claims_ledger(rows):
    """The ledger: how many claims hold, in part, or not, and the count of each verdict."""
    from collections import Counter
    n, o = Counter(r["verdict"] for r in rows), Counter(r["outcome"] for r in rows)
    return [item("How many of the thesis's claims does this book reproduce?",
                 f"{len(rows)} claims: " + ", ".join(f"{v} {k}" for k, v in n.most_common()),
                 f"{o['confirmed']} of {len(rows)} hold, {o['differs']} in part, {o['contradicted']} do not"
                 + (f", {o['missing']} missing" if o["missing"] else ""), "the set-up named in each row",
                 "Hold means confirmed on the design model or a bound, or reproduced in our well.")]


def friction(chapter_id, metrics, book_dir):
    """The friction chapter: its ledger claims (thesis 4.1–4.3), else the linear against the affine fit."""
    from mpdlib.analysis.claims import evaluate_page
    rows = evaluate_page(chapter_id, metrics, book_dir)
    if rows:
        return rows
    lin, aff = (metrics["agr"]["fits"][k]["max_above_bar"] for k in ("linear", "affine"))
    return [item("A linear friction model F_a q fits the well's friction best", f"AGR, max fit error above 80 l/min: "
                 f"linear {lin:.2f} bar, affine {aff:.2f} bar", "not reproduced in our well" if aff < lin else
                 "reproduced in our well", WELL, "", "4.1, 4.2")]


def identifiability(chapter_id, M, book_dir):
    """The identifiability chapter: its ledger claim (the friction is not excited), else the bound itself."""
    from mpdlib.analysis.claims import evaluate_page
    rows = evaluate_page(chapter_id, M, book_dir)
    if rows:
        return rows
    c = M["thesis_operating_point"]["continuous"]["rel"]
    return [item("Is the friction factor excited by the flow profile?", f"Cramér–Rao bound on the friction: "
                 f"{100 * c:.2f} % with BHP every second", "excited" if c < 0.1 else "not excited", ANALYTIC,
                 "Excited means a bound below 10 %.", "6.1, 9.1")]
