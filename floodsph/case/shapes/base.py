"""The interface of a shape, the geometry of one [[fluid]] or [[wall]] entry, and the registry of shapes by name.

A shape takes its entry of the validated config (the pydantic model: the data, checked by config/schema.py) and
does the geometry: the particles it makes, the region or solid band they occupy, their cells and, for a wall, its
mDBC ghost nodes. build_case (case/build.py) and the budget (budget.py) go through this interface only, so a new
shape is a new module that registers its class under the config's ``shape`` name (case/shapes/__init__.py
imports every module). Lengths are in m, volumes in m^dim; ``pos`` is an (n, dim) array of points [m].
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any, ClassVar

import numpy as np

if TYPE_CHECKING:
    from floodsph.case.site import SiteFrame
    from floodsph.config.schema import CaseConfig


@dataclass(frozen=True)
class Lattice:
    """What a shape needs of the case beyond its own entry: the particle spacing ``dx`` [m], the domain's lower
    corner ``origin`` [m] (the origin of the global lattice that polygons fill; its length is the dimension) and
    ``fill``, particles.fill ("exact" or "lattice": how a box fluid block is filled)."""

    dx: float
    origin: tuple[float, ...]
    fill: str
    #: the ground z [m] under horizontal points (n, 2) — the highest surface of the case's terrain walls
    #: (``WallShape.terrain``), NaN where none lies — or None when the case has no terrain wall (3D only)
    ground: Callable[[np.ndarray], np.ndarray] | None = None
    #: the case's [site] frame (floodsph.case.site.SiteFrame: its CRS and the case origin in it), through which
    #: a shape places data given in site or other CRS coordinates (footprints); None without a [site] section
    site: SiteFrame | None = None
    #: the bed z [m] of the case's walls under horizontal points xy (n, dim − 1), given a height ``below`` [m]
    #: (one value or one per point): the highest :meth:`WallShape.bed_height` of any wall that lies below it,
    #: NaN where none does (what water at rest up to ``below`` stands on) — or None when the case has no wall
    bed: Callable[[np.ndarray, np.ndarray | float], np.ndarray] | None = field(default=None, compare=False)
    #: mask of the points pos (n, dim) [m] inside any wall's solid (:meth:`WallShape.solid_mask`: where no water
    #: may start) — or None when the case has no wall (``bed`` and ``solid`` are functions of the walls, which
    #: are built on this lattice: two lattices compare equal without them)
    solid: Callable[[np.ndarray], np.ndarray] | None = field(default=None, compare=False)

    @property
    def site_crs(self) -> str | None:
        """The [site] CRS as WKT (a hashable key for the data readers' caches), None without a [site]."""
        return self.site.crs.to_wkt() if self.site is not None and self.site.crs is not None else None

    @property
    def site_origin(self) -> tuple[float, ...]:
        """The [site] origin (E, N, Z) [m] of the case frame's (0, 0, 0); zeros without a [site]."""
        return tuple(float(c) for c in self.site.origin) if self.site is not None else (0.0, 0.0, 0.0)

    @property
    def dim(self) -> int:
        """Spatial dimension (2 or 3)."""
        return len(self.origin)

    @classmethod
    def of(cls, cfg: CaseConfig, ground: Callable[[np.ndarray], np.ndarray] | None = None) -> "Lattice":
        """The lattice of a validated CaseConfig (``ground``: see the field; case/shapes/__init__.py), with
        its [site] frame."""
        from floodsph.case.site import SiteFrame

        site = SiteFrame.from_config(cfg) if cfg.site is not None else None
        return cls(cfg.particles.dx, tuple(cfg.domain.min), cfg.particles.fill, ground, site)


class FluidShape(ABC):
    """The geometry of a [[fluid]] block: the particles it fills and the region they occupy."""

    name: ClassVar[str]  #: the config's ``shape`` string (set by :func:`register_fluid`)

    def __init__(self, model: Any, lattice: Lattice):
        self.model = model  #: the block's entry of the validated config
        self.lattice = lattice

    @abstractmethod
    def positions(self) -> np.ndarray:
        """Initial particle positions [m], shape (n, dim)."""

    def spacing(self) -> np.ndarray:
        """Per-axis particle spacing [m]: each particle's mass is ρ0 × its product (default dx on every axis)."""
        return np.full(self.lattice.dim, self.lattice.dx)

    @abstractmethod
    def inside(self, pos: np.ndarray) -> np.ndarray:
        """Mask of the points ``pos`` [m] strictly inside the block's region (another block's, a wall's or a
        buffer's particles may not lie there)."""

    @abstractmethod
    def budget_count(self) -> float:
        """Particles :meth:`positions` makes, estimated from the entry alone, without allocating them (budget.py)."""

    @abstractmethod
    def row_span(self) -> tuple[float, float] | None:
        """(bottom, top) [m] along the last axis of the cells of the particles :meth:`positions` makes, from the
        entry alone (the water depth build_case measures on the particles, config/consistency.py); None if the
        block fills no row."""

    def lattice_warnings(self) -> list[str]:
        """Why the particles fill a different extent from the entry's (default none)."""
        return []

    def case_problems(self) -> list[tuple[str, str]]:
        """What is wrong with the entry that only the rest of the case shows (the walls it stands on), as
        (field, message), the field within the entry: the schema reports them under ``fluid[i]`` before any
        compute (default none)."""
        return []


class WallShape(ABC):
    """The geometry of a [[wall]] entry: its particles (``layers`` of them behind the wall surface, the fluid
    side), their cells, their mDBC ghost nodes, and the solid band they occupy."""

    name: ClassVar[str]  #: the config's ``shape`` string (set by :func:`register_wall`)
    #: a cylindrical shell (cylinder, pipe): where two shells meet (a pipe entering a manhole shaft) each leaves
    #: out its particles inside the other's interior, and its band stops there (:meth:`interior_mask`)
    shell: ClassVar[bool] = False
    #: off the lattice of the other walls (a plate, a shell): where two walls meet and either this one or an
    #: earlier one has this flag, the later one leaves out its particles near the earlier one's (build_case)
    joins_by_distance: ClassVar[bool] = False
    #: a terrain (a DEM, a bed profile): its :meth:`bed_height` is the ground other shapes stand on
    #: (``Lattice.ground``: footprints are extruded from it, a manhole is placed on it)
    terrain: ClassVar[bool] = False

    def __init__(self, model: Any, lattice: Lattice, layers: int):
        self.model = model  #: the wall's entry of the validated config
        self.lattice = lattice
        self.layers = layers  #: its resolved number of particle layers (CaseConfig.wall_layers)

    @property
    def band(self) -> float:
        """Thickness [m] of the solid band, layers × dx."""
        return self.layers * self.lattice.dx

    @abstractmethod
    def positions(self) -> np.ndarray:
        """Particle positions [m], shape (n, dim), before the builder removes those shared with other walls."""

    @abstractmethod
    def volumes(self, pos: np.ndarray) -> np.ndarray:
        """Cell volume [m^dim] of each particle ``pos`` of this wall (its mass is ρ0 × this, as a fluid
        particle's): the shape's own spacing along its surface, dx across its layers."""

    @abstractmethod
    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(ghost nodes x_g [m], unit normals n into the fluid) of the particles ``pos`` of this wall: their
        mirror images into the fluid through the wall surface (mDBC, physics/mdbc.py)."""

    @abstractmethod
    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        """Mask of the points ``pos`` [m] inside this wall's solid band (fluid and buffers may not lie there)."""

    @abstractmethod
    def band_bounds(self) -> tuple[list[float], list[float]]:
        """Bounding box (lower, upper corner) [m] of the solid band, all layers (must lie in the domain)."""

    @abstractmethod
    def budget_counts(self, walls: Sequence["WallShape"]) -> tuple[float, ...]:
        """Particles :meth:`positions` makes, estimated from the entry alone (``walls``: every wall of the case,
        for what a shell loses inside another's interior), without allocating them (budget.py): as the parts
        the budget adds in turn (a shell and its bottom disk; a negative part for what a floorless box leaves
        out), so that the float sum stays the same."""

    def solid_mask(self, pos: np.ndarray) -> np.ndarray:
        """Mask of the points ``pos`` [m] inside the solid this wall bounds, its band and anything behind it
        (under a terrain's layers, inside a building's): no water may start there. Default the band."""
        return self.band_mask(pos)

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """The height z [m] of this wall's upward-facing top surface over the horizontal points ``xy``
        (n, dim − 1) — what water at rest stands on (a terrain's surface, a plate's or a block's top, a
        tank's floor) — NaN where it has none (default: none anywhere)."""
        return np.full(len(xy), np.nan)

    def raster_cells(self) -> tuple[float, float, float] | None:
        """(x0, y0, cell) [m, case frame]: a cell corner and the square cell of the raster this wall was read from
        (a DEM), so that maps can lie on its grid; None for other walls (default)."""
        return None

    def outlines(self) -> list[tuple[str, Any]]:
        """(name, shapely Polygon of its footprint in the case frame's x–y [m]) of each building this wall
        is (a footprint file's prisms, a named block): what the maps draw and summarise around. Default none."""
        return []

    @property
    def part_names(self) -> list[str]:
        """The names of this wall's parts, as :meth:`parts` gives them, from the entry alone (default none)."""
        return []

    def parts(self, pos: np.ndarray) -> tuple[list[str], np.ndarray]:
        """(names, index): the named parts of this wall (the buildings of a footprint file, each
        ``"<wall name>/<value>"``) and, for each particle ``pos`` of this wall, the index of its part in
        ``names`` (−1: none). Default no parts."""
        return [], np.full(len(pos), -1, np.int64)

    def interior_mask(self, pos: np.ndarray) -> np.ndarray:
        """Mask of the points ``pos`` [m] strictly inside a :attr:`shell`'s interior (none for other shapes)."""
        return np.zeros(len(pos), bool)

    def shaft(self) -> tuple[list[float], float, float, float] | None:
        """(axis [x, y], radius, z_min, z_max) [m] of a vertical shell's interior, where a horizontal pipe through
        it has no particles (the pipe's budget count); None for other shapes."""
        return None


FLUID_SHAPES: dict[str, type[FluidShape]] = {}  #: fluid shape classes by the config's ``shape`` name
WALL_SHAPES: dict[str, type[WallShape]] = {}  #: wall shape classes by the config's ``shape`` name


def _register(table: dict, name: str) -> Callable[[type], type]:
    def add(cls: type) -> type:
        if name in table:
            raise ValueError(f"shape {name!r} is registered twice ({table[name].__name__}, {cls.__name__})")
        cls.name = name
        table[name] = cls
        return cls
    return add


def register_fluid(name: str) -> Callable[[type], type]:
    """Class decorator: the :class:`FluidShape` of [[fluid]] entries with ``shape = name``."""
    return _register(FLUID_SHAPES, name)


def register_wall(name: str) -> Callable[[type], type]:
    """Class decorator: the :class:`WallShape` of [[wall]] entries with ``shape = name``."""
    return _register(WALL_SHAPES, name)
