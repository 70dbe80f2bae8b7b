"""Figures of every chapter (tools/run_chapter.py): one resolution for the book, and alt text from the caption."""

import sys
from pathlib import Path

import nbformat

REPO = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(REPO / "tools"))
import run_chapter as R  # noqa: E402


def test_captioned_figures_get_their_caption_as_alt_text_and_a_given_alt_is_kept():
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_code_cell("fig", metadata={"mystnb": {"figure": {
                    "caption": "BHP error on {doc}`the well <well-model>`, with `p_out`.", "name": "fig-a"}}}),
                nbformat.v4.new_code_cell("fig", metadata={"mystnb": {"figure": {"caption": "x"},
                                                                      "image": {"alt": "kept"}}}),
                nbformat.v4.new_code_cell("no figure")]
    assert R.add_alt_text(nb) == 1
    assert nb.cells[0].metadata["mystnb"]["image"]["alt"] == "BHP error on the well, with p_out."
    assert nb.cells[1].metadata["mystnb"]["image"]["alt"] == "kept"
    assert "mystnb" not in nb.cells[2].metadata


def test_the_figure_cell_comes_first_and_leaves_with_the_recording_cell(tmp_path):
    nb = nbformat.v4.new_notebook()
    nb.cells = [nbformat.v4.new_markdown_cell("# Title"), nbformat.v4.new_code_cell("x = 1")]
    R.add_figure_cell(nb)
    assert f'"figure.dpi": {R.FIGURE_DPI}' in nb.cells[0].source and R.FIGURE_DPI >= 160
    path = tmp_path / "n.ipynb"
    nbformat.write(nb, str(path))
    R.remove_deps_cell(path)
    assert [c.source for c in nbformat.read(str(path), as_version=4).cells] == ["# Title", "x = 1"]
