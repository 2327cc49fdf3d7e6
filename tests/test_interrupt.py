"""Stops and faults end cleanly: Ctrl-C / SIGTERM save a resumable state, a full disk or an unstable
run ends in one message naming the path or the cause, and nothing written before is lost."""

from __future__ import annotations

import errno
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from floodsph.cli import EXIT_BAD_INPUT, EXIT_INTERRUPTED, EXIT_UNSTABLE
from floodsph.output.reader import frame_times, read_frame
from floodsph.particles import KIND_FLUID
from floodsph.runner import RunInterrupted, resume_run, run_case
from floodsph.simulation import Simulation

from cli_runner import run_cli

QUICK = ["hydrostatic", "--dx", "0.02", "--no-progress"]
SILENT = dict(progress=False, log=lambda message: None)


pytestmark = pytest.mark.usefixtures("one_numba_thread")


def _stop_after_frame(monkeypatch, frame_index: int, how) -> None:
    """Make every Simulation call ``how(sim)`` right after it writes frame ``frame_index``."""
    original = Simulation._emit_frame

    def emit(self):
        original(self)
        if self.stats.frames == frame_index + 1:
            how(self)

    monkeypatch.setattr(Simulation, "_emit_frame", emit)


def _final_state(run_dir: Path) -> dict:
    index, t, path = frame_times(run_dir)[-1]
    f = read_frame(path)
    order = np.argsort(f["id"])
    return {"index": index, "time": t, **{k: f[k][order] for k in ("position", "velocity", "density", "id")}}


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_a_signal_stops_at_the_end_of_a_step_and_the_resumed_run_equals_an_unbroken_one(tmp_path, monkeypatch, sig):
    over = ["time.output_interval=0.02"]
    whole = tmp_path / "whole"
    run_case("hydrostatic", out=whole, dx=0.02, t_end=0.06, overrides=over, **SILENT)

    steps_at_frame_1 = []

    def send_signal_mid_interval(sim):  # the signal arrives in the 5th step after frame 1, between outputs
        original_step = sim.step
        calls = []
        steps_at_frame_1.append(sim.stats.steps)

        def step(dt_cap):
            calls.append(1)
            if len(calls) == 5:
                os.kill(os.getpid(), sig)
            return original_step(dt_cap)

        sim.step = step

    _stop_after_frame(monkeypatch, 1, send_signal_mid_interval)
    split = tmp_path / "split"
    with pytest.raises(RunInterrupted) as exc:
        run_case("hydrostatic", out=split, dx=0.02, t_end=0.06, overrides=over, **SILENT)
    monkeypatch.undo()
    message = str(exc.value)
    assert f"floodsph resume {split}" in message and "\n" not in message
    summary = json.loads((split / "summary.json").read_text())
    assert summary["status"] == "interrupted" and summary["resume_command"] == f"floodsph resume {split}"
    frames = frame_times(split)
    t_stop = frames[-1][1]
    assert 0.02 < t_stop < 0.04 and summary["t_reached_s"] == pytest.approx(t_stop)  # the off-schedule state saved
    assert summary["steps"] == steps_at_frame_1[0] + 5  # the step in progress finished, no other

    resumed, _ = resume_run(split, **SILENT)
    assert resumed["status"] == "completed" and resumed["resumed_from"]["time_s"] == pytest.approx(t_stop)
    a, b = _final_state(whole), _final_state(split)
    assert b["time"] == pytest.approx(a["time"]) == pytest.approx(0.06)
    np.testing.assert_array_equal(b["id"], a["id"])
    for key in ("position", "velocity", "density"):
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-9, err_msg=key)


def test_the_cli_reports_an_interrupt_in_one_line_with_exit_130(tmp_path, monkeypatch):
    _stop_after_frame(monkeypatch, 1, lambda sim: sim.request_stop("interrupted by SIGINT"))
    code, _, err = run_cli(["run", *QUICK, "--t-end", "0.05", "--set", "time.output_interval=0.01",
                            "--out", tmp_path / "r"])
    assert code == EXIT_INTERRUPTED
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert lines == [f"floodsph: interrupted by SIGINT at t = 0.01 s (step {lines[0].split('step ')[1].split(')')[0]}), "
                     f"state saved; continue with: floodsph resume {tmp_path / 'r'}"]


def test_a_full_disk_ends_in_one_line_naming_the_file_and_the_run_resumes(tmp_path, monkeypatch):
    import floodsph.output.writers as writers

    original = writers.write_frame_h5

    def full_at_frame_3(path, index, *args, **kwargs):
        if index == 3:
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(path))
        return original(path, index, *args, **kwargs)

    monkeypatch.setattr(writers, "write_frame_h5", full_at_frame_3)
    run = tmp_path / "r"
    code, _, err = run_cli(["run", *QUICK, "--t-end", "0.05", "--set", "time.output_interval=0.01", "--out", run])
    monkeypatch.undo()
    assert code == EXIT_BAD_INPUT
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert len(lines) == 1 and "Traceback" not in err, err
    assert "frame_00003.h5" in lines[0] and "No space left on device" in lines[0]
    assert f"floodsph resume {run}" in lines[0]
    assert [e[0] for e in frame_times(run)] == [0, 1, 2]  # every frame before the failure is complete
    assert json.loads((run / "summary.json").read_text())["status"] == "failed"
    summary, _ = resume_run(run, **SILENT)
    assert summary["status"] == "completed" and [e[0] for e in frame_times(run)] == [0, 1, 2, 3, 4, 5]


def _tmpfs(path: Path, size: str) -> bool:
    path.mkdir()
    try:
        done = subprocess.run(["mount", "-t", "tmpfs", "-o", f"size={size}", "tmpfs", str(path)],
                              capture_output=True, timeout=20)
    except (OSError, subprocess.SubprocessError):
        return False
    return done.returncode == 0


def test_a_real_full_file_system_ends_in_one_line_and_leaves_no_half_written_frame(tmp_path):
    disk = tmp_path / "small-disk"
    if not _tmpfs(disk, "400k"):
        pytest.skip("no small tmpfs can be mounted here (needs root); the monkeypatched ENOSPC test covers it")
    try:
        run = disk / "r"
        env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
        done = subprocess.run([sys.executable, "-m", "floodsph.cli", "run", *QUICK, "--t-end", "0.2",
                               "--set", "time.output_interval=0.005", "--out", str(run)],
                              capture_output=True, text=True, timeout=300, env=env)
        assert done.returncode == EXIT_BAD_INPUT, done.stderr
        lines = [ln for ln in done.stderr.splitlines() if ln.strip()]
        assert len(lines) == 1 and "No space left on device" in lines[0] and str(run) in lines[0], done.stderr
        frames = frame_times(run)
        assert frames, "the first frames fit on the disk"
        for _, _, path in frames:  # every frame listed opens and is whole
            f = read_frame(path)
            assert f["position"].shape[0] == f["n"]
        assert not [p for p in run.rglob(".*") if ".tmp-" in p.name]  # no temporary left behind
    finally:
        subprocess.run(["umount", str(disk)], capture_output=True, timeout=20)


def test_an_unstable_run_keeps_a_diagnostic_frame_outside_the_series_and_names_a_cause(tmp_path, monkeypatch):
    def poison(sim):  # a non-finite velocity of a fluid particle: the next health check must catch it
        p = sim.particles
        fluid = int(np.flatnonzero(p.kind[:p.n] == KIND_FLUID)[0])  # (mDBC resets wall velocities every step)
        p.vel[fluid, 0] = math.nan

    _stop_after_frame(monkeypatch, 1, poison)
    run = tmp_path / "r"
    code, _, err = run_cli(["run", *QUICK, "--t-end", "0.05", "--set", "time.output_interval=0.01", "--out", run])
    assert code == EXIT_UNSTABLE and "Traceback" not in err
    assert "non-finite" in err and "likely cause:" in err and "time.cfl" in err
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "unstable" and summary["likely_causes"]
    diagnostic = run / summary["diagnostic_frame"]
    assert diagnostic.parent.name == "diagnostics" and diagnostic.is_file()
    assert [e[0] for e in frame_times(run)] == [0, 1]  # not part of the frame series
    state = read_frame(diagnostic)
    assert not np.isfinite(state["velocity"]).all() and state["time"] > 0.01


def test_piping_into_head_neither_fails_nor_stops_the_run(tmp_path):
    run = tmp_path / "r"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    cmd = (f"{sys.executable} -m floodsph.cli run {' '.join(QUICK)} --t-end 0.02 --out {run} | head -c 1 >/dev/null; "
           f"{sys.executable} -m floodsph.cli cases | head -n 1")
    done = subprocess.run(["bash", "-c", cmd], capture_output=True, text=True, timeout=300, env=env)
    assert "Traceback" not in done.stderr and "BrokenPipe" not in done.stderr, done.stderr
    assert json.loads((run / "summary.json").read_text())["status"] == "completed"
    assert len(done.stdout.splitlines()) == 1


def test_ctrl_c_to_a_real_process_gives_exit_130_and_a_resumable_folder(tmp_path):
    run = tmp_path / "r"
    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    proc = subprocess.Popen([sys.executable, "-m", "floodsph.cli", "run", *QUICK, "--t-end", "50",
                             "--set", "time.output_interval=0.01", "--out", str(run)],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env)
    try:
        deadline = time.monotonic() + 240
        while len(list((run / "frames").glob("frame_*.h5"))) < 3 and time.monotonic() < deadline:
            time.sleep(0.2)
        proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert proc.returncode == EXIT_INTERRUPTED, err
    assert "Traceback" not in err and "KeyboardInterrupt" not in err
    assert f"continue with: floodsph resume {run}" in err
    summary = json.loads((run / "summary.json").read_text())
    assert summary["status"] == "interrupted"
    t_stop = summary["t_reached_s"]
    assert frame_times(run)[-1][1] == pytest.approx(t_stop)
    code, _, err = run_cli(["resume", run, "--t-end", f"{t_stop + 0.02:.9g}", "--no-progress"])
    assert code == 0, err
    assert json.loads((run / "summary.json").read_text())["status"] == "completed"


def test_an_interrupt_during_validate_stops_the_sweep_with_exit_130(tmp_path, monkeypatch):
    _stop_after_frame(monkeypatch, 1, lambda sim: sim.request_stop("interrupted by SIGINT"))
    code, _, err = run_cli(["validate", "hydrostatic", "dambreak-dry", "--dx", "0.02", "--set",
                            "time.output_interval=0.01", "--out", tmp_path / "v", "--no-progress", "--no-figures"])
    assert code == EXIT_INTERRUPTED and "Traceback" not in err
    assert f"continue with: floodsph resume {tmp_path / 'v' / 'hydrostatic'}" in err
    assert not (tmp_path / "v" / "dambreak-dry").exists()  # the sweep stopped at the interrupted problem
