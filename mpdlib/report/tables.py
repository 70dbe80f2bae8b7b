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


WELL_BOX_FIELDS = ("name", "system", "pump_depth_m", "total_depth_m", "riser_area_m2", "casing_shoe_m",
                   "hole_diameter_m", "pipe_od_m", "riser_fluid_density_kgm3", "mud_density_kgm3", "pump_q_max_lpm")
"""The fields of a well that its box on a page shows (the metrics file carries every field)."""


def well_box(well, system=None, overrides=None):
    """An HTML box with the resolved well of a run (``well``: its fields in edge units, a dict).

    Per-system values show ``system``'s; ``overrides`` (the study's changed fields) are named in the title.
    """
    shown = {}
    for k in WELL_BOX_FIELDS:
        v = well.get(k)
        if isinstance(v, dict) and system in v:
            v = v[system]
        shown[k] = "both systems" if (k == "system" and v is None) else v
    title = f"The well: {well.get('name')}" + (
        " with " + ", ".join(f"{k} = {v!r}" for k, v in overrides.items()) if overrides else "")
    return parameter_box(shown, title=title + " (every field is in the metrics file, key well)")
