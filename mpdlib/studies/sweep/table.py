"""The sweep table: one append-only JSON-lines file, its rows, reading, appending, locking, resume.

The table
---------
One JSON-lines file (``path``), one line per finished run, appended as soon as
the run completes (in completion order), each line with one ``write`` on an
``O_APPEND`` descriptor and ``fsync``-ed, so a run that finished is on disk even
when a worker, the scheduler or this client dies afterwards. The file is
append-only; a line cut short by a crash (the last one) is skipped on reading
(with a warning) and the next append starts on a fresh line. Each line is a
JSON object with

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
``wall_s``, ``worker``, ``finished_utc``
    the run's wall time on its worker, the worker (dask address, or
    ``local:<host>:<pid>``) and when it finished;
``code``, ``commit``
    the mpdlib code version the row was computed with: :func:`code_hash`, a short
    hash of every file of the ``mpdlib`` package (its ``.py`` sources and its data
    files, as they are on disk, so uncommitted edits count), and
    :func:`code_commit`, the git commit of the checkout (``null`` outside a git
    checkout; for the reader only: resume compares ``code``), both taken by the
    client when the sweep starts.

Resume
------
A run whose key already has an ``ok`` row **of the current code version**
(``code`` equal to :func:`code_hash` now) is not run again. Rows of another
code version (the model, or anything else under ``mpdlib/``, changed since
they were computed) are not counted as done: :func:`run_sweep` warns
(:class:`RuntimeWarning`, naming how many rows and runs, and both code versions)
and runs those points again; their new rows are appended, and the old rows stay
in the file (``latest=True`` reading prefers the last ``ok`` row of a key). An
edit known not to change any result (a docstring) can keep them:
``run_sweep(..., any_code=True)`` counts ``ok`` rows of any code version as done.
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
RESERVED = ("key", "study", "status", "seed", "error", "wall_s", "worker", "finished_utc", "code", "commit")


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


def _package_files(root):
    """The files of the package at ``root`` whose content can change a result, sorted.

    Its ``.py`` sources and its data files (well files, stored tunings: those
    ``tools/studies.py`` makes every chapter depend on); not bytecode caches, hidden
    files or ``~`` backups (an editor's swap and backup files).
    """
    out = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = [d for d in dirnames if d != "__pycache__" and not d.startswith(".")]
        out += [Path(dirpath) / n for n in filenames
                if not n.startswith(".") and not n.endswith((".pyc", ".pyo", "~"))]
    return sorted(out, key=lambda p: p.relative_to(root).as_posix())


def code_hash():
    """The mpdlib code version of the ``code`` field: a short SHA-256 of every file of the package.

    Over the relative path and the content of each ``.py`` source and data file of the whole
    ``mpdlib`` package (:func:`_package_files`), as they are on disk: an uncommitted edit
    changes it, a commit that leaves ``mpdlib/`` alone does not.
    """
    h = hashlib.sha256()
    root = Path(mpdlib.__file__).resolve().parent
    for p in _package_files(root):
        h.update(p.relative_to(root).as_posix().encode())
        h.update(p.read_bytes())
    return h.hexdigest()[:12]


def code_commit():
    """The git commit of the checkout mpdlib is imported from (40 hex digits), or None outside a git checkout."""
    import subprocess
    try:
        out = subprocess.run(["git", "rev-parse", "HEAD"], cwd=Path(mpdlib.__file__).resolve().parent.parent,
                             capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):
        return None
    sha = out.stdout.strip()
    return sha if out.returncode == 0 and len(sha) == 40 else None


def make_row(run, result, code=None, commit=None):
    """A table row for ``run`` from :func:`~mpdlib.studies.sweep.execute.execute_run`'s ``result``.

    ``code`` and ``commit``: the code version (:func:`code_hash`, :func:`code_commit`).
    """
    return {"key": run.key, "study": run.study, "status": result["status"], "seed": run.seed,
            "params": run.params, "metrics": result["metrics"], "error": result["error"],
            "wall_s": result["wall_s"], "worker": result["worker"],
            "finished_utc": datetime.now(timezone.utc).isoformat(timespec="seconds"), "code": code,
            "commit": commit}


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


def done_keys(path, retry_failed=True, code=None, rows=None):
    """Keys of the runs in the table that count as done (``ok``; also ``failed`` without ``retry_failed``).

    With ``code`` (a :func:`code_hash`), only rows of that code version count. ``rows``: the
    table's rows, already read (:func:`read_rows`).
    """
    rows = read_rows(path) if rows is None else rows
    return {r["key"] for r in rows
            if (r["status"] == "ok" or not retry_failed) and (code is None or r.get("code") == code)}


def other_code_rows(rows, keys, code, retry_failed=True):
    """The rows of another code version that would count as done for a run in ``keys`` but for their ``code``.

    Only for runs with no such row of ``code`` itself (those are done).
    """
    done = done_keys(None, retry_failed, code, rows)
    return [r for r in rows if r["key"] in keys and r["key"] not in done and r.get("code") != code
            and (r["status"] == "ok" or not retry_failed)]


# --------------------------------------------------------------------------- writing
class _Table:
    """Append-only JSON-lines writer: one line per row, one ``write`` each, fsync-ed; holds a lock on the file."""

    def __init__(self, path):
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        new = not self.path.exists()
        self.f = open(self.path, "a+b", buffering=0)   # unbuffered: each write() is one write(2), O_APPEND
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
        """Append ``row`` as one complete line: serialised first, then written with one ``write``."""
        data = (json.dumps(_plain(row), allow_nan=False, separators=(",", ":")) + "\n").encode("utf-8")
        n = self.f.write(data)
        while n < len(data):     # a short write (a full disk, a signal): the rest, still at the end
            n += self.f.write(data[n:])
        self._sync()

    def close(self):
        self.f.close()
