"""Run health: NaN / density-bound / out-of-domain detection with a readable diagnosis, and mass balance."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit, prange

from .particles import KIND_DEAD, KIND_FLUID, KIND_NAMES

PROBLEM_NONE = 0
PROBLEM_NAN = 1
PROBLEM_DENSITY_LOW = 2
PROBLEM_DENSITY_HIGH = 3
PROBLEM_OUTSIDE = 4

PROBLEM_TEXT = {
    PROBLEM_NAN: "non-finite position, velocity or density",
    PROBLEM_DENSITY_LOW: "density below {lo:g} kg/m³",
    PROBLEM_DENSITY_HIGH: "density above {hi:g} kg/m³",
    PROBLEM_OUTSIDE: "position outside the domain",
}


@njit(parallel=True, cache=True)
def classify_particles(pos, vel, rho, kind, mass, n, lo, hi, rho_lo, rho_hi, remove, problem):
    """problem[a] = the first failing check of particle a (0 if healthy), in one pass over the particles.

    Dead slots are skipped; NaN is checked for every other kind (position, velocity, density);
    density bounds [rho_lo, rho_hi] for fluid only; the domain box [lo, hi] for every kind.
    With ``remove`` (domain.on_exit = "remove"), a fluid particle whose position and density are finite
    but which lies outside the box or the density bounds (spray that lost its neighbours) is marked
    dead instead (compacted at the next sort) and does not fail.
    Returns (count failing, count removed outside the box, count removed out of the density bounds,
    removed mass [kg/m in 2D]).
    """
    bad = 0
    n_outside = 0
    n_density = 0
    removed = 0.0
    for a in prange(n):
        code, why = classify_particle(a, pos, vel, rho, kind, lo, hi, rho_lo, rho_hi, remove)
        problem[a] = code
        if code != PROBLEM_NONE:
            bad += 1
        if why == REMOVED_OUTSIDE:
            n_outside += 1
        if why == REMOVED_DENSITY:
            n_density += 1
        if why != REMOVED_NONE:
            removed += mass[a]
    return bad, n_outside, n_density, removed


#: why :func:`classify_particle` removed a particle
REMOVED_NONE = 0
REMOVED_OUTSIDE = 1
REMOVED_DENSITY = 2


@njit(inline="always", cache=True)
def classify_particle(a, pos, vel, rho, kind, lo, hi, rho_lo, rho_hi, remove):
    """(problem code, REMOVED_*) of particle ``a`` by the rules of :func:`classify_particles`; a removed
    particle is marked dead here. Written once for the CPU loop and the CUDA kernel."""
    if kind[a] == KIND_DEAD:
        return PROBLEM_NONE, REMOVED_NONE
    ok = math.isfinite(rho[a])
    outside = False
    for k in range(pos.shape[1]):
        ok = ok and math.isfinite(pos[a, k]) and math.isfinite(vel[a, k])
        outside = outside or pos[a, k] < lo[k] or pos[a, k] > hi[k]
    code = PROBLEM_NONE
    if not ok:
        code = PROBLEM_NAN
    elif kind[a] == KIND_FLUID and rho[a] < rho_lo:
        code = PROBLEM_DENSITY_LOW
    elif kind[a] == KIND_FLUID and rho[a] > rho_hi:
        code = PROBLEM_DENSITY_HIGH
    elif outside:
        code = PROBLEM_OUTSIDE
    if remove and code != PROBLEM_NONE and code != PROBLEM_NAN and kind[a] == KIND_FLUID:
        kind[a] = KIND_DEAD
        return PROBLEM_NONE, REMOVED_OUTSIDE if outside else REMOVED_DENSITY
    return code, REMOVED_NONE


@dataclass
class Instability:
    """What went wrong, where and when; ``str()`` is the message shown to the user."""

    time: float
    step: int
    count: int
    problem: str
    examples: list[dict]

    def __str__(self) -> str:
        lines = [f"run became unstable at t = {self.time:.6g} s (step {self.step}): "
                 f"{self.count} particle(s) with {self.problem}"]
        for e in self.examples:
            where = ", ".join(f"{c:.4g}" for c in e["position_m"])
            speed = e["speed_ms"]
            lines.append(f"  {e['kind']} particle id {e['id']} at ({where}) m: density {e['density_kgm3']:.6g} kg/m³, "
                         f"speed {speed:.4g} m/s")
        return "\n".join(lines)


class HealthCheck:
    """Checks the state after each step; bounds are [0.5 ρ0, 1.5 ρ0] for fluid density."""

    def __init__(self, domain_min, domain_max, rho0: float, capacity: int):
        self.lo = np.asarray(domain_min, dtype=float)
        self.hi = np.asarray(domain_max, dtype=float)
        self.rho_lo = 0.5 * rho0
        self.rho_hi = 1.5 * rho0
        self._problem = np.zeros(capacity, dtype=np.int8)
        self.removed = (0, 0, 0.0)  #: what the last check removed (see :meth:`check`)

    def work_arrays(self) -> list[np.ndarray]:
        """The particle-sized work arrays this check holds (for memory accounting)."""
        return [self._problem]

    def check(self, particles, time: float, step: int, remove: bool = False, max_examples: int = 5) -> Instability | None:
        """None if healthy, else an :class:`Instability` describing the worst offence. With ``remove``
        (domain.on_exit = "remove"), fluid outside the box or the density bounds is removed first
        (:func:`classify_particles`), and :attr:`removed` says how much: (count outside the box,
        count out of the density bounds, mass [kg/m in 2D])."""
        if self._problem.size < particles.capacity:
            self._problem = np.zeros(particles.capacity, dtype=np.int8)
        n = particles.n
        bad, n_out, n_rho, mass = classify_particles(particles.pos, particles.vel, particles.rho, particles.kind,
                                                     particles.mass, n, self.lo, self.hi, self.rho_lo, self.rho_hi,
                                                     remove, self._problem)
        self.removed = (int(n_out), int(n_rho), float(mass))
        if bad == 0:
            return None
        codes = self._problem[:n]
        code = int(codes[codes > 0].min())
        idx = np.flatnonzero(codes == code)
        examples = []
        for a in idx[:max_examples]:
            examples.append({
                "id": int(particles.ident[a]),
                "kind": KIND_NAMES.get(int(particles.kind[a]), "?"),
                "position_m": [float(v) for v in particles.pos[a]],
                "density_kgm3": float(particles.rho[a]),
                "speed_ms": float(np.linalg.norm(particles.vel[a])),
            })
        text = PROBLEM_TEXT[code].format(lo=self.rho_lo, hi=self.rho_hi)
        return Instability(time=time, step=step, count=int(idx.size), problem=text, examples=examples)


#: Mach number above which the weakly compressible model is no longer weakly compressible
MACH_SUSPECT = 0.3


def likely_causes(instability: Instability, particles, c0: float, dx: float, cfl: float,
                  dt_min_s: float, dt_max_s: float) -> list[str]:
    """Readable guesses at why a run failed, from the state at the failure (``particles``), the
    sound speed ``c0`` [m/s], the spacing ``dx`` [m], the Courant number and the step range [s]."""
    n = particles.n
    kind = particles.kind[:n]
    fluid = kind == KIND_FLUID
    out = []
    speed = np.sqrt(np.einsum("ij,ij->i", particles.vel[:n], particles.vel[:n]))
    finite = np.isfinite(speed) & fluid
    v_max = float(speed[finite].max()) if finite.any() else 0.0
    if v_max > MACH_SUSPECT * c0:
        out.append(f"the flow reached {v_max:.3g} m/s, Mach {v_max / c0:.2f} against c0 = {c0:.4g} m/s: raise "
                   "physics.c0 (or physics.coef_sound, or physics.speed_max for a fast inflow) so that c0 is at "
                   "least 10 times the largest speed")
    if instability.step <= 5:
        out.append(f"it failed in step {instability.step}: the initial state is inconsistent — check that fluid "
                   "blocks do not overlap walls, and that initial and inflow velocities are well below c0")
    if dt_max_s > 0 and dt_min_s < 1e-3 * dt_max_s:
        out.append(f"the time step collapsed from {dt_max_s:.3g} s to {dt_min_s:.3g} s before the failure "
                   "(forces blowing up locally): particles were squeezed together, usually against a wall")
    walls = particles.pos[:n][kind != KIND_FLUID]
    near_wall = 0
    if walls.size:
        for e in instability.examples:
            p = np.asarray(e["position_m"])
            if np.all(np.isfinite(p)) and np.min(np.linalg.norm(walls - p, axis=1)) < 0.5 * dx:
                near_wall += 1
    if instability.problem.startswith("position outside"):
        out.append("particles left the domain: if they passed through a wall, give the wall at least "
                   "ceil(2h/dx) layers and lower time.cfl; if they splashed over it, enlarge [domain], or set "
                   'domain.on_exit = "remove" to let spilt water leave (it is booked in the mass balance)')
    elif instability.problem.startswith("density"):
        out.append("the fluid density left [0.5, 1.5] ρ0: pressure waves too strong for c0, or particles "
                   f"pushed into a wall; lower time.cfl (now {cfl:g}) or add density diffusion "
                   '(physics.density_diffusion = "fourtakas")')
    elif instability.problem.startswith("non-finite"):
        out.append(f"a value became non-finite: usually a time step too long for the forces — lower time.cfl "
                   f"(now {cfl:g})")
    if near_wall:
        out.append(f"{near_wall} of the particles shown lie within dx/2 of a wall particle: they were pushed "
                   "into a wall (too few wall layers, too high an impact speed for c0, or too long a time step)")
    return out
