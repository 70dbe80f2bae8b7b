"""mpdlib.report.plotting (and the modules that share its style): zoomed error panels that state what they clip,
shading named in a legend only when the run has it, the switched bank's active filter, legible text, one style."""

from types import SimpleNamespace

import matplotlib

matplotlib.use("Agg")

import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
import pytest  # noqa: E402

from mpdlib.report import controlplots, plotting  # noqa: E402


@pytest.fixture(autouse=True)
def close_figures():
    yield
    plt.close("all")


def table(n=3001, spike_bar=56.0, mud_pulse=False, switched=False, seed=0):
    """A results table with a start-up spike of ``spike_bar`` in the BHP error and errors of a few 0.1 bar after."""
    rng = np.random.default_rng(seed)
    t = np.arange(n, dtype=float)
    q_in = np.interp(t, [0, 700, 800, 1200, 1300, 1500, 1600, 3000], [1000, 1000, 1500, 1500, 0, 0, 1000, 1000])
    bhp = 1670.0 + 2e-3 * q_in
    e = 0.3 * np.sin(t / 200.0) + 0.05 * rng.standard_normal(n)
    e[:20] += spike_bar * np.exp(-t[:20] / 5.0)
    pout = 388.0 + 1e-4 * q_in
    tab = {"t_s": t, "q_in_lpm": q_in, "q_out_lpm": q_in, "q_fill_lpm": np.zeros(n),
           "bhp_true_bar": bhp, "bhp_est_bar": bhp + e, "bhp_std_bar": 0.2 + 30.0 * np.exp(-t / 10.0),
           "pout_true_bar": pout, "pout_est_bar": pout + 0.01 * np.cos(t / 300.0) + 0.1 * (t < 5),
           "h_true_m": np.full(n, 2130.0), "h_est_m": 2130.0 + 2 * np.sin(t / 500), "h_std_m": np.full(n, 1.0),
           "rho_true_kgm3": np.full(n, 1840.0), "rho_est_kgm3": np.full(n, 1841.0), "rho_std_kgm3": np.ones(n),
           "fqref_true_bar": np.full(n, 6.7), "fqref_est_bar": 6.7 + np.exp(-t / 300.0), "fqref_std_bar": np.ones(n)}
    meas = bhp + 0.2 * rng.standard_normal(n)
    if mud_pulse:                                     # every 30 s, 30 s late
        tab["bhp_meas_bar"] = np.where((t % 30 == 0) & (t >= 30), np.roll(meas, 30), np.nan)
        tab["bhp_meas_stamp_s"] = np.where(np.isfinite(tab["bhp_meas_bar"]), t - 30.0, np.nan)
    else:
        tab["bhp_meas_bar"], tab["bhp_meas_stamp_s"] = meas, t.copy()
    if switched:
        tab["active_filter"] = np.searchsorted([400.0, 1100.0], q_in, side="right").astype(float)
    return tab


def _notes(ax):
    return [t.get_text() for t in ax.texts if t.get_gid() == "clip-note"]


def _arrows(ax):
    return [t for t in ax.texts if t.get_gid() == "clip-arrow"]


def _legend_texts(fig):
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    return [t.get_text() for lg in legends for t in lg.get_texts()]


# --------------------------------------------------------------------------- zoomed error panels
def test_the_startup_transient_is_300_s_or_a_tenth_of_a_shorter_run():
    assert plotting.startup_s(np.arange(3001.0)) == 300.0
    assert plotting.startup_s(np.arange(301.0)) == pytest.approx(30.0)


def test_pressure_errors_leave_out_a_startup_spike_and_say_so():
    fig = plotting.pressure_errors(table(spike_bar=56.0))
    ax = fig.axes[1]
    lo, hi = ax.get_ylim()
    assert hi < 5.0 and lo > -5.0, "the 56 bar start-up spike (and the 60 bar ±2σ) set the y-range"
    assert hi > 0.3 and lo < -0.3, "the errors after the start-up must stay inside the panel"
    (note,) = _notes(ax)
    assert "start-up" in note and "56" in note and "clipped" in note
    assert "±2σ" in note                                        # the start-up band is clipped too
    assert len(_arrows(ax)) >= 2
    (note0,) = _notes(fig.axes[0])                              # p_out's 0.1 bar start-up error
    assert "start-up" in note0 and fig.axes[0].get_ylim()[1] < 0.1


def test_an_error_panel_without_outliers_shows_all_of_it_and_notes_nothing():
    tab = table(spike_bar=0.0)
    tab["bhp_std_bar"] = np.full(tab["t_s"].size, 0.2)
    tab["pout_est_bar"] = tab["pout_true_bar"] + 0.01 * np.cos(tab["t_s"] / 300.0)
    fig = plotting.pressure_errors(tab)
    e = tab["bhp_est_bar"] - tab["bhp_true_bar"]
    lo, hi = fig.axes[1].get_ylim()
    assert lo < min(e.min(), -0.4) and hi > max(e.max(), 0.4)
    assert not _notes(fig.axes[0]) and not _notes(fig.axes[1])
    assert hi < 1.0                                             # zoomed to the errors, not ±10 bar


def test_a_stray_peak_after_the_startup_is_clipped_with_its_time():
    tab = table(spike_bar=0.0)
    tab["bhp_std_bar"] = np.full(tab["t_s"].size, 0.2)
    tab["bhp_est_bar"][2000:2003] += 40.0
    ax = plotting.pressure_errors(tab).axes[1]
    assert ax.get_ylim()[1] < 10.0
    (note,) = _notes(ax)
    assert "at 2000 s" in note and "start-up" not in note


def test_zoom_errors_reports_what_it_clips():
    fig, ax = plt.subplots()
    t = np.arange(1000.0)
    y = np.r_[np.full(10, -80.0), 0.1 * np.sin(t[10:] / 50)]
    ax.plot(t, y)
    out = plotting.zoom_errors(ax, t, [("error", y)], unit="m")
    assert out["ylim"][0] > -1.0
    assert [(c[0], c[1], c[3]) for c in out["clipped"]] == [("error", -80.0, True)]
    assert "−80 m" in _notes(ax)[0]


def test_state_errors_and_controller_terms_are_zoomed_too():
    tab = table()
    tab["h_est_m"][:5] += 500.0
    fig = plotting.state_errors(tab)
    assert fig.axes[0].get_ylim()[1] < 100.0 and "500" in _notes(fig.axes[0])[0]
    r = _control_run("estimated", spike_bar=56.0)
    fig = controlplots.controller_terms(r)
    assert [len(ax.get_lines()) for ax in fig.axes] == [3, 1]
    assert fig.axes[1].get_ylim()[1] < 10.0 and "56" in _notes(fig.axes[1])[0]


# --------------------------------------------------------------------------- shading, samples, variants
TIME_SERIES = ("flows", "pressures", "pressure_errors", "states", "state_errors", "bhp_zoom_low_flow")


@pytest.mark.parametrize("name", TIME_SERIES)
def test_the_switched_run_shows_its_active_filter_and_others_do_not(name):
    draw = getattr(plotting, name)
    fig = draw(table(switched=True), band_edges_lpm=[400.0, 1100.0])
    spans = [[p for p in ax.patches if p.get_gid() == "active-filter"] for ax in fig.axes]
    assert all(spans), "every panel shades the active filter"
    labels = [t.get_text() for t in fig.legends[0].get_texts()]
    expected = ["filter 1 active: q_in < 400 l/min", "filter 2 active: 400–1100 l/min",
                "filter 3 active: q_in ≥ 1100 l/min"]
    assert labels == expected                       # the zoom window holds all three bands too
    fig = draw(table(), band_edges_lpm=[400.0, 1100.0])
    assert not fig.legends and not any(p.get_gid() == "active-filter" for ax in fig.axes for p in ax.patches)


def test_the_band_edges_are_marked_on_a_switched_run_only():
    assert "band edge of the switched filters" in _legend_texts(plotting.flows(table(switched=True),
                                                                               band_edges_lpm=[400.0, 1100.0]))
    assert "band edge of the switched filters" in _legend_texts(plotting.error_vs_flow(table(switched=True),
                                                                                       band_edges_lpm=[400.0]))
    assert "band edge of the switched filters" not in _legend_texts(plotting.flows(table(), band_edges_lpm=[400.0]))


def test_the_context_of_a_study_passes_its_outages_and_only_a_switched_bank_s_edges():
    p = {"pout_outages_s": [], "bhp_outages_s": [[1000.0, 2800.0]], "estimator_kind": "ekf",
         "switch_edges_lpm": [400.0, 1100.0]}
    assert plotting.context(p) == {"pout_outages": [], "bhp_outages": [[1000.0, 2800.0]], "band_edges_lpm": None}
    assert plotting.context({**p, "estimator_kind": "switched"})["band_edges_lpm"] == [400.0, 1100.0]


def test_outages_are_shaded_and_named_only_when_there_are_some():
    fig = plotting.pressure_errors(table())
    assert not fig.legends
    fig = plotting.pressure_errors(table(), pout_outages=[[100.0, 200.0]], bhp_outages=[[1000.0, 2800.0]])
    assert [t.get_text() for t in fig.legends[0].get_texts()] == ["p_out absent (sensor outage)",
                                                                 "BHP absent (sensor outage)"]
    assert all(any(p.get_gid() == "bhp_outage" for p in ax.patches) for ax in fig.axes)


def test_bhp_samples_are_drawn_only_when_they_came_by_mud_pulse():
    fig = plotting.pressures(table(mud_pulse=False))
    assert [len(ax.get_lines()) for ax in fig.axes] == [2, 2]
    assert not any("measurement" in s for s in _legend_texts(fig))
    fig = plotting.pressures(table(mud_pulse=True))
    assert [len(ax.get_lines()) for ax in fig.axes] == [2, 4]
    assert {"measurement (at its time stamp)", "measurement (on arrival at the rig)"} <= set(_legend_texts(fig))
    sparse = table()
    sparse["bhp_meas_bar"] = np.where(sparse["t_s"] % 30 == 0, sparse["bhp_meas_bar"], np.nan)   # on time, sparse
    assert plotting.is_mud_pulse(sparse) and not plotting.is_mud_pulse(table())


def test_a_run_identical_to_an_earlier_one_is_dashed_and_its_legend_says_so():
    a, b = table(), table()
    b["fqref_est_bar"] = a["fqref_est_bar"] + 1e-6
    c = table()
    c["fqref_est_bar"] = a["fqref_est_bar"] + 0.5
    fig = plotting.friction_convergence({"this chapter's filter": a, "unscaled state": b, "other": c})
    lines = fig.axes[0].get_lines()
    assert [ln.get_label() for ln in lines][0] == "truth"
    assert lines[2].get_label().startswith("unscaled state — identical to “this chapter's filter” within")
    assert lines[2].get_linestyle() != "-" and lines[1].get_linestyle() == "-"
    assert lines[3].get_label() == "other" and lines[3].get_linestyle() == "-"


def test_a_short_run_s_error_against_flow_skips_a_tenth_of_it():
    fig = plotting.error_vs_flow(table(n=301, spike_bar=56.0))
    (sc,) = fig.axes[0].collections
    assert len(sc.get_offsets()) == 301 - 30
    assert fig.axes[0].get_title() == "after the first 30 s"


# --------------------------------------------------------------------------- legible text, one style
def _control_run(feedback, spike_bar=0.0, system="ors"):
    n = 2000
    t = np.arange(n, dtype=float)
    ref = np.full(n, 1660.0)
    bhp = ref + np.sin(t / 300.0)
    est = bhp + 0.2 * np.cos(t / 100.0)
    est[:10] += spike_bar
    tab = {"t_s": t, "ref_bar": ref, "target_bar": ref - 0.5 * (t > 1000), "bhp_true_bar": bhp, "bhp_est_bar": est,
           "ctrl_saturated": (t > 500) & (t < 600), "q_in_lpm": np.full(n, 1000.0), "q_out_lpm": np.full(n, 990.0),
           "q_fill_lpm": np.full(n, 10.0), "u_p_lpm": np.zeros(n), "u_i_lpm": np.ones(n), "u_ff_lpm": np.zeros(n)}
    return SimpleNamespace(table=tab, params={"feedback": feedback, "q_max_lpm": 2000.0, "system": system})


def _all_figures():
    yield "flows", plotting.flows(table(switched=True), bhp_outages=[[1000, 1500]], band_edges_lpm=[400.0, 1100.0])
    yield "pressures", plotting.pressures(table(mud_pulse=True, switched=True), band_edges_lpm=[400.0, 1100.0])
    yield "pressure_errors", plotting.pressure_errors(table(), pout_outages=[[100, 200]])
    yield "states", plotting.states(table())
    yield "state_errors", plotting.state_errors(table())
    yield "error_vs_flow", plotting.error_vs_flow(table())
    yield "bhp_zoom", plotting.bhp_zoom_low_flow(table(mud_pulse=True))
    yield "friction_convergence", plotting.friction_convergence({"a": table(), "b": table()})
    runs = {"measured": _control_run("measured"), "estimated": _control_run("estimated")}
    labels = {"measured": "measured BHP", "estimated": "estimated BHP"}
    yield "bhp_tracking", controlplots.bhp_tracking(runs, labels)
    yield "pump_flows", controlplots.pump_flows(runs, labels)
    yield "controller_terms", controlplots.controller_terms(runs["estimated"])


@pytest.mark.parametrize("name,fig", list(_all_figures()), ids=lambda x: x if isinstance(x, str) else "")
def test_no_text_of_a_figure_is_below_8_pt(name, fig):
    assert plotting.small_fonts(fig, 8.0) == [], name
    legends = list(fig.legends) + [ax.get_legend() for ax in fig.axes if ax.get_legend() is not None]
    assert legends, f"{name} has no legend"
    assert min(t.get_fontsize() for lg in legends for t in lg.get_texts()) >= 8.0


def test_the_well_figures_are_legible_too():
    from mpdlib.analysis import wellsummary as ws
    from mpdlib.analysis.verification import pumpstop, rheology
    from mpdlib.plant.wellsim import WellSimConfig, get_mud
    from mpdlib.report import wellplots
    from mpdlib.units import lpm_to_m3s
    q, systems = lpm_to_m3s(1000.0), ("agr", "ors")
    cfg = WellSimConfig()
    prof = {s: ws.steady_profiles(s, 20, q) for s in systems}
    ramp = {s: pumpstop.pump_stop_run(s, 10, q, 200, 20.0, 120.0) for s in systems}
    for fig in (wellplots.density_split(prof, cfg.temperature, cfg.geometry),
                wellplots.pressure_profiles(prof, cfg.geometry),                      # its inset
                wellplots.friction_factor(rheology.turbulent_checks(), {s: get_mud(s) for s in systems}),
                wellplots.pump_stop(ramp, 20.0, 500.0)):                               # with insets
        assert plotting.small_fonts(fig, 8.0) == []
        plt.close(fig)


def test_one_style_for_truth_estimate_and_pumps_across_the_modules():
    from matplotlib.colors import to_rgba
    col = lambda c: to_rgba(c)  # noqa: E731
    runs = {"estimated": _control_run("estimated")}
    track = controlplots.bhp_tracking(runs, {"estimated": "x"}).axes[0]
    by_label = {ln.get_label(): ln for ln in track.get_lines()}
    assert col(by_label["truth"].get_color()) == col(plotting.COLOURS["truth"])
    assert col(by_label["estimate (the PI's input)"].get_color()) == col(plotting.COLOURS["estimate"])
    est = {ln.get_label(): ln for ln in plotting.pressures(table()).axes[1].get_lines()}
    assert col(est["truth"].get_color()) == col(plotting.COLOURS["truth"])
    assert col(est["estimate"].get_color()) == col(plotting.COLOURS["estimate"])
    assert est["estimate"].get_linestyle() == by_label["estimate (the PI's input)"].get_linestyle()
    pumps = {ln.get_label(): ln for ln in controlplots.pump_flows(runs, {"estimated": "x"}).axes[0].get_lines()}
    flows = {ln.get_label(): ln for ln in plotting.flows(table()).axes[0].get_lines()}
    for key in ("q_in", "q_out"):
        lab = plotting.FLOW_LABELS[key]
        assert col(pumps[lab].get_color()) == col(flows[lab].get_color()) == col(plotting.COLOURS[key])
    from mpdlib.report import wellplots
    assert wellplots.COL == {"agr": plotting.COLOURS["agr"], "ors": plotting.COLOURS["ors"]}


def test_the_style_does_not_leak_into_other_figures():
    before = matplotlib.rcParams["legend.fontsize"]
    plotting.flows(table())
    assert matplotlib.rcParams["legend.fontsize"] == before


def test_every_figure_of_a_notebook_shows_not_only_the_first(tmp_path):
    """The style's rc context must not undo what IPython's inline backend sets as it loads (interactive mode)."""
    import nbformat
    from nbclient import NotebookClient
    src = ["import numpy as np\nfrom mpdlib.report import plotting\n"
           "t = np.arange(100.0)\ntab = {'t_s': t, 'q_in_lpm': t, 'q_out_lpm': t, 'q_fill_lpm': 0 * t}",
           "plotting.flows(tab);", "plotting.flows(tab);",
           "import matplotlib.pyplot as plt\nfig, ax = plt.subplots()\nax.plot([1, 2]);"]
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(s) for s in src])
    NotebookClient(nb, kernel_name="python3", cwd=str(tmp_path), timeout=120).execute()
    shown = [sum("image/png" in o.get("data", {}) for o in c.outputs) for c in nb.cells]
    assert shown == [0, 1, 1, 1]


# --------------------------------------------------------------------------- the live-data guard's flags
def test_pressure_errors_tick_the_guards_flags_only_where_there_are_some():
    tab = table()
    for key in ("pout_rejected", "bhp_rejected", "packets_dropped", "flow_flagged", "pout_stuck", "nis_alarm"):
        tab[key] = np.zeros(len(tab["t_s"]))
    fig = plotting.pressure_errors(tab)                  # a guarded fault-free run: no ticks, no legend entries
    assert not [ln for ax in fig.axes for ln in ax.lines if ln.get_gid() == "guard-flag"]
    assert not any(t.startswith("guard:") for t in _legend_texts(fig))
    tab["pout_rejected"][[600, 601]] = 1
    tab["flow_flagged"][900:1200] = 1
    fig = plotting.pressure_errors(tab)
    ticks = [ln for ln in fig.axes[1].lines if ln.get_gid() == "guard-flag"]
    assert [len(ln.get_xdata()) for ln in ticks] == [2, 300] and list(ticks[0].get_xdata()) == [600.0, 601.0]
    assert {"guard: p_out refused", "guard: flow held"} <= set(_legend_texts(fig))
