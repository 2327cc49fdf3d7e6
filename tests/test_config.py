"""Case-file schema and loading: built-in cases, overrides, TOML round trip, readable errors."""

from __future__ import annotations

import math
import tomllib

import pytest

from floodsph.case.build import build_case
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import builtin_cases, config_to_toml, load_case_config, resolve_case_source

BASE = """\
[case]
name = "tiny"
[domain]
min = [-0.1, -0.1]
max = [1.1, 1.0]
[particles]
dx = 0.02
[time]
t_end = 1.0
output_interval = 0.1
[[fluid]]
shape = "box"
min = [0.0, 0.0]
max = [0.4, 0.3]
[[wall]]
shape = "box"
min = [0.0, 0.0]
max = [1.0, 0.5]
"""


@pytest.fixture
def base(tmp_path):
    path = tmp_path / "tiny.toml"
    path.write_text(BASE)
    return path


def error_of(source, **kw) -> str:
    with pytest.raises(CaseConfigError) as info:
        load_case_config(source, **kw)
    msg = str(info.value)
    assert "pydantic" not in msg and "Traceback" not in msg and "For further information" not in msg
    return msg


def test_builtin_cases_load_and_validate():
    cases = builtin_cases()
    assert {"hydrostatic", "dambreak-dry", "dambreak-stoker", "dambreak-wetbed", "channel-flow", "jet-tank",
            "inflow-wetbed", "dambreak-inflow"} <= set(cases)
    for name, (path, desc) in cases.items():
        assert path.is_file() and desc and "\n" not in desc
        assert path.read_text().startswith("#"), f"{name}: header comment citing the source"
        cfg = load_case_config(name)
        assert cfg.case.name == name and cfg.case.description == desc and cfg.case.source
        # channel-flow is a closed conduit without gravity (no hydrostatic gradient)
        assert cfg.dim == 2 and cfg.physics.gravity == ([0.0, 0.0] if name == "channel-flow" else [0.0, -9.81])
        assert resolve_case_source(name) == path


def test_builtin_case_values():
    dry = load_case_config("dambreak-dry")
    assert dry.particles.dx == 0.00365 and dry.fluid[0].max == [0.146, 0.292] and dry.wall[0].max[0] == 0.584
    wet = load_case_config("dambreak-wetbed")
    assert wet.time.output_times == [1.42, 3.26, 4.78, 6.64] and wet.wall[0].max == [8.9, 0.34]


def test_resolve_unknown_lists_builtins():
    msg = error_of("no-such-case")
    assert "no-such-case" in msg and "hydrostatic" in msg and "dambreak-dry" in msg


def test_defaults(base):
    cfg = load_case_config(base)
    ph = cfg.physics
    assert (ph.rho0, ph.gamma, ph.coef_sound, ph.alpha, ph.coef_h, ph.density_diffusion, ph.delta) == (
        1000.0, 7.0, 20.0, 0.01, 1.0, "none", 0.1)
    assert ph.c0 is None and cfg.time.cfl == 0.2 and cfg.fluid[0].velocity == [0.0, 0.0]
    assert cfg.fluid[0].hydrostatic and cfg.wall[0].open_top and cfg.wall_layers(0) == math.ceil(2 * math.sqrt(2))
    assert cfg.output.vtk and cfg.output.hdf5 and cfg.output.surface_threshold == 0.5 and cfg.gauge == []


def test_overrides_apply(base):
    cfg = load_case_config(base, overrides=["physics.alpha=0.05", "fluid.0.velocity=[1, 0]",
                                            "physics.density_diffusion=fourtakas", 'case.name="renamed"',
                                            "output.vtk=false"], dx=0.01, t_end=0.5)
    assert cfg.physics.alpha == 0.05 and cfg.fluid[0].velocity == [1.0, 0.0]
    assert cfg.physics.density_diffusion == "fourtakas" and cfg.case.name == "renamed" and not cfg.output.vtk
    assert cfg.particles.dx == 0.01 and cfg.time.t_end == 0.5


def test_short_t_end_keeps_case_valid():
    cfg = load_case_config("dambreak-wetbed", t_end=2.0)
    assert cfg.time.t_end == 2.0 and cfg.time.output_times == [1.42]
    assert load_case_config("hydrostatic", t_end=0.05).time.output_interval == 0.05


def test_round_trip(tmp_path):
    for name in builtin_cases():
        cfg = load_case_config(name, overrides=["physics.c0=30.0"])
        path = tmp_path / f"{name}.toml"
        path.write_text(config_to_toml(cfg))
        back = load_case_config(path)
        expected = cfg.model_dump()
        for j, wall in enumerate(expected["wall"]):  # the resolved wall layers are written out
            wall["layers"] = cfg.wall_layers(j)
        for i, zone in enumerate(expected["open_boundary"]):  # and the zones' layers and inlet tracers
            zone["layers"] = cfg.zone_layers(i)
            if zone["kind"] == "inlet":
                zone["tracer"] = cfg.zone_tracer(i)
        assert back.model_dump() == expected and config_to_toml(back) == config_to_toml(cfg)
    cfg = load_case_config(tmp_path / "dambreak-dry.toml")
    assert tomllib.loads(config_to_toml(cfg))["wall"][0]["layers"] == 3


def test_segment_normal_normalised_and_checked(base):
    seg = ['wall.0={shape = "segment", start = [0.0, 0.0], end = [1.0, 0.0], normal = [0.0, 2.0]}']
    assert load_case_config(base, overrides=seg).wall[0].normal == [0.0, 1.0]
    msg = error_of(base, overrides=[seg[0].replace("[0.0, 2.0]", "[0.1, 1.0]")])
    assert "wall[0].normal: " in msg and "not perpendicular" in msg


@pytest.mark.parametrize(
    "overrides, expected",
    [
        (["colour=1"], "colour: unknown field (allowed: case, domain, fluid"),
        (["physics.alfa=0.1"], "physics.alfa: unknown field (allowed: alpha, c0,"),
        (["fluid.0.colour=1"], "fluid[0].colour: unknown field (allowed:"),
        (["physics.alpha=abc"], "physics.alpha: expected a number, got 'abc'"),
        (["wall.0.layers=2.5"], "wall[0].layers: expected an integer, got 2.5"),
        (["fluid.0.max=[0.4, -0.1]"], "fluid[0].max: max[1]=-0.1 must be greater than min[1]=0 (negative depth)"),
        (["fluid.0.max=[0.4, 1.5]"], "fluid[0]: lies outside the domain"),
        (["physics.density_diffusion=delta"], "physics.density_diffusion: expected 'none', 'molteni' or 'fourtakas'"),
        (["physics.gravity=[0, 0, -9.81]"], "physics.gravity: expected 2 components"),
        (["time.output_interval=2.0"], "time.output_interval: 2 s is longer than time.t_end=1 s"),
        (["time.output_times=[0.5, 1.5]"], "time.output_times[1]: 1.5 s is not in (0, t_end=1]"),
        (["physics.alpha=-1"], "physics.alpha: must be >= 0, got -1"),
        (["fluid.0.shape=circle"], "fluid[0].shape: unknown shape 'circle' (allowed: box, polygon)"),
        (["wall.0.layers=9"], "wall[0]: its 9 particle layers (0.18 m thick) reach outside the domain"),
        (["newsection.key=1"], "newsection: unknown field"),
        (['gauge=[{kind = "surface", name = "a", x = 0.2}, {kind = "surface", name = "a", x = 5.0}]'],
         "gauge[1].name: duplicate name 'a' (also gauge[0])"),
        (['gauge=[{kind = "surface", name = "a b", x = 0.2}]'], "gauge[0].name: 'a b' does not match"),
        (["physics.alpha"], "--set physics.alpha: an override must have the form section.key=value"),
        (["fluid.3.velocity=[1, 0]"], "--set fluid.3.velocity=[1, 0]: fluid has 1 entry"),
    ],
)
def test_bad_input_messages(base, overrides, expected):
    msg = error_of(base, overrides=overrides)
    assert msg.splitlines()[0] == f"invalid case file {base}:"
    assert expected in msg


def test_second_block_path_and_missing_field(base):
    text = BASE.replace("t_end = 1.0\n", "") + '[[fluid]]\nshape = "box"\nmin = [0.5, 0.0]\nmax = [0.6, "x"]\n'
    base.write_text(text)
    msg = error_of(base)
    assert "time.t_end: required field is missing" in msg
    assert "fluid[1].max[1]: expected a number, got 'x'" in msg


def test_fluid_overlapping_wall(base):
    cfg = load_case_config(base, overrides=["fluid.0.min=[-0.05, 0.0]"])
    with pytest.raises(CaseConfigError) as info:
        build_case(cfg)
    assert "fluid[0]: overlaps wall[0]" in str(info.value)


def test_toml_syntax_error_names_file_and_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('[case]\nname = "x"\nalpha = = 3\n')
    msg = error_of(path)
    assert str(path) in msg.splitlines()[0] and "line 3" in msg and "TOML syntax error" in msg
