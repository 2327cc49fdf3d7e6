"""domain.on_exit: a particle leaving the box stops the run ("stop") or is removed and booked ("remove")."""

from __future__ import annotations

import numpy as np
import pytest

from floodsph.output.gauges import read_gauge_csv
from floodsph.runner import resume_run, run_case
from floodsph.simulation import SimulationUnstable

#: a 0.3 m water column in a tray with 0.1 m walls: the surge runs up the far wall, spills over it and
#: falls past the wall's outside face until it leaves the domain's bottom at z = -0.1 m
SPILL = """
[case]
name = "spill"
[domain]
min = [-0.05, -0.1]
max = [0.45, 0.5]
on_exit = "{on_exit}"
[particles]
dx = 0.01
[time]
t_end = {t_end}
output_interval = 0.05
[[fluid]]
shape = "box"
min = [0.0, 0.0]
max = [0.1, 0.3]
[[wall]]
shape = "box"
min = [0.0, 0.0]
max = [0.3, 0.1]
open_top = true
"""


def _spill(tmp_path, on_exit, t_end=0.8, name="r"):
    case = tmp_path / f"{name}.toml"
    case.write_text(SPILL.format(on_exit=on_exit, t_end=t_end))
    return run_case(case, out=tmp_path / name, progress=False, log=lambda m: None)


def test_water_spilling_out_of_the_domain_stops_the_run_by_default(tmp_path):
    with pytest.raises(SimulationUnstable) as err:
        _spill(tmp_path, "stop")
    assert "outside the domain" in str(err.value)


def test_removed_spill_closes_the_mass_book_at_every_frame(tmp_path):
    summary, run = _spill(tmp_path, "remove")
    assert summary["status"] == "completed"
    assert summary["particles_left_domain"] > 10  # the spill is real, not one stray particle
    left = summary["mass_removed_kg"]
    assert left == pytest.approx(summary["mass_initial_kg"] - summary["mass_final_kg"], rel=1e-12)
    _, cols = read_gauge_csv(run / "mass_balance.csv")
    assert cols["mass_removed_kg"][-1] == pytest.approx(left, rel=1e-12)
    assert np.all(np.diff(cols["mass_removed_kg"]) >= 0.0)
    assert np.max(np.abs(cols["balance_error_kg"])) < 1e-12 * cols["fluid_mass_kg"][0]


def test_resumed_spill_keeps_the_mass_that_left_before_the_stop(tmp_path):
    whole, _ = _spill(tmp_path, "remove", name="whole")
    first, run = _spill(tmp_path, "remove", t_end=0.6, name="split")
    assert 0 < first["mass_removed_kg"] < whole["mass_removed_kg"]
    resumed, _ = resume_run(run, t_end=0.8, progress=False, log=lambda m: None)
    assert resumed["mass_removed_kg"] == pytest.approx(whole["mass_removed_kg"], rel=1e-9)
    _, cols = read_gauge_csv(run / "mass_balance.csv")
    assert np.max(np.abs(cols["balance_error_kg"])) < 1e-12 * cols["fluid_mass_kg"][0]


def test_remove_takes_fluid_outside_the_box_or_the_density_bounds_and_leaves_the_rest():
    from floodsph.diagnostics import PROBLEM_NAN, PROBLEM_NONE, PROBLEM_OUTSIDE, classify_particles
    from floodsph.particles import KIND_DEAD, KIND_FLUID, KIND_WALL

    pos = np.array([[0.5, 0.5], [1.5, 0.5], [0.5, 0.5], [0.5, 0.5], [0.5, 0.5], [-0.2, 0.5], [0.5, np.nan],
                    [1.5, 0.5]])
    rho = np.array([1000.0, 1000.0, 400.0, 1600.0, np.nan, 1000.0, 1000.0, 400.0])
    kind = np.array([KIND_FLUID] * 5 + [KIND_WALL] + [KIND_FLUID] * 2, dtype=np.int8)
    mass = np.arange(1.0, 9.0)
    problem = np.zeros(8, dtype=np.int8)
    args = (np.zeros(2), np.ones(2), 500.0, 1500.0)
    kept = kind.copy()
    bad, n_out, n_rho, removed = classify_particles(pos, np.zeros_like(pos), rho, kept, mass, 8, *args, False, problem)
    assert (bad, n_out, n_rho, removed) == (7, 0, 0, 0.0) and np.array_equal(kept, kind)  # "stop": nothing removed
    bad, n_out, n_rho, removed = classify_particles(pos, np.zeros_like(pos), rho, kind, mass, 8, *args, True, problem)
    # removed: outside the box (1), too light (2), too dense (3), outside and too light (7, booked as outside);
    # kept and failing: NaN density (4), a wall outside the box (5), a NaN position (6); healthy: 0
    assert (n_out, n_rho) == (2, 2) and removed == pytest.approx(2.0 + 3.0 + 4.0 + 8.0)
    assert list(kind) == [KIND_FLUID, KIND_DEAD, KIND_DEAD, KIND_DEAD, KIND_FLUID, KIND_WALL, KIND_FLUID, KIND_DEAD]
    assert bad == 3 and list(problem) == [PROBLEM_NONE] * 4 + [PROBLEM_NAN, PROBLEM_OUTSIDE, PROBLEM_NAN, PROBLEM_NONE]
