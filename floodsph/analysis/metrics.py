"""Profile error measures (study eqs. 1–2): RMSE [m], MPE [%], stations and reference sampling."""

from __future__ import annotations

import numpy as np


def _pair(h_ref, h_num) -> tuple[np.ndarray, np.ndarray]:
    a = np.asarray(h_ref, dtype=np.float64).ravel()
    b = np.asarray(h_num, dtype=np.float64).ravel()
    if a.shape != b.shape:
        raise ValueError(f"h_ref and h_num differ in length: {a.size} vs {b.size}")
    if a.size == 0:
        raise ValueError("empty profiles")
    return a, b


def rmse(h_ref, h_num) -> float:
    """RMSE = √(Σ_i (h_i^ref − h_i^num)² / N) [m]; NaN in either input propagates (no silent drop)."""
    a, b = _pair(h_ref, h_num)
    return float(np.sqrt(np.mean((a - b) ** 2)))


def mpe_details(h_ref, h_num, min_depth: float = 1e-9) -> tuple[float, int]:
    """(MPE [%], number of points used): MPE = 100/N Σ |h^ref − h^num| / h^ref over h^ref > min_depth [m].

    Points with a dry reference (h^ref ≤ min_depth) are excluded, so N is the count of the rest; the
    MPE is NaN if none is left. NaN in a used point propagates.
    """
    a, b = _pair(h_ref, h_num)
    used = a > min_depth
    n_used = int(np.count_nonzero(used))
    if n_used == 0:
        return float("nan"), 0
    return float(100.0 * np.mean(np.abs(a[used] - b[used]) / a[used])), n_used


def mpe(h_ref, h_num, min_depth: float = 1e-9) -> float:
    """Mean percentage error [%] over points with h^ref > min_depth (see :func:`mpe_details`)."""
    return mpe_details(h_ref, h_num, min_depth)[0]


def stations(x_min: float, x_max: float, n: int = 1000) -> np.ndarray:
    """n cell-centred stations x_min + (i + ½)(x_max − x_min)/n [m], i = 0 … n−1."""
    if n < 1 or not x_max > x_min:
        raise ValueError(f"need n ≥ 1 and x_max > x_min, got n={n}, x_min={x_min}, x_max={x_max}")
    return x_min + (np.arange(n) + 0.5) * ((x_max - x_min) / n)


def sample_reference(x_ref, h_ref, x_stations) -> np.ndarray:
    """Reference h [m] linearly interpolated at the stations [m]; ValueError if any lies outside x_ref."""
    x_ref = np.asarray(x_ref, dtype=np.float64)
    h_ref = np.asarray(h_ref, dtype=np.float64)
    xs = np.asarray(x_stations, dtype=np.float64)
    if x_ref.shape != h_ref.shape or x_ref.ndim != 1 or x_ref.size < 2:
        raise ValueError("x_ref and h_ref must be 1-D arrays of the same length (≥ 2)")
    order = np.argsort(x_ref, kind="stable")
    x_ref, h_ref = x_ref[order], h_ref[order]
    if np.any(np.diff(x_ref) <= 0):
        raise ValueError("x_ref has repeated x values")
    tol = 1e-9 * max(1.0, abs(x_ref[0]), abs(x_ref[-1]))
    outside = (xs < x_ref[0] - tol) | (xs > x_ref[-1] + tol)
    if np.any(outside):
        raise ValueError(
            f"{int(outside.sum())} stations lie outside the reference range [{x_ref[0]}, {x_ref[-1]}] m "
            f"(stations span [{xs.min()}, {xs.max()}] m)"
        )
    return np.interp(xs, x_ref, h_ref)
