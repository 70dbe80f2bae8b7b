"""Replay a finished estimation run through a fresh filter: the filter's own time per step and its covariance path.

A run of :func:`mpdlib.studies.estimation.run_study` keeps, in its results
table, everything the filter was given at each step: the flows the pumps
delivered (``q_in_lpm``, ``q_out_lpm``, ``q_fill_lpm``), the p_out sample
(``pout_meas_bar``) and the BHP sample that arrived, with its stamp
(``bhp_meas_bar``, ``bhp_meas_stamp_s``). :func:`recorded_steps` turns them back
into the arguments of :meth:`~mpdlib.estimation.fusion.DelayedFusion.step` (SI),
and :func:`replay` drives a filter built afresh by :mod:`mpdlib.studies.build`
from the run's own parameters with them. No plant and no loop bookkeeping take
part, so the time per step is the filter's (fusion and rollbacks included), and
the pass yields the full covariance, which the table does not hold. The replayed
estimate equals the run's to rounding (``tests/test_filtercompare.py``).
"""

import time
from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.studies import build
from mpdlib.studies.estimation import StudyConfig
from mpdlib.studies.profiles import make_profile
from mpdlib.validate import check_int, check_positive

__all__ = ["Replay", "recorded_steps", "fresh_fusion", "replay"]


@dataclass
class Replay:
    """What :func:`replay` returns.

    Attributes
    ----------
    s_per_step : float
        The filter's time per step, s: the best of ``repeats`` passes of fresh
        filters over the first ``n_timed`` steps.
    x : ndarray (N, n) or None
        The replayed estimate after each step, physical units (None with ``full=False``).
    P : ndarray (N, n, n) or None
        Its covariance, physical units.
    """

    s_per_step: float
    x: object = None
    P: object = None


def recorded_steps(table, dt):
    """The arguments ``(u, z_pout, arrivals)`` of every step of a run, from its results table.

    Parameters
    ----------
    table : dict
        A :func:`~mpdlib.studies.estimation.run_study` table (edge units).
    dt : float
        The run's grid step, s (turns a sample's stamp in s into its step).

    Returns
    -------
    list of tuple
        Per step: the flows ``(q_in, q_out, q_fill)`` in m^3/s, the p_out sample in
        Pa (None where none) and the list of ``(stamp step, BHP in Pa)`` that arrived.
    """
    dt = check_positive("dt", dt, "s")
    u = units.lpm_to_m3s(np.column_stack([table["q_in_lpm"], table["q_out_lpm"], table["q_fill_lpm"]]))
    zp, zb = units.bar_to_pa(table["pout_meas_bar"]), units.bar_to_pa(table["bhp_meas_bar"])
    stamp = table["bhp_meas_stamp_s"]
    return [(tuple(u[k]), zp[k] if np.isfinite(zp[k]) else None,
             [(int(round(stamp[k] / dt)), zb[k])] if np.isfinite(zb[k]) else []) for k in range(len(u))]


def fresh_fusion(cfg):
    """A new filter of study ``cfg`` (a :class:`~mpdlib.studies.estimation.StudyConfig`) in its late-sample fusion.

    Built as :func:`~mpdlib.studies.build.build_study` builds it: the design
    model of the study's well, started at the profile's first main-pump flow,
    behind the study's live-data guard.
    """
    w = build.well(cfg)
    model = build.design_model(cfg, w)
    q0 = make_profile(cfg.flow_profile, cfg.system, w.q_max, cfg.flow_scale).at(0.0)[0]
    return build.fusion(cfg, model, w, build.estimator(cfg, model, q0))


def replay(result, n_timed=600, repeats=3, full=True):
    """Drive fresh filters with a run's own inputs and samples.

    Parameters
    ----------
    result : mpdlib.studies.estimation.StudyResult
        The run (its ``params`` rebuild the filter, its ``table`` gives the steps).
    n_timed : int
        Steps timed per pass (from the start; all of them if the run is shorter).
    repeats : int
        Timed passes, each with a fresh filter; the best is kept.
    full : bool
        Also make one full pass and keep the estimate and covariance of every step.

    Returns
    -------
    Replay
    """
    n_timed = check_int("n_timed", n_timed, lo=1)
    repeats = check_int("repeats", repeats, lo=1)
    cfg = StudyConfig.from_params(**result.params)
    steps = recorded_steps(result.table, cfg.dt_s)
    timed = steps[:n_timed]
    best = np.inf
    for _ in range(repeats):
        fus = fresh_fusion(cfg)
        t0 = time.perf_counter()
        for s in timed:
            fus.step(*s)
        best = min(best, (time.perf_counter() - t0) / len(timed))
    if not full:
        return Replay(float(best))
    fus = fresh_fusion(cfg)
    x, P = [], []
    for s in steps:
        fus.step(*s)
        x.append(np.array(fus.filter.x_phys))
        P.append(np.array(fus.filter.P_phys))
    return Replay(float(best), np.array(x), np.array(P))
