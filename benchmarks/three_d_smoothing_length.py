"""The 3D default smoothing length: a round tank at rest with h = 1.5·dx (the default) and h = √3·dx.

    python benchmarks/three_d_smoothing_length.py [--dx 0.02] [--t-end 1.5]

Water 0.2 m deep in a cylinder of radius 0.12 m (cylindrical shell wall with its bottom, DBC),
started hydrostatic and run to t_end: the pressure of the fluid particles binned by height against
ρ0 g (H − z), the largest speed left, the wall time and the neighbours within 2h. Both smoothing
lengths run in this one invocation (2-core VM: compare the wall times as a ratio).
"""

from __future__ import annotations

import argparse
import math
import time

import numpy as np

from floodsph.case.build import build_case
from floodsph.config.consistency import neighbour_count
from floodsph.config.load import validate_config
from floodsph.particles import KIND_FLUID
from floodsph.simulation import Simulation


def round_tank(dx: float, t_end: float, coef_h: float | None) -> dict:
    depth, radius = 0.2, 0.12
    cfg = {"case": {"name": "round-tank"}, "domain": {"min": [-0.25, -0.25, -0.15], "max": [0.25, 0.25, 0.35]},
           "particles": {"dx": dx}, "walls": {"condition": "dbc"}, "physics": {"alpha": 0.05},
           "time": {"t_end": t_end, "output_interval": t_end},
           "fluid": [{"shape": "cylinder", "center": [0, 0], "radius": radius, "z_min": 0.0, "z_max": depth}],
           "wall": [{"shape": "cylinder", "center": [0, 0], "radius": radius, "z_min": 0.0, "z_max": 0.3,
                     "bottom": True}]}
    if coef_h is not None:
        cfg["physics"]["coef_h"] = coef_h
    case = build_case(validate_config(cfg))
    sim = Simulation(case)
    t0 = time.perf_counter()
    sim.run()
    wall = time.perf_counter() - t0
    sim.refresh_pressure()
    p = sim.particles
    f = p.kind[: p.n] == KIND_FLUID
    z, press = p.pos[: p.n, 2][f], p.press[: p.n][f]
    bins = []
    for z_lo in np.arange(0.0, depth - 3 * dx, 2 * dx):
        sel = (z >= z_lo) & (z < z_lo + 2 * dx)
        bins.append(float(press[sel].mean() / (1000.0 * 9.81 * (depth - z[sel])).mean() - 1.0))
    return {"h_over_dx": case.constants.h / dx, "neighbours": neighbour_count(3, case.constants.h / dx / math.sqrt(3)),
            "particles": int(p.n), "steps": sim.stats.steps, "wall_s": wall,
            "pressure_error_max": max(abs(b) for b in bins), "pressure_error_by_height": bins,
            "speed_max_ms": float(np.abs(p.vel[: p.n][f]).max())}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--dx", type=float, default=0.02)
    ap.add_argument("--t-end", type=float, default=1.5)
    args = ap.parse_args()
    rows = {"1.5 dx (default)": round_tank(args.dx, args.t_end, None), "sqrt(3) dx": round_tank(args.dx, args.t_end, 1.0)}
    print("| h | neighbours in 2h | particles | steps | wall [s] | max pressure error | by height (2dx bins from the bed) | max speed [m/s] |")
    print("|---|---|---|---|---|---|---|---|")
    for name, r in rows.items():
        print(f"| {name} | {r['neighbours']:.0f} | {r['particles']} | {r['steps']} | {r['wall_s']:.1f} | "
              f"{100 * r['pressure_error_max']:.1f} % | {', '.join(f'{100 * b:+.1f}' for b in r['pressure_error_by_height'])} % | "
              f"{r['speed_max_ms']:.3f} |")


if __name__ == "__main__":
    main()
