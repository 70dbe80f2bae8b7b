"""The chapters' ``<chapter_id>.metrics.json``: plain JSON of a chapter's parameters and metrics.

Non-finite floats become ``null`` (JSON has no NaN), numpy scalars plain
numbers, tuples lists, and dict keys strings.

Every chapter output (this file, and the ``<chapter_id>.results.csv`` of the
chapters) is written with :func:`atomic_open` / :func:`atomic_write`: into a
temporary file beside it, renamed into place (``os.replace``) only once it is
complete, so a run killed or failing mid-write leaves the previous file intact,
never a truncated one.  A file that is not a metrics file (not JSON, or no
``"metrics"``) is refused by :func:`load_document` with a :class:`MetricsFileError`
naming it.
"""

import contextlib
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


# --------------------------------------------------------------------------- writing, all or nothing
@contextlib.contextmanager
def atomic_open(path, mode="w", newline=None, encoding="utf-8"):
    """Open ``path`` for writing so that it only ever holds a complete file.

    Yields a file object on a temporary file beside ``path`` (``.<name>.<pid>-<random>.tmp``,
    same directory, so the rename is atomic). When the ``with`` block ends normally the
    file is flushed, ``fsync``-ed and renamed onto ``path`` (``os.replace``); when it
    raises (or the process dies) ``path`` keeps its previous content and the temporary
    file is deleted (after a kill it stays behind, hidden; ``make clean`` removes it).
    ``mode`` is ``"w"`` (text, ``encoding``, ``newline`` as for :func:`open`) or ``"wb"``.
    """
    if mode not in ("w", "wb"):
        raise ValueError(f"mode = {mode!r}: atomic_open writes a whole file, 'w' or 'wb'")
    path = os.fspath(path)
    directory, name = os.path.split(os.path.abspath(path))
    tmp = os.path.join(directory, f".{name}.{os.getpid()}-{os.urandom(3).hex()}.tmp")
    binary = mode == "wb"
    fh = open(tmp, mode.replace("w", "x"), **({} if binary else {"newline": newline, "encoding": encoding}))
    try:
        yield fh
        fh.flush()
        os.fsync(fh.fileno())
        fh.close()
        os.replace(tmp, path)
    except BaseException:
        fh.close()
        with contextlib.suppress(FileNotFoundError):
            os.unlink(tmp)
        raise


def atomic_write(path, text):
    """Write ``text`` to ``path`` all or nothing (:func:`atomic_open`); return ``path``."""
    with atomic_open(path, "wb" if isinstance(text, bytes) else "w") as fh:
        fh.write(text)
    return path


def write_metrics(out_dir, chapter_id, parameters, metrics, well=None, sort_keys=True):
    """Write ``<out_dir>/<chapter_id>.metrics.json``; return the path.

    The file holds ``{"chapter", "parameters", "metrics"}`` and, when ``well`` (the
    resolved well's fields, :meth:`mpdlib.wells.WellSpec.edge`) is given, ``"well"``.
    ``sort_keys=False`` keeps the mappings' order (where the order means something).
    Written all or nothing (:func:`atomic_open`): a value JSON cannot hold raises
    and leaves the previous file as it was.
    """
    os.makedirs(out_dir, exist_ok=True)
    path = os.path.join(out_dir, f"{chapter_id}.metrics.json")
    doc = {"chapter": chapter_id, "parameters": parameters, "metrics": metrics}
    if well is not None:
        doc["well"] = well
    with atomic_open(path) as fh:
        json.dump(clean(doc), fh, indent=2, sort_keys=sort_keys)
    return path


# --------------------------------------------------------------------------- reading
class MetricsFileError(ValueError):
    """A chapter's metrics file that cannot be read (not JSON, not an object, or no ``"metrics"``); names the file."""


def load_document(path):
    """The JSON document of a metrics file, as written (``null`` stays ``None``).

    Raises
    ------
    FileNotFoundError
        When there is no such file.
    MetricsFileError
        Naming the file, when it is not valid JSON (e.g. cut short by a killed run) or has no
        ``"metrics"`` mapping: re-run its chapter (``make book`` does so by itself).
    """
    path = os.fspath(path)
    name = os.path.basename(path)
    chapter = name[:-len(".metrics.json")] if name.endswith(".metrics.json") else None
    again = f"; run chapter {chapter!r} again (make book re-runs it)" if chapter else ""
    try:
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise MetricsFileError(f"cannot read {path}: not valid JSON ({exc}); a half-written or damaged "
                               f"metrics file{again}") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("metrics"), dict):
        raise MetricsFileError(f"cannot read {path}: not a chapter metrics file (no \"metrics\" mapping){again}")
    return doc


def _nan_for_null(v):
    if isinstance(v, dict):
        return {k: _nan_for_null(x) for k, x in v.items()}
    if isinstance(v, list):
        return [_nan_for_null(x) for x in v]
    return float("nan") if v is None else v


def read_metrics(path):
    """A metrics file written by :func:`write_metrics`, with its metrics' ``null`` read back as NaN.

    ``null`` in ``"metrics"`` is a number the run could not give (NaN when written); the
    parameters and the well keep their ``None``. An unreadable file raises
    :class:`MetricsFileError` naming it (:func:`load_document`).
    """
    doc = load_document(path)
    doc["metrics"] = _nan_for_null(doc["metrics"])
    return doc
