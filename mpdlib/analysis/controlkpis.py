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

KPIS = (("max_abs_dev_bar", "max abs(BHP − ref) [bar]", "max dev [bar]"),
        ("iae_bar_s", "IAE [bar·s]", "IAE [bar·s]"),
        ("ise_bar2_s", "ISE [bar²·s]", "ISE [bar²·s]"),
        ("time_outside_2p5_bar_s", "time outside ±2.5 bar [s]", "outside ±2.5 bar [s]"),
        ("time_outside_5_bar_s", "time outside ±5 bar [s]", "outside ±5 bar [s]"),
        ("travel_q_out_lpm", "q_out travel [l/min]", "q_out travel [l/min]"),
        ("travel_q_fill_lpm", "q_f travel [l/min]", "q_f travel [l/min]"),
        ("time_saturated_s", "time at a limit [s]", "at a limit [s]"),
        ("est_rmse_bar", "estimate RMSE [bar]", "estimate RMSE [bar]"),
        ("est_max_bar", "estimate max error [bar]", "estimate max [bar]"))
"""The KPI columns: ``(metric key, header on a chapter page, header on the summary page)``."""

RAMP_UP_KPI = ("max_abs_dev_after_ramp_up_bar", "max abs(BHP − ref) from the ramp-up on [bar]")
"""The extra column of a connection chapter, after the first."""

THESIS_RAMP_UP_BAR = 10.0
"""Thesis 8.2: more than this deviation when the main pump ramps back up after a connection, bar."""


def kpi_columns(scenario, summary=False):
    """``[(metric key, header), ...]`` of the KPI table of a chapter (or of the summary page)."""
    cols = [(k, s if summary else h) for k, h, s in KPIS]
    if scenario == "connection" and not summary:
        cols.insert(1, RAMP_UP_KPI)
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


def saturation(metrics):
    """Time at a pump limit on measured and on estimated BHP, s, and whether the pumps saturated at all."""
    meas, est = metrics["measured"]["time_saturated_s"], metrics["estimated"]["time_saturated_s"]
    return {"measured_s": meas, "estimated_s": est, "seen": meas > 0}


def tracking(metrics):
    """IAE (bar s) and time outside ±5 bar (s) on estimated against measured BHP, and the IAE ratio."""
    e, m = metrics["estimated"], metrics["measured"]
    return {"iae_estimated": e["iae_bar_s"], "iae_measured": m["iae_bar_s"],
            "iae_ratio": e["iae_bar_s"] / m["iae_bar_s"],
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
