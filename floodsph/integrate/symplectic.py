"""Symplectic predictor–corrector (study eqs. 13–15): the only code that advances the state."""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..particles import KIND_BUFFER, KIND_FLUID, KIND_WALL
from ..physics.viscosity import sps_width
from ..profiling import NULL_TIMER
from .timestep import TimeStepStats, time_step_limits


@njit(parallel=True, fastmath=True, cache=True)
def predictor(pos, vel, rho, acc, drho, kind, n, dt, rho0, pos_h, vel_h, rho_h, wall_continuity) -> float:
    """Half step, eq. (13): r½ = r + ½Δt v, v½ = v + ½Δt a, ρ½ = ρ + ½Δt ρ̇.

    Walls stay fixed; with ``wall_continuity`` (DBC) their ρ evolves, floored at ρ0, else (mDBC) it
    keeps the value set at the step start. Buffer particles move with their assigned velocity.
    Returns the largest displacement |r½ − r| [m] (whether the pairs of the step start still hold,
    physics.forces.RateEvaluator.can_reuse).
    """
    moved2 = 0.0
    for a in prange(n):
        predict_particle(a, pos, vel, rho, acc, drho, kind, dt, rho0, pos_h, vel_h, rho_h, wall_continuity)
        s = 0.0
        for k in range(pos.shape[1]):
            s += (pos_h[a, k] - pos[a, k]) ** 2
        moved2 = max(moved2, s)
    return np.sqrt(moved2)


@njit(inline="always", cache=True)
def predict_particle(a, pos, vel, rho, acc, drho, kind, dt, rho0, pos_h, vel_h, rho_h, wall_continuity):
    """Row ``a`` of :func:`predictor`, eq. (13) (written once for the CPU loop and the CUDA kernel)."""
    dim = pos.shape[1]
    half = 0.5 * dt
    ka = kind[a]
    if ka == KIND_FLUID:
        for k in range(dim):
            pos_h[a, k] = pos[a, k] + half * vel[a, k]
            vel_h[a, k] = vel[a, k] + half * acc[a, k]
        rho_h[a] = rho[a] + half * drho[a]
    elif ka == KIND_WALL:
        for k in range(dim):
            pos_h[a, k] = pos[a, k]
            vel_h[a, k] = vel[a, k]
        rho_h[a] = max(rho[a] + half * drho[a], rho0) if wall_continuity else rho[a]
    else:
        for k in range(dim):
            pos_h[a, k] = pos[a, k] + half * vel[a, k]
            vel_h[a, k] = vel[a, k]
        rho_h[a] = rho[a]


@njit(parallel=True, fastmath=True, cache=True)
def corrector(pos, vel, rho, acc_h, drho_h, rho_h, kind, n, dt, rho0, wall_continuity):
    """Full step, eqs. (14)–(15): v¹ = v + Δt a½, r¹ = r + ½Δt (v + v¹), ρ¹ = ρ (2 − ε)/(2 + ε)
    with ε = −(ρ̇½/ρ½) Δt. Walls: density only, floored at ρ0, and only with ``wall_continuity``
    (DBC; mDBC walls keep the density set at the step start); buffers: r¹ = r + Δt v."""
    for a in prange(n):
        correct_particle(a, pos, vel, rho, acc_h, drho_h, rho_h, kind, dt, rho0, wall_continuity)


@njit(inline="always", cache=True)
def correct_particle(a, pos, vel, rho, acc_h, drho_h, rho_h, kind, dt, rho0, wall_continuity):
    """Row ``a`` of :func:`corrector`, eqs. (14)–(15) (written once for the CPU loop and the CUDA kernel)."""
    dim = pos.shape[1]
    ka = kind[a]
    if ka == KIND_FLUID or (ka == KIND_WALL and wall_continuity):
        eps = -(drho_h[a] / rho_h[a]) * dt
        rho_new = rho[a] * (2.0 - eps) / (2.0 + eps)
        if ka == KIND_WALL:
            rho[a] = max(rho_new, rho0)
            return
        rho[a] = rho_new
        for k in range(dim):
            v_new = vel[a, k] + dt * acc_h[a, k]
            pos[a, k] += 0.5 * dt * (vel[a, k] + v_new)
            vel[a, k] = v_new
    elif ka == KIND_BUFFER:
        for k in range(dim):
            pos[a, k] += dt * vel[a, k]


class StepWork:
    """Work arrays of one step, sized to the particle capacity and reused every step.

    ``sps``: also the SPS stress τ/ρ² per particle (physics.viscosity = "laminar_sps", viscosity.py);
    otherwise ``sps_tau`` is an empty array that no kernel reads. ``sps_nu_t_max`` is max ν_t [m²/s] of
    the last rate evaluation (0 without SPS).
    """

    def __init__(self, capacity: int, dim: int, sps: bool = False):
        self.pos_h = np.zeros((capacity, dim))
        self.vel_h = np.zeros((capacity, dim))
        self.rho_h = np.zeros(capacity)
        self.acc = np.zeros((capacity, dim))
        self.drho = np.zeros(capacity)
        self.visc_max = np.zeros(capacity)
        self.press = np.zeros(capacity)
        self.sound = np.zeros(capacity)
        self.prr = np.zeros(capacity)
        self.vol = np.zeros(capacity)
        self.sps_tau = np.zeros((capacity if sps else 0, sps_width(dim)))
        self.sps_nu_t_max = 0.0

    @property
    def capacity(self) -> int:
        return self.drho.size

    def arrays(self) -> list[np.ndarray]:
        """Every particle-sized array of the step (for memory accounting, budget.py)."""
        return [self.pos_h, self.vel_h, self.rho_h, self.acc, self.drho, self.visc_max, self.press, self.sound,
                self.prr, self.vol, self.sps_tau]


def viscous_nu_max(constants, work) -> float:
    """ν_max [m²/s] of the viscous time-step limit Δt_ν (timestep.py): 0 with artificial viscosity (no limit),
    ν0 with "laminar", ν0 + max ν_t of the last rate evaluation with "laminar_sps" (``work.sps_nu_t_max``:
    a StepWork's, or the CUDA backend's stepper's)."""
    if constants.viscosity == "artificial":
        return 0.0
    return constants.nu + work.sps_nu_t_max


class SymplecticIntegrator:
    """Advances a sorted ParticleSet by one variable step: rates at n → Δt → predictor → rates at
    n+½ → corrector. ``rates`` is a :class:`floodsph.physics.forces.RateEvaluator`.
    ``wall_continuity``: wall densities evolve by continuity (DBC, default); False for mDBC walls,
    whose density is set from their ghost nodes before the step and held through it."""

    def __init__(self, constants, rates, wall_continuity: bool = True):
        self.constants = constants
        self.rates = rates
        self.wall_continuity = bool(wall_continuity)
        self.work: StepWork | None = None
        self.timer = NULL_TIMER  #: a floodsph.profiling.PhaseTimer for ``run --profile``
        self.dt_stats = TimeStepStats()  #: which limit set each step (summary.json "time_step")

    def _ensure_work(self, particles) -> StepWork:
        if self.work is None or self.work.capacity < particles.capacity:
            self.work = StepWork(particles.capacity, particles.dim, sps=self.constants.viscosity == "laminar_sps")
        return self.work

    def step(self, particles, cell_list, dt_cap: float) -> float:
        """One step of at most ``dt_cap`` seconds on particles already sorted by ``cell_list``."""
        c = self.constants
        w = self._ensure_work(particles)
        n = particles.n
        timer = self.timer
        # rates at time n (eqs. 6–12) and the variable step (eq. 16); the pair loop records its candidates
        self.rates.evaluate(particles.pos, particles.vel, particles.rho, particles, cell_list, w, neighbours="record")
        with timer.phase("time_step"):
            acc_max, visc_max = self.rates.limits(w, particles)
            limits = time_step_limits(c.h, c.c0, acc_max, visc_max, c.cfl, viscous_nu_max(c, w))
            dt = self.dt_stats.record(limits, dt_cap)  # eq. (16): min(limits…, dt_cap)
        # predictor, eq. (13)
        with timer.phase("update"):
            moved = predictor(particles.pos, particles.vel, particles.rho, w.acc, w.drho, particles.kind, n, dt,
                              c.rho0, w.pos_h, w.vel_h, w.rho_h, self.wall_continuity)
        # rates at n+½ on the same cell list, from the recorded candidates where none can be missing
        reuse = self.rates.can_reuse(cell_list, n, moved)
        self.rates.evaluate(w.pos_h, w.vel_h, w.rho_h, particles, cell_list, w, neighbours="reuse" if reuse else "walk")
        # corrector, eqs. (14)–(15)
        with timer.phase("update"):
            corrector(particles.pos, particles.vel, particles.rho, w.acc, w.drho, w.rho_h, particles.kind,
                      n, dt, c.rho0, self.wall_continuity)
        return dt
