"""The second rate evaluation of a step walks the candidates the first recorded: the same rates and runs
bit for bit as walking the cells, and never when a pair could be missing (physics/rhs_symmetric.py)."""

from __future__ import annotations

import numpy as np
import pytest
from numba import njit

from floodsph.case.build import build_case
from floodsph.config.load import load_case_config
from floodsph.integrate.symplectic import StepWork
from floodsph.nnps.cell_list import CellGrid, CellList
from floodsph.particles import ParticleSet
from floodsph.physics.constants import PhysicsConstants, smoothing_length
from floodsph.physics.forces import RateEvaluator
from floodsph.physics.rhs_symmetric import RECORD_DTYPE, RECORD_END, end_record, read_pair, record_pair
from floodsph.simulation import Simulation

from particle_blocks import random_block, random_block_3d

#: the bench's 3D dam break (floodsph.bench), coarse
THREE_D = ["domain.min=[-0.2,-0.2,-0.2]", "domain.max=[0.8,0.35,0.6]", "fluid.0.min=[0.0,0.0,0.0]",
           "fluid.0.max=[0.146,0.146,0.292]", "fluid.0.velocity=[0.0,0.0,0.0]", "wall.0.min=[0.0,0.0,0.0]",
           "wall.0.max=[0.584,0.146,0.5]", "gauge=[]"]


def _constants(dim, dx=0.01):
    g = (0.0, -9.81) if dim == 2 else (0.0, 0.0, -9.81)
    return PhysicsConstants(dim=dim, dx=dx, h=smoothing_length(dx, dim, 1.0), rho0=1000.0, gamma=7.0, c0=15.0,
                            alpha=0.1, gravity=g, density_diffusion="fourtakas", delta=0.1)


def _sorted(ps, c):
    grid = CellGrid.covering(ps.pos[: ps.n].min(0) - 0.05, ps.pos[: ps.n].max(0) + 0.05, 2 * c.h * 1.02)
    cl = CellList(grid, ps.capacity)
    cl.sort(ps, ParticleSet.empty(ps.dim, ps.capacity))
    return cl


def _rates(evaluator, ps, cl, c, pos, neighbours):
    w = StepWork(ps.capacity, ps.dim)
    evaluator.evaluate(pos, ps.vel, ps.rho, ps, cl, w, neighbours=neighbours)
    return w


@pytest.mark.parametrize("block, dim", [(random_block, 2), (random_block_3d, 3)])
@pytest.mark.parametrize("chunks, width", [(1, None), (7, None), (7, 5)], ids=["1-chunk", "7-chunks", "overflowing"])
def test_a_reused_record_gives_the_rates_of_a_cell_walk_bit_for_bit(block, dim, chunks, width):
    """Recorded at the sorted positions, reused at positions moved by up to 0.5 % of h: every rate is the
    cell walk's at the moved positions exactly (same pairs, same order), wall, buffer and fluid alike;
    also with records too narrow for most particles, which are then walked from the cells."""
    c = _constants(dim)
    ps = block(seed=4)
    cl = _sorted(ps, c)
    n = ps.n
    rng = np.random.default_rng(1)
    moved = ps.pos.copy()
    moved[:n] += rng.uniform(-0.005, 0.005, (n, dim)) * c.h
    fast = RateEvaluator(c, chunks=chunks)
    if width is not None:
        fast.neighbour_record_width = lambda cell_list: width
    _rates(fast, ps, cl, c, ps.pos, "record")
    if width is not None:
        assert np.count_nonzero(fast._near_start[:n] < 0) > n // 4  # the fallback is exercised
    assert fast.can_reuse(cl, n, 0.005 * c.h * np.sqrt(dim))
    got = _rates(fast, ps, cl, c, moved, "reuse")
    ref = _rates(RateEvaluator(c, chunks=chunks), ps, cl, c, moved, "walk")
    assert fast.reused_evaluations == 1
    for name in ("acc", "drho", "visc_max"):
        assert np.array_equal(getattr(got, name)[:n], getattr(ref, name)[:n]), name


def test_the_record_is_not_reused_after_a_sort_or_a_long_move():
    c = _constants(2)
    ps = random_block(seed=2)
    cl = _sorted(ps, c)
    ev = RateEvaluator(c)
    with pytest.raises(RuntimeError, match="did not record"):
        _rates(ev, ps, cl, c, ps.pos, "reuse")
    assert not ev.can_reuse(cl, ps.n, 0.0)
    _rates(ev, ps, cl, c, ps.pos, "record")
    margin = cl.grid.cell_size - 2.0 * c.h  # how much closer two recorded particles may come
    assert ev.can_reuse(cl, ps.n, 0.49 * margin)
    assert not ev.can_reuse(cl, ps.n, 0.51 * margin)  # two particles may have closed in from beyond the reach
    assert not ev.can_reuse(cl, ps.n - 1, 0.0)  # another particle count
    cl.sort(ps, ParticleSet.empty(ps.dim, ps.capacity))
    assert not ev.can_reuse(cl, ps.n, 0.0)  # another sort, even of the same particles
    _rates(ev, ps, cl, c, ps.pos, "record")
    assert ev.can_reuse(cl, ps.n, 0.0)
    _rates(ev, ps, cl, c, ps.pos, "walk")
    assert not ev.can_reuse(cl, ps.n, 0.0)  # a walk drops the record
    off = RateEvaluator(c, reuse_neighbours=False)
    _rates(off, ps, cl, c, ps.pos, "record")  # records nothing: asked to, but switched off
    assert not off.can_reuse(cl, ps.n, 0.0)


@pytest.mark.parametrize("case, dx, overrides", [
    ("dambreak-inflow", 0.02, []),  # an inlet that adds particles, mDBC walls, Fourtakas δ-SPH
    ("dambreak-dry", 0.025, THREE_D),
], ids=["inflow-2d", "dambreak-3d"])
def test_a_run_reusing_the_neighbours_is_the_cell_walks_run_bit_for_bit(case, dx, overrides):
    """40 whole steps (sort, two evaluations, open boundaries) with and without the reuse give identical
    particles, and the reuse took every second evaluation. The record's pool holds 5 entries per particle
    here (about 4 pairs and the record's end; the default 17 int32 in 2D, 81 bytes in 3D), so that both
    paths run: some particles are summed from their records, the rest, whose records did not fit, are
    walked from the cells."""
    sims = []
    for reuse in (True, False):
        sim = Simulation(build_case(load_case_config(case, dx=dx, overrides=overrides)), reuse_neighbours=reuse)
        sim.rates.neighbour_record_width = lambda cell_list: 5
        sim.prepare()
        for _ in range(40):
            sim.time += sim.step(1.0)
        sims.append(sim)
    fast, ref = sims
    assert fast.rates.reused_evaluations == 40 and ref.rates.reused_evaluations == 0
    a, b = fast.particles, ref.particles
    assert a.n == b.n and a.next_id == b.next_id
    walked = np.count_nonzero(fast.rates._near_start[: a.n] < 0)
    assert 0 < walked < a.n  # both paths ran
    for name in ("ident", "kind", "zone", "pos", "vel", "rho"):
        assert np.array_equal(getattr(a, name)[: a.n], getattr(b, name)[: b.n]), name


@njit(cache=True)
def _write_pairs(near, pairs, first, hi):
    """The record of ``pairs`` (increasing, after particle ``first``) written as the walk writes it; its entries."""
    m = 0
    last_b = first
    for b in pairs:
        m = record_pair(near, m, hi, b, last_b)
        last_b = b
    return end_record(near, m, hi)


@njit(cache=True)
def _read_pairs(near, first, out):
    """The pairs of the record at entry 0, as the reuse reads it, into ``out``; (their count, entries read)."""
    k = 0
    at = 0
    b = first
    while True:
        b, at = read_pair(near, at, b)
        if b == RECORD_END:
            break
        out[k] = b
        k += 1
    return k, at


@pytest.mark.parametrize("dim", [2, 3])
def test_a_record_reads_back_the_pairs_written_whatever_their_gaps(dim):
    """The record format of each dimension (int32 indices in 2D, 1–5 byte steps in 3D) gives back the
    pairs written, for gaps of 1 to 2²⁸ indices, and one byte at each 7-bit boundary more in 3D; an
    entry at or past the limit is not written, but counted (so a record that did not fit is recognised)."""
    rng = np.random.default_rng(dim)
    gaps = np.array([1, 1, 126, 127, 128, 129, 16_383, 16_384, 2**21 - 1, 2**21, 5, 2**28], dtype=np.int64)
    gaps = np.concatenate([gaps, rng.integers(1, 300, 300), rng.integers(1, 2**24, 20)])
    first = 7
    pairs = first + np.cumsum(gaps)
    assert pairs[-1] < 2**31
    near = np.zeros(8 * pairs.size + 1, dtype=RECORD_DTYPE[dim])
    used = _write_pairs(near, pairs, first, near.size)
    out = np.zeros(pairs.size, dtype=np.int64)
    count, read = _read_pairs(near, first, out)
    assert count == pairs.size and read == used and np.array_equal(out, pairs)
    if dim == 3:  # bytes: one for a step up to 127, two up to 16 383, three up to 2^21 − 1
        steps = np.array([127, 128, 16_383, 16_384, 2**21 - 1, 2**21])
        one = np.zeros(8, dtype=np.uint8)
        assert [_write_pairs(one, np.array([first + g]), first, one.size) - 1 for g in steps] == [1, 2, 2, 3, 3, 4]
    else:
        assert used == pairs.size + 1
    short = np.zeros(3, dtype=RECORD_DTYPE[dim])
    assert _write_pairs(short, pairs[:40], first, 2) == _entries_of(pairs[:40], first, dim)
    assert short[2] == 0  # nothing written at or past the limit


def _entries_of(pairs, first, dim):
    """Entries of the record of ``pairs`` in ``dim`` dimensions, counted in Python: the walk's count."""
    if dim == 2:
        return pairs.size + 1
    steps = np.diff(np.concatenate([[first], pairs]))
    return int(sum((int(s).bit_length() + 6) // 7 for s in steps)) + 1
