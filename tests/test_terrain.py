"""Terrain walls (issue 33, geometry from files): [[wall]] shape = "terrain" (3D, a DEM's bilinear surface) and
shape = "profile" (2D, a bed from a CSV or a transect across a DEM), their columns of particles, georeferencing
through [site] and the refusals of bad data, each naming its field."""

from __future__ import annotations

import math

import numpy as np
import pytest
import rasterio
from pyproj import Transformer
from rasterio.crs import CRS
from rasterio.transform import Affine
from shapely.geometry import LineString, Point

from floodsph.budget import particle_estimate
from floodsph.case.build import build_case
from floodsph.case.shapes import wall_shapes
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import load_case_config
from floodsph.particles import KIND_WALL

from cli_runner import run_cli

DX = 0.05  #: particle spacing of the 3D cases [m]
CELL = 0.1  #: DEM cell [m]
CELLS = 12  #: DEM cells per axis: 1.2 m × 1.2 m
WEST, SOUTH = 530000.0, 180000.0  #: the DEM's lower-left corner in EPSG:27700 (British National Grid) [m]
KERB_X, KERB_H = 0.6, 0.2  #: the kerb: cells east of x = 0.6 m stand 0.2 m (4 dx) higher
FLAT_BOUND = math.sqrt(3.0) / 2.0  #: a flat lattice's surface lies at most √3/2·dx from its top layer (a cell corner)
#: a steep face standing over a column's centre lies up to √(1 + ¼)·dx from the particles (a dx across to the
#: high column, up to ½dx up or down its stack): the bound of a kerb's face, whose particles the stack test
#: (test_a_kerb_face_has_no_hole_and_no_doubled_particle) checks one by one
FACE_BOUND = math.sqrt(5.0) / 2.0


def north_up(west, north, cell):
    """The affine transform of a north-up raster whose top-left corner is (west, north) [m], cells ``cell``."""
    return Affine(cell, 0.0, west, 0.0, -cell, north)


def tilt(e, n):
    """The tilted plane's elevation [m] at (E, N) [m]: 5 m + 0.1 (E − WEST) + 0.05 (N − SOUTH)."""
    return 5.0 + 0.1 * (np.asarray(e) - WEST) + 0.05 * (np.asarray(n) - SOUTH)


def centres(cell=CELL):
    """(E, N) [m] of the cell centres of a DEM of 1.2 m × 1.2 m, rows north first (the raster's order)."""
    k = np.arange(round(CELLS * CELL / cell))
    return np.meshgrid(WEST + (k + 0.5) * cell, SOUTH + CELLS * CELL - (k + 0.5) * cell)


def kerb_rows(e, n):
    """The kerb DEM's elevation [m]: 5 m west of the kerb, 5.2 m east of it."""
    return np.where(e - WEST > KERB_X, 5.0 + KERB_H, 5.0)


def write_dem(path, z, crs="EPSG:27700", nodata=None, transform=None, cell=CELL):
    """Write elevations ``z`` (rows north first) [m] to ``path`` (GeoTIFF, or an ESRI ASCII grid for .asc), in
    float64 so that the checks of the geometry can be exact to rounding."""
    kw = dict(driver="AAIGrid" if str(path).endswith(".asc") else "GTiff", width=z.shape[1], height=z.shape[0],
              count=1, dtype="float64", transform=transform or north_up(WEST, SOUTH + CELLS * CELL, cell))
    if crs is not None:
        kw["crs"] = crs
    if nodata is not None:
        kw["nodata"] = nodata
    with rasterio.open(path, "w", **kw) as dst:
        dst.write(np.asarray(z, "float64"), 1)
    return path


def case_3d(tmp_path, dem, site=True, window=None, fluid=((0.1, 0.1, 0.0), (0.5, 0.5, 0.2)), z0=5.0,
            domain=((0.0, 0.0, -0.4), (1.2, 1.2, 0.8))):
    """Write and load a 3D case: a terrain wall on ``dem`` (relative to the case file) and a box of water."""
    lines = ['[case]\nname = "terrain"\n', f"[domain]\nmin = {list(domain[0])}\nmax = {list(domain[1])}\n",
             f"[particles]\ndx = {DX}\n", "[time]\nt_end = 0.01\noutput_interval = 0.01\n",
             f'[[fluid]]\nshape = "box"\nmin = {list(fluid[0])}\nmax = {list(fluid[1])}\n',
             f'[[wall]]\nshape = "terrain"\nfile = "{dem.name}"\n' + (f"window = {list(window)}\n" if window else "")]
    if site:
        lines.append(f'[site]\ncrs = "EPSG:27700"\norigin = [{WEST}, {SOUTH}, {z0}]\n')
    path = tmp_path / "case.toml"
    path.write_text("\n".join(lines))
    return load_case_config(path)


def top_particles(pos, dx):
    """The highest particle of each column (columns keyed by their x, y to a thousandth of dx)."""
    key = np.round(pos[:, :-1] / (dx * 1e-3)).astype(np.int64)
    order = np.lexsort((-pos[:, -1], *key.T[::-1]))
    key, pos = key[order], pos[order]
    first = np.ones(len(pos), bool)
    first[1:] = np.any(key[1:] != key[:-1], axis=1)
    return pos[first]


def nearest_distance(points, particles):
    """Distance [m] from each point to its nearest particle (brute force, in chunks)."""
    out = np.empty(len(points))
    p2 = np.sum(particles**2, axis=1)
    for k in range(0, len(points), 2000):
        q = points[k:k + 2000]
        d2 = np.sum(q**2, axis=1)[:, None] + p2[None, :] - 2.0 * q @ particles.T
        out[k:k + 2000] = np.sqrt(np.maximum(d2.min(axis=1), 0.0))
    return out


def closest_pair(pos):
    """The smallest distance [m] between two of the points (brute force)."""
    d2 = np.sum((pos[:, None, :] - pos[None, :, :]) ** 2, axis=2)
    np.fill_diagonal(d2, np.inf)
    return float(np.sqrt(d2.min()))


def kerb_bilinear(x):
    """The kerb DEM's bilinear surface [m] (case frame, z = elevation − 5 m) over x: linear between the cell
    centres across the kerb, flat elsewhere."""
    cx = (np.arange(CELLS) + 0.5) * CELL
    return np.interp(x, cx, np.where(cx > KERB_X, KERB_H, 0.0))


@pytest.fixture
def tilt_tif(tmp_path):
    return write_dem(tmp_path / "tilt.tif", tilt(*centres()))


@pytest.fixture
def kerb_tif(tmp_path):
    return write_dem(tmp_path / "kerb.tif", kerb_rows(*centres()))


# --- 3D terrain ----------------------------------------------------------------------------------------------


@pytest.mark.parametrize("suffix", ["tif", "asc"])
def test_top_wall_layer_lies_within_a_tenth_of_dx_of_the_bilinear_surface(tmp_path, suffix):
    e, n = centres()
    for name, z, surface in (("tilt", tilt(e, n), lambda p: tilt(WEST + p[:, 0], SOUTH + p[:, 1]) - 5.0),
                             ("kerb", kerb_rows(e, n), lambda p: kerb_bilinear(p[:, 0]))):
        dem = write_dem(tmp_path / f"{name}.{suffix}", z)
        (wall,) = wall_shapes(case_3d(tmp_path, dem, fluid=((0.1, 0.1, 0.3), (0.5, 0.5, 0.5))))
        top = top_particles(wall.positions(), DX)
        assert len(top) == 22 * 22  # the whole cells inside the cell-centre hull [0.05, 1.15]²
        assert np.abs(top[:, 2] + 0.5 * DX - surface(top)).max() < DX / 10, name


def test_no_point_of_a_tilted_surface_lies_farther_from_a_wall_particle_than_on_a_flat_lattice(tmp_path, tilt_tif):
    (wall,) = wall_shapes(case_3d(tmp_path, tilt_tif, fluid=((0.1, 0.1, 0.3), (0.5, 0.5, 0.5))))
    pos = wall.positions()
    s = np.linspace(0.05, 1.15, 111)
    xy = np.stack(np.meshgrid(s, s, indexing="ij"), -1).reshape(-1, 2)
    surface = np.column_stack([xy, tilt(WEST + xy[:, 0], SOUTH + xy[:, 1]) - 5.0])
    distance = nearest_distance(surface, pos)
    # between the outermost column centres; beyond them, at the terrain's uphill edge, the surface rises
    # slope·½dx over the last column's top with no higher column beside it
    inner = np.all((xy >= 0.075 - 1e-9) & (xy <= 1.125 + 1e-9), axis=1)
    assert distance[inner].max() <= FLAT_BOUND * DX * (1 + 1e-9)
    assert distance.max() <= FACE_BOUND * DX
    assert closest_pair(pos) >= DX * (1 - 1e-9)  # no doubles: the columns are dx apart, their particles too


def test_a_kerb_face_has_no_hole_and_no_doubled_particle(tmp_path, kerb_tif):
    (wall,) = wall_shapes(case_3d(tmp_path, kerb_tif))
    pos = wall.positions()
    y = np.linspace(0.05, 1.15, 89)
    x_flat = np.concatenate([np.linspace(0.05, 0.5, 40), np.linspace(0.7, 1.15, 40)])
    x_face = np.linspace(0.55, 0.65, 81)  # the bilinear kerb: a ramp between the cell centres either side
    for xs, bound in ((x_flat, FLAT_BOUND), (x_face, FACE_BOUND)):
        xy = np.stack(np.meshgrid(xs, y, indexing="ij"), -1).reshape(-1, 2)
        surface = np.column_stack([xy, kerb_bilinear(xy[:, 0])])
        assert nearest_distance(surface, pos).max() <= bound * DX * (1 + 1e-9)
    assert closest_pair(pos) >= DX * (1 - 1e-9)
    cx = (np.arange(CELLS) + 0.5) * CELL
    assert_stacks_fill_the_band(pos, DX, wall.layers, LineString(np.column_stack([cx, kerb_bilinear(cx)])))


def assert_stacks_fill_the_band(pos, dx, layers, section):
    """No hole in a column wall, particle by particle: every column is a stack of at least ``layers`` particles
    dx apart from its top down, holding every point of its lattice line (top − m·dx) that lies within
    (layers − ½)·dx of the surface — the depth of a flat ground's layers — also beside and under a step's face.
    ``section``: the surface's line in the x–z plane (a shapely LineString; the surfaces here do not vary
    along y), for the exact distance to it."""
    key = np.round(pos[:, :-1] / dx - 0.5).astype(np.int64)
    stacks = {}
    for k, p in zip(map(tuple, key), pos):
        stacks.setdefault(k, []).append(p)
    for k, ps in stacks.items():
        ps = np.asarray(ps)[np.argsort([-p[-1] for p in ps])]
        assert len(ps) >= layers and np.allclose(np.diff(ps[:, -1]), -dx), k
        below = ps[-1] - np.arange(1, 3 * layers)[:, None] * np.eye(pos.shape[1])[-1] * dx
        distance = [section.distance(Point(q[0], q[-1])) for q in below]
        assert min(distance) > (layers - 0.5) * dx * (1 - 1e-9), k


def test_the_ghosts_mirror_the_top_layers_through_the_surface_and_a_kerb_face_across_it(tmp_path, tilt_tif):
    (wall,) = wall_shapes(case_3d(tmp_path, tilt_tif, fluid=((0.1, 0.1, 0.3), (0.5, 0.5, 0.5))))
    pos = wall.positions()
    ghost, normal = wall.ghosts(pos)
    plane_n = np.array([-0.1, -0.05, 1.0]) / np.linalg.norm([-0.1, -0.05, 1.0])
    mid = 0.5 * (pos + ghost)  # a mirror image: the midpoint on the plane, the offset along its normal
    assert np.abs(mid[:, 2] - (tilt(WEST + mid[:, 0], SOUTH + mid[:, 1]) - 5.0)).max() < 1e-9
    assert np.abs(np.cross(ghost - pos, plane_n)).max() < 1e-9
    assert np.allclose(normal, plane_n)
    # a kerb as sharp as the lattice (DEM cells of dx): the street's last column at x = 0.575, the kerb's first at
    # 0.625; below its top layer, down to the street, the kerb's column faces the street (−x) across x = 0.6
    sharp = write_dem(tmp_path / "sharp.tif", kerb_rows(*centres(DX)), cell=DX)
    (wall,) = wall_shapes(case_3d(tmp_path, sharp))
    pos = wall.positions()
    ghost, normal = wall.ghosts(pos)
    face = np.isclose(pos[:, 0], 0.625) & (pos[:, 2] > 0.0) & (pos[:, 2] < KERB_H - DX)
    assert face.sum() == 3 * 22 and np.allclose(normal[face], [-1.0, 0.0, 0.0])
    assert np.allclose(ghost[face], pos[face] * [-1, 1, 1] + [2 * 0.6, 0, 0])
    # its top particle: mirrored through the surface's mean slope over its cell (the bilinear ramp from the
    # street's centre to its own, then flat: dz/dx = (0.2 − 0.1)/dx = 2)
    top = np.isclose(pos[:, 0], 0.625) & np.isclose(pos[:, 2], KERB_H - 0.5 * DX)
    ramp = np.array([-2.0, 0.0, 1.0]) / math.sqrt(5.0)
    assert np.allclose(normal[top], ramp)
    assert np.allclose(ghost[top], pos[top] + 2 * 0.5 * DX * ramp[2] * ramp)
    flat = np.isclose(pos[:, 0], 0.125)
    assert np.allclose(normal[flat], [0.0, 0.0, 1.0]) and np.allclose(ghost[flat, 2], -pos[flat, 2])


def test_band_solid_and_bed_height_follow_the_surface_over_the_columns_only(tmp_path, kerb_tif):
    (wall,) = wall_shapes(case_3d(tmp_path, kerb_tif))
    pos = wall.positions()
    assert wall.band_mask(pos).all() and wall.solid_mask(pos).all()
    xy = np.array([[0.3, 0.3], [0.6, 0.7], [0.9, 0.2], [0.02, 0.5], [1.17, 0.5]])
    zs = wall.bed_height(xy)
    assert np.allclose(zs[:3], kerb_bilinear(xy[:3, 0])) and np.isnan(zs[3:]).all()  # outside the columns: none
    above = np.column_stack([xy[:3], zs[:3] + 0.01])
    below = np.column_stack([xy[:3], zs[:3] - 0.01])
    deep = np.column_stack([xy[:3], zs[:3] - 2.0])
    assert not wall.band_mask(above).any() and not wall.solid_mask(above).any()
    assert wall.band_mask(below).all() and wall.solid_mask(below).all()
    assert not wall.band_mask(deep).any() and wall.solid_mask(deep).all()  # under the band, still solid
    assert type(wall).terrain and type(wall).joins_by_distance


def test_a_site_origin_places_the_particles_at_elevation_minus_z_and_east_minus_e0(tmp_path, tilt_tif):
    window = [WEST + 0.2, SOUTH + 0.3, WEST + 1.0, SOUTH + 0.9]
    (wall,) = wall_shapes(case_3d(tmp_path, tilt_tif, window=window, z0=4.0,
                                  fluid=((0.3, 0.4, 1.3), (0.5, 0.6, 1.5)), domain=((0, 0, 0), (1.2, 1.2, 1.6))))
    top = top_particles(wall.positions(), DX)
    assert top[:, 0].min() == pytest.approx(0.225) and top[:, 0].max() == pytest.approx(0.975)  # the window's cells
    assert top[:, 1].min() == pytest.approx(0.325) and top[:, 1].max() == pytest.approx(0.875)
    assert np.abs(top[:, 2] + 0.5 * DX - (tilt(WEST + top[:, 0], SOUTH + top[:, 1]) - 4.0)).max() < 1e-6


def test_without_a_site_the_raster_coordinates_are_the_case_frame(tmp_path):
    dem = write_dem(tmp_path / "local.tif", tilt(*centres()) - 5.0, crs=None,
                    transform=north_up(0.0, 1.2, CELL))
    (wall,) = wall_shapes(case_3d(tmp_path, dem, site=False, fluid=((0.1, 0.1, 0.3), (0.5, 0.5, 0.5))))
    top = top_particles(wall.positions(), DX)
    assert top[:, :2].min() == pytest.approx(0.075)
    assert np.abs(top[:, 2] + 0.5 * DX - (0.1 * top[:, 0] + 0.05 * top[:, 1])).max() < 1e-6


@pytest.mark.parametrize("crs, cell", [("EPSG:4326", 1.5e-6), ("EPSG:32630", 0.1)])
def test_a_raster_in_another_crs_is_reprojected_to_the_site_crs(tmp_path, crs, cell):
    """A DEM of the tilted plane (a function of British National Grid E, N) written in WGS 84 or UTM 30N."""
    to_dem = Transformer.from_crs("EPSG:27700", crs, always_xy=True)
    to_bng = Transformer.from_crs(crs, "EPSG:27700", always_xy=True)
    x0, y0 = to_dem.transform(WEST - 0.5, SOUTH + CELLS * CELL + 0.5)  # a margin of 0.5 m about the site
    x1, y1 = to_dem.transform(WEST + CELLS * CELL + 0.5, SOUTH - 0.5)
    e, n = np.meshgrid(x0 + (np.arange(math.ceil((x1 - x0) / cell)) + 0.5) * cell,
                       y0 - (np.arange(math.ceil((y0 - y1) / cell)) + 0.5) * cell)
    dem = write_dem(tmp_path / "other.tif", tilt(*to_bng.transform(e, n)), crs=crs,
                    transform=north_up(x0, y0, cell))
    window = [WEST + 0.1, SOUTH + 0.1, WEST + 1.1, SOUTH + 1.1]
    (wall,) = wall_shapes(case_3d(tmp_path, dem, window=window, fluid=((0.3, 0.3, 0.3), (0.5, 0.5, 0.5))))
    top = top_particles(wall.positions(), DX)
    assert len(top) == 20 * 20
    assert np.abs(top[:, 2] + 0.5 * DX - (tilt(WEST + top[:, 0], SOUTH + top[:, 1]) - 5.0)).max() < DX / 10


def test_a_terrain_case_builds_and_its_budget_is_within_ten_percent(tmp_path, kerb_tif):
    cfg = case_3d(tmp_path, kerb_tif)
    case = build_case(cfg)
    kind = case.particles.kind[: case.particles.n]
    fluid, wall, _ = particle_estimate(cfg)
    built_wall, built_fluid = int(np.sum(kind == KIND_WALL)), int(np.sum(kind != KIND_WALL))
    assert built_fluid == fluid == 8 * 8 * 4
    assert abs(wall - built_wall) <= 0.1 * built_wall
    (shape,) = wall_shapes(cfg)
    assert shape.budget_counts([shape]) == (float(len(shape.positions())),)


def test_a_block_standing_on_the_terrain_does_not_double_its_particles(tmp_path, kerb_tif):
    cfg = case_3d(tmp_path, kerb_tif)
    data = cfg.model_dump(exclude_none=True)
    data["wall"].append({"shape": "block", "min": [0.8, 0.8, 0.2], "max": [1.0, 1.0, 0.5]})
    from floodsph.config.load import validate_config

    case = build_case(validate_config(data))
    walls = case.particles.pos[: case.particles.n][case.particles.kind[: case.particles.n] == KIND_WALL]
    assert closest_pair(walls) > 0.55 * DX


# --- bad inputs ----------------------------------------------------------------------------------------------


def _refusal(tmp_path, dem, **kw) -> CaseConfigError:
    """The problems of loading (the shape reads its DEM when the case is validated) the case on ``dem``."""
    with pytest.raises(CaseConfigError) as err:
        case_3d(tmp_path, dem, **kw)
    return err.value


def test_nodata_inside_the_window_is_refused_naming_the_file_and_where(tmp_path):
    z = kerb_rows(*centres())
    z[5, 2] = -9999.0  # row 5 from the north, column 2: centre E = WEST + 0.25, N = SOUTH + 0.65
    dem = write_dem(tmp_path / "holes.tif", z, nodata=-9999.0)
    err = _refusal(tmp_path, dem)
    (path, message), = err.problems
    assert path == "wall[0].file" and "holes.tif" in message and "nodata" in message
    assert f"({WEST + 0.25:.6g}, {SOUTH + 0.65:.6g})" in message
    # a window that keeps clear of it (the bilinear patches it needs) builds
    build_case(case_3d(tmp_path, dem, window=[WEST + 0.45, SOUTH, WEST + 1.2, SOUTH + 1.2],
                       fluid=((0.5, 0.1, 0.0), (0.55, 0.5, 0.2))))


def test_a_raster_whose_crs_cannot_be_reprojected_is_refused_naming_the_file(tmp_path):
    local = CRS.from_wkt('LOCAL_CS["site grid",UNIT["metre",1],AXIS["X",EAST],AXIS["Y",NORTH]]')
    dem = write_dem(tmp_path / "local.tif", kerb_rows(*centres()), crs=local)
    (path, message), = _refusal(tmp_path, dem).problems
    assert path == "wall[0].file" and "local.tif" in message and "cannot be reprojected" in message


def test_a_window_outside_the_raster_is_refused_naming_the_window(tmp_path, kerb_tif):
    (path, message), = _refusal(tmp_path, kerb_tif, window=[WEST + 5, SOUTH, WEST + 6, SOUTH + 1]).problems
    assert path == "wall[0].window" and "does not overlap" in message and "kerb.tif" in message


def test_a_missing_dem_is_refused_on_load_naming_the_field(tmp_path):
    with pytest.raises(CaseConfigError) as err:
        case_3d(tmp_path, tmp_path / "nowhere.tif")
    assert [p for p, _ in err.value.problems] == ["wall[0].file"] and "not found" in str(err.value)


def test_a_reversed_window_is_refused_by_the_schema(tmp_path, kerb_tif):
    with pytest.raises(CaseConfigError) as err:
        case_3d(tmp_path, kerb_tif, window=[WEST + 1, SOUTH, WEST, SOUTH + 1])
    assert [p for p, _ in err.value.problems] == ["wall[0].window"]


def test_the_command_line_refuses_bad_terrain_data_with_exit_2_before_any_compute(tmp_path):
    z = kerb_rows(*centres())
    z[0, 0] = -9999.0
    dem = write_dem(tmp_path / "holes.asc", z, nodata=-9999.0)
    with pytest.raises(CaseConfigError):
        case_3d(tmp_path, dem)  # writes case.toml, then loads it
    code, _, err = run_cli(["run", tmp_path / "case.toml", "--out", tmp_path / "run", "--no-progress"])
    assert code == 2 and "wall[0].file:" in err and "nodata" in err and "holes.asc" in err
    assert not (tmp_path / "run").exists()


# --- 2D profile ----------------------------------------------------------------------------------------------


def case_2d(tmp_path, wall_lines, dx=0.02, site=None):
    text = ('[case]\nname = "bed"\n\n[domain]\nmin = [0.0, -0.3]\nmax = [1.2, 0.6]\n\n'
            f"[particles]\ndx = {dx}\n\n[time]\nt_end = 0.01\noutput_interval = 0.01\n\n"
            '[[fluid]]\nshape = "box"\nmin = [0.1, 0.0]\nmax = [0.5, 0.2]\n\n'
            '[[wall]]\nshape = "profile"\n' + wall_lines + (site or ""))
    path = tmp_path / "bed.toml"
    path.write_text(text)
    return load_case_config(path)


#: a street, a kerb 0.1 m high rising over 0.02 m (one dx), a gentle slope beyond
BED = np.array([[0.0, 0.0], [0.6, 0.0], [0.62, 0.1], [1.2, 0.13]])


def test_a_2d_profile_case_builds_and_its_bed_follows_the_csv(tmp_path):
    (tmp_path / "bed.csv").write_text("x,z\n" + "".join(f"{x},{z}\n" for x, z in BED))
    cfg = case_2d(tmp_path, 'file = "bed.csv"\n')
    case = build_case(cfg)
    kind = case.particles.kind[: case.particles.n]
    pos = case.particles.pos[: case.particles.n][kind == KIND_WALL]
    dx = cfg.particles.dx
    top = top_particles(pos, dx)
    assert len(top) == 60
    assert np.abs(top[:, 1] + 0.5 * dx - np.interp(top[:, 0], *BED.T)).max() < dx / 10
    s = np.linspace(0.0, 1.2, 1201)
    bed = np.column_stack([s, np.interp(s, *BED.T)])
    gentle = (s < 0.59) | (s > 0.63)
    assert nearest_distance(bed[gentle], pos).max() <= 0.75 * dx  # a flat line's bound: √2/2·dx
    x_face = np.linspace(0.6, 0.62, 41)
    face = np.column_stack([x_face, np.interp(x_face, *BED.T)])  # the kerb's face: a slope of 5
    assert nearest_distance(face, pos).max() <= FACE_BOUND * dx
    assert closest_pair(pos) >= dx * (1 - 1e-9)
    assert_stacks_fill_the_band(pos, dx, shape_layers := cfg.wall_layers(0), LineString(BED))
    assert len(pos) > len(top) * shape_layers  # the kerb's columns reach down to the street's layers
    fluid, wall, _ = particle_estimate(cfg)
    assert abs(wall - len(pos)) <= 0.1 * len(pos)
    (shape,) = wall_shapes(cfg)
    assert type(shape).terrain
    assert np.allclose(shape.bed_height(np.array([[0.3], [1.0], [1.3]]))[:2], [0.0, np.interp(1.0, *BED.T)])
    assert np.isnan(shape.bed_height(np.array([[1.3]])))[0]
    ghost, normal = shape.ghosts(pos)
    flat = np.isclose(pos[:, 0], 0.31)
    assert np.allclose(normal[flat], [0.0, 1.0]) and np.allclose(ghost[flat, 1], -pos[flat, 1])


def test_a_profile_along_a_transect_is_the_dem_sampled_along_it(tmp_path, tilt_tif):
    start, end = np.array([WEST + 0.05, SOUTH + 0.1]), np.array([WEST + 0.9, SOUTH + 0.7])  # 1.04 m: in the domain
    site = f'\n[site]\ncrs = "EPSG:27700"\norigin = [{WEST}, {SOUTH}, 5.0]\n'
    cfg = case_2d(tmp_path, f'transect = [{start.tolist()}, {end.tolist()}]\nraster = "tilt.tif"\n', site=site)
    (shape,) = wall_shapes(cfg)
    top = top_particles(shape.positions(), cfg.particles.dx)
    length = float(np.linalg.norm(end - start))
    along = start + top[:, :1] / length * (end - start)
    assert top[:, 0].max() < length
    assert np.abs(top[:, 1] + 0.5 * cfg.particles.dx - (tilt(*along.T) - 5.0)).max() < 1e-6


def test_a_profile_needs_a_csv_or_a_transect_with_its_raster(tmp_path):
    for lines, field in (("", "wall[0].file"), ('transect = [[0.0, 0.0], [1.0, 0.0]]\n', "wall[0].raster")):
        with pytest.raises(CaseConfigError) as err:
            case_2d(tmp_path, lines)
        assert [p for p, _ in err.value.problems] == [field]


def test_a_csv_whose_x_does_not_increase_is_refused_naming_the_file(tmp_path):
    (tmp_path / "bed.csv").write_text("0,0\n0.6,0\n0.5,0.1\n")
    with pytest.raises(CaseConfigError) as err:
        case_2d(tmp_path, 'file = "bed.csv"\n')
    (path, message), = err.value.problems
    assert path == "wall[0].file" and "bed.csv" in message and "increase" in message


def test_a_raster_without_a_crs_under_a_site_is_taken_to_be_in_the_site_crs(tmp_path, kerb_tif):
    bare = write_dem(tmp_path / "bare.asc", kerb_rows(*centres()), crs=None)
    (with_crs,) = wall_shapes(case_3d(tmp_path, kerb_tif))
    (without,) = wall_shapes(case_3d(tmp_path, bare))
    assert np.allclose(with_crs.positions(), without.positions(), rtol=0.0, atol=1e-6)  # the grid's text digits
