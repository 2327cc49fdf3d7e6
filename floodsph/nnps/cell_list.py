"""Cell-linked list: particles binned in cells of size ≥ 2h and reordered by a counting sort.

Cells are numbered row-major with x fastest, ``cell = (i2·n1 + i1)·nx + i0``; in 2D n2 = 1.
After sorting, the particles of cell c are ``cell_start[c]:cell_start[c+1]``, so the three
x-adjacent cells of a row form one contiguous range (used by the pair loop).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..particles import KIND_DEAD, PARTICLE_FIELDS


@dataclass(frozen=True)
class CellGrid:
    """Uniform grid covering the domain: ``origin`` [m], ``cell_size`` [m], ``shape`` (nx, n1, n2)."""

    origin: np.ndarray
    cell_size: float
    shape: tuple[int, int, int]

    @classmethod
    def covering(cls, lo: np.ndarray, hi: np.ndarray, support: float) -> "CellGrid":
        """Grid over [lo, hi] with cells at least ``support`` (= 2h) wide, one cell of margin."""
        lo = np.asarray(lo, dtype=float)
        hi = np.asarray(hi, dtype=float)
        origin = lo - support
        counts = [max(1, int(math.ceil((hi[k] - lo[k]) / support)) + 2) for k in range(lo.size)]
        counts += [1] * (3 - len(counts))
        return cls(origin=origin, cell_size=float(support), shape=(counts[0], counts[1], counts[2]))

    @property
    def n_cells(self) -> int:
        return self.shape[0] * self.shape[1] * self.shape[2]

    def as_tuple(self) -> tuple:
        """(origin, 1/cell_size, nx, n1, n2) for the Numba kernels."""
        return (self.origin, 1.0 / self.cell_size, self.shape[0], self.shape[1], self.shape[2])


class CellArrays(NamedTuple):
    """The sorted cell list as the Numba kernels take it (``CellList.as_tuple()``)."""

    cell_start: np.ndarray  #: (n_cells + 2,) int64, particles of cell c are cell_start[c]:cell_start[c + 1]
    origin: np.ndarray  #: grid origin [m]
    inv_cell: float  #: 1/cell size [1/m]
    nx: int  #: cells along x
    n1: int  #: cells along the second axis
    n2: int  #: cells along the third axis (1 in 2D)


@njit(inline="always", cache=True)
def neighbour_span(i: int, n: int):
    """(first, past-last) cell index of the stencil i − 1 … i + 1 along an axis of n cells, clamped
    to the grid. Every neighbour walk takes its cell ranges from here."""
    return max(i - 1, 0), min(i + 1, n - 1) + 1


@njit(inline="always", cache=True)
def stencil_2d(x0: float, x1: float, origin, inv_cell: float, nx: int, n1: int):
    """(lo0, hi0, lo1, hi1): the cell stencil (:func:`neighbour_span` per axis) around the 2D
    point (x0, x1) [m] — ghost nodes and particles of 2D loops."""
    lo0, hi0 = neighbour_span(cell_coord(x0, origin[0], inv_cell, nx), nx)
    lo1, hi1 = neighbour_span(cell_coord(x1, origin[1], inv_cell, n1), n1)
    return lo0, hi0, lo1, hi1


@njit(inline="always", cache=True)
def stencil_3d(x0: float, x1: float, x2: float, origin, inv_cell: float, nx: int, n1: int, n2: int):
    """(lo0, hi0, lo1, hi1, lo2, hi2): the cell stencil around the 3D point (x0, x1, x2) [m] — ghost nodes
    of 3D loops."""
    lo0, hi0, lo1, hi1 = stencil_2d(x0, x1, origin, inv_cell, nx, n1)
    lo2, hi2 = neighbour_span(cell_coord(x2, origin[2], inv_cell, n2), n2)
    return lo0, hi0, lo1, hi1, lo2, hi2


@njit(inline="always", cache=True)
def particle_stencil(pos, a: int, origin, inv_cell: float, nx: int, n1: int, n2: int):
    """(lo0, hi0, lo1, hi1, lo2, hi2): the cell stencil around particle ``a`` (2D or 3D, by the
    shape of ``pos``; lo2, hi2 = 0, 1 in 2D)."""
    lo0, hi0, lo1, hi1 = stencil_2d(pos[a, 0], pos[a, 1], origin, inv_cell, nx, n1)
    i2 = 0
    if pos.shape[1] == 3:
        i2 = cell_coord(pos[a, 2], origin[2], inv_cell, n2)
    lo2, hi2 = neighbour_span(i2, n2)
    return lo0, hi0, lo1, hi1, lo2, hi2


@njit(inline="always", cache=True)
def row_particles(cell_start, j1: int, j2: int, nx: int, n1: int, lo0: int, hi0: int):
    """(first, past-last) sorted particle index of cells lo0 … hi0 − 1 of the row (j1, j2): after the
    counting sort the x-adjacent cells of one row are one contiguous range of particles."""
    row = (j2 * n1 + j1) * nx
    return cell_start[row + lo0], cell_start[row + hi0]


@njit(inline="always", cache=True)
def _clamp(i: int, n: int) -> int:
    return 0 if i < 0 else (n - 1 if i >= n else i)


@njit(inline="always", cache=True)
def cell_coord(x: float, origin: float, inv_cell: float, n: int) -> int:
    """Cell index along one axis of coordinate x [m], clamped to [0, n − 1]."""
    return _clamp(int(math.floor((x - origin) * inv_cell)), n)


@njit(parallel=True, cache=True)
def assign_cells(pos, kind, n, origin, inv_cell, nx, n1, n2, cell):
    """Cell number of each live particle; dead slots get n_cells so they sort last."""
    for a in prange(n):
        cell[a] = particle_cell(pos, kind, a, origin, inv_cell, nx, n1, n2)


@njit(inline="always", cache=True)
def particle_cell(pos, kind, a, origin, inv_cell, nx, n1, n2):
    """Cell number of particle ``a``, n_cells for a dead slot (written once for the CPU loop and the
    CUDA kernel)."""
    if kind[a] == KIND_DEAD:
        return nx * n1 * n2
    i0 = _clamp(int(math.floor((pos[a, 0] - origin[0]) * inv_cell)), nx)
    i1 = _clamp(int(math.floor((pos[a, 1] - origin[1]) * inv_cell)), n1)
    i2 = 0
    if pos.shape[1] == 3:
        i2 = _clamp(int(math.floor((pos[a, 2] - origin[2]) * inv_cell)), n2)
    return (i2 * n1 + i1) * nx + i0


@njit(cache=True)
def counting_sort(cell, n, n_cells, cell_start, order):
    """Stable counting sort of ``cell[:n]``: fills ``cell_start`` (n_cells + 2) and ``order``.

    Returns the number of live particles (those not in the dead bin n_cells).
    """
    cell_start[:] = 0
    for a in range(n):
        cell_start[cell[a] + 1] += 1
    for c in range(n_cells + 1):
        cell_start[c + 1] += cell_start[c]
    # cell_start[c] is now the first slot of cell c; use a running cursor per cell
    cursor = cell_start[:-1].copy()
    for a in range(n):
        c = cell[a]
        order[cursor[c]] = a
        cursor[c] += 1
    return cell_start[n_cells]


#: the particle fields :func:`gather_particles` reorders, in its argument order; it must be the whole
#: field table (floodsph.particles.PARTICLE_FIELDS), which the check below enforces at import
GATHERED_FIELDS = ("pos", "vel", "rho", "press", "mass", "kind", "ident", "zone", "tracer")
if tuple(f.name for f in PARTICLE_FIELDS) != GATHERED_FIELDS:  # pragma: no cover - a developer's error
    raise ImportError("nnps.cell_list.gather_particles does not reorder the particle field table "
                      f"{tuple(f.name for f in PARTICLE_FIELDS)}: update GATHERED_FIELDS and the kernel")


@njit(parallel=True, cache=True)
def gather_particles(order, n, cell, cell_of, pos, vel, rho, press, mass, kind, ident, zone, tracer,
                     pos_s, vel_s, rho_s, press_s, mass_s, kind_s, ident_s, zone_s, tracer_s):
    """Slot i of the sorted order takes particle ``order[i]``: every field of the table
    (GATHERED_FIELDS) into its ``_s`` twin, and its cell into ``cell_of`` — one parallel pass."""
    for i in prange(n):
        gather_particle(i, order, cell, cell_of, pos, vel, rho, press, mass, kind, ident, zone, tracer,
                        pos_s, vel_s, rho_s, press_s, mass_s, kind_s, ident_s, zone_s, tracer_s)


@njit(inline="always", cache=True)
def gather_particle(i, order, cell, cell_of, pos, vel, rho, press, mass, kind, ident, zone, tracer,
                    pos_s, vel_s, rho_s, press_s, mass_s, kind_s, ident_s, zone_s, tracer_s):
    """Slot ``i`` of :func:`gather_particles` (written once for the CPU loop and the CUDA kernel)."""
    a = order[i]
    cell_of[i] = cell[a]
    for k in range(pos.shape[1]):
        pos_s[i, k] = pos[a, k]
        vel_s[i, k] = vel[a, k]
    rho_s[i] = rho[a]
    press_s[i] = press[a]
    mass_s[i] = mass[a]
    kind_s[i] = kind[a]
    ident_s[i] = ident[a]
    zone_s[i] = zone[a]
    tracer_s[i] = tracer[a]


class CellList:
    """Owns the per-step neighbour structure and the work arrays of the sort (no allocation per step)."""

    def __init__(self, grid: CellGrid, capacity: int):
        self.grid = grid
        self.cell_start = np.zeros(grid.n_cells + 2, dtype=np.int64)
        #: the dtype of the per-particle cell numbers and order: int32 while the cells and the capacity allow
        self.index_dtype = np.int32 if max(grid.n_cells + 1, capacity) < 2**31 else np.int64
        self._cell = np.zeros(capacity, dtype=self.index_dtype)
        self._order = np.zeros(capacity, dtype=self.index_dtype)
        self.cell_of = np.zeros(capacity, dtype=self.index_dtype)  #: cell of each particle, in sorted order
        self.sorts = 0  #: how many times :meth:`sort` ran: what was derived from one sort is valid while it holds

    def as_tuple(self) -> CellArrays:
        """The cell list for the Numba kernels: ``CellArrays(cell_start, *grid.as_tuple())``."""
        return CellArrays(self.cell_start, *self.grid.as_tuple())

    def work_arrays(self) -> list[np.ndarray]:
        """The particle-sized arrays this object holds (for memory accounting)."""
        return [self._cell, self._order, self.cell_of]

    def resize(self, capacity: int) -> None:
        """Grow the work arrays (called outside the hot loop when the particle capacity grows)."""
        if capacity > self._cell.size:
            if capacity >= 2**31:
                self.index_dtype = np.int64
            self._cell = np.zeros(capacity, dtype=self.index_dtype)
            self._order = np.zeros(capacity, dtype=self.index_dtype)
            self.cell_of = np.zeros(capacity, dtype=self.index_dtype)

    def sort(self, particles, scratch) -> None:
        """Bin and reorder ``particles`` by cell, dropping dead slots; ``scratch`` is a same-capacity
        ParticleSet whose arrays are swapped in (so no array is allocated)."""
        n = particles.n
        origin, inv_cell, nx, n1, n2 = self.grid.as_tuple()
        assign_cells(particles.pos, particles.kind, n, origin, inv_cell, nx, n1, n2, self._cell)
        n_live = counting_sort(self._cell, n, self.grid.n_cells, self.cell_start, self._order)
        gather_particles(self._order, n_live, self._cell, self.cell_of,
                         *(getattr(particles, name) for name in GATHERED_FIELDS),
                         *(getattr(scratch, name) for name in GATHERED_FIELDS))
        for f in PARTICLE_FIELDS:
            a, b = getattr(particles, f.name), getattr(scratch, f.name)
            setattr(particles, f.name, b)
            setattr(scratch, f.name, a)
        # slots past the live count are dead
        particles.kind[n_live:n] = KIND_DEAD
        particles.n = int(n_live)
        self.sorts += 1
