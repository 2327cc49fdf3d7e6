"""Tait equation of state (study eq. 12) — the one home of P(ρ), ρ(P), hydrostatic ρ(depth) and the sound speed."""

from __future__ import annotations

from numba import njit, prange


@njit(inline="always", cache=True)
def tait_pressure(rho: float, rho0: float, b_tait: float, gamma: float) -> float:
    """Tait EOS, eq. (12): P = B[(ρ/ρ0)^γ − 1] [Pa]; γ = 7 takes a multiply-only path."""
    r = rho / rho0
    if gamma == 7.0:
        r3 = r * r * r
        return b_tait * (r3 * r3 * r - 1.0)
    return b_tait * (r**gamma - 1.0)


@njit(inline="always", cache=True)
def tait_sound_speed(rho: float, rho0: float, c0: float, gamma: float) -> float:
    """Local sound speed c = c0 (ρ/ρ0)^((γ−1)/2) [m/s] (c² = dP/dρ of eq. 12)."""
    r = rho / rho0
    if gamma == 7.0:
        return c0 * r * r * r
    return c0 * r ** (0.5 * (gamma - 1.0))


@njit(inline="always", cache=True)  # inline: CUDA kernels call it too (open boundaries)
def tait_density(press, rho0: float, b_tait: float, gamma: float):
    """Inverse of eq. (12): ρ = ρ0 (1 + P/B)^(1/γ) [kg/m³] for a pressure P [Pa] > −B; a float or a
    NumPy array, from Python or from Numba code."""
    return rho0 * (1.0 + press / b_tait) ** (1.0 / gamma)


@njit(inline="always", cache=True)
def hydrostatic_density(depth, rho0: float, g: float, b_tait: float, gamma: float):
    """Density [kg/m³] of still water ``depth`` [m] below its free surface: eq. (12) inverted at the
    hydrostatic pressure P = ρ0 g depth, ρ0(1 + ρ0 g depth/B)^(1/γ); a float or a NumPy array."""
    return tait_density(rho0 * g * depth, rho0, b_tait, gamma)


@njit(inline="always", cache=True)
def tait_state(rho: float, rho0: float, b_tait: float, c0: float, gamma: float):
    """(P [Pa], c [m/s], P/ρ² [m⁵/(kg s²)]) of one particle: eq. (12), its sound speed, and the
    pressure term of the momentum equation."""
    p = tait_pressure(rho, rho0, b_tait, gamma)
    return p, tait_sound_speed(rho, rho0, c0, gamma), p / (rho * rho)


@njit(parallel=True, fastmath=True, cache=True)
def update_pressure(rho, press, sound, prr, n, rho0, b_tait, c0, gamma):
    """Per particle: pressure (eq. 12), sound speed and P/ρ² for the momentum equation."""
    for a in prange(n):
        p, c, q = tait_state(rho[a], rho0, b_tait, c0, gamma)
        press[a] = p
        sound[a] = c
        prr[a] = q
