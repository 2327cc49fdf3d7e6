"""MapRecorder: flood maps of a run (maximum depth, speed, depth × velocity, hazard rating and class, arrival time) kept as running maxima on a grid between the frames, checkpointed for resume and written at the end (GeoTIFF + PNG in 3D, a CSV + PNG in 2D)."""

from __future__ import annotations

import io
import time as _time
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from floodsph.case.site import MapGrid, SiteFrame
from floodsph.output.atomic import atomic_write_bytes, recorded
from floodsph.output.hazard import arrived, hazard_class, hazard_class_name, hazard_rating
from floodsph.sampling.columns import ColumnSampler

MAPS_DIR = "maps"
STATE_NAME = f"{MAPS_DIR}/state.npz"  #: the maxima at the last two frames (what `floodsph resume` continues)
#: (file stem, summary label, unit, MapState attribute) of the rasters, in the order they are written
MAP_QUANTITIES = (
    ("max_depth_m", "maximum water depth", "m", "max_depth"),
    ("max_speed_ms", "maximum depth-averaged speed", "m/s", "max_speed"),
    ("max_depth_velocity_m2s", "maximum depth × speed", "m²/s", "max_dv"),
    ("hazard_rating", "maximum hazard rating HR = d (v + 0.5) + DF", "-", "max_hr"),
    ("arrival_time_s", "arrival time (depth first above the initial depth + wet_depth)", "s", "arrival"),
)
HAZARD_CLASS_STEM = "hazard_class"
CSV_NAME = f"{MAPS_DIR}/maxima.csv"  #: the 2D variant: one row per station along x
CSV_PNG = f"{MAPS_DIR}/maxima.png"
_STATE_FIELDS = ("bed", "initial_depth", "max_depth", "max_speed", "max_dv", "max_hr", "arrival")


def map_file_names(dim: int, png: bool = True) -> list[str]:
    """The names of the map files of a ``dim``-D case: a GeoTIFF (and PNG) per quantity and the hazard class
    in 3D, maxima.csv (and its PNG) in 2D."""
    if dim == 2:
        return [Path(CSV_NAME).name] + ([Path(CSV_PNG).name] if png else [])
    stems = [q[0] for q in MAP_QUANTITIES] + [HAZARD_CLASS_STEM]
    return [f"{s}.{ext}" for s in stems for ext in (("tif", "png") if png else ("tif",))]


def map_products(cfg) -> list[str]:
    """The relative paths the maps of ``cfg`` write at the end of a run (none without [maps])."""
    if cfg.maps is None:
        return []
    return [f"{MAPS_DIR}/{name}" for name in map_file_names(cfg.dim)]


@dataclass
class MapState:
    """Running maxima on the ``size`` cells of a map grid (flat, in :meth:`MapGrid.centres` order): the bed
    z_b [m] (from the first sample's solid), the initial depth [m], the maxima of depth d [m], speed v [m/s],
    d·v [m²/s] and HR [-] over every sample, and the arrival time [s] (NaN: not yet). ``samples``: how many
    samples went in, from ``t_first_s`` to ``t_last_s``."""

    size: int
    bed: np.ndarray = None
    initial_depth: np.ndarray = None
    max_depth: np.ndarray = None
    max_speed: np.ndarray = None
    max_dv: np.ndarray = None
    max_hr: np.ndarray = None
    arrival: np.ndarray = None
    samples: int = 0
    t_first_s: float = float("nan")
    t_last_s: float = float("nan")

    def __post_init__(self):
        for name in _STATE_FIELDS:
            if getattr(self, name) is None:
                setattr(self, name, np.full(self.size, np.nan if name in ("bed", "arrival") else 0.0))

    def update(self, time: float, depth: np.ndarray, speed: np.ndarray, wet_depth: float, land_use) -> None:
        """Fold in one sample at ``time`` [s]: ``depth`` d = η − z_b [m] (NaN: no water column there) and
        ``speed`` |ū| [m/s]. Speeds, d·v and HR count where d > wet_depth; the first sample sets the
        initial depth; a cell arrives at the first sample with d above its initial depth + wet_depth."""
        d_all = np.maximum(np.nan_to_num(depth, nan=0.0), 0.0)
        if self.samples == 0:
            self.initial_depth = d_all.copy()
            self.t_first_s = float(time)
        wet = d_all > wet_depth
        v = np.where(wet, np.nan_to_num(speed, nan=0.0), 0.0)
        d = np.where(wet, d_all, 0.0)
        np.maximum(self.max_depth, d_all, out=self.max_depth)
        np.maximum(self.max_speed, v, out=self.max_speed)
        np.maximum(self.max_dv, d * v, out=self.max_dv)
        np.maximum(self.max_hr, hazard_rating(d, v, land_use), out=self.max_hr)
        new = np.isnan(self.arrival) & arrived(d_all, self.initial_depth, wet_depth)
        self.arrival[new] = float(time)
        self.samples += 1
        self.t_last_s = float(time)

    def ever_wet(self, wet_depth: float) -> np.ndarray:
        """Cells whose depth went above ``wet_depth`` [m] at some sample (the others are nodata)."""
        return self.max_depth > wet_depth

    def maps(self, wet_depth: float) -> dict[str, np.ndarray]:
        """{stem: values} of :data:`MAP_QUANTITIES` (float, NaN where never wet; arrival NaN where never
        arrived) and the hazard class (uint8, 0 where never wet)."""
        wet = self.ever_wet(wet_depth)
        out = {stem: np.where(wet, getattr(self, attr), np.nan) for stem, _, _, attr in MAP_QUANTITIES}
        out[HAZARD_CLASS_STEM] = hazard_class(out["hazard_rating"])
        return out

    def to_arrays(self) -> dict[str, np.ndarray]:
        return {**{n: getattr(self, n) for n in _STATE_FIELDS},
                "meta": np.array([self.samples, self.t_first_s, self.t_last_s], float)}

    @classmethod
    def from_arrays(cls, arrays: dict) -> "MapState":
        s = cls(int(arrays["bed"].size), **{n: np.array(arrays[n], float) for n in _STATE_FIELDS})
        samples, s.t_first_s, s.t_last_s = arrays["meta"]
        s.samples = int(samples)
        return s

    def copy(self) -> "MapState":
        return MapState.from_arrays({k: np.array(v) for k, v in self.to_arrays().items()})


def summary_of(state: MapState, grid: MapGrid, wet_depth: float) -> dict:
    """The "maps" entry of summary.json (without files): wetted area (3D, m²) or length (2D, m), the largest
    depth [m], speed [m/s] and HR, the worst hazard class, the samples."""
    wet = state.ever_wet(wet_depth)
    area = float(wet.sum()) * grid.cell_area
    worst = int(hazard_class(np.where(wet, state.max_hr, np.nan)).max(initial=0))
    return {("wetted_area_m2" if grid.dim == 2 else "wetted_length_m"): area,
            "depth_max_m": float(state.max_depth[wet].max(initial=0.0)),
            "speed_max_ms": float(state.max_speed[wet].max(initial=0.0)),
            "hazard_rating_max": float(state.max_hr[wet].max(initial=0.0)),
            "hazard_class_max": hazard_class_name(worst),
            "cells": grid.size, "cell_m": grid.cell, "samples": state.samples,
            "from_s": state.t_first_s, "to_s": state.t_last_s}


def building_summaries(state: MapState, grid: MapGrid, wet_depth: float, outlines, surroundings: float) -> dict:
    """The "buildings" entry of the maps' summary: for each (name, outline polygon [m, case frame]) of
    ``outlines``, over the map cells whose centres lie in the strip of width ``surroundings`` [m] around the
    outline (outside it): the wetted area [m²], the largest depth [m] and the worst hazard class reached there."""
    import shapely

    centres = grid.centres()
    wet = state.ever_wet(wet_depth)
    out = {}
    for name, polygon in outlines:
        strip = polygon.buffer(surroundings).difference(polygon)
        near = shapely.contains_xy(strip, centres[:, 0], centres[:, 1]) & wet
        worst = int(hazard_class(np.where(near, state.max_hr, np.nan)).max(initial=0))
        out[name] = {"wetted_area_m2": float(near.sum()) * grid.cell_area,
                     "depth_max_m": float(state.max_depth[near].max(initial=0.0)),
                     "hazard_class_max": hazard_class_name(worst), "surroundings_m": float(surroundings)}
    return out


def site_rings(outlines, site: SiteFrame) -> list[np.ndarray]:
    """The exterior and interior rings of the ``outlines`` polygons in site coordinates [m], for the PNGs."""
    rings = []
    for _, polygon in outlines:
        for ring in [polygon.exterior, *polygon.interiors]:
            rings.append(site.to_site(np.asarray(ring.coords, float)[:, :2]))
    return rings


def water_sampler(case_or_cfg, grid: MapGrid, h: float, dx: float) -> ColumnSampler:
    """The column sampler of the map cell centres, on the gauges' lattice (2h below the domain to its top, dx/4)."""
    cfg = getattr(case_or_cfg, "config", case_or_cfg)
    z_axis = cfg.dim - 1
    z_range = (float(cfg.domain.min[z_axis]) - 2.0 * h, float(cfg.domain.max[z_axis]))
    return ColumnSampler(grid.centres(), h, cfg.dim, z_range, dx / 4.0, cfg.output.surface_threshold)


def sample_columns(sampler: ColumnSampler, bed: np.ndarray, pos, mass, rho, vel, kind) -> tuple[np.ndarray, np.ndarray]:
    """(depth d = η − z_b [m], NaN without a column; speed |ū| [m/s]) at the map cells for the live particles
    given by their arrays (positions [m], masses [kg], densities [kg/m³], velocities [m/s], kind codes)."""
    eta, u = sampler.water(pos, mass, rho, vel, kind, bed)
    return eta - bed, np.sqrt(np.sum(u * u, axis=1))


class MapRecorder:
    """The flood maps of a run, an observer on the sample schedule (``interval`` [s], :meth:`sample`) and
    at the frames (:meth:`checkpoint`); :meth:`close` writes the files (floodsph.output.map_files).

    At a sample the cell columns give the depth d = η − z_b (floodsph.sampling.columns: the threshold
    surface over the bed, the top of the solid found at the first sample) and the speed |ū| of the
    depth-averaged horizontal velocity; :class:`MapState` keeps the maxima. At each frame the state is
    saved to ``maps/state.npz`` with the previous frame's (written before the frame itself, so the frame a
    resume starts from always has its state there); ``resume`` (the time resumed from [s]) restores it.
    """

    def __init__(self, run_dir: Path, case, resume: float | None = None, manifest=None, log=print):
        cfg = case.config
        self.run_dir, self.manifest, self.log = Path(run_dir), manifest, log
        self.spec = cfg.maps
        self.dim = cfg.dim
        self.interval = self.spec.resolved_interval(cfg)
        self.wet_depth = float(self.spec.wet_depth)
        self.land_use = self.spec.debris_factor
        self.grid = MapGrid.from_config(cfg)
        self.site = SiteFrame.from_config(cfg)
        c = case.constants
        self.sampler = water_sampler(cfg, self.grid, c.h, c.dx)
        from floodsph.case.shapes import building_outlines  # the buildings the maps draw and summarise around

        self.outlines = building_outlines(cfg)
        self.surroundings = float(self.spec.surroundings)
        self.case_name = cfg.case.name
        self.sample_time_s = 0.0  #: wall time of this run's samples [s]
        self.samples_here = 0
        self.files: list[str] = []
        self.closed = False
        self.error = ""
        self._saved: list[tuple[float, dict]] = []  # the states of the last two frames
        self.state = MapState(self.grid.size)
        if resume is not None:
            self._restore(float(resume))
        if self.state.samples == 0:
            p = case.particles
            n = p.n
            self.state.bed = self.sampler.bed(p.pos[:n], p.mass[:n], p.rho[:n], p.kind[:n])

    @property
    def state_path(self) -> Path:
        return self.run_dir / STATE_NAME

    def _restore(self, time: float) -> None:
        path = self.state_path
        try:
            with np.load(path) as data:
                stored = {k: data[k] for k in data.files}
        except (OSError, ValueError) as exc:
            self.log(f"  warning: maps: {path} cannot be read ({exc}); the maps start again at t = {time:.6g} s")
            return
        times = stored.get("times", np.zeros(0))
        for slot, t in enumerate(times):
            if abs(t - time) <= 1e-9 * max(1.0, time):
                arrays = {k.split("_", 1)[1]: v for k, v in stored.items() if k.startswith(f"s{slot}_")}
                if arrays["bed"].size != self.grid.size:
                    break
                self.state = MapState.from_arrays(arrays)
                self._saved = [(float(t), self.state.to_arrays())]
                return
        self.log(f"  warning: maps: {path} holds no state at t = {time:.6g} s (it has "
                 f"{', '.join(f'{t:.6g}' for t in times) or 'none'}); the maps cover t ≥ {time:.6g} s only")

    def sample(self, time: float, particles) -> None:
        """Fold the state at ``time`` [s] into the maxima (a sample stream's callback); a resumed run's first
        sample, at the time the saved state ends, is in the state already."""
        if self.state.samples and abs(time - self.state.t_last_s) <= 1e-12 * max(1.0, time):
            return
        t0 = _time.perf_counter()
        n = particles.n
        depth, speed = sample_columns(self.sampler, self.state.bed, particles.pos[:n], particles.mass[:n],
                                      particles.rho[:n], particles.vel[:n], particles.kind[:n])
        self.state.update(time, depth, speed, self.wet_depth, self.land_use)
        self.sample_time_s += _time.perf_counter() - t0
        self.samples_here += 1

    def checkpoint(self, index: int, time: float, particles) -> None:
        """Save the maxima at this frame (and the previous frame's) to maps/state.npz, atomically."""
        if self._saved and abs(self._saved[-1][0] - time) <= 1e-12 * max(1.0, time):
            self._saved.pop()
        self._saved = (self._saved + [(float(time), self.state.copy().to_arrays())])[-2:]
        arrays = {"times": np.array([t for t, _ in self._saved])}
        for slot, (_, a) in enumerate(self._saved):
            arrays.update({f"s{slot}_{k}": v for k, v in a.items()})
        buf = io.BytesIO()
        np.savez(buf, **arrays)
        with recorded(self.manifest, self.state_path):
            atomic_write_bytes(self.state_path, buf.getvalue())

    def summary(self) -> dict:
        """The "maps" entry of summary.json."""
        out = summary_of(self.state, self.grid, self.wet_depth)
        if self.outlines:
            out["buildings"] = building_summaries(self.state, self.grid, self.wet_depth, self.outlines,
                                                  self.surroundings)
        out.update({"interval_s": self.interval, "wet_depth_m": self.wet_depth, "debris_factor": self.land_use,
                    "source": "run", "crs": self.site.crs.to_string() if self.site.crs is not None else None,
                    "sample_time_s": self.sample_time_s, "sample_mean_s": self.sample_time_s / max(self.samples_here, 1),
                    "files": list(self.files)})
        if self.error:
            out["error"] = self.error
        return out

    def close(self) -> None:
        """Write the maps (once): GeoTIFF and PNG per quantity in 3D, maxima.csv and its PNG in 2D."""
        if self.closed:
            return
        self.closed = True
        from floodsph.output.map_files import write_maps

        note = (f"sampled during the run every {self.interval:g} s ({self.state.samples} samples, "
                f"t = {self.state.t_first_s:.6g} to {self.state.t_last_s:.6g} s)")
        try:
            self.files = write_maps(self.run_dir, self.state, self.grid, self.site, self.wet_depth, self.land_use,
                                    self.case_name, note, manifest=self.manifest, log=self.log,
                                    outlines=site_rings(self.outlines, self.site))
        except OSError as exc:
            self.error = f"cannot write the maps: {exc.strerror or exc}"
            self.log(f"  warning: {self.error}")
