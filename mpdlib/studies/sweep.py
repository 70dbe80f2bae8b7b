"""Parameter sweeps over a study, on ``dask.distributed`` or sequentially, into one resumable table.

A sweep is a study (a name from :data:`STUDIES`, e.g. ``"estimation"`` for
:func:`mpdlib.studies.estimation.run_study` or ``"control"`` for
:func:`mpdlib.studies.control.run_control`), base parameters, a grid and a list of
seeds. Every (grid point, seed) is one *run*::

    from mpdlib.studies.sweep import run_sweep, load_table, summarize
    rep = run_sweep("estimation", "build/sweeps/fric.jsonl",
                    base={"t_end_s": 1200.0},
                    grid={"fric_std_rel": [1e-3, 0.05, 0.5],
                          ("bhp_interval_s", "bhp_delay_s"): [(1.0, 0.0), (30.0, 30.0)]},
                    n_seeds=3)
    print(summarize(rep.path, metrics=["bhp_rmse_bar"]))

The grid is the full Cartesian product of its axes. An axis is a parameter name
with a list of values, or a tuple of names with a list of equally long value
tuples (the names move together: a *zipped* axis, as for an interval and its
delay above).

Executors
---------
``executor="dask"`` (the default) runs the runs on ``dask.distributed``: on the
given ``client``, on the scheduler at ``address`` (``Client(address)``; its
workers must be able to import :mod:`mpdlib`), or else on a fresh
``LocalCluster`` of ``n_workers`` processes (default: the cores this process
may use, at most one per pending run) with one thread each, which is closed
afterwards. ``executor="local"`` runs them one after another in this process,
for environments without dask or a cluster. Both share the table and resume
logic below and write the same rows.

The table
---------
One JSON-lines file (``path``), one line per finished run, appended as soon as
the run completes (in completion order), flushed and ``fsync``-ed, so a run that
finished is on disk even when a worker, the scheduler or this client dies
afterwards. The file is append-only; a line cut short by a crash is skipped on
reading (with a warning) and the next append starts on a fresh line. Each line
is a JSON object with

``key``
    the run key: a 16-hex-digit SHA-256 of the study name, the parameters (base
    merged with the grid point, as given: a default spelled out gives another
    key; whole-valued floats hash like ints, so ``1200`` and ``1200.0`` agree) and
    the seed;
``study``, ``seed``, ``params``
    the study, the seed and the parameters as given (without the seed);
``status``
    ``"ok"`` or ``"failed"``;
``metrics``
    the run's scalar metrics, nested dicts flattened with ``"."``
    (``{"a": {"b": 1}}`` gives ``"a.b"``), non-scalars (lists, arrays) left out,
    non-finite values as ``null``; empty for a failed run;
``error``
    ``null``, or for a failed run the exception as ``"Type: message"`` followed by
    the last lines of its traceback;
``wall_s``, ``worker``, ``finished_utc``, ``code``
    the run's wall time on its worker, the worker (dask address, or
    ``local:<host>:<pid>``), when it finished, and a short hash of the mpdlib
    sources of the client that wrote the row (informational: resume does not
    look at it, so delete the table after changing the model).

Resume: a run whose key already has an ``ok`` row in the table is not run again.
Failed runs are recorded but **not** counted as done: the next call runs them
again (a worker lost to a crash is the usual cause), unless
``retry_failed=False``, which counts a failed row as done. A key can therefore
have several rows; :func:`read_rows` with ``latest=True`` keeps, per key, the
last ``ok`` row, or the last row when none is ok.

While a sweep runs, it holds an exclusive lock on the table (``flock``), so two
sweeps cannot write the same file at once.

Validation happens before anything is submitted: an unknown study name, an
unknown parameter name (the study's configuration is built for every run, e.g.
:meth:`mpdlib.studies.estimation.StudyConfig.from_params`, so a bad value is refused too),
an empty list of values, duplicate values or seeds, or ``seed`` given as a
parameter raise :class:`ValueError`.
"""

from __future__ import annotations

import contextlib
import hashlib
import importlib
import itertools
import json
import math
import os
import socket
import time
import traceback
import warnings
from dataclasses import dataclass, field
from datetime import datetime, timezone
from numbers import Integral, Real
from pathlib import Path

import numpy as np

from mpdlib.validate import check_choice, check_int

try:  # POSIX advisory lock on the table; not available on Windows
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

EXECUTORS = ("dask", "local")
RESERVED = ("key", "study", "status", "seed", "error", "wall_s", "worker", "finished_utc", "code")


# --------------------------------------------------------------------------- studies
@dataclass(frozen=True)
class Study:
    """A sweepable study.

    ``run(**params)`` returns an object with a ``metrics`` dict (like
    :class:`~mpdlib.studies.estimation.StudyResult`) or the metrics dict itself.
    ``config(**params)`` builds the study's configuration and raises
    :class:`ValueError` for unknown names or bad values; ``None`` skips that
    check. Both must be importable by the workers (module-level functions);
    cloudpickle ships functions defined in a notebook or script by value.
    """

    name: str
    run: object
    config: object = None


def _lazy(module, attr):
    def get():
        return getattr(importlib.import_module(module), attr)
    return get


# name -> (run, config) loaders, imported on first use
_BUILTIN = {
    "estimation": (_lazy("mpdlib.studies.estimation", "run_study"), _lazy("mpdlib.studies.estimation", "StudyConfig")),
    "control": (_lazy("mpdlib.studies.control", "run_control"), _lazy("mpdlib.studies.control", "ControlConfig")),
}
_REGISTERED = {}

#: The study names :func:`run_sweep` knows (more with :func:`register_study`).
STUDIES = tuple(_BUILTIN)


def register_study(name, run, config=None):
    """Make ``name`` a study for :func:`run_sweep` in this process; see :class:`Study`."""
    global STUDIES
    if not isinstance(name, str) or not name:
        raise ValueError(f"study name {name!r} must be a non-empty string")
    if not callable(run) or (config is not None and not callable(config)):
        raise ValueError(f"study {name!r}: run and config must be callables")
    _REGISTERED[name] = Study(name, run, config)
    STUDIES = tuple(_BUILTIN) + tuple(n for n in _REGISTERED if n not in _BUILTIN)


def get_study(study):
    """The :class:`Study` for a name in :data:`STUDIES` (a :class:`Study` is returned as is)."""
    if isinstance(study, Study):
        return study
    if study in _REGISTERED:
        return _REGISTERED[study]
    check_choice("study", study, STUDIES)
    run, cfg = _BUILTIN[study]
    cfg = cfg()
    return Study(study, run(), getattr(cfg, "from_params", cfg))


# --------------------------------------------------------------------------- runs
def _canon(v, name):
    """JSON-ready form of a parameter value for the key (whole floats as ints)."""
    if v is None or isinstance(v, (bool, str, np.bool_)):
        return bool(v) if isinstance(v, np.bool_) else v
    if isinstance(v, Integral):
        return int(v)
    if isinstance(v, Real):
        f = float(v)
        return int(f) if math.isfinite(f) and f.is_integer() and abs(f) < 2 ** 53 else f
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_canon(x, name) for x in v]
    if isinstance(v, dict):
        return {str(k): _canon(x, name) for k, x in sorted(v.items(), key=lambda kv: str(kv[0]))}
    raise ValueError(f"parameter {name} = {v!r}: sweep parameters must be numbers, strings, booleans, None "
                     f"or lists/dicts of them")


def _plain(v):
    """JSON-ready form of a value as given (numpy scalars and arrays to Python; NaN/inf to None)."""
    if isinstance(v, np.bool_):
        return bool(v)
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, (float, np.floating)):
        return float(v) if math.isfinite(float(v)) else None
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_plain(x) for x in v]
    if isinstance(v, dict):
        return {str(k): _plain(x) for k, x in v.items()}
    return v


def run_key(study, params, seed):
    """Stable key of one run: 16 hex digits of SHA-256 over (study, parameters, seed)."""
    name = study.name if isinstance(study, Study) else study
    doc = {"study": name, "params": {k: _canon(v, k) for k, v in params.items()}, "seed": int(seed)}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Run:
    """One (grid point, seed) of a sweep."""

    key: str
    study: str
    params: dict
    seed: int


def _axes(grid):
    """The grid as a list of (names, list of value tuples); checks the axes."""
    if grid is None:
        return []
    if not isinstance(grid, dict):
        raise ValueError(f"grid = {grid!r} must be a dict of parameter name -> list of values")
    axes, seen = [], set()
    for names, values in grid.items():
        zipped = isinstance(names, tuple)
        names_t = names if zipped else (names,)
        if not names_t or not all(isinstance(n, str) and n for n in names_t):
            raise ValueError(f"grid axis {names!r}: a parameter name or a tuple of names is needed")
        for n in names_t:
            if n in seen:
                raise ValueError(f"grid parameter {n!r} appears on more than one axis")
            seen.add(n)
        if isinstance(values, (str, bytes, dict)) or not hasattr(values, "__iter__"):
            raise ValueError(f"grid[{names!r}] = {values!r} must be a list of values")
        values = list(values)
        if not values:
            raise ValueError(f"grid[{names!r}] is empty; give at least one value")
        if zipped:
            rows = []
            for v in values:
                if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__") or len(list(v)) != len(names_t):
                    raise ValueError(f"grid[{names!r}]: value {v!r} must be a tuple of {len(names_t)} values, "
                                     f"one per name")
                rows.append(tuple(v))
        else:
            rows = [(v,) for v in values]
        canon = [json.dumps(_canon(list(r), str(names)), sort_keys=True) for r in rows]
        dup = sorted({c for c in canon if canon.count(c) > 1})
        if dup:
            raise ValueError(f"grid[{names!r}] has duplicate values {dup}")
        axes.append((names_t, rows))
    return axes


def _seeds(seeds, n_seeds):
    if seeds is not None and n_seeds is not None:
        raise ValueError("give seeds or n_seeds, not both")
    if n_seeds is not None:
        n = check_int("n_seeds", n_seeds, lo=1)
        return list(range(n))
    if seeds is None:
        return [1]
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
        raise ValueError(f"seeds = {seeds!r} must be a list of integers")
    seeds = [check_int("seed", s, lo=0) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty; give at least one seed (or n_seeds)")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds = {seeds} has duplicates")
    return seeds


def expand(study, base=None, grid=None, seeds=None, n_seeds=None, validate=True):
    """The runs of a sweep, in grid order (last axis fastest, seeds innermost), validated.

    ``seeds``: a list of integers; or ``n_seeds`` = N for seeds 0..N-1; neither
    gives the single seed 1 (the studies' default). With ``validate`` the
    study's configuration is built for every run, so unknown names and bad
    values raise :class:`ValueError` (naming the run) before anything runs.
    """
    st = get_study(study)
    base = {} if base is None else base
    if not isinstance(base, dict) or not all(isinstance(k, str) for k in base):
        raise ValueError(f"base = {base!r} must be a dict of parameter name -> value")
    axes = _axes(grid)
    clash = sorted(set(base) & {n for names, _ in axes for n in names})
    if clash:
        raise ValueError(f"parameter(s) {clash} are both in base and on the grid")
    if "seed" in base or any("seed" in names for names, _ in axes):
        raise ValueError("seed is not a sweep parameter; give seeds=[...] or n_seeds=N")
    seed_list = _seeds(seeds, n_seeds)
    runs = []
    for combo in itertools.product(*[rows for _, rows in axes]):
        params = dict(base)
        for (names, _), values in zip(axes, combo):
            params.update(zip(names, values))
        for k, v in params.items():
            _canon(v, k)
        if validate and st.config is not None:
            for seed in seed_list:
                try:
                    st.config(**params, seed=seed)
                except ValueError as e:
                    point = {k: params[k] for names, _ in axes for k in names}
                    raise ValueError(f"study {st.name!r}, grid point {point}, seed {seed}: {e}") from None
        for seed in seed_list:
            runs.append(Run(run_key(st.name, params, seed), st.name, params, seed))
    return runs


# --------------------------------------------------------------------------- one run (on a worker)
def flatten_metrics(metrics, prefix=""):
    """Scalar entries of a (nested) metrics dict, keys joined with ``"."``; non-finite as None."""
    out = {}
    for k, v in metrics.items():
        name = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(flatten_metrics(v, name + "."))
        elif isinstance(v, (bool, np.bool_)):
            out[name] = bool(v)
        elif isinstance(v, (Integral, np.integer)):
            out[name] = int(v)
        elif isinstance(v, (Real, np.floating)):
            out[name] = float(v) if math.isfinite(float(v)) else None
        elif isinstance(v, str) or v is None:
            out[name] = v
        elif isinstance(v, np.ndarray) and v.ndim == 0:
            out.update(flatten_metrics({k: v.item()}, prefix))
    return out


def _worker_name():
    try:
        from distributed import get_worker
        return get_worker().address
    except (ImportError, ValueError):
        return f"local:{socket.gethostname()}:{os.getpid()}"


def execute_run(run_fn, params, seed):
    """Run one study and return the row's result fields (never raises for a failing study)."""
    t0 = time.perf_counter()
    try:
        res = run_fn(**params, seed=seed)
        metrics = res if isinstance(res, dict) else res.metrics
        out = {"status": "ok", "metrics": flatten_metrics(metrics), "error": None}
    except Exception as e:  # recorded in the table, not raised
        tb = traceback.format_exception(type(e), e, e.__traceback__)
        out = {"status": "failed", "metrics": {},
               "error": f"{type(e).__name__}: {e}\n" + "".join(tb[-3:]).rstrip()}
    out["wall_s"] = time.perf_counter() - t0
    out["worker"] = _worker_name()
    return out


# --------------------------------------------------------------------------- the table
def code_hash():
    """Short SHA-256 of the mpdlib sources (``*.py`` under this package), for the rows' ``code`` field."""
    h = hashlib.sha256()
    root = Path(__file__).resolve().parent
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def read_rows(path, latest=False):
    """The rows of a sweep table (a list of dicts, file order); ``[]`` if the file does not exist.

    Lines that are not complete JSON objects (cut short by a crash) are skipped
    with a :class:`RuntimeWarning`. ``latest=True`` keeps one row per key: its
    last ``ok`` row, or its last row when none is ok.
    """
    path = Path(path)
    if not path.exists():
        return []
    rows, bad = [], 0
    with open(path, encoding="utf-8") as f:
        for line in f:
            if not line.strip():
                continue
            try:
                row = json.loads(line)
            except json.JSONDecodeError:
                bad += 1
                continue
            if not isinstance(row, dict) or "key" not in row or "status" not in row:
                bad += 1
                continue
            rows.append(row)
    if bad:
        warnings.warn(f"{path}: skipped {bad} unreadable line(s) (a run cut short while being written)",
                      RuntimeWarning, stacklevel=2)
    if not latest:
        return rows
    pick = {}
    for i, row in enumerate(rows):
        prev = pick.get(row["key"])
        if prev is None or row["status"] == "ok" or rows[prev]["status"] != "ok":
            pick[row["key"]] = i
    return [rows[i] for i in sorted(pick.values())]


def done_keys(path, retry_failed=True):
    """Keys of the runs in the table that count as done (``ok``; also ``failed`` without ``retry_failed``)."""
    return {r["key"] for r in read_rows(path) if r["status"] == "ok" or not retry_failed}


class _Table:
    """Append-only JSON-lines writer: one line per row, flushed and fsync-ed; holds a lock on the file."""

    def __init__(self, path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists()
        self.f = open(self.path, "a+b")
        if fcntl is not None:
            try:
                fcntl.flock(self.f.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                self.f.close()
                raise RuntimeError(f"{self.path} is being written by another sweep (it holds the lock)") from None
        if new:
            self._fsync_dir()
        # a line cut short by a crash: start the next row on a fresh line
        size = self.f.seek(0, os.SEEK_END)
        if size:
            self.f.seek(size - 1)
            if self.f.read(1) != b"\n":
                self.f.write(b"\n")
                self._sync()

    def _fsync_dir(self):
        with contextlib.suppress(OSError):
            fd = os.open(self.path.parent, os.O_RDONLY)
            try:
                os.fsync(fd)
            finally:
                os.close(fd)

    def _sync(self):
        self.f.flush()
        os.fsync(self.f.fileno())

    def append(self, row):
        line = json.dumps(_plain(row), allow_nan=False, separators=(",", ":")) + "\n"
        self.f.write(line.encode("utf-8"))
        self._sync()

    def close(self):
        self.f.close()


def make_row(run, result, code=None):
    """A table row for ``run`` from :func:`execute_run`'s ``result``."""
    return {"key": run.key, "study": run.study, "status": result["status"], "seed": run.seed,
            "params": run.params, "metrics": result["metrics"], "error": result["error"],
            "wall_s": result["wall_s"], "worker": result["worker"],
            "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"), "code": code}


# --------------------------------------------------------------------------- executors
def _local_results(study, runs, progress):
    for run in runs:
        yield run, execute_run(study.run, run.params, run.seed)
        progress()


def _default_workers(n_pending):
    try:
        cores = len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover
        cores = os.cpu_count() or 1
    return max(1, min(cores, n_pending))


def _dask_results(study, runs, client, address, n_workers, cluster_kwargs, progress, counter):
    if not runs:   # nothing to do: do not start or contact a cluster
        return
    try:
        from distributed import Client, LocalCluster, as_completed
    except ImportError as e:  # pragma: no cover
        raise ImportError("executor='dask' needs dask[distributed]; install it or use executor='local'") from e
    with contextlib.ExitStack() as stack:
        if client is None:
            if address is not None:
                client = stack.enter_context(Client(address))
            else:
                kw = {"n_workers": n_workers or _default_workers(len(runs)), "threads_per_worker": 1,
                      "processes": True, "dashboard_address": ":0"}
                kw.update(cluster_kwargs or {})
                cluster = stack.enter_context(LocalCluster(**kw))
                client = stack.enter_context(Client(cluster))
        futures = {}
        for run in runs:
            fut = client.submit(execute_run, study.run, run.params, run.seed, pure=False,
                                key=f"sweep-{run.study}-{run.key}-{os.urandom(3).hex()}")
            futures[fut] = run
            counter["submitted"] += 1
        for fut in as_completed(futures):
            run = futures.pop(fut)
            try:
                result = fut.result()
            except Exception as e:  # the worker died (KilledWorker) or the task could not run
                result = {"status": "failed", "metrics": {}, "error": f"{type(e).__name__}: {e}",
                          "wall_s": None, "worker": None}
            fut.release()
            yield run, result
            progress()


@dataclass
class SweepReport:
    """What :func:`run_sweep` did: the table path and counts of runs."""

    path: Path
    n_runs: int            # runs in the sweep
    n_skipped: int         # already done in the table (resume)
    n_submitted: int       # run now (submitted to dask, or run by the local executor)
    n_ok: int              # of those, finished ok
    n_failed: int          # of those, failed (recorded with their error)
    wall_s: float
    keys: list = field(default_factory=list, repr=False)   # the sweep's run keys, in grid order

    def rows(self, latest=True):
        """This sweep's rows of the table (other runs in the same file are left out)."""
        keys = set(self.keys)
        return [r for r in read_rows(self.path, latest=latest) if r["key"] in keys]


def run_sweep(study, path, base=None, grid=None, seeds=None, n_seeds=None, executor="dask", client=None,
              address=None, n_workers=None, cluster_kwargs=None, retry_failed=True, progress=False):
    """Run every (grid point, seed) of a study not yet done in the table at ``path``.

    Parameters
    ----------
    study : str or Study
        A name in :data:`STUDIES` (``"estimation"``, ``"control"``, or one added by
        :func:`register_study`).
    path : str or Path
        The JSON-lines table (created with its directory if missing); see the module docstring.
    base : dict
        Parameters common to all runs.
    grid : dict
        Axis -> list of values: a parameter name, or a tuple of names with value
        tuples (zipped). The sweep is the full Cartesian product of the axes.
    seeds : list of int, optional; n_seeds : int, optional
        The seeds of every grid point (``n_seeds=N``: 0..N-1; neither: seed 1).
    executor : {"dask", "local"}
        ``dask.distributed`` or sequential in this process.
    client : distributed.Client, optional
        Use this client (not closed here); else ``address``.
    address : str, optional
        Scheduler address to connect to; else a ``LocalCluster`` is started.
    n_workers : int, optional
        Worker processes of the ``LocalCluster`` (default: usable cores, at most one
        per pending run); one thread each.
    cluster_kwargs : dict, optional
        Extra ``LocalCluster`` arguments (e.g. ``{"dashboard_address": ":8787"}``).
    retry_failed : bool
        Run again runs whose only rows in the table are failures (default True).
    progress : bool
        Show a tqdm progress bar.

    Returns
    -------
    SweepReport
    """
    t0 = time.perf_counter()
    check_choice("executor", executor, EXECUTORS)
    if executor == "local" and (client is not None or address is not None):
        raise ValueError("client and address are only used with executor='dask'")
    if client is not None and address is not None:
        raise ValueError("give client or address, not both")
    if n_workers is not None:
        n_workers = check_int("n_workers", n_workers, lo=1)
    st = get_study(study)
    runs = expand(st, base, grid, seeds, n_seeds)
    table = _Table(path)   # lock first, then read: no other sweep appends in between
    try:
        done = done_keys(path, retry_failed)
        todo = [r for r in runs if r.key not in done]
        counter = {"submitted": 0, "ok": 0, "failed": 0}
        bar = None
        if progress and todo:
            from tqdm.auto import tqdm
            bar = tqdm(total=len(todo), desc=f"sweep {st.name}", unit="run")
        tick = bar.update if bar is not None else (lambda n=1: None)
        if executor == "local":
            counter["submitted"] = len(todo)
            results = _local_results(st, todo, tick)
        else:
            results = _dask_results(st, todo, client, address, n_workers, cluster_kwargs, tick, counter)
        code = code_hash()
        try:
            with contextlib.closing(results):   # an error here shuts a LocalCluster down at once
                for run, result in results:
                    table.append(make_row(run, result, code))
                    counter[result["status"]] += 1
        finally:
            if bar is not None:
                bar.close()
    finally:
        table.close()
    return SweepReport(Path(path), len(runs), len(runs) - len(todo), counter["submitted"], counter["ok"],
                       counter["failed"], time.perf_counter() - t0, [r.key for r in runs])


# --------------------------------------------------------------------------- reading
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

    ``source`` is a table path or a :class:`SweepReport` (then only that sweep's
    rows). ``by`` defaults to the parameters that vary across the ok rows;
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
