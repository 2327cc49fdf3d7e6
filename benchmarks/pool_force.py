"""The pool force check of issue 33: a still pool (shape = "level") on a sloped DEM (shape = "terrain") against a
building from a mesh (shape = "mesh"); the targets are a largest speed under 1 % of √(g H) after 1 s and the
water's horizontal load on the building's wetted face equal to ½ ρ g H² B within 3 %.

    python benchmarks/pool_force.py OUT [--dx 0.02] [--t-end 1.0] [--flat]

``--flat``: the same pool and building on a flat tank floor, the building a lattice-aligned block (no DEM, no
mesh): what the method gives on the simplest geometry.

Runs the case in OUT/run (a folder that exists is read, not run again) and prints the largest fluid speed at
each frame against √(g H), and the mean horizontal force over successive quarters of a second against
½ ρ g H² B (H = 0.1 m at the face, along a contour line; B = 0.2 m; the side faces' loads cancel along x and
the back face stands against the tank's wall, dry).
"""

from __future__ import annotations

import argparse
import csv
import math
from pathlib import Path

import numpy as np
import rasterio
import trimesh
from rasterio.transform import Affine

from floodsph.output.reader import read_frame
from floodsph.particles import KIND_FLUID
from floodsph.runner import run_case

G, RHO0 = 9.81, 1000.0
SLOPE = 0.02  #: the ground rises 2 % along x: its contour lines run along y
FACE_X, FACE_Y = 0.40, (0.10, 0.30)  #: the building's wetted face: the plane x = 0.40 m, y in [0.10, 0.30] m
LEVEL = 0.10 + SLOPE * FACE_X  #: the pool's surface [m]: 0.10 m deep at the face


def ground(x):
    """The DEM's plane [m] at x [m]."""
    return SLOPE * np.asarray(x)


def write_site(tmp_path) -> None:
    cell, nx, ny = 0.05, 14, 10  # [−0.05, 0.65] × [−0.05, 0.45] m, case frame (no [site])
    xc = -0.05 + (np.arange(nx) + 0.5) * cell
    with rasterio.open(tmp_path / "slope.tif", "w", driver="GTiff", width=nx, height=ny, count=1, dtype="float64",
                       transform=Affine(cell, 0.0, -0.05, 0.0, -cell, 0.45)) as ds:
        ds.write(np.tile(ground(xc), (ny, 1)), 1)
    # the building: a box from the face to the tank's end wall, standing 0.1 m into the ground
    box = trimesh.creation.box(bounds=[[FACE_X, FACE_Y[0], -0.1], [0.60, FACE_Y[1], 0.30]])
    box.export(tmp_path / "house.stl")


#: the pool and its tank's settings, shared by the two set-ups below
HEAD = """[case]
name = "{name}"

[domain]
min = [-0.1, -0.1, -0.2]
max = [0.7, 0.5, 0.4]

[particles]
dx = {dx}

[physics]
alpha = 0.1

[time]
t_end = {t_end}
output_interval = 0.25
gauge_interval = 0.01

[output]
vtk = false

[[fluid]]
shape = "level"
level = {level!r}
min = [0.0, 0.0]
max = [0.6, 0.4]
"""

#: the load recorded on the building, in both set-ups
FORCE = """
[[force]]
name = "house"
walls = ["house"]
"""

#: the DEM rising along x, the tank's floorless sides standing in it, the building a mesh
SLOPED_WALLS = """
[[wall]]
name = "ground"
shape = "terrain"
file = "slope.tif"
window = [-0.05, -0.05, 0.65, 0.45]

[[wall]]
name = "tank"
shape = "box"
min = [0.0, 0.0, -0.1]
max = [0.6, 0.4, 0.3]
floor = false

[[wall]]
name = "house"
shape = "mesh"
file = "house.stl"
"""

#: a flat tank floor, the building a lattice-aligned block
FLAT_WALLS = f"""
[[wall]]
name = "tank"
shape = "box"
min = [0.0, 0.0, 0.0]
max = [0.6, 0.4, 0.3]

[[wall]]
name = "house"
shape = "block"
min = [{FACE_X!r}, {FACE_Y[0]!r}, 0.0]
max = [0.6, {FACE_Y[1]!r}, 0.3]
"""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--dx", type=float, default=0.02)
    ap.add_argument("--t-end", type=float, default=1.0)
    ap.add_argument("--flat", action="store_true", help="a flat tank floor and a block building (no DEM, no mesh)")
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    run_dir = args.out / "run"
    if not run_dir.exists():
        if args.flat:  # the same 0.1 m at the face, over a floor at z = 0
            head = HEAD.format(name="pool-flat", dx=args.dx, t_end=args.t_end, level=LEVEL - float(ground(FACE_X)))
            (args.out / "pool.toml").write_text(head + FLAT_WALLS + FORCE)
        else:
            write_site(args.out)
            head = HEAD.format(name="pool", dx=args.dx, t_end=args.t_end, level=LEVEL)
            (args.out / "pool.toml").write_text(head + SLOPED_WALLS + FORCE)
        run_case(args.out / "pool.toml", out=run_dir, progress=False, log=lambda m: None)
    depth = LEVEL - float(ground(FACE_X))  # 0.1 m at the face, on the slope and on the flat floor alike
    print(f"dx = {args.dx:g} m, H = {depth:g} m at the face, sqrt(g H) = {math.sqrt(G * depth):.4f} m/s")
    for frame in sorted((run_dir / "frames").glob("frame_*.h5")):
        f = read_frame(frame)
        fluid = f["kind"] == KIND_FLUID
        vmax = float(np.linalg.norm(f["velocity"][fluid], axis=1).max())
        print(f"t = {float(f['time']):.2f} s: largest speed {vmax:.4f} m/s = {100 * vmax / math.sqrt(G * depth):.2f} % "
              "of sqrt(g H) (target < 1 % after 1 s)")
    with open(run_dir / "forces" / "house.csv", newline="") as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    t = np.array([float(r["time_s"]) for r in rows])
    fx = np.array([float(r["fx_n"]) for r in rows])
    expected = 0.5 * RHO0 * G * depth**2 * (FACE_Y[1] - FACE_Y[0])
    edges = np.arange(0.0, float(t.max()) + 1e-9, 0.25)
    for a, b in zip(edges[:-1], edges[1:]):
        m = (t >= a) & (t <= b)
        print(f"F_x over {a:.2f}-{b:.2f} s: {fx[m].mean():.3f} N against 1/2 rho g H^2 B = {expected:.3f} N "
              f"({100 * (fx[m].mean() / expected - 1):+.1f} %; target within 3 %)")


if __name__ == "__main__":
    main()
