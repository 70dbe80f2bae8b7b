"""Small helpers that turn results into Markdown/HTML for the book's pages."""

import html
import math


def fmt(v, nd=3):
    """Format a number for a table: ``nd`` significant digits, '—' for NaN/None."""
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "—"
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return str(v)
    return f"{v:.{nd}g}"


def markdown_table(headers, rows, nd=3):
    """A Markdown table from a header list and rows of values."""
    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(fmt(v, nd) for v in r) + " |" for r in rows]
    return "\n".join(out)


def parameter_box(params, title="Parameters of this run", per_row=2):
    """An HTML admonition listing every parameter of the run, ``per_row`` name = value pairs a row."""
    cells = [f"<td><code>{html.escape(str(k))}</code></td><td><code>{html.escape(repr(v))}</code></td>"
             for k, v in params.items()]
    rows = "".join("<tr>" + "".join(cells[i:i + per_row]) + "</tr>" for i in range(0, len(cells), per_row))
    return (f'<div class="admonition note"><p class="admonition-title">{html.escape(title)}</p>'
            f'<table class="table" style="font-size:0.8em;table-layout:fixed;width:100%;overflow-wrap:anywhere">'
            f'<tbody>{rows}</tbody></table></div>')
