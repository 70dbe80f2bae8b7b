"""The filter's tuning against model mismatch: a BHP model-error state and its noise, identified from rig data.

Against its own design model the thesis's filter is consistent; against a
realistic well its BHP ±2σ band is far too narrow, because nothing in it
says that eqs 3.4/3.7 are wrong. The tunings here (parameter ``tuning`` of an
estimation study) differ in what they let the filter know about that:

``thesis``
    the filter of chapter 5 as the thesis tuned it: no model-error state;
``bias``
    a BHP model-error state ``b`` (:class:`~mpdlib.model.friction.WithBias`),
    a random walk of constant intensity ``q_b``, identified by *covariance
    matching*: ``q_b`` is set so that the BHP innovations of training runs are
    as large as the filter predicts (mean normalised BHP innovation squared
    = 1; Mehra 1972, Myers and Tapley 1976);
``flow_bias``
    the same state, whose noise follows the flow
    (:class:`~mpdlib.estimation.processnoise.FlowNoise`): a Brownian motion in
    the flow of intensity ``κ`` (a flow change ``Δq`` lets the bias move by
    ``κ sqrt(|Δq|)``), a slow random walk ``q_b`` in time and a larger one
    ``q_low`` below 400 l/min, all three identified by *maximum likelihood* of
    the innovations of training runs (Mehra 1970: the innovations of the right
    model are white with the covariance the filter predicts, so their Gaussian
    log-likelihood is the criterion). A flow-correlated (Gauss-Markov in the
    flow) part can be added by hand (``bias_sigma_bar``, ``bias_qcorr_lpm``);
    fitted together with the three, it did not raise the training likelihood;
``auto``
    ``thesis`` against the design plant (where the model is right), ``flow_bias``
    against the high-fidelity well (the comparison of the ``consistency-wellsim``
    chapter is why).

Identification uses only what a rig has: the pump flows, p_out every second
and mud-pulse BHP (every 30 s, 30 s late) of training runs on the well's
nominal profile with training seeds that no chapter uses. The identified values
of the shipped wells are stored in ``mpdlib/wells/tuning.json`` by
``tools/identify_tuning.py`` (a test checks that the stored values belong to
the shipped wells as they are now). A well that is not in the file (or a shipped
well with changed fields) is identified when a study first needs it.
"""

import json
import os
from dataclasses import dataclass

import numpy as np

TUNINGS = ("auto", "thesis", "bias", "flow_bias")
"""Values of the study parameter ``tuning``."""

TRAIN_SEEDS = (9001, 9002, 9003, 9004)
"""Seeds of the training runs (no chapter uses them)."""

TRAIN = {"flow_profile": "nominal", "bhp_interval_s": 30.0, "bhp_delay_s": 30.0, "t_end_s": 3000.0,
         "estimator_kind": "ekf", "design_model": "incompressible", "friction": "linear", "fusion": "rollback",
         "plant": "wellsim", "bhp_min_flow_lpm": 0.0, "pout_outages_s": [], "bhp_outages_s": []}
"""The training runs' set-up: the nominal profile with mud-pulse BHP (what a rig has), the thesis's filter.

The noise is identified on the incompressible model and serves every design model. Identified on the
compressible model itself, it came out narrower, and its band did not hold on the held-out long BHP outage
(issue 13's closing note has the numbers), so ``tools/identify_tuning.py`` stores the incompressible model's
values; ``identify(..., design_model=...)`` can identify for another model."""

STORE = os.path.join(os.path.dirname(os.path.dirname(__file__)), "wells", "tuning.json")
"""Identified values of the shipped wells (written by ``tools/identify_tuning.py``)."""

ML_BOUNDS = {"rw_bar": (1e-4, 1.0), "kappa_bar": (1e-3, 30.0), "rw_low_bar": (1e-4, 3.0)}
"""Search box of the maximum-likelihood fit (edge units of :class:`BiasNoise`)."""

ML_START = {"rw_bar": 3e-3, "kappa_bar": 0.3, "rw_low_bar": 0.03}
"""Where the maximum-likelihood search starts."""

ML_MAXFEV = 250
"""At most this many training evaluations in the maximum-likelihood search."""

WARMUP_S = 300.0
"""Innovations of the first seconds (the initial estimate's error) are left out of the criteria."""


@dataclass(frozen=True)
class BiasNoise:
    """The model-error state's noise (:class:`~mpdlib.estimation.processnoise.FlowNoise`), edge units.

    ``rw_bar``: random walk in time, bar/sqrt(s); ``rw_low_bar``: the extra random walk below 400 l/min;
    ``sigma_bar`` and ``qcorr_lpm``: std and correlation length in the flow of the flow-correlated part
    (``flow_bias`` only). ``source`` says where the values come from.
    """

    rw_bar: float
    source: str
    kappa_bar: float = 0.0
    rw_low_bar: float = 0.0
    sigma_bar: float = 0.0
    qcorr_lpm: float = None


FLOW_PARAMS = {"rw_bar": "bias_rw_bar", "kappa_bar": "bias_flow_bar", "sigma_bar": "bias_sigma_bar",
               "qcorr_lpm": "bias_qcorr_lpm", "rw_low_bar": "bias_rw_low_bar"}
"""The noise values of ``flow_bias`` and the study parameters that set them (``bias`` has ``rw_bar`` only);
those of :data:`ML_BOUNDS` are identified, the flow-correlated pair only set by hand."""


def resolve(cfg):
    """The tuning a study runs: its ``tuning``, with ``auto`` resolved by its plant.

    ``cfg`` is a :class:`~mpdlib.studies.estimation.StudyConfig` or a dict of its parameters (a page's ``p``).
    """
    tun, plant = (cfg["tuning"], cfg["plant"]) if isinstance(cfg, dict) else (cfg.tuning, cfg.plant)
    if tun == "auto":
        return "thesis" if plant == "design" else "flow_bias"
    return tun


def has_bias(name):
    """Does tuning ``name`` (resolved) carry the BHP model-error state?"""
    return name in ("bias", "flow_bias")


def store_key(name, design_model):
    """The entry of tuning ``name`` for a design model in :data:`STORE`, e.g. ``"flow_bias/compressible"``."""
    return f"{name}/{design_model}"


_TABLE = {}


def stored_table():
    """The contents of :data:`STORE` (``{}`` without the file), read once per change of the file."""
    if not os.path.exists(STORE):
        return {}
    stamp = os.stat(STORE).st_mtime_ns
    if _TABLE.get("stamp") != stamp:
        with open(STORE) as f:
            _TABLE.update(stamp=stamp, table=json.load(f))
    return _TABLE["table"]


def unset_params(name):
    """The ``bias_*`` study parameters that tuning ``name`` does not use, at their defaults (to switch a study to it).

    ``thesis`` uses none of them; ``bias`` uses only the random walk (and the initial std); ``flow_bias`` all.
    """
    used = {"thesis": (), "bias": ("bias_rw_bar",), "flow_bias": tuple(FLOW_PARAMS.values())}[name]
    out = {par: None for par in FLOW_PARAMS.values() if par not in used}
    if name == "thesis":
        out["bias_std_bar"] = 1.0
    return out


def _stored(spec, system, name, design_model):
    entry = stored_table().get(spec.name, {})
    if entry.get("well_key") != spec.key(events=False):     # the well of normal operation: zones aside
        return None
    return entry.get(system, {}).get(store_key(name, design_model))


_IDENTIFIED = {}


def noise(cfg):
    """The model-error state's :class:`BiasNoise` of a study, or None for a tuning without one.

    The study's ``bias_*`` parameters (:data:`FLOW_PARAMS`) where given, else the stored
    values of its well (:data:`STORE`), else identified now (:func:`identify`) and
    kept for the rest of the process.
    """
    name = resolve(cfg)
    if not has_bias(name):
        return None
    from mpdlib.studies import build
    keys = {k: FLOW_PARAMS[k] for k in ML_BOUNDS} if name == "flow_bias" else {"rw_bar": "bias_rw_bar"}
    given = {k: getattr(cfg, par) for k, par in keys.items()}
    vals, source = {k: v for k, v in given.items() if v is not None}, "set by the study"
    if name == "flow_bias" and cfg.bias_sigma_bar is not None:      # the optional flow-correlated part
        vals.update(sigma_bar=cfg.bias_sigma_bar, qcorr_lpm=cfg.bias_qcorr_lpm)
        if cfg.bias_qcorr_lpm is None:
            raise ValueError(f"bias_sigma_bar = {cfg.bias_sigma_bar:g} bar needs bias_qcorr_lpm, its correlation "
                             f"length in the flow, in l/min (> 0)")
    if any(vals.get(k) is None for k in given):
        spec = build.well_spec(cfg)
        found, source = _stored(spec, cfg.system, name, cfg.design_model), f"stored in {os.path.basename(STORE)}"
        if found is None and cfg.design_model != "incompressible":
            found = _stored(spec, cfg.system, name, "incompressible")
            source += " (identified on the incompressible model)"
        if found is None:          # identified now, on the batched incompressible filter (fast)
            key = (spec.key(), cfg.system, name)
            if key not in _IDENTIFIED:
                _IDENTIFIED[key] = identify(cfg, name)
            found, source = _IDENTIFIED[key], "identified in this run (on the incompressible model)"
        if vals:
            source += ", partly set by the study"
        vals = {**{k: found[k] for k in given}, **vals}
    return BiasNoise(source=source, **{k: float(v) for k, v in vals.items()})


# --- identification -----------------------------------------------------------------------------
def innovation_stats(params, seeds=TRAIN_SEEDS, cache=None):
    """Innovation statistics of a batch of runs of study ``params``: NLL, BHP NIS and counts.

    Returns a dict: ``nll`` (the innovations' Gaussian negative log-likelihood per run,
    ``sum(log det S + y^T S^-1 y) / 2`` over the steps after :data:`WARMUP_S`),
    ``nis_bhp_mean`` (mean ``y_b^2 / S_bb`` of the BHP innovations) and ``n_bhp``.
    """
    from mpdlib.analysis.metrics import innovation_nll
    from mpdlib.studies.build import build_study
    from mpdlib.studies.estimation import StudyConfig
    from mpdlib.studies.loop import Recorder, simulate
    cfg = StudyConfig.from_params(**params)
    k0 = int(np.ceil(WARMUP_S / cfg.dt_s))
    if cfg.design_model == "incompressible" and cfg.estimator_kind == "ekf":     # all seeds in one batch
        st = build_study(cfg, cache=cache, seeds=list(seeds))
        rec = Recorder(store_P=False)
        simulate(st.plant, st.sensors, st.fusion, st.controller, st.n_steps, cfg.dt_s, rec)
        y, S = rec.innovations(k0)                       # (N, R, 2), (N, R, 2, 2)
    else:                                                # a filter the batch does not have: one run per seed
        runs = []
        for seed in seeds:
            st = build_study(cfg.replace(seed=int(seed)), cache=cache)
            rec = Recorder(store_P=False)
            simulate(st.plant, st.sensors, st.fusion, st.controller, st.n_steps, cfg.dt_s, rec)
            runs.append(rec.innovations(k0))
        y, S = (np.stack([r[i] for r in runs], axis=1) for i in (0, 1))
    nll = innovation_nll(y, S) / len(seeds)
    yb, Sb = y[..., 1], S[..., 1, 1]
    hb = np.isfinite(yb)
    return {"nll": float(nll), "nis_bhp_mean": float(np.mean(yb[hb] ** 2 / Sb[hb])), "n_bhp": int(hb.sum())}


def training_params(cfg, name, design_model="incompressible"):
    """The training runs' study parameters for tuning ``name`` of study ``cfg`` (its well and system)."""
    return {"system": cfg.system, "well": cfg.well, "well_overrides": dict(cfg.well_overrides),
            "wellsim_cells": cfg.wellsim_cells, "dt_s": cfg.dt_s, "sigma_pout_bar": cfg.sigma_pout_bar,
            "sigma_bhp_bar": cfg.sigma_bhp_bar, **TRAIN, "design_model": design_model, "tuning": name,
            "guard": "off"}   # identification sees every innovation: a gate would truncate the NIS it matches


def identify(cfg, name, seeds=TRAIN_SEEDS, cache=None, t_end_s=None, log=None, design_model="incompressible"):
    """Identify the noise of tuning ``name`` ("bias" or "flow_bias") from training runs of study ``cfg``'s well.

    ``bias``: covariance matching, the random walk ``q_b`` at which the mean
    normalised BHP innovation squared of the training runs is 1 (a root in
    ``log q_b``, :func:`scipy.optimize.brentq`). ``flow_bias``: maximum
    likelihood over the logarithms of the values of :data:`ML_BOUNDS`
    (:func:`scipy.optimize.minimize`, Nelder-Mead inside :data:`ML_BOUNDS`, at
    most :data:`ML_MAXFEV` evaluations). ``t_end_s`` shortens the training runs (tests).

    Returns a dict of the values (:class:`BiasNoise`'s names), ``criterion``, ``n_evaluations`` and, for the
    maximum likelihood, ``converged``.
    """
    from scipy.optimize import brentq, minimize
    if name not in ("bias", "flow_bias"):
        raise ValueError(f"name = {name!r}: only 'bias' and 'flow_bias' are identified")
    base = training_params(cfg, name, design_model)
    if t_end_s is not None:
        base["t_end_s"] = float(t_end_s)
    cache = {} if cache is None else cache
    n = [0]                              # training evaluations run

    seen = {}

    def stats(**v):
        key = tuple(sorted(v.items()))
        if key in seen:                  # brentq asks again for the bracket's ends
            return seen[key]
        n[0] += 1
        p = {**base, **{FLOW_PARAMS[k]: float(x) for k, x in v.items()}}
        out = seen[key] = innovation_stats(p, seeds, cache)
        if log is not None:
            log("  " + ", ".join(f"{k} = {x:.3g}" for k, x in v.items())
                + f": NLL {out['nll']:.2f}, BHP NIS {out['nis_bhp_mean']:.3f}")
        return out

    if name == "bias":
        f = lambda lr: np.log(stats(rw_bar=np.exp(lr))["nis_bhp_mean"])  # noqa: E731
        lo, hi = np.log(1e-5), np.log(1.0)
        f_lo = f(lo)
        if f_lo <= 0.0:          # the innovations are no larger than predicted even without drift
            return {"rw_bar": float(np.exp(lo)), "criterion": "covariance matching (at the floor)",
                    "n_evaluations": n[0]}
        lr = brentq(f, lo, hi, xtol=0.02)
        return {"rw_bar": float(np.exp(lr)), "criterion": "covariance matching", "n_evaluations": n[0]}
    names = tuple(ML_BOUNDS)
    x0 = np.log([ML_START[k] for k in names])
    simplex = np.vstack([x0, x0 + np.log(3.0) * np.eye(len(names))])   # a factor 3 on every value to start
    res = minimize(lambda v: stats(**dict(zip(names, np.exp(v))))["nll"], x0=x0, method="Nelder-Mead",
                   bounds=np.log([ML_BOUNDS[k] for k in names]),
                   options={"xatol": 0.05, "fatol": 0.02, "maxfev": ML_MAXFEV, "initial_simplex": simplex})
    out = {k: float(v) for k, v in zip(names, np.exp(res.x))}
    return {**out, "criterion": "maximum likelihood", "converged": bool(res.success), "n_evaluations": n[0]}
