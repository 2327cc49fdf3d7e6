"""Hydrostatic tank: the pressure error averaged over the frames of a time window, not at one instant.

    floodsph run hydrostatic --out runs/hydro [--set …]
    python benchmarks/hydrostatic_bias.py runs/hydro [T_FROM]        # default T_FROM = 1.0 s

The tank rings (a slow vertical oscillation left by the start, damped by whatever viscosity acts on
the walls), so the error of the last frame alone (the `floodsph validate hydrostatic` metric) depends
on the phase it catches. This prints, over the frames with t ≥ T_FROM: the mean, min and max of the
pressure-head error p/(ρ0 g) − (H − z) of the fluid in the bottom 5 cm [m], and the mean of the
pressure-head RMSE below H − 3 cm [m] (H = 0.3 m, the case's depth).
"""

from __future__ import annotations

import sys

import numpy as np

from floodsph.output.reader import frame_times, read_frame
from floodsph.particles import KIND_FLUID

H, RHO0, G = 0.3, 1000.0, 9.81


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    t_from = float(argv[1]) if len(argv) > 1 else 1.0
    bottom, rmse = [], []
    for _, t, path in frame_times(argv[0]):
        if t < t_from - 1e-9:
            continue
        f = read_frame(path)
        fluid = f["kind"] == KIND_FLUID
        z = f["position"][fluid, -1]
        err = f["pressure"][fluid] / (RHO0 * G) - (H - z)
        bottom.append(err[z < 0.05].mean())
        rmse.append(np.sqrt(np.mean(err[z < H - 0.03] ** 2)))
    b = np.array(bottom)
    print(f"{len(b)} frames, t >= {t_from:g} s: bottom bias mean {b.mean():.4f} m (min {b.min():.4f}, max {b.max():.4f}); "
          f"pressure-head RMSE mean {np.mean(rmse):.4f} m")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
