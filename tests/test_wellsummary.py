"""mpdlib.analysis.wellsummary: the well's parameters, steady profiles and circulation pressures."""

import numpy as np
import pytest

from mpdlib.analysis import wellsummary as ws
from mpdlib.plant.wellsim import rheology as rh
from mpdlib.units import lpm_to_m3s

Q = lpm_to_m3s(1000.0)


def test_well_parameters_by_hand():
    P = ws.well_parameters(n_cells=40)
    assert [f for _, f, _, _ in P["geometry"]][:3] == ["pump_depth", "total_depth", "riser_area"]
    assert len(P["geometry"]) == 13 and all(t in ws.GEOMETRY_TEXT.values() for t, *_ in P["geometry"])
    sec = P["sections"]
    # the string runs from the rig to the bit, the annulus from the pump to the bit, without gaps
    string = [r for r in sec if r[0] == "drill string"]
    ann = [r for r in sec if r[0] == "annulus"]
    assert string[0][1] == 0.0 and string[-1][2] == 9220.0 and ann[0][1] == 2150.0 and ann[-1][2] == 9220.0
    assert all(a[2] == b[1] for a, b in zip(ann[:-1], ann[1:]))
    assert sec[-1] == ("riser (static column)", 30.0, 2150.0, 0.652, None)
    assert string[0][3] == pytest.approx(np.pi / 4 * 0.1214 ** 2, rel=1e-14)
    v = P["values"]
    assert v["n_string"] + v["n_annulus"] == 40
    assert v["dz_string"] * v["n_string"] == pytest.approx(9220.0, rel=1e-12)
    assert v["volume_riser"] == pytest.approx(0.652 * 2120.0, rel=1e-12)
    assert v["wave_transit_agr"] == pytest.approx((2 * 9220 - 2150) / P["muds"]["agr"].sound_speed, rel=1e-12)
    assert v["T_bit"] == pytest.approx(4.0 + 0.03 * (9220 - 2150), rel=1e-12)
    assert P["pumps"][0] == ("main pump", pytest.approx(2000.0), pytest.approx(1000.0))


@pytest.fixture(scope="module")
def agr_profiles():
    return ws.steady_profiles("agr", 40, Q)


def test_steady_profiles(agr_profiles):
    p = agr_profiles
    m = p["mud"]
    assert p["h"] == 2120.0
    assert p["steady"]["q_in"] == Q and p["static"]["q_in"] == 0.0
    assert p["z"][0] > p["z"][-1] and p["z"][-1] > 2150.0           # annulus cells from the bit up
    assert np.allclose(p["compression_pct"], 100 * (p["p"] - m.p_ref) / m.beta, rtol=1e-14)
    assert np.allclose(p["thermal_pct"], -100 * m.alpha * (p["T"] - 20.0), rtol=1e-14)
    # near the bit the mud is compressed and expanded by several percent, nearly cancelling
    assert 7.0 < p["compression_pct"][0] < 8.0 and -8.0 < p["thermal_pct"][0] < -7.0
    assert p["profile"]["p_annulus"][0] == p["steady"]["bhp"]
    assert p["profile_rest"]["p_annulus"][0] == p["static"]["bhp"]
    with pytest.raises(ValueError, match="q = -1"):
        ws.steady_profiles("agr", 40, -1.0)


def test_circulation_pressures_against_the_api_friction(agr_profiles):
    """Nozzle loss by Bernoulli, annulus friction by the API gradient at pit density (bar)."""
    c = ws.circulation_pressures(agr_profiles)
    m, rho = agr_profiles["mud"], agr_profiles["mud"].rho_ref
    assert c["nozzle_bar"] == pytest.approx(rho * Q ** 2 / (2 * 0.95 ** 2 * 3.8e-4 ** 2) / 1e5, rel=5e-3)
    sections = ((2150.0, 5500.0, 0.1756, np.pi / 4 * (0.3153 ** 2 - 0.1397 ** 2)),
                (5500.0, 9020.0, 0.1715, np.pi / 4 * (0.3112 ** 2 - 0.1397 ** 2)),
                (9020.0, 9220.0, 0.108, np.pi / 4 * (0.3112 ** 2 - 0.2032 ** 2)))
    api = sum((z2 - z1) * rh.pressure_gradient(Q / A, rho, Dh, 1, m.tau_y, m.K, m.n) for z1, z2, Dh, A in sections)
    assert c["annulus_friction_bar"] == pytest.approx(api / 1e5, rel=0.05)
    assert 30.0 < c["string_friction_bar"] < 80.0
    assert c["standpipe_bar"] - c["standpipe_rest_bar"] == pytest.approx(
        c["nozzle_bar"] + c["annulus_friction_bar"] + c["string_friction_bar"] + c["dsv_bar"]
        - agr_profiles["dsv_crack"] / 1e5, rel=1e-12)
    # the open DSV: its cracking pressure plus 1 bar at 1000 l/min
    assert c["dsv_bar"] == pytest.approx(agr_profiles["dsv_crack"] / 1e5 + (Q / (1000 / 60000)) ** 2, rel=1e-12)


def test_calibration_summary_targets_by_hand():
    c = ws.calibration_summary("agr", n_cells=40)
    assert c["friction_target_bar"] == pytest.approx(3.41e7 * 1000 / 60000 / 1e5, rel=1e-12)   # 5.6833 bar
    assert c["q_ref_lpm"] == pytest.approx(1000.0) and c["bhp_target_bar"] == 1670.0
    assert c["report"]["F_a"] == pytest.approx(3.41e7, rel=1e-3)          # the calibration grid hits it
    assert c["report_grid"]["F_a"] == pytest.approx(3.41e7, rel=0.02)
    assert set(c["metrics"]) == {"calibration_bhp_agr_bar", "calibration_F_a_agr", "calibration_friction_agr_bar"}
    row = ws.calibration_row(c)
    assert len(row) == len(ws.CALIBRATION_COLUMNS) and row[0] == 2120.0 and row[1] == 1670.0
    assert row[4] == c["report"]["F_a"] and row[-1] == c["report"]["rho_a"]
