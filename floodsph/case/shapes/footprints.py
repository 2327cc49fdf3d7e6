"""Footprints shape: buildings from a file of footprint polygons ([[wall]] shape = "footprints", 3D), each
polygon extruded from below the terrain to a flat roof, the lattice points within layers·dx of its sides and
roof, one named part per building.

The file: GeoJSON (.geojson, .json; read with json and shapely.geometry.shape), or any other format GDAL reads
(Shapefile, GeoPackage) where pyogrio is installed. Its Polygon and MultiPolygon features are the buildings,
holes (courtyards) kept.

Coordinates. With a [site] section the footprints are taken in the site CRS, unless the file names another
CRS (a GeoJSON ``crs`` member, a Shapefile's .prj, a GeoPackage's CRS), from which they are reprojected
(pyproj, :meth:`SiteFrame.from_crs`); then they are shifted by the site origin into the case frame
(:meth:`SiteFrame.to_case`). RFC 7946 makes a GeoJSON without ``crs`` WGS84 longitude/latitude, but building
outlines for flood studies are nearly always projected, in the site's grid: so a file without a CRS is read
in the site CRS (one whose coordinates are longitudes and latitudes must say so, ``"crs": {"type": "name",
"properties": {"name": "EPSG:4326"}}``). Without [site] the coordinates are the case frame's, and a file that
names a CRS is refused (nothing places it).

Heights. Over a terrain (``Lattice.ground``) each polygon's prism runs from the lowest ground under it less
layers·dx (into the terrain, so that no water passes under a wall) to the highest ground under it plus the
building's height (a flat roof); without terrain from ``base`` to base + height. The floor has no particles:
the bed is there.
"""

from __future__ import annotations

import json
import math
from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property
from pathlib import Path

import numpy as np

from floodsph.case.geometry import TOL
from floodsph.case.shapes.base import WallShape, register_wall
from floodsph.config.errors import CaseConfigError

# shapely and pyproj are imported where they are used: importing the shapes needs neither
GEOJSON_SUFFIXES = (".geojson", ".json")  #: read with json + shapely; any other suffix through pyogrio


@dataclass(frozen=True)
class Feature:
    """One feature of a footprint file: its polygons (shapely Polygons, in the file's coordinates), its
    properties and how an error names it (``label``: "feature 3", with its id where it has one)."""

    polygons: tuple
    properties: dict
    label: str


@dataclass(frozen=True)
class Prism:
    """One footprint polygon extruded (case frame): its outline ``polygon`` (x, y) [m], bottom ``base`` and
    roof ``top`` [m], and the index ``building`` of its feature."""

    polygon: object
    base: float
    top: float
    building: int


def _problem(field: str, path: str, message: str) -> CaseConfigError:
    """A CaseConfigError on ``field`` whose message names the footprint file."""
    return CaseConfigError([(field, f"footprint file {path}: {message}")])


def _feature_label(k: int, feature_id) -> str:
    return f"feature {k}" + (f" (id {feature_id!r})" if feature_id is not None else "")


def _polygons(geom, path: str, label: str) -> tuple:
    """The polygons of a shapely geometry (a Polygon, the parts of a MultiPolygon); anything else, an empty or
    an invalid polygon is an error naming the feature."""
    kind = getattr(geom, "geom_type", None)
    if kind == "Polygon":
        parts = (geom,)
    elif kind == "MultiPolygon":
        parts = tuple(geom.geoms)
    else:
        raise _problem("file", path, f"{label} is {'empty' if geom is None else 'a ' + str(kind)}, not a Polygon or "
                       "MultiPolygon")
    import shapely

    for p in parts:
        if p.is_empty or not p.is_valid:
            raise _problem("file", path, f"{label} has an {'empty' if p.is_empty else 'invalid'} polygon"
                           + ("" if p.is_empty else f" ({shapely.is_valid_reason(p)})"))
    return parts


def _geojson_crs(member, path: str) -> str | None:
    """The CRS a GeoJSON ``crs`` member names (GeoJSON 2008: {"type": "name", "properties": {"name": …}}, or
    {"type": "EPSG", "properties": {"code": …}}), None without one."""
    if member is None:
        return None
    props = member.get("properties", {}) if isinstance(member, dict) else {}
    kind = member.get("type") if isinstance(member, dict) else None
    if kind == "name" and isinstance(props.get("name"), str):
        return props["name"]
    if kind == "EPSG" and isinstance(props.get("code"), int):
        return f"EPSG:{props['code']}"
    raise _problem("file", path, f"its crs member {member!r} names no CRS (expected {{\"type\": \"name\", "
                   "\"properties\": {\"name\": \"EPSG:…\"}})")


def read_geojson(path: str) -> tuple[list[Feature], str | None]:
    """(features, CRS or None) of a GeoJSON file: a FeatureCollection, a Feature or a bare geometry."""
    from shapely.geometry import shape

    try:
        data = json.loads(Path(path).read_text(encoding="utf-8-sig"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise _problem("file", path, f"cannot be read as GeoJSON ({exc})") from None
    if not isinstance(data, dict) or "type" not in data:
        raise _problem("file", path, "is not a GeoJSON object (no \"type\")")
    crs = _geojson_crs(data.get("crs"), path)
    if data["type"] == "FeatureCollection":
        items = data.get("features")
        if not isinstance(items, list):
            raise _problem("file", path, "its FeatureCollection has no \"features\" list")
    elif data["type"] == "Feature":
        items = [data]
    else:
        items = [{"type": "Feature", "geometry": data, "properties": {}}]
    out = []
    for k, item in enumerate(items):
        label = _feature_label(k, item.get("id") if isinstance(item, dict) else None)
        if not isinstance(item, dict) or item.get("type") != "Feature":
            raise _problem("file", path, f"{label} is not a GeoJSON Feature")
        try:
            geom = shape(item["geometry"]) if item.get("geometry") is not None else None
        except (ValueError, KeyError, TypeError, AttributeError, IndexError) as exc:
            raise _problem("file", path, f"{label} has a malformed geometry ({exc})") from None
        out.append(Feature(_polygons(geom, path, label), dict(item.get("properties") or {}), label))
    return out, crs


def read_ogr(path: str) -> tuple[list[Feature], str | None]:
    """(features, CRS or None) of a file GDAL reads (Shapefile, GeoPackage), through pyogrio."""
    try:
        from pyogrio.raw import read
    except ImportError:
        raise _problem("file", path, "reading a footprint file other than GeoJSON needs pyogrio (pip install "
                       "pyogrio), which is not installed: convert it to GeoJSON (e.g. ogr2ogr -f GeoJSON "
                       "out.geojson in.shp) or install pyogrio") from None
    import shapely

    try:
        meta, fids, geometry, field_data = read(path, return_fids=True)
    except Exception as exc:  # pyogrio's DataSourceError and friends: any read failure names the file
        raise _problem("file", path, f"cannot be read ({exc})") from None
    fields = list(meta.get("fields", []))
    geoms = shapely.from_wkb(geometry)
    out = []
    for k, geom in enumerate(geoms):
        label = _feature_label(k, None if fids is None else int(fids[k]))
        props = {name: column[k] for name, column in zip(fields, field_data)}
        out.append(Feature(_polygons(geom, path, label), props, label))
    return out, meta.get("crs") or None


def read_footprints(path: str) -> tuple[list[Feature], str | None]:
    """(features, the CRS the file names or None) of a footprint file; none is an error."""
    reader = read_geojson if Path(path).suffix.lower() in GEOJSON_SUFFIXES else read_ogr
    features, crs = reader(path)
    if not features:
        raise _problem("file", path, "holds no footprint")
    return features, crs


def to_case_frame(features: list[Feature], crs: str | None, site, path: str) -> list[Feature]:
    """The features with their polygons in the case frame [m]: coordinates in the site CRS (``crs`` None or the
    site's) shifted by the origin (``SiteFrame.to_case``), those in another CRS reprojected first
    (``SiteFrame.from_crs``); without a site (``site`` None) the case frame's own, and a ``crs`` is an error."""
    import shapely

    if site is None:
        if crs is not None:
            raise _problem("file", path, f"its coordinates are in {crs}, but the case has no [site] to place them "
                           "in the case frame: give the case a [site] (crs and origin)")
        return features
    if crs is None or _same_crs(crs, site.crs, path):
        move = site.to_case
    else:
        def move(xy: np.ndarray) -> np.ndarray:
            return site.from_crs(xy, crs)
    return [Feature(tuple(shapely.transform(p, move) for p in f.polygons), f.properties, f.label) for f in features]


def _same_crs(crs: str, site_crs, path: str) -> bool:
    from pyproj import CRS
    from pyproj.exceptions import CRSError

    try:
        return CRS.from_user_input(crs).equals(site_crs, ignore_axis_order=True)
    except CRSError as exc:
        raise _problem("file", path, f"its CRS {crs!r} is not one pyproj knows ({exc})") from None


def _positive_height(value) -> float | None:
    """A height [m] from a property value (a number, or a string holding one), None unless finite and > 0."""
    if isinstance(value, bool):
        return None
    try:
        h = float(value)
    except (TypeError, ValueError):
        return None
    return h if math.isfinite(h) and h > 0.0 else None


def building_heights(features: list[Feature], model, path: str) -> list[float]:
    """Each feature's height above the ground [m]: the wall's ``height``, or its ``height_property``
    (missing, not a number or not > 0: an error naming height_property and the feature)."""
    if model.height_property is None:
        return [float(model.height)] * len(features)
    out = []
    for f in features:
        h = _positive_height(f.properties.get(model.height_property))
        if h is None:
            got = f.properties.get(model.height_property)
            raise _problem("height_property", path, f"{f.label} has "
                           + (f"no property {model.height_property!r}" if model.height_property not in f.properties
                              else f"{model.height_property} = {got!r}, not a height in m > 0"))
        out.append(h)
    return out


def building_names(features: list[Feature], model, path: str) -> list[str]:
    """Each feature's part name "<wall name>/<value>" from the ``name_property`` (missing, not a file name or
    a value another feature has: an error naming name_property and the feature); [] without one."""
    import re

    from floodsph.config.schema import GAUGE_NAME_PATTERN  # the schema imports the shapes where it checks walls

    if model.name_property is None:
        return []
    seen: dict[str, str] = {}
    for f in features:
        value = f.properties.get(model.name_property)
        if value is None:
            raise _problem("name_property", path, f"{f.label} has no property {model.name_property!r}")
        text = str(int(value)) if isinstance(value, float) and value.is_integer() else str(value)
        if not re.match(GAUGE_NAME_PATTERN, text):
            raise _problem("name_property", path, f"{f.label} has {model.name_property} = {value!r}: a building's "
                           "name names its force CSV, so only letters, digits, _ . + - (no spaces)")
        if text in seen:
            raise _problem("name_property", path, f"{f.label} and {seen[text]} have the same {model.name_property} "
                           f"{text!r}: each building needs its own name")
        seen[text] = f.label
    return [f"{model.name}/{n}" for n in seen]


def lattice_columns(polygon, origin, dx: float) -> np.ndarray:
    """The (x, y) [m] of the global lattice columns origin + (i + ½)·dx strictly inside ``polygon``, (n, 2)."""
    import shapely

    x0, y0, x1, y1 = polygon.bounds
    axes = [origin[a] + (np.arange(math.floor((lo - origin[a]) / dx - 0.5), math.ceil((hi - origin[a]) / dx)) + 0.5)
            * dx for a, (lo, hi) in enumerate(((x0, x1), (y0, y1)))]
    gx, gy = np.meshgrid(*axes, indexing="ij")
    xy = np.column_stack([gx.ravel(), gy.ravel()])
    return xy[shapely.contains_xy(polygon, xy[:, 0], xy[:, 1])]


def ground_range(polygon, ground, dx: float, origin) -> tuple[float, float]:
    """(lowest, highest) ground z [m] under ``polygon``: ``ground`` sampled at the lattice columns inside it and
    along its rings every dx (shapely.segmentize); NaN, NaN where no terrain lies under it."""
    import shapely

    ring = shapely.get_coordinates(shapely.segmentize(polygon.boundary, dx))
    z = ground(np.concatenate([lattice_columns(polygon, origin, dx), ring]))
    if np.isnan(z).all():
        return math.nan, math.nan
    return float(np.nanmin(z)), float(np.nanmax(z))


def lattice_levels(base: float, top: float, oz: float, dx: float) -> np.ndarray:
    """The heights oz + (k + ½)·dx [m] of the global lattice strictly between ``base`` and ``top``."""
    tol = TOL * dx
    k0 = math.ceil((base + tol - oz) / dx - 0.5)
    k1 = math.floor((top - tol - oz) / dx - 0.5)
    return oz + (np.arange(k0, k1 + 1) + 0.5) * dx


def prism_wall(prism: Prism, origin, dx: float, band: float) -> np.ndarray:
    """Wall particles [m] of one prism: the global lattice points origin + (i + ½)·dx strictly inside it within
    ``band`` (+ 1e-6·dx) of a side face (every height of a column that near its outline) or of the roof."""
    import shapely

    xy = lattice_columns(prism.polygon, origin, dx)
    z = lattice_levels(prism.base, prism.top, origin[2], dx)
    reach = band + TOL * dx
    side = shapely.distance(prism.polygon.boundary, shapely.points(xy)) <= reach
    roof = z[z >= prism.top - reach]
    cols = [np.column_stack([np.repeat(xy[side], len(z), axis=0), np.tile(z, int(side.sum()))]),
            np.column_stack([np.repeat(xy[~side], len(roof), axis=0), np.tile(roof, int((~side).sum()))])]
    return np.concatenate(cols)


@register_wall("footprints")
class FootprintsWall(WallShape):
    """Buildings from a footprint file (module docstring): the lattice points of each polygon's prism within
    ``layers``·dx of its sides or roof; ghosts mirrored through the nearest side (along the outward normal in
    x–y of the nearest outline point) or up through the roof; each building a named part with a
    ``name_property``."""

    joins_by_distance = True

    # ---------------------------------------------------------------- the file, read once per shape

    @cached_property
    def _features(self) -> list[Feature]:
        path = self.model.file
        features, crs = read_footprints(path)
        return to_case_frame(features, crs, self.lattice.site, path)

    @cached_property
    def part_names(self) -> list[str]:
        """The building names "<wall name>/<value>" in file order ([] without ``name_property``)."""
        return building_names(self._features, self.model, self.model.file)

    @cached_property
    def prisms(self) -> list[Prism]:
        """Every footprint polygon extruded (module docstring), in file order."""
        m, lat, path = self.model, self.lattice, self.model.file
        if lat.ground is None and m.base is None:
            raise CaseConfigError([("base", f"required without a terrain wall: the height z [m] the buildings of "
                                    f"{path} stand on (their roofs are at base + height)")])
        if lat.ground is not None and m.base is not None:
            raise CaseConfigError([("base", f"the buildings of {path} stand on the case's terrain (from its lowest "
                                    "ground under each, less the wall layers, to its highest plus the height): "
                                    "leave base out")])
        heights = building_heights(self._features, m, path)
        _ = self.part_names  # the names are checked with the heights, before any geometry
        out = []
        for b, (f, h) in enumerate(zip(self._features, heights)):
            for poly in f.polygons:
                if lat.ground is None:
                    out.append(Prism(poly, float(m.base), float(m.base) + h, b))
                    continue
                low, high = ground_range(poly, lat.ground, lat.dx, lat.origin)
                if math.isnan(low):
                    raise _problem("file", path, f"{f.label} stands where no terrain lies: the terrain must reach "
                                   "under every footprint")
                out.append(Prism(poly, low - self.band, high + h, b))
        return out

    @cached_property
    def _tree(self):
        from shapely import STRtree

        return STRtree([p.polygon for p in self.prisms])

    @cached_property
    def _boundaries(self) -> np.ndarray:
        return np.array([p.polygon.boundary for p in self.prisms], dtype=object)

    @cached_property
    def _base_top(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([p.base for p in self.prisms]), np.array([p.top for p in self.prisms]))

    # ---------------------------------------------------------------- look-ups over many points

    def _containing(self, xy: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(point index, prism index) of every pair of a point (x, y) strictly inside a prism's outline (STRtree)."""
        import shapely

        if len(xy) == 0:
            return np.zeros(0, np.int64), np.zeros(0, np.int64)
        pts, poly = self._tree.query(shapely.points(xy), predicate="within")
        return pts.astype(np.int64), poly.astype(np.int64)

    def _owner(self, xy: np.ndarray) -> np.ndarray:
        """Index of the prism whose outline holds each point (x, y), or, outside every one, the nearest."""
        import shapely

        unset = len(self.prisms)
        owner = np.full(len(xy), unset, np.int64)
        pts, poly = self._containing(xy)
        np.minimum.at(owner, pts, poly)  # the first prism listed where outlines overlap
        out = np.flatnonzero(owner == unset)
        if len(out):
            near = self._tree.query_nearest(shapely.points(xy[out]), all_matches=False)
            owner[out[near[0]]] = near[1]
        return owner

    def _depths(self, pos: np.ndarray, owner: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(distance [m] in x–y to the outline, distance below the roof) of points ``pos`` in prisms ``owner``."""
        import shapely

        side = shapely.distance(self._boundaries[owner], shapely.points(pos[:, :2]))
        return side, self._base_top[1][owner] - pos[:, 2]

    def _inside(self, pos: np.ndarray, band: float | None) -> np.ndarray:
        """Mask of points strictly inside a prism (shrunk by 1e-6·dx), and, given ``band``, within it of a side
        or the roof."""
        tol = TOL * self.lattice.dx
        pts, k = self._containing(pos[:, :2])
        side, below_roof = self._depths(pos[pts], k)
        ok = (side > tol) & (below_roof > tol) & (pos[pts, 2] > self._base_top[0][k] + tol)
        if band is not None:
            ok &= (side < band + tol) | (below_roof < band + tol)
        out = np.zeros(len(pos), bool)
        out[pts[ok]] = True
        return out

    # ---------------------------------------------------------------- the WallShape interface

    def positions(self) -> np.ndarray:
        lat = self.lattice
        pos = np.concatenate([prism_wall(p, lat.origin, lat.dx, self.band) for p in self.prisms] + [np.zeros((0, 3))])
        # a point of two overlapping outlines once (the lattice indices are integers)
        index = np.rint((pos - np.asarray(lat.origin)) / lat.dx - 0.5).astype(np.int64)
        return pos[np.sort(np.unique(index, axis=0, return_index=True)[1])]

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        """dx³: the particles are the global lattice's."""
        return np.full(len(pos), self.lattice.dx ** 3)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(x_g, n): x_g = x_w + 2 d n through the nearest face — the roof (n = e_z, d its height above the
        particle) or the side, n the outward normal (q − x)/|q − x| in x–y at the nearest outline point q, so
        x_g = 2q − x in x–y."""
        import shapely

        owner = self._owner(pos[:, :2])
        side, below_roof = self._depths(pos, owner)
        n = np.zeros_like(pos)
        g = pos.copy()
        roof = below_roof <= side
        n[roof, 2] = 1.0
        g[roof, 2] = pos[roof, 2] + 2.0 * below_roof[roof]
        s = np.flatnonzero(~roof)
        if len(s):
            lines = shapely.shortest_line(shapely.points(pos[s, :2]), self._boundaries[owner[s]])
            q = shapely.get_coordinates(lines).reshape(len(s), 2, 2)[:, 1]
            out = q - pos[s, :2]
            n[s, :2] = out / np.maximum(np.linalg.norm(out, axis=1), 1e-300)[:, None]
            g[s, :2] = 2.0 * q - pos[s, :2]
        return g, n

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        return self._inside(pos, self.band)

    def solid_mask(self, pos: np.ndarray) -> np.ndarray:
        """Inside any prism: its band and the building's inside."""
        return self._inside(pos, None)

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """The roof z [m] over points inside an outline (the highest where outlines overlap), NaN elsewhere."""
        out = np.full(len(xy), -np.inf)
        pts, k = self._containing(np.asarray(xy, float))
        np.maximum.at(out, pts, self._base_top[1][k])
        return np.where(np.isfinite(out), out, np.nan)

    def band_bounds(self) -> tuple[list[float], list[float]]:
        import shapely

        x0, y0, x1, y1 = shapely.total_bounds([p.polygon for p in self.prisms])
        base, top = self._base_top
        return [float(x0), float(y0), float(base.min())], [float(x1), float(y1), float(top.max())]

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """Σ over the prisms of [ring area × (top − bottom) + core area × layers·dx] / dx³: the ring is the outline's
        area within layers·dx of its rings (area − area of polygon.buffer(−layers·dx)), from its bottom (its base,
        or on a terrain the mean ground along its outline: below it the terrain's particles stand, and the builder
        keeps one of two walls' particles where they meet) to its roof; the core, the rest, under the roof."""
        dx, band, ground = self.lattice.dx, self.band, self.lattice.ground
        count = 0.0
        for p in self.prisms:
            core = p.polygon.buffer(-band).area
            bottom = p.base
            if ground is not None:  # under the ground the terrain's layers are there: where walls meet, one is kept
                import shapely

                z = ground(shapely.get_coordinates(shapely.segmentize(p.polygon.exterior, dx)))
                bottom = max(p.base, float(np.nanmean(z)))
            count += ((p.polygon.area - core) * (p.top - bottom) + core * band) / dx**3
        return (count,)

    def outlines(self) -> list[tuple[str, object]]:
        """Each prism's outline, named by its building ("<wall name>/<value>"), else "<wall name>/<k>" (k its
        feature's index in the file) or, for an unnamed wall, "footprints/<k>"."""
        names = self.part_names
        stem = self.model.name or "footprints"
        return [(names[p.building] if names else f"{stem}/{p.building}", p.polygon) for p in self.prisms]

    def parts(self, pos: np.ndarray) -> tuple[list[str], np.ndarray]:
        """The buildings (``name_property``) and each particle's: that of the prism holding (or nearest) it."""
        if not self.part_names:
            return super().parts(pos)
        building = np.array([p.building for p in self.prisms], np.int64)
        return list(self.part_names), building[self._owner(pos[:, :2])]
