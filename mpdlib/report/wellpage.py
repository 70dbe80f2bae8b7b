"""The well-model chapter's sentences and tables that depend on its numbers."""

from mpdlib.report.tables import fmt


def pump_stop_sentences(stop, t_end, t_restart, p0_bar):
    """The pump-stop paragraph's variable parts, from :func:`mpdlib.analysis.verification.pumpstop.pump_stop_summary`.

    Parameters
    ----------
    stop : dict
        ``{"agr": summary, "ors": summary}``.
    t_end, t_restart : float
        End of the run and the restart command, s.
    p0_bar : float
        The rig's (atmospheric) pressure, bar.

    Returns
    -------
    dict
        ``standpipe``: where the lowest standpipe pressure lies against the rig pressure;
        ``tail``: whether the BHP came back after the restart.
    """
    ta, to = stop["agr"], stop["ors"]
    low = min(ta["standpipe_min_bar"], to["standpipe_min_bar"])
    standpipe = ("stays above the rig pressure" if low >= p0_bar else
                 f"falls below the rig pressure ({p0_bar:g} bar), to the gas above the drained string")
    if max(abs(ta["bhp_after_bar"]), abs(to["bhp_after_bar"])) < 0.01:
        tail = (f"At the end of the run the BHP is back at its value before the stop, to "
                f"{fmt(abs(ta['bhp_after_bar']), 2)} bar (AGR) and {fmt(abs(to['bhp_after_bar']), 2)} bar (ORS).")
    else:
        tail = (f"At the end of the run, {t_end - t_restart:g} s after the restart command, the BHP is still "
                f"{ta['bhp_after_bar']:+.3f} bar (AGR) and {to['bhp_after_bar']:+.3f} bar (ORS) from its value "
                f"before the stop.")
    return {"standpipe": standpipe, "tail": tail}


CASES = {"dsv": "DSV", "none": "no valve", "none_low": "no valve, h = {h:g} m"}
"""Row labels of the connection cases (:func:`mpdlib.analysis.verification.pumpstop.connection_cases`)."""


def pump_stop_page(study, info, t_end, p0_bar):
    """Metrics, tables and glued values of the "pump stop and connection" section.

    Parameters
    ----------
    study : dict
        :func:`mpdlib.analysis.verification.pumpstop.pump_stop_study`.
    info : dict
        ``{system: WellSimulator.info()}`` (the wave transit time).
    t_end : float
        End of the runs, s.
    p0_bar : float
        The rig pressure, bar.

    Returns
    -------
    dict
        ``metrics`` (for the metrics file), ``tables`` (``{name: (headers, rows, nd)}``) and
        ``values`` (the tree glued as ``stop``).
    """
    ramp, stop, csum, sens = study["ramp"], study["stop"], study["csum"], study["sens"]
    systems, h_low = list(stop), study["h_low"]
    spread = {s: max(r["trapped_end_bar"] for r in sens[s][:3]) - min(r["trapped_end_bar"] for r in sens[s][:3])
              for s in systems}      # the first three: the default and the two smoothing widths
    metrics = {}
    for s in systems:
        metrics.update(stop[s]["metrics"])
        metrics.update({f"trapped_q_eps_spread_{s}_bar": spread[s], f"yield_capacity_in_bhp_{s}_bar": ramp[s]["held_bar"],
                        f"standpipe_min_no_dsv_{s}_bar": csum[s]["none"]["standpipe_min_bar"],
                        f"string_drained_max_low_level_{s}_m": csum[s]["none_low"]["drained_max_m"],
                        f"level_rise_low_level_{s}_m": csum[s]["none_low"]["level_rise_m"]})
    ta = stop[systems[0]]
    tables = {
        "stop.table": (["system", "bit-flow lag, stop [s]", "bit-flow lag, start [s]", "largest q_in − q_bit gap [l/min]",
                        "wave transit [s]", f"trapped at t = {ta['t_a']:g} s [bar]", "trapped before restart [bar]",
                        "yield stress can hold [bar]", "bit flow before restart [l/min]", "lowest standpipe [bar]"],
                       [[s.upper(), r["lag_down_s"], r["lag_up_s"], r["gap_max_lpm"], info[s]["wave_transit_time"],
                         r["trapped_a_bar"], r["trapped_end_bar"], ramp[s]["held_bar"], r["q_bit_end_lpm"],
                         r["standpipe_min_bar"]] for s, r in stop.items()], 3),
        "conn.table": (["system", "string end", "lowest standpipe [bar]", "standpipe before restart [bar]",
                        "longest drained string [m]", "level rise over the stop [m]", "trapped before restart [bar]"],
                       [[s.upper(), CASES[k].format(h=h_low), c["standpipe_min_bar"], c["standpipe_rest_bar"],
                         c["drained_max_m"], c["level_rise_m"], c["trapped_end_bar"]]
                        for s in systems for k, c in csum[s].items()], 4),
        "sens.table": (["variant"] + [f"{s.upper()}: {c}" for s in systems
                                      for c in ("trapped before restart [bar]", "yield capacity [bar]")],
                       [[rows[0]["label"]] + [v for r in rows for v in (r["trapped_end_bar"], r["held_bar"])]
                        for rows in zip(*(sens[s] for s in systems))], 4),
    }
    values = {**stop, "t_stop": study["t_stop"], "t_restart": study["t_restart"], "settle": ta["t_a"] - ta["t_zero"],
              "h_low": h_low, "rise_cm": {s: 100 * r["level_rise"] for s, r in stop.items()}, "conn": csum,
              "spread": spread, "held": {s: ramp[s]["held_bar"] for s in systems},
              "api": {s: sens[s][-1]["trapped_end_bar"] for s in systems},
              **pump_stop_sentences(stop, t_end, study["t_restart"], p0_bar)}
    return {"metrics": metrics, "tables": tables, "values": values}
