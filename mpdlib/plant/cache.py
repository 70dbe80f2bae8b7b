"""Record an open-loop plant once and replay it for other runs of the same configuration.

The high-fidelity well is deterministic and, in an estimation study, open loop:
its flows come from the profile and it draws no random numbers (the seed drives
the sensor noise only). Runs that differ only in the seed or the estimator see
exactly the same plant outputs. :func:`mpdlib.studies.estimation.run_study` accepts a
``cache`` dict: the first run of a plant configuration records every call and
output, later runs replay them, and a replay refuses any call that differs from
the recording, so a cache can never hand a run outputs it did not ask for.
"""


class Recorder:
    """Pass-through to a real plant that records every call and its outputs."""

    def __init__(self, plant):
        self.plant, self.calls = plant, []

    def reset(self, *u):
        out = self.plant.reset(*u)
        self.calls.append((("reset",) + tuple(u), dict(out)))
        return out

    def step(self, dt, *u):
        out = self.plant.step(dt, *u)
        self.calls.append((("step", dt) + tuple(u), dict(out)))
        return out


class Replay:
    """Plays a :class:`Recorder`'s calls back, refusing any call that differs from the recording."""

    def __init__(self, rec):
        self.calls, self.i = rec.calls, 0

    def _next(self, call):
        if self.i >= len(self.calls):
            raise RuntimeError(f"replayed plant: call {self.i} {call} is past the end of the recording")
        rec_call, out = self.calls[self.i]
        if call != rec_call:
            raise RuntimeError(f"replayed plant: call {self.i} is {call}, recorded {rec_call}")
        self.i += 1
        return dict(out)

    def reset(self, *u):
        return self._next(("reset",) + tuple(u))

    def step(self, dt, *u):
        return self._next(("step", dt) + tuple(u))


def cached(cache, key, make):
    """The plant for ``key``: a :class:`Replay` if ``cache`` holds a recording, else a new recording."""
    if key in cache:
        return Replay(cache[key])
    cache[key] = Recorder(make())
    return cache[key]
