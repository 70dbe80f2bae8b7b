"""Metrics of an estimation run, computed from its results table (edge units).

All inputs are the columns of :func:`mpdlib.studies.estimation.run_study`'s table: times in
s, pressures in bar, flows in l/min.
"""

import numpy as np


def rmse(e):
    """Root-mean-square of the finite entries of ``e`` (NaN if none)."""
    e = np.asarray(e, dtype=float)
    e = e[np.isfinite(e)]
    return float(np.sqrt(np.mean(e ** 2))) if e.size else float("nan")


def maxabs(e):
    """Largest absolute finite entry of ``e`` (NaN if none)."""
    e = np.asarray(e, dtype=float)
    e = e[np.isfinite(e)]
    return float(np.max(np.abs(e))) if e.size else float("nan")


def steady_mask(t, flows, window_s):
    """True where every flow has been constant over the preceding ``window_s`` seconds."""
    t = np.asarray(t, dtype=float)
    flows = np.atleast_2d(np.asarray(flows, dtype=float))
    changed = np.zeros(t.size, dtype=bool)
    changed[0] = True  # the start of the run (initial transient) is not steady
    changed[1:] = np.any(np.abs(np.diff(flows, axis=1)) > 1e-9, axis=0)
    last_change = np.maximum.accumulate(np.where(changed, t, -np.inf))
    return (t - last_change) >= window_s


def settle_time(t, err, tol):
    """First time after which ``|err| < tol`` for the rest of the run (NaN if never)."""
    t = np.asarray(t, dtype=float)
    bad = ~(np.abs(np.asarray(err, dtype=float)) < tol)
    if not bad.any():
        return float(t[0])
    i = int(np.flatnonzero(bad)[-1])
    return float(t[i + 1]) if i + 1 < t.size else float("nan")


def estimation_metrics(tab, steady_window_s=120.0, flow_split_lpm=400.0, low_flow_lpm=80.0, windows=(),
                       warmup_s=300.0):
    """Headline metrics of a run (see the chapters for their meaning).

    Returns a dict: BHP error RMSE/max overall, at steady flow, above / below
    ``flow_split_lpm`` and below ``low_flow_lpm``; p_out error; final state errors;
    time for the BHP error to stay below 1 bar; and, for each window
    ``(sensor, t0, t1)`` in ``windows`` (the outages), the BHP and p_out error in it.
    The whole-run figures include the start, where the error is that of the
    initial estimate; the flow-band figures (``*_high_flow``, ``*_low_flow``,
    ``*_below_80lpm``) leave out the first ``warmup_s`` seconds, so they measure
    the model, not the initial guess.
    """
    t = tab["t_s"]
    e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    steady = steady_mask(t, [tab["q_in_lpm"], tab["q_out_lpm"], tab["q_fill_lpm"]], steady_window_s)
    after = t >= min(warmup_s, t[-1])
    hi = (tab["q_in_lpm"] >= flow_split_lpm) & after
    lo = (tab["q_in_lpm"] < flow_split_lpm) & after
    vlo = (tab["q_in_lpm"] < low_flow_lpm) & after
    m = {
        "bhp_rmse_bar": rmse(e), "bhp_max_bar": maxabs(e),
        "bhp_rmse_steady_bar": rmse(e[steady]), "bhp_max_steady_bar": maxabs(e[steady]),
        "bhp_rmse_high_flow_bar": rmse(e[hi]), "bhp_max_high_flow_bar": maxabs(e[hi]),
        "bhp_rmse_low_flow_bar": rmse(e[lo]), "bhp_max_low_flow_bar": maxabs(e[lo]),
        "bhp_rmse_below_80lpm_bar": rmse(e[vlo]), "bhp_max_below_80lpm_bar": maxabs(e[vlo]),
        "pout_rmse_bar": rmse(tab["pout_est_bar"] - tab["pout_true_bar"]),
        "t_bhp_below_1bar_s": settle_time(t, e, 1.0),
        "steady_fraction": float(np.mean(steady)),
        "h_err_final_m": float(tab["h_est_m"][-1] - tab["h_true_m"][-1]),
        "rho_err_final_kgm3": float(tab["rho_est_kgm3"][-1] - tab["rho_true_kgm3"][-1]),
    }
    ep = tab["pout_est_bar"] - tab["pout_true_bar"]
    m["outages"] = []
    for sensor, t0, t1 in windows:
        w = (t >= t0) & (t < t1)
        m["outages"].append({"sensor": sensor, "t0_s": float(t0), "t1_s": float(t1),
                             "bhp_rmse_bar": rmse(e[w]), "bhp_max_bar": maxabs(e[w]),
                             "pout_rmse_bar": rmse(ep[w]), "pout_max_bar": maxabs(ep[w])})
    fq_true = tab["fqref_true_bar"][-1]
    m["fqref_est_final_bar"] = float(tab["fqref_est_bar"][-1])
    m["fqref_std_final_bar"] = float(tab["fqref_std_bar"][-1])
    m["fqref_true_final_bar"] = float(fq_true)
    m["fqref_err_final_rel"] = float((tab["fqref_est_bar"][-1] - fq_true) / fq_true) if np.isfinite(fq_true) and fq_true else float("nan")
    return m
