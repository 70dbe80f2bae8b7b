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


def parameter_box(params, title="Parameters of this run"):
    """An HTML admonition listing every parameter of the run (name = value)."""
    items = "".join(f"<tr><td><code>{html.escape(str(k))}</code></td><td><code>{html.escape(repr(v))}</code></td></tr>"
                    for k, v in params.items())
    return (f'<div class="admonition note"><p class="admonition-title">{html.escape(title)}</p>'
            f'<table class="table"><tbody>{items}</tbody></table></div>')
