"""Where the cost per particle-step of `floodsph bench --scaling` goes, size by size: phase times and pairs.

    python benchmarks/scaling_profile.py [--sizes 1e4,3e4,1e5,3e5,1e6] [--particle-steps 2e7]

For each size, the bench case (the dry dam break scaled to about N particles) runs the steps that
`floodsph bench --scaling` times, with the phase timers of `floodsph run --profile` on. Printed per size:
M particle-steps/s, ns per particle-step of each phase (pair loop, sort, mDBC, …), and the forward pairs
per particle that the pair loop's neighbour record holds after the last step (the first evaluation of
each step records them), with the pair loop's ns per pair and evaluation. The thread count is Numba's
(`NUMBA_NUM_THREADS`). docs/performance.md ("Timed in rounds") reads these.
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from floodsph.bench import _step, scaled_case
from floodsph.physics.rhs_symmetric import RECORD_END
from floodsph.simulation import Simulation


def recorded_pairs(sim: Simulation) -> float:
    """Mean forward pairs per particle in the 2D neighbour record (int32 entries, each record ended by RECORD_END)."""
    rates = sim.rates
    n = sim.n_live
    start = rates._near_start[:n].astype(np.int64)
    if rates._near.dtype != np.int32 or np.any(start < 0):
        raise SystemExit("scaling_profile: needs the 2D bench with every particle recorded")
    ends = np.flatnonzero(rates._near == RECORD_END)
    return float(np.mean(ends[np.searchsorted(ends, start)] - start))


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--sizes", default="1e4,3e4,1e5,3e5,1e6", help="comma-separated particle counts")
    p.add_argument("--particle-steps", type=float, default=2e7, help="work per size, as in floodsph bench --scaling")
    args = p.parse_args(argv)
    for size in (int(float(s)) for s in args.sizes.split(",")):
        steps = int(max(10, min(500, args.particle_steps / size)))
        sim = Simulation(scaled_case(size), profile=True)
        sim.prepare()
        _step(sim)  # JIT compile or cache load, not timed
        sim.timer.reset()
        particle_steps = 0
        t0 = time.perf_counter()
        for _ in range(steps):
            particle_steps += sim.n_live
            _step(sim)
        wall = time.perf_counter() - t0
        phases = {k: v / particle_steps * 1e9 for k, v in sim.timer.seconds.items() if v > 0}
        pairs = recorded_pairs(sim)
        print(f"{sim.n_live:>9d} particles {steps:>4d} steps  {particle_steps / wall / 1e6:6.3f} M particle-steps/s  "
              f"{pairs:5.2f} pairs/particle  pair loop {phases.get('pair_loop', 0.0) / (2 * pairs):5.2f} ns/pair/evaluation")
        print("    ns/particle-step: " + "  ".join(f"{k} {v:.0f}" for k, v in sorted(phases.items(), key=lambda x: -x[1])),
              flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
