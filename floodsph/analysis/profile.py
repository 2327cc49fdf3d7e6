"""profile_run / surface_grid: the free-surface profile η(x) (η(x, y) on a grid in 3D) of one saved frame, as a CSV (and optionally a PNG)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from floodsph.analysis.metrics import stations
from floodsph.output.atomic import atomic_write_text
from floodsph.output.reader import (
    CONFIG_NAME,
    RunConfigMissing,
    frame_at_time,
    read_frame,
    read_run_config,
)
from floodsph.sampling.surface import free_surface_profile

if TYPE_CHECKING:  # pragma: no cover
    from floodsph.config.schema import CaseConfig


@dataclass
class Profile:
    """Result of :func:`profile_run`: stations x [m], heights eta [m], the frame's time [s], files."""

    x: np.ndarray
    eta: np.ndarray
    time: float
    frame_path: Path
    csv_path: Path
    png_path: Path | None
    threshold: float
    method: str


def profile_parameters(frame: dict, cfg: "CaseConfig | None", dim: int) -> dict[str, float]:
    """h, dx, x range, z range [m] and threshold for a profile: frame attributes first (h, dx,
    profile_x_min/max or x_min/max, z_min, z_max, surface_threshold), then the run's typed config
    (particles.dx, h, domain.min/max, output.surface_threshold) if there is one."""
    dmin = cfg.domain.min if cfg is not None else None
    dmax = cfg.domain.max if cfg is not None else None
    dx = frame.get("dx", cfg.particles.dx if cfg is not None else None)
    h = frame.get("h", cfg.h if cfg is not None else None)

    def first(*vals):
        return next((v for v in vals if v is not None), None)

    p = {
        "h": h,
        "dx": dx,
        "x_min": first(frame.get("profile_x_min"), frame.get("x_min"), dmin[0] if dmin else None),
        "x_max": first(frame.get("profile_x_max"), frame.get("x_max"), dmax[0] if dmax else None),
        "z_min": first(frame.get("z_min"), dmin[-1] if dmin else None),
        "z_max": first(frame.get("z_max"), dmax[-1] if dmax else None),
        "threshold": first(frame.get("surface_threshold"), cfg.output.surface_threshold if cfg is not None else None),
    }
    if dim == 3:
        p["y"] = first(frame.get("profile_y"), 0.5 * (dmin[1] + dmax[1]) if dmin and dmax else None)
        p["y_min"] = first(frame.get("profile_y_min"), dmin[1] if dmin else None)
        p["y_max"] = first(frame.get("profile_y_max"), dmax[1] if dmax else None)
    missing = [k for k, v in p.items() if v is None]
    if missing:
        raise ValueError(
            f"cannot build a profile: {missing} not found in the frame attributes nor in {CONFIG_NAME} "
            "(particles.dx, physics.coef_h, domain.min/max)"
        )
    return {k: float(v) for k, v in p.items()}


def profile_run(
    run_dir: Path,
    time: float,
    n: int = 1000,
    csv_path: Path | None = None,
    png_path: Path | None = None,
    color_by: str = "pressure",
    method: str = "threshold",
    threshold: float | None = None,
    tol: float = 1e-6,
    y: float | None = None,
) -> Profile:
    """Free-surface profile of the frame at ``time`` [s] (within ``tol`` [s], else ValueError listing
    the available times) at ``n`` cell-centred stations over [x_min, x_max]; in 3D along the line at
    ``y`` [m] (default: the middle of the tank, or of the domain).

    Writes ``csv_path`` (default ``run_dir/profiles/eta_t<time>s.csv``): a comment line
    ``# floodsph free-surface profile, run=…, t=… s, threshold=…, method=…, h=… m``, then ``x_m,eta_m``
    and n rows. η is sampled at dx/4 from 2h below z_min to z_max + h. If ``png_path`` is given,
    also the particle plot with the profile (:func:`floodsph.analysis.plots.plot_particles_with_profile`).
    """
    run_dir = Path(run_dir)
    _, t_frame, fpath = frame_at_time(run_dir, time, tol=tol, exact=True)
    frame = read_frame(fpath)
    dim = int(frame["dim"])
    try:
        cfg = read_run_config(run_dir)
    except RunConfigMissing:  # frames written by floodsph carry every attribute a profile needs
        cfg = None
    p = profile_parameters(frame, cfg, dim)
    if y is not None:
        if dim != 3:
            raise ValueError(f"--y is for a 3D run; {run_dir} is {dim}D (its profile is along x)")
        p["y"] = float(y)
    thr = p["threshold"] if threshold is None else float(threshold)
    h = p["h"]
    x = stations(p["x_min"], p["x_max"], n)
    xs = x if dim == 2 else np.column_stack([x, np.full(n, p["y"])])
    eta = free_surface_profile(
        frame["position"], frame["mass"], frame["density"], frame["kind"], h, dim, xs,
        p["z_min"] - 2.0 * h, p["z_max"] + h, p["dx"] / 4.0, thr, method,
    )
    if csv_path is None:
        csv_path = run_dir / "profiles" / f"eta_t{t_frame:.6g}s.csv"
    csv_path = Path(csv_path)
    lines = [
        f"# floodsph free-surface profile, run={run_dir.name}, t={t_frame:.9g} s, threshold={thr:g}, "
        f"method={method}, h={h:.6g} m" + (f", y={p['y']:g} m" if dim == 3 else ""),
        "x_m,eta_m",
    ] + [f"{xi:.9g},{'nan' if math.isnan(ei) else f'{ei:.9g}'}" for xi, ei in zip(x, eta)]
    atomic_write_text(csv_path, "\n".join(lines) + "\n")
    if png_path is not None:
        from floodsph.analysis.plots import plot_particles_with_profile

        plot_particles_with_profile(frame, x, eta, Path(png_path), color_by=color_by)
    return Profile(x, eta, t_frame, fpath, csv_path, Path(png_path) if png_path else None, thr, method)


def surface_grid(run_dir: Path, time: float, nx: int, ny: int, csv_path: Path, png_path: Path | None = None,
                 method: str = "threshold", tol: float = 1e-6) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """η(x, y) [m] of a 3D run's frame at ``time`` on ``nx`` × ``ny`` cell-centred stations over the
    tank (or the domain): writes ``csv_path`` (``x_m,y_m,eta_m``, x varying slowest) and, if
    ``png_path`` is given, a colour map of η.
    Returns (x, y, eta) with eta of shape (nx, ny)."""
    run_dir = Path(run_dir)
    _, t_frame, fpath = frame_at_time(run_dir, time, tol=tol, exact=True)
    frame = read_frame(fpath)
    dim = int(frame["dim"])
    if dim != 3:
        raise ValueError(f"--grid is for a 3D run; {run_dir} is {dim}D (use the profile along x)")
    try:
        cfg = read_run_config(run_dir)
    except RunConfigMissing:
        cfg = None
    p = profile_parameters(frame, cfg, dim)
    h = p["h"]
    x, y = stations(p["x_min"], p["x_max"], nx), stations(p["y_min"], p["y_max"], ny)
    xy = np.column_stack([np.repeat(x, ny), np.tile(y, nx)])
    eta = free_surface_profile(frame["position"], frame["mass"], frame["density"], frame["kind"], h, dim, xy,
                               p["z_min"] - 2.0 * h, p["z_max"] + h, p["dx"] / 4.0, p["threshold"], method)
    lines = [f"# floodsph free-surface grid, run={run_dir.name}, t={t_frame:.9g} s, threshold={p['threshold']:g}, "
             f"method={method}, h={h:.6g} m, {nx} x {ny} stations", "x_m,y_m,eta_m"]
    lines += [f"{a:.9g},{b:.9g},{'nan' if math.isnan(e) else f'{e:.9g}'}" for (a, b), e in zip(xy, eta)]
    atomic_write_text(Path(csv_path), "\n".join(lines) + "\n")
    grid = eta.reshape(nx, ny)
    if png_path is not None:
        import io

        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        from floodsph.output.atomic import atomic_write_bytes

        fig = Figure(figsize=(7.0, max(2.5, 7.0 * (p["y_max"] - p["y_min"]) / max(p["x_max"] - p["x_min"], 1e-9) + 1.2)))
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        mesh = ax.pcolormesh(x, y, grid.T, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="free surface η [m]")
        ax.set_aspect("equal")
        ax.set_xlabel("x [m]")
        ax.set_ylabel("y [m]")
        ax.set_title(f"{run_dir.name}: η(x, y) at t = {t_frame:.4g} s")
        buf = io.BytesIO()
        fig.savefig(buf, format="png", dpi=110)
        atomic_write_bytes(Path(png_path), buf.getvalue())
    return x, y, grid


def read_profile_csv(path: Path) -> tuple[str, np.ndarray, np.ndarray]:
    """(comment line, x [m], eta [m]) of a profile CSV written by :func:`profile_run`."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    data = np.array([[float(v) for v in ln.split(",")] for ln in lines[2:] if ln]).reshape(-1, 2)
    return lines[0], data[:, 0], data[:, 1]
