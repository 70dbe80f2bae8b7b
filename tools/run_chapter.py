#!/usr/bin/env python3
"""Execute one chapter of the book.

    python tools/run_chapter.py <chapter-id> [--params "name=value name2=value2"]

Reads the studies file, converts ``notebooks/<notebook>`` (jupytext MyST
markdown) to a notebook in memory, and runs it with papermill on the
``python3`` kernel with these parameters, later ones winning:

1. the defaults in the notebook's ``parameters`` cell,
2. the chapter's ``parameters:`` in the studies file,
3. ``--params`` overrides,
4. ``chapter_id=<id>`` and ``out_dir=<absolute path of the book dir>``.

Parameter names from 2 and 3 must exist in the notebook's ``parameters`` cell;
an unknown name is refused before anything runs.

The executed notebook goes to ``<book-dir>/<id>.ipynb`` (written to a temporary
file first, moved into place on success).  On failure the notebook's traceback
is printed, the chapter's outputs (``<id>.ipynb``, ``<id>.results.csv``,
``<id>.metrics.json`` and the built page ``_build/html/<id>.html``) are deleted
so that no stale page is published, and the exit status is 1.

A run with ``--params`` overrides leaves the executed notebook dated 1970, so the
next ``make book`` re-executes it from the studies entry alone.

A run that leaves a ``<id>.metrics.json`` that is no chapter metrics file (not JSON,
or no ``"metrics"``: see ``studies.metrics_problem``) fails like a failing cell.  The
timing record ``<build-dir>/times/<id>.json`` notes whether the run left a metrics
file (``metrics_file``): ``tools/studies.py generate`` re-runs a chapter whose
metrics file has gone missing or been cut short since, unless it writes none.

Dependencies: a last cell, appended to the notebook before it runs, records which
files under the repository's ``mpdlib/`` the kernel imported (``sys.modules``).
After a successful run (with or without overrides) they are written, atomically and
before the notebook is moved into place, to ``<build-dir>/deps/<id>.d`` in make
syntax (gcc ``-MD -MP`` style, see ``studies.deps_mk``); the Makefile includes these
files, so editing a library module re-executes only the chapters that imported it.
The recording cell prints nothing and is removed from the executed notebook.  A
failed run deletes the deps file with the chapter's other outputs.
"""

from __future__ import annotations

import argparse
import datetime as _dt
import io
import json
import os
import re
import shlex
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import studies as S  # noqa: E402

KERNEL = "python3"
ANSI = re.compile(r"\x1b\[[0-9;]*[A-Za-z]")


def notebook_parameters(nb) -> dict:
    """{name: default source} for the names assigned in the ``parameters`` cell.

    The first code cell tagged ``parameters`` is parsed with :mod:`ast`, which
    (unlike papermill's line-based inspection, which skips any line holding a
    second ``=``, e.g. in a comment) sees every top-level assignment.
    """
    import ast

    cell = next((c for c in nb.cells if c.cell_type == "code"
                 and "parameters" in c.get("metadata", {}).get("tags", [])), None)
    if cell is None:
        return {}
    source = cell.source
    try:  # turn IPython magics into plain Python first
        from IPython.core.inputtransformer2 import TransformerManager

        source = TransformerManager().transform_cell(source)
    except Exception:  # noqa: BLE001
        pass
    try:
        tree = ast.parse(source)
    except SyntaxError as exc:
        raise S.StudiesError(f"cannot parse the notebook's parameters cell: {exc}") from None
    names: dict = {}
    # the lines split once, as ast.get_source_segment splits them (which would split them again for
    # every name: seconds for the 31 entries tools/studies.py generate checks)
    lines = io.StringIO(source, newline="").readlines()

    def segment(node):
        first, last = node.lineno - 1, node.end_lineno - 1
        if first == last:
            return lines[first].encode()[node.col_offset:node.end_col_offset].decode()
        return "".join([lines[first].encode()[node.col_offset:].decode(), *lines[first + 1:last],
                        lines[last].encode()[:node.end_col_offset].decode()])

    def add(target, value):
        if isinstance(target, ast.Name):
            names[target.id] = segment(value) if value else None
        elif isinstance(target, (ast.Tuple, ast.List)):
            for elt in target.elts:
                add(elt, None)

    for node in tree.body:
        if isinstance(node, ast.Assign):
            for t in node.targets:
                add(t, node.value)
        elif isinstance(node, ast.AnnAssign):
            add(node.target, node.value)
    return names


def retitle(nb, title: str) -> None:
    """Make the studies-file title the page title.

    Only when the first markdown cell starts with a level-1 heading; that line
    is replaced, nothing else in the notebook is touched.
    """
    first = next((c for c in nb.cells if c.cell_type == "markdown"), None)
    if first is None:
        return
    lines = first.source.split("\n")
    if lines and re.match(r"^# \S", lines[0]):
        lines[0] = f"# {title}"
        first.source = "\n".join(lines)


def namespace_labels(nb, cid: str) -> list[str]:
    """Prefix every label the notebook defines with ``<chapter id>-``.

    One notebook serves several chapters, but Sphinx labels are global to the
    book: two pages defining ``fig-flows`` is a "duplicate label" warning (an
    error here) and a reference could land on the other chapter's figure.  So
    ``fig-flows`` becomes ``nominal-agr-fig-flows`` in the executed notebook,
    in the definition and in every reference from a markdown cell:

    * definitions: cell metadata ``mystnb: figure: name:``, ``(label)=`` lines,
      ``:name:``/``:label:`` directive options, ``$$ ... $$ (label)``;
    * references: ``{numref}``, ``{ref}`` and ``{eq}`` roles (also ``text <label>``),
      ``[text](#label)`` links.
    """
    labels: set[str] = set()
    for cell in nb.cells:
        fig = cell.get("metadata", {}).get("mystnb", {}).get("figure", {})
        if isinstance(fig, dict) and fig.get("name"):
            labels.add(str(fig["name"]))
        if cell.cell_type == "markdown":
            labels.update(re.findall(r"^\(([^()\s]+)\)=\s*$", cell.source, re.M))
            labels.update(re.findall(r"^\s*:(?:name|label):\s*(\S+)\s*$", cell.source, re.M))
            labels.update(re.findall(r"\$\$\s*\(([^()\s]+)\)", cell.source))
    if not labels:
        return []
    new = lambda lab: f"{cid}-{lab}" if lab in labels else lab  # noqa: E731

    def role(m):
        body = m.group(2)
        inner = re.match(r"^(.*<)([^<>]+)(>)$", body, re.S)
        body = (inner.group(1) + new(inner.group(2)) + inner.group(3)) if inner else new(body)
        return f"{{{m.group(1)}}}`{body}`"

    for cell in nb.cells:
        fig = cell.get("metadata", {}).get("mystnb", {}).get("figure", {})
        if isinstance(fig, dict) and fig.get("name"):
            fig["name"] = new(str(fig["name"]))
        if cell.cell_type != "markdown":
            continue
        src = cell.source
        src = re.sub(r"^\(([^()\s]+)\)=(\s*)$", lambda m: f"({new(m.group(1))})={m.group(2)}", src, flags=re.M)
        src = re.sub(r"^(\s*:(?:name|label):\s*)(\S+)(\s*)$",
                     lambda m: m.group(1) + new(m.group(2)) + m.group(3), src, flags=re.M)
        src = re.sub(r"(\$\$\s*)\(([^()\s]+)\)", lambda m: f"{m.group(1)}({new(m.group(2))})", src)
        src = re.sub(r"\{(numref|ref|eq)\}`([^`]+)`", role, src)
        src = re.sub(r"\]\(#([^()\s]+)\)", lambda m: f"](#{new(m.group(1))})", src)
        cell.source = src
    return sorted(labels)


DEPS_TAG = "record-mpdlib-imports"  # the recording cell; removed from the executed notebook

DEPS_CELL = """\
def __record_mpdlib_imports(root, out):
    # tools/run_chapter.py: the files under mpdlib/ this kernel imported (not on the page)
    import json, os, sys
    roots = {os.path.abspath(root), os.path.realpath(root)}
    inside, elsewhere = set(), set()
    for name, module in list(sys.modules.items()):
        try:
            path = getattr(module, "__file__", None)
        except Exception:
            continue
        if not isinstance(path, str):
            continue
        for p in (os.path.abspath(path), os.path.realpath(path)):
            r = next((r for r in roots if p.startswith(r + os.sep)), None)
            if r is not None:
                inside.add(os.path.relpath(p, r).replace(os.sep, "/"))
                break
        else:
            if name == "mpdlib" or name.startswith("mpdlib."):
                elsewhere.add(path)
    with open(out + ".tmp", "w") as f:
        json.dump({"files": sorted(inside), "elsewhere": sorted(elsewhere)}, f)
    os.replace(out + ".tmp", out)
__record_mpdlib_imports(%(root)r, %(out)r)
del __record_mpdlib_imports
"""


def add_deps_cell(nb, record: Path) -> None:
    """Append the cell that writes the kernel's mpdlib imports to ``record`` (JSON)."""
    import nbformat

    src = DEPS_CELL % {"root": str(S.REPO / "mpdlib"), "out": str(record)}
    nb.cells.append(nbformat.v4.new_code_cell(src, metadata={"tags": [DEPS_TAG, "remove-cell"]}))


FIGURE_DPI = 200
"""Resolution of every figure of the book: a 9-inch figure is about 1500 px wide, sharp on any screen."""

FIGURE_CELL = f"""\
# tools/run_chapter.py: one figure resolution for the whole book (not on the page)
import matplotlib
matplotlib.rcParams.update({{"figure.dpi": {FIGURE_DPI}, "savefig.dpi": {FIGURE_DPI}}})
"""


def add_figure_cell(nb) -> None:
    """Prepend the cell that sets the figure resolution (removed with the recording cell after the run)."""
    import nbformat

    nb.cells.insert(0, nbformat.v4.new_code_cell(FIGURE_CELL, metadata={"tags": [DEPS_TAG, "remove-cell"]}))


def add_alt_text(nb) -> int:
    """Give every captioned figure cell an alt text: its caption, without MyST roles (not the image's hash).

    A cell that sets ``mystnb: image: alt:`` itself keeps it. Returns the number of cells changed.
    """
    n = 0
    for cell in nb.cells:
        meta = cell.get("metadata", {}).get("mystnb", {})
        cap = meta.get("figure", {}).get("caption") if isinstance(meta.get("figure"), dict) else None
        if not cap or (isinstance(meta.get("image"), dict) and meta["image"].get("alt")):
            continue
        text = re.sub(r"\{[a-z]+\}`([^`]*)`", lambda m: m.group(1).split("<")[0].strip(), str(cap))  # {doc}`x <y>`
        meta.setdefault("image", {})["alt"] = " ".join(text.replace("`", "").split())
        n += 1
    return n


def remove_deps_cell(path: Path) -> None:
    """Drop the recording and figure cells (tagged ``DEPS_TAG``) from the executed notebook."""
    import nbformat

    nb = nbformat.read(str(path), as_version=4)
    nb.cells = [c for c in nb.cells if DEPS_TAG not in c.get("metadata", {}).get("tags", [])]
    nbformat.write(nb, str(path))


def all_library_files() -> list[Path]:
    root = S.REPO / "mpdlib"
    return sorted(p for p in root.rglob("*.py") if "__pycache__" not in p.parts)


def imported_files(cid: str, record: Path) -> list[Path]:
    """The files under mpdlib/ the kernel imported, from the recording cell's JSON.

    Conservatively every ``.py`` file under mpdlib/ when the record is missing, or
    when the kernel imported an ``mpdlib`` module from outside this repository (then
    it did not run this checkout's library and its imports say nothing about it).
    """
    try:
        data = json.loads(record.read_text(encoding="utf-8"))
    except (OSError, ValueError) as exc:
        print(f"run_chapter: {cid}: warning: no record of the imported mpdlib files ({exc}); "
              "the chapter depends on all of mpdlib/", file=sys.stderr)
        return all_library_files()
    if data.get("elsewhere"):
        print(f"run_chapter: {cid}: warning: the kernel imported mpdlib from outside "
              f"{S.REPO / 'mpdlib'}: {', '.join(data['elsewhere'])}; "
              "the chapter depends on all of mpdlib/", file=sys.stderr)
        return all_library_files()
    return [S.REPO / "mpdlib" / f for f in data["files"]]


RESERVED = ("chapter_id", "out_dir", "thesis_text")  # always set by this script


def check_names(requested: dict, allowed: dict, origin: str, cid: str) -> None:
    reserved = [name for name in requested if name in RESERVED]
    if reserved:
        raise S.StudiesError(
            f"chapter {cid!r}: {', '.join(reserved)} ({origin}) is set by "
            "tools/run_chapter.py and cannot be overridden"
        )
    unknown = [name for name in requested if name not in allowed]
    if unknown:
        names = ", ".join(repr(n) for n in unknown)
        raise S.StudiesError(
            f"chapter {cid!r}: unknown parameter {names} ({origin}); the notebook's "
            f"'parameters' cell defines: {', '.join(allowed) or '(nothing)'}"
        )


WELL_PREFIX = "well."


def fold_well_fields(params: dict, allowed: dict, origin: str, cid: str) -> dict:
    """``well.<field>=v`` entries become one ``well_overrides`` mapping; unknown well fields are refused.

    ``make chapter CH=continuous-agr P="well.total_depth_m=6000"`` changes one field
    of the chapter's well (:mod:`mpdlib.wells`).
    """
    dotted = {k[len(WELL_PREFIX):]: v for k, v in params.items() if k.startswith(WELL_PREFIX)}
    if not dotted:
        return dict(params)
    if "well_overrides" not in allowed:
        raise S.StudiesError(f"chapter {cid!r}: {', '.join(WELL_PREFIX + k for k in dotted)} ({origin}): this "
                             f"chapter takes no well")
    sys.path.insert(0, str(S.REPO))
    from mpdlib.wells import FIELDS
    unknown = sorted(set(dotted) - set(FIELDS))
    if unknown:
        raise S.StudiesError(f"chapter {cid!r}: unknown well field(s) {unknown} ({origin}); a well file has: "
                             f"{', '.join(FIELDS)}")
    out = {k: v for k, v in params.items() if not k.startswith(WELL_PREFIX)}
    out["well_overrides"] = {**(out.get("well_overrides") or {}), **dotted}
    return out


def anchor_well_path(params: dict, base: Path, origin: str, cid: str) -> dict:
    """A ``well`` given as a relative path to a YAML file is taken relative to ``base``.

    ``base`` is the directory the command runs in (for ``make chapter``: the
    repository) for the command line, and the studies file's directory for an
    entry; the notebook itself runs in ``notebooks/``. A missing file is refused here.
    """
    well = params.get("well")
    if not isinstance(well, str) or not well.endswith((".yml", ".yaml")):
        return params
    path = Path(well) if os.path.isabs(well) else (base / well).resolve()
    if not path.is_file():
        raise S.StudiesError(f"chapter {cid!r}: well = {well!r} ({origin}): no such well file {path}")
    return {**params, "well": str(path)}


def _git(*args: str) -> str:
    try:
        return subprocess.run(["git", *args], cwd=S.REPO, capture_output=True, text=True,
                              timeout=20).stdout.strip()
    except (OSError, subprocess.SubprocessError):
        return ""


def entry_parameters(cid: str, entry: dict, nb, studies: Path) -> tuple[dict, dict]:
    """(the names the notebook's parameters cell defines, the entry's parameters ready to validate).

    ``well.<field>`` entries folded into ``well_overrides``, the names checked against
    the cell, a relative ``well`` file anchored at the studies file's directory; a
    :class:`studies.StudiesError` names what is wrong.  Shared with ``tools/studies.py
    generate``, which checks every entry this way before any chapter runs.
    """
    allowed = notebook_parameters(nb)
    origin = f"studies file {Path(studies).name}"
    params = fold_well_fields(entry["parameters"], allowed, origin, cid)
    check_names(params, allowed, origin, cid)
    return allowed, anchor_well_path(params, Path(studies).parent, origin, cid)


def validate(nb, params: dict) -> None:
    """Validate ``params`` against the schema the notebook's parameters cell names (ValueError naming the field,
    its value and the allowed range); a notebook without a schema is not checked here."""
    from mpdlib.studies.schema import RESERVED, schema_of_cell
    cell = next((c for c in nb.cells if "parameters" in c.get("metadata", {}).get("tags", [])), None)
    schema = schema_of_cell(cell.source) if cell is not None else None
    if schema is not None:
        reserved = {name for name, _, _ in RESERVED}
        schema.from_params(**{k: v for k, v in params.items() if k not in reserved})


def ipc_kernel_manager(directory: str):
    """A kernel manager whose kernel talks over IPC sockets in ``directory``, not over local TCP.

    The chapter's kernel is private to this process: IPC sockets in a fresh temporary directory keep it
    so, and the kernel does not warn about unencrypted TCP on every chapter. It is not interrupted on
    shutdown (papermill shuts it down only after the last cell).
    """
    from jupyter_client.manager import AsyncKernelManager
    from traitlets import default

    class IPCKernelManager(AsyncKernelManager):
        @default("transport")
        def _transport_default(self):
            return "ipc"

        @default("ip")
        def _ip_default(self):
            return os.path.join(directory, "kernel")

        async def _async_interrupt_kernel(self):
            # jupyter_client (8.x) interrupts the kernel before asking it to shut down; a kernel that is done
            # needs no interrupt, and the SIGINT can land while it still flushes its output, where it prints
            # "KeyboardInterrupt caught in kernel" into the chapter's log
            if self.shutting_down:
                return
            await super()._async_interrupt_kernel()

    return IPCKernelManager


def provenance_markdown(cid: str, source: Path, params: dict, overrides: dict, seconds: float,
                        book_dir: Path, seed=None) -> str:
    """The provenance box of a chapter: parameters, seed, code version, packages, time, downloads."""
    from importlib import metadata

    commit = _git("rev-parse", "--short", "HEAD") or "unknown"
    dirty = _git("status", "--porcelain", "--", "mpdlib", "notebooks", "tools")
    state = "with uncommitted changes" if dirty else "clean"
    pk = []
    for name in ("mpdlib", "numpy", "scipy", "filterpy", "matplotlib", "papermill", "jupyter-book", "jupytext"):
        try:
            pk.append(f"{name} {metadata.version(name)}")
        except metadata.PackageNotFoundError:
            pass
    pk.append(f"python {sys.version.split()[0]}")
    shown = {k: v for k, v in params.items() if k not in RESERVED}
    lines = [
        ":::{admonition} Provenance",
        ":class: tip, dropdown",
        f"- **chapter** `{cid}`, notebook `notebooks/{source.name}`, executed "
        f"{_dt.datetime.now().strftime('%Y-%m-%d %H:%M:%S')} in {seconds:.1f} s",
        "- **parameters** " + ("from the studies entry" if not overrides else
                               "from the studies entry, with overrides "
                               + ", ".join(f"`{k}={v!r}`" for k, v in overrides.items()))
        + (": " + ", ".join(f"`{k}={v!r}`" for k, v in shown.items()) if shown else
           " (the notebook's defaults)") + "; the box below lists every parameter",
        f"- **seed** `{seed}`" if seed is not None else "- **seed** none (a deterministic chapter)",
        f"- **code** mpdlib commit `{commit}` ({state})",
        "- **packages** " + ", ".join(pk),
    ]
    files = [f for f in (f"{cid}.results.csv", f"{cid}.metrics.json") if (book_dir / f).is_file()]
    if files:
        lines.append("- **download** " + ", ".join(f"{{download}}`{f} <{f}>`" for f in files))
    lines.append(":::")
    return "\n".join(lines)






def _shows_summary(cell) -> bool:
    """Whether a cell shows the chapter's summary box: a code cell's output, or the markdown that pastes it."""
    from mpdlib.report.summary import GLUE_KEY, SUMMARY_CLASS
    if cell.cell_type == "markdown":
        return f"{{glue}} {GLUE_KEY}" in cell.source
    return cell.cell_type == "code" and any(
        SUMMARY_CLASS in "".join(o.get("data", {}).get("text/html", "")) for o in cell.get("outputs", []))


def add_provenance(path: Path, text: str) -> None:
    """Insert the provenance box after the chapter's summary box, or after its title cell when there is none."""
    import nbformat

    nb = nbformat.read(str(path), as_version=4)
    cell = nbformat.v4.new_markdown_cell(text)
    first = next((i for i, c in enumerate(nb.cells) if c.cell_type == "markdown"), -1)
    summary = next((i for i, c in enumerate(nb.cells) if i >= first and _shows_summary(c)), first)
    nb.cells.insert(summary + 1, cell)
    nbformat.write(nb, str(path))


def override_title(title: str, overrides: dict, shown: int = 3) -> str:
    """The page title of a rerun: the studies title, then the overrides (at most ``shown`` of them named).

    >>> override_title("AGR, BHP every 30 s", {"bhp_interval_s": 20.0})
    'AGR, BHP every 30 s (rerun with bhp_interval_s = 20.0)'
    """
    if not overrides:
        return title
    def short(v):
        r = repr(v)
        return r if len(r) <= 30 else r[:27] + "..."
    named = [f"{k} = {short(v)}" for k, v in list(overrides.items())[:shown]]
    more = len(overrides) - shown
    return f"{title} (rerun with {', '.join(named)}" + (f" and {more} more" if more > 0 else "") + ")"


HEADING = re.compile(r"^#{1,6} \S", re.M)


def promote_headings(path: Path) -> int:
    """Make the headings a chapter's code prints (Markdown outputs of ``remove-input`` cells) real sections.

    A heading inside an output is rendered, but it is no section: it has no number and is missing from the page
    contents. Each such output is split at its heading lines; each heading becomes a markdown cell, and the
    outputs after it move to a copy of the code cell (no source, the same tags), so the page reads as before.
    Cells with figure metadata are left alone. Returns the number of headings promoted.
    """
    import copy

    import nbformat
    from nbformat.corpus.words import generate_corpus_id

    nb = nbformat.read(str(path), as_version=4)
    out, n = [], 0
    for cell in nb.cells:
        tags = cell.get("metadata", {}).get("tags", [])
        if (cell.cell_type != "code" or "remove-input" not in tags or "mystnb" in cell.get("metadata", {})
                or not any(HEADING.search(o.get("data", {}).get("text/markdown", "")) for o in cell.outputs)):
            out.append(cell)
            continue
        parts = [(None, [])]                      # (heading, outputs)
        for o in cell.outputs:
            text = o.get("data", {}).get("text/markdown")
            if text is None or not HEADING.search(text):
                parts[-1][1].append(o)
                continue
            starts = [m.start() for m in HEADING.finditer(text)]
            chunks = [text[:starts[0]]] + [text[a:b] for a, b in zip(starts, starts[1:] + [len(text)])]
            for i, chunk in enumerate(chunks):
                if i:
                    head, _, rest = chunk.partition("\n")
                    parts.append((head.strip(), []))
                    n += 1
                    chunk = rest
                if chunk.strip():
                    piece = copy.deepcopy(o)
                    piece["data"] = {"text/markdown": chunk.strip("\n")}
                    parts[-1][1].append(piece)
        for i, (head, outputs) in enumerate(parts):
            if head is not None:
                out.append(nbformat.v4.new_markdown_cell(head))
            if outputs or i == 0:
                c = copy.deepcopy(cell)
                c.outputs = outputs
                if i:
                    c.source = ""
                    c["id"] = generate_corpus_id()
                out.append(c)
    if n:
        nb.cells = out
        nbformat.write(nb, str(path))
    return n


def hide_injected_cell(path: Path) -> None:
    """Tag papermill's injected-parameters cell ``remove-cell``: the page shows its own box."""
    import nbformat

    nb = nbformat.read(str(path), as_version=4)
    for cell in nb.cells:
        tags = cell.get("metadata", {}).get("tags", [])
        if "injected-parameters" in tags and "remove-cell" not in tags:
            tags.append("remove-cell")
    nbformat.write(nb, str(path))


def remove_outputs(cid: str, book_dir: Path, build_dir: Path) -> None:
    for p in S.chapter_outputs(cid, book_dir) + [S.deps_file(build_dir, cid)]:
        if p.exists():
            p.unlink()
            print(f"run_chapter: removed {p}", file=sys.stderr)


class UnreadableOutput(Exception):
    """The chapter ran, but left a metrics file that is no chapter metrics file (not JSON, no "metrics")."""


TRACEBACK_TAIL = 30   # lines of a failed chapter's traceback shown in the terminal; the log file has all


def print_failure(cid: str, exc: BaseException, log: Path | None = None) -> None:
    """Report a failed chapter: the end of its traceback, then one line with the error, and the log file.

    The whole traceback (the notebook's, for an error in a cell) goes to ``log``; the terminal gets its last
    :data:`TRACEBACK_TAIL` lines, which hold the failing frame, and the error in one line at the end.
    """
    import traceback

    bar = "=" * 78
    tb = getattr(exc, "traceback", None)  # papermill.PapermillExecutionError
    if tb:
        cell = getattr(exc, "exec_count", None)
        text = f"notebook traceback (cell [{cell}]):\n\n" + ANSI.sub("", "\n".join(tb))
        one = f"{getattr(exc, 'ename', type(exc).__name__)}: {getattr(exc, 'evalue', exc)} (cell [{cell}])"
    else:
        text = "".join(traceback.format_exception(type(exc), exc, exc.__traceback__))
        one = f"{type(exc).__name__}: {exc}"
    lines = text.rstrip().split("\n")
    shown = lines if len(lines) <= TRACEBACK_TAIL else ["...", *lines[-TRACEBACK_TAIL:]]
    where = ""
    if log is not None:
        try:
            log.parent.mkdir(parents=True, exist_ok=True)
            log.write_text(text + "\n")
            where = f"; full traceback in {log}"
        except OSError:
            pass
    print(f"\n{bar}\nchapter '{cid}' FAILED\n" + "\n".join(shown) + f"\n{bar}", file=sys.stderr)
    print(f"run_chapter: {cid}: {one}{where}", file=sys.stderr)


def run(cid: str, overrides: dict, studies: Path, notebooks_dir: Path,
        book_dir: Path, build_dir: Path, log_output: bool = False,
        check_only: bool = False) -> int:
    import jupytext
    import papermill

    chapters = S.load_studies(studies)
    if cid not in chapters:
        raise S.StudiesError(
            f"no chapter {cid!r} in {studies}; chapters: {', '.join(chapters)}"
        )
    entry = chapters[cid]
    source = notebooks_dir / entry["notebook"]
    if not source.is_file():
        raise S.StudiesError(f"chapter {cid!r}: notebook not found: {source}")

    nb = jupytext.read(source)
    # the executed notebook must name the kernel we run it with
    nb.metadata["kernelspec"] = {"name": KERNEL, "display_name": "Python 3",
                                 "language": "python"}
    allowed = notebook_parameters(nb)
    # a command-line typo leaves the published chapter alone ...
    overrides = fold_well_fields(overrides, allowed, "command line", cid)
    check_names(overrides, allowed, "command line", cid)
    overrides = anchor_well_path(overrides, Path.cwd(), "command line", cid)
    try:
        _, entry_params = entry_parameters(cid, entry, nb, studies)
    except S.StudiesError:
        # ... but a chapter whose studies entry cannot run is not published
        remove_outputs(cid, book_dir, build_dir)
        raise
    params = dict(entry_params)
    if "well_overrides" in overrides and "well_overrides" in params:   # a field changed on the command line
        overrides = {**overrides, "well_overrides": {**params["well_overrides"], **overrides["well_overrides"]}}
    params.update(overrides)
    try:
        validate(nb, params)             # the merged parameters, before any kernel starts
    except ValueError as exc:
        origin = "the command line" if overrides else f"studies file {studies.name}"
        if not overrides:                # a chapter whose studies entry cannot run is not published
            remove_outputs(cid, book_dir, build_dir)
        raise S.StudiesError(f"chapter {cid!r} ({origin}): {exc}"
                             + ("; the previous page is kept" if overrides and (book_dir / f"{cid}.ipynb").exists()
                                else "")) from None
    if check_only:
        return 0

    book_dir.mkdir(parents=True, exist_ok=True)
    params["chapter_id"] = cid
    params["out_dir"] = str(book_dir)
    if "thesis_text" in allowed:  # the chapter's account of the thesis, from its studies entry
        params["thesis_text"] = entry.get("thesis", "")
    retitle(nb, override_title(entry["title"], overrides))
    namespace_labels(nb, cid)

    target = book_dir / f"{cid}.ipynb"
    tmp = book_dir / f".{cid}.{os.getpid()}.tmp.ipynb"
    deps = S.deps_file(build_dir, cid)
    deps.parent.mkdir(parents=True, exist_ok=True)
    record = deps.with_name(f".{cid}.{os.getpid()}.imports.json")
    add_deps_cell(nb, record)
    add_figure_cell(nb)
    add_alt_text(nb)
    shown = " ".join(f"{k}={v!r}" for k, v in params.items() if k not in ("out_dir", "thesis_text"))
    progress = S.progress_line(cid, build_dir, os.environ.get("MPDLIB_PROGRESS"))  # under make: [n/N] ...
    if progress:
        print(progress, flush=True)
    print(f"run_chapter: {cid}: {source.name} [{shown}]", flush=True)

    t0 = time.perf_counter()
    try:
        with tempfile.TemporaryDirectory(prefix="mpdlib-kernel-") as kernel_dir:
            papermill.execute_notebook(
                nb, str(tmp), parameters=params, kernel_name=KERNEL,
                cwd=str(source.parent), progress_bar=False, log_output=log_output,
                kernel_manager_class=ipc_kernel_manager(kernel_dir),
            )
        metrics = book_dir / f"{cid}.metrics.json"
        problem = S.metrics_problem(metrics)
        if problem not in (None, "missing"):   # make would re-run it for ever: a failed chapter
            raise UnreadableOutput(f"the chapter wrote {metrics}, which is not a chapter metrics file: {problem}")
    except BaseException as exc:  # noqa: BLE001 (includes KeyboardInterrupt)
        seconds = time.perf_counter() - t0
        tmp.unlink(missing_ok=True)
        record.unlink(missing_ok=True)
        print_failure(cid, exc, build_dir / "logs" / f"{cid}.log")
        if overrides and target.exists():   # a rerun with overrides that fails leaves the good page alone
            print(f"run_chapter: {cid}: the previous page, notebook and data are kept", file=sys.stderr)
        else:                               # a studies-file run that fails is not published
            remove_outputs(cid, book_dir, build_dir)
            (build_dir / "times" / f"{cid}.json").unlink(missing_ok=True)
        print(f"run_chapter: {cid}: failed after {seconds:.1f} s", file=sys.stderr)
        return 1
    seconds = time.perf_counter() - t0
    # the deps file before the notebook is last written and moved into place: make
    # must not see it newer than the notebook, nor a notebook without its deps
    S.write_if_different(deps, S.deps_mk(cid, book_dir, imported_files(cid, record)))
    record.unlink(missing_ok=True)
    promote_headings(tmp)
    hide_injected_cell(tmp)
    remove_deps_cell(tmp)
    seed = params.get("seed", allowed.get("seed"))  # the studies value, else the notebook's default
    add_provenance(tmp, provenance_markdown(cid, source, params, overrides, seconds, book_dir, seed))
    os.replace(tmp, target)
    if overrides:
        # not the studies-file result: make must re-run it on the next `make book`
        os.utime(target, (0, 0))

    times = build_dir / "times"
    times.mkdir(parents=True, exist_ok=True)
    S.write_if_different(times / f"{cid}.json", json.dumps({
        "chapter": cid,
        "seconds": round(seconds, 2),
        "finished": _dt.datetime.now().strftime("%Y-%m-%d %H:%M:%S"),
        "overrides": {k: str(v) for k, v in overrides.items()},
        # tools/studies.py generate re-runs the chapter when this file goes missing or is cut short
        "metrics_file": (book_dir / f"{cid}.metrics.json").is_file(),
    }, indent=1) + "\n")
    print(f"run_chapter: {cid}: executed in {seconds:.1f} s -> {target}", flush=True)
    return 0


def _build_dir(args):
    """The build dir: given, or build/ for the book, or one beside another book dir (never the book's records)."""
    if args.build_dir is not None:
        return args.build_dir
    return S.DEFAULT_BUILD if args.book_dir.resolve() == S.DEFAULT_BOOK else args.book_dir / ".build"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(
        description="Execute one chapter of the book with papermill.",
        epilog="Values are parsed like papermill -p: True/False/None, int, float, else str; a value starting "
               "with [ or { is a YAML list or mapping, e.g. P=\"band_sweep_bar=[1,2.5]\".",
    )
    ap.add_argument("chapter", help="chapter id in the studies file")
    ap.add_argument("--params", "-P", default="",
                    help='overrides, e.g. "seed=3 t_end_s=300" (shell-quoted)')
    ap.add_argument("-p", "--parameter", nargs=2, action="append", default=[],
                    metavar=("NAME", "VALUE"), help="one override (repeatable)")
    ap.add_argument("--studies", type=Path, default=S.DEFAULT_STUDIES)
    ap.add_argument("--notebooks-dir", type=Path, default=None,
                    help="default: the studies file's directory")
    ap.add_argument("--book-dir", type=Path, default=S.DEFAULT_BOOK)
    ap.add_argument("--build-dir", type=Path, default=None,
                    help="deps and timing records (default: build/ for the book, <book-dir>/.build for another)")
    ap.add_argument("--log-output", action="store_true",
                    help="stream the notebook's output while it runs")
    ap.add_argument("--check", action="store_true",
                    help="only check the chapter id, parameter names and values, run nothing")
    args = ap.parse_args(argv)

    studies = args.studies.resolve()
    try:
        overrides = S.parse_assignments(shlex.split(args.params))
        overrides.update(S.parse_assignments([f"{n}={v}" for n, v in args.parameter]))
        return run(args.chapter, overrides, studies,
                   (args.notebooks_dir or studies.parent).resolve(),
                   args.book_dir.resolve(), _build_dir(args).resolve(), args.log_output,
                   check_only=args.check)
    except S.StudiesError as exc:
        print(f"run_chapter: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
