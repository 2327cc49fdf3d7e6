"""Case-file schema: strict pydantic models of the TOML sections, with cross-section checks."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, PrivateAttr, ValidationInfo, field_validator, model_validator

from floodsph.config import consistency
from floodsph.config.errors import CaseConfigError
from floodsph.config.mapping import Maps, Site, map_problems
from floodsph.physics.constants import (
    DENSITY_DIFFUSION_MODES,
    SCHEMES,
    VISCOSITY_MODES,
    smoothing_length,
    support_layers,
)

G_DEFAULT = 9.81  #: default gravity magnitude [m/s²], along -z (the last axis)
#: default physics.coef_h in 3D: h = √3·(√3/2)·dx = 1.5·dx (tests/test_three_d.py)
COEF_H_DEFAULT_3D = math.sqrt(3.0) / 2.0
POINT_QUANTITIES = ("pressure", "velocity", "density")
GAUGE_NAME_PATTERN = r"^[A-Za-z0-9_.+-]+$"  #: gauge names name files
MAX_LATTICE_SPAN = 1e9  #: most particle spacings along one domain axis (a run is refused long before: budget.py)

#: a point or vector: 2 components (x, z) now, 3 (x, y, z) accepted for later 3D work
Vec = Annotated[list[float], Field(min_length=2, max_length=3)]


def _fmt(v: list[float]) -> str:
    return "[" + ", ".join(f"{c:g}" for c in v) + "]"


def _check_max_gt_min(lo: list[float], hi: list[float], what: str = "") -> None:
    """Raise for unequal lengths or a non-positive extent (reported on the ``max`` field)."""
    if len(lo) != len(hi):
        raise CaseConfigError([("max", f"has {len(hi)} components but min has {len(lo)}")])
    for i, (a, b) in enumerate(zip(lo, hi)):
        if not b > a:
            raise CaseConfigError([("max", f"max[{i}]={b:g} must be greater than min[{i}]={a:g}{what}")])


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)  # every number finite


class CaseInfo(_Model):
    """[case]: identification of the case."""

    name: str = Field(min_length=1, description="Case name (required); used to name the outputs.")
    description: str = Field("", description='One-line description (default "").')
    source: str = Field("", description='Citation of the set-up and reference data (default "").')


class Domain(_Model):
    """[domain]: the axis-aligned box the particles live in."""

    min: Vec = Field(description="Lower corner [x, z] in m (required); its length sets the dimension.")
    max: Vec = Field(description="Upper corner [x, z] in m (required); > min on every axis.")
    on_exit: Literal["stop", "remove"] = Field(
        "stop", description='What a fluid particle that leaves the box, or whose density leaves [0.5, 1.5] ρ0, '
        'does: "stop" (default) — the run stops as unstable, with a diagnosis (a particle through a wall is a '
        'failure); "remove" — it is removed at the end of the step and its mass booked as mass_removed_kg '
        "(summary.json, mass_balance.csv; the counts as particles_left_domain and particles_density_out): "
        "water spilling over a wall or out of an open top, as an open-topped VOF domain loses it, and spray "
        "that lost its neighbours (as DualSPHysics excludes particles out of its density range). A non-finite "
        "particle stops the run either way.")

    @model_validator(mode="after")
    def _extent(self) -> "Domain":
        _check_max_gt_min(self.min, self.max)
        return self


class Particles(_Model):
    """[particles]: the initial lattice."""

    dx: float = Field(gt=0, description="Initial particle spacing Δl in m (required, > 0).")
    fill: Literal["exact", "lattice"] = Field(
        "exact", description='How a box fluid block is filled: "exact" (default) — ⌊extent/dx + ½⌋ particles '
        "per axis (at least 1), spaced to fill the block exactly, each particle's mass ρ0 × its cell, so a "
        '0.025 m tailwater stays 0.025 m deep at any dx; "lattice" — the study\'s square lattice of spacing dx '
        "(a block whose extent is not a whole number of dx is rounded, with a warning). Polygon blocks are "
        "always on the dx lattice.",
    )


class Physics(_Model):
    """[physics]: fluid properties and SPH coefficients."""

    rho0: float = Field(1000.0, ge=1e-3, le=1e5, description="Reference density ρ0 in kg/m³ (default 1000; "
                        "1e-3 to 1e5, a liquid's density in SI units or 1 in scaled units: far outside it the "
                        "pressure term P/ρ² of the momentum equation under- or overflows at the first step).")
    gamma: float = Field(7.0, gt=1, le=100, description="Tait exponent γ (default 7, water's; 1 < γ ≤ 100: at the "
                         "solver's density bound 1.5 ρ0 the Tait pressure is B (1.5^γ − 1), 4e17 B at γ = 100, and "
                         "a larger γ overflows it).")
    gravity: list[float] | None = Field(
        None,
        description="Gravity vector in m/s², one component per axis (default 0 on all axes but the last, "
        "which is -9.81).",
    )
    c0: float | None = Field(
        None, gt=0, description="Numerical sound speed in m/s (optional, > 0): overrides the automatic "
        "c0 = coef_sound·max(√(g H_max), speed_max).",
    )
    coef_sound: float = Field(20.0, gt=0, description="Sound-speed factor of the automatic c0 (default 20, > 0).")
    speed_max: float = Field(
        0.0, ge=0, description="Largest expected speed beyond √(g H) in m/s, e.g. a jet's inflow speed "
        "(default 0, >= 0).",
    )
    alpha: float = Field(
        0.01, ge=0, description="Monaghan artificial-viscosity coefficient α (default 0.01, >= 0); used with "
        'viscosity = "artificial" only (set with a physical viscosity, it is ignored with a warning).',
    )
    coef_h: float | None = Field(
        None, gt=0, description="Smoothing-length factor: h = coef_h·√dim·dx (> 0; default 1 in 2D, h = √2·dx as "
        "the study, and √3/2 in 3D, h = 1.5·dx: about 113 neighbours within 2h instead of 175 at √3·dx, the "
        "practice of 3D SPH codes, e.g. DualSPHysics' CoefH = 0.866).")
    density_diffusion: Literal[DENSITY_DIFFUSION_MODES] = Field(  # type: ignore[valid-type]
        "fourtakas", description='Density-diffusion term: "none" (the study\'s configuration), "molteni" or '
        '"fourtakas" (default: Fourtakas et al. 2019, which mDBC walls need; docs/validation/walls.md).'
    )
    delta: float = Field(0.1, ge=0, description="Density-diffusion coefficient δ (default 0.1, >= 0).")
    scheme: Literal[SCHEMES] = Field(  # type: ignore[valid-type]
        "wcsph", description='Pair scheme of the pressure and continuity terms: "wcsph" (eqs. 6–7 with the '
        'artificial viscosity and density diffusion above; the study\'s configuration, default) or "riemann" '
        "(Zhang, Hu & Adams 2017: the pair's pressure and velocity from a linearised Riemann problem along the "
        "line of centres with their low-dissipation limiter; alpha and density_diffusion are then not applied, "
        "a physical viscosity is).",
    )
    wall_viscosity: float = Field(
        0.0, ge=0, description="Factor on the viscous term of fluid–wall pairs (artificial, laminar and SPS), as "
        "DualSPHysics' ViscoBoundFactor (default 0: none, the fluid slides along the walls without viscous drag — "
        "the artificial viscosity's ν ≈ α h c0/8 is hundreds of times water's and would hold the flow back, "
        "docs/validation/walls.md; 1: walls feel the viscosity of fluid–fluid pairs, the study's configuration, "
        "and with a physical viscosity no-slip against the wall particles' velocity; >= 0).",
    )
    viscosity: Literal[VISCOSITY_MODES] = Field(  # type: ignore[valid-type]
        "artificial", description='Viscous term: "artificial" (Monaghan, with alpha; the study\'s configuration), '
        '"laminar" (Lo & Shao 2002, with nu; alpha not applied) or "laminar_sps" (laminar plus the sub-particle-'
        'scale eddy viscosity of Dalrymple & Rogers 2006) (default "artificial").',
    )
    nu: float = Field(
        1.0e-6, gt=0, description="Kinematic viscosity ν0 in m²/s of the laminar term (default 1e-6, water at "
        '20 °C, > 0); used with viscosity = "laminar" or "laminar_sps".',
    )
    sps_smagorinsky: float = Field(
        0.12, gt=0, description="Smagorinsky constant C_s of the SPS eddy viscosity ν_t = (C_s dx)² |S| "
        '(default 0.12, Dalrymple & Rogers 2006, > 0); used with viscosity = "laminar_sps".',
    )
    sps_blin: float = Field(
        0.0066, ge=0, description="Blending constant C_I of the SPS isotropic stress (2/3) C_I dx² |S|² (default "
        '0.0066, Dalrymple & Rogers 2006, >= 0); used with viscosity = "laminar_sps".',
    )
    backend: Literal["cpu", "cuda"] = Field(
        "cpu", description='Where the time step runs: "cpu" (default; Numba threads) or "cuda" (an NVIDIA GPU '
        "through numba-cuda, the same physics; without a usable GPU the run says so and goes on on the CPU). "
        "Also 'floodsph run --backend'; docs/gpu.md.",
    )
    precision: Literal["float64", "float32"] = Field(
        "float64", description='Floating-point type of the particle and work arrays of the CUDA backend: "float64" '
        '(default) or "float32" (half the memory traffic; pair sums still accumulate in float64). The CPU backend '
        "is float64 (docs/performance.md, \"Would float32 pay?\").",
    )


class Time(_Model):
    """[time]: run length, outputs and time-step control."""

    t_end: float = Field(gt=0, description="Simulated time in s (required, > 0).")
    output_interval: float = Field(gt=0, description="Interval between outputs in s (required, > 0, <= t_end).")
    output_times: list[float] = Field(
        default_factory=list,
        description="Extra exact output times in s, each in (0, t_end] (default []); sorted on load.",
    )
    cfl: float = Field(0.2, gt=0, le=1, description="Courant number of the variable time step (default 0.2, in (0, 1]).")
    gauge_interval: float | None = Field(
        None, gt=0, description="Sampling interval of the [[gauge]]s in s (default: none, the gauges are sampled at "
        "the output times; > 0, <= t_end). Each gauge is then sampled at t = 0 and at the end of the first step at or "
        "after each multiple, at that step's time: the sampling never shortens a step, so it leaves the run unchanged. "
        "The gauge CSVs are rewritten at each output time.",
    )

    @field_validator("output_interval", "gauge_interval")
    @classmethod
    def _interval(cls, v: float | None, info: ValidationInfo) -> float | None:
        t_end = info.data.get("t_end")
        if v is not None and t_end is not None and v > t_end:
            raise ValueError(f"{v:g} s is longer than time.t_end={t_end:g} s")
        return v

    @field_validator("output_times")
    @classmethod
    def _times(cls, v: list[float], info: ValidationInfo) -> list[float]:
        t_end = info.data.get("t_end")
        for i, t in enumerate(v):
            if t_end is not None and not 0 < t <= t_end:
                raise CaseConfigError([(f"[{i}]", f"{t:g} s is not in (0, t_end={t_end:g}]")])
        return sorted(set(v))


class _Fluid(_Model):
    velocity: list[float] | None = Field(None, description="Initial velocity in m/s (default zero), one component per axis.")
    hydrostatic: bool = Field(
        True, description="Initial density from the hydrostatic pressure below the block's top: "
        "ρ = ρ0(1 + ρ0 g (z_top − z)/B)^(1/γ), B = c0² ρ0/γ (default true); false: ρ = ρ0.",
    )
    water_level: float | None = Field(
        None, description="With hydrostatic: the level z_top in m the initial pressure is counted from, when the "
        "block lies under a column of other water (a full pipe under a manhole shaft); default the block's top. "
        "Not below the block's top.",
    )

    def top(self) -> float:
        """The z [m] of the block's highest point (its bounding box's top)."""
        return self.bounds()[1][-1]

    @model_validator(mode="after")
    def _level(self) -> "_Fluid":
        if self.water_level is not None and self.water_level < self.top() - 1e-12:
            raise CaseConfigError([("water_level", f"{self.water_level:g} m is below the block's top "
                                    f"{self.top():g} m: the water above the level would be under tension")])
        return self


class FluidBox(_Fluid):
    """[[fluid]] shape = "box": a rectangular block of water."""

    shape: Literal["box"] = Field(description='"box".')
    min: Vec = Field(description="Lower corner in m.")
    max: Vec = Field(description="Upper corner in m (> min; the top z is the water surface).")

    @model_validator(mode="after")
    def _extent(self) -> "FluidBox":
        _check_max_gt_min(self.min, self.max, " (negative depth)")
        return self

    def bounds(self) -> tuple[list[float], list[float]]:
        """Bounding box (lower, upper corner) in m."""
        return list(self.min), list(self.max)


class FluidPolygon(_Fluid):
    """[[fluid]] shape = "polygon": water inside a closed polygon in the x–z plane (2D), or that polygon
    swept along y over ``y`` (3D: an extruded polygon, e.g. a sloping reservoir across a street)."""

    shape: Literal["polygon"] = Field(description='"polygon".')
    vertices: list[list[float]] = Field(min_length=3, description="Vertices [[x, z], ...] in m (>= 3, non-zero area).")
    y: Vec2 | None = Field(None, description="3D: the extent [y_min, y_max] in m the polygon is swept along "
                           "(required in 3D, y_max > y_min; not in 2D).")

    @model_validator(mode="after")
    def _poly(self) -> "FluidPolygon":
        for i, v in enumerate(self.vertices):
            if len(v) != 2:
                raise CaseConfigError([(f"vertices[{i}]", f"expected 2 coordinates [x, z], got {len(v)}")])
        if abs(self.area()) < 1e-14:
            raise CaseConfigError([("vertices", "the polygon has zero area")])
        if self.y is not None and not self.y[1] > self.y[0]:
            raise CaseConfigError([("y", f"y_max = {self.y[1]:g} must be greater than y_min = {self.y[0]:g}")])
        return self

    def area(self) -> float:
        """Signed area in m² (shoelace formula)."""
        v = self.vertices
        return 0.5 * sum(v[i][0] * v[i - 1][1] - v[i - 1][0] * v[i][1] for i in range(len(v)))

    def bounds(self) -> tuple[list[float], list[float]]:
        """Bounding box (lower, upper corner) in m (three components when swept along y)."""
        lo = [min(p[0] for p in self.vertices), min(p[1] for p in self.vertices)]
        hi = [max(p[0] for p in self.vertices), max(p[1] for p in self.vertices)]
        if self.y is not None:
            lo.insert(1, self.y[0])
            hi.insert(1, self.y[1])
        return lo, hi


Vec2 = Annotated[list[float], Field(min_length=2, max_length=2)]  #: a horizontal point or size [x, y] (3D)


class FluidCylinder(_Fluid):
    """[[fluid]] shape = "cylinder": water in a vertical circular cylinder (3D), e.g. a manhole shaft."""

    shape: Literal["cylinder"] = Field(description='"cylinder".')
    center: Vec2 = Field(description="Axis position [x, y] in m.")
    radius: float = Field(gt=0, description="Radius in m (> 0).")
    z_min: float = Field(description="Bottom in m.")
    z_max: float = Field(description="Top in m (> z_min; the water surface).")

    @model_validator(mode="after")
    def _extent(self) -> "FluidCylinder":
        if not self.z_max > self.z_min:
            raise CaseConfigError([("z_max", f"{self.z_max:g} must be greater than z_min = {self.z_min:g}")])
        return self

    def bounds(self) -> tuple[list[float], list[float]]:
        """Bounding box (lower, upper corner) in m."""
        (x, y), r = self.center, self.radius
        return [x - r, y - r, self.z_min], [x + r, y + r, self.z_max]


class _MeshGeometry(_Model):
    """The solid inside a closed triangle mesh read from a file (3D), placed in the case frame: x_case =
    scale·x_file + translate, then less the [site] origin when georeferenced (floodsph/case/shapes/mesh.py reads,
    checks and places it, once per file and placement)."""

    file: str = Field(min_length=1, description="The mesh file: STL, OBJ or PLY (read by trimesh), relative to the "
                      "case file; a closed (watertight) surface wound outward, the solid its inside (required).")
    scale: float = Field(1.0, gt=0, description="Factor on the file's coordinates, applied first (default 1; > 0): "
                         "0.001 for a mesh drawn in mm.")
    translate: Annotated[list[float], Field(min_length=3, max_length=3)] = Field(
        default_factory=lambda: [0.0, 0.0, 0.0], description="Shift [x, y, z] in m added after the scale (default "
        "[0, 0, 0]).")
    georeferenced: bool = Field(False, description="The mesh (after scale and translate) is in the site CRS: the "
                                "[site] origin is subtracted to place it in the case frame (default false; true "
                                "needs [site]). A binary STL holds single-precision coordinates, centimetres apart "
                                "at national-grid values: give a mesh in site coordinates as OBJ.")
    _site_origin: tuple[float, ...] = PrivateAttr((0.0, 0.0, 0.0))

    @model_validator(mode="after")
    def _closed(self) -> "_MeshGeometry":
        from floodsph.case.shapes.mesh import read_mesh

        read_mesh(self.file)  # a missing, unreadable or open mesh is refused on ``file``
        return self

    def place_in(self, site: Site | None) -> list[tuple[str, str]]:
        """Place a georeferenced mesh by the case's [site] (None: none; floodsph/case/site.py SiteFrame holds
        the shift); the problems as (field, message)."""
        from floodsph.case.site import SiteFrame

        if not self.georeferenced:
            return []
        if site is None:
            return [("georeferenced", "true needs a [site] section: its origin places the mesh in the case frame")]
        self._site_origin = tuple(float(c) for c in SiteFrame(origin=site.origin).origin)
        return []

    def mesh(self):
        """The mesh placed in the case frame (a shared trimesh.Trimesh: not to be modified)."""
        from floodsph.case.shapes.mesh import placed_mesh

        return placed_mesh(self.file, self.scale, self.translate, self._site_origin)

    def bounds(self) -> tuple[list[float], list[float]]:
        """Bounding box (lower, upper corner) in m of the placed mesh."""
        lo, hi = self.mesh().bounds
        return [float(c) for c in lo], [float(c) for c in hi]


class FluidMesh(_Fluid, _MeshGeometry):
    """[[fluid]] shape = "mesh": water filling a closed triangle mesh (3D), on the global lattice; the top of the
    mesh is the water surface."""

    shape: Literal["mesh"] = Field(description='"mesh".')

    @model_validator(mode="after")
    def _level(self) -> "FluidMesh":
        """_Fluid's check of water_level against the top, for a georeferenced mesh once it is placed (place_in)."""
        return self if self.georeferenced else _Fluid._level(self)

    def place_in(self, site: Site | None) -> list[tuple[str, str]]:
        problems = _MeshGeometry.place_in(self, site)
        if problems or not self.georeferenced:
            return problems
        try:
            _Fluid._level(self)
        except CaseConfigError as exc:
            return exc.problems
        return []


class FluidLevel(_Fluid):
    """[[fluid]] shape = "level": water at rest up to ``level``, standing on whatever walls lie below it (a
    ponded street, water held behind a wall), inside one horizontal region: a ``polygon`` or a box ``min``/``max``
    (3D), an ``x_range`` (2D). Over each column of the global lattice in the region the water stands on the
    highest wall top below the level (dry where the walls there have tops above it only; the domain's bottom
    where no wall has any) up to about the level, and leaves out every wall's solid (a building standing in the
    pond); hydrostatic from the level (the block's top); floodsph/case/shapes/level.py."""

    shape: Literal["level"] = Field(description='"level".')
    level: float = Field(description="The water surface z in m (the case frame): the water stands on the highest "
                         "wall top below it, in rows of dx from its bed: rint((level − bed)/dx) of them (the nearest "
                         "whole number), so each column's top lies within dx/2 of the level.")
    polygon: list[Vec2] | None = Field(None, description="3D: the region, a polygon [[x, y], ...] in m (>= 3 "
                                       "vertices, non-zero area).")
    min: Vec2 | None = Field(None, description="3D: the region, a rectangle's lower corner [x, y] in m (with max).")
    max: Vec2 | None = Field(None, description="3D: the rectangle's upper corner [x, y] in m (> min). The region "
                             "is horizontal only: the water's depth is set by the level and the walls below it.")
    x_range: Vec2 | None = Field(None, description="2D: the region [x_min, x_max] in m (x_max > x_min).")

    @model_validator(mode="after")
    def _region(self) -> "FluidLevel":
        given = [k for k in ("polygon", "x_range", "min", "max") if getattr(self, k) is not None]
        regions = {"box" if k in ("min", "max") else k for k in given}
        if len(regions) != 1:
            why = "none is given" if not regions else f"{' and '.join(given)} are given"
            raise CaseConfigError([("", "a level fluid needs exactly one region: polygon = [[x, y], ...] or min = "
                                    f"[x, y], max = [x, y] (3D), or x_range = [x_min, x_max] (2D); {why}")])
        if regions == {"box"}:
            if self.min is None or self.max is None:
                raise CaseConfigError([("max" if self.max is None else "min", "a box region needs min and max")])
            _check_max_gt_min(self.min, self.max)
        elif self.x_range is not None and not self.x_range[1] > self.x_range[0]:
            raise CaseConfigError([("x_range", f"x_max = {self.x_range[1]:g} must be greater than x_min = "
                                    f"{self.x_range[0]:g}")])
        elif self.polygon is not None:
            if len(self.polygon) < 3:
                raise CaseConfigError([("polygon", f"has {len(self.polygon)} vertices: a polygon needs at least 3")])
            if abs(self.area()) < 1e-14:
                raise CaseConfigError([("polygon", "the polygon has zero area")])
        return self

    def area(self) -> float:
        """Signed area in m² of the polygon (shoelace formula); 0 without one."""
        v = self.polygon or []
        return 0.5 * sum(v[i][0] * v[i - 1][1] - v[i - 1][0] * v[i][1] for i in range(len(v)))

    def horizontal_bounds(self) -> tuple[list[float], list[float]]:
        """The region's horizontal bounding box (lower, upper corner) in m: [x] in 2D, [x, y] in 3D."""
        if self.x_range is not None:
            return [self.x_range[0]], [self.x_range[1]]
        if self.polygon is not None:
            return [min(p[a] for p in self.polygon) for a in range(2)], [max(p[a] for p in self.polygon)
                                                                         for a in range(2)]
        return list(self.min), list(self.max)

    def bounds(self) -> tuple[list[float], list[float]]:
        """Bounding box (lower, upper corner) in m as far as the entry knows it: the region's, both at z = level
        (the bed is the walls': the shape's row span)."""
        lo, hi = self.horizontal_bounds()
        return [*lo, self.level], [*hi, self.level]


AXES = ("x", "y", "z")


def _pipe_axis(start, end) -> tuple[int | None, str | None]:
    """(index of the axis that start → end runs along, None) or (None, why not): a pipe is parallel to one axis."""
    if len(start) != 3 or len(end) != 3:
        return None, "start and end of a pipe need 3 components [x, y, z]"
    along = [k for k in range(3) if end[k] != start[k]]
    if len(along) != 1:
        return None, (f"{_fmt(start)} → {_fmt(end)} must run along one axis (x, y or z): the other two "
                      "coordinates equal")
    if end[along[0]] < start[along[0]]:
        return None, f"end {_fmt(end)} must lie beyond start {_fmt(start)} along the {AXES[along[0]]} axis"
    return along[0], None


class _PipeGeometry(_Model):
    """A circular cylinder of any axis-parallel direction (3D), from ``start`` to ``end`` on its axis."""

    start: Annotated[list[float], Field(min_length=3, max_length=3)] = Field(
        description="One end of the axis [x, y, z] in m.")
    end: Annotated[list[float], Field(min_length=3, max_length=3)] = Field(
        description="The other end [x, y, z] in m: along x, y or z from start (greater on that axis).")
    radius: float = Field(gt=0, description="Inner radius in m (> 0; the fluid side).")

    @model_validator(mode="after")
    def _axis(self) -> "_PipeGeometry":
        axis, why = _pipe_axis(self.start, self.end)
        if axis is None:
            raise CaseConfigError([("end", why)])
        return self

    def bounds(self) -> tuple[list[float], list[float]]:
        """Bounding box (lower, upper corner) in m of the inner cylinder (the pipe's frame and the geometry of its
        particles: floodsph/case/shapes/cylinder.py)."""
        axis, why = _pipe_axis(self.start, self.end)
        if axis is None:
            raise CaseConfigError([("end", why)])
        lo = [s if k == axis else s - self.radius for k, s in enumerate(self.start)]
        hi = [e if k == axis else s + self.radius for k, (s, e) in enumerate(zip(self.start, self.end))]
        return lo, hi


class FluidPipe(_Fluid, _PipeGeometry):
    """[[fluid]] shape = "pipe": water filling a circular pipe (3D) along x, y or z from start to end, e.g.
    a full sewer; filled on its own lattice, symmetric about the axis, as a cylinder block."""

    shape: Literal["pipe"] = Field(description='"pipe".')


class PlateOpening(_Model):
    """An opening of a plate (3D): a circle (center, radius: a manhole) or a rectangle (min, max: a gully,
    a slot)."""

    center: Vec2 | None = Field(None, description="Circle: centre [x, y] in m (with radius).")
    radius: float | None = Field(None, gt=0, description="Circle: radius in m (> 0).")
    min: Vec2 | None = Field(None, description="Rectangle: lower corner [x, y] in m (with max).")
    max: Vec2 | None = Field(None, description="Rectangle: upper corner [x, y] in m (> min).")
    boundary: str | None = Field(None, description="Instead of a circle or rectangle: the name of an upward-facing "
                                 "3D [[open_boundary]] whose disk or rectangle this opening is (its centre may be "
                                 "placed at a SWMM node's coordinates); resolved when the case is loaded.")

    @model_validator(mode="after")
    def _form(self) -> "PlateOpening":
        if self.boundary is not None:
            if any(v is not None for v in (self.center, self.radius, self.min, self.max)):
                raise CaseConfigError([("boundary", "an opening is a boundary's, or a circle or rectangle of its "
                                        "own, not both")])
            return self
        circle = self.center is not None or self.radius is not None
        rectangle = self.min is not None or self.max is not None
        if circle == rectangle:
            raise CaseConfigError([("", "an opening is a circle {center = [x, y], radius = r} or a rectangle "
                                    "{min = [x, y], max = [x, y]}" + (", not both" if circle else ""))])
        if circle and (self.center is None or self.radius is None):
            raise CaseConfigError([("radius" if self.radius is None else "center", "a circle needs center and radius")])
        if rectangle:
            if self.min is None or self.max is None:
                raise CaseConfigError([("max" if self.max is None else "min", "a rectangle needs min and max")])
            _check_max_gt_min(self.min, self.max)
        return self


class Opening(_Model):
    """An opening of a box wall: a segment on one side of the box (2D)."""

    start: Vec = Field(description="First end point in m, on a side of the box (within 1e-9 m).")
    end: Vec = Field(description="Second end point in m, on the same side.")

    @model_validator(mode="after")
    def _length(self) -> "Opening":
        if len(self.start) != len(self.end):
            raise CaseConfigError([("end", f"has {len(self.end)} components but start has {len(self.start)}")])
        if self.start == self.end:
            raise CaseConfigError([("end", "equals start (zero-length opening)")])
        return self


#: tolerance [m] of "an opening lies on a side of the box"
OPENING_TOL = 1e-9


def box_side_of(w: "WallBox", o: Opening) -> tuple[int, int] | None:
    """The side (axis, 0 = min face / 1 = max face) of box wall ``w`` that opening ``o`` lies on, or None.

    2D only: both end points on the face line (within OPENING_TOL) and within the face's extent;
    the top face counts only for a closed box.
    """
    if len(w.min) != 2 or len(o.start) != 2:
        return None
    for axis in range(2):
        other = 1 - axis
        for face, level in ((0, w.min[axis]), (1, w.max[axis])):
            if axis == 1 and face == 1 and w.open_top:
                continue
            if all(abs(p[axis] - level) <= OPENING_TOL for p in (o.start, o.end)) and all(
                    w.min[other] - OPENING_TOL <= p[other] <= w.max[other] + OPENING_TOL for p in (o.start, o.end)):
                return axis, face
    return None


class _Wall(_Model):
    name: str | None = Field(
        None, pattern=GAUGE_NAME_PATTERN, description="Unique name of the wall (letters, digits, _ . + -; default "
        "none): how a [[force]] entry names the walls whose load it records.")
    layers: int | None = Field(
        None, ge=1, description="Number of particle layers behind the wall surface (default ceil(2h/dx), "
        "enough to cover the kernel support 2h; layers·dx must be >= 2h).",
    )


class WallBox(_Wall):
    """[[wall]] shape = "box": a rectangular tank whose interior [min, max] is fluid space."""

    shape: Literal["box"] = Field(description='"box".')
    min: Vec = Field(description="Lower corner of the tank interior in m.")
    max: Vec = Field(description="Upper corner of the tank interior in m.")
    open_top: bool = Field(True, description="No lid: walls on the bottom and sides only (default true).")
    floor: bool = Field(True, description="A bottom band (default true); false leaves the floor to a [[wall]] "
                        'shape = "plate" with openings (3D: a street with a manhole).')
    openings: list[Opening] = Field(
        default_factory=list,
        description="Segments on the box's bottom, sides or (closed) top where the wall band is left out, "
        "e.g. the slot of an [[open_boundary]] (default []); 2D only.",
    )

    @model_validator(mode="after")
    def _extent(self) -> "WallBox":
        _check_max_gt_min(self.min, self.max)
        if self.openings and len(self.min) != 2:
            raise CaseConfigError([("openings", "openings need a 2D box (3D is not supported yet)")])
        for k, o in enumerate(self.openings):
            if len(o.start) != len(self.min) or len(o.end) != len(self.min):
                raise CaseConfigError([(f"openings[{k}]", f"start and end must have {len(self.min)} components "
                                        "like min and max")])
            if box_side_of(self, o) is None:
                raise CaseConfigError([(f"openings[{k}]", f"{_fmt(o.start)}–{_fmt(o.end)} does not lie on a side "
                                        f"of the box {_fmt(self.min)}–{_fmt(self.max)}"
                                        + (" (the open top has no wall to open)" if self.open_top and all(
                                            abs(q[-1] - self.max[-1]) <= OPENING_TOL for q in (o.start, o.end))
                                           else ""))])
        return self


class WallSegment(_Wall):
    """[[wall]] shape = "segment": a straight wall; its particles lie behind the segment line (2D)."""

    shape: Literal["segment"] = Field(description='"segment".')
    start: Vec = Field(description="First end point in m.")
    end: Vec = Field(description="Second end point in m.")
    normal: Vec = Field(description="Direction from the wall into the fluid, perpendicular to end − start; "
                        "normalised on load.")

    @model_validator(mode="after")
    def _geometry(self) -> "WallSegment":
        if len(self.end) != len(self.start) or len(self.normal) != len(self.start):
            raise CaseConfigError([("", "start, end and normal must have the same number of components")])
        t = [b - a for a, b in zip(self.start, self.end)]
        lt, ln = math.hypot(*t), math.hypot(*self.normal)
        if lt == 0:
            raise CaseConfigError([("end", "equals start (zero-length segment)")])
        if ln == 0:
            raise CaseConfigError([("normal", "is the zero vector")])
        if abs(sum(a * b for a, b in zip(t, self.normal))) > 1e-6 * lt * ln:
            raise CaseConfigError([("normal", f"{_fmt(self.normal)} is not perpendicular to end - start = {_fmt(t)}")])
        self.normal = [c / ln for c in self.normal]
        return self


class WallBlock(_Wall):
    """[[wall]] shape = "block": a solid box obstacle (2D or 3D), fluid outside it: a building, a kerb,
    SPHERIC Test 2's box. Its particles fill the outer ``layers`` of the block."""

    shape: Literal["block"] = Field(description='"block".')
    min: Vec = Field(description="Lower corner of the block in m.")
    max: Vec = Field(description="Upper corner in m (> min); the faces are the wall surface.")

    @model_validator(mode="after")
    def _extent(self) -> "WallBlock":
        _check_max_gt_min(self.min, self.max)
        return self


class WallPlate(_Wall):
    """[[wall]] shape = "plate": a horizontal plate (3D) whose top surface is at z, its layers below: a
    street bed or a tank floor, with circular or rectangular openings (a manhole, a gully)."""

    shape: Literal["plate"] = Field(description='"plate".')
    min: Vec2 = Field(description="Lower corner [x, y] of the plate in m.")
    max: Vec2 = Field(description="Upper corner [x, y] in m (> min).")
    z: float = Field(description="Height of the top surface in m (the fluid side).")
    openings: list[PlateOpening] = Field(
        default_factory=list, description="Where the plate is left out: circles {center = [x, y], radius = r} "
        "or rectangles {min = [x, y], max = [x, y]} [m] (default []).")

    @model_validator(mode="after")
    def _extent(self) -> "WallPlate":
        _check_max_gt_min(self.min, self.max)
        for k, o in enumerate(self.openings):  # an opening is a hole in this plate, so it lies within it
            if o.boundary is not None:  # placed with its boundary (resolve_boundary_openings)
                continue
            lo, hi = ((o.min, o.max) if o.radius is None else
                      ([c - o.radius for c in o.center], [c + o.radius for c in o.center]))
            if any(a < b - OPENING_TOL for a, b in zip(lo, self.min)) or any(
                    a > b + OPENING_TOL for a, b in zip(hi, self.max)):
                raise CaseConfigError([(f"openings[{k}]", f"reaches outside the plate [{self.min[0]:g}, "
                                        f"{self.min[1]:g}]–[{self.max[0]:g}, {self.max[1]:g}] m")])
        return self


class WallCylinder(_Wall):
    """[[wall]] shape = "cylinder": a vertical cylindrical shell (3D), fluid inside, its layers outside the
    radius: a manhole shaft, a round tank (a pipe along any axis: shape = "pipe")."""

    shape: Literal["cylinder"] = Field(description='"cylinder".')
    center: Vec2 = Field(description="Axis position [x, y] in m.")
    radius: float = Field(gt=0, description="Inner radius in m (> 0; the fluid side).")
    z_min: float = Field(description="Bottom of the shell in m.")
    z_max: float = Field(description="Top of the shell in m (> z_min).")
    bottom: bool = Field(False, description="Close the bottom with a disk of layers below z_min (default false: "
                         "open, e.g. a shaft over an [[open_boundary]] or meeting a pipe).")

    @model_validator(mode="after")
    def _extent(self) -> "WallCylinder":
        if not self.z_max > self.z_min:
            raise CaseConfigError([("z_max", f"{self.z_max:g} must be greater than z_min = {self.z_min:g}")])
        return self


class WallPipe(_Wall, _PipeGeometry):
    """[[wall]] shape = "pipe": a circular pipe's shell (3D) along x, y or z from start to end, fluid
    inside, its layers outside the radius, both ends open (an [[open_boundary]] disk there, or another
    shell). Where it meets another cylindrical shell (a pipe entering a manhole shaft) each leaves
    out its particles inside the other's interior, so the water passes."""

    shape: Literal["pipe"] = Field(description='"pipe".')


class WallMesh(_Wall, _MeshGeometry):
    """[[wall]] shape = "mesh": the solid inside a closed triangle mesh (3D), fluid outside it: a building or a
    pier from a model. Its particles are the global lattice points within ``layers``·dx inside its surface."""

    shape: Literal["mesh"] = Field(description='"mesh".')


class WallFootprints(_Wall):
    """[[wall]] shape = "footprints": buildings (3D) from a file of footprint polygons (GeoJSON; Shapefile or
    GeoPackage with pyogrio), each extruded from below the terrain to a flat roof, its outer layers filled,
    fluid outside; holes (courtyards) are kept. Coordinates: the site CRS with a [site] (a file in another CRS
    is reprojected), the case frame without (floodsph/case/shapes/footprints.py)."""

    shape: Literal["footprints"] = Field(description='"footprints".')
    file: str = Field(min_length=1, description="The footprint file (relative to the case file): GeoJSON "
                      "(.geojson, .json), or a Shapefile / GeoPackage where pyogrio is installed. Polygons and "
                      "MultiPolygons; a GeoJSON without a crs member is taken in the site CRS ([site]), or in "
                      "the case frame without [site].")
    height: float | None = Field(None, gt=0, description="Height of every building above the ground in m "
                                 "(> 0; give this or height_property).")
    height_property: str | None = Field(None, min_length=1, description="The feature property holding each "
                                        "building's height above the ground in m (> 0; give this or height).")
    name_property: str | None = Field(None, min_length=1, description="The feature property naming each "
                                      "building (unique values; letters, digits, _ . + -): each is then its own "
                                      'part "<wall name>/<value>", whose load a [[force]] with walls = '
                                      '["<wall name>/*"] records (needs the wall\'s name; default none).')
    base: float | None = Field(None, description="Bottom of the buildings in m (case frame; required without a "
                               "terrain wall, then roof = base + height; with a terrain the buildings stand "
                               "on it and reach layers·dx into it, so leave base out).")

    @model_validator(mode="after")
    def _height(self) -> "WallFootprints":
        if (self.height is None) == (self.height_property is None):
            raise CaseConfigError([("height", "give either height (m, every building) or height_property (the "
                                    "feature property holding each building's height), not "
                                    + ("both" if self.height is not None else "neither"))])
        if self.name_property is not None and self.name is None:
            raise CaseConfigError([("name_property", "names the buildings \"<wall name>/<value>\": give the wall "
                                    "a name")])
        return self


class WallTerrain(_Wall):
    """[[wall]] shape = "terrain": a ground surface (3D) from a DEM: the bilinear interpolation of its cell-centre
    elevations, its particles in columns of the case lattice below it, step faces (kerbs) filled
    (case/shapes/terrain.py). Elevations in m; with a [site] the case z is elevation − origin Z and x, y are
    E, N − origin E, N, a raster in another CRS is reprojected to the site's, one without a CRS is taken to be
    in it; without a [site] the raster's coordinates are the case frame's."""

    shape: Literal["terrain"] = Field(description='"terrain".')
    file: str = Field(min_length=1, description="The DEM: a GeoTIFF, an ESRI ASCII grid (.asc) or any raster "
                      "rasterio reads (required; relative to the case file). No nodata cell where the surface "
                      "needs one.")
    window: list[float] | None = Field(
        None, min_length=4, max_length=4, description="The part of the raster to use, [x_min, y_min, x_max, y_max] "
        "in m in the site CRS (E, N; the case frame without a [site]); default the whole raster. The terrain "
        "covers the lattice cells wholly inside it (and inside the raster's cell-centre hull); its particles "
        "must lie in the domain.")

    openings: list[PlateOpening] = Field(
        default_factory=list, description="Where the terrain is left out: circles {center = [x, y], radius = r}, "
        "rectangles {min = [x, y], max = [x, y]} [m, case frame], or {boundary = \"<open boundary name>\"}: the hole "
        "of that upward-facing [[open_boundary]]'s disk or rectangle, wherever it is placed (a manhole; default []).")

    @model_validator(mode="after")
    def _window(self) -> "WallTerrain":
        w = self.window
        if w is not None and not (w[2] > w[0] and w[3] > w[1]):
            raise CaseConfigError([("window", f"{_fmt(w)} must have x_max > x_min and y_max > y_min")])
        return self


class WallProfile(_Wall):
    """[[wall]] shape = "profile": a bed along x (2D), piecewise linear through its points, from a CSV of
    (x, z) points or sampled along a transect across a DEM; its particles in columns of the case lattice
    below it, steps filled (case/shapes/profile.py)."""

    shape: Literal["profile"] = Field(description='"profile".')
    file: str | None = Field(None, description="A CSV of the bed's (x, z) points in m, case frame, "
                             "comma-separated, x increasing, one header line allowed (relative to the case file). "
                             "Give either file or transect and raster.")
    transect: list[Vec2] | None = Field(
        None, min_length=2, description="A polyline [[E, N], ...] in m in the site CRS (the case frame without a "
        "[site]) across ``raster``: the bed is the DEM's bilinear elevation along it (− origin Z with a [site]), "
        "x the distance along it from its first point.")
    raster: str | None = Field(None, description="The DEM the transect crosses (a GeoTIFF, an ESRI ASCII grid; "
                               "relative to the case file; reprojected to the site CRS as a terrain's).")

    @model_validator(mode="after")
    def _source(self) -> "WallProfile":
        if (self.file is None) == (self.transect is None):
            raise CaseConfigError([("file", "give either file (a CSV of (x, z)) or transect and raster")])
        if (self.transect is None) != (self.raster is None):
            raise CaseConfigError([("raster" if self.raster is None else "transect",
                                    "transect and raster go together (the bed sampled along the transect)")])
        return self


WALL_CONDITIONS = ("dbc", "mdbc")
WALL_SLIP_MODES = ("zero", "no_slip", "free_slip")
WALL_FALLBACKS = ("hydrostatic", "shepard")


class Walls(_Model):
    """[walls]: the boundary condition of every [[wall]] particle (METHOD.md, "Solid walls")."""

    condition: Literal[WALL_CONDITIONS] = Field(  # type: ignore[valid-type]
        "mdbc", description='"mdbc": modified DBC (English et al. 2022; the default in 2D and 3D), each wall '
        "particle's density from the first-order corrected interpolation at its ghost node mirrored into the "
        "fluid, no gap "
        'between fluid and wall; "dbc": dynamic boundary condition, wall density by the continuity equation, '
        "floored at ρ0 (the study's configuration).",
    )
    slip: Literal[WALL_SLIP_MODES] = Field(  # type: ignore[valid-type]
        "zero", description='Velocity of the wall particles under mdbc: "zero" (v = 0 as DBC; default, as '
        'DualSPHysics\' SlipMode "DBC vel=0"), "no_slip" (v = −v_ghost: zero velocity at the wall surface) or '
        '"free_slip" (v = the mirror image of v_ghost: tangential kept, normal reversed); "zero" with dbc.',
    )
    fallback: Literal[WALL_FALLBACKS] = Field(  # type: ignore[valid-type]
        "shepard", description="(Default \"shepard\" in 2D, \"hydrostatic\" in 3D.) Density of an mdbc wall particle whose ghost node has too few fluid neighbours "
        "or an ill-conditioned first-order system (the free-surface band): \"shepard\", the kernel mean of the "
        "fluid's density about the ghost node; \"hydrostatic\", the mean of the fluid's pressure each carried "
        "to the wall particle by the hydrostatic gradient ρ g (Adami, Hu & Adams 2012), so that a wall particle "
        "beside or above the free surface does not take the pressure of the water below it.",
    )

    @model_validator(mode="after")
    def _slip_needs_mdbc(self) -> "Walls":
        if self.condition == "dbc" and self.slip != "zero":
            raise CaseConfigError([("slip", f'"{self.slip}" needs condition = "mdbc" (DBC walls are at rest)')])
        return self


class SurfaceGauge(_Model):
    """[[gauge]] kind = "surface": free-surface height over time along a vertical line."""

    kind: Literal["surface"] = Field(description='"surface".')
    name: str = Field(pattern=GAUGE_NAME_PATTERN, description="Unique gauge name (letters, digits, _ . + -; "
                      "it names the gauge's CSV file).")
    x: float = Field(description="Horizontal position x of the vertical line in m (inside the domain).")
    y: float | None = Field(None, description="Its y in m, 3D only (required there; inside the domain).")

    def horizontal(self) -> list[float]:
        """The line's horizontal coordinates [m]: [x] in 2D, [x, y] in 3D."""
        return [self.x] if self.y is None else [self.x, self.y]


class PointGauge(_Model):
    """[[gauge]] kind = "point": quantities interpolated at a fixed point over time."""

    kind: Literal["point"] = Field(description='"point".')
    name: str = Field(pattern=GAUGE_NAME_PATTERN, description="Unique gauge name (letters, digits, _ . + -; "
                      "it names the gauge's CSV file).")
    position: Vec = Field(description="Position [x, z] in m (inside the domain).")
    quantities: list[Literal[POINT_QUANTITIES]] = Field(  # type: ignore[valid-type]
        default_factory=lambda: ["pressure"], min_length=1,
        description='Subset of "pressure" [Pa], "velocity" [m/s], "density" [kg/m³] (default ["pressure"]).',
    )

    @field_validator("quantities")
    @classmethod
    def _unique(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError("lists a quantity twice")
        return v


class PressureSensor(_Model):
    """[[gauge]] kind = "pressure_sensor": a pressure transducer on a wall, the mean fluid pressure over its
    sensing face (METHOD.md, "Pressure sensors")."""

    kind: Literal["pressure_sensor"] = Field(description='"pressure_sensor".')
    name: str = Field(pattern=GAUGE_NAME_PATTERN, description="Unique gauge name (letters, digits, _ . + -; "
                      "it names the gauge's CSV file).")
    position: Vec = Field(description="Centre of the sensing face on the wall surface in m (inside the domain).")
    normal: Vec = Field(description="Direction from the wall into the fluid, perpendicular to the face; "
                        "normalised on load.")
    diameter: float | None = Field(None, gt=0, description="Diameter of the sensing face in m (default 2·dx; "
                                   "in 2D the face's length in the plane).")
    sample_rate: float | None = Field(None, gt=0, description="Samples per second in Hz, the transducer's "
                                      "acquisition rate (default: with the other gauges, time.gauge_interval "
                                      "or the output times); sampled at the end of the first step at or after "
                                      "each 1/sample_rate, never shortening a step.")

    @model_validator(mode="after")
    def _unit_normal(self) -> "PressureSensor":
        if len(self.normal) != len(self.position):
            raise CaseConfigError([("normal", f"has {len(self.normal)} components but position has "
                                    f"{len(self.position)}")])
        ln = math.hypot(*self.normal)
        if ln == 0:
            raise CaseConfigError([("normal", "is the zero vector")])
        self.normal = [c / ln for c in self.normal]
        return self


#: a [[force]] walls item "<wall name>/*": one load per named part (building) of that wall
EACH_PART = "/*"


class Force(_Model):
    """[[force]]: the force and moment of the fluid on named [[wall]]s (docs/loads.md), sampled with the
    gauges, written to forces/<name>.csv; or, with walls = ["<wall name>/*"], on each building of a footprint
    wall, written to forces/<wall name>/<building>.csv."""

    name: str = Field(pattern=GAUGE_NAME_PATTERN, description="Unique name (letters, digits, _ . + -; it names "
                      "the CSV file forces/<name>.csv, unless the entry lists \"<wall>/*\" walls).")
    walls: list[str] = Field(min_length=1, description="Names of the [[wall]] entries whose particles' load is "
                             "summed (at least one); or \"<wall name>/*\" items: one load per named building of "
                             "that footprint wall (its name_property), each in forces/<wall name>/<value>.csv and "
                             "none under the entry's own name (an entry lists whole walls or \"/*\" items, not "
                             "both).")

    moment_point: Vec | None = Field(None, description="Point the moment is taken about, in m (default the "
                                     "origin).")

    @field_validator("walls")
    @classmethod
    def _unique_walls(cls, v: list[str]) -> list[str]:
        if len(set(v)) != len(v):
            raise ValueError("lists a wall twice")
        return v

    def per_part_walls(self) -> list[str]:
        """The wall names of the entry's "<wall name>/*" items: one load per part of each (none: one load
        on all its walls)."""
        return [w[: -len(EACH_PART)] for w in self.walls if w.endswith(EACH_PART)]


class VelocityImposed(_Model):
    """Open-boundary velocity ``mode = "imposed"``: a constant ``value`` or a time series ``table``."""

    mode: Literal["imposed"] = Field(description='"imposed".')
    value: Vec | None = Field(None, description="Constant velocity [vx, vz] in m/s (give value or table).")
    table: list[list[float]] | None = Field(
        None, min_length=1, description="Time series [[t, vx, vz], ...]: t in s (strictly increasing), v in m/s; "
        "linear in between, held constant outside (give value or table).",
    )

    @model_validator(mode="after")
    def _one_of(self) -> "VelocityImposed":
        if (self.value is None) == (self.table is None):
            which = "both" if self.value is not None else "neither"
            raise CaseConfigError([("", f'mode "imposed" needs exactly one of value (constant) and table '
                                    f"(time series); {which} given")])
        if self.table is not None:
            width = len(self.table[0])
            for i, row in enumerate(self.table):
                if len(row) not in (3, 4) or len(row) != width:
                    raise CaseConfigError([(f"table[{i}]", f"expected a row [t, vx, vz] (time in s, velocity in "
                                            f"m/s: 1 + one component per axis), got {len(row)} values")])
                if i and not row[0] > self.table[i - 1][0]:
                    raise CaseConfigError([(f"table[{i}]", f"t = {row[0]:g} s is not after the previous row's "
                                            f"t = {self.table[i - 1][0]:g} s (times must increase strictly)")])
        return self

    def rows(self) -> list[list[float]]:
        """The velocity as table rows [t, vx, vz] (a constant value is one row at t = 0)."""
        return [list(r) for r in self.table] if self.table is not None else [[0.0, *self.value]]


class VelocityFlowRate(_Model):
    """Open-boundary velocity ``mode = "flow_rate"``: a uniform velocity carrying a given discharge."""

    mode: Literal["flow_rate"] = Field(description='"flow_rate".')
    q: float = Field(gt=0, description="Discharge through the opening (> 0): in 2D m²/s per metre of out-of-plane "
                     "width, speed = q / (length · |direction·normal|); in 3D m³/s, speed = q / (the buffer "
                     "lattice's area · |direction·normal|), the area the particles carry.")
    direction: Vec = Field(description="Direction of the velocity (required: a flow rate needs a velocity "
                           "direction; normalised on load, not parallel to the boundary).",
                           json_schema_extra={"missing": 'required for mode "flow_rate": a flow rate needs a '
                                              "velocity direction, e.g. the zone's normal"})

    @model_validator(mode="after")
    def _direction(self) -> "VelocityFlowRate":
        ln = math.hypot(*self.direction)  # no overflow to inf for a huge component
        if ln == 0:
            raise CaseConfigError([("direction", "is the zero vector: a flow rate needs a velocity direction")])
        self.direction = [c / ln for c in self.direction]
        return self


class VelocityExtrapolated(_Model):
    """Open-boundary velocity ``mode = "extrapolated"``: from the fluid at the mirrored ghost node."""

    mode: Literal["extrapolated"] = Field(description='"extrapolated".')
    pressure_feedback: bool | None = Field(
        None, description="Outlets with an imposed density/pressure: correct the extrapolated velocity by the "
        "zone's mean excess of the fluid pressure over the imposed one at the ghost nodes, "
        "δu = ΔP/(ρ0 √(g H_max)), c0 without gravity (default true there; false: the pure extrapolation of the study). "
        "Not allowed on inlets or with an extrapolated density.",
    )


class DensityImposed(_Model):
    """Open-boundary density ``mode = "imposed"``: a constant density."""

    mode: Literal["imposed"] = Field(description='"imposed".')
    value: float | None = Field(None, gt=0, description="Density in kg/m³ (> 0; default physics.rho0, "
                                "filled in on load).")


class DensityHydrostatic(_Model):
    """Open-boundary density ``mode = "hydrostatic"``: ρ0(1 + ρ0 g (z_s − z)/B)^(1/γ) below a water level."""

    mode: Literal["hydrostatic"] = Field(description='"hydrostatic".')
    water_level: float = Field(description="Water level z_s in m (required); ρ0 above it.")


class DensityPressure(_Model):
    """Open-boundary density ``mode = "pressure"``: a constant pressure, converted by the inverse Tait EOS."""

    mode: Literal["pressure"] = Field(description='"pressure".')
    value: float = Field(description="Pressure in Pa (required); density ρ0(1 + P/B)^(1/γ) with the run's "
                         "B = c0² ρ0/γ (P > −B).")


class DensityExtrapolated(_Model):
    """Open-boundary density ``mode = "extrapolated"``: from the fluid at the mirrored ghost node."""

    mode: Literal["extrapolated"] = Field(description='"extrapolated".')


VelocityBC = Annotated[Union[VelocityImposed, VelocityFlowRate, VelocityExtrapolated], Field(discriminator="mode")]
DensityBC = Annotated[Union[DensityImposed, DensityHydrostatic, DensityPressure, DensityExtrapolated],
                      Field(discriminator="mode")]


class OpenBoundary(_Model):
    """[[open_boundary]]: an inlet, outlet or manhole (after Tafuni et al. 2018): a segment (2D) or a planar
    disk or rectangle (3D) with a buffer of particle layers behind it, on the side opposite to ``normal``.

    Buffer particles carry the imposed or extrapolated velocity and density; inlet particles
    become fluid (with the inlet's tracer) when they cross the segment, fluid entering an outlet
    buffer leaves the run. A manhole is a two-way opening: its imposed velocity along ``normal``
    is signed (> 0 water comes in as at an inlet, < 0 fluid entering the buffer leaves the run,
    0 closed) and a [[coupling.manhole]] sets it at run time from the sewer network.
    """

    name: str = Field(pattern=GAUGE_NAME_PATTERN, description="Unique zone name (letters, digits, _ . + -).")
    kind: Literal["inlet", "outlet", "manhole"] = Field(
        description='"inlet", "outlet" or "manhole" (two-way: the sign of the imposed velocity along the '
        'normal chooses the direction; set by [[coupling.manhole]] when coupled).')
    start: Vec | None = Field(None, description="2D: first end point of the boundary segment in m (required in 2D).")
    end: Vec | None = Field(None, description="2D: second end point in m (≠ start).")
    center: Vec | None = Field(None, description="3D: centre [x, y, z] of the planar opening in m (with radius or "
                               "half_sizes; required in 3D unless it is a [[coupling.manhole]]'s opening, which "
                               "without it is placed at its SWMM node's [COORDINATES], site CRS, on the ground of "
                               "the terrain walls).")
    radius: float | None = Field(None, gt=0, description="3D: a disk of this radius in m (> 0).")
    half_sizes: Annotated[list[float], Field(min_length=2, max_length=2)] | None = Field(
        None, description="3D: a rectangle of these half-sizes [a, b] in m (> 0) along its two in-plane axes: "
        "the first is x projected onto the plane (y where the normal is along x), the second normal × first.")
    normal: Vec = Field(description="Unit normal into the fluid, perpendicular to end − start in 2D (within 1e-6 "
                        "relative); normalised on load.")
    layers: int | None = Field(
        None, ge=1, description="Buffer layers behind the segment (default ceil(2h/dx); layers·dx must be >= the "
        "kernel support 2h).",
    )
    tracer: int | None = Field(
        None, ge=1, le=32767, description="Tag (1–32767) of the particles entering through an inlet (default "
        "1 + the zone's index among the inlets and manholes); outlets tag nothing (0).",
    )
    velocity: VelocityBC | None = Field(
        None, description='Velocity condition, a table with mode "imposed" (value [m/s] or table [[t s, vx, vz]]), '
        '"flow_rate" (q [m²/s], direction) or "extrapolated" (required for an inlet; outlet default '
        '{mode = "extrapolated"}).',
    )
    density: DensityBC | None = Field(
        None, description='Density condition, a table with mode "imposed" (value [kg/m³], default ρ0), '
        '"hydrostatic" (water_level [m]), "pressure" (value [Pa]) or "extrapolated" (required for an outlet; '
        'inlet default {mode = "extrapolated"}).',
    )

    @model_validator(mode="after")
    def _geometry(self) -> "OpenBoundary":
        problems = []
        ln = math.hypot(*self.normal)
        if self.center is not None:  # 3D: a planar disk or rectangle
            if self.start is not None or self.end is not None:
                raise CaseConfigError([("center", "give a segment (start, end: 2D) or a planar opening (center with "
                                        "radius or half_sizes: 3D), not both")])
            if len(self.center) != 3 or len(self.normal) != 3:
                raise CaseConfigError([("center", "center and normal of a planar opening need 3 components [x, y, z]")])
            if (self.radius is None) == (self.half_sizes is None):
                raise CaseConfigError([("radius", "a planar opening needs exactly one of radius (a disk) and "
                                        "half_sizes (a rectangle)")])
            if self.half_sizes is not None and not all(c > 0 for c in self.half_sizes):
                problems.append(("half_sizes", f"{_fmt(self.half_sizes)}: both must be > 0"))
            if ln == 0:
                problems.append(("normal", "is the zero vector"))
        else:
            if self.start is None or self.end is None:
                raise CaseConfigError([("start", "required: a segment start and end (2D), or a planar opening's "
                                        "center with radius or half_sizes (3D; without center, a coupled manhole's "
                                        "opening is placed at its SWMM node's [COORDINATES] on the terrain)")])
            if self.radius is not None or self.half_sizes is not None:
                raise CaseConfigError([("radius", "radius and half_sizes belong to a planar opening (center, 3D)")])
            if len(self.end) != len(self.start) or len(self.normal) != len(self.start):
                raise CaseConfigError([("", "start, end and normal must have the same number of components")])
            t = [b - a for a, b in zip(self.start, self.end)]
            lt = math.hypot(*t)
            if lt == 0:
                problems.append(("end", "equals start (zero-length segment)"))
            if ln == 0:
                problems.append(("normal", "is the zero vector"))
            elif lt and abs(sum(a * b for a, b in zip(t, self.normal))) > 1e-6 * lt * ln:
                problems.append(("normal", f"{_fmt(self.normal)} is not perpendicular to end - start = {_fmt(t)}"))
        if self.kind == "inlet" and self.velocity is None:
            problems.append(("velocity", 'required for an inlet (e.g. {mode = "imposed", value = [0.0, 1.0]})'))
        if self.kind == "outlet" and self.density is None:
            problems.append(("density", 'required for an outlet (e.g. {mode = "pressure", value = 1500.0} or '
                             '{mode = "imposed"})'))
        fb = getattr(self.velocity, "pressure_feedback", None)
        if fb and (self.kind == "inlet" or self.density is None or isinstance(self.density, DensityExtrapolated)):
            problems.append(("velocity.pressure_feedback", "needs an outlet with an imposed density or pressure "
                             "(the feedback compares the fluid's pressure with the imposed one)"))
        if self.kind == "outlet" and self.tracer is not None:
            problems.append(("tracer", "outlets tag no particles: give a tracer to inlets only"))
        if self.kind == "manhole" and self.velocity is not None and not isinstance(self.velocity, VelocityImposed):
            problems.append(("velocity", f'a manhole takes mode "imposed" (a signed velocity, value or table), '
                             f'not "{self.velocity.mode}"'))
        if problems:
            raise CaseConfigError(problems)
        self.normal = [c / ln for c in self.normal]
        if self.velocity is None and self.kind == "manhole":  # closed until set (or coupled)
            self.velocity = VelocityImposed(mode="imposed", value=[0.0] * len(self.normal))
        if self.velocity is None:
            self.velocity = VelocityExtrapolated(mode="extrapolated")
        if self.density is None:
            self.density = DensityExtrapolated(mode="extrapolated")
        return self

    @property
    def length(self) -> float:
        """Segment length [m] (2D); a planar opening's extent along its first axis (3D)."""
        if self.center is not None:
            return 2.0 * (self.radius if self.radius is not None else self.half_sizes[0])
        return math.sqrt(sum((b - a) ** 2 for a, b in zip(self.start, self.end)))

    @property
    def measure(self) -> float:
        """What a flow rate is spread over: the segment's length [m] in 2D, the opening's area [m²] in 3D."""
        if self.center is None:
            return self.length
        if self.radius is not None:
            return math.pi * self.radius**2
        return 4.0 * self.half_sizes[0] * self.half_sizes[1]

    @property
    def midpoint(self) -> list[float]:
        """Segment midpoint, or the planar opening's centre [m]."""
        if self.center is not None:
            return list(self.center)
        return [(a + b) / 2 for a, b in zip(self.start, self.end)]

    def velocity_rows(self) -> list[list[float]] | None:
        """Imposed velocity as rows [t s, vx, vz m/s] (flow rate resolved), None if extrapolated."""
        v = self.velocity
        if isinstance(v, VelocityImposed):
            return v.rows()
        if isinstance(v, VelocityFlowRate):
            dn = abs(sum(a * b for a, b in zip(v.direction, self.normal)))
            speed = v.q / (self.measure * dn)
            return [[0.0, *(speed * c for c in v.direction)]]
        return None

    def max_imposed_speed(self) -> float:
        """Largest imposed speed [m/s] (0 if the velocity is extrapolated)."""
        rows = self.velocity_rows() or []
        return max((math.sqrt(sum(c * c for c in r[1:])) for r in rows), default=0.0)


class CouplingManhole(_Model):
    """[[coupling.manhole]]: one manhole joining a SWMM node to a ``kind = "manhole"`` [[open_boundary]]
    of the street (METHOD.md, "Sewer ↔ street exchange through a manhole")."""

    node: str = Field(min_length=1, description="SWMM node id (required): a junction, storage or outfall of the "
                      ".inp file.")
    opening: str = Field(min_length=1, description='Name of the [[open_boundary]] with kind = "manhole" that is the '
                         "manhole's opening in the street bed (required); its segment is where the water comes "
                         "out and goes back.")
    diameter: float | None = Field(None, gt=0, description="Manhole diameter in m (> 0): area π D²/4 and perimeter "
                                   "π D; or give area and perimeter.")
    area: float | None = Field(None, gt=0, description="Manhole cross-section A in m² (> 0; with perimeter, "
                               "instead of diameter).")
    perimeter: float | None = Field(None, gt=0, description="Perimeter w of the opening in m (> 0; the weir "
                                    "length; with area, instead of diameter).")
    crest: float | None = Field(None, description="Crest elevation Z in floodsph's frame in m (the street level at "
                                "the manhole; default: the height of the opening's segment). The node's rim "
                                "(SWMM invert + maximum depth) is taken to lie at Z: sewer head in floodsph's "
                                "frame = SWMM head − rim + Z.")
    rim: float | None = Field(None, description="Elevation in SWMM's datum that lies at the crest, in m (default: "
                              "the node's invert + maximum depth, its rim; give it for an outfall, whose SWMM depth "
                              "is its link's).")
    street_width: float | None = Field(None, gt=0, description="Out-of-plane width of the street in m (required in "
                                       "2D, > 0; not in 3D, where the opening is a disk or rectangle and Q is in "
                                       "m³/s): the 2D section is one metre of a street this wide, so a discharge Q "
                                       "[m³/s] is Q / street_width per metre of the section, spread uniformly over "
                                       "the opening.")
    orifice: float = Field(0.167, gt=0, description="Orifice coefficient C_o (default 0.167, Rubinato et al. "
                           "2017, Table 3).")
    free_weir: float = Field(0.54, gt=0, description="Free-weir coefficient C_w (default 0.54).")
    submerged_weir: float = Field(0.056, gt=0, description="Submerged-weir coefficient C_sw (default 0.056).")
    transition_head: float = Field(1e-3, gt=0, description="Head band ε in m over which the free weir blends "
                                   "into the submerged one (default 0.001).")

    @model_validator(mode="after")
    def _size(self) -> "CouplingManhole":
        if self.diameter is not None and (self.area is not None or self.perimeter is not None):
            raise CaseConfigError([("diameter", "give either diameter or area and perimeter, not both")])
        if self.diameter is None and (self.area is None or self.perimeter is None):
            missing = "area and perimeter" if self.area is None and self.perimeter is None else (
                "area" if self.area is None else "perimeter")
            raise CaseConfigError([("diameter", f"the manhole's size is missing: give diameter, or area and "
                                    f"perimeter ({missing} missing)")])
        return self

    @property
    def opening_area(self) -> float:
        """Manhole cross-section A [m²]."""
        return self.area if self.diameter is None else math.pi * self.diameter**2 / 4.0

    @property
    def opening_perimeter(self) -> float:
        """Perimeter w of the opening [m]."""
        return self.perimeter if self.diameter is None else math.pi * self.diameter


class Coupling(_Model):
    """[coupling]: two-way coupling of the street with an EPA SWMM drainage network (pyswmm), explicit,
    at SWMM's routing step."""

    swmm: str = Field(min_length=1, description="SWMM input file (.inp), relative to the case file (required). "
                      "Its routing step must be fixed (VARIABLE_STEP 0) and divide the output times; its end time "
                      "must reach spinup + t_end (two routing steps more let the books close exactly).")
    spinup: float = Field(0.0, ge=0, description="Seconds SWMM runs alone, without exchange, before the street's "
                          "t = 0 (default 0; a multiple of the routing step): the network's initial state.")
    relaxation: float = Field(0.8, gt=0, le=1, description="Relaxation r of the exchange, Q = r Q_law + (1 − r) "
                              "Q_previous (default 0.8, in (0, 1]); halved on a change of direction.")
    manhole: list[CouplingManhole] = Field(min_length=1, description="[[coupling.manhole]] entries (at least one).")


class Output(_Model):
    """[output]: what is written."""

    vtk: bool = Field(True, description="Write ParaView (VTK) particle files (default true).")
    hdf5: bool = Field(True, description="Write one HDF5 file per output time, frames/frame_NNNNN.h5 (default true).")
    surface_threshold: float = Field(
        0.5, gt=0, lt=1, description="Fluid fraction defining the free surface (default 0.5, in (0, 1)).")


FluidBlock = Annotated[Union[FluidBox, FluidPolygon, FluidCylinder, FluidPipe, FluidMesh, FluidLevel],
                       Field(discriminator="shape")]
Wall = Annotated[Union[WallBox, WallSegment, WallBlock, WallPlate, WallCylinder, WallPipe, WallMesh, WallFootprints,
                       WallTerrain, WallProfile], Field(discriminator="shape")]
#: the shapes that need a 3D domain
THREE_D_SHAPES = (FluidCylinder, FluidPipe, WallPlate, WallCylinder, WallPipe, FluidMesh, WallMesh, WallFootprints,
                  WallTerrain)
TWO_D_SHAPES = (WallProfile,)  #: the shapes that need a 2D domain (besides segment walls)
Gauge = Annotated[Union[SurfaceGauge, PointGauge, PressureSensor], Field(discriminator="kind")]


class CaseConfig(_Model):
    """A whole case file. Defaults that depend on the dimension (gravity, velocities) are resolved."""

    case: CaseInfo = Field(description="[case] section (required).")
    domain: Domain = Field(description="[domain] section (required).")
    particles: Particles = Field(description="[particles] section (required).")
    physics: Physics = Field(default_factory=Physics, description="[physics] section (defaults apply).")
    time: Time = Field(description="[time] section (required).")
    fluid: list[FluidBlock] = Field(default_factory=list, description="[[fluid]] blocks: the water at t = 0 (none: "
                                    "a dry case whose water comes in through an inlet or a manhole).")
    wall: list[Wall] = Field(default_factory=list, description="[[wall]] entries (default none).")
    walls: Walls = Field(default_factory=Walls, description="[walls] section: the wall boundary condition "
                         "(defaults apply).")
    open_boundary: list[OpenBoundary] = Field(
        default_factory=list, description="[[open_boundary]] inlets, outlets and manholes (default none; in 3D "
        "planar openings).")
    gauge: list[Gauge] = Field(default_factory=list, description="[[gauge]] entries (default none).")
    force: list[Force] = Field(default_factory=list, description="[[force]] entries: loads on named walls "
                               "(default none).")
    output: Output = Field(default_factory=Output, description="[output] section (defaults apply).")
    coupling: Coupling | None = Field(None, description="[coupling] section: a SWMM sewer network exchanging water "
                                      "with the street through manholes (default none; 2D only).")
    site: Site | None = Field(None, description="[site] section: the site's CRS and the real-world position of the "
                              "case frame (default none: outputs in the case frame, docs/sites.md).")
    maps: Maps | None = Field(None, description="[maps] section: flood maps of maximum depth, speed, hazard and "
                              "arrival time (default none: no maps; docs/run-folder.md).")

    @property
    def dim(self) -> int:
        """Spatial dimension, len(domain.min)."""
        return len(self.domain.min)

    @property
    def h(self) -> float:
        """Smoothing length h = coef_h·√dim·dx [m]."""
        return smoothing_length(self.particles.dx, self.dim, self.physics.coef_h)

    def wall_layers(self, j: int) -> int:
        """Resolved number of particle layers of wall ``j`` (default ceil(2h/dx))."""
        layers = self.wall[j].layers
        return layers if layers is not None else support_layers(self.h, self.particles.dx)

    def zone_layers(self, i: int) -> int:
        """Resolved number of buffer layers of open boundary ``i`` (default ceil(2h/dx))."""
        layers = self.open_boundary[i].layers
        return layers if layers is not None else support_layers(self.h, self.particles.dx)

    def zone_tracer(self, i: int) -> int:
        """Resolved tracer tag of open boundary ``i``: its own, else 1 + its index among the inlets and
        manholes; 0 for an outlet."""
        ob = self.open_boundary[i]
        if ob.kind == "outlet":
            return 0
        if ob.tracer is not None:
            return ob.tracer
        return 1 + sum(1 for o in self.open_boundary[:i] if o.kind != "outlet")

    def speed_max(self) -> float:
        """Largest expected speed [m/s] beyond √(g H) for the automatic c0: physics.speed_max, every
        imposed open-boundary speed and the largest initial fluid speed."""
        return max([self.physics.speed_max] + [o.max_imposed_speed() for o in self.open_boundary]
                   + [math.sqrt(sum(c * c for c in f.velocity or ())) for f in self.fluid])

    @model_validator(mode="after")
    def _cross_checks(self) -> "CaseConfig":
        d = self.dim
        if self.physics.gravity is None:
            self.physics.gravity = [0.0] * (d - 1) + [-G_DEFAULT]
        if self.physics.coef_h is None:
            self.physics.coef_h = COEF_H_DEFAULT_3D if d == 3 else 1.0
        for f in self.fluid:
            if f.velocity is None:
                f.velocity = [0.0] * d
        for o in self.open_boundary:
            if isinstance(o.density, DensityImposed) and o.density.value is None:
                o.density.value = self.physics.rho0
        if d != 2 and "fallback" not in self.walls.model_fields_set:
            # measured better in both dimensions (docs/three-d.md, "Wall condition in 3D"); 2D keeps the Shepard
            # fallback its validation report was made with until that is rerun
            self.walls.fallback = "hydrostatic"
        problems = [p for s in ("fluid", "wall") for j, e in enumerate(getattr(self, s)) if isinstance(e, _MeshGeometry)
                    for p in CaseConfigError(e.place_in(self.site)).prefixed((s, j))]  # a georeferenced mesh
        problems += resolve_boundary_openings(self)
        problems = problems or _problems(self) + map_problems(self)
        if problems:
            raise CaseConfigError(problems)
        return self


def resolve_boundary_openings(cfg: CaseConfig) -> list[tuple[str, str]]:
    """Give every wall opening {boundary = name} the disk (center, radius) or rectangle (min, max) of that
    [[open_boundary]] in the x–y plane, in place (``boundary`` then cleared: the resolved case says where the
    hole is); the problems as (field, message): an unknown name, an opening that is not a horizontal 3D disk
    or rectangle facing up."""
    zones = {o.name: o for o in cfg.open_boundary}
    out = []
    for j, w in enumerate(cfg.wall):
        for k, o in enumerate(getattr(w, "openings", None) or []):
            if getattr(o, "boundary", None) is None:
                continue
            where, z = f"wall[{j}].openings[{k}].boundary", zones.get(o.boundary)
            if z is None:
                out.append((where, f"{o.boundary!r} is not an [[open_boundary]] name (names: "
                            f"{', '.join(zones) or 'none'})"))
            elif z.center is None or len(z.normal) != 3 or abs(z.normal[2]) < 1.0 - 1e-9:
                out.append((where, f"open boundary {o.boundary!r} is not a 3D opening facing up or down (a disk or "
                            "rectangle with normal [0, 0, ±1]): its hole in a bed is not defined"))
            elif z.radius is not None:
                o.center, o.radius, o.boundary = [z.center[0], z.center[1]], z.radius, None
            else:
                a, b = z.half_sizes
                o.min, o.max = [z.center[0] - a, z.center[1] - b], [z.center[0] + a, z.center[1] + b]
                o.boundary = None
    return out


def _outside(lo: list[float], hi: list[float], dom: Domain, what: str = "") -> str | None:
    """Why the box [lo, hi] is not inside the domain, or None."""
    tol = 1e-9 * max(1.0, *(abs(c) for c in dom.max + dom.min))
    for i in range(len(lo)):
        if lo[i] < dom.min[i] - tol:
            return f"{what}min[{i}]={lo[i]:g} < domain.min[{i}]={dom.min[i]:g}"
        if hi[i] > dom.max[i] + tol:
            return f"{what}max[{i}]={hi[i]:g} > domain.max[{i}]={dom.max[i]:g}"
    return None


def thin_layers(layers: int, dx: float, h: float) -> str | None:
    """Why ``layers`` particle layers of spacing ``dx`` [m] do not cover the kernel support 2h [m], or None."""
    if layers >= support_layers(h, dx):
        return None
    return (f"{layers} × dx = {layers * dx:g} m is thinner than the kernel support 2h = {2 * h:g} m: "
            f"use at least {support_layers(h, dx)} layers")


def _problems(cfg: CaseConfig) -> list[tuple[str, str]]:
    """Checks that need more than one section: dimensions, domain containment, names."""
    from floodsph.case.shapes import fluid_shapes  # the fluid blocks' geometry

    d, dom, out = cfg.dim, cfg.domain, []
    domain_txt = f"{_fmt(dom.min)}–{_fmt(dom.max)}"

    def need(path: str, v: list, what: str = "components") -> bool:
        if len(v) != d:
            out.append((path, f"expected {d} {what} (one per axis of the {d}D domain), got {len(v)}"))
            return False
        return True

    if len(dom.min) == len(dom.max):
        spacing = max((b - a) / cfg.particles.dx for a, b in zip(dom.min, dom.max))
        if not spacing <= MAX_LATTICE_SPAN:  # also inf: dx is far below any run's reach
            return [("particles.dx", f"{cfg.particles.dx:g} m is absurdly small for the domain {domain_txt} "
                     f"({spacing:g} spacings along one axis, over {MAX_LATTICE_SPAN:g}); check the units (m)")]
    smoothing = consistency.check_coef_h(cfg)[0]
    if smoothing:  # h sets the default wall and buffer thickness: everything else would follow from it
        return smoothing
    need("physics.gravity", cfg.physics.gravity)
    g = math.sqrt(sum(c * c for c in cfg.physics.gravity))
    zone_problems = _open_boundary_problems(cfg)
    out += zone_problems
    shapes_start = len(out)
    for i, f in enumerate(cfg.fluid):
        p = f"fluid[{i}]"
        ok = need(f"{p}.velocity", f.velocity)
        if isinstance(f, FluidBox):
            ok = need(f"{p}.min", f.min) and ok
        elif isinstance(f, FluidLevel):
            if (d == 2) != (f.x_range is not None):
                out.append((f"{p}.x_range" if d == 2 else p, "a 2D level fluid's region is x_range = [x_min, x_max]"
                            if d == 2 else "a 3D level fluid's region is a polygon = [[x, y], ...] or min/max = "
                            "[x, y] (x_range is 2D)"))
                ok = False
        elif isinstance(f, THREE_D_SHAPES):
            if d != 3:
                out.append((p, f"{f.shape} blocks need a 3D domain"))
                ok = False
        elif d == 3 and f.y is None:
            out.append((f"{p}.y", "a polygon in a 3D domain is swept along y: give y = [y_min, y_max]"))
            ok = False
        elif d == 2 and f.y is not None:
            out.append((f"{p}.y", "a 2D polygon lies in the x–z plane: leave y out"))
            ok = False
        if ok and (why := _outside(*f.bounds(), dom)):
            out.append((p, f"lies outside the domain {domain_txt} ({why})"))
    for j, w in enumerate(cfg.wall):
        p = f"wall[{j}]"
        if isinstance(w, WallBlock):
            ok = need(f"{p}.min", w.min)
        elif isinstance(w, WallBox):
            ok = need(f"{p}.min", w.min)
            if not w.floor and d != 3:
                out.append((f"{p}.floor", "a box without its floor needs a 3D domain (in 2D use segment walls)"))
        elif isinstance(w, THREE_D_SHAPES):
            ok = d == 3
            if not ok:
                out.append((p, f"{w.shape} walls need a 3D domain"))
        elif isinstance(w, TWO_D_SHAPES):
            ok = d == 2
            if not ok:
                out.append((p, f"{w.shape} walls need a 2D domain"))
        elif d != 2:
            out.append((p, "segment walls need a 2D domain"))
            ok = False
        else:
            ok = need(f"{p}.start", w.start)
            if ok and (why := _shorter_than_spacing(w.start, w.end, cfg.particles.dx)):
                out.append((f"{p}.end", why))
                ok = False
        if w.layers is not None and (why := thin_layers(w.layers, cfg.particles.dx, cfg.h)):
            out.append((f"{p}.layers", why + " (a thinner wall lets particles near it miss neighbours and leak)"))
        elif ok and (why := _outside(*_shape_bounds(cfg, j, out), dom, "wall band ")):
            n = cfg.wall_layers(j)
            out.append((p, f"its {n} particle layers ({n * cfg.particles.dx:g} m thick) reach outside the domain "
                        f"{domain_txt} ({why}); the domain must include the wall layers"))
    if len(out) == shapes_start:  # the fluid blocks' rows (a level's bed) need sound fluid and wall entries
        fluid_problems = [(f"fluid[{i}]" + (f".{field}" if field else ""), m)
                          for i, shape in enumerate(fluid_shapes(cfg)) for field, m in shape.case_problems()]
        out += fluid_problems
        if (cfg.physics.c0 is None and not zone_problems and not fluid_problems
                and consistency.resolved_sound_speed(cfg) == 0):
            why = "no gravity" if g == 0 else "no water depth"
            out.append(("physics.c0", f"the automatic sound speed is 0 ({why}, speed_max = 0 and no imposed "
                        "inflow): set c0 or speed_max"))
    if not cfg.fluid and not any(o.kind != "outlet" for o in cfg.open_boundary):
        out.append(("fluid", "required: a case with no water at t = 0 needs an inlet or a manhole [[open_boundary]] "
                    "to bring some in"))
    out += _coupling_problems(cfg)
    out += _duplicate_names(cfg.gauge, "gauge")
    for k, gg in enumerate(cfg.gauge):
        p = f"gauge[{k}]"
        if isinstance(gg, SurfaceGauge):
            if d == 3 and gg.y is None:
                out.append((f"{p}.y", "required in a 3D domain: the line stands at (x, y)"))
            elif d == 2 and gg.y is not None:
                out.append((f"{p}.y", "a 2D gauge has x only (the line is vertical)"))
            else:
                for a, (axis, c) in enumerate(zip("xy", gg.horizontal())):
                    if not dom.min[a] <= c <= dom.max[a]:
                        out.append((f"{p}.{axis}", f"{c:g} is outside the domain [{dom.min[a]:g}, {dom.max[a]:g}]"))
        elif need(f"{p}.position", gg.position) and _outside(gg.position, gg.position, dom):
            out.append((f"{p}.position", f"{_fmt(gg.position)} is outside the domain {domain_txt}"))
    out += _force_problems(cfg)
    for k, f in enumerate(cfg.force):
        if f.moment_point is not None:
            need(f"force[{k}].moment_point", f.moment_point)
    if not out:  # the physics checks need a structurally sound case
        out += consistency.check(cfg)[0]
    return out


def _shape_bounds(cfg: CaseConfig, j: int, out: list) -> tuple[list[float], list[float]]:
    """Wall ``j``'s band bounds; a problem its shape finds in its data file (a shape reads it here first) goes
    into ``out`` under wall[j] and the bounds are then empty (nothing more to check)."""
    from floodsph.case.shapes import wall_shape  # the wall bands' geometry

    try:
        return wall_shape(cfg, j).band_bounds()
    except CaseConfigError as exc:
        out.extend((path, msg) if path.startswith(("wall[", "fluid[")) else (f"wall[{j}].{path}" if path else
                   f"wall[{j}]", msg) for path, msg in exc.problems)
        return [], []


def _force_problems(cfg: CaseConfig) -> list[tuple[str, str]]:
    """Checks of the wall names and of the [[force]] entries' walls against the [[wall]]s."""
    out = []
    first: dict[str, int] = {}
    for j, w in enumerate(cfg.wall):
        if w.name is not None and w.name in first:
            out.append((f"wall[{j}].name", f"duplicate name {w.name!r} (also wall[{first[w.name]}])"))
        elif w.name is not None:
            first[w.name] = j
    out += _duplicate_names(cfg.force, "force")
    names = [w.name for w in cfg.wall if w.name is not None]
    by_name = {w.name: w for w in cfg.wall if w.name is not None}
    per_part: dict[str, int] = {}  # a "<wall>/*" item → the first entry listing it (its CSVs are that entry's)
    for k, f in enumerate(cfg.force):
        whole = [w for w in f.walls if not w.endswith(EACH_PART)]
        for i, item in enumerate(f.walls):
            p, w = f"force[{k}].walls[{i}]", item.removesuffix(EACH_PART)
            if w not in names:
                out.append((p, f"{w!r} is not the name of a [[wall]] (named walls: "
                            f"{names or 'none: give the wall entries a name'})"))
            elif item == w:
                continue
            elif whole:
                out.append((p, f"{item!r} writes one CSV per building: list it in a [[force]] of its own, not "
                            f"with the whole walls {whole}"))
            elif getattr(by_name[w], "name_property", None) is None:  # only a footprint wall names parts
                out.append((p, f"wall {w!r} has no named parts: \"{item}\" needs a footprints wall with a "
                            "name_property (its buildings' names)"))
            elif item in per_part:
                out.append((p, f"{item!r} is also listed by force[{per_part[item]}] (each building has one CSV)"))
            else:
                per_part[item] = k
    return out


def _coupling_problems(cfg: CaseConfig) -> list[tuple[str, str]]:
    """Checks of [coupling] against the rest of the case (the SWMM file itself is checked when the run
    opens it: floodsph.coupling.coupler.check_network)."""
    c = cfg.coupling
    if c is None:
        return []
    out = []
    zones = {o.name: o for o in cfg.open_boundary}
    used: dict[str, int] = {}
    nodes: dict[str, int] = {}
    for k, m in enumerate(c.manhole):
        p = f"coupling.manhole[{k}]"
        o = zones.get(m.opening)
        if o is None:
            manholes = [z.name for z in cfg.open_boundary if z.kind == "manhole"]
            out.append((f"{p}.opening", f"{m.opening!r} is not an [[open_boundary]] name (manhole openings: "
                        f"{manholes or 'none'})"))
        elif o.kind != "manhole":
            out.append((f"{p}.opening", f'open boundary {m.opening!r} is an {o.kind}: a coupled opening needs '
                        'kind = "manhole"'))
        elif m.opening in used:
            out.append((f"{p}.opening", f"{m.opening!r} is already the opening of coupling.manhole[{used[m.opening]}]"))
        elif cfg.dim == 3 and not (len(o.normal) == 3 and abs(o.normal[0]) + abs(o.normal[1]) <= 1e-6 * abs(o.normal[2])
                                   and o.normal[2] > 0.0):
            out.append((f"{p}.opening", f"open boundary {m.opening!r} must lie in the street bed, facing up "
                        "(normal = [0, 0, 1]): the street level is sampled over it"))
        if cfg.dim == 2 and m.street_width is None:
            out.append((f"{p}.street_width", "required in 2D: the out-of-plane width of the street that turns the "
                        "section's discharge per metre into m³/s"))
        elif cfg.dim == 3 and m.street_width is not None:
            out.append((f"{p}.street_width", "a 3D opening's discharge is in m³/s already: leave street_width out"))
        used.setdefault(m.opening, k)
        if m.node in nodes:
            out.append((f"{p}.node", f"SWMM node {m.node!r} is already coupled by coupling.manhole[{nodes[m.node]}]"))
        nodes.setdefault(m.node, k)
    return out


def _duplicate_names(items, section: str) -> list[tuple[str, str]]:
    """One problem per entry of ``section`` whose name an earlier entry already has."""
    first: dict[str, int] = {}
    out = []
    for i, item in enumerate(items):
        if item.name in first:
            out.append((f"{section}[{i}].name", f"duplicate name {item.name!r} (also {section}[{first[item.name]}])"))
        first.setdefault(item.name, i)
    return out


def _open_boundary_problems(cfg: CaseConfig) -> list[tuple[str, str]]:
    """Checks of the [[open_boundary]] entries that need the rest of the case."""
    from floodsph.case.buffers import zone_front_point

    d, dom, dx, out = cfg.dim, cfg.domain, cfg.particles.dx, []
    domain_txt = f"{_fmt(dom.min)}–{_fmt(dom.max)}"
    out += _duplicate_names(cfg.open_boundary, "open_boundary")
    for i, o in enumerate(cfg.open_boundary):
        p = f"open_boundary[{i}]"
        if d == 3:
            out += _open_boundary_problems_3d(cfg, i, o, p)
            continue
        if o.center is not None:
            out.append((f"{p}.center", "a planar opening (center with radius or half_sizes) needs a 3D domain; in "
                        "2D give the segment start and end"))
            continue
        if len(o.start) != d:
            out.append((f"{p}.start", f"expected {d} components (one per axis of the {d}D domain), got {len(o.start)}"))
            continue
        vel = o.velocity
        if isinstance(vel, VelocityImposed):
            if vel.value is not None and len(vel.value) != d:
                out.append((f"{p}.velocity.value", f"expected {d} components (one per axis), got {len(vel.value)}"))
                continue
            if vel.table is not None and len(vel.table[0]) != d + 1:
                out.append((f"{p}.velocity.table[0]", f"expected a row [t, vx, vz] of {d + 1} values, "
                            f"got {len(vel.table[0])}"))
                continue
        if isinstance(vel, VelocityFlowRate):
            if len(vel.direction) != d:
                out.append((f"{p}.velocity.direction", f"expected {d} components (one per axis), "
                            f"got {len(vel.direction)}"))
                continue
            if abs(sum(a * b for a, b in zip(vel.direction, o.normal))) < 1e-6:
                out.append((f"{p}.velocity.direction", f"{_fmt(vel.direction)} is parallel to the boundary: "
                            "no flow would cross it"))
                continue
        if (why := _shorter_than_spacing(o.start, o.end, dx)):
            out.append((f"{p}.end", why))
            continue
        layers = cfg.zone_layers(i)
        if (why := thin_layers(layers, dx, cfg.h)):
            out.append((f"{p}.layers", why))
            continue
        width = layers * dx
        n = o.normal
        front = zone_front_point(o, dx)
        corners = [[a - width * c for a, c in zip(q, n)] for q in (o.start, o.end)]
        why = _fluid_space_miss(cfg, front)
        if why:
            out.append((f"{p}.normal", zone_normal_problem(o, front, why)))
            continue
        lo = [min(c[k] for c in corners + [o.start, o.end]) for k in range(d)]
        hi = [max(c[k] for c in corners + [o.start, o.end]) for k in range(d)]
        if (miss := _outside(lo, hi, dom, "buffer band ")):
            out.append((p, f"its buffer band ({layers} layers, {width:g} m behind the boundary) reaches outside the "
                        f"domain {domain_txt} ({miss}); the domain must include the buffer"))
        rows = o.velocity_rows()
        if o.kind == "inlet" and rows:
            for r in rows:
                vn = sum(a * b for a, b in zip(r[1:], o.normal))
                if vn < -1e-12:
                    out.append((f"{p}.velocity", f"{_fmt(r[1:])} m/s (t = {r[0]:g} s) points out of the fluid "
                                f"(v·normal = {vn:g} m/s): an inlet's velocity must not leave the fluid"))
                    break
    return out


def _open_boundary_problems_3d(cfg: CaseConfig, i: int, o: OpenBoundary, p: str) -> list[tuple[str, str]]:
    """The 3D checks of open boundary ``i``: a planar opening, a buffer band inside the domain, a normal into
    the fluid."""
    from floodsph.case.buffers import zone_front_point
    from floodsph.physics.zones import plane_axes

    out = []
    dx, dom = cfg.particles.dx, cfg.domain
    if o.center is None:
        return [(f"{p}.center", "a 3D open boundary is a planar opening: give center, normal and radius (a disk) "
                 "or half_sizes (a rectangle) instead of start and end")]
    vel = o.velocity
    if isinstance(vel, VelocityImposed):
        comps = len(vel.value) if vel.value is not None else len(vel.table[0]) - 1
        if comps != 3:
            out.append((f"{p}.velocity", f"expected 3 velocity components [vx, vy, vz], got {comps}"))
    if isinstance(vel, VelocityFlowRate) and len(vel.direction) != 3:
        out.append((f"{p}.velocity.direction", f"expected 3 components, got {len(vel.direction)}"))
    extent = o.radius if o.radius is not None else min(o.half_sizes)
    if 2 * extent < dx:
        out.append((p, f"the opening ({2 * extent:g} m across) is narrower than dx = {dx:g} m: it has no buffer column"))
    layers = cfg.zone_layers(i)
    if (why := thin_layers(layers, dx, cfg.h)):
        out.append((f"{p}.layers", why))
    if out:
        return out
    width = layers * dx
    t1, t2 = plane_axes(o.normal)
    a, b = (o.radius, o.radius) if o.radius is not None else tuple(o.half_sizes)
    corners = [[c + sa * a * u + sb * b * v - sw * width * n for c, u, v, n in zip(o.center, t1, t2, o.normal)]
               for sa in (-1, 1) for sb in (-1, 1) for sw in (0, 1)]
    lo = [min(q[k] for q in corners) for k in range(3)]
    hi = [max(q[k] for q in corners) for k in range(3)]
    if (miss := _outside(lo, hi, dom, "buffer band ")):
        out.append((p, f"its buffer band ({layers} layers, {width:g} m behind the opening) reaches outside the domain "
                    f"{_fmt(dom.min)}–{_fmt(dom.max)} ({miss}); the domain must include the buffer"))
    front = zone_front_point(o, dx)
    if _outside(front, front, dom):
        out.append((f"{p}.normal", zone_normal_problem(o, front, f"outside the domain {_fmt(dom.min)}–{_fmt(dom.max)}")))
    return out


def _shorter_than_spacing(start: list[float], end: list[float], dx: float) -> str | None:
    """Why a segment from ``start`` to ``end`` [m] is too short for particles of spacing ``dx``, or None."""
    length = math.dist(start, end)  # hypot: no overflow for huge coordinates
    if length < 0.5 * dx:
        return f"the segment is {length:g} m long, shorter than dx/2 = {0.5 * dx:g} m: it would hold no particles"
    return None


def zone_normal_problem(o: OpenBoundary, front: list[float], why: str) -> str:
    """The message for an open boundary whose front point lies outside the fluid space (``why``)."""
    return (f"points out of the domain: the point {_fmt(front)} just in front of the boundary "
            f"(midpoint + dx/2·normal) is {why}; the normal must point into the fluid")


def _fluid_space_miss(cfg: CaseConfig, q: list[float]) -> str | None:
    """Why the point ``q`` [m] is not in the fluid space of the case, or None: it must be in the
    domain box and, if there are box walls, inside one box's interior. (That it is not inside a
    wall's band of particles is checked with the particle geometry by the case builder.)"""
    dom, tol = cfg.domain, 1e-6 * cfg.particles.dx
    if _outside(q, q, dom):
        return f"outside the domain {_fmt(dom.min)}–{_fmt(dom.max)}"
    boxes = [w for w in cfg.wall if isinstance(w, WallBox)]
    if boxes:
        def interior(w: WallBox) -> bool:
            top = dom.max[-1] if w.open_top else w.max[-1]
            his = list(w.max[:-1]) + [top]
            return all(a + tol < c < b - tol for a, c, b in zip(w.min, q, his))
        if not any(interior(w) for w in boxes):
            return "outside the tank interior of every box wall"
    return None

