"""What the ``friction`` chapter reports from the fits of :func:`mpdlib.analysis.frictionfit.fit_family`.

* :func:`headline` -- the well's friction at the reference flow, the effective
  linear factor it gives, and the yield-stress jump at the first sampled flow;
* :func:`whole_curve_max_bar` -- a fit's largest error over the whole curve, below the fit range included;
* :func:`chapter_metrics` -- the chapter's metrics: the headline numbers and every
  fit without its curve.
"""

from dataclasses import dataclass

import numpy as np

from mpdlib.analysis.wellchapter import BothSystems, well_fields
from mpdlib.studies.schema import Schema, param
from mpdlib.units import bar_to_pa, lpm_to_m3s
from mpdlib.validate import check_positive


def headline(result, q_ref_lpm=1000.0):
    """Headline numbers of one system's :func:`~mpdlib.analysis.frictionfit.fit_family` result.

    Parameters
    ----------
    result : dict
        A ``fit_family`` result (its ``samples`` are used).
    q_ref_lpm : float
        Reference flow (l/min); the sample nearest to it is used.

    Returns
    -------
    dict
        ``friction_ref_bar`` (friction at the sample nearest ``q_ref_lpm``), ``F_a``
        (the effective linear factor ``friction / q_ref``, Pa s/m^3),
        ``first_flow_lpm`` (the smallest sampled flow above zero), ``jump_bar``
        (the friction there: the yield-stress jump) and ``linear_rank`` (1 for the
        smallest, ``len(fits)`` for the largest ``max_above_bar`` of the family).

    Raises
    ------
    ValueError
        If ``q_ref_lpm`` is not positive or no sampled flow is above zero.
    """
    check_positive("q_ref_lpm", q_ref_lpm, "l/min")
    q, fr = result["samples"]["q_lpm"], result["samples"]["friction_bar"]
    if not np.any(q > 0):
        raise ValueError(f"samples q_lpm = {q!r}: no flow above 0 l/min")
    fa = fr[np.argmin(abs(q - q_ref_lpm))]
    first = np.argmax(q > 0)
    worse = sum(f["max_above_bar"] <= result["fits"]["linear"]["max_above_bar"] for f in result["fits"].values())
    return {"friction_ref_bar": fa, "F_a": bar_to_pa(fa) / lpm_to_m3s(q_ref_lpm),
            "first_flow_lpm": q[first], "jump_bar": fr[first], "linear_rank": int(worse)}


def whole_curve_max_bar(fit):
    """The largest error of one fit of :func:`~mpdlib.analysis.frictionfit.fit_family` over the whole curve, bar:
    the larger of its errors at and above the fit range (``max_above_bar``) and below it (``max_below_bar``)."""
    return float(max(fit["max_above_bar"], fit["max_below_bar"]))


def chapter_metrics(results):
    """``{system: {"friction_at_1000_lpm_bar", "jump_at_first_flow_bar", "fits"}}`` of the chapter.

    ``results``: ``{system: fit_family(...)}``. ``fits`` holds every fit without its ``curve_bar``.
    """
    out = {}
    for s, res in results.items():
        h = headline(res, 1000.0)
        out[s] = {"friction_at_1000_lpm_bar": float(h["friction_ref_bar"]),
                  "jump_at_first_flow_bar": float(h["jump_bar"]),
                  "fits": {n: {k: v for k, v in f.items() if k != "curve_bar"} for n, f in res["fits"].items()}}
    return out


_WELL = well_fields()


@dataclass(frozen=True)
class FrictionChapter(BothSystems, Schema):
    """Parameters of the ``friction`` chapter (thesis chapter 4)."""

    KIND = "friction"

    q_max_lpm: float = param(2000.0, "highest steady main-pump flow of the curve", "l/min", lo=0.0, lo_open=True)
    n_flows: int = param(201, "flows sampled between 0 and q_max_lpm (plus a dense set below 100 l/min)", lo=10)
    fit_min_lpm: float = param(80.0, "lower end of the range where the polynomial fits are made", "l/min", lo=0.0)
    pwl_breakpoints_lpm: list = param([0.0, 10.0, 80.0, 400.0, 1000.0, 2000.0],
                                      "breakpoints of the piecewise-linear fit", "l/min", lo=0.0, kind="floats")
    n_cells: int = param(100, "control volumes of the high-fidelity well", lo=4, hi=5000)
    well: str = _WELL[0]
    well_overrides: dict = _WELL[1]
    h_agr_m: float = _WELL[2]
    h_ors_m: float = _WELL[3]
