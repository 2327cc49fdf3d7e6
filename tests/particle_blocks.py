"""A small random particle block and its rates for the pair-loop tests (test_rates, test_viscosity)."""

from __future__ import annotations

import numpy as np

from floodsph.integrate.symplectic import StepWork
from floodsph.nnps.cell_list import CellGrid, CellList
from floodsph.particles import KIND_BUFFER, KIND_FLUID, KIND_WALL, ParticleSet
from floodsph.physics.forces import RateEvaluator


def random_block(seed=0, dx=0.01, n_side=14, sliding_walls=False) -> ParticleSet:
    """A jittered fluid lattice over a two-layer wall floor, with random velocities and densities;
    the bottom fluid row acts as an open-boundary buffer. The walls are at rest, or with
    ``sliding_walls`` move with random speeds along x (they stay in place: a moving no-slip wall)."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) * dx
    X, Z = np.meshgrid(g, g)
    fluid = np.c_[X.ravel(), Z.ravel()] + rng.uniform(-0.2, 0.2, (n_side * n_side, 2)) * dx
    W, Zw = np.meshgrid(g, -(np.arange(2) + 0.5) * dx)
    wall = np.c_[W.ravel(), Zw.ravel()]
    pos = np.vstack([fluid, wall])
    kind = np.r_[np.full(len(fluid), KIND_FLUID), np.full(len(wall), KIND_WALL)]
    kind[:n_side] = KIND_BUFFER
    if sliding_walls:
        vel = rng.normal(0, 0.3, pos.shape)
        vel[len(fluid):, 1] = 0.0
    else:
        vel = np.zeros_like(pos)
        vel[: len(fluid)] = rng.normal(0, 0.3, (len(fluid), 2))
    rho = 1000.0 + rng.uniform(-5, 5, len(pos))
    mass = np.full(len(pos), 1000.0 * dx * dx)
    return ParticleSet.from_arrays(pos, kind, mass, rho, vel=vel)


def random_block_3d(seed=0, dx=0.01, n_side=7) -> ParticleSet:
    """A jittered 3D fluid lattice with random velocities and densities over a two-layer wall floor."""
    rng = np.random.default_rng(seed)
    g = (np.arange(n_side) + 0.5) * dx
    fluid = np.stack(np.meshgrid(g, g, g, indexing="ij"), -1).reshape(-1, 3)
    fluid = fluid + rng.uniform(-0.2, 0.2, fluid.shape) * dx
    wall = np.stack(np.meshgrid(g, g, -(np.arange(2) + 0.5) * dx, indexing="ij"), -1).reshape(-1, 3)
    pos = np.vstack([fluid, wall])
    kind = np.r_[np.full(len(fluid), KIND_FLUID), np.full(len(wall), KIND_WALL)]
    vel = np.zeros_like(pos)
    vel[: len(fluid)] = rng.normal(0, 0.3, (len(fluid), 3))
    rho = 1000.0 + rng.uniform(-5, 5, len(pos))
    mass = np.full(len(pos), 1000.0 * dx**3)
    return ParticleSet.from_arrays(pos, kind, mass, rho, vel=vel)


def evaluate_rates(ps: ParticleSet, c, pair_loop: str = "symmetric", chunks: int | None = None) -> StepWork:
    """Sort ``ps`` in place by a cell list and fill a StepWork with its rates under constants ``c``
    (``chunks``: the symmetric loop's chunk count, default the evaluator's)."""
    grid = CellGrid.covering(ps.pos[: ps.n].min(0), ps.pos[: ps.n].max(0), 2 * c.h * 1.02)
    cl = CellList(grid, ps.capacity)
    cl.sort(ps, ParticleSet.empty(ps.dim, ps.capacity))
    w = StepWork(ps.capacity, ps.dim, sps=c.viscosity == "laminar_sps")
    RateEvaluator(c, pair_loop=pair_loop, chunks=chunks).evaluate(ps.pos, ps.vel, ps.rho, ps, cl, w)
    return w
