"""Reading a finished run folder for scoring: its typed config, cost summary, frames and η profiles.

Geometry and constants come from the run's own ``config.toml`` read through the typed loader
(:func:`floodsph.config.load.load_case_config`); a run without one, or with one that does not
validate, is an error naming the folder — there are no fallback values.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from floodsph.config.errors import RunConfigMissing  # noqa: F401 (re-exported for the scorers)
from floodsph.output.run_folder import MASS_BALANCE_NAME, SUMMARY_NAME

if TYPE_CHECKING:  # pragma: no cover
    from floodsph.config.schema import CaseConfig

FRAME_TOL_S = 1e-6  #: a frame counts as "at t" within this many seconds


def read_config(run_dir: Path) -> "CaseConfig":
    """The run's typed config (:func:`floodsph.output.reader.read_run_config`): the scorers read
    geometry and constants from it, with no fallback values."""
    from floodsph.output.reader import read_run_config

    return read_run_config(run_dir)


def first_fluid_box(cfg: "CaseConfig") -> tuple[list[float], list[float]]:
    """(lower, upper corner) [m] of the run's first fluid block: the column or tank being scored."""
    return cfg.fluid[0].bounds()


def gravity_magnitude(cfg: "CaseConfig") -> float:
    """|g| [m/s²] of the run (the loader has resolved the default)."""
    return float(np.linalg.norm(cfg.physics.gravity))


def run_cost(run_dir: Path) -> dict[str, Any]:
    """particles (max), fluid, wall, steps, wall_time_s, particle_steps_per_s, threads, status,
    t_reached_s, dx_m, resumed_from (a run continued by ``floodsph resume``: its counters cover
    the resumed part only) from the run's ``summary.json`` ({} if it has none)."""
    p = Path(run_dir) / SUMMARY_NAME
    if not p.is_file():
        return {}
    s = json.loads(p.read_text(encoding="utf-8"))
    keys = {"particles": "particles_max", "particles_fluid": "particles_fluid", "particles_wall": "particles_wall",
            "steps": "steps", "wall_time_s": "wall_time_s", "particle_steps_per_s": "particle_steps_per_s",
            "threads": "threads", "status": "status", "t_reached_s": "t_reached_s", "t_end_s": "t_end_s",
            "dx_m": "dx_m", "message": "message", "resumed_from": "resumed_from"}
    return {k: s.get(v) for k, v in keys.items()}


def frames(run_dir: Path) -> list[tuple[int, float, Path]]:
    """(index, time [s], path) of every saved frame, in time order."""
    from floodsph.output.reader import frame_times

    return frame_times(run_dir)


def read_frame(path: Path) -> dict:
    """One saved frame's arrays and attributes."""
    from floodsph.output.reader import read_frame as read

    return read(path)


def load_frame_at(run_dir: Path, t: float) -> dict | None:
    """The frame at ``t`` [s] (within :data:`FRAME_TOL_S`), or None if the run has none there."""
    from floodsph.output.reader import frame_at_time

    try:
        _, _, path = frame_at_time(run_dir, t, tol=FRAME_TOL_S, exact=True)
    except (ValueError, FileNotFoundError):
        return None
    return read_frame(path)


def frame_profiles(frame: dict, cfg: "CaseConfig", x: np.ndarray,
                   methods=("integral", "threshold")) -> dict[str, np.ndarray]:
    """η [m] at stations ``x`` [m] of a frame by each method (same sampling as ``floodsph profile``); in 3D
    along the centre line of the tank (``profile_y``, the y of ``floodsph profile`` by default)."""
    from floodsph.analysis.profile import profile_parameters
    from floodsph.sampling.surface import free_surface_profile

    dim = int(frame["dim"])
    p = profile_parameters(frame, cfg, dim)
    h = p["h"]
    where = x if dim == 2 else np.column_stack([x, np.full(len(x), p["y"])])
    return {m: free_surface_profile(frame["position"], frame["mass"], frame["density"], frame["kind"], h, dim,
                                    where, p["z_min"] - 2.0 * h, p["z_max"] + h, p["dx"] / 4.0, p["threshold"], m)
            for m in methods}


def gauge_csv(run_dir: Path, name: str) -> dict[str, np.ndarray] | None:
    """The columns (time_s, eta_m, …) of the run's gauge ``name``, None if it has no such CSV."""
    from floodsph.output.gauges import GAUGES_DIR, read_gauge_csv

    path = Path(run_dir) / GAUGES_DIR / f"{name}.csv"
    return read_gauge_csv(path)[1] if path.is_file() else None


def mass_balance(run_dir: Path) -> dict[str, np.ndarray]:
    """The columns of the run's ``mass_balance.csv`` ({} if it has none; the gauge CSV layout:
    comment lines, a header, numbers)."""
    from floodsph.output.gauges import read_gauge_csv

    path = Path(run_dir) / MASS_BALANCE_NAME
    return read_gauge_csv(path)[1] if path.is_file() else {}
