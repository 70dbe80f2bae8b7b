"""The chapter-8 pages (``notebooks/control.md``): their parameters, the plan of runs, and the files they write.

A control chapter runs a few closed-loop studies (:func:`mpdlib.studies.control.run_control`)
that differ in the BHP the controller acts on:

* tracking (thesis 8.1, 8.2): on measured BHP and on estimated BHP, each with its
  own set-point step interval;
* connection (thesis 8.2): on measured BHP, on estimated BHP, and on estimated BHP
  with no mud-pulse BHP below ``bhp_min_flow_lpm`` (gated); with
  ``feedforward_compare`` each of them again with the friction feed-forward; with
  ``physics_sensitivity`` the measured-BHP run again with other gel, smoothing and
  laminar-law settings of the well (:func:`sensitivity_plan`).

:class:`ControlChapter` is the page's schema (its ``parameters`` cell is generated
from it). Runs are keyed by stable identifiers (:data:`RUN_KEYS`: ``measured``,
``estimated``, ``estimated_gated`` and the same with ``_ff``); the display labels
are a separate mapping (:func:`run_labels`), so renaming a table row never
changes what the metrics file, the summary page or the claims ledger read.
:func:`write_outputs` writes ``<chapter_id>.results.csv`` (one row per run and
time step, the ``run`` column holding the display label) and
``<chapter_id>.metrics.json`` (``metrics.runs``, ``metrics.run_parameters`` and
``metrics.run_labels``, all keyed by the stable identifiers).
"""

import csv
import os
from dataclasses import dataclass

from mpdlib.analysis.controlkpis import FF_SUFFIX
from mpdlib.report.metricsjson import write_metrics
from mpdlib.studies.control import ControlConfig
from mpdlib.studies.schema import Schema, field_of, param
from mpdlib.wells.variants import NO_DSV, PHYSICS_VARIANTS

_TRACK, _CONN = {"scenario": ("tracking",)}, {"scenario": ("connection",)}

BASE_KEYS = ("measured", "estimated", "estimated_gated")
"""The runs without feed-forward: BHP measured, estimated, estimated with gated mud pulse."""

RUN_KEYS = BASE_KEYS + tuple(k + FF_SUFFIX for k in BASE_KEYS)
"""Every run identifier a control chapter may write, in page order."""


def _as_in_control(name):
    """The :class:`~mpdlib.studies.control.ControlConfig` field ``name`` (its default, doc, unit and range)."""
    return field_of(ControlConfig, name)


@dataclass(frozen=True)
class ControlChapter(Schema):
    """Parameters of a control chapter (edge units); the fields shared with a run are those of ``ControlConfig``.

    ``check`` validates every run of the plan (:func:`plan`) as a
    :class:`~mpdlib.studies.control.ControlConfig`, so that a bad combination is
    refused before the first run starts.
    """

    KIND = "control chapter"

    system: str = _as_in_control("system")
    well: str = _as_in_control("well")
    well_overrides: dict = _as_in_control("well_overrides")
    scenario: str = _as_in_control("scenario")
    step_every_measured_s: float = param(1000.0, "set-point step interval of the run on measured BHP", "s",
                                         lo=0.0, lo_open=True, used_if=_TRACK)
    step_every_estimated_s: float = param(1000.0, "set-point step interval of the run on estimated BHP", "s",
                                          lo=0.0, lo_open=True, used_if=_TRACK)
    q_in_lpm: float = _as_in_control("q_in_lpm")
    mud_rho_ref_kgm3: float = _as_in_control("mud_rho_ref_kgm3")
    bhp_min_flow_lpm: float = param(400.0, "gated connection run: no mud-pulse BHP below this main-pump flow",
                                    "l/min", lo=0.0, lo_open=True, used_if=_CONN)
    feedforward_compare: bool = param(False, "also run the connection with the friction feed-forward",
                                      used_if=_CONN)
    physics_sensitivity: bool = param(False, "also rerun the measured-BHP connection with other gel, smoothing and "
                                      "laminar-law settings of the well, and without the drill-string valve",
                                      used_if=_CONN)
    tau_c_s: float = _as_in_control("tau_c_s")
    t_end_s: float = _as_in_control("t_end_s")
    seed: int = _as_in_control("seed")
    wellsim_cells: int = _as_in_control("wellsim_cells")

    def check(self):
        """Every run of the plan and of the sensitivity must be a valid closed-loop study."""
        for kw in [*plan(self).values(), *(kw for _, kw in sensitivity_plan(self).values())]:
            ControlConfig.from_params(**kw)


def plan(cfg):
    """The runs of a chapter: ``{run key: keyword arguments of run_control}``, in page order.

    Parameters
    ----------
    cfg : ControlChapter

    Returns
    -------
    dict
        ``measured`` and ``estimated`` (tracking: with their own step intervals);
        a connection adds ``estimated_gated`` and, with ``feedforward_compare``,
        each of the three again with ``feedforward=True`` under ``<key>_ff``.
    """
    base = dict(system=cfg.system, well=cfg.well, well_overrides=cfg.well_overrides, scenario=cfg.scenario,
                q_in_lpm=cfg.q_in_lpm,
                mud_rho_ref_kgm3=cfg.mud_rho_ref_kgm3, tau_c_s=cfg.tau_c_s, t_end_s=cfg.t_end_s, seed=cfg.seed,
                wellsim_cells=cfg.wellsim_cells)
    if cfg.scenario == "tracking":
        runs = {"measured": dict(feedback="measured", step_every_s=cfg.step_every_measured_s),
                "estimated": dict(feedback="estimated", step_every_s=cfg.step_every_estimated_s)}
    else:
        runs = {"measured": dict(feedback="measured"), "estimated": dict(feedback="estimated"),
                "estimated_gated": dict(feedback="estimated", bhp_min_flow_lpm=cfg.bhp_min_flow_lpm)}
        if cfg.feedforward_compare:
            runs.update({k + FF_SUFFIX: {**v, "feedforward": True} for k, v in list(runs.items())})
    return {k: {**base, **v} for k, v in runs.items()}


SENSITIVITY = PHYSICS_VARIANTS + (NO_DSV,)
"""The physics-sensitivity variants of the measured-BHP connection: key, label, well-file overrides."""


def sensitivity_plan(cfg):
    """``{key: (label, keyword arguments of run_control)}``: the measured-BHP run with each :data:`SENSITIVITY`
    variant's well-file fields on top of the chapter's ``well_overrides`` (empty unless ``physics_sensitivity``)."""
    if cfg.scenario != "connection" or not cfg.physics_sensitivity:
        return {}
    base = plan(cfg)["measured"]
    return {k: (label, {**base, "well_overrides": {**(cfg.well_overrides or {}), **over}})
            for k, label, over in SENSITIVITY}


def run_sensitivity(cfg, runner=None):
    """Run :func:`sensitivity_plan`: ``{key: (label, result)}``."""
    if runner is None:
        from mpdlib.studies.control import run_control as runner
    return {k: (label, runner(**kw)) for k, (label, kw) in sensitivity_plan(cfg).items()}


def sensitivity_rows(runs, sens, labels):
    """Table rows of the sensitivity: the chapter's measured-BHP run, then each variant.

    Columns: variant, largest deviation [bar], from the ramp-up on [bar], IAE [bar s].
    """
    def row(label, m):
        return [label, m["max_abs_dev_bar"], m["max_abs_dev_after_ramp_up_bar"], m["iae_bar_s"]]
    return ([row(f"{labels['measured']} (the run above)", runs["measured"].metrics)]
            + [row(label, r.metrics) for label, r in sens.values()])


def sensitivity_sentence(rows, threshold):
    """The sensitivity paragraph: the spread of the deviation from the ramp-up on over :func:`sensitivity_rows`,
    and whether the verdict against the thesis's ``threshold`` (bar) is the same in every variant."""
    devs = [r[2] for r in rows]
    same = len({d > threshold for d in devs}) == 1
    return (f"**Does the result hang on the gel model?** The measured-BHP connection again, with the well's "
            f"smoothing width, gel, laminar law and drill-string valve changed one at a time: the deviation from the "
            f"ramp-up on lies between {min(devs):.2f} and {max(devs):.2f} bar across the variants "
            f"({max(devs) - min(devs):.2f} bar apart), so the verdict on the thesis's {threshold:g} bar "
            + ("is the same in every variant." if same else "changes with the variant: it hangs on the gel model."))


SENSITIVITY_HEADERS = ["variant (measured BHP)", "largest deviation [bar]", "from the ramp-up on [bar]",
                       "IAE [bar·s]"]


def run_labels(cfg):
    """``{run key: display label}`` of the runs of :func:`plan` (e.g. ``"estimated BHP + feed-forward"``)."""
    names = {"measured": "measured BHP", "estimated": "estimated BHP",
             "estimated_gated": f"estimated BHP, none below {cfg.bhp_min_flow_lpm:g} l/min"}
    return {k: (names[k[:-len(FF_SUFFIX)]] + " + feed-forward" if k.endswith(FF_SUFFIX) else names[k])
            for k in plan(cfg)}


def run_plan(cfg, runner=None):
    """Run every study of :func:`plan`: ``{run key: ControlResult}``, in page order.

    Parameters
    ----------
    cfg : ControlChapter
    runner : callable, optional
        ``runner(**kwargs)`` returning a result with ``table``, ``metrics`` and
        ``params``; default :func:`mpdlib.studies.control.run_control`.
    """
    if runner is None:
        from mpdlib.studies.control import run_control as runner
    return {k: runner(**kw) for k, kw in plan(cfg).items()}


def chapter_document(chapter_id, cfg, runs, labels, extra=None):
    """The metrics file's content: parameters, and per-run metrics, parameters and labels by run key.

    Parameters
    ----------
    chapter_id : str
    cfg : ControlChapter
    runs : dict
        ``{run key: result}`` (:func:`run_plan`).
    labels : dict
        ``{run key: display label}`` (:func:`run_labels`); every run needs one.
    extra : dict, optional
        More entries of ``metrics`` (e.g. ``{"hold": ...}``).
    """
    missing = [k for k in runs if k not in labels]
    if missing:
        raise ValueError(f"labels: no display label for run(s) {missing}; allowed: a label for every run key "
                         f"{list(runs)}")
    metrics = {"runs": {k: r.metrics for k, r in runs.items()},
               "run_parameters": {k: r.params for k, r in runs.items()},
               "run_labels": {k: labels[k] for k in runs}}
    metrics.update(extra or {})
    doc = {"chapter": chapter_id, "parameters": cfg.asdict(), "metrics": metrics}
    wells = [r.well for r in runs.values() if getattr(r, "well", None) is not None]
    if wells:
        doc["well"] = wells[0]
    return doc


def write_outputs(out_dir, chapter_id, cfg, runs, labels, extra=None):
    """Write ``<chapter_id>.metrics.json`` (:func:`chapter_document`) and ``<chapter_id>.results.csv``.

    The CSV has the column ``run`` (the display label) and then the runs' table
    columns (those of the first run), every value with 8 significant digits.

    Returns
    -------
    (str, str)
        The paths of the JSON and the CSV file.
    """
    doc = chapter_document(chapter_id, cfg, runs, labels, extra)
    json_path = write_metrics(out_dir, chapter_id, doc["parameters"], doc["metrics"], well=doc.get("well"),
                              sort_keys=False)   # runs in RUN_KEYS order
    cols = list(next(iter(runs.values())).table)
    csv_path = os.path.join(out_dir, f"{chapter_id}.results.csv")
    with open(csv_path, "w", newline="") as fh:
        w = csv.writer(fh)
        w.writerow(["run"] + cols)
        for k, r in runs.items():
            for i in range(len(r.table["t_s"])):
                w.writerow([labels[k]] + [f"{r.table[c][i]:.8g}" for c in cols])
    return json_path, csv_path
