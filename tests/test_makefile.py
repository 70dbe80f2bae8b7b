"""The Makefile around the chapters: progress lines and phase times, every core by default, a foreign .venv.

* ``make book`` prints ``[n/N] <id> (last time 6 s)`` as each chapter starts (N: the
  chapters this make executes) and ends with ``make book: chapters .. s, HTML .. s``;
  without a -j its chapter sub-make runs with ``-j<nproc>``, ``make -j1 book`` one at a
  time (a real make on two throwaway chapters, the HTML build replaced by ``true``);
* a ``.venv`` that belongs to another checkout (copied with ``cp -a``: its stamp, or
  for an old empty stamp its kernel spec, names the other checkout) is built again,
  saying why; a ``.venv`` linked from another checkout is never installed into
  (``make -n`` on a fake checkout with a fake .venv: nothing is installed).
"""

from __future__ import annotations

import json
import os
import re
import shutil
import subprocess
import sys
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from test_book_build import MAKE, REPO, S, make_plan, run, write_notebook, write_studies

needs_make = pytest.mark.skipif(MAKE is None, reason="make not found")


def clean_env():
    """The environment without a calling make's jobserver and flags."""
    return {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES")}


# --------------------------------------------------------------------------- progress lines
def test_progress_line_counts_starts_against_the_plan(tmp_path):
    progress, build = tmp_path / "progress", tmp_path / "build"
    progress.mkdir()
    (progress / "plan").write_text("a\nb\nc\n")
    (build / "times").mkdir(parents=True)
    (build / "times" / "b.json").write_text(json.dumps({"chapter": "b", "seconds": 6.4}))
    (build / "times" / "c.json").write_text(json.dumps({"chapter": "c", "seconds": 0.3}))
    assert S.progress_line("b", build, None) is None            # not under make: no line
    assert S.progress_line("b", build, progress) == "[1/3] b (last time 6 s)"
    assert S.progress_line("a", build, progress) == "[2/3] a (first run)"
    assert S.progress_line("c", build, str(progress)) == "[3/3] c (last time <1 s)"


def test_progress_numbers_are_distinct_when_chapters_start_at_once(tmp_path):
    ids = [f"ch{i}" for i in range(40)]
    (tmp_path / "plan").write_text("".join(i + "\n" for i in ids))
    with ThreadPoolExecutor(max_workers=8) as pool:
        lines = list(pool.map(lambda cid: S.progress_line(cid, tmp_path, tmp_path), ids))
    numbers = sorted(int(re.match(r"\[(\d+)/40\] ", line).group(1)) for line in lines)
    assert numbers == list(range(1, 41))


# --------------------------------------------------------------------------- make book
def throwaway_book(tmp_path, ids=("one", "two")):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    for cid in ids:
        write_notebook(nbdir / f"{cid}.md", "print('ran')\n", params='chapter_id = "x"\nout_dir = "."\n')
    studies = nbdir / "studies.yml"
    write_studies(studies, {cid: {"title": cid.title(), "notebook": f"{cid}.md"} for cid in ids})
    return studies


def make_book(tmp_path, studies, *flags):
    """A real ``make book`` on the throwaway book (HTML_BUILD=true: no HTML)."""
    r = run([MAKE, "-C", REPO, "--no-print-directory", *flags, "book", f"BOOK={tmp_path / 'book'}",
             f"BUILD={tmp_path / 'build'}", f"STUDIES={studies}", "HTML_BUILD=true"], env=clean_env(), timeout=300)
    assert r.returncode == 0, f"make book failed:\n{r.stdout}\n{r.stderr}"
    return r.stdout


@needs_make
def test_make_book_prints_progress_and_phase_times_and_uses_every_core(tmp_path):
    if subprocess.run([MAKE, "-C", REPO, "-q", ".venv/.installed"], env=clean_env()).returncode != 0:
        pytest.skip(".venv is out of date: this test must not install it")
    studies = throwaway_book(tmp_path)
    out = make_book(tmp_path, studies)
    progress = re.findall(r"^\[(\d+)/(\d+)\] (\S+) \((.*)\)$", out, re.M)
    assert sorted(n for n, _, _, _ in progress) == ["1", "2"], out           # numbered by start
    assert {(t, c, last) for _, t, c, last in progress} == {("2", "one", "first run"), ("2", "two", "first run")}
    assert re.search(r"^make book: chapters \d+ s, HTML \d+ s$", out, re.M), out
    cores = subprocess.run(["nproc"], capture_output=True, text=True).stdout.strip()
    sub = re.search(r"^\S*make (.*) _chapters MPDLIB_PROGRESS=", out, re.M)
    assert sub and f"-j{cores}" in sub.group(1).split(), out                 # every core without a -j

    # one chapter changed, serially: [1/1] with its last time; no -j added to the sub-make
    last = json.loads((tmp_path / "build" / "times" / "two.json").read_text())["seconds"]
    later = time.time() + 2
    os.utime(studies.parent / "two.md", (later, later))
    out = make_book(tmp_path, studies, "-j1")
    shown = "<1" if last < 1 else f"{last:.0f}"
    assert re.findall(r"^\[.*$", out, re.M) == [f"[1/1] two (last time {shown} s)"], out
    sub = re.search(r"^\S*make (.*) _chapters MPDLIB_PROGRESS=", out, re.M)
    assert sub and not any(w.startswith("-j") for w in sub.group(1).split()), out


@needs_make
def test_dry_run_still_plans_the_chapters_in_this_make(tmp_path):
    studies = throwaway_book(tmp_path)
    r = run([sys.executable, REPO / "tools" / "studies.py", "generate", "--studies", studies,
             "--book-dir", tmp_path / "book", "--build-dir", tmp_path / "build"])
    assert r.returncode == 0, r.stderr
    assert make_plan(tmp_path / "book", tmp_path / "build", studies, date_now=False) == {"one", "two"}
    r = run([MAKE, "-C", REPO, "--no-print-directory", "-n", "book", f"BOOK={tmp_path / 'book'}",
             f"BUILD={tmp_path / 'build'}", f"STUDIES={studies}"], env=clean_env())
    assert r.returncode == 0, r.stderr
    assert "_chapters" not in r.stdout and "jupyter-book build" in r.stdout   # no sub-make under -n
    assert not (tmp_path / "build" / "progress").exists()


# --------------------------------------------------------------------------- a foreign .venv
def fake_checkout(tmp_path, stamp: str | None, kernel_python: str | None = None, name="copy"):
    """A checkout with this Makefile and a fake .venv (its stamp holding ``stamp``), dated so it is up to date."""
    co = tmp_path / name
    co.mkdir()
    for f in ("Makefile", "environment.txt", "pyproject.toml"):
        shutil.copy2(REPO / f, co / f)
    venv = co / ".venv"
    (venv / "bin").mkdir(parents=True)
    if kernel_python is not None:
        kdir = venv / "share" / "jupyter" / "kernels" / "python3"
        kdir.mkdir(parents=True)
        (kdir / "kernel.json").write_text(json.dumps({"argv": [kernel_python, "-m", "ipykernel_launcher", "-f",
                                                               "{connection_file}"]}, indent=1))
    if stamp is not None:
        write_stamp(co, stamp)
    return co


def write_stamp(checkout, text):
    """The fake .venv's stamp, newer than environment.txt and pyproject.toml."""
    stamp = checkout / ".venv" / ".installed"
    stamp.write_text(text)
    later = time.time() + 5
    os.utime(stamp, (later, later))


def dry_run(checkout, goal="generate"):
    r = run([MAKE, "-C", checkout, "--no-print-directory", "-n", goal], env=clean_env())
    assert r.returncode == 0, f"{r.stdout}\n{r.stderr}"
    return r.stdout, r.stderr


@needs_make
def test_venv_of_this_checkout_is_left_alone(tmp_path):
    co = fake_checkout(tmp_path, stamp=None)
    write_stamp(co, str(co.resolve()) + "\n")
    out, err = dry_run(co)
    assert "pip install" not in out and "building it again" not in out, out
    # an old, empty stamp with this checkout's kernel: also left alone
    co2 = fake_checkout(tmp_path, stamp="", kernel_python=str(tmp_path.resolve() / "old" / ".venv" / "bin" / "python"),
                        name="old")
    out, err = dry_run(co2)
    assert "pip install" not in out, out


@needs_make
def test_venv_copied_from_another_checkout_is_built_again(tmp_path):
    co = fake_checkout(tmp_path, stamp="/somewhere/original\n")
    out, err = dry_run(co)
    reason = [line for line in out.splitlines() if "building it again" in line]
    assert len(reason) == 1 and "/somewhere/original" in reason[0] and str(co.resolve()) in reason[0], out
    assert "-m venv --clear .venv" in out
    assert ".venv/bin/python -m pip install -e . --no-deps" in out
    assert "ipykernel install" in out
    assert f"echo '{co.resolve()}' > .venv/.installed" in out        # the stamp records this checkout


@needs_make
def test_old_empty_stamp_with_another_checkouts_kernel_is_built_again(tmp_path):
    co = fake_checkout(tmp_path, stamp="", kernel_python="/somewhere/original/.venv/bin/python")
    out, err = dry_run(co)
    reason = [line for line in out.splitlines() if "building it again" in line]
    assert len(reason) == 1 and "/somewhere/original/.venv/bin/python" in reason[0], out
    assert ".venv/bin/python -m pip install -e . --no-deps" in out


@needs_make
def test_linked_venv_of_another_checkout_is_never_installed_into(tmp_path):
    original = fake_checkout(tmp_path, stamp=None, name="original")
    write_stamp(original, str(original.resolve()) + "\n")
    co = tmp_path / "scratch"
    co.mkdir()
    for f in ("Makefile", "environment.txt", "pyproject.toml"):   # a fresh clone: newer than the stamp
        shutil.copy(REPO / f, co / f)
    later = time.time() + 5
    for f in ("environment.txt", "pyproject.toml"):
        os.utime(co / f, (later, later))
    (co / ".venv").symlink_to(original / ".venv")
    out, err = dry_run(co)
    assert "pip install" not in out and "ipykernel" not in out, out
    assert "is a link to" in err and str(original.resolve()) in err, err


@needs_make
def test_make_chapter_runs_a_chapter_the_ledger_reads_once(tmp_path):
    """An override rerun leaves its page out of date (mtime 0); the next make chapter of it must not first re-run
    it from the studies file because a chapter reading it (`after:`) is a prerequisite."""
    if subprocess.run([MAKE, "-C", REPO, "-q", ".venv/.installed"], env=clean_env()).returncode != 0:
        pytest.skip(".venv is out of date: this test must not install it")
    studies = throwaway_book(tmp_path)
    write_studies(studies, {"one": {"title": "One", "notebook": "one.md"},
                            "two": {"title": "Two", "notebook": "two.md", "after": ["one"]}})
    make_book(tmp_path, studies)
    for _ in range(2):                                    # the second rerun is the one that ran it twice
        r = run([MAKE, "-C", REPO, "--no-print-directory", "chapter", "CH=one", f"BOOK={tmp_path / 'book'}",
                 f"BUILD={tmp_path / 'build'}", f"STUDIES={studies}", "HTML_BUILD=true"], env=clean_env(),
                timeout=300)
        assert r.returncode == 0, f"make chapter failed:\n{r.stdout}\n{r.stderr}"
        assert len(re.findall(r"^run_chapter: one: executed", r.stdout, re.M)) == 1, r.stdout
        assert "run_chapter: two:" not in r.stdout, r.stdout
        os.utime(tmp_path / "book" / "one.ipynb", (0, 0))   # as a rerun with overrides leaves it
