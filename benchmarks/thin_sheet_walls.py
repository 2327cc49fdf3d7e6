"""How each 3D wall condition holds a thin sheet: a 1 × 1 × 0.3 m block of water dropped 0.3 m onto a flat bed
(a plate, or a DEM terrain) spreads into a sheet one to three particles deep; per wall condition, the fluid
particles below the bed's surface at each frame and the lowest fluid particle's height over the bed.

    python benchmarks/thin_sheet_walls.py OUT [--dx 0.1] [--t-end 1.5]

Writes OUT/<bed>-<condition>/ (floodsph run folders) and prints a Markdown table. Nothing is overwritten: a
folder that exists is read, not run again.
"""

from __future__ import annotations

import argparse
import subprocess
import sys
from pathlib import Path

import h5py
import numpy as np
import rasterio
from rasterio.transform import Affine

Z_BED = 0.2
CONDITIONS = {"dbc": ["walls.condition=\"dbc\""], "mdbc-zero": [], "mdbc-free_slip": ["walls.slip=\"free_slip\""],
              "mdbc-no_slip": ["walls.slip=\"no_slip\""]}
CASE = """[case]
name = "sheet"
[domain]
min = [0.0, 0.0, -0.6]
max = [4.0, 4.0, 1.2]
on_exit = "remove"
[particles]
dx = {dx}
[time]
t_end = {t_end}
output_interval = 0.25
[output]
vtk = false
[[fluid]]
shape = "box"
min = [1.5, 1.5, 0.5]
max = [2.5, 2.5, 0.8]
"""
BEDS = {"plate": f'[[wall]]\nshape = "plate"\nmin = [0.0, 0.0]\nmax = [4.0, 4.0]\nz = {Z_BED}\n',
        "terrain": '[[wall]]\nshape = "terrain"\nfile = "bed.tif"\n'}


def frames(run: Path):
    for f in sorted((run / "frames").glob("frame_*.h5")):
        with h5py.File(f, "r") as h:
            fluid = h["kind"][()] == 0
            yield float(h.attrs["time"]), h["position"][()][fluid]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("out", type=Path)
    ap.add_argument("--dx", type=float, default=0.1)
    ap.add_argument("--t-end", type=float, default=1.5)
    args = ap.parse_args()
    args.out.mkdir(parents=True, exist_ok=True)
    dem = args.out / "bed.tif"
    if not dem.exists():
        cell, n = 0.1, 42
        with rasterio.open(dem, "w", driver="GTiff", width=n, height=n, count=1, dtype="float64",
                           transform=Affine(cell, 0.0, -0.1, 0.0, -cell, 4.1)) as ds:
            ds.write(np.full((n, n), Z_BED), 1)
    print(f"| bed | walls | fluid below the bed at t = 0.5 / 1.0 / {args.t_end:g} s | lowest fluid over the bed [m] |")
    print("|---|---|---|---|")
    for bed, wall in BEDS.items():
        case = args.out / f"{bed}.toml"
        if not case.exists():
            case.write_text(CASE.format(dx=args.dx, t_end=args.t_end) + wall)
        for name, sets in CONDITIONS.items():
            run = args.out / f"{bed}-{name}"
            if not run.exists():
                cmd = [sys.executable, "-m", "floodsph", "run", str(case), "--out", str(run), "--no-progress"]
                for s in sets:
                    cmd += ["--set", s]
                subprocess.run(cmd, check=False, stdout=subprocess.DEVNULL)
            rows = [(t, int(np.sum(p[:, 2] < Z_BED)), float(p[:, 2].min() - Z_BED)) for t, p in frames(run)]
            below = " / ".join(str(b) for t, b, _ in rows if any(abs(t - c) < 1e-6 for c in (0.5, 1.0, args.t_end)))
            print(f"| {bed} | {name} | {below} | {min(z for _, _, z in rows):+.3f} |")


if __name__ == "__main__":
    main()
