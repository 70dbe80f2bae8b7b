"""The control summary page (``notebooks/control-summary.md``): every control chapter's KPIs and the thesis's claims.

The page reads the metrics files the control chapters wrote
(:func:`mpdlib.studies.controlchapter.write_outputs`): per chapter its
``parameters`` (``system``, ``scenario``) and ``metrics.runs`` /
``metrics.run_labels``, keyed by the stable run identifiers. A chapter's role
(tracking or connection) is read from its ``scenario``, not from its id, and a
run is found by its key, never by its display label.
"""

import os
from dataclasses import dataclass

from mpdlib.analysis import controlkpis as kp
from mpdlib.report.metricsjson import read_metrics, write_metrics
from mpdlib.studies.schema import Schema, param

CONTROL_CHAPTERS = ("control-tracking-agr", "control-tracking-ors", "control-connection-ors")
"""The control chapters of the book (``notebooks/studies.yml``)."""

CLOSE_IAE_RATIO = (0.8, 1.5)
"""Range of the IAE ratio estimated / measured BHP in which tracking counts as close to measured BHP."""


@dataclass(frozen=True)
class ControlSummary(Schema):
    """Parameters of the control summary page."""

    KIND = "control summary"

    chapters: list = param(list(CONTROL_CHAPTERS), "the control chapters whose metrics files are read from out_dir",
                           choices=CONTROL_CHAPTERS, kind="names")

    def check(self):
        """At least one chapter, none twice."""
        if not self.chapters or len(set(self.chapters)) != len(self.chapters):
            raise ValueError(f"chapters = {self.chapters!r} must list each chapter once, at least one; allowed: "
                             f"any of {list(CONTROL_CHAPTERS)}")


def load_chapters(out_dir, chapters):
    """``{chapter: metrics document}`` read from ``<out_dir>/<chapter>.metrics.json``, in the given order.

    Raises
    ------
    FileNotFoundError
        Naming the missing file and the chapter to run first.
    """
    docs = {}
    for c in chapters:
        path = os.path.join(out_dir, f"{c}.metrics.json")
        if not os.path.isfile(path):
            raise FileNotFoundError(f"{path} is missing: run chapter {c!r} first (make book orders it before this one)")
        docs[c] = read_metrics(path)
    return docs


def _runs(doc):
    return doc["metrics"]["runs"]


def _labels(doc):
    """The chapter's display labels; a run without one is shown by its key."""
    labels = doc["metrics"].get("run_labels", {})
    return {k: labels.get(k, k) for k in _runs(doc)}


def _of(docs, scenario):
    return {c: d for c, d in docs.items() if d["parameters"]["scenario"] == scenario}


def kpi_table(docs):
    """Headers and rows of the summary's KPI table: one row per chapter and run (a KPI a run lacks is None)."""
    cols = kp.kpi_columns("tracking", summary=True)
    rows = [[f"{{doc}}`{c}`", _labels(d)[k]] + [m.get(key) for key, _ in cols]
            for c, d in docs.items() for k, m in _runs(d).items()]
    return ["chapter", "run"] + [h for _, h in cols], rows


def claims(docs):
    """The thesis's control claims with our numbers: ``[[claim, our number, verdict], ...]``.

    Per connection chapter: the deviation after the ramp-up (8.2) and the gated
    run (8.2); per tracking chapter: estimated against measured BHP (8.1, 8.2) and
    the pump saturation; then, beyond the thesis, each connection run against its
    feed-forward twin.
    """
    rows = []
    conn, track = _of(docs, "connection"), _of(docs, "tracking")
    for d in conn.values():
        r, g = kp.ramp_up(_runs(d)), kp.gated(_runs(d))
        rows.append([f"more than {kp.THESIS_RAMP_UP_BAR:g} bar of deviation when the main pump ramps back up (8.2)",
                     f"{r['max_dev_bar']:.2f} bar on measured BHP", "confirmed" if r["above_thesis"] else "differs"])
        rows.append(["with BHP missing at low flow the true deviation is smaller, though the estimate is off (8.2)",
                     f"max dev {g['gated_max_dev_bar']:.2f} vs {g['max_dev_bar']:.2f} bar; estimate max error "
                     f"{g['gated_est_max_bar']:.2f} vs {g['est_max_bar']:.2f} bar",
                     "confirmed" if g["smaller"] else "contradicted"])
    lo, hi = CLOSE_IAE_RATIO
    for d in track.values():
        system = d["parameters"]["system"].upper()
        t, s = kp.tracking(_runs(d)), kp.saturation(_runs(d))
        rows.append([f"on estimated BHP tracking is slower but close to measured BHP ({system})",
                     f"IAE ratio estimated / measured = {t['iae_ratio']:.2f}; outside ±5 bar "
                     f"{t['outside_5_estimated_s']:.0f} vs {t['outside_5_measured_s']:.0f} s",
                     "confirmed" if lo <= t["iae_ratio"] <= hi else "differs"])
        rows.append([f"the pumps saturate ({system} tracking)",
                     f"{s['measured_s']:.0f} s at a limit (measured), {s['estimated_s']:.0f} s (estimated)",
                     "confirmed" if s["seen"] else "not seen"])
    for d in conn.values():
        labels = _labels(d)
        for c in kp.feedforward(_runs(d)):
            rows.append([f"beyond the thesis: friction feed-forward on the connection ({labels[c['key']]})",
                         f"IAE {c['iae_bar_s']:.0f} → {c['iae_ff_bar_s']:.0f} bar·s, max dev "
                         f"{c['max_dev_bar']:.2f} → {c['max_dev_ff_bar']:.2f} bar",
                         "better" if c["better"] else "worse"])
    return rows


def write_summary(out_dir, chapter_id, cfg, claim_rows):
    """Write ``<out_dir>/<chapter_id>.metrics.json``: the parameters and the claims (claim, number, verdict).

    Returns
    -------
    str
        The path written.
    """
    return write_metrics(out_dir, chapter_id, cfg.asdict(),
                         {"claims": [dict(zip(("claim", "number", "verdict"), c)) for c in claim_rows]},
                         sort_keys=False)
