"""Pressure feedback of outlets: the extrapolated buffer velocity answers the pressure the outlet imposes.

With the pure extrapolation (Tafuni et al. 2018) an outlet's velocity only copies the fluid's, so
nothing ties the outflow to the imposed pressure: measured with ``benchmarks/outlet_width.py``, a
narrow outlet settles into a stall (fluid and buffer at rest while the level rises) and a wide one
drains below the imposed level. Here every buffer particle p of an outlet with an imposed density
(constant, from a pressure, or hydrostatic) and an extrapolated velocity samples the fluid pressure
at its ghost node x_g = x_p + 2 s n and compares it with the imposed pressure continued
hydrostatically into the fluid, as one Shepard average over the fluid neighbours j of x_g:

    ΔP_p = Σ_j V_j W(x_g − x_j) (P_j − P_ref(x_j)) / Σ_j V_j W(x_g − x_j)
    P_ref(x) = P_line + ρ0 (g·n) d(x)        (constant density / pressure mode, P_line from the EOS)
    P_ref(x) = ρ0 |g| (z_s − z)               (hydrostatic mode below the water level z_s)

with d(x) = (x − o)·n the distance from the boundary line. Averaging the difference (not P alone)
makes ΔP_p exactly zero for any particle arrangement when the fluid is hydrostatic at the imposed
level (a Shepard value of P alone is biased by the one-sided support next to the line).
The zone's mean excess ΔP = ⟨ΔP_p⟩ over its buffer particles sets one outflow correction,
added along −n to every buffer particle of the zone after the extrapolation:

    v_p ← v_p − n ΔP / (ρ0 c_ref)

the linearised outgoing characteristic (a pressure excess δP leaves with δu = δP/(ρ0 c)) taken with
the speed c_ref of the waves that carry a pressure change in the flow: long gravity waves,
c_ref = √(|g| H_max) over the deepest water H_max, rather than the numerical sound speed c0 (which
would make the feedback ≈ 20× weaker than the free surface's own response); without gravity (a
closed conduit: no free-surface waves) c_ref = c0. In a steady state ΔP → 0: the
outlet holds its pressure on average at the ghost nodes. The zone mean filters the particle-scale
pressure noise (per-particle corrections were measured to be noisier). Ghost nodes with a Shepard
weight Σ V_j W below ``MIN_FLUID_WEIGHT`` (free surface, drained outlet) do not enter the mean.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from ..nnps.cell_list import row_particles, stencil_2d, stencil_3d
from ..particles import KIND_BUFFER, KIND_FLUID
from .eos import tait_pressure
from .extrapolation import BufferState, ghost_node, ghost_node_3d
from .kernels import wendland_w
from .zones import DENSITY_HYDROSTATIC

#: smallest Shepard weight Σ V_j W_j (≈ 1 in full support; ≈ 0.5 for a first-layer ghost node)
#: for a ghost node's pressure to count
MIN_FLUID_WEIGHT = 0.3


@njit(cache=True)
def ghost_pressure_excess(state, n, cells, kern, zones, rho0, b_tait, gamma, gravity, excess, valid):
    """Per buffer particle of a feedback zone: ``excess[p]`` = ΔP_p [Pa] and ``valid[p]``
    (True where the ghost node had enough fluid). 2D (3D: :func:`_ghost_pressure_excess_3d`); the last axis
    is vertical.

    ``state`` a BufferState, ``cells`` the CellArrays of the sort, ``kern`` ``kernel_tuple(2, h)``,
    ``zones`` the ZoneArrays, ``gravity`` a (2,) array [m/s²]."""
    pos, _, rho, mass, kind, zone = state
    cell_start, origin, inv_cell, nx, n1, _ = cells
    _ghost_pressure_excess(pos, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, kern,
                           zones.origin, zones.normal, zones.feedback_speed, zones.density_mode,
                           zones.density_value, zones.water_level, rho0, b_tait, gamma, gravity, excess, valid)


@njit(inline="always", cache=True)
def reference_pressure(hydrostatic, rho0, g, water_level, z_j, p_line, g_n, d_j):
    """P_ref at a fluid particle [Pa] (the module docstring): ρ0 |g| (z_s − z_j) in the hydrostatic mode,
    else P_line + ρ0 (g·n) d_j, d_j its distance from the boundary along n [m]."""
    if hydrostatic:
        return rho0 * g * (water_level - z_j)
    return p_line + rho0 * g_n * d_j


@njit(inline="always", cache=True)
def particle_pressure_excess(p, pos, rho, mass, kind, zone, cell_start, origin, inv_cell, nx, n1, kern, zone_origin,
                             zone_normal, feedback_speed, rho_mode, density_value, water_level, rho0, b_tait, gamma,
                             gravity):
    """(ΔP_p [Pa], valid) of 2D particle p (the module docstring's Shepard average of P_j − P_ref(x_j)
    at its ghost node); (0, False) unless p is a buffer particle of a feedback zone whose ghost node
    has a Shepard weight ≥ MIN_FLUID_WEIGHT. Written once for the CPU loop and the CUDA kernel."""
    if kind[p] != KIND_BUFFER:
        return 0.0, False
    zp = zone[p]
    if feedback_speed[zp] <= 0.0:
        return 0.0, False
    inv_h = kern[1]
    alpha_d = kern[2]
    support2 = 4.0 * kern[0] * kern[0]
    g = math.sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1])  # math, not np: it compiles for CUDA too
    xg0, xg1 = ghost_node(pos, p, zone_origin, zone_normal, zp)
    nrm0 = zone_normal[zp, 0]
    nrm1 = zone_normal[zp, 1]
    lo0, hi0, lo1, hi1 = stencil_2d(xg0, xg1, origin, inv_cell, nx, n1)
    hydrostatic = rho_mode[zp] == DENSITY_HYDROSTATIC
    p_line = tait_pressure(density_value[zp], rho0, b_tait, gamma)
    g_n = gravity[0] * nrm0 + gravity[1] * nrm1
    sw = 0.0
    sp = 0.0
    for j1 in range(lo1, hi1):
        first, last = row_particles(cell_start, j1, 0, nx, n1, lo0, hi0)
        for j in range(first, last):
            if kind[j] != KIND_FLUID:
                continue
            d0 = pos[j, 0] - xg0
            d1 = pos[j, 1] - xg1
            r2 = d0 * d0 + d1 * d1
            if r2 >= support2:
                continue
            w = mass[j] / rho[j] * wendland_w(r2, inv_h, alpha_d)
            d_j = (pos[j, 0] - zone_origin[zp, 0]) * nrm0 + (pos[j, 1] - zone_origin[zp, 1]) * nrm1
            p_ref = reference_pressure(hydrostatic, rho0, g, water_level[zp], pos[j, 1], p_line, g_n, d_j)
            sw += w
            sp += w * (tait_pressure(rho[j], rho0, b_tait, gamma) - p_ref)
    if sw < MIN_FLUID_WEIGHT:
        return 0.0, False
    return sp / sw, True


# arrays one by one, not in tuples: see the note above rhs._particle_rates (Numba parfors and tuples)
@njit(parallel=True, fastmath=True, cache=True)
def _ghost_pressure_excess(pos, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, kern,
                           zone_origin, zone_normal, feedback_speed, rho_mode, density_value, water_level,
                           rho0, b_tait, gamma, gravity, excess, valid):
    for p in prange(n):
        excess[p], valid[p] = particle_pressure_excess(p, pos, rho, mass, kind, zone, cell_start, origin, inv_cell, nx,
                                                       n1, kern, zone_origin, zone_normal, feedback_speed, rho_mode,
                                                       density_value, water_level, rho0, b_tait, gamma, gravity)


@njit(inline="always", cache=True)
def particle_pressure_excess_3d(p, pos, rho, mass, kind, zone, cell_start, origin, inv_cell, nx, n1, n2, kern,
                                zone_origin, zone_normal, feedback_speed, rho_mode, density_value, water_level, rho0,
                                b_tait, gamma, gravity):
    """The 3D twin of :func:`particle_pressure_excess` (ghost nodes through the zone's plane, as the 3D
    buffer extrapolation's), the last axis vertical."""
    if kind[p] != KIND_BUFFER:
        return 0.0, False
    zp = zone[p]
    if feedback_speed[zp] <= 0.0:
        return 0.0, False
    inv_h = kern[1]
    alpha_d = kern[2]
    support2 = 4.0 * kern[0] * kern[0]
    g = math.sqrt(gravity[0] * gravity[0] + gravity[1] * gravity[1] + gravity[2] * gravity[2])
    xg0, xg1, xg2 = ghost_node_3d(pos, p, zone_origin, zone_normal, zp)
    lo0, hi0, lo1, hi1, lo2, hi2 = stencil_3d(xg0, xg1, xg2, origin, inv_cell, nx, n1, n2)
    hydrostatic = rho_mode[zp] == DENSITY_HYDROSTATIC
    p_line = tait_pressure(density_value[zp], rho0, b_tait, gamma)
    g_n = gravity[0] * zone_normal[zp, 0] + gravity[1] * zone_normal[zp, 1] + gravity[2] * zone_normal[zp, 2]
    sw = 0.0
    sp = 0.0
    for j2 in range(lo2, hi2):
        for j1 in range(lo1, hi1):
            first, last = row_particles(cell_start, j1, j2, nx, n1, lo0, hi0)
            for j in range(first, last):
                if kind[j] != KIND_FLUID:
                    continue
                d0 = pos[j, 0] - xg0
                d1 = pos[j, 1] - xg1
                d2 = pos[j, 2] - xg2
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                if r2 >= support2:
                    continue
                w = mass[j] / rho[j] * wendland_w(r2, inv_h, alpha_d)
                d_j = ((pos[j, 0] - zone_origin[zp, 0]) * zone_normal[zp, 0]
                       + (pos[j, 1] - zone_origin[zp, 1]) * zone_normal[zp, 1]
                       + (pos[j, 2] - zone_origin[zp, 2]) * zone_normal[zp, 2])
                p_ref = reference_pressure(hydrostatic, rho0, g, water_level[zp], pos[j, 2], p_line, g_n, d_j)
                sw += w
                sp += w * (tait_pressure(rho[j], rho0, b_tait, gamma) - p_ref)
    if sw < MIN_FLUID_WEIGHT:
        return 0.0, False
    return sp / sw, True


@njit(parallel=True, fastmath=True, cache=True)
def _ghost_pressure_excess_3d(pos, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, n2, kern,
                              zone_origin, zone_normal, feedback_speed, rho_mode, density_value, water_level,
                              rho0, b_tait, gamma, gravity, excess, valid):
    """The 3D twin of :func:`_ghost_pressure_excess` (per particle: :func:`particle_pressure_excess_3d`)."""
    for p in prange(n):
        excess[p], valid[p] = particle_pressure_excess_3d(p, pos, rho, mass, kind, zone, cell_start, origin, inv_cell,
                                                          nx, n1, n2, kern, zone_origin, zone_normal, feedback_speed,
                                                          rho_mode, density_value, water_level, rho0, b_tait, gamma,
                                                          gravity)


@njit(inline="always", cache=True)
def zone_correction_speed(zi, total, count, feedback_speed, rho0):
    """ΔP/(ρ0 c_ref) [m/s] of zone zi, ΔP = total[zi]/count[zi] the mean excess over its valid ghost nodes
    (0 with none, or without feedback)."""
    if count[zi] > 0.0 and feedback_speed[zi] > 0.0:
        return total[zi] / count[zi] / (rho0 * feedback_speed[zi])
    return 0.0


@njit(inline="always", cache=True)
def correct_buffer_velocity(p, vel, kind, zone, total, count, zone_normal, feedback_speed, rho0):
    """v_p ← v_p − n ΔP/(ρ0 c_ref) for buffer particle p (:func:`zone_correction_speed` of its zone).
    Written once for the CPU loop and the CUDA kernel."""
    if kind[p] != KIND_BUFFER:
        return
    zi = zone[p]
    du = zone_correction_speed(zi, total, count, feedback_speed, rho0)
    if du != 0.0:
        for k in range(vel.shape[1]):
            vel[p, k] -= du * zone_normal[zi, k]


@njit(cache=True)
def apply_outflow_feedback(vel, kind, zone, n, excess, valid, zone_normal, feedback_speed, rho0):
    """v_p ← v_p − n ΔP/(ρ0 c_ref) for every buffer particle of a feedback zone, ΔP the zone's mean
    ``excess`` over its valid ghost nodes. Returns the per-zone correction speeds [m/s] (> 0: more outflow)."""
    nz = zone_normal.shape[0]
    total = np.zeros(nz)
    count = np.zeros(nz)
    for p in range(n):
        if valid[p]:
            total[zone[p]] += excess[p]
            count[zone[p]] += 1.0
    du = np.zeros(nz)
    for zi in range(nz):
        du[zi] = zone_correction_speed(zi, total, count, feedback_speed, rho0)
    for p in range(n):
        # the kind test here as well as inside: called for every particle of this serial loop, the function
        # paid a reference count on each array it reads (150 µs a step for 2 400 particles in jet-tank)
        if kind[p] == KIND_BUFFER:
            correct_buffer_velocity(p, vel, kind, zone, total, count, zone_normal, feedback_speed, rho0)
    return du


class OutflowFeedback:
    """Applies the outlets' pressure feedback after the buffer extrapolation (see the module docstring)."""

    def __init__(self, kern, constants):
        self.kern = tuple(float(k) for k in kern)
        self.constants = constants
        self.excess = np.zeros(0)
        self.valid = np.zeros(0, dtype=np.bool_)

    def apply(self, particles, cell_list, zones) -> np.ndarray:
        """Correct the buffer velocities in place (particles sorted by ``cell_list``; ``zones`` the
        ZoneArrays of ``pack_zones``); returns the per-zone correction speeds [m/s]."""
        c = self.constants
        if self.excess.size < particles.capacity:
            self.excess = np.zeros(particles.capacity)
            self.valid = np.zeros(particles.capacity, dtype=np.bool_)
        gravity = np.asarray(c.gravity, dtype=np.float64)
        if particles.dim == 3:
            p = particles
            cell_start, origin, inv_cell, nx, n1, n2 = cell_list.as_tuple()
            _ghost_pressure_excess_3d(p.pos, p.rho, p.mass, p.kind, p.zone, p.n, cell_start, origin, inv_cell, nx, n1,
                                      n2, self.kern, zones.origin, zones.normal, zones.feedback_speed,
                                      zones.density_mode, zones.density_value, zones.water_level, c.rho0, c.B,
                                      c.gamma, gravity, self.excess, self.valid)
        else:
            ghost_pressure_excess(BufferState.of(particles), particles.n, cell_list.as_tuple(), self.kern, zones,
                                  c.rho0, c.B, c.gamma, gravity, self.excess, self.valid)
        return apply_outflow_feedback(particles.vel, particles.kind, particles.zone, particles.n,
                                      self.excess, self.valid, zones.normal, zones.feedback_speed, c.rho0)
