"""What the control chapters read off their runs: the KPI table and the numbers behind the page's findings.

Every function takes plain data: ``metrics`` is ``{run key: KPI dict}`` as in a
control chapter's ``metrics.runs`` (keys of
:data:`mpdlib.studies.controlchapter.RUN_KEYS`, KPIs of
:func:`mpdlib.studies.control.control_metrics`), ``labels`` is
``{run key: display label}`` (``metrics.run_labels``). Runs are found by their key,
never by their label. Values are in the edge units of the KPIs (bar, s, l/min).
"""

import numpy as np

FF_SUFFIX = "_ff"
"""Suffix of the key of a run with the friction feed-forward (``estimated_ff`` is ``estimated`` + feed-forward)."""

KPIS = (("duration_s", "duration [s]", "duration [s]"),
        ("rmse_bar", "RMSE [bar]", "RMSE [bar]"),
        ("max_abs_dev_bar", "max abs(BHP − ref) [bar]", "max dev [bar]"),
        ("iae_bar_s", "IAE [bar·s]", None),
        ("ise_bar2_s", "ISE [bar²·s]", None),
        ("time_outside_2p5_bar_s", "time outside ±2.5 bar [s]", "outside ±2.5 bar [s]"),
        ("time_outside_5_bar_s", "time outside ±5 bar [s]", "outside ±5 bar [s]"),
        ("settling_time_s", "settling time [s]", None),
        ("time_at_pump_limit_s", "time at a pump limit [s]", "at a limit [s]"),
        ("travel_q_out_lpm", "q_out travel [l/min]", None),
        ("travel_q_fill_lpm", "q_f travel [l/min]", None),
        ("est_rmse_bar", "estimate RMSE [bar]", "estimate RMSE [bar]"),
        ("est_max_bar", "estimate max error [bar]", None))
"""The KPI columns: ``(metric key, header on a chapter page, header on the summary page or None)``; the
settling time of a connection or trip counts from the main pump back at full flow."""

RAMP_UP_KPI = ("max_abs_dev_after_ramp_up_bar", "max abs(BHP − ref) from the ramp-up on [bar]")

OVERSHOOT_KPI = ("overshoot_pct", "overshoot [%]")
"""The extra column of a tracking chapter: the largest overshoot after a set-point change."""
"""The extra column of a connection chapter, after the first."""

SETTLE_BAR = 0.5
"""A run has settled once ``|BHP - set point|`` stays within this, bar."""

THESIS_RAMP_UP_BAR = 10.0
"""Thesis 8.2: more than this deviation when the main pump ramps back up after a connection, bar."""


def kpi_columns(scenario, summary=False):
    """``[(metric key, header), ...]`` of the KPI table of a chapter (or of the summary page)."""
    cols = [(k, s if summary else h) for k, h, s in KPIS if s or not summary]
    if summary:
        return cols
    if scenario == "tracking":
        cols.insert(8, OVERSHOOT_KPI)
    else:
        cols.insert(3, RAMP_UP_KPI)
    return cols


def kpi_table(metrics, labels, scenario):
    """Headers and rows of a chapter's KPI table: one row per run, labelled by its display label.

    Returns
    -------
    (list of str, list of list)
        For :func:`mpdlib.report.tables.markdown_table`.
    """
    cols = kpi_columns(scenario)
    return ["run"] + [h for _, h in cols], [[labels[k]] + [m[c] for c, _ in cols] for k, m in metrics.items()]


def share(metrics_run, key):
    """``(seconds, fraction of the run)`` of a time KPI of one run (``time_at_pump_limit_s``,
    ``time_outside_2p5_bar_s``, ...).

    Both come from the same samples: each KPI time counts the run's samples times the sample time, as
    ``duration_s`` does, so the fraction never exceeds 1 and the page never states more seconds than the run has.

    Raises
    ------
    ValueError
        If the KPI exceeds the run's duration (the two would not add up on a page).
    """
    t, d = float(metrics_run[key]), float(metrics_run["duration_s"])
    if not 0.0 <= t <= d * (1 + 1e-12):
        raise ValueError(f"{key} = {t:g} s is out of range; allowed range [0, duration_s = {d:g}] s")
    return t, (t / d if d > 0 else 0.0)


def saturation(metrics):
    """Time at a pump limit of the thesis's staircase (``thesis_steps``): seconds (``limit_s``), their share of the
    run (``fraction``), the run's ``duration_s``, and whether the pumps saturated at all (``seen``)."""
    th = metrics["thesis_steps"]
    t, f = share(th, "time_at_pump_limit_s")
    return {"limit_s": t, "fraction": f, "duration_s": th["duration_s"], "seen": t > 0}


CLOSE_BAR = 0.5
"""Tracking on estimated BHP is "close" to tracking on measured BHP when their largest deviations differ by at
most this, bar (the settling band)."""


def slower_but_close(max_dev_estimated, max_dev_measured, iae_estimated, iae_measured):
    """The thesis's "slower but close": largest deviations within :data:`CLOSE_BAR`, and the higher IAE on
    estimated BHP (bar, bar s)."""
    return abs(max_dev_estimated - max_dev_measured) <= CLOSE_BAR and iae_estimated >= iae_measured


def tracking(metrics):
    """Estimated against measured BHP on the same (followable) reference: IAE (bar s), their ratio, the largest
    deviations (bar) and whether they are within :data:`CLOSE_BAR` of each other (``close``; with the higher IAE
    on estimated BHP, ``slower_but_close``: the thesis's claim), time outside ±5 bar (s)."""
    e, m = metrics["estimated"], metrics["measured"]
    return {"iae_estimated": e["iae_bar_s"], "iae_measured": m["iae_bar_s"],
            "iae_ratio": e["iae_bar_s"] / m["iae_bar_s"],
            "max_dev_estimated": e["max_abs_dev_bar"], "max_dev_measured": m["max_abs_dev_bar"],
            "close": abs(e["max_abs_dev_bar"] - m["max_abs_dev_bar"]) <= CLOSE_BAR,
            "slower_but_close": slower_but_close(e["max_abs_dev_bar"], m["max_abs_dev_bar"], e["iae_bar_s"],
                                                 m["iae_bar_s"]),
            "outside_5_estimated_s": e["time_outside_5_bar_s"], "outside_5_measured_s": m["time_outside_5_bar_s"]}


def ramp_up(metrics):
    """Largest deviation on measured BHP from the main pump's ramp-up on, bar, against the thesis's 10 bar."""
    v = metrics["measured"]["max_abs_dev_after_ramp_up_bar"]
    return {"max_dev_bar": v, "above_thesis": v > THESIS_RAMP_UP_BAR}


def gated(metrics):
    """The gated run against estimated BHP throughout: max deviation, IAE and largest estimate error.

    ``smaller`` is the thesis's claim: the true deviation is smaller without BHP at low flow.
    """
    g, e = metrics["estimated_gated"], metrics["estimated"]
    return {"gated_max_dev_bar": g["max_abs_dev_bar"], "gated_iae_bar_s": g["iae_bar_s"],
            "gated_est_max_bar": g["est_max_bar"], "max_dev_bar": e["max_abs_dev_bar"], "iae_bar_s": e["iae_bar_s"],
            "est_max_bar": e["est_max_bar"], "smaller": g["max_abs_dev_bar"] < e["max_abs_dev_bar"]}


def hold(table, run_params, settle_s=100.0):
    """What the well does while the main pump stands still: level, p_out and BHP change over the hold.

    Parameters
    ----------
    table : dict
        A connection run's table (``t_s``, ``h_true_m``, ``pout_true_bar``, ``bhp_true_bar``).
    run_params : dict
        Its parameters (``conn_start_s``, ``conn_ramp_s``, ``conn_hold_s``).
    settle_s : float
        Time after the end of the ramp down at which the window starts, s.

    Returns
    -------
    dict or None
        ``from_s``, ``to_s`` (the window), ``dh_m``, ``dpout_bar``, ``dbhp_bar``
        (last sample before the restart minus first sample of the window);
        None when the run ends before the window has two samples.
    """
    if settle_s < 0:
        raise ValueError(f"settle_s = {settle_s:g} s is out of range; allowed range [0, inf) s")
    a = run_params["conn_start_s"] + run_params["conn_ramp_s"]
    b = a + run_params["conn_hold_s"]
    t = np.asarray(table["t_s"])
    i, j = int(np.searchsorted(t, a + settle_s)), int(np.searchsorted(t, b)) - 1
    if j <= i:
        return None
    d = {c: float(np.asarray(table[c])[j] - np.asarray(table[c])[i])
         for c in ("h_true_m", "pout_true_bar", "bhp_true_bar")}
    return {"from_s": float(a + settle_s), "to_s": float(b), "dh_m": d["h_true_m"],
            "dpout_bar": d["pout_true_bar"], "dbhp_bar": d["bhp_true_bar"]}


def feedforward_pairs(keys):
    """``[(run key, its feed-forward run key), ...]`` for every run that has a feed-forward twin in ``keys``."""
    keys = list(keys)
    return [(k[:-len(FF_SUFFIX)], k) for k in keys if k.endswith(FF_SUFFIX) and k[:-len(FF_SUFFIX)] in keys]


def feedforward(metrics):
    """Each run against its feed-forward twin: ``[{key, ff_key, iae, iae_ff, max_dev, max_dev_ff, better}]``.

    ``better``: the feed-forward lowers the IAE. Empty when no run has a twin.
    """
    out = []
    for k, f in feedforward_pairs(metrics):
        b, ff = metrics[k], metrics[f]
        out.append({"key": k, "ff_key": f, "iae_bar_s": b["iae_bar_s"], "iae_ff_bar_s": ff["iae_bar_s"],
                    "max_dev_bar": b["max_abs_dev_bar"], "max_dev_ff_bar": ff["max_abs_dev_bar"],
                    "better": ff["iae_bar_s"] < b["iae_bar_s"]})
    return out


def feedforward_table(metrics, labels):
    """Headers and rows of the feed-forward comparison (one row per run with a twin, by its label)."""
    headers = ["feedback", "IAE, PI [bar·s]", "IAE, PI + feed-forward [bar·s]", "max dev, PI [bar]",
               "max dev, PI + feed-forward [bar]"]
    return headers, [[labels[c["key"]], c["iae_bar_s"], c["iae_ff_bar_s"], c["max_dev_bar"], c["max_dev_ff_bar"]]
                     for c in feedforward(metrics)]


def settling_time(t, err, t_from, t_to=None, settle_bar=SETTLE_BAR):
    """Time from ``t_from`` until ``|err|`` stays within ``settle_bar`` up to ``t_to`` (default the end), s.

    None when it is still outside at the last sample before ``t_to`` (or there is no sample in the window).
    """
    t, err = np.asarray(t, float), np.asarray(err, float)
    w = (t >= t_from) & (t < (np.inf if t_to is None else t_to))
    if not w.any() or abs(err[w][-1]) > settle_bar:
        return None
    outside = np.flatnonzero(np.abs(err[w]) > settle_bar)
    return 0.0 if outside.size == 0 else float(t[w][outside[-1] + 1] - t_from)


def step_kpis(t, bhp, err, changes, settle_bar=SETTLE_BAR):
    """Settling time and overshoot after each set-point change of a tracking run.

    Parameters
    ----------
    t, bhp, err : array_like
        Times (s), true BHP and ``BHP - set point`` (bar).
    changes : sequence of (t_start, t_done, before, after)
        The changes (:func:`mpdlib.studies.control.setpoint_changes`); each is judged from ``t_done``
        (the reference at its new value) to the next change's start.
    settle_bar : float
        The settling band, bar.

    Returns
    -------
    dict
        ``settling_time_s`` (the longest over the changes; None if one never settles),
        ``settling_time_mean_s`` (over those that settle), ``unsettled_changes``, and
        ``overshoot_pct`` (the largest excursion beyond the new set point, in the direction of the change,
        as a percentage of the change, over the changes whose response starts short of the new set point --
        a saturated run still beyond it from an earlier change has no overshoot to speak of; 0 when none).
    """
    t, bhp = np.asarray(t, float), np.asarray(bhp, float)
    settle, over, unsettled = [], [0.0], 0
    for i, (_, done, before, after) in enumerate(changes):
        end = changes[i + 1][0] if i + 1 < len(changes) else np.inf
        s = settling_time(t, err, done, end, settle_bar)
        if s is None:
            unsettled += 1
        else:
            settle.append(s)
        w = (t >= done) & (t < end)
        sign = np.sign(after - before)
        if w.any() and sign * (bhp[w][0] - after) < 0:     # it starts short of the new set point
            over.append(max(0.0, float(np.max(sign * (bhp[w] - after)))) / abs(after - before) * 100.0)
    return {"settling_time_s": (max(settle) if settle and not unsettled else None),
            "settling_time_mean_s": float(np.mean(settle)) if settle else None,
            "unsettled_changes": unsettled, "overshoot_pct": float(max(over))}


TRACKING_OUTSIDE_MAX = 0.15
"""Tracking on estimated BHP with a followable reference may be outside ±2.5 bar for at most this fraction."""


def tracking_verdict(metrics, slew_up, slew_down, step_bar, every_s):
    """The tracking page's lead: why the thesis's steps saturate and how the followable reference does.

    ``slew_up``, ``slew_down`` in bar/s; ``step_bar``, ``every_s`` the thesis's steps.
    """
    th, e, m = metrics["thesis_steps"], metrics["estimated"], metrics["measured"]
    asked = step_bar / every_s
    limit_s, limit_f = share(th, "time_at_pump_limit_s")
    out_s, out_f = share(th, "time_outside_2p5_bar_s")
    e_s, e_f = share(e, "time_outside_2p5_bar_s")
    m_s, m_f = share(m, "time_outside_2p5_bar_s")
    ok = e_f <= TRACKING_OUTSIDE_MAX
    return [
        f"**The pumps can move BHP by at most {1e3 * slew_up:.1f} bar per 1000 s up and {1e3 * slew_down:.1f} bar "
        f"per 1000 s down** (the level gain times the pumps' spare flow, `mpdlib.control.slew`, on the design "
        f"model). The thesis's staircase asks for {step_bar:g} bar every {every_s:g} s, "
        f"{asked / min(slew_up, slew_down):.1f}× the slower of the two: on its run the controller's output sat at a "
        f"pump limit {100 * limit_f:.0f} % of the time ({limit_s:.0f} s) and BHP was outside ±2.5 bar "
        f"{100 * out_f:.0f} % of the time ({out_s:.0f} s). That run tests the pumps, not the controller.",
        f"**With a reference the pumps can follow** (each step a ramp at a fixed fraction of the slew rate), "
        f"estimated BHP is outside ±2.5 bar {100 * e_f:.1f} % of the time ({e_s:.0f} s; max "
        f"{e['max_abs_dev_bar']:.2f} bar, RMSE {e['rmse_bar']:.3f} bar) and measured BHP {100 * m_f:.1f} % "
        f"({m_s:.0f} s; max {m['max_abs_dev_bar']:.2f} bar): "
        f"**{'within' if ok else 'outside'} the {100 * TRACKING_OUTSIDE_MAX:.0f} % target**, on our own "
        f"high-fidelity well.",
    ]


def connection_verdict(metrics, band_bar, gate_lpm, trip_bound_bar=None, robust=(), duration_min=None):
    """The connection page's lead: the thesis's PI against the planned connection, and the trip.

    ``robust``: the robustness rows (:func:`mpdlib.studies.controlchapter.run_robustness`); ``duration_min``: the
    planned connection's length.
    """
    out = []
    th = metrics["measured"]
    out.append(f"**The thesis's PI** (60 s ramps, PI throughout): up to {th['max_abs_dev_bar']:.2f} bar off the set "
               f"point on measured BHP, outside ±2.5 bar for {th['time_outside_2p5_bar_s']:.0f} s.")
    if "planned_estimated_gated" in metrics:
        pe, pm = metrics["planned_estimated_gated"], metrics["planned_measured"]
        z = metrics["planned_estimated_gated_pi_to_zero"]
        ok = pe["max_abs_dev_bar"] <= band_bar
        out.append(f"**The planned connection on estimated BHP** (no mud pulse below {gate_lpm:g} l/min, the loop "
                   f"open below it): at most {pe['max_abs_dev_bar']:.2f} bar off, "
                   f"**{'within' if ok else 'outside'} ±{band_bar:g} bar**, on our own high-fidelity well; "
                   f"{pm['max_abs_dev_bar']:.2f} bar on measured BHP. With the PI on the estimate down to zero flow "
                   f"it is {z['max_abs_dev_bar']:.2f} bar: below the gate the estimate is up to "
                   f"{z['est_max_bar']:.1f} bar wrong, and the plan's pump flows are better than feedback on it."
                   + (f" The connection takes {duration_min:.1f} min." if duration_min is not None else "")
                   + (f" Within ±{band_bar:g} bar in {sum(r['within'] for r in robust)} of {len(robust)} runs with "
                      f"other seeds, no plan margin, a finer grid and a friction curve up to 20 % off (below)."
                      if robust else ""))
    if "trip_estimated_gated" in metrics:
        tm, te = metrics["trip_measured"], metrics["trip_estimated_gated"]
        bound = (f" The planner's model says no pump plan without warning can stay within less than "
                 f"{trip_bound_bar:.2f} bar: the friction lost when the pump stops, which no level change replaces "
                 f"in time.") if trip_bound_bar is not None else ""
        out.append(f"**A main-pump trip** (a stop with no ramp): {tm['max_abs_dev_bar']:.2f} bar on measured BHP, "
                   f"{te['max_abs_dev_bar']:.2f} bar on gated estimated BHP.{bound}")
    return out


APPROACHES = (("thesis's PI", ("measured", "estimated_gated")),
              ("thesis's PI + friction feed-forward", ("measured_ff", "estimated_gated_ff")),
              ("planned connection", ("planned_measured", "planned_estimated_gated")))
"""The connection approaches of the summary page: name, (run on measured BHP, run on gated estimated BHP)."""


def approach_rows(metrics):
    """``[[approach, max dev measured, max dev estimated, outside ±2.5 measured, outside ±2.5 estimated], ...]``
    for each approach of :data:`APPROACHES` whose two runs the chapter has (bar, s)."""
    rows = []
    for name, (m, e) in APPROACHES:
        if m in metrics and e in metrics:
            rows.append([name, metrics[m]["max_abs_dev_bar"], metrics[e]["max_abs_dev_bar"],
                         metrics[m]["time_outside_2p5_bar_s"], metrics[e]["time_outside_2p5_bar_s"]])
    return rows
