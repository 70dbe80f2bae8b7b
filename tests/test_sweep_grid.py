"""``make sweep``'s grid: from a YAML file (GRID=) and the command line (SWEEP=), validated before anything runs.

tools/sweep_example.py reads the grid file (default notebooks/sweeps/example.yml, the
example sweep that used to be hard-coded), puts the command line's assignments on top,
and validates every name and grid point against the study's schema: a bad one is
refused with one line naming where it was set, the parameter, its value and the
allowed range, without importing dask.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parent.parent
TOOL = REPO / "tools" / "sweep_example.py"
sys.path.insert(0, str(REPO / "tools"))
import sweep_example as X  # noqa: E402


def write(tmp_path, text, name="grid.yml"):
    path = tmp_path / name
    path.write_text(textwrap.dedent(text))
    return path


def tool(*args):
    return subprocess.run([sys.executable, TOOL, *map(str, args)], capture_output=True, text=True, timeout=120)


# --------------------------------------------------------------------------- the file
def test_default_file_is_the_example_sweep():
    sweep = X.load_grid(X.DEFAULT_GRID)
    assert sweep.study == "estimation"
    assert sweep.fixed == {"plant": "design", "t_end_s": 1200.0}
    assert sweep.run_grid() == {"fric_std_rel": [1e-3, 0.05, 0.5],
                                ("bhp_interval_s", "bhp_delay_s"): [(1.0, 0.0), (30.0, 30.0)]}
    assert sweep.seed_args() == {"n_seeds": 3}
    assert sweep.out == REPO / "build" / "sweeps" / "example.jsonl"
    assert len(X.validate(sweep)) == 18


def test_grid_file_with_zipped_axis_seed_list_output_and_chapter(tmp_path):
    path = write(tmp_path, """\
        chapter: delayed-agr
        fixed: {t_end_s: 300}
        grid:
          fric_std_rel: [1e-3, 0.5]          # 1e-3 is a number, as on the command line
          sigma_bhp_bar, sigma_pout_bar: [[0.2, 0.05], [0.4, 0.1]]
        seeds: [4, 7]
        out: build/sweeps/mine.jsonl
        metrics: [bhp_rmse_bar]
        """)
    sweep = X.load_grid(path)
    # the chapter's entry, without its page option `compare`
    assert sweep.fixed == {"system": "agr", "flow_profile": "nominal", "bhp_interval_s": 30.0,
                           "bhp_delay_s": 30.0, "t_end_s": 300}
    assert sweep.run_grid() == {"fric_std_rel": [0.001, 0.5],
                                ("sigma_bhp_bar", "sigma_pout_bar"): [(0.2, 0.05), (0.4, 0.1)]}
    assert sweep.seed_args() == {"seeds": [4, 7]}
    assert sweep.out == REPO / "build" / "sweeps" / "mine.jsonl" and sweep.metrics == ["bhp_rmse_bar"]
    runs = X.validate(sweep)
    assert len(runs) == 2 * 2 * 2 and {r.seed for r in runs} == {4, 7}
    # without out: the table is named after the file
    assert X.load_grid(write(tmp_path, "grid: {fric_std_rel: [0.1]}\n", "other.yml")).out == \
        REPO / "build" / "sweeps" / "other.jsonl"


@pytest.mark.parametrize("text, match", [
    ("grdi: {fric_std_rel: [0.1]}\n", r"unknown key\(s\) \['grdi'\]; allowed: study, chapter, fixed, grid"),
    ("grid: {fric_std_rel: 0.1}\n", r"grid: fric_std_rel = 0.1 must be a non-empty list of values"),
    ("grid: {'a, b': [[1, 2, 3]]}\n", r"a,b = \[\[1, 2, 3\]\]: every value must be a list of 2 values"),
    ("grid: [1, 2]\n", r"grid: must be a mapping"),
    ("seeds: two\n", r"seeds = 'two' must be a number of seeds"),
    ("chapter: no-such-chapter\n", r"chapter = 'no-such-chapter': no such chapter"),
])
def test_bad_grid_file_is_refused_with_one_line(tmp_path, text, match):
    with pytest.raises(X.GridError, match=match) as e:
        X.load_grid(write(tmp_path, text))
    assert "\n" not in str(e.value)


# --------------------------------------------------------------------------- the command line
def test_command_line_axes_and_fixed_values_go_on_top_of_the_file():
    sweep = X.build_sweep(None, "fric_std_rel=[0.01,0.1] t_end_s=600 seeds=[1,2] "
                                "bhp_interval_s,bhp_delay_s=[[1,0],[60,60]] dt_s=[0.5,1]")
    assert sweep.fixed == {"plant": "design", "t_end_s": 600}
    assert sweep.run_grid() == {"fric_std_rel": [0.01, 0.1],                       # replaced in place
                                ("bhp_interval_s", "bhp_delay_s"): [(1, 0), (60, 60)],
                                "dt_s": [0.5, 1]}                                   # a new axis
    assert sweep.seed_args() == {"seeds": [1, 2]}
    assert sweep.origin["fric_std_rel"] == "SWEEP on the command line"
    assert len(X.validate(sweep)) == 2 * 2 * 2 * 2
    # a single value fixes a parameter the file sweeps
    sweep = X.build_sweep(None, "fric_std_rel=0.05", seeds=1)
    assert sweep.fixed["fric_std_rel"] == 0.05 and "fric_std_rel" not in sweep.axis_names()
    assert len(X.validate(sweep)) == 2


@pytest.mark.parametrize("text, match", [
    ("bhp_interval_s=[1,2]", r"bhp_interval_s overlaps the zipped axis bhp_interval_s,bhp_delay_s"),
    ("bhp_delay_s=5", r"bhp_delay_s is on the zipped axis bhp_interval_s,bhp_delay_s"),
    ("fric_std_rel", r"bad assignment 'fric_std_rel': expected name=value"),
    ("fric_std_rel=[0.1, 0.2", r"fric_std_rel: bad list or mapping"),
    ("a,b=3", r"a,b = 3: names joined by commas need a list of value lists"),
])
def test_bad_command_line_is_refused_with_one_line(text, match):
    with pytest.raises(X.GridError, match=match) as e:
        X.build_sweep(None, text)
    assert "\n" not in str(e.value)


# --------------------------------------------------------------------------- validation
@pytest.mark.parametrize("text, match", [
    ("fric_std_rel=[0.01,-1]",
     r"^SWEEP on the command line: fric_std_rel = -1 is out of range; allowed range \[0, inf\]$"),
    ("t_end_s=-5", r"^SWEEP on the command line: t_end_s = -5 s is out of range; allowed range \(0, 1e\+06\] s$"),
    ("plant=[design,wellsimm]", r"plant = 'wellsimm' is not allowed; choose one of \['design', 'wellsim'\]"),
    ("bogus_name=[1,2]", r"^SWEEP on the command line: unknown parameter 'bogus_name' of the estimation study; "
                         r"it takes: system, plant, .*fric_std_rel"),
    ("rho_true_kgm3=[1800] plant=wellsim", r"rho_true_kgm3 = 1800 is ignored with plant = 'wellsim'"),
])
def test_bad_name_or_value_is_refused_by_the_studys_schema(text, match):
    with pytest.raises(X.GridError, match=match) as e:
        X.validate(X.build_sweep(None, text))
    assert "\n" not in str(e.value)


def test_bad_value_in_the_file_names_the_file(tmp_path):
    path = write(tmp_path, "fixed: {plant: design}\ngrid: {bhp_delay_s: [0, 4000]}\n")
    with pytest.raises(X.GridError, match=r"^grid in .*grid\.yml: bhp_delay_s = 4000 s is out of range; "
                                          r"allowed range \[0, 3600\] s$"):
        X.validate(X.load_grid(path))


def test_tool_refuses_before_anything_runs_without_dask(tmp_path):
    r = tool("--check", "--set", "fric_std_rel=[0.01,-1]", "--out", tmp_path / "t.jsonl")
    assert r.returncode == 2
    assert r.stderr.strip().splitlines() == [
        "sweep: error: SWEEP on the command line: fric_std_rel = -1 is out of range; allowed range [0, inf]"]
    assert not (tmp_path / "t.jsonl").exists()
    r = tool("--check", "--grid", X.DEFAULT_GRID, "--set", "t_end_s=600")
    assert r.returncode == 0, r.stderr
    assert "18 runs" in r.stdout
    code = ("import sys; sys.path.insert(0, 'tools'); import sweep_example as X; "
            "X.validate(X.build_sweep(None, 'fric_std_rel=[0.1]')); "
            "print(sorted(m for m in ('dask', 'distributed') if m in sys.modules))")
    r = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and r.stdout.strip() == "[]", r.stdout + r.stderr


def test_local_executor_runs_a_small_grid(tmp_path):
    out = tmp_path / "t.jsonl"
    r = tool("--executor", "local", "--set", "t_end_s=60 fric_std_rel=[0.05] bhp_interval_s,bhp_delay_s=[[1,0]]",
             "--seeds", "1", "--out", out)
    assert r.returncode == 0, r.stderr
    assert "1 runs, 0 already in the table, 1 run now (1 ok, 0 failed)" in r.stdout
    assert "bhp_rmse_bar" in r.stdout and out.is_file()


@pytest.mark.skipif(shutil.which("make") is None, reason="make not found")
def test_make_sweep_passes_grid_and_sweep():
    env = {k: v for k, v in os.environ.items() if k not in ("MAKEFLAGS", "MFLAGS", "MAKELEVEL", "MAKEOVERRIDES")}

    def dry(*args):
        r = subprocess.run(["make", "-C", REPO, "--no-print-directory", "-n", "sweep", *args],
                           capture_output=True, text=True, timeout=60, env=env)
        assert r.returncode == 0, r.stderr
        return r.stdout

    assert "tools/sweep_example.py --grid 'my.yml' --set 'a=[1,2] b=x'\n" in dry("GRID=my.yml", "SWEEP=a=[1,2] b=x")
    assert "tools/sweep_example.py --grid 'notebooks/sweeps/example.yml'\n" in dry()
