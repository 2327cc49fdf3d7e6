"""Terrain shape: a ground surface read from a DEM ([[wall]] shape = "terrain", 3D), its particles in columns of
the case lattice under the bilinear surface, step faces filled; the column walls a bed profile (profile.py)
shares."""

from __future__ import annotations

import functools
import math
from abc import abstractmethod
from collections.abc import Sequence
from dataclasses import dataclass
from itertools import product
from typing import Protocol

import numpy as np

from floodsph.case.dem import ElevationGrid, elevation_grid, nodata_problem
from floodsph.case.geometry import TOL
from floodsph.case.shapes.base import WallShape, register_wall
from floodsph.case.shapes.plate import in_openings
from floodsph.case.site import SiteFrame
from floodsph.config.errors import CaseConfigError


class Surface(Protocol):
    """A height field z(h) [m] over the horizontal axes h (x, y in 3D; x in 2D) of the case frame, defined over
    the box ``lower``–``upper`` [m] (ElevationGrid; profile.BedProfile)."""

    lower: tuple[float, ...]
    upper: tuple[float, ...]

    def height(self, h: np.ndarray) -> np.ndarray:
        """z [m] over the points ``h`` (n, k), NaN outside."""


@dataclass(frozen=True)
class Columns:
    """The particle columns of a surface: one per cell of the case lattice (origin + (i + ½)·dx on each horizontal
    axis) that lies wholly over the surface's extent; a block of ``shape`` columns from lattice index ``start``,
    flat in C order."""

    start: tuple[int, ...]
    shape: tuple[int, ...]
    centres: np.ndarray  #: (n, k) horizontal centre [m] of each column
    top: np.ndarray  #: (n,) surface z [m] over each centre
    floor: np.ndarray  #: (n,) the lowest ``top`` [m] among the columns within ``layers`` of it (itself included)
    lowest: np.ndarray  #: (n, k) lattice offset [columns] to that lowest column (0: itself)
    counts: np.ndarray  #: (n,) particles in each column


def surface_columns(surface: Surface, origin: Sequence[float], dx: float, layers: int, file: str,
                    field: str = "file") -> Columns:
    """The :class:`Columns` of ``surface`` on the lattice of horizontal ``origin`` [m] and spacing ``dx`` [m].

    Column c holds particles at z = top_c − (m + ½)·dx for every m ≥ 0 with z > floor_c − layers·dx, i.e.
    count_c = ceil((top_c − floor_c)/dx + layers − ½) (``layers`` of them on flat ground): a column next to lower
    ground reaches (to within dx) as deep as that ground's own layers, so a step's face (a kerb) is covered as
    thickly as the ground, over the kernel's reach (``layers`` columns) behind the face. Features narrower than
    dx between column centres are not resolved."""
    lower, upper = np.asarray(surface.lower, float), np.asarray(surface.upper, float)
    o = np.asarray(origin, float)
    first = np.ceil((lower - o) / dx - TOL).astype(np.int64)
    stop = np.floor((upper - o) / dx + TOL).astype(np.int64)
    shape = tuple(int(n) for n in stop - first)
    if min(shape) < 1:
        raise CaseConfigError([(field, f"{file!r}: the surface's extent {lower.tolist()}–{upper.tolist()} m (case "
                                f"frame) holds no whole lattice cell of dx = {dx:g} m")])
    axes = [o[a] + (first[a] + np.arange(n) + 0.5) * dx for a, n in enumerate(shape)]
    centres = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    top = surface.height(centres)
    floor, lowest = _neighbourhood_minimum(top.reshape(shape), layers, TOL * dx)
    floor, lowest = floor.ravel(), lowest.reshape(-1, len(shape))
    counts = np.ceil((top - floor) / dx + layers - 0.5 - TOL).astype(np.int64)
    return Columns(tuple(int(i) for i in first), shape, centres, top, floor, lowest, counts)


def _neighbourhood_minimum(top: np.ndarray, reach: int, tol: float) -> tuple[np.ndarray, np.ndarray]:
    """(minimum, offset to it) of ``top`` [m] over the (2·reach + 1)^k block of columns about each (the grid's own
    columns only); the offset is the nearest column within ``tol`` [m] of the minimum (the first of equals), so
    that rounding does not pick a farther one. One pass per offset each, O(columns) memory."""
    k = top.ndim
    padded = np.pad(top, reach, constant_values=np.inf)
    offsets = sorted(product(range(-reach, reach + 1), repeat=k), key=lambda off: sum(d * d for d in off))

    def shifted(off):
        return padded[tuple(slice(reach + d, reach + d + n) for d, n in zip(off, top.shape))]

    lowest = top.copy()
    for off in offsets:
        lowest = np.minimum(lowest, shifted(off))
    best_off = np.zeros(top.shape + (k,), np.int64)
    found = np.zeros(top.shape, bool)
    for off in offsets:  # nearest first
        take = ~found & (shifted(off) <= lowest + tol)
        best_off[take] = off
        found |= take
    return lowest, best_off


def column_particles(cols: Columns, dx: float) -> np.ndarray:
    """Wall particles [m] (n, k + 1) of the columns: z = top − (m + ½)·dx, m = 0 … count − 1, column by column."""
    c = np.repeat(np.arange(len(cols.counts)), cols.counts)
    m = np.arange(len(c)) - np.repeat(np.cumsum(cols.counts) - cols.counts, cols.counts)
    return np.column_stack([cols.centres[c], cols.top[c] - (m + 0.5) * dx])


def column_of(cols: Columns, h: np.ndarray, dx: float, origin: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
    """(flat column index, whether there is one) of horizontal points ``h`` (n, k) [m]: the lattice cell they
    lie in, among the columns."""
    ij = np.floor((h - np.asarray(origin, float)) / dx).astype(np.int64) - np.asarray(cols.start)
    ok = np.all((ij >= 0) & (ij < np.asarray(cols.shape)), axis=1)
    flat = np.zeros(len(h), np.int64)
    if ok.any():
        flat[ok] = np.ravel_multi_index(ij[ok].T, cols.shape)
    return flat, ok


def cell_slopes(surface: Surface, centres: np.ndarray, dx: float) -> np.ndarray:
    """∂z/∂h [-] (n, k) over the lattice cells of ``centres`` (n, k) [m]: the surface's mean slope across each cell
    along each axis, (z(c + ½dx e_a) − z(c − ½dx e_a))/dx — its gradient at c where it is smooth, and one slope
    on either side of a kink (a DEM cell-centre line, a profile's vertex) through the centre."""
    out = np.empty_like(centres)
    lo, hi = np.asarray(surface.lower, float), np.asarray(surface.upper, float)
    for a in range(centres.shape[1]):
        half = 0.5 * dx * np.eye(centres.shape[1])[a]  # the cell edges lie in the extent (to rounding: clipped)
        out[:, a] = (surface.height(np.clip(centres + half, lo, hi)) - surface.height(np.clip(centres - half, lo, hi))) / dx
    return out


def column_ghosts(cols: Columns, surface: Surface, pos: np.ndarray, dx: float, origin: Sequence[float]
                  ) -> tuple[np.ndarray, np.ndarray]:
    """(x_g, n) of column particles ``pos`` (n, k + 1) [m], the mDBC mirror x_g = x_w + 2 d n through the nearer of:

    * the surface's tangent plane over the particle's column: n = (−∇z, 1)/|(−∇z, 1)|, the upward normal of the
      bilinear surface with ∇z its mean slope over the column's cell (:func:`cell_slopes`), d = (top − z)·n_z
      (the particle's distance to that plane through the column's top);
    * a step face, for a particle above the lowest ground within its column's reach (``Columns.floor``): the
      vertical face at the near edge of that lowest column, n the horizontal unit vector toward it,
      d = |offset|·dx − ½dx (a kerb's face; the fluid beside it lies across it).
    """
    k = pos.shape[1] - 1
    c, _ = column_of(cols, pos[:, :k], dx, origin)
    up = np.column_stack([-cell_slopes(surface, cols.centres, dx)[c], np.ones(len(pos))])
    up /= np.linalg.norm(up, axis=1)[:, None]
    d_top = (cols.top[c] - pos[:, k]) * up[:, k]
    off = cols.lowest[c].astype(float)
    reach = np.linalg.norm(off, axis=1)
    d_face = reach * dx - 0.5 * dx
    face = (pos[:, k] > cols.floor[c]) & (reach > 0) & (d_face < d_top)
    n = up.copy()
    n[face] = np.column_stack([off[face] / reach[face, None], np.zeros(int(face.sum()))])
    d = np.where(face, d_face, d_top)
    return pos + 2.0 * d[:, None] * n, n


class ColumnWall(WallShape):
    """A wall in columns under a surface (:func:`surface_columns`): the ground other shapes stand on
    (``terrain``); off the lattice vertically, so it joins other walls by distance. Each particle's cell is
    dx^dim; its band is z in (floor − layers·dx, z_s(h)) over its columns, its solid everything under the surface
    there; an opening (3D: ``openings``) has no column, band, solid or bed. Its band's bounds are read from the data
    file (load makes the file's path absolute before the case is validated)."""

    joins_by_distance = True
    terrain = True
    field = "file"  #: the entry's field that names the data file, for the errors

    @abstractmethod
    def surface(self) -> Surface:
        """The surface, read from the entry's data file (errors name :attr:`field` and the file)."""

    @property
    def origin(self) -> tuple[float, ...]:
        """The horizontal origin [m] of the case lattice."""
        return self.lattice.origin[:-1]

    @functools.cached_property
    def columns(self) -> Columns:
        """The surface's columns; none (count 0) in the entry's openings (a manhole's hole, 3D)."""
        cols = surface_columns(self.surface(), self.origin, self.lattice.dx, self.layers,
                               str(getattr(self.model, self.field)), self.field)
        openings = getattr(self.model, "openings", None) or []
        if openings:
            cols.counts[in_openings(cols.centres, openings, -TOL * self.lattice.dx)] = 0
        return cols

    def positions(self) -> np.ndarray:
        return column_particles(self.columns, self.lattice.dx)

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        return np.full(len(pos), self.lattice.dx ** self.lattice.dim)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return column_ghosts(self.columns, self.surface(), pos, self.lattice.dx, self.origin)

    def _over(self, pos: np.ndarray, openings: bool = False) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(column index, over a column, surface z [m]) of the points ``pos``; not over a column in an opening
        (nor over the opening itself), unless ``openings``."""
        k = self.lattice.dim - 1
        c, ok = column_of(self.columns, pos[:, :k], self.lattice.dx, self.origin)
        holes = getattr(self.model, "openings", None) or []
        if holes and not openings:
            ok &= (self.columns.counts[c] > 0) & ~in_openings(pos[:, :k], holes, TOL * self.lattice.dx)
        z = np.full(len(pos), np.nan)
        if ok.any():
            z[ok] = self.surface().height(pos[ok, :k])
        return c, ok, z

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        c, ok, zs = self._over(pos)
        tol = TOL * self.lattice.dx
        with np.errstate(invalid="ignore"):
            return ok & (pos[:, -1] < zs - tol) & (pos[:, -1] > self.columns.floor[c] - self.band + tol)

    def solid_mask(self, pos: np.ndarray) -> np.ndarray:
        _, ok, zs = self._over(pos)
        with np.errstate(invalid="ignore"):
            return ok & (pos[:, -1] < zs - TOL * self.lattice.dx)

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """The surface, over an opening too: water at rest stands on an opening's face (an open boundary's)."""
        xy = np.asarray(xy, float).reshape(len(xy), -1)
        _, ok, zs = self._over(np.column_stack([xy, np.zeros(len(xy))]), openings=True)
        return np.where(ok, zs, np.nan)

    def band_bounds(self) -> tuple[list[float], list[float]]:
        """The columns' cells: their horizontal extent, from the deepest particle's cell bottom to the highest
        surface."""
        cols, dx = self.columns, self.lattice.dx
        full = cols.counts > 0
        if not full.any():
            nan = [math.nan] * self.lattice.dim
            return nan, list(nan)
        c = cols.centres[full]
        lo = [*(c.min(axis=0) - 0.5 * dx), float((cols.top[full] - cols.counts[full] * dx).min())]
        hi = [*(c.max(axis=0) + 0.5 * dx), float(cols.top[full].max())]
        return [float(v) for v in lo], [float(v) for v in hi]

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """The columns' particle counts (the data file read, as the build reads it, without the particles)."""
        return (float(self.columns.counts.sum()),)


@register_wall("terrain")
class TerrainWall(ColumnWall):
    """A ground surface (3D): the bilinear interpolation of a DEM's cell-centre elevations over its window
    (case/dem.py reads it, in the site's frame), in columns of the case lattice over the surface's extent —
    the lattice cells wholly inside the window's part of the cell-centre hull (a terrain larger than the domain
    needs a window inside it: build_case refuses particles outside the domain)."""

    @functools.cached_property
    def _grid(self) -> ElevationGrid:
        w, site = self.model, SiteFrame(self.lattice.site_crs, self.lattice.site_origin)
        grid = elevation_grid(w.file, w.window, self.lattice.site_crs, self.lattice.site_origin)
        problem = nodata_problem(grid, site, w.file)
        if problem is not None:
            raise problem
        return grid

    def surface(self) -> ElevationGrid:
        return self._grid

    def raster_cells(self) -> tuple[float, float, float] | None:
        """The DEM's grid in the case frame: the corner of its first cell and its cell (None if not square)."""
        g = self._grid
        cx, cy = float(g.x[1] - g.x[0]), float(g.y[1] - g.y[0])
        if abs(cx - cy) > 1e-6 * max(cx, cy):  # the site shift leaves ~1e-10 m of rounding
            return None
        # to the nanometre: the centres come from coordinates of ~1e5–1e6 m less the site origin
        return round(float(g.x[0]) - 0.5 * cx, 9), round(float(g.y[0]) - 0.5 * cy, 9), round(cx, 9)
