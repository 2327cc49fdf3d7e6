"""Case-file schema of [site] (georeferencing) and [maps] (flood maps), with their checks against the case."""

from __future__ import annotations

import math

from pydantic import BaseModel, ConfigDict, Field, field_validator

#: the land uses of the FD2320 debris-factor table (floodsph.output.hazard.debris_factor)
LAND_USES = ("urban", "pasture", "woodland", "conservative")
#: most cells a map grid may have (a few hundred MB of maxima and rasters): a smaller maps.cell beyond it is refused
MAX_MAP_CELLS = 20_000_000


class _Model(BaseModel):
    model_config = ConfigDict(extra="forbid", strict=True, allow_inf_nan=False)


def parse_crs(text: str):
    """The pyproj CRS of ``text`` (anything ``pyproj.CRS.from_user_input`` accepts: "EPSG:27700", a
    WKT or PROJ string); ValueError saying why it is refused: unknown to pyproj, or not a projected
    CRS whose two horizontal axes are in metres (the case frame is in metres, x east, y north)."""
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        crs = CRS.from_user_input(text)
    except CRSError as exc:
        raise ValueError(f"{text!r} is not a coordinate reference system pyproj knows ({exc})") from None
    if not crs.is_projected:
        raise ValueError(f"{text!r} ({crs.name}) is not a projected CRS: the case frame is in metres, so the site "
                         "needs a projected CRS in metres (e.g. a national grid or a UTM zone)")
    units = {a.unit_name for a in crs.axis_info[:2]}
    if units - {"metre", "meter"}:
        raise ValueError(f"{text!r} ({crs.name}) has its axes in {', '.join(sorted(units))}, not metres")
    return crs


class Site(_Model):
    """[site]: where the case stands in the world. The case frame's x axis points east and its y axis
    north (3D; a 2D section's x lies along the line of the section); maps are written in the site
    CRS, shifted by ``origin`` (floodsph.case.site)."""

    crs: str = Field(min_length=1, description='Coordinate reference system of the site (required): any string '
                     'pyproj accepts, e.g. "EPSG:27700" (British National Grid) or a WKT; a projected CRS in metres.')
    origin: list[float] = Field(min_length=2, max_length=3, description="Real-world coordinates [E, N] or "
                                "[E, N, Z] of the case frame's (0, 0, 0) in the site CRS, in m (required; Z "
                                "default 0).")

    @field_validator("crs")
    @classmethod
    def _known_crs(cls, v: str) -> str:
        parse_crs(v)
        return v


class Maps(_Model):
    """[maps]: flood maps over a grid of the case's x–y plane (3D: GeoTIFFs and PNGs in maps/; 2D: stations
    along x, maps/maxima.csv): maximum depth, speed, depth × velocity, hazard rating (and its class) and
    arrival time, from samples taken during the run (floodsph.output.maps)."""

    interval: float | None = Field(None, gt=0, description="Sampling interval of the maps in s (default: "
                                   "time.gauge_interval, else time.output_interval; > 0). Samples are taken as "
                                   "for the gauges (t = 0, then after the first step at or after each multiple).")
    cell: float | None = Field(None, gt=0, description="Size of the square map cells in m (> 0; default: the cells of "
                               "the DEM of a [[wall]] shape = \"terrain\", the maps then on its grid, else "
                               "2·particles.dx). In 2D the spacing of the stations along x.")
    wet_depth: float = Field(0.01, gt=0, description="Depth in m above a cell's initial depth that counts as the "
                             "water's arrival, and the depth below which a cell counts as dry (default 0.01, > 0).")
    debris_factor: str | float = Field(
        "urban", description='Debris factor DF of the hazard rating HR = d (v + 0.5) + DF: a land use of the Defra/EA '
        'FD2320 table ("urban", the default; "pasture", "woodland", "conservative"), DF by depth and speed, or a '
        "fixed number >= 0 (docs/METHOD.md, Flood maps).")
    surroundings: float = Field(2.0, gt=0, description="Width in m of the strip around each building's outline "
                                "(footprints, named blocks) over which summary.json reports its wetted area, maximum "
                                "depth and worst hazard class (default 2, > 0; 3D).")
    min: list[float] | None = Field(None, min_length=1, max_length=2, description="Lower corner of the map window in "
                                    "the case frame, [x, y] in 3D, [x] in 2D, in m (default: the domain's).")
    max: list[float] | None = Field(None, min_length=1, max_length=2, description="Upper corner of the map window, "
                                    "as min (default: the domain's); > min.")

    @field_validator("debris_factor")
    @classmethod
    def _debris(cls, v):
        if isinstance(v, str) and v not in LAND_USES:
            raise ValueError(f"{v!r} is not a land use of the FD2320 table ({', '.join(LAND_USES)}) nor a number")
        if not isinstance(v, str) and not v >= 0:
            raise ValueError(f"a fixed debris factor must be >= 0, got {v!r}")
        return v

    def resolved_interval(self, cfg) -> float:
        """The sampling interval [s]: ``interval``, else time.gauge_interval, else time.output_interval."""
        return next(v for v in (self.interval, cfg.time.gauge_interval, cfg.time.output_interval) if v is not None)

    def resolved_cell(self, cfg) -> float:
        """The cell size [m]: ``cell``, else 2·particles.dx (MapGrid.from_config puts maps on a terrain's DEM grid)."""
        return self.cell if self.cell is not None else 2.0 * cfg.particles.dx

    def window(self, cfg) -> tuple[list[float], list[float]]:
        """(lower, upper) corner of the window [m] on the horizontal axes: given, else the domain's."""
        nh = cfg.dim - 1
        lo = list(self.min) if self.min is not None else list(cfg.domain.min[:nh])
        hi = list(self.max) if self.max is not None else list(cfg.domain.max[:nh])
        return lo, hi


def map_problems(cfg) -> list[tuple[str, str]]:
    """The checks of [site] and [maps] that need the rest of the case (dimensions, window, cell count)."""
    out: list[tuple[str, str]] = []
    m = cfg.maps
    if m is None or len(cfg.domain.min) != len(cfg.domain.max):  # a broken domain is reported on its own
        return out
    nh = cfg.dim - 1
    axes = "xy"[:nh]
    for name in ("min", "max"):
        v = getattr(m, name)
        if v is not None and len(v) != nh:
            out.append((f"maps.{name}", f"expected {nh} component(s) [{', '.join(axes)}] (the horizontal axes of "
                        f"the {cfg.dim}D domain), got {len(v)}"))
    if out:
        return out
    lo, hi = m.window(cfg)
    dom = cfg.domain
    for a in range(nh):
        if not hi[a] > lo[a]:
            out.append(("maps.max", f"max[{a}]={hi[a]:g} must be greater than min[{a}]={lo[a]:g}"))
        for name, v in (("min", lo[a]), ("max", hi[a])):
            if not dom.min[a] <= v <= dom.max[a]:
                out.append((f"maps.{name}", f"{axes[a]} = {v:g} is outside the domain "
                            f"[{dom.min[a]:g}, {dom.max[a]:g}]"))
    if out:
        return out
    cell = m.resolved_cell(cfg)
    cells = math.prod(max(1, math.ceil((b - a) / cell - 1e-9)) for a, b in zip(lo, hi))
    if not cells <= MAX_MAP_CELLS:
        out.append(("maps.cell", f"{cell:g} m gives {cells:.3g} cells over the window, more than {MAX_MAP_CELLS:.3g}: "
                    "use larger cells or a smaller window"))
    if m.interval is not None and m.interval > cfg.time.t_end:
        out.append(("maps.interval", f"{m.interval:g} s is longer than time.t_end={cfg.time.t_end:g} s"))
    return out
