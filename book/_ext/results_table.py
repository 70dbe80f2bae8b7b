"""The index page's results table, from the chapters' own summary boxes.

Every chapter writes the items of its summary box into ``<id>.metrics.json`` under
``metrics.summary`` (``mpdlib.report.summary``). At build time this extension
replaces the line ``<!-- results-table -->`` of ``index.md`` with a table of
them, one row per item, in the order of ``_toc.yml``: chapter (its id, linked), what the
thesis says, our number, the verdict and the set-up it rests on. Nothing is typed
in; a chapter without a metrics file or summary gets a row that says so.
"""

import json
from pathlib import Path

MARKER = "<!-- results-table -->"


def _toc_files(node, out):
    if isinstance(node, dict):
        if "file" in node:
            out.append(str(node["file"]))
        for v in node.values():
            _toc_files(v, out)
    elif isinstance(node, list):
        for v in node:
            _toc_files(v, out)
    return out


def _cell(text):
    return " ".join(str(text).split()).replace("|", "\\|")


def results_table(srcdir):
    """The Markdown table of every chapter's summary items, in toc order."""
    import yaml
    src = Path(srcdir)
    toc = yaml.safe_load((src / "_toc.yml").read_text())
    rows = []
    for doc in _toc_files(toc, []):
        stem = Path(doc).stem
        path = src / f"{stem}.metrics.json"
        if not path.is_file():
            continue            # not a chapter (intro, references)
        try:
            items = json.loads(path.read_text()).get("metrics", {}).get("summary")
        except json.JSONDecodeError as exc:
            raise RuntimeError(f"results table: cannot read {path}: {exc}") from None
        if not items:
            rows.append(f"| {{doc}}`{stem} <{stem}>` | — | no summary in {path.name} | — |")
            continue
        for i, it in enumerate(items):         # the chapter is named (by its id, linked) on its first row only
            claim = _cell(it["claim"]) + (f" ({_cell(it['section'])})" if it.get("section") else "")
            rows.append(f"| {f'{{doc}}`{stem} <{stem}>`' if i == 0 else ''} | {claim} | {_cell(it['number'])} | "
                        f"**{_cell(it['verdict'])}**, on {_cell(it['setup'])} |")
    head = ["| chapter | what the thesis says (section) | our number | verdict, and what it rests on |",
            "|---|---|---|---|"]
    return "\n".join(["```{table} Every chapter's result, from its own summary box", ":class: results-table",
                      ""] + head + rows + ["```"])


def _source_read(app, docname, source):
    if docname == "index" and MARKER in source[0]:
        source[0] = source[0].replace(MARKER, results_table(app.srcdir))


def setup(app):
    app.connect("source-read", _source_read)
    return {"version": "1.0", "parallel_read_safe": True, "parallel_write_safe": True}
