"""The CUDA backend steps the same particles as the CPU backend (on numba-cuda's simulator, no GPU needed).

The reference is the CPU's gather pair loop: both sum each particle's neighbours in the same order, so
the two runs agree to round-off (fastmath reassociation), particle for particle and in the same sorted
order. The kernels are also compiled to PTX for a real GPU (sm_90) where NVVM is installed.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys

import numpy as np
import pytest

from floodsph.case.build import build_case
from floodsph.config.load import load_case_config
from floodsph.simulation import Simulation

runtime = pytest.importorskip("floodsph.cuda.runtime")
pytestmark = [pytest.mark.usefixtures("one_numba_thread"),
              pytest.mark.skipif(not runtime.device_status()[0], reason="no CUDA simulator or device")]

#: the bench's 3D dam break (floodsph.bench), coarse
THREE_D = ("domain.min=[-0.2,-0.2,-0.2]", "domain.max=[0.8,0.35,0.6]", "fluid.0.min=[0.0,0.0,0.0]",
           "fluid.0.max=[0.146,0.146,0.292]", "fluid.0.velocity=[0.0,0.0,0.0]", "wall.0.min=[0.0,0.0,0.0]",
           "wall.0.max=[0.584,0.146,0.5]", 'walls.condition="dbc"', "gauge=[]")


def stepped(case_name, dx, overrides, backend, steps=3, precision="float64"):
    """The simulation of ``case_name`` after ``steps`` steps on ``backend`` (state brought to the host)."""
    case = build_case(load_case_config(case_name, dx=dx, overrides=list(overrides)))
    sim = Simulation(case, backend=backend, pair_loop="gather", precision=precision)
    sim.prepare()
    for k in range(steps):
        dt = sim.step(1e9)
        sim.time += dt
        problem = sim._check_health(sim.time, k + 1)
        assert problem is None, problem
    sim.pull()
    return sim


def assert_same_particles(cpu, gpu, rtol=1e-11):
    """Same live particles in the same order, with pos, vel, rho equal to ``rtol`` of each field's scale."""
    a, b = cpu.particles, gpu.particles
    assert a.n == b.n and a.next_id == b.next_id
    for name in ("ident", "kind", "zone", "tracer"):
        np.testing.assert_array_equal(getattr(a, name)[:a.n], getattr(b, name)[:b.n], err_msg=name)
    for name in ("pos", "vel", "rho"):
        x, y = getattr(a, name)[:a.n], getattr(b, name)[:b.n]
        scale = max(float(np.max(np.abs(x))), 1e-300)
        assert float(np.max(np.abs(x - y))) <= rtol * scale, (name, float(np.max(np.abs(x - y))), scale)


def test_device_steps_the_same_particles_as_the_cpu_2d_dbc():
    ov = ['walls.condition="dbc"']
    cpu = stepped("dambreak-dry", 0.025, ov, "cpu")
    gpu = stepped("dambreak-dry", 0.025, ov, "cuda")
    assert gpu.backend == "cuda"
    assert_same_particles(cpu, gpu)
    assert cpu.integrator.dt_stats.report() == gpu.integrator.dt_stats.report()


@pytest.mark.long
def test_device_steps_the_same_particles_as_the_cpu_3d_dbc():
    cpu = stepped("dambreak-dry", 0.04, THREE_D, "cpu", steps=1)
    gpu = stepped("dambreak-dry", 0.04, THREE_D, "cuda", steps=1)
    assert cpu.particles.dim == 3
    assert_same_particles(cpu, gpu)


@pytest.mark.long
@pytest.mark.parametrize("physics", [
    ('physics.density_diffusion="molteni"', 'physics.viscosity="laminar"', "physics.wall_viscosity=1.0"),
    ('physics.viscosity="laminar_sps"', "physics.wall_viscosity=0.5"),
], ids=["molteni-laminar", "fourtakas-sps"])
def test_device_matches_the_cpu_for_each_viscosity_and_diffusion(physics):
    ov = ['walls.condition="dbc"', *physics]
    cpu = stepped("dambreak-dry", 0.025, ov, "cpu")
    gpu = stepped("dambreak-dry", 0.025, ov, "cuda")
    assert_same_particles(cpu, gpu)


@pytest.mark.long
def test_float32_precision_stays_within_float32_round_off_of_float64():
    ov = ['walls.condition="dbc"']
    f64 = stepped("dambreak-dry", 0.025, ov, "cuda")
    f32 = stepped("dambreak-dry", 0.025, ov, "cuda", precision="float32")
    a, b = f64.particles, f32.particles
    np.testing.assert_array_equal(a.ident[:a.n], b.ident[:b.n])
    assert np.max(np.abs(a.pos[:a.n] - b.pos[:b.n])) < 1e-6  # m, on positions of order 1 m
    assert np.max(np.abs(a.rho[:a.n] - b.rho[:b.n])) / 1000.0 < 1e-5


def test_device_removes_what_leaves_the_domain_like_the_cpu():
    # domain.on_exit = "remove": fluid above the box and fluid out of the density bounds is removed and booked
    removed = {}
    for backend in ("cpu", "cuda"):
        case = build_case(load_case_config("dambreak-dry", dx=0.025, overrides=['domain.on_exit="remove"']))
        p = case.particles
        fluid = np.flatnonzero(p.kind[:p.n] == 0)
        p.pos[fluid[:2], 1] = 0.9  # above domain.max
        p.rho[fluid[5:8]] = 400.0  # below 0.5 ρ0
        sim = Simulation(case, backend=backend, pair_loop="gather")
        sim.prepare()
        assert sim._check_health(0.0, 0) is None
        removed[backend] = sim.health.removed
        sim.pull()
        assert sim.particles.count(0) == fluid.size - 5
    assert removed["cpu"][:2] == removed["cuda"][:2] == (2, 3)
    assert removed["cuda"][2] == pytest.approx(removed["cpu"][2], rel=1e-14)


def test_a_failing_state_is_diagnosed_alike_on_both_backends():
    ov = ['walls.condition="dbc"']
    messages = []
    for backend in ("cpu", "cuda"):
        case = build_case(load_case_config("dambreak-dry", dx=0.025, overrides=ov))
        fluid = np.flatnonzero(case.particles.kind[:case.particles.n] == 0)
        case.particles.rho[fluid[:3]] = 2000.0  # above 1.5 ρ0
        sim = Simulation(case, backend=backend, pair_loop="gather")
        sim.prepare()
        problem = sim._check_health(0.0, 0)
        assert problem is not None
        messages.append((problem.count, problem.problem, sorted(e["id"] for e in problem.examples)))
    assert messages[0] == messages[1]


def test_without_a_device_the_run_says_why_and_goes_on_on_the_cpu(monkeypatch):
    monkeypatch.setattr(runtime, "device_status", lambda: (False, "no CUDA driver or device found"))
    lines = []
    case = build_case(load_case_config("dambreak-dry", dx=0.025))
    sim = Simulation(case, backend="cuda", log=lines.append)
    assert sim.backend == "cpu" and sim.device is None
    assert "no CUDA driver or device found" in sim.backend_note and "running on the CPU" in sim.backend_note
    assert lines == [sim.backend_note]


@pytest.mark.long
def test_floodsph_run_on_the_cuda_backend_writes_the_run_folder(tmp_path):
    from floodsph.runner import run_case

    summary, run_dir = run_case("dambreak-dry", out=tmp_path / "run", dx=0.025, t_end=0.001, progress=False,
                                overrides=['walls.condition="dbc"', "time.output_interval=0.0005",
                                           'physics.backend="cuda"'], log=lambda m: None)
    assert summary["backend"] == "cuda" and summary["status"] == "completed"
    assert summary["frames"] == 3
    assert abs(summary["mass_final_kg"] - summary["mass_initial_kg"]) < 1e-12 * summary["mass_initial_kg"]
    on_disk = json.loads((run_dir / "summary.json").read_text())
    assert on_disk["backend"] == "cuda"


PTX_SCRIPT = r"""
import json, sys
import numba
from numba import cuda
from floodsph.case.build import build_case
from floodsph.config.load import load_case_config
from floodsph.cuda import kernels as K
from floodsph.cuda import scan
from floodsph.simulation import Simulation
import numpy as np
out = {}
for dim, ov in ((2, ['walls.condition="dbc"']), (3, json.loads(sys.argv[1]))):
    case = build_case(load_case_config("dambreak-dry", dx=0.04 if dim == 3 else 0.025, overrides=ov))
    sim = Simulation(case, pair_loop="gather")
    sim.prepare()
    p, c, pc = sim.particles, sim.constants, sim.rates.pair_constants
    cap = p.capacity
    f = np.zeros(cap); v = np.zeros((cap, dim)); i64 = np.zeros(cap, dtype=np.int64)
    cs = sim.cell_list.cell_start
    origin, inv_cell, nx, n1, n2 = sim.grid.as_tuple()
    tau = np.zeros((1, 3 if dim == 2 else 6))
    calls = {
        "bin_particles": (p.pos, p.kind, 1, origin, inv_cell, nx, n1, n2, i64, i64, cs),
        "scatter_order": (i64, i64, 1, cs, i64),
        "stable_cells": (cs, 1, i64),
        "gather_sorted": (i64, 1, i64, i64, p.pos, p.vel, p.rho, p.press, p.mass, p.kind, p.ident, p.zone, p.tracer,
                          p.pos, p.vel, p.rho, p.press, p.mass, p.kind, p.ident, p.zone, p.tracer),
        "mark_dead_tail": (p.kind, 0, 1, np.int8(3)),
        "particle_state": (f, f, 1, c.rho0, c.B, c.c0, c.gamma, f, f, f, f),
        "particle_rates": (v, v, f, f, p.kind, f, f, tau, f, 1, cs, origin, inv_cell, nx, n1, n2, pc,
                           sim.rates.gravity, v, f, f),
        "sps_stress": (v, v, f, f, p.kind, 1, cs, origin, inv_cell, nx, n1, n2, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0, dim,
                       tau, np.zeros(1)),
        "step_limits": (v, f, p.kind, 1, np.zeros(2)),
        "predictor": (v, v, f, v, f, p.kind, 1, 1e-5, 1000.0, v, v, f, True),
        "corrector": (v, v, f, v, f, f, p.kind, 1, 1e-5, 1000.0, True),
        "classify": (v, v, f, p.kind, f, 1, origin, origin, 1.0, 2.0, True, np.zeros(cap, dtype=np.int8),
                     np.zeros(3, dtype=np.int64), np.zeros(1)),
    }
    for name, args in calls.items():
        sig = tuple(numba.typeof(a) for a in args)
        ptx, _ = cuda.compile_ptx(getattr(K, name).py_func, sig, cc=(9, 0))
        out[f"{name}/{dim}d"] = len(ptx)
for name, (kernel, sig) in scan.ptx_signatures().items():
    ptx, _ = cuda.compile_ptx(kernel.py_func, sig, cc=(9, 0))
    out[name] = len(ptx)
print(json.dumps(out))
"""


@pytest.mark.long
def test_every_step_kernel_compiles_for_a_gpu():
    """PTX for compute capability 9.0 (H100) of every kernel of the step, 2D and 3D: what the simulator cannot
    check (the shared functions must compile for the CUDA target). Needs NVVM (numba-cuda[cu13])."""
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    r = subprocess.run([sys.executable, "-c", PTX_SCRIPT, json.dumps(list(THREE_D))], capture_output=True, text=True,
                       env=env, timeout=900)
    if r.returncode != 0 and ("libnvvm" in r.stderr or "NVVM" in r.stderr or "nvrtc" in r.stderr):
        pytest.skip("NVVM is not installed (pip install 'numba-cuda[cu13]')")
    assert r.returncode == 0, r.stderr[-3000:]
    sizes = json.loads(r.stdout.strip().splitlines()[-1])
    assert len(sizes) == 2 * 12 + 3 and all(v > 1000 for v in sizes.values()), sizes


def test_device_steps_the_same_particles_as_the_cpu_with_mdbc_walls():
    cpu = stepped("dambreak-dry", 0.025, (), "cpu")
    gpu = stepped("dambreak-dry", 0.025, (), "cuda")
    assert gpu.mdbc is not None and gpu.device.mdbc is not None
    assert_same_particles(cpu, gpu)


def test_device_steps_the_same_particles_as_the_cpu_with_the_riemann_scheme():
    cpu = stepped("dambreak-dry", 0.025, ('physics.scheme="riemann"',), "cpu")
    gpu = stepped("dambreak-dry", 0.025, ('physics.scheme="riemann"',), "cuda")
    assert gpu.rates.pair_constants.scheme == 1
    assert_same_particles(cpu, gpu)


@pytest.mark.long
def test_device_steps_the_same_particles_as_the_cpu_through_an_inlet():
    # the study's case 4, coarse: an inlet buffer with imposed velocity, its lining walls, mDBC
    cpu = stepped("dambreak-inflow", 0.04, (), "cpu")
    gpu = stepped("dambreak-inflow", 0.04, (), "cuda")
    assert gpu.device.open_bc is not None
    assert_same_particles(cpu, gpu)
    assert gpu.mass_in_kg == pytest.approx(cpu.mass_in_kg, rel=1e-14, abs=1e-300)
