"""build_case: turn a validated CaseConfig into the initial ParticleSet and resolved PhysicsConstants."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from floodsph.case import geometry as geo
from floodsph.config.errors import CaseConfigError
from floodsph.config.schema import CaseConfig, FluidBox, WallBox
from floodsph.particles import KIND_FLUID, KIND_WALL, ParticleSet
from floodsph.physics.constants import PhysicsConstants, smoothing_length, sound_speed


@dataclass
class Case:
    """A case ready to run: its config, initial particles, constants, domain box [m] and the largest
    initial water depth ``depth_max`` [m] (used for the automatic sound speed)."""

    config: CaseConfig
    particles: ParticleSet
    constants: PhysicsConstants
    domain_min: np.ndarray
    domain_max: np.ndarray
    depth_max: float


def fluid_positions(cfg: CaseConfig, i: int) -> np.ndarray:
    """Initial positions [m] of fluid block ``i``."""
    f, dx = cfg.fluid[i], cfg.particles.dx
    if isinstance(f, FluidBox):
        return geo.box_lattice(f.min, f.max, dx)
    return geo.polygon_fill(f.vertices, cfg.domain.min, dx)


def wall_positions(cfg: CaseConfig, j: int) -> np.ndarray:
    """Particle positions [m] of wall ``j`` (before removing points shared with other walls)."""
    w, dx, layers = cfg.wall[j], cfg.particles.dx, cfg.wall_layers(j)
    if isinstance(w, WallBox):
        return geo.box_wall(w.min, w.max, dx, layers, w.open_top)
    return geo.segment_wall(w.start, w.end, w.normal, dx, layers)


def _in_region(cfg: CaseConfig, i: int, pos: np.ndarray) -> np.ndarray:
    """Mask of points strictly inside fluid block ``i``'s region."""
    f = cfg.fluid[i]
    if isinstance(f, FluidBox):
        return geo.inside_box(pos, f.min, f.max, -geo.TOL * cfg.particles.dx)
    return geo.in_polygon(pos, f.vertices)


def _in_wall(cfg: CaseConfig, j: int, pos: np.ndarray) -> np.ndarray:
    """Mask of points inside wall ``j``'s solid band."""
    w, dx = cfg.wall[j], cfg.particles.dx
    band = cfg.wall_layers(j) * dx
    if isinstance(w, WallBox):
        return geo.in_box_wall_band(pos, w.min, w.max, band, w.open_top, dx)
    return geo.in_segment_band(pos, w.start, w.end, w.normal, band, dx)


def _check(cfg: CaseConfig, fluids: list[np.ndarray], walls: list[np.ndarray]) -> None:
    """Geometry checks on the generated particles; all problems raised as one CaseConfigError."""
    lo, hi, dx = cfg.domain.min, cfg.domain.max, cfg.particles.dx
    tol, problems = geo.TOL * dx, []
    dom = f"[{', '.join(f'{c:g}' for c in lo)}]–[{', '.join(f'{c:g}' for c in hi)}]"
    for i, pos in enumerate(fluids):
        if len(pos) == 0:
            problems.append((f"fluid[{i}]", f"generates no particles (smaller than dx = {dx:g} m)"))
        elif not geo.inside_box(pos, lo, hi, tol).all():
            problems.append((f"fluid[{i}]", f"lies outside the domain {dom}"))
        for k in range(i):
            if _in_region(cfg, k, pos).any() or _in_region(cfg, i, fluids[k]).any():
                problems.append((f"fluid[{i}]", f"overlaps fluid[{k}]"))
        for j in range(len(walls)):
            if _in_wall(cfg, j, pos).any():
                problems.append((f"fluid[{i}]", f"overlaps wall[{j}]"))
    for j, pos in enumerate(walls):
        if not geo.inside_box(pos, lo, hi, tol).all():
            problems.append((f"wall[{j}]", f"has particles outside the domain {dom}; the domain must include "
                             f"the {cfg.wall_layers(j)} wall layers"))
    if problems:
        raise CaseConfigError(problems)


def build_case(cfg: CaseConfig) -> Case:
    """Generate and check the particles of ``cfg`` and resolve the physics constants.

    Fluid blocks come first (in file order), then the wall particles (duplicates shared by
    overlapping walls removed). Every particle has mass ρ0·dx^dim; walls start at rest, with the hydrostatic density of the
    water column nearest to them (ρ0 where there is none).
    """
    dim, dx, ph = cfg.dim, cfg.particles.dx, cfg.physics
    fluids = [fluid_positions(cfg, i) for i in range(len(cfg.fluid))]
    walls = [wall_positions(cfg, j) for j in range(len(cfg.wall))]
    _check(cfg, fluids, walls)

    fluid_pos = np.concatenate(fluids)
    z = fluid_pos[:, -1]
    depth_max = float(z.max() - z.min() + dx)
    gravity = tuple(float(c) for c in ph.gravity)
    g = math.sqrt(sum(c * c for c in gravity))
    c0 = ph.c0 if ph.c0 is not None else sound_speed(ph.coef_sound, g, depth_max, ph.speed_max)
    h = smoothing_length(dx, dim, ph.coef_h)
    const = PhysicsConstants(dim, dx, h, ph.rho0, ph.gamma, c0, ph.alpha, gravity,
                             ph.density_diffusion, ph.delta, cfg.time.cfl)

    rho_f, vel_f, level_f = [], [], []
    for f, pos in zip(cfg.fluid, fluids):
        if f.hydrostatic:
            z_top = f.max[-1] if isinstance(f, FluidBox) else f.bounds()[1][-1]
            rho_f.append(geo.hydrostatic_density(pos[:, -1], z_top, ph.rho0, -gravity[-1], const.B, ph.gamma))
            level_f.append(np.full(len(pos), z_top))
        else:
            rho_f.append(np.full(len(pos), ph.rho0))
            level_f.append(np.full(len(pos), -np.inf))
        vel_f.append(np.tile(np.asarray(f.velocity, float), (len(pos), 1)))

    wall_pos = np.concatenate(walls) if walls else np.zeros((0, dim))
    wall_pos = wall_pos[geo.unique_points(wall_pos, dx)]
    # walls start in equilibrium with the water beside/above them (less start-up sloshing):
    # hydrostatic density under the level of the nearest fluid column within the wall thickness
    reach = max((cfg.wall_layers(j) for j in range(len(cfg.wall))), default=0) + 1
    level_w = geo.water_level_above(wall_pos, fluid_pos, np.concatenate(level_f), dx, reach)
    rho_w = np.full(len(wall_pos), ph.rho0)
    wet = np.isfinite(level_w) & (wall_pos[:, -1] < level_w)
    rho_w[wet] = geo.hydrostatic_density(wall_pos[wet, -1], level_w[wet], ph.rho0, -gravity[-1], const.B, ph.gamma)
    nf, nw = len(fluid_pos), len(wall_pos)
    particles = ParticleSet.from_arrays(
        pos=np.concatenate([fluid_pos, wall_pos]),
        kind=np.concatenate([np.full(nf, KIND_FLUID, np.int8), np.full(nw, KIND_WALL, np.int8)]),
        mass=np.full(nf + nw, ph.rho0 * dx**dim),
        rho=np.concatenate(rho_f + [rho_w]),
        vel=np.concatenate(vel_f + [np.zeros((nw, dim))]),
        capacity=nf + nw,
    )
    return Case(cfg, particles, const, np.asarray(cfg.domain.min, float), np.asarray(cfg.domain.max, float),
                depth_max)
