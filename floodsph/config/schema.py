"""Case-file schema: strict pydantic models of the TOML sections, with cross-section checks."""

from __future__ import annotations

import math
from typing import Annotated, Literal, Union

from pydantic import BaseModel, ConfigDict, Field, ValidationInfo, field_validator, model_validator

from floodsph.config.errors import CaseConfigError
from floodsph.physics.constants import DENSITY_DIFFUSION_MODES, smoothing_length

G_DEFAULT = 9.81  #: default gravity magnitude [m/s²], along -z (the last axis)
POINT_QUANTITIES = ("pressure", "velocity", "density")
GAUGE_NAME_PATTERN = r"^[A-Za-z0-9_.+-]+$"  #: gauge names name files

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
    model_config = ConfigDict(extra="forbid", strict=True)


class CaseInfo(_Model):
    """[case]: identification of the case."""

    name: str = Field(min_length=1, description="Case name (required); used to name the outputs.")
    description: str = Field("", description='One-line description (default "").')
    source: str = Field("", description='Citation of the set-up and reference data (default "").')


class Domain(_Model):
    """[domain]: the axis-aligned box particles must stay in (a particle leaving it stops the run)."""

    min: Vec = Field(description="Lower corner [x, z] in m (required); its length sets the dimension.")
    max: Vec = Field(description="Upper corner [x, z] in m (required); > min on every axis.")

    @model_validator(mode="after")
    def _extent(self) -> "Domain":
        _check_max_gt_min(self.min, self.max)
        return self


class Particles(_Model):
    """[particles]: the initial lattice."""

    dx: float = Field(gt=0, description="Initial particle spacing Δl in m (required, > 0).")


class Physics(_Model):
    """[physics]: fluid properties and SPH coefficients."""

    rho0: float = Field(1000.0, gt=0, description="Reference density ρ0 in kg/m³ (default 1000, > 0).")
    gamma: float = Field(7.0, gt=1, description="Tait exponent γ (default 7, > 1).")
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
    alpha: float = Field(0.01, ge=0, description="Monaghan artificial-viscosity coefficient α (default 0.01, >= 0).")
    coef_h: float = Field(1.0, gt=0, description="Smoothing-length factor: h = coef_h·√dim·dx (default 1, > 0).")
    density_diffusion: Literal[DENSITY_DIFFUSION_MODES] = Field(  # type: ignore[valid-type]
        "none", description='Density-diffusion term: "none", "molteni" or "fourtakas" (default "none").'
    )
    delta: float = Field(0.1, ge=0, description="Density-diffusion coefficient δ (default 0.1, >= 0).")


class Time(_Model):
    """[time]: run length, outputs and time-step control."""

    t_end: float = Field(gt=0, description="Simulated time in s (required, > 0).")
    output_interval: float = Field(gt=0, description="Interval between outputs in s (required, > 0, <= t_end).")
    output_times: list[float] = Field(
        default_factory=list,
        description="Extra exact output times in s, each in (0, t_end] (default []); sorted on load.",
    )
    cfl: float = Field(0.2, gt=0, le=1, description="Courant number of the variable time step (default 0.2, in (0, 1]).")

    @field_validator("output_interval")
    @classmethod
    def _interval(cls, v: float, info: ValidationInfo) -> float:
        t_end = info.data.get("t_end")
        if t_end is not None and v > t_end:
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
    """[[fluid]] shape = "polygon": water inside a closed polygon (2D)."""

    shape: Literal["polygon"] = Field(description='"polygon".')
    vertices: list[list[float]] = Field(min_length=3, description="Vertices [[x, z], ...] in m (>= 3, non-zero area).")

    @model_validator(mode="after")
    def _poly(self) -> "FluidPolygon":
        for i, v in enumerate(self.vertices):
            if len(v) != 2:
                raise CaseConfigError([(f"vertices[{i}]", f"expected 2 coordinates [x, z], got {len(v)}")])
        if abs(self.area()) < 1e-14:
            raise CaseConfigError([("vertices", "the polygon has zero area")])
        return self

    def area(self) -> float:
        """Signed area in m² (shoelace formula)."""
        v = self.vertices
        return 0.5 * sum(v[i][0] * v[i - 1][1] - v[i - 1][0] * v[i][1] for i in range(len(v)))

    def bounds(self) -> tuple[list[float], list[float]]:
        """Bounding box (lower, upper corner) in m."""
        return [min(p[0] for p in self.vertices), min(p[1] for p in self.vertices)], [
            max(p[0] for p in self.vertices), max(p[1] for p in self.vertices)]


class _Wall(_Model):
    layers: int | None = Field(
        None, ge=1, description="Number of particle layers behind the wall surface (default ceil(2h/dx), "
        "enough to cover the kernel support 2h).",
    )


class WallBox(_Wall):
    """[[wall]] shape = "box": a rectangular tank whose interior [min, max] is fluid space."""

    shape: Literal["box"] = Field(description='"box".')
    min: Vec = Field(description="Lower corner of the tank interior in m.")
    max: Vec = Field(description="Upper corner of the tank interior in m.")
    open_top: bool = Field(True, description="No lid: walls on the bottom and sides only (default true).")

    @model_validator(mode="after")
    def _extent(self) -> "WallBox":
        _check_max_gt_min(self.min, self.max)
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


class SurfaceGauge(_Model):
    """[[gauge]] kind = "surface": free-surface height over time along a vertical line."""

    kind: Literal["surface"] = Field(description='"surface".')
    name: str = Field(pattern=GAUGE_NAME_PATTERN, description="Unique gauge name (letters, digits, _ . + -; "
                      "it names the gauge's CSV file).")
    x: float = Field(description="Horizontal position of the vertical line in m (inside the domain).")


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


class Output(_Model):
    """[output]: what is written."""

    vtk: bool = Field(True, description="Write ParaView (VTK) particle files (default true).")
    hdf5: bool = Field(True, description="Write the HDF5 results file (default true).")
    surface_threshold: float = Field(
        0.5, gt=0, lt=1, description="Fluid fraction defining the free surface (default 0.5, in (0, 1)).")


FluidBlock = Annotated[Union[FluidBox, FluidPolygon], Field(discriminator="shape")]
Wall = Annotated[Union[WallBox, WallSegment], Field(discriminator="shape")]
Gauge = Annotated[Union[SurfaceGauge, PointGauge], Field(discriminator="kind")]


class CaseConfig(_Model):
    """A whole case file. Defaults that depend on the dimension (gravity, velocities) are resolved."""

    case: CaseInfo = Field(description="[case] section (required).")
    domain: Domain = Field(description="[domain] section (required).")
    particles: Particles = Field(description="[particles] section (required).")
    physics: Physics = Field(default_factory=Physics, description="[physics] section (defaults apply).")
    time: Time = Field(description="[time] section (required).")
    fluid: list[FluidBlock] = Field(min_length=1, description="[[fluid]] blocks (at least one).")
    wall: list[Wall] = Field(default_factory=list, description="[[wall]] entries (default none).")
    gauge: list[Gauge] = Field(default_factory=list, description="[[gauge]] entries (default none).")
    output: Output = Field(default_factory=Output, description="[output] section (defaults apply).")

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
        return layers if layers is not None else math.ceil(2 * self.h / self.particles.dx - 1e-9)

    @model_validator(mode="after")
    def _cross_checks(self) -> "CaseConfig":
        d = self.dim
        if self.physics.gravity is None:
            self.physics.gravity = [0.0] * (d - 1) + [-G_DEFAULT]
        for f in self.fluid:
            if f.velocity is None:
                f.velocity = [0.0] * d
        problems = _problems(self)
        if problems:
            raise CaseConfigError(problems)
        return self


def _outside(lo: list[float], hi: list[float], dom: Domain, what: str = "") -> str | None:
    """Why the box [lo, hi] is not inside the domain, or None."""
    tol = 1e-9 * max(1.0, *(abs(c) for c in dom.max + dom.min))
    for i in range(len(lo)):
        if lo[i] < dom.min[i] - tol:
            return f"{what}min[{i}]={lo[i]:g} < domain.min[{i}]={dom.min[i]:g}"
        if hi[i] > dom.max[i] + tol:
            return f"{what}max[{i}]={hi[i]:g} > domain.max[{i}]={dom.max[i]:g}"
    return None


def wall_band(cfg: CaseConfig, j: int) -> tuple[list[float], list[float]]:
    """Bounding box [m] of the solid band (all layers) of wall ``j``."""
    w, t = cfg.wall[j], cfg.wall_layers(j) * cfg.particles.dx
    if isinstance(w, WallBox):
        hi = [c + t for c in w.max]
        if w.open_top:
            hi[-1] = w.max[-1]
        return [c - t for c in w.min], hi
    pts = [w.start, w.end] + [[p - t * n for p, n in zip(q, w.normal)] for q in (w.start, w.end)]
    return [min(p[i] for p in pts) for i in range(len(w.start))], [max(p[i] for p in pts) for i in range(len(w.start))]


def _problems(cfg: CaseConfig) -> list[tuple[str, str]]:
    """Checks that need more than one section: dimensions, domain containment, names."""
    d, dom, out = cfg.dim, cfg.domain, []
    domain_txt = f"{_fmt(dom.min)}–{_fmt(dom.max)}"

    def need(path: str, v: list, what: str = "components") -> bool:
        if len(v) != d:
            out.append((path, f"expected {d} {what} (one per axis of the {d}D domain), got {len(v)}"))
            return False
        return True

    need("physics.gravity", cfg.physics.gravity)
    g = math.sqrt(sum(c * c for c in cfg.physics.gravity))
    if cfg.physics.c0 is None and g == 0 and cfg.physics.speed_max == 0:
        out.append(("physics.c0", "the automatic sound speed is 0 (no gravity, speed_max = 0): set c0 or speed_max"))
    for i, f in enumerate(cfg.fluid):
        p = f"fluid[{i}]"
        ok = need(f"{p}.velocity", f.velocity)
        if isinstance(f, FluidBox):
            ok = need(f"{p}.min", f.min) and ok
        elif d != 2:
            out.append((p, "polygon blocks need a 2D domain"))
            ok = False
        if ok and (why := _outside(*f.bounds(), dom)):
            out.append((p, f"lies outside the domain {domain_txt} ({why})"))
    for j, w in enumerate(cfg.wall):
        p = f"wall[{j}]"
        if isinstance(w, WallBox):
            ok = need(f"{p}.min", w.min)
        elif d != 2:
            out.append((p, "segment walls need a 2D domain"))
            ok = False
        else:
            ok = need(f"{p}.start", w.start)
        if ok and (why := _outside(*wall_band(cfg, j), dom, "wall band ")):
            n = cfg.wall_layers(j)
            out.append((p, f"its {n} particle layers ({n * cfg.particles.dx:g} m thick) reach outside the domain "
                        f"{domain_txt} ({why}); the domain must include the wall layers"))
    seen: dict[str, int] = {}
    for k, gg in enumerate(cfg.gauge):
        p = f"gauge[{k}]"
        if gg.name in seen:
            out.append((f"{p}.name", f"duplicate name {gg.name!r} (also gauge[{seen[gg.name]}])"))
        seen.setdefault(gg.name, k)
        if isinstance(gg, SurfaceGauge):
            if not dom.min[0] <= gg.x <= dom.max[0]:
                out.append((f"{p}.x", f"{gg.x:g} is outside the domain [{dom.min[0]:g}, {dom.max[0]:g}]"))
        elif need(f"{p}.position", gg.position) and _outside(gg.position, gg.position, dom):
            out.append((f"{p}.position", f"{_fmt(gg.position)} is outside the domain {domain_txt}"))
    return out
