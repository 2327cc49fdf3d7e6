"""run --profile: every phase of the step is timed, the phases add up to the loop, and timing changes nothing."""

from __future__ import annotations

import numpy as np
import pytest

from floodsph.output.reader import frame_times, read_frame
from floodsph.profiling import PHASE_NAMES, PhaseTimer, format_profile
from floodsph.runner import run_case

from cli_runner import run_cli

#: the study's case 4 at 2 cm with mDBC walls, SPS viscosity and a spill-proof domain: every phase runs
OVERRIDES = ['walls.condition="mdbc"', 'physics.density_diffusion="fourtakas"', 'physics.viscosity="laminar_sps"',
             'domain.on_exit="remove"', "time.output_interval=0.02"]


def _run(tmp_path, name, profile):
    return run_case("dambreak-inflow", out=tmp_path / name, dx=0.02, t_end=0.06, overrides=OVERRIDES,
                    progress=False, log=lambda m: None, profile=profile)


def test_a_profiled_run_times_every_phase_and_writes_the_same_frames(tmp_path):
    plain, plain_dir = _run(tmp_path, "plain", profile=False)
    timed, timed_dir = _run(tmp_path, "timed", profile=True)
    assert "profile" not in plain
    prof = timed["profile"]
    assert prof["steps"] == timed["steps"] - 1  # the first step (JIT) is left out
    phases = prof["phases"]
    expected = set(PHASE_NAMES) - {"progress", "coupling"}  # no progress bar and no sewer here (test_coupling.py)
    assert expected <= set(phases), sorted(expected - set(phases))
    assert phases["pair_loop"]["calls"] == 2 * prof["steps"]  # predictor and corrector
    assert phases["sort"]["calls"] == prof["steps"]
    timed_total = sum(p["seconds"] for name, p in phases.items() if name != "other")
    assert 0.0 < timed_total <= prof["loop_s"]
    assert phases["other"]["seconds"] == pytest.approx(prof["loop_s"] - timed_total)
    assert sum(p["share"] for p in phases.values()) == pytest.approx(1.0)
    a, b = frame_times(plain_dir), frame_times(timed_dir)
    assert [f[:2] for f in a] == [f[:2] for f in b] and len(a) == 4
    fa, fb = read_frame(a[-1][2]), read_frame(b[-1][2])
    for key in ("position", "velocity", "density", "id", "kind"):
        np.testing.assert_array_equal(fa[key], fb[key], err_msg=key)


def test_profile_table_lists_the_largest_phase_first():
    timer = PhaseTimer()
    timer.add("sort", 1.0)
    timer.add("pair_loop", 3.0)
    timer.add("pair_loop", 2.0)
    prof = timer.report(loop_s=8.0, steps=10, particle_steps=1000)
    assert prof["phases"]["pair_loop"] == pytest.approx(
        {"seconds": 5.0, "calls": 2, "share": 5.0 / 8.0, "us_per_step": 5e5, "what": prof["phases"]["pair_loop"]["what"]})
    assert prof["phases"]["other"]["seconds"] == pytest.approx(2.0)
    assert prof["ns_per_particle_step"] == pytest.approx(8e6)
    lines = format_profile(prof)
    rows = [ln.split()[0] for ln in lines[2:]]
    assert rows == ["pair_loop", "other", "sort"]
    with pytest.raises(KeyError, match="unknown phase"):
        timer.phase("pairs")


def test_run_profile_flag_prints_the_table(tmp_path):
    code, out, err = run_cli(["run", "hydrostatic", "--dx", "0.02", "--t-end", "0.01", "--no-progress", "--profile",
                              "--out", tmp_path / "r"])
    assert code == 0, err
    text = out + err
    assert "profile:" in text and "pair_loop" in text and "sort" in text
