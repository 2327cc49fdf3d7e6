"""RateEvaluator: binds the resolved constants to the compiled pair loop (variants chosen once)."""

from __future__ import annotations

import numba
import numpy as np

from ..profiling import NULL_TIMER
from .constants import PhysicsConstants
from .kernels import kernel_tuple
from .pair_terms import SCHEME_CODES, SCHEME_RIEMANN, PairConstants
from .rhs import RateOutput, RateState, particle_rates, particle_state, time_step_limits
from .rhs_symmetric import (
    NEIGHBOURS_RECORD,
    NEIGHBOURS_REUSE,
    NEIGHBOURS_WALK,
    NeighbourList,
    chunk_windows,
    empty_record,
    neighbour_width,
    particle_rates_symmetric,
)
from .terms import DENSITY_DIFFUSION_MODE
from .viscosity import VISC_ARTIFICIAL, VISC_LAMINAR_SPS, VISCOSITY_MODE, sps_stress

PAIR_LOOPS = ("symmetric", "gather")
#: the ``neighbours`` argument of :meth:`RateEvaluator.evaluate` (rhs_symmetric.NEIGHBOURS_*)
NEIGHBOUR_MODES = {"walk": NEIGHBOURS_WALK, "record": NEIGHBOURS_RECORD, "reuse": NEIGHBOURS_REUSE}

#: chunks of the symmetric pair loop per thread, claimed by the threads one at a time: a thread that
#: lost its core to another process then holds up one chunk, not its static share of the step
#: (floodsph.threads, benchmarks/threads_under_load.py, docs/performance.md)
CHUNKS_PER_THREAD = 8
#: fewer chunks while their windows (own rows + forward neighbours) would exceed this many rows per
#: particle: chunks much smaller than a row of cells would mostly repeat their neighbours' halos
WINDOW_ROWS_MAX = 1.5
#: rows per particle slot the symmetric loop's buffer can take on more than one thread: the windows'
#: bound with the headroom of its allocation (floodsph.budget estimates memory from it)
BUFFER_ROWS_MAX = WINDOW_ROWS_MAX * 1.25


def pair_constants(c: PhysicsConstants) -> PairConstants:
    """The constant tuple of the pair loops for the resolved constants ``c``."""
    h, inv_h, _, fac_grad = kernel_tuple(c.dim, c.h)
    diffusion = c.density_diffusion != "none"
    mode = VISCOSITY_MODE[c.viscosity]
    sps = mode == VISC_LAMINAR_SPS
    scheme = SCHEME_CODES[c.scheme]
    if scheme == SCHEME_RIEMANN:  # the Riemann solver's dissipation replaces Π and δ-SPH (pair_terms.py)
        diffusion = False
    return PairConstants(
        h=h, inv_h=inv_h, fac_grad=fac_grad, support2=4.0 * h * h,
        # physical viscosity, or the Riemann scheme, replaces Π_ab
        alpha=float(c.alpha) if mode == VISC_ARTIFICIAL and scheme != SCHEME_RIEMANN else 0.0,
        eta2=c.eta2,
        ddt_mode=DENSITY_DIFFUSION_MODE[c.density_diffusion] if diffusion else DENSITY_DIFFUSION_MODE["none"],
        ddt_coef=c.delta * 2.0 * c.h * c.c0 if diffusion else 0.0,
        rho0=float(c.rho0), hydro_coef=c.rho0 * c.g / c.B, inv_gamma=1.0 / c.gamma,
        wall_visc=float(c.wall_viscosity),
        visc_mode=mode, nu0=float(c.nu) if mode != VISC_ARTIFICIAL else 0.0,
        sps_smag2=(c.sps_smagorinsky * c.dx) ** 2 if sps else 0.0,
        sps_blin=(2.0 / 3.0) * c.sps_blin * c.dx * c.dx if sps else 0.0,
        scheme=scheme,
    )


class RateEvaluator:
    """Evaluates dρ/dt and dv/dt for all live particles with one fused pass.

    ``pair_loop``: "symmetric" (default; each pair once, rhs_symmetric.py) or "gather" (each
    particle sums over all its neighbours, rhs.py — the straightforward reference path).
    ``chunks``: the symmetric loop's chunk count (default: 1 on one thread, else CHUNKS_PER_THREAD
    per thread, fewer while the windows exceed WINDOW_ROWS_MAX rows per particle); any count gives
    the same rates up to the order of the sums.
    ``reuse_neighbours``: whether :meth:`evaluate` records the symmetric loop's candidates when asked
    ("record") and walks that record when asked ("reuse"); False walks the cells every time (the
    straightforward path; the rates are the same bit for bit).
    """

    def __init__(self, constants: PhysicsConstants, pair_loop: str = "symmetric", chunks: int | None = None,
                 reuse_neighbours: bool = True):
        if pair_loop not in PAIR_LOOPS:
            raise ValueError(f"pair_loop must be one of {PAIR_LOOPS}, got {pair_loop!r}")
        self.pair_loop = pair_loop
        if chunks is not None and chunks < 1:
            raise ValueError(f"chunks must be at least 1, got {chunks}")
        self.chunks = chunks
        #: the thread count the chunks are planned for (None: the threads of each evaluation); a run whose
        #: thread count changes (floodsph.threads.ThreadTuner) plans for its largest, so that its sums do
        #: not depend on the count
        self.chunk_threads: int | None = None
        self._partial = np.zeros((0, 0))
        #: the symmetric loop's chunk table (rhs_symmetric.chunk_windows), filled by :meth:`fill_chunk_table`
        self.chunk_table = np.zeros((0, 3), dtype=np.int64)
        self._counter = np.zeros(2, dtype=np.int64)  # chunk claims of the two passes
        c = constants
        self.constants = c
        self.kern = kernel_tuple(c.dim, c.h)
        self.pair_constants = pair_constants(c)
        self.gravity = tuple(float(g) for g in c.gravity)
        self.timer = NULL_TIMER  #: a floodsph.profiling.PhaseTimer for ``run --profile``
        self.reuse_neighbours = bool(reuse_neighbours) and pair_loop == "symmetric"
        self._near_per_particle = 0  # the NeighbourList pool, its entries per particle and where each record begins
        self._near, self._near_start = empty_record(0, 0, c.dim)
        self._recorded = None  # (n, cell list, its sort count) of the evaluation that recorded, or None
        #: evaluations that walked a record instead of the cells (the bench, tests)
        self.reused_evaluations = 0

    def work_arrays(self) -> list[np.ndarray]:
        """The particle-sized work arrays this evaluator holds (the symmetric loop's chunk windows and
        the neighbour record)."""
        return [self._partial, self._near, self._near_start]

    def neighbour_record_width(self, cell_list) -> int:
        """Pool entries per particle of the neighbour record: :func:`~floodsph.physics.rhs_symmetric.neighbour_width`
        of the reach (the cell size, 2h with the cell list's margin) over Δl."""
        return neighbour_width(self.constants.dim, cell_list.grid.cell_size / self.constants.dx)

    def can_reuse(self, cell_list, n: int, max_displacement: float) -> bool:
        """Whether the record of the last "record" evaluation holds every pair that can be inside the
        support after each particle moved at most ``max_displacement`` [m] since (the predictor's half
        step): it was recorded on this sort for these ``n`` particles, out to the cell size, and two
        particles closed in by at most twice that distance."""
        if not self._record_holds(n, cell_list):
            return False
        return 2.0 * max_displacement < cell_list.grid.cell_size - 2.0 * self.constants.h

    def _record_holds(self, n: int, cell_list) -> bool:
        """Whether the record was written on this sort of ``cell_list`` for these ``n`` particles."""
        return self._recorded == (n, cell_list, cell_list.sorts)

    def evaluate(self, pos, vel, rho, particles, cell_list, work, neighbours: str = "walk") -> None:
        """Fill ``work.acc``, ``work.drho``, ``work.visc_max`` (and EOS arrays) at state (pos, vel, rho).

        ``neighbours`` (symmetric loop, with ``reuse_neighbours``): "record" also records each particle's
        candidates for the next evaluation on the same sort; "reuse" walks that record — only where
        :meth:`can_reuse` said so: the caller answers for the displacements; "walk" neither.
        """
        c = self.constants
        n = particles.n
        timer = self.timer
        with timer.phase("eos"):
            particle_state(rho, particles.mass, n, c.rho0, c.B, c.c0, c.gamma, work.press, work.sound, work.prr,
                           work.vol)
        state = RateState(pos, vel, rho, particles.mass, particles.kind, work.prr, work.sound, work.sps_tau, work.vol)
        out = RateOutput(work.acc, work.drho, work.visc_max)
        cells = cell_list.as_tuple()
        if self.pair_constants.visc_mode == VISC_LAMINAR_SPS:  # the pre-pass: τ/ρ² of every fluid particle
            if work.sps_tau.shape[0] < n:
                raise ValueError("physics.viscosity = 'laminar_sps' needs StepWork(..., sps=True)")
            with timer.phase("sps"):
                work.sps_nu_t_max = sps_stress(state, n, cells, self.pair_constants, c.dim, work.sps_tau)
        with timer.phase("pair_loop"):
            if self.pair_loop == "gather":
                particle_rates(state, n, cells, self.pair_constants, self.gravity, out)
                return
            threads = numba.get_num_threads()
            rows = self.fill_chunk_table(n, self.chunk_threads or threads, cell_list)
            if self._partial.shape[0] < rows or self._partial.shape[1] != c.dim + 3:
                # one row per particle slot, or the windows with headroom (n grows with inflow)
                size = particles.capacity if rows <= particles.capacity else rows + rows // 4
                self._partial = np.zeros((size, c.dim + 3))
            particle_rates_symmetric(state, n, cell_list.cell_of, cells, self.pair_constants, self.gravity, out,
                                     self.chunk_table, self._partial, self._counter, threads,
                                     self._neighbour_list(neighbours, particles, cell_list))

    def _neighbour_list(self, neighbours: str, particles, cell_list) -> NeighbourList:
        """The NeighbourList argument of this evaluation (the record grown to the capacity when recording)."""
        mode = NEIGHBOUR_MODES[neighbours]
        if not self.reuse_neighbours:
            mode = NEIGHBOURS_WALK
        reach = cell_list.grid.cell_size  # ≥ 2h: every pair a cell walk can find inside the support
        if mode == NEIGHBOURS_REUSE:
            if not self._record_holds(particles.n, cell_list):
                raise RuntimeError("a neighbour record is reused that this sort did not record")
            self.reused_evaluations += 1
        elif mode == NEIGHBOURS_RECORD:
            if self._near_start.size < particles.capacity:
                self._near_per_particle = self.neighbour_record_width(cell_list)
                self._near, self._near_start = empty_record(particles.capacity, self._near_per_particle,
                                                          self.constants.dim)
            self._recorded = (particles.n, cell_list, cell_list.sorts)
        else:
            self._recorded = None
        return NeighbourList(self._near, self._near_start, self._near_per_particle, mode, reach * reach)

    def fill_chunk_table(self, n, threads, cell_list) -> int:
        """Fill :attr:`chunk_table` for ``n`` sorted particles on ``threads`` threads; its total rows."""
        nx, n1, n2 = cell_list.grid.shape
        n_chunks = self.chunks or (1 if threads == 1 else threads * CHUNKS_PER_THREAD)
        while True:
            if self.chunk_table.shape[0] != n_chunks + 1:
                self.chunk_table = np.zeros((n_chunks + 1, 3), dtype=np.int64)
            rows = chunk_windows(n, n_chunks, cell_list.cell_of, cell_list.cell_start, nx, n1, n2, self.chunk_table)
            if self.chunks or n_chunks <= threads or rows <= WINDOW_ROWS_MAX * n:
                return rows
            n_chunks = max(threads, n_chunks // 2)

    def limits(self, work, particles) -> tuple[float, float]:
        """(max |a|, max viscous term) over fluid particles."""
        return time_step_limits(work.acc, work.visc_max, particles.kind, particles.n)
