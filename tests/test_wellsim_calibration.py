"""The calibrated mud sets reproduce the thesis's pressure levels and friction factors.

:func:`~mpdlib.analysis.wellsummary.calibration_summary` is what the well-model chapter's
calibration table shows: the report on the calibration grid (200 volumes) and on the
chapter's grid.
"""

import pytest

from mpdlib.analysis.wellsummary import calibration_summary
from mpdlib.units import bar_to_pa
from mpdlib.plant.wellsim import get_mud
from mpdlib.plant.wellsim.calibration import BHP_TARGET, FA_TARGET, calibrate_mud


@pytest.mark.parametrize("system, fa_lo, fa_hi", [("agr", 5.0, 6.0), ("ors", 19.0, 23.0)])
def test_calibration_targets(system, fa_lo, fa_hi):
    cal = calibration_summary(system, n_cells=100)
    assert cal["F_a_target"] == FA_TARGET[system]
    assert cal["friction_target_bar"] == pytest.approx(FA_TARGET[system] * 1000 / 60000 / 1e5, rel=1e-12)
    assert cal["bhp_target_bar"] == 1670.0
    for rep in (cal["report_grid"], cal["report"]):            # 100 and 200 volumes
        assert 1660.0 < rep["bhp_ref_bar"] < 1680.0
        assert fa_lo < rep["friction_ref_bar"] < fa_hi
        assert rep["F_a"] == pytest.approx(FA_TARGET[system], rel=0.01)
        assert rep["bhp_ref"] == pytest.approx(BHP_TARGET, abs=bar_to_pa(0.1))
    assert cal["metrics"][f"calibration_bhp_{system}_bar"] == cal["report"]["bhp_ref_bar"]
    # the mean annulus density is near the thesis's initial estimate (1850 AGR, 1880 ORS)
    assert abs(cal["report"]["rho_a"] - {"agr": 1850.0, "ors": 1880.0}[system]) < 15.0


@pytest.mark.parametrize("system", ["agr", "ors"])
def test_hard_coded_muds_are_the_calibration(system):
    fitted = calibrate_mud(system, n_cells=200)
    mud = get_mud(system)
    assert fitted.rho_ref == pytest.approx(mud.rho_ref, abs=0.01)
    assert fitted.K == pytest.approx(mud.K, rel=1e-4)
