"""Segment shape: a straight wall ([[wall]] shape = "segment", 2D), its layers behind the segment line."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from floodsph.case.geometry import TOL, line_coordinates, round_float
from floodsph.case.shapes.base import WallShape, register_wall


def segment_wall(start, end, normal, dx: float, layers: int) -> np.ndarray:
    """Wall particles [m] behind the segment start–end: max(1, round(L/dx)) points at (i + ½)·L/n
    along it per layer, layer k at (k + ½)·dx behind the line (opposite to the unit ``normal``)."""
    start, end, normal = (np.asarray(x, float) for x in (start, end, normal))
    n = max(1, int(np.rint(np.linalg.norm(end - start) / dx)))
    along = start + ((np.arange(n) + 0.5) / n)[:, None] * (end - start)
    return np.concatenate([along - (k + 0.5) * dx * normal for k in range(layers)])


def segment_wall_volumes(pos: np.ndarray, start, end, dx: float) -> np.ndarray:
    """Cell area [m²] of each :func:`segment_wall` point (2D): its spacing L/n along the line × dx."""
    length = float(np.linalg.norm(np.asarray(end, float) - np.asarray(start, float)))
    n = max(1, int(np.rint(length / dx)))
    return np.full(len(pos), length / n * dx)


def in_segment_band(pos: np.ndarray, start, end, normal, band: float, dx: float) -> np.ndarray:
    """Mask of points behind the segment line (opposite to ``normal``), within its length and ``band`` [m]."""
    s, d, length = line_coordinates(pos, start, end, normal)
    tol = TOL * dx
    return (s >= -tol) & (s <= length + tol) & (d < -tol) & (d >= -band - tol)


def segment_wall_ghosts(pos: np.ndarray, start, normal) -> tuple[np.ndarray, np.ndarray]:
    """(x_g, n) of particles ``pos`` behind a segment wall through ``start`` with unit ``normal``
    (into the fluid): x_g = x_w + 2 d n, d = −(x_w − start)·n."""
    n = np.asarray(normal, float)
    d = -(pos - np.asarray(start, float)) @ n
    return pos + 2.0 * d[:, None] * n, np.tile(n, (len(pos), 1))


def segment_height(x: np.ndarray, start, end, normal, dx: float) -> np.ndarray:
    """Height z [m] of a 2D segment start–end over the abscissae ``x`` [m] strictly within its x span (to
    1e-6·dx), linear between its end points, z = z_s + (x − x_s)(z_e − z_s)/(x_e − x_s); NaN elsewhere and
    everywhere unless its ``normal`` (into the fluid) points up (a bed, not a side wall or a ceiling)."""
    (xs, zs), (xe, ze) = sorted([tuple(start), tuple(end)])
    x = np.asarray(x, float)
    if not normal[-1] > TOL or not xe - xs > TOL * dx:
        return np.full(len(x), np.nan)
    within = (x > xs + TOL * dx) & (x < xe - TOL * dx)
    return np.where(within, zs + (x - xs) * (ze - zs) / (xe - xs), np.nan)


@register_wall("segment")
class SegmentWall(WallShape):
    """A segment start–end with a unit normal into the fluid: ``layers`` of round(length/dx) points behind the
    line; ghosts mirrored across it."""

    def positions(self) -> np.ndarray:
        w = self.model
        return segment_wall(w.start, w.end, w.normal, self.lattice.dx, self.layers)

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        return segment_wall_volumes(pos, self.model.start, self.model.end, self.lattice.dx)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return segment_wall_ghosts(pos, self.model.start, self.model.normal)

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        w = self.model
        return in_segment_band(pos, w.start, w.end, w.normal, self.band, self.lattice.dx)

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """Its height along the segment where its normal points up (:func:`segment_height`)."""
        w = self.model
        return segment_height(np.asarray(xy, float)[:, 0], w.start, w.end, w.normal, self.lattice.dx)

    def band_bounds(self) -> tuple[list[float], list[float]]:
        w, t = self.model, self.band
        pts = [w.start, w.end] + [[p - t * n for p, n in zip(q, w.normal)] for q in (w.start, w.end)]
        return ([min(p[i] for p in pts) for i in range(len(w.start))],
                [max(p[i] for p in pts) for i in range(len(w.start))])

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """max(1, round(length/dx)) × layers, as :func:`segment_wall` makes them."""
        w = self.model
        return (max(1.0, round_float(math.dist(w.start, w.end) / self.lattice.dx)) * self.layers,)
