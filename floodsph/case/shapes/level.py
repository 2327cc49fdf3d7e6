"""Level shape: water at rest up to a level over whatever walls lie below it ([[fluid]] shape = "level"; a ponded
street, water held behind a wall), in columns of the global lattice over a horizontal region, never in a solid."""

from __future__ import annotations

import itertools
from functools import cached_property

import numpy as np

from floodsph.case.geometry import TOL, inside_box
from floodsph.case.shapes.base import FluidShape, register_fluid

# shapely (its point-in-polygon test) is imported where it is used: validating a box or 2D case needs none of it


def in_region(xy: np.ndarray, model, dx: float) -> np.ndarray:
    """Mask of the horizontal points ``xy`` (n, dim − 1) [m] strictly inside the level entry's region: its polygon
    (shapely.contains_xy: the boundary is outside), or its x_range / min–max box shrunk by 1e-6·dx."""
    xy = np.asarray(xy, float)
    if model.polygon is not None:
        import shapely

        return shapely.contains_xy(shapely.Polygon(model.polygon), xy[:, 0], xy[:, 1])
    lo, hi = model.horizontal_bounds()
    return inside_box(xy, lo, hi, -TOL * dx)


def region_columns(model, origin, dx: float) -> np.ndarray:
    """The columns (n, dim − 1) [m]: the horizontal points origin + (i + ½)·dx of the global lattice (``origin``:
    the domain's lower corner, all its axes) inside the entry's region (:func:`in_region`)."""
    lo, hi = (np.asarray(c, float) for c in model.horizontal_bounds())
    origin = np.asarray(origin, float)[:-1]
    i0 = np.floor((lo - origin) / dx - 0.5).astype(int)
    i1 = np.ceil((hi - origin) / dx).astype(int)
    axes = [origin[a] + (np.arange(i0[a], i1[a] + 1) + 0.5) * dx for a in range(len(origin))]
    xy = np.stack([g.ravel() for g in np.meshgrid(*axes, indexing="ij")], axis=1)
    return xy[in_region(xy, model, dx)]


def column_rows(bed: np.ndarray, level: float, dx: float) -> np.ndarray:
    """Rows of water in each column standing on ``bed`` [m] (NaN: dry): n = rint((level − bed)/dx), at least 0,
    so that the column's top bed + n·dx lies within dx/2 of the level (NaN → 0)."""
    depth = np.where(np.isnan(bed), 0.0, level - np.nan_to_num(bed))
    return np.maximum(np.rint(depth / dx), 0).astype(np.int64)


def column_fill(xy: np.ndarray, bed: np.ndarray, rows: np.ndarray, dx: float) -> np.ndarray:
    """Points (Σ rows, dim) [m]: over each column ``xy`` the rows at bed + (k + ½)·dx, k = 0 … rows − 1."""
    start = np.cumsum(rows) - rows
    k = np.arange(rows.sum()) - np.repeat(start, rows)  # each point's row within its column
    z = np.repeat(bed, rows) + (k + 0.5) * dx
    return np.column_stack([np.repeat(xy, rows, axis=0), z])


def cell_in_solid(pos: np.ndarray, solid, dx: float) -> np.ndarray:
    """Mask of the points ``pos`` (n, dim) [m] whose cell reaches sideways or up into a solid (``solid``: a mask
    of points): the point itself or one of the points pos + (dx/2)(1 − 1e-6)·o of its cell's sides, edges and
    top, o in {−1, 0, 1}^(dim − 1) × {0, 1}, is inside; not down, where a sloping bed cuts the bottom cell of
    every column that stands on it. A point of the global lattice may lie on a wall's face, among the wall's
    particles, where the water leaks through (a pond round a block whose faces pass through the columns lost a
    particle through its floor in 0.35 s): it is left out, so the water keeps dx/2 (a box block's gap) to 3dx/2
    clear of a solid's sides. The wider gaps beside faces off the lattice start a transient: 0.1–0.25 √(g H)
    round a building whose faces are off the 0.02 m lattice in a 0.1 m pond, against 0.02 √(g H) with its faces
    on the cells' faces."""
    out = np.zeros(len(pos), bool)
    for offset in itertools.product(*[(-1.0, 0.0, 1.0)] * (pos.shape[1] - 1), (0.0, 1.0)):
        out |= solid(pos + 0.5 * dx * (1.0 - TOL) * np.asarray(offset))
    return out


@register_fluid("level")
class LevelFluid(FluidShape):
    """Water at rest up to ``level`` over a region: over each column of the global lattice in it the rows
    :func:`column_rows` from its bed up, less the points whose cell reaches sideways or up into any wall's solid
    (``Lattice.solid``, :func:`cell_in_solid`).

    A column's bed is the highest wall top (``Lattice.bed``) below the level; where walls have tops over it but
    all above the level it is dry (under the ground); where no wall has any, the water stands on the domain's
    bottom (a warning)."""

    @cached_property
    def _columns(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(xy, bed, rows, bare) of the region's columns: :func:`region_columns`, each one's bed [m] (NaN: dry),
        its :func:`column_rows` and whether no wall has a top over it."""
        lat = self.lattice
        xy = region_columns(self.model, lat.origin, lat.dx)
        return (xy, *self._bed(xy))

    def _bed(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(bed, rows, bare) under horizontal points ``xy``: see :attr:`_columns`."""
        lat, level = self.lattice, self.model.level
        if lat.bed is None:
            bed, bare = np.full(len(xy), np.nan), np.ones(len(xy), bool)
        else:
            bed, bare = lat.bed(xy, level), np.isnan(lat.bed(xy, np.inf))
        bed = np.where(bare, lat.origin[-1], bed)
        return bed, column_rows(bed, level, lat.dx), bare

    def _in_solid(self, pos: np.ndarray) -> np.ndarray:
        return self.lattice.solid(pos) if self.lattice.solid is not None else np.zeros(len(pos), bool)

    def positions(self) -> np.ndarray:
        """The columns' rows less the points whose cell reaches into a solid (:func:`cell_in_solid`)."""
        xy, bed, rows, _ = self._columns
        pos = column_fill(xy, bed, rows, self.lattice.dx)
        return pos[~cell_in_solid(pos, self._in_solid, self.lattice.dx)] if self.lattice.solid is not None else pos

    def inside(self, pos: np.ndarray) -> np.ndarray:
        """In the region, below the level and above the bed (to 1e-6·dx)."""
        tol, z = TOL * self.lattice.dx, pos[:, -1]
        bed, _, _ = self._bed(pos[:, :-1])
        return in_region(pos[:, :-1], self.model, self.lattice.dx) & (z < self.model.level - tol) & (z > bed + tol)

    def budget_count(self) -> float:
        """Σ rows over the columns whose middle, bed + rows·dx/2, is not in a solid (a building's footprint)."""
        xy, bed, rows, _ = self._columns
        middle = np.column_stack([xy, bed + 0.5 * rows * self.lattice.dx])
        return float(rows[~self._in_solid(middle)].sum())

    def row_span(self) -> tuple[float, float] | None:
        """(lowest bed, highest column top bed + rows·dx) over the wet columns; None if none is."""
        _, bed, rows, _ = self._columns
        wet = rows > 0
        if not wet.any():
            return None
        return float(bed[wet].min()), float((bed + rows * self.lattice.dx)[wet].max())

    def lattice_warnings(self) -> list[str]:
        """The columns that stand on no wall (their water starts at the domain's bottom)."""
        xy, _, rows, bare = self._columns
        n = int((bare & (rows > 0)).sum())
        if not n:
            return []
        return [f"{n} of its {len(xy)} columns stand on no wall: their water starts at the domain's bottom "
                f"z = {self.lattice.origin[-1]:g} m"]

    def case_problems(self) -> list[tuple[str, str]]:
        """No column of the lattice in the region, or none with water: the level lies under every bed."""
        xy, bed, rows, bare = self._columns
        f, dx = self.model, self.lattice.dx
        if not len(xy):
            region = "x_range" if f.x_range is not None else "polygon" if f.polygon is not None else "min"
            return [(region, f"the region holds no column of the lattice (narrower than dx = {dx:g} m)")]
        if not rows.any():
            under = bed if self.lattice.bed is None else np.where(bare, bed, self.lattice.bed(xy, np.inf))
            lo, hi = np.nanmin(under), np.nanmax(under)
            tops = f"{lo:g} m" if lo == hi else f"{lo:g} … {hi:g} m"
            return [("level", f"{f.level:g} m leaves no water in the region: nowhere in it is a wall top (or the "
                     f"domain's bottom) at least dx/2 = {0.5 * dx:g} m below it (the tops there lie at {tops})")]
        return []
