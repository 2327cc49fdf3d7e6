"""Symmetric pair loop: every neighbour pair evaluated once (half stencil), same physics as rhs.py.

Each thread takes a contiguous chunk of the sorted particles and visits, for each particle a, the
pairs (a, b) with b later in the cell order: the rest of a's row of cells (from a + 1 to the end
of cell i0 + 1) and the forward rows of the stencil. Both members' rates are accumulated into the
thread's private buffer (no write conflicts); a second pass sums the buffers. Pair decisions use
the cell each particle was binned in at the sort, so no pair is missed or counted twice.
The pair physics is composed from pair_terms.py, exactly as in the gather loop.
"""

from __future__ import annotations

from numba import njit, prange

from ..nnps.cell_list import neighbour_span, row_particles
from .kernels import wendland_f
from .pair_terms import (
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


@njit(inline="always", cache=True)
def _pair(a, b, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, part):
    """Accumulate the interaction of pair (a, b) into both particles' rows of ``part``
    ([acc…, dρ/dt, δ-SPH sum, visc max]); the arrays are those of a RateState, ``consts`` PairConstants."""
    ka = kind[a]
    kb = kind[b]
    if not (gets_density_rate(ka) or gets_density_rate(kb)) or not pair_interacts(ka, kb):
        return
    d0, d1, d2, r2, vr = pair_separation(pos, vel, a, b, dim)
    if not in_support(r2, consts.support2):
        return
    fab = wendland_f(r2, consts.inv_h, consts.fac_grad)
    ma = mass[a]
    mb = mass[b]
    part[a, dim] += continuity_term(mb, vr, fab)
    part[b, dim] += continuity_term(ma, vr, fab)
    a_acc = gets_acceleration(ka)
    b_acc = gets_acceleration(kb)
    if not (a_acc or b_acc):
        return
    rho_a = rho[a]
    rho_b = rho[b]
    inv_r2e = 1.0 / (r2 + consts.eta2)
    mu = viscous_mu(consts.h, vr, inv_r2e)
    vdt = viscous_dt_term(mu)
    pi_ab = artificial_viscosity(mu, sound[a], sound[b], rho_a, rho_b, consts.alpha) * viscosity_factor(
        ka, kb, consts.wall_visc)
    common = momentum_coefficient(prr[a], prr[b], pi_ab, fab)  # the pair force is antisymmetric
    if a_acc:
        coef = -mb * common
        part[a, 0] += coef * d0
        part[a, 1] += coef * d1
        if dim == 3:
            part[a, 2] += coef * d2
        part[a, dim + 2] = max(part[a, dim + 2], vdt)
    if b_acc:
        coef = ma * common
        part[b, 0] += coef * d0
        part[b, 1] += coef * d1
        if dim == 3:
            part[b, 2] += coef * d2
        part[b, dim + 2] = max(part[b, dim + 2], vdt)
    if consts.visc_mode != VISC_ARTIFICIAL:
        # physical viscosity: a receives m_b (L_ab v_ab + s·∇_a W_ab), b the opposite with m_a
        fv = viscosity_factor(ka, kb, consts.wall_visc)
        lam = fv * laminar_viscosity(consts.nu0, rho_a, rho_b, fab, r2, inv_r2e)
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
        if a_acc:
            part[a, 0] += mb * f0
            part[a, 1] += mb * f1
            if dim == 3:
                part[a, 2] += mb * f2
        if b_acc:
            part[b, 0] -= ma * f0
            part[b, 1] -= ma * f1
            if dim == 3:
                part[b, 2] -= ma * f2
    if consts.ddt_mode != DDT_NONE and pair_diffuses(ka, kb):
        dz = d2 if dim == 3 else d1
        psi_ab, psi_ba = density_diffusion_psi_pair(consts.ddt_mode, rho_a, rho_b, dz, consts.rho0,
                                                    consts.hydro_coef, consts.inv_gamma)
        part[a, dim + 1] += density_diffusion_term(psi_ab, fab, r2, inv_r2e, vol[b])
        part[b, dim + 1] += density_diffusion_term(psi_ba, fab, r2, inv_r2e, vol[a])


@njit(cache=True)
def particle_rates_symmetric(state, n, cell_of, cells, consts, gravity, out, partial):
    """Same outputs as :func:`floodsph.physics.rhs.particle_rates`, each pair computed once.

    ``state`` a RateState, ``cells`` the CellArrays of the sort, ``consts`` PairConstants, ``gravity``
    the tuple g [m/s²], ``out`` a RateOutput; ``cell_of[a]`` is the cell particle a was binned in;
    ``partial`` is a work array (n_threads, capacity, dim + 3) holding per-thread
    [acc…, dρ/dt, δ-SPH sum, visc max].
    """
    pos, vel, rho, mass, kind, prr, sound, tau, vol = state
    cell_start, _, _, nx, n1, n2 = cells
    acc, drho, visc_max = out
    _particle_rates_symmetric(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_of, cell_start, nx, n1, n2,
                              consts, gravity, acc, drho, visc_max, partial)


# arrays one by one, not in tuples: see the note above rhs._particle_rates (Numba parfors and tuples)
@njit(parallel=True, fastmath=True, cache=True)
def _particle_rates_symmetric(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_of, cell_start, nx, n1, n2,
                              consts, gravity, acc, drho, visc_max, partial):
    ddt_coef = consts.ddt_coef
    dim = len(gravity)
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
            lo0, hi0 = neighbour_span(i0, nx)
            lo1, hi1 = neighbour_span(i1, n1)
            hi2 = neighbour_span(i2, n2)[1]
            # the rest of a's own row of cells
            last = row_particles(cell_start, i1, i2, nx, n1, lo0, hi0)[1]
            for b in range(a + 1, last):
                _pair(a, b, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, part)
            # forward rows: (i1 + 1, i2), and in 3D every (j1, i2 + 1)
            for j2 in range(i2, hi2):
                for j1 in range(i1 + 1 if j2 == i2 else lo1, hi1):
                    first, last = row_particles(cell_start, j1, j2, nx, n1, lo0, hi0)
                    for b in range(first, last):
                        _pair(a, b, pos, vel, rho, mass, kind, prr, sound, tau, vol, consts, dim, part)
    for a in prange(n):
        ka = kind[a]
        d = 0.0
        ddt = 0.0
        vmax = 0.0
        for t in range(n_chunks):
            d += partial[t, a, dim]
            ddt += partial[t, a, dim + 1]
            vmax = max(vmax, partial[t, a, dim + 2])
        if gets_acceleration(ka):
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
            drho[a] = d if gets_density_rate(ka) else 0.0
            visc_max[a] = 0.0
