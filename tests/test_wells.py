"""Well files (mpdlib.wells): loading, defaults, refusals, and one well feeding both plants."""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.model.friction import Linear
from mpdlib.model.simplified import SimplifiedModel
from mpdlib.params import RECONSTRUCTED_TRUTH, THESIS_INITIAL_ESTIMATE, WellParams
from mpdlib.plant.wellsim import WellSimConfig, get_mud
from mpdlib.plant.wellsim.simulator import WellSimulator
from mpdlib.studies import build
from mpdlib.studies.estimation import StudyConfig, run_study
from mpdlib.wells import FIELDS, WellSpec, load_well, shipped
from mpdlib.wells.derive import linear_friction, mean_density
from mpdlib.wells.fann import herschel_bulkley


def write(tmp_path, text, name="w.yml"):
    p = tmp_path / name
    p.write_text(text)
    return p


# --------------------------------------------------------------------------- the thesis's well
def test_the_thesis_file_is_the_librarys_thesis_well():
    w = load_well("thesis")
    assert w.design() == WellParams()
    assert w.wellsim_config() == WellSimConfig()
    for s in ("agr", "ors"):
        assert w.mud(s) == get_mud(s)
        est, tru = THESIS_INITIAL_ESTIMATE[s], RECONSTRUCTED_TRUTH[s]
        assert (w.level(s, "estimate"), w.value("estimate_rho_kgm3", s), w.value("estimate_fa", s)) == \
               (est.h, est.rho_a, est.F_a)
        assert (w.level(s), w.value("truth_rho_kgm3", s), w.value("truth_fa", s)) == (tru.h, tru.rho_a, tru.F_a)


def test_a_missing_field_takes_its_stated_default(tmp_path):
    w = load_well(write(tmp_path, "name: mine\ntotal_depth_m: 7000\n"))
    d = WellSpec.defaults()
    assert w.total_depth_m == 7000.0 and w.name == "mine"
    assert all(getattr(w, f) == d[f] for f in FIELDS if f not in ("name", "total_depth_m"))
    assert w.estimate_fa is None and w.truth_rho_kgm3 is None      # derived, not the thesis's tables


def test_shipped_wells_load_with_a_reason_and_a_source():
    assert {"thesis", "high-friction", "shallow-water"} <= set(shipped())
    for name in shipped():
        w = load_well(name)
        assert w.name == name and len(w.description) > 80 and len(w.source) > 40


def test_overrides_change_single_fields_and_are_cached():
    w = load_well("thesis", {"total_depth_m": 6000.0, "pump_depth_m": 1500.0})
    assert (w.total_depth_m, w.pump_depth_m, w.design().d, w.geometry().pump_depth) == (6000.0, 1500.0, 6000.0, 1500.0)
    assert w.level("agr") == 1480.0       # the mud surface stays 20 m below the rig
    assert load_well("thesis", {"total_depth_m": 6000.0, "pump_depth_m": 1500.0}) is w
    assert load_well(w) is w and load_well(w, {"nozzle_cd": 0.9}).nozzle_cd == 0.9


def test_fann_readings_give_the_api_rp_13d_herschel_bulkley_parameters():
    # hand-worked: tau_y = 2*6 - 7 = 5 deg; n = 3.32 log10(55/33) = 0.73654; K = 33 / 511^n deg
    tau_y, K, n = herschel_bulkley({"r600": 60, "r300": 38, "r200": 30, "r100": 21, "r6": 7, "r3": 6})
    assert tau_y == pytest.approx(5 * 0.511)
    assert n == pytest.approx(3.32 * np.log10(55 / 33), rel=1e-12)
    assert K == pytest.approx(33 / 511 ** n * 0.511, rel=1e-12)
    m = load_well("shallow-water").mud("agr")
    assert (m.tau_y, m.K, m.n) == pytest.approx((tau_y, K, n)) and m.rho_ref == 1450.0


BAD = [
    ("pump_depth_m: -5", r"pump_depth_m = -5 m is out of range; allowed range \(0, inf\] m"),
    ("total_depth_m: 2000", r"pump_depth_m = 2150 m must lie above total_depth_m = 2000 m"),
    ("casing_shoe_m: 9500", r"casing_shoe_m = 9500 m is out of range; allowed range \(2150, 9220\] m"),
    ("casing_shoe_m: 1000", r"casing_shoe_m = 1000 m is out of range"),
    ("pipe_id_m: 0.2", r"pipe_id = 0.2 m \(must lie inside \(0, pipe_od\)\)"),
    ("pipe_od_m: 0.35", r"pipe_od = 0.35 m \(must be smaller than casing_id and hole_diameter\)"),
    ("nozzle_cd: 1.5", r"nozzle_cd = 1.5 is out of range; allowed range \(0, 1\]"),
    ("riser_fluid_density_kgm3: 100", r"riser_fluid_density_kgm3 = 100 kg/m\^3 is out of range"),
    ("mud_density_kgm3: {agr: 5000}", r"mud_density_kgm3.agr = 5000 kg/m\^3 is out of range; allowed range \[500, 3000\]"),
    ("mud_density_kgm3: {abc: 1800}", r"needs the keys agr and/or ors, not \['abc'\]"),
    ("mud_n: 1.4", r"mud_n = 1.4 is out of range; allowed range \(0, 1\]"),
    ("mud_fann: {r600: 60, r300: 38}", r"Fann readings: unknown \[\], missing \['r200', 'r100', 'r6', 'r3'\]"),
    ("mud_fann: {r600: 30, r300: 38, r200: 30, r100: 21, r6: 7, r3: 6}", r"r300 = 38 exceeds r600 = 30"),
    ("mud_fann: {r600: 60, r300: 38, r200: 30, r100: 21, r6: 7, r3: 6}\nmud_n: 0.5",
     r"mud_fann is given together with \['mud_n'\]"),
    ("mud_surface_depth_m: 3000", r"mud_surface_depth_m = 3000 m puts the riser mud level outside the riser"),
    ("estimate_surface_depth_m: {agr: -1}", r"estimate_surface_depth_m.agr = -1 m is out of range"),
    ("system: pqr", r"system = 'pqr' is not allowed; choose one of \['agr', 'ors'\]"),
    ("colour: red", r"unknown well field name\(s\) \['colour'\]; known names are"),
    ("pump_q_max_lpm: abc", r"pump_q_max_lpm = 'abc' is not a real number"),
    ("geothermal_gradient_k_per_m: 0.5", r"geothermal_gradient_k_per_m = 0.5 K/m is out of range"),
    ("- just\n- a list", r"expected a mapping of field: value, got list"),
    ("total_depth_m: [1, 2", r"not valid YAML"),
]


@pytest.mark.parametrize("text, message", BAD, ids=[b[0].split(":")[0][:30] for b in BAD])
def test_a_bad_well_file_is_refused_naming_file_field_value_and_range(tmp_path, text, message):
    p = write(tmp_path, text + "\n")
    with pytest.raises(ValueError, match=message) as err:
        load_well(p)
    assert str(p) in str(err.value)


def test_unknown_names_and_files_are_refused(tmp_path):
    with pytest.raises(ValueError, match=r"well = 'atlantis' is neither a shipped well \[.*'thesis'.*\] nor a YAML"):
        load_well("atlantis")
    with pytest.raises(ValueError, match=r"well file .*nothere.yml: not found"):
        load_well(tmp_path / "nothere.yml")
    with pytest.raises(ValueError, match=r"well overrides for .*thesis.yml: unknown well field name\(s\) \['depth'\]"):
        load_well("thesis", {"depth": 6000})
    with pytest.raises(ValueError, match=r"system = 'ors': well 'shallow-water' is an AGR well"):
        run_study(well="shallow-water", system="ors", t_end_s=10.0)


def test_yaml_exponents_without_a_dot_are_numbers(tmp_path):
    assert load_well(write(tmp_path, "mud_bulk_modulus_pa: 2e9\n")).mud_bulk_modulus_pa == 2e9


# --------------------------------------------------------------------------- one well feeds everything
def test_the_well_reaches_both_plants_and_the_design_model():
    over = {"total_depth_m": 6000.0, "pump_depth_m": 1500.0}
    cfg = StudyConfig(plant="wellsim", well_overrides=over, wellsim_cells=30, t_end_s=1.0)
    w = build.well(cfg)
    assert (w.d, w.h_r) == (6000.0, 1500.0)
    sim = build.plant(cfg, w, None).sim
    assert (sim.d, sim.h_r, sim.h) == (6000.0, 1500.0, 1480.0)
    # the well at rest is that well: its BHP is the hydrostatic BHP of eq. 3.4 with its own mean density
    rest = sim.steady_state(0.0, 0.0, 0.0, h=1480.0)
    eq34 = SimplifiedModel("agr", w, Linear()).hydrostatic_bhp(np.array([1480.0, rest["rho_a_hyd"]]))
    assert rest["bhp"] == pytest.approx(eq34, rel=1e-9)
    thesis = WellSimulator("agr", n_cells=30, h0=2130.0).steady_state(0.0, 0.0, 0.0)["bhp"]
    assert rest["bhp"] < 0.7 * thesis                       # 6000 m, not 9220 m
    assert abs(rest["rho_a_hyd"] - mean_density(load_well("thesis", over), "agr")) < 5.0
    design = build.plant(cfg.replace(plant="design", wellsim_cells=100), w, np.random.default_rng(1))
    assert design.model.well.d == 6000.0 and design.x[0] == 1480.0


def test_a_well_with_other_pump_limits_scales_the_profile_and_the_pumps(tmp_path):
    p = write(tmp_path, "pump_q_max_lpm: 3000\n")
    cfg = StudyConfig(plant="wellsim", well=str(p), wellsim_cells=20, t_end_s=1.0)
    prof = build.profile(cfg, build.well(cfg))
    assert units.m3s_to_lpm(prof.at(900.0)[0]) == pytest.approx(2250.0)    # the 1500 l/min plateau x 1.5
    assert build.plant(cfg, build.well(cfg), None).sim.config.main_pump.q_max == pytest.approx(units.lpm_to_m3s(3000))


def test_a_shallow_well_the_thesis_code_refused_runs_on_both_plants():
    """700 m of water: the fixed levels (2120-2130 m) of the thesis-only code lay above its riser."""
    for plant in ("design", "wellsim"):
        r = run_study(well="shallow-water", plant=plant, t_end_s=600.0, bhp_interval_s=30.0, bhp_delay_s=30.0,
                      **({"wellsim_cells": 30} if plant == "wellsim" else {}))
        assert r.well["pump_depth_m"] == 700.0 and r.table["h_true_m"][0] == 680.0
        assert 600.0 < r.table["bhp_true_bar"][0] < 700.0
        assert r.metrics["bhp_max_steady_bar"] < 0.5, plant


def test_a_derived_estimate_starts_from_the_wells_own_numbers():
    w = load_well("high-friction")
    cfg = StudyConfig(well="high-friction", plant="wellsim", wellsim_cells=30, t_end_s=1.0)
    s = build.build_study(cfg)
    x = s.filter.x_phys
    assert x[1] == pytest.approx(mean_density(w, "agr"))            # not the thesis's 1850
    assert x[2] == pytest.approx(linear_friction(w, "agr")) and x[2] > 3 * 3.41e7
    assert abs(x[0] - 2130.0) < 5.0                                  # the level of the first p_out


def test_the_results_name_the_well():
    r = run_study(well="high-friction", t_end_s=20.0)
    assert r.params["well"] == "high-friction" and r.well["hole_diameter_m"] == 0.2159
    r = run_study(well=load_well("high-friction"), t_end_s=20.0)
    assert r.params["well"] == "high-friction"


def test_the_compressible_model_needs_its_lag_on_another_well():
    with pytest.raises(ValueError, match=r"model_tau_s = None: the compressible model's bit-flow lag is known only"):
        run_study(well="high-friction", design_model="compressible", plant="wellsim", t_end_s=5.0, wellsim_cells=20)
    r = run_study(well="high-friction", design_model="compressible", model_tau_s=30.0, plant="wellsim", t_end_s=5.0,
                  wellsim_cells=20)
    assert np.isfinite(r.metrics["bhp_rmse_bar"])
