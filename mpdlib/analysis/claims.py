"""The claims ledger: every claim of the thesis against our measured number.

Each :class:`Claim` names the thesis section, says the claim in one line, and
has a function that reads the chapters' metrics files (``<id>.metrics.json``,
as written by the chapters) and returns our number, a verdict and one sentence
of why. Nothing here is typed in: a claim whose input is missing raises
:class:`MissingInput`, so the ledger can never show a stale or invented number.

Each claim rests on one set-up (:data:`SETUPS`): the thesis's own design model
(a faithful re-run), our high-fidelity well (our stand-in for WeMod, whose yield
stress, geotherm and smoothing are our own choices), or an analytic result (the
Cramér–Rao bound). An evaluator returns an outcome, ``confirmed`` (our number says
the same), ``differs`` (same direction, clearly different size or condition) or
``contradicted`` (our number says the opposite), and :func:`verdict_word` words it
for its set-up: "contradicted" only where the evidence is direct (the design model
or a bound); against our well the words are "reproduced in our well", "partly
reproduced in our well" and "not reproduced in our well".

A claim is judged on the pages it names (``pages``, by default its first chapter):
:func:`evaluate_page` evaluates a page's claims with that chapter's own fresh
metrics, for the page's summary box, and :func:`evaluate` all of them for the ledger.
"""

import math
import os
from dataclasses import dataclass, field

from mpdlib.studies.schema import Schema, param

LOW_FLOW_LARGE = 2.0
"""A low-flow BHP error this many times the high-flow error is "large" (thesis 7.2.1); within 25 % of it the
verdict is partial (``differs`` here, "partly confirmed" on the chapter pages)."""


class MissingInput(KeyError):
    """A metric a claim needs is not in the chapters' metrics files."""


SETUPS = {"design": "the design model", "well": "our high-fidelity well", "analytic": "an analytic bound"}
"""The set-ups a verdict can rest on, as the pages name them."""

OUTCOMES = ("confirmed", "differs", "contradicted")

_WORDS = {"design": dict(zip(OUTCOMES, OUTCOMES)), "analytic": dict(zip(OUTCOMES, OUTCOMES)),
          "well": dict(zip(OUTCOMES, ("reproduced in our well", "partly reproduced in our well",
                                      "not reproduced in our well")))}


def verdict_word(setup, outcome):
    """The verdict of an ``outcome`` (one of :data:`OUTCOMES`) on ``setup`` (a key of :data:`SETUPS`).

    >>> verdict_word("well", "contradicted")
    'not reproduced in our well'
    """
    if setup not in _WORDS:
        raise ValueError(f"setup={setup!r}: must be one of {sorted(_WORDS)}")
    if outcome not in OUTCOMES:
        raise ValueError(f"outcome={outcome!r}: must be one of {OUTCOMES}")
    return _WORDS[setup][outcome]


@dataclass(frozen=True)
class Claim:
    """One thesis claim: section, one-line text, the chapters it reads, its evaluator, set-up and pages.

    ``pages`` are the chapters whose summary box judges the claim (default: the first of ``chapters``).
    """

    section: str
    text: str
    chapters: tuple
    evaluate: object  # callable(dict chapter -> metrics) -> (number, outcome, why)
    setup: str = "well"
    pages: tuple = field(default=())

    def __post_init__(self):
        if self.setup not in SETUPS:
            raise ValueError(f"claim {self.text!r}: setup={self.setup!r} must be one of {sorted(SETUPS)}")
        if not self.pages:
            object.__setattr__(self, "pages", self.chapters[:1])


def get(metrics, chapter, *path):
    """``metrics[chapter][path...]``, or :class:`MissingInput` naming what is missing.

    A chapter whose default filter is not the thesis's carries the thesis's filter's numbers on the same
    set-up under ``thesis_filter`` (:func:`mpdlib.analysis.comparisons.tuning`); the ledger reads those, so
    the thesis's claims are judged on the thesis's own filter.
    """
    node = metrics.get(chapter)
    if node is None:
        raise MissingInput(f"chapter {chapter!r}: no metrics file")
    node = node.get("thesis_filter", node)
    for key in path:
        if not isinstance(node, dict) or key not in node:
            raise MissingInput(f"chapter {chapter!r}: metric {'/'.join(map(str, path))!r} is missing")
        node = node[key]
    if node is None or (isinstance(node, float) and not math.isfinite(node)):
        raise MissingInput(f"chapter {chapter!r}: metric {'/'.join(map(str, path))!r} is not a number")
    return node


def load_metrics(book_dir, chapters):
    """Read ``<id>.metrics.json`` of each chapter from ``book_dir``: {chapter: metrics dict}.

    A chapter without a metrics file is left out (its claims' inputs are then missing); a file
    that cannot be read (cut short, not a metrics file) raises
    :class:`~mpdlib.report.metricsjson.MetricsFileError` naming it.
    """
    from mpdlib.report.metricsjson import load_document
    out = {}
    for c in chapters:
        path = os.path.join(book_dir, f"{c}.metrics.json")
        if os.path.isfile(path):
            out[c] = load_document(path)["metrics"]
    return out


def _fa_normal(m):
    err = get(m, "nominal-agr", "fqref_err_final_rel")
    sd = get(m, "nominal-agr", "fqref_std_final_bar") / get(m, "nominal-agr", "fqref_true_final_bar")
    tiny = get(m, "nominal-agr", "variants", "tiny_friction_prior", "fqref_err_final_rel")
    ok = abs(err) < 0.05 and sd < 0.05
    return (f"at the end of the run the friction at 1000 l/min is {100 * err:+.2f} % off (σ {100 * sd:.2f} %); with "
            f"σ₀ = 0.1 % it ends {100 * tiny:+.1f} % off", "contradicted" if ok else "confirmed",
            "The flow changes of the profile excite F_a; an initial covariance too small for F_a's size "
            "freezes it, which reproduces the thesis's result." if ok else
            "F_a did not converge in our run either.")


def _fa_high(m):
    sd_hi = get(m, "high-flow-agr", "fqref_std_final_bar")
    sd_no = get(m, "nominal-agr", "fqref_std_final_bar")
    return (f"σ of the friction at 1000 l/min: {sd_hi:.4f} bar at ×20 flow, {sd_no:.4f} bar at normal flow",
            "differs", "It converges at high flow, faster, but also at normal flow: high flow is not needed.")


def _excitation(m):
    c = get(m, "identifiability", "thesis_operating_point", "continuous", "rel")
    d = get(m, "identifiability", "thesis_operating_point", "delayed", "rel")
    ok = max(c, d) < 0.10
    return (f"Cramér–Rao bound on the friction at 1000 l/min after 30 min of the thesis's profile: "
            f"{100 * c:.2f} % (BHP every second), {100 * d:.2f} % (every 30 s, 30 s late)",
            "contradicted" if ok else "confirmed",
            "Any efficient estimator would pin F_a within 10 % from these flow changes; only a q_in held "
            "within tens of l/min leaves it unexcited." if ok else "Even an efficient estimator could not pin F_a.")


def _h_rho(m):
    vals = [(c, get(m, c, "h_err_final_m"), get(m, c, "rho_err_final_kgm3")) for c in ("nominal-agr", "nominal-ors")]
    ok = all(abs(h) < 0.5 and abs(r) < 0.5 for _, h, r in vals)
    return ("; ".join(f"{c.split('-')[1].upper()}: h {h:+.3f} m, ρ_a {r:+.3f} kg/m³" for c, h, r in vals),
            "confirmed" if ok else "differs", "With both pressures measured and the design model as truth, "
            "the two dominant states are observable.")


def _delayed_steady(m):
    v = get(m, "delayed-agr", "bhp_max_steady_bar")
    return (f"largest BHP error at steady flow {v:.3f} bar", "confirmed" if v < 0.5 else "differs",
            "Between arrivals p_out and the exact level balance carry the estimate; rollback fuses each late "
            "sample at its own time.")


def _low_flow_in(chapter):
    """The low-flow claim judged on ``chapter``: max BHP error below 80 l/min against that at ≥ 400 l/min."""
    def low_flow(m):
        lo = get(m, chapter, "bhp_max_below_80lpm_bar")
        hi = get(m, chapter, "bhp_max_high_flow_bar")
        r = lo / hi
        if r > 1.25 * LOW_FLOW_LARGE:
            verdict, why = "confirmed", ("The linear friction through zero misses the yield-stress friction most at "
                                         f"low flow: the low-flow error is {r:.1f}× the high-flow one.")
        elif r < 0.75 * LOW_FLOW_LARGE:
            verdict, why = "contradicted", ("The linear friction is wrong at low flow, but p_out every second lets h "
                                            f"and ρ_a absorb most of it; the low-flow error is only {r:.1f}× the "
                                            "high-flow one.")
        else:
            verdict, why = "differs", (f"The low-flow error is {r:.1f}× the high-flow one, close to the "
                                       f"{LOW_FLOW_LARGE:g}× called large: it rests on the well's low-flow friction law.")
        return (f"max BHP error {lo:.2f} bar below 80 l/min against {hi:.2f} bar at ≥ 400 l/min", verdict, why)
    return low_flow


_low_flow = _low_flow_in("delayed-wellsim-agr")


STATES_CONVERGED_M, STATES_CONVERGED_KGM3, PRESSURES_CLOSE_BAR = 0.5, 0.5, 0.5
"""Converged states: final |h error| and |ρ_a error| below these; close pressures: BHP RMSE at ≥ 400 l/min below."""


def _states_vs_pressures_in(chapter):
    """Thesis 7.1: against the well the states do not converge, yet the pressure estimates stay close."""
    def states_vs_pressures(m):
        h, r = get(m, chapter, "h_err_final_m"), get(m, chapter, "rho_err_final_kgm3")
        rm = get(m, chapter, "bhp_rmse_high_flow_bar")
        off = abs(h) > STATES_CONVERGED_M or abs(r) > STATES_CONVERGED_KGM3
        close = rm < PRESSURES_CLOSE_BAR
        outcome = "confirmed" if off and close else "differs" if off or close else "contradicted"
        why = ("The filter's model is not the well (friction law, compressibility, temperature): h and ρ_a absorb the "
               "difference so that both pressures fit." if off and close else
               f"States off by more than {STATES_CONVERGED_M:g} m / {STATES_CONVERGED_KGM3:g} kg/m³: {off}; BHP RMSE "
               f"below {PRESSURES_CLOSE_BAR:g} bar: {close}.")
        return (f"final errors h {h:+.1f} m, ρ_a {r:+.1f} kg/m³; BHP RMSE at ≥ 400 l/min {rm:.2f} bar", outcome, why)
    return states_vs_pressures


def _missing_low_flow(m):
    gap = get(m, "missing-bhp-agr", "bhp_max_low_flow_bar")
    ref = get(m, "delayed-wellsim-agr", "bhp_max_low_flow_bar")
    r = gap / ref
    outcome = "confirmed" if r > LOW_FLOW_LARGE else "differs" if r > 1.25 else "contradicted"
    return (f"max BHP error below 400 l/min {gap:.2f} bar without BHP there, {ref:.2f} bar with it ({r:.1f}×)",
            outcome, f"Errors {LOW_FLOW_LARGE:g}× those with BHP count as large. " + (
                "Without BHP the friction error at low flow goes straight into the estimate." if outcome == "confirmed"
                else "p_out every second and the exact level balance carry the estimate through the gap; what "
                     "remains is the friction error at low flow."))


def _higher_flow_better(m):
    hf = get(m, "high-flow-wellsim-agr", "bhp_max_high_flow_bar")   # the profile never goes below 800 l/min
    no = max(get(m, "delayed-wellsim-agr", "bhp_max_high_flow_bar"),
             get(m, "delayed-wellsim-agr", "bhp_max_low_flow_bar"))
    outcome = "confirmed" if hf < 0.75 * no else "differs" if hf < no else "contradicted"
    return (f"largest BHP error after the first 300 s: {hf:.2f} bar on the higher-flow profile, {no:.2f} bar on the "
            f"nominal one", outcome,
            "Staying above 800 l/min avoids the low-flow friction error." if outcome != "contradicted" else
            "The higher-flow profile avoids low flow, but each of its many fast flow changes moves the friction "
            "error, and the largest error is no smaller.")


NOT_SIGNIFICANT_RMSE_BAR, NOT_SIGNIFICANT_MAX_BAR = 1.0, 2.5
"""A BHP error is "not significant" with RMSE below 1 bar and every error inside the ±2.5 bar window."""


def _ors_high_flow(m):
    rm = get(m, "high-flow-wellsim-ors", "bhp_rmse_high_flow_bar")
    mx = get(m, "high-flow-wellsim-ors", "bhp_max_high_flow_bar")
    ok = rm < NOT_SIGNIFICANT_RMSE_BAR and mx < NOT_SIGNIFICANT_MAX_BAR
    return (f"BHP error after the first 300 s: RMSE {rm:.2f} bar, max {mx:.2f} bar", "confirmed" if ok else "differs",
            f"Not significant means an RMSE below {NOT_SIGNIFICANT_RMSE_BAR:g} bar and no error outside the "
            f"±{NOT_SIGNIFICANT_MAX_BAR:g} bar window." + ("" if ok else " This run exceeds that."))


def _pwl(m):
    pw = get(m, "piecewise-friction-agr", "bhp_max_below_80lpm_bar")
    li = get(m, "delayed-wellsim-agr", "bhp_max_below_80lpm_bar")
    return (f"max BHP error below 80 l/min {pw:.2f} bar with fixed piecewise friction, {li:.2f} bar with "
            f"estimated linear friction", "confirmed" if pw > 0.7 * li else "contradicted",
            "Friction is not the only error at low flow: the trapped gel pressure and compressibility remain."
            if pw > 0.7 * li else "The fitted piecewise friction cuts the low-flow error by "
            f"{100 * (1 - pw / li):.0f} %; what remains is the trapped gel pressure and compressibility.")


def _high_flow_outage(m):
    v = get(m, "long-outage-ors", "bhp_max_at_800lpm_and_above_bar")
    return (f"max BHP error at ≥ 800 l/min during the 1800 s outage: {v:.2f} bar",
            "confirmed" if v < 4 else "contradicted",
            "At high flow the friction error of the linear model is small." if v < 4 else
            "Without BHP the friction error at each new flow level goes straight into the estimate.")


def _low_flow_outage(m):
    lv = get(m, "long-outage-ors", "long_outage_levels")
    if not lv:
        raise MissingInput("chapter 'long-outage-ors': metric 'long_outage_levels' is empty")
    q = min(lv, key=float)
    v = lv[q]
    return (f"max BHP error at {float(q):g} l/min during the outage: {v:.2f} bar",
            "confirmed" if 5 < v < 20 else "differs", "The linear friction through zero is furthest from the "
            "Herschel–Bulkley curve at low flow.")


def _pout_vs_bhp(m):
    this = get(m, "outage-pout-ors", "outage_comparison", "this_max_bar")
    other = get(m, "outage-pout-ors", "outage_comparison", "other_max_bar")
    return (f"max BHP error in the windows: {this:.2f} bar without p_out, {other:.2f} "
            f"bar without BHP", "confirmed" if this > other else "contradicted",
            "Without p_out the level and density are tracked only through BHP every 30 s." if
            this > other else
            "With rollback fusion a 300 s p_out gap is bridged by BHP every 30 s and the exact level balance, "
            "as well as a BHP gap is bridged by p_out.")


def _switched(m):
    fa, sd = get(m, "switched-filters-agr", "fa_bands_final"), get(m, "switched-filters-agr", "fa_bands_std_final")
    worst = max(s / f for f, s in zip(fa, sd))
    return (f"least certain band: σ/F_a = {100 * worst:.1f} %", "confirmed" if worst > 0.05 else "contradicted",
            "The low-flow band is visited briefly and with little flow change inside it." if worst > 0.05 else
            "Every band's factor is pinned down by the flow changes inside it.")


def _saturate(m):
    t = get(m, "control-tracking-agr", "runs", "thesis_steps", "time_at_pump_limit_s")
    return (f"AGR tracking on the thesis's steps, measured BHP: {t:.0f} s at a pump limit",
            "confirmed" if t > 0 else "contradicted",
            "A 5 bar step needs tens of metres of level; at 1000 l/min of imbalance that takes longer than a step.")


def _connection(m):
    v = get(m, "control-connection-ors", "runs", "measured", "max_abs_dev_after_ramp_up_bar")
    return (f"max deviation from the ramp-up on: {v:.2f} bar", "confirmed" if v > 10 else "differs",
            "The level raised during the hold reaches the bit only when the gel breaks, together with the friction.")


def _est_vs_meas(m):
    from mpdlib.analysis.controlkpis import slower_but_close
    e = get(m, "control-tracking-agr", "runs", "estimated", "max_abs_dev_bar")
    me = get(m, "control-tracking-agr", "runs", "measured", "max_abs_dev_bar")
    ie = get(m, "control-tracking-agr", "runs", "estimated", "iae_bar_s")
    im = get(m, "control-tracking-agr", "runs", "measured", "iae_bar_s")
    close = slower_but_close(e, me, ie, im)
    return (f"AGR tracking (the same followable reference): max dev {e:.2f} on estimated vs {me:.2f} bar on "
            f"measured BHP, IAE ratio {ie / im:.2f}",
            "confirmed" if close else "differs",
            "On a reference the pumps can follow, the estimate's error adds little to the tracking error." if close
            else "The estimate's error changes the tracking noticeably.")


def _gated(m):
    g = get(m, "control-connection-ors", "runs", "estimated_gated", "max_abs_dev_bar")
    e = get(m, "control-connection-ors", "runs", "estimated", "max_abs_dev_bar")
    q = get(m, "control-connection-ors", "run_parameters", "estimated_gated", "bhp_min_flow_lpm")
    return (f"max deviation {g:.2f} bar without BHP below {q:g} l/min, {e:.2f} bar with it",
            "confirmed" if g < e else "contradicted",
            "The estimate keeps the old friction, so the controller raises the level less and overshoots less."
            if g < e else "Without BHP the controller acts on a worse estimate and deviates more.")


def _linear_best(m):
    lin = get(m, "friction", "agr", "fits", "linear", "max_above_bar")
    aff = get(m, "friction", "agr", "fits", "affine", "max_above_bar")
    return (f"AGR, max fit error above 80 l/min: linear {lin:.2f} bar, affine {aff:.2f} bar",
            "contradicted" if aff < lin else "confirmed",
            "A line through zero cannot carry the yield-stress offset of a Herschel–Bulkley mud.")


def _pwl_fit(m):
    v = max(get(m, "friction", s, "fits", "piecewise", "max_below_bar") for s in ("agr", "ors"))
    return (f"largest piecewise-linear fit error below 80 l/min: {v:.3f} bar", "confirmed" if v < 0.5 else "differs",
            "Dense breakpoints at low flow follow the yield-stress jump.")


CLAIMS = (
    Claim("6.1, 9.1", "F_a does not converge at normal flows", ("nominal-agr",), _fa_normal, "design"),
    Claim("6.2, 9.1", "F_a converges only at unphysically high flow", ("high-flow-agr", "nominal-agr"), _fa_high,
          "design"),
    Claim("6.1, 9.1", "the friction factor is not excited at normal flows (friction marginal against hydrostatics)",
          ("identifiability",), _excitation, "analytic"),
    Claim("6.1, 6.3", "h and ρ_a converge against the design model", ("nominal-agr", "nominal-ors"), _h_rho,
          "design", ("nominal-ors",)),
    Claim("6.4", "BHP error is zero at steady flow with delayed BHP (design model)", ("delayed-agr",), _delayed_steady,
          "design"),
    Claim("7.1, figs 7.1-7.2", "AGR: the states do not converge, yet the pressure estimates stay close",
          ("continuous-agr",), _states_vs_pressures_in("continuous-agr")),
    Claim("7.1, figs 7.3-7.4", "ORS: the states do not converge, yet the pressure estimates stay close",
          ("continuous-ors",), _states_vs_pressures_in("continuous-ors")),
    Claim("7.2.1", "large BHP errors below about 80 l/min from the linear friction", ("delayed-wellsim-agr",), _low_flow),
    Claim("7.2.3, figs 7.11-7.12", "ORS: the BHP error is large at low flows", ("delayed-wellsim-ors",),
          _low_flow_in("delayed-wellsim-ors")),
    Claim("7.2.1, fig 7.7", "piecewise-linear friction does not fix low flow",
          ("piecewise-friction-agr", "delayed-wellsim-agr"), _pwl),
    Claim("7.2.1, fig 7.8", "large BHP errors while BHP is absent at low flow",
          ("missing-bhp-agr", "delayed-wellsim-agr"), _missing_low_flow),
    Claim("7.2.2, figs 7.9-7.10", "better pressure estimates on the higher-flow profile",
          ("high-flow-wellsim-agr", "delayed-wellsim-agr"), _higher_flow_better),
    Claim("7.2.3, figs 7.13-7.14", "ORS: on the higher-flow profile the BHP error is not significant",
          ("high-flow-wellsim-ors",), _ors_high_flow),
    Claim("7.2.3, fig 7.17", "BHP estimate within 4 bar at high flow through a long BHP outage",
          ("long-outage-ors",), _high_flow_outage),
    Claim("7.2.3, fig 7.17", "about 10 bar of BHP error at low flow in a long BHP outage", ("long-outage-ors",),
          _low_flow_outage),
    Claim("7.2.3, figs 7.15-7.16", "a p_out outage hurts more than a BHP outage", ("outage-pout-ors",), _pout_vs_bhp,
          pages=("outage-pout-ors", "outage-bhp-ors")),
    Claim("7.3", "switched filters do not make friction converge", ("switched-filters-agr",), _switched),
    Claim("8, 9.1", "the PI controller saturates the pumps", ("control-tracking-agr",), _saturate),
    Claim("8.2", "more than 10 bar of deviation when the main pump ramps back up after a connection",
          ("control-connection-ors",), _connection),
    Claim("8.1, 8.2", "tracking on estimated BHP is slower but close to tracking on measured BHP",
          ("control-tracking-agr",), _est_vs_meas),
    Claim("8.2", "with BHP missing at low flow the true deviation is smaller, though the estimate is off",
          ("control-connection-ors",), _gated),
    Claim("4.1, 4.2", "a linear friction model F_a q fits the well's friction best", ("friction",), _linear_best),
    Claim("4.3", "a piecewise-linear friction model fits without great errors", ("friction",), _pwl_fit),
)
"""Every claim of the ledger, in thesis order of the study they belong to."""


def setup_note(metrics):
    """One sentence: on which filter the verdicts rest (the thesis's, re-run where a chapter's default differs)."""
    rerun = sorted(c for c, m in metrics.items() if "thesis_filter" in m)
    other = sorted(c for c, m in metrics.items() if "thesis_filter" not in m and m.get("tuning") not in (None, "thesis"))
    text = "Every verdict rests on the thesis's own filter."
    if rerun:
        text += (f" {', '.join(f'{{doc}}`{c}`' for c in rerun)} run this book's default filter against the "
                 f"high-fidelity well (a BHP model-error state, see {{doc}}`consistency-wellsim`); for the ledger "
                 f"they re-run the thesis's filter on the same set-up, and their pages show both.")
    if other:
        text = (text.replace("Every verdict", "Every other verdict") + f" The verdicts of "
                f"{', '.join(f'{{doc}}`{c}`' for c in other)} rest on a filter other than the thesis's.")
    return text


def ledger_chapters():
    """Every chapter the ledger reads."""
    seen = []
    for c in CLAIMS:
        seen += [x for x in c.chapters if x not in seen]
    return seen


def evaluate(metrics, allow_missing=False):
    """Evaluate every claim; a missing input raises :class:`MissingInput` naming the claim.

    ``allow_missing=True`` (smoke runs of the book only) puts a row with verdict
    ``"missing"`` in its place instead.
    """
    rows = []
    for c in CLAIMS:
        try:
            rows.append(_row(c, metrics))
        except MissingInput as exc:
            if not allow_missing:
                raise MissingInput(f"claim {c.text!r} ({c.section}): {exc.args[0]}") from None
            rows.append(_row(c, metrics, missing=str(exc.args[0])))
    return rows


def _row(claim, metrics, missing=None):
    """One ledger row; ``missing`` (the reason) gives a row with verdict ``"missing"`` instead of evaluating."""
    if missing is None:
        number, outcome, why = claim.evaluate(metrics)
        verdict = verdict_word(claim.setup, outcome)
    else:
        number, outcome, verdict, why = missing, "missing", "missing", "input missing in this build"
    setup = SETUPS[claim.setup]
    if "thesis_filter" in (metrics.get(claim.chapters[0]) or {}):   # judged on the thesis's filter, see get()
        setup += ", the thesis's filter"
    return {"section": claim.section, "claim": claim.text, "chapters": list(claim.chapters),
            "pages": list(claim.pages), "setup": setup, "number": number, "outcome": outcome,
            "verdict": verdict, "why": why}


def page_claims(chapter):
    """The claims whose summary box is on ``chapter``'s page, in ledger order."""
    return [c for c in CLAIMS if chapter in c.pages]


def evaluate_page(chapter, own_metrics, book_dir):
    """The ledger rows of ``chapter``'s own claims, judged on its fresh metrics (``own_metrics``, not yet written).

    The other chapters a claim reads come from their metrics files in ``book_dir`` (the studies file runs them
    first, ``after:``). A claim whose input is missing gets a row with verdict ``"missing"`` that says which,
    so a page run on its own, or with overrides that drop a metric, still shows its summary.
    """
    from mpdlib.report.metricsjson import clean
    claims = page_claims(chapter)
    others = sorted({x for c in claims for x in c.chapters} - {chapter})
    metrics = load_metrics(book_dir, others)
    metrics[chapter] = clean(own_metrics)
    rows = []
    for c in claims:
        try:
            rows.append(_row(c, metrics))
        except MissingInput as exc:
            rows.append(_row(c, metrics, missing=str(exc.args[0])))
    return rows


@dataclass(frozen=True)
class ClaimsChapter(Schema):
    """Parameters of the claims ledger's page."""

    KIND = "claims"

    allow_missing: bool = param(False, "True only for smoke runs: a missing input becomes a row instead of an error")
