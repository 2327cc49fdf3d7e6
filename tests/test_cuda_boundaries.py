"""The CUDA mDBC walls, open boundaries and prefix sums (floodsph/cuda/boundaries.py, scan.py) against the CPU.

Run on numba-cuda's simulator (NUMBA_ENABLE_CUDASIM=1, set by the suite before numba is imported) or on
a GPU: tiny realistic states (a 2D tank with an inlet slot and a pressure outlet, a 3D tank with a disk
inlet and a rectangular outlet in its floor plate, both with mDBC walls) go through the CPU kernels and
the device kernels, which must agree to 1e-12 (relative). The PTX checks compile every kernel for a
real GPU (compute capability 9.0) in a process without the simulator.
"""

from __future__ import annotations

import os
import subprocess
import sys
from types import SimpleNamespace

import numpy as np
import pytest

pytest.importorskip("numba.cuda")

from floodsph.cuda import runtime  # noqa: E402

if not runtime.SIMULATOR:
    from numba import cuda as _cuda

    if not _cuda.is_available():
        pytest.skip("no CUDA device and NUMBA_ENABLE_CUDASIM is not set", allow_module_level=True)

from numba import cuda  # noqa: E402

from floodsph.case.build import build_case  # noqa: E402
from floodsph.config.load import validate_config  # noqa: E402
from floodsph.cuda.boundaries import DeviceMdbc, DeviceOpenBoundaries  # noqa: E402
from floodsph.cuda.scan import MAX_CHUNKS, chunking, exclusive_scan, inclusive_scan  # noqa: E402
from floodsph.particles import FIELD_NAMES, KIND_BUFFER, KIND_FLUID, KIND_WALL  # noqa: E402
from floodsph.physics.mdbc import FALLBACKS, SLIP_MODES, MdbcWalls  # noqa: E402
from floodsph.physics.open_bc import (  # noqa: E402
    EVENT_CIRCULATE,
    EVENT_DELETE,
    EVENT_ENTER,
    EVENT_ENTER_SPAWN,
    EVENT_JOIN,
    EVENT_LEAVE,
    buffer_event,
)
from floodsph.simulation import Simulation  # noqa: E402

RTOL = 1e-12
DX_2D = 0.02
DX_3D = 0.025


def _case_2d(variant: int) -> dict:
    """A 0.4 m tank (dx 0.02 m, 0.1 m of water, mDBC walls) with a bottom inlet slot (imposed velocity) and a
    bottom outlet (extrapolated velocity, pressure feedback). Variant 0: the inlet extrapolates its density and
    the outlet imposes a pressure; variant 1: both hydrostatic."""
    hydro = {"mode": "hydrostatic", "water_level": 0.1}
    inlet_density = {"mode": "extrapolated"} if variant == 0 else hydro
    drain_density = {"mode": "pressure", "value": 981.0} if variant == 0 else hydro
    return {
        "case": {"name": "obc2d"}, "domain": {"min": [-0.1, -0.15], "max": [0.5, 0.5]},
        "particles": {"dx": DX_2D}, "time": {"t_end": 0.1, "output_interval": 0.05}, "walls": {"condition": "mdbc"},
        "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.1]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.3],
                  "openings": [{"start": [0.05, 0.0], "end": [0.15, 0.0]}, {"start": [0.25, 0.0], "end": [0.35, 0.0]}]}],
        "open_boundary": [
            {"name": "slot", "kind": "inlet", "start": [0.05, 0.0], "end": [0.15, 0.0], "normal": [0.0, 1.0],
             "velocity": {"mode": "imposed", "value": [0.0, 0.2]}, "density": inlet_density},
            {"name": "drain", "kind": "outlet", "start": [0.25, 0.0], "end": [0.35, 0.0], "normal": [0.0, 1.0],
             "velocity": {"mode": "extrapolated"}, "density": drain_density}],
    }


def _case_3d() -> dict:
    """A 0.2 m box tank in 3D (dx 0.025 m, 0.075 m of water, mDBC walls) whose floor plate has a disk inlet
    (imposed velocity, extrapolated density) and a rectangular outlet (extrapolated velocity, hydrostatic
    density, pressure feedback)."""
    return {
        "case": {"name": "obc3d"}, "domain": {"min": [-0.1, -0.1, -0.15], "max": [0.3, 0.3, 0.3]},
        "particles": {"dx": DX_3D}, "walls": {"condition": "mdbc"}, "physics": {"alpha": 0.05},
        "time": {"t_end": 0.1, "output_interval": 0.05},
        "fluid": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.075]}],
        "wall": [{"shape": "plate", "min": [0.0, 0.0], "max": [0.2, 0.2], "z": 0.0,
                  "openings": [{"center": [0.06, 0.1], "radius": 0.03}, {"min": [0.12, 0.07], "max": [0.17, 0.13]}]},
                 {"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.2, 0.2, 0.2], "floor": False}],
        "open_boundary": [
            {"name": "disk", "kind": "inlet", "center": [0.06, 0.1, 0.0], "radius": 0.03, "normal": [0.0, 0.0, 1.0],
             "velocity": {"mode": "imposed", "value": [0.0, 0.0, 0.1]}, "density": {"mode": "extrapolated"}},
            {"name": "drain", "kind": "outlet", "center": [0.145, 0.1, 0.0], "half_sizes": [0.025, 0.03],
             "normal": [0.0, 0.0, 1.0], "velocity": {"mode": "extrapolated"},
             "density": {"mode": "hydrostatic", "water_level": 0.075}}],
    }


CASES = {"2d-pressure": (lambda: _case_2d(0), DX_2D), "2d-hydrostatic": (lambda: _case_2d(1), DX_2D),
         "3d": (_case_3d, DX_3D)}


def _state(name: str, seed: int = 0, cross: bool = False) -> Simulation:
    """The case's Simulation with a disturbed, sorted state: fluid jittered by ±0.2 dx with random density
    (1000–1008 kg/m³) and velocity (±0.1 m/s), walls and buffers with random ρ and v (which the boundary
    passes overwrite). ``cross``: buffer particles and the fluid near the floor also moved by ±0.7 dx
    vertically, so that the bookkeeping sees every kind of event."""
    build, dx = CASES[name]
    sim = Simulation(build_case(validate_config(build())))
    p = sim.particles
    n, dim = p.n, p.dim
    rng = np.random.default_rng(seed)
    kind = p.kind[:n]
    fluid = kind == KIND_FLUID
    p.pos[:n][fluid] += rng.uniform(-0.2, 0.2, (fluid.sum(), dim)) * dx
    p.rho[:n] = 1000.0 + rng.uniform(0.0, 8.0, n)
    p.vel[:n] = rng.uniform(-0.1, 0.1, (n, dim))
    if cross:
        moving = (kind == KIND_BUFFER) | (fluid & (p.pos[:n, dim - 1] < 1.5 * dx))
        p.pos[:n, dim - 1][moving] += rng.uniform(-0.7, 0.7, moving.sum()) * dx
    sim.cell_list.sort(p, sim.scratch)
    return sim


def _upload(p, capacity: int | None = None) -> SimpleNamespace:
    """The device particle state of host ParticleSet ``p`` (every field, ``capacity`` rows)."""
    cap = int(capacity or p.capacity)
    fields = {}
    for name in FIELD_NAMES:
        host = getattr(p, name)
        full = np.empty((cap,) + host.shape[1:], dtype=host.dtype)
        rows = min(cap, host.shape[0])
        full[:rows] = host[:rows]
        full[rows:] = host[-1] if host.shape[0] else 0
        fields[name] = cuda.to_device(full)
    return SimpleNamespace(n=int(p.n), next_id=int(p.next_id), dim=p.dim, capacity=cap, **fields)


def _cells(cell_list) -> tuple:
    """The device cell list tuple of a sorted CPU CellList."""
    cell_start, origin, inv_cell, nx, n1, n2 = cell_list.as_tuple()
    return cuda.to_device(cell_start), cuda.to_device(np.asarray(origin, dtype=np.float64)), inv_cell, nx, n1, n2


def _assert_same(dev, p, names=FIELD_NAMES) -> None:
    """Rows [:n] of every field of the device state equal the host's (floats to RTOL, the rest exactly)."""
    n = p.n
    assert dev.n == n
    for name in names:
        got = getattr(dev, name).copy_to_host()[:n]
        want = getattr(p, name)[:n]
        if want.dtype.kind == "f":
            scale = max(float(np.abs(want).max(initial=0.0)), 1.0)
            np.testing.assert_allclose(got, want, rtol=RTOL, atol=RTOL * scale, err_msg=name)
        else:
            np.testing.assert_array_equal(got, want, err_msg=name)


# ----------------------------------------------------------------------------- mDBC

@pytest.mark.parametrize("name", ["2d-pressure", "3d"])
@pytest.mark.parametrize("slip", list(SLIP_MODES))
@pytest.mark.parametrize("fallback", list(FALLBACKS))
def test_device_mdbc_sets_the_wall_density_and_velocity_of_the_cpu_pass(name, slip, fallback):
    sim = _state(name, seed=1)
    p, host = sim.particles, sim.mdbc
    walls = MdbcWalls(host.ghosts, host.kern, host.rho0, SLIP_MODES[slip], host.det_min, host.n_shepard_min,
                      fallback=FALLBACKS[fallback], b_tait=host.hydro[0], gamma=host.hydro[1],
                      gravity=host.hydro[2:2 + host.dim])
    dev, cells = _upload(p), _cells(sim.cell_list)
    device = DeviceMdbc(walls)
    device.apply(dev, cells)
    method = walls.apply(p, sim.cell_list).copy()
    assert np.count_nonzero(method == 2) > 10 and np.count_nonzero(method == 0) > 10  # wet and dry walls
    assert np.count_nonzero(method == 1) > 0  # and the fallback
    _assert_same(dev, p)
    np.testing.assert_array_equal(device.method_used.copy_to_host()[:p.n], method)


# ----------------------------------------------------------------------------- buffer quantities

@pytest.mark.parametrize("name", list(CASES))
def test_device_assign_gives_the_buffers_and_lining_walls_the_cpu_values(name):
    """Imposed and extrapolated buffer quantities, the outlet pressure feedback and the lining walls' density."""
    sim = _state(name, seed=2)
    p, obc = sim.particles, sim.open_bc
    n = p.n
    assert obc.feedback is not None and obc._has_extrapolated
    dev, cells = _upload(p), _cells(sim.cell_list)
    rho_before = p.rho[:n].copy()
    t = 0.05
    device = DeviceOpenBoundaries(obc)
    device.assign(dev, cells, obc.zone_velocities(t))
    obc.assign(p, sim.cell_list, t)
    # every stage did something here: extrapolation, the feedback (valid ghost nodes) and the lining walls
    method = obc.extrapolator.method_used[:n]
    assert np.count_nonzero(method == 2) > 0
    assert np.count_nonzero(obc.feedback.valid[:n]) > 0
    lined = (p.kind[:n] == KIND_WALL) & (p.rho[:n] != rho_before)
    assert np.count_nonzero(lined) >= 2
    _assert_same(dev, p)
    np.testing.assert_array_equal(device.method_used.copy_to_host()[:n], method)


def test_device_feedback_alone_matches_the_cpu_correction():
    """The pressure feedback without the extrapolation before it (velocities as they are): the per-zone
    mean excess from the device atomics moves the buffer velocities as the CPU's sequential mean."""
    sim = _state("2d-pressure", seed=3)
    p, obc = sim.particles, sim.open_bc
    obc.extrapolator = None
    dev, cells = _upload(p), _cells(sim.cell_list)
    vel_before = p.vel[:p.n].copy()
    DeviceOpenBoundaries(obc).assign(dev, cells, obc.zone_velocities(0.0))
    obc.assign(p, sim.cell_list, 0.0)
    drain = (p.kind[:p.n] == KIND_BUFFER) & (p.zone[:p.n] == 1)
    assert np.all(p.vel[:p.n][drain, 1] != vel_before[drain, 1])  # along the normal
    _assert_same(dev, p)


# ----------------------------------------------------------------------------- bookkeeping

def _force_events(p, obc, dx: float) -> None:
    """Place particles so that every zone sees each of its events: its two buffer particles nearest the
    boundary cross it (into the fluid), its deepest one leaves the outer edge, and the fluid particle
    nearest its centre moves 0.3 dx into its buffer."""
    a = obc.arrays
    n = p.n
    for zi in range(len(a.origin)):
        normal = a.normal[zi]
        centre = a.origin[zi] + 0.5 * a.length[zi] * a.tangent[zi]  # 3D: the origin is the centre
        members = np.flatnonzero((p.kind[:n] == KIND_BUFFER) & (p.zone[:n] == zi))
        d = (p.pos[members] - a.origin[zi]) @ normal
        order = np.argsort(-d)
        for i in members[order[:2]]:
            p.pos[i] += (abs((p.pos[i] - a.origin[zi]) @ normal) + 0.1 * dx) * normal
        p.pos[members[order[-1]]] -= 0.6 * dx * normal
        fluid = np.flatnonzero(p.kind[:n] == KIND_FLUID)
        nearest = fluid[np.argmin(np.linalg.norm(p.pos[fluid] - centre, axis=1))]
        p.pos[nearest] = centre - 0.3 * dx * normal


def _events(p, obc) -> np.ndarray:
    """The event code of every live particle (before the update)."""
    a = obc.arrays
    return np.array([buffer_event(i, p.pos, p.kind, p.zone, a.origin, a.tangent, a.normal, a.length, a.width,
                                  a.is_inlet, a.tangent2, a.shape, a.half_a, a.half_b)[0] for i in range(p.n)])


@pytest.mark.parametrize("name", ["2d-pressure", "3d"])
def test_device_update_converts_creates_and_deletes_as_the_cpu_with_the_same_ids(name):
    sim = _state(name, seed=4, cross=True)
    p, obc = sim.particles, sim.open_bc
    _force_events(p, obc, CASES[name][1])
    events = _events(p, obc)
    assert {EVENT_ENTER_SPAWN, EVENT_ENTER, EVENT_CIRCULATE, EVENT_DELETE, EVENT_LEAVE, EVENT_JOIN} <= set(events.tolist())
    n_spawn = int(np.count_nonzero(events == EVENT_ENTER_SPAWN))
    assert n_spawn >= 2
    obc.mass_in[:] = [0.5, 0.25]  # the books carry on from the host's
    obc.mass_out[:] = [0.125, 2.0]
    p.ensure_capacity(p.n + n_spawn)
    dev = _upload(p)
    device = DeviceOpenBoundaries(obc)
    assert device.update(dev) is False
    n0, id0 = p.n, p.next_id
    assert obc.update(p) is False
    assert p.n == n0 + n_spawn and p.next_id == id0 + n_spawn
    assert dev.next_id == p.next_id
    _assert_same(dev, p)
    mass_in, mass_out = obc.mass_in.copy(), obc.mass_out.copy()
    assert np.all(mass_in > [0.5, 0.25]) and np.all(mass_out > [0.125, 2.0])
    obc.mass_in[:] = 0.0
    obc.mass_out[:] = 0.0
    device.download_masses()
    np.testing.assert_allclose(obc.mass_in, mass_in, rtol=RTOL)
    np.testing.assert_allclose(obc.mass_out, mass_out, rtol=RTOL)


def test_device_update_without_room_changes_nothing_and_reports_the_overflow():
    sim = _state("2d-pressure", seed=4, cross=True)
    p, obc = sim.particles, sim.open_bc
    _force_events(p, obc, DX_2D)
    n_spawn = int(np.count_nonzero(_events(p, obc) == EVENT_ENTER_SPAWN))
    dev = _upload(p, capacity=p.n + n_spawn - 1)
    before = {name: getattr(dev, name).copy_to_host() for name in FIELD_NAMES}
    device = DeviceOpenBoundaries(obc)
    assert device.update(dev) is True
    assert dev.n == p.n and dev.next_id == p.next_id
    for name in FIELD_NAMES:
        np.testing.assert_array_equal(getattr(dev, name).copy_to_host(), before[name], err_msg=name)
    device.download_masses()
    assert np.all(obc.mass_in == 0.0) and np.all(obc.mass_out == 0.0)
    # grown, it books the step as the CPU
    big = _upload(p, capacity=p.n + n_spawn)
    for name in FIELD_NAMES:
        getattr(big, name)[:dev.capacity].copy_to_device(before[name])
    assert device.update(big) is False
    p.ensure_capacity(p.n + n_spawn)
    assert obc.update(p) is False
    _assert_same(big, p)


# ----------------------------------------------------------------------------- prefix sums

def test_chunking_covers_any_length_with_at_most_max_chunks_of_at_least_64():
    assert chunking(0)[1] == 0
    for m in (1, 63, 64, 65, 4096 * 64, 4096 * 64 + 1, 10**7 + 3, 123_456_789):
        chunk, k = chunking(m)
        assert chunk >= 64 and 1 <= k <= MAX_CHUNKS and (k - 1) * chunk < m <= k * chunk


@pytest.mark.parametrize("m", [0, 1, 5, 64, 65, 1000, 9001])
def test_inclusive_and_exclusive_scans_are_the_running_sums(m):
    rng = np.random.default_rng(m)
    values = rng.integers(-5, 1000, m + 7).astype(np.int64)  # entries past m must stay as they are
    partial = cuda.device_array(MAX_CHUNKS + 1, dtype=np.int64)
    for scan, want in ((inclusive_scan, np.cumsum(values[:m])),
                       (exclusive_scan, np.concatenate([[0], np.cumsum(values[:m])[:-1]])[:m])):
        d = cuda.to_device(values)
        scan(d, m, partial)
        got = d.copy_to_host()
        np.testing.assert_array_equal(got[:m], want)
        np.testing.assert_array_equal(got[m:], values[m:])
        if m:
            assert partial.copy_to_host()[chunking(m)[1]] == values[:m].sum()


# ----------------------------------------------------------------------------- PTX for a real GPU

_PTX_SCRIPT = """
import sys
from numba import cuda
from floodsph.cuda import {module} as mod
sigs = {calls}
try:
    for name, (kernel, types) in sigs.items():
        ptx, _ = cuda.compile_ptx(kernel.py_func, types, cc=(9, 0))
        assert ".entry" in ptx, name
        print(name, len(ptx))
except Exception as exc:
    text = f"{{type(exc).__name__}}: {{exc}}"
    if "NVVM" in text.upper() and ("not found" in text or "cannot be found" in text or "NvvmSupport" in text):
        print("NVVM missing:", text)
        sys.exit(3)
    raise
"""


def _compile_ptx(module: str, calls: str) -> None:
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_ENABLE_CUDASIM"}
    root = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
    env["PYTHONPATH"] = root + os.pathsep + env.get("PYTHONPATH", "")
    out = subprocess.run([sys.executable, "-c", _PTX_SCRIPT.format(module=module, calls=calls)], env=env,
                         capture_output=True, text=True, timeout=900, cwd=root)
    if out.returncode == 3:
        pytest.skip(out.stdout.strip())
    assert out.returncode == 0, out.stdout + out.stderr


@pytest.mark.long
def test_boundary_kernels_compile_to_ptx_in_2d_and_3d():
    _compile_ptx("boundaries", "{**{'2d ' + k: v for k, v in mod.ptx_signatures(2).items()}, "
                               "**{'3d ' + k: v for k, v in mod.ptx_signatures(3).items()}}")


def test_scan_kernels_compile_to_ptx():
    _compile_ptx("scan", "mod.ptx_signatures()")
