"""The other-wells chapter (mpdlib.analysis.otherwells, mpdlib.report.otherwellspage)."""

import pytest

from mpdlib.analysis import otherwells as ow
from mpdlib.report import otherwellspage as page
from mpdlib import units
from mpdlib.wells import load_well
from mpdlib.wells.derive import linear_friction


def test_the_friction_share_of_the_thesis_well_is_its_calibrated_friction_over_its_static_bhp():
    s = ow.friction_share(load_well("thesis"), "agr", n_cells=40)
    assert s["friction_bar"] == pytest.approx(5.68, abs=0.05)      # F_a of table 6.2 at 1000 l/min
    assert 1600.0 < s["bhp_static_bar"] < 1700.0
    assert s["share"] == pytest.approx(s["friction_bar"] / s["bhp_static_bar"])


def test_one_well_runs_every_case_on_both_plants():
    r = ow.run_well("shallow-water", "agr", t_end_s=600.0, t_id_s=300.0, wellsim_cells=20)
    assert set(r["wellsim"]) == set(r["design"]) == set(ow.CASES) and set(r["crlb_rel"]) == {"continuous", "delayed"}
    # the design plant's truth is the well's own linear friction; the high-fidelity reference its friction at 1000 l/min
    truth_bar = linear_friction(load_well("shallow-water"), "agr") * units.lpm_to_m3s(1000.0) / 1e5
    d, w = r["design"]["continuous"], r["wellsim"]["continuous"]
    assert d["fqref_err_final_rel"] == pytest.approx(d["fqref_est_final_bar"] / truth_bar - 1.0, rel=1e-9)
    assert w["fqref_err_final_rel"] == pytest.approx(w["fqref_est_final_bar"] / r["share"]["friction_bar"] - 1.0)
    assert abs(d["fqref_err_final_rel"]) < 0.05 and d["bhp_rmse_after_300s_bar"] < 0.2
    assert r["crlb_rel"]["continuous"] < r["crlb_rel"]["delayed"]      # fewer BHP samples, a wider bound
    with pytest.raises(ValueError, match="is an AGR well"):
        ow.run_well("shallow-water", "ors", t_end_s=600.0)


def _row(name, share, bhp, ferr, crlb, conv=False):
    case = {"bhp_rmse_after_300s_bar": bhp, "fqref_err_final_rel": ferr, "fa_converged": conv}
    return {"well": name, "system": "agr", "share": {"share": share, "friction_bar": 1.0, "bhp_static_bar": 100.0},
            "wellsim": {c: case for c in ow.CASES}, "design": {c: {**case, "fa_converged": True} for c in ow.CASES},
            "crlb_rel": {"continuous": crlb, "delayed": crlb}}


def test_the_answer_follows_the_numbers():
    rows = [_row("a", 0.01, 0.2, 0.5, 0.01), _row("b", 0.02, 0.4, 0.4, 0.005), _row("c", 0.04, 0.8, 0.3, 0.002, True)]
    A = ow.answer(rows)
    assert A["by_share"] == ["a (AGR)", "b (AGR)", "c (AGR)"]
    assert A["spearman_share_vs_bhp_rmse"] == pytest.approx(1.0)
    assert A["spearman_share_vs_crlb"] == pytest.approx(-1.0) == A["spearman_share_vs_friction_err"]
    assert A["converged_wellsim"] == ["c (AGR)"] and len(A["converged_design"]) == 3
    text = page.answer_text(A, rows)
    assert "falls" in text and "comes closer" in text and "grows" in text
    assert "0.20 bar on a (AGR) (the smallest share) and 0.80 bar on c (AGR) (the largest)" in text   # which well
    assert [r[0] for r in page.table_rows(rows[::-1])] == ["a (AGR)", "b (AGR)", "c (AGR)"]


def test_the_chapter_refuses_a_bad_well_list():
    with pytest.raises(ValueError, match="must be a non-empty list"):
        ow.OtherWellsChapter(wells=[])
    with pytest.raises(ValueError, match="neither a shipped well"):
        ow.OtherWellsChapter(wells=["atlantis"])
