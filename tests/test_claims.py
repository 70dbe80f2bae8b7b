"""The claims ledger (mpdlib.analysis.claims): inputs are required, verdicts follow the numbers."""

import copy

import pytest

from mpdlib.analysis.claims import CLAIMS, MissingInput, evaluate, get, ledger_chapters


def fake_metrics():
    """A complete set of metrics with hand-picked numbers (not from a run)."""
    est = {"fqref_err_final_rel": 0.002, "fqref_std_final_bar": 0.03, "fqref_true_final_bar": 6.0,
           "h_err_final_m": 0.1, "rho_err_final_kgm3": -0.1, "bhp_max_steady_bar": 0.1,
           "bhp_max_below_80lpm_bar": 1.0, "bhp_max_high_flow_bar": 1.0,
           "variants": {"σ₀(friction) = 0.1 %": {"fqref_err_final_rel": -0.07}}}
    ctl = {"runs": {"measured BHP": {"time_saturated_s": 100.0, "max_abs_dev_after_ramp_up_bar": 11.0,
                                     "iae_bar_s": 100.0},
                    "estimated BHP": {"iae_bar_s": 110.0, "max_abs_dev_bar": 9.0},
                    "estimated BHP, none below 400 l/min": {"max_abs_dev_bar": 7.0}}}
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
        assert r["verdict"] in ("confirmed", "differs", "contradicted")
        assert any(ch.isdigit() for ch in r["number"]) and r["why"]


def test_verdicts_follow_the_numbers():
    m = fake_metrics()
    v = {r["claim"]: r["verdict"] for r in evaluate(m)}
    assert v["F_a does not converge at normal flows"] == "contradicted"
    m["nominal-agr"]["fqref_err_final_rel"] = 0.3
    v = {r["claim"]: r["verdict"] for r in evaluate(m)}
    assert v["F_a does not converge at normal flows"] == "confirmed"
    m["outage-pout-ors"]["outage_comparison"]["this_max_bar"] = 0.5
    v = {r["claim"]: r["verdict"] for r in evaluate(m)}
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
