"""Benchmark: the dry dam break scaled to about N particles, timed over S steps after a JIT warm-up."""

from __future__ import annotations

import math
import time

import numba

from .case.build import build_case
from .config.load import load_case_config
from .simulation import Simulation

BENCH_CASE = "dambreak-dry"


def scaled_case(particles: int, overrides=()):
    """The built-in dry dam break with Δl chosen so fluid + wall particles ≈ ``particles``."""
    cfg = load_case_config(BENCH_CASE, overrides=overrides)
    dx = cfg.particles.dx
    for _ in range(4):  # wall count scales like 1/dx, fluid like 1/dx²: a few fixed-point passes
        case = build_case(load_case_config(BENCH_CASE, overrides=overrides, dx=dx))
        n = case.particles.n
        if abs(n - particles) <= 0.01 * particles:
            break
        dx *= math.sqrt(n / particles)
    return case


def run_bench(particles: int = 20000, steps: int = 200, overrides=()) -> dict:
    """Time ``steps`` steps (cell list + two force evaluations + health check each)."""
    case = scaled_case(particles, overrides)
    sim = Simulation(case)
    t0 = time.perf_counter()
    _step(sim)  # JIT compile or cache load
    warmup_s = time.perf_counter() - t0
    t0 = time.perf_counter()
    particle_steps = 0
    for _ in range(steps):
        particle_steps += sim.particles.n
        _step(sim)
    wall = time.perf_counter() - t0
    pss = particle_steps / wall
    return {
        "case": BENCH_CASE,
        "particles": int(case.particles.n),
        "dx_m": case.constants.dx,
        "steps": steps,
        "wall_time_s": wall,
        "particle_steps_per_s": pss,
        "force_evaluations_per_s": 2.0 * pss,  # the symplectic scheme evaluates forces twice per step
        "threads": numba.get_num_threads(),
        "warmup_s": warmup_s,
        "density_diffusion": case.constants.density_diffusion,
        "simulated_time_s": sim.time,
    }


def _step(sim: Simulation) -> None:
    dt = sim.step(math.inf)
    sim.time += dt
    sim.stats.steps += 1
    problem = sim.health.check(sim.particles, sim.time, sim.stats.steps)
    if problem is not None:
        raise RuntimeError(f"benchmark run went unstable: {problem}")
