"""The chapters' metrics files: plain JSON out, NaN back in."""

import json
import math

import numpy as np

from mpdlib.report.metricsjson import read_metrics, write_metrics


def test_nan_is_written_as_null_and_read_back_as_nan(tmp_path):
    path = write_metrics(tmp_path, "ch", {"h_agr_m": None, "n": np.int64(3)},
                         {"runs": {"b": {"dev": float("nan")}, "a": {"dev": np.float64(1.5)}}, "v": [np.nan, 2]},
                         well={"name": "thesis", "system": None})
    raw = json.loads(open(path).read())       # strict JSON: no NaN literal
    assert raw["metrics"]["runs"]["b"]["dev"] is None and raw["parameters"]["n"] == 3
    doc = read_metrics(path)
    assert math.isnan(doc["metrics"]["runs"]["b"]["dev"]) and math.isnan(doc["metrics"]["v"][0])
    assert doc["metrics"]["runs"]["a"]["dev"] == 1.5
    assert doc["parameters"]["h_agr_m"] is None and doc["well"] == {"name": "thesis", "system": None}


def test_order_is_kept_only_when_asked(tmp_path):
    m = {"runs": {"measured": 1, "estimated": 2}}
    assert list(read_metrics(write_metrics(tmp_path, "s", {}, m))["metrics"]["runs"]) == ["estimated", "measured"]
    assert list(read_metrics(write_metrics(tmp_path, "k", {}, m, sort_keys=False))["metrics"]["runs"]) == \
        ["measured", "estimated"]
    assert "well" not in read_metrics(write_metrics(tmp_path, "w", {}, m))
