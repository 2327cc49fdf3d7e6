"""Shapes: the geometry of each [[fluid]] and [[wall]] entry, one module per shape family, looked up by the
config's ``shape`` name (the interface: base.py)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import replace
from functools import cache
from typing import TYPE_CHECKING

import numpy as np

from floodsph.case.shapes import (  # noqa: F401 (each registers its shapes)
    block,
    box,
    cylinder,
    footprints,
    level,
    mesh,
    plate,
    polygon,
    profile,
    segment,
    terrain,
)
from floodsph.case.shapes.base import FLUID_SHAPES, WALL_SHAPES, FluidShape, Lattice, WallShape

if TYPE_CHECKING:
    from floodsph.config.schema import CaseConfig

__all__ = ["FLUID_SHAPES", "WALL_SHAPES", "FluidShape", "Lattice", "WallShape", "building_outlines", "case_lattice", "fluid_shape", "fluid_shapes",
           "ground_lattice", "highest_bed_below", "in_any_solid", "wall_shape", "wall_shapes"]


def case_lattice(cfg: CaseConfig) -> Lattice:
    """The Lattice of ``cfg`` (:func:`ground_lattice`) with its walls' ``bed`` (:func:`highest_bed_below`) and
    ``solid`` (:func:`in_any_solid`), None without a wall: the walls, built on the lattice with the ground, are
    made when one of these is first called."""
    lattice = ground_lattice(cfg)
    if not cfg.wall:
        return lattice

    @cache
    def walls() -> list[WallShape]:
        return [WALL_SHAPES[w.shape](w, lattice, cfg.wall_layers(j)) for j, w in enumerate(cfg.wall)]

    return replace(lattice, bed=lambda xy, below: highest_bed_below(walls(), xy, below),
                   solid=lambda pos: in_any_solid(walls(), pos))


def highest_bed_below(walls: Sequence[WallShape], xy: np.ndarray, below: np.ndarray | float) -> np.ndarray:
    """The highest :meth:`WallShape.bed_height` [m] of ``walls`` under each horizontal point ``xy`` (n, dim − 1)
    that lies below ``below`` [m] (one value or one per point), NaN where none does."""
    xy = np.asarray(xy, float)
    z = np.stack([w.bed_height(xy) for w in walls])
    z = np.where(z < np.asarray(below, float), z, np.nan)  # NaN (no bed) compares false and stays NaN
    return np.fmax.reduce(z, axis=0)  # fmax skips NaN: NaN only where every wall has none


def in_any_solid(walls: Sequence[WallShape], pos: np.ndarray) -> np.ndarray:
    """Mask of the points ``pos`` (n, dim) [m] inside any of ``walls``' solids (:meth:`WallShape.solid_mask`)."""
    pos = np.asarray(pos, float)
    return np.logical_or.reduce([w.solid_mask(pos) for w in walls] + [np.zeros(len(pos), bool)])


def ground_lattice(cfg: CaseConfig) -> Lattice:
    """The Lattice of ``cfg`` with its ground: the highest :meth:`WallShape.bed_height` of its terrain walls
    (``WallShape.terrain``) under each point, NaN where none lies; ground None without a terrain wall."""
    plain = Lattice.of(cfg)
    terrains = [WALL_SHAPES[w.shape](w, plain, cfg.wall_layers(j)) for j, w in enumerate(cfg.wall)
                if WALL_SHAPES[w.shape].terrain]
    if not terrains:
        return plain

    return Lattice.of(cfg, lambda xy: highest_bed_below(terrains, xy, np.inf))


def fluid_shape(cfg: CaseConfig, i: int, lattice: Lattice | None = None) -> FluidShape:
    """The shape of fluid block ``i`` of the validated CaseConfig ``cfg`` (``lattice``: its
    :func:`case_lattice`, when the caller has it already)."""
    f = cfg.fluid[i]
    return FLUID_SHAPES[f.shape](f, lattice or case_lattice(cfg))


def wall_shape(cfg: CaseConfig, j: int, lattice: Lattice | None = None) -> WallShape:
    """The shape of wall ``j`` of the validated CaseConfig ``cfg``, with its resolved number of layers."""
    w = cfg.wall[j]
    return WALL_SHAPES[w.shape](w, lattice or case_lattice(cfg), cfg.wall_layers(j))


def fluid_shapes(cfg: CaseConfig) -> list[FluidShape]:
    """The shapes of every fluid block, in file order."""
    lattice = case_lattice(cfg)
    return [fluid_shape(cfg, i, lattice) for i in range(len(cfg.fluid))]


def building_outlines(cfg: CaseConfig) -> list[tuple[str, object]]:
    """(name, shapely Polygon in the case frame [m]) of every building of the case's walls
    (:meth:`WallShape.outlines`), in wall order; none in 2D."""
    if cfg.dim != 3:
        return []
    return [o for w in wall_shapes(cfg) for o in w.outlines()]


def wall_shapes(cfg: CaseConfig) -> list[WallShape]:
    """The shapes of every wall, in file order."""
    lattice = case_lattice(cfg)
    return [wall_shape(cfg, j, lattice) for j in range(len(cfg.wall))]
