"""Seeded noise streams: one generator per run, drawn in the order they are asked for.

Every random number of a run comes from ``np.random.default_rng(seed)`` or a
child of its :class:`numpy.random.SeedSequence`. A :class:`NoiseStream` hands
out standard-normal draws, one per call of :meth:`NoiseStream.draw`:

* for one run (a single :class:`numpy.random.Generator`) a Python float, drawn
  on the spot;
* for a batch (a sequence of generators, one per run) an array ``(R,)``, the
  next draw of each run's generator, taken from blocks that each generator
  draws ahead. A block of ``standard_normal`` values equals the same number of
  single draws, so run ``r`` of a batch sees exactly the numbers a single run
  with the same generator sees (``tests/test_noise.py`` checks this).
"""

import numpy as np

from mpdlib.validate import check_int


class NoiseStream:
    """Standard-normal draws for one run or a batch of runs.

    Parameters
    ----------
    rng : numpy.random.Generator or sequence of Generator
        One generator (one run), or one generator per run.
    block : int
        Draws taken ahead per generator in batch mode.
    """

    def __init__(self, rng, block=1024):
        self.block = check_int("block", block, lo=1)
        if isinstance(rng, np.random.Generator) or rng is None:
            self.rngs, self.n_runs = rng, None
        else:
            self.rngs = list(rng)
            if not self.rngs or not all(isinstance(g, np.random.Generator) for g in self.rngs):
                raise ValueError(f"rng = {rng!r} must be a numpy Generator or a non-empty sequence of them")
            self.n_runs = len(self.rngs)
            self._buf = np.empty((self.n_runs, 0))
            self._i = 0

    def draw(self):
        """The next standard-normal draw: a float for one run, an array ``(R,)`` for a batch."""
        if self.n_runs is None:
            if self.rngs is None:
                raise ValueError("this stream has no generator (rng = None); give a seeded numpy Generator")
            return self.rngs.standard_normal()
        if self._i >= self._buf.shape[1]:
            self._buf = np.stack([g.standard_normal(self.block) for g in self.rngs])
            self._i = 0
        v = self._buf[:, self._i]
        self._i += 1
        return v


def spawn(seed, n=2):
    """The ``n`` child generators of ``np.random.SeedSequence(seed)`` (plant, sensors, ...)."""
    return [np.random.default_rng(s) for s in np.random.SeedSequence(check_int("seed", seed, lo=0)).spawn(n)]


def spawn_runs(seeds, n=2):
    """For a batch of seeds, the ``n`` streams as lists of per-run generators: ``[[g_0(s) for s], ...]``."""
    per_seed = [spawn(s, n) for s in seeds]
    return [[gens[i] for gens in per_seed] for i in range(n)]
