"""mpdlib.analysis.frictionsummary on a hand-made fit_family result."""

import numpy as np
import pytest

from mpdlib.analysis.frictionsummary import chapter_metrics, headline


def _result(q, friction):
    return {"samples": {"q_lpm": np.array(q), "friction_bar": np.array(friction)},
            "fits": {"linear": {"names": ["F_a"], "theta": [3.4e7], "curve_bar": np.zeros(len(q)),
                                "max_above_bar": 0.5}}}


def test_headline_by_hand():
    h = headline(_result([0.0, 5.0, 10.0, 990.0, 1100.0], [0.0, 2.0, 2.1, 5.7, 6.0]))
    assert h["friction_ref_bar"] == 5.7                       # nearest sample to 1000 l/min
    assert h["F_a"] == pytest.approx(5.7e5 / (1000 / 60000), rel=1e-14)
    assert h["first_flow_lpm"] == 5.0 and h["jump_bar"] == 2.0
    with pytest.raises(ValueError, match="no flow above 0"):
        headline(_result([0.0, 0.0], [0.0, 0.0]))
    with pytest.raises(ValueError, match="q_ref_lpm"):
        headline(_result([0.0, 5.0], [0.0, 1.0]), q_ref_lpm=0.0)


def test_chapter_metrics_drop_the_curves():
    m = chapter_metrics({"agr": _result([0.0, 5.0, 1000.0], [0.0, 2.0, 5.68])})
    assert m["agr"]["friction_at_1000_lpm_bar"] == 5.68 and m["agr"]["jump_at_first_flow_bar"] == 2.0
    assert m["agr"]["fits"]["linear"] == {"names": ["F_a"], "theta": [3.4e7], "max_above_bar": 0.5}


def test_linear_rank_counts_from_the_best():
    r = _result([0.0, 5.0, 1000.0], [0.0, 2.0, 5.68])
    assert headline(r)["linear_rank"] == 1                     # alone in its family
    r["fits"].update(affine={"max_above_bar": 0.1}, quadratic={"max_above_bar": 0.9})
    assert headline(r)["linear_rank"] == 2
    r["fits"]["quadratic"]["max_above_bar"] = 0.2
    assert headline(r)["linear_rank"] == 3                     # the worst of three
