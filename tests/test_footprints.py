"""Footprint walls ([[wall]] shape = "footprints"): buildings extruded from footprint polygons on a flat bed and
on a terrain, their particles, ghosts, parts, the site CRS, bad inputs, and the per-building forces."""

from __future__ import annotations

import json

import numpy as np
import pytest
from matplotlib.path import Path as MplPath

from floodsph.case.build import build_case
from floodsph.case.shapes import wall_shape
from floodsph.case.shapes.base import Lattice
from floodsph.case.shapes.footprints import FootprintsWall
from floodsph.case.site import SiteFrame
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import validate_config
from floodsph.config.schema import WallFootprints
from floodsph.output.gauges import read_gauge_csv

DX, LAYERS = 0.02, 3
BAND = DX * LAYERS
#: the outlines [m] of the test buildings, each a list of rings (the first the outline, then its holes)
RINGS = {
    "A": [[(0.2, 0.2), (0.5, 0.2), (0.5, 0.6), (0.2, 0.6)]],
    "B": [[(0.2, 0.8), (0.6, 0.8), (0.6, 1.2), (0.2, 1.2)]],
    # an L with a courtyard 0.2 × 0.4 m in its long leg
    "C": [[(0.8, 0.2), (1.6, 0.2), (1.6, 0.6), (1.2, 0.6), (1.2, 1.2), (0.8, 1.2)],
          [(0.9, 0.3), (1.1, 0.3), (1.1, 0.7), (0.9, 0.7)]],
}
HEIGHTS = {"A": 0.3, "B": 0.2, "C": 0.4}


def _feature(name: str, rings, **props) -> dict:
    coords = [[list(p) for p in ring] + [list(ring[0])] for ring in rings]
    return {"type": "Feature", "properties": {"id": name, **props}, "geometry": {"type": "Polygon", "coordinates": coords}}


def _write(path, features: list[dict], crs: str | None = None) -> str:
    data = {"type": "FeatureCollection", "features": features}
    if crs is not None:
        data["crs"] = {"type": "name", "properties": {"name": crs}}
    path.write_text(json.dumps(data), encoding="utf-8")
    return str(path)


def _buildings(tmp_path, names=("A", "B", "C"), **change) -> str:
    return _write(tmp_path / "buildings.geojson", [_feature(n, RINGS[n], height=HEIGHTS[n]) for n in names], **change)


def _wall(file: str, lattice: Lattice, **fields) -> FootprintsWall:
    model = WallFootprints(**{"shape": "footprints", "name": "b", "file": file, "height_property": "height",
                              "name_property": "id", **fields})
    return FootprintsWall(model, lattice, LAYERS)


def _flat(origin=(0.0, 0.0, -0.1), **kw) -> Lattice:
    return Lattice(DX, origin, "lattice", **kw)


def _ring_distance(xy: np.ndarray, rings) -> np.ndarray:
    """Brute force: the distance [m] of points (n, 2) to the nearest segment of any ring."""
    best = np.full(len(xy), np.inf)
    for ring in rings:
        v = np.asarray(ring + [ring[0]], float)
        for a, b in zip(v[:-1], v[1:]):
            t = np.clip(((xy - a) @ (b - a)) / ((b - a) @ (b - a)), 0.0, 1.0)
            best = np.minimum(best, np.linalg.norm(xy - (a + t[:, None] * (b - a)), axis=1))
    return best


def _inside_rings(xy: np.ndarray, rings) -> np.ndarray:
    """Brute force: inside the outline and outside every hole (matplotlib's point-in-polygon)."""
    inside = MplPath(np.asarray(rings[0])).contains_points(xy)
    for hole in rings[1:]:
        inside &= ~MplPath(np.asarray(hole)).contains_points(xy)
    return inside


def _expected_flat(name: str, base: float) -> np.ndarray:
    """Brute force over the global lattice: the points strictly inside building ``name`` standing on ``base``
    within layers·dx of a side face or of the roof, sorted."""
    rings, top = RINGS[name], base + HEIGHTS[name]
    i = np.arange(0, 100)
    x, y, z = np.meshgrid((i + 0.5) * DX, (i + 0.5) * DX, -0.1 + (i[:40] + 0.5) * DX, indexing="ij")
    pts = np.column_stack([x.ravel(), y.ravel(), z.ravel()])
    inside = _inside_rings(pts[:, :2], rings) & (pts[:, 2] > base) & (pts[:, 2] < top)
    near = (_ring_distance(pts[:, :2], rings) <= BAND + 1e-9) | (top - pts[:, 2] <= BAND + 1e-9)
    return _sorted(pts[inside & near])


def _sorted(pts: np.ndarray) -> np.ndarray:
    return pts[np.lexsort(pts.T[::-1])]


def test_every_lattice_point_within_layers_dx_of_a_side_or_the_roof_of_a_building_is_a_particle_and_no_other(
        tmp_path):
    """On a flat bed (base = 0): the particles of each building are exactly the global lattice points
    strictly inside its prism within layers·dx of one of its side faces (the courtyard's included) or of its
    roof, found by brute force (matplotlib's point-in-polygon, the distance to every segment)."""
    for name in RINGS:
        wall = _wall(_buildings(tmp_path, (name,)), _flat(), base=0.0)
        np.testing.assert_allclose(_sorted(wall.positions()), _expected_flat(name, 0.0), atol=1e-12)


def test_no_particle_stands_in_the_open_courtyard_and_its_walls_are_there_to_the_roof(tmp_path):
    """The L's hole is kept: no particle inside the courtyard, and its four walls have particles at every
    height from the bed to the roof, within layers·dx of the hole's ring."""
    wall = _wall(_buildings(tmp_path, ("C",)), _flat(), base=0.0)
    pos = wall.positions()
    hole = RINGS["C"][1]
    assert not MplPath(np.asarray(hole)).contains_points(pos[:, :2]).any()
    courtyard_wall = pos[_ring_distance(pos[:, :2], [hole]) < BAND]
    levels = np.unique(np.round(courtyard_wall[:, 2], 9))
    np.testing.assert_allclose(levels, np.arange(0.01, 0.4, DX), atol=1e-9)  # z = -0.1 + (k + ½)·dx in (0, 0.4)
    assert np.isnan(wall.bed_height(np.array([[1.0, 0.5]])))[0]  # open to the sky


def test_budget_count_is_within_ten_percent_of_the_particles_made(tmp_path):
    wall = _wall(_buildings(tmp_path), _flat(), base=0.0)
    assert sum(wall.budget_counts([wall])) == pytest.approx(len(wall.positions()), rel=0.1)


def test_ghosts_mirror_each_particle_through_the_nearest_side_or_up_through_the_roof(tmp_path):
    """Building A, a box: each ghost is the particle mirrored through its nearest face (the block's rule,
    analytically), with the face's outward normal; none lies in the solid."""
    wall = _wall(_buildings(tmp_path, ("A",)), _flat(), base=0.0)
    pos = wall.positions()
    g, n = wall.ghosts(pos)
    # the distances to the faces x = 0.2, y = 0.2, x = 0.5, y = 0.6 and the roof z = 0.3, and their normals
    faces = np.column_stack([pos[:, 0] - 0.2, pos[:, 1] - 0.2, 0.5 - pos[:, 0], 0.6 - pos[:, 1], 0.3 - pos[:, 2]])
    normals = np.array([[-1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    nearest = np.argmin(faces, axis=1)
    d = faces.min(axis=1)
    alone = np.sort(faces, axis=1)[:, 1] - d > 1e-9  # at an edge two faces are as near: either will do
    np.testing.assert_allclose(n[alone], normals[nearest[alone]], atol=1e-12)
    np.testing.assert_allclose(g[alone], pos[alone] + 2.0 * d[alone, None] * normals[nearest[alone]], atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(g - pos, axis=1), 2.0 * d, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    assert not wall.solid_mask(g).any()
    assert wall.band_mask(pos).all() and wall.solid_mask(pos).all()


def test_each_particle_belongs_to_the_building_whose_outline_holds_it_and_the_roofs_are_the_bed(tmp_path):
    wall = _wall(_buildings(tmp_path), _flat(), base=0.0)
    pos = wall.positions()
    names, index = wall.parts(pos)
    assert names == ["b/A", "b/B", "b/C"]
    for k, name in enumerate("ABC"):
        assert _inside_rings(pos[index == k, :2], RINGS[name]).all()
    assert (index >= 0).all()
    bed = wall.bed_height(np.array([[0.3, 0.3], [0.4, 1.0], [1.4, 0.4], [0.7, 0.7]]))
    np.testing.assert_allclose(bed[:3], [0.3, 0.2, 0.4])
    assert np.isnan(bed[3])


def test_without_a_name_property_a_footprint_wall_has_no_parts(tmp_path):
    wall = _wall(_buildings(tmp_path), _flat(), base=0.0, name_property=None)
    names, index = wall.parts(wall.positions())
    assert names == [] and (index == -1).all()


def test_on_a_terrain_a_building_runs_from_its_lowest_ground_less_the_layers_to_its_highest_plus_its_height(
        tmp_path):
    """A fake terrain z = 0.1 x (Lattice.ground): building A (x ∈ [0.2, 0.5]) stands from 0.02 − layers·dx
    to 0.05 + 0.3 m; its particles all lie in that prism; its inside, away from the sides, has particles
    only under the roof (the floor is the terrain's), and outside the terrain a footprint is refused."""
    def ground(xy):
        return np.where(xy[:, 0] < 0.7, 0.1 * xy[:, 0], np.nan)

    wall = _wall(_buildings(tmp_path, ("A",)), _flat(ground=ground))
    (prism,) = wall.prisms
    assert prism.base == pytest.approx(0.02 - BAND) and prism.top == pytest.approx(0.05 + 0.3)
    pos = wall.positions()
    assert pos[:, 2].min() > prism.base and pos[:, 2].max() < prism.top
    core = _ring_distance(pos[:, :2], RINGS["A"]) > BAND
    assert core.any() and (prism.top - pos[core, 2] <= BAND + 1e-9).all()
    assert pos[:, 2].min() < 0.02 - BAND + DX  # reaching layers·dx into the ground
    with pytest.raises(CaseConfigError) as err:
        _wall(_buildings(tmp_path, ("C",)), _flat(ground=ground)).prisms
    assert err.value.problems[0][0] == "file" and "no terrain" in err.value.problems[0][1]
    with pytest.raises(CaseConfigError) as err:
        _wall(_buildings(tmp_path, ("A",)), _flat(ground=ground), base=0.0).prisms
    assert err.value.problems[0][0] == "base"


def test_footprints_in_the_site_crs_or_reprojected_from_another_land_on_the_same_case_frame_outline(tmp_path):
    """[site] EPSG:32633 with its origin at (500000, 5000000): an outline given in the site CRS without a crs
    member is shifted by the origin; the same outline given in WGS84 longitude/latitude with a crs member is
    reprojected there (pyproj); the two agree to 1 mm; without [site] a file naming a CRS is refused."""
    from pyproj import Transformer

    site = SiteFrame("EPSG:32633", (500000.0, 5000000.0, 0.0))
    case_ring = RINGS["A"][0]
    utm = [(500000.0 + x, 5000000.0 + y) for x, y in case_ring]
    to_lonlat = Transformer.from_crs("EPSG:32633", "EPSG:4326", always_xy=True)
    lonlat = [to_lonlat.transform(e, n) for e, n in utm]
    in_site = _wall(_write(tmp_path / "utm.geojson", [_feature("A", [utm], height=0.3)]), _flat(site=site), base=0.0)
    in_wgs84 = _wall(_write(tmp_path / "ll.geojson", [_feature("A", [lonlat], height=0.3)], crs="EPSG:4326"),
                     _flat(site=site), base=0.0)
    for wall in (in_site, in_wgs84):
        coords = np.asarray(wall.prisms[0].polygon.exterior.coords)[:-1]
        np.testing.assert_allclose(coords, case_ring, atol=1e-3)
    with pytest.raises(CaseConfigError) as err:
        _wall(str(tmp_path / "ll.geojson"), _flat(), base=0.0).prisms
    assert err.value.problems[0][0] == "file" and "[site]" in err.value.problems[0][1]


def test_a_geopackage_in_the_site_crs_read_through_pyogrio_gives_the_outlines_and_properties_of_the_geojson(
        tmp_path):
    """Where pyogrio is installed: the three buildings written to a GeoPackage in the site CRS (EPSG:32633,
    origin (500000, 5000000)) make the same particles and parts as the GeoJSON in the case frame."""
    pyogrio = pytest.importorskip("pyogrio")
    import shapely
    from shapely.geometry import Polygon

    polygons = [Polygon([(500000.0 + x, 5000000.0 + y) for x, y in RINGS[n][0]],
                        [[(500000.0 + x, 5000000.0 + y) for x, y in hole] for hole in RINGS[n][1:]]) for n in RINGS]
    gpkg = str(tmp_path / "buildings.gpkg")
    pyogrio.raw.write(gpkg, shapely.to_wkb(polygons), [np.array(list(RINGS)), np.array([HEIGHTS[n] for n in RINGS])],
                      ["id", "height"], geometry_type="Polygon", crs="EPSG:32633")
    site = SiteFrame("EPSG:32633", (500000.0, 5000000.0, 0.0))
    from_gpkg = _wall(gpkg, _flat(site=site), base=0.0)
    from_geojson = _wall(_buildings(tmp_path), _flat(), base=0.0)
    pos = from_gpkg.positions()
    np.testing.assert_allclose(_sorted(pos), _sorted(from_geojson.positions()), atol=1e-9)
    assert from_gpkg.parts(pos)[0] == ["b/A", "b/B", "b/C"]


# ------------------------------------------------------------------------------------------- in a case


def _case(file: str, **wall) -> dict:
    """A 3D tank 2 × 1.4 m, its floor at z = 0, the buildings standing on it, water against A and B."""
    return {
        "case": {"name": "footprints"},
        "domain": {"min": [-0.2, -0.2, -0.2], "max": [2.2, 1.6, 0.6]},
        "particles": {"dx": 0.05},
        "time": {"t_end": 0.004, "output_interval": 0.004, "gauge_interval": 0.002},
        "fluid": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.2, 1.4, 0.15], "hydrostatic": True}],
        "wall": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [2.0, 1.4, 0.5]},
                 {"shape": "footprints", "name": "b", "file": file, "height_property": "height",
                  "name_property": "id", "base": 0.0, **wall}],
        "output": {"vtk": False, "hdf5": False},
    }


@pytest.mark.parametrize("change, field, words", [
    ({"height_property": None}, "wall[1].height", "either height"),
    ({"height": 0.3}, "wall[1].height", "not both"),
    ({"name": None}, "wall[1].name_property", "give the wall a name"),
    ({"base": None}, "wall[1].base", "required without a terrain wall"),
    ({"height_property": "storeys"}, "wall[1].height_property", "no property 'storeys'"),
])
def test_bad_footprint_entries_are_refused_naming_the_field(tmp_path, change, field, words):
    case = _case(_buildings(tmp_path))
    case["wall"][1] = {k: v for k, v in {**case["wall"][1], **change}.items() if v is not None}
    with pytest.raises(CaseConfigError) as err:
        validate_config(case)
    assert any(p == field and words in m for p, m in err.value.problems), err.value.problems


@pytest.mark.parametrize("features, field, words", [
    ([_feature("A", RINGS["A"], height=0.3), _feature("B", RINGS["B"])], "wall[1].height_property",
     "feature 1 has no"),
    ([_feature("A", RINGS["A"], height=-1.0)], "wall[1].height_property", "not a height"),
    ([_feature("A", RINGS["A"], height=0.3), _feature("A", RINGS["B"], height=0.3)], "wall[1].name_property",
     "the same id 'A'"),
    ([_feature("A B", RINGS["A"], height=0.3)], "wall[1].name_property", "no spaces"),
    ([{"type": "Feature", "properties": {"id": "P", "height": 1.0},
       "geometry": {"type": "Point", "coordinates": [0.5, 0.5]}}], "wall[1].file", "not a Polygon"),
])
def test_bad_footprints_in_the_file_are_refused_naming_the_field_the_feature_and_the_file(tmp_path, features, field,
                                                                                          words):
    file = _write(tmp_path / "bad.geojson", features)
    with pytest.raises(CaseConfigError) as err:
        validate_config(_case(file))
    assert any(p == field and words in m and file in m for p, m in err.value.problems), err.value.problems


def test_a_footprint_file_other_than_geojson_without_pyogrio_is_refused_naming_file(tmp_path, monkeypatch):
    """A Shapefile where pyogrio cannot be imported (it is made so here, installed or not)."""
    import sys

    monkeypatch.setitem(sys.modules, "pyogrio", None)  # import pyogrio then raises ImportError
    monkeypatch.setitem(sys.modules, "pyogrio.raw", None)
    shp = tmp_path / "buildings.shp"
    shp.write_bytes(b"")
    with pytest.raises(CaseConfigError) as err:
        validate_config(_case(str(shp)))
    assert any(p == "wall[1].file" and "pyogrio" in m and str(shp) in m for p, m in err.value.problems), \
        err.value.problems


def test_per_building_forces_need_a_footprint_wall_with_named_buildings(tmp_path):
    case = _case(_buildings(tmp_path), name_property=None)
    case["force"] = [{"name": "each", "walls": ["b/*"]}]
    with pytest.raises(CaseConfigError) as err:
        validate_config(case)
    assert any(p == "force[0].walls[0]" and "no named parts" in m for p, m in err.value.problems)
    case = _case(_buildings(tmp_path))
    case["wall"][0]["name"] = "street"
    for forces, where, words in ([[{"name": "x", "walls": ["b/*", "street"]}], "force[0].walls[0]", "of its own"],
                                 [[{"name": "x", "walls": ["b/*"]}, {"name": "y", "walls": ["b/*"]}],
                                  "force[1].walls[0]", "also listed by force[0]"],
                                 [[{"name": "x", "walls": ["c/*"]}], "force[0].walls[0]", "not the name"]):
        case["force"] = forces
        with pytest.raises(CaseConfigError) as err:
            validate_config(case)
        assert any(p == where and words in m for p, m in err.value.problems), err.value.problems


def test_the_case_records_each_wall_particle_s_building(tmp_path):
    """build_case: part_names lists the buildings; each wall particle of the footprint wall has the index of the
    building whose outline holds it, the plate's none."""
    case = build_case(validate_config(_case(_buildings(tmp_path))))
    assert case.part_names == ["b/A", "b/B", "b/C"]
    p = case.particles
    wall = np.flatnonzero(case.wall_owner[p.ident[: p.n]] == 1)
    part = case.wall_part[p.ident[wall]]
    assert (part >= 0).all() and (case.wall_part[case.wall_owner == 0] == -1).all()
    for k, name in enumerate("ABC"):
        assert _inside_rings(p.pos[wall[part == k], :2], RINGS[name]).all()
    assert wall_shape(case.config, 1).band_bounds()[1][2] == pytest.approx(0.4)


def test_per_building_force_csvs_sum_to_the_force_on_the_whole_footprint_wall(tmp_path):
    """Water against A and B for a few steps: a [[force]] with walls = ["b/*"] writes forces/b/<id>.csv for
    each building, whose sum is the force a [[force]] on the whole wall "b" records, row by row to
    round-off; summary.json lists each building's peaks under its name."""
    from tests.test_loads import run_case_config

    case = _case(_buildings(tmp_path))
    case["force"] = [{"name": "each", "walls": ["b/*"]}, {"name": "whole", "walls": ["b"]}]
    summary, run_dir = run_case_config(validate_config(case), tmp_path / "run")
    whole = read_gauge_csv(run_dir / "forces" / "whole.csv")[1]
    parts = [read_gauge_csv(run_dir / "forces" / "b" / f"{n}.csv")[1] for n in "ABC"]
    assert not (run_dir / "forces" / "each.csv").exists()
    for cols in (("fx_n", "fy_n", "fz_n"), ("mx_nm", "my_nm", "mz_nm")):
        # round-off: the sums over thousands of particles differ in their order only (and the CSVs keep 10 digits)
        scale = np.max([np.abs(whole[c]) for c in cols], axis=0)
        for c in cols:
            assert np.all(np.abs(sum(p[c] for p in parts) - whole[c]) <= 1e-9 * scale), c
    # the water, 0.15 m deep against A's and B's faces x = 0.2 (0.4 m wide each), pushes each along +x by about
    # ½ ρ g H² × 0.4 m = 44 N (37 N at this coarse dx), C, far from it, not at all
    a, b, c = (p["fx_n"][-1] for p in parts)
    assert a > 30.0 and b == pytest.approx(a, rel=0.02) and c == 0.0
    assert set(summary["forces"]) == {"whole", "b/A", "b/B", "b/C"}
    assert summary["forces"]["b/A"]["csv"] == "forces/b/A.csv"
