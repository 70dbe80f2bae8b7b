"""Chapters re-execute only when a library file they use changed.

tools/run_chapter.py records the files under mpdlib/ a chapter's kernel imported in
``<build>/deps/<id>.d`` (make syntax, gcc -MD -MP style) and the Makefile includes
those files instead of depending on all of mpdlib/.  Fast tests on throwaway
notebooks that import two small library modules, ``mpdlib.units`` and
``mpdlib.control.pi``; ``make -n -W <file>`` shows what an edit would re-run.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import pytest

from test_book_build import (MAKE, REPO, STUDIES_TOOL, S, make_plan, read_deps, run, run_chapter,
                             write_notebook, write_studies)

sys.path.insert(0, str(REPO / "tools"))
import run_chapter as RC  # noqa: E402

UNITS, PI = "mpdlib/units.py", "mpdlib/control/pi.py"
needs_make = pytest.mark.skipif(MAKE is None, reason="make not found")


def two_chapters(tmp_path):
    """A studies file with a chapter importing mpdlib.units and one also importing the PI
    controller, generated into tmp_path/book and tmp_path/build."""
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "units.md", """\
        from mpdlib import units
        print("units-chapter", units.__name__)
        """, params='chapter_id = "x"\nout_dir = "."\n')
    write_notebook(nbdir / "pi.md", """\
        from mpdlib import units
        from mpdlib.control import pi
        print("pi-chapter", pi.__name__)
        """, params='chapter_id = "x"\nout_dir = "."\n')
    studies = nbdir / "studies.yml"
    write_studies(studies, {
        "uses-units": {"title": "Units", "notebook": "units.md"},
        "uses-pi": {"title": "PI", "notebook": "pi.md"},
    })
    r = run([sys.executable, STUDIES_TOOL, "generate", "--studies", studies,
             "--book-dir", tmp_path / "book", "--build-dir", tmp_path / "build"])
    assert r.returncode == 0, r.stderr
    return studies


def target(book, cid):
    return os.path.relpath(book / f"{cid}.ipynb", REPO)


# --------------------------------------------------------------------------- recording
def test_deps_files_list_the_imported_modules(tmp_path):
    studies = two_chapters(tmp_path)
    book, build = tmp_path / "book", tmp_path / "build"
    for cid in ("uses-units", "uses-pi"):
        r = run_chapter(cid, tmp_path, studies=studies)
        assert r.returncode == 0, r.stderr
    got = {}
    for cid in ("uses-units", "uses-pi"):
        t, prereqs, empty = read_deps(build / "deps" / f"{cid}.d")
        assert t == target(book, cid)  # spelled as in chapters.mk
        assert set(prereqs) == empty, "an empty rule for every dependency (gcc -MP)"
        assert all((REPO / p).is_file() and p.startswith("mpdlib/") and p.endswith(".py")
                   for p in prereqs), prereqs
        got[cid] = set(prereqs)
    assert {"mpdlib/__init__.py", UNITS} <= got["uses-units"]
    assert not any(p.startswith("mpdlib/control/") for p in got["uses-units"])
    assert {"mpdlib/__init__.py", "mpdlib/control/__init__.py", PI, UNITS} <= got["uses-pi"]
    assert not list((build / "deps").glob(".*")), "temporary files left in deps/"
    mk = (build / "chapters.mk").read_text()
    assert "MPDLIB_DEPS" not in mk
    for cid in ("uses-units", "uses-pi"):
        rule = next(line for line in mk.splitlines() if line.startswith(target(book, cid) + ":"))
        assert os.path.relpath(build / "deps" / f"{cid}.d", REPO) in rule.split()
        assert os.path.relpath(build / "mpdlib-data.files", REPO) in rule.split()


def test_recording_cell_is_not_published(tmp_path):
    studies = two_chapters(tmp_path)
    r = run_chapter("uses-pi", tmp_path, studies=studies)
    assert r.returncode == 0, r.stderr
    nb = json.loads((tmp_path / "book" / "uses-pi.ipynb").read_text())
    for cell in nb["cells"]:
        assert RC.DEPS_TAG not in cell["metadata"].get("tags", [])
        assert "__record_mpdlib_imports" not in "".join(cell["source"])
    last = [c for c in nb["cells"] if c["cell_type"] == "code"][-1]
    assert "from mpdlib.control import pi" in "".join(last["source"])  # the notebook's own last cell
    assert "".join(last["outputs"][0]["text"]) == "pi-chapter mpdlib.control.pi\n"


def test_recording_cell_is_silent_and_leaves_no_names(tmp_path):
    out = tmp_path / "imports.json"
    code = ("import mpdlib.units, numpy\n"
            + RC.DEPS_CELL % {"root": str(REPO / "mpdlib"), "out": str(out)}
            + "assert '__record_mpdlib_imports' not in globals()\n")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    assert r.stdout == "" and r.stderr == ""
    got = json.loads(out.read_text())
    assert {"__init__.py", "units.py"} <= set(got["files"])
    assert not any(f.startswith(("numpy", "/")) for f in got["files"])
    assert got["elsewhere"] == []


def test_failed_run_removes_deps_file(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "t.md", """\
        from mpdlib import units
        if fail:
            raise RuntimeError("deliberate-failure-marker")
        """, params='chapter_id = "x"\nout_dir = "."\nfail = False\n')
    studies = nbdir / "studies.yml"
    write_studies(studies, {"flaky": {"title": "Flaky", "notebook": "t.md"}})
    deps = tmp_path / "build" / "deps" / "flaky.d"
    r = run_chapter("flaky", tmp_path, "--params", "fail=False", studies=studies)
    assert r.returncode == 0, r.stderr
    assert UNITS in read_deps(deps)[1]  # an override run records its deps too
    page = tmp_path / "book" / "flaky.ipynb"
    good = page.read_text()
    # a rerun with overrides that fails keeps the good page and its deps, and says so
    r = run_chapter("flaky", tmp_path, "--params", "fail=True", studies=studies)
    assert r.returncode != 0 and "deliberate-failure-marker" in r.stderr
    assert "the previous page, notebook and data are kept" in r.stderr
    assert page.read_text() == good and UNITS in read_deps(deps)[1]
    assert sorted(p.name for p in deps.parent.iterdir()) == ["flaky.d"], "temporary files left in deps/"
    # a studies-file run that fails publishes nothing
    write_studies(studies, {"flaky": {"title": "Flaky", "notebook": "t.md", "parameters": {"fail": True}}})
    r = run_chapter("flaky", tmp_path, studies=studies)
    assert r.returncode != 0 and "deliberate-failure-marker" in r.stderr
    assert not deps.exists()
    assert not page.exists()
    assert not list(deps.parent.iterdir()), "temporary files left in deps/"


# --------------------------------------------------------------------------- make
@needs_make
def test_make_plans_only_the_chapters_that_import_the_edited_file(tmp_path):
    studies = two_chapters(tmp_path)
    book, build = tmp_path / "book", tmp_path / "build"
    for cid in ("uses-units", "uses-pi"):
        assert run_chapter(cid, tmp_path, studies=studies).returncode == 0
    assert make_plan(book, build, studies) == set()
    assert make_plan(book, build, studies, "-W", PI) == {"uses-pi"}
    assert make_plan(book, build, studies, "-W", UNITS) == {"uses-units", "uses-pi"}
    assert make_plan(book, build, studies, "-W", "mpdlib/report/plotting.py") == set()
    assert make_plan(book, build, studies, "-j2", "-W", "mpdlib/__init__.py") == {"uses-units", "uses-pi"}
    # the notebook and the studies-entry stamp still count (-W names them as make does)
    rel = lambda p: os.path.relpath(p, REPO)  # noqa: E731
    assert make_plan(book, build, studies, "-W", rel(studies.parent / "units.md")) == {"uses-units"}
    assert make_plan(book, build, studies, "-W", rel(build / "entries" / "uses-pi.json")) == {"uses-pi"}


@needs_make
def test_deleted_module_or_missing_deps_file_reexecutes(tmp_path):
    studies = two_chapters(tmp_path)
    book, build = tmp_path / "book", tmp_path / "build"
    for cid in ("uses-units", "uses-pi"):
        assert run_chapter(cid, tmp_path, studies=studies).returncode == 0
    # a module the chapter imported was deleted or renamed since: re-run, not
    # "No rule to make target"
    d = build / "deps" / "uses-units.d"
    t, prereqs, _ = read_deps(d)
    d.write_text(S.deps_mk("uses-units", book, [REPO / p for p in prereqs]))
    assert make_plan(book, build, studies) == set()  # (the notebooks are dated now)
    d.write_text(S.deps_mk("uses-units", book, [REPO / p for p in prereqs] + [REPO / "mpdlib" / "gone_module.py"]))
    assert make_plan(book, build, studies) == {"uses-units"}
    # a notebook without a deps file (executed before deps were recorded) is out of date
    d.unlink()
    (build / "deps" / "uses-pi.d").unlink()
    assert make_plan(book, build, studies) == {"uses-units", "uses-pi"}


@needs_make
def test_after_chapters_follow_their_inputs(tmp_path):
    studies = two_chapters(tmp_path)
    nbdir = studies.parent
    write_notebook(nbdir / "plain.md", "print('no library')\n", params='chapter_id = "x"\nout_dir = "."\n')
    write_studies(studies, {
        "uses-pi": {"title": "PI", "notebook": "pi.md"},
        "summary": {"title": "Summary", "notebook": "plain.md", "after": ["uses-pi"]},
    })
    book, build = tmp_path / "book", tmp_path / "build"
    assert run([sys.executable, STUDIES_TOOL, "generate", "--studies", studies,
                "--book-dir", book, "--build-dir", build]).returncode == 0
    for cid in ("uses-pi", "summary"):
        assert run_chapter(cid, tmp_path, studies=studies).returncode == 0
    _, prereqs, _ = read_deps(build / "deps" / "summary.d")
    assert prereqs == []  # imported nothing from mpdlib
    assert make_plan(book, build, studies, "-W", PI) == {"uses-pi", "summary"}


# --------------------------------------------------------------------------- generate
def test_data_files_are_dependencies_of_every_chapter(tmp_path):
    lib = tmp_path / "repo" / "mpdlib"
    (lib / "data").mkdir(parents=True)
    (lib / "__pycache__").mkdir()
    for name in ("__init__.py", "data/table.csv", "data/README", "__pycache__/x.cpython-311.pyc",
                 ".units.py.swp", "units.py~"):
        (lib / name).write_text("x")
    assert S.mpdlib_data_files(tmp_path / "repo") == ["mpdlib/data/README", "mpdlib/data/table.csv"]
    chapters = {"a": {"title": "A", "notebook": "t.md", "parameters": {}},
                "b": {"title": "B", "notebook": "t.md", "parameters": {}}}
    mk = S.chapters_mk(chapters, S.DEFAULT_STUDIES, S.DEFAULT_STUDIES.parent, S.DEFAULT_BOOK,
                       S.DEFAULT_BUILD, ["mpdlib/data/table.csv"])
    lines = mk.splitlines()
    for cid in chapters:
        rule = next(line for line in lines if line.startswith(f"book/{cid}.ipynb:"))
        assert rule.split()[1:] == ["notebooks/t.md", f"build/entries/{cid}.json", f"build/deps/{cid}.d",
                                    "mpdlib/data/table.csv", "build/mpdlib-data.files", "|", "$(VENV_STAMP)"]
        assert f"\t$(PY) tools/run_chapter.py {cid}" in lines  # default paths: no options
        assert f"build/deps/{cid}.d:" in lines
    assert "mpdlib/data/table.csv:" in lines  # a deleted data file re-runs, does not stop make


def test_generate_removes_a_stale_chapters_deps_file(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "t.md", "print(n)\n")
    studies = nbdir / "studies.yml"
    write_studies(studies, {"kept": {"title": "K", "notebook": "t.md"}})
    build = tmp_path / "build"
    (build / "deps").mkdir(parents=True)
    (build / "deps" / "gone.d").write_text("x:\n")
    (build / "deps" / "kept.d").write_text("x:\n")
    (build / "mpdlib.files").write_text("old list\n")
    r = run([sys.executable, STUDIES_TOOL, "generate", "--studies", studies,
             "--book-dir", tmp_path / "book", "--build-dir", build])
    assert r.returncode == 0, r.stderr
    assert not (build / "deps" / "gone.d").exists() and (build / "deps" / "kept.d").exists()
    assert not (build / "mpdlib.files").exists()
    assert (build / "mpdlib-data.files").read_text() == "".join(
        f + "\n" for f in S.mpdlib_data_files(REPO))


def test_a_run_into_another_book_dir_keeps_its_records_beside_it(tmp_path):
    """``--book-dir`` elsewhere without ``--build-dir``: the book's build/deps are not touched."""
    import argparse
    ns = argparse.Namespace
    assert RC._build_dir(ns(book_dir=S.DEFAULT_BOOK, build_dir=None)) == S.DEFAULT_BUILD
    assert RC._build_dir(ns(book_dir=tmp_path / "b", build_dir=None)) == tmp_path / "b" / ".build"
    assert RC._build_dir(ns(book_dir=tmp_path / "b", build_dir=tmp_path / "x")) == tmp_path / "x"


def test_a_relative_well_file_is_taken_from_where_the_command_runs(tmp_path):
    (tmp_path / "my.yml").write_text("name: my\n")
    got = RC.anchor_well_path({"well": "my.yml", "seed": 1}, tmp_path, "command line", "ch")
    assert got == {"well": str((tmp_path / "my.yml").resolve()), "seed": 1}
    assert RC.anchor_well_path({"well": "thesis"}, tmp_path, "command line", "ch") == {"well": "thesis"}
    with pytest.raises(S.StudiesError, match=r"well = 'gone.yml' \(command line\): no such well file"):
        RC.anchor_well_path({"well": "gone.yml"}, tmp_path, "command line", "ch")
