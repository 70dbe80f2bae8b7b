"""The chapters' ``<chapter_id>.metrics.json``: plain JSON of a chapter's parameters and metrics.

Non-finite floats become ``null`` (JSON has no NaN), numpy scalars plain
numbers, tuples lists, and dict keys strings.
"""

import json
import math
import os

import numpy as np


def clean(v):
    """``v`` with every value JSON can hold: dicts (str keys), lists, finite floats or None, ints, str, bool."""
    if isinstance(v, dict):
        return {str(k): clean(x) for k, x in v.items()}
    if isinstance(v, (list, tuple, np.ndarray)):
        return [clean(x) for x in v]
    if isinstance(v, (bool, np.bool_)):
        return bool(v)
    if isinstance(v, (np.integer,)):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(v) else None
    return v


def write_metrics(out_dir, chapter_id, parameters, metrics, well=None, sort_keys=True):
    """Write ``<out_dir>/<chapter_id>.metrics.json``; return the path.

    The file holds ``{"chapter", "parameters", "metrics"}`` and, when ``well`` (the
    resolved well's fields, :meth:`mpdlib.wells.WellSpec.edge`) is given, ``"well"``.
    ``sort_keys=False`` keeps the mappings' order (where the order means something).
    """
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"{chapter_id}.metrics.json")
    doc = {"chapter": chapter_id, "parameters": parameters, "metrics": metrics}
    if well is not None:
        doc["well"] = well
    with open(path, "w") as fh:
        json.dump(clean(doc), fh, indent=2, sort_keys=sort_keys)
    return path


def _nan_for_null(v):
    if isinstance(v, dict):
        return {k: _nan_for_null(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_nan_for_null(x) for x in v]
    return float("nan") if v is None else v


def read_metrics(path):
    """A metrics file written by :func:`write_metrics`, with its metrics' ``null`` read back as NaN.

    ``null`` in ``"metrics"`` is a number the run could not give (NaN when written); the
    parameters and the well keep their ``None``.
    """
    with open(path) as fh:
        doc = json.load(fh)
    doc["metrics"] = _nan_for_null(doc.get("metrics", {}))
    return doc
