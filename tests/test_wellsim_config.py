"""Bad configuration is refused with a ValueError naming the field; fluid and geometry basics."""

import numpy as np
import pytest

from mpdlib.plant.wellsim import (Mud, PumpSpec, TemperatureProfile, WellGeometry, WellSimConfig, WellSimulator,
                            agr_mud, get_mud, ors_mud)
from mpdlib.plant.wellsim.plant import OUTPUT_KEYS, WellSimPlant
from mpdlib.units import lpm_to_m3s


@pytest.mark.parametrize("field, value", [
    ("total_depth", -100.0), ("pump_depth", -1.0), ("pump_depth", 9500.0), ("riser_area", 0.0),
    ("riser_area", float("nan")), ("casing_id", 0.0), ("casing_shoe_depth", 1000.0),
    ("casing_shoe_depth", 9300.0), ("hole_diameter", -0.2), ("pipe_id", 0.15), ("pipe_od", 0.4),
    ("bha_length", 8000.0), ("bha_id", 0.3), ("bha_od", 0.35), ("nozzle_area", 0.0), ("nozzle_cd", 1.2),
])
def test_bad_geometry(field, value):
    with pytest.raises(ValueError, match=field):
        WellGeometry(**{field: value})


def test_geometry_with_refuses_unknown_names():
    with pytest.raises(ValueError, match="unknown geometry field"):
        WellGeometry().with_(depth=1.0)
    assert WellGeometry().with_(total_depth=8000.0).total_depth == 8000.0


@pytest.mark.parametrize("field, value", [
    ("rho_ref", 0.0), ("beta", -1e9), ("alpha", -1e-4), ("tau_y", -1.0), ("K", 0.0), ("n", 0.0),
    ("n", 1.5), ("T_ref", float("inf")),
])
def test_bad_mud(field, value):
    kw = dict(name="x", rho_ref=1800.0, beta=2e9, alpha=4e-4, tau_y=2.0, K=0.3, n=0.7)
    kw[field] = value
    with pytest.raises(ValueError, match=field):
        Mud(**kw)


@pytest.mark.parametrize("field, value", [
    ("t_surface", 100.0), ("t_seabed", -10.0), ("seabed_depth", 0.0), ("gradient", -0.01)])
def test_bad_temperature(field, value):
    with pytest.raises(ValueError, match=field):
        TemperatureProfile(**{field: value})


@pytest.mark.parametrize("field, value", [
    ("p0", -1.0), ("rho_w", 0.0), ("g", 0.0), ("q_eps", 0.0), ("substeps", 0), ("substeps", 1.5),
    ("geometry", "deep"), ("main_pump", 3.0)])
def test_bad_config(field, value):
    with pytest.raises(ValueError, match=field):
        WellSimConfig(**{field: value})


def test_bad_pump_spec():
    with pytest.raises(ValueError, match="q_max"):
        PumpSpec(q_max=-1.0)
    with pytest.raises(ValueError, match="rate_max"):
        PumpSpec(rate_max=0.0)
    assert PumpSpec(rate_max=None).rate_max is None


def test_bad_simulator_arguments():
    with pytest.raises(ValueError, match="system"):
        WellSimulator("mpd")
    with pytest.raises(ValueError, match="mud"):
        WellSimulator("agr", mud="wbm")
    with pytest.raises(ValueError, match="mud"):
        get_mud("xyz")
    with pytest.raises(ValueError, match="n_cells"):
        WellSimulator("agr", n_cells=2)
    for h in (0.0, 2150.0, -5.0, 3000.0, float("nan")):
        with pytest.raises(ValueError, match=r"\bh\b"):
            WellSimulator("ors", h0=h)
    with pytest.raises(ValueError, match="config"):
        WellSimulator("agr", config=WellGeometry())
    with pytest.raises(ValueError, match="q_in"):
        WellSimulator("agr", n_cells=20).friction_curve([-1.0])


def test_density_form_and_inverse():
    mud = agr_mud()
    assert mud.density(mud.p_ref, mud.T_ref) == mud.rho_ref
    p, T = 1.2e8, 150.0
    rho = mud.density(p, T)
    assert rho == pytest.approx(mud.rho_ref * (1 + (p - mud.p_ref) / mud.beta - mud.alpha * (T - mud.T_ref)))
    assert mud.pressure(rho, T) == pytest.approx(p, rel=1e-12)
    assert 1000.0 < mud.sound_speed < 1500.0 and 1000.0 < ors_mud().sound_speed < 1500.0


def test_temperature_profile():
    t = TemperatureProfile()
    assert t(0.0) == t.t_surface and t(t.seabed_depth) == pytest.approx(4.0)
    assert t(9220.0) == pytest.approx(4.0 + 0.03 * (9220.0 - 2150.0))
    z = np.linspace(0, 9220, 50)
    assert np.allclose(t(z), [t.at(zi) for zi in z])


def test_mud_sets_differ():
    a, o = get_mud("agr"), get_mud("ors")
    assert a.name == "agr" and o.name == "ors"
    assert o.tau_y > a.tau_y and o.alpha > a.alpha and o.beta < a.beta


def test_plant_adapter():
    plant = WellSimPlant("ors", n_cells=30)
    assert plant.system == "ors"
    q = lpm_to_m3s(500.0)
    o = plant.reset(q, q + lpm_to_m3s(50.0), lpm_to_m3s(50.0))
    assert set(OUTPUT_KEYS) <= set(o) and o["t"] == 0.0
    o2 = plant.step(1.0, q, q, 0.0)
    assert set(OUTPUT_KEYS) <= set(o2) and o2["t"] == 1.0
    for k in ("sat_in", "sat_out", "sat_fill"):
        assert isinstance(o2[k], bool)
    assert np.isnan(o2["fqref"])    # the well has no linear friction factor to report
    for k in set(OUTPUT_KEYS) - {"sat_in", "sat_out", "sat_fill", "fqref"}:
        assert np.isfinite(o2[k])
    # reset returns to the initial level and time
    o3 = plant.reset(q, q)
    assert o3["t"] == 0.0 and o3["h"] == o["h"]
    with pytest.raises(ValueError, match="colour"):
        WellSimPlant("agr", n_cells=30, colour="red")
    assert WellSimPlant("agr", n_cells=30, substeps=3).sim.config.substeps == 3
