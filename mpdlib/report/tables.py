"""Small helpers that turn results into Markdown/HTML for the book's pages."""

import html
import math
import numbers


FIXED_RANGE = (1e-3, 1e6)
"""Magnitudes ``[lo, hi)`` that :func:`fmt` writes without an exponent; smaller and larger ones keep it."""

ROUNDING_NOISE = 1e-12
"""A value of a table column smaller than this fraction of the column's largest magnitude is rounding noise
(a difference of two equal numbers in float64): :func:`markdown_table` shows it as 0."""


def fmt(v, nd=3):
    """Format a number for people: ``nd`` significant digits, '—' for NaN/None.

    Magnitudes in :data:`FIXED_RANGE` (1e-3 up to 1e6) are written without an exponent, rounded to ``nd``
    significant digits (``16563.2`` at ``nd=4`` -> ``"16560"``, ``1000.0`` -> ``"1000"``, ``12.3347`` at
    ``nd=4`` -> ``"12.33"``, ``0.030933`` at ``nd=4`` -> ``"0.03093"``), with no trailing zeros after the point;
    smaller and larger magnitudes keep a power of ten (``1e-05``, ``1.29e+06``). Whole numbers in that range
    (a count, a time in whole seconds: ``15704.0`` -> ``"15704"``) and integers are written exactly,
    zero as ``"0"`` (never ``"-0"``); anything that is not a number (a bool, a string) as ``str(v)``.
    """
    if v is None:
        return "—"
    if isinstance(v, bool) or not isinstance(v, numbers.Real):
        return str(v)
    if isinstance(v, numbers.Integral):
        return str(int(v))
    x = float(v)
    if not math.isfinite(x):
        return "—"
    if x == 0.0:
        return "0"
    nd = max(int(nd), 1)
    a = abs(x)
    lo, hi = FIXED_RANGE
    if a < lo or a >= hi:
        mant, exp = f"{x:.{nd - 1}e}".split("e")
        if "." in mant:
            mant = mant.rstrip("0").rstrip(".")
        s = f"{mant}e{exp}"
        if lo <= abs(float(s)) < hi:        # rounding carried it into the fixed range (0.00099996 -> 0.001)
            return fmt(float(s), nd)
        return s
    if x.is_integer():                                  # a count or a whole number of seconds: exactly
        return str(int(x))
    decimals = nd - 1 - math.floor(math.log10(a))      # negative: round in the integer part (16563.2 -> 16560)
    s = f"{round(x, decimals):.{max(decimals, 0)}f}"
    if "." in s:
        s = s.rstrip("0").rstrip(".")
    return "0" if s in ("-0", "0") else s


def _noise_floor(rows):
    """Per column, the magnitude below which a value is rounding noise (:data:`ROUNDING_NOISE`); 0 where none."""
    ncol = max((len(r) for r in rows), default=0)
    floor = [0.0] * ncol
    for r in rows:
        for j, v in enumerate(r):
            if isinstance(v, numbers.Real) and not isinstance(v, (bool, numbers.Integral)) and math.isfinite(v):
                floor[j] = max(floor[j], ROUNDING_NOISE * abs(float(v)))
    return floor


def markdown_table(headers, rows, nd=3):
    """A Markdown table from a header list and rows of values, each formatted by :func:`fmt` to ``nd`` digits.

    A float more than 10¹² times smaller than the largest magnitude of its column (:data:`ROUNDING_NOISE`) is
    the rounding noise of a difference and is shown as 0.
    """
    rows = [list(r) for r in rows]
    floor = _noise_floor(rows)

    def cell(v, j):
        if (isinstance(v, numbers.Real) and not isinstance(v, (bool, numbers.Integral)) and math.isfinite(v)
                and abs(float(v)) < floor[j]):
            return "0"
        return fmt(v, nd)

    out = ["| " + " | ".join(headers) + " |", "|" + "---|" * len(headers)]
    out += ["| " + " | ".join(cell(v, j) for j, v in enumerate(r)) + " |" for r in rows]
    return "\n".join(out)


def parameter_box(params, title="Parameters of this run", per_row=2):
    """A folded HTML box (``<details>``, open on a click) listing every parameter of the run, ``per_row``
    name = value pairs a row; the chapter's summary box comes first, these boxes stay out of its way."""
    cells = [f"<td><code>{html.escape(str(k))}</code></td><td><code>{html.escape(repr(v))}</code></td>"
             for k, v in params.items()]
    rows = "".join("<tr>" + "".join(cells[i:i + per_row]) + "</tr>" for i in range(0, len(cells), per_row))
    return (f'<details class="run-box"><summary>{html.escape(title)}</summary>'
            f'<table class="table" style="font-size:0.8em;table-layout:fixed;width:100%;overflow-wrap:anywhere">'
            f'<tbody>{rows}</tbody></table></details>')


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
