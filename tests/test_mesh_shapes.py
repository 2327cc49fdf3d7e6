"""Mesh shapes (issue 33, geometry from files): [[wall]] and [[fluid]] shape = "mesh", the solid inside a closed
triangle mesh (STL, OBJ, PLY through trimesh) on the global lattice; meshes made with trimesh.creation in tmp_path."""

from __future__ import annotations

import math

import numpy as np
import pytest
import trimesh

from floodsph.case.build import build_case
from floodsph.case.shapes import fluid_shapes, wall_shapes
from floodsph.case.shapes.block import block_wall
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import load_case_config

from cli_runner import run_cli

DX = 0.02
LAYERS = 3  #: the default in 3D: ceil(2h/dx) with h = 1.5·dx
# a box whose faces lie on lattice planes (multiples of dx from domain.min = 0): between lattice points
BOX_LO, BOX_HI = np.array([0.60, 0.40, 0.10]), np.array([0.84, 0.60, 0.26])
SPHERE_CENTRE, SPHERE_RADIUS = np.array([0.31, 0.5, 0.31]), 0.2


def _toml(value) -> str:
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, str):
        return f'"{value}"'
    if isinstance(value, (list, tuple, np.ndarray)):
        return "[" + ", ".join(_toml(v) for v in value) + "]"
    return repr(float(value))


def _table(name: str, entry: dict) -> str:
    return f"[[{name}]]\n" + "".join(f"{k} = {_toml(v)}\n" for k, v in entry.items())


def write_case(folder, fluids: list[dict], walls: list[dict], site: str = "", top: float = 0.6):
    """A 3D case file in ``folder`` over [0, 1] × [0, 1] × [0, top] m at dx = 0.02 m, its mesh files beside it."""
    text = (f'[case]\nname = "mesh-test"\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [1.0, 1.0, {top}]\n'
            f"[particles]\ndx = {DX}\n[time]\nt_end = 0.01\noutput_interval = 0.01\n{site}"
            + "".join(_table("fluid", f) for f in fluids) + "".join(_table("wall", w) for w in walls))
    path = folder / "case.toml"
    path.write_text(text, encoding="utf-8")
    return path


def box_mesh(lo=BOX_LO, hi=BOX_HI) -> trimesh.Trimesh:
    lo, hi = np.asarray(lo, float), np.asarray(hi, float)
    return trimesh.creation.box(extents=hi - lo, transform=trimesh.transformations.translation_matrix((lo + hi) / 2))


def sphere_mesh(centre=SPHERE_CENTRE, radius=SPHERE_RADIUS) -> trimesh.Trimesh:
    return trimesh.creation.icosphere(subdivisions=3, radius=radius).apply_translation(centre)


def export(mesh: trimesh.Trimesh, folder, name: str) -> str:
    mesh.export(folder / name)
    return name


#: a small water block away from the solids (a case needs one)
POOL = {"shape": "box", "min": [0.8, 0.8, 0.0], "max": [0.9, 0.9, 0.1]}
TANK = {"shape": "box", "min": [0.1, 0.1, 0.1], "max": [0.9, 0.9, 0.5]}


def _sorted_rows(pos: np.ndarray) -> np.ndarray:
    keys = np.rint(np.asarray(pos) / (1e-6 * DX)).astype(np.int64)
    return keys[np.lexsort(keys.T[::-1])]


@pytest.mark.parametrize("suffix", ["stl", "obj", "ply"])
def test_a_lattice_aligned_mesh_box_wall_is_the_block_wall_of_the_same_box_in_every_format(tmp_path, suffix):
    """Faces on lattice planes: the lattice points inside within layers·dx of the faces are those of the block."""
    cfg = load_case_config(write_case(tmp_path, [POOL], [{"shape": "mesh",
                                                          "file": export(box_mesh(), tmp_path, f"box.{suffix}")}]))
    pos = wall_shapes(cfg)[0].positions()
    assert len(pos) == len(block_wall(BOX_LO, BOX_HI, DX, LAYERS)) > 0
    assert np.array_equal(_sorted_rows(pos), _sorted_rows(block_wall(BOX_LO, BOX_HI, DX, LAYERS)))


def _sphere_case(tmp_path):
    mesh = sphere_mesh()
    cfg = load_case_config(write_case(tmp_path, [POOL], [{"shape": "mesh", "file": export(mesh, tmp_path, "s.ply")}]))
    # the icosphere lies between its faces' nearest distance to the centre and the sphere's radius
    normals, corners = mesh.face_normals, mesh.triangles[:, 0]
    r_faces = float(np.min(np.einsum("ij,ij->i", normals, corners - SPHERE_CENTRE)))
    return cfg, mesh, r_faces


def test_every_mesh_sphere_wall_particle_lies_inside_within_layers_dx_of_its_surface_and_none_is_missing(tmp_path):
    cfg, mesh, r_faces = _sphere_case(tmp_path)
    wall = wall_shapes(cfg)[0]
    pos = wall.positions()
    band = LAYERS * DX
    r = np.linalg.norm(pos - SPHERE_CENTRE, axis=1)
    assert (r < SPHERE_RADIUS).all() and (r > r_faces - band).all()
    _, d, _ = trimesh.proximity.closest_point(mesh, pos)
    assert (d < band).all() and mesh.contains(pos[::7]).all()
    # every lattice point surely inside (r < r_faces) and surely within the band (R − r < band) is a particle
    axis = (np.arange(int(1.0 / DX)) + 0.5) * DX
    grid = np.stack(np.meshgrid(axis, axis, axis[: int(0.6 / DX)], indexing="ij"), -1).reshape(-1, 3)
    rg = np.linalg.norm(grid - SPHERE_CENTRE, axis=1)
    sure = grid[(rg < r_faces - 1e-9) & (SPHERE_RADIUS - rg < band - 1e-9)]
    assert len(sure) > 0.5 * len(pos)
    assert set(map(tuple, _sorted_rows(sure))) <= set(map(tuple, _sorted_rows(pos)))
    assert wall.band_mask(pos).all() and wall.solid_mask(pos).all()


def _nearest_distance(points: np.ndarray, pos: np.ndarray) -> np.ndarray:
    return np.array([np.min(np.linalg.norm(pos - p, axis=1)) for p in points])


def test_every_point_of_the_mesh_surface_lies_near_a_wall_particle(tmp_path):
    """No holes: a surface point of the lattice-aligned box lies in an outer particle's cell, within half its
    diagonal √3/2·dx. The lattice point nearest the point h = √3/2·dx/cos β_max under a point of the sphere (β_max
    the largest angle between its neighbouring faces) is inside and in the band: within h + √3/2·dx of it."""
    sphere = sphere_mesh()
    cfg = load_case_config(write_case(tmp_path, [POOL], [
        {"shape": "mesh", "file": export(box_mesh(), tmp_path, "b.stl")},
        {"shape": "mesh", "file": export(sphere, tmp_path, "s.stl")}]))
    h = math.sqrt(3) / 2 * DX / math.cos(float(sphere.face_adjacency_angles.max()))
    for wall, bound in zip(wall_shapes(cfg), (math.sqrt(3) / 2 * DX, h + math.sqrt(3) / 2 * DX)):
        points = trimesh.sample.sample_surface_even(wall.model.mesh(), 400, seed=1)[0]
        assert _nearest_distance(points, wall.positions()).max() <= bound * (1 + 1e-9)


@pytest.mark.parametrize("section", ["wall", "fluid"])
def test_an_open_mesh_is_refused_naming_its_field_and_its_boundary_edges_before_any_build(tmp_path, section):
    open_box = box_mesh()
    open_box.update_faces(np.arange(len(open_box.faces)) >= 2)  # one face (two triangles) left out
    entry = {"shape": "mesh", "file": export(open_box, tmp_path, "open.stl")}
    path = write_case(tmp_path, [entry] if section == "fluid" else [POOL], [entry] if section == "wall" else [])
    with pytest.raises(CaseConfigError) as err:
        build_case(load_case_config(path))
    assert f"{section}[0].file: " in str(err.value) and "open.stl" in str(err.value)
    assert "not closed" in str(err.value) and "4 boundary edges" in str(err.value)


def test_the_command_line_refuses_an_open_mesh_with_exit_2_and_one_message(tmp_path):
    open_box = box_mesh()
    open_box.update_faces(np.arange(len(open_box.faces)) >= 2)
    path = write_case(tmp_path, [POOL], [{"shape": "mesh", "file": export(open_box, tmp_path, "open.obj")}])
    code, _, err = run_cli(["run", path, "--out", tmp_path / "run", "--no-progress"])
    assert code == 2 and "wall[0].file: " in err and "not closed" in err and "Traceback" not in err
    assert not (tmp_path / "run").exists()


def _inward_box(folder) -> None:
    mesh = box_mesh()
    mesh.invert()  # every triangle wound the other way: the normals point into the solid
    mesh.export(folder / "m.ply")


@pytest.mark.parametrize("write, words", [(_inward_box, "wound inward"), (lambda folder: None, "not found")])
def test_an_inward_wound_or_missing_mesh_is_refused_naming_its_field(tmp_path, write, words):
    write(tmp_path)
    with pytest.raises(CaseConfigError) as err:
        load_case_config(write_case(tmp_path, [POOL], [{"shape": "mesh", "file": "m.ply"}]))
    assert "wall[0].file: " in str(err.value) and "m.ply" in str(err.value) and words in str(err.value)


def test_scale_translate_and_the_site_origin_place_the_mesh_in_that_order(tmp_path):
    unit = trimesh.creation.box(extents=[1.0, 1.0, 1.0])  # [−0.5, 0.5]³ in its file, "mm" × 100
    origin = np.array([530000.0, 180000.0, 12.0])
    translate = origin + [0.5, 0.5, 0.2]  # in the site CRS after the scale
    entry = {"shape": "mesh", "file": export(unit, tmp_path, "unit.stl"), "scale": 0.2, "translate": translate,
             "georeferenced": True}
    site = f'[site]\ncrs = "EPSG:27700"\norigin = {_toml(origin)}\n'
    cfg = load_case_config(write_case(tmp_path, [POOL], [entry], site=site))
    lo, hi = cfg.wall[0].bounds()
    assert np.allclose(lo, [0.4, 0.4, 0.1], atol=1e-9) and np.allclose(hi, [0.6, 0.6, 0.3], atol=1e-9)
    pos = wall_shapes(cfg)[0].positions()
    assert np.allclose(pos.min(axis=0), [0.41, 0.41, 0.11]) and np.allclose(pos.max(axis=0), [0.59, 0.59, 0.29])
    # the same mesh, not georeferenced: scale then translate alone
    plain = load_case_config(write_case(tmp_path, [POOL], [{**entry, "translate": [0.5, 0.5, 0.2],
                                                            "georeferenced": False}]))
    assert np.allclose(plain.wall[0].bounds()[0], lo) and np.allclose(plain.wall[0].bounds()[1], hi)
    # a mesh drawn in site coordinates (OBJ: text, the coordinates exact) is placed by the origin alone
    in_site = box_mesh([0.4, 0.4, 0.1], [0.6, 0.6, 0.3]).apply_translation(origin)
    drawn = load_case_config(write_case(tmp_path, [POOL], [{"shape": "mesh", "file": export(in_site, tmp_path, "s.obj"),
                                                            "georeferenced": True}], site=site))
    assert np.allclose(drawn.wall[0].bounds(), (lo, hi), atol=1e-9)
    assert np.array_equal(_sorted_rows(wall_shapes(drawn)[0].positions()), _sorted_rows(pos))
    with pytest.raises(CaseConfigError) as err:  # georeferenced without [site]: nothing to place it by
        load_case_config(write_case(tmp_path, [POOL], [entry]))
    assert "wall[0].georeferenced: true needs a [site] section" in str(err.value)


def test_a_mesh_outside_the_domain_is_refused_naming_the_wall(tmp_path):
    entry = {"shape": "mesh", "file": export(box_mesh(), tmp_path, "b.stl"), "translate": [0.5, 0.0, 0.0]}
    with pytest.raises(CaseConfigError) as err:
        load_case_config(write_case(tmp_path, [POOL], [entry]))
    assert "wall[0]: " in str(err.value) and "outside the domain" in str(err.value) and "max[0]=1.34" in str(err.value)


def test_a_mesh_sphere_of_water_has_its_volume_over_dx3_particles_all_inside_and_a_hydrostatic_top(tmp_path):
    mesh = sphere_mesh()
    cfg = load_case_config(write_case(tmp_path, [{"shape": "mesh", "file": export(mesh, tmp_path, "s.obj")}], []))
    shape = fluid_shapes(cfg)[0]
    pos = shape.positions()
    assert shape.budget_count() == pytest.approx(mesh.volume / DX**3)
    assert len(pos) == pytest.approx(mesh.volume / DX**3, rel=0.03)
    assert (np.linalg.norm(pos - SPHERE_CENTRE, axis=1) < SPHERE_RADIUS).all() and mesh.contains(pos[::5]).all()
    assert shape.inside(pos).all() and not shape.inside(pos + [0.0, 0.0, 2 * SPHERE_RADIUS]).any()
    (_, _, bottom), (_, _, top) = mesh.bounds
    assert cfg.fluid[0].top() == pytest.approx(top) and shape.row_span() == pytest.approx((bottom, top))
    case = build_case(cfg)
    rho = case.particles.rho[: len(pos)]
    assert rho[np.argmin(pos[:, 2])] > rho[np.argmax(pos[:, 2])] > cfg.physics.rho0  # hydrostatic below the top


def test_the_budget_of_a_mesh_box_and_sphere_wall_is_within_10_percent_of_the_built_count(tmp_path):
    big_box = box_mesh([0.40, 0.40, 0.10], [0.80, 0.80, 0.40])
    cfg = load_case_config(write_case(tmp_path, [POOL], [
        {"shape": "mesh", "file": export(big_box, tmp_path, "b.stl")},
        {"shape": "mesh", "file": export(sphere_mesh(), tmp_path, "s.stl")}]))
    walls = wall_shapes(cfg)
    for wall in walls:
        (estimate,) = wall.budget_counts(walls)
        assert estimate == pytest.approx(len(wall.positions()), rel=0.10)


def test_the_bed_height_of_a_mesh_is_its_top_over_it_and_nan_off_it(tmp_path):
    sphere = sphere_mesh()
    cfg = load_case_config(write_case(tmp_path, [POOL], [
        {"shape": "mesh", "file": export(box_mesh(), tmp_path, "b.stl")},
        {"shape": "mesh", "file": export(sphere, tmp_path, "s.stl")}]))
    box, ball = wall_shapes(cfg)
    z = box.bed_height(np.array([[0.7, 0.5], [0.61, 0.59], [0.55, 0.5]]))
    assert z[:2] == pytest.approx([BOX_HI[2]] * 2) and np.isnan(z[2])
    # the icosphere lies between the sphere of its faces' nearest distance to the centre and its own
    r_faces = float(np.min(np.einsum("ij,ij->i", sphere.face_normals, sphere.triangles[:, 0] - SPHERE_CENTRE)))
    across = np.array([0.0, 0.1])
    over = ball.bed_height(SPHERE_CENTRE[:2] + np.column_stack([across, 0 * across])) - SPHERE_CENTRE[2]
    assert (np.sqrt(r_faces**2 - across**2) <= over).all() and (over <= np.sqrt(SPHERE_RADIUS**2 - across**2)).all()
    assert np.isnan(ball.bed_height(np.array([[0.9, 0.1]]))).all()


def test_a_mesh_box_wall_in_a_tank_builds_with_mdbc_ghosts_mirrored_out_of_the_solid(tmp_path):
    on_floor = box_mesh([0.40, 0.40, 0.10], [0.60, 0.60, 0.30])  # standing on the tank's floor
    cfg = load_case_config(write_case(tmp_path, [{"shape": "box", "min": [0.1, 0.1, 0.1], "max": [0.3, 0.9, 0.3]}],
                                      [TANK, {"shape": "mesh", "file": export(on_floor, tmp_path, "b.ply")}]))
    case = build_case(cfg)
    ids = np.nonzero(case.wall_owner == 1)[0]
    assert len(ids) > 0
    x_w = case.particles.pos[ids]
    x_g, n = case.wall_ghosts.node[ids], case.wall_ghosts.normal[ids]
    assert (np.einsum("ij,ij->i", n, x_g - x_w) > 0).all()
    assert np.allclose(np.linalg.norm(n, axis=1), 1.0)
    assert not wall_shapes(cfg)[1].solid_mask(x_g).any()  # every ghost out of the solid
    # inside a box the closest surface point is on the nearest face: n its axis normal, |x_g − x_w| twice the depth
    depth = np.minimum(x_w - [0.4, 0.4, 0.1], [0.6, 0.6, 0.3] - x_w).min(axis=1)
    assert np.allclose(np.abs(n).max(axis=1), 1.0)
    assert np.allclose(np.linalg.norm(x_g - x_w, axis=1), 2 * depth)


@pytest.mark.parametrize("level, refused", [(0.4, True), (0.6, False)])
def test_a_water_level_is_checked_against_a_georeferenced_water_mesh_placed_in_the_case_frame(tmp_path, level,
                                                                                               refused):
    origin = np.array([530000.0, 180000.0, 12.0])
    entry = {"shape": "mesh", "file": export(sphere_mesh().apply_translation(origin), tmp_path, "g.obj"),
             "georeferenced": True, "water_level": level}
    path = write_case(tmp_path, [entry], [], site=f'[site]\ncrs = "EPSG:27700"\norigin = {_toml(origin)}\n')
    top = SPHERE_CENTRE[2] + SPHERE_RADIUS  # in the case frame; the mesh's top in the site CRS is 12 m higher
    if refused:
        with pytest.raises(CaseConfigError, match=r"fluid\[0\]\.water_level: 0\.4 m is below the block's top 0\.51 m"):
            load_case_config(path)
    else:
        assert load_case_config(path).fluid[0].top() == pytest.approx(top, abs=1e-6)
