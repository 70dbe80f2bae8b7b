"""Outputs that cannot be half-written, and what the build does about one that is.

* the chapters' metrics and results files are written all or nothing
  (:func:`mpdlib.report.metricsjson.atomic_open`): a writer that raises mid-way
  leaves the previous file intact and no temporary file behind (``write_metrics``,
  ``estimation.save_result``, ``controlchapter.write_outputs``);
* ``tools/studies.py generate`` dates 1970 an executed chapter whose metrics file is
  missing or unreadable, naming the file, so a real ``make book`` runs it again (a
  throwaway book, HTML_BUILD=true); a chapter whose own run leaves an unreadable
  metrics file fails;
* ``generate`` validates every studies entry against its notebook's schema before
  anything runs: a bad value fails it in seconds, one line per bad entry naming the
  chapter, the field, the value and the allowed range; nothing printed when all is fine;
* the claims and control summary loaders name a metrics file they cannot read;
* sweep rows carry the code version; on resume rows of another version are re-run,
  with a warning naming how many; a cut-short last line is skipped with a warning.
"""

from __future__ import annotations

import csv
import json
import os
import re
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml

from test_book_build import MAKE, REPO, STUDIES, STUDIES_TOOL, run, run_chapter, write_notebook, write_studies
from test_makefile import clean_env

from mpdlib.report import metricsjson as mj

needs_make = pytest.mark.skipif(MAKE is None, reason="make not found")


def leftovers(directory):
    return sorted(p.name for p in Path(directory).iterdir() if p.name.endswith(".tmp"))


# --------------------------------------------------------------------------- all or nothing
def test_atomic_open_keeps_the_old_file_when_the_writer_raises(tmp_path):
    path = tmp_path / "x.results.csv"
    mj.atomic_write(path, "old,complete\n")
    with pytest.raises(RuntimeError, match="killed"):
        with mj.atomic_open(path, newline="") as fh:
            fh.write("new,half")
            fh.flush()                       # on disk, in the temporary file
            assert path.read_text() == "old,complete\n"
            raise RuntimeError("killed mid-write")
    assert path.read_text() == "old,complete\n" and leftovers(tmp_path) == []
    with mj.atomic_open(path) as fh:
        fh.write("new,complete\n")
    assert path.read_text() == "new,complete\n" and leftovers(tmp_path) == []
    assert oct(path.stat().st_mode & 0o777) == oct(0o666 & ~_umask())    # as open() would create it


def _umask():
    old = os.umask(0)
    os.umask(old)
    return old


def test_write_metrics_whose_serialiser_raises_mid_way_keeps_the_old_file(tmp_path, monkeypatch):
    old = mj.write_metrics(tmp_path, "ch", {"seed": 1}, {"a": 1.0})
    before = Path(old).read_text()
    # a value JSON cannot hold, serialised last (sort_keys): json.dump has written the rest by then
    with pytest.raises(TypeError, match="not JSON serializable"):
        mj.write_metrics(tmp_path, "ch", {"seed": 2}, {"a": 2.0, "zz": object()})
    assert Path(old).read_text() == before and leftovers(tmp_path) == []
    # the serialiser dies after writing half the document
    real = json.dump

    def half(obj, fh, **kw):
        fh.write(json.dumps(obj, **kw)[:20])
        raise KeyboardInterrupt

    monkeypatch.setattr(mj.json, "dump", half)
    with pytest.raises(KeyboardInterrupt):
        mj.write_metrics(tmp_path, "ch", {"seed": 3}, {"a": 3.0})
    monkeypatch.setattr(mj.json, "dump", real)
    assert mj.read_metrics(old)["parameters"] == {"seed": 1} and leftovers(tmp_path) == []


def test_save_result_csv_interrupted_keeps_the_old_file(tmp_path, monkeypatch):
    from mpdlib.studies import estimation
    res = estimation.StudyResult(table={"t_s": np.arange(3.0), "bhp_bar": np.array([1.0, 2.0, 3.0])},
                                 metrics={"rmse": 0.5}, params={"seed": 1})
    csv_path, json_path = estimation.save_result(res, str(tmp_path), "est")
    before = Path(csv_path).read_text()
    assert before.splitlines()[:2] == ["t_s,bhp_bar", "0,1"]
    real = np.savetxt

    def half(fh, data, **kw):
        real(fh, data[:1], **kw)
        raise MemoryError("killed mid-write")

    monkeypatch.setattr(np, "savetxt", half)
    res.table["bhp_bar"] = np.array([7.0, 8.0, 9.0])
    with pytest.raises(MemoryError):
        estimation.save_result(res, str(tmp_path), "est")
    assert Path(csv_path).read_text() == before and leftovers(tmp_path) == []


def test_control_chapter_csv_failing_mid_way_keeps_the_old_file(tmp_path):
    from test_controlchapter import CONN, fake_runs

    from mpdlib.studies.controlchapter import ControlChapter, run_labels, write_outputs
    cfg = ControlChapter.from_params(**CONN)
    runs, labels = fake_runs(cfg), run_labels(cfg)
    _, csv_path = write_outputs(str(tmp_path), "ctl", cfg, runs, labels)
    before = Path(csv_path).read_text()
    last = list(runs.values())[-1]
    last.table["bhp_est_bar"] = list(last.table["bhp_est_bar"][:-1]) + ["not a number"]   # the very last row
    with pytest.raises(ValueError):
        write_outputs(str(tmp_path), "ctl", cfg, runs, labels)
    assert Path(csv_path).read_text() == before and leftovers(tmp_path) == []
    assert len(list(csv.reader(Path(csv_path).open()))) == 1 + 5 * len(runs)


# --------------------------------------------------------------------------- the loaders name the file
@pytest.mark.parametrize("text, why", [('{"chapter": "a", "metrics": {"summ', "not valid JSON"),
                                       ('{"chapter": "a"}', 'no "metrics" mapping'),
                                       ("", "not valid JSON")])
def test_the_claims_and_control_summary_loaders_name_an_unreadable_file(tmp_path, text, why):
    from mpdlib.analysis import claims, controlsummary
    path = tmp_path / "control-tracking-agr.metrics.json"
    path.write_text(text)
    for load in (claims.load_metrics, controlsummary.load_chapters):
        with pytest.raises(mj.MetricsFileError) as err:
            load(str(tmp_path), ["control-tracking-agr"])
        assert str(path) in str(err.value) and why in str(err.value)
        assert "run chapter 'control-tracking-agr' again" in str(err.value)
    assert claims.load_metrics(str(tmp_path), ["nominal-agr"]) == {}        # a missing file: a missing input


# --------------------------------------------------------------------------- generate: the entries
def test_a_bad_studies_value_fails_generate_fast_naming_chapter_field_value_and_range(tmp_path):
    real = yaml.safe_load(STUDIES.read_text())["chapters"]
    chapters = {
        "nominal-agr": real["nominal-agr"],                                             # fine
        "delayed-agr": {**real["delayed-agr"],
                        "parameters": {**real["delayed-agr"]["parameters"], "bhp_interval_s": -30.0}},
        "nominal-ors": {**real["nominal-ors"], "after": [],
                        "parameters": {**real["nominal-ors"]["parameters"], "system": "xrs"}},
        "control-tracking-agr": {**real["control-tracking-agr"],
                                 "parameters": {**real["control-tracking-agr"]["parameters"], "t_end_s": 0}},
    }
    studies = tmp_path / "studies.yml"
    write_studies(studies, chapters)
    build = tmp_path / "build"
    t0 = time.perf_counter()
    r = run([sys.executable, STUDIES_TOOL, "generate", "--studies", studies, "--notebooks-dir", REPO / "notebooks",
             "--book-dir", tmp_path / "book", "--build-dir", build], timeout=60)
    seconds = time.perf_counter() - t0
    assert r.returncode == 2, r.stderr
    lines = r.stderr.strip().splitlines()
    assert len(lines) == 3, r.stderr                                             # one line per bad entry
    assert lines[0] == ("error: chapter 'delayed-agr' (studies file studies.yml): bhp_interval_s = -30 s is out "
                        "of range; allowed range (0, 3600] s")
    assert lines[1] == ("error: chapter 'nominal-ors' (studies file studies.yml): system = 'xrs' is not allowed; "
                        "choose one of ['agr', 'ors']")
    assert re.match(r"error: chapter 'control-tracking-agr' \(studies file studies.yml\): t_end_s = 0 s is out of "
                    r"range; allowed range \(", lines[2]), lines[2]
    assert seconds < 10, f"generate took {seconds:.1f} s"
    assert not build.exists(), "nothing is written before the entries are checked"


def test_generate_checks_every_real_entry_quietly_and_fast(tmp_path):
    gen = [sys.executable, STUDIES_TOOL, "generate", "--book-dir", tmp_path / "book", "--build-dir", tmp_path / "build"]
    assert run(gen, timeout=60).returncode == 0
    t0 = time.perf_counter()
    r = run(gen, timeout=60)
    seconds = time.perf_counter() - t0
    assert r.returncode == 0 and r.stdout == "" and r.stderr == "", r.stdout + r.stderr   # all fine: silent
    assert seconds < 10, f"generate took {seconds:.1f} s"


def test_an_unknown_name_in_an_entry_fails_generate_too(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "t.md", "print(n)\n")
    studies = nbdir / "studies.yml"
    write_studies(studies, {"ok": {"title": "OK", "notebook": "t.md", "parameters": {"n": 2}},
                            "typo": {"title": "T", "notebook": "t.md", "parameters": {"nn": 2}}})
    r = run([sys.executable, STUDIES_TOOL, "generate", "--studies", studies,
             "--book-dir", tmp_path / "book", "--build-dir", tmp_path / "build"])
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "error: chapter 'typo': unknown parameter 'nn' (studies file studies.yml); the notebook's 'parameters' "
        "cell defines: chapter_id, out_dir, n, label, scale"]


# --------------------------------------------------------------------------- generate: the metrics files
def executed(book, build, cid, metrics_text=None, writes=True):
    """A chapter as a run leaves it: its notebook, its metrics file (``metrics_text``), its times record."""
    book.mkdir(parents=True, exist_ok=True)
    (book / f"{cid}.ipynb").write_text("{}")
    if metrics_text is not None:
        (book / f"{cid}.metrics.json").write_text(metrics_text)
    (build / "times").mkdir(parents=True, exist_ok=True)
    (build / "times" / f"{cid}.json").write_text(json.dumps({"chapter": cid, "seconds": 1.0,
                                                            "metrics_file": writes}))


def test_generate_dates_a_chapter_with_a_missing_or_unreadable_metrics_file_1970(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "t.md", "print(n)\n")
    studies = nbdir / "studies.yml"
    ids = ["good", "cut", "nokey", "gone", "none", "old"]
    write_studies(studies, {c: {"title": c, "notebook": "t.md"} for c in ids})
    book, build = tmp_path / "book", tmp_path / "build"
    good = json.dumps({"chapter": "x", "parameters": {}, "metrics": {"a": 1}})
    executed(book, build, "good", good)
    executed(book, build, "cut", good[:25])
    executed(book, build, "nokey", json.dumps({"chapter": "x"}))
    executed(book, build, "gone")
    executed(book, build, "none", writes=False)                 # its last run wrote no metrics file
    executed(book, build, "old", good[:10])
    (build / "times" / "old.json").write_text("{}")              # a record from before metrics_file
    r = run([sys.executable, STUDIES_TOOL, "generate", "--studies", studies, "--book-dir", book,
             "--build-dir", build])
    assert r.returncode == 0, r.stderr
    stale = {c for c in ids if (book / f"{c}.ipynb").stat().st_mtime == 0}
    assert stale == {"cut", "nokey", "gone", "old"}
    lines = [ln for ln in r.stdout.strip().splitlines() if "executed again" in ln]   # one line per chapter
    want = [(f"studies: {book / 'cut.metrics.json'}: not valid JSON (", "; chapter 'cut' will be executed again"),
            (f"studies: {book / 'nokey.metrics.json'}: no \"metrics\" mapping", "; chapter 'nokey' will be executed again"),
            (f"studies: {book / 'gone.metrics.json'}: missing", "; chapter 'gone' will be executed again"),
            (f"studies: {book / 'old.metrics.json'}: not valid JSON (", "; chapter 'old' will be executed again")]
    assert len(lines) == len(want), r.stdout
    for line, (start, end) in zip(lines, want):
        assert line.startswith(start) and line.endswith(end), line


def test_a_chapter_whose_run_writes_an_unreadable_metrics_file_fails(tmp_path):
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "t.md", """\
        import os
        open(os.path.join(out_dir, chapter_id + ".metrics.json"), "w").write('{"metrics": {"a": 1')
        """)
    studies = nbdir / "studies.yml"
    write_studies(studies, {"bad": {"title": "Bad", "notebook": "t.md"}})
    r = run_chapter("bad", tmp_path, studies=studies)
    assert r.returncode == 1
    assert f"{tmp_path / 'book' / 'bad.metrics.json'}, which is not a chapter metrics file: not valid JSON" in r.stderr
    assert not list((tmp_path / "book").glob("bad.*")), "a failed chapter is not published"


@needs_make
def test_make_book_runs_a_chapter_with_a_truncated_or_missing_metrics_file_again(tmp_path):
    if subprocess.run([MAKE, "-C", REPO, "-q", ".venv/.installed"], env=clean_env()).returncode != 0:
        pytest.skip(".venv is out of date: this test must not install it")
    nbdir = tmp_path / "nb"
    nbdir.mkdir()
    write_notebook(nbdir / "writes.md", """\
        from mpdlib.report.metricsjson import write_metrics
        write_metrics(out_dir, chapter_id, {}, {"answer": 42})
        """, params='chapter_id = "x"\nout_dir = "."\n')
    write_notebook(nbdir / "reads.md", "print('reads')\n", params='chapter_id = "x"\nout_dir = "."\n')
    write_notebook(nbdir / "plain.md", "print('no metrics')\n", params='chapter_id = "x"\nout_dir = "."\n')
    studies = nbdir / "studies.yml"
    write_studies(studies, {"one": {"title": "One", "notebook": "writes.md"},
                            "two": {"title": "Two", "notebook": "reads.md", "after": ["one"]},
                            "three": {"title": "Three", "notebook": "plain.md"}})
    book = tmp_path / "book"
    metrics = book / "one.metrics.json"

    def make_book():
        r = run([MAKE, "-C", REPO, "--no-print-directory", "book", f"BOOK={book}", f"BUILD={tmp_path / 'build'}",
                 f"STUDIES={studies}", "HTML_BUILD=true"], env=clean_env(), timeout=300)
        assert r.returncode == 0, f"make book failed:\n{r.stdout}\n{r.stderr}"
        return r.stdout, set(re.findall(r"^run_chapter: (\S+): executed", r.stdout, re.M))

    _, ran = make_book()
    assert ran == {"one", "two", "three"} and mj.read_metrics(metrics)["metrics"] == {"answer": 42}
    good = metrics.read_text()
    metrics.write_text(good[: len(good) // 2])                  # a run killed while writing it
    out, ran = make_book()
    assert ran == {"one", "two"}, out                           # and the chapter that reads it
    assert f"studies: {metrics}: not valid JSON" in out and "chapter 'one' will be executed again" in out
    assert metrics.read_text() == good
    metrics.unlink()
    out, ran = make_book()
    assert ran == {"one", "two"} and f"studies: {metrics}: missing" in out, out
    out, ran = make_book()
    assert ran == set() and "executed again" not in out, out   # up to date; three writes none: never re-run


# --------------------------------------------------------------------------- sweeps: the code version
CALLS = []


def cheap(x, seed):
    CALLS.append((x, seed))
    return {"y": 10 * x + seed}


def pin_code(monkeypatch, code):
    """The code version run_sweep sees, fixed: the checkout may be edited while the tests run."""
    from mpdlib.studies.sweep import execute
    monkeypatch.setattr(execute, "code_hash", lambda: code)


def test_sweep_rows_carry_the_code_version_and_other_versions_are_run_again(tmp_path, monkeypatch):
    from mpdlib.studies import sweep
    sweep.register_study("half-written-cheap", cheap)
    path = tmp_path / "t.jsonl"
    kw = dict(grid={"x": [1, 2, 3]}, seeds=[0], executor="local")
    rep = sweep.run_sweep("half-written-cheap", path, **kw)
    assert (rep.n_submitted, rep.n_other_code) == (3, 0)
    code = rep.code
    assert re.fullmatch(r"[0-9a-f]{12}", code)                              # code_hash() when the sweep started
    pin_code(monkeypatch, code)
    rows = sweep.read_rows(path)
    assert {r["code"] for r in rows} == {code}
    commit = subprocess.run(["git", "rev-parse", "HEAD"], cwd=REPO, capture_output=True, text=True).stdout.strip()
    assert {r["commit"] for r in rows} == {commit or None}
    assert "commit" in sweep.load_table(path).columns

    # two rows computed by another version of mpdlib (an edit since)
    for r in rows[:2]:
        r["code"] = "0123456789ab"
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    CALLS.clear()
    with pytest.warns(RuntimeWarning, match=r"2 row\(s\) of 2 run\(s\) of this sweep were computed by another "
                                            r"mpdlib code version \(code 0123456789ab; now " + code):
        rep = sweep.run_sweep("half-written-cheap", path, **kw)
    assert (rep.n_skipped, rep.n_submitted, rep.n_other_code) == (1, 2, 2) and sorted(CALLS) == [(1, 0), (2, 0)]
    assert len(sweep.read_rows(path)) == 5                                   # the old rows stay, new ones appended
    assert {r["code"] for r in sweep.read_rows(path, latest=True)} == {code}

    import warnings
    with warnings.catch_warnings():
        warnings.simplefilter("error")                                        # now all done: no warning
        assert sweep.run_sweep("half-written-cheap", path, **kw).n_submitted == 0
    # any_code=True counts the other version's rows as done
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))
    CALLS.clear()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sweep.run_sweep("half-written-cheap", path, any_code=True, **kw).n_submitted == 0
    assert CALLS == []


def test_sweep_resume_skips_a_cut_short_last_line_and_appends_whole_lines(tmp_path, monkeypatch):
    from mpdlib.studies import sweep
    pin_code(monkeypatch, "c0dec0dec0de")
    sweep.register_study("half-written-cheap", cheap)
    path = tmp_path / "t.jsonl"
    kw = dict(grid={"x": [1, 2, 3]}, seeds=[0], executor="local")
    sweep.run_sweep("half-written-cheap", path, **kw)
    text = path.read_text().splitlines()
    path.write_text(text[0] + "\n" + text[1][:30])                          # killed while writing the second row
    with pytest.warns(RuntimeWarning, match=r"skipped 1 unreadable line"):
        rep = sweep.run_sweep("half-written-cheap", path, **kw)
    assert (rep.n_skipped, rep.n_submitted) == (1, 2)
    lines = path.read_text().split("\n")
    assert lines[-1] == "" and lines[1] == text[1][:30]                      # the cut line alone on its line
    assert all(json.loads(ln)["status"] == "ok" for ln in lines[2:-1]) and len(lines) == 5
