"""Georeferencing: the map grid of a case, case frame ↔ site CRS (a shift by [site] origin), the raster transform of a map grid, and reprojection of points given in another CRS."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from floodsph.config.mapping import parse_crs


@dataclass(frozen=True)
class MapGrid:
    """Square cells of size ``cell`` [m] over the case frame's horizontal axes, from the corner ``lower``
    [m] (x, and y in 3D): ``shape`` cells per axis, covering the window [lower, lower + shape·cell] (the
    window of [maps] rounded up to whole cells). Cell (i, j) has its centre at lower + (i + ½, j + ½)·cell."""

    lower: tuple[float, ...]
    cell: float
    shape: tuple[int, ...]

    @classmethod
    def from_config(cls, cfg) -> "MapGrid":
        """The grid of ``cfg.maps`` (its window and cell size, defaults resolved); ``cfg.maps`` may be None
        (the defaults of [maps], as ``floodsph maps`` uses for a run without the section)."""
        from floodsph.config.mapping import Maps

        m = cfg.maps if cfg.maps is not None else Maps()
        lo, hi = m.window(cfg)
        cell = m.resolved_cell(cfg)
        dem = dem_cells(cfg) if m.cell is None and cfg.dim == 3 else None
        if dem is not None:  # on the DEM's grid: its cell, the window's corner moved onto a cell corner
            x0, y0, cell = dem
            lo = [c0 + math.floor((a - c0) / cell + 1e-6) * cell for a, c0 in zip(lo, (x0, y0))]
        shape = tuple(max(1, math.ceil((b - a) / cell - 1e-9)) for a, b in zip(lo, hi))
        return cls(tuple(float(a) for a in lo), float(cell), shape)

    @property
    def dim(self) -> int:
        """Horizontal axes: 1 (stations along x, a 2D case) or 2 (an x–y grid, 3D)."""
        return len(self.shape)

    @property
    def size(self) -> int:
        return int(np.prod(self.shape))

    def axis_centres(self, axis: int) -> np.ndarray:
        """Cell-centre coordinates [m] along ``axis`` (0: x, 1: y)."""
        return self.lower[axis] + (np.arange(self.shape[axis]) + 0.5) * self.cell

    def centres(self) -> np.ndarray:
        """Every cell centre [m], (size, dim) in C order (x slowest): reshape a column result to ``shape``."""
        axes = np.meshgrid(*(self.axis_centres(a) for a in range(self.dim)), indexing="ij")
        return np.column_stack([a.ravel() for a in axes])

    @property
    def cell_area(self) -> float:
        """Area of one cell [m²] (3D); its length [m] along x in 2D."""
        return self.cell ** self.dim

    def upper(self) -> tuple[float, ...]:
        return tuple(a + n * self.cell for a, n in zip(self.lower, self.shape))


def dem_cells(cfg) -> tuple[float, float, float] | None:
    """(x0, y0, cell) [m, case frame] of the DEM grid of the case's first terrain wall (WallShape.raster_cells),
    None without one."""
    from floodsph.case.shapes import WALL_SHAPES, wall_shape

    for j, w in enumerate(cfg.wall):
        if WALL_SHAPES[w.shape].terrain:
            cells = wall_shape(cfg, j).raster_cells()
            if cells is not None:
                return cells
    return None


class SiteFrame:
    """The case frame placed in the world: x east, y north, z up, the case's (0, 0, 0) at ``origin``
    (E, N, Z) [m] of ``crs`` (a pyproj CRS). Without [site] (``crs`` None, origin 0) the "site" is the
    case frame itself: maps carry no CRS and their coordinates are the case's."""

    def __init__(self, crs=None, origin=(0.0, 0.0, 0.0)):
        origin = [float(c) for c in origin] + [0.0] * (3 - len(origin))
        self.crs = parse_crs(crs) if isinstance(crs, str) else crs
        self.origin = np.asarray(origin[:3], float)

    @classmethod
    def from_config(cls, cfg) -> "SiteFrame":
        """The frame of ``cfg.site`` (None: the case frame)."""
        if cfg.site is None:
            return cls()
        return cls(cfg.site.crs, cfg.site.origin)

    @property
    def georeferenced(self) -> bool:
        return self.crs is not None

    def describe(self) -> str:
        """One line: the CRS and the origin, or that the coordinates are the case frame's."""
        if self.crs is None:
            return "case frame (no [site]: no CRS, coordinates in m from the case's origin)"
        e, n, z = self.origin
        return f"{self.crs.to_string()} ({self.crs.name}), case origin at E = {e:.3f} m, N = {n:.3f} m, Z = {z:.3f} m"

    def to_site(self, points) -> np.ndarray:
        """Case-frame points [m] (…, 2) as (x, y) or (…, 3) as (x, y, z) → site coordinates (E, N[, Z]) [m]."""
        p = np.asarray(points, float)
        return p + self.origin[: p.shape[-1]]

    def to_case(self, points) -> np.ndarray:
        """Site coordinates (E, N[, Z]) [m] → case-frame points [m]; the inverse of :meth:`to_site`."""
        p = np.asarray(points, float)
        return p - self.origin[: p.shape[-1]]

    def from_crs(self, points, crs) -> np.ndarray:
        """Points (…, 2) or (…, 3) given in another ``crs`` (any pyproj input) → case-frame points [m]:
        reprojected to the site CRS (pyproj, always_xy: easting/longitude first), then shifted by the origin.
        For later inputs (a DEM, building outlines) that come in their own CRS."""
        from pyproj import CRS, Transformer

        if self.crs is None:
            raise ValueError("points in another CRS need a [site] with a crs to be placed in the case frame")
        p = np.asarray(points, float)
        tr = Transformer.from_crs(CRS.from_user_input(crs), self.crs, always_xy=True)
        out = np.array(tr.transform(*(p[..., k] for k in range(p.shape[-1])))).T.reshape(p.shape)
        return self.to_case(out)

    def raster_corner(self, grid: MapGrid) -> tuple[float, float]:
        """(west, north) [m] of a 2D map grid in site coordinates: the top-left corner of its raster."""
        e, n = self.to_site(np.array([grid.lower[0], grid.upper()[1]]))
        return float(e), float(n)

    def raster_transform(self, grid: MapGrid):
        """The affine transform (rasterio/GDAL) of a 2D map grid: row 0 is the northern edge, column 0 the
        western; pixel size ``grid.cell`` [m]."""
        from rasterio.transform import Affine

        west, north = self.raster_corner(grid)
        return Affine(grid.cell, 0.0, west, 0.0, -grid.cell, north)


def raster_rows(values: np.ndarray) -> np.ndarray:
    """A grid array (nx, ny) indexed [ix, iy] in the case frame → raster order (ny, nx), north row first."""
    return np.ascontiguousarray(np.asarray(values)[:, ::-1].T)


def swmm_node_coordinates(inp) -> dict[str, tuple[float, float]]:
    """The [COORDINATES] of a SWMM .inp file: node id → (x, y) in the network's map units (the site CRS, [m]);
    comment lines (;) and blank lines skipped."""
    from pathlib import Path

    out, inside = {}, False
    for raw in Path(inp).read_text(encoding="utf-8", errors="replace").splitlines():
        line = raw.split(";", 1)[0].strip()
        if line.startswith("["):
            inside = line.upper() == "[COORDINATES]"
        elif inside and line:
            parts = line.split()
            try:
                out[parts[0]] = (float(parts[1]), float(parts[2]))
            except (IndexError, ValueError):
                continue
    return out


def unplaced_openings(data: dict) -> list[int]:
    """Indices of the 3D [[open_boundary]] entries of a parsed case dict with neither ``center`` nor ``start``
    (a planar opening: radius or half_sizes; a 3-component normal), to be placed at their SWMM node."""
    out = []
    for i, o in enumerate(data.get("open_boundary") or []):
        if (isinstance(o, dict) and "center" not in o and "start" not in o and ("radius" in o or "half_sizes" in o)
                and isinstance(o.get("normal"), list) and len(o["normal"]) == 3):
            out.append(i)
    return out


def place_openings_at_nodes(data: dict, case_dir, validate) -> dict:
    """A parsed case dict with the centre of every :func:`unplaced_openings` entry filled in: the [COORDINATES]
    (site CRS) of the SWMM node of the [[coupling.manhole]] whose opening it is, shifted into the case frame by
    the [site] origin (:class:`SiteFrame`), on the ground of the case's terrain walls there (its z).

    ``validate`` turns a dict into a CaseConfig (load.validate_config); the case is validated once with the
    openings at z = 0 to build its terrain (the ground), then their z is set. Problems are one CaseConfigError
    naming the fields: an opening no coupled manhole uses, a node without coordinates, a node off the terrain.
    """
    import copy
    from pathlib import Path

    from floodsph.config.errors import CaseConfigError

    todo = unplaced_openings(data)
    if not todo:
        return data
    data = copy.deepcopy(data)
    coupling = data.get("coupling") if isinstance(data.get("coupling"), dict) else {}
    manholes = [m for m in coupling.get("manhole") or [] if isinstance(m, dict)]
    by_opening = {m.get("opening"): (k, m.get("node")) for k, m in enumerate(manholes)}
    problems, xy = [], {}
    network = coupling.get("swmm")
    coords: dict[str, tuple[float, float]] = {}
    if isinstance(network, str):
        f = Path(network).expanduser()
        f = f if f.is_absolute() else Path(case_dir) / f
        if f.is_file():
            coords = swmm_node_coordinates(f)
    site = data.get("site") if isinstance(data.get("site"), dict) else {}
    frame = SiteFrame(None, site.get("origin", (0.0, 0.0, 0.0)))
    for i in todo:
        o = data["open_boundary"][i]
        if o.get("name") not in by_opening:
            problems.append((f"open_boundary[{i}].center", "required: a 3D opening without center is placed at the "
                             "SWMM node of the [[coupling.manhole]] whose opening it is, and none names "
                             f"{o.get('name')!r}"))
            continue
        k, node = by_opening[o.get("name")]
        if node not in coords:
            problems.append((f"coupling.manhole[{k}].node", f"node {node!r} has no [COORDINATES] in the SWMM file "
                             f"{network!r}, so its opening {o.get('name')!r} cannot be placed: give the "
                             f"open boundary a center"))
            continue
        xy[i] = frame.to_case(np.asarray(coords[node], float))
        o["center"] = [float(xy[i][0]), float(xy[i][1]), 0.0]
        domain = data.get("domain") if isinstance(data.get("domain"), dict) else {}
        lo, hi = domain.get("min"), domain.get("max")
        if (isinstance(lo, list) and isinstance(hi, list) and len(lo) == len(hi) == 3
                and all(isinstance(c, (int, float)) for c in lo + hi)
                and not all(lo[a] <= xy[i][a] <= hi[a] for a in range(2))):
            problems.append((f"open_boundary[{i}].center", f"its SWMM node {node!r} lies at [{xy[i][0]:g}, "
                             f"{xy[i][1]:g}] m in the case frame, outside the domain: give center, or check the "
                             "[site] origin and the network's [COORDINATES]"))
    if problems:
        raise CaseConfigError(problems)
    # the ground under the nodes is the terrain's without the holes these openings will cut in it
    names = {data["open_boundary"][i].get("name") for i in xy}
    ground_case = copy.deepcopy(data)
    for w in ground_case.get("wall") or []:
        if isinstance(w, dict) and isinstance(w.get("openings"), list):
            w["openings"] = [o for o in w["openings"] if not (isinstance(o, dict) and o.get("boundary") in names)]
    cfg = validate(ground_case)
    from floodsph.case.shapes import case_lattice

    ground = case_lattice(cfg).ground  # the data files are absolute already (load.absolute_data_files)
    for i, p in xy.items():
        z = float(ground(p[None, :])[0]) if ground is not None else math.nan
        if not math.isfinite(z):
            problems.append((f"open_boundary[{i}].center", f"its SWMM node lies at [{p[0]:g}, {p[1]:g}] m in the "
                             "case frame, where no [[wall]] shape = \"terrain\" gives the ground: give center"))
        else:
            data["open_boundary"][i]["center"][2] = z
    if problems:
        raise CaseConfigError(problems)
    return data
