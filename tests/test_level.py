"""[[fluid]] shape = "level" (issue 33): water at rest up to a level over whatever walls lie below it, in the columns
of the global lattice over a horizontal region, hydrostatic, never inside a solid; and the walls' bed heights it
stands on."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floodsph.budget import estimate_budget
from floodsph.case.build import build_case
from floodsph.case.shapes import wall_shapes
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import validate_config
from floodsph.particles import KIND_FLUID
from floodsph.physics.eos import hydrostatic_density
from floodsph.simulation import Simulation

G = 9.81


def _case(fluid: dict, walls: list[dict], dx: float = 0.02, lo=(-0.1, -0.1, -0.1), hi=(0.55, 0.4, 0.3), **extra) -> dict:
    return {"case": {"name": "level"}, "domain": {"min": list(lo), "max": list(hi)}, "particles": {"dx": dx},
            "time": {"t_end": 0.1, "output_interval": 0.1}, "fluid": [fluid], "wall": walls, **extra}


def _fluid(case) -> np.ndarray:
    p = case.particles
    return p.pos[:p.n][p.kind[:p.n] == KIND_FLUID]


#: a tank 0.4 × 0.3 m, a building taller than the water standing in it and a kerb under water along its y = 0
#: side, both off the 0.02 m lattice
TANK = {"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.4, 0.3, 0.2]}
BUILDING = {"shape": "block", "min": [0.1, 0.13, 0.0], "max": [0.21, 0.2, 0.15]}
KERB = {"shape": "block", "min": [0.3, 0.0, 0.0], "max": [0.4, 0.08, 0.04]}
LEVEL = 0.1


def test_a_pond_in_a_tank_fills_to_the_level_around_a_building_and_over_a_kerb_never_inside_a_wall():
    dx = 0.02
    cfg = validate_config(_case({"shape": "level", "level": LEVEL, "min": [0.0, 0.0], "max": [0.4, 0.3]},
                                [TANK, BUILDING, KERB]))
    case = build_case(cfg)
    pos = _fluid(case)
    walls = wall_shapes(cfg)
    assert not any(w.solid_mask(pos).any() for w in walls)
    assert not np.all((pos > BUILDING["min"]) & (pos < BUILDING["max"]), axis=1).any()
    # no particle's cell reaches into the building (whose faces x = 0.21, y = 0.13 pass through columns)
    outside = np.max(np.concatenate([BUILDING["min"][:2] - pos[:, :2], pos[:, :2] - BUILDING["max"][:2]], axis=1),
                     axis=1)
    assert outside.min() >= 0.5 * dx * (1 - 1e-6)
    assert np.all((pos[:, :2] > 0.0) & (pos[:, :2] < [0.4, 0.3])) and pos[:, 2].min() > 0.0
    # the top particles' cells reach the level within dx/2, over the floor and over the kerb alike
    over_kerb = np.all((pos[:, :2] > KERB["min"][:2]) & (pos[:, :2] < KERB["max"][:2]), axis=1)
    assert pos[over_kerb, 2].min() == pytest.approx(0.04 + 0.5 * dx)
    for part in (over_kerb, ~over_kerb):
        assert abs(pos[part, 2].max() + 0.5 * dx - LEVEL) <= 0.5 * dx
    # analytical volume: the tank to the level less the building's footprint and the kerb
    volume = 0.4 * 0.3 * LEVEL - 0.11 * 0.07 * LEVEL - 0.1 * 0.08 * 0.04
    assert len(pos) == pytest.approx(volume / dx**3, rel=0.04)
    assert estimate_budget(cfg).fluid == pytest.approx(len(pos), rel=0.10)
    # hydrostatic from the level: ρ0 at the level, ρ0 g (level − z) below
    rho = case.particles.rho[:case.particles.n][case.particles.kind[:case.particles.n] == KIND_FLUID]
    np.testing.assert_allclose(rho, hydrostatic_density(LEVEL - pos[:, 2], 1000.0, G, case.constants.B,
                                                        case.constants.gamma), rtol=1e-12)


def test_a_polygon_region_fills_its_columns_on_the_global_lattice_to_area_times_depth():
    dx = 0.02
    triangle = [[0.0, 0.0], [0.4, 0.0], [0.0, 0.3]]
    cfg = validate_config(_case({"shape": "level", "level": 0.06, "polygon": triangle},
                                [{"shape": "plate", "min": [-0.05, -0.05], "max": [0.5, 0.35], "z": 0.0}]))
    pos = _fluid(build_case(cfg))
    lattice = (pos[:, :2] - (-0.1)) / dx - 0.5  # the global lattice's columns: whole numbers
    np.testing.assert_allclose(lattice, np.rint(lattice), atol=1e-9)
    assert np.all(pos[:, 0] / 0.4 + pos[:, 1] / 0.3 < 1.0)
    assert len(pos) == pytest.approx(0.5 * 0.4 * 0.3 * 0.06 / dx**3, rel=0.05)
    assert estimate_budget(cfg).fluid == len(pos)


BEACH = [{"shape": "segment", "start": [0.0, 0.0], "end": [0.0, 0.3], "normal": [1.0, 0.0]},  # the back wall
         {"shape": "segment", "start": [0.0, 0.0], "end": [1.0, 0.15], "normal": [-0.15, 1.0]}]  # bed z = 0.15 x
SLOPE = 0.15  #: no column's depth is a whole number and a half of dx (no rounding tie) at dx = 0.01 m


def test_water_held_on_a_2d_beach_follows_the_sloping_bed_column_by_column_with_hydrostatic_density():
    dx, level = 0.01, 0.1
    cfg = validate_config(_case({"shape": "level", "level": level, "x_range": [0.0, 1.0]}, BEACH, dx=dx,
                                lo=(-0.1, -0.1), hi=(1.1, 0.4)))
    case = build_case(cfg)
    pos = _fluid(case)
    columns = np.unique(np.round(pos[:, 0], 9))
    np.testing.assert_allclose(columns, np.arange(len(columns)) * dx + 0.5 * dx)  # from x = 0 until the shore
    assert SLOPE * columns.max() < level <= SLOPE * (columns.max() + dx) + 0.5 * dx  # the shore: level / SLOPE
    for x in columns:
        z = np.sort(pos[np.isclose(pos[:, 0], x), 1])
        bed = SLOPE * x
        np.testing.assert_allclose(z, bed + (np.arange(len(z)) + 0.5) * dx)  # rows from the bed up
        assert len(z) == round((level - bed) / dx)
    assert len(pos) == pytest.approx(0.5 * (level / SLOPE) * level / dx**2, rel=0.03)  # the triangle's area
    rho = case.particles.rho[:case.particles.n][case.particles.kind[:case.particles.n] == KIND_FLUID]
    bottom = np.isclose(pos[:, 1], SLOPE * pos[:, 0] + 0.5 * dx)
    c = case.constants
    np.testing.assert_allclose(rho[bottom], hydrostatic_density(level - pos[bottom, 1], 1000.0, G, c.B, c.gamma),
                               rtol=1e-12)
    assert rho[bottom].max() > 1000.0 * (1 + 1000.0 * G * 0.08 / c.B) ** (1 / c.gamma) - 1e-9  # deep at the wall


def test_the_walls_give_the_height_water_stands_on_and_none_beside_them():
    cfg = validate_config(_case({"shape": "level", "level": 0.1, "min": [0.0, 0.0], "max": [0.4, 0.3]},
                                [{"shape": "plate", "min": [0.0, 0.0], "max": [0.4, 0.3], "z": 0.01,
                                  "openings": [{"center": [0.2, 0.15], "radius": 0.05}]},
                                 {"shape": "block", "min": [0.3, 0.2, 0.0], "max": [0.35, 0.25, 0.03]},
                                 TANK,
                                 {"shape": "cylinder", "center": [0.1, 0.1], "radius": 0.04, "z_min": -0.03,
                                  "z_max": 0.2, "bottom": True},
                                 {"shape": "pipe", "start": [0.0, 0.25, 0.1], "end": [0.4, 0.25, 0.1],
                                  "radius": 0.02}]))
    plate, block, tank, shaft, pipe = wall_shapes(cfg)
    xy = np.array([[0.05, 0.05], [0.2, 0.15], [0.32, 0.22], [0.1, 0.1], [0.45, 0.05]])
    # over the manhole too: water at rest stands on the opening's face (its open boundary's)
    np.testing.assert_array_equal(plate.bed_height(xy), [0.01, 0.01, 0.01, 0.01, np.nan])
    np.testing.assert_array_equal(block.bed_height(xy), [np.nan, np.nan, 0.03, np.nan, np.nan])  # its top
    np.testing.assert_array_equal(tank.bed_height(xy), [0.0, 0.0, 0.0, 0.0, np.nan])  # its floor
    np.testing.assert_array_equal(shaft.bed_height(xy), [np.nan, np.nan, np.nan, -0.03, np.nan])  # its bottom
    assert np.isnan(pipe.bed_height(xy)).all()
    floorless = wall_shapes(validate_config(_case({"shape": "level", "level": 0.1, "min": [0.0, 0.0],
                                                   "max": [0.4, 0.3]}, [{**TANK, "floor": False}])))[0]
    assert np.isnan(floorless.bed_height(xy)).all()
    back, bed = wall_shapes(validate_config(_case({"shape": "level", "level": 0.1, "x_range": [0.0, 1.0]}, BEACH,
                                                  lo=(-0.1, -0.1), hi=(1.1, 0.4))))
    x = np.array([[0.0], [0.25], [0.5], [1.2]])
    np.testing.assert_allclose(bed.bed_height(x), [np.nan, 0.0375, 0.075, np.nan])  # linear along it, within it
    assert np.isnan(back.bed_height(x)).all()  # a side wall: no bed


def test_a_level_below_every_bed_in_its_region_is_refused_on_its_level():
    for level in (0.005, -0.05):  # under dx/2 of water over the floor; under the floor
        with pytest.raises(CaseConfigError) as err:
            validate_config(_case({"shape": "level", "level": level, "min": [0.0, 0.0], "max": [0.4, 0.3]}, [TANK]))
        assert "fluid[0].level" in str(err.value) and "no water" in str(err.value)


@pytest.mark.parametrize("region, words", [
    ({}, "exactly one region"),
    ({"min": [0.0, 0.0], "max": [0.4, 0.3], "polygon": [[0, 0], [0.1, 0], [0, 0.1]]}, "polygon and min and max"),
    ({"polygon": [[0.0, 0.0], [0.1, 0.0]]}, "fluid[0].polygon: has 2 vertices"),
    ({"polygon": [[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]]}, "zero area"),
    ({"min": [0.0, 0.0]}, "fluid[0].max: a box region needs min and max"),
    ({"x_range": [0.0, 0.4]}, "x_range is 2D"),
])
def test_a_level_fluid_needs_exactly_one_region_of_its_dimension(region, words):
    with pytest.raises(CaseConfigError) as err:
        validate_config(_case({"shape": "level", "level": 0.1, **region}, [TANK]))
    assert words in str(err.value)


def test_a_2d_level_fluid_needs_an_x_range():
    with pytest.raises(CaseConfigError, match=r"fluid\[0\].x_range: a 2D level fluid's region is x_range"):
        validate_config(_case({"shape": "level", "level": 0.1, "min": [0.0, 0.0], "max": [0.4, 0.3]}, BEACH,
                              lo=(-0.1, -0.1), hi=(1.1, 0.4)))


@pytest.mark.long
def test_a_pond_over_a_kerb_stays_at_rest_after_the_start_up_transient():
    """A 0.4 × 0.3 m pool 0.1 m deep over a 0.04 m kerb at dx = 0.02 m (mDBC default walls, α = 0.1): the
    start-up transient is the solver's (without the kerb the particles are a box block's: up to 1.7 % of
    √(g H) before 0.2 s, 3 % with the default α = 0.01); from 0.25 to 0.5 s the largest speed stays under 1 %
    of √(g H) (measured 0.66 %)."""
    depth = 0.1
    cfg = validate_config(_case({"shape": "level", "level": depth, "min": [0.0, 0.0], "max": [0.4, 0.3]},
                                [TANK, KERB], physics={"alpha": 0.1},
                                time={"t_end": 0.5, "output_interval": 0.05}))
    speeds = []

    def record(index, time, p):
        f = p.kind[:p.n] == KIND_FLUID
        speeds.append((time, np.linalg.norm(p.vel[:p.n][f], axis=1).max()))

    Simulation(build_case(cfg), on_frame=[record]).run()
    late = [v for t, v in speeds if t >= 0.25 - 1e-9]
    assert len(late) == 6 and max(late) < 0.01 * math.sqrt(G * depth)
