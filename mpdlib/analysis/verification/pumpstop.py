"""A stop of the main pump, as at a pipe connection: compressibility lag, trapped pressure, U-tubing.

Effects the thesis's design model does not have: the compressible mud makes the
bit flow lag the main pump; the yield stress traps part of the friction pressure
after the pump has stopped; and without a drill-string valve the string U-tubes
into the annulus. :func:`pump_stop_run` commands both pumps from ``q_ref`` to zero
and back (they follow at their rate limits); :func:`pump_stop_summary` measures the
lags (:func:`crossing`) and the pressure left above the static BHP at the same riser
level; :func:`connection_cases` runs the stop with and without the valve;
:func:`trapped_sensitivity` repeats it with other regularisation widths, gel and
laminar laws.
"""

import numpy as np

from mpdlib.plant.wellsim import WellSimulator
from mpdlib.plant.wellsim.config import check_system
from mpdlib.units import lpm_to_m3s, m3s_to_lpm, pa_to_bar
from mpdlib.validate import check_int, check_positive, check_real
from mpdlib.wells import load_well
from mpdlib.wells.variants import NO_DSV, PHYSICS_VARIANTS

SERIES_KEYS = ("t", "bhp", "p_out", "q_in", "q_out", "q_bit", "bhp_static", "p_sp", "h", "drained", "dsv_open")
"""Columns of a :func:`pump_stop_run`: time, BHP, p_out, pump rates, bit flow (pit
conditions), static BHP at the same level (every 10 s, NaN between), standpipe, level,
drained length of the string, and whether a drill-string valve is open (1) or shut (0)."""


def pump_stop_run(system, n_cells, q_ref, T, t_stop, t_restart, config=None, h0=None):
    """Both pumps at ``q_ref``, commanded to zero over ``[t_stop, t_restart)``, for ``T`` s in 1 s steps.

    ``config`` (a :class:`~mpdlib.plant.wellsim.WellSimConfig`) and ``h0`` (start level, m) default
    to the simulator's.

    Returns
    -------
    dict
        One array per :data:`SERIES_KEYS` (SI; ``q_bit`` is the bit mass flow over the
        pit density), and ``bhp_static_i``: the static BHP interpolated to every second.
        The static BHP is computed every 10 s and at the last second before the restart.
    """
    system = check_system(system)
    T = check_int("T", T, lo=1)
    check_real("t_stop", t_stop, lo=0.0, hi=T, unit="s")
    check_real("t_restart", t_restart, lo=t_stop, hi=T, lo_open=True, unit="s (after t_stop)")
    sim = WellSimulator(system, n_cells=n_cells, config=config, h0=h0)
    sim.reset(q_ref, q_ref)
    rows = []
    for k in range(T):
        qc = 0.0 if t_stop <= k < t_restart else q_ref
        o = sim.step(1.0, qc, qc)
        st = sim.friction_curve([0.0], h=sim.h)["bhp_static"][0] if (k % 10 == 0 or k == int(t_restart) - 1) else np.nan
        rows.append((o["t"], o["bhp"], o["p_out"], o["q_in"], o["q_out"], o["w_bit"] / sim.rho_pit, st,
                     o["p_standpipe"], o["h"], o["string_drained_m"], float(o["dsv_open"])))
    a = np.array(rows)
    r = {k: a[:, i] for i, k in enumerate(SERIES_KEYS)}
    ok = np.isfinite(r["bhp_static"])
    r["bhp_static_i"] = np.interp(r["t"], r["t"][ok], r["bhp_static"][ok])
    r["system"] = system
    r["held_bar"] = pa_to_bar(sim.friction_curve([0.0, lpm_to_m3s(1e-3)], h=sim.h)["friction"][1])
    r["info"] = sim.info()
    return r


def crossing(t, x, level, after, falling):
    """First time after ``after`` at which ``x(t)`` crosses ``level``, by linear interpolation.

    Parameters
    ----------
    t, x : array_like
        Samples, ``t`` increasing.
    level : float
    after : float
        Only samples with ``t > after`` count.
    falling : bool
        Look for ``x`` falling below ``level`` (else rising above it).

    Raises
    ------
    ValueError
        If ``x`` does not cross ``level`` after ``after``.
    """
    t, x = np.asarray(t, dtype=float), np.asarray(x, dtype=float)
    idx = np.where((t > after) & ((x < level) if falling else (x > level)))[0]
    if idx.size == 0 or idx[0] == 0:
        raise ValueError(f"level = {level!r}: x does not cross it {'downwards' if falling else 'upwards'} "
                         f"after t = {after!r}")
    i = idx[0]
    return t[i - 1] + (level - x[i - 1]) / (x[i] - x[i - 1]) * (t[i] - t[i - 1])


def pump_stop_summary(run, q_ref, t_stop, t_restart, settle_s=60.0, ramp_window_s=120.0):
    """Lags, flow gap and trapped pressure of a :func:`pump_stop_run`.

    The lags are the delays of the bit flow behind the main pump where each passes
    half of ``q_ref``, on the way down and up. The trapped pressure is BHP minus the
    static BHP at the same level, read ``min(settle_s, (t_restart - t_zero)/2)`` s after
    the pump reached zero (``t_a``) and just before the restart (``t_end``).

    Returns
    -------
    dict
        ``lag_down_s``, ``lag_up_s``; ``gap_max_lpm`` (largest ``q_in - q_bit`` while the
        pumps ramp, up to ``ramp_window_s`` after the restart); ``t_zero``, ``t_a``,
        ``t_end`` (s); ``trapped_zero_bar``, ``trapped_a_bar``, ``trapped_end_bar``;
        ``decay_bar_per_100s``; ``q_bit_a_lpm``, ``q_bit_end_lpm``; ``standpipe_min_bar``;
        ``bhp_after_bar`` (last BHP minus the first); ``level_rise`` (m) and
        ``p_out_rise_bar`` over the stop; and ``metrics``.
    """
    check_positive("q_ref", q_ref, "m^3/s")
    s, t = run["system"], run["t"]
    half = 0.5 * q_ref
    lag_dn = crossing(t, run["q_bit"], half, t_stop, True) - crossing(t, run["q_in"], half, t_stop, True)
    lag_up = crossing(t, run["q_bit"], half, t_restart, False) - crossing(t, run["q_in"], half, t_restart, False)
    ramping = (t > t_stop) & (t < t_restart + ramp_window_s)
    dq_max = np.max(np.abs(run["q_in"] - run["q_bit"])[ramping])
    t_zero = t[np.where((t > t_stop) & (run["q_in"] == 0.0))[0][0]]
    i0 = np.searchsorted(t, t_zero)
    i1 = np.searchsorted(t, t_restart)          # last sample with the pump off is i1 - 1
    ia = np.searchsorted(t, t_zero + min(settle_s, 0.5 * (t_restart - t_zero)))
    trapped = run["bhp"] - run["bhp_static_i"]
    r = dict(lag_down_s=lag_dn, lag_up_s=lag_up, gap_max_lpm=m3s_to_lpm(dq_max), t_zero=t_zero, t_a=t[ia],
             t_end=t[i1 - 1], trapped_zero_bar=pa_to_bar(trapped[i0]), trapped_a_bar=pa_to_bar(trapped[ia]),
             trapped_end_bar=pa_to_bar(trapped[i1 - 1]),
             decay_bar_per_100s=pa_to_bar(trapped[ia] - trapped[i1 - 1]) / (t[i1 - 1] - t[ia]) * 100,
             q_bit_a_lpm=m3s_to_lpm(run["q_bit"][ia]), q_bit_end_lpm=m3s_to_lpm(run["q_bit"][i1 - 1]),
             standpipe_min_bar=pa_to_bar(np.min(run["p_sp"])), bhp_after_bar=pa_to_bar(run["bhp"][-1] - run["bhp"][0]),
             level_rise=run["h"][i1 - 1] - run["h"][0],
             p_out_rise_bar=pa_to_bar(run["p_out"][i1 - 1] - run["p_out"][0]))
    r["metrics"] = {f"pump_stop_bit_flow_lag_down_{s}_s": float(lag_dn),
                    f"pump_stop_bit_flow_lag_up_{s}_s": float(lag_up),
                    f"trapped_pressure_after_stop_{s}_bar": float(r["trapped_a_bar"]),
                    f"trapped_pressure_before_restart_{s}_bar": float(r["trapped_end_bar"]),
                    f"standpipe_min_{s}_bar": float(r["standpipe_min_bar"])}
    return r


def connection_cases(system, n_cells, q_ref, T, t_stop, t_restart, h_low, base=None):
    """The pump stop with the drill-string valve, without it, and without it at the low level ``h_low``.

    ``base``: an existing :func:`pump_stop_run` with the default configuration (the DSV), reused.

    Returns
    -------
    dict
        ``{"dsv": run, "none": run, "none_low": run}`` of :func:`pump_stop_run`; the
        first two start at the thesis level.
    """
    check_real("h_low", h_low, lo=0.0, lo_open=True, unit="m")
    none = load_well("thesis", NO_DSV[2]).wellsim_config()
    return {"dsv": base if base is not None else pump_stop_run(system, n_cells, q_ref, T, t_stop, t_restart),
            "none": pump_stop_run(system, n_cells, q_ref, T, t_stop, t_restart, config=none),
            "none_low": pump_stop_run(system, n_cells, q_ref, T, t_stop, t_restart, config=none, h0=h_low)}


def connection_summary(cases, t_restart):
    """Standpipe, drained length, level rise and trapped pressure of each :func:`connection_cases` run,
    read at the last second before the restart command ``t_restart``.

    Returns
    -------
    dict
        One dict per case: ``standpipe_rest_bar`` (just before the restart), ``standpipe_min_bar``,
        ``drained_max_m``, ``level_rise_m`` (over the stop), ``trapped_end_bar`` (BHP above static just
        before the restart), ``held_bar`` (what the yield stress can hold in the BHP), ``dsv_crack_bar``,
        ``floor_bar`` (the gas pressure above a drained string), ``standpipe_fall_100s_bar`` (over the
        last 100 s before the restart) and ``reopenings`` (times the DSV opened again while the main pump
        was at zero; 0 without a valve).
    """
    out = {}
    for k, r in cases.items():
        i1 = int(np.searchsorted(r["t"], t_restart)) - 1
        i0 = max(0, int(np.searchsorted(r["t"], r["t"][i1] - 100.0)))
        stop = (r["t"] > r["t"][0]) & (r["t"] < t_restart) & (r["q_in"] == 0.0)
        crack = r["info"]["dsv_crack"]
        out[k] = dict(standpipe_rest_bar=pa_to_bar(r["p_sp"][i1]), standpipe_min_bar=pa_to_bar(np.min(r["p_sp"])),
                      drained_max_m=float(np.max(r["drained"])), level_rise_m=float(r["h"][i1] - r["h"][0]),
                      trapped_end_bar=pa_to_bar(r["bhp"][i1] - r["bhp_static_i"][i1]), held_bar=r["held_bar"],
                      dsv_crack_bar=None if crack is None else pa_to_bar(crack),
                      floor_bar=pa_to_bar(r["info"]["p_gas"]),
                      standpipe_fall_100s_bar=pa_to_bar(r["p_sp"][i0] - r["p_sp"][i1]),
                      reopenings=int(np.sum(np.diff(r["dsv_open"][stop]) > 0.5)))
    return out


SENSITIVITY = (("default", "default: q_ε = 1 l/min, exact laminar law, no gel", {}),) + PHYSICS_VARIANTS
"""The variants of :func:`trapped_sensitivity`: key, label and well-file overrides of the thesis's well."""


def trapped_sensitivity(system, n_cells, q_ref, T, t_stop, t_restart, variants=SENSITIVITY, base=None):
    """Trapped pressure just before the restart for each variant of the regularisation, gel and law.

    ``variants``: ``(key, label, well-file overrides)`` of the thesis's well (:mod:`mpdlib.wells.variants`).
    ``base``: an existing :func:`pump_stop_run` with the default configuration, reused for a
    variant without overrides.

    Returns
    -------
    list of dict
        ``label``, ``trapped_end_bar``, ``held_bar`` (the yield capacity seen in the BHP) and
        ``bhp_after_bar`` (BHP at the end minus at the start).
    """
    rows = []
    for _, label, over in variants:
        r = (base if base is not None and not over else
             pump_stop_run(system, n_cells, q_ref, T, t_stop, t_restart, config=load_well("thesis", over).wellsim_config()))
        s = pump_stop_summary(r, q_ref, t_stop, t_restart)
        rows.append(dict(label=label, trapped_end_bar=s["trapped_end_bar"], held_bar=r["held_bar"],
                         bhp_after_bar=s["bhp_after_bar"]))
    return rows


def pump_stop_study(systems, n_cells, q_ref, T, t_stop, t_restart, h_low):
    """The well-model chapter's pump-stop runs for each system: the stop with the DSV, the connection cases and
    the trapped-pressure sensitivity, each run once (the DSV run is shared).

    Returns
    -------
    dict
        ``ramp``, ``stop``, ``conn``, ``csum``, ``sens``: ``{system: ...}`` of :func:`pump_stop_run`,
        :func:`pump_stop_summary`, :func:`connection_cases`, :func:`connection_summary` and
        :func:`trapped_sensitivity`; and ``t_stop``, ``t_restart``, ``h_low``.
    """
    ramp = {s: pump_stop_run(s, n_cells, q_ref, T, t_stop, t_restart) for s in systems}
    conn = {s: connection_cases(s, n_cells, q_ref, T, t_stop, t_restart, h_low, base=ramp[s]) for s in systems}
    return {"ramp": ramp, "stop": {s: pump_stop_summary(ramp[s], q_ref, t_stop, t_restart) for s in systems},
            "conn": conn, "csum": {s: connection_summary(conn[s], t_restart) for s in systems},
            "sens": {s: trapped_sensitivity(s, n_cells, q_ref, T, t_stop, t_restart, base=ramp[s]) for s in systems},
            "t_stop": t_stop, "t_restart": t_restart, "h_low": h_low}
