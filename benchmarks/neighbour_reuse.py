"""What the reuse of the first evaluation's neighbours saves: two runs of one case, alternated.

    python benchmarks/neighbour_reuse.py [--case dambreak-dry] [--particles 20000] [--dim 2] [--dx DX] [--steps 400]
                                         [--block 20]

Two simulations of the same case step side by side, ``--block`` steps at a time in turn: one whose
second rate evaluation of each step walks the candidates its first recorded (the default,
physics/rhs_symmetric.py), one that walks the cell stencil in both (``reuse_neighbours=False``). Each
block is timed; the medians of the two are compared, so both see the same load on a shared machine.
``--case dambreak-dry`` with ``--particles`` (and ``--dim 3``: its 3D form) is the bench case (floodsph
bench); any other case runs at
its own resolution or at ``--dx``. At the end the two runs' particles are compared: they must be the
same bit for bit (the script exits 1 if not).
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from floodsph.bench import _step, scaled_case
from floodsph.case.build import build_case
from floodsph.config.load import load_case_config
from floodsph.simulation import Simulation


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--case", default="dambreak-dry")
    p.add_argument("--particles", type=int, default=20000, help="bench case size (dambreak-dry only)")
    p.add_argument("--dim", type=int, choices=(2, 3), default=2, help="the bench case in 2D or 3D (dambreak-dry only)")
    p.add_argument("--dx", type=float, help="resolution of another case [m] (default: its own)")
    p.add_argument("--steps", type=int, default=400)
    p.add_argument("--block", type=int, default=20)
    args = p.parse_args(argv)

    def case():
        if args.case == "dambreak-dry" and args.dx is None:
            return scaled_case(args.particles, (), args.dim)
        return build_case(load_case_config(args.case, dx=args.dx))

    sims = {"reuse": Simulation(case()), "walk": Simulation(case(), reuse_neighbours=False)}
    for sim in sims.values():
        sim.prepare()
        _step(sim)  # JIT compile or cache load
    times = {name: [] for name in sims}
    steps = {name: 0 for name in sims}
    for _ in range(max(1, args.steps // args.block)):
        for name, sim in sims.items():
            t0 = time.perf_counter()
            for _ in range(args.block):
                _step(sim)
            times[name].append((time.perf_counter() - t0) / args.block)
            steps[name] += args.block
    a, b = sims["reuse"], sims["walk"]
    n = a.particles.n
    print(f"{args.case}: {n} particles, {steps['reuse']} steps each in blocks of {args.block}, alternated")
    for name, t in times.items():
        t = np.array(t) * 1e3
        print(f"{name:6s} median {np.median(t):8.3f} ms/step  (min {t.min():.3f})")
    ratio = np.median(times["reuse"]) / np.median(times["walk"])
    print(f"reuse / walk = {ratio:.3f}; second evaluations from the record: {a.rates.reused_evaluations} of "
          f"{steps['reuse'] + 1}")
    same = a.particles.n == b.particles.n and all(
        np.array_equal(getattr(a.particles, f)[:n], getattr(b.particles, f)[:n]) for f in ("ident", "kind"))
    if not same:
        print("particles of the two runs: DIFFERENT (ids or kinds)")
        return 1
    dpos = float(np.abs(a.particles.pos[:n] - b.particles.pos[:n]).max())
    drho = float(np.abs(a.particles.rho[:n] - b.particles.rho[:n]).max())
    print(f"particles of the two runs: the same; largest differences {dpos:.2e} m in position, "
          f"{drho:.2e} kg/m³ in density" + (" (identical)" if dpos == 0.0 and drho == 0.0 else ""))
    return 0 if dpos == 0.0 and drho == 0.0 else 1


if __name__ == "__main__":
    raise SystemExit(main())
