"""Scenarios of the kick and loss chapters: flow profiles, zones sized against the well, and recorded wells.

A scenario is a timing and a size. The timing sets the flow profile and when the zone
starts to flow:

``steady``
    drilling at 1300 l/min; the bit drills into the zone at ``T_EVENT`` (the zone opens).
``flow_change``
    a kick: the flow falls from 1500 to 900 l/min at ``T_EVENT`` (one minute of ramp); the zone
    is open all along and starts to flow when the annulus friction that kept it shut is gone.
    A loss: the flow rises from 900 to 1500 l/min and the added friction breaks the zone down.
``connection``
    (kicks) the pumps ramp from 1300 l/min to zero at ``T_EVENT``, stay off for 10 minutes
    (mud pulse silent) and ramp back; the zone, open all along, flows while the pumps are off.

The size is a productivity (injectivity) index in l/min per bar and a pressure difference
in bar: the underbalance of the reservoir against the well at the flow it kicks at (steady
BHP of the high-fidelity well there), or the overbalance of the well against the fracture
pressure. The initial rate is their product. Pump flows hold ``q_out = q_in`` (AGR) so the
level moves only with the influx, the loss and the well's own compressibility.

The kick-free cycle strings the studies' profiles together (nominal, high flow, level steps,
nominal again: flow steps, ramps and a connection each), with a one-minute ramp between them.
"""

import numpy as np

from mpdlib import units
from mpdlib.plant.wellsim.zones import InfluxZone, LossZone
from mpdlib.studies.profiles import PROFILES, FlowProfile
from mpdlib.validate import check_choice

T_EVENT = 600.0
"""When the event's trigger starts (zone opens, flow changes, pumps stop), s: ten minutes of settled filter first."""

TIMINGS = {"kick": ("steady", "flow_change", "connection"), "loss": ("steady", "flow_change")}

_FLOWS = {  # (q before, q after) in l/min for each timing
    ("kick", "steady"): (1300.0, 1300.0), ("kick", "flow_change"): (1500.0, 900.0),
    ("kick", "connection"): (1300.0, 0.0), ("loss", "steady"): (1300.0, 1300.0),
    ("loss", "flow_change"): (900.0, 1500.0),
}
CONNECTION_S = 600.0
"""Pumps-off time of a connection, s."""

RAMP_S = 60.0
"""Ramp time of a flow change, s (within the pumps' 1000 l/min per minute); a stop takes 90 s."""

KICKFREE_CYCLE = ("nominal", "high_flow", "level_steps", "nominal")
"""The studies' profiles of one kick-free cycle."""


def scenario_table(event, timing, system, t_end):
    """Breakpoints ``(t, q_in, q_out, q_fill)`` (s, l/min) of a scenario's profile."""
    check_choice("event", event, tuple(TIMINGS))
    check_choice("timing", timing, TIMINGS[event])
    q0, q1 = _FLOWS[(event, timing)]
    rows = [(0.0, q0), (T_EVENT, q0)]
    if timing == "connection":
        stop = T_EVENT + 90.0
        rows += [(stop, 0.0), (stop + CONNECTION_S, 0.0), (stop + CONNECTION_S + 90.0, q0)]
    elif timing == "flow_change":
        rows += [(T_EVENT + RAMP_S, q1)]
    rows.append((max(t_end, rows[-1][0] + 1.0), rows[-1][1]))
    return [(t, q, q, 0.0) for t, q in rows]


def kickfree_table(system, cycles=1):
    """Breakpoints of ``cycles`` kick-free cycles (:data:`KICKFREE_CYCLE`), with a ramp between profiles."""
    rows, t0 = [], 0.0
    for _ in range(cycles):
        for name in KICKFREE_CYCLE:
            tab = PROFILES[(name, system)]
            if rows:
                t0 = rows[-1][0] + RAMP_S
            rows += [(t0 + r[0], r[1], r[2], r[3]) for r in tab]
    return rows


def profile(table, q_max, system):
    """A :class:`~mpdlib.studies.profiles.FlowProfile` from breakpoints in s and l/min."""
    return FlowProfile(table, q_max, system)


def reference_bhp(event, timing, rec):
    """The BHP (Pa) before the event and after it in the zone-free recording ``rec`` of the scenario's profile.

    Before: the mean over the minute before :data:`T_EVENT`. After: the same for ``steady``; the mean of the last
    minute for ``flow_change`` (settled at the new flow); the lowest BHP with the pumps off for ``connection``
    (the well keeps some of its friction pressure at rest: the mud's yield stress holds it).
    """
    t, bhp = rec["t"], rec["bhp"]
    before = float(bhp[(t >= T_EVENT - 60.0) & (t < T_EVENT)].mean())
    if timing == "steady":
        return before, before
    if timing == "flow_change":
        return before, float(bhp[t >= t[-1] - 60.0].mean())
    off = (t > T_EVENT) & (rec["q_in"] == 0.0)
    return before, float(bhp[off].min())


def zone(event, timing, size, bhp_ref, depth, rho_influx=1030.0):
    """The zone of a scenario, sized against the zone-free well's BHP ``bhp_ref = (before, after)`` (Pa).

    ``size = (index_lpm_per_bar, dp_bar)``. A kick's reservoir pressure is ``dp`` above the BHP the well falls to
    (``after``); a loss's fracture pressure ``dp`` below the BHP the well rises to. Before a flow change or a
    connection the zone must stay shut, so ``dp`` must be less than the BHP the change moves.
    """
    index, dp = float(size[0]), float(size[1])
    b0, b1 = bhp_ref
    dp_pa = units.bar_to_pa(dp)
    room = abs(b0 - b1)
    if timing != "steady" and not 0.0 < dp_pa < room:
        raise ValueError(f"size dp = {dp:g} bar: a {event} at a {timing.replace('_', ' ')} needs the zone shut "
                         f"before it; allowed range (0, {units.pa_to_bar(room):.2f}) bar (the BHP the change moves "
                         f"in this well)")
    t_open = T_EVENT if timing == "steady" else 0.0
    ii = units.lpm_to_m3s(index) / 1e5
    if event == "kick":
        return InfluxZone(depth, b1 + dp_pa, ii, rho_influx, t_open)
    return LossZone(depth, b1 - dp_pa, ii, t_open)


RECORD_KEYS = ("t", "p_out", "bhp", "h", "rho_a", "q_in", "q_out", "q_fill", "q_influx", "q_loss", "influx_volume",
               "loss_volume")


def record(plant, prof, t_end, dt, v_stop=None):
    """Run ``plant`` over ``prof`` once and keep its outputs (:data:`RECORD_KEYS`) as arrays, SI.

    With ``v_stop`` (m^3) the run ends at the step where the influx or the loss reaches it: the well would be
    shut in, and the riser has room for only so much.
    """
    n = int(round(t_end / dt)) + 1
    out = {k: np.empty(n) for k in RECORD_KEYS}
    o = plant.reset(*prof.at(0.0))
    for k in range(n):
        if k:
            o = plant.step(dt, *prof.at((k - 1) * dt))
        for key in RECORD_KEYS:
            out[key][k] = o[key]
        if v_stop is not None and max(o["influx_volume"], o["loss_volume"]) >= v_stop:
            return {key: v[:k + 1] for key, v in out.items()}
    return out


def reference_length(timing):
    """Length of the zone-free run that gives a scenario's reference BHP (:func:`reference_bhp`), s: to the end
    of the pumps-off time of a connection, ten minutes past a flow change, a minute past the event otherwise."""
    return {"connection": T_EVENT + 90.0 + CONNECTION_S, "flow_change": T_EVENT + RAMP_S + 600.0}.get(
        timing, T_EVENT + 60.0)


def run_length(event, timing, size, v_target=1.2, lo=1200.0, hi=7200.0):
    """Length of a scenario's run, s: long enough for the initial rate to bring ``v_target`` m^3, within [lo, hi]
    after the event (a connection: 1200 s after the pumps are back)."""
    if timing == "connection":
        return T_EVENT + 180.0 + CONNECTION_S + lo
    q = units.lpm_to_m3s(float(size[0]) * float(size[1]))
    return T_EVENT + float(np.clip(v_target / q, lo, hi))
