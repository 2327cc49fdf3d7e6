"""Box shapes: a rectangular block of water ([[fluid]] shape = "box") and a rectangular tank ([[wall]] shape = "box"),
its layers around the interior, with openings cut out of its sides (2D)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from floodsph.case.geometry import (
    TOL,
    box_fill,
    box_lattice,
    exact_box_counts,
    exact_box_spacing,
    exact_fill_axes,
    inside_box,
    lattice_row_span,
    line_coordinates,
    round_float,
)
from floodsph.case.shapes.base import FluidShape, WallShape, register_fluid, register_wall
from floodsph.case.shapes.block import top_over_footprint
from floodsph.config.schema import box_side_of

#: a fluid box whose lattice fills an extent this much (relative) off its own is warned about
LATTICE_WARN_TOL = 0.01


def box_wall(lo, hi, dx: float, layers: int, open_top: bool = True, floor: bool = True) -> np.ndarray:
    """Wall particles [m] in a band of ``layers`` around the tank interior [lo, hi], corners filled.

    Layer k lies at (k + ½)·dx outside each face; with ``open_top`` there is no band above hi[-1];
    without ``floor`` the band under the interior is left out (the side walls still reach down
    through its thickness, to meet a plate that is the floor). Along a face the points are the
    interior's exact fill (:func:`box_fill`, as the fluid's), so each face's columns meet the next
    face's first layer: with round(extent/dx) columns at spacing dx, Test 2's 3.22 m at dx = 0.04 m
    left a 1.5 dx slot along the foot of its back wall, through which mDBC walls (whose density does
    not rise as a fluid particle closes in, unlike DBC's) let the water out (docs/three-d.md).
    """
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    dim, offs = lo.size, (np.arange(layers) + 0.5) * dx
    inner = exact_fill_axes(lo, hi, dx)
    axes, bands, below = [], [], None
    for a in range(dim):
        parts = [lo[a] - offs[::-1], inner[a]]
        flags = [np.ones(layers, bool), np.zeros(len(inner[a]), bool)]
        if not (open_top and a == dim - 1):
            parts.append(hi[a] + offs)
            flags.append(np.ones(layers, bool))
        axes.append(np.concatenate(parts))
        bands.append(np.concatenate(flags))
        if a == dim - 1:
            below = np.zeros(len(axes[-1]), bool)
            below[:layers] = True
    grid = np.meshgrid(*axes, indexing="ij")
    band_grids = np.meshgrid(*bands, indexing="ij")
    in_band = np.logical_or.reduce(band_grids)
    if not floor:
        sides = np.logical_or.reduce(band_grids[:-1]) if dim > 1 else np.zeros_like(in_band)
        in_band &= ~(np.meshgrid(*([np.zeros(len(x), bool) for x in axes[:-1]] + [below]), indexing="ij")[-1] & ~sides)
    return np.stack([g[in_band] for g in grid], axis=1)


def box_wall_volumes(pos: np.ndarray, lo, hi, dx: float) -> np.ndarray:
    """Cell volume [m^dim] of each :func:`box_wall` point ``pos``: per axis the exact-fill spacing where
    the point lies within the interior's extent (along a face), dx in the band (across the layers)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    spacing = exact_box_spacing(lo, hi, dx)
    along = (pos > lo) & (pos < hi)
    return np.prod(np.where(along, spacing, dx), axis=1)


def box_wall_ghosts(pos: np.ndarray, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """(x_g, n) of particles ``pos`` of a box wall of interior [lo, hi]: the mirror image through the
    nearest point q of the interior box, x_g = 2q − x_w, n = (q − x_w)/|q − x_w|. Beside a face q is
    the foot on the face (x_g = x_w + 2 d n); in a corner square q is the corner itself."""
    q = np.clip(pos, np.asarray(lo, float), np.asarray(hi, float))
    d = q - pos
    return 2.0 * q - pos, d / np.linalg.norm(d, axis=1, keepdims=True)


def in_opening(pos: np.ndarray, start, end, outward, band: float, dx: float) -> np.ndarray:
    """Mask of points cut out by a wall opening: projection onto the line start–end strictly inside
    (start, end) and within ``band`` [m] behind it, on the side of the unit ``outward`` normal."""
    s, d, length = line_coordinates(pos, start, end, outward)
    tol = TOL * dx
    return (s > tol) & (s < length - tol) & (d > tol) & (d <= band + tol)


def in_box_wall_band(pos: np.ndarray, lo, hi, band: float, open_top: bool, dx: float,
                     openings=()) -> np.ndarray:
    """Mask of points in the solid band (thickness ``band`` [m]) of a box wall of interior [lo, hi];
    ``openings`` are (start, end, outward normal) segments on its sides where the band is cut out."""
    tol = TOL * dx
    outer_hi = np.asarray(hi, float) + band
    if open_top:
        outer_hi[-1] = hi[-1]
    outer = inside_box(pos, np.asarray(lo, float) - band, outer_hi, tol)
    mask = outer & ~inside_box(pos, lo, hi, tol)
    for start, end, outward in openings:
        mask &= ~in_opening(pos, start, end, outward, band, dx)
    return mask


def cut_openings(pos: np.ndarray, openings, band: float, dx: float) -> np.ndarray:
    """Wall particles ``pos`` [m] without those inside any opening (see :func:`in_opening`)."""
    keep = np.ones(len(pos), bool)
    for start, end, outward in openings:
        keep &= ~in_opening(pos, start, end, outward, band, dx)
    return pos[keep]


@register_fluid("box")
class BoxFluid(FluidShape):
    """A rectangular block of water [min, max]: filled exactly (particles.fill = "exact", :func:`box_fill`) or on
    the study's square lattice of spacing dx (``"lattice"``, :func:`box_lattice`: the extent rounded)."""

    def positions(self) -> np.ndarray:
        f, dx = self.model, self.lattice.dx
        if self.lattice.fill == "exact":
            return box_fill(f.min, f.max, dx)
        return box_lattice(f.min, f.max, dx)

    def spacing(self) -> np.ndarray:
        """dx on every axis, except with particles.fill = "exact": spaced to fill the box exactly
        (:func:`exact_box_spacing`)."""
        if self.lattice.fill == "exact":
            return exact_box_spacing(self.model.min, self.model.max, self.lattice.dx)
        return super().spacing()

    def inside(self, pos: np.ndarray) -> np.ndarray:
        return inside_box(pos, self.model.min, self.model.max, -TOL * self.lattice.dx)

    def budget_count(self) -> float:
        f, dx = self.model, self.lattice.dx
        if self.lattice.fill == "exact":  # the builder's own count
            return float(math.prod(int(c) for c in exact_box_counts(f.min, f.max, dx)))
        return math.prod(max(round_float((b - a) / dx), 0.0) for a, b in zip(f.min, f.max))

    def row_span(self) -> tuple[float, float] | None:
        """An exactly filled box spans its own extent; on the study's lattice a box spans its rounded number of
        rows × dx."""
        (lo, hi), dx = self.model.bounds(), self.lattice.dx
        if self.lattice.fill == "exact":
            return (lo[-1], hi[-1]) if math.floor((hi[-1] - lo[-1]) / dx + 0.5) > 0 else None
        return lattice_row_span(lo[-1], hi[-1], dx)

    def lattice_warnings(self) -> list[str]:
        """On the study's lattice, each axis whose extent is not a whole number of dx: the lattice rounds it (the
        depth of a 0.025 m tailwater at dx = 0.01 m becomes 0.02 m), which changes the problem being solved."""
        out = []
        f, dx = self.model, self.lattice.dx
        if self.lattice.fill == "exact":  # boxes are filled exactly
            return out
        for axis, (lo, hi) in enumerate(zip(f.min, f.max)):
            extent = hi - lo
            got = round(extent / dx) * dx
            if abs(got - extent) > LATTICE_WARN_TOL * extent:
                out.append(f"extent {extent:g} m along axis {axis} is not a multiple of dx = {dx:g} m; "
                           f"the particle lattice fills {got:g} m ({100 * (got - extent) / extent:+.0f} %)")
        return out


@register_wall("box")
class BoxWall(WallShape):
    """A rectangular tank whose interior [min, max] is fluid space: ``layers`` around it (none above an open top,
    none under a floorless box), its openings cut out; ghosts mirrored through the nearest point of the interior."""

    def openings(self) -> list[tuple[list[float], list[float], list[float]]]:
        """The box's openings as (start, end, outward normal of the side they lie on) [m] (2D)."""
        w = self.model
        out = []
        for o in w.openings:
            side = box_side_of(w, o)
            if side is None:
                continue
            axis, face = side
            n = [0.0] * len(w.min)
            n[axis] = 1.0 if face else -1.0
            out.append((list(o.start), list(o.end), n))
        return out

    def positions(self) -> np.ndarray:
        w, dx = self.model, self.lattice.dx
        pos = box_wall(w.min, w.max, dx, self.layers, w.open_top, w.floor)
        return cut_openings(pos, self.openings(), self.band, dx)

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        return box_wall_volumes(pos, self.model.min, self.model.max, self.lattice.dx)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return box_wall_ghosts(pos, self.model.min, self.model.max)

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        w, dx = self.model, self.lattice.dx
        inside = in_box_wall_band(pos, w.min, w.max, self.band, w.open_top, dx, openings=self.openings())
        if not w.floor:  # the slab under the interior is not this wall's
            under = inside_box(pos[:, :-1], w.min[:-1], w.max[:-1], -TOL * dx) & (pos[:, -1] < w.min[-1])
            inside &= ~under
        return inside

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """Its floor, min z, over the interior; none without a floor."""
        w = self.model
        if not w.floor:
            return super().bed_height(xy)
        return top_over_footprint(xy, w.min, w.max, w.min[-1], self.lattice.dx)

    def band_bounds(self) -> tuple[list[float], list[float]]:
        w, t = self.model, self.band
        hi = [c + t for c in w.max]
        lo = [c - t for c in w.min]
        if w.open_top:
            hi[-1] = w.max[-1]
        return lo, hi

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """The band's cells, round(extent/dx) along each face, less the openings' (length/dx × layers) and,
        without a floor, the slab under the interior (a negative part, first)."""
        w, dx, layers, dim = self.model, self.lattice.dx, self.layers, self.lattice.dim
        inner = [max(round_float((b - a) / dx), 0.0) for a, b in zip(w.min, w.max)]
        outer = [n + (layers if (a == dim - 1 and w.open_top) else 2 * layers) for a, n in enumerate(inner)]
        cut = sum(round_float(math.dist(o.start, o.end) / dx) * layers for o in w.openings)
        band = max(math.prod(outer) - math.prod(inner) - cut, 0.0)
        return (band,) if w.floor else (-(math.prod(inner[:-1]) * layers), band)
