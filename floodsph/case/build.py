"""build_case: turn a validated CaseConfig into the initial ParticleSet and resolved PhysicsConstants, going over
its shapes (case/shapes/) and open boundaries (case/buffers.py)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from floodsph.case import geometry as geo
from floodsph.case import shapes
from floodsph.case.buffers import buffer_positions, in_buffer, zone_front_point, zone_geometry, zone_plane
from floodsph.case.shapes import FluidShape, WallShape
from floodsph.config import consistency
from floodsph.config.errors import CaseConfigError
from floodsph.config.schema import (
    CaseConfig,
    DensityHydrostatic,
    DensityImposed,
    DensityPressure,
    VelocityFlowRate,
    zone_normal_problem,
)
from floodsph.particles import KIND_BUFFER, KIND_FLUID, KIND_WALL, ParticleSet
from floodsph.physics.constants import PhysicsConstants, smoothing_length, sound_speed
from floodsph.physics.eos import hydrostatic_density, tait_density
from floodsph.physics.mdbc import WallGhosts
from floodsph.physics.zones import (
    DENSITY_EXTRAPOLATED,
    DENSITY_HYDROSTATIC,
    DENSITY_IMPOSED,
    SHAPE_DISK,
    SHAPE_SEGMENT,
    VELOCITY_EXTRAPOLATED,
    VELOCITY_IMPOSED,
    OpenBoundaryZone,
)

#: spare particle slots allocated beyond the initial count when the case has open boundaries
#: (fraction of the initial count); the solver grows the arrays further if inflow needs more
CAPACITY_HEADROOM = 0.25
#: a wall particle closer than this × dx to one of an earlier wall is left out (3D joints)
JOIN_DISTANCE = 0.6
#: where a wall meets a terrain, a terrain particle this close (× dx) to one of the other wall's is a double and
#: is left out (the terrain is off the lattice vertically, so farther pairs are both needed)
DOUBLE_DISTANCE = 0.25


@dataclass
class Case:
    """A case ready to run: its config, initial particles, constants, domain box [m], the largest
    initial water depth ``depth_max`` [m] (used for the automatic sound speed) and the resolved
    open-boundary ``zones`` (index = the particles' ``zone`` value)."""

    config: CaseConfig
    particles: ParticleSet
    constants: PhysicsConstants
    domain_min: np.ndarray
    domain_max: np.ndarray
    depth_max: float
    zones: list[OpenBoundaryZone] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    wall_ghosts: WallGhosts | None = None  #: mDBC ghost nodes by particle id (None with DBC walls)
    #: by particle id: the index of the [[wall]] entry a wall particle belongs to, −1 for every other id
    wall_owner: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    #: by particle id: the index in ``part_names`` of the named part (a building of a footprint wall) a wall
    #: particle belongs to, −1 for every other id (WallShape.parts)
    wall_part: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    #: the named parts of every wall, "<wall name>/<value>", in wall order
    part_names: list[str] = field(default_factory=list)


def resolve_zone(cfg: CaseConfig, i: int, B: float, wave_speed: float = 0.0) -> OpenBoundaryZone:
    """The solver's view of open boundary ``i`` (velocity table, density mode and value), given the
    Tait stiffness ``B`` [Pa] of the run (for a pressure condition) and the wave speed [m/s] that
    carries a pressure change to the outlet (the pressure feedback's c_ref: √(g H_max), or c0 without
    gravity; on by default for an outlet with an imposed density and an extrapolated velocity)."""
    o, ph, dim = cfg.open_boundary[i], cfg.physics, cfg.dim
    origin, tangent, normal, length, layers, width = zone_geometry(cfg, i)
    shape, t2, half_a, half_b = zone_plane(cfg, i)
    rows = o.velocity_rows()
    columns = None
    if shape != SHAPE_SEGMENT:  # 3D: the buffer's columns, one lattice layer moved up onto the plane
        dx = cfg.particles.dx
        columns = geo.plane_lattice(origin, tangent, t2, normal, half_a, half_b, shape == SHAPE_DISK, dx, 1)
        columns = columns + 0.5 * dx * np.asarray(normal, float)
        if isinstance(o.velocity, VelocityFlowRate):  # the speed that carries q over the lattice's own area
            rows = [[0.0, *(c * o.measure / (len(columns) * dx**2) for c in rows[0][1:])]]
    if rows is None:
        vmode, table = VELOCITY_EXTRAPOLATED, np.zeros((1, 1 + dim))
    else:
        vmode, table = VELOCITY_IMPOSED, np.asarray(rows, float)
    dens, value, level = o.density, ph.rho0, 0.0
    if isinstance(dens, DensityImposed):
        dmode, value = DENSITY_IMPOSED, float(dens.value if dens.value is not None else ph.rho0)
    elif isinstance(dens, DensityPressure):
        if dens.value <= -B:
            raise CaseConfigError([(f"open_boundary[{i}].density.value", f"{dens.value:g} Pa is not above -B = "
                                    f"{-B:g} Pa (the Tait EOS has no density for it)")])
        dmode, value = DENSITY_IMPOSED, float(tait_density(float(dens.value), ph.rho0, B, ph.gamma))
    elif isinstance(dens, DensityHydrostatic):
        dmode, level = DENSITY_HYDROSTATIC, float(dens.water_level)
    else:
        dmode = DENSITY_EXTRAPOLATED
    feedback = (o.kind == "outlet" and vmode == VELOCITY_EXTRAPOLATED and dmode != DENSITY_EXTRAPOLATED
                and getattr(o.velocity, "pressure_feedback", None) is not False)
    return OpenBoundaryZone(index=i, name=o.name, is_inlet=o.kind != "outlet", origin=origin, tangent=tangent,
                            normal=normal, length=length, layers=layers, width=width, tracer=cfg.zone_tracer(i),
                            velocity_mode=vmode, velocity_table=table, density_mode=dmode,
                            density_value=float(value), water_level=level,
                            feedback_speed=float(wave_speed) if feedback else 0.0, kind=o.kind,
                            shape=shape, tangent2=t2, half_a=half_a, half_b=half_b, columns=columns)


def _in_wall(walls: list[WallShape], j: int, pos: np.ndarray) -> np.ndarray:
    """Mask of points inside wall ``j``'s solid band; a shell's band stops where another shell's interior begins."""
    inside = walls[j].band_mask(pos)
    if walls[j].shell:
        for k, other in enumerate(walls):
            if k != j and other.shell:
                inside &= ~other.interior_mask(pos)
    return inside


def _wall_parts(wall_shapes: list[WallShape], pos: np.ndarray, owner: np.ndarray) -> tuple[np.ndarray, list[str]]:
    """(part index of each wall particle ``pos`` into the names, −1: none; every wall's part names, in wall
    order): :meth:`WallShape.parts` of each wall over its particles (``owner``: their wall's index)."""
    part = np.full(len(pos), -1, np.int64)
    names: list[str] = []
    for j, w in enumerate(wall_shapes):
        mine = np.flatnonzero(owner == j)
        own_names, index = w.parts(pos[mine])
        part[mine] = np.where(index >= 0, index + len(names), -1)
        names += own_names
    return part, names


def _check(cfg: CaseConfig, fluid_shapes: list[FluidShape], wall_shapes: list[WallShape], fluids: list[np.ndarray],
           walls: list[np.ndarray], buffers: list[np.ndarray] = ()) -> None:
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
            if fluid_shapes[k].inside(pos).any() or fluid_shapes[i].inside(fluids[k]).any():
                problems.append((f"fluid[{i}]", f"overlaps fluid[{k}]"))
        for j in range(len(walls)):
            if _in_wall(wall_shapes, j, pos).any():
                problems.append((f"fluid[{i}]", f"overlaps wall[{j}]"))
    for j, pos in enumerate(walls):
        if not geo.inside_box(pos, lo, hi, tol).all():
            problems.append((f"wall[{j}]", f"has particles outside the domain {dom}; the domain must include "
                             f"the {cfg.wall_layers(j)} wall layers"))
    for i, pos in enumerate(buffers):
        p = f"open_boundary[{i}]"
        front = zone_front_point(cfg.open_boundary[i], dx)
        for j in range(len(walls)):
            if _in_wall(wall_shapes, j, np.asarray([front], float))[0]:
                problems.append((f"{p}.normal", zone_normal_problem(cfg.open_boundary[i], front, f"inside wall[{j}]")))
        if not geo.inside_box(pos, lo, hi, tol).all():
            problems.append((p, f"has buffer particles outside the domain {dom}"))
        for k, fpos in enumerate(fluids):
            if fluid_shapes[k].inside(pos).any() or in_buffer(cfg, i, fpos).any():
                problems.append((p, f"buffer overlaps fluid[{k}]"))
        for j, wpos in enumerate(walls):
            if _in_wall(wall_shapes, j, pos).any() or in_buffer(cfg, i, wpos).any():
                problems.append((p, f"buffer overlaps wall[{j}]"))
        for k in range(i):
            if in_buffer(cfg, k, pos).any() or in_buffer(cfg, i, buffers[k]).any():
                problems.append((p, f"buffer overlaps open_boundary[{k}]"))
    if problems:
        raise CaseConfigError(problems)


def build_case(cfg: CaseConfig) -> Case:
    """Generate and check the particles of ``cfg`` and resolve the physics constants and open boundaries.

    Fluid blocks come first (in file order), then the wall particles (duplicates shared by
    overlapping walls removed, openings cut out), then the buffer particles of each open boundary
    (zone by zone, ``zone`` = its index, tracer 0). Every particle has mass ρ0 × its cell (dx^dim, or
    the exact-fill cell of its fluid box, ``FluidShape.spacing``, or its wall's, ``WallShape.volumes``); walls start
    at rest, with the hydrostatic density of the water column nearest to them (ρ0 where there is
    none). Buffer particles start with the zone's imposed velocity at t = 0 (zero if extrapolated)
    and its imposed density (extrapolated: hydrostatic under the water level above the zone's
    midpoint, ρ0 if there is no water there). The automatic sound speed counts the largest imposed
    open-boundary speed as an expected speed. With open boundaries the arrays get
    ``CAPACITY_HEADROOM`` (25 %) spare slots for inflow; without, capacity = particle count.
    """
    dim, dx, ph = cfg.dim, cfg.particles.dx, cfg.physics
    fluid_shapes, wall_shapes = shapes.fluid_shapes(cfg), shapes.wall_shapes(cfg)
    fluids = [f.positions() for f in fluid_shapes]
    walls = [w.positions() for w in wall_shapes]
    # where shells meet (a pipe entering a manhole shaft) each leaves out what lies in the other's interior
    shells = [j for j, w in enumerate(wall_shapes) if w.shell]
    for j in shells:
        for k in shells:
            if k != j:
                walls[j] = walls[j][~wall_shapes[k].interior_mask(walls[j])]
    buffers = [buffer_positions(cfg, i) for i in range(len(cfg.open_boundary))]
    _check(cfg, fluid_shapes, wall_shapes, fluids, walls, buffers)

    fluid_pos = np.concatenate(fluids) if fluids else np.zeros((0, dim))
    # deepest column: from the bottom of the lowest particle's cell to the top of the highest one's (0: a dry case)
    spacing_z = [f.spacing()[-1] for f in fluid_shapes]
    top = max((float(pos[:, -1].max()) + 0.5 * s for pos, s in zip(fluids, spacing_z) if len(pos)), default=0.0)
    bottom = min((float(pos[:, -1].min()) - 0.5 * s for pos, s in zip(fluids, spacing_z) if len(pos)), default=0.0)
    depth_max = top - bottom
    gravity = tuple(float(c) for c in ph.gravity)
    g = math.sqrt(sum(c * c for c in gravity))
    c0 = ph.c0 if ph.c0 is not None else sound_speed(ph.coef_sound, g, depth_max, cfg.speed_max())
    h = smoothing_length(dx, dim, ph.coef_h)
    const = PhysicsConstants(dim, dx, h, ph.rho0, ph.gamma, c0, ph.alpha, gravity,
                             ph.density_diffusion, ph.delta, cfg.time.cfl, ph.wall_viscosity, ph.viscosity, ph.nu,
                             ph.sps_smagorinsky, ph.sps_blin, ph.scheme)
    # the outlet feedback's wave speed: long gravity waves over the water depth, sound without gravity
    wave_speed = math.sqrt(g * depth_max) if g > 0.0 else c0
    zones = [resolve_zone(cfg, i, const.B, wave_speed) for i in range(len(cfg.open_boundary))]

    rho_f, vel_f, level_f = [], [], []
    for f, pos in zip(cfg.fluid, fluids):
        if f.hydrostatic:
            z_top = f.water_level if f.water_level is not None else f.top()
            rho_f.append(hydrostatic_density(z_top - pos[:, -1], ph.rho0, -gravity[-1], const.B, ph.gamma))
            level_f.append(np.full(len(pos), z_top))
        else:
            rho_f.append(np.full(len(pos), ph.rho0))
            level_f.append(np.full(len(pos), -np.inf))
        vel_f.append(np.tile(np.asarray(f.velocity, float), (len(pos), 1)))
    fluid_level = np.concatenate(level_f) if level_f else np.zeros(0)

    def hydrostatic_or_rho0(pos: np.ndarray, level: np.ndarray) -> np.ndarray:
        """Hydrostatic density below ``level`` (per point; NaN = no water), ρ0 elsewhere."""
        rho = np.full(len(pos), ph.rho0)
        wet = np.isfinite(level) & (pos[:, -1] < level)
        rho[wet] = hydrostatic_density(level[wet] - pos[wet, -1], ph.rho0, -gravity[-1], const.B, ph.gamma)
        return rho

    # where two walls meet (a shaft under a plate, a box's sides on it) the later one leaves out what an
    # earlier one already fills: no doubled particles (closer than JOIN_DISTANCE·dx); where one of them is a
    # terrain (off the lattice vertically by any fraction of dx) the terrain yields, whichever comes first:
    # it leaves out its particles whose whole cell lies in the other wall's solid (the point ½dx up still
    # inside) and those that nearly double one of the other's (DOUBLE_DISTANCE·dx), so that a building owns
    # its walls down through the ground (their load is its own) and no slot opens at its foot
    up = np.zeros(dim)
    up[-1] = 0.5 * dx
    for j in range(1, len(walls)):
        rest = []
        for k in range(j):
            if not (wall_shapes[j].terrain or wall_shapes[k].terrain):
                rest.append(k)
                continue
            soft, hard = (k, j) if wall_shapes[k].terrain and not wall_shapes[j].terrain else (j, k)
            walls[soft] = walls[soft][~wall_shapes[hard].solid_mask(walls[soft] + up)]
            walls[soft] = walls[soft][geo.drop_near(walls[soft], walls[hard], DOUBLE_DISTANCE * dx)]
        if rest and (wall_shapes[j].joins_by_distance or any(wall_shapes[k].joins_by_distance for k in rest)):
            walls[j] = walls[j][geo.drop_near(walls[j], np.concatenate([walls[k] for k in rest]), JOIN_DISTANCE * dx)]
    wall_pos = np.concatenate(walls) if walls else np.zeros((0, dim))
    wall_keep = geo.unique_points(wall_pos, dx)
    wall_pos = wall_pos[wall_keep]
    owner_w = np.concatenate([np.full(len(pos), j, np.int64) for j, pos in enumerate(walls)]
                             + [np.zeros(0, np.int64)])[wall_keep]
    volume_w = np.concatenate([w.volumes(pos) for w, pos in zip(wall_shapes, walls)] + [np.zeros(0)])[wall_keep]
    # walls start in equilibrium with the water beside/above them (less start-up sloshing):
    # hydrostatic density under the level of the nearest fluid column within the wall thickness
    reach = max((cfg.wall_layers(j) for j in range(len(cfg.wall))), default=0) + 1
    rho_w = hydrostatic_or_rho0(wall_pos, geo.water_level_above(wall_pos, fluid_pos, fluid_level, dx, reach))

    rho_b, vel_b = [], []
    for zone, pos in zip(zones, buffers):
        vel_b.append(np.tile(zone.velocity_at(0.0), (len(pos), 1)))
        if zone.density_mode == DENSITY_IMPOSED:
            rho_b.append(np.full(len(pos), zone.density_value))
        elif zone.density_mode == DENSITY_HYDROSTATIC:
            rho_b.append(hydrostatic_or_rho0(pos, np.full(len(pos), zone.water_level)))
        else:  # extrapolated: start in equilibrium with the water over the zone
            mid = (zone.origin if zone.shape != SHAPE_SEGMENT else zone.origin + 0.5 * zone.length * zone.tangent)[None, :]
            level = geo.water_level_above(mid, fluid_pos, fluid_level, dx, zone.layers + 1)
            rho_b.append(hydrostatic_or_rho0(pos, np.full(len(pos), level[0])))
    buffer_pos = np.concatenate(buffers) if buffers else np.zeros((0, dim))
    zone_b = np.concatenate([np.full(len(pos), i, np.int16) for i, pos in enumerate(buffers)] + [np.zeros(0, np.int16)])

    nf, nw, nb = len(fluid_pos), len(wall_pos), len(buffer_pos)
    n = nf + nw + nb
    particles = ParticleSet.from_arrays(
        pos=np.concatenate([fluid_pos, wall_pos, buffer_pos]),
        kind=np.concatenate([np.full(nf, KIND_FLUID, np.int8), np.full(nw, KIND_WALL, np.int8),
                             np.full(nb, KIND_BUFFER, np.int8)]),
        mass=np.concatenate([np.full(len(pos), ph.rho0 * float(np.prod(f.spacing())))
                             for f, pos in zip(fluid_shapes, fluids)] + [ph.rho0 * volume_w, np.full(nb, ph.rho0 * dx**dim)]),
        rho=np.concatenate(rho_f + [rho_w] + rho_b),
        vel=np.concatenate(vel_f + [np.zeros((nw, dim))] + vel_b),
        capacity=n + math.ceil(CAPACITY_HEADROOM * n) if zones else n,
        tracer=np.zeros(n, np.int16),
        zone=np.concatenate([np.full(nf + nw, -1, np.int16), zone_b]),
    )
    lattice_warnings = [f"fluid[{i}]: {m}" for i, f in enumerate(fluid_shapes) for m in f.lattice_warnings()]
    ghosts = None
    if cfg.walls.condition == "mdbc":
        node, normal = np.full((n, dim), np.nan), np.full((n, dim), np.nan)
        if walls:
            parts = [w.ghosts(pos) for w, pos in zip(wall_shapes, walls)]
            node[nf:nf + nw] = np.concatenate([g for g, _ in parts])[wall_keep]
            normal[nf:nf + nw] = np.concatenate([m for _, m in parts])[wall_keep]
        ghosts = WallGhosts(node, normal)  # ids 0..n-1 are the rows: the walls are nf..nf+nw-1
    wall_owner = np.full(n, -1, np.int64)
    wall_owner[nf:nf + nw] = owner_w
    part_w, part_names = _wall_parts(wall_shapes, wall_pos, owner_w)
    wall_part = np.full(n, -1, np.int64)
    wall_part[nf:nf + nw] = part_w
    return Case(cfg, particles, const, np.asarray(cfg.domain.min, float), np.asarray(cfg.domain.max, float),
                depth_max, zones, lattice_warnings + consistency.warnings_of(cfg), ghosts, wall_owner, wall_part,
                part_names)
