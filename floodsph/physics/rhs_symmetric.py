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
the pairs that have a term (not wall–wall); a particle with more than a record's width is walked from
the cells (:func:`_walk_particle`, the same sums).

Either way a particle's candidates are summed in batches (:func:`_pair_batch`): one loop computes the
terms of every pair of the batch, branch-free, and is vectorised; a second adds them to both members'
rows in list order. The kernel is compiled without LLVM's 'contract' and 'reassoc' fast-math flags
(:data:`PAIR_FASTMATH`), so that a pair's terms have the same bits in the vector body, its scalar
remainder and the non-inlined fallback.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..nnps.cell_list import neighbour_span, row_particles
from ..threads import claim
from .kernels import wendland_f
from .pair_terms import (
    PAIR_FASTMATH,
    artificial_viscosity,
    continuity_term,
    density_diffusion_psi_pair,
    density_diffusion_term,
    gets_acceleration,
    gets_density_rate,
    in_support,
    laminar_viscosity,
    momentum_coefficient,
    pair_diffuses,
    pair_interacts,
    sps_force,
    viscosity_factor,
    viscous_dt_term,
    viscous_mu,
)
from .rhs import pair_separation, pair_velocity
from .terms import DDT_NONE
from .viscosity import VISC_ARTIFICIAL, VISC_LAMINAR_SPS, pair_sps_stress

NEIGHBOURS_WALK = 0  #: walk the cell stencil
NEIGHBOURS_RECORD = 1  #: walk the cell stencil and record each particle's forward candidates within reach
NEIGHBOURS_REUSE = 2  #: walk the record of the last NEIGHBOURS_RECORD evaluation (the same sort)


class NeighbourList(NamedTuple):
    """The forward candidates of each sorted particle, recorded by one evaluation for the next, and the
    mode of the evaluation that takes it (a particle whose count exceeds the width is walked from the
    cells)."""

    near: np.ndarray  #: (capacity, width) int32: near[a, :count[a]] are the b > a recorded for particle a
    count: np.ndarray  #: (capacity,) int32: how many candidates a has within reach (> width: not all recorded)
    mode: int  #: NEIGHBOURS_WALK | NEIGHBOURS_RECORD | NEIGHBOURS_REUSE
    reach2: float  #: squared reach [m²]: candidates closer than √reach2 (≥ 2h) are visited and recorded


def neighbour_width(dim: int, reach_over_dx: float) -> int:
    """Width of a :class:`NeighbourList` record: 1.25 times the forward candidates of a particle in a
    uniform lattice of spacing Δl within the reach (half of π r² or 4/3 π r³ over Δl^dim), plus 4; a
    particle with more, in a compressed or disordered patch, is walked from the cells."""
    ball = math.pi * reach_over_dx ** 2 if dim == 2 else 4.0 / 3.0 * math.pi * reach_over_dx ** 3
    return int(math.ceil(1.25 * 0.5 * ball)) + 4


class PairScratch(NamedTuple):
    """Each worker's rows for the pair batches of one particle (:func:`_pair_batch`): row w of each array
    belongs to the w-th worker of the pair loop. Each row is padded by a cache line, so that two workers
    never write to one line (false sharing cost the two-thread walk a quarter of its speed, measured)."""

    cand: np.ndarray  #: (workers, width + pad) int32: the candidates b of the particle at hand, in visiting order
    terms: np.ndarray  #: (workers, 2 dim + 6, width) float64: their pair terms (:func:`_pair_batch`), a spare row


def pair_scratch(workers: int, dim: int, width: int) -> PairScratch:
    """A :class:`PairScratch` for ``workers`` threads, batches of ``width`` candidates (the record's width)."""
    line = 16  # int32 in a 64-byte cache line
    return PairScratch(np.zeros((workers, width + line), dtype=np.int32), np.zeros((workers, 2 * dim + 6, width)))


@njit(inline="always", cache=True)
def _pair_counts(ka, kb) -> bool:
    """Whether a pair of these kinds has any term (the candidates a walk gathers): a record keeps only those."""
    return (gets_density_rate(ka) | gets_density_rate(kb)) & pair_interacts(ka, kb)


@njit(inline="always", cache=True)
def _pair_values(ka, kb, dz, r2, vr, ma, mb, rho_a, rho_b, prr_a, prr_b, c_a, c_b, vol_a, vol_b, consts):
    """The terms of pair (a, b) that both members receive, branch-free (so that a loop over a particle's
    candidates is vectorised): (C_a, C_b, dρ_a, dρ_b, δ_a, δ_b, |μ_ab|) with dv_a/dt ∋ C_a r_ab and
    dv_b/dt ∋ C_b r_ab (``dz`` = z_a − z_b along the vertical, last, axis), continuity (eq. 6), momentum with artificial viscosity (eqs. 7–8), the δ-SPH
    sums and the viscous time-step term; all 0 outside the support. Composed from pair_terms.py."""
    inside = in_support(r2, consts.support2)
    fab = wendland_f(r2, consts.inv_h, consts.fac_grad) if inside else 0.0
    inv_r2e = 1.0 / (r2 + consts.eta2)
    mu = viscous_mu(consts.h, vr, inv_r2e)
    vdt = viscous_dt_term(mu) if inside else 0.0
    pi_ab = artificial_viscosity(mu, c_a, c_b, rho_a, rho_b, consts.alpha) * viscosity_factor(ka, kb, consts.wall_visc)
    common = momentum_coefficient(prr_a, prr_b, pi_ab, fab)  # the pair force is antisymmetric
    psi_ab, psi_ba = density_diffusion_psi_pair(consts.ddt_mode, rho_a, rho_b, dz, consts.rho0,
                                                consts.hydro_coef, consts.inv_gamma)
    diffuses = (consts.ddt_mode != DDT_NONE) & pair_diffuses(ka, kb)
    dd_a = density_diffusion_term(psi_ab, fab, r2, inv_r2e, vol_b) if diffuses else 0.0
    dd_b = density_diffusion_term(psi_ba, fab, r2, inv_r2e, vol_a) if diffuses else 0.0
    return (-mb * common, ma * common, continuity_term(mb, vr, fab), continuity_term(ma, vr, fab), dd_a, dd_b, vdt)


@njit(inline="always", cache=True)
def _physical_viscosity(a, b, pos, vel, rho, tau, consts, dim, kind):
    """(f0, f1, f2): a receives m_b f, b receives −m_a f, from the laminar term L_ab v_ab and, with
    "laminar_sps", the SPS stress term s·∇_a W_ab (pair_terms.py), times viscosity_factor; 0 outside
    the support."""
    d0, d1, d2, r2, vr = pair_separation(pos, vel, a, b, dim)
    fab = wendland_f(r2, consts.inv_h, consts.fac_grad) if in_support(r2, consts.support2) else 0.0
    inv_r2e = 1.0 / (r2 + consts.eta2)
    fv = viscosity_factor(kind[a], kind[b], consts.wall_visc)
    lam = fv * laminar_viscosity(consts.nu0, rho[a], rho[b], fab, r2, inv_r2e)
    u0, u1, u2 = pair_velocity(vel, a, b, dim)
    f0 = lam * u0
    f1 = lam * u1
    f2 = lam * u2
    if consts.visc_mode == VISC_LAMINAR_SPS:
        s00, s11, s22, s01, s02, s12 = pair_sps_stress(tau, a, b, dim)
        t0, t1, t2 = sps_force(s00, s11, s22, s01, s02, s12, d0, d1, d2, fab)
        f0 += fv * t0
        f1 += fv * t1
        f2 += fv * t2
    return f0, f1, f2  # one return (pair_terms.py: a tuple returned from two places costs the loop its noalias)


@njit(inline="always", cache=True)
def _pair_batch(a, w, lists, row, nb, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, terms, part, base):
    """The pairs (a, b) for the ``nb`` candidates b = ``lists[row, :nb]`` of particle ``a``: b's shares into
    rows ``base`` + b of ``part``, a's into row ``base`` + a.

    Two loops: the first writes every pair's terms (:func:`_pair_values`) to ``terms[w]``, the work rows
    of worker ``w``, and is vectorised (inlined into a prange body, whose arrays Numba marks noalias; no
    array view may be taken there, or Numba drops that promise); the second adds them up in the order of
    the list, so the sums do not depend on where a list is cut into batches nor on candidates outside the
    support (their terms are 0): a walk of the record and a walk of the cells give the same rates, bit
    for bit.
    """
    ka = kind[a]
    ma = mass[a]
    rho_a = rho[a]
    prr_a = prr[a]
    c_a = sound[a]
    vol_a = vol[a]
    for k in range(nb):
        b = lists[row, k]
        d0, d1, d2, r2, vr = pair_separation(pos, vel, a, b, dim)
        coef_a, coef_b, cont_a, cont_b, dd_a, dd_b, vdt = _pair_values(
            ka, kind[b], d2 if dim == 3 else d1, r2, vr, ma, mass[b], rho_a, rho[b], prr_a, prr[b], c_a, sound[b], vol_a, vol[b],
            consts)
        terms[w, 0, k] = coef_a * d0
        terms[w, 1, k] = coef_a * d1
        terms[w, dim, k] = coef_b * d0
        terms[w, dim + 1, k] = coef_b * d1
        if dim == 3:
            terms[w, 2, k] = coef_a * d2
            terms[w, 5, k] = coef_b * d2
        terms[w, 2 * dim, k] = cont_a
        terms[w, 2 * dim + 1, k] = cont_b
        terms[w, 2 * dim + 2, k] = dd_a
        terms[w, 2 * dim + 3, k] = dd_b
        terms[w, 2 * dim + 4, k] = vdt
    ra = base + a
    physical = consts.visc_mode != VISC_ARTIFICIAL
    for k in range(nb):  # in memory, in list order: part[ra] may be part[rb], so nothing is reassociated
        b = lists[row, k]
        rb = base + b
        vdt = terms[w, 2 * dim + 4, k]
        part[ra, 0] += terms[w, 0, k]
        part[ra, 1] += terms[w, 1, k]
        part[rb, 0] += terms[w, dim, k]
        part[rb, 1] += terms[w, dim + 1, k]
        if dim == 3:
            part[ra, 2] += terms[w, 2, k]
            part[rb, 2] += terms[w, 5, k]
        part[ra, dim] += terms[w, 2 * dim, k]
        part[rb, dim] += terms[w, 2 * dim + 1, k]
        part[ra, dim + 1] += terms[w, 2 * dim + 2, k]
        part[rb, dim + 1] += terms[w, 2 * dim + 3, k]
        part[ra, dim + 2] = max(part[ra, dim + 2], vdt)
        part[rb, dim + 2] = max(part[rb, dim + 2], vdt)
        if physical:
            f0, f1, f2 = _physical_viscosity(a, b, pos, vel, rho, tau, consts, dim, kind)
            mb = mass[b]
            part[ra, 0] += mb * f0
            part[ra, 1] += mb * f1
            part[rb, 0] -= ma * f0
            part[rb, 1] -= ma * f1
            if dim == 3:
                part[ra, 2] += mb * f2
                part[rb, 2] -= ma * f2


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
                             neighbours, scratch):
    """Same outputs as :func:`floodsph.physics.rhs.particle_rates`, each pair computed once.

    ``state`` a RateState, ``cells`` the CellArrays of the sort, ``consts`` PairConstants, ``gravity``
    the tuple g [m/s²], ``out`` a RateOutput; ``cell_of[a]`` is the cell particle a was binned in;
    ``window`` the chunk table of :func:`chunk_windows` and ``partial`` a work array of at least its
    total rows × (dim + 3), holding each chunk's [acc…, dρ/dt, δ-SPH sum, visc max]; ``counter`` an
    int64 array of 2 from which the threads claim the chunks of the two passes (floodsph.threads);
    ``workers`` how many threads take part (numba.get_num_threads(), passed in: read inside a cached
    kernel it would stop the cache); ``neighbours`` a :class:`NeighbourList` and its mode for this
    evaluation (walk the cells, walk them and record each particle's pairs, or walk the record);
    ``scratch`` a :class:`PairScratch` with a row per worker, as wide as the record.
    """
    pos, vel, rho, mass, kind, prr, sound, tau, vol = state
    cell_start, _, _, nx, n1, n2 = cells
    acc, drho, visc_max = out
    near, near_count, mode, reach2 = neighbours
    cand, terms = scratch
    _particle_rates_symmetric(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_of, cell_start, nx, n1, n2,
                              consts, gravity, acc, drho, visc_max, window, partial, counter, workers, near,
                              near_count, mode, reach2, cand, terms)


@njit(inline="always", cache=True)
def _walk_cells(a, w, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2, consts,
                dim, part, cand, terms, near, near_count, record, reach2):
    """The pairs (a, b > a) of particle ``a`` from the cell stencil, into rows ``base`` + a, ``base`` + b of
    ``part``: the rest of a's own row of cells (from a + 1), then the forward rows (i1 + 1, i2), and in
    3D every (j1, i2 + 1). The candidates within √``reach2`` (≥ 2h) that have a term are gathered in
    ``cand[w]``, in visiting order and without a branch, and summed in batches of its width
    (:func:`_pair_batch`). With ``record`` they are also written to ``near[a]`` (so a reuse sums the
    pairs in the order of this walk; ``near`` is as wide as a batch) and their count to
    ``near_count[a]``."""
    width = terms.shape[2]
    ka = kind[a]
    c = cell_of[a]
    i0 = c % nx
    i1 = (c // nx) % n1
    i2 = c // (nx * n1)
    lo0, hi0 = neighbour_span(i0, nx)
    lo1, hi1 = neighbour_span(i1, n1)
    hi2 = neighbour_span(i2, n2)[1]
    m = 0
    total = 0
    first = a + 1
    last = row_particles(cell_start, i1, i2, nx, n1, lo0, hi0)[1]
    for j2 in range(i2, hi2):
        for j1 in range(i1 if j2 == i2 else lo1, hi1):
            if j1 != i1 or j2 != i2:
                first, last = row_particles(cell_start, j1, j2, nx, n1, lo0, hi0)
            b0 = first
            while b0 < last:
                if m == width:  # a full batch (the record, if this walk has no more)
                    if record and total == 0:
                        for k in range(width):
                            near[a, k] = cand[w, k]
                    _pair_batch(a, w, cand, w, m, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, terms,
                                part, base)
                    total += m
                    m = 0
                b1 = min(last, b0 + width - m)  # room for every candidate of b0 … b1 − 1
                for b in range(b0, b1):
                    d0 = pos[a, 0] - pos[b, 0]
                    d1 = pos[a, 1] - pos[b, 1]
                    d2 = pos[a, 2] - pos[b, 2] if dim == 3 else 0.0
                    if d0 * d0 + d1 * d1 + d2 * d2 < reach2:
                        if _pair_counts(ka, kind[b]):
                            cand[w, m] = b
                            m += 1
                b0 = b1
    _pair_batch(a, w, cand, w, m, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, terms, part, base)
    total += m
    if record:
        if total == m:  # one batch: the record (a full first batch was written at its flush)
            for k in range(m):
                near[a, k] = cand[w, k]
        near_count[a] = total


@njit(inline="always", cache=True)
def _clear_window(t, window, part, dim):
    """Zero chunk ``t``'s window of ``part``; returns its row offset ``base`` (particle a's row is base + a)."""
    for r in range(window[t, 2], window[t + 1, 2]):
        for k in range(dim + 3):
            part[r, k] = 0.0
    return window[t, 2] - window[t, 0]


@njit(inline="always", cache=True)
def _chunk_pairs(t, w, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2, consts, dim,
                 window, part, cand, terms, near, near_count, record, reach2):
    """Visit every pair (a, b > a) of the particles a of chunk ``t`` from the cell stencil, into the
    chunk's window of ``part`` (:func:`_walk_cells`, recording with ``record``), on worker ``w``."""
    base = _clear_window(t, window, part, dim)
    for a in range(window[t, 0], window[t + 1, 0]):
        _walk_cells(a, w, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2,
                    consts, dim, part, cand, terms, near, near_count, record, reach2)


@njit(fastmath=PAIR_FASTMATH, error_model="numpy", cache=True)
def _walk_particle(a, w, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2,
                   consts, dim, part, cand, terms, near, near_count, reach2):
    """:func:`_walk_cells` of particle ``a`` without a record: the recorded walk's path for a particle whose
    record overflowed. Not inlined, so that the recorded walk's loop keeps one pair site (two cost it
    most of its gain, measured); compiled with the parallel kernels' NumPy error model (no exception
    from a division by zero in a NaN state, and the same sums)."""
    _walk_cells(a, w, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2, consts,
                dim, part, cand, terms, near, near_count, False, reach2)


@njit(inline="always", cache=True)
def _chunk_pairs_recorded(t, w, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2,
                          consts, dim, window, part, cand, terms, near, near_count, reach2):
    """:func:`_chunk_pairs` from the record of a recording walk on the same sort, ``near[a, :near_count[a]]``:
    the same pairs in the same order; a particle with more candidates than the record's width is walked
    from the cells."""
    base = _clear_window(t, window, part, dim)
    width = near.shape[1]
    for a in range(window[t, 0], window[t + 1, 0]):
        count = near_count[a]
        if count > width:
            _walk_particle(a, w, base, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1,
                           n2, consts, dim, part, cand, terms, near, near_count, reach2)
            continue
        _pair_batch(a, w, near, a, count, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, terms, part,
                    base)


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
# its array arguments (numba.parfors.parfor_lowering) — but only if its alias analysis finds no copied
# variable of a non-numeric type in the body: a boolean from ``and``/``or``, a tuple returned from two
# places, an array view. Then LLVM vectorises the first loop of _pair_batch (4 pairs at a time with
# AVX2); with one such copy it does not (pair_terms.py). The price of inlining is compile time: this
# kernel is most of a cold start's JIT.
@njit(parallel=True, fastmath=PAIR_FASTMATH, cache=True)
def _particle_rates_symmetric(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_of, cell_start, nx, n1, n2,
                              consts, gravity, acc, drho, visc_max, window, part, counter, workers, near, near_count,
                              mode, reach2, cand, terms):
    dim = len(gravity)
    n_chunks = window.shape[0] - 1
    workers = min(workers, n_chunks)
    counter[0] = 0
    counter[1] = 0
    # each worker claims chunks until none is left (floodsph.threads): pairs, then sums
    if mode == NEIGHBOURS_REUSE:
        for w in prange(workers):
            t = claim(counter, 0)
            while t < n_chunks:
                _chunk_pairs_recorded(t, w, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx,
                                      n1, n2, consts, dim, window, part, cand, terms, near, near_count, reach2)
                t = claim(counter, 0)
    else:
        record = mode == NEIGHBOURS_RECORD
        for w in prange(workers):
            t = claim(counter, 0)
            while t < n_chunks:
                _chunk_pairs(t, w, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_of, cell_start, nx, n1, n2,
                             consts, dim, window, part, cand, terms, near, near_count, record, reach2)
                t = claim(counter, 0)
    for _ in prange(workers):
        t = claim(counter, 1)
        while t < n_chunks:
            _chunk_sum(t, kind, consts.ddt_coef, gravity, dim, window, part, acc, drho, visc_max)
            t = claim(counter, 1)
