"""Symmetric pair loop: every neighbour pair evaluated once (half stencil), same physics as rhs.py.

Each thread takes a contiguous chunk of the sorted particles and visits, for each particle a, the
pairs (a, b) with b later in the cell order: the rest of a's row of cells (from a + 1 to the end
of cell i0 + 1) and the forward rows of the stencil. Both members' rates are accumulated into the
thread's private buffer (no write conflicts); a second pass sums the buffers. Pair decisions use
the cell each particle was binned in at the sort, so no pair is missed or counted twice.
"""

from __future__ import annotations

from numba import njit, prange

from ..particles import KIND_FLUID, KIND_WALL
from .kernels import wendland_f
from .rhs import pair_separation, unpack_pair_constants
from .terms import DDT_MOLTENI, DDT_NONE, psi_fourtakas, psi_molteni


@njit(inline="always", cache=True)
def _pair(a, b, pos, vel, rho, mass, kind, prr, sound, dim, h, inv_h, fac_grad, support2, alpha_visc, eta2,
          ddt_mode, rho0, hydro_coef, inv_gamma, part):
    """Accumulate the interaction of pair (a, b) into both particles' rows of ``part``."""
    ka = kind[a]
    kb = kind[b]
    a_active = ka == KIND_FLUID or ka == KIND_WALL
    b_active = kb == KIND_FLUID or kb == KIND_WALL
    if not (a_active or b_active) or (ka == KIND_WALL and kb == KIND_WALL):
        return
    d0, d1, d2, r2, vr = pair_separation(pos, vel, a, b, dim)
    if r2 >= support2 or r2 < 1e-18:
        return
    fab = wendland_f(r2, inv_h, fac_grad)
    ma = mass[a]
    mb = mass[b]
    # continuity (eq. 6): v_ab·∇_a W_ab = v_ba·∇_b W_ba = F v_ab·r_ab
    part[a, dim] += mb * vr * fab
    part[b, dim] += ma * vr * fab
    a_fluid = ka == KIND_FLUID
    b_fluid = kb == KIND_FLUID
    if not (a_fluid or b_fluid):
        return
    rho_a = rho[a]
    rho_b = rho[b]
    inv_r2e = 1.0 / (r2 + eta2)
    mu_term = h * vr * inv_r2e
    vabs = abs(mu_term)
    visc = -alpha_visc * (sound[a] + sound[b]) * min(mu_term, 0.0) / (rho_a + rho_b)
    # momentum (eq. 7): the pair force is antisymmetric
    common = (prr[a] + prr[b] + visc) * fab
    if a_fluid:
        coef = -mb * common
        part[a, 0] += coef * d0
        part[a, 1] += coef * d1
        if dim == 3:
            part[a, 2] += coef * d2
        part[a, dim + 2] = max(part[a, dim + 2], vabs)
    if b_fluid:
        coef = ma * common
        part[b, 0] += coef * d0
        part[b, 1] += coef * d1
        if dim == 3:
            part[b, 2] += coef * d2
        part[b, dim + 2] = max(part[b, dim + 2], vabs)
    if ddt_mode != DDT_NONE and a_fluid and b_fluid:
        dz = d2 if dim == 3 else d1
        if ddt_mode == DDT_MOLTENI:
            psi_ab = psi_molteni(rho_a, rho_b)
            psi_ba = -psi_ab
        else:
            psi_ab = psi_fourtakas(rho_a, rho_b, dz, rho0, hydro_coef, inv_gamma)
            psi_ba = psi_fourtakas(rho_b, rho_a, -dz, rho0, hydro_coef, inv_gamma)
        g = -fab * r2 * inv_r2e  # r_ba·∇_a W_ab/(r²+η²) = r_ab·∇_b W_ba/(r²+η²)
        part[a, dim + 1] += psi_ab * g * (mb / rho_b)
        part[b, dim + 1] += psi_ba * g * (ma / rho_a)


@njit(parallel=True, fastmath=True, cache=True)
def particle_rates_symmetric(
    pos, vel, rho, mass, kind, prr, sound, n, cell_of,
    cell_start, nx, n1, n2,
    kern, alpha_visc, eta2, ddt_coef, ddt_mode, psi_params, gravity,
    acc, drho, visc_max, partial,
):
    """Same outputs as :func:`floodsph.physics.rhs.particle_rates`, each pair computed once.

    ``cell_of[a]`` is the cell particle a was binned in; ``partial`` is a work array
    (n_threads, capacity, dim + 3) holding per-thread [acc…, dρ/dt, δ-SPH sum, visc max].
    """
    dim = len(gravity)
    h, inv_h, fac_grad, support2, rho0, hydro_coef, inv_gamma = unpack_pair_constants(kern, psi_params)
    n_chunks = partial.shape[0]
    width = dim + 3
    for t in prange(n_chunks):
        part = partial[t]
        for a in range(n):
            for k in range(width):
                part[a, k] = 0.0
        a_lo = (t * n) // n_chunks
        a_hi = ((t + 1) * n) // n_chunks
        for a in range(a_lo, a_hi):
            c = cell_of[a]
            i0 = c % nx
            i1 = (c // nx) % n1
            i2 = c // (nx * n1)
            lo0 = max(i0 - 1, 0)
            hi0 = min(i0 + 1, nx - 1)
            # the rest of a's own row of cells
            row = (i2 * n1 + i1) * nx
            for b in range(a + 1, cell_start[row + hi0 + 1]):
                _pair(a, b, pos, vel, rho, mass, kind, prr, sound, dim, h, inv_h, fac_grad, support2, alpha_visc,
                      eta2, ddt_mode, rho0, hydro_coef, inv_gamma, part)
            # forward rows: (i1 + 1, i2), and in 3D every (j1, i2 + 1)
            for j2 in range(i2, min(i2 + 1, n2 - 1) + 1):
                j1_lo = i1 + 1 if j2 == i2 else max(i1 - 1, 0)
                for j1 in range(j1_lo, min(i1 + 1, n1 - 1) + 1):
                    row = (j2 * n1 + j1) * nx
                    for b in range(cell_start[row + lo0], cell_start[row + hi0 + 1]):
                        _pair(a, b, pos, vel, rho, mass, kind, prr, sound, dim, h, inv_h, fac_grad, support2,
                              alpha_visc, eta2, ddt_mode, rho0, hydro_coef, inv_gamma, part)
    for a in prange(n):
        ka = kind[a]
        d = 0.0
        ddt = 0.0
        vmax = 0.0
        for t in range(n_chunks):
            d += partial[t, a, dim]
            ddt += partial[t, a, dim + 1]
            vmax = max(vmax, partial[t, a, dim + 2])
        if ka == KIND_FLUID:
            for k in range(dim):
                s = 0.0
                for t in range(n_chunks):
                    s += partial[t, a, k]
                acc[a, k] = s + gravity[k]
            drho[a] = d + ddt_coef * ddt
            visc_max[a] = vmax
        else:
            for k in range(dim):
                acc[a, k] = 0.0
            drho[a] = d if ka == KIND_WALL else 0.0
            visc_max[a] = 0.0
