"""Variable time step: force and CFL/viscous criteria with Courant number C (study eq. 16), and the
diffusion limit of physical viscosity (Morris et al. 1997)."""

from __future__ import annotations

import math


def cfl_time_step(h: float, c0: float, speed: float, cfl: float) -> float:
    """CFL/viscous branch C·h/(c0 + speed) [s]; h [m], c0 and speed [m/s] (speed: max|h v·r/(r²+η²)|
    during a run, the expected maximum flow speed for an estimate before it)."""
    return cfl * (h / (c0 + speed))


def viscous_time_step(h: float, nu: float) -> float:
    """Δt_ν = 0.125 h²/ν [s], the explicit-diffusion limit of a viscosity ν [m²/s] (Morris, Fox & Zhu 1997,
    J. Comput. Phys. 136, eq. 29; as in Lo & Shao 2002); not scaled by the Courant number."""
    return 0.125 * h * h / nu


#: the limits of :func:`time_step_limits`, in its order, and the cap (an output time or t_end)
LIMIT_NAMES = ("force", "acoustic", "viscous", "cap")


def time_step_limits(h: float, c0: float, acc_max: float, visc_max: float, cfl: float,
                     nu_max: float = 0.0) -> tuple[float, float, float]:
    """(C·Δt_f, C·Δt_cv, Δt_ν) [s], the three limits of :func:`variable_time_step` (∞ where one does not apply)."""
    dt_f = cfl * math.sqrt(h / acc_max) if acc_max > 0.0 else math.inf
    dt_nu = viscous_time_step(h, nu_max) if nu_max > 0.0 else math.inf
    return dt_f, cfl_time_step(h, c0, visc_max, cfl), dt_nu


def variable_time_step(h: float, c0: float, acc_max: float, visc_max: float, cfl: float,
                       nu_max: float = 0.0) -> float:
    """Δt = min(C · min(Δt_f, Δt_cv), Δt_ν) [s]: Δt_f = √(h/max|a|), Δt_cv = h/(c0 + max|h v·r/(r²+η²)|),
    and with physical viscosity (``nu_max`` = ν0 + max ν_t > 0) Δt_ν = 0.125 h²/ν_max; with artificial
    viscosity (``nu_max`` = 0) Δt is the study's eq. (16) unchanged."""
    return min(time_step_limits(h, c0, acc_max, visc_max, cfl, nu_max))


class TimeStepStats:
    """Which limit set each step's Δt, and the Δt taken [s], over a run (summary.json ``time_step``)."""

    def __init__(self):
        self.counts = dict.fromkeys(LIMIT_NAMES, 0)
        self.dt_sum_s = 0.0
        self.steps = 0
        self.dt_min_limit_s = math.inf  #: the shortest step a limit set (the capped steps to land on an output time left out)
        self.dt_max_limit_s = 0.0

    def record(self, limits: tuple[float, float, float], dt_cap: float) -> float:
        """The step min(limits…, dt_cap) [s], counted under the limit that set it."""
        dt = min(limits)
        name = LIMIT_NAMES[limits.index(dt)]
        if dt_cap < dt:
            dt, name = dt_cap, "cap"
        else:
            self.dt_min_limit_s = min(self.dt_min_limit_s, dt)
            self.dt_max_limit_s = max(self.dt_max_limit_s, dt)
        self.counts[name] += 1
        self.dt_sum_s += dt
        self.steps += 1
        return dt

    def report(self) -> dict:
        n = max(self.steps, 1)
        return {"steps_set_by": dict(self.counts), "share_set_by": {k: v / n for k, v in self.counts.items()},
                "dt_mean_s": self.dt_sum_s / n,
                "dt_min_limit_s": self.dt_min_limit_s if math.isfinite(self.dt_min_limit_s) else 0.0,
                "dt_max_limit_s": self.dt_max_limit_s}
