"""Figures of the control chapters (``notebooks/control.md``).

Each function draws one figure from the runs of a chapter,
``{run key: ControlResult}`` (:func:`mpdlib.studies.controlchapter.run_plan`),
one panel per run titled by its display label (``labels``), and returns the
:class:`~matplotlib.figure.Figure`. The tables are already in edge units (bar,
l/min, s).
"""

import matplotlib.pyplot as plt
import numpy as np

from mpdlib.report.plotting import COLOURS, STYLE, FLOW_LABELS, styled, zoom_errors


FIGURE_KEYS = ("thesis_steps", "measured", "estimated", "estimated_gated", "planned_measured",
               "planned_estimated_gated", "trip_estimated_gated")
"""The runs the figures show, in this order (the feed-forward twins and the other variants are in the tables)."""


def shown(runs):
    """The runs of :data:`FIGURE_KEYS` that ``runs`` has, in that order."""
    return {k: runs[k] for k in FIGURE_KEYS if k in runs}


def _panels(runs, height):
    fig, axes = plt.subplots(len(runs), 1, figsize=(9, height * len(runs)), sharex=True, squeeze=False,
                             layout="constrained")
    return fig, axes[:, 0]


@styled
def bhp_tracking(runs, labels):
    """True BHP against the set point with the ±2.5 and ±5 bar bands, the plan where the PI tracked one, and the
    estimate where the controller acted on it; one legend above the panels names everything any panel shows."""
    fig, axes = _panels(runs, 2.8)
    for ax, (k, r) in zip(axes, runs.items()):
        t = r.table
        ax.fill_between(t["t_s"], t["ref_bar"] - 5, t["ref_bar"] + 5, color="0.92", label="±5 bar")
        ax.fill_between(t["t_s"], t["ref_bar"] - 2.5, t["ref_bar"] + 2.5, color="0.82", label="±2.5 bar")
        ax.plot(t["t_s"], t["ref_bar"], label="set point", **STYLE["reference"])
        ax.plot(t["t_s"], t["bhp_true_bar"], label="truth", **STYLE["truth"])
        if "target_bar" in t and not np.allclose(t["target_bar"], t["ref_bar"]):
            ax.plot(t["t_s"], t["target_bar"], label="plan (the PI's target)", **STYLE["plan"])
        if r.params["feedback"] == "estimated":
            ax.plot(t["t_s"], t["bhp_est_bar"], label="estimate (the PI's input)", **STYLE["estimate"])
    return _finish(fig, axes, [labels[k] for k in runs], "BHP [bar]", ncol=6)


def _finish(fig, axes, titles, ylabel, ncol):
    """One panel per run: titles, axis labels, grid, and one legend above the panels of every label drawn."""
    handles = {}
    for ax, title in zip(axes, titles):
        ax.set_title(title)
        ax.set_ylabel(ylabel)
        ax.grid(alpha=0.3)
        for h, lab in zip(*ax.get_legend_handles_labels()):
            handles.setdefault(lab, h)
    fig.legend(list(handles.values()), list(handles), loc="outside upper center", ncol=min(ncol, len(handles)),
               frameon=False)
    axes[-1].set_xlabel("time [s]")
    return fig


@styled
def pump_flows(runs, labels):
    """Pump flows of each run, the pump limits (dotted), and shading where the controller sat at a limit."""
    fig, axes = _panels(runs, 2.6)
    for ax, (k, r) in zip(axes, runs.items()):
        t, q_max = r.table, r.params["q_max_lpm"]
        sat = t["ctrl_saturated"] > 0
        ax.fill_between(t["t_s"], 0, q_max, where=sat, color=COLOURS["at_limit"], alpha=0.4, step="mid", lw=0,
                        label="controller at a pump limit")
        ax.plot(t["t_s"], t["q_in_lpm"], label=FLOW_LABELS["q_in"], **STYLE["q_in"])
        ax.plot(t["t_s"], t["q_out_lpm"], label=FLOW_LABELS["q_out"], **STYLE["q_out"])
        if r.params["system"] == "ors":
            ax.plot(t["t_s"], t["q_fill_lpm"], label=FLOW_LABELS["q_fill"], **STYLE["q_fill"])
        for i, q in enumerate((0.0, q_max)):
            ax.axhline(q, color="0.3", ls=":", lw=1.0, label="pump limits" if i else None)
    return _finish(fig, axes, [labels[k] for k in runs], "flow [l/min]", ncol=5)


@styled
def controller_terms(result):
    """The controller's proportional, integral and feed-forward terms (l/min), and the estimate's BHP error (zoomed,
    :func:`~mpdlib.report.plotting.zoom_errors`: the start-up transient is left out and what is clipped is noted)."""
    t = result.table
    fig, axes = plt.subplots(2, 1, figsize=(9, 5), sharex=True, layout="constrained")
    axes[0].plot(t["t_s"], t["u_p_lpm"], label="proportional")
    axes[0].plot(t["t_s"], t["u_i_lpm"], label="integral")
    axes[0].plot(t["t_s"], t["u_ff_lpm"], label="feed-forward")
    axes[0].set_ylabel("term [l/min]")
    axes[0].legend(loc="best")
    e = t["bhp_est_bar"] - t["bhp_true_bar"]
    axes[1].plot(t["t_s"], e, **STYLE["error"])
    zoom_errors(axes[1], t["t_s"], [("error", e)])
    axes[1].set_ylabel("estimate − truth [bar]")
    axes[1].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(alpha=0.3)
    return fig
