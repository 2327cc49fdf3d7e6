"""The validation figures' look: line styles and colours, the particle scatter of a frame, and drawing a Panel to PNG."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from floodsph.particles import KIND_FLUID, KIND_WALL
from floodsph.validation.results import Panel

SPH_COLOR = "crimson"  #: SPH's own line (front, gauge series, spread)
REFERENCE_STYLE = {"color": "k", "ls": "-", "lw": 1.0}  #: the judged mesh reference (interFoam)
ANALYTICAL_STYLE = {"color": "tab:green", "ls": ":", "lw": 1.2}  #: an analytical solution (Stoker)
SWE_STYLE = {"color": "tab:blue", "ls": "-.", "lw": 1.0}  #: the shallow-water baseline (ANUGA)
REPEAT_COLORS = ("k", "0.45", "tab:blue", "tab:green")  #: experimental repeats of one gauge, in turn


def time_label(t: float) -> str:
    """A time [s] as it appears in file names, titles and notes."""
    return f"{t:.4g}"


def sph_profile_style(method: str) -> dict:
    """Line keywords of an SPH η profile by its definition ("integral" solid, "threshold" dashed)."""
    return {"color": SPH_COLOR if method == "integral" else "darkorange",
            "ls": "-" if method == "integral" else "--", "lw": 1.2}


def particle_scatter(frame: dict, colour: str = "speed", max_points: int = 200_000) -> dict:
    """A Panel ``scatter`` of a frame: fluid particles coloured by speed [m/s] or by "tracer" (dye),
    walls grey, at most ``max_points`` fluid points (a regular subsample)."""
    kind = np.asarray(frame["kind"])
    pos = np.asarray(frame["position"], dtype=np.float64)
    fluid, wall = kind == KIND_FLUID, kind == KIND_WALL
    if colour == "tracer":
        c = np.asarray(frame["tracer"])[fluid].astype(np.float32)
        clabel, cmap = "tracer (dye)", "coolwarm"
    else:
        c = np.sqrt((np.asarray(frame["velocity"], dtype=np.float64)[fluid] ** 2).sum(axis=1)).astype(np.float32)
        clabel, cmap = "speed [m/s]", "viridis"
    fx, fz = pos[fluid, 0].astype(np.float32), pos[fluid, -1].astype(np.float32)
    if fx.size > max_points:  # a regular subsample keeps the figure light
        step = int(math.ceil(fx.size / max_points))
        fx, fz, c = fx[::step], fz[::step], c[::step]
    return {"x": fx, "y": fz, "c": c, "clabel": clabel, "cmap": cmap,
            "wall_x": pos[wall, 0].astype(np.float32), "wall_y": pos[wall, -1].astype(np.float32),
            "dx": float(frame.get("dx", 0.0) or 0.0)}


def draw_panel(panel: Panel, path: Path, dpi: int = 130) -> None:
    """Save one figure (atomically): particles coloured (walls grey), shaded bands, reference lines, markers."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    from floodsph.output.atomic import atomic_path

    long = panel.xlim is not None and panel.ylim is not None and \
        (panel.xlim[1] - panel.xlim[0]) > 3 * (panel.ylim[1] - panel.ylim[0])
    fig = Figure(figsize=(12, 3.6) if long else (8, 5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    sc = panel.scatter
    if sc is not None:
        s = 1.0
        if sc.get("dx"):
            xr = (panel.xlim[1] - panel.xlim[0]) if panel.xlim else max(float(np.ptp(sc["x"])), 1e-9)
            width_pt = fig.get_size_inches()[0] * 72.0 * 0.8
            s = float(np.clip((sc["dx"] / xr * width_pt) ** 2, 0.05, 30.0))
        if sc.get("wall_x") is not None and len(sc["wall_x"]):
            ax.scatter(sc["wall_x"], sc["wall_y"], s=s, c="0.65", marker="s", linewidths=0, rasterized=True)
        if sc.get("c") is not None:
            pts = ax.scatter(sc["x"], sc["y"], s=s, c=sc["c"], cmap=sc.get("cmap") or "viridis", linewidths=0,
                             rasterized=True)
            fig.colorbar(pts, ax=ax, label=sc.get("clabel", ""), shrink=0.85, pad=0.01)
        else:
            ax.scatter(sc["x"], sc["y"], s=max(s, 8.0), c="tab:blue", linewidths=0, alpha=0.5, label="SPH particles",
                       rasterized=True)
    for b in panel.bands:  # an ensemble's members' min–max, under its median line
        ax.fill_between(b["x"], b["lo"], b["hi"], color=b.get("color", SPH_COLOR), alpha=0.25, linewidth=0,
                        label=b.get("label"))
    for ln in panel.lines:
        kw = {k: v for k, v in ln.items() if k not in ("x", "y", "label")}
        ax.plot(ln["x"], ln["y"], label=ln.get("label"), **kw)
    for vl in panel.vlines:
        ax.axvline(vl["x"], color=vl.get("color", "k"), ls=vl.get("ls", "--"), lw=1.0, label=vl.get("label"))
    if panel.span is not None:
        ax.axvspan(panel.span[0], panel.span[1], color="0.9", zorder=0, label="scored window")
    if panel.xlim:
        ax.set_xlim(*panel.xlim)
    if panel.ylim:
        ax.set_ylim(*panel.ylim)
    if panel.equal:
        ax.set_aspect("equal")
    ax.set_xlabel(panel.xlabel)
    ax.set_ylabel(panel.ylabel)
    ax.set_title(panel.title)
    handles, labels = ax.get_legend_handles_labels()
    if handles:
        ax.legend(fontsize="small", loc="upper right")
    with atomic_path(path) as tmp:
        fig.savefig(tmp, format="png", dpi=dpi)
