"""Wendland C2 smoothing kernel: value and gradient factor, any dimension (METHOD.md, "Kernel")."""

from __future__ import annotations

import math

import numpy as np
from numba import njit


def kernel_normalisation(dim: int, h: float) -> float:
    """Wendland C2 normalisation α_d [1/m^dim]: 7/(4πh²) in 2D, 21/(16πh³) in 3D."""
    if dim == 2:
        return 7.0 / (4.0 * math.pi * h * h)
    if dim == 3:
        return 21.0 / (16.0 * math.pi * h**3)
    raise ValueError(f"Wendland kernel defined here for dim 2 or 3, got {dim}")


@njit(inline="always", cache=True)
def wendland_w(r2: float, inv_h: float, alpha_d: float) -> float:
    """W(q) = α_d (1 − q/2)^4 (2q + 1) for q = r/h ≤ 2, else 0 [1/m^dim]."""
    q = math.sqrt(r2) * inv_h
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    t2 = t * t
    return alpha_d * t2 * t2 * (2.0 * q + 1.0)


@njit(inline="always", cache=True)
def wendland_f(r2: float, inv_h: float, fac_grad: float) -> float:
    """Gradient factor F with ∇_a W_ab = F r_ab; F = −5 α_d/h² (1 − q/2)³ [1/m^(dim+2)].

    ``fac_grad`` is the precomputed −5 α_d / h².
    """
    q = math.sqrt(r2) * inv_h
    if q >= 2.0:
        return 0.0
    t = 1.0 - 0.5 * q
    return fac_grad * t * t * t


def kernel_tuple(dim: int, h: float) -> tuple[float, float, float, float]:
    """Constants (h, 1/h, α_d, −5 α_d/h²) passed to the Numba kernels."""
    a = kernel_normalisation(dim, h)
    return (h, 1.0 / h, a, -5.0 * a / (h * h))


def wendland_w_array(r: np.ndarray, h: float, dim: int) -> np.ndarray:
    """Vectorised W(r) for tests and analysis [1/m^dim]."""
    q = np.asarray(r, dtype=float) / h
    t = np.clip(1.0 - 0.5 * q, 0.0, None)
    return kernel_normalisation(dim, h) * t**4 * (2.0 * q + 1.0)
