"""Sensor and flow-meter faults, injected between the plant and the estimator (for studies and tests).

A fault corrupts what the estimator is given in a time window ``[t0, t1)`` (s, on
the grid ``t_k = k dt``); the plant never sees it (it runs on the pumps' true
flows). :class:`FaultySensors` wraps a :class:`~mpdlib.sensors.telemetry.Telemetry`
and is used by :func:`mpdlib.studies.loop.simulate` in its place. The kinds
(:data:`FAULT_KINDS`):

``nan``, ``inf``
    the samples of ``sensor`` (``"pout"``, the default, or ``"bhp"``) taken in
    the window read NaN or +inf. A BHP sample counts by its stamp (sampling
    time), so it reaches the rig ``bhp_delay_s`` later.
``spike``
    every p_out sample in the window reads ``size_bar`` (default 50 bar) too
    high; ``[t0, t0 + dt)`` is one sample.
``stuck``
    p_out is frozen in the window at its first sample there (the sensor repeats
    one reading exactly).
``negative_flow``
    the measured flow ``sensor`` (``"q_in"``, the default, ``"q_out"`` or
    ``"q_fill"``) reads sign-flipped in the window: the estimator is given
    ``-q`` while the plant runs on ``+q``.
``bad_stamp``
    the first BHP packet that arrives in the window is stamped ``FUTURE_STEPS``
    steps in the future, and a copy of it stamped older than the fusion horizon
    arrives with it (two mis-stamped packets; the real sample is lost).

A fault is given as a mapping ``{"kind": ..., "t0_s": ..., "t1_s": ...[, "sensor": ...,
"size_bar": ...]}`` or a list ``[kind, t0_s, t1_s[, sensor]]`` (:func:`check_faults`).
"""

from dataclasses import dataclass

import numpy as np

from mpdlib import units
from mpdlib.validate import check_real

FAULT_KINDS = ("nan", "inf", "spike", "stuck", "negative_flow", "bad_stamp")
"""The fault kinds (module docstring)."""

SENSORS = {"nan": ("pout", "bhp"), "inf": ("pout", "bhp"), "spike": ("pout",), "stuck": ("pout",),
           "negative_flow": ("q_in", "q_out", "q_fill"), "bad_stamp": ("bhp",)}
"""The sensors each kind may hit; the first is the default."""

SPIKE_BAR = 50.0
"""Default size of a p_out spike, bar (about 1000 sigma of the 0.05 bar sensor)."""

FUTURE_STEPS = 10
"""How far in the future a ``bad_stamp`` packet is stamped, steps."""

_FLOW_INDEX = {"q_in": 0, "q_out": 1, "q_fill": 2}
_KEYS = ("kind", "t0_s", "t1_s", "sensor", "size_bar")


@dataclass(frozen=True)
class Fault:
    """One fault: its kind, window ``[t0, t1)`` in s, the sensor it hits and (spike) its size in Pa."""

    kind: str
    t0: float
    t1: float
    sensor: str
    size: float = 0.0

    def active(self, t):
        """Whether time ``t`` (s) lies in the fault's window."""
        return self.t0 <= t < self.t1

    def edge(self):
        """The fault in edge units, as :func:`check_faults` takes it."""
        d = {"kind": self.kind, "t0_s": self.t0, "t1_s": self.t1, "sensor": self.sensor}
        if self.kind == "spike":
            d["size_bar"] = units.pa_to_bar(self.size)
        return d


def check_faults(name, faults, t_end=None):
    """Check a list of faults (module docstring) and return them as :class:`Fault` (SI).

    Parameters
    ----------
    name : str
        The parameter's name, for the messages.
    faults : list
        Mappings or lists, see the module docstring.
    t_end : float, optional
        Length of the run, s: a window must start inside it.

    Raises
    ------
    ValueError
        Naming the entry, the field, its value and what is allowed.
    """
    if isinstance(faults, (str, bytes, dict)) or not hasattr(faults, "__iter__"):
        raise ValueError(f"{name} = {faults!r} must be a list of faults, each {{kind, t0_s, t1_s[, sensor]}} "
                         f"or [kind, t0_s, t1_s[, sensor]]; kinds {list(FAULT_KINDS)}")
    out = []
    for i, f in enumerate(faults):
        where = f"{name}[{i}]"
        if isinstance(f, dict):
            unknown = sorted(set(f) - set(_KEYS))
            if unknown:
                raise ValueError(f"{where} has unknown field(s) {unknown}; allowed fields {list(_KEYS)}")
            d = dict(f)
        elif isinstance(f, (list, tuple)) and 3 <= len(f) <= 4:
            d = dict(zip(_KEYS, f))
        else:
            raise ValueError(f"{where} = {f!r} must be a mapping {{kind, t0_s, t1_s[, sensor, size_bar]}} or a "
                             f"list [kind, t0_s, t1_s[, sensor]]")
        for key in ("kind", "t0_s", "t1_s"):
            if key not in d:
                raise ValueError(f"{where} has no {key}; a fault needs kind, t0_s and t1_s")
        kind = d["kind"]
        if kind not in FAULT_KINDS:
            raise ValueError(f"{where}.kind = {kind!r} is not a fault kind; allowed kinds {list(FAULT_KINDS)}")
        t0 = check_real(f"{where}.t0_s", d["t0_s"], lo=0.0, hi=t_end, hi_open=t_end is not None, unit="s")
        t1 = check_real(f"{where}.t1_s", d["t1_s"], lo=t0, lo_open=True, unit="s")
        sensor = d.get("sensor", SENSORS[kind][0])
        if sensor not in SENSORS[kind]:
            raise ValueError(f"{where}.sensor = {sensor!r} is not allowed for kind {kind!r}; "
                             f"allowed {list(SENSORS[kind])}")
        if "size_bar" in d and kind != "spike":
            raise ValueError(f"{where}.size_bar is only used by kind 'spike', not {kind!r}")
        size = check_real(f"{where}.size_bar", d.get("size_bar", SPIKE_BAR), unit="bar") if kind == "spike" else 0.0
        out.append(Fault(kind, t0, t1, sensor, units.bar_to_pa(size)))
    return tuple(out)


class FaultySensors:
    """A telemetry whose samples, packets and flow readings carry the faults of :func:`check_faults`.

    Parameters
    ----------
    sensors : mpdlib.sensors.telemetry.Telemetry
        The healthy sensors (their noise stream is drawn as without faults).
    faults : sequence of Fault
    horizon : int
        The fusion's late-sample horizon in steps (:func:`~mpdlib.estimation.fusion.horizon_steps`),
        to stamp a ``bad_stamp`` packet older than it.
    """

    def __init__(self, sensors, faults, horizon):
        self.sensors, self.faults, self.horizon = sensors, tuple(faults), int(horizon)
        self.dt, self.cfg = sensors.dt, sensors.cfg
        self._frozen = {}          # stuck fault index -> the frozen reading
        self._stamped = set()      # bad_stamp faults already applied

    def flows(self, k, u):
        """The flows the meters read at step ``k``: ``u`` with the ``negative_flow`` faults applied."""
        t = k * self.dt
        u = np.array(self.sensors.flows(k, u), dtype=float)
        for f in self.faults:
            if f.kind == "negative_flow" and f.active(t):
                u[..., _FLOW_INDEX[f.sensor]] *= -1.0
        return u

    def sample(self, k, p_out, bhp, q_in):
        """:meth:`Telemetry.sample <mpdlib.sensors.telemetry.Telemetry.sample>` with the pressure faults applied."""
        z_pout, arrivals = self.sensors.sample(k, p_out, bhp, q_in)
        t = k * self.dt
        for i, f in enumerate(self.faults):
            if f.sensor == "pout":
                if z_pout is None or not f.active(t):
                    continue
                if f.kind == "stuck":
                    z_pout = self._frozen.setdefault(i, z_pout)
                elif f.kind == "spike":
                    z_pout = z_pout + f.size
                else:                                  # nan, inf
                    z_pout = z_pout * 0.0 + (np.nan if f.kind == "nan" else np.inf)
            elif f.kind in ("nan", "inf"):             # BHP, by the sample's stamp
                bad = np.nan if f.kind == "nan" else np.inf
                arrivals = [(s, z * 0.0 + bad) if f.active(s * self.dt) else (s, z) for s, z in arrivals]
            elif f.kind == "bad_stamp" and f.active(t) and arrivals and i not in self._stamped:
                self._stamped.add(i)
                z = arrivals[0][1]
                arrivals = [(k + FUTURE_STEPS, z), (k - self.horizon - FUTURE_STEPS, z)] + list(arrivals[1:])
        return z_pout, arrivals
