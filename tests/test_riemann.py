"""physics.scheme = "riemann" (Zhang, Hu & Adams 2017): the pair solver, both pair loops against a direct O(N²)
evaluation of the paper's equations, momentum conservation, the device path."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floodsph.particles import KIND_FLUID, KIND_WALL
from floodsph.physics.constants import PhysicsConstants, smoothing_length
from floodsph.physics.kernels import kernel_normalisation
from floodsph.physics.pair_terms import RIEMANN_LIMITER, riemann_star

from particle_blocks import evaluate_rates, random_block, random_block_3d


def _constants(dim: int, dx: float, gravity=None) -> PhysicsConstants:
    g = gravity if gravity is not None else ((0.0, -9.81) if dim == 2 else (0.0, 0.0, -9.81))
    return PhysicsConstants(dim=dim, dx=dx, h=smoothing_length(dx, dim, 1.0), rho0=1000.0, gamma=7.0, c0=15.0,
                            alpha=0.1, gravity=g, density_diffusion="fourtakas", delta=0.1, scheme="riemann")


def test_riemann_star_dissipates_only_where_the_pair_approaches_and_is_symmetric_in_the_pair():
    rho_a, rho_b, p_a, p_b, c = 1001.0, 1003.0, 300.0, 900.0, 15.0
    # separating (U_a < U_b): β = 0, P* is the mean pressure, U* the mean velocity plus the pressure term
    u_star, p_star = riemann_star(rho_a, rho_b, -0.2, 0.3, p_a, p_b, c, c)
    assert p_star == pytest.approx(0.5 * (p_a + p_b), rel=1e-15)
    assert u_star == pytest.approx(0.05 + 0.5 * (p_a - p_b) / (1002.0 * c), rel=1e-14)
    # approaching slowly: β = η ΔU; fast: capped at c̄
    du = 0.5
    p_slow = riemann_star(rho_a, rho_b, du, 0.0, p_a, p_b, c, c)[1]
    assert p_slow == pytest.approx(0.5 * (p_a + p_b) + 0.5 * 1002.0 * RIEMANN_LIMITER * du * du, rel=1e-14)
    p_fast = riemann_star(rho_a, rho_b, 10.0, 0.0, p_a, p_b, c, c)[1]
    assert p_fast == pytest.approx(0.5 * (p_a + p_b) + 0.5 * 1002.0 * c * 10.0, rel=1e-14)
    # seen from b (e reversed): the same P*, the opposite U*
    ua, ub = 0.7, -0.1
    us_ab, ps_ab = riemann_star(rho_a, rho_b, ua, ub, p_a, p_b, 14.0, 16.0)
    us_ba, ps_ba = riemann_star(rho_b, rho_a, -ub, -ua, p_b, p_a, 16.0, 14.0)
    assert ps_ba == pytest.approx(ps_ab, rel=1e-15) and us_ba == pytest.approx(-us_ab, rel=1e-15)


def _brute_riemann_rates(ps, c):
    """The paper's equations summed directly: dρ_a/dt = 2 ρ_a Σ_b V_b (v_a − v*)·∇_a W_ab, dv_a/dt =
    −2 Σ_b m_b P*/(ρ_a ρ_b) ∇_a W_ab + g, v* = U* e + (v̄ − Ū e), e = (x_b − x_a)/r; no Π, no δ-SPH; wall
    pairs as in eqs. 6–7 (walls take dρ/dt from non-walls only, buffers nothing)."""
    n, dim = ps.n, ps.dim
    x, v, rho, m, kind = ps.pos[:n], ps.vel[:n], ps.rho[:n], ps.mass[:n], ps.kind[:n]
    h = c.h
    alpha_d = kernel_normalisation(dim, h)
    P = c.B * ((rho / c.rho0) ** c.gamma - 1.0)
    cs = c.c0 * (rho / c.rho0) ** ((c.gamma - 1) / 2)
    acc = np.zeros((n, dim))
    drho = np.zeros(n)
    for a in range(n):
        if kind[a] not in (KIND_FLUID, KIND_WALL):
            continue
        for b in range(n):
            if b == a or (kind[a] == KIND_WALL and kind[b] == KIND_WALL):
                continue
            r_ab = x[a] - x[b]
            r = math.sqrt(r_ab @ r_ab)
            q = r / h
            if q >= 2.0:
                continue
            grad = -5 * alpha_d / h**2 * (1 - q / 2) ** 3 * r_ab
            e = -r_ab / r
            ul, ur = v[a] @ e, v[b] @ e
            rho_m, c_m = 0.5 * (rho[a] + rho[b]), 0.5 * (cs[a] + cs[b])
            u_star = 0.5 * (ul + ur) + 0.5 * (P[a] - P[b]) / (rho_m * c_m)
            beta = min(3.0 * max(ul - ur, 0.0), c_m)
            p_star = 0.5 * (P[a] + P[b]) + 0.5 * rho_m * beta * (ul - ur)
            v_mean = 0.5 * (v[a] + v[b])
            v_star = u_star * e + (v_mean - (v_mean @ e) * e)
            drho[a] += 2 * rho[a] * m[b] / rho[b] * (v[a] - v_star) @ grad
            if kind[a] == KIND_FLUID:
                acc[a] -= 2 * m[b] * p_star / (rho[a] * rho[b]) * grad
        if kind[a] == KIND_FLUID:
            acc[a] += c.gravity
    return acc, drho


@pytest.mark.parametrize("pair_loop", ["symmetric", "gather"])
@pytest.mark.parametrize("dim", [2, 3])
def test_riemann_pair_loops_match_the_direct_evaluation_of_the_paper_equations(pair_loop, dim):
    dx = 0.01
    ps = random_block(seed=4, dx=dx) if dim == 2 else random_block_3d(seed=4, dx=dx)
    c = _constants(dim, dx)
    w = evaluate_rates(ps, c, pair_loop)  # sorts ps in place; the reference uses the sorted order too
    acc_ref, drho_ref = _brute_riemann_rates(ps, c)
    n = ps.n
    assert np.abs(drho_ref).max() > 0 and (ps.kind[:n] == KIND_WALL).any()
    assert np.allclose(w.acc[:n], acc_ref, rtol=1e-9, atol=1e-9 * np.abs(acc_ref).max())
    assert np.allclose(w.drho[:n], drho_ref, rtol=1e-9, atol=1e-9 * np.abs(drho_ref).max())


def test_riemann_fluid_forces_conserve_momentum_without_gravity():
    dx = 0.01
    ps = random_block(seed=3, dx=dx)
    ps.kind[: ps.n] = KIND_FLUID
    w = evaluate_rates(ps, _constants(2, dx, gravity=(0.0, 0.0)))
    n = ps.n
    force = (ps.mass[:n, None] * w.acc[:n]).sum(axis=0)
    scale = (ps.mass[:n, None] * np.abs(w.acc[:n])).sum(axis=0)
    assert np.all(np.abs(force) < 1e-12 * scale)


def test_riemann_dam_break_runs_with_its_mass_and_a_bounded_density():
    """The dry dam break at a coarse dx, 300 steps (0.036 s) with the Riemann scheme (no Π, no δ-SPH): it stays
    stable, with the density within 2 % of ρ0."""
    from floodsph.case.build import build_case
    from floodsph.config.load import load_case_config
    from floodsph.simulation import Simulation

    cfg = load_case_config("dambreak-dry", dx=0.146 / 10, overrides=['physics.scheme="riemann"'])
    sim = Simulation(build_case(cfg))
    assert sim.rates.pair_constants.alpha == 0.0 and sim.rates.pair_constants.ddt_coef == 0.0
    for _ in range(300):
        sim.time += sim.step(1.0)
    p = sim.particles
    fluid = p.kind[: p.n] == KIND_FLUID
    assert sim.time > 0.03
    assert np.all(np.isfinite(p.pos[: p.n])) and np.abs(p.rho[: p.n][fluid] / 1000.0 - 1.0).max() < 0.02
