"""The fused pair loop against a direct O(N²) evaluation of the METHOD.md formulas; conservation."""

import math

import numba
import numpy as np
import pytest

from floodsph.particles import KIND_FLUID, KIND_WALL
from floodsph.physics.constants import PhysicsConstants, smoothing_length
from floodsph.physics.kernels import kernel_normalisation

from particle_blocks import evaluate_rates, random_block, random_block_3d


def _brute_rates(ps, c):
    """Direct evaluation of METHOD.md eqs. (continuity, momentum, Monaghan Π — times
    ``c.wall_viscosity`` for fluid–wall pairs — δ-SPH); buffer particles are neighbours but get no
    rates of their own."""
    n = ps.n
    x, v, rho, m, kind = ps.pos[:n], ps.vel[:n], ps.rho[:n], ps.mass[:n], ps.kind[:n]
    h = c.h
    alpha_d = kernel_normalisation(2, h)
    B = c.B
    P = B * ((rho / c.rho0) ** c.gamma - 1.0)
    cs = c.c0 * (rho / c.rho0) ** ((c.gamma - 1) / 2)
    acc = np.zeros((n, 2))
    drho = np.zeros(n)
    for a in range(n):
        if kind[a] not in (KIND_FLUID, KIND_WALL):
            continue  # buffer: imposed state
        ddt = 0.0
        for b in range(n):
            if b == a or (kind[a] == KIND_WALL and kind[b] == KIND_WALL):
                continue
            r = x[a] - x[b]
            r2 = r @ r
            q = math.sqrt(r2) / h
            if q >= 2.0:
                continue
            gradW = -5 * alpha_d / h**2 * (1 - q / 2) ** 3 * r
            vab = v[a] - v[b]
            drho[a] += m[b] * vab @ gradW
            if kind[a] != KIND_FLUID:
                continue
            vr = vab @ r
            pi = 0.0
            if vr < 0:
                mu = h * vr / (r2 + 0.01 * h * h)
                pi = -c.alpha * 0.5 * (cs[a] + cs[b]) * mu / (0.5 * (rho[a] + rho[b]))
                if kind[b] == KIND_WALL:  # physics.wall_viscosity scales the viscosity of fluid–wall pairs
                    pi *= c.wall_viscosity
            acc[a] -= m[b] * (P[a] / rho[a] ** 2 + P[b] / rho[b] ** 2 + pi) * gradW
            if kind[b] == KIND_FLUID and c.density_diffusion != "none":
                psi = rho[b] - rho[a]
                if c.density_diffusion == "fourtakas":
                    psi -= c.rho0 * ((1 + c.rho0 * c.g * (x[a, 1] - x[b, 1]) / B) ** (1 / c.gamma) - 1)
                ddt += psi * ((-r) @ gradW) / (r2 + 0.01 * h * h) * m[b] / rho[b]
        if kind[a] == KIND_FLUID:
            acc[a] += c.gravity
            drho[a] += c.delta * 2 * h * c.c0 * ddt
    return acc, drho


@pytest.mark.parametrize("pair_loop", ["symmetric", "gather"])
@pytest.mark.parametrize("mode, wall_viscosity", [("none", 1.0), ("molteni", 1.0), ("fourtakas", 1.0),
                                                   ("none", 0.0), ("fourtakas", 0.3)])
def test_pair_loop_matches_direct_evaluation(mode, wall_viscosity, pair_loop):
    dx = 0.01
    ps = random_block(dx=dx)
    c = PhysicsConstants(dim=2, dx=dx, h=smoothing_length(dx, 2, 1.0), rho0=1000.0, gamma=7.0, c0=15.0,
                         alpha=0.1, gravity=(0.0, -9.81), density_diffusion=mode, delta=0.1,
                         wall_viscosity=wall_viscosity)
    w = evaluate_rates(ps, c, pair_loop)  # sorts ps in place; the reference uses the sorted order too
    acc_ref, drho_ref = _brute_rates(ps, c)
    n = ps.n
    assert np.allclose(w.acc[:n], acc_ref, rtol=1e-9, atol=1e-9 * np.abs(acc_ref).max())
    assert np.allclose(w.drho[:n], drho_ref, rtol=1e-9, atol=1e-9 * np.abs(drho_ref).max())


def test_fluid_forces_conserve_momentum_without_gravity():
    dx = 0.01
    ps = random_block(seed=3, dx=dx)
    ps.kind[: ps.n] = KIND_FLUID  # all fluid: internal forces must cancel pairwise
    c = PhysicsConstants(dim=2, dx=dx, h=smoothing_length(dx, 2, 1.0), rho0=1000.0, gamma=7.0, c0=15.0,
                         alpha=0.1, gravity=(0.0, 0.0))
    w = evaluate_rates(ps, c)
    n = ps.n
    force = (ps.mass[:n, None] * w.acc[:n]).sum(axis=0)
    scale = (ps.mass[:n, None] * np.abs(w.acc[:n])).sum(axis=0)
    assert np.all(np.abs(force) < 1e-12 * scale)


def test_symmetric_and_gather_pair_loops_give_the_same_run():
    """The optimised (each pair once) and straightforward (gather) paths agree over 100 steps of a
    dam break to 1e-9 m in position and 1e-6 kg/m³ in density (round-off from summation order)."""
    from floodsph.case.build import build_case
    from floodsph.config.load import load_case_config
    from floodsph.simulation import Simulation

    results = []
    for pair_loop in ("symmetric", "gather"):
        case = build_case(load_case_config("dambreak-dry", dx=0.146 / 15, overrides=['physics.density_diffusion="fourtakas"']))
        sim = Simulation(case)
        sim.rates.pair_loop = pair_loop
        for _ in range(100):
            sim.time += sim.step(1.0)
        p = sim.particles
        order = np.argsort(p.ident[: p.n])
        results.append((p.pos[: p.n][order], p.rho[: p.n][order], sim.time))
    (pos_s, rho_s, t_s), (pos_g, rho_g, t_g) = results
    assert t_s == pytest.approx(t_g, rel=1e-9)
    assert np.abs(pos_s - pos_g).max() < 1e-9
    assert np.abs(rho_s - rho_g).max() < 1e-6


@pytest.mark.parametrize("chunks", [1, 2, 7, 64, 1000])
def test_symmetric_loop_gives_the_same_rates_for_any_chunking(chunks):
    """However the sorted particles are split into chunks (windows overlapping one, several or no
    neighbour chunk; more chunks than particles), the rates are the gather loop's to round-off."""
    dx = 0.01
    c = PhysicsConstants(dim=2, dx=dx, h=smoothing_length(dx, 2, 1.0), rho0=1000.0, gamma=7.0, c0=15.0,
                         alpha=0.1, gravity=(0.0, -9.81), density_diffusion="fourtakas", delta=0.1)
    ps = random_block(seed=5, dx=dx)
    ref = evaluate_rates(ps, c, "gather")
    ps = random_block(seed=5, dx=dx)
    got = evaluate_rates(ps, c, "symmetric", chunks=chunks)
    n = ps.n
    assert np.allclose(got.acc[:n], ref.acc[:n], rtol=1e-12, atol=1e-12 * np.abs(ref.acc[:n]).max())
    assert np.allclose(got.drho[:n], ref.drho[:n], rtol=1e-12, atol=1e-12 * np.abs(ref.drho[:n]).max())
    assert np.array_equal(got.visc_max[:n], ref.visc_max[:n])


@pytest.mark.skipif(numba.config.NUMBA_NUM_THREADS < 2, reason="needs Numba built for at least two threads")
@pytest.mark.parametrize("dim, chunks", [(2, 7), (2, 64), (3, 5)])
def test_two_threads_claiming_the_chunks_give_the_one_thread_rates_bit_for_bit(dim, chunks):
    """Chunks claimed by two threads at once (floodsph.threads.claim) are each summed once, into their own
    windows: the rates equal one thread's over the same chunking bit for bit. The suite's workers run on one
    thread (conftest.py), so this is where the pair loop runs on two."""
    dx = 0.01
    c = PhysicsConstants(dim=dim, dx=dx, h=smoothing_length(dx, dim, 1.0), rho0=1000.0, gamma=7.0, c0=15.0,
                         alpha=0.1, gravity=(0.0, -9.81) if dim == 2 else (0.0, 0.0, -9.81),
                         density_diffusion="fourtakas", delta=0.1)
    block = random_block if dim == 2 else random_block_3d
    before = numba.get_num_threads()
    try:
        rates = []
        for threads in (1, 2):
            numba.set_num_threads(threads)
            rates.append(evaluate_rates(block(seed=3, dx=dx), c, "symmetric", chunks=chunks))
    finally:
        numba.set_num_threads(before)
    one, two = rates
    assert np.array_equal(one.acc, two.acc)
    assert np.array_equal(one.drho, two.drho)
    assert np.array_equal(one.visc_max, two.visc_max)


@pytest.mark.parametrize("chunks", [1, 5, 40, 1000])
def test_symmetric_loop_in_3d_gives_the_gather_rates_for_any_chunking(chunks):
    """In 3D a chunk's window must reach a whole layer of cells further (c + nx·n1 + nx + 1)."""
    dx = 0.01
    c = PhysicsConstants(dim=3, dx=dx, h=smoothing_length(dx, 3, 1.0), rho0=1000.0, gamma=7.0, c0=15.0,
                         alpha=0.1, gravity=(0.0, 0.0, -9.81), density_diffusion="fourtakas", delta=0.1)
    ref = evaluate_rates(random_block_3d(seed=2, dx=dx), c, "gather")
    ps = random_block_3d(seed=2, dx=dx)
    got = evaluate_rates(ps, c, "symmetric", chunks=chunks)
    n = ps.n
    assert np.allclose(got.acc[:n], ref.acc[:n], rtol=1e-12, atol=1e-12 * np.abs(ref.acc[:n]).max())
    assert np.allclose(got.drho[:n], ref.drho[:n], rtol=1e-12, atol=1e-12 * np.abs(ref.drho[:n]).max())
