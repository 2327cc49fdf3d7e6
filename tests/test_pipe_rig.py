"""Pipes in 3D and the manhole rig (issue 17, validation problem 3): a horizontal pipe's shell and water,
its junction with a manhole shaft, a block's water level, a problem run as several members, and the
exchange discharge read from a run's books."""

from __future__ import annotations

import math

import numpy as np
import pytest
from test_three_d import _nearest

from floodsph.case.build import build_case
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import load_case_config, validate_config
from floodsph.particles import KIND_FLUID, KIND_WALL
from floodsph.physics.eos import tait_pressure
from floodsph.runner import run_case
from floodsph.validation import cli as vcli
from floodsph.validation.problems import PROBLEMS, RUBINATO_MANHOLE
from floodsph.validation.rig import exchange_series, rig_members, rig_tests, sewer_mass
from floodsph.validation.runs import frames, mass_balance, read_frame
from floodsph.validation.spec import Member, Problem

DX = 0.02
R_SHAFT, R_PIPE, CREST = 0.12, 0.04, 0.3


def _pipe_into_shaft(dx=DX):
    """A shaft (floor at z = 0) with a pipe along x through its foot, the pipe's invert on the floor."""
    return {
        "case": {"name": "pipe-shaft"},
        "domain": {"min": [-0.45, -0.25, -0.1], "max": [0.45, 0.25, 0.45]},
        "particles": {"dx": dx}, "walls": {"condition": "dbc"},
        "time": {"t_end": 0.02, "output_interval": 0.01},
        "fluid": [{"shape": "cylinder", "center": [0.0, 0.0], "radius": R_SHAFT, "z_min": 0.0, "z_max": CREST},
                  {"shape": "pipe", "start": [-0.36, 0.0, R_PIPE], "end": [-R_SHAFT, 0.0, R_PIPE], "radius": R_PIPE,
                   "water_level": CREST}],
        "wall": [{"shape": "cylinder", "center": [0.0, 0.0], "radius": R_SHAFT, "z_min": 0.0, "z_max": CREST,
                  "bottom": True},
                 {"shape": "pipe", "start": [-0.4, 0.0, R_PIPE], "end": [0.4, 0.0, R_PIPE], "radius": R_PIPE}],
    }


def _parts(case):
    p = case.particles
    pos, kind = p.pos[:p.n], p.kind[:p.n]
    return pos[kind == KIND_WALL], pos[kind == KIND_FLUID], p


def test_a_pipe_through_a_shaft_foot_opens_both_walls_without_gaps_or_doubled_particles():
    wall, fluid, _ = _parts(build_case(validate_config(_pipe_into_shaft())))
    r_shaft = np.hypot(wall[:, 0], wall[:, 1])
    r_pipe = np.hypot(wall[:, 1], wall[:, 2] - R_PIPE)
    # the water passes: no wall particle in the pipe's bore or in the shaft's interior
    assert not np.any((r_pipe < R_PIPE) & (np.abs(wall[:, 0]) < 0.4))
    assert not np.any((r_shaft < R_SHAFT) & (wall[:, 2] > 0.0) & (wall[:, 2] < CREST))
    d = _nearest(wall)
    assert d.min() >= 0.6 * DX - 1e-12  # no doubled particles where the two shells cross
    assert np.median(d) == pytest.approx(DX, rel=1e-9)
    # no hole: every point of each shell's middle layer, outside the other's interior, has a wall particle
    # within the half-diagonal of a layer's cell (0.75 dx); where the pipe's rings cross the shaft's
    # layers the two lattices meet, within 0.85 dx (a cubic lattice's farthest point is 0.87 dx)
    th = np.linspace(0.0, 2 * np.pi, 90, endpoint=False)
    probes = []
    for x in np.linspace(-0.38, 0.38, 39):  # the pipe's middle layer, along its length
        r = R_PIPE + 1.5 * DX
        probes.append(np.column_stack([np.full(th.size, x), r * np.cos(th), R_PIPE + r * np.sin(th)]))
    for z in np.linspace(0.01, CREST - 0.01, 15):  # the shaft's middle layer, around its foot too
        r = R_SHAFT + 1.5 * DX
        probes.append(np.column_stack([r * np.cos(th), r * np.sin(th), np.full(th.size, z)]))
    probes = np.concatenate(probes)
    outside = (np.hypot(probes[:, 0], probes[:, 1]) > R_SHAFT + 0.5 * DX) | (probes[:, 2] > CREST)
    outside &= np.hypot(probes[:, 1], probes[:, 2] - R_PIPE) > R_PIPE + 0.5 * DX
    gap = _nearest(probes[outside], wall)
    assert gap.max() <= 0.85 * DX
    crossing = np.hypot(probes[outside, 0], probes[outside, 1]) < R_SHAFT + 3.5 * DX
    assert gap[~crossing].max() <= 0.75 * DX
    # the water in the pipe and the shaft keeps clear of the walls
    assert _nearest(fluid, wall).min() > 0.45 * DX


def test_the_water_in_a_pipe_under_a_shaft_starts_at_the_pressure_of_the_column_above_it():
    case = build_case(validate_config(_pipe_into_shaft()))
    _, _, p = _parts(case)
    c = case.constants
    pipe = (p.kind[:p.n] == KIND_FLUID) & (p.pos[:p.n, 0] < -R_SHAFT)
    rho = p.rho[:p.n][pipe]
    expected = c.rho0 * 9.81 * (CREST - p.pos[:p.n][pipe, 2])
    got = np.array([tait_pressure(r, c.rho0, c.B, c.gamma) for r in rho])
    assert np.allclose(got, expected, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("pipe, field, words", [
    ({"start": [0.0, 0.0, 0.1], "end": [0.3, 0.1, 0.1]}, "end", "along one axis"),
    ({"start": [0.3, 0.0, 0.1], "end": [0.0, 0.0, 0.1]}, "end", "must lie beyond start"),
    ({"start": [0.0, 0.1], "end": [0.3, 0.1]}, "start", ""),
])
def test_a_pipe_that_is_not_axis_parallel_or_not_3d_is_refused_on_its_field(pipe, field, words):
    cfg = _pipe_into_shaft()
    cfg["wall"][1].update(pipe)
    with pytest.raises(CaseConfigError) as err:
        validate_config(cfg)
    paths = [p for p, _ in err.value.problems]
    assert any(p.startswith("wall[1]") and field in p for p in paths), err.value.problems
    assert words in str(err.value)


def test_a_water_level_below_the_blocks_top_is_refused_on_its_field():
    cfg = _pipe_into_shaft()
    cfg["fluid"][1]["water_level"] = 0.05  # the pipe's top is at 0.08 m
    with pytest.raises(CaseConfigError) as err:
        validate_config(cfg)
    assert any(p == "fluid[1].water_level" for p, _ in err.value.problems), err.value.problems


def test_the_rig_problem_runs_one_member_per_s4_test_with_its_discharge_and_head():
    tests = rig_tests(RUBINATO_MANHOLE.params)
    assert [t["name"] for t in tests] == [f"S4-{k}" for k in range(1, 9)]
    assert [1e3 * t["q_e"] for t in tests] == [1.74, 2.31, 2.75, 3.18, 3.57, 3.82, 4.10, 4.30]
    first = tests[0]
    assert first["v_pipe"] == pytest.approx(87465 * 1.0e-6 / 0.075)
    assert first["q_pipe"] == pytest.approx(first["v_pipe"] * math.pi * 0.075**2 / 4)
    members = rig_members(RUBINATO_MANHOLE.params)
    assert [m.name for m in members] == [t["name"] for t in tests]
    # each member's overrides load, and set the inlet's discharge and the outlet's and pipes' level
    for member, test in zip(members[::7], tests[::7]):
        cfg = load_case_config("rubinato-manhole", overrides=list(RUBINATO_MANHOLE.overrides) + list(member.overrides))
        assert cfg.open_boundary[0].velocity.q == pytest.approx(test["q_pipe"], rel=1e-5)
        assert cfg.open_boundary[1].density.water_level == test["h_p"]
        assert cfg.fluid[0].water_level == cfg.fluid[1].water_level == test["h_p"]
        assert cfg.physics.c0 == 25.0


def test_a_problem_with_members_runs_each_into_its_folder_and_scores_them_together(tmp_path, monkeypatch):
    seen = {}

    def score(run_dir, problem, n):
        seen["dirs"] = [d.name for d in problem.run_dirs(run_dir) if (d / "frames").is_dir()]
        return [], [], []

    problem = Problem(name="two-tanks", title="two members", case="hydrostatic", score=score,
                      overrides=("particles.dx=0.025", "time.t_end=0.005", "time.output_interval=0.005"),
                      members=(Member("a", ("physics.alpha=0.05",)), Member("b", ("physics.alpha=0.2",))))
    monkeypatch.setitem(PROBLEMS, problem.name, problem)
    results, _, code = vcli.validate(["two-tanks"], out=tmp_path, progress=False, figures=False, log=lambda *a: None)
    assert code == vcli.EXIT_OK and seen["dirs"] == ["a", "b"]
    assert load_case_config(tmp_path / "two-tanks" / "b" / "config.toml").physics.alpha == 0.2
    assert results[0].cost["members"] == 2 and results[0].cost["steps"] >= 2
    # a member missing at scoring time is named, the others still scored
    import shutil

    shutil.rmtree(tmp_path / "two-tanks" / "a")
    res = vcli.score_problem(problem, tmp_path / "two-tanks")
    assert seen["dirs"] == ["b"] and any("a" in n and "missing" in n for n in res.notes)


@pytest.mark.long
def test_the_exchange_discharge_from_the_books_is_the_water_gained_above_the_crest_plus_what_left(tmp_path):
    out = tmp_path / "rig"
    run_case("rubinato-manhole", out=out, dx=0.03, progress=False, log=lambda *a: None,
             overrides=["physics.c0=25", "time.t_end=0.6", "time.output_interval=0.2"])
    t, q = exchange_series(out, 0.478, (0.0, 0.0), 0.12)
    assert t.size == 4 and q.size == 3 and np.all(np.isfinite(q))
    # independent of the books: the growth of the fluid on the floodplain (above the crest, outside the
    # manhole's column) plus the mass removed, per frame
    book = mass_balance(out)
    above = []
    for _, _, path in frames(out):
        fr = read_frame(path)
        pos, fluid = fr["position"], fr["kind"] == KIND_FLUID
        plain = fluid & (pos[:, 2] >= 0.478) & (np.hypot(pos[:, 0], pos[:, 1]) >= 0.12)
        above.append(float(fr["mass"][plain].sum()))
        assert above[-1] == pytest.approx(float(fr["mass"][fluid].sum()) - sewer_mass(fr, 0.478, (0.0, 0.0), 0.12))
    times = np.array([t for _, t, _ in frames(out)])
    np.testing.assert_array_equal(t, times)  # every frame has its mass-balance row
    removed = np.interp(times, book["time_s"], book["mass_removed_kg"])
    expected = np.diff(np.array(above) + removed) / (1000.0 * np.diff(times))
    assert np.allclose(q, expected, rtol=1e-9, atol=1e-12)
    assert q[-1] > 0.0  # the pipe's head pushes water over the crest
    # the pipe's walls behind the outlet's buffer, which no water reaches, carry the buffer's pressure
    # instead of climbing without bound as the buffer slides past them
    last = read_frame(frames(out)[-1][2])
    behind = (last["kind"] == KIND_WALL) & (last["position"][:, 0] > 0.35)
    assert behind.sum() > 0
    assert last["pressure"][behind].max() < 1000.0 * 9.81 * 1.0  # under a 1 m head (h_p = 0.506 m)
