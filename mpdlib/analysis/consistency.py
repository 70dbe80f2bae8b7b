"""Monte-Carlo statistics of a filter: NEES and NIS against their chi-square bands, RMSE over runs, spread.

For ``R`` independent runs of a filter whose covariance describes its errors,
the normalised estimation error squared ``e^T P^-1 e`` of each run is
chi-square with ``n`` (states) degrees of freedom, so its average over the runs,
times ``R``, is chi-square with ``R n``: the two-sided band
``chi2.ppf([tail, 1 - tail], R n) / R`` holds the average NEES with
probability ``1 - 2 tail`` (Bar-Shalom, Li and Kirubarajan, *Estimation with
Applications to Tracking and Navigation*, 5.4). The same holds for the
normalised innovation squared (NIS) with the number of measurements fused at
each step. A filter whose average NEES lies below its band is *pessimistic*
(its covariance is larger than its errors), above it *optimistic*.

:func:`nees_consistency` and :func:`nis_consistency` take plain arrays over
``(runs, steps)``; :func:`consistency` reads them from a
:class:`~mpdlib.studies.montecarlo.BatchResult`. :func:`rmse_over_runs` is the
RMSE over the runs against the filter's RMS sigma at every step,
:func:`friction_rmse` the same for the friction at 1000 l/min (Pa),
:func:`per_run_rmse` and :func:`spread` the run-to-run spread of an error.
"""

import numpy as np
from scipy.stats import chi2

from mpdlib.model.friction import Q_REF
from mpdlib.validate import check_int, check_real

TAIL = 0.025
"""Probability in each tail of the chi-square bands (two-sided 95 %)."""


def chi2_band(total_dof, n_runs, tail=TAIL):
    """``(lo, hi)``: two-sided band of a sum of chi-square variables of ``total_dof`` degrees of freedom, / ``n_runs``.

    The band of an average over ``n_runs`` runs: for the NEES of ``n`` states
    ``total_dof = n_runs * n``; for the NIS the measurements of all runs at a step.
    ``total_dof`` may be an array (one band per entry).
    """
    n_runs = check_int("n_runs", n_runs, lo=1)
    check_real("tail", tail, lo=0.0, hi=0.5, lo_open=True, hi_open=True)
    dof = np.asarray(total_dof)
    if np.any(dof <= 0):
        raise ValueError(f"total_dof = {total_dof!r}: the degrees of freedom must be positive")
    return chi2.ppf(tail, dof) / n_runs, chi2.ppf(1 - tail, dof) / n_runs


def nees_consistency(nees, t_s, n_states, after_s=300.0, tail=TAIL):
    """Average NEES over the runs against its band.

    Parameters
    ----------
    nees : ndarray (R, N)
        NEES of every run at every step (NaN entries are left out of the average).
    t_s : ndarray (N,)
        Grid times, s.
    n_states : int
        Degrees of freedom of the NEES.
    after_s : float
        The mean and the time inside the band are taken from ``after_s`` on
        (the first minutes show the one fixed initial error of every run).

    Returns
    -------
    dict
        ``anees`` (N,), ``nees_band`` ``(lo, hi)``, ``nees_mean_after_300s``,
        ``nees_inside_frac`` (fraction of the steps from ``after_s`` inside the band), ``n_states``.
    """
    nees = np.asarray(nees, dtype=float)
    R = nees.shape[0]
    anees = np.nanmean(nees, axis=0)
    lo, hi = (float(v) for v in chi2_band(R * n_states, R, tail))
    after = np.asarray(t_s) >= after_s
    if not after.any():
        raise ValueError(f"after_s = {after_s:g} s is beyond the run's end ({t_s[-1]:g} s)")
    return {"anees": anees, "nees_band": (lo, hi), "nees_mean_after_300s": float(np.nanmean(anees[after])),
            "nees_inside_frac": float(np.mean((anees[after] >= lo) & (anees[after] <= hi))), "n_states": n_states}


def nis_consistency(nis, nis_dim, tail=TAIL):
    """Average NIS over the runs against its band, step by step.

    Parameters
    ----------
    nis : ndarray (R, N)
        NIS of every run at every step, NaN where nothing was fused.
    nis_dim : ndarray (R, N)
        The number of measurements behind each NIS.

    Returns
    -------
    dict
        ``anis`` (N,: sum over the runs / R), ``nis_dims`` (N,: measurements over the
        runs), ``nis_band`` (the bands at the steps with measurements),
        ``nis_inside_frac`` (fraction of those steps inside), ``nis_mean_per_dim``
        (the NIS per measurement over everything; 1 for a consistent filter).
    """
    nis = np.asarray(nis, dtype=float)
    R = nis.shape[0]
    dims = np.nansum(nis_dim, axis=0)
    anis = np.nansum(nis, axis=0) / R
    have = dims > 0
    lo, hi = chi2_band(dims[have], R, tail) if have.any() else (np.array([]), np.array([]))
    return {"anis": anis, "nis_dims": dims, "nis_band": (lo, hi),
            "nis_inside_frac": float(np.mean((anis[have] >= lo) & (anis[have] <= hi))),
            "nis_mean_per_dim": float(np.nansum(nis) / np.nansum(nis_dim))}


def consistency(r, after_s=300.0, tail=TAIL):
    """NEES (over every state of ``r.x``) and NIS consistency of a :class:`~mpdlib.studies.montecarlo.BatchResult`.

    The union of :func:`nees_consistency` and :func:`nis_consistency`.
    """
    return {**nees_consistency(r.nees, r.t_s, r.x.shape[2], after_s, tail), **nis_consistency(r.nis, r.nis_dim, tail)}


def rmse_over_runs(err, var):
    """RMSE over the runs of ``err`` (R, N) and the filter's RMS sigma from its variances ``var`` (R, N), per step."""
    return np.sqrt(np.nanmean(np.asarray(err) ** 2, axis=0)), np.sqrt(np.nanmean(np.asarray(var), axis=0))


def state_rmse(r, name):
    """:func:`rmse_over_runs` of one state of a batch (``r.state_names``), in its SI unit."""
    if name not in r.state_names:
        raise ValueError(f"name = {name!r} is not a state; allowed {list(r.state_names)}")
    i = list(r.state_names).index(name)
    return rmse_over_runs(r.err[:, :, i], r.P_diag[:, :, i])


def friction_rmse(r):
    """:func:`rmse_over_runs` of the friction at 1000 l/min (Pa) of a batch with linear friction ``F_a q``."""
    if len(r.state_names) != 3:
        raise ValueError(f"the batch's friction has parameters {list(r.state_names[2:])}; friction_rmse needs the "
                         f"one linear factor (friction = 'linear')")
    e, s = state_rmse(r, r.state_names[2])
    return e * Q_REF, s * Q_REF


def per_run_rmse(err, mask):
    """The RMSE of each run's ``err`` (R, N) over the steps where ``mask`` (N,) is True, (R,)."""
    mask = np.asarray(mask, dtype=bool)
    if not mask.any():
        raise ValueError("mask selects no step")
    return np.sqrt(np.mean(np.asarray(err)[:, mask] ** 2, axis=1))


def spread(values, percentiles=(5, 50, 95)):
    """Percentiles of ``values`` across the runs (linear interpolation, as :func:`numpy.percentile`)."""
    return [float(v) for v in np.percentile(values, list(percentiles))]
