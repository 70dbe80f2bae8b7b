"""Fits of the chapter-4 friction family to the high-fidelity well's friction curve.

The high-fidelity well (:mod:`mpdlib.plant.wellsim`) gives the steady BHP against a
steady main-pump flow; its friction is ``BHP(q) - BHP(0)`` (thesis figure 4.1).
:func:`fit_family` fits every model of :mod:`mpdlib.model.friction` to it by linear
least squares (scipy.linalg.lstsq) and reports each fit's error, above and below
the flow where the thesis says the linear model stops being valid (about
80 l/min). The ``friction`` chapter shows the result, and later chapters call
the same function, so the coefficients they use are the ones shown there.
"""

import numpy as np

from mpdlib import units
from mpdlib.registry import make_friction
from mpdlib.validate import check_positive, check_real

DEFAULT_BREAKPOINTS_LPM = (0.0, 10.0, 80.0, 400.0, 1000.0, 2000.0)
"""Breakpoints of the piecewise-linear fit (l/min): dense where the curve bends."""


def friction_samples(system, q_lpm, h=None, n_cells=100, well=None):
    """Steady BHP and friction of the high-fidelity well at flows ``q_lpm`` (l/min).

    ``well`` (a :class:`~mpdlib.wells.spec.WellSpec`, default the thesis's) gives the
    geometry, the mud and, when ``h`` is None, the level: its initial-estimate level
    where the file gives one (the thesis's 2120 / 2020 m), else its start level.

    Returns a dict with ``q_lpm``, ``bhp_bar``, ``friction_bar`` and ``bhp_static_bar``.
    """
    from mpdlib.plant.wellsim import friction_curve
    q_lpm = np.asarray(q_lpm, dtype=float)
    kw = {}
    if well is not None:
        kw = well.wellsim_kwargs(system)
        if h is None:
            h = well.reference_level(system)
    fc = friction_curve(units.lpm_to_m3s(q_lpm), system=system, h=h, n_cells=n_cells, **kw)
    return {"q_lpm": q_lpm, "bhp_bar": units.pa_to_bar(fc["bhp"]),
            "friction_bar": units.pa_to_bar(fc["friction"]),
            "bhp_static_bar": float(units.pa_to_bar(fc["bhp_static"][0]))}


def fit_family(system, q_max_lpm=2000.0, n_flows=201, fit_min_lpm=80.0,
               breakpoints_lpm=DEFAULT_BREAKPOINTS_LPM, h=None, n_cells=100, well=None):
    """Fit linear, affine, quadratic, full-quadratic and piecewise-linear friction.

    The polynomial models are fitted on ``q >= fit_min_lpm`` (the range where the
    thesis uses them); the piecewise-linear model, whose purpose is to follow the
    low-flow bend, on all ``q > 0``. Errors are reported on both ranges.

    Returns
    -------
    dict
        ``samples`` (from :func:`friction_samples`) and ``fits``: for each model
        name, ``theta`` (SI: Pa per (m^3/s)^k), ``names``, ``curve_bar`` and error
        statistics in bar, and for the linear model the effective ``F_a``.
    """
    check_positive("q_max_lpm", q_max_lpm, "l/min")
    check_real("fit_min_lpm", fit_min_lpm, lo=0.0, hi=q_max_lpm, hi_open=True, unit="l/min")
    if int(n_flows) != n_flows or n_flows < 10:
        raise ValueError(f"n_flows = {n_flows!r} must be an integer >= 10")
    # dense at low flow, where the curve bends, then uniform
    q = np.unique(np.r_[np.linspace(0.0, min(100.0, q_max_lpm), 41), np.linspace(0.0, q_max_lpm, int(n_flows))])
    s = friction_samples(system, q, h=h, n_cells=n_cells, well=well)
    q_si = units.lpm_to_m3s(q)
    F = units.bar_to_pa(s["friction_bar"])
    hi, lo = q >= fit_min_lpm, (q > 0) & (q < fit_min_lpm)
    fits = {}
    for name in ("linear", "affine", "quadratic", "full_quadratic", "piecewise"):
        bp = units.lpm_to_m3s(np.asarray(breakpoints_lpm, float)) if name == "piecewise" else None
        model = make_friction(name, bp)
        use = (q > 0) if name == "piecewise" else hi
        theta = model.fit(q_si[use], F[use])
        curve = units.pa_to_bar(np.array([model.value(qi, theta) for qi in q_si]))
        err = curve - s["friction_bar"]
        fits[name] = {
            "names": list(model.names), "theta": theta.tolist(), "curve_bar": curve,
            "rmse_above_bar": float(np.sqrt(np.mean(err[hi] ** 2))),
            "max_above_bar": float(np.max(np.abs(err[hi]))),
            "rmse_below_bar": float(np.sqrt(np.mean(err[lo] ** 2))) if lo.any() else float("nan"),
            "max_below_bar": float(np.max(np.abs(err[lo]))) if lo.any() else float("nan"),
        }
        if name == "piecewise":
            fits[name]["breakpoints_lpm"] = list(map(float, breakpoints_lpm))
    return {"system": system, "fit_min_lpm": fit_min_lpm, "samples": s, "fits": fits}
