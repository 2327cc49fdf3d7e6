"""Would a float32 pair loop pay? Times the symmetric pair loop on float64 and on float32 inputs.

    python benchmarks/float32_pair_loop.py [--particles 20000] [--evaluations 100] [--warm-steps 200]

The bench case (dambreak-dry, the defaults) is run ``--warm-steps`` steps so that the state is a
flowing one, then the same sorted state is handed to the symmetric pair loop
(`physics/rhs_symmetric.py`) ``--evaluations`` times, alternately:

- as the solver holds it, float64;
- with positions, velocities, densities, masses, P/ρ², sound speeds and volumes cast to float32,
  and the pair constants too, so that the pair arithmetic itself is float32. The per-chunk sums
  stay float64 ("float64 accumulation where it matters").

The same compiled loop runs both ways: Numba compiles a float32 twin from the same source.
Printed: the time per evaluation of each, their ratio, and the largest difference of the rates,
relative to the largest rate. The casts themselves are not timed: a float32 option would keep
float32 copies, not cast per evaluation.
"""

from __future__ import annotations

import argparse
import time

import numba
import numpy as np

from floodsph.bench import _step, scaled_case
from floodsph.physics.pair_terms import PairConstants
from floodsph.physics.rhs import RateOutput, RateState, particle_state
from floodsph.physics.rhs_symmetric import NEIGHBOURS_WALK, NeighbourList, empty_record, particle_rates_symmetric
from floodsph.simulation import Simulation


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=20000)
    p.add_argument("--evaluations", type=int, default=100)
    p.add_argument("--warm-steps", type=int, default=200)
    args = p.parse_args(argv)

    sim = Simulation(scaled_case(args.particles))
    for _ in range(args.warm_steps):
        _step(sim)
    ps, c, rates = sim.particles, sim.constants, sim.rates
    sim.cell_list.sort(ps, sim.scratch)
    n = ps.n
    press, sound, prr, vol = (np.zeros(ps.capacity) for _ in range(4))
    particle_state(ps.rho, ps.mass, n, c.rho0, c.B, c.c0, c.gamma, press, sound, prr, vol)
    tau = np.zeros((0, 3))
    cells = sim.cell_list.as_tuple()
    threads = numba.get_num_threads()
    rows = rates.fill_chunk_table(n, threads, sim.cell_list)  # the chunks a run would use
    window = rates.chunk_table
    counter = np.zeros(2, dtype=np.int64)
    walk = NeighbourList(*empty_record(0, 1, sim.constants.dim), 1, NEIGHBOURS_WALK,
                         sim.cell_list.grid.cell_size ** 2)  # the cell walk, nothing recorded

    def variant(dtype):
        cast = (lambda a: a.astype(dtype)) if dtype != np.float64 else (lambda a: a)
        state = RateState(cast(ps.pos), cast(ps.vel), cast(ps.rho), cast(ps.mass), ps.kind, cast(prr), cast(sound),
                          cast(tau), cast(vol))
        k = rates.pair_constants
        consts = PairConstants(*[dtype(v) if isinstance(v, float) else v for v in k])
        gravity = tuple(dtype(g) for g in rates.gravity)
        out = RateOutput(np.zeros_like(ps.pos), np.zeros(ps.capacity), np.zeros(ps.capacity))
        part = np.zeros((rows, c.dim + 3))
        return state, consts, gravity, out, part

    runs = {"float64": variant(np.float64), "float32": variant(np.float32)}
    for state, consts, gravity, out, part in runs.values():  # compile, not timed
        particle_rates_symmetric(state, n, sim.cell_list.cell_of, cells, consts, gravity, out, window, part, counter, threads,
                                 walk)
    elapsed = dict.fromkeys(runs, 0.0)
    for _ in range(args.evaluations):
        for name, (state, consts, gravity, out, part) in runs.items():
            t0 = time.perf_counter()
            particle_rates_symmetric(state, n, sim.cell_list.cell_of, cells, consts, gravity, out, window, part,
                                     counter, threads, walk)
            elapsed[name] += time.perf_counter() - t0
    (_, _, _, o64, _), (_, _, _, o32, _) = runs["float64"], runs["float32"]
    acc_err = np.abs(o32.acc[:n] - o64.acc[:n]).max() / np.abs(o64.acc[:n]).max()
    drho_err = np.abs(o32.drho[:n] - o64.drho[:n]).max() / np.abs(o64.drho[:n]).max()
    per = {k: v / args.evaluations * 1e3 for k, v in elapsed.items()}
    print(f"{n} particles, {threads} thread(s), {args.evaluations} evaluations each, alternated")
    print(f"float64: {per['float64']:.3f} ms per evaluation")
    print(f"float32: {per['float32']:.3f} ms per evaluation  (float32 / float64 = {per['float32'] / per['float64']:.3f})")
    print(f"largest difference, relative to the largest rate: dv/dt {acc_err:.2e}, dρ/dt {drho_err:.2e}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
