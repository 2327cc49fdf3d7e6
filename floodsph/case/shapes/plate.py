"""Plate shape: a horizontal plate ([[wall]] shape = "plate", 3D; a street bed, a tank floor), its layers below
its top surface, with circular and rectangular openings (a manhole, a gully)."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from floodsph.case.geometry import TOL, box_fill, exact_box_spacing
from floodsph.case.shapes.base import WallShape, register_wall


def in_openings(xy: np.ndarray, openings, tol: float) -> np.ndarray:
    """Mask of horizontal points (n, 2) [m] inside any circle {center, radius} or rectangle {min, max}."""
    out = np.zeros(len(xy), bool)
    for o in openings:
        if o.radius is not None:
            out |= np.hypot(xy[:, 0] - o.center[0], xy[:, 1] - o.center[1]) < o.radius + tol
        else:
            out |= np.all((xy > np.asarray(o.min) - tol) & (xy < np.asarray(o.max) + tol), axis=1)
    return out


def plate_wall(lo, hi, z: float, dx: float, layers: int, openings=()) -> np.ndarray:
    """Wall particles [m] of a horizontal plate over [lo, hi] (x, y) with its top at z: layer k at
    z − (k + ½)·dx, the plate's exact fill (:func:`box_fill`) over it, none whose (x, y) is in an opening."""
    xy = box_fill(lo, hi, dx)
    xy = xy[~in_openings(xy, openings, -TOL * dx)]
    return np.concatenate([np.column_stack([xy, np.full(len(xy), z - (k + 0.5) * dx)]) for k in range(layers)])


def plate_wall_volumes(pos: np.ndarray, lo, hi, dx: float) -> np.ndarray:
    """Cell volume [m³] of each :func:`plate_wall` point: the plate's exact-fill cell × dx (its layers)."""
    return np.full(len(pos), float(np.prod(exact_box_spacing(lo, hi, dx))) * dx)


def in_plate_band(pos: np.ndarray, lo, hi, z: float, band: float, openings, dx: float) -> np.ndarray:
    """Mask of points inside a plate's solid band (x, y over the plate and not in an opening; z in
    [z − band, z]), to 1e-6·dx."""
    tol = TOL * dx
    xy = pos[:, :2]
    over = np.all((xy > np.asarray(lo) - tol) & (xy < np.asarray(hi) + tol), axis=1)
    return over & ~in_openings(xy, openings, tol) & (pos[:, 2] > z - band - tol) & (pos[:, 2] < z - tol)


def plate_top(xy: np.ndarray, lo, hi, z: float, dx: float) -> np.ndarray:
    """Height ``z`` [m] of a plate's top over the horizontal points ``xy`` (n, 2) strictly over [lo, hi] (to
    1e-6·dx), NaN elsewhere; over its openings too: water at rest stands on an opening's face (an open
    boundary's, a manhole's)."""
    tol = TOL * dx
    over = np.all((xy > np.asarray(lo) + tol) & (xy < np.asarray(hi) - tol), axis=1)
    return np.where(over, float(z), np.nan)


def plate_wall_ghosts(pos: np.ndarray, z: float) -> tuple[np.ndarray, np.ndarray]:
    """(x_g, n) of particles ``pos`` of a plate (3D) whose top surface is at height ``z`` [m], its layers
    below: mirrored up through the surface, x_g = x_w + 2 (z − z_w) e_z, n = e_z (also beside an opening:
    the plate's particles there face the water above, as the rest)."""
    g = pos.copy()
    g[:, 2] = 2.0 * float(z) - pos[:, 2]
    n = np.zeros_like(pos)
    n[:, 2] = 1.0
    return g, n


@register_wall("plate")
class PlateWall(WallShape):
    """A plate over [min, max] (x, y), its top at z: ``layers`` of its exact fill below z, none in an opening;
    ghosts mirrored up through the top surface."""

    joins_by_distance = True

    def positions(self) -> np.ndarray:
        w = self.model
        return plate_wall(w.min, w.max, w.z, self.lattice.dx, self.layers, w.openings)

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        return plate_wall_volumes(pos, self.model.min, self.model.max, self.lattice.dx)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return plate_wall_ghosts(pos, self.model.z)

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        w = self.model
        return in_plate_band(pos, w.min, w.max, w.z, self.band, w.openings, self.lattice.dx)

    def band_bounds(self) -> tuple[list[float], list[float]]:
        w = self.model
        return [*w.min, w.z - self.band], [*w.max, w.z]

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """Its top z over [min, max], NaN in an opening (water there stands on what lies below)."""
        w = self.model
        return plate_top(np.asarray(xy, float), w.min, w.max, w.z, self.lattice.dx)

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """The plate's area less its openings' over dx², × layers."""
        w, dx = self.model, self.lattice.dx
        area = (w.max[0] - w.min[0]) * (w.max[1] - w.min[1])
        area -= sum(math.pi * o.radius**2 if o.radius is not None else (o.max[0] - o.min[0]) * (o.max[1] - o.min[1])
                    for o in w.openings)
        return (max(area, 0.0) / dx**2 * self.layers,)
