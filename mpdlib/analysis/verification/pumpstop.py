"""A stop of the main pump, as at a pipe connection: compressibility lag and trapped pressure.

Two effects the thesis's design model does not have: the compressible mud makes
the bit flow lag the main pump, and the yield stress traps part of the friction
pressure after the pump has stopped. :func:`pump_stop_run` commands both pumps
from ``q_ref`` to zero and back (they follow at their rate limits);
:func:`pump_stop_summary` measures the lags (:func:`crossing`) and the pressure
left above the static BHP at the same riser level.
"""

import numpy as np

from mpdlib.plant.wellsim import WellSimulator
from mpdlib.plant.wellsim.config import check_system
from mpdlib.units import m3s_to_lpm, pa_to_bar
from mpdlib.validate import check_int, check_positive, check_real

SERIES_KEYS = ("t", "bhp", "p_out", "q_in", "q_out", "q_bit", "bhp_static", "p_sp", "h")
"""Columns of a :func:`pump_stop_run`: time, BHP, p_out, pump rates, bit flow (pit
conditions), static BHP at the same level (every 10 s, NaN between), standpipe, level."""


def pump_stop_run(system, n_cells, q_ref, T, t_stop, t_restart):
    """Both pumps at ``q_ref``, commanded to zero over ``[t_stop, t_restart)``, for ``T`` s in 1 s steps.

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
    sim = WellSimulator(system, n_cells=n_cells)
    sim.reset(q_ref, q_ref)
    rows = []
    for k in range(T):
        qc = 0.0 if t_stop <= k < t_restart else q_ref
        o = sim.step(1.0, qc, qc)
        st = sim.friction_curve([0.0], h=sim.h)["bhp_static"][0] if (k % 10 == 0 or k == int(t_restart) - 1) else np.nan
        rows.append((o["t"], o["bhp"], o["p_out"], o["q_in"], o["q_out"], o["w_bit"] / sim.rho_pit, st,
                     o["p_standpipe"], o["h"]))
    a = np.array(rows)
    r = {k: a[:, i] for i, k in enumerate(SERIES_KEYS)}
    ok = np.isfinite(r["bhp_static"])
    r["bhp_static_i"] = np.interp(r["t"], r["t"][ok], r["bhp_static"][ok])
    r["system"] = system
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
