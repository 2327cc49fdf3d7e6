"""[[open_boundary]] and box-wall openings: schema, load-time and build-time checks, buffer particles,
built-in open-boundary cases, TOML round trip."""

from __future__ import annotations

import copy
import math

import numpy as np
import pytest

from floodsph.case.build import CAPACITY_HEADROOM, build_case
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import config_to_toml, load_case_config, validate_config
from floodsph.particles import KIND_BUFFER, KIND_FLUID, KIND_WALL
from floodsph.physics.zones import (
    DENSITY_EXTRAPOLATED,
    DENSITY_HYDROSTATIC,
    DENSITY_IMPOSED,
    VELOCITY_EXTRAPOLATED,
    VELOCITY_IMPOSED,
)

DX = 0.01
NEW_CASES = ("channel-flow", "jet-tank", "inflow-wetbed", "dambreak-inflow")


def slot_case(**zone) -> dict:
    """Still water 0.1 m deep in a 1 m open tank with a 0.1 m inlet slot in its bed at x in [0.45, 0.55]."""
    ob = {"name": "slot", "kind": "inlet", "start": [0.45, 0.0], "end": [0.55, 0.0], "normal": [0.0, 1.0],
          "velocity": {"mode": "imposed", "value": [0.0, 1.0]}}
    ob.update(zone)
    return {
        "case": {"name": "slot"},
        "domain": {"min": [-0.2, -0.2], "max": [1.2, 0.6]},
        "particles": {"dx": DX},
        "time": {"t_end": 1.0, "output_interval": 0.1},
        "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [1.0, 0.1]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0], "max": [1.0, 0.3],
                  "openings": [{"start": [0.45, 0.0], "end": [0.55, 0.0]}]}],
        "open_boundary": [ob],
    }


def problems_of(data: dict, build: bool = False) -> list[tuple[str, str]]:
    with pytest.raises(CaseConfigError) as info:
        cfg = validate_config(data)
        if build:
            build_case(cfg)
    msg = str(info.value)
    assert "pydantic" not in msg and "Traceback" not in msg and "For further information" not in msg
    return info.value.problems


def assert_problem(problems, path: str, *phrases: str) -> None:
    hits = [m for p, m in problems if p == path]
    assert hits, f"no problem on {path!r}: {problems}"
    assert any(all(ph in m for ph in phrases) for m in hits), f"{path}: {hits} lacks {phrases}"


def buffers(case, zone: int | None = None):
    p = case.particles
    mask = p.kind[: p.n] == KIND_BUFFER
    if zone is not None:
        mask &= p.zone[: p.n] == zone
    return mask


# --- built-in cases -----------------------------------------------------------------------------

@pytest.mark.parametrize("name", NEW_CASES)
def test_builtin_open_boundary_cases_fill_each_zone_band_behind_its_segment_after_fluid_and_walls(name):
    cfg = load_case_config(name)
    assert cfg.time.output_times == ([0.84, 1.40, 1.96, 2.52] if name == "jet-tank" else [0.5, 1.0, 1.5, 2.0])
    case = build_case(cfg)
    p, dx = case.particles, cfg.particles.dx
    assert len(case.zones) == len(cfg.open_boundary) > 0
    kind = p.kind[: p.n]
    nf, nw = p.count(KIND_FLUID), p.count(KIND_WALL)
    # order: fluid, walls, buffers; headroom for the inflow
    assert (kind[:nf] == KIND_FLUID).all() and (kind[nf:nf + nw] == KIND_WALL).all()
    assert (kind[nf + nw:] == KIND_BUFFER).all()
    assert p.capacity == p.n + math.ceil(CAPACITY_HEADROOM * p.n)
    assert (p.zone[: nf + nw] == -1).all() and (p.tracer[: p.n] == 0).all()
    assert np.allclose(p.mass[: p.n], cfg.physics.rho0 * dx**2)
    for z in case.zones:
        n_t = max(1, round(z.length / dx))
        mask = buffers(case, z.index)
        assert mask.sum() == n_t * z.layers
        assert z.layers * dx >= 2 * case.constants.h - 1e-12 and z.width == pytest.approx(z.layers * dx)
        rel = p.pos[: p.n][mask] - z.origin
        d, s = rel @ z.normal, rel @ z.tangent
        assert (d >= -z.width - 1e-12).all() and (d < 0).all()
        assert (s > 0).all() and (s < z.length).all()
        assert np.allclose(p.vel[: p.n][mask], z.velocity_at(0.0))
        assert z.tracer == (1 if z.is_inlet else 0)
        assert case.constants.c0 >= cfg.physics.coef_sound * z.max_imposed_speed() - 1e-12


def test_builtin_open_boundary_cases_have_their_documented_zones_modes_and_sound_speed():
    wet = build_case(load_case_config("inflow-wetbed"))
    (slot,) = wet.zones
    assert slot.is_inlet and slot.velocity_mode == VELOCITY_IMPOSED and slot.density_mode == DENSITY_EXTRAPOLATED
    assert np.allclose(slot.velocity_at(0.7), [0.0, 1.0]) and slot.length == pytest.approx(0.1)
    assert wet.constants.c0 >= wet.config.physics.coef_sound * 1.0  # the inflow sets the sound speed
    assert wet.depth_max == pytest.approx(0.02)
    assert np.allclose(build_case(load_case_config("dambreak-inflow")).zones[0].velocity_at(0.0), [0.0, 0.5])

    chan = build_case(load_case_config("channel-flow"))
    inlet, outlet = chan.zones
    assert chan.constants.gravity == (0.0, 0.0)
    assert chan.constants.c0 == pytest.approx(chan.config.physics.coef_sound * 0.2)  # no gravity: inflow only
    assert np.allclose(inlet.normal, [1, 0]) and np.allclose(outlet.normal, [-1, 0]) and not outlet.is_inlet
    assert outlet.velocity_mode == VELOCITY_EXTRAPOLATED and outlet.density_mode == DENSITY_IMPOSED
    assert outlet.density_value == 1000.0 and (chan.particles.rho[: chan.particles.n][buffers(chan)] == 1000.0).all()
    # closed conduit: the ends are open over the full height, bed and lid remain
    wall = chan.particles.pos[: chan.particles.n][chan.particles.kind[: chan.particles.n] == KIND_WALL]
    assert not ((wall[:, 1] > 0) & (wall[:, 1] < 0.1)).any()
    assert ((wall[:, 1] > 0.1).sum(), (wall[:, 1] < 0).sum()) == ((200 + 6) * 3, (200 + 6) * 3)

    jet = build_case(load_case_config("jet-tank"))
    c = jet.constants
    assert "reconstruct" in jet.config.case.description.lower()
    names = [z.name for z in jet.zones]
    assert names == ["jet", "outlet_left", "outlet_right"]
    for z in jet.zones[1:]:
        assert z.density_mode == DENSITY_IMPOSED and z.velocity_mode == VELOCITY_EXTRAPOLATED
        assert c.B * ((z.density_value / c.rho0) ** c.gamma - 1.0) == pytest.approx(1500.0, rel=1e-9)
    # jet buffer density: hydrostatic under the 0.15 m still water above the slot
    m = buffers(jet, 0)
    z_b = jet.particles.pos[: jet.particles.n][m, 1]
    press = c.B * ((jet.particles.rho[: jet.particles.n][m] / c.rho0) ** c.gamma - 1.0)
    assert np.allclose(press, c.rho0 * 9.81 * (0.15 - z_b), rtol=1e-9)


def test_builtin_open_boundary_cases_written_to_toml_load_back_and_build_the_same_particles(tmp_path):
    for name in NEW_CASES:
        cfg = load_case_config(name)
        text = config_to_toml(cfg)
        path = tmp_path / f"{name}.toml"
        path.write_text(text)
        back = load_case_config(path)
        assert config_to_toml(back) == text
        assert [o.model_dump() for o in back.open_boundary] == [
            {**o.model_dump(), "layers": cfg.zone_layers(i), "tracer": o.tracer if o.kind == "outlet"
             else cfg.zone_tracer(i)} for i, o in enumerate(cfg.open_boundary)]
        assert back.wall[0].openings == cfg.wall[0].openings
        a, b = build_case(cfg), build_case(back)
        assert np.array_equal(a.particles.pos, b.particles.pos) and a.constants == b.constants


# --- resolved zones and buffer particles --------------------------------------------------------

def test_a_slot_inlet_defaults_to_3_layers_and_tracer_1_with_a_hydrostatic_buffer_lattice():
    case = build_case(validate_config(slot_case()))
    (z,) = case.zones
    assert (z.index, z.name, z.is_inlet, z.layers, z.tracer) == (0, "slot", True, 3, 1)
    assert np.allclose(z.origin, [0.45, 0.0]) and np.allclose(z.tangent, [1, 0]) and np.allclose(z.normal, [0, 1])
    assert z.density_mode == DENSITY_EXTRAPOLATED and z.velocity_table.shape == (1, 3)
    pos = case.particles.pos[: case.particles.n][buffers(case)]
    xs, zs = np.unique(pos[:, 0].round(9)), np.unique(pos[:, 1].round(9))
    assert np.allclose(xs, 0.45 + (np.arange(10) + 0.5) * DX) and np.allclose(zs, [-0.025, -0.015, -0.005])
    # extrapolated density starts hydrostatic under the 0.1 m of water above the slot
    c = case.constants
    press = c.B * ((case.particles.rho[: case.particles.n][buffers(case)] / c.rho0) ** c.gamma - 1.0)
    assert np.allclose(press, c.rho0 * 9.81 * (0.1 - pos[:, 1]), rtol=1e-9)
    assert np.allclose(case.particles.vel[: case.particles.n][buffers(case)], [0.0, 1.0])
    assert case.constants.c0 == pytest.approx(20.0 * 1.0)  # the 1 m/s inflow beats sqrt(g H) = 0.99 m/s


def test_a_flow_rate_inlet_carries_q_through_its_segment_whatever_the_direction():
    cfg = validate_config(slot_case(velocity={"mode": "flow_rate", "q": 0.05, "direction": [0, 2]}))
    assert cfg.open_boundary[0].velocity.direction == [0.0, 1.0]
    (z,) = build_case(cfg).zones
    assert z.velocity_mode == VELOCITY_IMPOSED
    assert np.allclose(z.velocity_at(0.0), [0.0, 0.05 / 0.1]) and z.max_imposed_speed() == pytest.approx(0.5)
    # an oblique direction still carries q through the segment: |v·n|·length = q
    (z,) = build_case(validate_config(slot_case(velocity={"mode": "flow_rate", "q": 0.05,
                                                          "direction": [1, 1]}))).zones
    v = z.velocity_at(0.0)
    assert v @ z.normal * z.length == pytest.approx(0.05) and v[0] == pytest.approx(v[1])


def test_a_velocity_table_is_interpolated_and_its_largest_speed_sets_c0():
    table = [[0.0, 0.0, 0.0], [0.5, 0.0, 2.0], [1.0, 0.0, 1.0]]
    case = build_case(validate_config(slot_case(velocity={"mode": "imposed", "table": table})))
    (z,) = case.zones
    assert np.allclose(z.velocity_table, table)
    assert np.allclose(z.velocity_at(0.25), [0.0, 1.0]) and np.allclose(z.velocity_at(3.0), [0.0, 1.0])
    assert np.allclose(case.particles.vel[: case.particles.n][buffers(case)], 0.0)  # the t = 0 row
    assert case.constants.c0 == pytest.approx(20.0 * 2.0)  # the table's largest speed
    assert build_case(validate_config(slot_case(velocity={"mode": "imposed", "value": [0.0, 0.1]}))).constants.c0 \
        == pytest.approx(20.0 * math.sqrt(9.81 * 0.1))
    data = slot_case(velocity={"mode": "imposed", "value": [0.0, 0.1]})
    data["physics"] = {"speed_max": 3.0}
    assert build_case(validate_config(data)).constants.c0 == pytest.approx(60.0)


@pytest.mark.parametrize("density, mode", [
    ({"mode": "pressure", "value": 1500.0}, DENSITY_IMPOSED),
    ({"mode": "imposed", "value": 1010.0}, DENSITY_IMPOSED),
    ({"mode": "imposed"}, DENSITY_IMPOSED),
    ({"mode": "hydrostatic", "water_level": 0.153}, DENSITY_HYDROSTATIC),
])
def test_each_outlet_density_mode_gives_the_buffer_the_density_it_names(density, mode):
    data = slot_case(kind="outlet", velocity=None, density=density)
    del data["open_boundary"][0]["velocity"]
    cfg = validate_config(data)
    assert cfg.open_boundary[0].velocity.mode == "extrapolated"  # outlet default
    case = build_case(cfg)
    (z,) = case.zones
    c, rho = case.constants, case.particles.rho[: case.particles.n][buffers(case)]
    assert z.density_mode == mode and z.velocity_mode == VELOCITY_EXTRAPOLATED and z.tracer == 0
    assert not z.is_inlet and z.max_imposed_speed() == 0.0
    assert np.allclose(case.particles.vel[: case.particles.n][buffers(case)], 0.0)
    tait = c.B * ((rho / c.rho0) ** c.gamma - 1.0)
    if density["mode"] == "pressure":
        assert c.B * ((z.density_value / c.rho0) ** c.gamma - 1.0) == pytest.approx(1500.0, rel=1e-9)
        assert np.allclose(tait, 1500.0, rtol=1e-9)
    elif density["mode"] == "imposed":
        assert z.density_value == density.get("value", 1000.0) and (rho == z.density_value).all()
        assert cfg.open_boundary[0].density.value == z.density_value  # default rho0 filled in on load
    else:
        assert z.water_level == 0.153 and z.density_value == c.rho0
        z_b = case.particles.pos[: case.particles.n][buffers(case), 1]
        assert np.allclose(tait, c.rho0 * 9.81 * (0.153 - z_b), rtol=1e-9)


def test_inlets_take_tracers_1_2_in_order_outlets_0_and_an_explicit_tracer_wins():
    data = slot_case()
    ob = data["open_boundary"]
    ob[0]["end"] = [0.5, 0.0]
    ob.append({"name": "out", "kind": "outlet", "start": [0.5, 0.0], "end": [0.55, 0.0], "normal": [0, 1],
               "density": {"mode": "imposed"}})
    ob.append({**ob[0], "name": "b", "start": [0.0, 0.05], "end": [0.0, 0.1], "normal": [1.0, 0.0],
               "velocity": {"mode": "imposed", "value": [0.5, 0.0]}})
    data["wall"][0]["openings"].append({"start": [0.0, 0.05], "end": [0.0, 0.1]})
    cfg = validate_config(data)
    assert [cfg.zone_tracer(i) for i in range(3)] == [1, 0, 2]
    ob[2]["tracer"] = 7
    case = build_case(validate_config(data))
    assert [z.tracer for z in case.zones] == [1, 0, 7]
    assert [int(buffers(case, i).sum()) for i in range(3)] == [5 * 3, 5 * 3, 5 * 3]


def test_a_zones_layers_option_sets_its_buffer_depth():
    case = build_case(validate_config(slot_case(layers=5)))
    assert case.zones[0].layers == 5 and buffers(case).sum() == 10 * 5
    assert case.zones[0].width == pytest.approx(0.05)


# --- box-wall openings --------------------------------------------------------------------------

def test_box_wall_opening_removes_exactly_the_slot_band():
    data = slot_case()
    closed = copy.deepcopy(data)
    del closed["open_boundary"]
    del closed["wall"][0]["openings"]
    walls = {}
    for key, d in (("with", data), ("without", closed)):
        case = build_case(validate_config(d))
        p = case.particles
        walls[key] = p.pos[: p.n][p.kind[: p.n] == KIND_WALL]
    full, cut = walls["without"], walls["with"]
    assert len(full) - len(cut) == 10 * 3
    removed = full[~(np.abs(full[:, None, :] - cut[None, :, :]).max(-1) < 1e-9).any(1)]
    assert (removed[:, 0] > 0.45).all() and (removed[:, 0] < 0.55).all() and (removed[:, 1] < 0).all()
    # the columns beside the slot stay: they form its side walls
    for x in (0.445, 0.555):
        assert np.isclose(cut[:, 0], x).sum() == 3


@pytest.mark.parametrize("opening, phrase", [
    ({"start": [0.45, 0.05], "end": [0.55, 0.05]}, "does not lie on a side of the box"),
    ({"start": [0.45, 0.3], "end": [0.55, 0.3]}, "the open top has no wall to open"),
    ({"start": [0.9, 0.0], "end": [1.1, 0.0]}, "does not lie on a side of the box"),
    ({"start": [0.5, 0.0], "end": [0.5, 0.0]}, "zero-length opening"),
])
def test_an_opening_off_the_box_on_its_open_top_or_of_zero_length_is_refused(opening, phrase):
    data = slot_case()
    del data["open_boundary"]
    data["wall"][0]["openings"] = [opening]
    path = "wall[0].openings[0].end" if "zero-length" in phrase else "wall[0].openings[0]"
    assert_problem(problems_of(data), path, phrase)


def test_openings_in_a_closed_top_and_a_side_remove_only_their_band():
    data = slot_case()
    del data["open_boundary"]
    data["wall"][0].update(open_top=False, openings=[{"start": [0.4, 0.3], "end": [0.6, 0.3]},
                                                      {"start": [1.0, 0.1], "end": [1.0, 0.2]}])
    case = build_case(validate_config(data))
    wall = case.particles.pos[: case.particles.n][case.particles.kind[: case.particles.n] == KIND_WALL]
    assert not ((wall[:, 1] > 0.3) & (wall[:, 0] > 0.4) & (wall[:, 0] < 0.6)).any()
    assert not ((wall[:, 0] > 1.0) & (wall[:, 1] > 0.1) & (wall[:, 1] < 0.2)).any()
    assert ((wall[:, 0] > 1.0) & (wall[:, 1] < 0.1)).any()


# --- bad definitions ----------------------------------------------------------------------------

@pytest.mark.parametrize("zone, path, phrases", [
    ({"normal": [0.0, 0.0]}, "open_boundary[0].normal", ("is the zero vector",)),
    ({"normal": [0.0, -1.0], "velocity": {"mode": "imposed", "value": [0.0, -1.0]}},
     "open_boundary[0].normal", ("points out of the domain",)),
    ({"normal": [0.1, 1.0]}, "open_boundary[0].normal", ("not perpendicular",)),
    ({"end": [0.45, 0.0]}, "open_boundary[0].end", ("zero-length segment",)),
    ({"layers": 2}, "open_boundary[0].layers", ("thinner than the kernel support", "at least 3")),
    ({"velocity": {"mode": "flow_rate", "q": 0.1}}, "open_boundary[0].velocity.direction",
     ("required", "flow rate needs a velocity direction")),
    ({"velocity": {"mode": "flow_rate", "q": 0.1, "direction": [0, 0]}}, "open_boundary[0].velocity.direction",
     ("zero vector", "flow rate needs a velocity direction")),
    ({"velocity": {"mode": "flow_rate", "q": 0.1, "direction": [1, 0]}}, "open_boundary[0].velocity.direction",
     ("parallel to the boundary",)),
    ({"velocity": {"mode": "flow_rate", "q": -0.1, "direction": [0, 1]}}, "open_boundary[0].velocity.q",
     ("must be > 0",)),
    ({"velocity": {"mode": "x"}}, "open_boundary[0].velocity.mode",
     ("unknown mode 'x' (allowed: imposed, flow_rate, extrapolated)",)),
    ({"density": {"mode": "pascal"}}, "open_boundary[0].density.mode",
     ("unknown mode 'pascal' (allowed: imposed, hydrostatic, pressure, extrapolated)",)),
    ({"velocity": {"mode": "imposed"}}, "open_boundary[0].velocity", ("exactly one of value", "neither")),
    ({"velocity": {"mode": "imposed", "value": [0, 1], "table": [[0, 0, 1]]}}, "open_boundary[0].velocity",
     ("exactly one of value", "both")),
    ({"velocity": {"mode": "imposed", "table": [[0, 0, 1], [1, 0]]}}, "open_boundary[0].velocity.table[1]",
     ("expected a row [t, vx, vz]", "got 2 values")),
    ({"velocity": {"mode": "imposed", "table": [[0, 0, 1, 0], [1, 0, 1, 0]]}},
     "open_boundary[0].velocity.table[0]", ("expected a row [t, vx, vz] of 3 values",)),
    ({"velocity": {"mode": "imposed", "table": [[0, 0, 1], [1, 0, 1], [1, 0, 2]]}},
     "open_boundary[0].velocity.table[2]", ("times must increase strictly",)),
    ({"velocity": {"mode": "imposed", "value": [0, 1, 0]}}, "open_boundary[0].velocity.value",
     ("expected 2 components",)),
    ({"velocity": {"mode": "imposed", "value": [0, -1]}}, "open_boundary[0].velocity", ("points out of the fluid",)),
    ({"velocity": None}, "open_boundary[0].velocity", ("required for an inlet",)),
    ({"kind": "outlet", "velocity": {"mode": "extrapolated"}}, "open_boundary[0].density",
     ("required for an outlet",)),
    ({"kind": "outlet", "tracer": 3, "density": {"mode": "imposed"}}, "open_boundary[0].tracer", ("inlets only",)),
    ({"tracer": 0}, "open_boundary[0].tracer", ("must be >= 1",)),
    ({"tracer": 40000}, "open_boundary[0].tracer", ("must be <= 32767",)),
    ({"kind": "source"}, "open_boundary[0].kind", ("expected 'inlet', 'outlet' or 'manhole'",)),
    ({"colour": 1}, "open_boundary[0].colour", ("unknown field",)),
    ({"velocity": {"mode": "extrapolated", "value": [0, 1]}}, "open_boundary[0].velocity.value",
     ("unknown field",)),
    ({"density": {"mode": "hydrostatic"}}, "open_boundary[0].density.water_level", ("required field is missing",)),
    ({"name": "a b"}, "open_boundary[0].name", ("does not match",)),
])
def test_each_bad_zone_definition_is_reported_on_its_field(zone, path, phrases):
    data = slot_case(**zone)
    data["open_boundary"][0] = {k: v for k, v in data["open_boundary"][0].items() if v is not None}
    assert_problem(problems_of(data), path, *phrases)


def test_a_normal_out_of_the_domain_or_a_buffer_outside_it_is_refused():
    # a side inlet on the left wall whose normal points out of the tank
    data = slot_case(start=[0.0, 0.02], end=[0.0, 0.08], normal=[-1.0, 0.0],
                     velocity={"mode": "imposed", "value": [-0.5, 0.0]})
    data["wall"][0]["openings"] = [{"start": [0.0, 0.02], "end": [0.0, 0.08]}]
    assert_problem(problems_of(data, build=True), "open_boundary[0].normal", "points out of the domain",
                   "into the fluid")
    # a buffer band reaching past the domain
    data = slot_case(layers=30)
    assert_problem(problems_of(data), "open_boundary[0]", "buffer band", "outside the domain")
    # a point in front of the boundary outside the domain box
    data = slot_case(start=[-0.2, 0.1], end=[-0.2, 0.2], normal=[-1.0, 0.0],
                     velocity={"mode": "imposed", "value": [-1.0, 0.0]})
    assert_problem(problems_of(data), "open_boundary[0].normal", "points out of the domain", "outside the domain")


def test_duplicate_zone_names_3d_segment_zones_and_3d_box_openings_are_refused():
    data = slot_case()
    data["open_boundary"].append(dict(data["open_boundary"][0]))
    assert_problem(problems_of(data), "open_boundary[1].name", "duplicate name 'slot'")
    data = slot_case(start=[0.45, 0.0, 0.0], end=[0.55, 0.0, 0.0], normal=[0.0, 0.0, 1.0],
                     velocity={"mode": "imposed", "value": [0.0, 0.0, 1.0]})
    data.update(domain={"min": [-0.2, -0.2, -0.2], "max": [1.2, 0.3, 0.6]})
    data["fluid"] = [{"shape": "box", "min": [0, 0, 0], "max": [1.0, 0.1, 0.1]}]
    data["wall"] = []
    assert_problem(problems_of(data), "open_boundary[0].center", "a 3D open boundary is a planar opening")
    data["wall"] = [{"shape": "box", "min": [0, 0, 0], "max": [1.0, 0.1, 0.3],
                     "openings": [{"start": [0.45, 0.0, 0.0], "end": [0.55, 0.0, 0.0]}]}]
    assert_problem(problems_of(data), "wall[0].openings", "need a 2D box")


def test_a_buffer_overlapping_a_wall_a_fluid_block_or_another_buffer_is_refused_at_build():
    # no opening in the bed: the buffer sits inside the wall band
    data = slot_case()
    del data["wall"][0]["openings"]
    assert_problem(problems_of(data, build=True), "open_boundary[0]", "buffer overlaps wall[0]")
    # an inlet in the middle of the water: its buffer lies in the fluid block
    data = slot_case(start=[0.45, 0.05], end=[0.55, 0.05])
    assert_problem(problems_of(data, build=True), "open_boundary[0]", "buffer overlaps fluid[0]")
    # a fluid block below the slot, inside the (cut) buffer region only: caught by the band-region test
    data = slot_case()
    data["domain"]["min"] = [-0.3, -0.3]
    data["fluid"].append({"shape": "box", "min": [0.47, -0.02], "max": [0.53, -0.01]})
    assert_problem(problems_of(data, build=True), "open_boundary[0]", "buffer overlaps fluid[1]")
    # two zones sharing a buffer
    data = slot_case()
    data["open_boundary"].append({**data["open_boundary"][0], "name": "twin", "start": [0.5, 0.0]})
    assert_problem(problems_of(data, build=True), "open_boundary[1]", "buffer overlaps open_boundary[0]")


def test_a_case_without_zones_has_no_headroom_and_writes_no_zone_keys():
    case = build_case(load_case_config("hydrostatic"))
    assert case.zones == [] and case.particles.capacity == case.particles.n
    assert "open_boundary" not in config_to_toml(case.config) and "openings" not in config_to_toml(case.config)


def test_without_gravity_c0_comes_from_the_inflow_and_no_inflow_is_an_error():
    data = slot_case()
    data["physics"] = {"gravity": [0.0, 0.0]}
    assert build_case(validate_config(data)).constants.c0 == pytest.approx(20.0)
    data["open_boundary"][0]["velocity"] = {"mode": "extrapolated"}
    assert_problem(problems_of(data), "physics.c0", "automatic sound speed is 0")
