"""Block shape: a solid box obstacle ([[wall]] shape = "block"; a building, a kerb), its outer layers filled,
fluid outside it."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from floodsph.case.geometry import TOL, box_fill, exact_box_spacing, inside_box, round_float
from floodsph.case.shapes.base import WallShape, register_wall


def block_wall(lo, hi, dx: float, layers: int) -> np.ndarray:
    """Wall particles [m] of a solid block [lo, hi]: its exact fill (:func:`box_fill`, so the outer points lie
    half a spacing inside every face), the points within ``layers``·dx of its surface (all of a thin block)."""
    pts = box_fill(lo, hi, dx)
    return pts[block_depth(pts, lo, hi) < layers * dx]


def block_wall_volumes(pos: np.ndarray, lo, hi, dx: float) -> np.ndarray:
    """Cell volume [m³] of each :func:`block_wall` point: the block's exact-fill cell."""
    return np.full(len(pos), float(np.prod(exact_box_spacing(lo, hi, dx))))


def block_depth(pos: np.ndarray, lo, hi) -> np.ndarray:
    """Distance [m] of points inside a block [lo, hi] from its nearest face."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return np.minimum(pos - lo, hi - pos).min(axis=1)


def in_block(pos: np.ndarray, lo, hi, dx: float) -> np.ndarray:
    """Mask of points strictly inside a block (shrunk by 1e-6·dx): fluid may not be there."""
    return inside_box(pos, lo, hi, -TOL * dx)


def block_wall_ghosts(pos: np.ndarray, lo, hi) -> tuple[np.ndarray, np.ndarray]:
    """(x_g, n) of particles ``pos`` inside a solid block [lo, hi]: mirrored through the nearest face,
    x_g = x_w + 2 d n with d the distance to that face and n its outward normal (into the fluid)."""
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    to_lo, to_hi = pos - lo, hi - pos
    dist = np.concatenate([to_lo, to_hi], axis=1)
    k = np.argmin(dist, axis=1)
    dim = pos.shape[1]
    axis, upper = k % dim, k >= dim
    n = np.zeros_like(pos)
    n[np.arange(len(pos)), axis] = np.where(upper, 1.0, -1.0)
    d = dist[np.arange(len(pos)), k]
    return pos + 2.0 * d[:, None] * n, n


def top_over_footprint(xy: np.ndarray, lo, hi, z: float, dx: float) -> np.ndarray:
    """Height ``z`` [m] over the horizontal points ``xy`` (n, dim − 1) strictly inside the footprint of the box
    [lo, hi] (its first dim − 1 axes, shrunk by 1e-6·dx), NaN elsewhere: the top of a block, the floor of a tank."""
    lo, hi = np.asarray(lo, float)[:-1], np.asarray(hi, float)[:-1]
    return np.where(inside_box(np.asarray(xy, float), lo, hi, -TOL * dx), float(z), np.nan)


@register_wall("block")
class BlockWall(WallShape):
    """A solid block [min, max]: the particles of its exact fill within ``layers``·dx of its faces; ghosts
    mirrored through the nearest face."""

    def positions(self) -> np.ndarray:
        return block_wall(self.model.min, self.model.max, self.lattice.dx, self.layers)

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        return block_wall_volumes(pos, self.model.min, self.model.max, self.lattice.dx)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return block_wall_ghosts(pos, self.model.min, self.model.max)

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        return in_block(pos, self.model.min, self.model.max, self.lattice.dx)

    def band_bounds(self) -> tuple[list[float], list[float]]:
        return list(self.model.min), list(self.model.max)

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """Its top, max z, over its footprint (water pooled over a submerged kerb)."""
        w = self.model
        return top_over_footprint(xy, w.min, w.max, w.max[-1], self.lattice.dx)

    def outlines(self) -> list[tuple[str, object]]:
        """A named 3D block is a building: its footprint rectangle under its name."""
        if len(self.model.min) != 3 or self.model.name is None:
            return []
        import shapely

        (x0, y0, _), (x1, y1, _) = self.model.min, self.model.max
        return [(self.model.name, shapely.box(x0, y0, x1, y1))]

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """The block's round(extent/dx) cells per axis less those deeper than ``layers``."""
        w, dx, layers = self.model, self.lattice.dx, self.layers
        outer = [max(round_float((b - a) / dx), 0.0) for a, b in zip(w.min, w.max)]
        inner = [max(n - 2 * layers, 0.0) for n in outer]
        return (math.prod(outer) - math.prod(inner),)
