"""The thread-count tuner (floodsph.threads.ThreadTuner): it picks the count whose steps are fastest,
probes again when its steps slow down or its interval has passed, and a run's results do not depend
on the counts it picks."""

from __future__ import annotations

import argparse
import json

import numba
import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from floodsph.argtypes import thread_count
from floodsph.case.build import build_case
from floodsph.config.load import load_case_config
from floodsph.simulation import Simulation
from floodsph.threads import ThreadTuner, check_thread_count, thread_candidates

from cli_runner import run_cli


class FakeMachine:
    """Steps whose wall time is ``seconds_per_particle_step[threads]`` × particles, for a tuner."""

    def __init__(self, seconds_per_particle_step: dict[int, float]):
        self.cost = dict(seconds_per_particle_step)
        self.threads = max(self.cost)
        self.switches: list[int] = []

    def set_threads(self, count: int) -> None:
        self.threads = count
        self.switches.append(count)

    def run(self, tuner: ThreadTuner, steps: int, particles: int = 1000) -> None:
        for _ in range(steps):
            assert tuner.threads() == self.threads  # the tuner's count is the one set on the runtime
            tuner.record(self.cost[self.threads] * particles, particles)


def test_thread_candidates_halve_down_to_one():
    assert thread_candidates(1) == (1,)
    assert thread_candidates(2) == (2, 1)
    assert thread_candidates(3) == (3, 1)
    assert thread_candidates(16) == (16, 8, 4, 2, 1)


@pytest.mark.parametrize("fastest", [1, 2, 4])
def test_the_tuner_picks_the_thread_count_whose_steps_are_fastest(fastest):
    cost = {4: 1.0e-6, 2: 1.2e-6, 1: 1.5e-6}
    cost[fastest] = 0.5e-6
    machine = FakeMachine(cost)
    tuner = ThreadTuner(4, machine.set_threads, probe_s=0.0, probe_steps=2, interval_s=1e9)
    machine.run(tuner, 1 + 3 * 3 + 50)  # the first step (not timed), each candidate's probe, then steady steps
    assert tuner.threads() == fastest == machine.threads
    assert len(tuner.probes) == 1 and tuner.probes[0]["picked"] == fastest
    assert set(tuner.probes[0]["rates_particle_steps_per_s"]) == {"4", "2", "1"}
    assert tuner.probes[0]["rates_particle_steps_per_s"][str(fastest)] == pytest.approx(1.0 / cost[fastest])
    assert sum(tuner.steps_at.values()) == 60 and tuner.steps_at[fastest] >= 50
    assert tuner.report()["last_probe"]["picked"] == fastest


def test_the_tuner_probes_again_when_the_steps_of_its_pick_slow_down():
    """Two threads win the first probe; then a competitor makes them 3× slower, and one thread wins
    the probe that follows, and the one after it that confirms the move."""
    machine = FakeMachine({2: 1.0e-6, 1: 1.8e-6})
    tuner = ThreadTuner(2, machine.set_threads, probe_s=0.0, probe_steps=2, interval_s=1e9, slowdown=0.25)
    machine.run(tuner, 30)
    assert tuner.threads() == 2 and len(tuner.probes) == 1
    machine.cost[2] = 3.0e-6  # the competitor arrives
    machine.run(tuner, 30)
    assert [p["picked"] for p in tuner.probes] == [2, 1, 1] and tuner.threads() == 1 == machine.threads


def test_the_tuner_probes_again_after_its_interval_and_returns_to_the_faster_count():
    machine = FakeMachine({2: 3.0e-6, 1: 1.8e-6})  # under load: one thread is faster
    tuner = ThreadTuner(2, machine.set_threads, probe_s=0.0, probe_steps=2, interval_s=0.05)
    machine.run(tuner, 10)
    assert tuner.threads() == 1
    machine.cost[2] = 1.0e-6  # the competitor has gone; one thread's steps keep their speed
    machine.run(tuner, 100)  # 1000 particles × 1.8 µs: an interval is about 28 steps
    assert tuner.threads() == 2 and len(tuner.probes) >= 2


def test_a_tuner_of_one_thread_never_changes_the_count():
    machine = FakeMachine({1: 1e-6})
    tuner = ThreadTuner(1, machine.set_threads, probe_s=0.0, probe_steps=1, interval_s=0.0)
    machine.run(tuner, 20)
    assert machine.switches == [] and tuner.probes == [] and tuner.steps_at == {1: 20}


@given(st.one_of(st.text(max_size=8), st.integers(-5, 100).map(str)))
def test_a_thread_count_is_auto_or_a_count_of_the_pool_else_refused_naming_the_setting(text):
    pool = numba.config.NUMBA_NUM_THREADS
    if text == "auto":
        assert thread_count(text) == "auto"
        return
    try:
        value = int(text)
    except ValueError:
        value = None
    if value is not None and 1 <= value <= pool:
        assert thread_count(text) == value
    else:
        with pytest.raises(argparse.ArgumentTypeError):
            thread_count(text)
    for bad in (0, pool + 1, 1.5, True, "2"):
        with pytest.raises(ValueError, match="threads must be 'auto' or a whole number"):
            check_thread_count(bad)


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs a Numba pool of two threads or more")
def test_a_run_is_the_same_bit_for_bit_whatever_thread_counts_the_tuner_picks():
    """Case 4 (an inlet that adds particles, mDBC walls, Fourtakas δ-SPH) to t = 0.02 s on two threads,
    once with a tuner that changes the count every few steps and once on two threads throughout: the
    same particles, bit for bit; the thread count is restored after the run."""
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        sims = []
        for threads in ("auto", None):
            case = build_case(load_case_config("dambreak-inflow", dx=0.02, t_end=0.02))
            sim = Simulation(case, threads=threads)
            if threads == "auto":
                sim.thread_tuner = ThreadTuner(2, numba.set_num_threads, probe_s=0.0, probe_steps=1, interval_s=0.0)
            sim.run()
            assert numba.get_num_threads() == 2
            sims.append(sim)
        tuned, fixed = sims
        assert tuned.thread_tuner.steps_at[1] > 10 and tuned.thread_tuner.steps_at[2] > 10
        assert len(tuned.thread_tuner.probes) > 5
        assert tuned.stats.steps == fixed.stats.steps and tuned.time == fixed.time
        a, b = tuned.particles, fixed.particles
        assert a.n == b.n
        for name in ("ident", "kind", "pos", "vel", "rho"):
            assert np.array_equal(getattr(a, name)[: a.n], getattr(b, name)[: b.n]), name
        assert tuned.summary()["threads_tuning"]["candidates"] == [2, 1]
        assert tuned.summary()["threads"] == 2
    finally:
        numba.set_num_threads(before)


def test_after_the_first_probe_the_tuner_tries_only_the_pick_and_its_neighbours():
    """On 16 threads with 4 the fastest, later probes time 4, 8 and 2, not 16 or 1."""
    machine = FakeMachine({16: 2.0e-6, 8: 1.4e-6, 4: 1.0e-6, 2: 1.3e-6, 1: 1.9e-6})
    tuner = ThreadTuner(16, machine.set_threads, probe_s=0.0, probe_steps=2, interval_s=0.01)
    machine.run(tuner, 1 + 5 * 3)  # the first probe: every count
    assert tuner.threads() == 4 and set(tuner.probes[0]["rates_particle_steps_per_s"]) == {"16", "8", "4", "2", "1"}
    machine.run(tuner, 200)
    assert len(tuner.probes) > 3 and tuner.threads() == 4
    for probe in tuner.probes[1:]:
        assert set(probe["rates_particle_steps_per_s"]) == {"8", "4", "2"} and probe["picked"] == 4


def test_when_a_probe_moves_the_pick_the_next_follows_at_once():
    """A competitor leaves a 16-thread run that was on one thread: the tuner climbs back to 16 in a
    few probes, not one doubling per interval."""
    machine = FakeMachine({16: 5.0e-6, 8: 3.0e-6, 4: 2.0e-6, 2: 1.5e-6, 1: 1.0e-6})
    tuner = ThreadTuner(16, machine.set_threads, probe_s=0.001, probe_steps=2, interval_s=1e9)
    machine.run(tuner, 40)
    assert tuner.threads() == 1
    machine.cost.update({16: 0.1e-6, 8: 0.2e-6, 4: 0.4e-6, 2: 0.6e-6})  # the machine is idle again
    tuner._wait_s = 0.0  # the interval has passed
    machine.run(tuner, 400)
    assert tuner.threads() == 16 and 3 <= len(tuner.probes) <= 8


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs a Numba pool of two threads or more")
@pytest.mark.parametrize("threads", ["auto", "1"])
def test_floodsph_run_threads_option_reaches_the_summary_and_leaves_the_count_as_it_was(tmp_path, threads):
    before = numba.get_num_threads()
    numba.set_num_threads(2)
    try:
        code, _, err = run_cli(["run", "hydrostatic", "--t-end", "0.01", "--dx", "0.02", "--no-progress",
                                "--threads", threads, "--out", str(tmp_path / "run")])
        assert code == 0, err
        assert numba.get_num_threads() == 2
    finally:
        numba.set_num_threads(before)
    summary = json.loads((tmp_path / "run" / "summary.json").read_text())
    if threads == "auto":
        assert summary["threads"] == 2 and summary["threads_tuning"]["candidates"] == [2, 1]
        assert sum(summary["threads_tuning"]["steps_at"].values()) == summary["steps"]
    else:
        assert summary["threads"] == 1 and "threads_tuning" not in summary


def test_floodsph_run_refuses_a_thread_count_beyond_the_pool_before_any_compute(tmp_path):
    code, _, err = run_cli(["run", "hydrostatic", "--threads", str(numba.config.NUMBA_NUM_THREADS + 1),
                            "--out", str(tmp_path / "run")])
    assert code == 2 and "--threads" in err and "NUMBA_NUM_THREADS" in err
    assert not (tmp_path / "run").exists()
