"""mDBC walls and open boundaries on the device (physics/mdbc.py, open_bc.py, extrapolation.py, outflow.py).

Each kernel runs one thread per particle and calls the per-particle function the CPU loop calls:
:func:`~floodsph.physics.mdbc.mdbc_wall` / ``mdbc_wall_3d`` for the walls (threads of non-wall
particles return at once, so no wall list is needed), ``impose_particle``, ``extrapolate_particle`` /
``extrapolate_particle_3d``, ``particle_pressure_excess`` (/ ``_3d``) and ``correct_buffer_velocity``,
``lining_wall_particle``, and ``buffer_event`` / ``apply_buffer_event`` for the bookkeeping. The 4×4
systems of 3D live in ``cuda.local.array``. What only the device needs is here: the per-zone sums
(mean buffer density, mean pressure excess, mass books) as float64 atomics into small per-zone arrays,
and the slots of new inlet particles as a prefix sum (floodsph.cuda.scan) over particle order, so they
land at n + rank with ids next_id + rank, the CPU's order. The atomic sums add in a run-dependent
order: per-zone means and mass books agree with the CPU to round-off (≈ 1e-16 relative), not bitwise.
"""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
from numba import boolean, float64, int8, int16, int64, types

from ..particles import KIND_BUFFER, KIND_WALL
from ..physics.extrapolation import (
    METHOD_NONE,
    extrapolate_particle,
    extrapolate_particle_3d,
    extrapolation_request,
)
from ..physics.mdbc import mdbc_wall, mdbc_wall_3d
from ..physics.open_bc import (
    EVENT_ENTER_SPAWN,
    EVENT_NONE,
    apply_buffer_event,
    buffer_event,
    event_mass_in,
    event_mass_out,
    impose_particle,
    lining_wall_particle,
)
from ..physics.outflow import correct_buffer_velocity, particle_pressure_excess, particle_pressure_excess_3d
from ..physics.zones import ZoneArrays
from .kernels import fill
from .runtime import THREADS, arr, blocks, cuda_module
from .scan import MAX_CHUNKS, inclusive_scan

cuda = cuda_module()


# --- mDBC walls (physics/mdbc.py) ------------------------------------------------------------------

@cuda.jit
def mdbc_walls_2d(pos, vel, rho, mass, kind, ident, n, cell_start, origin, inv_cell, nx, n1, kern, ghost, normal, rho0,
                  hydro, fallback, slip, det_min, n_shepard_min, method_used):
    """ρ and v of every 2D wall particle from its ghost node (:func:`~floodsph.physics.mdbc.mdbc_wall`);
    method_used[p] the method (METHOD_NONE for other particles)."""
    p = cuda.grid(1)
    if p < n:
        if kind[p] != KIND_WALL:
            method_used[p] = METHOD_NONE
            return
        method_used[p] = mdbc_wall(p, arr(pos), arr(vel), arr(rho), arr(mass), arr(kind), arr(ident), arr(cell_start),
                                   arr(origin), inv_cell, nx, n1, kern, arr(ghost), arr(normal), rho0, hydro,
                                   fallback, slip, det_min, n_shepard_min)


@cuda.jit
def mdbc_walls_3d(pos, vel, rho, mass, kind, ident, n, cell_start, origin, inv_cell, nx, n1, n2, kern, ghost, normal,
                  rho0, hydro, fallback, slip, det_min, n_shepard_min, method_used):
    """The 3D twin of :func:`mdbc_walls_2d` (:func:`~floodsph.physics.mdbc.mdbc_wall_3d`, its 4×4 system in
    local arrays)."""
    p = cuda.grid(1)
    if p < n:
        if kind[p] != KIND_WALL:
            method_used[p] = METHOD_NONE
            return
        a = cuda.local.array((4, 4), float64)
        b = cuda.local.array((4, 4), float64)
        xg = cuda.local.array(3, float64)
        vg = cuda.local.array(3, float64)
        method_used[p] = mdbc_wall_3d(p, arr(pos), arr(vel), arr(rho), arr(mass), arr(kind), arr(ident),
                                      arr(cell_start), arr(origin), inv_cell, nx, n1, n2, kern, arr(ghost), arr(normal),
                                      rho0, hydro, fallback, slip, det_min, n_shepard_min, arr(a), arr(b), arr(xg),
                                      arr(vg))


class DeviceMdbc:
    """The device twin of :class:`~floodsph.physics.mdbc.MdbcWalls` (same ghost nodes and settings).

    :meth:`apply` sets the wall particles' ρ and v of the device state; ``method_used`` (a device int8
    array of the state's capacity) holds the method per particle as the host's.
    """

    def __init__(self, host):
        self.host = host
        self.dim = host.dim
        self.kern = tuple(float(k) for k in host.kern)
        self.rho0 = float(host.rho0)
        self.hydro = tuple(float(k) for k in host.hydro)
        self.fallback = int(host.fallback)
        self.slip = int(host.slip)
        self.det_min = float(host.det_min)
        self.n_shepard_min = int(host.n_shepard_min)
        self.ghost = cuda.to_device(np.ascontiguousarray(host.ghosts.node, dtype=np.float64))
        self.normal = cuda.to_device(np.ascontiguousarray(host.ghosts.normal, dtype=np.float64))
        self.method_used = cuda.device_array(1, dtype=np.int8)

    def apply(self, dev, cells) -> None:
        """Set the wall particles' ρ and v of ``dev`` in place (sorted by ``cells`` =
        (cell_start, origin, inv_cell, nx, n1, n2)); pressure is not touched, as on the host."""
        n = dev.n
        if self.method_used.shape[0] < dev.capacity:
            self.method_used = cuda.device_array(dev.capacity, dtype=np.int8)
        if n == 0:
            return
        cell_start, origin, inv_cell, nx, n1, n2 = cells
        common = (self.kern, self.ghost, self.normal, self.rho0, self.hydro, self.fallback, self.slip, self.det_min,
                  self.n_shepard_min, self.method_used)
        if self.dim == 3:
            mdbc_walls_3d[blocks(n), THREADS](dev.pos, dev.vel, dev.rho, dev.mass, dev.kind, dev.ident, n, cell_start,
                                              origin, float(inv_cell), int(nx), int(n1), int(n2), *common)
        else:
            mdbc_walls_2d[blocks(n), THREADS](dev.pos, dev.vel, dev.rho, dev.mass, dev.kind, dev.ident, n, cell_start,
                                              origin, float(inv_cell), int(nx), int(n1), *common)


# --- open boundaries: buffer quantities (physics/open_bc.py, extrapolation.py, outflow.py) -------------

@cuda.jit
def impose_buffers(pos, vel, rho, kind, zone, n, zone_vel, vel_mode, rho_mode, rho_value, water_level, rho0, b_tait,
                   gamma, g):
    """Imposed velocity and density of the buffer particles (:func:`~floodsph.physics.open_bc.impose_particle`)."""
    a = cuda.grid(1)
    if a < n:
        impose_particle(a, arr(pos), arr(vel), arr(rho), arr(kind), arr(zone), arr(zone_vel), arr(vel_mode),
                        arr(rho_mode), arr(rho_value), arr(water_level), rho0, b_tait, gamma, g)


@cuda.jit
def extrapolate_buffers_2d(pos, vel, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, kern, zone_origin,
                           zone_normal, zone_vel_mode, zone_rho_mode, det_min, n_shepard_min, method_used):
    """Extrapolated ρ / v of the 2D buffer particles (:func:`~floodsph.physics.extrapolation.extrapolate_particle`)."""
    p = cuda.grid(1)
    if p < n:
        method_used[p] = extrapolate_particle(p, arr(pos), arr(vel), arr(rho), arr(mass), arr(kind), arr(zone),
                                              arr(cell_start), arr(origin), inv_cell, nx, n1, kern, arr(zone_origin),
                                              arr(zone_normal), arr(zone_vel_mode), arr(zone_rho_mode), det_min,
                                              n_shepard_min)


@cuda.jit
def extrapolate_buffers_3d(pos, vel, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, n2, kern,
                           zone_origin, zone_normal, zone_vel_mode, zone_rho_mode, det_min, n_shepard_min,
                           method_used):
    """Extrapolated ρ / v of the 3D buffer particles
    (:func:`~floodsph.physics.extrapolation.extrapolate_particle_3d`, its 4×4 system in local arrays)."""
    p = cuda.grid(1)
    if p < n:
        zp, do_vel, do_rho = extrapolation_request(arr(kind), arr(zone), p, arr(zone_vel_mode), arr(zone_rho_mode))
        if zp < 0:
            method_used[p] = METHOD_NONE
            return
        xg = cuda.local.array(3, float64)
        a = cuda.local.array((4, 4), float64)
        b = cuda.local.array((4, 4), float64)
        method_used[p] = extrapolate_particle_3d(p, zp, do_vel, do_rho, arr(pos), arr(vel), arr(rho), arr(mass),
                                                 arr(kind), arr(cell_start), arr(origin), inv_cell, nx, n1, n2, kern,
                                                 arr(zone_origin), arr(zone_normal), det_min, n_shepard_min, arr(xg),
                                                 arr(a), arr(b))


@cuda.jit
def pressure_excess_2d(pos, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, kern, zone_origin,
                       zone_normal, feedback_speed, rho_mode, density_value, water_level, rho0, b_tait, gamma, gravity,
                       total, count):
    """ΔP_p of the 2D feedback buffer particles (:func:`~floodsph.physics.outflow.particle_pressure_excess`),
    summed per zone into ``total`` [Pa] and ``count`` (the valid ghost nodes) with atomics."""
    p = cuda.grid(1)
    if p < n:
        excess, valid = particle_pressure_excess(p, arr(pos), arr(rho), arr(mass), arr(kind), arr(zone),
                                                 arr(cell_start), arr(origin), inv_cell, nx, n1, kern,
                                                 arr(zone_origin), arr(zone_normal), arr(feedback_speed),
                                                 arr(rho_mode), arr(density_value), arr(water_level), rho0, b_tait,
                                                 gamma, arr(gravity))
        if valid:
            zi = zone[p]
            cuda.atomic.add(total, zi, excess)
            cuda.atomic.add(count, zi, 1.0)


@cuda.jit
def pressure_excess_3d(pos, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, n2, kern, zone_origin,
                       zone_normal, feedback_speed, rho_mode, density_value, water_level, rho0, b_tait, gamma, gravity,
                       total, count):
    """The 3D twin of :func:`pressure_excess_2d`."""
    p = cuda.grid(1)
    if p < n:
        excess, valid = particle_pressure_excess_3d(p, arr(pos), arr(rho), arr(mass), arr(kind), arr(zone),
                                                    arr(cell_start), arr(origin), inv_cell, nx, n1, n2, kern,
                                                    arr(zone_origin), arr(zone_normal), arr(feedback_speed),
                                                    arr(rho_mode), arr(density_value), arr(water_level), rho0, b_tait,
                                                    gamma, arr(gravity))
        if valid:
            zi = zone[p]
            cuda.atomic.add(total, zi, excess)
            cuda.atomic.add(count, zi, 1.0)


@cuda.jit
def feedback_velocities(vel, kind, zone, n, total, count, zone_normal, feedback_speed, rho0):
    """v_p ← v_p − n ΔP/(ρ0 c_ref) of the buffer particles, ΔP = total/count of their zone
    (:func:`~floodsph.physics.outflow.correct_buffer_velocity`)."""
    p = cuda.grid(1)
    if p < n:
        correct_buffer_velocity(p, arr(vel), arr(kind), arr(zone), arr(total), arr(count), arr(zone_normal),
                                arr(feedback_speed), rho0)


@cuda.jit
def buffer_density_sums(rho, kind, zone, n, total, count):
    """Σ ρ and the count of the buffer particles of each zone, with atomics (the lining walls' mean)."""
    a = cuda.grid(1)
    if a < n:
        if kind[a] == KIND_BUFFER:
            zi = zone[a]
            cuda.atomic.add(total, zi, rho[a])
            cuda.atomic.add(count, zi, 1.0)


@cuda.jit
def lining_walls(pos, rho, kind, n, origin, tangent, normal, length, width, reach, tangent2, shape, half_a, half_b,
                 total, count):
    """The walls lining a buffer take its mean density (:func:`~floodsph.physics.open_bc.lining_wall_particle`)."""
    a = cuda.grid(1)
    if a < n:
        lining_wall_particle(a, arr(pos), arr(rho), arr(kind), arr(origin), arr(tangent), arr(normal), arr(length),
                             arr(width), reach, arr(tangent2), arr(shape), arr(half_a), arr(half_b), arr(total),
                             arr(count))


# --- open boundaries: bookkeeping (physics/open_bc.update_buffers) --------------------------------

@cuda.jit
def spawn_flags(pos, kind, zone, n, origin, tangent, normal, length, width, is_inlet, tangent2, shape, half_a, half_b,
                flags):
    """flags[a] = 1 if particle a creates a new inlet buffer particle (EVENT_ENTER_SPAWN), else 0."""
    a = cuda.grid(1)
    if a < n:
        event, _ = buffer_event(a, arr(pos), arr(kind), arr(zone), arr(origin), arr(tangent), arr(normal),
                                arr(length), arr(width), arr(is_inlet), arr(tangent2), arr(shape), arr(half_a),
                                arr(half_b))
        flags[a] = 1 if event == EVENT_ENTER_SPAWN else 0


@cuda.jit
def apply_buffer_events(pos, vel, rho, mass, kind, zone, tracer, ident, n, next_id, origin, tangent, normal, length,
                        width, is_inlet, tangent2, shape, half_a, half_b, zone_tracer, ranks, mass_in, mass_out):
    """Carry out each particle's event (:func:`~floodsph.physics.open_bc.apply_buffer_event`); ``ranks`` the
    inclusive prefix sum of :func:`spawn_flags`, so spawner a writes row n + ranks[a] − 1 with id
    next_id + ranks[a] − 1. The mass crossing each zone is added to mass_in / mass_out with atomics."""
    a = cuda.grid(1)
    if a < n:
        event, zi = buffer_event(a, arr(pos), arr(kind), arr(zone), arr(origin), arr(tangent), arr(normal),
                                 arr(length), arr(width), arr(is_inlet), arr(tangent2), arr(shape), arr(half_a),
                                 arr(half_b))
        if event == EVENT_NONE:
            return
        rank = ranks[a] - 1
        apply_buffer_event(a, event, zi, n + rank, next_id + rank, arr(pos), arr(vel), arr(rho), arr(mass), arr(kind),
                           arr(zone), arr(tracer), arr(ident), arr(normal), arr(width), arr(zone_tracer))
        if event_mass_in(event):
            cuda.atomic.add(mass_in, zi, mass[a])
        elif event_mass_out(event):
            cuda.atomic.add(mass_out, zi, mass[a])


class DeviceOpenBoundaries:
    """The device twin of :class:`~floodsph.physics.open_bc.OpenBoundaries` (``host``): its zone arrays,
    extrapolator and feedback settings on the device, and its mass books as device per-zone arrays
    (:meth:`download_masses` / :meth:`upload_masses` copy them from / to ``host.mass_in``, ``host.mass_out``).
    """

    def __init__(self, host):
        self.host = host
        c = host.constants
        self.dim = int(c.dim)
        self.n_zones = len(host.arrays.origin)
        self.z = SimpleNamespace(**{f: cuda.to_device(np.ascontiguousarray(getattr(host.arrays, f)))
                                    for f in ZoneArrays._fields})
        self.rho0, self.b_tait, self.gamma, self.g = float(c.rho0), float(c.B), float(c.gamma), float(c.g)
        self.reach = 2.0 * float(c.h)
        self.gravity = cuda.to_device(np.asarray(c.gravity, dtype=np.float64))
        self.zone_vel = cuda.device_array((self.n_zones, self.dim), dtype=np.float64)
        nz = max(self.n_zones, 1)
        #: per-zone sums: Σρ and count of the buffer particles (lining walls), Σ ΔP and count (feedback)
        self.rho_total = cuda.device_array(nz, dtype=np.float64)
        self.rho_count = cuda.device_array(nz, dtype=np.float64)
        self.dp_total = cuda.device_array(nz, dtype=np.float64)
        self.dp_count = cuda.device_array(nz, dtype=np.float64)
        self.mass_in = cuda.device_array(nz, dtype=np.float64)
        self.mass_out = cuda.device_array(nz, dtype=np.float64)
        self.partial = cuda.device_array(MAX_CHUNKS + 1, dtype=np.int64)
        self.flags = cuda.device_array(1, dtype=np.int64)
        self.method_used = cuda.device_array(1, dtype=np.int8)
        ext, fb = host.extrapolator, host.feedback
        self.extrapolate = host._has_extrapolated and ext is not None
        if self.extrapolate:
            self.ext_kern = tuple(float(k) for k in ext.kern)
            self.ext_det_min, self.ext_n_shepard_min = float(ext.det_min), int(ext.n_shepard_min)
        self.fb_kern = tuple(float(k) for k in fb.kern) if fb is not None else None
        self.upload_masses()

    def upload_masses(self) -> None:
        """The host's mass books (``host.mass_in``, ``host.mass_out`` [kg, per m in 2D]) onto the device."""
        if self.n_zones:
            self.mass_in.copy_to_device(np.ascontiguousarray(self.host.mass_in, dtype=np.float64))
            self.mass_out.copy_to_device(np.ascontiguousarray(self.host.mass_out, dtype=np.float64))

    def download_masses(self) -> None:
        """The device's mass books into ``host.mass_in`` and ``host.mass_out`` (in place)."""
        if self.n_zones:
            self.host.mass_in[:] = self.mass_in.copy_to_host()[:self.n_zones]
            self.host.mass_out[:] = self.mass_out.copy_to_host()[:self.n_zones]

    def _ensure_work(self, capacity: int) -> None:
        if self.flags.shape[0] < capacity:
            self.flags = cuda.device_array(capacity, dtype=np.int64)
            self.method_used = cuda.device_array(capacity, dtype=np.int8)

    def _zero(self, *arrays) -> None:
        for x in arrays:
            fill[blocks(x.shape[0]), THREADS](x, x.shape[0], 0.0)

    def assign(self, dev, cells, zone_vel) -> None:
        """Buffer velocity and density of ``dev`` (sorted by ``cells``), as ``OpenBoundaries.assign``: imposed
        (``zone_vel`` the host's ``zone_velocities(t)``, (n_zones, dim) [m/s]), then extrapolated, then the
        outlets' pressure feedback, then the density of the walls lining each buffer."""
        n = dev.n
        self._ensure_work(dev.capacity)
        if n == 0 or self.n_zones == 0:
            return
        z = self.z
        cell_start, origin, inv_cell, nx, n1, n2 = cells
        inv_cell, nx, n1, n2 = float(inv_cell), int(nx), int(n1), int(n2)
        nb = blocks(n)
        self.zone_vel.copy_to_device(np.ascontiguousarray(zone_vel, dtype=np.float64))
        impose_buffers[nb, THREADS](dev.pos, dev.vel, dev.rho, dev.kind, dev.zone, n, self.zone_vel, z.velocity_mode,
                                    z.density_mode, z.density_value, z.water_level, self.rho0, self.b_tait,
                                    self.gamma, self.g)
        if self.extrapolate:
            zone_args = (self.ext_kern, z.origin, z.normal, z.velocity_mode, z.density_mode, self.ext_det_min,
                         self.ext_n_shepard_min, self.method_used)
            if self.dim == 3:
                extrapolate_buffers_3d[nb, THREADS](dev.pos, dev.vel, dev.rho, dev.mass, dev.kind, dev.zone, n,
                                                    cell_start, origin, inv_cell, nx, n1, n2, *zone_args)
            else:
                extrapolate_buffers_2d[nb, THREADS](dev.pos, dev.vel, dev.rho, dev.mass, dev.kind, dev.zone, n,
                                                    cell_start, origin, inv_cell, nx, n1, *zone_args)
        if self.fb_kern is not None:
            self._zero(self.dp_total, self.dp_count)
            zone_args = (self.fb_kern, z.origin, z.normal, z.feedback_speed, z.density_mode, z.density_value, z.water_level,
                         self.rho0, self.b_tait, self.gamma, self.gravity, self.dp_total, self.dp_count)
            if self.dim == 3:
                pressure_excess_3d[nb, THREADS](dev.pos, dev.rho, dev.mass, dev.kind, dev.zone, n, cell_start, origin,
                                                inv_cell, nx, n1, n2, *zone_args)
            else:
                pressure_excess_2d[nb, THREADS](dev.pos, dev.rho, dev.mass, dev.kind, dev.zone, n, cell_start, origin,
                                                inv_cell, nx, n1, *zone_args)
            feedback_velocities[nb, THREADS](dev.vel, dev.kind, dev.zone, n, self.dp_total, self.dp_count, z.normal,
                                             z.feedback_speed, self.rho0)
        self._zero(self.rho_total, self.rho_count)
        buffer_density_sums[nb, THREADS](dev.rho, dev.kind, dev.zone, n, self.rho_total, self.rho_count)
        lining_walls[nb, THREADS](dev.pos, dev.rho, dev.kind, n, z.origin, z.tangent, z.normal, z.length, z.width,
                                  self.reach, z.tangent2, z.shape, z.half_a, z.half_b, self.rho_total, self.rho_count)

    def update(self, dev) -> bool:
        """Bookkeeping after a step, as ``update_buffers``: conversions, new inlet buffer particles (rows
        n + rank, ids next_id + rank, rank the spawner's place in particle order), deletions, mass books.
        True (and nothing changed) if the new particles would not fit in ``dev.capacity``: grow and call
        again. Updates ``dev.n`` and ``dev.next_id``."""
        n = dev.n
        self._ensure_work(dev.capacity)
        if n == 0 or self.n_zones == 0:
            return False
        z = self.z
        nb = blocks(n)
        geometry = (z.origin, z.tangent, z.normal, z.length, z.width, z.is_inlet, z.tangent2, z.shape, z.half_a,
                    z.half_b)
        spawn_flags[nb, THREADS](dev.pos, dev.kind, dev.zone, n, *geometry, self.flags)
        inclusive_scan(self.flags, n, self.partial)
        total = int(self.flags[n - 1:n].copy_to_host()[0])
        if n + total > dev.capacity:
            return True
        apply_buffer_events[nb, THREADS](dev.pos, dev.vel, dev.rho, dev.mass, dev.kind, dev.zone, dev.tracer,
                                         dev.ident, n, int(dev.next_id), *geometry, z.tracer, self.flags,
                                         self.mass_in, self.mass_out)
        dev.n = n + total
        dev.next_id = int(dev.next_id) + total
        return False


# --- explicit signatures (the PTX compile check of the tests) ----------------------------------------

def ptx_signatures(dim: int, float_type=float64) -> dict:
    """{name: (kernel, argument types)} of every kernel here for ``dim`` (2 or 3) and the particle float
    type ``float_type``: ``numba.cuda.compile_ptx(kernel.py_func, types)`` compiles it for a GPU."""
    f2 = float_type[:, ::1]
    f1 = float_type[::1]
    d2 = float64[:, ::1]
    d1 = float64[::1]
    i1 = int64[::1]
    k1 = int8[::1]
    s1 = int16[::1]
    kern = types.UniTuple(float64, 4)
    cells = (i1, d1, float64, int64, int64) + ((int64,) if dim == 3 else ())
    zone_geometry = (d2, d2, d2, d1, d1, boolean[::1], d2, i1, d1, d1)
    out = {"fill": (fill, (d1, int64, float64))}
    mdbc = mdbc_walls_3d if dim == 3 else mdbc_walls_2d
    out[mdbc.__name__] = (mdbc, (f2, f2, f1, f1, k1, i1, int64) + cells
                          + (kern, d2, d2, float64, types.UniTuple(float64, 5), int64, int64, float64, int64, k1))
    out["impose_buffers"] = (impose_buffers, (f2, f2, f1, k1, s1, int64, d2, i1, i1, d1, d1, float64, float64, float64,
                                              float64))
    ext = extrapolate_buffers_3d if dim == 3 else extrapolate_buffers_2d
    out[ext.__name__] = (ext, (f2, f2, f1, f1, k1, s1, int64) + cells + (kern, d2, d2, i1, i1, float64, int64, k1))
    exc = pressure_excess_3d if dim == 3 else pressure_excess_2d
    out[exc.__name__] = (exc, (f2, f1, f1, k1, s1, int64) + cells
                         + (kern, d2, d2, d1, i1, d1, d1, float64, float64, float64, d1, d1, d1))
    out["feedback_velocities"] = (feedback_velocities, (f2, k1, s1, int64, d1, d1, d2, d1, float64))
    out["buffer_density_sums"] = (buffer_density_sums, (f1, k1, s1, int64, d1, d1))
    out["lining_walls"] = (lining_walls, (f2, f1, k1, int64, d2, d2, d2, d1, d1, float64, d2, i1, d1, d1, d1, d1))
    out["spawn_flags"] = (spawn_flags, (f2, k1, s1, int64) + zone_geometry + (i1,))
    out["apply_buffer_events"] = (apply_buffer_events, (f2, f2, f1, f1, k1, s1, s1, i1, int64, int64) + zone_geometry
                                  + (s1, i1, d1, d1))
    return out
