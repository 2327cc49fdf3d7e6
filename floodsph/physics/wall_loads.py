"""Wall loads: the force each wall particle receives from the fluid in the momentum equation (eqs. 7–8).

The momentum equation accelerates only the fluid (pair_terms.gets_acceleration): a wall particle b is
held fixed, but every fluid–wall pair (a, b) carries a pair force that is antisymmetric by
construction (pair_terms.momentum_coefficient). The fluid particle a receives m_a dv_a/dt ∋
−m_a m_b C_ab r_ab; so the wall particle receives the opposite,

    F_b = Σ_a m_a m_b [ C_ab r_ab − (L_ab v_ab + s_ab·∇_a W_ab) ]
    C_ab = (P_a/ρ_a² + P_b/ρ_b² + Π_ab) F_ab,   r_ab = x_a − x_b,   v_ab = v_a − v_b

over the non-wall neighbours a of b (fluid and buffer particles: pair_terms.pair_interacts), with
the pressure and artificial-viscosity part C_ab, and with a physical viscosity the laminar term L_ab
(Lo & Shao 2002) and the SPS stress s_ab (Dalrymple & Rogers 2006), each times the fluid–wall
viscosity factor, exactly as the rate loops compose them (pair_terms.py). Summed over a wall, the
F_b are the load of the water on it: by Newton's third law, minus what the wall does to the fluid
in the time step. Units: N (N per metre of width in 2D).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..nnps.cell_list import particle_stencil, row_particles
from .kernels import wendland_f
from .pair_terms import (
    SCHEME_RIEMANN,
    artificial_viscosity,
    in_support,
    momentum_coefficient,
    pair_interacts,
    riemann_momentum_coefficient,
    riemann_pair,
    viscosity_factor,
    viscous_mu,
)
from .rhs import pair_separation, pair_velocity
from .viscosity import VISC_ARTIFICIAL, pair_viscous_force


def wall_forces(state, walls, cells, consts, out) -> None:
    """Write into ``out[k]`` (dim components) the force [N, N/m in 2D] that wall particle ``walls[k]``
    receives from its fluid and buffer neighbours (module docstring).

    ``state`` a :class:`~floodsph.physics.rhs.RateState` of particles sorted by ``cells`` (the
    :class:`~floodsph.nnps.cell_list.CellArrays` of the sort), ``walls`` the (sorted) indices of the
    wall particles, ``consts`` the :class:`~floodsph.physics.pair_terms.PairConstants`.
    """
    pos, vel, rho, mass, kind, prr, sound, tau, _ = state
    cell_start, origin, inv_cell, nx, n1, n2 = cells
    _wall_forces(pos, vel, rho, mass, kind, prr, sound, tau, np.asarray(walls, np.int64), cell_start, origin,
                 inv_cell, nx, n1, n2, consts, out)


@njit(parallel=True, fastmath=True, cache=True)
def _wall_forces(pos, vel, rho, mass, kind, prr, sound, tau, walls, cell_start, origin, inv_cell, nx, n1, n2, consts,
                 out):
    for k in prange(walls.shape[0]):
        f0, f1, f2 = wall_particle_force(walls[k], pos, vel, rho, mass, kind, prr, sound, tau, cell_start, origin,
                                         inv_cell, nx, n1, n2, consts)
        out[k, 0] = f0
        out[k, 1] = f1
        if pos.shape[1] == 3:
            out[k, 2] = f2


@njit(cache=True)
def wall_particle_force(b, pos, vel, rho, mass, kind, prr, sound, tau, cell_start, origin, inv_cell, nx, n1, n2,
                        consts):
    """(F_0, F_1, F_2) [N, N/m in 2D] on wall particle ``b`` from its non-wall neighbours (F_2 = 0 in 2D)."""
    dim = pos.shape[1]
    kb = kind[b]
    mb = mass[b]
    f0 = 0.0
    f1 = 0.0
    f2 = 0.0
    lo0, hi0, lo1, hi1, lo2, hi2 = particle_stencil(pos, b, origin, inv_cell, nx, n1, n2)
    for j2 in range(lo2, hi2):
        for j1 in range(lo1, hi1):
            first, last = row_particles(cell_start, j1, j2, nx, n1, lo0, hi0)
            for a in range(first, last):
                ka = kind[a]
                if a == b or not pair_interacts(ka, kb):
                    continue
                d0, d1, d2, r2, vr = pair_separation(pos, vel, a, b, dim)  # r_ab = x_a − x_b
                if not in_support(r2, consts.support2):
                    continue
                fab = wendland_f(r2, consts.inv_h, consts.fac_grad)
                inv_r2e = 1.0 / (r2 + consts.eta2)
                mu = viscous_mu(consts.h, vr, inv_r2e)
                fv = viscosity_factor(ka, kb, consts.wall_visc)
                if consts.scheme == SCHEME_RIEMANN:
                    p_star = riemann_pair(pos, vel, rho, prr, sound, a, b, d0, d1, d2, r2, dim)[3]
                    coef = mass[a] * mb * riemann_momentum_coefficient(p_star, rho[a], rho[b], fab)
                else:
                    pi_ab = artificial_viscosity(mu, sound[a], sound[b], rho[a], rho[b], consts.alpha) * fv
                    coef = mass[a] * mb * momentum_coefficient(prr[a], prr[b], pi_ab, fab)  # b gets +m_a C_ab r_ab
                f0 += coef * d0
                f1 += coef * d1
                f2 += coef * d2
                if consts.visc_mode != VISC_ARTIFICIAL:
                    u0, u1, u2 = pair_velocity(vel, a, b, dim)
                    t0, t1, t2 = pair_viscous_force(tau, a, b, dim, consts, fv, rho[a], rho[b], fab, r2, inv_r2e, d0,
                                                    d1, d2, u0, u1, u2)
                    m2 = mass[a] * mb  # b receives −m_a (L_ab v_ab + s·∇_a W_ab)
                    f0 -= m2 * t0
                    f1 -= m2 * t1
                    f2 -= m2 * t2
    return f0, f1, f2
