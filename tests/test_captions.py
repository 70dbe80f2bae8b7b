"""Figure captions of the notebooks stay true for every parameter set: what a caption calls conditional is drawn by
the figure (and named in its legend) exactly when the run has it, and a figure whose content a page lacks is not
drawn at all."""

import inspect
import re
from pathlib import Path

import jupytext
import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from mpdlib.report import plotting  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((REPO / "notebooks").glob("*.md"))


def figure_cells(path):
    """``(name, caption, source)`` of the figure cells of a notebook."""
    out = []
    for c in jupytext.read(path).cells:
        fig = c.metadata.get("mystnb", {}).get("figure")
        if c.cell_type == "code" and isinstance(fig, dict):
            out.append((fig.get("name"), str(fig.get("caption", "")), c.source))
    return out


ESTIMATION = {name: (cap, src) for name, cap, src in figure_cells(REPO / "notebooks" / "estimation.md")}

STALE = ("shaded, the sensor outages", "samples that reached the rig", "where there is no such table",
         "dotted blue", "The feed-forward twins are in the tables only")
"""Template phrases that were false on some pages (no outages, continuous BHP, no variants table, ...)."""


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_no_caption_keeps_a_phrase_that_was_false_on_some_pages(path):
    for name, cap, _ in figure_cells(path):
        for phrase in STALE:
            assert phrase not in cap, f"{path.name} {name}: {phrase!r}"


def test_every_time_series_figure_gets_the_runs_outages_and_switched_bands():
    """The captions say shading is named in the legend: every call must pass the run's context."""
    shading = {n for n, f in vars(plotting).items() if callable(f) and not n.startswith("_")
               and "band_edges_lpm" in inspect.signature(f).parameters}
    assert {"flows", "pressures", "pressure_errors", "states", "bhp_zoom_low_flow", "error_vs_flow"} <= shading
    called = set()
    for name, (cap, src) in ESTIMATION.items():
        for fn in re.findall(r"plotting\.(\w+)\(", src):
            if fn in shading:
                called.add(fn)
                assert "plotting.context(p)" in src, f"{name}: {fn} without the run's context"
                if "Shading" in cap:
                    assert "legend above the plot" in cap
    assert called >= {"flows", "pressures", "pressure_errors", "states"}


def test_the_errors_caption_states_the_zoom_the_figure_applies():
    cap = ESTIMATION["fig-pressure-errors"][0]
    assert "first 300 s, or 10 % of a shorter run" in cap and "clipped" in cap
    assert plotting.STARTUP_S == 300.0 and plotting.STARTUP_FRACTION == 0.1


def test_the_friction_variants_figure_is_drawn_only_with_the_variants_table():
    cap, src = ESTIMATION["fig-friction-variants"]
    assert "the table above" in cap
    drawn = []

    class Plotting:
        @staticmethod
        def friction_convergence(runs):
            drawn.append(runs)
            return plt.figure()

    class Page:
        VARIANT_LABELS = {"this": "this chapter's filter", "unscaled": "unscaled state"}

    class Run:
        table = {}

    exec(src, {"plotting": Plotting, "page": Page, "variants": {}, "tab": {}})
    assert drawn == [], "no variants (e.g. the high-fidelity well): no figure, so no repeat of fig-states"
    exec(src, {"plotting": Plotting, "page": Page, "variants": {"this": Run(), "unscaled": Run()}, "tab": {}})
    assert list(drawn[0]) == ["this chapter's filter", "unscaled state"]
    plt.close("all")
