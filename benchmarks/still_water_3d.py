"""Still water in two 3D tanks with DBC and with mDBC walls (issue 32, item 4; docs/three-d.md, "Wall condition in 3D").

    NUMBA_NUM_THREADS=1 python benchmarks/still_water_3d.py [--tanks box round] [--conditions dbc mdbc]
        [--box-dx 0.025] [--box-t-end 0.5] [--round-dx 0.02] [--round-t-end 1.0] [--fallback hydrostatic|shepard]
        [--sample 0.1]

* box: water 0.2 m deep in a 0.4 × 0.2 m box (open top, 0.3 m high), wall factor 1
  (physics.wall_viscosity = 1), α = 0.05, Fourtakas δ-SPH; default dx = 0.025 m, t = 0.5 s;
* round: water 0.2 m deep in a cylinder of radius 0.12 m with its bottom (0.3 m high), wall factor 0
  (the default), α = 0.05, Fourtakas δ-SPH; default dx = 0.02 m, t = 1 s.

Both start hydrostatic (the case builder's initial state) and are run to t_end on one Numba thread. Per
run the table gives:

* rmse: the pressure-head RMSE [mm] of the fluid, p/(ρ0 g) − (H − z), over the particles more than
  3 dx under the surface (``hydrostatic_errors``, as tests/test_mdbc.py);
* offset, rest: the mean of that head error [mm] (a uniform offset, the water column's pressure as if
  its surface were that much higher) and its RMSE about the mean [mm] (rmse² = offset² + rest²);
* bed gap: the lowest fluid particle's height above the bed [dx] away from the walls (box: 0.1 < x < 0.3,
  0.05 < y < 0.15; round: r < R − 3 dx) / in the corners (box: the four vertical edge columns, within
  1 dx of two side walls; round: the rim, r > R − 1 dx); 0.50 is the lattice's;
* wall p: the wall particles' pressure error, over the wall particles whose ghost node is in the
  water below the free-surface layer (z_g < H − 2h), relative to ρ0 g H (mean / max [%]):
  - "own": |p_w − ρ0 g (H − z_w)|, against the hydrostatic pressure at the wall particle itself,
    which is what the mDBC extrapolation ρ_w = ρ_g + (x_w − x_g)·∇ρ_g aims at (and what DBC starts at);
  - "ghost": |p_w − ρ0 g (H − z_g)|, against the hydrostatic pressure at its ghost node (a wall
    particle that takes the ghost node's value unmoved, as the Shepard fallback does, scores 0 here
    and too low under "own" by ρ0 g (z_g − z_w));
* worst own/local: max |p_w − ρ0 g (H − z_w)| / (ρ0 g (H − z_g)) over the same wall particles [%]
  (the 5 % of tests/test_mdbc.py);
* shepard: mDBC wall particles on the Shepard fallback at the last step (of those with a fluid neighbour).
"""

from __future__ import annotations

import argparse
import os
import sys
import time

import numpy as np

from floodsph.analysis.metrics import hydrostatic_errors
from floodsph.case.build import build_case
from floodsph.config.load import validate_config
from floodsph.particles import KIND_FLUID, KIND_WALL
from floodsph.physics.extrapolation import METHOD_NONE, METHOD_SHEPARD
from floodsph.simulation import Simulation

DEPTH = 0.2
RHO0, G = 1000.0, 9.81
RADIUS = 0.12
BOX = (0.4, 0.2)


def box_tank(condition: str, dx: float, t_end: float) -> dict:
    """The box tank's case dict (as tests/test_mdbc.py's 3D box tank)."""
    return {
        "case": {"name": "box-tank-3d"}, "domain": {"min": [-0.1, -0.1, -0.1], "max": [0.5, 0.3, 0.4]},
        "particles": {"dx": dx}, "walls": {"condition": condition},
        "physics": {"alpha": 0.05, "wall_viscosity": 1.0, "density_diffusion": "fourtakas"},
        "time": {"t_end": t_end, "output_interval": t_end},
        "fluid": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [BOX[0], BOX[1], DEPTH]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [BOX[0], BOX[1], 0.3], "open_top": True}]}


def round_tank(condition: str, dx: float, t_end: float) -> dict:
    """The round tank's case dict (as tests/test_mdbc.py's ``_round_tank``)."""
    return {
        "case": {"name": "round-tank"}, "domain": {"min": [-0.25, -0.25, -0.15], "max": [0.25, 0.25, 0.35]},
        "particles": {"dx": dx}, "walls": {"condition": condition},
        "physics": {"alpha": 0.05, "density_diffusion": "fourtakas"},
        "time": {"t_end": t_end, "output_interval": t_end},
        "fluid": [{"shape": "cylinder", "center": [0.0, 0.0], "radius": RADIUS, "z_min": 0.0, "z_max": DEPTH}],
        "wall": [{"shape": "cylinder", "center": [0.0, 0.0], "radius": RADIUS, "z_min": 0.0, "z_max": 0.3,
                  "bottom": True}]}


def head_offset(particles, dx: float) -> tuple[float, float]:
    """(mean, std) [mm] of the fluid's pressure-head error more than 3 dx under the surface (``measure``'s
    offset / rest), from the particles' pressure as stored (call after refresh_pressure)."""
    n = particles.n
    f = particles.kind[:n] == KIND_FLUID
    z, press = particles.pos[:n][f, 2], particles.press[:n][f]
    use = z < DEPTH - 3 * dx
    head = press[use] / (RHO0 * G) - (DEPTH - z[use])
    return 1e3 * head.mean(), 1e3 * head.std()


def measure(sim: Simulation, tank: str, dx: float) -> dict:
    """The table's figures of a finished run (module docstring)."""
    sim.refresh_pressure()
    p = sim.particles
    n = p.n
    kind, pos, press = p.kind[:n], p.pos[:n], p.press[:n]
    f = kind == KIND_FLUID
    x, y, z = pos[f].T
    rmse, _, _ = hydrostatic_errors(z, press[f], DEPTH, RHO0, G, z_max=DEPTH - 3 * dx)
    if tank == "box":
        inner = (x > 0.1) & (x < 0.3) & (y > 0.05) & (y < 0.15)
        corner = ((x < dx) | (x > BOX[0] - dx)) & ((y < dx) | (y > BOX[1] - dx))
    else:
        r = np.hypot(x, y)
        inner, corner = r < RADIUS - 3 * dx, r > RADIUS - dx
    offset_mm, std_mm = head_offset(p, dx)
    out = {"rmse_mm": 1e3 * rmse, "offset_mm": offset_mm, "std_mm": std_mm, "gap_inner_dx": z[inner].min() / dx,
           "gap_corner_dx": z[corner].min() / dx if corner.any() else float("nan"), "z_min_dx": z.min() / dx}
    h = sim.case.constants.h
    wall = kind == KIND_WALL
    if sim.case.wall_ghosts is not None:
        zg_all = sim.case.wall_ghosts.node[p.ident[:n], 2]
    else:  # DBC: the same mirror images, for the comparison (the case built as mDBC)
        zg_all = None
    if zg_all is None:
        cfg = sim.case.config.model_copy(deep=True)
        cfg.walls.condition = "mdbc"
        ghosts = build_case(cfg).wall_ghosts
        zg_all = ghosts.node[p.ident[:n], 2]
    sel = wall & (zg_all < DEPTH - 2 * h)
    zw, zg, pw = pos[sel, 2], zg_all[sel], press[sel]
    scale = RHO0 * G * DEPTH
    own = np.abs(pw - RHO0 * G * (DEPTH - zw))
    ghost = np.abs(pw - RHO0 * G * (DEPTH - zg))
    out.update(wall_own_mean=100 * own.mean() / scale, wall_own_max=100 * own.max() / scale,
               wall_ghost_mean=100 * ghost.mean() / scale, wall_ghost_max=100 * ghost.max() / scale,
               wall_own_local_max=100 * (own / (RHO0 * G * (DEPTH - zg))).max(), wall_used=int(sel.sum()))
    if sim.mdbc is not None:
        m = sim.mdbc.method_used[:n][wall]
        out["shepard"] = f"{int((m == METHOD_SHEPARD).sum())}/{int((m != METHOD_NONE).sum())}"
    else:
        out["shepard"] = "-"
    return out


def run(tank: str, condition: str, dx: float, t_end: float, det_min: float | None = None,
        fallback: str | None = None, sample: float | None = None) -> dict:
    case = (box_tank if tank == "box" else round_tank)(condition, dx, t_end)
    if fallback is not None and condition == "mdbc":
        case["walls"]["fallback"] = fallback
    series = []
    if sample:
        case["time"]["output_interval"] = sample
    cfg = validate_config(case)
    sample_frame = [lambda i, t, p: series.append((t, *head_offset(p, dx)))] if sample else []
    sim = Simulation(build_case(cfg), on_frame=sample_frame)
    if det_min is not None and sim.mdbc is not None:
        sim.mdbc.det_min = det_min
    t0 = time.perf_counter()
    sim.run()
    out = measure(sim, tank, dx)
    out.update(particles=int(sim.particles.n), steps=sim.stats.steps, wall_s=time.perf_counter() - t0)
    if sample:
        out["series"] = series
    return out


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tanks", nargs="+", default=["box", "round"], choices=["box", "round"])
    ap.add_argument("--conditions", nargs="+", default=["dbc", "mdbc"], choices=["dbc", "mdbc"])
    ap.add_argument("--box-dx", type=float, default=0.025)
    ap.add_argument("--box-t-end", type=float, default=0.5)
    ap.add_argument("--round-dx", type=float, default=0.02)
    ap.add_argument("--round-t-end", type=float, default=1.0)
    ap.add_argument("--det-min", type=float, default=None,
                    help="mDBC walls: the |det Â| threshold of the first-order path (default: MdbcWalls')")
    ap.add_argument("--sample", type=float, default=None,
                    help="also print the head offset / rest [mm] every SAMPLE seconds of each run")
    ap.add_argument("--fallback", choices=["hydrostatic", "shepard"], default=None,
                    help="mDBC walls: walls.fallback (default: the case file's default)")
    args = ap.parse_args(argv)
    print("command: NUMBA_NUM_THREADS=%s python %s" % (os.environ.get("NUMBA_NUM_THREADS", "(unset)"),
                                                        " ".join(["benchmarks/still_water_3d.py"] + sys.argv[1:])))
    print(f"box: 0.4 x 0.2 m, {DEPTH} m deep, dx = {args.box_dx} m, wall factor 1, alpha 0.05, fourtakas, "
          f"t = {args.box_t_end} s; round: radius {RADIUS} m, {DEPTH} m deep, dx = {args.round_dx} m, "
          f"wall factor 0, alpha 0.05, fourtakas, t = {args.round_t_end} s")
    head = ("| tank | walls | rmse [mm] | offset / rest [mm] | bed gap inner / corner [dx] | wall p own: mean / max [% ρ0gH] | "
            "wall p ghost: mean / max [% ρ0gH] | worst own/local [%] | shepard | particles | steps | wall [s] |")
    rows = []
    for tank in args.tanks:
        dx, t_end = (args.box_dx, args.box_t_end) if tank == "box" else (args.round_dx, args.round_t_end)
        for condition in args.conditions:
            r = run(tank, condition, dx, t_end, args.det_min, args.fallback, args.sample)
            rows.append(f"| {tank} | {condition} | {r['rmse_mm']:.2f} | {r['offset_mm']:.2f} / {r['std_mm']:.2f} | "
                        f"{r['gap_inner_dx']:.2f} / "
                        f"{r['gap_corner_dx']:.2f} | {r['wall_own_mean']:.2f} / {r['wall_own_max']:.2f} | "
                        f"{r['wall_ghost_mean']:.2f} / {r['wall_ghost_max']:.2f} | {r['wall_own_local_max']:.1f} | "
                        f"{r['shepard']} | {r['particles']} | {r['steps']} | {r['wall_s']:.0f} |")
            print(rows[-1], flush=True)
            for t, off, rest in r.get("series", []):
                print(f"    {tank} {condition} t = {t:.2f} s: offset {off:.2f} mm, rest {rest:.2f} mm", flush=True)
    print()
    print(head)
    print("|" + "---|" * (head.count("|") - 1))
    for row in rows:
        print(row)


if __name__ == "__main__":
    main()
