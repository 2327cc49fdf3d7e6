"""Case-file schema and loading: built-in cases, overrides, TOML round trip, readable errors."""

from __future__ import annotations

import math
import os
import subprocess
import sys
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


def test_every_builtin_case_loads_with_its_one_line_description_and_cited_source():
    cases = builtin_cases()
    assert {"hydrostatic", "dambreak-dry", "dambreak-stoker", "dambreak-wetbed", "channel-flow", "jet-tank",
            "inflow-wetbed", "dambreak-inflow"} <= set(cases)
    for name, (path, desc) in cases.items():
        assert path.is_file() and desc and "\n" not in desc
        assert path.read_text().startswith("#"), f"{name}: header comment citing the source"
        cfg = load_case_config(name)
        assert cfg.case.name == name and cfg.case.description == desc and cfg.case.source
        # channel-flow is a closed conduit without gravity (no hydrostatic gradient); three cases are 3D
        d = 3 if name.endswith("-3d") or name in ("spheric-test2", "rubinato-manhole", "street-site") else 2
        expected = [0.0] * d if name == "channel-flow" else [0.0] * (d - 1) + [-9.81]
        assert cfg.dim == d and cfg.physics.gravity == expected
        assert resolve_case_source(name) == path


def test_builtin_dam_break_cases_have_the_literature_dimensions_and_output_times():
    dry = load_case_config("dambreak-dry")
    assert dry.particles.dx == 0.00365 and dry.fluid[0].max == [0.146, 0.292] and dry.wall[0].max[0] == 0.584
    wet = load_case_config("dambreak-wetbed")
    assert wet.time.output_times == [1.42, 3.26, 4.78, 6.64] and wet.wall[0].max == [8.9, 0.34]


def test_an_unknown_case_name_is_refused_listing_the_builtin_cases():
    msg = error_of("no-such-case")
    assert "no-such-case" in msg and "hydrostatic" in msg and "dambreak-dry" in msg


def test_missing_optional_fields_take_their_documented_defaults(base):
    cfg = load_case_config(base)
    ph = cfg.physics
    assert (ph.rho0, ph.gamma, ph.coef_sound, ph.alpha, ph.coef_h, ph.density_diffusion, ph.delta) == (
        1000.0, 7.0, 20.0, 0.01, 1.0, "fourtakas", 0.1)
    assert ph.wall_viscosity == 0.0 and ph.viscosity == "artificial"
    assert (cfg.walls.condition, cfg.walls.slip) == ("mdbc", "zero") and cfg.particles.fill == "exact"
    assert cfg.domain.on_exit == "stop"
    assert ph.c0 is None and cfg.time.cfl == 0.2 and cfg.fluid[0].velocity == [0.0, 0.0]
    assert cfg.fluid[0].hydrostatic and cfg.wall[0].open_top and cfg.wall_layers(0) == math.ceil(2 * math.sqrt(2))
    assert cfg.output.vtk and cfg.output.hdf5 and cfg.output.surface_threshold == 0.5 and cfg.gauge == []


def test_set_overrides_and_the_dx_and_t_end_options_replace_the_file_values(base):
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


def test_config_written_to_toml_loads_back_to_the_same_config(tmp_path):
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
            if zone["kind"] != "outlet":
                zone["tracer"] = cfg.zone_tracer(i)
        assert back.model_dump() == expected and config_to_toml(back) == config_to_toml(cfg)
    cfg = load_case_config(tmp_path / "dambreak-dry.toml")
    assert tomllib.loads(config_to_toml(cfg))["wall"][0]["layers"] == 3


def test_a_segment_normal_is_normalised_and_must_be_perpendicular(base):
    seg = ['wall.0={shape = "segment", start = [0.0, 0.0], end = [1.0, 0.0], normal = [0.0, 2.0]}']
    assert load_case_config(base, overrides=seg).wall[0].normal == [0.0, 1.0]
    msg = error_of(base, overrides=[seg[0].replace("[0.0, 2.0]", "[0.1, 1.0]")])
    assert "wall[0].normal: " in msg and "not perpendicular" in msg


@pytest.mark.parametrize(
    "overrides, expected",
    [
        (["colour=1"], "colour: unknown field (allowed: case, coupling, domain, fluid"),
        (["physics.alfa=0.1"], "physics.alfa: unknown field (allowed: alpha, backend, c0,"),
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
        (["physics.rho0=1e-300"], "physics.rho0: must be >= 0.001, got 1e-300"),
        (["physics.gamma=1e6"], "physics.gamma: must be <= 100, got 1000000.0"),
        (["fluid.0.shape=circle"], "fluid[0].shape: unknown shape 'circle' (allowed: box, polygon, cylinder, pipe, mesh, level)"),
        (["wall.0.layers=9"], "wall[0]: its 9 particle layers (0.18 m thick) reach outside the domain"),
        (["newsection.key=1"], "newsection: unknown field"),
        (['gauge=[{kind = "surface", name = "a", x = 0.2}, {kind = "surface", name = "a", x = 5.0}]'],
         "gauge[1].name: duplicate name 'a' (also gauge[0])"),
        (['gauge=[{kind = "surface", name = "a b", x = 0.2}]'], "gauge[0].name: 'a b' does not match"),
        (["physics.alpha"], "--set physics.alpha: an override must have the form section.key=value"),
        (["fluid.3.velocity=[1, 0]"], "--set fluid.3.velocity=[1, 0]: fluid has 1 entry"),
    ],
)
def test_each_bad_input_is_reported_on_its_field_path_under_the_file_name(base, overrides, expected):
    msg = error_of(base, overrides=overrides)
    assert msg.splitlines()[0] == f"invalid case file {base}:"
    assert expected in msg


def test_a_second_blocks_bad_value_and_a_missing_field_are_both_reported_on_their_paths(base):
    text = BASE.replace("t_end = 1.0\n", "") + '[[fluid]]\nshape = "box"\nmin = [0.5, 0.0]\nmax = [0.6, "x"]\n'
    base.write_text(text)
    msg = error_of(base)
    assert "time.t_end: required field is missing" in msg
    assert "fluid[1].max[1]: expected a number, got 'x'" in msg


def test_a_fluid_block_overlapping_a_wall_is_refused_at_build(base):
    cfg = load_case_config(base, overrides=["fluid.0.min=[-0.05, 0.0]"])
    with pytest.raises(CaseConfigError) as info:
        build_case(cfg)
    assert "fluid[0]: overlaps wall[0]" in str(info.value)


def test_toml_syntax_error_names_file_and_line(tmp_path):
    path = tmp_path / "broken.toml"
    path.write_text('[case]\nname = "x"\nalpha = = 3\n')
    msg = error_of(path)
    assert str(path) in msg.splitlines()[0] and "line 3" in msg and "TOML syntax error" in msg


# --- every number finite ------------------------------------------------------------------------

@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes on this platform")
def test_a_fifo_given_as_the_case_file_is_refused_without_reading_it(tmp_path):
    """A named pipe with no writer would block the read forever: refused as not a regular file. Loaded in a
    child process with a time limit, so a regression fails the test instead of hanging the suite."""
    fifo = tmp_path / "case.toml"
    os.mkfifo(fifo)
    code = ("import sys\nfrom floodsph.config.errors import CaseConfigError\nfrom floodsph.config.load import "
            "load_case_config\ntry:\n    load_case_config(sys.argv[1])\nexcept CaseConfigError as e:\n"
            "    print(e)\n")
    done = subprocess.run([sys.executable, "-c", code, str(fifo)], capture_output=True, text=True, timeout=60)
    assert "is not a regular file (a pipe, socket or device)" in done.stdout, done.stdout + done.stderr


@pytest.mark.parametrize("override, path", [
    ("time.t_end=inf", "time.t_end"),
    ("physics.rho0=nan", "physics.rho0"),
    ("physics.c0=+inf", "physics.c0"),
    ("physics.gravity=[0.0, -inf]", "physics.gravity[1]"),
    ("fluid.0.max=[0.4, nan]", "fluid[0].max[1]"),
    ("time.output_times=[0.5, inf]", "time.output_times[1]"),
    ('gauge=[{kind = "point", name = "p", position = [nan, 0.1]}]', "gauge[0].position[0]"),
    ('fluid.0={shape = "polygon", vertices = [[0.0, 0.0], [0.4, 0.0], [0.2, -inf]]}', "fluid[0].vertices[2][1]"),
])
def test_a_non_finite_number_is_refused_on_its_field(base, override, path):
    msg = error_of(base, overrides=[override])
    assert f"{path}: must be a finite number, got " in msg, msg


def test_a_nan_in_a_velocity_table_is_reported_on_the_table_entry():
    msg = error_of("jet-tank", overrides=['open_boundary.0.velocity={mode = "imposed", table = [[0.0, 0.0, nan]]}'])
    assert "open_boundary[0].velocity.table[0][2]: must be a finite number, got nan" in msg
    assert "sound speed" not in msg


# --- physically inconsistent settings -------------------------------------------------------------

def test_mach_above_a_third_is_refused_with_the_c0_that_gives_mach_0_1(base):
    # H = 0.3 m: v_exp = 2√(g H) = 3.43 m/s, so c0 = 5 m/s is Mach 0.69
    msg = error_of(base, overrides=["physics.c0=5.0"])
    assert "physics.c0: c0 = 5 m/s gives Mach 0.69" in msg and "physics.c0 >= 34.31 m/s (Mach 0.1)" in msg
    msg = error_of(base, overrides=["physics.coef_sound=5.0"])
    assert "physics.coef_sound: the automatic c0" in msg and "coef_sound >= 20" in msg


def test_mach_between_0_1_and_a_third_is_a_warning(base):
    cfg = load_case_config(base, overrides=["physics.c0=20.0"])
    warnings = build_case(cfg).warnings
    assert any(w.startswith("physics.c0: c0 = 20 m/s gives Mach 0.17") and "physics.c0 >= 34.31" in w
               for w in warnings), warnings
    assert not any(w.startswith("physics.c") for w in build_case(load_case_config(base)).warnings)


def test_the_automatic_sound_speed_counts_the_initial_fluid_speed(base):
    case = build_case(load_case_config(base, overrides=["fluid.0.velocity=[5.0, 0.0]"]))
    assert case.constants.c0 == pytest.approx(20 * 5.0)
    assert not any("Mach" in w for w in case.warnings)


def test_the_mach_check_counts_imposed_and_initial_speeds(base):
    msg = error_of(base, overrides=["physics.c0=40.0", "fluid.0.velocity=[15.0, 0.0]"])
    assert "physics.c0: c0 = 40 m/s gives Mach 0.38 for the expected maximum speed 15 m/s" in msg
    msg = error_of(base, overrides=["physics.c0=40.0", "physics.speed_max=14.0"])
    assert "Mach 0.35" in msg


@pytest.mark.parametrize("coef_h, refused", [(0.4, True), (3.5, True), (0.6, False), (2.0, False)])
def test_coef_h_outside_0_5_to_3_is_refused_and_outside_0_75_to_1_5_warned(base, coef_h, refused):
    if refused:
        msg = error_of(base, overrides=[f"physics.coef_h={coef_h}"])
        assert "physics.coef_h: " in msg and "neighbours within 2h" in msg and "allowed 0.5–3" in msg
    else:
        case = build_case(load_case_config(base, overrides=[f"physics.coef_h={coef_h}", "domain.min=[-0.5, -0.5]", "domain.max=[1.5, 1.5]"]))
        assert any(w.startswith(f"physics.coef_h: {coef_h:g} gives h") and "neighbours" in w for w in case.warnings)


def test_explicit_wall_layers_must_cover_the_kernel_support(base):
    msg = error_of(base, overrides=["wall.0.layers=2"])
    assert "wall[0].layers: 2 × dx = 0.04 m is thinner than the kernel support 2h = 0.0565685 m: use at least 3" in msg
    assert load_case_config(base, overrides=["wall.0.layers=3"]).wall_layers(0) == 3


@pytest.mark.parametrize("override, path", [
    ("physics.rho0=1.0", "physics.rho0"), ("physics.gravity=[0.0, -981.0]", "physics.gravity"),
    ("physics.gamma=50.0", "physics.gamma"), ("physics.alpha=1.0", "physics.alpha"),
    ("time.cfl=0.9", "time.cfl"), ("time.output_interval=1e-6", "time.output_interval"),
])
def test_implausible_values_are_warned_about_with_a_reason(base, override, path):
    cfg = load_case_config(base, overrides=[override, "physics.c0=400.0"])
    assert any(w.startswith(f"{path}: ") for w in build_case(cfg).warnings)


def test_a_huge_artificial_viscosity_is_refused(base):
    assert "physics.alpha: 50 is far above the usual 0.01–0.1" in error_of(base, overrides=["physics.alpha=50.0"])


def test_builtin_cases_have_no_consistency_errors_or_warnings():
    from floodsph.config import consistency

    for name in builtin_cases():
        assert consistency.check(load_case_config(name)) == ([], []), name


# --- case-file bytes and --set ------------------------------------------------------------------

def test_a_utf8_byte_order_mark_is_accepted(tmp_path):
    path = tmp_path / "bom.toml"
    path.write_bytes(b"\xef\xbb\xbf" + BASE.encode())
    assert load_case_config(path).case.name == "tiny"


def test_a_latin1_byte_is_reported_with_line_and_column(tmp_path):
    path = tmp_path / "latin1.toml"
    path.write_bytes(BASE.replace('name = "tiny"', 'name = "tiny"\ndescription = "caf\xe9"').encode("latin-1"))
    msg = error_of(path)
    assert str(path) in msg.splitlines()[0]
    assert "line 3, column 19: byte 0xe9 is not UTF-8 text; save the case file as UTF-8" in msg


def test_a_directory_or_unreadable_path_is_a_case_error(tmp_path):
    assert "is a directory, not a case file" in error_of(tmp_path)
    from floodsph.config.load import read_case_toml

    with pytest.raises(CaseConfigError, match="cannot read the file"):
        read_case_toml(tmp_path / "missing.toml")


@pytest.mark.parametrize("override", [
    "=1", ".=1", "a..b=1", "physics.=1", ".physics.alpha=1", "fluid.7.min=[0, 0]", "fluid.-1.min=[0, 0]",
    "fluid.²=1", "case.name.x=1", "fluid.0.min.0.x=1", "physics.alpha=1\nrho0 = 2",
    "physics.alpha=" + "[" * 5000 + "]" * 5000, ".".join(["a"] * 3000) + "=1", "physics.alpha", "time=5",
])
def test_odd_set_overrides_are_case_errors_naming_the_override(base, override):
    with pytest.raises(CaseConfigError) as info:
        load_case_config(base, overrides=[override], dx=0.02, t_end=0.5)
    msg = str(info.value)
    assert "Traceback" not in msg and "pydantic" not in msg
    if not override.startswith(("time=", "a.a")):
        assert f"--set {override[:20]}" in msg, msg


def test_a_set_path_through_a_missing_key_is_reported_on_that_field(base):
    assert "physics.alpha: expected a number, got a table" in error_of(base, overrides=["physics.alpha.x.y=2"])


@pytest.mark.skipif(not hasattr(os, "mkfifo"), reason="no named pipes on this platform")
def test_a_fifo_given_as_a_data_file_is_refused_naming_its_field_without_reading_it(tmp_path):
    """A wall's data file that is a named pipe would block the shape that reads it while the case is validated:
    refused before validation, naming wall[0].file. In a child process with a time limit, as the case file's."""
    os.mkfifo(tmp_path / "dem.tif")
    (tmp_path / "case.toml").write_text(
        '[case]\nname = "fifo"\n[domain]\nmin = [0.0, 0.0, -0.4]\nmax = [1.0, 1.0, 0.6]\n[particles]\ndx = 0.05\n'
        '[time]\nt_end = 0.01\noutput_interval = 0.01\n'
        '[[fluid]]\nshape = "box"\nmin = [0.1, 0.1, 0.1]\nmax = [0.5, 0.5, 0.3]\n'
        '[[wall]]\nshape = "terrain"\nfile = "dem.tif"\n')
    code = ("import sys\nfrom floodsph.config.errors import CaseConfigError\nfrom floodsph.config.load import "
            "load_case_config\ntry:\n    load_case_config(sys.argv[1])\nexcept CaseConfigError as e:\n"
            "    print(e)\n")
    done = subprocess.run([sys.executable, "-c", code, str(tmp_path / "case.toml")], capture_output=True, text=True,
                          timeout=60)
    assert "wall[0].file" in done.stdout and "is not a regular file" in done.stdout, done.stdout + done.stderr
