"""Shapes: the geometry of each [[fluid]] and [[wall]] entry, one module per shape family, looked up by the
config's ``shape`` name (the interface: base.py)."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from floodsph.case.shapes import block, box, cylinder, plate, polygon, profile, segment, terrain  # noqa: F401 (each registers its shapes)
from floodsph.case.shapes.base import FLUID_SHAPES, WALL_SHAPES, FluidShape, Lattice, WallShape

if TYPE_CHECKING:
    from floodsph.config.schema import CaseConfig

__all__ = ["FLUID_SHAPES", "WALL_SHAPES", "FluidShape", "Lattice", "WallShape", "case_lattice", "fluid_shape", "fluid_shapes",
           "wall_shape", "wall_shapes"]


def case_lattice(cfg: CaseConfig) -> Lattice:
    """The Lattice of ``cfg`` with its ground: the highest :meth:`WallShape.bed_height` of its terrain walls
    (``WallShape.terrain``) under each point, NaN where none lies; ground None without a terrain wall."""
    plain = Lattice.of(cfg)
    terrains = [WALL_SHAPES[w.shape](w, plain, cfg.wall_layers(j)) for j, w in enumerate(cfg.wall)
                if WALL_SHAPES[w.shape].terrain]
    if not terrains:
        return plain

    def ground(xy: np.ndarray) -> np.ndarray:
        z = np.stack([t.bed_height(np.asarray(xy, float)) for t in terrains])
        return np.where(np.isnan(z).all(axis=0), np.nan, np.nanmax(np.where(np.isnan(z), -np.inf, z), axis=0))

    return Lattice.of(cfg, ground)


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


def wall_shapes(cfg: CaseConfig) -> list[WallShape]:
    """The shapes of every wall, in file order."""
    lattice = case_lattice(cfg)
    return [wall_shape(cfg, j, lattice) for j in range(len(cfg.wall))]
