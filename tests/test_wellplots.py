"""mpdlib.report.wellplots draws every figure of the well chapters from coarse results."""

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import pytest  # noqa: E402

from mpdlib.analysis import pressuredrop as pdrop, wellsummary as ws  # noqa: E402
from mpdlib.analysis.frictionfit import fit_family  # noqa: E402
from mpdlib.analysis.verification import pumpstop, rheology, transient  # noqa: E402
from mpdlib.plant.wellsim import WellSimConfig, get_mud  # noqa: E402
from mpdlib.report import wellplots  # noqa: E402
from mpdlib.units import lpm_to_m3s  # noqa: E402

Q = lpm_to_m3s(1000.0)
SYSTEMS = ("agr", "ors")


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def _lines(fig):
    return [len(ax.get_lines()) for ax in fig.axes]


def _insets(fig):
    return sum(len(ax.child_axes) for ax in fig.axes)


def test_well_model_figures():
    cfg = WellSimConfig()
    muds = {s: get_mud(s) for s in SYSTEMS}
    prof = {s: ws.steady_profiles(s, 20, Q) for s in SYSTEMS}
    fig = wellplots.density_split(prof, cfg.temperature, cfg.geometry)
    assert _lines(fig) == [2, 3 * 2 + 2]                     # T(z) and pump depth; 3 curves per mud, zero, pump
    fig = wellplots.pressure_profiles(prof, cfg.geometry)
    assert len(fig.axes) == 2 and _insets(fig) == 1         # two panels and the riser-top inset
    fig = wellplots.friction_factor(rheology.turbulent_checks(), muds)
    assert _lines(fig) == [1 + 2 + 2, 2]
    runs = {s: tuple(transient.run_flow_program(s, n, 200, Q) for n in (10, 20)) for s in SYSTEMS}
    fig = wellplots.grid_runs(runs)
    assert fig.axes[1].get_ylabel() == "BHP(10) − BHP(20) [bar]"
    conn = {s: pumpstop.connection_cases(s, 10, Q, 200, 20.0, 120.0, 1000.0) for s in SYSTEMS}
    fig = wellplots.connection(conn, 20.0, 120.0)
    assert len(fig.axes) == 8 and len(fig.axes[1].get_lines()) == 3
    plt.close(fig)
    ramp = {s: pumpstop.pump_stop_run(s, 10, Q, 200, 20.0, 120.0) for s in SYSTEMS}
    fig = wellplots.pump_stop(ramp, 20.0, 120.0)
    assert len(fig.axes) == 6 and _insets(fig) == 0         # no inset for a stop shorter than 400 s
    fig = wellplots.pump_stop(ramp, 20.0, 500.0)
    assert _insets(fig) == 2


def test_pressure_drop_and_friction_figures():
    curves = {s: pdrop.pressure_drop_curves(s, h, [0.0, 1000.0], n_cells=10)
              for s, h in (("agr", 2120.0), ("ors", 2020.0))}
    comparisons = {s: pdrop.profile_comparison(s, cv, 1000.0, n_cells=10) for s, cv in curves.items()}
    fig = wellplots.pressure_drop_profiles(comparisons, 1000.0)
    assert fig.axes[0].get_title() == "AGR (seawater above the mud), 1000 l/min"
    fig = wellplots.pressure_drop_vs_flow(curves)
    assert _lines(fig) == [5, 5]
    res = {s: fit_family(s, n_flows=11, n_cells=10) for s in SYSTEMS}
    fig = wellplots.bhp_vs_flow(res)
    assert len(fig.axes) == 2 and _insets(fig) == 2         # two panels with an inset each
    labels = {n: n for n in res["agr"]["fits"]}
    fig = wellplots.friction_fits(res, 80.0, labels)
    assert _lines(fig)[0] == 1 + len(labels)
