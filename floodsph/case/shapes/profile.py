"""Profile shape: a bed along x ([[wall]] shape = "profile", 2D), piecewise linear through the points of a CSV or
of a transect across a DEM, its particles in columns of the case lattice below it (terrain.py's columns)."""

from __future__ import annotations

import functools
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from floodsph.case.dem import elevation_grid
from floodsph.case.shapes.base import register_wall
from floodsph.case.shapes.terrain import ColumnWall
from floodsph.case.site import SiteFrame
from floodsph.config.errors import CaseConfigError


@dataclass(frozen=True)
class BedProfile:
    """A bed z(x) [m], piecewise linear through the points (``x``, ``z``) [m], x strictly increasing; defined over
    ``lower``–``upper`` = (x[0],)–(x[−1],)."""

    x: np.ndarray
    z: np.ndarray

    @property
    def lower(self) -> tuple[float]:
        return (float(self.x[0]),)

    @property
    def upper(self) -> tuple[float]:
        return (float(self.x[-1]),)

    def height(self, h: np.ndarray) -> np.ndarray:
        """z [m] over the points ``h`` (n, 1) [m] (linear between the points), NaN outside [x[0], x[−1]]."""
        h = np.asarray(h, float).reshape(-1)
        return np.interp(h, self.x, self.z, left=np.nan, right=np.nan)


def _problem(field: str, message: str) -> CaseConfigError:
    return CaseConfigError([(field, message)])


@functools.lru_cache(maxsize=16)
def _csv_profile(file: str, stamp: tuple[int, int]) -> BedProfile:
    text = Path(file).read_text(encoding="utf-8").splitlines()
    rows = [(k + 1, line) for k, line in enumerate(text) if line.strip()]
    points = []
    for n, (line_no, line) in enumerate(rows):
        cells = [c.strip() for c in line.split(",")]
        try:
            values = [float(c) for c in cells]
        except ValueError:
            if n == 0:
                continue  # a header line
            raise _problem("file", f"{file!r} line {line_no}: {line.strip()!r} is not two numbers x, z") from None
        if len(values) != 2 or not all(np.isfinite(values)):
            raise _problem("file", f"{file!r} line {line_no}: {line.strip()!r} is not two finite numbers x, z")
        points.append(values)
    if len(points) < 2:
        raise _problem("file", f"{file!r} has {len(points)} (x, z) point(s): a bed needs at least 2")
    p = np.asarray(points, float)
    if np.any(np.diff(p[:, 0]) <= 0):
        k = int(np.argmax(np.diff(p[:, 0]) <= 0))
        raise _problem("file", f"{file!r}: x must increase from point to point (point {k + 2} has x = "
                       f"{p[k + 1, 0]:g} after {p[k, 0]:g})")
    return BedProfile(p[:, 0], p[:, 1])


def csv_profile(file: str) -> BedProfile:
    """The bed of a CSV of (x, z) points [m], case frame (comma-separated, one header line allowed, x
    increasing); read once per file and its modification. Errors name ``file``."""
    try:
        st = os.stat(file)
    except OSError as exc:
        raise _problem("file", f"data file {file!r} cannot be read ({exc.strerror})") from None
    return _csv_profile(str(file), (st.st_mtime_ns, st.st_size))


def transect_profile(raster: str, transect, site_crs: str | None = None, site_origin=(0.0, 0.0, 0.0)) -> BedProfile:
    """The bed along the polyline ``transect`` [[E, N], ...] [m] (site CRS ``site_crs``, case origin
    ``site_origin``; None: no [site]) across the DEM ``raster`` (case/dem.py, read over the transect's bounding box): the DEM's bilinear elevation (case frame) sampled at every vertex and
    at least every half DEM cell along each segment, x the distance [m] along the polyline from its first
    vertex. Errors name ``transect`` (a repeated vertex, a transect off the raster) or ``raster`` (nodata)."""
    v = np.asarray(transect, float)
    seg = np.linalg.norm(np.diff(v, axis=0), axis=1)
    if np.any(seg == 0.0):
        raise _problem("transect", f"vertex {int(np.argmax(seg == 0.0)) + 1} repeats the one before it")
    site = SiteFrame(site_crs, site_origin)
    try:
        grid = elevation_grid(raster, (*v.min(axis=0), *v.max(axis=0)), site_crs, site_origin, "raster")
    except CaseConfigError as exc:  # the window is the transect's bounding box
        raise CaseConfigError([("transect" if p == "window" else p, m) for p, m in exc.problems]) from None
    step = 0.5 * min(np.diff(grid.x).min(), np.diff(grid.y).min())
    case_v = site.to_case(v)
    pts, dist = [case_v[:1]], [np.zeros(1)]
    for k in range(len(seg)):
        n = max(int(np.ceil(seg[k] / step)), 1)
        t = np.arange(1, n + 1) / n
        pts.append(case_v[k] + t[:, None] * (case_v[k + 1] - case_v[k]))
        dist.append(seg[:k].sum() + t * seg[k])
    pts, dist = np.concatenate(pts), np.concatenate(dist)
    z = grid.height(pts)
    bad = np.isnan(z)
    if bad.any():
        off = np.any((pts < np.asarray(grid.lower)) | (pts > np.asarray(grid.upper)), axis=1)
        e, n = site.to_site(pts[np.argmax(bad)])
        if off[bad].any():
            e, n = site.to_site(pts[np.argmax(bad & off)])
            raise _problem("transect", f"leaves the cell-centre hull of {raster!r} at E = {e:.6g}, N = {n:.6g} m "
                           "(site CRS)")
        raise _problem("raster", f"{raster!r} has nodata cells where the transect needs elevations, from "
                       f"E = {e:.6g}, N = {n:.6g} m (site CRS), {int(bad.sum())} of its {len(z)} samples")
    return BedProfile(dist, z)


@register_wall("profile")
class ProfileWall(ColumnWall):
    """A bed along x (2D), piecewise linear through the points of ``file`` (a CSV of (x, z)) or through the DEM
    ``raster`` sampled along ``transect``; in columns at x = domain.min_x + (i + ½)·dx over the bed's x range
    (the lattice cells wholly inside it), steps filled (terrain.surface_columns)."""

    @property
    def field(self) -> str:
        return "file" if self.model.file is not None else "raster"

    @functools.cached_property
    def _bed(self) -> BedProfile:
        w = self.model
        if w.file is not None:
            return csv_profile(w.file)
        return transect_profile(w.raster, w.transect, self.lattice.site_crs, self.lattice.site_origin)

    def surface(self) -> BedProfile:
        return self._bed
