"""Fused pair loop: continuity, momentum, artificial viscosity, δ-SPH and time-step limits (eqs. 6–12).

One pass over each particle's neighbours (gather form, so no write conflicts between threads)
computes dρ/dt, dv/dt and the per-particle viscous time-step term. The loop walks the sorted
cell list: for each neighbouring row of cells the three x-adjacent cells are one contiguous range.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..nnps.cell_list import cell_coord
from ..particles import KIND_FLUID, KIND_WALL
from .kernels import wendland_f
from .terms import DDT_FOURTAKAS, DDT_MOLTENI, DDT_NONE, psi_fourtakas, psi_molteni


@njit(inline="always", cache=True)
def pair_separation(pos, vel, a, b, dim):
    """(r_ab components d0, d1, d2 [m], r² [m²], v_ab·r_ab [m²/s]) of particles a, b (d2 = 0 in 2D)."""
    d0 = pos[a, 0] - pos[b, 0]
    d1 = pos[a, 1] - pos[b, 1]
    d2 = 0.0
    r2 = d0 * d0 + d1 * d1
    vr = d0 * (vel[a, 0] - vel[b, 0]) + d1 * (vel[a, 1] - vel[b, 1])
    if dim == 3:
        d2 = pos[a, 2] - pos[b, 2]
        r2 += d2 * d2
        vr += d2 * (vel[a, 2] - vel[b, 2])
    return d0, d1, d2, r2, vr


@njit(inline="always", cache=True)
def unpack_pair_constants(kern, psi_params):
    """(h, 1/h, −5α_d/h², (2h)², ρ0, ρ0 g/B, 1/γ) from the kernel and δ-SPH constant tuples."""
    h = kern[0]
    return h, kern[1], kern[3], 4.0 * h * h, psi_params[0], psi_params[1], psi_params[2]


@njit(parallel=True, fastmath=True, cache=True)
def particle_rates(
    pos, vel, rho, mass, kind, prr, sound, n,
    cell_start, origin, inv_cell, nx, n1, n2,
    kern, alpha_visc, eta2, ddt_coef, ddt_mode, psi_params, gravity,
    acc, drho, visc_max,
):
    """Rates of change of every live particle.

    Continuity (eq. 6):  dρ_a/dt = Σ_b m_b v_ab·∇_a W_ab  [+ δ-SPH D_a for fluid–fluid pairs]
    Momentum (eq. 7):    dv_a/dt = −Σ_b m_b (P_a/ρ_a² + P_b/ρ_b² + Π_ab) ∇_a W_ab + g
    Viscosity (eq. 8):   Π_ab = −α c̄ μ_ab/ρ̄ for v_ab·r_ab < 0, μ_ab = h v_ab·r_ab/(r² + η²)
    δ-SPH:               D_a = δ 2h c0 Σ_b ψ_ab (r_ba·∇_a W_ab)/(r² + η²) m_b/ρ_b

    Wall particles get only dρ/dt (from non-wall neighbours, dynamic boundary condition); buffer
    particles get nothing (their state is imposed). ``ddt_mode`` selects the δ-SPH ψ_ab (terms.py). ``visc_max[a]`` = max_b |h v_ab·r_ab/(r²+η²)|
    for fluid particles (the viscous/CFL time-step term). ``kern`` = (h, 1/h, α_d, −5α_d/h²).
    """
    dim = len(gravity)
    h, inv_h, fac_grad, support2, rho0, hydro_coef, inv_gamma = unpack_pair_constants(kern, psi_params)
    for a in prange(n):
        ka = kind[a]
        ax0 = 0.0
        ax1 = 0.0
        ax2 = 0.0
        drho_a = 0.0
        ddt_a = 0.0
        vmax_a = 0.0
        if ka == KIND_FLUID or ka == KIND_WALL:
            i0 = cell_coord(pos[a, 0], origin[0], inv_cell, nx)
            i1 = cell_coord(pos[a, 1], origin[1], inv_cell, n1)
            i2 = 0
            if dim == 3:
                i2 = cell_coord(pos[a, 2], origin[2], inv_cell, n2)
            lo0 = max(i0 - 1, 0)
            hi0 = min(i0 + 1, nx - 1)
            rho_a = rho[a]
            prr_a = prr[a]
            c_a = sound[a]
            for j2 in range(max(i2 - 1, 0), min(i2 + 1, n2 - 1) + 1):
                for j1 in range(max(i1 - 1, 0), min(i1 + 1, n1 - 1) + 1):
                    row = (j2 * n1 + j1) * nx
                    for b in range(cell_start[row + lo0], cell_start[row + hi0 + 1]):
                        if b == a:
                            continue
                        kb = kind[b]
                        if ka == KIND_WALL and kb == KIND_WALL:
                            continue
                        d0, d1, d2, r2, vr = pair_separation(pos, vel, a, b, dim)
                        if r2 >= support2 or r2 < 1e-18:
                            continue
                        fab = wendland_f(r2, inv_h, fac_grad)
                        mb = mass[b]
                        drho_a += mb * vr * fab  # v_ab·∇W = F (v_ab·r_ab)
                        if ka != KIND_FLUID:
                            continue
                        rho_b = rho[b]
                        # branch-free: Π_ab only for approaching pairs (v_ab·r_ab < 0)
                        inv_r2e = 1.0 / (r2 + eta2)
                        mu_term = h * vr * inv_r2e
                        vmax_a = max(vmax_a, abs(mu_term))
                        visc = -alpha_visc * (c_a + sound[b]) * min(mu_term, 0.0) / (rho_a + rho_b)
                        coef = -mb * (prr_a + prr[b] + visc) * fab
                        ax0 += coef * d0
                        ax1 += coef * d1
                        ax2 += coef * d2
                        if ddt_mode != DDT_NONE and kb == KIND_FLUID:
                            # loop-invariant branch: LLVM unswitches it, the "none" loop has no δ-SPH
                            if ddt_mode == DDT_MOLTENI:
                                psi_ab = psi_molteni(rho_a, rho_b)
                            else:
                                dz = d2 if dim == 3 else d1
                                psi_ab = psi_fourtakas(rho_a, rho_b, dz, rho0, hydro_coef, inv_gamma)
                            # r_ba·∇_a W = −F r²
                            ddt_a += psi_ab * (-fab * r2) * inv_r2e * (mb / rho_b)
        if ka == KIND_FLUID:
            acc[a, 0] = ax0 + gravity[0]
            acc[a, 1] = ax1 + gravity[1]
            if dim == 3:
                acc[a, 2] = ax2 + gravity[2]
        else:
            for k in range(dim):
                acc[a, k] = 0.0
        drho[a] = drho_a + ddt_coef * ddt_a
        visc_max[a] = vmax_a


@njit(parallel=True, fastmath=True, cache=True)
def time_step_limits(acc, visc_max, kind, n):
    """(max_a |a_a|, max_a visc_max[a]) over fluid particles, for Δt_f and Δt_cv."""
    amax2 = 0.0
    vmax = 0.0
    for a in prange(n):
        if kind[a] == KIND_FLUID:
            s = 0.0
            for k in range(acc.shape[1]):
                s += acc[a, k] * acc[a, k]
            amax2 = max(amax2, s)
            vmax = max(vmax, visc_max[a])
    return math.sqrt(amax2), vmax
