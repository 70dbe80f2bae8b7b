"""Reading a sweep table for analysis: flat records, a pandas DataFrame, per-grid-point summaries.

:func:`load_table` gives one DataFrame row per run (the reserved fields, then
the parameters, then the metrics as columns); :func:`summarize` gives, per grid
point, the number of ok runs and the mean and std of the metrics over the seeds.
"""

from __future__ import annotations

import json

from mpdlib.studies.sweep.execute import SweepReport
from mpdlib.studies.sweep.table import RESERVED, read_rows


def to_records(rows):
    """Flat dicts: the reserved fields, then the parameters, then the metrics.

    A metric whose name is already taken (by a parameter or a reserved field)
    is given the prefix ``"metric."``; missing metrics (failed runs) and ``null``
    values become NaN.
    """
    rows = list(rows)
    mnames = []
    for r in rows:
        mnames += [m for m in r.get("metrics", {}) if m not in mnames]
    out = []
    for r in rows:
        rec = {k: r.get(k) for k in RESERVED}
        rec.update(r.get("params", {}))
        for m in mnames:
            v = r.get("metrics", {}).get(m)
            rec[f"metric.{m}" if m in rec else m] = float("nan") if v is None else v
        out.append(rec)
    return out


def load_table(path, latest=True, study=None):
    """The table as a pandas DataFrame (one row per run; see :func:`to_records` for the columns)."""
    import pandas as pd
    rows = read_rows(path, latest=latest)
    if study is not None:
        rows = [r for r in rows if r["study"] == study]
    return pd.DataFrame.from_records(to_records(rows))


def summarize(source, by=None, metrics=None, study=None):
    """Per grid point: the number of ok runs and the mean and std over seeds of ``metrics``.

    ``source`` is a table path or a :class:`~mpdlib.studies.sweep.execute.SweepReport` (then only that
    sweep's rows). ``by`` defaults to the parameters that vary across the ok rows;
    ``metrics`` to every numeric metric. Returns a pandas DataFrame indexed by
    ``by``; ``attrs["n_failed"]`` counts the runs whose latest row failed.
    """
    import pandas as pd
    rows = source.rows() if isinstance(source, SweepReport) else read_rows(source, latest=True)
    if study is not None:
        rows = [r for r in rows if r["study"] == study]
    ok = [r for r in rows if r["status"] == "ok"]
    if not ok:
        out = pd.DataFrame()
        out.attrs["n_failed"] = len(rows)
        return out
    pnames = sorted({p for r in ok for p in r["params"]})
    df = pd.DataFrame.from_records(to_records(ok))
    if by is None:
        by = [p for p in pnames if len({json.dumps(r["params"].get(p), sort_keys=True) for r in ok}) > 1]
    if metrics is None:
        skip = set(RESERVED) | set(pnames)
        metrics = [c for c in df.columns if c not in skip and pd.api.types.is_numeric_dtype(df[c])
                   and not pd.api.types.is_bool_dtype(df[c])]
    for b in by:  # lists are not hashable: group on their JSON text
        if df[b].map(lambda v: isinstance(v, (list, dict))).any():
            df[b] = df[b].map(lambda v: json.dumps(v, sort_keys=True))
    g = df.groupby(by, sort=True, dropna=False) if by else df.groupby(lambda _: "all")
    agg = g[metrics].agg(["mean", "std"])
    agg.columns = [f"{m}_{s}" for m, s in agg.columns]
    agg.insert(0, "n_ok", g.size())
    agg.attrs["n_failed"] = len(rows) - len(ok)
    return agg
