"""Real-time factor of the well simulator: ``python -m mpdlib.plant.wellsim.bench [n_cells]``.

The run is the runner's calling pattern: ``step(1.0, ...)`` called once per
simulated second, from the AGR steady state at 1000 l/min, with steps of the
extraction-pump rate every 250 s and of the main pump every 1000 s.
"""

import sys
import time

from mpdlib.units import lpm_to_m3s
from mpdlib.plant.wellsim.plant import WellSimPlant


def realtime_factor(n_cells=100, t_end=3000.0, system="agr"):
    """Run ``t_end`` s in 1 s steps and return ``(wall seconds, real-time factor, n_cells)``."""
    plant = WellSimPlant(system, n_cells=n_cells)
    q = lpm_to_m3s(1000.0)
    plant.reset(q, q)
    n = int(round(t_end))
    t0 = time.perf_counter()
    for k in range(n):
        q_in = q if (k // 1000) % 2 == 0 else lpm_to_m3s(600.0)
        q_out = q_in + lpm_to_m3s(40.0) * (1 if (k // 250) % 2 else -1)
        plant.step(1.0, q_in, q_out, 0.0)
    wall = time.perf_counter() - t0
    return wall, t_end / wall, plant.sim.n_cells


def main(argv=None):
    """Print the real-time factor for the given numbers of volumes (default 100 and 200)."""
    argv = sys.argv[1:] if argv is None else argv
    for n in ([int(a) for a in argv] or [100, 200]):
        wall, rtf, cells = realtime_factor(n)
        print(f"wellsim: {cells} volumes, 3000 s simulated in {wall:.2f} s wall: {rtf:.0f}x real time")


if __name__ == "__main__":
    main()
