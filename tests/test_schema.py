"""Parameters defined once: the schemas, what they refuse, and what reaches the components."""

import numpy as np
import pytest

from mpdlib import units
from mpdlib.estimation.fusion import horizon_steps
from mpdlib.studies import build
from mpdlib.studies.control import ControlConfig
from mpdlib.studies.estimation import StudyConfig, run_study
from mpdlib.studies.schema import Schema, param, parameters_cell


def test_q_max_reaches_the_high_fidelity_pumps():
    """flow_scale = 1.8 with q_max_lpm = 3000: the well's pumps deliver 2700 l/min, as the design plant does."""
    cfg = StudyConfig(plant="wellsim", flow_scale=1.8, q_max_lpm=3000.0, wellsim_cells=20, t_end_s=1.0)
    pl = build.plant(cfg, build.well(cfg), None)
    for pump in ("main_pump", "extraction_pump", "fill_pump"):
        assert getattr(pl.sim.config, pump).q_max == pytest.approx(units.lpm_to_m3s(3000.0))
    # the nominal profile's 1500 l/min plateau (800-1000 s) becomes 2700 l/min
    r = run_study(plant="wellsim", flow_scale=1.8, q_max_lpm=3000.0, wellsim_cells=20, t_end_s=1000.0)
    q = r.table["q_in_lpm"][r.table["t_s"] >= 900.0]
    assert q.max() == pytest.approx(2700.0, rel=1e-9)
    d = run_study(flow_scale=1.8, q_max_lpm=3000.0, t_end_s=1000.0)
    np.testing.assert_allclose(r.table["q_in_lpm"][800:], d.table["q_in_lpm"][800:], rtol=1e-9)


@pytest.mark.parametrize("name, value", [("rho_true_kgm3", 1900.0), ("fa_true", 5e7), ("plant_sigma_q_lpm", 10.0),
                                         ("plant_sigma_rho_kgm3", 0.01)])
def test_a_parameter_the_well_ignores_is_refused(name, value):
    with pytest.raises(ValueError, match=rf"{name} = .* is ignored with plant = 'wellsim' \(the high-fidelity "
                                         rf"well's density and friction come from its mud"):
        run_study(plant="wellsim", t_end_s=10.0, **{name: value})


@pytest.mark.parametrize("kw, message", [
    (dict(wellsim_cells=40), "wellsim_cells = 40 is ignored with plant = 'design'"),
    (dict(model_beta_pa=2e9), r"model_beta_pa = 2e\+09 is ignored with design_model = 'incompressible'"),
    (dict(switch_edges_lpm=[500.0]), r"switch_edges_lpm = \[500.0\] is ignored with estimator_kind = 'ekf'"),
])
def test_other_ignored_parameters_are_refused(kw, message):
    with pytest.raises(ValueError, match=message):
        StudyConfig.from_params(**kw)


def test_defaults_and_explicit_defaults_are_accepted():
    """A parameter at its default is not 'set': the notebooks pass every field."""
    cfg = StudyConfig.from_params(**{**StudyConfig.defaults(), "plant": "wellsim"})
    assert cfg.plant == "wellsim" and cfg.plant_sigma_q_lpm == 5.0


@pytest.mark.parametrize("kw, message", [
    (dict(t_end_s=-1.0), r"t_end_s = -1 s is out of range; allowed range \(0, 1e\+06\] s"),
    (dict(system="xyz"), r"system = 'xyz' is not allowed; choose one of \['agr', 'ors'\]"),
    (dict(seed=1.5), r"seed = 1.5 is not an integer"),
    (dict(scaled="yes"), r"scaled = 'yes' must be True or False"),
    (dict(pout_outages_s=[[5.0, 1.0]]), r"pout_outages_s\[0\]\[1\] = 1 s is out of range"),
    (dict(switch_edges_lpm=[0.0], estimator_kind="switched"), r"switch_edges_lpm\[0\] = 0 l/min is out of range"),
    (dict(q_h_m=0.0), r"q_h_m = 0 m/sqrt\(s\) is out of range; allowed range \(0, inf\]"),
    (dict(bogus=1), r"unknown study parameter name\(s\) \['bogus'\]"),
])
def test_bad_values_name_the_parameter_value_and_range(kw, message):
    with pytest.raises(ValueError, match=message):
        StudyConfig.from_params(**kw)


def test_the_horizon_is_computed_in_one_place():
    assert horizon_steps(30.0, 1.0) == 31
    assert horizon_steps(30.0, 0.5) == 61
    assert horizon_steps(30.0, 2.0) == 16
    assert horizon_steps(0.0, 1.0) == 1
    with pytest.raises(ValueError, match="bhp_delay_s = -1"):
        horizon_steps(-1.0, 1.0)


def test_parameters_cell_lists_every_field_with_its_default():
    cell = parameters_cell(StudyConfig)
    ns = {}
    exec(cell, ns)
    assert {k: ns[k] for k in StudyConfig.defaults()} == StudyConfig.defaults()
    assert ns["chapter_id"] == "scratch" and ns["out_dir"] == "."
    assert cell.splitlines()[0].startswith("# generated from mpdlib.studies.estimation.StudyConfig")
    assert StudyConfig.from_namespace(ns) == StudyConfig()
    assert "l/min" in next(line for line in cell.splitlines() if line.startswith("q_max_lpm"))


def test_a_schema_field_declares_its_own_checks():
    from dataclasses import dataclass

    @dataclass(frozen=True)
    class Toy(Schema):
        n: int = param(3, "a count", lo=1, hi=10)
        x: float = param(0.5, "a fraction", lo=0.0, hi=1.0, used_if={"mode": ("b",)}, why="only b reads it")
        mode: str = param("a", "which", choices=("a", "b"))

    assert Toy.from_params(n=4).n == 4
    with pytest.raises(ValueError, match=r"n = 11 is out of range; allowed range \[1, 10\]"):
        Toy(n=11)
    with pytest.raises(ValueError, match=r"x = 0.7 is ignored with mode = 'a' \(only b reads it\)"):
        Toy.from_params(x=0.7)
    assert Toy.from_params(x=0.7, mode="b").x == 0.7


def test_control_schema_fills_the_scenario_length():
    assert ControlConfig().t_end_s == 17 * 1000.0
    assert ControlConfig(scenario="connection").t_end_s == 500.0 + 120.0 + 1000.0 + 1500.0
