"""CUDA kernels of the time step: one thread per particle, each calling the per-particle function that
the CPU loop calls (the physics stays in physics/, nnps/, integrate/ and diagnostics.py).

What only the device needs is here: the counting sort's atomics and its per-cell stable order, and
the block reductions of the time-step limits and the health check.
"""

from __future__ import annotations

from numba import float64, int64, njit

from ..diagnostics import PROBLEM_NONE, REMOVED_NONE, REMOVED_OUTSIDE, classify_particle
from ..integrate.symplectic import correct_particle, predict_particle
from ..nnps.cell_list import gather_particle, particle_cell
from ..physics.rhs import gather_particle_rates, particle_state_of, step_limit_terms
from ..physics.viscosity import _sps_particle
from .runtime import SIMULATOR, THREADS, arr, cuda_module

cuda = cuda_module()

#: the SPS pre-pass of one particle, the CPU's own function compiled inline (the CPU calls it out of line:
#: its neighbour walk inside a reduction loop trips parfors; a CUDA kernel may only call inline functions
#: without a device present to compile for)
_sps_particle_inline = njit(inline="always", cache=True)(_sps_particle.py_func)


# --- small utilities -----------------------------------------------------------------------------

@cuda.jit
def fill(values, m, value):
    """values[:m] = value (any dtype: compiled per argument type)."""
    i = cuda.grid(1)
    if i < m:
        values[i] = value


# --- the cell list (nnps/cell_list.py on the device) -----------------------------------------------

@cuda.jit
def bin_particles(pos, kind, n, origin, inv_cell, nx, n1, n2, cell, rank, counts):
    """cell[a] (:func:`~floodsph.nnps.cell_list.particle_cell`) and its arrival rank among the particles of
    that cell; ``counts[c + 1]`` counts cell c (an inclusive scan of ``counts`` is then ``cell_start``)."""
    a = cuda.grid(1)
    if a < n:
        c = particle_cell(arr(pos), arr(kind), a, arr(origin), inv_cell, nx, n1, n2)
        cell[a] = c
        rank[a] = cuda.atomic.add(counts, c + 1, 1)


@cuda.jit
def scatter_order(cell, rank, n, cell_start, order):
    """order[cell_start[cell[a]] + rank[a]] = a: every particle in its cell's range (arrival order)."""
    a = cuda.grid(1)
    if a < n:
        order[cell_start[cell[a]] + rank[a]] = a


@cuda.jit
def stable_cells(cell_start, n_cells, order):
    """Sort each cell's range of ``order`` ascending (insertion sort, a few particles a cell): the order of
    the CPU's stable counting sort, whatever order the atomics arrived in."""
    c = cuda.grid(1)
    if c < n_cells:
        lo = cell_start[c]
        hi = cell_start[c + 1]
        for i in range(lo + 1, hi):
            v = order[i]
            j = i - 1
            while j >= lo and order[j] > v:
                order[j + 1] = order[j]
                j -= 1
            order[j + 1] = v


@cuda.jit
def gather_sorted(order, n, cell, cell_of, pos, vel, rho, press, mass, kind, ident, zone, tracer,
                  pos_s, vel_s, rho_s, press_s, mass_s, kind_s, ident_s, zone_s, tracer_s):
    """Slot i of the sorted order takes particle order[i] (:func:`~floodsph.nnps.cell_list.gather_particle`)."""
    i = cuda.grid(1)
    if i < n:
        gather_particle(i, arr(order), arr(cell), arr(cell_of), arr(pos), arr(vel), arr(rho), arr(press), arr(mass),
                        arr(kind), arr(ident), arr(zone), arr(tracer), arr(pos_s), arr(vel_s), arr(rho_s),
                        arr(press_s), arr(mass_s), arr(kind_s), arr(ident_s), arr(zone_s), arr(tracer_s))


@cuda.jit
def mark_dead_tail(kind, lo, hi, dead):
    """kind[lo:hi] = dead (the slots past the live count after a sort)."""
    i = cuda.grid(1) + lo
    if i < hi:
        kind[i] = dead


# --- rates (physics/rhs.py, physics/viscosity.py) ------------------------------------------------

@cuda.jit
def particle_state(rho, mass, n, rho0, b_tait, c0, gamma, press, sound, prr, vol):
    """EOS state and volume of every live particle (:func:`~floodsph.physics.rhs.particle_state_of`)."""
    a = cuda.grid(1)
    if a < n:
        particle_state_of(a, arr(rho), arr(mass), rho0, b_tait, c0, gamma, arr(press), arr(sound), arr(prr),
                          arr(vol))


@cuda.jit
def particle_rates(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_start, origin, inv_cell, nx, n1, n2,
                   consts, gravity, acc, drho, visc_max):
    """dρ/dt, dv/dt and the viscous term of every live particle, gather form (no atomics):
    :func:`~floodsph.physics.rhs.gather_particle_rates`, one thread per particle."""
    a = cuda.grid(1)
    if a < n:
        gather_particle_rates(a, arr(pos), arr(vel), arr(rho), arr(mass), arr(kind), arr(prr), arr(sound), arr(tau),
                              arr(vol), arr(cell_start), arr(origin), inv_cell, nx, n1, n2, consts, gravity, arr(acc),
                              arr(drho), arr(visc_max))


def _block_max(value, sh):
    """The maximum of ``value`` over the threads of the block, returned to every thread: a tree in the
    shared array ``sh`` (THREADS float64). Every thread of the block must call it."""
    t = cuda.threadIdx.x
    sh[t] = value
    cuda.syncthreads()
    s = THREADS // 2
    while s > 0:
        if t < s:
            sh[t] = max(sh[t], sh[t + s])
        cuda.syncthreads()
        s //= 2
    return sh[0]


#: :func:`_block_max` for the kernels: inlined into them on a GPU (a device function compiled on its own would
#: need a device present to compile for), the Python function itself on the simulator (whose kernels are
#: Python; a CPU Numba function cannot call the simulator's syncthreads)
block_max = _block_max if SIMULATOR else njit(inline="always")(_block_max)


@cuda.jit
def sps_stress(pos, vel, rho, mass, kind, n, cell_start, origin, inv_cell, nx, n1, n2, inv_h, fac_grad, support2,
               wall_visc, smag2, blin, dim, tau, nu_t_max):
    """τ/ρ² of every fluid particle (:func:`~floodsph.physics.viscosity._sps_particle`) and max ν_t into
    ``nu_t_max[0]`` (:func:`_block_max`, then one atomic per block)."""
    a = cuda.grid(1)
    nu_t = 0.0
    if a < n:
        nu_t = _sps_particle_inline(a, arr(pos), arr(vel), arr(rho), arr(mass), arr(kind), arr(cell_start), arr(origin),
                                    inv_cell, nx, n1, n2, inv_h, fac_grad, support2, wall_visc, smag2, blin, dim,
                                    arr(tau))
    nu_t = block_max(nu_t, cuda.shared.array(THREADS, float64))
    if cuda.threadIdx.x == 0:
        cuda.atomic.max(nu_t_max, 0, nu_t)


@cuda.jit
def step_limits(acc, visc_max, kind, n, out):
    """out[0] = max |a|², out[1] = max viscous term over fluid particles (out zeroed by the caller):
    :func:`~floodsph.physics.rhs.step_limit_terms`, :func:`_block_max`, then one atomic per block and value."""
    a = cuda.grid(1)
    a2 = 0.0
    v = 0.0
    if a < n:
        a2, v = step_limit_terms(a, arr(acc), arr(visc_max), arr(kind))
    a2 = block_max(a2, cuda.shared.array(THREADS, float64))
    v = block_max(v, cuda.shared.array(THREADS, float64))
    if cuda.threadIdx.x == 0:
        cuda.atomic.max(out, 0, a2)
        cuda.atomic.max(out, 1, v)


# --- the symplectic step (integrate/symplectic.py) -----------------------------------------------

@cuda.jit
def predictor(pos, vel, rho, acc, drho, kind, n, dt, rho0, pos_h, vel_h, rho_h, wall_continuity):
    """Half step, eq. (13): :func:`~floodsph.integrate.symplectic.predict_particle`."""
    a = cuda.grid(1)
    if a < n:
        predict_particle(a, arr(pos), arr(vel), arr(rho), arr(acc), arr(drho), arr(kind), dt, rho0, arr(pos_h),
                         arr(vel_h), arr(rho_h), wall_continuity)


@cuda.jit
def corrector(pos, vel, rho, acc_h, drho_h, rho_h, kind, n, dt, rho0, wall_continuity):
    """Full step, eqs. (14)–(15): :func:`~floodsph.integrate.symplectic.correct_particle`."""
    a = cuda.grid(1)
    if a < n:
        correct_particle(a, arr(pos), arr(vel), arr(rho), arr(acc_h), arr(drho_h), arr(rho_h), arr(kind), dt, rho0,
                         wall_continuity)


# --- the health check (diagnostics.py) -----------------------------------------------------------

@cuda.jit
def classify(pos, vel, rho, kind, mass, n, lo, hi, rho_lo, rho_hi, remove, problem, counts, removed_mass):
    """problem[a] (:func:`~floodsph.diagnostics.classify_particle`); counts[0] += failing, counts[1] += removed
    outside the box, counts[2] += removed out of the density bounds, removed_mass[0] += their mass
    (atomics only where a particle fails or is removed: rare)."""
    a = cuda.grid(1)
    if a < n:
        code, why = classify_particle(a, arr(pos), arr(vel), arr(rho), arr(kind), arr(lo), arr(hi), rho_lo, rho_hi,
                                      remove)
        problem[a] = code
        if code != PROBLEM_NONE:
            cuda.atomic.add(counts, 0, int64(1))
        if why != REMOVED_NONE:
            cuda.atomic.add(counts, 1 if why == REMOVED_OUTSIDE else 2, int64(1))
            cuda.atomic.add(removed_mass, 0, mass[a])
