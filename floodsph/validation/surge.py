"""Scoring the dry dam-break surge front position against the experiments (Martin & Moyce 1952, Koshizuka & Oka 1996).

x_front = max x of the fluid particles + Δl/2 in every saved frame; Z = (x_front − x_wall)/L,
T = t √(2g/L) (L the width of the run's first fluid block, x_wall its left edge, g the run's
gravity, all from its config). Scored by :func:`floodsph.analysis.metrics.surge_errors` over the
reference points with T in the window: ``mpe_pct`` = 100 mean e_i, ``rmse_m`` = L · RMS(ΔZ) [m];
pass = max e_i ≤ the tolerance (the max is in the detail); ``time`` is null (the metric covers the
window).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from floodsph.analysis.metrics import judge, surge_errors
from floodsph.analysis.references import reference_columns
from floodsph.particles import KIND_FLUID
from floodsph.validation.figures import SPH_COLOR
from floodsph.validation.results import Metric, Panel
from floodsph.validation.runs import (
    first_fluid_box,
    frames,
    gravity_magnitude,
    read_config,
    read_frame,
)
from floodsph.validation.spec import N_STATIONS, Problem, SurgeParams


def surge_front_series(run_dir: Path) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """(T, Z, geometry {"L", "x_wall" [m], "g" [m/s²], "dx" [m]}) of the dry dam-break surge front
    over every saved frame of a run (see the module docstring)."""
    run_dir = Path(run_dir)
    cfg = read_config(run_dir)
    lower, upper = first_fluid_box(cfg)
    x_wall, L = float(lower[0]), float(upper[0]) - float(lower[0])
    g = gravity_magnitude(cfg)
    scale = math.sqrt(2.0 * g / L)
    T, Z = [], []
    dx = float(cfg.particles.dx)
    for _, t, path in frames(run_dir):
        f = read_frame(path)
        dx = float(f.get("dx", dx))
        fluid = np.asarray(f["kind"]) == KIND_FLUID
        if not fluid.any():
            continue
        xf = float(np.asarray(f["position"])[fluid, 0].max()) + 0.5 * dx
        T.append(t * scale)
        Z.append((xf - x_wall) / L)
    return np.array(T), np.array(Z), {"L": L, "x_wall": x_wall, "g": g, "dx": dx}


def score_surge(run_dir: Path, problem: Problem, n: int = N_STATIONS):
    """Dry dam-break surge front vs the experiments over T ∈ window; pass = max relative error ≤
    the tolerance. Returns (metrics, panels, notes)."""
    prm = problem.params_as(SurgeParams)
    T, Z, geo = surge_front_series(run_dir)
    window = tuple(prm.window)
    metrics, lines = [], [{"x": T, "y": Z, "label": "SPH front", "color": SPH_COLOR, "lw": 1.5}]
    dT = float(np.median(np.diff(T))) if T.size > 1 else float("nan")
    notes = [f"front = max x of the fluid + Δl/2 over {T.size} frames (every ΔT ≈ {dT:.2g}); Z = x/L, T = t√(2g/L), L = {geo['L']:.4g} m; "
             f"pass = max relative error over the reference points with T ∈ [{window[0]:g}, {window[1]:g}] ≤ "
             f"{prm.max_rel_err_pct:g} % (mpe_pct is the mean, the max is in the detail); rmse_m = L·RMS(ΔZ)."]
    for ref in prm.references:
        cols = reference_columns(ref.file)
        sel = np.ones(len(cols[ref.T]), dtype=bool)
        if ref.series:
            sel = cols["series"] == ref.series
        T_ref, Z_ref = cols[ref.T][sel], cols[ref.Z][sel]
        e = surge_errors(T, Z, T_ref, Z_ref, window, geo["L"])
        passed = bool(judge(e["max_pct"], prm.max_rel_err_pct)) if e["n"] else False
        metrics.append(Metric(
            reference=f"{ref.label} / SPH surge front", time=None, rmse_m=e["rmse_m"], mpe_pct=e["mean_pct"],
            tolerance_mpe_pct=prm.max_rel_err_pct, passed=passed, n_points=e["n"], judged_value=e["max_pct"],
            expected=e["Z_ref"], scored=e["Z_num"],
            detail=(f"max {e['max_pct']:.3g} % at T = {e['T_at_max']:.3g}; {e['n']} points, T ∈ [{window[0]:g}, "
                    f"{window[1]:g}]; judged on the max; SPH reaches the measured positions ΔT = "
                    f"{e['lead_T']:.2g} earlier, front speed dZ/dT {e['speed_ratio']:.3g} × the measured")))
        lines.append({"x": T_ref, "y": Z_ref, "label": ref.label, "ls": "none", "marker": ref.marker,
                      "color": ref.color})
    panels = [Panel(filename=f"{problem.name}_front.png", title=f"{problem.name}: surge front, Δl = {geo['dx']:.4g} m",
                    xlabel="T = t √(2g/L)", ylabel="Z = x_front / L", lines=lines, span=window,
                    xlim=(0.0, max(4.0, float(T.max()) if T.size else 4.0)), ylim=(0.8, 5.0))]
    return metrics, panels, notes
