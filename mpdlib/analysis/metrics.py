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


COVERAGE_COLUMNS = {"bhp": ("bhp_est_bar", "bhp_true_bar", "bhp_std_bar"),
                    "h": ("h_est_m", "h_true_m", "h_std_m"),
                    "rho": ("rho_est_kgm3", "rho_true_kgm3", "rho_std_kgm3")}
"""The (estimate, truth, filter std) columns behind each coverage of :func:`coverage`."""


def coverage(tab, name, k=2.0, after_s=300.0, mask=None):
    """Fraction of the steps from ``after_s`` on where the true error lies inside the filter's own ``±k σ``.

    ``|estimate - truth| <= k σ`` over the columns :data:`COVERAGE_COLUMNS` ``[name]``
    of a results table; ``mask`` (optional, same length) narrows the steps
    further (e.g. to a flow band). For a consistent filter with Gaussian errors
    the ``±2σ`` coverage is 0.954. NaN when no step is selected.
    """
    if name not in COVERAGE_COLUMNS:
        raise ValueError(f"name = {name!r}; allowed {sorted(COVERAGE_COLUMNS)}")
    est, true, std = (np.asarray(tab[c], dtype=float) for c in COVERAGE_COLUMNS[name])
    t = np.asarray(tab["t_s"], dtype=float)
    sel = t >= min(after_s, t[-1])
    if mask is not None:
        sel &= np.asarray(mask, dtype=bool)
    e, s = est[sel] - true[sel], std[sel]
    ok = np.isfinite(e) & np.isfinite(s)
    return float(np.mean(np.abs(e[ok]) <= k * s[ok])) if ok.any() else float("nan")


def normalised_errors(err, P):
    """NEES ``e^T P^-1 e`` per step of errors ``err (N, m)`` with covariances ``P (N, m, m)``."""
    err, P = np.asarray(err, dtype=float), np.asarray(P, dtype=float)
    return np.einsum("ni,ni->n", err, np.linalg.solve(P, err[:, :, None])[:, :, 0])


def _present(y, S):
    """Innovations ``(..., 2)`` and covariances ``(..., 2, 2)`` with the absent rows made neutral.

    Returns ``(y, S, dim)``: absent entries of ``y`` set to 0 and their rows/columns of ``S`` to the identity,
    so the 2 x 2 quadratic form and determinant count only the measurements present (``dim`` of them).
    """
    m = np.isfinite(y)
    return (np.where(m, y, 0.0), np.where(m[..., :, None] & m[..., None, :], S, np.eye(2)), m.sum(axis=-1))


def normalised_innovations(y, S):
    """NIS ``y^T S^-1 y`` over the finite entries of innovations ``y (..., 2)`` with covariances ``S (..., 2, 2)``.

    Returns ``(nis, dim)``: NaN and 0 where no measurement was fused. The 2 x 2
    inverse is written out, so a stack of any leading shape needs no LAPACK call.
    """
    yz, Sz, dim = _present(y, S)
    a, b, c, d = Sz[..., 0, 0], Sz[..., 0, 1], Sz[..., 1, 0], Sz[..., 1, 1]
    y0, y1 = yz[..., 0], yz[..., 1]
    nis = (y0 * (d * y0 - b * y1) + y1 * (a * y1 - c * y0)) / (a * d - b * c)
    return np.where(dim > 0, nis, np.nan), dim


def innovation_nll(y, S):
    """Gaussian negative log-likelihood of innovations ``y (..., 2)`` with covariances ``S (..., 2, 2)``.

    ``sum(log det S + y^T S^-1 y + dim log 2 pi) / 2`` over the steps (and runs) with a measurement, each
    over the measurements present (Mehra 1970: the criterion of the innovations' covariance).
    """
    nis, dim = normalised_innovations(y, S)
    _, Sz, _ = _present(y, S)
    logdet = np.log(Sz[..., 0, 0] * Sz[..., 1, 1] - Sz[..., 0, 1] * Sz[..., 1, 0])
    return float(0.5 * np.sum(np.where(dim > 0, logdet + nis + dim * np.log(2 * np.pi), 0.0)))


def consistency_metrics(t_s, nees, nees_dim, nis, nis_dim, after_s=300.0, nis_bhp=None):
    """Time-averaged NEES and NIS of one run, from ``after_s`` on.

    Parameters
    ----------
    t_s : ndarray (N,)
    nees : ndarray (N,)
        NEES of the states with a truth (``nees_dim`` degrees of freedom).
    nis, nis_dim : ndarray (N,)
        NIS of each step's update and the number of measurements behind it (NaN / 0 where none).

    Returns
    -------
    dict
        ``nees_mean`` (a consistent filter: ``nees_dim``), ``nees_dim``, ``nees_inside_frac`` (steps
        inside the one-step two-sided 95 % chi-square band), ``nis_mean_per_dim`` (consistent: 1) and
        ``nis_inside_frac`` (steps with measurements inside their one-step band); with ``nis_bhp``
        (N,: the BHP innovation squared over its variance, NaN where no BHP was fused) also
        ``nis_bhp_mean`` (consistent: 1).
    """
    from scipy.stats import chi2
    t = np.asarray(t_s, dtype=float)
    after = t >= min(after_s, t[-1])
    ne = np.asarray(nees, dtype=float)[after]
    ne = ne[np.isfinite(ne)]
    lo, hi = chi2.ppf([0.025, 0.975], nees_dim)
    ni, nd = np.asarray(nis, dtype=float)[after], np.asarray(nis_dim, dtype=float)[after]
    have = np.isfinite(ni) & (nd > 0)
    nlo, nhi = chi2.ppf(0.025, nd[have]), chi2.ppf(0.975, nd[have])
    out = {"nees_mean": float(np.mean(ne)) if ne.size else float("nan"), "nees_dim": int(nees_dim),
           "nees_inside_frac": float(np.mean((ne >= lo) & (ne <= hi))) if ne.size else float("nan"),
           "nis_mean_per_dim": float(np.sum(ni[have]) / np.sum(nd[have])) if have.any() else float("nan"),
           "nis_inside_frac": float(np.mean((ni[have] >= nlo) & (ni[have] <= nhi))) if have.any() else float("nan")}
    if nis_bhp is not None:
        nb = np.asarray(nis_bhp, dtype=float)[after]
        nb = nb[np.isfinite(nb)]
        out["nis_bhp_mean"] = float(np.mean(nb)) if nb.size else float("nan")
    return out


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
    for name in COVERAGE_COLUMNS:
        m[f"{name}_coverage_2sigma"] = coverage(tab, name, 2.0, warmup_s)
    m["bhp_coverage_2sigma_high_flow"] = coverage(tab, "bhp", 2.0, warmup_s, tab["q_in_lpm"] >= flow_split_lpm)
    m["bhp_coverage_2sigma_low_flow"] = coverage(tab, "bhp", 2.0, warmup_s, tab["q_in_lpm"] < flow_split_lpm)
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


FAULT_FLAGS = {("nan", "pout"): ("pout_reason", 1), ("inf", "pout"): ("pout_reason", 1),
               ("nan", "bhp"): ("bhp_reason", 1), ("inf", "bhp"): ("bhp_reason", 1),
               ("spike", "pout"): ("pout_reason", 4), ("stuck", "pout"): ("pout_stuck", None),
               ("negative_flow", "q_in"): ("flow_flagged", None), ("negative_flow", "q_out"): ("flow_flagged", None),
               ("negative_flow", "q_fill"): ("flow_flagged", None), ("bad_stamp", "bhp"): ("packets_dropped", None)}
"""The guard's column that flags each (fault kind, sensor), and the reason code it must hold (None: any non-zero)."""

GUARD_STEP_COLUMNS = ("pout_stuck", "nis_alarm", "flow_flagged", "cov_inflated")
"""Guard columns counted as steps flagged (``<column>_steps``) by :func:`guard_metrics`."""


def guard_metrics(tab):
    """Steps with each health flag of a guarded run's table (``pout_stuck_steps``, ...; empty without a guard)."""
    return {f"{c}_steps": int(np.sum(np.asarray(tab[c]) > 0)) for c in GUARD_STEP_COLUMNS if c in tab}


def _longest_run(mask, dt):
    """Length in s of the longest stretch of consecutive True in ``mask``."""
    best = cur = 0
    for m in mask:
        cur = cur + 1 if m else 0
        best = max(best, cur)
    return float(best * dt)


def fault_metrics(tab, faults, follow_s=600.0, cover_s=120.0, clean=None):
    """Per injected fault: whether and when the guard flagged it, and the BHP error it left.

    Parameters
    ----------
    tab : dict
        A run's results table (edge units), with the guard's columns if it had one.
    faults : sequence of dict
        The faults in edge units (:meth:`mpdlib.sensors.faults.Fault.edge`).
    follow_s : float
        How long after the fault's end the BHP error is followed, s.
    cover_s : float
        How long after the fault's end the 2-sigma coverage is followed, s.
    clean : dict, optional
        The table of the same run without faults (same seed and plant), for the fault's own effect.

    Returns
    -------
    list of dict
        ``kind, sensor, t0_s, t1_s``; ``flagged``, ``first_flag_s`` and ``flag_delay_s`` (from ``t0``;
        NaN when not flagged or the run had no guard; the flag is the guard column of
        :data:`FAULT_FLAGS`); ``bhp_max_after_bar``: the largest BHP error from ``t0`` to
        ``t1 + follow_s``; ``outside_2sigma_after_flag_s``: the longest stretch with
        ``|error| > 2 sigma`` from the flag (``t0`` if none) to ``t1 + cover_s``, and
        ``bhp_coverage_2sigma_after`` over that span. With ``clean``: ``bhp_shift_max_bar``, the largest
        ``|BHP estimate - clean estimate|`` from ``t0`` to ``t1 + follow_s`` (what the fault did), and
        ``clean_outside_2sigma_s``, the clean run's longest stretch outside its own 2 sigma over the
        span of ``outside_2sigma_after_flag_s``.
    """
    t = np.asarray(tab["t_s"], dtype=float)
    dt = float(t[1] - t[0]) if t.size > 1 else 1.0
    e = np.asarray(tab["bhp_est_bar"]) - np.asarray(tab["bhp_true_bar"])
    outside = np.abs(e) > 2.0 * np.asarray(tab["bhp_std_bar"])
    out = []
    for f in faults:
        t0, t1 = float(f["t0_s"]), float(f["t1_s"])
        col, code = FAULT_FLAGS[(f["kind"], f["sensor"])]
        span = (t >= t0) & (t <= t1 + follow_s)
        first = float("nan")
        if col in tab:
            v = np.asarray(tab[col])
            hit = (t >= t0) & ((v == code) if code is not None else (v > 0))
            if hit.any():
                first = float(t[np.flatnonzero(hit)[0]])
        after = (t >= (first if np.isfinite(first) else t0)) & (t <= t1 + cover_s)
        row = {"kind": f["kind"], "sensor": f["sensor"], "t0_s": t0, "t1_s": t1,
               "flagged": bool(np.isfinite(first)), "first_flag_s": first, "flag_delay_s": first - t0,
               "bhp_max_after_bar": maxabs(e[span]),
               "outside_2sigma_after_flag_s": _longest_run(outside[after], dt),
               "bhp_coverage_2sigma_after": float(np.mean(~outside[after])) if after.any() else float("nan")}
        if clean is not None:
            row["bhp_shift_max_bar"] = maxabs(np.asarray(tab["bhp_est_bar"])[span] - np.asarray(clean["bhp_est_bar"])[span])
            ec = np.asarray(clean["bhp_est_bar"]) - np.asarray(clean["bhp_true_bar"])
            row["clean_outside_2sigma_s"] = _longest_run((np.abs(ec) > 2.0 * np.asarray(clean["bhp_std_bar"]))[after], dt)
        out.append(row)
    return out
