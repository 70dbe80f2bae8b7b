"""The sweep table: one append-only JSON-lines file, its rows, reading, appending, locking, resume.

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

Resume
------
A run whose key already has an ``ok`` row in the table is not run again.
Failed runs are recorded but **not** counted as done: the next call runs them
again (a worker lost to a crash is the usual cause), unless
``retry_failed=False``, which counts a failed row as done. A key can therefore
have several rows; :func:`read_rows` with ``latest=True`` keeps, per key, the
last ``ok`` row, or the last row when none is ok.

Locking
-------
While a sweep runs, it holds an exclusive lock on the table (``flock``), so two
sweeps cannot write the same file at once.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import math
import os
import warnings
from datetime import datetime, timezone
from numbers import Integral, Real
from pathlib import Path

import numpy as np

import mpdlib

try:  # POSIX advisory lock on the table; not available on Windows
    import fcntl
except ImportError:  # pragma: no cover
    fcntl = None

#: The row fields besides ``params`` and ``metrics`` (the first columns of
#: :func:`~mpdlib.studies.sweep.summary.to_records`).
RESERVED = ("key", "study", "status", "seed", "error", "wall_s", "worker", "finished_utc", "code")


# --------------------------------------------------------------------------- row contents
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


def code_hash():
    """Short SHA-256 of the mpdlib sources (``*.py`` under the whole ``mpdlib`` package), for the ``code`` field."""
    h = hashlib.sha256()
    root = Path(mpdlib.__file__).resolve().parent
    for p in sorted(root.rglob("*.py")):
        h.update(str(p.relative_to(root)).encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def make_row(run, result, code=None):
    """A table row for ``run`` from :func:`~mpdlib.studies.sweep.execute.execute_run`'s ``result``."""
    return {"key": run.key, "study": run.study, "status": result["status"], "seed": run.seed,
            "params": run.params, "metrics": result["metrics"], "error": result["error"],
            "wall_s": result["wall_s"], "worker": result["worker"],
            "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"), "code": code}


# --------------------------------------------------------------------------- reading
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


# --------------------------------------------------------------------------- writing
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
