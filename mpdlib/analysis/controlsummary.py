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
from mpdlib.analysis.claims import verdict_word
from mpdlib.report.metricsjson import read_metrics, write_metrics
from mpdlib.studies.schema import Schema, param

CONTROL_CHAPTERS = ("control-tracking-agr", "control-tracking-ors", "control-connection-ors", "control-connection-agr")
"""The control chapters of the book (``notebooks/studies.yml``)."""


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
    MetricsFileError
        Naming a file that cannot be read (cut short, or not a metrics file);
        see :func:`~mpdlib.report.metricsjson.read_metrics`.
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


def _link(chapter, doc):
    """A short link to a chapter: its system and scenario (``ORS connection``), not its full title."""
    p = doc["parameters"]
    return f"{{doc}}`{p['system'].upper()} {p['scenario']} <{chapter}>`"


def _of(docs, scenario):
    return {c: d for c, d in docs.items() if d["parameters"]["scenario"] == scenario}


def kpi_table(docs):
    """Headers and rows of the summary's KPI table: one row per chapter and run (a KPI a run lacks is None)."""
    cols = kp.kpi_columns("tracking", summary=True)
    rows = [[_link(c, d), _labels(d)[k]] + [m.get(key) for key, _ in cols]
            for c, d in docs.items() for k, m in _runs(d).items()]
    return ["chapter", "run"] + [h for _, h in cols], rows


def approach_table(docs):
    """Headers and rows comparing the thesis's PI, PI + feed-forward and the planned connection, per connection
    chapter (:func:`mpdlib.analysis.controlkpis.approach_rows`)."""
    rows = [[_link(c, d)] + r for c, d in _of(docs, "connection").items() for r in kp.approach_rows(_runs(d))]
    return ["chapter", "approach", "max dev, measured [bar]", "max dev, estimated gated [bar]",
            "outside ±2.5 bar, measured [s]", "outside ±2.5 bar, estimated gated [s]"], rows


def summary_lead(docs):
    """The page's first paragraph: the planned connection and the followable tracking against their targets."""
    parts = []
    for c, d in _of(docs, "connection").items():
        r = _runs(d)
        if "planned_estimated_gated" in r:
            band, v = d["parameters"]["conn_band_bar"], r["planned_estimated_gated"]["max_abs_dev_bar"]
            th = r["measured"]["max_abs_dev_bar"]
            parts.append(f"{d['parameters']['system'].upper()} connection: {th:.2f} bar with the thesis's PI on "
                         f"measured BHP, {v:.2f} bar planned on gated estimated BHP "
                         f"({'within' if v <= band else 'outside'} ±{band:g} bar)")
    for c, d in _of(docs, "tracking").items():
        e = _runs(d)["estimated"]
        parts.append(f"{d['parameters']['system'].upper()} tracking on a followable reference, estimated BHP: "
                     f"{100 * e['fraction_outside_2p5_bar']:.1f} % of the run outside ±2.5 bar")
    return ("**On our own high-fidelity well:** " + "; ".join(parts) + ".") if parts else ""


def claims(docs):
    """The thesis's control claims with our numbers: ``[[claim, our number, verdict], ...]``.

    Per ORS connection chapter (the thesis ran its connection in ORS only): the
    deviation after the ramp-up (8.2) and the gated run (8.2); per tracking
    chapter: estimated against measured BHP on the followable reference (8.1, 8.2)
    and the pump saturation on the thesis's steps; then, beyond the thesis, the
    followable tracking against its 15 % target, the planned connection against
    its band, and each connection run against its feed-forward twin.
    """
    rows = []
    conn, track = _of(docs, "connection"), _of(docs, "tracking")
    for d in (d for d in conn.values() if d["parameters"]["system"] == "ors"):
        r, g = kp.ramp_up(_runs(d)), kp.gated(_runs(d))
        rows.append([f"more than {kp.THESIS_RAMP_UP_BAR:g} bar of deviation when the main pump ramps back up (8.2)",
                     f"{r['max_dev_bar']:.2f} bar on measured BHP", verdict_word("well", "confirmed" if r["above_thesis"] else "differs")])
        rows.append(["with BHP missing at low flow the true deviation is smaller, though the estimate is off (8.2)",
                     f"max dev {g['gated_max_dev_bar']:.2f} vs {g['max_dev_bar']:.2f} bar; estimate max error "
                     f"{g['gated_est_max_bar']:.2f} vs {g['est_max_bar']:.2f} bar",
                     verdict_word("well", "confirmed" if g["smaller"] else "contradicted")])
    for d in track.values():
        system = d["parameters"]["system"].upper()
        t, s = kp.tracking(_runs(d)), kp.saturation(_runs(d))
        rows.append([f"on estimated BHP tracking is slower but close to measured BHP ({system}; 8.1, 8.2)",
                     f"followable reference: max dev {t['max_dev_estimated']:.2f} vs {t['max_dev_measured']:.2f} bar, "
                     f"IAE ratio estimated / measured {t['iae_ratio']:.2f}",
                     verdict_word("well", "confirmed" if t["slower_but_close"] else "differs")])
        rows.append([f"the pumps saturate ({system} tracking; 8, 9.1)",
                     f"thesis's steps, measured BHP: at a pump limit {100 * s['fraction']:.0f} % of the run "
                     f"({s['limit_s']:.0f} s)",
                     verdict_word("well", "confirmed" if s["seen"] else "contradicted")])
        e_s, e_f = kp.share(_runs(d)["estimated"], "time_outside_2p5_bar_s")
        rows.append([f"beyond the thesis: followable reference on estimated BHP outside ±2.5 bar at most "
                     f"{100 * kp.TRACKING_OUTSIDE_MAX:.0f} % of the run ({system})",
                     f"{100 * e_f:.1f} % of the run ({e_s:.0f} s)",
                     "met" if e_f <= kp.TRACKING_OUTSIDE_MAX else "missed"])
    for d in conn.values():
        r = _runs(d)
        if "planned_estimated_gated" in r:
            band = d["parameters"]["conn_band_bar"]
            v = r["planned_estimated_gated"]["max_abs_dev_bar"]
            rows.append([f"beyond the thesis: planned connection within ±{band:g} bar on gated estimated BHP "
                         f"({d['parameters']['system'].upper()})", f"max dev {v:.2f} bar",
                         "met" if v <= band else "missed"])
    for d in conn.values():
        labels = _labels(d)
        for c in kp.feedforward(_runs(d)):
            rows.append([f"beyond the thesis: friction feed-forward on the connection ({labels[c['key']]})",
                         f"IAE {c['iae_bar_s']:.0f} → {c['iae_ff_bar_s']:.0f} bar·s, max dev "
                         f"{c['max_dev_bar']:.2f} → {c['max_dev_ff_bar']:.2f} bar",
                         "better" if c["better"] else "worse"])
    return rows


def write_summary(out_dir, chapter_id, cfg, claim_rows, summary=None):
    """Write ``<out_dir>/<chapter_id>.metrics.json``: the parameters, the claims (claim, number, verdict) and the
    page's summary-box items (``summary``, :mod:`mpdlib.report.summary`).

    Returns
    -------
    str
        The path written.
    """
    return write_metrics(out_dir, chapter_id, cfg.asdict(),
                         {"claims": [dict(zip(("claim", "number", "verdict"), c)) for c in claim_rows],
                          **({"summary": summary} if summary is not None else {})},
                         sort_keys=False)
