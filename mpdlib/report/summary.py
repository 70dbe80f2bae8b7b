"""The summary box that opens every chapter: what the thesis says, what we find, the verdict.

A chapter builds its items (:func:`item`, or the ledger rows of its own claims,
:func:`mpdlib.analysis.claims.evaluate_page`), shows :func:`summary_box` as its
first output, and writes the same items into its metrics file under ``summary``,
from where the index page's results table reads them (``book/_ext/results_table.py``).
"""

import html

SUMMARY_CLASS = "chapter-summary"
"""The HTML class of the box; ``make check-html`` requires it first on every chapter page."""


def item(thesis, finding, verdict, setup, why="", section=""):
    """One summary item, in the shape of a ledger row (:func:`mpdlib.analysis.claims.evaluate`).

    ``thesis`` what the thesis says (or, beyond the thesis, what is asked), ``section`` its section,
    ``finding`` our number, ``setup`` what it rests on (the design model, our high-fidelity well, an analytic
    bound), ``verdict`` one word or phrase, ``why`` one sentence.
    """
    for name, v in (("thesis", thesis), ("finding", finding), ("verdict", verdict), ("setup", setup)):
        if not isinstance(v, str) or not v.strip():
            raise ValueError(f"summary item: {name}={v!r} must be a non-empty string")
    return {"section": section, "claim": thesis, "number": finding, "verdict": verdict, "setup": setup, "why": why}


def _esc(text):
    return html.escape(str(text))


def summary_box(items, title="In short"):
    """The chapter's summary box (HTML): per item three lines, thesis / we find / verdict.

    ``items`` are :func:`item` dicts or ledger rows; an empty list is refused (every chapter has a verdict).
    """
    if not items:
        raise ValueError("summary_box: items is empty; every chapter page leads with at least one verdict")
    parts = []
    for r in items:
        where = f"Thesis ({_esc(r['section'])})" if r.get("section") else "Question"
        parts.append(
            f"<p><strong>{where}:</strong> {_esc(r['claim'])}</p>"
            f"<p><strong>We find</strong> (on {_esc(r['setup'])}): {_esc(r['number'])}</p>"
            f"<p><strong>Verdict: {_esc(r['verdict'])}.</strong> {_esc(r.get('why', ''))}</p>")
    body = '<hr class="summary-rule">'.join(parts)
    return (f'<div class="admonition {SUMMARY_CLASS}"><p class="admonition-title">{_esc(title)}</p>'
            f"{body}</div>")


GLUE_KEY = "chapter_summary"
"""The glue key of a summary box computed at the end of a chapter and pasted under its title."""

PASTE = f"```{{glue}} {GLUE_KEY}\n```"
"""The Markdown cell that pastes it (``add_provenance`` in tools/run_chapter.py puts the provenance after it)."""


def glue_summary(items):
    """Glue the summary box under :data:`GLUE_KEY`, for a chapter whose numbers exist only at its end."""
    from IPython.display import HTML
    from myst_nb import glue
    glue(GLUE_KEY, HTML(summary_box(items)), display=False)
