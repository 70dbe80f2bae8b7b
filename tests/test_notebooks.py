"""Thin notebooks whose parameters come from one schema each."""

import sys
from pathlib import Path

import jupytext
import pytest

REPO = Path(__file__).resolve().parent.parent
NOTEBOOKS = sorted((REPO / "notebooks").glob("*.md"))
sys.path.insert(0, str(REPO / "tools"))
import parameter_cells  # noqa: E402

MAX_CODE_LINES = 150


def code_lines(path):
    """Lines inside code cells, without blanks and comments."""
    nb = jupytext.read(path)
    return sum(1 for c in nb.cells if c.cell_type == "code" for line in c.source.split("\n")
               if line.strip() and not line.strip().startswith("#"))


def test_there_are_notebooks():
    assert len(NOTEBOOKS) >= 10


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_thin(path):
    n = code_lines(path)
    assert n <= MAX_CODE_LINES, f"{path.name} holds {n} code lines (at most {MAX_CODE_LINES}): move analysis into mpdlib"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_parameters_cell_is_the_schemas(path):
    """The cell equals mpdlib.studies.schema.parameters_cell of the schema its first line names."""
    assert parameter_cells.check_notebook(path, write=False) is None


def test_the_counter_counts_code_not_comments(tmp_path):
    p = tmp_path / "t.md"
    p.write_text("---\njupytext:\n  text_representation:\n    extension: .md\n    format_name: myst\n---\n\n"
                 "# T\n\n```{code-cell} ipython3\n# a comment\n\nx = 1\ny = 2  # trailing\n```\n\ntext\n")
    assert code_lines(p) == 2


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_papermill_reads_every_parameter(path):
    """papermill's parameter inspection parses each line of the cell (a second '=' in a comment defeats it)."""
    from papermill.translators import PythonTranslator
    cell = next(c for c in jupytext.read(path).cells if "parameters" in c.metadata.get("tags", []))
    names = [ln.split("=")[0].strip() for ln in cell.source.splitlines() if ln.strip() and not ln.startswith("#")]
    assert [p.name for p in PythonTranslator.inspect(cell)] == names
