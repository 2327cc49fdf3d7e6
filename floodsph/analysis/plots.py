"""Figures: particles (walls grey, fluid coloured by pressure or speed) with the free-surface profile."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from floodsph.output.atomic import atomic_path
from floodsph.particles import KIND_BUFFER, KIND_FLUID, KIND_WALL

COLOR_BY = {"pressure": "pressure [Pa]", "speed": "speed [m/s]"}


def _marker_size(fig: Figure, ax, x: np.ndarray, z: np.ndarray, spacing: float | None) -> float:
    """Scatter marker area [pt²] so that a marker is about one particle spacing wide."""
    if spacing is None or spacing <= 0 or x.size == 0:
        return 1.0
    width_m = max(float(np.ptp(x)), float(np.ptp(z)), spacing)
    width_pt = fig.get_size_inches()[0] * 72.0 * ax.get_position().width
    return float(np.clip((spacing / width_m * width_pt) ** 2, 0.05, 40.0))


def plot_particles_with_profile(
    frame: dict,
    x: np.ndarray,
    eta: np.ndarray,
    path: Path,
    color_by: str = "pressure",
    title: str | None = None,
    dpi: int = 150,
) -> None:
    """Save a PNG (atomically) of one frame: walls grey, buffer light blue, fluid coloured by
    ``color_by`` ("pressure" [Pa] or "speed" [m/s]) with a colorbar, and η(x) [m] as a line; equal
    aspect, horizontal axis x [m], vertical axis the last coordinate z [m]. ``frame`` is a
    :func:`floodsph.output.reader.read_frame` dict; its ``dx`` attribute (if any) sizes the markers."""
    if color_by not in COLOR_BY:
        raise ValueError(f"color_by must be one of {tuple(COLOR_BY)}, got {color_by!r}")
    pos = np.asarray(frame["position"])
    kind = np.asarray(frame["kind"])
    px, pz = pos[:, 0], pos[:, -1]
    if color_by == "pressure":
        c = np.asarray(frame["pressure"], dtype=np.float64)
    else:
        c = np.sqrt((np.asarray(frame["velocity"], dtype=np.float64) ** 2).sum(axis=1))
    fig = Figure(figsize=(10, 4.5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    ax.set_aspect("equal")
    s = _marker_size(fig, ax, px, pz, frame.get("dx"))
    wall, buf, fluid = kind == KIND_WALL, kind == KIND_BUFFER, kind == KIND_FLUID
    ax.scatter(px[wall], pz[wall], s=s, c="0.6", marker="s", linewidths=0, label="wall")
    if buf.any():
        ax.scatter(px[buf], pz[buf], s=s, c="lightsteelblue", linewidths=0, label="buffer")
    sc = ax.scatter(px[fluid], pz[fluid], s=s, c=c[fluid], cmap="viridis", linewidths=0)
    fig.colorbar(sc, ax=ax, label=COLOR_BY[color_by], shrink=0.8)
    ax.plot(x, eta, color="crimson", lw=1.2, label="free surface η")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("z [m]")
    t = frame.get("time")
    ax.set_title(title if title is not None else (f"t = {t:.4g} s" if t is not None else ""))
    ax.legend(loc="upper right", fontsize="small")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
