"""Parameter sweeps (mpdlib.studies.sweep): a LocalCluster sweep, resume, interrupted tables, bad inputs, local executor."""

import json
import os
import sys

import cloudpickle
import pytest
from distributed import Client, LocalCluster

from mpdlib.studies import sweep
from mpdlib.studies.estimation import run_study
from mpdlib.studies.sweep import (expand, flatten_metrics, load_table, read_rows, register_study, run_key, run_sweep,
                          summarize)

BASE = {"t_end_s": 300.0}
GRID = {"fric_std_rel": [0.01, 0.5], ("bhp_interval_s", "bhp_delay_s"): [(1.0, 0.0), (30.0, 30.0)]}
SEEDS = [3, 4]
N_RUNS = 2 * 2 * 2


def expected_runs():
    """(params, seed) of every run of the test sweep."""
    out = []
    for f in GRID["fric_std_rel"]:
        for iv, dl in GRID[("bhp_interval_s", "bhp_delay_s")]:
            for s in SEEDS:
                out.append(({**BASE, "fric_std_rel": f, "bhp_interval_s": iv, "bhp_delay_s": dl}, s))
    return out


def same_metrics(a, b):
    """Equal metric dicts, NaN/None (a non-finite metric is stored as null) counting as equal."""
    assert set(a) == set(b)
    for k in a:
        x, y = a[k], b[k]
        if x is None or y is None:
            assert x is None and y is None, k
        else:
            assert x == y, (k, x, y)


def lines(path):
    with open(path) as f:
        return f.read().splitlines()


@pytest.fixture(scope="module", autouse=True)
def pinned_code_version():
    """One code version for the whole module: rows of another one are run again on resume (tested in
    tests/test_half_written.py), and the checkout may be edited while these tests run."""
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(sweep.execute, "code_hash", lambda: "7e57c0de7e57")
        yield


@pytest.fixture(scope="module")
def client():
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0") as cluster, \
            Client(cluster) as c:
        yield c


@pytest.fixture(scope="module")
def full_table(client, tmp_path_factory):
    """The test sweep run once on the 2-worker LocalCluster."""
    path = tmp_path_factory.mktemp("sweep") / "full.jsonl"
    rep = run_sweep("estimation", path, base=BASE, grid=GRID, seeds=SEEDS, client=client)
    return path, rep


# ---------------------------------------------------------------- dask
def test_local_cluster_sweep_one_row_per_run_matching_direct_runs(full_table):
    path, rep = full_table
    assert (rep.n_runs, rep.n_skipped, rep.n_submitted, rep.n_ok, rep.n_failed) == (N_RUNS, 0, N_RUNS, N_RUNS, 0)
    rows = read_rows(path)
    assert len(rows) == N_RUNS == len({r["key"] for r in rows})
    by_run = {(json.dumps(r["params"], sort_keys=True), r["seed"]): r for r in rows}
    workers = set()
    for params, seed in expected_runs():
        r = by_run[(json.dumps(params, sort_keys=True), seed)]
        assert r["status"] == "ok" and r["error"] is None and r["study"] == "estimation"
        assert r["key"] == run_key("estimation", params, seed)
        assert r["wall_s"] > 0 and r["worker"].startswith("tcp://")
        workers.add(r["worker"])
        same_metrics(r["metrics"], flatten_metrics(run_study(**params, seed=seed).metrics))
    assert len(workers) <= 2
    # the flat view: parameters and metrics as columns
    df = load_table(path)
    assert len(df) == N_RUNS and {"fric_std_rel", "bhp_delay_s", "seed", "bhp_rmse_bar", "key"} <= set(df.columns)
    assert "outages" not in df.columns                       # a list metric is left out
    s = summarize(path, metrics=["bhp_rmse_bar"])
    assert list(s.index.names) == ["bhp_delay_s", "bhp_interval_s", "fric_std_rel"]
    assert len(s) == 4 and (s["n_ok"] == len(SEEDS)).all()


def test_rerun_submits_nothing(full_table, client):
    path, _ = full_table
    before = lines(path)
    rep = run_sweep("estimation", path, base=BASE, grid=GRID, seeds=SEEDS, client=client)
    assert (rep.n_skipped, rep.n_submitted, rep.n_ok) == (N_RUNS, 0, 0)
    assert lines(path) == before
    # also without a cluster: resume needs none when everything is done
    rep = run_sweep("estimation", path, base=BASE, grid=GRID, seeds=SEEDS, address="tcp://127.0.0.1:9")
    assert rep.n_submitted == 0


def test_interrupted_table_completes_only_missing_runs(full_table, client, tmp_path):
    full, _ = full_table
    done = lines(full)[:3]
    path = tmp_path / "partial.jsonl"
    # three rows written, then the client died in the middle of the fourth line
    path.write_text("\n".join(done) + "\n" + lines(full)[3][:40])
    with pytest.warns(RuntimeWarning, match="unreadable"):
        rep = run_sweep("estimation", path, base=BASE, grid=GRID, seeds=SEEDS,
                        address=client.scheduler.address)           # scale-out path: Client(address)
    assert (rep.n_skipped, rep.n_submitted, rep.n_ok) == (3, N_RUNS - 3, N_RUNS - 3)
    text = lines(path)
    assert text[:3] == done and len(text) == 4 + N_RUNS - 3     # kept rows, the cut line, the new rows
    with pytest.warns(RuntimeWarning):
        rows = read_rows(path)
    assert len(rows) == N_RUNS == len({r["key"] for r in rows})
    ref = {r["key"]: r for r in read_rows(full)}
    new = [r for r in rows[3:]]
    assert {r["key"] for r in new} == set(ref) - {json.loads(x)["key"] for x in done}
    for r in new:
        same_metrics(r["metrics"], ref[r["key"]]["metrics"])


def die_once(marker, x, seed):
    """A study whose first call kills its worker process."""
    if not os.path.exists(marker):
        open(marker, "w").close()
        os._exit(1)
    return {"x": x, "twice": 2 * x, "nested": {"seed": seed}, "series": [1, 2]}


def test_worker_death_loses_nothing(tmp_path):
    cloudpickle.register_pickle_by_value(sys.modules[__name__])   # the workers need not import this file
    try:
        register_study("die-once", die_once)
        marker = str(tmp_path / "died")
        path = tmp_path / "t.jsonl"
        rep = run_sweep("die-once", path, base={"marker": marker}, grid={"x": [1, 2, 3]}, n_seeds=2,
                        n_workers=2)          # the default: a LocalCluster of its own
    finally:
        cloudpickle.unregister_pickle_by_value(sys.modules[__name__])
    assert os.path.exists(marker)                           # a worker did die
    assert (rep.n_submitted, rep.n_ok, rep.n_failed) == (6, 6, 0)
    rows = read_rows(path)
    assert sorted((r["params"]["x"], r["seed"]) for r in rows) == [(x, s) for x in (1, 2, 3) for s in (0, 1)]
    assert all(r["metrics"] == {"x": r["params"]["x"], "twice": 2 * r["params"]["x"], "nested.seed": r["seed"]}
               for r in rows)


# ---------------------------------------------------------------- local executor
def test_local_executor_gives_the_same_rows(full_table, tmp_path):
    full, _ = full_table
    path = tmp_path / "local.jsonl"
    rep = run_sweep("estimation", path, base=BASE, grid=GRID, seeds=SEEDS, executor="local")
    assert (rep.n_submitted, rep.n_ok) == (N_RUNS, N_RUNS)
    ref = {r["key"]: r for r in read_rows(full)}
    rows = read_rows(path)
    assert [r["key"] for r in rows] == rep.keys                 # sequential: grid order
    assert set(ref) == set(rep.keys)
    for r in rows:
        d = ref[r["key"]]
        assert (r["params"], r["seed"], r["status"], r["study"]) == (d["params"], d["seed"], d["status"], d["study"])
        same_metrics(r["metrics"], d["metrics"])
        assert r["worker"].startswith("local:")
    assert run_sweep("estimation", path, base=BASE, grid=GRID, seeds=SEEDS, executor="local").n_submitted == 0


def test_failed_runs_are_recorded_and_retried(tmp_path):
    path = tmp_path / "c.jsonl"
    base = {"system": "agr", "t_end_s": 10.0, "wellsim_cells": 20, "warmup_s": 0.0}   # set point out of reach
    rep = run_sweep("control", path, base=base, executor="local")
    assert (rep.n_submitted, rep.n_ok, rep.n_failed) == (1, 0, 1)
    (row,) = read_rows(path)
    assert row["status"] == "failed" and row["metrics"] == {} and row["seed"] == 1
    assert row["error"].startswith("ValueError: initial set point 1680 bar is out of reach")
    assert run_sweep("control", path, base=base, executor="local").n_submitted == 1       # retried
    assert run_sweep("control", path, base=base, executor="local", retry_failed=False).n_submitted == 0
    assert len(read_rows(path)) == 2 and len(read_rows(path, latest=True)) == 1


# ---------------------------------------------------------------- keys, metrics, inputs
def test_run_key_is_stable():
    k = run_key("estimation", {"t_end_s": 1200.0, "fric_std_rel": 0.05}, 1)
    assert k == run_key("estimation", {"fric_std_rel": 0.05, "t_end_s": 1200}, 1)   # order, 1200 vs 1200.0
    assert k == "1037bd89d7a76370"                                                  # across versions
    assert k != run_key("estimation", {"t_end_s": 1200.0, "fric_std_rel": 0.05}, 2)
    assert k != run_key("control", {"t_end_s": 1200.0, "fric_std_rel": 0.05}, 1)
    assert k != run_key("estimation", {"t_end_s": 1200.0, "fric_std_rel": 0.05, "plant": "design"}, 1)


def test_flatten_metrics_keeps_scalars():
    m = {"a": 1.5, "n": 3, "b": {"c": 2.0, "d": {"e": float("nan")}}, "lst": [1, 2], "s": "x", "ok": True}
    assert flatten_metrics(m) == {"a": 1.5, "n": 3, "b.c": 2.0, "b.d.e": None, "s": "x", "ok": True}


def test_expand_order_and_seeds():
    runs = expand("estimation", BASE, GRID, seeds=SEEDS)
    assert [(r.params, r.seed) for r in runs] == expected_runs()
    assert [r.seed for r in expand("estimation", BASE, n_seeds=3)] == [0, 1, 2]
    assert [r.seed for r in expand("estimation", BASE)] == [1]


@pytest.mark.parametrize("kw, match", [
    ({"study": "nope"}, r"study = 'nope' is not allowed"),
    ({"base": {"t_end": 10.0}}, r"unknown study parameter name\(s\) \['t_end'\]"),
    ({"grid": {"fric_std": [0.1]}}, r"unknown study parameter name\(s\) \['fric_std'\]"),
    ({"study": "control", "grid": {"fric_std_rel": [0.1]}}, r"unknown control parameter name"),
    ({"grid": {"fric_std_rel": []}}, r"grid\['fric_std_rel'\] is empty"),
    ({"grid": {"fric_std_rel": 0.1}}, r"must be a list of values"),
    ({"grid": {"fric_std_rel": [0.1, 0.1]}}, r"duplicate values"),
    ({"grid": {("bhp_interval_s", "bhp_delay_s"): [(30.0,)]}}, r"must be a tuple of 2 values"),
    ({"grid": {"fric_std_rel": [0.1, -1.0]}}, r"grid point \{'fric_std_rel': -1.0\}, seed 1: fric_std_rel = -1"),
    ({"grid": {"seed": [1, 2]}}, r"seed is not a sweep parameter"),
    ({"base": {"t_end_s": 10.0}, "grid": {"t_end_s": [20.0]}}, r"both in base and on the grid"),
    ({"seeds": []}, r"seeds is empty"),
    ({"seeds": [1, 1]}, r"duplicates"),
    ({"seeds": [1], "n_seeds": 2}, r"not both"),
    ({"n_seeds": 0}, r"n_seeds = 0 is out of range"),
    ({"executor": "spark"}, r"executor = 'spark' is not allowed"),
    ({"executor": "local", "address": "tcp://x:1"}, r"only used with executor='dask'"),
])
def test_bad_inputs_raise_before_anything_runs(tmp_path, kw, match):
    path = tmp_path / "bad" / "t.jsonl"
    kw = {"study": "estimation", "base": BASE, **kw}
    with pytest.raises(ValueError, match=match):
        run_sweep(kw.pop("study"), path, **kw)
    assert not path.exists()


def test_table_is_locked_while_a_sweep_writes(tmp_path):
    t = sweep._Table(tmp_path / "t.jsonl")
    try:
        with pytest.raises(RuntimeError, match="another sweep"):
            sweep._Table(tmp_path / "t.jsonl")
    finally:
        t.close()
    sweep._Table(tmp_path / "t.jsonl").close()


# ---------------------------------------------------------------- the package's API
def test_package_reexports_the_current_studies_and_hashes_all_of_mpdlib():
    import hashlib
    from pathlib import Path

    import mpdlib
    register_study("reexport-check", die_once)
    assert "reexport-check" in sweep.STUDIES                  # follows register_study (rebinds it in .grid)
    from mpdlib.studies.sweep import STUDIES
    assert STUDIES == sweep.grid.STUDIES
    root = Path(mpdlib.__file__).resolve().parent             # the whole package, not just mpdlib/studies
    files = sorted((p for p in root.rglob("*") if p.is_file() and "__pycache__" not in p.parts
                    and not any(part.startswith(".") for part in p.relative_to(root).parts)
                    and not p.name.endswith((".pyc", ".pyo", "~"))), key=lambda p: p.relative_to(root).as_posix())
    assert any(p.suffix == ".yml" for p in files)              # its data files (the wells) count too
    h = hashlib.sha256()
    for p in files:
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    assert sweep.code_hash() == h.hexdigest()[:12]
