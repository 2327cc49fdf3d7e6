"""Density-diffusion variants ψ_ab of the δ-SPH term (METHOD.md), selected by an integer mode.

The mode is a loop-invariant argument of the pair loop (a function-typed argument would give one
specialised loop per variant too, but Numba cannot cache such compilations across processes).
"""

from __future__ import annotations

from numba import njit

DDT_NONE = 0  #: no density diffusion (the study's configuration)
DDT_MOLTENI = 1
DDT_FOURTAKAS = 2


@njit(inline="always", cache=True)
def psi_molteni(rho_a: float, rho_b: float) -> float:
    """Molteni & Colagrossi (2009): ψ_ab = ρ_b − ρ_a [kg/m³]."""
    return rho_b - rho_a


@njit(inline="always", cache=True)
def psi_fourtakas(rho_a: float, rho_b: float, dz_ab: float, rho0: float, hydro_coef: float, inv_gamma: float) -> float:
    """Fourtakas et al. (2019): ψ_ab = ρ_b − ρ_a − ρ^H_ab with the hydrostatic part removed,
    ρ^H_ab = ρ0[(1 + ρ0 g (z_a − z_b)/B)^{1/γ} − 1] [kg/m³].

    ``hydro_coef`` = ρ0 g / B [1/m]; the power is expanded to third order in x = hydro_coef·dz,
    accurate to the first neglected term, |k(k−1)(k−2)(k−3)/24| x⁴ ≈ 0.027 x⁴ for γ = 7: with
    |x| = γ g |dz|/c0² ≤ 2γ h g/c0² (≈ 0.009 at h = 0.014 m, c0 = 15 m/s) that is below 2·10⁻¹⁰ ρ0.
    """
    return rho_b - rho_a - rho0 * hydrostatic_series(hydro_coef * dz_ab, inv_gamma)


@njit(inline="always", cache=True)
def hydrostatic_series(x: float, k: float) -> float:
    """S(x) = (1 + x)^k − 1 to third order, k x + k(k−1)/2 x² + k(k−1)(k−2)/6 x³ (Fourtakas' ρ^H_ab/ρ0)."""
    return x * (k + x * (0.5 * k * (k - 1.0) + x * (k * (k - 1.0) * (k - 2.0) / 6.0)))


@njit(inline="always", cache=True)
def psi_fourtakas_pair(rho_a: float, rho_b: float, dz_ab: float, rho0: float, hydro_coef: float,
                       inv_gamma: float) -> tuple[float, float]:
    """(ψ_ab, ψ_ba) of :func:`psi_fourtakas` from one series: ψ_ba = ρ_a − ρ_b − ρ0 S(−x) = −ψ_ab − ρ0 (S(x) +
    S(−x)), and S(x) + S(−x) = k(k−1) x², the odd terms cancelling (exact for the third-order series)."""
    x = hydro_coef * dz_ab
    k = inv_gamma
    psi_ab = rho_b - rho_a - rho0 * hydrostatic_series(x, k)
    return psi_ab, -psi_ab - rho0 * (k * (k - 1.0)) * (x * x)


DENSITY_DIFFUSION_MODE = {"none": DDT_NONE, "molteni": DDT_MOLTENI, "fourtakas": DDT_FOURTAKAS}
