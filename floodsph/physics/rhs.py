"""Fused pair loop: continuity, momentum, viscosity, δ-SPH and time-step limits (eqs. 6–12).

One pass over each particle's neighbours (gather form, so no write conflicts between threads)
computes dρ/dt, dv/dt and the per-particle viscous time-step term. The loop walks the sorted
cell list: for each neighbouring row of cells the three x-adjacent cells are one contiguous range
(``row_particles``, nnps/cell_list.py). The pair physics is composed from pair_terms.py.

Kernel arguments are grouped: ``state`` a :class:`RateState`, ``cells`` the
:class:`~floodsph.nnps.cell_list.CellArrays` of the sort, ``consts`` the
:class:`~floodsph.physics.pair_terms.PairConstants`, ``gravity`` the tuple g [m/s²] (its length is
the compile-time dimension), ``out`` a :class:`RateOutput`.
"""

from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..nnps.cell_list import particle_stencil, row_particles
from ..particles import KIND_FLUID
from .eos import tait_state
from .kernels import wendland_f
from .pair_terms import (
    SCHEME_RIEMANN,
    artificial_viscosity,
    continuity_term,
    density_diffusion_psi,
    density_diffusion_term,
    gets_acceleration,
    gets_density_rate,
    in_support,
    laminar_viscosity,
    momentum_coefficient,
    pair_diffuses,
    pair_interacts,
    riemann_continuity_term,
    riemann_momentum_coefficient,
    riemann_pair,
    sps_force,
    viscosity_factor,
    viscous_dt_term,
    viscous_mu,
)
from .terms import DDT_NONE
from .viscosity import VISC_ARTIFICIAL, VISC_LAMINAR_SPS, pair_sps_stress


class RateState(NamedTuple):
    """Particle arrays the pair loops read (capacity rows; the first n are live, sorted by cell)."""

    pos: np.ndarray  #: (capacity, dim) positions [m]
    vel: np.ndarray  #: (capacity, dim) velocities [m/s]
    rho: np.ndarray  #: densities [kg/m³]
    mass: np.ndarray  #: masses [kg (per m in 2D)]
    kind: np.ndarray  #: int8 kind codes (particles.py)
    prr: np.ndarray  #: P/ρ² [m⁵/(kg s²)]
    sound: np.ndarray  #: local sound speed c [m/s]
    tau: np.ndarray  #: (capacity, 3 | 6) SPS τ/ρ² (viscosity.py); read with "laminar_sps" only, else empty
    vol: np.ndarray  #: particle volume V = m/ρ [m^dim, per m in 2D] (:func:`particle_state`)


@njit(parallel=True, fastmath=True, cache=True)
def particle_state(rho, mass, n, rho0, b_tait, c0, gamma, press, sound, prr, vol):
    """What the pair terms read of each live particle, in one pass per rate evaluation: pressure
    (eq. 12), sound speed, P/ρ² and the volume V_a = m_a/ρ_a (the pair terms read V_b, not m_b/ρ_b)."""
    for a in prange(n):
        particle_state_of(a, rho, mass, rho0, b_tait, c0, gamma, press, sound, prr, vol)


@njit(inline="always", cache=True)
def particle_state_of(a, rho, mass, rho0, b_tait, c0, gamma, press, sound, prr, vol):
    """Row ``a`` of :func:`particle_state` (written once for the CPU loop and the CUDA kernel)."""
    p, c, q = tait_state(rho[a], rho0, b_tait, c0, gamma)
    press[a] = p
    sound[a] = c
    prr[a] = q
    vol[a] = mass[a] / rho[a]


class RateOutput(NamedTuple):
    """Arrays the pair loops write."""

    acc: np.ndarray  #: (capacity, dim) dv/dt [m/s²] (0 for non-fluid)
    drho: np.ndarray  #: dρ/dt [kg/(m^dim s)]
    visc_max: np.ndarray  #: max_b |μ_ab| [m/s] of fluid particles (viscous time-step term)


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
def pair_velocity(vel, a, b, dim):
    """v_ab components (u0, u1, u2) [m/s] (u2 = 0 in 2D)."""
    u2 = vel[a, 2] - vel[b, 2] if dim == 3 else 0.0
    return vel[a, 0] - vel[b, 0], vel[a, 1] - vel[b, 1], u2


@njit(cache=True)
def particle_rates(state, n, cells, consts, gravity, out):
    """Rates of change of every live particle (gather: each particle sums over all its neighbours).

    Continuity (eq. 6):  dρ_a/dt = Σ_b m_b v_ab·∇_a W_ab  [+ δ-SPH D_a for fluid–fluid pairs]
    Momentum (eq. 7):    dv_a/dt = −Σ_b m_b (P_a/ρ_a² + P_b/ρ_b² + Π_ab) ∇_a W_ab + g
    Viscosity (eq. 8):   Π_ab = −α c̄ μ_ab/ρ̄ for v_ab·r_ab < 0, μ_ab = h v_ab·r_ab/(r² + η²)
                         (α = 0 with a physical viscosity, which adds, times viscosity_factor:)
    Laminar (Lo & Shao): dv_a/dt ∋ Σ_b m_b 4 ν0 (r_ab·∇_a W_ab)/((ρ_a + ρ_b)(r² + η²)) v_ab
    SPS (D&R 2006):      dv_a/dt ∋ Σ_b m_b (τ_a/ρ_a² + τ_b/ρ_b²)·∇_a W_ab   (τ from viscosity.sps_stress)
    δ-SPH:               D_a = δ 2h c0 Σ_b ψ_ab (r_ba·∇_a W_ab)/(r² + η²) m_b/ρ_b

    Who receives what (walls only dρ/dt, buffers nothing) is decided by pair_terms.py.
    ``out.visc_max[a]`` = max_b |μ_ab| for fluid particles (the viscous/CFL time-step term).
    """
    pos, vel, rho, mass, kind, prr, sound, tau, vol = state
    cell_start, origin, inv_cell, nx, n1, n2 = cells
    acc, drho, visc_max = out
    _particle_rates(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_start, origin, inv_cell, nx, n1, n2,
                    consts, gravity, acc, drho, visc_max)


# The parallel kernels take the arrays one by one: the tuples are unpacked by a serial wrapper,
# because arrays taken out of a tuple argument of a parallel function can silently lose their
# writes in Numba 0.61 parfors (measured on small reproducers: of several arrays unpacked from one
# tuple and written in a prange loop, only the first written was kept, depending on statement
# order; test_rates caught it here as dρ/dt = 0), and a tuple nested in a tuple cannot enter a
# prange body at all (numba/numba#9098).
@njit(parallel=True, fastmath=True, cache=True)
def _particle_rates(pos, vel, rho, mass, kind, prr, sound, tau, vol, n, cell_start, origin, inv_cell, nx, n1, n2,
                    consts, gravity, acc, drho, visc_max):
    for a in prange(n):
        gather_particle_rates(a, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_start, origin, inv_cell, nx, n1,
                              n2, consts, gravity, acc, drho, visc_max)


@njit(inline="always", cache=True)
def gather_particle_rates(a, pos, vel, rho, mass, kind, prr, sound, tau, vol, cell_start, origin, inv_cell, nx, n1, n2,
                          consts, gravity, acc, drho, visc_max):
    """Rates of particle ``a`` (gather: it sums over all its neighbours), into ``acc[a]``, ``drho[a]`` and
    ``visc_max[a]``: the body of :func:`particle_rates`, written once for the CPU loop and the CUDA
    kernel (floodsph.cuda.kernels), one particle per thread."""
    h, inv_h, fac_grad, support2, alpha, eta2, ddt_mode, ddt_coef, rho0, hydro_coef, inv_gamma, wall_visc = (
        consts.h, consts.inv_h, consts.fac_grad, consts.support2, consts.alpha, consts.eta2, consts.ddt_mode,
        consts.ddt_coef, consts.rho0, consts.hydro_coef, consts.inv_gamma, consts.wall_visc)
    visc_mode = consts.visc_mode
    nu0 = consts.nu0
    riemann = consts.scheme == SCHEME_RIEMANN
    dim = len(gravity)
    ka = kind[a]
    ax0 = 0.0
    ax1 = 0.0
    ax2 = 0.0
    drho_a = 0.0
    ddt_a = 0.0
    vmax_a = 0.0
    if gets_density_rate(ka):
        lo0, hi0, lo1, hi1, lo2, hi2 = particle_stencil(pos, a, origin, inv_cell, nx, n1, n2)
        rho_a = rho[a]
        prr_a = prr[a]
        c_a = sound[a]
        for j2 in range(lo2, hi2):
            for j1 in range(lo1, hi1):
                first, last = row_particles(cell_start, j1, j2, nx, n1, lo0, hi0)
                for b in range(first, last):
                    if b == a:
                        continue
                    kb = kind[b]
                    if not pair_interacts(ka, kb):
                        continue
                    d0, d1, d2, r2, vr = pair_separation(pos, vel, a, b, dim)
                    if not in_support(r2, support2):
                        continue
                    fab = wendland_f(r2, inv_h, fac_grad)
                    mb = mass[b]
                    p_star = 0.0
                    if riemann:  # loop-invariant branch, as δ-SPH below
                        ua, _, u_star, p_star, r = riemann_pair(pos, vel, rho, prr, sound, a, b, d0, d1, d2, r2, dim)
                        drho_a += riemann_continuity_term(rho_a, vol[b], fab, r, ua, u_star)
                    else:
                        drho_a += continuity_term(mb, vr, fab)
                    if not gets_acceleration(ka):
                        continue
                    rho_b = rho[b]
                    inv_r2e = 1.0 / (r2 + eta2)
                    mu = viscous_mu(h, vr, inv_r2e)
                    vmax_a = max(vmax_a, viscous_dt_term(mu))
                    if riemann:
                        coef = -mb * riemann_momentum_coefficient(p_star, rho_a, rho_b, fab)
                    else:
                        pi_ab = artificial_viscosity(mu, c_a, sound[b], rho_a, rho_b, alpha) * viscosity_factor(
                            ka, kb, wall_visc)
                        coef = -mb * momentum_coefficient(prr_a, prr[b], pi_ab, fab)
                    ax0 += coef * d0
                    ax1 += coef * d1
                    ax2 += coef * d2
                    if visc_mode != VISC_ARTIFICIAL:
                        # loop-invariant branch, as δ-SPH below: the artificial loop has neither term
                        fv = mb * viscosity_factor(ka, kb, wall_visc)
                        lam = fv * laminar_viscosity(nu0, rho_a, rho_b, fab, r2, inv_r2e)
                        u0, u1, u2 = pair_velocity(vel, a, b, dim)
                        ax0 += lam * u0
                        ax1 += lam * u1
                        ax2 += lam * u2
                        if visc_mode == VISC_LAMINAR_SPS:
                            s00, s11, s22, s01, s02, s12 = pair_sps_stress(tau, a, b, dim)
                            f0, f1, f2 = sps_force(s00, s11, s22, s01, s02, s12, d0, d1, d2, fab)
                            ax0 += fv * f0
                            ax1 += fv * f1
                            ax2 += fv * f2
                    if ddt_mode != DDT_NONE and pair_diffuses(ka, kb):
                        # loop-invariant branch: LLVM unswitches it, the "none" loop has no δ-SPH
                        psi_ab = density_diffusion_psi(ddt_mode, rho_a, rho_b, d2 if dim == 3 else d1,
                                                       rho0, hydro_coef, inv_gamma)
                        ddt_a += density_diffusion_term(psi_ab, fab, r2, inv_r2e, vol[b])
    if gets_acceleration(ka):
        acc[a, 0] = ax0 + gravity[0]
        acc[a, 1] = ax1 + gravity[1]
        if dim == 3:
            acc[a, 2] = ax2 + gravity[dim - 1]  # (an index the typing of an inlined body accepts in 2D)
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
        a2, v = step_limit_terms(a, acc, visc_max, kind)
        amax2 = max(amax2, a2)
        vmax = max(vmax, v)
    return math.sqrt(amax2), vmax


@njit(inline="always", cache=True)
def step_limit_terms(a, acc, visc_max, kind):
    """(|a_a|² [m²/s⁴], visc_max[a] [m/s]) of a fluid particle, (0, 0) for the others: what
    :func:`time_step_limits` maximises (written once for the CPU reduction and the CUDA one)."""
    if kind[a] != KIND_FLUID:
        return 0.0, 0.0
    s = 0.0
    for k in range(acc.shape[1]):
        s += acc[a, k] * acc[a, k]
    return s, visc_max[a]
