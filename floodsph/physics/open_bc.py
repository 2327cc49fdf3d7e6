"""Open boundaries (METHOD.md, after Tafuni et al. 2018): buffer quantities and particle bookkeeping.

Each step: buffer particles get their imposed or extrapolated velocity and density before the
forces are evaluated (an outlet with an imposed pressure then adds its pressure feedback to the
extrapolated velocity, physics/outflow.py); after the step an inlet buffer particle that crossed the boundary becomes
fluid (tagged with the inlet's tracer) and a new buffer particle appears one buffer width behind
it, a fluid particle entering a buffer becomes a buffer particle of that zone, and a buffer
particle leaving an outlet buffer's outer edge is deleted. Everything stays inside the fixed-capacity
arrays; the mass crossing each zone is accumulated for the mass balance. Wall particles lining a
buffer take the buffer's mean density each step (see :func:`set_lining_wall_density`). Fluid flowing back into
an inlet's buffer leaves the domain there (the buffer keeps its lattice of particles).

Inlets and manholes keep their buffer's particle count whatever the sign of the velocity: a buffer
particle leaving the outer edge (a velocity pointing out of the fluid: a manhole draining) re-enters
one buffer width further in, the lattice circulating like a conveyor belt, so a change of direction
neither empties the buffer nor creates a burst of particles. A manhole's signed normal speed
[m/s] may be set at run time (:meth:`OpenBoundaries.set_normal_speed`, the sewer coupling).
"""

from __future__ import annotations

import numpy as np
from numba import njit, prange

from ..particles import KIND_BUFFER, KIND_DEAD, KIND_FLUID, KIND_WALL
from .eos import hydrostatic_density
from .kernels import kernel_tuple
from .outflow import OutflowFeedback
from .zones import (
    DENSITY_HYDROSTATIC,
    DENSITY_IMPOSED,
    SHAPE_DISK,
    SHAPE_SEGMENT,
    VELOCITY_IMPOSED,
    OpenBoundaryZone,
    pack_zones,
)


@njit(inline="always", cache=True)
def _zone_coordinate(pos, a, origin, axis, zi):
    """(x_a − origin)·axis[zi] [m]. With the zone normals: the signed distance from zone zi's
    boundary line (> 0 on the fluid side); with its tangents: the position along its segment
    (in [0, length] over the opening)."""
    s = 0.0
    for k in range(pos.shape[1]):
        s += (pos[a, k] - origin[zi, k]) * axis[zi, k]
    return s


@njit(inline="always", cache=True)
def _in_opening(pos, a, origin, tangent, tangent2, length, shape, half_a, half_b, zi, reach):
    """True if particle a lies within ``reach`` [m] of zone zi's opening, measured in its plane: the
    segment 0 ≤ s ≤ length (2D), the disk r ≤ radius or the rectangle |s1| ≤ a, |s2| ≤ b (3D)."""
    s1 = _zone_coordinate(pos, a, origin, tangent, zi)
    if shape[zi] == SHAPE_SEGMENT:
        return -reach <= s1 <= length[zi] + reach
    s2 = _zone_coordinate(pos, a, origin, tangent2, zi)
    if shape[zi] == SHAPE_DISK:
        r = half_a[zi] + reach
        return s1 * s1 + s2 * s2 <= r * r
    return abs(s1) <= half_a[zi] + reach and abs(s2) <= half_b[zi] + reach


@njit(inline="always", cache=True)
def impose_particle(a, pos, vel, rho, kind, zone, zone_vel, vel_mode, rho_mode, rho_value, water_level, rho0, b_tait,
                    gamma, g):
    """Imposed velocity and density of particle a if it is a buffer particle (:func:`set_imposed_quantities`).
    Written once for the CPU loop and the CUDA kernel (floodsph.cuda.boundaries)."""
    if kind[a] != KIND_BUFFER:
        return
    dim = pos.shape[1]
    zi = zone[a]
    if vel_mode[zi] == VELOCITY_IMPOSED:
        for k in range(dim):
            vel[a, k] = zone_vel[zi, k]
    if rho_mode[zi] == DENSITY_IMPOSED:
        rho[a] = rho_value[zi]
    elif rho_mode[zi] == DENSITY_HYDROSTATIC:
        depth = water_level[zi] - pos[a, dim - 1]
        rho[a] = hydrostatic_density(depth, rho0, g, b_tait, gamma) if depth > 0.0 else rho0


@njit(parallel=True, cache=True)
def set_imposed_quantities(pos, vel, rho, kind, zone, n, zone_vel, vel_mode, rho_mode, rho_value, water_level,
                           rho0, b_tait, gamma, g):
    """Imposed velocity (zone_vel[zone] at this time) and density (constant, or hydrostatic below the
    water level z_s: :func:`~floodsph.physics.eos.hydrostatic_density` of z_s − z, ρ0 above it) of
    buffer particles."""
    for a in prange(n):
        impose_particle(a, pos, vel, rho, kind, zone, zone_vel, vel_mode, rho_mode, rho_value, water_level, rho0,
                        b_tait, gamma, g)


@njit(inline="always", cache=True)
def lining_wall_particle(a, pos, rho, kind, origin, tangent, normal, length, width, reach, tangent2, shape, half_a,
                         half_b, total, count):
    """If particle a is a wall lining a zone's buffer (:func:`set_lining_wall_density`), give it that zone's
    mean buffer density total[zi]/count[zi] (the first such zone). Written once for the CPU loop and the
    CUDA kernel."""
    if kind[a] != KIND_WALL:
        return
    for zi in range(origin.shape[0]):
        if count[zi] == 0.0:
            continue
        d = _zone_coordinate(pos, a, origin, normal, zi)
        if d < 0.0 and d >= -(width[zi] + reach):
            if _in_opening(pos, a, origin, tangent, tangent2, length, shape, half_a, half_b, zi, reach):
                rho[a] = total[zi] / count[zi]
                return


@njit(parallel=True, cache=True)
def set_lining_wall_density(pos, rho, kind, zone, n, origin, tangent, normal, length, width, reach,
                            tangent2, shape, half_a, half_b):
    """Wall particles lining a buffer (behind the boundary line, at most the buffer's depth plus
    ``reach`` behind it, within ``reach`` of the opening's ends) take the mean density of that zone's
    buffer particles: the walls of the inlet/outlet pipe, those beyond the buffer's far end too, carry
    the buffer's pressure instead of a density pumped up by buffer particles sliding past
    (dynamic-boundary walls never fall below ρ0, so that pumping only ratchets up; the walls beyond
    the buffer's end, which no fluid reaches, would otherwise climb without bound)."""
    nz = origin.shape[0]
    total = np.zeros(nz)
    count = np.zeros(nz)
    for a in range(n):
        if kind[a] == KIND_BUFFER:
            total[zone[a]] += rho[a]
            count[zone[a]] += 1.0
    for a in prange(n):
        lining_wall_particle(a, pos, rho, kind, origin, tangent, normal, length, width, reach, tangent2, shape, half_a,
                             half_b, total, count)


#: what :func:`buffer_event` decides for a particle after a step
EVENT_NONE = 0  #: nothing
EVENT_ENTER = 1  #: an outlet buffer particle crossed into the fluid: becomes fluid (mass in)
EVENT_ENTER_SPAWN = 2  #: an inlet buffer particle crossed into the fluid: becomes fluid, a new one behind it
EVENT_CIRCULATE = 3  #: an inlet buffer particle left the outer edge: moved one buffer width in
EVENT_DELETE = 4  #: an outlet buffer particle left the outer edge: dead
EVENT_LEAVE = 5  #: a fluid particle entered an inlet's buffer: dead (mass out)
EVENT_JOIN = 6  #: a fluid particle entered an outlet's buffer: becomes a buffer particle (mass out)


@njit(inline="always", cache=True)
def buffer_event(a, pos, kind, zone, origin, tangent, normal, length, width, is_inlet, tangent2, shape, half_a,
                 half_b):
    """(EVENT_* code, zone) of particle a after a step, by the rules of :func:`update_buffers`; reads only
    particle a, so every particle may be decided at once (the CPU loop and the CUDA kernel share it)."""
    ka = kind[a]
    if ka == KIND_BUFFER:
        zi = zone[a]
        d = _zone_coordinate(pos, a, origin, normal, zi)
        if d >= 0.0:
            return (EVENT_ENTER_SPAWN if is_inlet[zi] else EVENT_ENTER), zi
        if d < -width[zi]:
            return (EVENT_CIRCULATE if is_inlet[zi] else EVENT_DELETE), zi
    elif ka == KIND_FLUID:
        for zi in range(origin.shape[0]):
            d = _zone_coordinate(pos, a, origin, normal, zi)
            if d < 0.0 and d >= -width[zi]:
                if _in_opening(pos, a, origin, tangent, tangent2, length, shape, half_a, half_b, zi, 0.0):
                    return (EVENT_LEAVE if is_inlet[zi] else EVENT_JOIN), zi
    return EVENT_NONE, -1


@njit(inline="always", cache=True)
def apply_buffer_event(a, event, zi, slot, new_id, pos, vel, rho, mass, kind, zone, tracer, ident, normal, width,
                       zone_tracer):
    """Carry out :func:`buffer_event`'s ``event`` for particle a of zone zi; EVENT_ENTER_SPAWN writes the
    new buffer particle (one buffer width behind a, id ``new_id``) into row ``slot``. The mass book is the
    caller's (:func:`event_mass_in` / :func:`event_mass_out` of the event, mass[a] is not changed)."""
    dim = pos.shape[1]
    if event == EVENT_ENTER_SPAWN:
        # crossed into the fluid: becomes fluid; an inlet refills its buffer behind it
        for k in range(dim):
            pos[slot, k] = pos[a, k] - width[zi] * normal[zi, k]
            vel[slot, k] = vel[a, k]
        rho[slot] = rho[a]
        mass[slot] = mass[a]
        kind[slot] = KIND_BUFFER
        zone[slot] = zi
        tracer[slot] = 0
        ident[slot] = new_id
        tracer[a] = zone_tracer[zi]
    if event == EVENT_ENTER_SPAWN or event == EVENT_ENTER:
        kind[a] = KIND_FLUID
        zone[a] = -1
    elif event == EVENT_CIRCULATE:  # an inlet or manhole drawing water out: the lattice circulates
        for k in range(dim):
            pos[a, k] += width[zi] * normal[zi, k]
    elif event == EVENT_DELETE:
        kind[a] = KIND_DEAD  # left the outlet buffer's outer edge; compacted at the next sort
    elif event == EVENT_LEAVE:
        # inlet (backflow): the particle leaves the domain, so the inlet's buffer lattice keeps its
        # particle count (a buffer member would be re-emitted with a replacement, raising the inflow
        # above the imposed flux)
        kind[a] = KIND_DEAD
        zone[a] = -1
    elif event == EVENT_JOIN:  # outlet: the particle joins the buffer and drifts out with it
        kind[a] = KIND_BUFFER
        zone[a] = zi


@njit(inline="always", cache=True)
def event_mass_in(event) -> bool:
    """Whether the event's particle mass enters the fluid (counts into mass_in of its zone)."""
    return event == EVENT_ENTER or event == EVENT_ENTER_SPAWN


@njit(inline="always", cache=True)
def event_mass_out(event) -> bool:
    """Whether the event's particle mass leaves the fluid (counts into mass_out of its zone)."""
    return event == EVENT_LEAVE or event == EVENT_JOIN


@njit(parallel=True, cache=True)
def buffer_events(pos, kind, zone, n, origin, tangent, normal, length, width, is_inlet, tangent2, shape, half_a,
                  half_b, events, event_zone):
    """events[a], event_zone[a] = :func:`buffer_event` of every live particle, in parallel (it reads only
    particle a, so deciding every particle before any is changed is what the one-by-one rule gives).

    A parallel pass, not a call per particle from the serial :func:`update_buffers`: there the call paid a
    reference count on each array it reads, per particle (the bookkeeping of ``floodsph run jet-tank
    --profile`` rose from 25 to 330 µs a step), which a parallel loop's body does not."""
    for a in prange(n):
        events[a], event_zone[a] = buffer_event(a, pos, kind, zone, origin, tangent, normal, length, width, is_inlet,
                                                tangent2, shape, half_a, half_b)


@njit(cache=True)
def update_buffers(pos, vel, rho, mass, kind, zone, tracer, ident, n, next_id, events, event_zone, normal, width,
                   zone_tracer, mass_in, mass_out):
    """Convert, create and delete particles at the open boundaries after a step, by the ``events`` (and
    their zones ``event_zone``) of :func:`buffer_events`.

    Returns (new live count, next free id, overflow). With no room left for a replacement, an
    inlet particle is left in its buffer (converted at a later step) and overflow is True, so the
    caller grows the arrays. ``mass_in[z]`` / ``mass_out[z]`` accumulate the mass [kg/m in 2D]
    that entered / left the fluid through zone z. New particles are appended at n, n + 1, …
    with ids next_id, next_id + 1, … in particle order (the CUDA backend reproduces this order).
    """
    capacity = pos.shape[0]
    overflow = False
    m = n
    for a in range(n):
        event = events[a]
        if event == EVENT_NONE:
            continue
        zi = event_zone[a]
        slot = m
        new_id = next_id
        if event == EVENT_ENTER_SPAWN:
            if m >= capacity:
                overflow = True
                continue
            m += 1
            next_id += 1
        apply_buffer_event(a, event, zi, slot, new_id, pos, vel, rho, mass, kind, zone, tracer, ident, normal, width,
                           zone_tracer)
        if event_mass_in(event):
            mass_in[zi] += mass[a]
        elif event_mass_out(event):
            mass_out[zi] += mass[a]
    return m, next_id, overflow


class OpenBoundaries:
    """All open-boundary zones of a run: per-step buffer quantities, bookkeeping and mass balance."""

    def __init__(self, zones: list[OpenBoundaryZone], constants, extrapolator=None):
        self.zones = list(zones)
        self.constants = constants
        self.arrays = pack_zones(self.zones, constants.dim)
        self.extrapolator = extrapolator
        self.mass_in = np.zeros(len(self.zones))
        self.mass_out = np.zeros(len(self.zones))
        self._events = np.zeros(0, dtype=np.int8)  #: update()'s work arrays: each particle's event and its zone
        self._event_zone = np.zeros(0, dtype=np.int16)
        self.feedback = (OutflowFeedback(kernel_tuple(constants.dim, constants.h), constants)
                         if any(z.feedback_speed > 0.0 for z in self.zones) else None)
        #: run-time signed normal speed [m/s] of each zone (NaN: its configured velocity), see set_normal_speed
        self.normal_speed = np.full(len(self.zones), np.nan)
        self._has_extrapolated = any(
            z.velocity_mode != VELOCITY_IMPOSED or z.density_mode not in (DENSITY_IMPOSED, DENSITY_HYDROSTATIC)
            for z in self.zones
        )

    def spawn_bound(self, particles) -> int:
        """Particles one step can create at most: one per inlet buffer particle (counted once, at
        the start; buffers keep their particle count)."""
        n = particles.n
        buf = particles.kind[:n] == KIND_BUFFER
        return int(np.count_nonzero(self.arrays.is_inlet[particles.zone[:n][buf]]))

    def set_normal_speed(self, index: int, speed: float) -> None:
        """Impose a uniform velocity ``speed``·normal [m/s] on zone ``index`` from now on (> 0 into the
        fluid, < 0 out of it: only for inlets and manholes, whose buffers keep their particles); NaN
        returns to the zone's configured velocity."""
        zone = self.zones[index]
        if not zone.is_inlet or zone.velocity_mode != VELOCITY_IMPOSED:
            raise ValueError(f"open boundary {zone.name!r} has no imposed velocity to set (an outlet or an "
                             "extrapolated velocity)")
        self.normal_speed[index] = float(speed)

    def zone_velocities(self, t: float) -> np.ndarray:
        """(n_zones, dim) imposed velocity of each zone at time t [m/s]: the run-time normal speed where
        one is set, else the zone's table."""
        dim = self.constants.dim
        out = np.zeros((len(self.zones), dim))
        for i, z in enumerate(self.zones):
            out[i] = z.velocity_at(t) if np.isnan(self.normal_speed[i]) else self.normal_speed[i] * z.normal
        return out

    def assign(self, particles, cell_list, t: float) -> None:
        """Set buffer velocity and density at time t (imposed, then extrapolated from the fluid, then
        the outlets' pressure feedback, physics/outflow.py), and the density of the wall particles lining each buffer (within 2h of the opening)."""
        c = self.constants
        a = self.arrays
        zone_vel = self.zone_velocities(t)
        set_imposed_quantities(particles.pos, particles.vel, particles.rho, particles.kind, particles.zone,
                               particles.n, zone_vel, a.velocity_mode, a.density_mode, a.density_value,
                               a.water_level, c.rho0, c.B, c.gamma, c.g)
        if self._has_extrapolated and self.extrapolator is not None:
            self.extrapolator.apply(particles, cell_list, a)
        if self.feedback is not None:
            self.feedback.apply(particles, cell_list, a)
        set_lining_wall_density(particles.pos, particles.rho, particles.kind, particles.zone, particles.n,
                                a.origin, a.tangent, a.normal, a.length, a.width, 2.0 * c.h,
                                a.tangent2, a.shape, a.half_a, a.half_b)

    def update(self, particles) -> bool:
        """Bookkeeping after a step (conversions, creation, deletion); True if it ran out of room."""
        a = self.arrays
        p = particles
        if self._events.size < p.capacity:
            self._events = np.zeros(p.capacity, dtype=np.int8)
            self._event_zone = np.zeros(p.capacity, dtype=np.int16)
        buffer_events(p.pos, p.kind, p.zone, p.n, a.origin, a.tangent, a.normal, a.length, a.width, a.is_inlet,
                      a.tangent2, a.shape, a.half_a, a.half_b, self._events, self._event_zone)
        p.n, p.next_id, overflow = update_buffers(p.pos, p.vel, p.rho, p.mass, p.kind, p.zone, p.tracer, p.ident, p.n,
                                                  p.next_id, self._events, self._event_zone, a.normal, a.width,
                                                  a.tracer, self.mass_in, self.mass_out)
        p.n = int(p.n)
        p.next_id = int(p.next_id)
        return bool(overflow)
