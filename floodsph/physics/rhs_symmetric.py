"""Symmetric pair loop: every neighbour pair evaluated once (half stencil), same physics as rhs.py.

The sorted particles are split into chunks, more of them than threads, handed out to the threads
dynamically (one chunk at a time), so a thread that lost its core to another process holds up only
the chunk it is on. For each particle a of its chunk, a thread visits the pairs (a, b) with b later
in the cell order: the rest of a's row of cells (from a + 1 to the end of cell i0 + 1) and the
forward rows of the stencil. Both members' rates go to the chunk's private window of rows (no
write conflicts): the particles it owns and the forward neighbours they reach (:func:`chunk_windows`).
A second pass sums, for each particle, the windows that hold it. Pair decisions use the cell each
particle was binned in at the sort, so no pair is missed or counted twice. The pair physics is
composed from pair_terms.py, exactly as in the gather loop.

The two rate evaluations of a step share one sort, so they visit the same candidates. The first
walks the cell stencil and records, per particle, the forward candidates closer than the cell size
(2h·CELL_MARGIN) in visiting order (:class:`NeighbourList`); the second, at the half-step positions,
walks that record instead of the stencil whenever no pair can have come from beyond the cell size
into the support (the caller checks the predictor's displacements, :meth:`RateEvaluator.can_reuse
<floodsph.physics.forces.RateEvaluator.can_reuse>`). It then sums the same pairs in the same order,
so its rates are those of a cell walk, bit for bit, and faster (docs/performance.md). The record keeps
the pairs that have a term (not wall–wall); a particle whose record did not fit its chunk's share of
the record's pool is walked from the cells (:func:`_walk_particle`, the same sums).
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange, types
from numba.extending import overload

from ..nnps.cell_list import neighbour_span, row_particles
from ..threads import claim
from .kernels import wendland_f
from .pair_terms import (
    SCHEME_RIEMANN,
    artificial_viscosity,
    continuity_term,
    density_diffusion_psi_pair,
    density_diffusion_term,
    gets_acceleration,
    gets_density_rate,
    in_support,
    momentum_coefficient,
    pair_diffuses,
    pair_interacts,
    riemann_continuity_term,
    riemann_momentum_coefficient,
    riemann_pair,
    viscosity_factor,
    viscous_dt_term,
    viscous_mu,
)
from .rhs import pair_separation, pair_velocity
from .terms import DDT_NONE
from .viscosity import VISC_ARTIFICIAL, pair_viscous_force

NEIGHBOURS_WALK = 0  #: walk the cell stencil
NEIGHBOURS_RECORD = 1  #: walk the cell stencil and record each particle's forward candidates within reach
NEIGHBOURS_REUSE = 2  #: walk the record of the last NEIGHBOURS_RECORD evaluation (the same sort)


#: [dim]: the record's entries: int32 indices in 2D (the fastest), bytes in 3D (the smallest; a record
#: of int32 would be 300 of the 3D bench's 700 B/particle), docs/performance.md
RECORD_DTYPE = (None, None, np.int32, np.uint8)
RECORD_END = 0  #: the entry that ends a record: no pair is b = 0 (b > a ≥ 0) nor a step of 0
RECORD_SHARE = 1.2  #: pool entries per particle: this times the forward pairs of a uniform lattice, plus RECORD_SPARE
RECORD_SPARE = (0, 0, 1, 9)  #: [dim]: entries of a record beyond one per pair: its end, and in 3D the jumps' bytes


class NeighbourList(NamedTuple):
    """The forward candidates of each sorted particle, recorded by one evaluation for the next, and the
    mode of the evaluation that takes it. A particle's record is its pairs in visiting order, then
    RECORD_END: each pair an entry of :func:`record_pair`. The records lie one after the other in a
    pool, each chunk's in the chunk's share of it, ``per_particle`` entries for each of its particles:
    wall particles, with few pairs, leave room for fluid ones with many. A particle whose record did
    not fit is walked from the cells."""

    near: np.ndarray  #: (capacity · per_particle,) RECORD_DTYPE[dim]: the pool; a's record begins at start[a]
    start: np.ndarray  #: (capacity,) int32 (int64 for a pool of 2³¹ entries or more): −1 where a was not recorded
    per_particle: int  #: pool entries per particle; chunk t's share is [first, past-last particle) × this
    mode: int  #: NEIGHBOURS_WALK | NEIGHBOURS_RECORD | NEIGHBOURS_REUSE
    reach2: float  #: squared reach [m²]: candidates closer than √reach2 (≥ 2h) are visited and recorded


def empty_record(capacity: int, per_particle: int, dim: int) -> tuple[np.ndarray, np.ndarray]:
    """The (near, start) arrays of a :class:`NeighbourList` for ``capacity`` particles in ``dim`` dimensions."""
    size = capacity * per_particle
    return (np.zeros(size, dtype=RECORD_DTYPE[dim]),
            np.zeros(capacity, dtype=np.int32 if size < 2**31 else np.int64))


def neighbour_width(dim: int, reach_over_dx: float) -> int:
    """Pool entries per particle of a :class:`NeighbourList`: RECORD_SHARE times the forward pairs of a
    particle in a uniform lattice of spacing Δl within the reach (half of π r² or 4/3 π r³ over
    Δl^dim), plus RECORD_SPARE[dim]. A chunk whose particles have more, in a compressed patch, walks
    those that do not fit from the cells."""
    ball = math.pi * reach_over_dx ** 2 if dim == 2 else 4.0 / 3.0 * math.pi * reach_over_dx ** 3
    return RECORD_SPARE[dim] + int(math.ceil(RECORD_SHARE * 0.5 * ball))


def record_pair(near, m, hi, b, last_b):
    """Write pair ``b`` of a record whose last pair was ``last_b`` (the particle itself for the first)
    to the pool ``near`` at entry ``m``; entries at or past ``hi`` are not written. Returns the entry
    after it. int32 pools hold b; byte pools hold b − last_b, 7 bits a byte, low bits first, the high
    bit set where more follow (one byte within a row of cells, two or three for a jump to the next)."""
    raise NotImplementedError("compiled code only (numba overload)")


@njit(inline="always", cache=True)
def end_record(near, m, hi):
    """Write RECORD_END at entry ``m`` of the pool ``near`` (not at or past ``hi``); returns the entry after it."""
    if m < hi:
        near[m] = RECORD_END
    return m + 1


def read_pair(near, at, last_b):
    """(the pair written by :func:`record_pair` at entry ``at`` after pair ``last_b``, the entry after
    it); (RECORD_END, …) at the end of the record."""
    raise NotImplementedError("compiled code only (numba overload)")


@overload(record_pair, inline="always")
def _record_pair(near, m, hi, b, last_b):
    if near.dtype == types.uint8:
        def record_step(near, m, hi, b, last_b):
            step = b - last_b
            while step > 127:
                if m < hi:
                    near[m] = (step & 127) | 128
                m += 1
                step >>= 7
            if m < hi:
                near[m] = step
            return m + 1
        return record_step

    def record_index(near, m, hi, b, last_b):
        if m < hi:
            near[m] = b
        return m + 1
    return record_index


@overload(read_pair, inline="always")
def _read_pair(near, at, last_b):
    if near.dtype == types.uint8:
        def read_step(near, at, last_b):
            step = int(near[at])
            at += 1
            if step > 127:
                step &= 127
                shift = 7
                more = True
                while more:
                    group = int(near[at])
                    at += 1
                    step |= (group & 127) << shift
                    shift += 7
                    more = group > 127
            return (last_b + step if step != RECORD_END else RECORD_END), at
        return read_step

    def read_index(near, at, last_b):
        return int(near[at]), at + 1
    return read_index


@njit(inline="always", cache=True)
def _pair_counts(ka, kb) -> bool:
    """Whether a pair of these kinds has any term (the first test of :func:`_pair`): a record keeps only those."""
    return (gets_density_rate(ka) or gets_density_rate(kb)) and pair_interacts(ka, kb)


@njit(inline="always", cache=True)
def _pair(a, b, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, part, ra, rb):
    """Accumulate the interaction of pair (a, b) into rows ``ra`` (for a) and ``rb`` (for b) of
    ``part`` ([acc…, dρ/dt, δ-SPH sum, visc max]); the arrays are those of a RateState, ``consts``
    PairConstants."""
    ka = kind[a]
    kb = kind[b]
    if not _pair_counts(ka, kb):
        return
    d0, d1, d2, r2, vr = pair_separation(pos, vel, a, b, dim)
    if not in_support(r2, consts.support2):
        return
    fab = wendland_f(r2, consts.inv_h, consts.fac_grad)
    ma = mass[a]
    mb = mass[b]
    riemann = consts.scheme == SCHEME_RIEMANN
    p_star = 0.0
    if riemann:
        ua, ub, u_star, p_star, r = riemann_pair(pos, vel, rho, prr, sound, a, b, d0, d1, d2, r2, dim)
        part[ra, dim] += riemann_continuity_term(rho[a], vol[b], fab, r, ua, u_star)
        part[rb, dim] += riemann_continuity_term(rho[b], vol[a], fab, r, -ub, -u_star)
    else:
        part[ra, dim] += continuity_term(mb, vr, fab)
        part[rb, dim] += continuity_term(ma, vr, fab)
    a_acc = gets_acceleration(ka)
    b_acc = gets_acceleration(kb)
    if not (a_acc or b_acc):
        return
    rho_a = rho[a]
    rho_b = rho[b]
    inv_r2e = 1.0 / (r2 + consts.eta2)
    mu = viscous_mu(consts.h, vr, inv_r2e)
    vdt = viscous_dt_term(mu)
    if riemann:
        common = riemann_momentum_coefficient(p_star, rho_a, rho_b, fab)
    else:
        pi_ab = artificial_viscosity(mu, sound[a], sound[b], rho_a, rho_b, consts.alpha) * viscosity_factor(
            ka, kb, consts.wall_visc)
        common = momentum_coefficient(prr[a], prr[b], pi_ab, fab)  # the pair force is antisymmetric
    if a_acc:
        coef = -mb * common
        part[ra, 0] += coef * d0
        part[ra, 1] += coef * d1
        if dim == 3:
            part[ra, 2] += coef * d2
        part[ra, dim + 2] = max(part[ra, dim + 2], vdt)
    if b_acc:
        coef = ma * common
        part[rb, 0] += coef * d0
        part[rb, 1] += coef * d1
        if dim == 3:
            part[rb, 2] += coef * d2
        part[rb, dim + 2] = max(part[rb, dim + 2], vdt)
    if consts.visc_mode != VISC_ARTIFICIAL:
        # physical viscosity: a receives m_b (L_ab v_ab + s·∇_a W_ab), b the opposite with m_a
        u0, u1, u2 = pair_velocity(vel, a, b, dim)
        f0, f1, f2 = pair_viscous_force(tau, a, b, dim, consts, viscosity_factor(ka, kb, consts.wall_visc), rho_a,
                                        rho_b, fab, r2, inv_r2e, d0, d1, d2, u0, u1, u2)
        if a_acc:
            part[ra, 0] += mb * f0
            part[ra, 1] += mb * f1
            if dim == 3:
                part[ra, 2] += mb * f2
        if b_acc:
            part[rb, 0] -= ma * f0
            part[rb, 1] -= ma * f1
            if dim == 3:
                part[rb, 2] -= ma * f2
    if consts.ddt_mode != DDT_NONE and pair_diffuses(ka, kb):
        dz = d2 if dim == 3 else d1
        psi_ab, psi_ba = density_diffusion_psi_pair(consts.ddt_mode, rho_a, rho_b, dz, consts.rho0,
                                                    consts.hydro_coef, consts.inv_gamma)
        part[ra, dim + 1] += density_diffusion_term(psi_ab, fab, r2, inv_r2e, vol[b])
        part[rb, dim + 1] += density_diffusion_term(psi_ba, fab, r2, inv_r2e, vol[a])


@njit(cache=True)
def chunk_windows(n, n_chunks, cell_of, cell_start, nx, n1, n2, window):
    """Split the ``n`` sorted particles into ``n_chunks`` chunks and fill ``window`` (n_chunks + 1, 3):
    row t = (first particle of chunk t, past-last row its pairs can write, first buffer row of its
    window); row n_chunks = (n, n, total buffer rows). Returns the total buffer rows.

    A pair (a, b) found from a in cell c has b in a cell ≤ c + nx + 1 (2D) or c + nx·n1 + nx + 1 (3D),
    the last cell of the forward stencil; so chunk t's window ends at the end of that cell of its
    last particle. Both ends grow with t, which the reduction relies on.
    """
    n_cells = nx * n1 * n2
    reach = nx + 2 + (nx * n1 if n2 > 1 else 0)  # past-last cell of the forward stencil, minus c
    rows = 0
    hi = 0
    for t in range(n_chunks):
        a_lo = (t * n) // n_chunks
        a_hi = ((t + 1) * n) // n_chunks
        hi = max(hi, a_hi)  # a running maximum, also over empty chunks
        if a_hi > a_lo:
            hi = max(hi, min(n, cell_start[min(cell_of[a_hi - 1] + reach, n_cells)]))
        window[t, 0] = a_lo
        window[t, 1] = hi
        window[t, 2] = rows
        rows += hi - a_lo
    window[n_chunks, 0] = n
    window[n_chunks, 1] = n
    window[n_chunks, 2] = rows
    return rows


@njit(cache=True)
def particle_rates_symmetric(state, n, cell_of, cells, consts, gravity, out, window, partial, counter, workers,
                             neighbours):
    """Same outputs as :func:`floodsph.physics.rhs.particle_rates`, each pair computed once.

    ``state`` a RateState, ``cells`` the CellArrays of the sort, ``consts`` PairConstants, ``gravity``
    the tuple g [m/s²], ``out`` a RateOutput; ``cell_of[a]`` is the cell particle a was binned in;
    ``window`` the chunk table of :func:`chunk_windows` and ``partial`` a work array of at least its
    total rows × (dim + 3), holding each chunk's [acc…, dρ/dt, δ-SPH sum, visc max]; ``counter`` an
    int64 array of 2 from which the threads claim the chunks of the two passes (floodsph.threads);
    ``workers`` how many threads take part (numba.get_num_threads(), passed in: read inside a cached
    kernel it would stop the cache); ``neighbours`` a :class:`NeighbourList` and its mode for this
    evaluation (walk the cells, walk them and record each particle's pairs, or walk the record).
    """
    pos, vel, rho, mass, kind, prr, sound, tau, vol = state
    cell_start, _, _, nx, n1, n2 = cells
    acc, drho, visc_max = out
    near, near_start, per_particle, mode, reach2 = neighbours
    _particle_rates_symmetric(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_of, cell_start, nx, n1, n2,
                              consts, gravity, acc, drho, visc_max, window, partial, counter, workers, near,
                              near_start, per_particle, mode, reach2)


@njit(inline="always", cache=True)
def _walk_cells(a, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2, consts, dim,
                part, near, at, hi, record, reach2):
    """The pairs (a, b > a) of particle ``a`` from the cell stencil, into rows ``base`` + a, ``base`` + b of
    ``part``: the rest of a's own row of cells (from a + 1), then the forward rows (i1 + 1, i2), and in
    3D every (j1, i2 + 1); a candidate beyond √``reach2`` (≥ 2h) is outside the support, skipped. With
    ``record`` the candidates that have a term are also written to the pool ``near`` as they are
    visited (:func:`record_pair`), from entry ``at`` on and before ``hi``, so that a reuse sums the
    pairs in the order of this walk. Returns the record's entries, −1 if it did not fit."""
    ra = base + a
    c = cell_of[a]
    i0 = c % nx
    i1 = (c // nx) % n1
    i2 = c // (nx * n1)
    lo0, hi0 = neighbour_span(i0, nx)
    lo1, hi1 = neighbour_span(i1, n1)
    hi2 = neighbour_span(i2, n2)[1]
    m = at  # the next record entry
    last_b = a  # the last pair recorded
    first = a + 1
    last = row_particles(cell_start, i1, i2, nx, n1, lo0, hi0)[1]
    for j2 in range(i2, hi2):
        for j1 in range(i1 if j2 == i2 else lo1, hi1):
            if j1 != i1 or j2 != i2:
                first, last = row_particles(cell_start, j1, j2, nx, n1, lo0, hi0)
            for b in range(first, last):
                d0 = pos[a, 0] - pos[b, 0]
                d1 = pos[a, 1] - pos[b, 1]
                d2 = pos[a, 2] - pos[b, 2] if dim == 3 else 0.0
                if d0 * d0 + d1 * d1 + d2 * d2 < reach2:
                    if record and _pair_counts(kind[a], kind[b]):
                        m = record_pair(near, m, hi, b, last_b)
                        last_b = b
                    _pair(a, b, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, part, ra, base + b)
    if record:
        m = end_record(near, m, hi)
    return m - at if m <= hi else -1


@njit(inline="always", cache=True)
def _clear_window(t, window, part, dim):
    """Zero chunk ``t``'s window of ``part``; returns its row offset ``base`` (particle a's row is base + a)."""
    for r in range(window[t, 2], window[t + 1, 2]):
        for k in range(dim + 3):
            part[r, k] = 0.0
    return window[t, 2] - window[t, 0]


@njit(inline="always", cache=True)
def _chunk_pairs(t, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2, consts, dim,
                 window, part, near, near_start, per_particle, record, reach2):
    """Visit every pair (a, b > a) of the particles a of chunk ``t`` from the cell stencil, into the
    chunk's window of ``part`` (:func:`_walk_cells`); with ``record`` their records go one after the
    other into the chunk's share of the pool, and where each begins (−1: it did not fit) to ``near_start``."""
    base = _clear_window(t, window, part, dim)
    at = window[t, 0] * per_particle
    hi = window[t + 1, 0] * per_particle
    for a in range(window[t, 0], window[t + 1, 0]):
        used = _walk_cells(a, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2,
                           consts, dim, part, near, at, hi, record, reach2)
        if record:
            near_start[a] = at if used >= 0 else -1
            at += max(used, 0)


@njit(fastmath=True, error_model="numpy", cache=True)
def _walk_particle(a, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2, consts,
                   dim, part, near, reach2):
    """:func:`_walk_cells` of particle ``a`` without a record: the recorded walk's path for a particle whose
    record did not fit. Not inlined, so that the recorded walk's loop keeps one pair site (two cost it
    most of its gain, measured); compiled with the parallel kernels' NumPy error model (no exception
    from a division by zero in a NaN state, and the same sums)."""
    _walk_cells(a, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2, consts, dim,
                part, near, 0, 0, False, reach2)


@njit(inline="always", cache=True)
def _chunk_pairs_recorded(t, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2, consts,
                          dim, window, part, near, near_start, reach2):
    """:func:`_chunk_pairs` from the records of a recording walk on the same sort: the same pairs in the
    same order; a particle that was not recorded is walked from the cells."""
    base = _clear_window(t, window, part, dim)
    for a in range(window[t, 0], window[t + 1, 0]):
        at = near_start[a]
        if at < 0:
            _walk_particle(a, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2,
                           consts, dim, part, near, reach2)
            continue
        ra = base + a
        b = a
        while True:
            b, at = read_pair(near, at, b)
            if b == RECORD_END:
                break
            _pair(a, b, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, part, ra, base + b)


@njit(inline="always", cache=True)
def _chunk_sum(t, kind, ddt_coef, gravity, dim, window, part, acc, drho, visc_max):
    """Rates of the particles of chunk ``t``: the sum of the windows that hold each one — its own
    chunk's and those of earlier chunks reaching past it (window ends grow with the chunk)."""
    for a in range(window[t, 0], window[t + 1, 0]):
        ka = kind[a]
        d = 0.0
        ddt = 0.0
        vmax = 0.0
        s0 = 0.0
        s1 = 0.0
        s2 = 0.0
        u = t
        while u >= 0 and window[u, 1] > a:
            r = window[u, 2] - window[u, 0] + a
            s0 += part[r, 0]
            s1 += part[r, 1]
            if dim == 3:
                s2 += part[r, 2]
            d += part[r, dim]
            ddt += part[r, dim + 1]
            vmax = max(vmax, part[r, dim + 2])
            u -= 1
        if gets_acceleration(ka):
            acc[a, 0] = s0 + gravity[0]
            acc[a, 1] = s1 + gravity[1]
            if dim == 3:
                acc[a, 2] = s2 + gravity[2]
            drho[a] = d + ddt_coef * ddt
            visc_max[a] = vmax
        else:
            for k in range(dim):
                acc[a, k] = 0.0
            drho[a] = d if gets_density_rate(ka) else 0.0
            visc_max[a] = 0.0


# arrays one by one, not in tuples: see the note above rhs._particle_rates (Numba parfors and tuples).
# The two walks are two prange loops, each outlined into a function of its own: with both walks as
# branches of one loop body the recorded walk lost two thirds of its gain (measured on the bench state).
# The chunk bodies are inlined into the prange loops, not called: with them as plain @njit functions
# the step ran at half the speed (measured on the bench). Numba compiles a parfor's body with noalias on
# its array arguments (numba.parfors.parfor_lowering), a plain function without: the likely cause. The
# price is compile time: this kernel is most of a cold start's JIT.
@njit(parallel=True, fastmath=True, cache=True)
def _particle_rates_symmetric(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_of, cell_start, nx, n1, n2,
                              consts, gravity, acc, drho, visc_max, window, part, counter, workers, near, near_start,
                              per_particle, mode, reach2):
    dim = len(gravity)
    n_chunks = window.shape[0] - 1
    workers = min(workers, n_chunks)
    counter[0] = 0
    counter[1] = 0
    # each worker claims chunks until none is left (floodsph.threads): pairs, then sums
    if mode == NEIGHBOURS_REUSE:
        for _ in prange(workers):
            t = claim(counter, 0)
            while t < n_chunks:
                _chunk_pairs_recorded(t, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1,
                                      n2, consts, dim, window, part, near, near_start, reach2)
                t = claim(counter, 0)
    else:
        record = mode == NEIGHBOURS_RECORD
        for _ in prange(workers):
            t = claim(counter, 0)
            while t < n_chunks:
                _chunk_pairs(t, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2,
                             consts, dim, window, part, near, near_start, per_particle, record, reach2)
                t = claim(counter, 0)
    for _ in prange(workers):
        t = claim(counter, 1)
        while t < n_chunks:
            _chunk_sum(t, kind, consts.ddt_coef, gravity, dim, window, part, acc, drho, visc_max)
            t = claim(counter, 1)
