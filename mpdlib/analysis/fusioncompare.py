"""Which reading of thesis section 6.4 did the thesis run? The fusion modes against its description.

Section 6.4 fuses BHP samples that come every 30 s and 30 s late, and says
little about how: the filter "must use one measurement and one estimated
measurement", the measurements are "estimates of the measurements, predicted
forward in time". :mod:`mpdlib.estimation.fusion` implements four readings
(``FUSION_MODES``: exact rollback, drop, fresh, and the literal ``pseudo``).
This module runs one study per mode and scores each against what section
6.4.1 reports of its results:

* "the estimated pressure is updated and given a better value each time the
  delayed measurement for the bottom hole pressure is obtained": the BHP
  estimate jumps at arrival steps, more than ``JUMP_RATIO_MIN`` times its mean
  step change elsewhere;
* "the estimated values for the mud height in the riser is lower than the
  true value": final level error < 0;
* "the value for the density of the mud is higher than the true value": final
  density error > 0;
* "the error between real and estimated pressure is zero at steady state
  flows": largest BHP error at steady flow below ``STEADY_ERR_MAX_BAR``.

Functions return plain data in the results table's edge units (bar, m,
kg/m^3, l/min, s), as :mod:`mpdlib.analysis.metrics`:

* :func:`compare_fusion` -- one row of numbers per mode (:func:`fusion_row`);
* :func:`thesis_features` -- each feature of the description as a boolean with its number;
* :func:`best_match` -- the mode(s) that match the most features.
"""

import numpy as np

from mpdlib.estimation.fusion import FUSION_MODES
from mpdlib.validate import check_choice

JUMP_RATIO_MIN = 3.0
"""An arrival counts as a BHP correction when the mean jump there exceeds this multiple of the other steps' change."""
STEADY_ERR_MAX_BAR = 0.5
"""What counts as "zero BHP error at steady flow": the largest steady-flow BHP error below this, bar.

(2.5 standard deviations of the default BHP sensor, ``sigma_bhp_bar = 0.2``.)
"""
WARMUP_S = 300.0
"""The start left out of the mean filter standard deviation, s.

(The warm-up of :func:`~mpdlib.analysis.metrics.estimation_metrics`.)
"""

ROW_KEYS = ("bhp_rmse_bar", "bhp_rmse_high_flow_bar", "bhp_coverage_2sigma", "bhp_std_mean_bar",
            "bhp_jump_arrival_bar", "bhp_jump_other_bar", "bhp_jump_ratio", "h_err_final_m", "rho_err_final_kgm3",
            "bhp_max_steady_bar", "bhp_err_ramp_down_bar", "n_bhp_arrivals", "n_rollbacks")
"""The numbers of one mode's row (:func:`fusion_row`)."""

FEATURES = {
    "arrival_corrections": ("BHP corrections at each arrival", "bhp_jump_ratio",
                            f"arrival jump / other steps' change > {JUMP_RATIO_MIN:g}", "×"),
    "h_too_low": ("h estimated too low", "h_err_final_m", "final h error < 0 m", "m"),
    "rho_too_high": ("ρ_a too high", "rho_err_final_kgm3", "final ρ_a error > 0 kg/m³", "kg/m³"),
    "zero_steady_error": ("zero BHP error at steady flow", "bhp_max_steady_bar",
                          f"max steady-flow BHP error < {STEADY_ERR_MAX_BAR:g} bar", "bar"),
}
"""The features of section 6.4.1's description: ``id -> (label, row key of its number, criterion, its unit)``."""


def _finite(v):
    return v is not None and np.isfinite(v)


def arrival_jumps(tab):
    """Mean ``|bhp_est[k] - bhp_est[k-1]|`` at arrival steps and at all other steps, bar.

    Arrival steps are those ``k >= 1`` where ``bhp_meas_bar`` is finite (a BHP
    sample reached the rig at ``t_k``, whatever the fusion did with it). NaN
    where there is no such step.
    """
    est = np.asarray(tab["bhp_est_bar"], dtype=float)
    arrived = np.isfinite(np.asarray(tab["bhp_meas_bar"], dtype=float))[1:]
    d = np.abs(np.diff(est))
    mean = lambda a: float(np.mean(a)) if a.size else float("nan")  # noqa: E731
    return mean(d[arrived]), mean(d[~arrived])


def ramp_down_steps(tab, tol_lpm=1e-6):
    """Boolean mask of the ramp-down to the run's lowest main-pump flow.

    The steps from the last step before the first time ``q_in_lpm`` reaches its
    minimum at which the flow was still falling, up to that time: the steps
    ``k`` whose ``q_in`` fell since step ``k - 1``, going back from the minimum
    while it keeps falling. All False when the lowest flow is not reached by a
    fall (e.g. a constant flow).
    """
    q = np.asarray(tab["q_in_lpm"], dtype=float)
    i = int(np.flatnonzero(q <= np.min(q) + tol_lpm)[0])
    j = i
    while j > 0 and q[j - 1] > q[j] + tol_lpm:
        j -= 1
    mask = np.zeros(q.size, dtype=bool)
    mask[j + 1:i + 1] = True
    return mask


def fusion_row(result):
    """The numbers of one run for the comparison (keys :data:`ROW_KEYS`), from its table and metrics.

    Parameters
    ----------
    result : mpdlib.studies.estimation.StudyResult

    Returns
    -------
    dict
        ``bhp_rmse_bar``, ``bhp_rmse_high_flow_bar``, ``bhp_max_steady_bar``,
        ``h_err_final_m``, ``rho_err_final_kgm3`` (the run's metrics);
        ``bhp_coverage_2sigma`` (the metrics', else
        :func:`mpdlib.analysis.metrics.coverage`); ``bhp_std_mean_bar`` (the
        filter's own BHP standard deviation, mean after :data:`WARMUP_S`);
        ``bhp_jump_arrival_bar``, ``bhp_jump_other_bar`` and their ratio
        ``bhp_jump_ratio`` (:func:`arrival_jumps`); ``bhp_err_ramp_down_bar``,
        the mean signed BHP error over :func:`ramp_down_steps`; and the run's
        ``n_bhp_arrivals`` and ``n_rollbacks``.
    """
    tab, m = result.table, result.metrics
    cov = m.get("bhp_coverage_2sigma")
    if cov is None:
        from mpdlib.analysis.metrics import coverage
        cov = coverage(tab, "bhp")
    jump_a, jump_o = arrival_jumps(tab)
    err = np.asarray(tab["bhp_est_bar"], dtype=float) - np.asarray(tab["bhp_true_bar"], dtype=float)
    ramp = ramp_down_steps(tab)
    t = np.asarray(tab["t_s"], dtype=float)
    std = np.asarray(tab["bhp_std_bar"], dtype=float)[t >= min(WARMUP_S, t[-1])]
    return {
        "bhp_rmse_bar": float(m["bhp_rmse_bar"]), "bhp_rmse_high_flow_bar": float(m["bhp_rmse_high_flow_bar"]),
        "bhp_coverage_2sigma": float(cov), "bhp_std_mean_bar": float(np.mean(std)),
        "bhp_jump_arrival_bar": jump_a, "bhp_jump_other_bar": jump_o,
        "bhp_jump_ratio": jump_a / jump_o if _finite(jump_a) and _finite(jump_o) and jump_o > 0 else float("nan"),
        "h_err_final_m": float(m["h_err_final_m"]), "rho_err_final_kgm3": float(m["rho_err_final_kgm3"]),
        "bhp_max_steady_bar": float(m["bhp_max_steady_bar"]),
        "bhp_err_ramp_down_bar": float(np.mean(err[ramp])) if ramp.any() else float("nan"),
        "n_bhp_arrivals": int(m.get("n_bhp_arrivals", int(np.isfinite(tab["bhp_meas_bar"]).sum()))),
        "n_rollbacks": int(m.get("n_rollbacks", 0)),
    }


def compare_fusion(params, modes=FUSION_MODES, cache=None):
    """Run the study ``params`` once per fusion mode and return each run's :func:`fusion_row`.

    Parameters
    ----------
    params : dict
        Parameters of :func:`mpdlib.studies.estimation.run_study` (edge units),
        without ``fusion``: this function sets it.
    modes : sequence of str
        Fusion modes (:data:`mpdlib.estimation.fusion.FUSION_MODES`), each at most once.
    cache : dict, optional
        Passed to every run, so a high-fidelity well is recorded once and replayed
        (:mod:`mpdlib.plant.cache`).

    Returns
    -------
    dict
        ``{mode: row}`` in the order of ``modes``.
    """
    from mpdlib.studies.estimation import run_study
    if not isinstance(params, dict):
        raise ValueError(f"params = {params!r} must be a dict of run_study parameters")
    if "fusion" in params:
        raise ValueError(f"params holds fusion = {params['fusion']!r}; compare_fusion sets it per mode: "
                         f"leave it out and pass modes (allowed {sorted(FUSION_MODES)})")
    modes = list(modes)
    if not modes:
        raise ValueError(f"modes = []; give at least one of {sorted(FUSION_MODES)}")
    for mode in modes:
        check_choice("fusion", mode, FUSION_MODES)
    if len(set(modes)) != len(modes):
        raise ValueError(f"modes = {modes!r} names a mode twice; each mode at most once")
    return {mode: fusion_row(run_study(**{**params, "fusion": mode}, cache=cache)) for mode in modes}


def thesis_features(row):
    """Score one mode's row against section 6.4.1's description (see the module docstring).

    Returns
    -------
    dict
        ``{feature id: {"label", "criterion", "key", "value", "unit", "match"}}`` for
        every feature of :data:`FEATURES`, in that order: ``value`` is the
        row's number behind the feature (float, NaN when the run has none) and
        ``match`` whether it meets the criterion (False for NaN).
    """
    out = {}
    for fid, (label, key, criterion, unit) in FEATURES.items():
        v = row.get(key)
        v = float("nan") if v is None else float(v)
        if not np.isfinite(v):
            ok = False
        elif fid == "arrival_corrections":
            ok = v > JUMP_RATIO_MIN
        elif fid == "h_too_low":
            ok = v < 0.0
        elif fid == "rho_too_high":
            ok = v > 0.0
        else:
            ok = v < STEADY_ERR_MAX_BAR
        out[fid] = {"label": label, "criterion": criterion, "key": key, "value": v, "unit": unit, "match": bool(ok)}
    return out


def best_match(results):
    """The mode(s) whose runs match the most features of the thesis's description.

    Parameters
    ----------
    results : dict
        ``{mode: row}`` (:func:`compare_fusion`).

    Returns
    -------
    dict
        ``modes`` (the best modes, in the order of ``results``), ``n_matched``
        (their number of matched features), ``n_features`` and ``counts``
        (``{mode: matched features}``).
    """
    if not results:
        raise ValueError("results = {}: no mode to score; give {mode: row} of compare_fusion")
    counts = {mode: sum(f["match"] for f in thesis_features(row).values()) for mode, row in results.items()}
    top = max(counts.values())
    return {"modes": [m for m, c in counts.items() if c == top], "n_matched": int(top),
            "n_features": len(FEATURES), "counts": counts}
