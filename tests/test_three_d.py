"""3D cases (issue 17, first part): cylinders, plates with openings and shafts, the 3D smoothing length,
a round tank at rest, a 3D dam break through the command line."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from floodsph.budget import estimate_budget
from floodsph.case.build import build_case
from floodsph.cli import main
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import config_to_toml, load_case_config, validate_config
from floodsph.particles import KIND_BUFFER, KIND_FLUID, KIND_WALL
from floodsph.runner import run_case
from floodsph.simulation import Simulation


def _nearest(a: np.ndarray, b: np.ndarray | None = None, chunk: int = 1500) -> np.ndarray:
    """Distance from each point of a to its nearest point of b (of a itself, others only)."""
    same = b is None
    b = a if same else b
    out = np.empty(len(a))
    for i in range(0, len(a), chunk):
        d = np.sqrt(((a[i:i + chunk, None, :] - b[None, :, :]) ** 2).sum(-1))
        if same:
            d[np.arange(d.shape[0]), np.arange(i, i + d.shape[0])] = np.inf
        out[i:i + chunk] = d.min(axis=1)
    return out


def _street_with_manhole(dx=0.025):
    """A 1 m × 0.3 m street (plate with a circular opening, box sides without floor) over a shaft."""
    return {
        "case": {"name": "street-3d"},
        "domain": {"min": [-0.15, -0.15, -0.5], "max": [1.15, 0.45, 0.4]},
        "particles": {"dx": dx}, "walls": {"condition": "dbc"},
        "time": {"t_end": 0.02, "output_interval": 0.01},
        "fluid": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.3, 0.3, 0.2]},
                  {"shape": "cylinder", "center": [0.7, 0.15], "radius": 0.1, "z_min": -0.3, "z_max": 0.0}],
        "wall": [{"shape": "plate", "min": [0.0, 0.0], "max": [1.0, 0.3], "z": 0.0,
                  "openings": [{"center": [0.7, 0.15], "radius": 0.1}]},
                 {"shape": "cylinder", "center": [0.7, 0.15], "radius": 0.1, "z_min": -0.3, "z_max": 0.0,
                  "bottom": True},
                 {"shape": "box", "min": [0.0, 0.0, 0.0], "max": [1.0, 0.3, 0.3], "floor": False}],
    }


def test_a_shaft_under_a_plate_and_box_sides_join_without_gaps_or_doubled_particles():
    dx = 0.025
    case = build_case(validate_config(_street_with_manhole(dx)))
    p = case.particles
    pos, kind = p.pos[:p.n], p.kind[:p.n]
    wall, fluid = pos[kind == KIND_WALL], pos[kind == KIND_FLUID]
    d = _nearest(wall)
    assert d.min() >= 0.6 * dx - 1e-12  # no doubled particles where the walls meet
    assert np.median(d) == pytest.approx(dx, rel=1e-9)
    # no hole in the plate's band around the shaft: every point of the band is within 0.75 dx of a wall particle
    xs, ys = np.meshgrid(np.linspace(0.5, 0.9, 33), np.linspace(0.0, 0.3, 25), indexing="ij")
    probes = np.array([[x, y, z] for x, y in zip(xs.ravel(), ys.ravel()) for z in (-0.5 * dx, -1.5 * dx, -2.5 * dx)])
    probes = probes[np.hypot(probes[:, 0] - 0.7, probes[:, 1] - 0.15) > 0.1]
    assert _nearest(probes, wall).max() <= 0.75 * dx
    # the water in the shaft and on the street keeps clear of every wall
    assert _nearest(fluid, wall).min() > 0.5 * dx
    shaft = np.hypot(fluid[:, 0] - 0.7, fluid[:, 1] - 0.15) < 0.1
    assert shaft.sum() == pytest.approx(math.pi * 0.1**2 * 0.3 / dx**3, rel=0.08)
    budget = estimate_budget(validate_config(_street_with_manhole(dx)))
    assert budget.particles == pytest.approx(p.n, rel=0.10)


def test_cylinder_shell_rings_are_a_particle_spacing_apart_on_every_layer():
    dx, radius = 0.02, 0.12
    cfg = validate_config({
        "case": {"name": "shell"}, "domain": {"min": [-0.25, -0.25, -0.15], "max": [0.25, 0.25, 0.35]},
        "particles": {"dx": dx}, "walls": {"condition": "dbc"}, "time": {"t_end": 0.01, "output_interval": 0.01},
        "fluid": [{"shape": "cylinder", "center": [0.0, 0.0], "radius": radius, "z_min": 0.0, "z_max": 0.2}],
        "wall": [{"shape": "cylinder", "center": [0.0, 0.0], "radius": radius, "z_min": 0.0, "z_max": 0.3}]})
    p = build_case(cfg).particles
    wall = p.pos[:p.n][p.kind[:p.n] == KIND_WALL]
    r = np.hypot(wall[:, 0], wall[:, 1])
    layers = cfg.wall_layers(0)
    for k in range(layers):
        ring = wall[(np.abs(r - (radius + (k + 0.5) * dx)) < 1e-9) & (np.abs(wall[:, 2] - 0.01) < 1e-9)]
        theta = np.sort(np.arctan2(ring[:, 1], ring[:, 0]))
        arc = np.diff(np.concatenate([theta, theta[:1] + 2 * np.pi])) * (radius + (k + 0.5) * dx)
        assert np.allclose(arc, dx, rtol=0.05), k
    assert len(np.unique(np.round(wall[:, 2], 9))) == round(0.3 / dx)


@pytest.mark.long
def test_a_round_tank_in_3d_holds_hydrostatic_pressure_within_3_percent():
    """Still water 0.2 m deep in a cylinder of radius 0.12 m (shell with bottom, DBC), dx = 0.02 m (10
    layers), the default h = 1.5 dx: after 1.5 s (the start-up oscillation has decayed) the pressure
    binned by height is ρ0 g (H − z) within 3 % (benchmarks/three_d_smoothing_length.py: +0.6 … +2.0 %).
    The top bin, which reaches to 2 dx under the surface, is the worst and grows as the tank narrows
    (more of it within 2h of the curved wall): +3.6 % at radius 0.1 m, +4.5 % at 0.1 m and dx = 0.025 m."""
    dx, depth = 0.02, 0.2
    cfg = validate_config({
        "case": {"name": "round-tank"}, "domain": {"min": [-0.25, -0.25, -0.15], "max": [0.25, 0.25, 0.35]},
        "particles": {"dx": dx}, "walls": {"condition": "dbc"}, "physics": {"alpha": 0.05},
        "time": {"t_end": 1.5, "output_interval": 1.5},
        "fluid": [{"shape": "cylinder", "center": [0.0, 0.0], "radius": 0.12, "z_min": 0.0, "z_max": depth}],
        "wall": [{"shape": "cylinder", "center": [0.0, 0.0], "radius": 0.12, "z_min": 0.0, "z_max": 0.3,
                  "bottom": True}]})
    case = build_case(cfg)
    assert case.constants.h == pytest.approx(1.5 * dx)
    sim = Simulation(case)
    mass0 = sim.particles.fluid_mass()
    sim.run()
    sim.refresh_pressure()
    p = sim.particles
    f = p.kind[:p.n] == KIND_FLUID
    z, press = p.pos[:p.n, 2][f], p.press[:p.n][f]
    for z_lo in np.arange(0.0, depth - 3 * dx, 2 * dx):
        sel = (z >= z_lo) & (z < z_lo + 2 * dx)
        assert press[sel].mean() == pytest.approx((1000.0 * 9.81 * (depth - z[sel])).mean(), rel=0.03), z_lo
    assert z.min() > 0.0 and np.hypot(p.pos[:p.n, 0][f], p.pos[:p.n, 1][f]).max() < 0.12
    assert p.fluid_mass() == pytest.approx(mass0, rel=1e-12)


def test_the_3d_default_smoothing_length_is_one_and_a_half_spacings_and_2d_keeps_the_studys():
    three = load_case_config("dambreak-dry", overrides=["domain.min=[-0.2,-0.1,-0.2]", "domain.max=[0.8,0.2,0.6]",
                                                        "fluid.0.min=[0.0,0.0,0.0]", "fluid.0.max=[0.146,0.1,0.292]",
                                                        "wall.0.min=[0.0,0.0,0.0]", "wall.0.max=[0.584,0.1,0.5]",
                                                        'walls.condition="dbc"', "fluid.0.velocity=[0.0,0.0,0.0]",
                                                        "gauge=[]"], dx=0.02)
    assert three.dim == 3 and three.h == pytest.approx(1.5 * 0.02)
    assert load_case_config("dambreak-dry", dx=0.02).h == pytest.approx(math.sqrt(2) * 0.02)
    back = validate_config(__import__("tomllib").loads(config_to_toml(three)))
    assert back.physics.coef_h == pytest.approx(math.sqrt(3) / 2) and back.h == pytest.approx(three.h)


@pytest.mark.parametrize("entry, field, words", [
    ({"fluid": [{"shape": "cylinder", "center": [0.1, 0.1], "radius": 0.05, "z_min": 0.0, "z_max": 0.1}]},
     "fluid[0]", "cylinder blocks need a 3D domain"),
    ({"wall": [{"shape": "plate", "min": [0.0, 0.0], "max": [1.0, 1.0], "z": 0.0}]}, "wall[0]", "plate walls need a 3D"),
    ({"wall": [{"shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.4], "floor": False}]}, "wall[0].floor", "3D"),
])
def test_3d_shapes_in_a_2d_case_are_refused_on_their_field(entry, field, words):
    cfg = {"case": {"name": "flat"}, "domain": {"min": [-0.1, -0.1], "max": [0.5, 0.5]}, "particles": {"dx": 0.02},
           "time": {"t_end": 0.1, "output_interval": 0.1}, "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [0.2, 0.2]}], **entry}
    with pytest.raises(CaseConfigError) as err:
        validate_config(cfg)
    assert any(p == field and words in m for p, m in err.value.problems), err.value.problems


@pytest.mark.parametrize("opening", [{"center": [5.98, 0.15], "radius": 0.05}, {"center": [3.0, 0.15], "radius": 1e300},
                                     {"min": [2.9, -0.1], "max": [3.1, 0.1]}])
def test_a_plate_opening_that_reaches_outside_its_plate_is_refused_on_its_field(opening):
    with pytest.raises(CaseConfigError) as err:
        load_case_config("manhole-street-3d", overrides=[f"wall.0.openings=[{_inline(opening)}]"])
    assert any(p == "wall[0].openings[0]" and "outside the plate" in m for p, m in err.value.problems)


def _inline(table: dict) -> str:
    return "{" + ", ".join(f"{k} = {v!r}" for k, v in table.items()) + "}"


def test_a_tiny_3d_dam_break_runs_end_to_end_through_the_command_line(tmp_path, capsys):
    case = tmp_path / "dam3d.toml"
    case.write_text("""
[case]
name = "dam3d"
[domain]
min = [-0.1, -0.1, -0.1]
max = [0.5, 0.2, 0.3]
[particles]
dx = 0.02
[walls]
condition = "dbc"
[time]
t_end = 0.05
output_interval = 0.025
[[fluid]]
shape = "box"
min = [0.0, 0.0, 0.0]
max = [0.1, 0.1, 0.2]
[[wall]]
shape = "box"
min = [0.0, 0.0, 0.0]
max = [0.4, 0.1, 0.25]
[[gauge]]
kind = "surface"
name = "eta"
x = 0.05
y = 0.05
""")
    out = tmp_path / "run"
    assert main(["run", str(case), "--out", str(out), "--no-progress"]) == 0
    log = capsys.readouterr().out
    assert "kg/m" not in log and " kg" in log
    summary = json.loads((out / "summary.json").read_text())
    assert summary["status"] == "completed" and summary["mass_final_kg"] == pytest.approx(summary["mass_initial_kg"])
    assert sorted(q.name for q in (out / "vtk").iterdir()) == ["frame_00000.vtu", "frame_00001.vtu", "frame_00002.vtu"]
    assert (out / "gauges" / "eta.csv").is_file()
    # η(x, y) on a grid at t = 0: the 0.2 m column over x < 0.1 m, the dry bed beyond
    grid_csv, grid_png = tmp_path / "grid.csv", tmp_path / "grid.png"
    assert main(["profile", str(out), "--time", "0", "--grid", "20", "5", "--csv", str(grid_csv), "--png",
                 str(grid_png)]) == 0
    rows = np.loadtxt(grid_csv, delimiter=",", skiprows=2)
    assert rows.shape == (100, 3)
    inner = (rows[:, 0] > 0.03) & (rows[:, 0] < 0.07) & (rows[:, 1] > 0.03) & (rows[:, 1] < 0.07)
    assert np.all(np.abs(rows[inner, 2] - 0.2) < 0.02)
    assert np.all(rows[rows[:, 0] > 0.15, 2] < 0.02)
    assert grid_png.stat().st_size > 5_000
    line = tmp_path / "line.csv"
    assert main(["profile", str(out), "--time", "0", "--y", "0.05", "--csv", str(line)]) == 0
    assert "y=0.05 m" in line.read_text().splitlines()[0]


def _disk_inlet_case(**zone):
    dx = 0.02
    return {
        "case": {"name": "disk-inlet"}, "domain": {"min": [-0.1, -0.1, -0.15], "max": [0.5, 0.5, 0.5]},
        "particles": {"dx": dx}, "walls": {"condition": "dbc"}, "physics": {"alpha": 0.05},
        "time": {"t_end": 0.6, "output_interval": 0.032},
        "fluid": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, 0.1]}],
        "wall": [{"shape": "plate", "min": [0.0, 0.0], "max": [0.4, 0.4], "z": 0.0,
                  "openings": [{"center": [0.2, 0.2], "radius": 0.05}]},
                 {"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.4, 0.4, 0.4], "floor": False}],
        "open_boundary": [{"name": "disk", "kind": "inlet", "center": [0.2, 0.2, 0.0], "radius": 0.05,
                           "normal": [0.0, 0.0, 1.0], "velocity": {"mode": "flow_rate", "q": 0.002,
                                                                    "direction": [0.0, 0.0, 1.0]},
                           "density": {"mode": "hydrostatic", "water_level": 0.1}, **zone}],
    }


@pytest.mark.long
def test_a_3d_disk_inlet_under_a_plate_opening_delivers_rho_q_t():
    """A disk inlet of radius 0.05 m in a plate's manhole opening, flow rate 0.002 m³/s: over whole layer
    periods it delivers ρ0 Q within 1 %, its buffer keeps its particles and the mass book is exact. The
    16 buffer columns carry 0.0064 m² (the disk is 0.00785 m²): the speed is set from the columns' area."""
    case = build_case(validate_config(_disk_inlet_case()))
    zone = case.zones[0]
    columns = np.count_nonzero(case.particles.kind[:case.particles.n] == KIND_BUFFER) // 3  # 3 layers
    assert columns == 16 and zone.velocity_at(0.0)[2] == pytest.approx(0.002 / (columns * 0.02**2))
    sim = Simulation(case)
    rows = []
    sim.on_frame.append(lambda i, t, p: rows.append((t, sim.mass_in_kg, p.fluid_mass(),
                                                     np.count_nonzero(p.kind[:p.n] == KIND_BUFFER))))
    sim.run()
    t, m_in, fluid, buffers = np.array(rows).T
    period = 0.02 / zone.velocity_at(0.0)[2]  # one layer crosses every dx / v = 0.064 s
    i0, i1 = np.searchsorted(t, 2 * period - 1e-9), np.searchsorted(t, 8 * period - 1e-9)
    assert (m_in[i1] - m_in[i0]) / (t[i1] - t[i0]) == pytest.approx(1000.0 * 0.002, rel=0.01)
    assert set(buffers) == {48}
    assert np.max(np.abs(fluid - fluid[0] - m_in)) < 1e-9 * fluid[0]


@pytest.mark.parametrize("zone, field, words", [
    ({"radius": None, "half_sizes": None}, "open_boundary[0].radius", "exactly one of radius"),
    ({"start": [0.15, 0.2, 0.0]}, "open_boundary[0].center", "not both"),
    ({"center": None, "radius": None, "start": [0.15, 0.2, 0.0], "end": [0.25, 0.2, 0.0]},
     "open_boundary[0].center", "planar opening"),
])
def test_a_3d_open_boundary_is_a_planar_opening_refused_on_its_field(zone, field, words):
    cfg = _disk_inlet_case(**zone)
    cfg["open_boundary"][0] = {k: v for k, v in cfg["open_boundary"][0].items() if v is not None}
    with pytest.raises(CaseConfigError) as err:
        validate_config(cfg)
    assert any(p == field and words in m for p, m in err.value.problems), err.value.problems


def test_a_rectangular_3d_opening_fills_its_buffer_on_the_plane_lattice():
    cfg = _disk_inlet_case(radius=None, half_sizes=[0.04, 0.02])
    cfg["wall"][0]["openings"] = [{"min": [0.16, 0.18], "max": [0.24, 0.22]}]
    case = build_case(validate_config({**cfg, "open_boundary": [
        {k: v for k, v in cfg["open_boundary"][0].items() if v is not None}]}))
    p = case.particles
    buf = p.pos[:p.n][p.kind[:p.n] == KIND_BUFFER]
    assert len(buf) == 4 * 2 * 3  # 0.08 m × 0.04 m at dx = 0.02 m, 3 layers
    assert np.all(np.abs(buf[:, 0] - 0.2) < 0.04) and np.all(np.abs(buf[:, 1] - 0.2) < 0.02) and np.all(buf[:, 2] < 0)


def test_3d_extrapolation_reproduces_a_linear_field_at_the_buffer_exactly():
    """The 4×4 first-order system at the ghost nodes of a disk buffer under still water reproduces a
    linear density field ρ = a + b·x (its first-order consistency), on every buffer layer it solves."""
    from floodsph.nnps.cell_list import CellGrid, CellList
    from floodsph.particles import ParticleSet
    from floodsph.physics.extrapolation import BufferExtrapolator
    from floodsph.physics.kernels import kernel_tuple
    from floodsph.physics.zones import pack_zones

    cfg = _disk_inlet_case(velocity={"mode": "imposed", "value": [0.0, 0.0, 0.0]}, density={"mode": "extrapolated"},
                           kind="manhole")
    case = build_case(validate_config(cfg))
    p = case.particles
    n = p.n
    fluid = p.kind[:n] == KIND_FLUID
    field = lambda x: 1000.0 + 3.0 * x[:, 0] - 2.0 * x[:, 1] + 5.0 * x[:, 2]  # noqa: E731
    p.rho[:n][fluid] = field(p.pos[:n][fluid])
    c = case.constants
    grid = CellGrid.covering(case.domain_min, case.domain_max, 2.0 * c.h * 1.02)
    cells = CellList(grid, p.capacity)
    cells.sort(p, ParticleSet.empty(3, p.capacity))
    n = p.n
    method = BufferExtrapolator(kernel_tuple(3, c.h)).apply(p, cells, pack_zones(case.zones, 3))
    buf = p.kind[:n] == KIND_BUFFER
    first = buf & (method == 2)
    assert first.sum() >= 0.75 * buf.sum()  # most ghost nodes have a regular system
    np.testing.assert_allclose(p.rho[:n][first], field(p.pos[:n][first]), rtol=0, atol=1e-9)
    assert np.all(method[buf] > 0)  # the rest take the Shepard value


@pytest.mark.long
def test_a_closed_3d_manhole_with_extrapolated_density_holds_the_hydrostatic_pressure_under_still_water():
    cfg = _disk_inlet_case(velocity={"mode": "imposed", "value": [0.0, 0.0, 0.0]}, density={"mode": "extrapolated"},
                           kind="manhole")
    cfg["time"] = {"t_end": 0.3, "output_interval": 0.3}
    case = build_case(validate_config(cfg))
    sim = Simulation(case)
    sim.run()
    sim.refresh_pressure()
    p = sim.particles
    buf = p.kind[:p.n] == KIND_BUFFER
    depth = 0.1 - p.pos[:p.n, 2][buf]
    np.testing.assert_allclose(p.press[:p.n][buf], 1000.0 * 9.81 * depth, rtol=0.04)  # measured: within 2.7 %
    assert buf.sum() == 48 and p.fluid_mass() == pytest.approx(sim.mass_initial_kg + sim.mass_in_kg - sim.mass_out_kg)


def test_the_3d_manhole_street_runs_and_closes_its_mass_book(tmp_path):
    """The built-in manhole-street-3d at Δl = 0.04 m for 0.1 s: the jet's inflow is all in the fluid's
    mass (kg, 3D), to round-off, and it is the flow rate's ρ0 Q t within a particle layer."""
    summary, run_dir = run_case("manhole-street-3d", out=tmp_path / "run", dx=0.04, t_end=0.1, progress=False,
                                log=lambda m: None)
    assert summary["status"] == "completed"
    gained = summary["mass_final_kg"] - summary["mass_initial_kg"]
    assert gained == pytest.approx(summary["mass_in_kg"] - summary["mass_out_kg"], abs=1e-9)
    layer = 1000.0 * 0.04**3 * summary["particles_buffer"] / 3  # one layer of the disk's columns
    assert abs(summary["mass_in_kg"] - 1000.0 * 0.015 * 0.1) <= layer


def _spheric_test2(dx=0.05, t_end=0.05):
    """SPHERIC Test 2's geometry (header of ../shared/data/validation/spheric_test2_kleefsman2005_*.csv):
    tank 3.22 × 1 × 1 m, water x ∈ [1.992, 3.22] m 0.55 m deep, box 0.161 × 0.403 × 0.161 m."""
    return {
        "case": {"name": "spheric-test2-geometry"},
        "domain": {"min": [-0.3, -0.3, -0.3], "max": [3.52, 1.3, 1.1]},
        "particles": {"dx": dx}, "walls": {"condition": "dbc"},
        "time": {"t_end": t_end, "output_interval": t_end},
        "fluid": [{"shape": "box", "min": [1.992, 0.0, 0.0], "max": [3.22, 1.0, 0.55]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [3.22, 1.0, 1.0]},
                 {"shape": "block", "min": [0.6635, 0.2955, 0.0], "max": [0.8245, 0.6985, 0.161]}],
    }


def test_a_block_obstacle_is_solid_layers_with_the_fluid_kept_outside():
    dx = 0.05
    cfg = validate_config(_spheric_test2(dx))
    case = build_case(cfg)
    p = case.particles
    wall = p.pos[:p.n][p.kind[:p.n] == KIND_WALL]
    lo, hi = np.array([0.6635, 0.2955, 0.0]), np.array([0.8245, 0.6985, 0.161])
    block = wall[np.all((wall > lo) & (wall < hi), axis=1)]
    assert len(block) == round(0.161 / dx) * round(0.403 / dx) * round(0.161 / dx)  # thin: solid
    assert estimate_budget(cfg).particles == pytest.approx(p.n, rel=0.10)
    bad = _spheric_test2(dx)
    bad["fluid"].append({"shape": "box", "min": [0.65, 0.3, 0.05], "max": [0.75, 0.5, 0.15]})
    with pytest.raises(CaseConfigError, match="overlaps wall"):
        build_case(validate_config(bad))


def test_a_2d_dam_break_against_a_block_keeps_every_particle_out_of_it_with_mdbc_walls():
    cfg = validate_config({
        "case": {"name": "block-2d"}, "domain": {"min": [-0.1, -0.1], "max": [1.1, 0.6]},
        "particles": {"dx": 0.01}, "time": {"t_end": 0.4, "output_interval": 0.4},
        "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [0.3, 0.3]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0], "max": [1.0, 0.5]},
                 {"shape": "block", "min": [0.6, 0.0], "max": [0.7, 0.1]}]})
    assert cfg.walls.condition == "mdbc"
    sim = Simulation(build_case(cfg))
    sim.run()
    p = sim.particles
    f = p.pos[:p.n][p.kind[:p.n] == KIND_FLUID]
    inside = (f[:, 0] > 0.6) & (f[:, 0] < 0.7) & (f[:, 1] < 0.1)
    assert not inside.any() and f[:, 0].max() > 0.7  # the wave went over it, not through it
    assert sim.stats.status == "completed"


def test_an_extruded_polygon_fills_its_prism_on_the_lattice_and_needs_y_in_3d_only():
    """A sloping reservoir (a trapezium in x–z) swept across a 0.3 m street: every particle inside the prism,
    the count within 3 % of area × width / dx³ (and of the budget's estimate), the hydrostatic density
    from the prism's top."""
    dx = 0.02
    wedge = {"shape": "polygon", "vertices": [[0.0, 0.0], [0.6, 0.0], [0.6, 0.1], [0.0, 0.3]], "y": [0.0, 0.3]}
    cfg = validate_config({
        "case": {"name": "wedge"}, "domain": {"min": [-0.1, -0.1, -0.1], "max": [1.1, 0.4, 0.5]},
        "particles": {"dx": dx}, "time": {"t_end": 0.01, "output_interval": 0.01},
        "fluid": [wedge], "wall": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [1.0, 0.3, 0.4]}]})
    assert cfg.dim == 3 and cfg.fluid[0].bounds() == ([0.0, 0.0, 0.0], [0.6, 0.3, 0.3])
    case = build_case(cfg)
    p = case.particles
    f = p.kind[:p.n] == KIND_FLUID
    pos = p.pos[:p.n][f]
    x, y, z = pos.T
    assert np.all((y > 0) & (y < 0.3) & (x > 0) & (x < 0.6) & (z > 0) & (z < 0.3 - x / 3 + 1e-9))
    expected = 0.5 * (0.3 + 0.1) * 0.6 * 0.3 / dx**3
    assert len(pos) == pytest.approx(expected, rel=0.03)
    assert estimate_budget(cfg).particles == pytest.approx(p.n, rel=0.10)
    assert len(np.unique(np.round(y, 9))) == round(0.3 / dx)  # whole lattice layers across the street
    lowest = np.argmin(z)
    assert p.rho[:p.n][f][lowest] > 1000.0  # hydrostatic below the prism's top (0.3 m)
    base = {"case": {"name": "w"}, "particles": {"dx": dx}, "time": {"t_end": 0.01, "output_interval": 0.01}}
    with pytest.raises(CaseConfigError) as err:
        validate_config({**base, "domain": {"min": [-0.1, -0.1, -0.1], "max": [1.1, 0.4, 0.5]},
                         "fluid": [{k: v for k, v in wedge.items() if k != "y"}]})
    assert any(q == "fluid[0].y" and "swept along y" in m for q, m in err.value.problems)
    with pytest.raises(CaseConfigError) as err:
        validate_config({**base, "domain": {"min": [-0.1, -0.1], "max": [1.1, 0.5]}, "fluid": [wedge]})
    assert any(q == "fluid[0].y" and "leave y out" in m for q, m in err.value.problems)


@pytest.mark.long
def test_a_3d_pressure_outlet_gets_the_pressure_feedback_by_default_and_drains_towards_its_level(tmp_path):
    """A disk outlet with an extrapolated velocity and a hydrostatic density at 0.06 m under 0.1 m of still water:
    the feedback is on with c_ref = √(g H_max) and drains the tank (measured 1.18 kg in 0.3 s), four times what
    the pure extrapolation lets out (0.29 kg); set at the water's own level (0.1 m) it lets nothing out."""
    out = {}
    for level, feedback in ((0.1, None), (0.06, None), (0.06, False)):
        velocity = {"mode": "extrapolated"} if feedback is None else {"mode": "extrapolated", "pressure_feedback": False}
        cfg = _disk_inlet_case(kind="outlet", velocity=velocity, density={"mode": "hydrostatic", "water_level": level})
        cfg["time"] = {"t_end": 0.3, "output_interval": 0.3}
        case = build_case(validate_config(cfg))
        assert case.zones[0].feedback_speed == (pytest.approx(math.sqrt(9.81 * 0.1)) if feedback is None else 0.0)
        sim = Simulation(case)
        sim.run()
        out[level, feedback] = sim.mass_out_kg
    assert out[0.06, None] > 2.0 * out[0.06, False] > 0.0
    assert out[0.1, None] < 0.1 * out[0.06, None]
