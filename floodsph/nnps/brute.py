"""O(N²) neighbour search: the reference the cell list is tested against."""

from __future__ import annotations

import numpy as np


def brute_force_pairs(pos: np.ndarray, radius: float) -> set[tuple[int, int]]:
    """All ordered pairs (a, b), a ≠ b, with |x_a − x_b| < radius."""
    d2 = ((pos[:, None, :] - pos[None, :, :]) ** 2).sum(axis=-1)
    a, b = np.nonzero(d2 < radius * radius)
    return {(int(i), int(j)) for i, j in zip(a, b) if i != j}
