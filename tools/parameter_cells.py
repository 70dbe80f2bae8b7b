#!/usr/bin/env python3
"""Write (or check) each chapter notebook's ``parameters`` cell from its schema.

A notebook's parameters cell starts with the line
``# generated from <module>.<Schema> by tools/parameter_cells.py ...``; the rest
of the cell is :func:`mpdlib.studies.schema.parameters_cell` of that schema:
every parameter with its default, unit, range and doc. The schema is the only
place a parameter is defined; this tool keeps the notebooks in step.

    python tools/parameter_cells.py            # rewrite the cells that differ
    python tools/parameter_cells.py --check    # exit 1 and list the cells that differ
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO))

from mpdlib.studies.schema import parameters_cell, schema_of_cell  # noqa: E402

FENCE = "```{code-cell} ipython3"


def parameter_cell_span(text: str):
    """``(start, end, source)`` of the parameters cell's source in a MyST notebook's text, or None."""
    pos = 0
    while True:
        i = text.find(FENCE, pos)
        if i < 0:
            return None
        head_end = text.index("\n", i) + 1
        j = head_end
        # option lines (":tags: [...]") come first, then a blank line, then the source
        while text.startswith(":", j):
            j = text.index("\n", j) + 1
        options = text[head_end:j]
        if text.startswith("\n", j):
            j += 1
        end = text.index("\n```", j - 1) + 1
        if "parameters" in options:
            return j, end, text[j:end]
        pos = end


def check_notebook(path: Path, write: bool) -> str | None:
    """None if the cell is current (or rewritten with ``write``); else a message."""
    text = path.read_text(encoding="utf-8")
    span = parameter_cell_span(text)
    if span is None:
        return f"{path.name}: no parameters cell"
    start, end, source = span
    schema = schema_of_cell(source)
    if schema is None:
        return f"{path.name}: the parameters cell does not name its schema (first line '# generated from ...')"
    want = parameters_cell(schema) + "\n"
    if source == want:
        return None
    if write:
        path.write_text(text[:start] + want + text[end:], encoding="utf-8")
        print(f"parameter_cells: rewrote {path.relative_to(REPO)} from {schema.__module__}.{schema.__qualname__}")
        return None
    return f"{path.name}: the parameters cell differs from {schema.__module__}.{schema.__qualname__}"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--check", action="store_true", help="report, do not write")
    ap.add_argument("notebooks", nargs="*", type=Path, help="default: notebooks/*.md")
    args = ap.parse_args(argv)
    paths = args.notebooks or sorted((REPO / "notebooks").glob("*.md"))
    problems = [m for p in paths if (m := check_notebook(p.resolve(), write=not args.check))]
    for m in problems:
        print(f"parameter_cells: {m}", file=sys.stderr)
    return 1 if problems else 0


if __name__ == "__main__":
    sys.exit(main())
