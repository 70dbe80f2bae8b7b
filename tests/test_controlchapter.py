"""The chapter-8 pages: schema and plan of runs (studies.controlchapter), KPIs and findings (analysis.controlkpis),
the summary page (analysis.controlsummary), the figures (report.controlplots) and the files they write."""

import csv
import json
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mpdlib.analysis import controlkpis as kp  # noqa: E402
from mpdlib.analysis import controlsummary as cs  # noqa: E402
from mpdlib.analysis.claims import CLAIMS  # noqa: E402
from mpdlib.report import controlplots  # noqa: E402
from mpdlib.studies.control import ControlConfig  # noqa: E402
from mpdlib.studies.controlchapter import (RUN_KEYS, ControlChapter, chapter_document, plan,  # noqa: E402
                                           run_labels, run_plan, write_outputs)
from mpdlib.studies.schema import parameters_cell  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
CONN = dict(system="ors", scenario="connection", feedforward_compare=True)


@dataclass
class Fake:
    """A stand-in for a ControlResult: table, metrics, params."""

    table: dict
    metrics: dict
    params: dict


def fake_metrics(i, connection=False):
    m = {k: float(10 * i + j + 1) for j, (k, _, _) in enumerate(kp.KPIS)}
    m["duration_s"] = 1000.0 + 10 * i          # longer than every time KPI: the times must add up to the run
    m["fraction_outside_2p5_bar"] = m["time_outside_2p5_bar_s"] / m["duration_s"]
    if connection:
        m["max_abs_dev_after_ramp_up_bar"] = 11.0 + i
        m["max_abs_dev_during_hold_bar"] = 1.0
    else:
        m["overshoot_pct"] = 5.0
    return m


def fake_run(kw, i):
    cfg = ControlConfig.from_params(**kw)
    t = np.arange(0.0, 5.0)
    table = {"t_s": t, "ref_bar": 1660.0 + 0 * t, "bhp_true_bar": 1660.0 + 0.1 * t, "bhp_est_bar": 1660.0 + 0.2 * t,
             "q_in_lpm": 500.0 + 0 * t, "q_out_lpm": 500.0 - t, "q_fill_lpm": 0 * t, "ctrl_saturated": 0 * t,
             "u_p_lpm": t, "u_i_lpm": -t, "u_ff_lpm": 0 * t}
    params = {**cfg.asdict(), "q_max_lpm": 2000.0}     # as run_control reports it: resolved from the well
    return Fake(table, fake_metrics(i, cfg.scenario == "connection"), params)


def fake_runs(cfg):
    return {k: fake_run(kw, i) for i, (k, kw) in enumerate(plan(cfg).items())}


# --------------------------------------------------------------------------- schema and plan
@pytest.mark.parametrize("schema, notebook", [(ControlChapter, "control.md"),
                                              (cs.ControlSummary, "control-summary.md")])
def test_the_notebooks_parameters_cell_is_the_schemas(schema, notebook):
    import jupytext
    nb = jupytext.read(REPO / "notebooks" / notebook)
    cell = next(c for c in nb.cells if "parameters" in c.metadata.get("tags", []))
    assert cell.source.splitlines()[0] == parameters_cell(schema).splitlines()[0]   # the cell names its schema
    ns = {}
    exec(cell.source, ns)
    assert schema.from_namespace(ns) == schema()


def test_the_chapter_keeps_its_parameters_names_and_defaults():
    assert ControlChapter.defaults() == dict(
        system="agr", well="thesis", well_overrides={}, scenario="tracking", step_every_s=1000.0,
        followable_low_bar=None, followable_end_bar=None, ref_rate_fraction=0.6, ref_dwell_s=300.0,
        q_in_lpm=1000.0, mud_rho_ref_kgm3=None, bhp_min_flow_lpm=400.0, feedforward_compare=False,
        plan_compare=False, conn_band_bar=2.5, band_sweep_bar=[1.0, 2.5, 5.0], robustness=False,
        physics_sensitivity=False, tau_c_s=300.0, t_end_s=None, seed=1, wellsim_cells=100)


def test_the_physics_sensitivity_reruns_the_measured_connection_with_well_overrides():
    from mpdlib.studies.controlchapter import SENSITIVITY, run_sensitivity, sensitivity_plan, sensitivity_rows
    assert sensitivity_plan(ControlChapter.from_params(**CONN)) == {}
    cfg = ControlChapter.from_params(**CONN, physics_sensitivity=True, well_overrides={"mud_n": 0.7})
    sp = sensitivity_plan(cfg)
    assert list(sp) == [k for k, _, _ in SENSITIVITY]
    base = plan(cfg)["measured"]
    for k, label, over in SENSITIVITY:
        lab, kw = sp[k]
        assert lab == label and kw["well_overrides"] == {"mud_n": 0.7, **over}
        # only the well differs, and the logged estimator is the thesis's (no fresh tuning for a changed well)
        assert {**kw, "well_overrides": base["well_overrides"]} == {**base, "tuning": "thesis"}
    with pytest.raises(ValueError, match="physics_sensitivity"):
        ControlChapter.from_params(system="ors", physics_sensitivity=True)    # tracking: refused
    fake = lambda **kw: type("R", (), {"metrics": {"max_abs_dev_bar": len(kw["well_overrides"]), "iae_bar_s": 1.0,
                                                   "max_abs_dev_after_ramp_up_bar": 2.0}})()
    sens = run_sensitivity(cfg, fake)
    rows = sensitivity_rows({"measured": fake(well_overrides={})}, sens, run_labels(cfg))
    assert rows[0][0].endswith("(the run above)") and rows[0][1] == 0 and [r[1] for r in rows[1:]] == [2, 2, 3, 2, 2]
    from mpdlib.studies.controlchapter import sensitivity_sentence
    assert sensitivity_sentence(rows, 1.0).endswith("is the same in every variant.")
    assert "between 2.00 and 2.00 bar" in sensitivity_sentence(rows, 1.0)
    rows[2][2] = 0.5
    assert sensitivity_sentence(rows, 1.0).endswith("changes with the variant: it hangs on the gel model.")


def test_a_tracking_chapter_runs_the_thesis_steps_and_one_followable_reference_for_both_feedbacks():
    cfg = ControlChapter.from_params(system="ors", step_every_s=500.0, followable_low_bar=1650.0)
    p = plan(cfg)
    assert list(p) == ["thesis_steps", "measured", "estimated"]
    assert (p["thesis_steps"]["feedback"], p["thesis_steps"]["step_every_s"]) == ("measured", 500.0)
    assert "reference" not in p["thesis_steps"] and "ref_low_bar" not in p["thesis_steps"]
    for k in ("measured", "estimated"):     # the same reference for both feedbacks
        assert (p[k]["feedback"], p[k]["reference"], p[k]["ref_low_bar"]) == (k, "followable", 1650.0)
        assert {**p[k], "feedback": "x"} == {**p["measured"], "feedback": "x"}
    assert run_labels(cfg) == {"thesis_steps": "thesis's steps every 500 s, measured BHP",
                               "measured": "followable reference, measured BHP",
                               "estimated": "followable reference, estimated BHP"}


def test_a_connection_chapter_adds_the_gated_run_and_the_feedforward_twins():
    cfg = ControlChapter.from_params(**CONN, bhp_min_flow_lpm=350.0)
    p = plan(cfg)
    assert tuple(p) == ("measured", "estimated", "estimated_gated", "measured_ff", "estimated_ff",
                        "estimated_gated_ff")
    assert p["estimated_gated"]["bhp_min_flow_lpm"] == 350.0 and "bhp_min_flow_lpm" not in p["estimated"]
    assert all(p[k]["feedforward"] for k in p if k.endswith("_ff"))
    assert not any("feedforward" in p[k] for k in p if not k.endswith("_ff"))
    for k in ("measured", "estimated", "estimated_gated"):
        assert {**p[k], "feedforward": True} == p[k + "_ff"]
    labels = run_labels(cfg)
    assert labels["estimated_gated"] == "thesis's PI, estimated BHP (none below 350 l/min)"
    assert labels["estimated_gated_ff"] == "thesis's PI, estimated BHP (none below 350 l/min) + feed-forward"
    assert list(plan(ControlChapter.from_params(system="ors", scenario="connection"))) == \
        ["measured", "estimated", "estimated_gated"]


def test_the_planned_runs_and_the_trip_feed_back_what_their_keys_say():
    cfg = ControlChapter.from_params(system="ors", scenario="connection", plan_compare=True, conn_band_bar=3.0)
    p = plan(cfg)
    assert tuple(p)[3:] == ("planned_measured", "planned_estimated_gated", "planned_estimated_gated_pi_to_zero",
                            "trip_measured", "trip_estimated_gated")
    assert set(p) <= set(RUN_KEYS)
    for k, kw in p.items():          # "estimated" in the key exactly when the run feeds back estimated BHP
        assert ("estimated" in k) == (kw["feedback"] == "estimated")
    assert all(p[k]["conn_plan"] and p[k]["conn_band_bar"] == 3.0 for k in p if k.startswith("planned"))
    assert p["planned_estimated_gated"]["pause_below_lpm"] == 400.0          # open loop below the mud-pulse cutoff
    assert p["planned_estimated_gated_pi_to_zero"]["pause_below_lpm"] == p["planned_measured"]["pause_below_lpm"]
    assert p["trip_measured"]["scenario"] == p["trip_estimated_gated"]["scenario"] == "trip"
    for kw in p.values():
        ControlConfig.from_params(**kw)


def test_every_run_of_the_plan_is_a_valid_study_with_the_chapters_common_parameters():
    cfg = ControlChapter.from_params(**CONN, seed=4, tau_c_s=200.0, t_end_s=900.0)
    for kw in plan(cfg).values():
        c = ControlConfig.from_params(**kw)
        assert (c.system, c.scenario, c.seed, c.tau_c_s, c.t_end_s) == ("ors", "connection", 4, 200.0, 900.0)


@pytest.mark.parametrize("kw, message", [
    (dict(scenario="connection", step_every_s=500.0),
     r"step_every_s = 500 is ignored with scenario = 'connection'"),
    (dict(scenario="connection", conn_band_bar=1.0), r"conn_band_bar = 1 is ignored with plan_compare = False"),
    (dict(feedforward_compare=True), r"feedforward_compare = True is ignored with scenario = 'tracking'"),
    (dict(scenario="connection", bhp_min_flow_lpm=0.0), r"bhp_min_flow_lpm = 0 l/min is out of range"),
    (dict(q_in_lpm=2500.0), r"q_in_lpm = 2500 .* exceed the pump limit; allowed range \[0, 2000\] l/min"),
    (dict(system="abc"), r"system = 'abc' is not allowed"),
    (dict(wellsim_cells=2), r"wellsim_cells = 2 is out of range"),
    (dict(t_end_s=300.5), r"t_end_s = 300.5 s must be a whole multiple of Ts_s"),
    (dict(step_every="x"), r"unknown control chapter parameter name\(s\) \['step_every'\]"),
])
def test_bad_chapter_parameters_are_refused_before_any_run(kw, message):
    with pytest.raises(ValueError, match=message):
        ControlChapter.from_params(**kw)


def test_run_plan_calls_the_runner_once_per_planned_run():
    cfg = ControlChapter.from_params(**CONN)
    calls = []
    runs = run_plan(cfg, runner=lambda **kw: calls.append(kw) or len(calls))
    assert calls == list(plan(cfg).values()) and list(runs) == list(plan(cfg)) and runs["estimated_gated_ff"] == 6


# --------------------------------------------------------------------------- the files
def test_the_metrics_file_keys_runs_by_identifier_and_the_csv_keeps_its_layout(tmp_path):
    cfg = ControlChapter.from_params(**CONN)
    runs, labels = fake_runs(cfg), run_labels(cfg)
    json_path, csv_path = write_outputs(str(tmp_path), "ch", cfg, runs, labels, {"hold": {"dh_m": 1.5}})
    doc = json.loads(Path(json_path).read_text())
    assert doc["chapter"] == "ch" and doc["parameters"] == cfg.asdict()
    m = doc["metrics"]
    assert list(m["runs"]) == list(m["run_parameters"]) == list(m["run_labels"]) == list(plan(cfg))
    assert m["run_labels"] == labels and m["runs"]["estimated"] == runs["estimated"].metrics
    assert m["run_parameters"]["estimated_gated"]["bhp_min_flow_lpm"] == 400.0 and m["hold"] == {"dh_m": 1.5}
    rows = list(csv.reader(Path(csv_path).open()))
    assert rows[0] == ["run"] + list(runs["measured"].table)
    assert len(rows) == 1 + 5 * len(plan(cfg))
    assert rows[1][0] == "thesis's PI, measured BHP"
    assert rows[-1][0] == "thesis's PI, estimated BHP (none below 400 l/min) + feed-forward"
    assert float(rows[2][3]) == pytest.approx(1660.1)   # bhp_true_bar at t = 1 s
    with pytest.raises(ValueError, match=r"no display label for run\(s\) \['estimated_gated_ff'\]"):
        chapter_document("ch", cfg, runs, {k: v for k, v in labels.items() if k != "estimated_gated_ff"})


def test_renaming_every_display_label_changes_no_control_claim():
    """The ledger's four control claims read what the chapters write by run key, whatever the labels say."""
    metrics = {}
    for cid, kw in (("control-tracking-agr", dict(system="agr", mud_rho_ref_kgm3=1840.0)),
                    ("control-connection-ors", CONN)):
        cfg = ControlChapter.from_params(**kw)
        runs = fake_runs(cfg)
        metrics[cid] = {lab: chapter_document(cid, cfg, runs, labels)["metrics"]
                        for lab, labels in (("as shown", run_labels(cfg)),
                                            ("renamed", {k: f"run no. {i}" for i, k in enumerate(runs)}))}
    control = [c for c in CLAIMS if set(c.chapters) <= set(metrics)]
    assert len(control) == 4
    for c in control:
        shown = c.evaluate({cid: m["as shown"] for cid, m in metrics.items()})
        renamed = c.evaluate({cid: m["renamed"] for cid, m in metrics.items()})
        assert shown == renamed and shown[1] in ("confirmed", "differs", "contradicted")


def test_a_short_real_chapter_writes_its_files(tmp_path):
    cfg = ControlChapter.from_params(system="ors", t_end_s=20.0, wellsim_cells=20)
    runs = run_plan(cfg)
    json_path, _ = write_outputs(str(tmp_path), "real", cfg, runs, run_labels(cfg))
    doc = json.loads(Path(json_path).read_text())
    assert doc["metrics"]["run_parameters"]["estimated"]["feedback"] == "estimated"
    assert set(doc["metrics"]["runs"]["measured"]) >= {k for k, _, _ in kp.KPIS}


# --------------------------------------------------------------------------- KPIs and findings
def test_the_kpi_table_has_one_row_per_run_and_the_ramp_up_column_for_a_connection():
    cfg = ControlChapter.from_params(**CONN)
    metrics, labels = {k: r.metrics for k, r in fake_runs(cfg).items()}, run_labels(cfg)
    headers, rows = kp.kpi_table(metrics, labels, "connection")
    assert headers[:5] == ["run", "duration [s]", "RMSE [bar]", "max abs(BHP − ref) [bar]",
                           "max abs(BHP − ref) from the ramp-up on [bar]"]
    assert len(headers) == 2 + len(kp.KPIS) and [r[0] for r in rows] == list(labels.values())
    assert rows[1][4] == metrics["estimated"]["max_abs_dev_after_ramp_up_bar"]
    tcfg = ControlChapter.from_params(system="ors")
    tm = {k: r.metrics for k, r in fake_runs(tcfg).items()}
    headers, rows = kp.kpi_table({"measured": tm["measured"]}, run_labels(tcfg), "tracking")
    assert len(headers) == 2 + len(kp.KPIS) and "overshoot [%]" in headers
    assert rows[0][1:] == [tm["measured"][k] for k, _ in kp.kpi_columns("tracking")]


def test_the_findings_follow_the_numbers():
    m = {"measured": dict(iae_bar_s=100.0, time_outside_5_bar_s=30.0, max_abs_dev_bar=9.0,
                          max_abs_dev_after_ramp_up_bar=10.0, est_max_bar=1.0),
         "estimated": dict(iae_bar_s=150.0, time_outside_5_bar_s=40.0, max_abs_dev_bar=8.0, est_max_bar=2.0),
         "estimated_gated": dict(iae_bar_s=120.0, max_abs_dev_bar=8.0, est_max_bar=3.0),
         "thesis_steps": dict(time_at_pump_limit_s=0.0, duration_s=900.0)}
    assert kp.saturation(m) == {"limit_s": 0.0, "fraction": 0.0, "duration_s": 900.0, "seen": False}
    assert kp.tracking(m)["iae_ratio"] == 1.5 and kp.tracking(m)["outside_5_estimated_s"] == 40.0
    assert kp.ramp_up(m) == {"max_dev_bar": 10.0, "above_thesis": False}     # "more than 10 bar"
    g = kp.gated(m)
    assert not g["smaller"] and (g["gated_iae_bar_s"], g["gated_est_max_bar"], g["est_max_bar"]) == (120.0, 3.0, 2.0)
    m["estimated_gated"]["max_abs_dev_bar"] = 7.9
    assert kp.gated(m)["smaller"]
    assert kp.feedforward(m) == []


def test_the_feedforward_comparison_pairs_each_run_with_its_twin():
    m = {"measured": dict(iae_bar_s=100.0, max_abs_dev_bar=9.0), "estimated": dict(iae_bar_s=80.0, max_abs_dev_bar=5.0),
         "measured_ff": dict(iae_bar_s=60.0, max_abs_dev_bar=7.0), "estimated_ff": dict(iae_bar_s=90.0,
                                                                                        max_abs_dev_bar=4.0),
         "lonely_ff": dict(iae_bar_s=1.0, max_abs_dev_bar=1.0)}
    assert kp.feedforward_pairs(m) == [("measured", "measured_ff"), ("estimated", "estimated_ff")]
    assert [c["better"] for c in kp.feedforward(m)] == [True, False]
    headers, rows = kp.feedforward_table(m, {"measured": "M", "estimated": "E"})
    assert headers[0] == "feedback" and rows == [["M", 100.0, 60.0, 9.0, 7.0], ["E", 80.0, 90.0, 5.0, 4.0]]


def test_the_hold_window_reads_the_change_over_the_stopped_main_pump():
    t = np.arange(0.0, 2000.0)
    table = {"t_s": t, "h_true_m": 0.01 * t, "pout_true_bar": 0.002 * t, "bhp_true_bar": -0.001 * t}
    p = {"conn_start_s": 500.0, "conn_ramp_s": 60.0, "conn_hold_s": 1000.0}
    h = kp.hold(table, p)
    assert (h["from_s"], h["to_s"]) == (660.0, 1560.0)
    assert h["dh_m"] == pytest.approx(0.01 * 899) and h["dbhp_bar"] == pytest.approx(-0.001 * 899)
    assert h["dpout_bar"] == pytest.approx(0.002 * 899)
    assert kp.hold(table, p, settle_s=0.0)["dh_m"] == pytest.approx(0.01 * 999)
    assert kp.hold({c: v[:300] for c, v in table.items()}, p) is None      # the run ends before the hold
    with pytest.raises(ValueError, match=r"settle_s = -1 s is out of range"):
        kp.hold(table, p, settle_s=-1.0)


# --------------------------------------------------------------------------- the summary page
def summary_docs(tmp_path, relabel=False):
    for cid, kw in (("control-tracking-agr", dict(system="agr")), ("control-tracking-ors", dict(system="ors")),
                    ("control-connection-ors", {**CONN, "plan_compare": True}),
                    ("control-connection-agr", dict(system="agr", scenario="connection", plan_compare=True))):
        cfg = ControlChapter.from_params(**kw)
        runs = fake_runs(cfg)
        labels = {k: f"x{j}" for j, k in enumerate(runs)} if relabel else run_labels(cfg)
        write_outputs(str(tmp_path), cid, cfg, runs, labels)
    return cs.load_chapters(str(tmp_path), cs.CONTROL_CHAPTERS)


def test_the_summary_reads_every_chapter_and_orders_its_claims(tmp_path):
    docs = summary_docs(tmp_path)
    headers, rows = cs.kpi_table(docs)
    assert headers[:5] == ["chapter", "run", "duration [s]", "RMSE [bar]", "max dev [bar]"]
    assert len(rows) == 3 + 3 + 11 + 8
    assert rows[0][:2] == ["{doc}`AGR tracking <control-tracking-agr>`", "thesis's steps every 1000 s, measured BHP"]
    claims = cs.claims(docs)
    texts = [c[0] for c in claims]
    assert texts[0].startswith("more than 10 bar") and texts[1].startswith("with BHP missing")   # ORS only
    assert texts[2].endswith("(AGR; 8.1, 8.2)") and texts[3] == "the pumps saturate (AGR tracking; 8, 9.1)"
    assert texts[4].startswith("beyond the thesis: followable reference") and texts[4].endswith("(AGR)")
    assert texts[5].endswith("(ORS; 8.1, 8.2)") and texts[6] == "the pumps saturate (ORS tracking; 8, 9.1)"
    assert [t[-5:] for t in texts[8:10]] == ["(ORS)", "(AGR)"] and texts[8].startswith("beyond the thesis: planned")
    assert texts[10:] == [f"beyond the thesis: friction feed-forward on the connection ({x})"
                          for x in ("thesis's PI, measured BHP", "thesis's PI, estimated BHP",
                                    "thesis's PI, estimated BHP (none below 400 l/min)")]
    assert all(len(c) == 3 and c[2] for c in claims)
    headers, rows = cs.approach_table(docs)
    assert [r[1] for r in rows] == ["thesis's PI", "thesis's PI + friction feed-forward", "planned connection",
                                    "thesis's PI", "planned connection"]


def test_the_summary_claims_do_not_depend_on_the_display_labels(tmp_path):
    a = cs.claims(summary_docs(tmp_path / "a"))
    b = cs.claims(summary_docs(tmp_path / "b", relabel=True))
    assert [c[1:] for c in a] == [c[1:] for c in b] and a[:6] == b[:6]


def test_the_summary_verdicts_follow_the_numbers(tmp_path):
    docs = summary_docs(tmp_path)
    runs = docs["control-tracking-agr"]["metrics"]["runs"]
    claim = "on estimated BHP tracking is slower but close to measured BHP (AGR; 8.1, 8.2)"
    runs["estimated"]["iae_bar_s"] = 2.4 * runs["measured"]["iae_bar_s"]       # slower ...
    runs["estimated"]["max_abs_dev_bar"] = runs["measured"]["max_abs_dev_bar"] + 0.4   # ... but close
    runs["thesis_steps"]["time_at_pump_limit_s"] = 0.0
    v = {c[0]: c[2] for c in cs.claims(docs)}
    assert v[claim] == "reproduced in our well" and v["the pumps saturate (AGR tracking; 8, 9.1)"] == \
        "not reproduced in our well"
    runs["estimated"]["max_abs_dev_bar"] = runs["measured"]["max_abs_dev_bar"] + 0.6   # not close
    assert {c[0]: c[2] for c in cs.claims(docs)}[claim] == "partly reproduced in our well"
    runs["estimated"]["max_abs_dev_bar"] = runs["measured"]["max_abs_dev_bar"]
    runs["estimated"]["iae_bar_s"] = 0.9 * runs["measured"]["iae_bar_s"]       # not slower
    assert {c[0]: c[2] for c in cs.claims(docs)}[claim] == "partly reproduced in our well"


def test_the_summary_refuses_unknown_or_repeated_chapters_and_names_a_missing_file(tmp_path):
    with pytest.raises(ValueError, match=r"chapters\[0\] = 'nominal-agr' is not allowed"):
        cs.ControlSummary.from_params(chapters=["nominal-agr"])
    with pytest.raises(ValueError, match=r"must list each chapter once"):
        cs.ControlSummary.from_params(chapters=["control-tracking-agr", "control-tracking-agr"])
    with pytest.raises(FileNotFoundError, match=r"run chapter 'control-tracking-agr' first"):
        cs.load_chapters(str(tmp_path), ["control-tracking-agr"])


def test_the_summary_writes_its_claims(tmp_path):
    cfg = cs.ControlSummary()
    path = cs.write_summary(str(tmp_path), "control-summary", cfg, [["a claim", "1 bar", "confirmed"]])
    doc = json.loads(Path(path).read_text())
    assert doc == {"chapter": "control-summary", "parameters": {"chapters": list(cs.CONTROL_CHAPTERS)},
                   "metrics": {"claims": [{"claim": "a claim", "number": "1 bar", "verdict": "confirmed"}]}}


# --------------------------------------------------------------------------- the figures
def test_the_figures_draw_one_titled_panel_per_run():
    cfg = ControlChapter.from_params(**CONN)
    runs, labels = fake_runs(cfg), run_labels(cfg)
    fig = controlplots.bhp_tracking(runs, labels)
    assert [ax.get_title() for ax in fig.axes] == list(labels.values())
    assert len(fig.axes[1].get_lines()) == 3 and len(fig.axes[0].get_lines()) == 2   # the estimate where used
    fig = controlplots.pump_flows(runs, labels)
    assert len(fig.axes) == len(runs) and len(fig.axes[0].get_lines()) == 3 + 2     # q_in, q_out, q_f; limits
    assert fig.axes[0].get_lines()[-1].get_ydata()[0] == 2000.0
    fig = controlplots.controller_terms(runs["estimated"])
    assert [len(ax.get_lines()) for ax in fig.axes] == [3, 1]
    plt.close("all")


def test_the_robustness_variants_change_one_thing_each_of_the_planned_estimated_run():
    from mpdlib.studies.controlchapter import ROBUSTNESS, robustness_plan, run_robustness
    assert robustness_plan(ControlChapter.from_params(system="ors", scenario="connection", plan_compare=True)) == {}
    cfg = ControlChapter.from_params(system="ors", scenario="connection", plan_compare=True, robustness=True,
                                     wellsim_cells=50)
    rp, base = robustness_plan(cfg), plan(cfg)["planned_estimated_gated"]
    assert list(rp) == [label for label, _ in ROBUSTNESS]
    for kw in rp.values():
        assert len({k for k in kw if kw[k] != base.get(k)}) == 1
    assert rp["twice the grid (wellsim_cells x 2)"]["wellsim_cells"] == 100
    fake = lambda **kw: type("R", (), {"metrics": {"max_abs_dev_bar": kw.get("plan_margin", 0.6) * 4}})()
    rows = run_robustness(cfg, {"planned_estimated_gated": fake()}, fake)
    assert rows[0]["variant"] == "the chapter's run"
    assert [r["within"] for r in rows] == [True, True, True, False, True, True, True, True, True]


def test_the_page_tables_keep_one_cell_per_column():
    """A "|" inside a header or value would split its cell: every table line has as many bars as the header."""
    from mpdlib.report import controlpage
    runs = {"planned_estimated_gated": Fake({}, {}, {"plan_margin": 0.6, "conn_hold_s": 1000.0})}
    sweep = [{"band_bar": 1.0, "infeasible": "no connection keeps"},
             {"band_bar": 2.5, "duration_min": 49.3, "lead_s": 0.0, "ramp_s": 980.0, "max_abs_dev_bar": 1.2,
              "within": True}]
    robust = [{"variant": "seed 2", "max_abs_dev_bar": 1.3, "within": True},
              {"variant": "plan's friction 20 % low", "max_abs_dev_bar": 2.9, "within": False}]
    for text in (controlpage.sweep_section(sweep, runs), controlpage.robustness_section(robust, 2.5)):
        lines = [ln for ln in text.splitlines() if ln.startswith("|")]
        assert len(lines) >= 4 and len({ln.count("|") for ln in lines}) == 1, lines
    assert "in 1 of 2 runs, at worst 2.90 bar" in controlpage.robustness_section(robust, 2.5)
