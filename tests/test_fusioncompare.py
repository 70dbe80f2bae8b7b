"""The fusion-mode comparison (mpdlib.analysis.fusioncompare) and its page (mpdlib.report.fusionpage)."""

import math
import re

import numpy as np
import pytest

from mpdlib.analysis.fusioncompare import (FEATURES, ROW_KEYS, arrival_jumps, best_match, compare_fusion,
                                           fusion_row, ramp_down_steps, thesis_features)
from mpdlib.analysis.metrics import coverage
from mpdlib.estimation.fusion import FUSION_MODES
from mpdlib.report.fusionpage import fusion_table, fusion_text
from mpdlib.studies.estimation import StudyResult, run_study

SHORT = dict(system="agr", t_end_s=400.0, bhp_interval_s=30.0, bhp_delay_s=30.0)


@pytest.fixture(scope="module")
def short():
    return compare_fusion(SHORT)


# ---------------------------------------------------------------- compare_fusion on a short run
def test_compare_fusion_rows(short):
    assert list(short) == list(FUSION_MODES)
    for mode, row in short.items():
        assert tuple(row) == ROW_KEYS, mode
        assert row["n_bhp_arrivals"] == 13                         # stamps 0..370 arrive at 30..400 s
    assert short["rollback"]["n_rollbacks"] == 13
    assert all(short[m]["n_rollbacks"] == 0 for m in ("drop", "fresh", "pseudo"))
    # numbers straight from the run's metrics
    ref = run_study(**SHORT, fusion="pseudo")
    for key in ("bhp_rmse_bar", "bhp_rmse_high_flow_bar", "h_err_final_m", "rho_err_final_kgm3",
                "bhp_max_steady_bar"):
        assert short["pseudo"][key] == ref.metrics[key], key
    assert short["pseudo"]["bhp_coverage_2sigma"] == coverage(ref.table, "bhp")
    # the jumps, by hand from the table
    est, meas = ref.table["bhp_est_bar"], ref.table["bhp_meas_bar"]
    arr = [k for k in range(1, len(est)) if np.isfinite(meas[k])]
    other = [k for k in range(1, len(est)) if not np.isfinite(meas[k])]
    ja = np.mean([abs(est[k] - est[k - 1]) for k in arr])
    jo = np.mean([abs(est[k] - est[k - 1]) for k in other])
    assert short["pseudo"]["bhp_jump_arrival_bar"] == pytest.approx(ja, rel=1e-12)
    assert short["pseudo"]["bhp_jump_other_bar"] == pytest.approx(jo, rel=1e-12)
    assert short["pseudo"]["bhp_jump_ratio"] == pytest.approx(ja / jo, rel=1e-12)
    # no ramp-down within 400 s (q_in stays at 1000 l/min): no number
    assert all(math.isnan(r["bhp_err_ramp_down_bar"]) for r in short.values())


def test_pseudo_is_over_confident(short):
    """The pseudo-measurements shrink the BHP std far below the rollback's, and the coverage drops with it."""
    p, r = short["pseudo"], short["rollback"]
    assert p["bhp_std_mean_bar"] < 0.5 * r["bhp_std_mean_bar"]
    assert p["bhp_coverage_2sigma"] < r["bhp_coverage_2sigma"]
    assert short["drop"]["bhp_jump_ratio"] < 2.0                  # drop never corrects at an arrival


def test_fusion_row_falls_back_to_coverage_and_counts():
    res = run_study(system="agr", t_end_s=100.0, bhp_interval_s=30.0, bhp_delay_s=30.0, fusion="fresh")
    metrics = {k: v for k, v in res.metrics.items() if k not in ("bhp_coverage_2sigma", "n_bhp_arrivals")}
    row = fusion_row(StudyResult(res.table, metrics, res.params))
    assert row["bhp_coverage_2sigma"] == coverage(res.table, "bhp")
    assert row["n_bhp_arrivals"] == 3


def test_compare_fusion_passes_one_cache_to_every_run(monkeypatch):
    """Every mode's run gets the same cache dict (so a high-fidelity well is recorded once) and its own fusion."""
    import mpdlib.studies.estimation as est
    seen = []
    real = est.run_study

    def spy(*, cache=None, **params):
        seen.append((params["fusion"], cache))
        return real(**params)

    monkeypatch.setattr(est, "run_study", spy)
    cache = {}
    res = compare_fusion(dict(system="agr", t_end_s=60.0, bhp_interval_s=10.0, bhp_delay_s=10.0),
                         modes=("rollback", "pseudo"), cache=cache)
    assert list(res) == ["rollback", "pseudo"]
    assert [m for m, _ in seen] == ["rollback", "pseudo"] and all(c is cache for _, c in seen)


def test_compare_fusion_refusals():
    with pytest.raises(ValueError, match=r"params holds fusion = 'drop'; compare_fusion sets it per mode"):
        compare_fusion({**SHORT, "fusion": "drop"})
    with pytest.raises(ValueError, match=r"fusion = 'smooth' is not allowed; choose one of"):
        compare_fusion(SHORT, modes=("rollback", "smooth"))
    with pytest.raises(ValueError, match=r"names a mode twice"):
        compare_fusion(SHORT, modes=("pseudo", "pseudo"))
    with pytest.raises(ValueError, match=r"modes = \[\]"):
        compare_fusion(SHORT, modes=())
    with pytest.raises(ValueError, match=r"must be a dict"):
        compare_fusion([("system", "agr")])


# ---------------------------------------------------------------- the table helpers by hand
def test_arrival_jumps_and_ramp_down_by_hand():
    nan = float("nan")
    tab = {"bhp_est_bar": np.array([100.0, 100.5, 100.0, 104.0, 104.5, 104.5]),
           "bhp_meas_bar": np.array([nan, nan, nan, 103.0, nan, nan]),
           "q_in_lpm": np.array([1000.0, 1000.0, 600.0, 200.0, 200.0, 500.0])}
    ja, jo = arrival_jumps(tab)
    assert ja == 4.0 and jo == pytest.approx((0.5 + 0.5 + 0.5 + 0.0) / 4)
    np.testing.assert_array_equal(ramp_down_steps(tab), [False, False, True, True, False, False])
    tab["q_in_lpm"] = np.full(6, 800.0)
    assert not ramp_down_steps(tab).any()
    tab["bhp_meas_bar"] = np.full(6, nan)
    assert math.isnan(arrival_jumps(tab)[0])


# ---------------------------------------------------------------- thesis_features / best_match, hand-made rows
def row(ratio=5.0, h=-1.0, rho=1.0, steady=0.1, **kw):
    r = {k: float("nan") for k in ROW_KEYS}
    r.update(bhp_jump_ratio=ratio, h_err_final_m=h, rho_err_final_kgm3=rho, bhp_max_steady_bar=steady,
             bhp_coverage_2sigma=0.95, bhp_std_mean_bar=0.2, n_bhp_arrivals=100, n_rollbacks=0)
    r.update(kw)
    return r


def test_thesis_features():
    f = thesis_features(row())
    assert list(f) == list(FEATURES)
    assert all(v["match"] for v in f.values())
    assert f["h_too_low"]["value"] == -1.0 and f["h_too_low"]["label"] == "h estimated too low"
    f = thesis_features(row(ratio=3.0, h=0.0, rho=0.0, steady=0.5))      # the bounds themselves do not match
    assert not any(v["match"] for v in f.values())
    f = thesis_features(row(ratio=float("nan"), h=float("nan"), rho=2.0, steady=float("nan")))
    assert [v["match"] for v in f.values()] == [False, False, True, False]
    assert math.isnan(f["arrival_corrections"]["value"])


def test_best_match():
    res = {"rollback": row(h=1.0, rho=-1.0), "drop": row(ratio=0.6, steady=2.0), "fresh": row(),
           "pseudo": row(steady=6.7)}
    b = best_match(res)
    assert b["modes"] == ["fresh"] and b["n_matched"] == 4 and b["n_features"] == 4
    assert b["counts"] == {"rollback": 2, "drop": 2, "fresh": 4, "pseudo": 3}
    b = best_match({"rollback": row(), "fresh": row(), "drop": row(ratio=1.0)})
    assert b["modes"] == ["rollback", "fresh"] and b["n_matched"] == 4
    with pytest.raises(ValueError, match=r"results = \{\}"):
        best_match({})


# ---------------------------------------------------------------- the page
HAND = {"rollback": row(ratio=3.1041, h=0.0586, rho=-0.00264, steady=0.0746, bhp_coverage_2sigma=1.0,
                        bhp_std_mean_bar=0.06796, bhp_rmse_bar=0.109967),
        "fresh": row(ratio=3.9536, h=-0.8049, rho=0.3369, steady=0.4596, bhp_coverage_2sigma=0.31729,
                     bhp_std_mean_bar=0.05841),
        "pseudo": row(ratio=12.22, h=-52.79, rho=21.23, steady=6.696, bhp_coverage_2sigma=0.0123456,
                      bhp_std_mean_bar=0.018784, bhp_rmse_bar=12345.6)}


def test_fusion_table():
    md = fusion_table(HAND)
    lines = md.splitlines()
    assert len(lines) == 2 + 3
    assert lines[0].startswith("| fusion | BHP RMSE [bar] |")
    assert "nan" not in md.lower() and "—" in md                  # the ramp-down column has no number here
    assert "| `pseudo` | 12300 |" in md                           # 3 significant digits, no exponent
    assert "| 0.0123 |" in md and "| 0.11 |" in md
    assert lines[2].endswith("| 2 of 4 |") and lines[3].endswith("| 4 of 4 |") and lines[4].endswith("| 3 of 4 |")


def test_fusion_text_every_number_from_the_results():
    text = fusion_text(HAND, "design")
    assert text.startswith("Against the design model, `fresh` matches the thesis's description")
    assert "4 of 4 features" in text and "`rollback` 2" in text and "`pseudo` 3" in text
    assert "h estimated too low (-0.805 m)" in text and "(3.95×)" in text
    assert "at a fraction 0.0123 of the steps" in text and "a consistent filter 0.954" in text
    allowed = {"6.4", "2", "4"}                                   # section 6.4, "±2σ", "of 4 features"
    for r in HAND.values():
        allowed |= {f"{v:.3g}" for v in r.values() if isinstance(v, float) and math.isfinite(v)}
    allowed |= {str(c) for c in best_match(HAND)["counts"].values()} | {"0.954"}
    for num in re.findall(r"-?\d+(?:\.\d+)?(?:e[+-]\d+)?", text):
        assert num in allowed, num
    # a tie, and no pseudo run: no coverage sentence
    tie = fusion_text({"rollback": HAND["fresh"], "fresh": HAND["fresh"]}, "wellsim")
    assert tie.startswith("Against the high-fidelity well, `rollback` and `fresh` match equally")
    assert "consistent filter" not in tie
    assert "the thesis's own filter" in text and "the thesis's own filter" in tie     # whose runs these are
    with pytest.raises(ValueError, match=r"plant = 'rig' is not allowed"):
        fusion_text(HAND, "rig")
