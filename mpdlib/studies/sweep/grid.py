"""What a sweep runs: the study registry, run keys and the expansion of a grid into runs.

A study is a name from :data:`STUDIES` (``"estimation"`` for
:func:`mpdlib.studies.estimation.run_study`, ``"control"`` for
:func:`mpdlib.studies.control.run_control`, or one added by
:func:`register_study`). :func:`expand` turns base parameters, a grid and seeds
into the sweep's :class:`Run` list, each with its :func:`run_key`.

Validation
----------
Validation happens before anything is submitted: an unknown study name, an
unknown parameter name (the study's configuration is built for every run, e.g.
:meth:`mpdlib.studies.estimation.StudyConfig.from_params`, so a bad value is refused too),
an empty list of values, duplicate values or seeds, or ``seed`` given as a
parameter raise :class:`ValueError`.
"""

from __future__ import annotations

import hashlib
import itertools
import json
import math
from dataclasses import dataclass
from numbers import Integral, Real

import numpy as np

from mpdlib import registry as _registry
from mpdlib.validate import check_choice, check_int


# --------------------------------------------------------------------------- studies
@dataclass(frozen=True)
class Study:
    """A sweepable study.

    ``run(**params)`` returns an object with a ``metrics`` dict (like
    :class:`~mpdlib.studies.estimation.StudyResult`) or the metrics dict itself.
    ``config(**params)`` builds the study's configuration and raises
    :class:`ValueError` for unknown names or bad values; ``None`` skips that
    check. Both must be importable by the workers (module-level functions);
    cloudpickle ships functions defined in a notebook or script by value.
    """

    name: str
    run: object
    config: object = None


# name -> (run, schema) of the built-in studies: mpdlib.registry.STUDIES, imported on first use
_BUILTIN = _registry.STUDIES
_REGISTERED = {}

#: The study names :func:`run_sweep` knows (more with :func:`register_study`).
STUDIES = tuple(_BUILTIN)


def register_study(name, run, config=None):
    """Make ``name`` a study for :func:`run_sweep` in this process; see :class:`Study`."""
    global STUDIES
    if not isinstance(name, str) or not name:
        raise ValueError(f"study name {name!r} must be a non-empty string")
    if not callable(run) or (config is not None and not callable(config)):
        raise ValueError(f"study {name!r}: run and config must be callables")
    _REGISTERED[name] = Study(name, run, config)
    STUDIES = tuple(_BUILTIN) + tuple(n for n in _REGISTERED if n not in _BUILTIN)


def get_study(study):
    """The :class:`Study` for a name in :data:`STUDIES` (a :class:`Study` is returned as is)."""
    if isinstance(study, Study):
        return study
    if study in _REGISTERED:
        return _REGISTERED[study]
    check_choice("study", study, STUDIES)
    run, cfg = (_registry.load(path) for path in _BUILTIN[study])
    return Study(study, run, getattr(cfg, "from_params", cfg))


# --------------------------------------------------------------------------- runs
def _canon(v, name):
    """JSON-ready form of a parameter value for the key (whole floats as ints)."""
    if v is None or isinstance(v, (bool, str, np.bool_)):
        return bool(v) if isinstance(v, np.bool_) else v
    if isinstance(v, Integral):
        return int(v)
    if isinstance(v, Real):
        f = float(v)
        return int(f) if math.isfinite(f) and f.is_integer() and abs(f) < 2 ** 53 else f
    if isinstance(v, (list, tuple, np.ndarray)):
        return [_canon(x, name) for x in v]
    if isinstance(v, dict):
        return {str(k): _canon(x, name) for k, x in sorted(v.items(), key=lambda kv: str(kv[0]))}
    raise ValueError(f"parameter {name} = {v!r}: sweep parameters must be numbers, strings, booleans, None "
                     f"or lists/dicts of them")


def run_key(study, params, seed):
    """Stable key of one run: 16 hex digits of SHA-256 over (study, parameters, seed)."""
    name = study.name if isinstance(study, Study) else study
    doc = {"study": name, "params": {k: _canon(v, k) for k, v in params.items()}, "seed": int(seed)}
    text = json.dumps(doc, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


@dataclass(frozen=True)
class Run:
    """One (grid point, seed) of a sweep."""

    key: str
    study: str
    params: dict
    seed: int


# --------------------------------------------------------------------------- grid expansion
def _axes(grid):
    """The grid as a list of (names, list of value tuples); checks the axes."""
    if grid is None:
        return []
    if not isinstance(grid, dict):
        raise ValueError(f"grid = {grid!r} must be a dict of parameter name -> list of values")
    axes, seen = [], set()
    for names, values in grid.items():
        zipped = isinstance(names, tuple)
        names_t = names if zipped else (names,)
        if not names_t or not all(isinstance(n, str) and n for n in names_t):
            raise ValueError(f"grid axis {names!r}: a parameter name or a tuple of names is needed")
        for n in names_t:
            if n in seen:
                raise ValueError(f"grid parameter {n!r} appears on more than one axis")
            seen.add(n)
        if isinstance(values, (str, bytes, dict)) or not hasattr(values, "__iter__"):
            raise ValueError(f"grid[{names!r}] = {values!r} must be a list of values")
        values = list(values)
        if not values:
            raise ValueError(f"grid[{names!r}] is empty; give at least one value")
        if zipped:
            rows = []
            for v in values:
                if isinstance(v, (str, bytes, dict)) or not hasattr(v, "__iter__") or len(list(v)) != len(names_t):
                    raise ValueError(f"grid[{names!r}]: value {v!r} must be a tuple of {len(names_t)} values, "
                                     f"one per name")
                rows.append(tuple(v))
        else:
            rows = [(v,) for v in values]
        canon = [json.dumps(_canon(list(r), str(names)), sort_keys=True) for r in rows]
        dup = sorted({c for c in canon if canon.count(c) > 1})
        if dup:
            raise ValueError(f"grid[{names!r}] has duplicate values {dup}")
        axes.append((names_t, rows))
    return axes


def _seeds(seeds, n_seeds):
    if seeds is not None and n_seeds is not None:
        raise ValueError("give seeds or n_seeds, not both")
    if n_seeds is not None:
        n = check_int("n_seeds", n_seeds, lo=1)
        return list(range(n))
    if seeds is None:
        return [1]
    if isinstance(seeds, (str, bytes)) or not hasattr(seeds, "__iter__"):
        raise ValueError(f"seeds = {seeds!r} must be a list of integers")
    seeds = [check_int("seed", s, lo=0) for s in seeds]
    if not seeds:
        raise ValueError("seeds is empty; give at least one seed (or n_seeds)")
    if len(set(seeds)) != len(seeds):
        raise ValueError(f"seeds = {seeds} has duplicates")
    return seeds


def expand(study, base=None, grid=None, seeds=None, n_seeds=None, validate=True):
    """The runs of a sweep, in grid order (last axis fastest, seeds innermost), validated.

    ``seeds``: a list of integers; or ``n_seeds`` = N for seeds 0..N-1; neither
    gives the single seed 1 (the studies' default). With ``validate`` the
    study's configuration is built for every run, so unknown names and bad
    values raise :class:`ValueError` (naming the run) before anything runs.
    """
    st = get_study(study)
    base = {} if base is None else base
    if not isinstance(base, dict) or not all(isinstance(k, str) for k in base):
        raise ValueError(f"base = {base!r} must be a dict of parameter name -> value")
    axes = _axes(grid)
    clash = sorted(set(base) & {n for names, _ in axes for n in names})
    if clash:
        raise ValueError(f"parameter(s) {clash} are both in base and on the grid")
    if "seed" in base or any("seed" in names for names, _ in axes):
        raise ValueError("seed is not a sweep parameter; give seeds=[...] or n_seeds=N")
    seed_list = _seeds(seeds, n_seeds)
    runs = []
    for combo in itertools.product(*[rows for _, rows in axes]):
        params = dict(base)
        for (names, _), values in zip(axes, combo):
            params.update(zip(names, values))
        for k, v in params.items():
            _canon(v, k)
        if validate and st.config is not None:
            for seed in seed_list:
                try:
                    st.config(**params, seed=seed)
                except ValueError as e:
                    point = {k: params[k] for names, _ in axes for k in names}
                    raise ValueError(f"study {st.name!r}, grid point {point}, seed {seed}: {e}") from None
        for seed in seed_list:
            runs.append(Run(run_key(st.name, params, seed), st.name, params, seed))
    return runs
