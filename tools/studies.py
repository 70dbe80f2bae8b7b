#!/usr/bin/env python3
"""The studies file and everything generated from it.

``notebooks/studies.yml`` maps a chapter id to a notebook and its parameter
overrides.  This module reads it and, as a command-line tool, generates the
build-system files that follow from it:

``generate``
    * ``build/entries/<id>.json``: one canonical stamp per chapter entry,
      written only when the entry's content changed (so editing one entry
      re-executes only that chapter);
    * ``build/mpdlib-data.files``: the list of the non-``.py`` files under
      ``mpdlib/`` (data a chapter may read without importing it), written only
      when it changed (so adding or deleting one re-executes every chapter);
    * ``build/chapters.mk``: the make fragment with one rule per chapter: the
      executed notebook depends on its notebook source, its entry stamp, its
      ``after:`` chapters, its deps file (below) and every non-``.py`` file under
      ``mpdlib/``;
    * ``book/_toc.yml``: index, intro, then the chapters in file order, or in the parts of the
      studies file's ``parts:`` list (the sidebar's groups);
    * removes the executed notebook, results, page, stamps and dependency file of
      chapters that are no longer in the studies file (no stale page is ever
      published);
    * first, before it writes anything, validates every entry against its
      notebook's parameters (:func:`check_parameters`: the names against the
      ``parameters`` cell, the values against the schema that cell names, as
      ``tools/run_chapter.py --check`` does): a bad entry is one ``error:`` line
      naming the chapter, the field, the value and the allowed range, and exit
      status 2, before any chapter runs;
    * last, dates 1970 the executed notebook of every chapter whose metrics file
      (``book/<id>.metrics.json``) is missing or unreadable (not JSON, or no
      ``"metrics"``), with one line naming the file, so that make runs it again
      (:func:`check_metrics`; not for a chapter whose last run wrote no metrics
      file).

    The ``.py`` files of ``mpdlib/`` a chapter depends on are the ones its kernel
    imported, recorded by ``tools/run_chapter.py`` after each successful run in
    ``build/deps/<id>.d`` (make syntax, like gcc ``-MD -MP``: see
    :func:`deps_mk`), which the Makefile includes.

``report``
    prints the per-chapter execution times and the path of the HTML index.

:func:`progress_line` is the ``[n/N] <id> (last time 6 s)`` line ``tools/run_chapter.py``
prints when make starts a chapter (the Makefile writes the plan it numbers from).

Every path can be redirected (``--studies``, ``--book-dir``, ``--build-dir``)
so tests can work in temporary directories.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shlex
import sys
from pathlib import Path

import yaml

if __name__ == "__main__":   # tools/run_chapter.py imports this file as `studies`: one module, one StudiesError
    sys.modules.setdefault("studies", sys.modules[__name__])

REPO = Path(__file__).resolve().parent.parent
DEFAULT_STUDIES = REPO / "notebooks" / "studies.yml"
DEFAULT_BOOK = REPO / "book"
DEFAULT_BUILD = REPO / "build"

# Pages that are not chapters; they precede the chapters in the table of contents.
STATIC_PAGES = ("index", "intro", "references")

CHAPTER_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_-]*$")


class StudiesError(Exception):
    """A problem with the studies file (printed without a traceback)."""


class BadEntries(StudiesError):
    """Entries of the studies file their notebooks refuse: one line each (printed as ``error: <line>``)."""

    def __init__(self, lines):
        super().__init__("\n".join(lines))
        self.lines = list(lines)


# ---------------------------------------------------------------------------
# reading
# ---------------------------------------------------------------------------
SMOKE_OVERRIDES: dict[str, dict] = {}
"""Per chapter, the overrides that make it a short smoke run (the ``smoke:`` key of its
entry, used by the tests only; not part of the entry's stamp)."""


def load_studies(path: Path) -> dict[str, dict]:
    """Return {chapter id: entry} in file order, validated."""
    path = Path(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise StudiesError(f"studies file not found: {path}") from None
    except yaml.YAMLError as exc:
        raise StudiesError(f"{path}: not valid YAML:\n{exc}") from None
    if not isinstance(data, dict) or not isinstance(data.get("chapters"), dict):
        raise StudiesError(f"{path}: expected a top-level 'chapters:' mapping")
    chapters: dict[str, dict] = {}
    for cid, entry in data["chapters"].items():
        cid = str(cid)
        if not CHAPTER_ID.match(cid):
            raise StudiesError(
                f"{path}: chapter id {cid!r} must be letters, digits, '-' or '_'"
            )
        if cid in STATIC_PAGES:
            raise StudiesError(f"{path}: chapter id {cid!r} clashes with a static page")
        if not isinstance(entry, dict):
            raise StudiesError(f"{path}: chapter {cid!r}: entry must be a mapping")
        unknown = set(entry) - {"title", "notebook", "parameters", "smoke", "after", "thesis"}
        if unknown:
            raise StudiesError(
                f"{path}: chapter {cid!r}: unknown key(s) {sorted(unknown)}; "
                "allowed: title, notebook, parameters, smoke, after, thesis"
            )
        after = entry.get("after") or []
        if not isinstance(after, list) or not all(isinstance(a, str) for a in after):
            raise StudiesError(f"{path}: chapter {cid!r}: 'after:' must be a list of chapter ids")
        if not entry.get("notebook"):
            raise StudiesError(f"{path}: chapter {cid!r}: 'notebook:' is required")
        params = entry.get("parameters") or {}
        if not isinstance(params, dict):
            raise StudiesError(f"{path}: chapter {cid!r}: 'parameters:' must be a mapping")
        smoke = entry.get("smoke") or {}
        if not isinstance(smoke, dict):
            raise StudiesError(f"{path}: chapter {cid!r}: 'smoke:' must be a mapping")
        thesis = entry.get("thesis") or ""
        if not isinstance(thesis, str):
            raise StudiesError(f"{path}: chapter {cid!r}: 'thesis:' must be text (what the thesis did here)")
        chapters[cid] = {
            "title": str(entry.get("title") or cid),
            "notebook": str(entry["notebook"]),
            "parameters": {str(k): v for k, v in params.items()},
            "thesis": " ".join(thesis.split()),
        }
        if after:  # chapters whose results this one reads: executed first, and a change re-runs it
            chapters[cid]["after"] = list(after)
        SMOKE_OVERRIDES[cid] = {str(k): v for k, v in smoke.items()}
    if not chapters:
        raise StudiesError(f"{path}: no chapters")
    ids = list(chapters)
    for cid, entry in chapters.items():
        for a in entry.get("after", []):
            if a not in chapters or ids.index(a) >= ids.index(cid):
                raise StudiesError(f"{path}: chapter {cid!r}: 'after: {a}' must name a chapter listed before it")
    return chapters


def entry_text(entry: dict) -> str:
    """Canonical text of one entry; the stamp changes only when this does."""
    return json.dumps(entry, sort_keys=True, indent=1, default=str) + "\n"


def write_if_different(path: Path, text: str) -> bool:
    """Write ``text`` to ``path`` unless it already holds exactly that.

    Returns True when the file was (re)written.  Written atomically, so a
    concurrent reader never sees half a file.
    """
    path = Path(path)
    try:
        if path.read_text(encoding="utf-8") == text:
            return False
    except FileNotFoundError:
        pass
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)
    return True


# ---------------------------------------------------------------------------
# parameter values
# ---------------------------------------------------------------------------
def parse_value(text: str):
    """Parse a command-line value the way ``papermill -p`` does, and lists and mappings as YAML.

    True/False/None (also true/false/null), int, float; anything else is a
    string.  Quotes around a value are removed. A value that starts with ``[`` or
    ``{`` is a YAML flow list or mapping (``[[1000, 1300], [2000, 2300]]``), its
    strings parsed again by these rules (so ``[1e3]`` is ``[1000.0]``).
    """
    if text[:1] in ("[", "{"):
        try:
            value = yaml.safe_load(text)
        except yaml.YAMLError as exc:
            raise StudiesError(f"bad list or mapping {text!r}: {str(exc).splitlines()[0]}; write e.g. "
                               f"[1, 2.5] or [[1000, 1300], [2000, 2300]] (quote it if it holds spaces)") from None
        return _typed(value)
    if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"":
        return text[1:-1]
    lowered = {"true": True, "false": False, "none": None, "null": None}
    if text.lower() in lowered:
        return lowered[text.lower()]
    for cast in (int, float):
        try:
            return cast(text)
        except ValueError:
            pass
    return text


def _typed(value):
    """YAML's value with its strings parsed by :func:`parse_value` (YAML reads ``1e3`` as a string)."""
    if isinstance(value, list):
        return [_typed(v) for v in value]
    if isinstance(value, dict):
        return {k: _typed(v) for k, v in value.items()}
    return parse_value(value) if isinstance(value, str) else value


def parse_assignments(items: list[str]) -> dict:
    """``["a=1", "b=x", "well.total_depth_m=6000"]`` -> ``{"a": 1, "b": "x", "well.total_depth_m": 6000}``.

    A dotted name (one dot) sets one field of a mapping parameter: ``well.<field>``
    (tools/run_chapter.py folds it into ``well_overrides``).
    """
    out = {}
    for item in items:
        name, sep, value = item.partition("=")
        name = name.strip()
        if not sep or not all(part.isidentifier() for part in name.split(".")) or name.count(".") > 1:
            raise StudiesError(
                f"bad parameter assignment {item!r}: expected name=value"
            )
        out[name] = parse_value(value.strip())
    return out


# ---------------------------------------------------------------------------
# generation
# ---------------------------------------------------------------------------
def mpdlib_data_files(repo: Path) -> list[str]:
    """The non-``.py`` files under mpdlib/ (relative, sorted).

    A chapter may read these without importing them, so every chapter depends on
    all of them (the ``.py`` files it depends on are the ones it imported).
    Bytecode caches are not data, nor are hidden files and ``~`` backups (editor
    swap, lock and backup files, which come and go while someone edits a module).
    """
    root = repo / "mpdlib"
    files = []
    for dirpath, dirnames, filenames in os.walk(root):
        dirnames[:] = sorted(d for d in dirnames if d != "__pycache__" and not d.startswith("."))
        for name in filenames:
            if name.endswith((".py", ".pyc", ".pyo", "~")) or name.startswith("."):
                continue
            files.append(os.path.relpath(os.path.join(dirpath, name), repo))
    return sorted(files)


def make_escape(path: str) -> str:
    return path.replace(" ", "\\ ").replace("$", "$$")


def make_path(path: Path | str) -> str:
    """``path`` as make sees it: relative to the repository (the Makefile's directory), escaped."""
    return make_escape(os.path.relpath(path, REPO))


def deps_file(build_dir: Path, cid: str) -> Path:
    """The dependency file ``tools/run_chapter.py`` writes after a successful run."""
    return build_dir / "deps" / f"{cid}.d"


def deps_mk(cid: str, book_dir: Path, files) -> str:
    """The dependency file of one chapter, in make syntax (gcc ``-MD -MP`` style).

    ``book/<id>.ipynb: <files>``, with the target spelled as in ``chapters.mk``,
    plus an empty rule per file, so that a deleted or renamed file re-executes
    the chapter instead of stopping make with "No rule to make target".
    """
    target = make_path(book_dir / f"{cid}.ipynb")
    deps = sorted({make_path(f) for f in files})
    lines = [
        f"# Generated by tools/run_chapter.py: the mpdlib/ files chapter {cid!r} imported; do not edit.",
        f"{target}:" + "".join(" " + d for d in deps),
    ]
    lines += [f"\n{d}:" for d in deps]
    return "\n".join(lines) + "\n"


def run_chapter_options(studies: Path, notebooks_dir: Path, book_dir: Path, build_dir: Path) -> str:
    """The ``tools/run_chapter.py`` options that point it at these paths (none for the defaults)."""
    def opt(name, path):
        return f" {name} " + shlex.quote(os.path.relpath(path, REPO)).replace("$", "$$")

    out = ""
    if studies != DEFAULT_STUDIES:
        out += opt("--studies", studies)
    if notebooks_dir != studies.parent:
        out += opt("--notebooks-dir", notebooks_dir)
    if book_dir != DEFAULT_BOOK:
        out += opt("--book-dir", book_dir)
    if build_dir != DEFAULT_BUILD:
        out += opt("--build-dir", build_dir)
    return out


def chapters_mk(chapters: dict, studies: Path, notebooks_dir: Path, book_dir: Path,
                build_dir: Path, data_files=()) -> str:
    """The make fragment: one rule per chapter.

    A chapter depends on its notebook, its entry stamp, its ``after:`` chapters and
    the non-``.py`` files under ``mpdlib/`` (``data_files``, with their list
    ``build/mpdlib-data.files`` so that a deleted one counts too); the ``.py`` files
    it imported come from its ``build/deps/<id>.d``, included by the Makefile.  It
    also depends on that deps file, which has an empty rule: an executed notebook
    without one (from before dependencies were recorded, or with ``build/`` deleted)
    is out of date, so its dependencies are never unknown.
    """
    rel = make_path
    data = "".join(" " + make_escape(f) for f in data_files) + " " + rel(build_dir / "mpdlib-data.files")
    options = run_chapter_options(studies, notebooks_dir, book_dir, build_dir)
    lines = [
        f"# Generated by tools/studies.py from {os.path.relpath(studies, REPO)}; do not edit.",
        f"CHAPTERS := {' '.join(chapters)}",
        "CHAPTER_NOTEBOOKS := "
        + " ".join(rel(book_dir / f"{cid}.ipynb") for cid in chapters),
        "",
    ]
    for cid, entry in chapters.items():
        target = rel(book_dir / f"{cid}.ipynb")
        source = rel(notebooks_dir / entry["notebook"])
        stamp = rel(build_dir / "entries" / f"{cid}.json")
        deps = "".join(" " + rel(book_dir / f"{a}.ipynb") for a in entry.get("after", []))
        imports = rel(deps_file(build_dir, cid))
        lines += [
            f"{target}: {source} {stamp}{deps} {imports}{data} | $(VENV_STAMP)",
            f"\t$(PY) tools/run_chapter.py {cid}{options}",
            f"{imports}:",
            "",
        ]
    # a data file that is gone re-executes the chapters rather than stopping make
    lines += [f"{make_escape(f)}:" for f in data_files]
    return "\n".join(lines) + ("\n" if data_files else "")


def load_parts(path: Path, chapters: dict) -> list[tuple[str, list[str]]] | None:
    """The sidebar's parts from the studies file's optional top-level ``parts:`` list, or None.

    Each part is ``{caption: ..., chapters: [ids]}``; together they must list every chapter exactly
    once. The parts set the reading order of the book; the ``chapters:`` mapping keeps the execution
    order (a chapter's ``after:`` chapters come first there).
    """
    data = yaml.safe_load(Path(path).read_text(encoding="utf-8"))
    parts = data.get("parts")
    if parts is None:
        return None
    if not isinstance(parts, list) or not all(isinstance(p, dict) and set(p) == {"caption", "chapters"}
                                              and isinstance(p["chapters"], list) for p in parts):
        raise StudiesError(f"{path}: 'parts:' must be a list of {{caption: ..., chapters: [ids]}}")
    listed = [c for p in parts for c in p["chapters"]]
    unknown = sorted(set(listed) - set(chapters))
    missing = [c for c in chapters if c not in listed]
    twice = sorted({c for c in listed if listed.count(c) > 1})
    if unknown or missing or twice:
        raise StudiesError(f"{path}: 'parts:' must list every chapter once; unknown {unknown}, missing {missing}, "
                           f"twice {twice}")
    return [(str(p["caption"]), [str(c) for c in p["chapters"]]) for p in parts]


def toc_yml(chapters: dict, parts: list | None = None) -> str:
    """The book's table of contents: index, intro, the chapters (in their parts, if any), references."""
    entry = lambda cid: {"file": cid, "title": chapters[cid]["title"]}
    if parts is None:
        doc = {
            "format": "jb-book",
            "root": "index",
            # numbered chapters, so figures are "Fig. 3.2" (numfig_secnum_depth: 1)
            "options": {"numbered": True},
            "chapters": [{"file": "intro"}] + [entry(cid) for cid in chapters] + [{"file": "references"}],
        }
    else:   # the intro opens the first part, the references close the last; numbering runs on across parts
        body = [{"caption": cap, "numbered": True, "chapters": [entry(c) for c in ids]} for cap, ids in parts]
        body[0]["chapters"].insert(0, {"file": "intro"})
        body[-1]["chapters"].append({"file": "references"})
        doc = {"format": "jb-book", "root": "index", "parts": body}
    header = "# Generated by tools/studies.py from notebooks/studies.yml; do not edit.\n"
    return header + yaml.safe_dump(doc, sort_keys=False, allow_unicode=True)


def remove_stale(chapters: dict, book_dir: Path, build_dir: Path) -> list[Path]:
    """Delete generated files of chapters that left the studies file."""
    removed = []
    entries = build_dir / "entries"
    known = set(chapters)
    stale_ids = set()
    if entries.is_dir():
        stale_ids |= {p.stem for p in entries.glob("*.json")} - known
    stale_ids |= {p.stem for p in book_dir.glob("*.ipynb")} - known - set(STATIC_PAGES)
    stale_ids |= {p.stem for p in (build_dir / "deps").glob("*.d")} - known
    for cid in sorted(stale_ids):
        for p in chapter_outputs(cid, book_dir) + [
            entries / f"{cid}.json",
            build_dir / "times" / f"{cid}.json",
            deps_file(build_dir, cid),
        ]:
            if p.exists():
                p.unlink()
                removed.append(p)
    return removed


def chapter_outputs(cid: str, book_dir: Path) -> list[Path]:
    """Everything a chapter run publishes; deleted together when a run fails."""
    return [
        book_dir / f"{cid}.ipynb",
        book_dir / f"{cid}.results.csv",
        book_dir / f"{cid}.metrics.json",
        book_dir / "_build" / "html" / f"{cid}.html",
        book_dir / "_build" / "html" / "_sources" / f"{cid}.ipynb",
    ]


# ---------------------------------------------------------------------------
# checks: the entries' parameters, the chapters' metrics files
# ---------------------------------------------------------------------------
def check_parameters(chapters: dict, studies: Path, notebooks_dir: Path) -> list[str]:
    """One line per entry whose parameters its notebook refuses; ``[]`` when all are fine.

    What ``tools/run_chapter.py --check`` checks before a chapter runs, for the entry
    alone (no overrides): the names against the notebook's ``parameters`` cell
    (``well.<field>`` included), a ``well`` file's existence, and the values against the
    schema the cell names (:func:`run_chapter.validate`: the line names the field, its
    value and the allowed range).  Each notebook is read once (jupytext), however many
    entries use it.  A schema that cannot even be imported (a library module being
    edited) is not an entry's fault: a warning, and the chapter's own run reports it.
    """
    import jupytext

    import run_chapter as R

    notebooks: dict = {}
    bad = []
    for cid, entry in chapters.items():
        path = notebooks_dir / entry["notebook"]
        if path not in notebooks:
            notebooks[path] = jupytext.read(path)
        nb = notebooks[path]
        try:
            R.validate(nb, R.entry_parameters(cid, entry, nb, studies)[1])
        except StudiesError as exc:
            bad.append(" ".join(str(exc).split()))
        except ValueError as exc:
            bad.append(f"chapter {cid!r} (studies file {studies.name}): " + " ".join(str(exc).split()))
        except Exception as exc:  # noqa: BLE001 (an import error in the library: not the entry's fault)
            print(f"studies: warning: chapter {cid!r}: its parameters were not checked "
                  f"({type(exc).__name__}: {exc})", file=sys.stderr)
    return bad


def metrics_problem(path: Path) -> str | None:
    """Why ``path`` is not a readable chapter metrics file ("missing", "not valid JSON (...)", ...), or None.

    The rule of :func:`mpdlib.report.metricsjson.load_document`: a JSON object with a
    ``"metrics"`` mapping.
    """
    try:
        doc = json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        return "missing"
    except (OSError, UnicodeDecodeError, ValueError) as exc:
        return f"not valid JSON ({exc})"
    if not isinstance(doc, dict) or not isinstance(doc.get("metrics"), dict):
        return 'no "metrics" mapping'
    return None


def writes_metrics(build_dir: Path, cid: str) -> bool:
    """Whether the chapter's last run left a metrics file (``metrics_file`` in its times record).

    True without a record (every chapter of the book writes one): then a missing file
    re-runs it once, and the run records the answer.
    """
    try:
        return bool(json.loads((Path(build_dir) / "times" / f"{cid}.json").read_text()).get("metrics_file", True))
    except (OSError, ValueError, AttributeError):
        return True


def _shown(path: Path) -> str:
    """``path`` relative to the repository when it is inside it, else as it is."""
    try:
        return str(Path(path).relative_to(REPO))
    except ValueError:
        return str(path)


def check_metrics(chapters: dict, book_dir: Path, build_dir: Path) -> list[str]:
    """Make re-run every executed chapter whose metrics file is missing or unreadable; return their ids.

    A chapter's executed notebook (``book/<id>.ipynb``) is dated 1970 (as an override
    run leaves it), so the next make executes the chapter (and the chapters that read it,
    ``after:``) again, with one line naming the file.  A chapter that was never executed
    is out of date anyway; one whose last run wrote no metrics file is not checked
    (:func:`writes_metrics`).
    """
    stale = []
    for cid in chapters:
        nb = book_dir / f"{cid}.ipynb"
        if not nb.is_file() or not writes_metrics(build_dir, cid):
            continue
        path = book_dir / f"{cid}.metrics.json"
        problem = metrics_problem(path)
        if problem is None:
            continue
        os.utime(nb, (0, 0))
        print(f"studies: {_shown(path)}: {problem}; chapter '{cid}' will be executed again")
        stale.append(cid)
    return stale


def generate(studies: Path, notebooks_dir: Path, book_dir: Path, build_dir: Path) -> None:
    chapters = load_studies(studies)
    for cid, entry in chapters.items():
        nb = notebooks_dir / entry["notebook"]
        if not nb.is_file():
            raise StudiesError(f"{studies}: chapter {cid!r}: notebook not found: {nb}")
    bad = check_parameters(chapters, studies, notebooks_dir)   # before anything is written or runs
    if bad:
        raise BadEntries(bad)
    for cid, entry in chapters.items():
        if write_if_different(build_dir / "entries" / f"{cid}.json", entry_text(entry)):
            print(f"studies: entry '{cid}' changed")
    data_files = mpdlib_data_files(REPO)
    write_if_different(build_dir / "mpdlib-data.files", "".join(f + "\n" for f in data_files))
    (build_dir / "mpdlib.files").unlink(missing_ok=True)  # the old list of every mpdlib file
    write_if_different(build_dir / "chapters.mk",
                       chapters_mk(chapters, studies, notebooks_dir, book_dir, build_dir, data_files))
    write_if_different(book_dir / "_toc.yml", toc_yml(chapters, load_parts(studies, chapters)))
    for p in remove_stale(chapters, book_dir, build_dir):
        print(f"studies: removed stale {os.path.relpath(p, REPO)}")
    check_metrics(chapters, book_dir, build_dir)


# ---------------------------------------------------------------------------
# progress
# ---------------------------------------------------------------------------
def last_seconds(build_dir: Path, cid: str) -> float | None:
    """The chapter's last execution time from ``<build-dir>/times/<id>.json``, or None."""
    try:
        return float(json.loads((Path(build_dir) / "times" / f"{cid}.json").read_text())["seconds"])
    except (OSError, ValueError, KeyError, TypeError):
        return None


def progress_line(cid: str, build_dir: Path, progress_dir) -> str | None:
    """``[n/N] <id> (last time 6 s)`` for a chapter that starts under make, or None outside make.

    ``progress_dir`` (the Makefile passes ``MPDLIB_PROGRESS``) holds ``plan``, the ids of the
    chapters this make executes, one a line (N), written before they start.  Each chapter appends
    its id to ``started`` with one ``O_APPEND`` write, atomic also when chapters start at once
    (``make -j``): its line number there is n, the start order, without a lock.  "last time" is
    the chapter's ``seconds`` in ``<build-dir>/times/<id>.json`` ("first run" without one).
    """
    if not progress_dir:
        return None
    progress_dir = Path(progress_dir)
    try:
        plan = [line.strip() for line in (progress_dir / "plan").read_text().splitlines() if line.strip()]
    except OSError:
        plan = []
    try:
        fd = os.open(progress_dir / "started", os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
        try:
            os.write(fd, f"{cid}\n".encode())
        finally:
            os.close(fd)
        started = (progress_dir / "started").read_text().splitlines()
        n = started.index(cid) + 1
    except (OSError, ValueError):
        n = plan.index(cid) + 1 if cid in plan else 1
    total = max(len(plan), n)
    seconds = last_seconds(build_dir, cid)
    last = "first run" if seconds is None else f"last time {seconds:.0f} s" if seconds >= 1 else "last time <1 s"
    return f"[{n}/{total}] {cid} ({last})"


# ---------------------------------------------------------------------------
# report
# ---------------------------------------------------------------------------
def report(studies: Path, book_dir: Path, build_dir: Path) -> None:
    chapters = load_studies(studies)
    print()
    print(f"{'chapter':<24} {'seconds':>9}  finished             parameters")
    print(f"{'-' * 24} {'-' * 9}  {'-' * 19}  {'-' * 10}")
    for cid in chapters:
        tfile = build_dir / "times" / f"{cid}.json"
        try:
            t = json.loads(tfile.read_text())
            extra = " ".join(f"{k}={v}" for k, v in t.get("overrides", {}).items())
            print(f"{cid:<24} {t['seconds']:9.1f}  {t['finished']:<19}  "
                  f"{'studies entry' + (' + ' + extra if extra else '')}")
        except (FileNotFoundError, ValueError, KeyError):
            print(f"{cid:<24} {'-':>9}  (no timing recorded)")
    index = (book_dir / "_build" / "html" / "index.html").resolve()
    print()
    print(f"Book: {index}" if index.is_file() else f"Book not built: {index} missing")


# ---------------------------------------------------------------------------
def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("command", choices=["generate", "report"])
    ap.add_argument("--studies", type=Path, default=DEFAULT_STUDIES)
    ap.add_argument("--notebooks-dir", type=Path, default=None,
                    help="where the notebooks named in the studies file live "
                         "(default: the studies file's directory)")
    ap.add_argument("--book-dir", type=Path, default=DEFAULT_BOOK)
    ap.add_argument("--build-dir", type=Path, default=DEFAULT_BUILD)
    args = ap.parse_args(argv)
    studies = args.studies.resolve()
    notebooks_dir = (args.notebooks_dir or studies.parent).resolve()
    try:
        if args.command == "generate":
            generate(studies, notebooks_dir, args.book_dir.resolve(), args.build_dir.resolve())
        else:
            report(studies, args.book_dir.resolve(), args.build_dir.resolve())
    except BadEntries as exc:
        for line in exc.lines:
            print(f"error: {line}", file=sys.stderr)
        return 2
    except StudiesError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":
    sys.exit(main())
