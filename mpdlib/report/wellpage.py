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
        ``tail``: where the standpipe ends and whether the BHP came back after
        the restart; ``limit``: the lowest standpipe pressures when they fall
        below the rig pressure, else empty.
    """
    ta, to = stop["agr"], stop["ors"]
    below_rig = min(ta["standpipe_min_bar"], to["standpipe_min_bar"]) < p0_bar
    tail = (", below the rig pressure, which a real string would not sustain (see the limitations). " if below_rig else
            " by the end of the stop and is still falling towards its value at rest (see the limitations). ")
    if max(abs(ta["bhp_after_bar"]), abs(to["bhp_after_bar"])) < 0.01:
        tail += (f"At the end of the run the BHP is back at its value before the stop, to "
                 f"{abs(ta['bhp_after_bar']):.1e} bar (AGR) and {abs(to['bhp_after_bar']):.1e} bar (ORS).")
    else:
        tail += (f"At the end of the run, {t_end - t_restart:g} s after the restart command, the BHP is still "
                 f"{ta['bhp_after_bar']:+.3f} bar (AGR) and {to['bhp_after_bar']:+.3f} bar (ORS) from its value "
                 f"before the stop.")
    limit = (f", {ta['standpipe_min_bar']:.1f} and {to['standpipe_min_bar']:.1f} bar during the pump stop"
             if below_rig else "")
    return {"tail": tail, "limit": limit}
