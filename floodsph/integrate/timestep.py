"""Variable time step: force and CFL/viscous criteria with Courant number C (study eq. 16)."""

from __future__ import annotations

import math


def variable_time_step(h: float, c0: float, acc_max: float, visc_max: float, cfl: float) -> float:
    """Δt = C · min(Δt_f, Δt_cv) [s]: Δt_f = √(h/max|a|), Δt_cv = h/(c0 + max|h v·r/(r²+η²)|)."""
    dt_f = math.sqrt(h / acc_max) if acc_max > 0.0 else math.inf
    dt_cv = h / (c0 + visc_max)
    return cfl * min(dt_f, dt_cv)
