"""The chapter-8 pages (``notebooks/control.md``): their parameters, the plan of runs, and the files they write.

A control chapter runs a few closed-loop studies (:func:`mpdlib.studies.control.run_control`)
that differ in the BHP the controller acts on and in the reference or plan:

* tracking (thesis 8.1, 8.2): the thesis's staircase on measured BHP
  (``thesis_steps``, kept to show why it saturates), and a reference the pumps
  can follow (:class:`~mpdlib.control.reference.RampedReference`) on measured and
  on estimated BHP, the same reference for both;
* connection (thesis 8.2): the thesis's PI on measured BHP, on estimated BHP, and
  on estimated BHP with no mud-pulse BHP below ``bhp_min_flow_lpm`` (gated); with
  ``feedforward_compare`` each of them again with the friction feed-forward; with
  ``plan_compare`` the planned connection (:mod:`mpdlib.control.connection`) on
  measured and on gated estimated BHP, and a main-pump trip; with
  ``physics_sensitivity`` the measured-BHP run again with other gel, smoothing and
  laminar-law settings of the well (:func:`sensitivity_plan`).

:class:`ControlChapter` is the page's schema (its ``parameters`` cell is generated
from it). Runs are keyed by stable identifiers (:data:`RUN_KEYS`; every run that feeds
back estimated BHP has ``estimated`` in its key); the display labels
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
from mpdlib.report.metricsjson import atomic_open, write_metrics
from mpdlib.studies.control import ControlConfig
from mpdlib.studies.schema import Schema, field_of, param
from mpdlib.wells.variants import NO_DSV, PHYSICS_VARIANTS

_TRACK, _CONN = {"scenario": ("tracking",)}, {"scenario": ("connection",)}

BASE_KEYS = ("measured", "estimated", "estimated_gated")
"""The thesis's PI on a connection: BHP measured, estimated, estimated with gated mud pulse."""

PLAN_KEYS = ("planned_measured", "planned_estimated_gated", "planned_estimated_gated_pi_to_zero",
             "trip_measured", "trip_estimated_gated")
"""The planned connection on measured and on gated estimated BHP (feedback paused below the gate, and with the
PI on the estimate down to zero flow), and the main-pump trip."""

TRACK_KEYS = ("thesis_steps", "measured", "estimated")
"""Tracking: the thesis's staircase (measured BHP), and the followable reference on measured and estimated BHP."""

RUN_KEYS = tuple(dict.fromkeys(TRACK_KEYS + BASE_KEYS + tuple(k + FF_SUFFIX for k in BASE_KEYS) + PLAN_KEYS))
"""Every run identifier a control chapter may write, in page order."""

GEL_PAUSE_LPM = 1.0
"""The planned runs pause the feedback while the main pump stands (below this flow, l/min): the gel holds BHP."""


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
    step_every_s: float = param(1000.0, "set-point step interval of the thesis's staircase (run thesis_steps)", "s",
                                lo=0.0, lo_open=True, used_if=_TRACK)
    followable_low_bar: float = param(None, "followable reference: lowest set point (None: the thesis's)", "bar",
                                      lo=1.0, kind="float", used_if=_TRACK)
    followable_end_bar: float = param(None, "followable reference: last set point (None: the thesis's)", "bar",
                                      lo=1.0, kind="float", used_if=_TRACK)
    ref_rate_fraction: float = param(0.6, "followable reference: ramp rate as a fraction of the slew rate", lo=0.0,
                                     hi=1.0, lo_open=True, used_if=_TRACK)
    ref_dwell_s: float = param(300.0, "followable reference: hold at each set point", "s", lo=0.0, used_if=_TRACK)
    q_in_lpm: float = _as_in_control("q_in_lpm")
    mud_rho_ref_kgm3: float = _as_in_control("mud_rho_ref_kgm3")
    bhp_min_flow_lpm: float = param(400.0, "gated connection run: no mud-pulse BHP below this main-pump flow",
                                    "l/min", lo=0.0, lo_open=True, used_if=_CONN)
    feedforward_compare: bool = param(False, "also run the connection with the friction feed-forward",
                                      used_if=_CONN)
    plan_compare: bool = param(False, "also run the planned connection (measured and gated estimated BHP) and a "
                               "main-pump trip", used_if=_CONN)
    conn_band_bar: float = param(2.5, "the band the planned connection must keep |BHP - ref| within", "bar",
                                 lo=0.0, lo_open=True, hi=50.0, used_if={"plan_compare": (True,)})
    band_sweep_bar: list = param([1.0, 2.5, 5.0], "bands of the connection-time sweep (planned, gated estimated BHP)",
                                 "bar", lo=0.0, lo_open=True, kind="floats", used_if={"plan_compare": (True,)})
    robustness: bool = param(False, "also fly the planned connection on gated estimated BHP with other seeds, no "
                             "plan margin, a finer grid and a wrong friction curve in the plan (robustness_plan)",
                             used_if={"plan_compare": (True,)})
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
        follow = dict(reference="followable", ref_rate_fraction=cfg.ref_rate_fraction, ref_dwell_s=cfg.ref_dwell_s)
        if cfg.followable_low_bar is not None:
            follow["ref_low_bar"] = cfg.followable_low_bar
        if cfg.followable_end_bar is not None:
            follow["ref_end_bar"] = cfg.followable_end_bar
        runs = {"thesis_steps": dict(feedback="measured", step_every_s=cfg.step_every_s),
                "measured": dict(feedback="measured", **follow), "estimated": dict(feedback="estimated", **follow)}
    else:
        gated = dict(feedback="estimated", bhp_min_flow_lpm=cfg.bhp_min_flow_lpm)
        runs = {"measured": dict(feedback="measured"), "estimated": dict(feedback="estimated"),
                "estimated_gated": gated}
        if cfg.feedforward_compare:
            runs.update({k + FF_SUFFIX: {**v, "feedforward": True} for k, v in list(runs.items())})
        if cfg.plan_compare:
            planned = dict(conn_plan=True, conn_band_bar=cfg.conn_band_bar)
            runs.update({
                "planned_measured": dict(feedback="measured", pause_below_lpm=GEL_PAUSE_LPM, **planned),
                "planned_estimated_gated": dict(gated, pause_below_lpm=cfg.bhp_min_flow_lpm, **planned),
                "planned_estimated_gated_pi_to_zero": dict(gated, pause_below_lpm=GEL_PAUSE_LPM, **planned),
                "trip_measured": dict(feedback="measured", scenario="trip", pause_below_lpm=GEL_PAUSE_LPM),
                "trip_estimated_gated": dict(gated, scenario="trip", pause_below_lpm=cfg.bhp_min_flow_lpm)})
    return {k: {**base, **v} for k, v in runs.items()}


SENSITIVITY = PHYSICS_VARIANTS + (NO_DSV,)
"""The physics-sensitivity variants of the measured-BHP connection: key, label, well-file overrides."""


def sensitivity_plan(cfg):
    """``{key: (label, keyword arguments of run_control)}``: the measured-BHP run with each :data:`SENSITIVITY`
    variant's well-file fields on top of the chapter's ``well_overrides`` (empty unless ``physics_sensitivity``)."""
    if cfg.scenario != "connection" or not cfg.physics_sensitivity:
        return {}
    # the controller reads measured BHP, so the estimator is only logged: the thesis's filter, which a changed
    # well does not send to a fresh identification of the tuning (mpdlib.studies.tuning)
    base = {**plan(cfg)["measured"], "tuning": "thesis"}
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


def band_sweep(cfg, runs=None, runner=None):
    """The planned connection on gated estimated BHP at each band of ``band_sweep_bar``, flown in closed loop.

    ``runs`` (:func:`run_plan`'s) supplies the chapter's own band (its ``planned_estimated_gated`` run), which is
    not run again.

    Returns
    -------
    list of dict
        Per band: ``band_bar``, and either ``duration_min``, ``lead_s``, ``ramp_s`` (the plan) and
        ``max_abs_dev_bar`` (the flown run), or ``infeasible`` (the planner's message).
    """
    if cfg.scenario != "connection" or not cfg.plan_compare:
        return []
    if runner is None:
        from mpdlib.studies.control import run_control as runner
    base = plan(cfg)["planned_estimated_gated"]
    rows = []
    for band in cfg.band_sweep_bar:
        try:
            if runs is not None and float(band) == cfg.conn_band_bar:
                r = runs["planned_estimated_gated"]
            else:
                r = runner(**{**base, "conn_band_bar": float(band)})
        except ValueError as exc:
            if "no connection keeps" not in str(exc):
                raise
            rows.append({"band_bar": float(band), "infeasible": str(exc)})
            continue
        p, m = r.params, r.metrics
        rows.append({"band_bar": float(band), "duration_min": p["plan_duration_s"] / 60.0, "lead_s": p["plan_lead_s"],
                     "ramp_s": p["plan_ramp_s"], "max_abs_dev_bar": m["max_abs_dev_bar"],
                     "within": m["max_abs_dev_bar"] <= float(band)})
    return rows


ROBUSTNESS = (("seed 2", {"seed": 2}), ("seed 3", {"seed": 3}),
              ("no plan margin (plan_margin = 1)", {"plan_margin": 1.0}),
              ("twice the grid (wellsim_cells x 2)", None),
              ("plan's friction 10 % low", {"plan_friction_scale": 0.9}),
              ("plan's friction 10 % high", {"plan_friction_scale": 1.1}),
              ("plan's friction 20 % low", {"plan_friction_scale": 0.8}),
              ("plan's friction 20 % high", {"plan_friction_scale": 1.2}))
"""The robustness variants of the planned connection on gated estimated BHP: label, changed parameters (None:
the doubled grid, which depends on the chapter's)."""


def robustness_plan(cfg):
    """``{label: keyword arguments of run_control}``: the planned gated estimated-BHP run with each
    :data:`ROBUSTNESS` change (empty unless ``robustness``)."""
    if cfg.scenario != "connection" or not cfg.plan_compare or not cfg.robustness:
        return {}
    base = plan(cfg)["planned_estimated_gated"]
    return {label: {**base, **(over if over is not None else {"wellsim_cells": 2 * cfg.wellsim_cells})}
            for label, over in ROBUSTNESS}


def run_robustness(cfg, runs, runner=None):
    """Run :func:`robustness_plan`: ``[{variant, max_abs_dev_bar, within}, ...]``, the chapter's own run first."""
    if runner is None:
        from mpdlib.studies.control import run_control as runner
    plans = robustness_plan(cfg)
    if not plans:
        return []
    rows = [("the chapter's run", runs["planned_estimated_gated"])]
    rows += [(label, runner(**kw)) for label, kw in plans.items()]
    return [{"variant": label, "max_abs_dev_bar": r.metrics["max_abs_dev_bar"],
             "within": r.metrics["max_abs_dev_bar"] <= cfg.conn_band_bar} for label, r in rows]


def trip_bound(cfg):
    """What the physics allows in a trip: the least ``max |BHP - ref|`` of any pump plan with no warning (bar).

    The planner's model (:func:`mpdlib.control.connection.smallest_band`) with the main pump stopping within one
    plan step, no lead, held ``conn_hold_s`` and restarted over ``conn_ramp_s``. None unless the chapter has
    ``plan_compare``.
    """
    if cfg.scenario != "connection" or not cfg.plan_compare:
        return None
    from mpdlib import units
    from mpdlib.control.connection import smallest_band
    from mpdlib.studies.control import ControlConfig, connection_problem, gain_of
    c = ControlConfig.from_params(**plan(cfg)["trip_measured"])
    problem = connection_problem(c, gain_of(c), band_bar=1.0)
    band, _ = smallest_band(problem, 0.0, problem.dt, ramp_up=c.conn_ramp_s)
    return units.pa_to_bar(band)


def run_labels(cfg):
    """``{run key: display label}`` of the runs of :func:`plan` (e.g. ``"estimated BHP + feed-forward"``)."""
    gate = f"none below {cfg.bhp_min_flow_lpm:g} l/min"
    if cfg.scenario == "tracking":
        names = {"thesis_steps": f"thesis's steps every {cfg.step_every_s:g} s, measured BHP",
                 "measured": "followable reference, measured BHP", "estimated": "followable reference, estimated BHP"}
    else:
        names = {"measured": "thesis's PI, measured BHP", "estimated": "thesis's PI, estimated BHP",
                 "estimated_gated": f"thesis's PI, estimated BHP ({gate})",
                 "planned_measured": f"planned ±{cfg.conn_band_bar:g} bar, measured BHP",
                 "planned_estimated_gated": f"planned ±{cfg.conn_band_bar:g} bar, estimated BHP ({gate}; "
                                            f"open loop below it)",
                 "planned_estimated_gated_pi_to_zero": f"planned ±{cfg.conn_band_bar:g} bar, estimated BHP ({gate}; "
                                                       f"PI down to zero flow)",
                 "trip_measured": "main-pump trip, measured BHP",
                 "trip_estimated_gated": f"main-pump trip, estimated BHP ({gate})"}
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
    with atomic_open(csv_path, newline="") as fh:    # all or nothing: a failure mid-way keeps the previous file
        w = csv.writer(fh)
        w.writerow(["run"] + cols)
        for k, r in runs.items():
            for i in range(len(r.table["t_s"])):
                w.writerow([labels[k]] + [f"{r.table[c][i]:.8g}" for c in cols])
    return json_path, csv_path
