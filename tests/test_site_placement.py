"""Placing a site's sewer on its terrain (issue 33): a coupled manhole's 3D opening without a centre goes to its
SWMM node's [COORDINATES] on the terrain's ground, and the terrain leaves the opening's hole ({boundary = …});
the refusals of a node without coordinates and of an opening no manhole couples, each naming its field."""

from __future__ import annotations

import numpy as np
import pytest
import rasterio
from rasterio.transform import Affine

from floodsph.case.build import build_case
from floodsph.case.site import swmm_node_coordinates
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import load_case_config
from floodsph.particles import KIND_BUFFER, KIND_WALL

from cli_runner import run_cli

WEST, SOUTH, Z0 = 530000.0, 180000.0, 10.0  #: the case origin in EPSG:27700 [m]
DX = 0.05
NODE = (530000.62, 180000.58)  #: where the SWMM node M1 lies [m]


def slope(x, y):
    """The ground above Z0 [m] at case-frame (x, y): 0.2 m falling 5 % along x and rising 2 % along y."""
    return 0.2 - 0.05 * np.asarray(x) + 0.02 * np.asarray(y)


def write_dem(path):
    cell, n = 0.1, 14
    c = -0.1 + (np.arange(n) + 0.5) * cell
    x, y = np.meshgrid(c, c[::-1])
    with rasterio.open(path, "w", driver="GTiff", width=n, height=n, count=1, dtype="float64", crs="EPSG:27700",
                       transform=Affine(cell, 0.0, WEST - 0.1, 0.0, -cell, SOUTH + 1.3)) as ds:
        ds.write(Z0 + slope(x, y), 1)


INP = """[TITLE]
placement test

[OPTIONS]
FLOW_UNITS CMS
ROUTING_STEP 0.1
VARIABLE_STEP 0

[JUNCTIONS]
;;Name Elev MaxDepth InitDepth SurDepth Aponded
M1     8.0  1.2      0.0       10       0

[OUTFALLS]
O1     7.5  FREE

[CONDUITS]
C1 M1 O1 10 0.013 0 0 0

[XSECTIONS]
C1 CIRCULAR 0.3 0 0 0 1

[COORDINATES]
;;Node X Y
{coords}
"""


def write_case(tmp_path, coords=f"M1 {NODE[0]} {NODE[1]}\nO1 530010.0 180000.0", opening="manhole",
               hole=True):
    write_dem(tmp_path / "ground.tif")
    (tmp_path / "net.inp").write_text(INP.format(coords=coords))
    hole_line = 'openings = [{boundary = "manhole"}]\n' if hole else ""
    text = f"""[case]
name = "placed"

[site]
crs = "EPSG:27700"
origin = [{WEST}, {SOUTH}, {Z0}]

[domain]
min = [0.0, 0.0, -0.4]
max = [1.2, 1.2, 0.6]

[particles]
dx = {DX}

[time]
t_end = 0.01
output_interval = 0.01

[[fluid]]
shape = "level"
min = [0.0, 0.0]
max = [1.2, 1.2]
level = 0.3

[[wall]]
name = "ground"
shape = "terrain"
file = "ground.tif"
window = [{WEST}, {SOUTH}, {WEST + 1.2}, {SOUTH + 1.2}]
{hole_line}
[[open_boundary]]
name = "manhole"
kind = "manhole"
radius = 0.15
normal = [0.0, 0.0, 1.0]

[coupling]
swmm = "net.inp"

[[coupling.manhole]]
node = "M1"
opening = "{opening}"
diameter = 0.3
"""
    path = tmp_path / "case.toml"
    path.write_text(text)
    return path


def test_swmm_coordinates_are_read_by_node_skipping_comments():
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as d:
        f = Path(d) / "n.inp"
        f.write_text(INP.format(coords="M1 1.5 2.5 ; a comment\n;;O1 3 4\nO1 3.0 4.0"))
        assert swmm_node_coordinates(f) == {"M1": (1.5, 2.5), "O1": (3.0, 4.0)}


def test_a_manhole_without_center_stands_at_its_node_on_the_terrain_in_its_hole(tmp_path):
    cfg = load_case_config(write_case(tmp_path))
    (zone,) = cfg.open_boundary
    x, y = NODE[0] - WEST, NODE[1] - SOUTH
    assert zone.center[:2] == pytest.approx([x, y], abs=1e-9)
    # the ground there: the bilinear DEM of a plane is the plane
    assert zone.center[2] == pytest.approx(float(slope(x, y)), abs=1e-9)
    (hole,) = cfg.wall[0].openings
    assert hole.boundary is None and hole.center == pytest.approx([x, y]) and hole.radius == 0.15
    case = build_case(cfg)
    p = case.particles
    pos, kind = p.pos[: p.n], p.kind[: p.n]
    r = np.hypot(pos[:, 0] - x, pos[:, 1] - y)
    assert not np.any((kind == KIND_WALL) & (r < 0.15 - DX / 2))  # the terrain leaves the hole open
    buffer = pos[kind == KIND_BUFFER]
    assert len(buffer) and np.all(buffer[:, 2] < zone.center[2])  # the buffer lies under the opening
    # the water stands on the ground around it, not in the hole
    assert not np.any((kind == 0) & (r < 0.15 - DX / 2) & (pos[:, 2] < zone.center[2]))


def test_a_terrain_without_the_hole_is_refused_where_the_buffer_meets_it(tmp_path):
    with pytest.raises(CaseConfigError) as err:
        build_case(load_case_config(write_case(tmp_path, hole=False)))
    assert any(p.startswith("open_boundary[0]") and "wall[0]" in m for p, m in err.value.problems)


def test_a_node_without_coordinates_exits_2_naming_the_manhole_node(tmp_path):
    path = write_case(tmp_path, coords="O1 530010.0 180000.0")
    with pytest.raises(CaseConfigError) as err:
        load_case_config(path)
    (where, message), = err.value.problems
    assert where == "coupling.manhole[0].node" and "'M1'" in message and "[COORDINATES]" in message
    code, _, out = run_cli(["run", str(path), "--out", str(tmp_path / "run"), "--no-progress"])
    assert code == 2 and "coupling.manhole[0].node" in out and not (tmp_path / "run").exists()


def test_an_opening_without_center_that_no_manhole_couples_is_refused_naming_its_center(tmp_path):
    text = write_case(tmp_path).read_text().replace('opening = "manhole"', 'opening = "elsewhere"')
    (tmp_path / "case.toml").write_text(text)
    with pytest.raises(CaseConfigError) as err:
        load_case_config(tmp_path / "case.toml")
    assert [p for p, _ in err.value.problems] == ["open_boundary[0].center"]


def test_a_node_off_the_terrain_is_refused_naming_the_opening_center(tmp_path):
    path = write_case(tmp_path, coords="M1 530005.0 180005.0\nO1 530010.0 180000.0")
    with pytest.raises(CaseConfigError) as err:
        load_case_config(path)
    assert [p for p, _ in err.value.problems] == ["open_boundary[0].center"]
