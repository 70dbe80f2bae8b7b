"""Figures of the thesis's kinds, drawn from a results table (edge units), and the book's one figure style.

One style for the whole book (:data:`RC`, :func:`style`, :func:`styled`; the
modules :mod:`~mpdlib.report.controlplots` and :mod:`~mpdlib.report.wellplots`
use it too): pressures in bar, flows in l/min, time in s; legends say *truth*,
*estimate* and *measurement*, in the colours of :data:`COLOURS`.

What a figure shows beyond its fixed content is in its legend, drawn only when
the run has it: sensor outages and the active filter of a switched bank (a
shaded background, named in a legend above the panels), mud-pulse BHP samples.
Error panels are zoomed (:func:`zoom_errors`): their y-range leaves out the
start-up transient and stray peaks, and a note on the axes states what is
clipped, so a static caption stays true for every parameter set.
"""

import functools

import matplotlib.pyplot as plt
import numpy as np
from matplotlib.patches import Patch

# --------------------------------------------------------------------------- the style
MIN_FONT_PT = 8.0
"""No text of a figure is smaller (figures are about 8-10 in wide at 200 dpi)."""

RC = {
    "font.size": 10.0, "axes.titlesize": 10.0, "axes.labelsize": 10.0, "figure.titlesize": 11.0,
    "xtick.labelsize": 9.0, "ytick.labelsize": 9.0, "legend.fontsize": 9.0, "legend.title_fontsize": 9.0,
    "legend.framealpha": 0.85, "axes.grid": True, "grid.alpha": 0.3, "lines.linewidth": 1.3,
    "axes.prop_cycle": plt.cycler(color=["tab:blue", "tab:orange", "tab:green", "tab:purple", "tab:brown",
                                         "tab:pink", "tab:olive", "tab:cyan", "tab:gray", "tab:red"]),
}
"""The rcParams of every figure of the book."""

NOTE_PT = 8.5
"""Font size of the notes on the axes (what a zoomed panel clips)."""

COLOURS = {
    "truth": "k", "estimate": "tab:red", "measurement": "tab:blue", "arrival": "tab:green",
    "reference": "k", "plan": "tab:purple",
    "q_in": "tab:blue", "q_out": "tab:orange", "q_fill": "tab:green",
    "pout_outage": "tab:cyan", "bhp_outage": "gold", "at_limit": "tab:pink",
    "agr": "tab:blue", "ors": "tab:red",
}
"""One colour per meaning, in every module: truth, estimate, measurement, ±2σ (the estimate's), pumps, shading."""

STYLE = {
    "truth": dict(color=COLOURS["truth"], lw=1.4),
    "estimate": dict(color=COLOURS["estimate"], lw=1.2, ls="--"),
    "error": dict(color=COLOURS["estimate"], lw=1.0),
    "band": dict(color=COLOURS["estimate"], alpha=0.15, lw=0),
    "measurement": dict(color=COLOURS["measurement"], ms=3.5, marker="o", ls="none"),
    "arrival": dict(color=COLOURS["arrival"], ms=4, marker="x", ls="none"),
    "reference": dict(color=COLOURS["reference"], lw=1.0, ls="--"),
    "plan": dict(color=COLOURS["plan"], lw=1.2, ls=":"),
    "q_in": dict(color=COLOURS["q_in"], lw=1.3),
    "q_out": dict(color=COLOURS["q_out"], lw=1.3, ls="--"),
    "q_fill": dict(color=COLOURS["q_fill"], lw=1.3, ls=":"),
}
"""Line styles by meaning (matplotlib keyword arguments)."""

FLOW_LABELS = {"q_in": r"$q_{in}$ (main pump)", "q_out": r"$q_{out}$ (extraction pump)", "q_fill": r"$q_f$ (fill pump)"}


def _load_backend():
    """Load pyplot's backend now, before an rc context: IPython's inline backend turns interactive mode on as it
    loads, and a context entered before that would turn it off again on exit (and no later figure would show)."""
    get = getattr(plt, "_get_backend_mod", None)
    if get is not None:
        get()


def style():
    """The book's style as a context manager: ``with style(): fig = ...`` (:data:`RC`)."""
    _load_backend()
    return plt.rc_context(RC)


def styled(fn):
    """Decorator: draw ``fn``'s figure in :func:`style`, ticks included (they are made when the figure is drawn)."""
    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        with style():
            fig = fn(*args, **kwargs)
            interactive = plt.isinteractive()
        plt.interactive(interactive)      # as the backend left it (see _load_backend)
        if fig is not None:
            for ax in fig.axes:
                ax.tick_params(labelsize=RC["xtick.labelsize"])
        return fig
    return wrapper


def small_fonts(fig, min_pt=MIN_FONT_PT):
    """The visible texts of ``fig`` (legends, ticks, notes, titles) smaller than ``min_pt``: ``[(text, size)]``."""
    fig.canvas.draw()
    from matplotlib.text import Text
    return [(t.get_text(), t.get_fontsize()) for t in fig.findobj(Text)
            if t.get_visible() and t.get_text().strip() and t.get_fontsize() < min_pt]


# --------------------------------------------------------------------------- zoomed error panels
STARTUP_S = 300.0
STARTUP_FRACTION = 0.1


def startup_s(t):
    """The start-up transient an error panel's y-range leaves out: 300 s or the first 10 % of the run, if shorter."""
    t = np.asarray(t, dtype=float)
    return min(STARTUP_S, STARTUP_FRACTION * float(t[-1] - t[0])) if t.size else 0.0


def _fmt(v):
    return f"{v:+.3g}".replace("-", "−")


def zoom_errors(ax, t, curves=(), bands=(), unit="bar", t_skip=None, q=0.5, reach=1.0, pad=0.08):
    """Set ``ax``'s y-range to where the errors matter, and state on the axes whatever that clips.

    Parameters
    ----------
    ax : matplotlib Axes holding the drawn series.
    t : array
        Time of the samples, s.
    curves : sequence of ``(name, y)``
        The drawn error curves.
    bands : sequence of ``(name, lo, hi)``
        Drawn bands (the filter's ±2σ).
    t_skip : float, optional
        Start-up transient left out of the range (default :func:`startup_s`).
    q, reach, pad :
        The range is the ``[q, 100 - q]`` percentile range of everything after the
        transient (and 0), stretched to the full extent after the transient where
        that lies within ``reach`` times the percentile range, plus ``pad`` of it
        on each side.

    Returns
    -------
    dict
        ``ylim`` and ``clipped``: ``[(name, peak, t_peak, in_startup)]``, one entry per
        clipped series and part of the run; the note on the axes says the same.
    """
    t = np.asarray(t, dtype=float)
    t_skip = startup_s(t) if t_skip is None else t_skip
    series = [(name, np.asarray(y, dtype=float), False) for name, y in curves]
    series += [(name, np.asarray(hi, dtype=float), np.asarray(lo, dtype=float)) for name, lo, hi in bands]
    after = t >= t[0] + t_skip if t.size else t.astype(bool)
    vals = []
    for _, y, lo in series:
        vals.append(y[after])
        if lo is not False:
            vals.append(lo[after])
    v = np.concatenate(vals) if vals else np.array([])
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {"ylim": ax.get_ylim(), "clipped": []}
    lo_r, hi_r = np.percentile(v, [q, 100.0 - q])
    lo_r, hi_r = min(lo_r, 0.0), max(hi_r, 0.0)
    span = hi_r - lo_r
    if span <= 0.0:
        span = max(abs(lo_r), abs(hi_r), 1e-9)
    lo = max(float(v.min()), lo_r - reach * span)
    hi = min(float(v.max()), hi_r + reach * span)
    lo, hi = min(lo, 0.0), max(hi, 0.0)
    margin = pad * max(hi - lo, span)
    lo, hi = lo - margin, hi + margin
    ax.set_ylim(lo, hi)

    clipped, arrows = [], []
    finite = [np.isfinite(y) for _, y, _ in series]
    for (name, y, ylo), ok in zip(series, finite):
        for part, in_startup in ((~after & ok, True), (after & ok, False)):
            if ylo is False:                               # a curve: its peak on each side it leaves
                for side, edge in ((part & (y > hi), hi), (part & (y < lo), lo)):
                    if side.any():
                        idx = np.flatnonzero(side)
                        k = idx[np.argmax(np.abs(y[idx]))]
                        clipped.append((name, float(y[k]), float(t[k]), in_startup))
                        arrows.append((float(t[k]), edge))
            else:                                          # a band: its largest half-width
                up, down = part & (y > hi), part & (ylo < lo)
                if up.any() or down.any():
                    half = np.where(up | down, np.maximum(np.abs(y), np.abs(ylo)), -np.inf)
                    k = int(np.argmax(half))
                    clipped.append((name, float(half[k]), float(t[k]), in_startup))
                    arrows += [(float(t[k]), edge) for edge, side in ((hi, up), (lo, down)) if side.any()]
    if clipped:
        hi += 0.12 * (hi - lo)                           # room for the note
        ax.set_ylim(lo, hi)
        arrows = [(tk, hi if edge > lo else lo) for tk, edge in arrows]
        _clip_note(ax, clipped, arrows, lo, hi, unit, t_skip)
    return {"ylim": (lo, hi), "clipped": clipped}


def _clip_text(entries, unit, with_time):
    """What one series lost in one part of the run: ``[(name, peak, t_peak, in_startup)]`` of the same series."""
    name = entries[0][0]
    at = (lambda e: f" at {e[2]:.0f} s") if with_time else (lambda e: "")
    if name.startswith("±"):
        return f"{name} up to {abs(entries[0][1]):.3g} {unit}{at(entries[0])}"
    ups = [e for e in entries if e[1] > 0]
    downs = [e for e in entries if e[1] <= 0]
    if ups and downs:
        return (f"{name} from {_fmt(downs[0][1])}{at(downs[0])} to {_fmt(ups[0][1])} {unit}{at(ups[0])}")
    e = entries[0]
    return f"{name} {'up' if e[1] > 0 else 'down'} to {_fmt(e[1])} {unit}{at(e)}"


def _clip_note(ax, clipped, arrows, lo, hi, unit, t_skip):
    """An arrow at the edge where each clipped peak is, and one note naming them."""
    def grouped(in_startup):
        names = list(dict.fromkeys(c[0] for c in clipped if c[3] == in_startup))
        return [[c for c in clipped if c[0] == n and c[3] == in_startup] for n in names]

    start, later = grouped(True), grouped(False)
    parts = [f"start-up (first {t_skip:.0f} s): " + ", ".join(_clip_text(g, unit, False) for g in start)] \
        if start else []
    parts += [_clip_text(g, unit, True) for g in later]
    ax.text(0.08, 0.97, "clipped: " + "; ".join(parts), transform=ax.transAxes, fontsize=NOTE_PT,
            va="top", ha="left", gid="clip-note",
            bbox=dict(boxstyle="round,pad=0.25", fc="white", ec="0.6", alpha=0.9), zorder=10)
    for tk, edge in arrows:
        ax.annotate("", xy=(tk, edge), xycoords="data", xytext=(0, -16 if edge == hi else 16),
                    textcoords="offset points", arrowprops=dict(arrowstyle="-|>", color="0.2", lw=1.2),
                    annotation_clip=False, gid="clip-arrow")


# --------------------------------------------------------------------------- shading: outages, active filter
def _spans(mask, t):
    """``[(t0, t1)]`` of the runs where ``mask`` holds, each sample covering its step."""
    if not mask.any():
        return []
    dt = float(np.median(np.diff(t))) if t.size > 1 else 1.0
    idx = np.flatnonzero(np.diff(np.r_[0, mask.astype(int), 0]))
    return [(t[a] - dt / 2, t[b - 1] + dt / 2) for a, b in zip(idx[::2], idx[1::2])]


def band_labels(n, edges_lpm=None):
    """Legend labels of the ``n`` filters of a switched bank, with their q_in bands when the edges are known."""
    if edges_lpm is None or len(edges_lpm) != n - 1:
        return [f"filter {i + 1} active" for i in range(n)]
    e = [float(x) for x in edges_lpm]
    out = [f"filter 1 active: q_in < {e[0]:g} l/min"]
    out += [f"filter {i + 1} active: {e[i - 1]:g}–{e[i]:g} l/min" for i in range(1, n - 1)]
    return out + [f"filter {n} active: q_in ≥ {e[-1]:g} l/min"]


def band_colours(n):
    """Background tint of each filter of a switched bank."""
    base = ["#b3de69", "#bebada", "#80b1d3", "#fdb462", "#8dd3c7", "#fccde5"]
    return [base[i % len(base)] for i in range(n)]


def shade(axes, tab, pout_outages=(), bhp_outages=(), band_edges_lpm=None):
    """Shade the sensor outages and, on a switched-bank run (``active_filter`` column), the active filter.

    Returns the legend handles of what was drawn (none for a run without outages or switching).
    """
    t = np.asarray(tab["t_s"], dtype=float)
    handles = []
    for windows, key, label in ((pout_outages, "pout_outage", "p_out absent"), (bhp_outages, "bhp_outage",
                                                                              "BHP absent")):
        windows = [(a, b) for a, b in (windows or ()) if b > t[0] and a < t[-1]]
        if windows:
            for ax in axes:
                for a, b in windows:
                    ax.axvspan(a, b, color=COLOURS[key], alpha=0.18, lw=0, zorder=0, gid=key)
            handles.append(Patch(color=COLOURS[key], alpha=0.18, label=f"{label} (sensor outage)"))
    if "active_filter" in tab:
        act = np.asarray(tab["active_filter"], dtype=float)
        n = int(max(np.nanmax(act) + 1, len(band_edges_lpm) + 1 if band_edges_lpm is not None else 0))
        cols, labels = band_colours(n), band_labels(n, band_edges_lpm)
        for i in range(n):
            spans = _spans(act == i, t)
            for ax in axes:
                for a, b in spans:
                    ax.axvspan(a, b, color=cols[i], alpha=0.35, lw=0, zorder=0, gid="active-filter")
            if spans:
                handles.append(Patch(color=cols[i], alpha=0.35, label=labels[i]))
    return handles


GUARD_MARKS = (("pout_rejected", "p_out refused", "tab:cyan"), ("pout_stuck", "p_out stuck", "tab:purple"),
               ("bhp_rejected", "BHP refused", "gold"), ("packets_dropped", "packet dropped", "tab:olive"),
               ("flow_flagged", "flow held", "tab:blue"), ("nis_alarm", "NIS alarm", "tab:pink"))
"""The live-data guard's columns (:mod:`mpdlib.estimation.guard`) :func:`mark_flags` marks, with label and colour."""


def mark_flags(ax, tab):
    """Ticks along the bottom of ``ax`` at the steps where the live-data guard refused or flagged something.

    One row of ticks per column of :data:`GUARD_MARKS` that has a flag; returns their legend handles (none
    for a run without a guard or without a flag, so a fault-free figure is unchanged).
    """
    t = np.asarray(tab["t_s"], dtype=float)
    handles = []
    for i, (key, label, colour) in enumerate(GUARD_MARKS):
        sel = np.asarray(tab[key]) > 0 if key in tab else np.zeros(t.size, bool)
        if sel.any():
            (h,) = ax.plot(t[sel], np.full(int(sel.sum()), 0.03 + 0.04 * i), transform=ax.get_xaxis_transform(),
                           ls="none", marker="|", ms=7, color=colour, label=f"guard: {label}", gid="guard-flag")
            handles.append(h)
    return handles


def _shading_legend(fig, handles):
    if handles:
        fig.legend(handles=handles, loc="outside upper center", ncol=min(len(handles), 4), frameon=False)


def context(p):
    """The keyword arguments of the time-series figures from a study's parameters (outages, switched bands)."""
    return {"pout_outages": list(p.get("pout_outages_s") or []), "bhp_outages": list(p.get("bhp_outages_s") or []),
            "band_edges_lpm": p.get("switch_edges_lpm") if p.get("estimator_kind") == "switched" else None}


def _figure(nrows, height, width=8.0):
    fig, axes = plt.subplots(nrows, 1, figsize=(width, height), sharex=True, squeeze=False, layout="constrained")
    return fig, list(axes[:, 0])


def _finish(fig, axes, handles=()):
    for ax in axes:
        ax.grid(alpha=0.3)
    axes[-1].set_xlabel("time [s]")
    _shading_legend(fig, handles)
    return fig


# --------------------------------------------------------------------------- the figures
@styled
def flows(tab, ax=None, pout_outages=(), bhp_outages=(), band_edges_lpm=None):
    """Pump flows against time (thesis figures 6.1, 6.7); on a switched run, the band edges and the active filter."""
    if ax is None:
        fig, (ax,) = _figure(1, 3.2)
    else:
        fig = ax.figure
    t = tab["t_s"]
    for key in ("q_in", "q_out", "q_fill"):
        if key != "q_fill" or np.any(tab["q_fill_lpm"] != 0):
            ax.plot(t, tab[f"{key}_lpm"], label=FLOW_LABELS[key], **STYLE[key])
    if "active_filter" in tab and band_edges_lpm is not None:
        for i, e in enumerate(band_edges_lpm):
            ax.axhline(e, color="0.35", lw=0.9, ls="-.", label="band edge of the switched filters" if i == 0 else None)
    ax.set_ylabel("flow [l/min]")
    ax.legend(loc="best")
    return _finish(fig, [ax], shade([ax], tab, pout_outages, bhp_outages, band_edges_lpm))


def is_mud_pulse(tab):
    """Whether BHP came by telemetry: samples late (stamped before they arrived) or sparser than the grid.

    :func:`pressures` marks such samples one by one; BHP every grid step, on time, is not drawn.
    """
    m = np.isfinite(tab["bhp_meas_bar"])
    if m.sum() < 2:
        return bool(m.any())
    t = np.asarray(tab["t_s"], dtype=float)
    late = np.any(tab["bhp_meas_stamp_s"][m] < t[m] - 1e-9)
    sparse = np.median(np.diff(t[m])) > 1.5 * np.median(np.diff(t))
    return bool(late or sparse)


def _pressure_panel(ax, tab, key, label, mud_pulse):
    t = tab["t_s"]
    ax.plot(t, tab[f"{key}_true_bar"], label="truth", **STYLE["truth"])
    ax.plot(t, tab[f"{key}_est_bar"], label="estimate", **STYLE["estimate"])
    if key == "bhp" and mud_pulse:
        m = np.isfinite(tab["bhp_meas_bar"])
        ax.plot(tab["bhp_meas_stamp_s"][m], tab["bhp_meas_bar"][m], label="measurement (at its time stamp)",
                **STYLE["measurement"])
        ax.plot(t[m], tab["bhp_meas_bar"][m], label="measurement (on arrival at the rig)", **STYLE["arrival"])
    ax.set_ylabel(f"{label} [bar]")
    ax.legend(loc="best")


@styled
def pressures(tab, pout_outages=(), bhp_outages=(), band_edges_lpm=None):
    """True and estimated p_out and BHP, and the mud-pulse BHP samples if BHP came so (6.2a, 6.10a)."""
    fig, axes = _figure(2, 5.6)
    mp = is_mud_pulse(tab)
    for ax, key, label in ((axes[0], "pout", r"$p_{out}$"), (axes[1], "bhp", "BHP")):
        _pressure_panel(ax, tab, key, label, mp)
    return _finish(fig, axes, shade(axes, tab, pout_outages, bhp_outages, band_edges_lpm))


@styled
def pressure_errors(tab, pout_outages=(), bhp_outages=(), band_edges_lpm=None):
    """Estimated minus true p_out and BHP, with the filter's own 2-sigma band for BHP (6.2b), zoomed.

    The y-range leaves out the start-up transient (:func:`zoom_errors`); a note states what it clips.
    ``pout_outages`` / ``bhp_outages``: windows ``[(t0, t1), ...]`` shaded and named in the legend; the steps
    the live-data guard refused or flagged something are ticked along the BHP panel (:func:`mark_flags`).
    """
    fig, axes = _figure(2, 5.4)
    t = tab["t_s"]
    ep = tab["pout_est_bar"] - tab["pout_true_bar"]
    axes[0].plot(t, ep, label="estimate − truth", **STYLE["error"])
    axes[0].set_ylabel(r"$\hat p_{out} - p_{out}$ [bar]")
    e, sd = tab["bhp_est_bar"] - tab["bhp_true_bar"], 2 * tab["bhp_std_bar"]
    axes[1].plot(t, e, label="estimate − truth", **STYLE["error"])
    axes[1].fill_between(t, -sd, sd, label=r"filter's $\pm 2\sigma$", **STYLE["band"])
    axes[1].set_ylabel(r"$\widehat{BHP} - BHP$ [bar]")
    axes[1].legend(loc="lower right")
    for ax in axes:
        ax.axhline(0.0, color="0.5", lw=0.7)
    zoom_errors(axes[0], t, [("error", ep)])
    zoom_errors(axes[1], t, [("error", e)], [("±2σ", -sd, sd)])
    return _finish(fig, axes, shade(axes, tab, pout_outages, bhp_outages, band_edges_lpm) + mark_flags(axes[1], tab))


@styled
def states(tab, friction_label=r"friction at 1000 l/min [bar]", pout_outages=(), bhp_outages=(),
           band_edges_lpm=None):
    """True and estimated h, rho_a and friction, with the filter's 2-sigma band (6.3a)."""
    fig, axes = _figure(3, 7.2)
    t = tab["t_s"]
    for ax, key, ylab in ((axes[0], "h", "h [m]"), (axes[1], "rho", r"$\rho_a$ [kg/m³]"),
                          (axes[2], "fqref", friction_label)):
        unit = {"h": "m", "rho": "kgm3", "fqref": "bar"}[key]
        est, sd = tab[f"{key}_est_{unit}"], tab[f"{key}_std_{unit}"]
        if np.any(np.isfinite(tab[f"{key}_true_{unit}"])):
            ax.plot(t, tab[f"{key}_true_{unit}"], label="truth", **STYLE["truth"])
        ax.plot(t, est, label="estimate", **STYLE["estimate"])
        ax.fill_between(t, est - 2 * sd, est + 2 * sd, label=r"estimate $\pm 2\sigma$", **STYLE["band"])
        ax.set_ylabel(ylab)
    axes[0].legend(loc="best")
    return _finish(fig, axes, shade(axes, tab, pout_outages, bhp_outages, band_edges_lpm))


@styled
def state_errors(tab, pout_outages=(), bhp_outages=(), band_edges_lpm=None):
    """Estimated minus true h, rho_a and friction at 1000 l/min, with the filter's 2-sigma band (6.3b), zoomed."""
    fig, axes = _figure(3, 6.4)
    t = tab["t_s"]
    for ax, key, unit, u, ylab in ((axes[0], "h", "m", "m", r"$\hat h - h$ [m]"),
                                   (axes[1], "rho", "kgm3", "kg/m³", r"$\hat\rho_a - \rho_a$ [kg/m³]"),
                                   (axes[2], "fqref", "bar", "bar", "friction error\nat 1000 l/min [bar]")):
        e, sd = tab[f"{key}_est_{unit}"] - tab[f"{key}_true_{unit}"], 2 * tab[f"{key}_std_{unit}"]
        ax.set_ylabel(ylab)
        ax.axhline(0.0, color="0.5", lw=0.7)
        if not np.any(np.isfinite(e)):
            ax.text(0.5, 0.5, "no true value (the high-fidelity well has no such parameter)", ha="center",
                    va="center", transform=ax.transAxes, fontsize=NOTE_PT)
            continue
        ax.plot(t, e, label="estimate − truth", **STYLE["error"])
        ax.fill_between(t, -sd, sd, label=r"filter's $\pm 2\sigma$", **STYLE["band"])
        zoom_errors(ax, t, [("error", e)], [("±2σ", -sd, sd)], unit=u)
    axes[0].legend(loc="lower right")
    return _finish(fig, axes, shade(axes, tab, pout_outages, bhp_outages, band_edges_lpm))


@styled
def error_vs_flow(tab, after_s=None, marks_lpm=(80, 400), band_edges_lpm=None):
    """BHP error against the main-pump flow after the start-up transient, coloured by time, zoomed.

    ``after_s`` defaults to :func:`startup_s` (300 s, or 10 % of a shorter run). On a switched run
    (``active_filter`` column) the band edges ``band_edges_lpm`` are marked.
    """
    t_all = tab["t_s"]
    after_s = startup_s(t_all) if after_s is None else after_s
    after = t_all >= t_all[0] + min(after_s, t_all[-1] - t_all[0])
    fig, ax = plt.subplots(figsize=(8, 3.6), layout="constrained")
    e = (tab["bhp_est_bar"] - tab["bhp_true_bar"])[after]
    sc = ax.scatter(tab["q_in_lpm"][after], e, c=t_all[after], s=5, cmap="viridis")
    fig.colorbar(sc, ax=ax, label="time [s]")
    for i, q in enumerate(marks_lpm):
        ax.axvline(q, color="0.5", ls=":", lw=1.2, label="the thesis's " + " and ".join(f"{m:g}" for m in marks_lpm)
                   + " l/min marks" if i == 0 else None)
    if "active_filter" in tab and band_edges_lpm is not None:
        for i, q in enumerate(band_edges_lpm):
            ax.axvline(q, color="0.35", ls="-.", lw=1.0, label="band edge of the switched filters" if i == 0 else None)
    ax.axhline(0.0, color="0.5", lw=0.7)
    zoom_errors(ax, t_all[after], [("error", e)], t_skip=0.0)
    ax.set_xlabel(r"$q_{in}$ [l/min]")
    ax.set_ylabel("BHP estimate − truth [bar]")
    ax.set_title(f"after the first {after_s:.0f} s")
    ax.legend(loc="lower right")
    ax.grid(alpha=0.3)
    return fig


def bhp_zoom_low_flow(tab, half_width_s=350.0, pout_outages=(), bhp_outages=(), band_edges_lpm=None):
    """:func:`bhp_zoom` around the first time the main-pump flow is at its lowest."""
    i_low = int(np.argmin(tab["q_in_lpm"] + 1e-6 * tab["t_s"]))
    tz = tab["t_s"][i_low]
    return bhp_zoom(tab, max(0.0, tz - half_width_s), min(tab["t_s"][-1], tz + half_width_s),
                    pout_outages, bhp_outages, band_edges_lpm)


@styled
def bhp_zoom(tab, t0, t1, pout_outages=(), bhp_outages=(), band_edges_lpm=None):
    """BHP truth, estimate and telemetry in a time window (thesis figure 6.10b)."""
    m = (tab["t_s"] >= t0) & (tab["t_s"] <= t1)
    sub = {k: v[m] for k, v in tab.items()}
    fig, (ax,) = _figure(1, 3.6)
    _pressure_panel(ax, sub, "bhp", "BHP", is_mud_pulse(tab))
    ax.set_xlim(t0, t1)
    return _finish(fig, [ax], shade([ax], sub, pout_outages, bhp_outages, band_edges_lpm))


def _coincides(y, ref, rel=1e-3):
    """``max |y - ref|`` if it is below ``rel`` of the curves' range, else None."""
    both = np.isfinite(y) & np.isfinite(ref)
    if y.shape != ref.shape or not both.any():
        return None
    d = float(np.max(np.abs(y[both] - ref[both])))
    scale = float(np.ptp(np.r_[y[both], ref[both]])) or float(np.max(np.abs(ref[both]))) or 1.0
    return d if d <= rel * scale else None


@styled
def friction_convergence(runs):
    """Friction-at-1000-l/min estimate against time for several runs (label -> table).

    A run that coincides with an earlier one (within 0.1 % of the range) is drawn dashed
    on top of it, and its legend entry says so and by how much.
    """
    fig, (ax,) = _figure(1, 3.8)
    first = next(iter(runs.values()))
    if np.any(np.isfinite(first["fqref_true_bar"])):
        ax.plot(first["t_s"], first["fqref_true_bar"], label="truth", **STYLE["truth"])
    drawn = []
    cycle = RC["axes.prop_cycle"].by_key()["color"]
    for i, (label, tab) in enumerate(runs.items()):
        y = np.asarray(tab["fqref_est_bar"], dtype=float)
        same = next(((lab, d) for lab, yy in drawn if (d := _coincides(y, yy)) is not None), None)
        kw = dict(color=cycle[i % len(cycle)], lw=1.3)
        if same is not None:
            kw.update(ls=(0, (4, 3)), lw=1.6)
            shown_label = f"{label} — identical to “{same[0]}” within {same[1]:.1g} bar (dashed)"
        ax.plot(tab["t_s"], y, label=shown_label if same is not None else label, **kw)
        drawn.append((label, y))
    ax.set_ylabel("friction at 1000 l/min [bar]")
    ax.legend(loc="best")
    return _finish(fig, [ax])
