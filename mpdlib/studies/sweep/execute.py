"""Running a sweep: one run on a worker, the dask and local executors, and :func:`run_sweep`.

Executors
---------
``executor="dask"`` (the default) runs the runs on ``dask.distributed``: on the
given ``client``, on the scheduler at ``address`` (``Client(address)``; its
workers must be able to import :mod:`mpdlib`), or else on a fresh
``LocalCluster`` of ``n_workers`` processes (default: the cores this process
may use, at most one per pending run) with one thread each, which is closed
afterwards. ``executor="local"`` runs them one after another in this process,
for environments without dask or a cluster. Both share the table and resume
logic of :mod:`mpdlib.studies.sweep.table` and write the same rows.
"""

from __future__ import annotations

import contextlib
import os
import socket
import time
import traceback
import warnings
from dataclasses import dataclass, field
from pathlib import Path

from mpdlib.studies.sweep.grid import expand, get_study
from mpdlib.studies.sweep.table import (_Table, code_commit, code_hash, done_keys, flatten_metrics, make_row,
                                        other_code_rows, read_rows)
from mpdlib.validate import check_choice, check_int

EXECUTORS = ("dask", "local")


# --------------------------------------------------------------------------- one run (on a worker)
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


# --------------------------------------------------------------------------- the sweep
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
    n_other_code: int = 0  # of the runs now, those done before but only by another code version
    code: str = ""         # the code version of the rows written now (table.code_hash)

    def rows(self, latest=True):
        """This sweep's rows of the table (other runs in the same file are left out)."""
        keys = set(self.keys)
        return [r for r in read_rows(self.path, latest=latest) if r["key"] in keys]


def run_sweep(study, path, base=None, grid=None, seeds=None, n_seeds=None, executor="dask", client=None,
              address=None, n_workers=None, cluster_kwargs=None, retry_failed=True, progress=False,
              any_code=False):
    """Run every (grid point, seed) of a study not yet done in the table at ``path``.

    Parameters
    ----------
    study : str or Study
        A name in :data:`~mpdlib.studies.sweep.grid.STUDIES` (``"estimation"``, ``"control"``, or one
        added by :func:`~mpdlib.studies.sweep.grid.register_study`).
    path : str or Path
        The JSON-lines table (created with its directory if missing); see :mod:`mpdlib.studies.sweep.table`.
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
    any_code : bool
        Count rows of any mpdlib code version as done. By default only rows of the
        current one (:func:`~mpdlib.studies.sweep.table.code_hash`) do: the runs whose
        rows are all of another version are run again, with a :class:`RuntimeWarning`
        naming how many (section *Resume* of :mod:`mpdlib.studies.sweep.table`).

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
    code, commit = code_hash(), code_commit()   # the version of the rows written now, taken before any run
    table = _Table(path)   # lock first, then read: no other sweep appends in between
    try:
        rows = read_rows(path)
        done = done_keys(path, retry_failed, None if any_code else code, rows)
        todo = [r for r in runs if r.key not in done]
        other = [] if any_code else other_code_rows(rows, {r.key for r in todo}, code, retry_failed)
        n_other = len({r["key"] for r in other})
        if other:
            versions = sorted({str(r.get("code")) for r in other})
            warnings.warn(f"{path}: {len(other)} row(s) of {n_other} run(s) of this sweep were computed by another "
                          f"mpdlib code version (code {', '.join(versions)}; now {code}): not counted as done, "
                          f"running those {n_other} run(s) again (any_code=True keeps them)",
                          RuntimeWarning, stacklevel=2)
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
        try:
            with contextlib.closing(results):   # an error here shuts a LocalCluster down at once
                for run, result in results:
                    table.append(make_row(run, result, code, commit))
                    counter[result["status"]] += 1
        finally:
            if bar is not None:
                bar.close()
    finally:
        table.close()
    return SweepReport(Path(path), len(runs), len(runs) - len(todo), counter["submitted"], counter["ok"],
                       counter["failed"], time.perf_counter() - t0, [r.key for r in runs], n_other, code)
