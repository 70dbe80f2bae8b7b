#!/usr/bin/env python3
"""A parameter sweep (``make sweep``): a grid from a YAML file and the command line, on dask.

    python tools/sweep_example.py [--grid notebooks/sweeps/example.yml] [--set "name=[v1,v2] other=v"]
                                  [--out build/sweeps/example.jsonl] [--executor dask|local]
                                  [--address tcp://host:8786] [--n-workers N] [--seeds N] [--fresh] [--check]

The grid file (``make sweep GRID=<file>``; the default, ``notebooks/sweeps/example.yml``, is
the example sweep: the friction factor's initial std ``fric_std_rel`` in {1e-3, 0.05, 0.5}
times the BHP telemetry (interval, delay) in {(1 s, 0 s), (30 s, 30 s)}, 3 seeds each,
1200 s runs on the design plant: 18 runs) is YAML with these keys, all optional:

``study``
    ``estimation`` (the default) or ``control``: :data:`mpdlib.studies.sweep.STUDIES`.
``chapter``
    a chapter id of ``notebooks/studies.yml``: its entry's parameters that the study
    takes are the starting fixed parameters (page options such as ``compare`` are left
    out, and said so).
``fixed``
    parameter name -> value, for every run (on top of the chapter's).
``grid``
    parameter name -> list of values; the sweep is every combination of the axes.
    A key of names joined by commas (``bhp_interval_s, bhp_delay_s``) is a zipped
    axis: its names move together, one list of values per grid point.
``seeds``
    N (seeds 0..N-1, default 3) or a list of seeds.
``out``
    the JSON-lines table, relative to the repository (default ``build/sweeps/<file name>.jsonl``).
``metrics``
    the metrics of the summary (default: every numeric metric).

Values are read like the command line's (``1e-3`` is a number, not YAML's string).

``--set`` (``make sweep SWEEP="..."``): ``name=value`` assignments on top of the file,
values parsed like ``make chapter``'s ``P=`` (:func:`studies.parse_value`): a list is a
grid axis (``fric_std_rel=[0.01,0.1]``), replacing the file's axis or fixed value of that
name; a single value fixes the parameter (``t_end_s=600``), replacing the file's axis of
that name; ``a,b=[[1,0],[30,30]]`` is a zipped axis; ``seeds=5`` or ``seeds=[1,2]`` sets
the seeds.  ``--seeds`` and ``--out`` win over both.

Every name and every grid point is validated against the study's schema (the one
``make chapter`` validates a chapter with, e.g. :class:`mpdlib.studies.estimation.StudyConfig`)
before anything runs: a bad one is refused with one line naming where it came from, the
parameter, its value and the allowed range, and exit status 2.  ``--check`` stops there
(and prints the number of runs); nothing imports dask until the sweep starts.

The rows go to one JSON-lines table; a second call runs only what is missing
(``--fresh`` deletes the table first). Prints what ran and, per grid point, the
mean and std over the seeds of the metrics.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import re
import shlex
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tools"))
import studies as S  # noqa: E402

DEFAULT_GRID = ROOT / "notebooks" / "sweeps" / "example.yml"
DEFAULT_SEEDS = 3
KEYS = ("study", "chapter", "fixed", "grid", "seeds", "out", "metrics")


class GridError(Exception):
    """A bad grid file, assignment, name or value (printed as one line, exit status 2)."""


@dataclasses.dataclass
class Sweep:
    """What to run: the study, fixed parameters, the axes, seeds, the table, the summary's metrics.

    ``grid`` maps a tuple of names (one name, or the names of a zipped axis) to a list of
    value tuples; ``origin`` maps every parameter name to where it was set (for the messages).
    """

    study: str = "estimation"
    fixed: dict = dataclasses.field(default_factory=dict)
    grid: dict = dataclasses.field(default_factory=dict)
    seeds: object = DEFAULT_SEEDS          # N (0..N-1) or a list
    out: Path | None = None
    metrics: list | None = None
    origin: dict = dataclasses.field(default_factory=dict)

    def axis_names(self) -> list[str]:
        return [n for names in self.grid for n in names]

    def run_grid(self) -> dict:
        """The grid as :func:`mpdlib.studies.sweep.run_sweep` takes it (one name: a plain key)."""
        return {(names[0] if len(names) == 1 else names): [v[0] if len(names) == 1 else v for v in values]
                for names, values in self.grid.items()}

    def seed_args(self) -> dict:
        return {"seeds": list(self.seeds)} if isinstance(self.seeds, list) else {"n_seeds": self.seeds}


# --------------------------------------------------------------------------- reading
def _names(key, where) -> tuple:
    names = tuple(n.strip() for n in str(key).split(","))
    bad = [n for n in names if not n.isidentifier()]
    if bad:
        raise GridError(f"{where}: {key!r} is not a parameter name (or names joined by commas)")
    return names


def _axis(names: tuple, values, where) -> list[tuple]:
    """The values of one axis as a list of tuples (one per grid point), checked for shape."""
    label = ",".join(names)
    if not isinstance(values, list) or not values:
        raise GridError(f"{where}: {label} = {values!r} must be a non-empty list of values, e.g. {label}=[1, 2]")
    if len(names) == 1:
        return [(v,) for v in values]
    rows = []
    for v in values:
        if not isinstance(v, list) or len(v) != len(names):
            raise GridError(f"{where}: {label} = {values!r}: every value must be a list of {len(names)} "
                            f"values, one per name, e.g. {label}=[[1, 0], [30, 30]]")
        rows.append(tuple(v))
    return rows


def _seeds(value, where):
    if isinstance(value, bool) or not isinstance(value, (int, list)):
        raise GridError(f"{where}: seeds = {value!r} must be a number of seeds N (0..N-1) or a list of seeds")
    return value


def _set_fixed(sweep: Sweep, name: str, value, origin: str) -> None:
    """Fix ``name``; an axis of that name goes (a zipped one cannot lose one of its names)."""
    for names in list(sweep.grid):
        if name in names:
            if len(names) > 1:
                raise GridError(f"{origin}: {name} is on the zipped axis {','.join(names)} "
                                f"({sweep.origin[name]}); set the whole axis, e.g. {','.join(names)}=[[...]]")
            del sweep.grid[names]
    sweep.fixed[name] = value
    sweep.origin[name] = origin


def _set_axis(sweep: Sweep, names: tuple, rows: list, origin: str) -> None:
    """Put an axis on the grid, replacing the axes and fixed values of its names (an axis keeps its place)."""
    for old in list(sweep.grid):
        if old == names:
            continue
        if set(old) & set(names):
            if set(old) != set(names) and len(old) > 1:
                raise GridError(f"{origin}: {','.join(names)} overlaps the zipped axis {','.join(old)} "
                                f"({sweep.origin[old[0]]}); set the whole axis, e.g. {','.join(old)}=[[...]]")
            del sweep.grid[old]
    for n in names:
        sweep.fixed.pop(n, None)
        sweep.origin[n] = origin
    sweep.grid[names] = rows


def chapter_parameters(cid: str, study: str, studies: Path = S.DEFAULT_STUDIES) -> tuple[dict, list]:
    """The parameters of chapter ``cid``'s studies entry that ``study`` takes, and the names left out."""
    try:
        chapters = S.load_studies(studies)
    except S.StudiesError as exc:
        raise GridError(str(exc)) from None
    if cid not in chapters:
        raise GridError(f"chapter = {cid!r}: no such chapter in {studies}; chapters: {', '.join(chapters)}")
    params = dict(chapters[cid]["parameters"])
    well = params.get("well")
    if isinstance(well, str) and well.endswith((".yml", ".yaml")) and not Path(well).is_absolute():
        params["well"] = str((Path(studies).parent / well).resolve())   # relative to the studies file
    known = study_fields(study)
    if known is None:
        return params, []
    return {k: v for k, v in params.items() if k in known}, [k for k in params if k not in known]


def load_grid(path) -> Sweep:
    """The sweep of a grid file (see the module docstring)."""
    import yaml

    path = Path(path)
    try:        # the file as the user would name it
        where = str(path.resolve().relative_to(Path.cwd().resolve()))
    except ValueError:
        where = str(path)
    try:
        data = yaml.safe_load(path.read_text(encoding="utf-8"))
    except OSError as exc:
        raise GridError(f"grid file {path}: {exc.strerror or exc}") from None
    except yaml.YAMLError as exc:
        raise GridError(f"grid file {path}: not valid YAML: {str(exc).splitlines()[0]}") from None
    data = {} if data is None else data
    if not isinstance(data, dict):
        raise GridError(f"{where}: expected a mapping with the keys {', '.join(KEYS)}")
    unknown = sorted(set(data) - set(KEYS))
    if unknown:
        raise GridError(f"{where}: unknown key(s) {unknown}; allowed: {', '.join(KEYS)}")
    sweep = Sweep(study=str(data.get("study") or "estimation"))
    if data.get("chapter"):
        params, left_out = chapter_parameters(str(data["chapter"]), sweep.study)
        if left_out:
            print(f"sweep: chapter {data['chapter']}: left out {', '.join(left_out)} (page options, not "
                  f"parameters of the {sweep.study} study)", file=sys.stderr)
        for k, v in params.items():
            _set_fixed(sweep, k, v, f"chapter {data['chapter']} in {Path(S.DEFAULT_STUDIES).name}")
    fixed = data.get("fixed") or {}
    if not isinstance(fixed, dict):
        raise GridError(f"{where}: fixed: must be a mapping of parameter name -> value")
    for k, v in fixed.items():
        (name,) = _names(k, f"{where}: fixed")
        _set_fixed(sweep, name, S._typed(v), f"fixed in {where}")
    grid = data.get("grid") or {}
    if not isinstance(grid, dict):
        raise GridError(f"{where}: grid: must be a mapping of parameter name -> list of values")
    for k, v in grid.items():
        names = _names(k, f"{where}: grid")
        _set_axis(sweep, names, _axis(names, S._typed(v), f"{where}: grid"), f"grid in {where}")
    if "seeds" in data:
        sweep.seeds = _seeds(S._typed(data["seeds"]), where)
    out = data.get("out")
    sweep.out = (ROOT / str(out)) if out else ROOT / "build" / "sweeps" / f"{path.stem}.jsonl"
    metrics = data.get("metrics")
    if metrics is not None and (not isinstance(metrics, list) or not all(isinstance(m, str) for m in metrics)):
        raise GridError(f"{where}: metrics = {metrics!r} must be a list of metric names")
    sweep.metrics = metrics
    return sweep


def apply_set(sweep: Sweep, text: str, origin: str = "SWEEP on the command line") -> Sweep:
    """``name=[v1,v2] other=v a,b=[[1,0],[30,30]] seeds=5`` on top of ``sweep`` (changed in place)."""
    try:
        items = shlex.split(text or "")
    except ValueError as exc:
        raise GridError(f"{origin}: {exc}: {text!r}") from None
    for item in items:
        key, sep, raw = item.partition("=")
        if not sep or not key.strip():
            raise GridError(f"{origin}: bad assignment {item!r}: expected name=value or name=[v1,v2]")
        names = _names(key, origin)
        try:
            value = S.parse_value(raw.strip())
        except S.StudiesError as exc:
            raise GridError(f"{origin}: {','.join(names)}: {exc}") from None
        if names == ("seeds",):
            sweep.seeds = _seeds(value, origin)
        elif isinstance(value, list):
            _set_axis(sweep, names, _axis(names, value, origin), origin)
        elif len(names) > 1:
            raise GridError(f"{origin}: {key} = {value!r}: names joined by commas need a list of value lists, "
                            f"e.g. {key}=[[1, 0], [30, 30]]")
        else:
            _set_fixed(sweep, names[0], value, origin)
    return sweep


# --------------------------------------------------------------------------- validation
def study_fields(study: str) -> list[str] | None:
    """The parameter names of a built-in study's schema (None for a study registered otherwise)."""
    from dataclasses import fields

    from mpdlib import registry

    if study not in registry.STUDIES:
        return None
    return [f.name for f in fields(registry.load(registry.STUDIES[study][1]))]


def validate(sweep: Sweep) -> list:
    """The runs of ``sweep`` (:func:`mpdlib.studies.sweep.expand`), every one validated by the study's schema.

    An unknown study or parameter name, a bad value or a bad combination raises :class:`GridError`
    with one line: where the parameter was set, its name, its value and the allowed range.
    """
    from mpdlib.studies.sweep import STUDIES, expand, get_study

    if sweep.study not in STUDIES:
        raise GridError(f"study = {sweep.study!r} is not a study; choose one of {', '.join(STUDIES)}")
    known = study_fields(sweep.study)
    if known is not None:
        for name in [*sweep.fixed, *sweep.axis_names()]:
            if name not in known:
                raise GridError(f"{sweep.origin.get(name, 'the sweep')}: unknown parameter {name!r} of the "
                                f"{sweep.study} study; it takes: {', '.join(n for n in known if n != 'seed')}")
    try:
        runs = expand(sweep.study, sweep.fixed, sweep.run_grid(), validate=False, **sweep.seed_args())
    except ValueError as exc:
        raise GridError(f"{_origin_of(str(exc), sweep)}: {exc}") from None
    config = get_study(sweep.study).config
    if config is not None:
        for params, seed in {_frozen(r.params): (r.params, r.seed) for r in runs}.values():
            try:
                config(**params, seed=seed)
            except ValueError as exc:
                point = {n: params[n] for n in sweep.axis_names()}
                at = f" (at grid point {point})" if point and not _origin_of(str(exc), sweep, None) else ""
                raise GridError(f"{_origin_of(str(exc), sweep)}: {exc}{at}") from None
    return runs


def _frozen(params: dict) -> str:
    return repr(sorted(params.items()))


def _origin_of(message: str, sweep: Sweep, default="the sweep"):
    """Where the parameter a validation message starts with (``name = ...``, ``name[0] = ...``) was set."""
    m = re.match(r"\s*([A-Za-z_]\w*)", message)
    return sweep.origin.get(m.group(1), default) if m else default


# --------------------------------------------------------------------------- main
def build_sweep(grid_file=None, assignments: str = "", seeds=None) -> Sweep:
    """The grid file (default: the example) with the assignments and ``seeds`` on top."""
    sweep = load_grid(grid_file or DEFAULT_GRID)
    apply_set(sweep, assignments)
    if seeds is not None:
        sweep.seeds = seeds
    return sweep


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--grid", default=None, help=f"the grid file (default: {DEFAULT_GRID.relative_to(ROOT)})")
    ap.add_argument("--set", dest="assignments", default="", metavar='"name=[v1,v2] other=v"',
                    help="axes and fixed values on top of the file (make sweep SWEEP=...)")
    ap.add_argument("--out", default=None, help="the table (JSON lines; default: the file's out:)")
    ap.add_argument("--executor", choices=("dask", "local"), default="dask")
    ap.add_argument("--address", default=None, help="dask scheduler address (default: a LocalCluster)")
    ap.add_argument("--n-workers", type=int, default=None, help="LocalCluster worker processes (default: cores)")
    ap.add_argument("--seeds", type=int, default=None, help="seeds per grid point (0..N-1; default: the file's)")
    ap.add_argument("--fresh", action="store_true", help="delete the table first (run everything again)")
    ap.add_argument("--check", action="store_true", help="only validate the sweep and count its runs")
    args = ap.parse_args(argv)

    try:
        sweep = build_sweep(args.grid, args.assignments, args.seeds)
        runs = validate(sweep)
    except GridError as exc:
        print(f"sweep: error: {exc}", file=sys.stderr)
        return 2
    out = Path(args.out) if args.out else sweep.out
    n_points = len(list(itertools.product(*sweep.grid.values())))
    print(f"sweep: {sweep.study}, {n_points} grid point(s) x {len(runs) // max(n_points, 1)} seed(s) = "
          f"{len(runs)} runs; fixed {sweep.fixed}; axes "
          + (", ".join(f"{','.join(n)}={[v[0] if len(n) == 1 else list(v) for v in vals]}"
                       for n, vals in sweep.grid.items()) or "none"), flush=True)
    if args.check:
        return 0

    import pandas as pd

    from mpdlib.studies.sweep import run_sweep, summarize

    if args.fresh and out.exists():
        out.unlink()
    rep = run_sweep(sweep.study, out, base=sweep.fixed, grid=sweep.run_grid(), executor=args.executor,
                    address=args.address, n_workers=args.n_workers, **sweep.seed_args())
    print(f"sweep: {rep.n_runs} runs, {rep.n_skipped} already in the table, {rep.n_submitted} run now "
          f"({rep.n_ok} ok, {rep.n_failed} failed) in {rep.wall_s:.1f} s -> {out}")
    ok = [r for r in rep.rows() if r["status"] == "ok"]
    have = {m for r in ok for m in r["metrics"]}
    metrics = sweep.metrics
    if metrics is not None:
        missing = [m for m in metrics if m not in have]
        if missing and ok:
            print(f"sweep: no metric {', '.join(missing)} in the table; it has: {', '.join(sorted(have))}",
                  file=sys.stderr)
        metrics = [m for m in metrics if m in have]
    s = summarize(rep, by=sweep.axis_names(), metrics=metrics)
    if len(s):
        table = s[["n_ok"]].copy()
        names = [c[:-len("_mean")] for c in s.columns if c.endswith("_mean")]
        for m in names:   # one column per metric: mean +- std over the seeds
            table[m] = [f"{a:.4g} +- {b:.2g}" for a, b in zip(s[f"{m}_mean"], s[f"{m}_std"])]
        with pd.option_context("display.width", 200, "display.max_columns", 20):
            print("mean +- std over the seeds, per grid point:")
            print(table.to_string())
    failed = [r for r in rep.rows() if r["status"] != "ok"]
    for r in failed:
        print(f"failed {r['key']} {r['params']} seed {r['seed']}: {r['error'].splitlines()[0]}", file=sys.stderr)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
