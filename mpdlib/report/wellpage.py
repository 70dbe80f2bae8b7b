"""The well-model chapter's sentences that depend on its numbers."""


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
                f"{abs(ta['bhp_after_bar']):.1e} bar (AGR) and {abs(to['bhp_after_bar']):.1e} bar (ORS).")
    else:
        tail = (f"At the end of the run, {t_end - t_restart:g} s after the restart command, the BHP is still "
                f"{ta['bhp_after_bar']:+.3f} bar (AGR) and {to['bhp_after_bar']:+.3f} bar (ORS) from its value "
                f"before the stop.")
    return {"standpipe": standpipe, "tail": tail}
