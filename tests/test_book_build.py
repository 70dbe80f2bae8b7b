"""The book pipeline: tools/run_chapter.py, tools/studies.py and the HTML build.

``test_book_builds_offline`` (marker ``book``) executes every chapter of the
studies file as a short smoke run in a temporary copy of the book, checks the
library files each chapter recorded for make (and what ``make -n -W <module>``
would re-run), and builds the HTML with warnings as errors; the other tests are
fast and use throwaway notebooks (tests/test_chapter_deps.py: the recorded deps).
"""

from __future__ import annotations

import json
import os
import re
import shlex
import shutil
import subprocess
import sys
import textwrap
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parent.parent
RUN_CHAPTER = REPO / "tools" / "run_chapter.py"
STUDIES_TOOL = REPO / "tools" / "studies.py"
STUDIES = REPO / "notebooks" / "studies.yml"
JUPYTER_BOOK = Path(sys.executable).parent / "jupyter-book"

sys.path.insert(0, str(REPO / "tools"))
import studies as S  # noqa: E402


def run(cmd, timeout=600, **kw):
    return subprocess.run([str(c) for c in cmd], capture_output=True, text=True,
                          timeout=timeout, **kw)


def run_chapter(cid, tmp_path, *extra, studies=STUDIES, notebooks=None):
    cmd = [sys.executable, RUN_CHAPTER, cid, "--studies", studies,
           "--book-dir", tmp_path / "book", "--build-dir", tmp_path / "build"]
    if notebooks:
        cmd += ["--notebooks-dir", notebooks]
    return run(cmd + list(extra))


def write_notebook(path: Path, body: str, params: str = 'chapter_id = "x"\nout_dir = "."\nn = 1\nlabel = "a"\nscale = 1.0\n'):
    path.write_text(textwrap.dedent("""\
        ---
        jupytext:
          text_representation:
            extension: .md
            format_name: myst
        kernelspec:
          display_name: Python 3
          language: python
          name: python3
        ---

        # Throwaway

        ```{code-cell} ipython3
        :tags: [parameters]

        """) + params + "```\n\n```{code-cell} ipython3\n" + textwrap.dedent(body) + "```\n")


def write_studies(path: Path, chapters: dict):
    path.write_text(yaml.safe_dump({"chapters": chapters}, sort_keys=False))


def read_deps(path: Path):
    """A chapter's deps file: (target, [prerequisites], {targets of the empty rules})."""
    rules = [line.split(":", 1) for line in path.read_text().splitlines()
             if line.strip() and not line.startswith("#")]
    (target, prereqs), rest = rules[0], rules[1:]
    assert all(not r.strip() for _, r in rest), f"{path}: only the first rule has prerequisites"
    return target.strip(), prereqs.split(), {t.strip() for t, _ in rest}


MAKE = shutil.which("make")


def make_plan(book: Path, build: Path, studies: Path, *args, goal="book", date_now=True):
    """The chapters ``make -n <args> <goal>`` would execute, for this book/build/studies.

    With ``date_now`` the executed notebooks are first dated now, so that neither an
    override run (dated 1970) nor a library file someone edited since the chapters ran
    plans a chapter: what is planned is what the deps files and ``args`` (-W) say.
    """
    if date_now:    # one time for all: dated one by one, a clock tick between two would order them
        now = time.time()
        for nb in book.glob("*.ipynb"):
            os.utime(nb, (now, now))
    env = {k: v for k, v in os.environ.items()  # not the jobserver or flags of a calling make
           if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES")}
    r = run([MAKE, "-C", REPO, "--no-print-directory", "-n", *args, goal,
             f"BOOK={book}", f"BUILD={build}", f"STUDIES={studies}"], env=env, timeout=120)
    assert r.returncode == 0, f"make -n failed:\n{r.stdout}\n{r.stderr}"
    return set(re.findall(r"tools/run_chapter\.py '?([A-Za-z0-9_-]+)", r.stdout))


# --------------------------------------------------------------------------- fast
def test_parse_value_like_papermill():
    assert S.parse_assignments(["a=3", "b=2.5", "c=True", "d=false", "e=None",
                                "f=agr", 'g="12"', "h=1e3"]) == {
        "a": 3, "b": 2.5, "c": True, "d": False, "e": None, "f": "agr",
        "g": "12", "h": 1000.0}
    with pytest.raises(S.StudiesError):
        S.parse_assignments(["novalue"])


def test_lists_and_mappings_are_parsed_as_yaml():
    assert S.parse_assignments(["o=[[1000, 1300], [2000, 2300]]", "b=[1, 2.5, 1e3]", "m={a: 1, b: x}"]) == {
        "o": [[1000, 1300], [2000, 2300]], "b": [1, 2.5, 1000.0], "m": {"a": 1, "b": "x"}}
    with pytest.raises(S.StudiesError, match=r"bad list or mapping '\[1, 2'"):
        S.parse_assignments(["b=[1, 2"])


def test_unknown_parameter_is_refused(tmp_path):
    r = run_chapter("nominal-agr", tmp_path, "--params", "seed=2 bogus_name=1")
    assert r.returncode != 0
    assert "bogus_name" in r.stderr
    assert "t_end_s" in r.stderr  # the allowed names are listed
    assert not (tmp_path / "book" / "nominal-agr.ipynb").exists()


def test_reserved_parameter_is_refused(tmp_path):
    r = run_chapter("nominal-agr", tmp_path, "--params", "out_dir=/tmp")
    assert r.returncode != 0 and "out_dir" in r.stderr


def test_unknown_parameter_in_studies_entry_unpublishes(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "t.md", "print(n)\n")
    studies = nbdir / "studies.yml"
    write_studies(studies, {"typo": {"title": "T", "notebook": "t.md",
                                     "parameters": {"nn": 2}}})
    book = tmp_path / "book"
    book.mkdir()
    (book / "typo.ipynb").write_text("{}")
    r = run_chapter("typo", tmp_path, studies=studies)
    assert r.returncode != 0 and "'nn'" in r.stderr
    assert not (book / "typo.ipynb").exists()


def test_kernel_is_this_venv_and_parameters_are_injected(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "t.md", """\
        import json, os, sys
        with open(os.path.join(out_dir, chapter_id + ".metrics.json"), "w") as f:
            json.dump({"metrics": {"prefix": sys.prefix, "executable": sys.executable, "cwd": os.getcwd(),
                                   "n": n, "label": label, "scale": scale, "out_dir": out_dir}}, f)
        """)
    studies = nbdir / "studies.yml"
    write_studies(studies, {"probe": {"title": "Probe", "notebook": "t.md",
                                      "parameters": {"label": "b", "scale": 2.5}}})
    r = run_chapter("probe", tmp_path, "--params", "n=7", studies=studies)
    assert r.returncode == 0, r.stderr
    book = tmp_path / "book"
    got = json.loads((book / "probe.metrics.json").read_text())["metrics"]
    assert got["prefix"] == sys.prefix, "the python3 kernel is not this environment's python"
    assert got["n"] == 7 and got["label"] == "b" and got["scale"] == 2.5
    assert got["out_dir"] == str(book.resolve())
    assert got["cwd"] == str(nbdir.resolve())
    nb = json.loads((book / "probe.ipynb").read_text())
    assert "".join(nb["cells"][0]["source"]).startswith("# Probe")  # studies title is the page title
    assert (tmp_path / "build" / "times" / "probe.json").is_file()
    assert not list(book.glob(".*.tmp.ipynb"))
    # an override run is dated 1970 so the next `make book` re-runs the entry
    assert (book / "probe.ipynb").stat().st_mtime == 0


def test_failing_notebook_exits_nonzero_and_unpublishes(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "bad.md", """\
        def inner():
            raise ValueError("deliberate-failure-marker")
        inner()
        """)
    studies = nbdir / "studies.yml"
    write_studies(studies, {"bad": {"title": "Bad", "notebook": "bad.md", "parameters": {}}})
    book = tmp_path / "book"
    stale = [book / "bad.ipynb", book / "bad.results.csv", book / "bad.metrics.json",
             book / "_build" / "html" / "bad.html"]
    for p in stale:  # a previous successful run
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("stale")
    r = run_chapter("bad", tmp_path, studies=studies)
    assert r.returncode != 0
    assert "ValueError" in r.stderr and "deliberate-failure-marker" in r.stderr
    assert "inner()" in r.stderr  # the notebook's traceback, not just the message
    last = [ln for ln in r.stderr.splitlines() if ln.startswith("run_chapter: bad: ValueError")]
    assert last and "deliberate-failure-marker" in last[0] and "full traceback in" in last[0]   # one line
    log = Path(last[0].split("full traceback in ")[1])
    assert "inner()" in log.read_text() and "deliberate-failure-marker" in log.read_text()
    for p in stale:
        assert not p.exists(), f"{p} left behind"
    assert not list(book.glob(".*.tmp.ipynb"))


def test_generate_rewrites_only_changed_entry(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "t.md", "print(n)\n")
    studies = nbdir / "studies.yml"
    chapters = {c: {"title": c.upper(), "notebook": "t.md", "parameters": {"n": i}}
                for i, c in enumerate(["one", "two", "three"])}
    write_studies(studies, chapters)
    gen = [sys.executable, STUDIES_TOOL, "generate", "--studies", studies,
           "--book-dir", tmp_path / "book", "--build-dir", tmp_path / "build"]
    assert run(gen).returncode == 0
    stamps = {c: tmp_path / "build" / "entries" / f"{c}.json" for c in chapters}
    before = {c: p.stat().st_mtime_ns for c, p in stamps.items()}
    chapters["two"]["parameters"]["n"] = 20
    write_studies(studies, chapters)
    r = run(gen)
    assert r.returncode == 0, r.stderr
    after = {c: p.stat().st_mtime_ns for c, p in stamps.items()}
    assert [c for c in chapters if before[c] != after[c]] == ["two"]
    toc = yaml.safe_load((tmp_path / "book" / "_toc.yml").read_text())
    assert toc["root"] == "index"
    assert [e["file"] for e in toc["chapters"]] == ["intro", "one", "two", "three", "references"]
    mk = (tmp_path / "build" / "chapters.mk").read_text()
    assert "CHAPTERS := one two three" in mk
    # a chapter removed from the studies file loses its published files
    (tmp_path / "book" / "three.ipynb").write_text("{}")
    del chapters["three"]
    write_studies(studies, chapters)
    assert run(gen).returncode == 0
    assert not (tmp_path / "book" / "three.ipynb").exists()
    assert not stamps["three"].exists()


# --------------------------------------------------------------------------- slow
REMOTE = re.compile(r"^\s*['\"]?\s*(https?:)?//", re.I)
HTML_REFS = re.compile(
    r"<(?:script|img|link|iframe|source|audio|video|embed)\b[^>]*?\s(?:src|href|srcset)\s*=\s*"
    r"(\"[^\"]*\"|'[^']*'|[^\s>]+)", re.I | re.S)
CSS_REFS = re.compile(r"""@import\s+(?:url\()?\s*(['"]?[^'");\s]+)|url\(\s*(['"]?[^'")]+)""", re.I)


def remote_references(html_dir: Path) -> list[str]:
    bad = []
    for path in html_dir.rglob("*"):
        if path.suffix not in (".html", ".css") or not path.is_file():
            continue
        text = path.read_text(encoding="utf-8", errors="replace")
        refs = [m.group(1).strip("'\"") for m in HTML_REFS.finditer(text)] if path.suffix == ".html" else []
        # inline <style> in HTML and all of CSS
        for m in CSS_REFS.finditer(text if path.suffix == ".css" else
                                   " ".join(re.findall(r"<style[^>]*>(.*?)</style>", text, re.S))):
            refs.append((m.group(1) or m.group(2)).strip())
        for ref in refs:
            if REMOTE.match(ref):
                bad.append(f"{path.relative_to(html_dir)}: {ref}")
    return bad


@pytest.mark.book
def test_book_builds_offline(tmp_path):
    book = tmp_path / "book"
    shutil.copytree(REPO / "book", book, ignore=shutil.ignore_patterns(
        "_build", "*.ipynb", "*.results.csv", "*.metrics.json", "_toc.yml", ".*"))
    build = tmp_path / "build"
    r = run([sys.executable, STUDIES_TOOL, "generate", "--studies", STUDIES,
             "--book-dir", book, "--build-dir", build])
    assert r.returncode == 0, r.stderr
    chapters = S.load_studies(STUDIES)

    def execute(cid):
        smoke = " ".join(shlex.quote(f"{k}={v}") for k, v in S.SMOKE_OVERRIDES[cid].items())
        return cid, run_chapter(cid, tmp_path, "--params", smoke)

    # chapters that read other chapters' results (`after:`) run once those are done
    first = [c for c in chapters if not chapters[c].get("after")]
    later = [c for c in chapters if chapters[c].get("after")]
    with ThreadPoolExecutor(max_workers=max(2, min(4, os.cpu_count() or 2))) as pool:
        for cid, r in list(pool.map(execute, first)) + [execute(c) for c in later]:
            assert r.returncode == 0, f"chapter {cid} failed:\n{r.stdout}\n{r.stderr}"

    # every chapter recorded the library files it imported, for make
    deps = {}
    for cid in chapters:
        dfile = build / "deps" / f"{cid}.d"
        assert dfile.is_file(), f"chapter {cid} wrote no deps file"
        target, prereqs, empty = read_deps(dfile)
        assert target == os.path.relpath(book / f"{cid}.ipynb", REPO)
        assert set(prereqs) <= empty and all((REPO / f).is_file() for f in prereqs)
        deps[cid] = set(prereqs)
    assert all("mpdlib/__init__.py" in deps[c] for c in chapters if deps[c]), "imports not recorded"
    control = {cid: sorted(f for f in deps[cid] if f.startswith("mpdlib/control/"))
               for cid in chapters if chapters[cid]["notebook"] == "estimation.md"}
    assert not any(control.values()), (
        f"estimation chapters import the control package: {({c: f for c, f in control.items() if f})}")

    r = run([JUPYTER_BOOK, "build", book, "--all", "-W", "-n", "--keep-going"])
    assert r.returncode == 0, f"HTML build failed:\n{r.stdout[-5000:]}\n{r.stderr[-5000:]}"

    html = book / "_build" / "html"
    for page in ["index", "intro", "references", *chapters]:
        assert (html / f"{page}.html").is_file(), f"{page}.html missing"

    assert remote_references(html) == []

    mathjax = html / "_static" / "mathjax" / "tex-chtml.js"
    assert mathjax.is_file(), "MathJax is not bundled in _static"
    pages_with_math = [p.name for p in html.glob("*.html")
                       if re.search(r'<script[^>]+src="_static/mathjax/tex-chtml\.js', p.read_text())]
    assert pages_with_math, "no page loads the local MathJax"

    # make plans exactly the chapters that imported an edited module, and those that
    # read their results (`after:`)
    if MAKE is None:
        return
    assert make_plan(book, build, STUDIES) == set()

    def importers(path):
        out = set()
        for cid in chapters:  # `after:` names only earlier chapters
            if path in deps[cid] or out & set(chapters[cid].get("after", [])):
                out.add(cid)
        return out

    for module in ("mpdlib/control/pi.py", "mpdlib/report/plotting.py"):
        if not (REPO / module).is_file():
            continue  # renamed by a refactoring
        planned = make_plan(book, build, STUDIES, "-W", module)
        assert planned == importers(module), module
        if module == "mpdlib/control/pi.py":
            assert not {c for c in planned if chapters[c]["notebook"] == "estimation.md"}
