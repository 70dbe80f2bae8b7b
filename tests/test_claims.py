"""The claims ledger (mpdlib.analysis.claims): inputs are required, verdicts follow the numbers."""

import copy

import pytest

from mpdlib.analysis.claims import (CLAIMS, SETUPS, MissingInput, evaluate, evaluate_page, get, ledger_chapters,
                                   verdict_word)


def fake_metrics():
    """A complete set of metrics with hand-picked numbers (not from a run)."""
    est = {"fqref_err_final_rel": 0.002, "fqref_std_final_bar": 0.03, "fqref_true_final_bar": 6.0,
           "h_err_final_m": 0.1, "rho_err_final_kgm3": -0.1, "bhp_max_steady_bar": 0.1,
           "bhp_max_below_80lpm_bar": 1.0, "bhp_max_high_flow_bar": 1.0, "bhp_max_low_flow_bar": 1.0,
           "bhp_rmse_high_flow_bar": 0.2,
           "variants": {"tiny_friction_prior": {"fqref_err_final_rel": -0.07}},
           "variant_labels": {"tiny_friction_prior": "σ₀(friction) = 0.1 %"}}
    ctl = {"runs": {"thesis_steps": {"time_at_pump_limit_s": 100.0},
                    "measured": {"max_abs_dev_after_ramp_up_bar": 11.0, "iae_bar_s": 100.0, "max_abs_dev_bar": 8.9},
                    "estimated": {"iae_bar_s": 110.0, "max_abs_dev_bar": 9.0},
                    "estimated_gated": {"max_abs_dev_bar": 7.0}},
           "run_parameters": {"estimated_gated": {"bhp_min_flow_lpm": 400.0}},
           "run_labels": {"measured": "measured BHP", "estimated": "estimated BHP",
                          "estimated_gated": "estimated BHP, none below 400 l/min"}}
    fits = {s: {"fits": {"linear": {"max_above_bar": 2.0}, "affine": {"max_above_bar": 0.3},
                         "piecewise": {"max_below_bar": 0.1}}} for s in ("agr", "ors")}
    m = {c: copy.deepcopy(est) for c in ledger_chapters()}
    m["long-outage-ors"].update(bhp_max_at_800lpm_and_above_bar=3.0, long_outage_levels={"150.0": 10.0, "800.0": 3.0})
    m["outage-pout-ors"]["outage_comparison"] = {"this_max_bar": 2.0, "other_max_bar": 1.0}
    m["switched-filters-agr"].update(fa_bands_final=[3e7, 2e7], fa_bands_std_final=[3e6, 1e5])
    for c in ("control-tracking-agr", "control-connection-ors"):
        m[c] = copy.deepcopy(ctl)
    m["friction"] = fits
    m["identifiability"] = {"thesis_operating_point": {"continuous": {"rel": 0.002}, "delayed": {"rel": 0.01}}}
    return m


def test_ledger_has_at_least_twelve_claims_each_with_a_number():
    rows = evaluate(fake_metrics())
    assert len(rows) >= 12 and len(rows) == len(CLAIMS)
    for r in rows:
        assert r["outcome"] in ("confirmed", "differs", "contradicted")
        assert r["verdict"] == verdict_word({v: k for k, v in SETUPS.items()}[r["setup"].split(",")[0]], r["outcome"])
        assert any(ch.isdigit() for ch in r["number"]) and r["why"]


def test_verdicts_follow_the_numbers():
    m = fake_metrics()
    v = {r["claim"]: r["outcome"] for r in evaluate(m)}
    assert v["F_a does not converge at normal flows"] == "contradicted"
    m["nominal-agr"]["fqref_err_final_rel"] = 0.3
    v = {r["claim"]: r["outcome"] for r in evaluate(m)}
    assert v["F_a does not converge at normal flows"] == "confirmed"
    m["outage-pout-ors"]["outage_comparison"]["this_max_bar"] = 0.5
    v = {r["claim"]: r["outcome"] for r in evaluate(m)}
    assert v["a p_out outage hurts more than a BHP outage"] == "contradicted"


@pytest.mark.parametrize("chapter, key", [("long-outage-ors", "long_outage_levels"),
                                          ("delayed-agr", "bhp_max_steady_bar"),
                                          ("control-connection-ors", "runs")])
def test_missing_input_fails_loudly(chapter, key):
    m = fake_metrics()
    del m[chapter][key]
    with pytest.raises(MissingInput, match=key):
        evaluate(m)
    m = fake_metrics()
    del m[chapter]
    with pytest.raises(MissingInput, match=f"chapter '{chapter}': no metrics file"):
        evaluate(m)


def test_nan_is_not_a_number():
    with pytest.raises(MissingInput, match="not a number"):
        get({"a": {"x": float("nan")}}, "a", "x")


def test_nested_none_is_missing_not_a_crash():
    m = fake_metrics()
    m["outage-pout-ors"]["outage_comparison"]["other_max_bar"] = None
    with pytest.raises(MissingInput, match="outage_comparison/other_max_bar"):
        evaluate(m)
    rows = evaluate(m, allow_missing=True)
    assert [r["verdict"] for r in rows].count("missing") == 1


def test_the_ledger_chapter_runs_after_every_chapter_it_reads():
    """notebooks/studies.yml orders the claims chapter after every chapter the ledger reads."""
    from pathlib import Path

    import yaml
    studies = yaml.safe_load((Path(__file__).resolve().parent.parent / "notebooks" / "studies.yml").read_text())
    after = set(studies["chapters"]["claims"]["after"])
    assert set(ledger_chapters()) <= after, sorted(set(ledger_chapters()) - after)


CONTROL_CLAIMS = ("the PI controller saturates the pumps",
                  "more than 10 bar of deviation when the main pump ramps back up after a connection",
                  "tracking on estimated BHP is slower but close to tracking on measured BHP",
                  "with BHP missing at low flow the true deviation is smaller, though the estimate is off")


def test_control_claims_read_run_keys_not_display_labels():
    """Renaming every run's display label changes no control claim: the claims read the stable run keys."""
    m = fake_metrics()
    before = {r["claim"]: r for r in evaluate(m)}
    for c in ("control-tracking-agr", "control-connection-ors"):
        m[c]["run_labels"] = {k: f"renamed run {i}" for i, k in enumerate(m[c]["run_labels"])}
    after = {r["claim"]: r for r in evaluate(m)}
    for text in CONTROL_CLAIMS:
        assert after[text] == before[text] and after[text]["outcome"] in ("confirmed", "differs", "contradicted")
    assert "below 400 l/min" in after[CONTROL_CLAIMS[3]]["number"]


@pytest.mark.parametrize("chapter, run, key, value, claim, verdict", [
    ("control-tracking-agr", "thesis_steps", "time_at_pump_limit_s", 0.0, 0, "contradicted"),
    ("control-connection-ors", "measured", "max_abs_dev_after_ramp_up_bar", 8.0, 1, "differs"),
    ("control-tracking-agr", "estimated", "max_abs_dev_bar", 9.5, 2, "differs"),
    ("control-tracking-agr", "estimated", "iae_bar_s", 90.0, 2, "differs"),
    ("control-connection-ors", "estimated_gated", "max_abs_dev_bar", 12.0, 3, "contradicted"),
])
def test_control_claims_follow_the_run_keyed_numbers(chapter, run, key, value, claim, verdict):
    m = fake_metrics()
    assert {r["claim"]: r["outcome"] for r in evaluate(m)}[CONTROL_CLAIMS[claim]] == "confirmed"
    m[chapter]["runs"][run][key] = value
    assert {r["claim"]: r["outcome"] for r in evaluate(m)}[CONTROL_CLAIMS[claim]] == verdict


def test_a_control_claim_names_the_missing_run_key():
    m = fake_metrics()
    m["control-connection-ors"]["runs"]["estimated BHP, none below 400 l/min"] = \
        m["control-connection-ors"]["runs"].pop("estimated_gated")   # a label used as a key is not read
    with pytest.raises(MissingInput, match="runs/estimated_gated/max_abs_dev_bar"):
        evaluate(m)


def test_every_claim_reads_stable_keys_never_display_labels():
    """Each key a claim asks for is an identifier (snake_case), the chapter an id: no label, no unit sign."""
    import ast
    import inspect
    import re

    from mpdlib.analysis import claims
    tree = ast.parse(inspect.getsource(claims))
    calls = [n for n in ast.walk(tree) if isinstance(n, ast.Call) and getattr(n.func, "id", None) == "get"]
    assert len(calls) >= 20
    for call in calls:
        chapter, *path = call.args[1:]
        if isinstance(chapter, ast.Constant):
            assert re.fullmatch(r"[a-z0-9-]+", chapter.value), chapter.value
        for key in path:
            if isinstance(key, ast.Constant):
                assert re.fullmatch(r"[a-z0-9_]+", key.value), f"claim reads display label {key.value!r}"


def test_renaming_the_friction_variant_labels_changes_no_claim():
    m = fake_metrics()
    before = evaluate(m)
    for c in m.values():
        if "variant_labels" in c:
            c["variant_labels"] = {k: f"renamed {k}" for k in c["variant_labels"]}
    assert evaluate(m) == before


def test_the_ledger_reads_the_thesis_filter_where_a_chapter_carries_it():
    from mpdlib.analysis.claims import get, setup_note
    m = {"a": {"x": 1.0, "tuning": "flow_bias", "thesis_filter": {"x": 2.0, "tuning": "thesis"}}, "b": {"x": 3.0}}
    assert get(m, "a", "x") == 2.0 and get(m, "b", "x") == 3.0
    note = setup_note(m)
    assert note.startswith("Every verdict rests on the thesis's own filter. {doc}`a` run this book's default filter")
    note = setup_note({**m, "c": {"tuning": "bias"}})
    assert note.startswith("Every other verdict") and note.endswith("{doc}`c` rest on a filter other than the thesis's.")


def test_contradicted_is_only_for_direct_evidence():
    """Against our well an opposite number is "not reproduced in our well"; on the design model, "contradicted"."""
    assert verdict_word("well", "contradicted") == "not reproduced in our well"
    assert verdict_word("design", "contradicted") == "contradicted"
    assert verdict_word("analytic", "confirmed") == "confirmed"
    with pytest.raises(ValueError, match="setup='wemod'"):
        verdict_word("wemod", "confirmed")
    words = {r["verdict"] for r in evaluate(fake_metrics()) if r["setup"].startswith(SETUPS["well"])}
    assert words and all("our well" in w for w in words)
    for c in CLAIMS:
        assert c.setup in SETUPS and c.pages, c.text


def test_a_page_judges_its_own_claims_with_its_fresh_metrics(tmp_path):
    """evaluate_page reads the page's own metrics from memory and the other chapters' from their files."""
    import json
    m = fake_metrics()
    rows = evaluate_page("missing-bhp-agr", m["missing-bhp-agr"], tmp_path)       # delayed-wellsim-agr not run
    assert [r["verdict"] for r in rows] == ["missing"] and "delayed-wellsim-agr" in rows[0]["number"]
    (tmp_path / "delayed-wellsim-agr.metrics.json").write_text(json.dumps({"metrics": m["delayed-wellsim-agr"]}))
    own = dict(m["missing-bhp-agr"], bhp_max_low_flow_bar=3.0)                     # 3× the run with BHP
    rows = evaluate_page("missing-bhp-agr", own, tmp_path)
    assert rows[0]["outcome"] == "confirmed" and rows[0]["verdict"] == "reproduced in our well"
    assert "3.00 bar without BHP" in rows[0]["number"]
    assert evaluate_page("a-chapter-of-my-own", {}, tmp_path) == []
    # a claim with two pages is judged on both
    assert [r["claim"] for r in evaluate_page("outage-bhp-ors", {}, tmp_path)] == \
        ["a p_out outage hurts more than a BHP outage"]


def test_every_page_of_a_claim_runs_after_the_chapters_it_reads():
    from pathlib import Path

    import yaml
    studies = yaml.safe_load((Path(__file__).resolve().parent.parent / "notebooks" / "studies.yml").read_text())
    ch = studies["chapters"]
    for c in CLAIMS:
        for page in c.pages:
            others = set(c.chapters) - {page}
            assert others <= set(ch[page].get("after", [])), (page, sorted(others))
