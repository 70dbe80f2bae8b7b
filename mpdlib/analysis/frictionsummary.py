"""What the ``friction`` chapter reports from the fits of :func:`mpdlib.analysis.frictionfit.fit_family`.

* :func:`headline` -- the well's friction at the reference flow, the effective
  linear factor it gives, and the yield-stress jump at the first sampled flow;
* :func:`chapter_metrics` -- the chapter's metrics: the headline numbers and every
  fit without its curve.
"""

import numpy as np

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
        ``first_flow_lpm`` (the smallest sampled flow above zero) and ``jump_bar``
        (the friction there: the yield-stress jump).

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
    return {"friction_ref_bar": fa, "F_a": bar_to_pa(fa) / lpm_to_m3s(q_ref_lpm),
            "first_flow_lpm": q[first], "jump_bar": fr[first]}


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
