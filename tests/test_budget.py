"""Run budget: estimates from the config match what the solver builds; runs over a limit are refused before compute."""

from __future__ import annotations

import math
import time

import pytest

from floodsph.budget import (
    BudgetExceeded,
    BudgetLimits,
    bytes_per_particle,
    check_budget,
    estimate_budget,
    memory_per_particle,
)
from floodsph.case.build import build_case
from floodsph.cli import main
from floodsph.config import consistency
from floodsph.config.load import builtin_cases, load_case_config
from floodsph.output.schedule import OutputSchedule, output_count


@pytest.mark.parametrize("name", sorted(builtin_cases()))
@pytest.mark.parametrize("coarse", [False, True])
def test_particle_estimate_is_within_10_percent_of_build_case(name, coarse):
    cfg = load_case_config(name)
    if coarse:
        cfg = load_case_config(name, dx=2 * cfg.particles.dx)
    case = build_case(cfg)
    budget = estimate_budget(cfg)
    assert budget.particles == pytest.approx(case.particles.n, rel=0.10)
    assert budget.capacity == pytest.approx(case.particles.capacity, rel=0.10)
    assert consistency.initial_depth_max(cfg) == pytest.approx(case.depth_max, rel=1e-9)


@pytest.mark.long
def test_bytes_per_particle_is_what_a_run_holds_on_one_thread_and_bounds_it_on_two():
    import numba

    from floodsph.bench import _step
    from floodsph.simulation import Simulation

    threads = numba.get_num_threads()
    held = {}
    try:
        for t in sorted({1, min(2, numba.config.NUMBA_NUM_THREADS)}):
            numba.set_num_threads(t)
            sim = Simulation(build_case(load_case_config("hydrostatic", dx=0.02)))
            _step(sim)  # allocates the pair loop's chunk windows and its neighbour record
            held[t] = memory_per_particle(sim)
    finally:
        numba.set_num_threads(threads)
    h_over_dx = sim.constants.h / sim.constants.dx
    assert bytes_per_particle(2, threads=1, h_over_dx=h_over_dx) == pytest.approx(held[1])
    if 2 in held:
        assert held[1] <= held[2] <= bytes_per_particle(2, threads=2, h_over_dx=h_over_dx)


def test_output_count_follows_the_schedule():
    for args in [(1.0, 0.1, ()), (6.64, 0.02, (1.42, 3.26)), (0.4, 0.03, (0.4,)), (1.0, 1.0, ())]:
        assert output_count(*args) == len(OutputSchedule(*args).times)
    assert output_count(1.0, 1e-9) == pytest.approx(1e9, rel=1e-6)  # counted, not listed


def test_budget_counts_frames_and_steps_in_three_lines_within_the_default_limits():
    cfg = load_case_config("dambreak-dry")
    b = estimate_budget(cfg)
    assert b.frames == 1 + 20 and b.steps == pytest.approx(cfg.time.t_end / consistency.time_step_estimate(cfg))
    lines = b.lines()
    assert len(lines) == 3 and "4.27 k particles" in lines[0] and "21 frames" in lines[1] and "steps" in lines[2]
    assert check_budget(b, BudgetLimits()) == []


@pytest.mark.parametrize("limits, flag", [
    (BudgetLimits(memory_gib=1e-4), "--max-memory-gib"), (BudgetLimits(output_gib=1e-3), "--max-output-gib"),
    (BudgetLimits(frames=5), "--max-frames 21"), (BudgetLimits(steps=1000), "--max-steps"),
])
def test_each_exceeded_limit_names_its_flag(limits, flag):
    problems = check_budget(estimate_budget(load_case_config("dambreak-dry")), limits)
    assert len(problems) == 1 and flag in problems[0] and "exceed" in problems[0]


def test_a_tiny_dx_is_refused_fast_without_building(monkeypatch, capsys):
    import floodsph.runner as runner

    monkeypatch.setattr(runner, "build_case", lambda cfg: pytest.fail("build_case called"))
    t0 = time.perf_counter()
    with pytest.raises(BudgetExceeded) as info:
        runner.run_case("dambreak-dry", dx=1e-5, log=lambda line: None)
    assert time.perf_counter() - t0 < 1.0
    assert "--max-memory-gib" in str(info.value) and str(info.value).startswith("case dambreak-dry is refused")


def test_cli_refuses_an_over_budget_run_with_exit_2(tmp_path, capsys):
    assert main(["run", "dambreak-dry", "--dx", "1e-5", "--out", str(tmp_path / "r"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert "refused before any compute" in err and "--max-memory-gib" in err and "--max-output-gib" in err
    assert not (tmp_path / "r").exists()


@pytest.mark.parametrize("flag, value", [("--max-memory-gib", "0"), ("--max-frames", "2.5"), ("--max-steps", "nan"),
                                         ("--max-output-gib", "-1")])
def test_budget_flags_must_be_positive_numbers(flag, value, capsys):
    with pytest.raises(SystemExit) as info:
        main(["run", "dambreak-dry", flag, value])
    assert info.value.code == 2 and flag in capsys.readouterr().err


def test_resume_is_refused_over_budget_before_building(tmp_path, monkeypatch):
    import numpy as np

    import floodsph.runner as runner
    from floodsph.config.load import config_to_toml
    from floodsph.output.writers import FRAMES_DIR, frame_name, write_frame_h5
    from floodsph.particles import ParticleSet

    (tmp_path / "config.toml").write_text(config_to_toml(load_case_config("dambreak-dry", dx=1e-5)))
    (tmp_path / FRAMES_DIR).mkdir()
    one = ParticleSet.from_arrays(np.zeros((1, 2)), np.zeros(1, np.int8), np.ones(1), np.ones(1))
    write_frame_h5(tmp_path / FRAMES_DIR / frame_name(0, "h5"), 0, 0.0, one, {"dx": 1e-5})
    monkeypatch.setattr(runner, "build_case", lambda cfg: pytest.fail("build_case called"))
    with pytest.raises(BudgetExceeded, match="--max-memory-gib"):
        runner.resume_run(tmp_path, log=lambda line: None)
    with pytest.raises(BudgetExceeded, match="--max-steps"):
        runner.resume_run(tmp_path, log=lambda line: None, limits=BudgetLimits(1e9, 1e9, 10**9, 10.0))


def test_a_time_step_that_underflows_is_an_endless_run_refused_by_the_budget_not_a_crash():
    """time.cfl = 5e-324 passes the schema (> 0) but Δt ≈ cfl·h/c0 underflows to 0 (found by
    test_cli_properties): the budget counts infinite steps and refuses the run with its message."""
    cfg = load_case_config("hydrostatic", overrides=["time.cfl=5e-324"])
    b = estimate_budget(cfg)
    assert b.dt_s == 0.0 and b.steps == math.inf
    problems = check_budget(b, BudgetLimits())
    assert len(problems) == 1 and problems[0].startswith("steps: ≈ inf time steps") and "--max-steps inf" in problems[0]
