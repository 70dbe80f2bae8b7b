"""Parameter sweeps over a study, on ``dask.distributed`` or sequentially, into one resumable table.

A sweep is a study (a name from :data:`STUDIES`, e.g. ``"estimation"`` for
:func:`mpdlib.studies.estimation.run_study` or ``"control"`` for
:func:`mpdlib.studies.control.run_control`), base parameters, a grid and a list of
seeds. Every (grid point, seed) is one *run*::

    from mpdlib.studies.sweep import run_sweep, load_table, summarize
    rep = run_sweep("estimation", "build/sweeps/fric.jsonl",
                    base={"t_end_s": 1200.0},
                    grid={"fric_std_rel": [1e-3, 0.05, 0.5],
                          ("bhp_interval_s", "bhp_delay_s"): [(1.0, 0.0), (30.0, 30.0)]},
                    n_seeds=3)
    print(summarize(rep.path, metrics=["bhp_rmse_bar"]))

The grid is the full Cartesian product of its axes. An axis is a parameter name
with a list of values, or a tuple of names with a list of equally long value
tuples (the names move together: a *zipped* axis, as for an interval and its
delay above).

The modules, one role each (everything public is re-exported here):

* :mod:`~mpdlib.studies.sweep.grid` -- the studies (:data:`STUDIES`,
  :func:`register_study`), run keys (:func:`run_key`), the expansion of a grid
  into runs (:func:`expand`) and the validation of the inputs (section
  *Validation* there);
* :mod:`~mpdlib.studies.sweep.table` -- the JSON-lines table: its rows and their
  fields (section *The table*; each row records the mpdlib code version,
  :func:`code_hash` and :func:`code_commit`), reading (:func:`read_rows`),
  appending, the lock and what counts as done on resume (sections *Resume* and
  *Locking*: rows of another code version do not);
* :mod:`~mpdlib.studies.sweep.execute` -- one run on a worker
  (:func:`execute_run`), the dask and local executors (section *Executors*) and
  :func:`run_sweep`;
* :mod:`~mpdlib.studies.sweep.summary` -- the table as a DataFrame
  (:func:`load_table`) and per-grid-point means and stds over the seeds
  (:func:`summarize`).
"""

from mpdlib.studies.sweep import grid as _grid
from mpdlib.studies.sweep.execute import EXECUTORS, SweepReport, execute_run, run_sweep
from mpdlib.studies.sweep.grid import Run, Study, expand, get_study, register_study, run_key
from mpdlib.studies.sweep.summary import load_table, summarize, to_records
from mpdlib.studies.sweep.table import (RESERVED, _Table, code_commit, code_hash, done_keys, flatten_metrics,
                                        make_row, read_rows)

__all__ = [
    "EXECUTORS", "RESERVED", "STUDIES",
    "Study", "register_study", "get_study", "run_key", "Run", "expand",
    "flatten_metrics", "code_hash", "code_commit", "read_rows", "done_keys", "make_row",
    "execute_run", "SweepReport", "run_sweep",
    "to_records", "load_table", "summarize",
]


def __getattr__(name):
    # STUDIES grows with register_study (which rebinds it in .grid): always read the current tuple
    if name == "STUDIES":
        return _grid.STUDIES
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")


def __dir__():
    return sorted(set(globals()) | {"STUDIES"})
