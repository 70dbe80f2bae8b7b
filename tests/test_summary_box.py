"""The chapter summary box, the index's results table and where the provenance goes."""

import json
import sys
from pathlib import Path

import pytest

from mpdlib.report.summary import PASTE, SUMMARY_CLASS, item, summary_box

ROOT = Path(__file__).resolve().parent.parent


def test_the_box_has_three_lines_per_item_and_escapes_html():
    box = summary_box([item("F_a <does not> converge", "0.01 % off", "contradicted", "the design model", "why", "6.1")])
    assert f'class="admonition {SUMMARY_CLASS}"' in box
    assert "Thesis (6.1):" in box and "&lt;does not&gt;" in box and "<does not>" not in box
    assert "(on the design model): 0.01 % off" in box and "Verdict: contradicted." in box
    two = summary_box([item("a", "1", "v", "s"), item("b", "2", "w", "s")])
    assert two.count("Verdict:") == 2 and "Question:" in two


@pytest.mark.parametrize("kw, name", [({"thesis": ""}, "thesis"), ({"verdict": None}, "verdict"),
                                      ({"finding": "  "}, "finding")])
def test_an_item_without_its_parts_is_refused(kw, name):
    args = {"thesis": "t", "finding": "f", "verdict": "v", "setup": "s", **kw}
    with pytest.raises(ValueError, match=f"{name}="):
        item(**args)


def test_an_empty_box_is_refused():
    with pytest.raises(ValueError, match="items is empty"):
        summary_box([])


def test_the_results_table_reads_every_chapter_summary_in_toc_order(tmp_path):
    sys.path.insert(0, str(ROOT / "book" / "_ext"))
    try:
        import results_table as rt
    finally:
        sys.path.pop(0)
    (tmp_path / "_toc.yml").write_text("root: index\nparts:\n- chapters:\n  - file: b\n  - file: a\n  - file: intro\n")
    (tmp_path / "a.metrics.json").write_text(json.dumps({"metrics": {"summary": [
        item("claim | with a pipe", "1.2 bar", "reproduced in our well", "our high-fidelity well", section="7.1")]}}))
    (tmp_path / "b.metrics.json").write_text(json.dumps({"metrics": {}}))
    table = rt.results_table(tmp_path)
    lines = [ln for ln in table.splitlines() if ln.startswith("| {doc}")]
    assert lines[0].startswith("| {doc}`b <b>` |") and "no summary in b.metrics.json" in lines[0]
    assert lines[1] == ("| {doc}`a <a>` | claim \\| with a pipe (7.1) | 1.2 bar | **reproduced in our well**, on our "
                        "high-fidelity well |")
    (tmp_path / "a.metrics.json").write_text('{"metrics": {"summ')          # truncated
    with pytest.raises(RuntimeError, match="a.metrics.json"):
        rt.results_table(tmp_path)


def _run_chapter():
    sys.path.insert(0, str(ROOT / "tools"))
    try:
        import run_chapter
    finally:
        sys.path.pop(0)
    return run_chapter


def test_the_provenance_goes_under_the_summary_box(tmp_path):
    import nbformat
    rc = _run_chapter()
    for summary_cell in (nbformat.v4.new_markdown_cell(PASTE),
                         nbformat.v4.new_code_cell(outputs=[nbformat.v4.new_output(
                             "display_data", data={"text/html": f'<div class="{SUMMARY_CLASS}">x</div>'})])):
        nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("# Title"), nbformat.v4.new_code_cell("1"),
                                             summary_cell, nbformat.v4.new_code_cell("2")])
        path = tmp_path / "nb.ipynb"
        nbformat.write(nb, str(path))
        rc.add_provenance(path, "PROVENANCE")
        cells = nbformat.read(str(path), as_version=4).cells
        assert [c.source for c in cells].index("PROVENANCE") == 3


def test_a_rerun_title_names_its_overrides():
    rc = _run_chapter()
    assert rc.override_title("T", {}) == "T"
    assert rc.override_title("AGR every 30 s", {"bhp_interval_s": 20.0}) == \
        "AGR every 30 s (rerun with bhp_interval_s = 20.0)"
    t = rc.override_title("T", {f"p{i}": i for i in range(5)})
    assert t == "T (rerun with p0 = 0, p1 = 1, p2 = 2 and 2 more)"
    assert "..." in rc.override_title("T", {"pout_outages_s": [[1000.0, 1300.0], [2000.0, 2300.0]]})


def test_printed_headings_become_numbered_sections(tmp_path):
    import nbformat
    rc = _run_chapter()
    md = lambda t: nbformat.v4.new_output("display_data", data={"text/markdown": t})  # noqa: E731
    cell = nbformat.v4.new_code_cell("show()", metadata={"tags": ["remove-input"]},
                                     outputs=[md("intro text"), md("## The price of a band\n\ntable\n\n## Second\n\nmore")])
    plain = nbformat.v4.new_code_cell("x", outputs=[md("## not hidden: left alone")])
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_markdown_cell("# T"), cell, plain])
    path = tmp_path / "nb.ipynb"
    nbformat.write(nb, str(path))
    assert rc.promote_headings(path) == 2
    cells = nbformat.read(str(path), as_version=4).cells
    kinds = [(c.cell_type, c.source if c.cell_type == "markdown" else
              [o["data"]["text/markdown"] for o in c.outputs]) for c in cells]
    assert kinds == [("markdown", "# T"), ("code", ["intro text"]), ("markdown", "## The price of a band"),
                     ("code", ["table"]), ("markdown", "## Second"), ("code", ["more"]),
                     ("code", ["## not hidden: left alone"])]
    assert all("remove-input" in c.metadata.get("tags", []) for c in cells[1:6] if c.cell_type == "code")
    nbformat.validate(nbformat.read(str(path), as_version=4))
    assert rc.promote_headings(path) == 0


def test_the_chapter_kernel_is_not_interrupted_on_shutdown(tmp_path):
    """jupyter_client interrupts before a shutdown; our kernel manager skips that (a stray KeyboardInterrupt log)."""
    import asyncio
    km = _run_chapter().ipc_kernel_manager(str(tmp_path))()
    with pytest.raises(RuntimeError, match="[Nn]o kernel"):
        asyncio.run(km._async_interrupt_kernel())            # an interrupt outside shutdown is passed on
    km.shutting_down = True
    assert asyncio.run(km._async_interrupt_kernel()) is None
