"""Pair terms: the physics of one neighbour pair (a, b), written once for every pair loop.

Each function is a small, pure, scalar ``inline="always"`` Numba function (no array arguments), so
the CPU gather loop (rhs.py), the CPU symmetric loop (rhs_symmetric.py) and, later, numba-cuda
device functions compose the same formulas. The loops own the array reads and the accumulation;
they pass the pair geometry (r_ab components, r², v_ab·r_ab) and the per-particle scalars.

Notation: F = ``wendland_f`` with ∇_a W_ab = F r_ab (F < 0); ``inv_r2e`` = 1/(r² + η²);
``prr`` = P/ρ² per particle (eos.py). ``PairConstants`` is the one constant tuple of the loops.

Also here, once: the dynamic-boundary rules of which particle receives what (METHOD.md,
"Boundaries"): fluid particles get dρ/dt and dv/dt, wall particles only dρ/dt, and from non-wall
neighbours only; buffer particles get nothing (their state is imposed), but act as neighbours.

This module is separate from terms.py, which holds the δ-SPH ψ variants and their mode codes;
here they are dispatched by mode (``density_diffusion_psi``) next to the other pair terms.
"""

from __future__ import annotations

from typing import NamedTuple

from numba import njit

from ..particles import KIND_FLUID, KIND_WALL
from .terms import DDT_MOLTENI, psi_fourtakas, psi_fourtakas_pair, psi_molteni


class PairConstants(NamedTuple):
    """Scalar constants of the pair loops, built once by ``RateEvaluator`` (forces.py)."""

    h: float  #: smoothing length [m]
    inv_h: float  #: 1/h [1/m]
    fac_grad: float  #: −5 α_d/h², the gradient factor of ``wendland_f``
    support2: float  #: (2h)² [m²]
    alpha: float  #: artificial-viscosity coefficient α (eq. 8)
    eta2: float  #: η² = 0.01 h² [m²]
    ddt_mode: int  #: DDT_NONE | DDT_MOLTENI | DDT_FOURTAKAS (terms.py)
    ddt_coef: float  #: δ 2h c0 [m²/s] (0 without density diffusion)
    rho0: float  #: reference density [kg/m³]
    hydro_coef: float  #: ρ0 g/B [1/m] (Fourtakas ψ)
    inv_gamma: float  #: 1/γ
    wall_visc: float  #: factor on Π_ab, the laminar and the SPS terms of fluid–wall pairs (``viscosity_factor``)
    visc_mode: int  #: VISC_ARTIFICIAL | VISC_LAMINAR | VISC_LAMINAR_SPS (viscosity.py)
    nu0: float  #: kinematic viscosity ν0 of the laminar term [m²/s] (0 with artificial viscosity)
    sps_smag2: float  #: (C_s Δl)² of the SPS eddy viscosity [m²] (0 without SPS)
    sps_blin: float  #: (2/3) C_I Δl² of the SPS isotropic stress [m²] (0 without SPS)
    scheme: int  #: SCHEME_WCSPH | SCHEME_RIEMANN (below)
    # (scalars only: a tuple nested in a tuple cannot enter a Numba prange body, so the gravity
    # vector travels as its own argument; its length is the loops' compile-time dimension)


# --- who receives what (dynamic boundary condition) ----------------------------------------------

@njit(inline="always", cache=True)
def gets_density_rate(k) -> bool:
    """Fluid and wall particles evolve ρ by continuity (DBC: walls too); buffer particles do not."""
    return k == KIND_FLUID or k == KIND_WALL


@njit(inline="always", cache=True)
def gets_acceleration(k) -> bool:
    """Only fluid particles are accelerated (walls are fixed, buffers move as imposed)."""
    return k == KIND_FLUID


@njit(inline="always", cache=True)
def pair_interacts(ka, kb) -> bool:
    """A pair counts unless both are walls (walls take dρ/dt from non-wall neighbours only)."""
    return not (ka == KIND_WALL and kb == KIND_WALL)


@njit(inline="always", cache=True)
def pair_diffuses(ka, kb) -> bool:
    """δ-SPH density diffusion acts between fluid particles only."""
    return ka == KIND_FLUID and kb == KIND_FLUID


# --- the terms -----------------------------------------------------------------------------------

@njit(inline="always", cache=True)
def in_support(r2: float, support2: float) -> bool:
    """The pair is inside the kernel support r < 2h and not coincident (r² ≥ 10⁻¹⁸ m²)."""
    return r2 < support2 and r2 >= 1e-18


@njit(inline="always", cache=True)
def continuity_term(m_b: float, vr: float, fab: float) -> float:
    """m_b v_ab·∇_a W_ab = m_b F (v_ab·r_ab) [kg/(m^dim s)], one term of dρ_a/dt (eq. 6).

    Symmetric in (a, b) but for the mass: particle b receives ``continuity_term(m_a, vr, fab)``.
    """
    return m_b * vr * fab


@njit(inline="always", cache=True)
def viscous_mu(h: float, vr: float, inv_r2e: float) -> float:
    """μ_ab = h v_ab·r_ab/(r² + η²) [m/s] (eq. 8); symmetric in (a, b)."""
    return h * vr * inv_r2e


@njit(inline="always", cache=True)
def viscous_dt_term(mu: float) -> float:
    """|μ_ab| [m/s]: its maximum over the neighbours enters the viscous time-step limit (eq. 16)."""
    return abs(mu)


@njit(inline="always", cache=True)
def artificial_viscosity(mu: float, c_a: float, c_b: float, rho_a: float, rho_b: float, alpha: float) -> float:
    """Monaghan Π_ab = −α c̄_ab μ_ab/ρ̄_ab for approaching pairs (μ_ab < 0), else 0 [m²/s² / (kg/m³)] (eq. 8).

    c̄/ρ̄ = (c_a + c_b)/(ρ_a + ρ_b); branch-free through min(μ, 0). Symmetric in (a, b).
    """
    return -alpha * (c_a + c_b) * min(mu, 0.0) / (rho_a + rho_b)


@njit(inline="always", cache=True)
def viscosity_factor(ka, kb, wall_visc: float) -> float:
    """Factor on the viscous terms of a pair (Π_ab, the laminar term, the SPS stress term and the
    pair's share of the velocity gradient): ``wall_visc`` for a pair with a wall particle
    (DualSPHysics' ViscoBoundFactor; 1 treats walls like fluid — no-slip against walls whose
    particles carry the wall velocity — 0 lets the fluid slide past them without viscous drag,
    free slip), else 1. Symmetric in (a, b)."""
    return wall_visc if (ka == KIND_WALL or kb == KIND_WALL) else 1.0


@njit(inline="always", cache=True)
def momentum_coefficient(prr_a: float, prr_b: float, pi_ab: float, fab: float) -> float:
    """C_ab = (P_a/ρ_a² + P_b/ρ_b² + Π_ab) F, so that dv_a/dt ∋ −m_b C_ab r_ab (eq. 7).

    Symmetric in (a, b): particle b receives +m_a C_ab r_ab (r_ba = −r_ab), so momentum is conserved.
    """
    return (prr_a + prr_b + pi_ab) * fab


@njit(inline="always", cache=True)
def density_diffusion_psi(mode: int, rho_a: float, rho_b: float, dz_ab: float, rho0: float, hydro_coef: float,
                          inv_gamma: float) -> float:
    """ψ_ab of the δ-SPH term for ``mode`` DDT_MOLTENI or DDT_FOURTAKAS (terms.py) [kg/m³];
    ``dz_ab`` = z_a − z_b along the vertical (last) axis. ψ_ba = ψ(ρ_b, ρ_a, −dz)."""
    if mode == DDT_MOLTENI:
        return psi_molteni(rho_a, rho_b)
    return psi_fourtakas(rho_a, rho_b, dz_ab, rho0, hydro_coef, inv_gamma)


@njit(inline="always", cache=True)
def density_diffusion_psi_pair(mode: int, rho_a: float, rho_b: float, dz_ab: float, rho0: float, hydro_coef: float,
                               inv_gamma: float) -> tuple[float, float]:
    """(ψ_ab, ψ_ba) of :func:`density_diffusion_psi` for both members of a pair at once (the symmetric loop):
    Molteni ψ_ba = −ψ_ab; Fourtakas from one series (terms.psi_fourtakas_pair)."""
    if mode == DDT_MOLTENI:
        psi_ab = psi_molteni(rho_a, rho_b)
        return psi_ab, -psi_ab
    return psi_fourtakas_pair(rho_a, rho_b, dz_ab, rho0, hydro_coef, inv_gamma)


@njit(inline="always", cache=True)
def density_diffusion_term(psi_ab: float, fab: float, r2: float, inv_r2e: float, vol_b: float) -> float:
    """ψ_ab (r_ba·∇_a W_ab)/(r² + η²) V_b with r_ba·∇_a W_ab = −F r² and V_b = m_b/ρ_b: one term of the
    δ-SPH sum D_a/(δ 2h c0) (METHOD.md, density diffusion). Particle b receives
    ``density_diffusion_term(ψ_ba, fab, r2, inv_r2e, V_a)``."""
    return psi_ab * (-fab * r2 * inv_r2e) * vol_b


# --- the Riemann scheme (physics.scheme = "riemann") ---------------------------------------------
# Zhang, Hu & Adams (2017), "A weakly compressible SPH method based on a low-dissipation Riemann solver",
# J. Comput. Phys. 335, 605–620: along the line of centres e_ab = (x_b − x_a)/r of a pair, the left state is
# a's (ρ_a, U_a = v_a·e_ab, P_a), the right b's; the linearised solver gives the interface velocity U* and
# pressure P*, and the pair terms use them in place of v_b and (P_a + P_b)/2. Π and δ-SPH are not applied:
# the solver's own dissipation replaces them.

SCHEME_WCSPH = 0
SCHEME_RIEMANN = 1
SCHEME_CODES = {"wcsph": SCHEME_WCSPH, "riemann": SCHEME_RIEMANN}
#: η of the low-dissipation limiter β = min(η max(U_a − U_b, 0), c̄) (Zhang et al. 2017)
RIEMANN_LIMITER = 3.0


@njit(inline="always", cache=True)
def riemann_star(rho_a: float, rho_b: float, u_a: float, u_b: float, p_a: float, p_b: float, c_a: float,
                 c_b: float) -> tuple[float, float]:
    """(U* [m/s], P* [Pa]) of the pair's linearised Riemann problem (Zhang et al. 2017, eqs. 15–17 with their
    limiter): ρ̄, c̄ the pair's means, U* = (U_a + U_b)/2 + (P_a − P_b)/(2 ρ̄ c̄) and
    P* = (P_a + P_b)/2 + ρ̄ β (U_a − U_b)/2 with β = min(η max(U_a − U_b, 0), c̄), η = RIEMANN_LIMITER:
    dissipation only where the pair approaches, and no more than the full solver's (β = c̄).
    U_a, U_b are the velocities along e_ab = (x_b − x_a)/r. Swapping a and b reverses e: U* changes sign,
    P* does not (so the momentum term is antisymmetric and conserves momentum)."""
    rho_m = 0.5 * (rho_a + rho_b)
    c_m = 0.5 * (c_a + c_b)
    du = u_a - u_b
    beta = min(RIEMANN_LIMITER * max(du, 0.0), c_m)
    return 0.5 * (u_a + u_b) + 0.5 * (p_a - p_b) / (rho_m * c_m), 0.5 * (p_a + p_b) + 0.5 * rho_m * beta * du


@njit(inline="always", cache=True)
def riemann_continuity_term(rho_a: float, vol_b: float, fab: float, r: float, u_a: float, u_star: float) -> float:
    """2 ρ_a V_b (v_a − v*)·∇_a W_ab = −2 ρ_a V_b F r (U_a − U*) [kg/(m^dim s)]: one term of dρ_a/dt (Zhang et
    al. 2017, eq. 10; only v*'s component along e_ab enters, as ∇_a W_ab = F r_ab = −F r e_ab). Particle b
    receives ``riemann_continuity_term(ρ_b, V_a, fab, r, −U_b, −U*)``."""
    return -2.0 * rho_a * vol_b * fab * r * (u_a - u_star)


@njit(inline="always", cache=True)
def riemann_momentum_coefficient(p_star: float, rho_a: float, rho_b: float, fab: float) -> float:
    """C_ab = 2 P*/(ρ_a ρ_b) F, so that dv_a/dt ∋ −m_b C_ab r_ab (Zhang et al. 2017, eq. 11), in the place of
    :func:`momentum_coefficient`; symmetric in (a, b) as P* is."""
    return 2.0 * p_star / (rho_a * rho_b) * fab


@njit(inline="always", cache=True)
def riemann_pair(pos, vel, rho, prr, sound, a, b, d0, d1, d2, r2, dim):
    """(U_a, U_b, U* [m/s], P* [Pa], r [m]) of pair (a, b) whose separation r_ab = x_a − x_b is (d0, d1, d2):
    the states of :func:`riemann_star` read from the arrays (P = (P/ρ²) ρ²)."""
    r = r2 ** 0.5
    inv_r = 1.0 / r
    # e_ab = −r_ab / r
    ua = -(vel[a, 0] * d0 + vel[a, 1] * d1) * inv_r
    ub = -(vel[b, 0] * d0 + vel[b, 1] * d1) * inv_r
    if dim == 3:
        ua -= vel[a, 2] * d2 * inv_r
        ub -= vel[b, 2] * d2 * inv_r
    rho_a = rho[a]
    rho_b = rho[b]
    u_star, p_star = riemann_star(rho_a, rho_b, ua, ub, prr[a] * rho_a * rho_a, prr[b] * rho_b * rho_b, sound[a],
                                  sound[b])
    return ua, ub, u_star, p_star, r


# --- physical viscosity (physics.viscosity = "laminar" | "laminar_sps"; METHOD.md, "Viscosity") ----

@njit(inline="always", cache=True)
def laminar_viscosity(nu0: float, rho_a: float, rho_b: float, fab: float, r2: float, inv_r2e: float) -> float:
    """L_ab = 4 ν0 (r_ab·∇_a W_ab)/((ρ_a + ρ_b)(r² + η²)) with r_ab·∇_a W_ab = F r² [m³/(kg s)], so that
    dv_a/dt ∋ m_b L_ab v_ab: the laminar term of Lo & Shao (2002) (Morris et al. 1997 form).

    Symmetric in (a, b): particle b receives m_a L_ab v_ba = −m_a L_ab v_ab. L_ab < 0 (F < 0), so the
    term relaxes v_a towards v_b.
    """
    return 4.0 * nu0 * fab * r2 * inv_r2e / (rho_a + rho_b)


@njit(inline="always", cache=True)
def velocity_gradient_term(vol_b: float, dv_i: float, fab: float, d_j: float) -> float:
    """−V_b (v_ab)_i (∇_a W_ab)_j = −V_b (v_ab)_i F (r_ab)_j [1/s]: one term of the SPH velocity gradient
    ∂v_i/∂x_j|_a = Σ_b V_b (v_b − v_a)_i (∇_a W_ab)_j, V_b = m_b/ρ_b (the SPS strain rate, Dalrymple &
    Rogers 2006). The same for particle b with V_a: both signs flip."""
    return -vol_b * dv_i * fab * d_j


@njit(inline="always", cache=True)
def sps_force(s00: float, s11: float, s22: float, s01: float, s02: float, s12: float,
              d0: float, d1: float, d2: float, fab: float):
    """(s·∇_a W_ab) = (s·r_ab) F, components (k = 0, 1, 2) [m/s² per kg]: with s = τ_a/ρ_a² + τ_b/ρ_b² the
    symmetric pair sum of the SPS stress, dv_a/dt ∋ m_b (s·∇_a W_ab) (Dalrymple & Rogers 2006).

    Antisymmetric: particle b receives −m_a (s·∇_a W_ab). In 2D pass s22 = s02 = s12 = d2 = 0.
    """
    return ((s00 * d0 + s01 * d1 + s02 * d2) * fab,
            (s01 * d0 + s11 * d1 + s12 * d2) * fab,
            (s02 * d0 + s12 * d1 + s22 * d2) * fab)
