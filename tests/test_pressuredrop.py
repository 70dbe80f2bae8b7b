"""mpdlib.analysis.pressuredrop: the simplified model's pressure drop against the high-fidelity well."""

import numpy as np
import pytest

from mpdlib.analysis import pressuredrop as pdrop
from mpdlib.params import WellParams

Q1000 = 1000.0 / 60000.0


def test_simplified_pressures_by_hand():
    # AGR, h = 2120 m: 30 m of seawater, 2120 m of riser mud and the well below the pump
    p_out, bhp = pdrop.simplified_pressures("agr", 1850.0, 3.41e7, 2120.0, 1000.0)
    assert p_out == pytest.approx(1000 * 9.81 * 30 + 1850 * 9.81 * 2120 + 1e5, rel=1e-14)
    assert bhp == pytest.approx(1000 * 9.81 * 30 + 1e5 + 1850 * 9.81 * 9190 + 3.41e7 * Q1000, rel=1e-14)
    p_out, bhp = pdrop.simplified_pressures("ors", 1880.0, 1.3e8, 2020.0, 0.0)      # air: no column above
    assert p_out == pytest.approx(1880 * 9.81 * 2020 + 1e5, rel=1e-14)
    assert bhp == pytest.approx(1e5 + 1880 * 9.81 * 9090, rel=1e-14)


def test_simplified_profile_ends():
    z, p = pdrop.simplified_profile("agr", 1850.0, 3.41e7, 2120.0, 1000.0)
    assert z[0] == 0.0 and z[-1] == 9220.0 and 30.0 in z and 2150.0 in z
    assert p[0] == 1e5
    assert p[z == 30.0][0] == pytest.approx(1e5 + 1000 * 9.81 * 30, rel=1e-14)
    assert p[-1] == pytest.approx(pdrop.simplified_pressures("agr", 1850.0, 3.41e7, 2120.0, 1000.0)[1], rel=1e-14)


def test_high_fidelity_decomposition_at_rest():
    """The density is linear in p and T, so at rest the well's BHP is the pit-density column plus
    the compression and thermal parts, to the trapezoidal error of the profile."""
    r = pdrop.high_fidelity_steady("agr", 2120.0, 0.0, n_cells=20)
    well = WellParams()
    pit_column = well.p0 + well.rho_w * well.g * 30.0 + r["rho_pit"] * well.g * (9220.0 - 30.0)
    assert r["comp_bar"] > 50.0 and r["temp_bar"] < -30.0          # both large, of opposite sign
    assert (r["out"]["bhp"] - pit_column) / 1e5 == pytest.approx(r["comp_bar"] + r["temp_bar"], abs=0.05)
    assert r["z_mud"][0] == pytest.approx(30.0) and r["z_mud"][-1] == 9220.0
    with pytest.raises(ValueError, match="q_lpm"):
        pdrop.high_fidelity_steady("agr", 2120.0, -5.0)


@pytest.fixture(scope="module")
def curves():
    return {s: pdrop.pressure_drop_curves(s, h, [0.0, 50.0, 500.0, 1000.0], n_cells=20)
            for s, h in (("agr", 2120.0), ("ors", 2020.0))}


def test_pressure_drop_curves(curves):
    for s, cv in curves.items():
        assert set(pdrop.CURVE_KEYS) <= set(cv) and cv["system"] == s
        assert cv["fric_hifi"][0] == 0.0 and np.all(np.diff(cv["fric_hifi"]) > 0)
        assert abs(cv["bhp_fit"][0] - cv["bhp_hifi"][0]) < 1e-6     # the fitted rho_a is exact at rest
        assert cv["F_a"] == {"agr": 3.41e7, "ors": 1.3e8}[s]
        assert cv["bhp_pit"][-1] - cv["bhp_pit"][0] == pytest.approx(cv["F_a"] * Q1000 / 1e5, rel=1e-9)
        rows = pdrop.flow_table(cv)
        assert len(rows) == 4 and rows[-1][0] == 1000.0 and rows[0][5] == 0.0
    with pytest.raises(ValueError, match="flows_lpm"):
        pdrop.pressure_drop_curves("agr", 2120.0, [])


def test_summary_and_decomposition(curves):
    s = pdrop.summary(curves["agr"], 900.0)                       # nearest sampled flow: 1000
    assert s["q_lpm"] == 1000.0
    assert s["max_abs_dbhp_fitted_above_80_bar"] <= s["max_abs_dbhp_fitted_bar"]
    total, comp, temp, fric, rest = pdrop.decomposition(s)
    assert total == pytest.approx(comp + temp + fric + rest, abs=1e-12)
    assert abs(rest) < 0.3 * abs(total)                           # the three parts explain the error
    side = pdrop.side_numbers(curves["agr"], s, 1000.0)
    assert side["bhp_per_metre_bar"] == pytest.approx((s["rho_fitted"] - 1000.0) * 9.81 / 1e5, rel=1e-14)
    o = pdrop.summary(curves["ors"], 1000.0)
    assert pdrop.side_numbers(curves["ors"], o, 1000.0)["bhp_per_metre_bar"] == pytest.approx(
        o["rho_fitted"] * 9.81 / 1e5, rel=1e-14)
    assert np.isnan(pdrop.summary({k: (v[:2] if k in pdrop.CURVE_KEYS else v) for k, v in curves["agr"].items()},
                                  0.0)["max_abs_dbhp_fitted_above_80_bar"])


def test_profile_comparison(curves):
    c = pdrop.profile_comparison("agr", curves["agr"], 1000.0, n_cells=20)
    # at the bit: simplified (mud log) minus high-fidelity BHP, as in the curves
    assert c["difference"][0] / 1e5 == pytest.approx(curves["agr"]["bhp_pit"][-1] - curves["agr"]["bhp_hifi"][-1],
                                                      abs=1e-6)
    assert c["surface_depth"] == 30.0 and c["pump_depth"] == 2150.0
