"""Extrapolated quantities of open-boundary buffer particles (METHOD.md, "Open boundaries").

For a buffer particle p of a zone whose velocity and/or density mode is "extrapolated", the
particle is mirrored through the boundary line into the fluid, ``x_g = x_p + 2 s n`` with
``s = −(x_p − o)·n ≥ 0`` its distance behind the boundary (o the zone origin, n the unit inward
normal). At the ghost node x_g the first-order corrected SPH system (Tafuni et al. 2018)

    A = Σ_j V_j [[W,    x_jg W,    z_jg W   ],
                 [∂_x W, x_jg ∂_x W, z_jg ∂_x W],
                 [∂_z W, x_jg ∂_z W, z_jg ∂_z W]],     b_f = Σ_j V_j f_j [W, ∂_x W, ∂_z W]

is solved for (f_g, ∂_x f_g, ∂_z f_g) over the FLUID neighbours j of x_g (|x_j − x_g| < 2h,
V_j = m_j/ρ_j, x_jg = x_j − x_g), and the buffer particle gets the Taylor value
``f_p = f_g + ∇f_g·(x_p − x_g)``. One matrix serves every extrapolated scalar (ρ, v_x, v_z).

Sign conventions
----------------
* ``x_jg = x_j − x_g`` (neighbour minus ghost node), as in METHOD.md.
* The kernel gradient is taken with respect to the ghost node: ∇W = ∇_g W(x_g − x_j)
  = F (x_g − x_j) = −F x_jg, with F = ``wendland_f`` (< 0). The same ∇W is used in A and b, so a
  linear field f_j = f_g + ∇f·x_jg is reproduced exactly (b = A (f_g, ∇f)) whatever the particle
  arrangement, as long as A is regular. With this convention A ≈ identity (after scaling) deep
  inside a regular lattice, because Σ V_j W ≈ 1 and −Σ V_j F x_jg x_jg^T ≈ I.
* In 2D the second position column is the vertical z and the 3×3 system is written out by hand
  (:func:`corrected_sums`, shared with the mDBC walls). In 3D the same system is 4×4, unknowns
  (f_g, h ∂x f_g, h ∂y f_g, h ∂z f_g), assembled in small arrays and solved by Gaussian elimination
  with partial pivoting (:func:`_extrapolate_buffer_3d`); the same ``det_min`` and ``n_shepard_min``
  choose between the first-order and the Shepard value (the 3D determinants are in
  tests/test_three_d.py).

Conditioning
------------
The system is assembled non-dimensionally: lengths divided by h (ξ_jg = x_jg/h) and gradients
multiplied by h (h ∇W), i.e. Â = diag(1, h, h) · A · diag(1, 1/h, 1/h), whose entries are
O(1) (Â ≈ I in the bulk). The unknowns are then (f_g, h ∂_x f_g, h ∂_z f_g). In 2D the scaling
leaves the determinant unchanged (det Â = det A, h² · h⁻²), but the O(1) entries make a fixed
threshold ``det_min`` meaningful for every resolution. The first-order solution is used when
``|det Â| ≥ det_min`` and the ghost node has at least ``n_shepard_min`` fluid neighbours;
otherwise the Shepard (zero-order) value Σ V_j f_j W_j / Σ V_j W_j; with no fluid neighbour the
previous value is kept.

Measured |det Â| (Wendland C2, h = √2 dx, square lattice of spacing dx; "jitter j" = each
particle moved by U(−j, j)·dx per axis, ranges over several seeds; z_s = free surface, half a
spacing above the top row; the boundary line is half a spacing below the bottom row):

* (a) deep inside a regular lattice: 0.99–1.01 (on a site or between sites); jitter 0.2:
  0.70–1.28; jitter 0.3: 0.58–1.43.
* (b) node at depth d below a flat free surface (deep fluid below): d = 2h: 0.997–1.006;
  1.5h: 0.996–1.005 (jitter 0.3: 0.64–1.34); 1h: 0.80–0.81 (jitter 0.3: 0.53–1.03);
  0.75h: 0.60; 0.5h: 0.34–0.35 (jitter 0.3: 0.18–0.49); 0.35h: 0.20; 0.25h: 0.13.
* (c) 1 or 2 neighbours: 0 (rank ≤ 2; round-off ≤ 1e-17); 3 neighbours: 1.0e-2–1.7e-2;
  4: 2e-2–6e-2; 5: 3e-2–9e-2; 6: 4e-2–1.4e-1.
* Open-boundary geometry: the first buffer layer's ghost node lies 0.5 dx = 0.35h inside the
  fluid, so its support is cut by the boundary line exactly as a node 0.35h below a free surface:
  |det Â| = 0.21 (jitter 0.3: 0.088–0.35) even in deep fluid; 2nd layer (1.06h): 0.85; 3rd
  (1.77h): 0.999. Ghost of the first layer next to a side wall (quarter support): 0.04
  (jitter 0.3: 0.015–0.15).
* Degenerate supports: a one-row-thick layer: 0 on a regular row, ≤ 1.6e-2 with jitter 0.3;
  a ghost 0.35h above the surface of a two-row layer (support holds only its tail): 2e-3
  (≤ 8.6e-3 with jitter 0.3).

Choice. |det Â| cannot tell "half the support is empty because of the free surface" from "half
the support is empty because of the boundary line" — the two give the same determinant — and
every first-layer ghost node is in the second situation. A threshold that sends nodes ≤ 0.5h
below a free surface to Shepard (≈ 0.4) would therefore send every first-layer buffer particle
to Shepard too, losing the exactness of the first-order path where it matters most. The default
``det_min = 0.02`` keeps (a), nodes at any depth ≥ 0.25h below a surface and all first-layer
ghost nodes (≥ 0.088 even at jitter 0.3, a 4× margin) on the first-order path, and falls back to
Shepard when the support is degenerate: a one-row layer, a node above the surface that sees only
the tail of the kernel, or ≤ 3 neighbours. ``n_shepard_min = 6`` additionally requires a handful
of neighbours (a full 2h support holds ~25; 6 lattice neighbours give |det Â| ≥ 0.035 anyway).
Pass ``det_min≈0.4`` to BufferExtrapolator for the stricter rule (nodes < ~0.6h from any cut of
the support, the first buffer layer included, become Shepard).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numba import njit, prange

from ..nnps.cell_list import row_particles, stencil_2d, stencil_3d
from ..particles import KIND_BUFFER, KIND_FLUID
from .kernels import wendland_f, wendland_w
from .zones import DENSITY_EXTRAPOLATED, VELOCITY_EXTRAPOLATED

METHOD_NONE = 0  #: no fluid neighbour (or not an extrapolating buffer particle): value kept
METHOD_SHEPARD = 1  #: zero-order Shepard value
METHOD_FIRST_ORDER = 2  #: first-order corrected (3×3) solution

DEFAULT_DET_MIN = 0.02
DEFAULT_N_SHEPARD_MIN = 6


class BufferState(NamedTuple):
    """Particle arrays of the open-boundary kernels (extrapolation and outlet feedback)."""

    pos: np.ndarray  #: (capacity, 2) positions [m] (columns x, z)
    vel: np.ndarray  #: (capacity, 2) velocities [m/s]
    rho: np.ndarray  #: densities [kg/m³]
    mass: np.ndarray  #: masses
    kind: np.ndarray  #: int8 kind codes
    zone: np.ndarray  #: int16 zone index (−1: none)

    @classmethod
    def of(cls, particles) -> "BufferState":
        return cls(particles.pos, particles.vel, particles.rho, particles.mass, particles.kind, particles.zone)


@njit(inline="always", cache=True)
def ghost_node(pos, p, zone_origin, zone_normal, zp):
    """(x, z) [m] of buffer particle p's ghost node x_g = x_p + 2 s n mirrored into the fluid through
    zone zp's boundary line (s = its distance behind the line; s = 0 once across it: x_g = x_p)."""
    nrm0 = zone_normal[zp, 0]
    nrm1 = zone_normal[zp, 1]
    s = -((pos[p, 0] - zone_origin[zp, 0]) * nrm0 + (pos[p, 1] - zone_origin[zp, 1]) * nrm1)
    if s < 0.0:
        s = 0.0
    return pos[p, 0] + 2.0 * s * nrm0, pos[p, 1] + 2.0 * s * nrm1


@njit(inline="always", cache=True)
def ghost_node_3d(pos, p, zone_origin, zone_normal, zp):
    """(x, y, z) [m] of buffer particle p's ghost node x_g = x_p + 2 s n mirrored into the fluid through
    zone zp's plane (3D; s = its distance behind the plane, 0 once across it)."""
    s = 0.0
    for k in range(3):
        s -= (pos[p, k] - zone_origin[zp, k]) * zone_normal[zp, k]
    if s < 0.0:
        s = 0.0
    return (pos[p, 0] + 2.0 * s * zone_normal[zp, 0], pos[p, 1] + 2.0 * s * zone_normal[zp, 1],
            pos[p, 2] + 2.0 * s * zone_normal[zp, 2])


@njit(cache=True)
def extrapolate_buffer(state, n, cells, kern, zones, det_min, n_shepard_min, method_used):
    """Set ρ and/or v of the extrapolating buffer particles in place (2D only).

    Arguments
    ---------
    state : :class:`BufferState` — ``vel`` rows and ``rho`` entries of extrapolating buffer
        particles are overwritten; n : number of live particles.
    cells : the sorted cell list (``CellList.as_tuple()``); the particles must have been sorted with it.
    kern : (h, 1/h, α_d, −5α_d/h²) from ``kernel_tuple(2, h)``.
    zones : :class:`~floodsph.physics.zones.ZoneArrays` — ``origin``, ``normal`` (unit, into the
        fluid), ``velocity_mode``, ``density_mode`` (VELOCITY_EXTRAPOLATED / DENSITY_EXTRAPOLATED
        select what is written) are used.
    det_min : threshold on |det Â| of the non-dimensional matrix for the first-order path.
    n_shepard_min : minimum number of fluid neighbours for the first-order path.
    method_used : (≥ n,) int8 output — 0 kept/not extrapolated, 1 Shepard, 2 first order.
    """
    pos, vel, rho, mass, kind, zone = state
    cell_start, origin, inv_cell, nx, n1, _ = cells
    _extrapolate_buffer(pos, vel, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, kern,
                        zones.origin, zones.normal, zones.velocity_mode, zones.density_mode,
                        det_min, n_shepard_min, method_used)


@njit(inline="always", cache=True)
def corrected_sums(pos, vel, rho, mass, kind, cell_start, origin, inv_cell, nx, n1, h, inv_h, alpha_d, fac_grad,
                   xg0, xg1, do_rho, do_vel):
    """The sums of the first-order corrected system at the node (xg0, xg1) over its FLUID neighbours
    (module docstring; non-dimensional Â and the right-hand sides of ρ, v_x, v_z, each zero unless
    asked for). Returns (n_nb, a00, a01, a02, a10, a11, a12, a20, a21, a22, br0, br1, br2, bu0, bu1,
    bu2, bw0, bw1, bw2). Shared by the buffer extrapolation and the mDBC walls (physics/mdbc.py)."""
    support2 = 4.0 * h * h
    a00 = 0.0
    a01 = 0.0
    a02 = 0.0
    a10 = 0.0
    a11 = 0.0
    a12 = 0.0
    a20 = 0.0
    a21 = 0.0
    a22 = 0.0
    br0 = 0.0
    br1 = 0.0
    br2 = 0.0
    bu0 = 0.0
    bu1 = 0.0
    bu2 = 0.0
    bw0 = 0.0
    bw1 = 0.0
    bw2 = 0.0
    n_nb = 0
    lo0, hi0, lo1, hi1 = stencil_2d(xg0, xg1, origin, inv_cell, nx, n1)
    for j1 in range(lo1, hi1):
        first, last = row_particles(cell_start, j1, 0, nx, n1, lo0, hi0)
        for j in range(first, last):
            if kind[j] != KIND_FLUID:
                continue
            d0 = pos[j, 0] - xg0  # x_jg
            d1 = pos[j, 1] - xg1  # z_jg
            r2 = d0 * d0 + d1 * d1
            if r2 >= support2:
                continue
            n_nb += 1
            vj = mass[j] / rho[j]
            w = vj * wendland_w(r2, inv_h, alpha_d)
            # h ∇_g W = h F (x_g − x_j) = −h F x_jg, times V_j
            fh = -vj * wendland_f(r2, inv_h, fac_grad) * h
            gx = fh * d0
            gz = fh * d1
            xi = d0 * inv_h
            zi = d1 * inv_h
            a00 += w
            a01 += xi * w
            a02 += zi * w
            a10 += gx
            a11 += xi * gx
            a12 += zi * gx
            a20 += gz
            a21 += xi * gz
            a22 += zi * gz
            if do_rho:
                f = rho[j]
                br0 += f * w
                br1 += f * gx
                br2 += f * gz
            if do_vel:
                f = vel[j, 0]
                bu0 += f * w
                bu1 += f * gx
                bu2 += f * gz
                f = vel[j, 1]
                bw0 += f * w
                bw1 += f * gx
                bw2 += f * gz
    return (n_nb, a00, a01, a02, a10, a11, a12, a20, a21, a22, br0, br1, br2, bu0, bu1, bu2, bw0, bw1, bw2)


@njit(inline="always", cache=True)
def corrected_determinant(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    """(det Â, c00, c01, c02): the determinant of Â and the cofactors of its first row."""
    c00 = a11 * a22 - a12 * a21
    c01 = a12 * a20 - a10 * a22
    c02 = a10 * a21 - a11 * a20
    return a00 * c00 + a01 * c01 + a02 * c02, c00, c01, c02


@njit(inline="always", cache=True)
def corrected_cofactors(a00, a01, a02, a10, a11, a12, a20, a21, a22):
    """(c10, c11, c12, c20, c21, c22): the cofactors of the second and third rows of Â
    (with the first row's, Â⁻¹ = Cᵀ/det)."""
    c10 = a02 * a21 - a01 * a22
    c11 = a00 * a22 - a02 * a20
    c12 = a01 * a20 - a00 * a21
    c20 = a01 * a12 - a02 * a11
    c21 = a02 * a10 - a00 * a12
    c22 = a00 * a11 - a01 * a10
    return c10, c11, c12, c20, c21, c22


@njit(inline="always", cache=True)
def corrected_solution(c00, c01, c02, c10, c11, c12, c20, c21, c22, inv_det, b0, b1, b2):
    """(f_g, h ∂x f_g, h ∂z f_g) = Â⁻¹ b with Â⁻¹ = Cᵀ/det (``inv_det`` = 1/det)."""
    fg = (c00 * b0 + c10 * b1 + c20 * b2) * inv_det
    fx = (c01 * b0 + c11 * b1 + c21 * b2) * inv_det
    fz = (c02 * b0 + c12 * b1 + c22 * b2) * inv_det
    return fg, fx, fz


@njit(inline="always", cache=True)
def extrapolation_request(kind, zone, p, zone_vel_mode, zone_rho_mode):
    """(zone, extrapolate v?, extrapolate ρ?) of particle p: zone −1 unless p is a buffer particle of a
    zone that extrapolates its velocity or its density."""
    if kind[p] != KIND_BUFFER:
        return -1, False, False
    zp = zone[p]
    if zp < 0 or zp >= zone_vel_mode.shape[0]:
        return -1, False, False
    do_vel = zone_vel_mode[zp] == VELOCITY_EXTRAPOLATED
    do_rho = zone_rho_mode[zp] == DENSITY_EXTRAPOLATED
    if not (do_vel or do_rho):
        return -1, False, False
    return zp, do_vel, do_rho


@njit(inline="always", cache=True)
def extrapolate_particle(p, pos, vel, rho, mass, kind, zone, cell_start, origin, inv_cell, nx, n1, kern, zone_origin,
                         zone_normal, zone_vel_mode, zone_rho_mode, det_min, n_shepard_min):
    """Extrapolate ρ and/or v of 2D particle p in place if it is an extrapolating buffer particle (the
    module docstring: f_p = f_g + ∇f_g·(x_p − x_g), or the Shepard value); returns the method used.
    Written once for the CPU loop and the CUDA kernel (floodsph.cuda.boundaries)."""
    h = kern[0]
    inv_h = kern[1]
    alpha_d = kern[2]
    fac_grad = kern[3]
    zp, do_vel, do_rho = extrapolation_request(kind, zone, p, zone_vel_mode, zone_rho_mode)
    if zp < 0:
        return METHOD_NONE
    xg0, xg1 = ghost_node(pos, p, zone_origin, zone_normal, zp)
    (n_nb, a00, a01, a02, a10, a11, a12, a20, a21, a22, br0, br1, br2, bu0, bu1, bu2, bw0, bw1,
     bw2) = corrected_sums(pos, vel, rho, mass, kind, cell_start, origin, inv_cell, nx, n1, h, inv_h, alpha_d,
                           fac_grad, xg0, xg1, do_rho, do_vel)
    if n_nb == 0:
        return METHOD_NONE
    det, c00, c01, c02 = corrected_determinant(a00, a01, a02, a10, a11, a12, a20, a21, a22)
    if abs(det) >= det_min and n_nb >= n_shepard_min:
        c10, c11, c12, c20, c21, c22 = corrected_cofactors(a00, a01, a02, a10, a11, a12, a20, a21, a22)
        inv_det = 1.0 / det
        # (x_p − x_g)/h
        e0 = (pos[p, 0] - xg0) * inv_h
        e1 = (pos[p, 1] - xg1) * inv_h
        # f_p = f_g + (h∇f)·(x_p − x_g)/h
        if do_rho:
            fg, fx, fz = corrected_solution(c00, c01, c02, c10, c11, c12, c20, c21, c22, inv_det, br0, br1, br2)
            rho[p] = fg + fx * e0 + fz * e1
        if do_vel:
            fg, fx, fz = corrected_solution(c00, c01, c02, c10, c11, c12, c20, c21, c22, inv_det, bu0, bu1, bu2)
            vel[p, 0] = fg + fx * e0 + fz * e1
            fg, fx, fz = corrected_solution(c00, c01, c02, c10, c11, c12, c20, c21, c22, inv_det, bw0, bw1, bw2)
            vel[p, 1] = fg + fx * e0 + fz * e1
        return METHOD_FIRST_ORDER
    if a00 > 0.0:
        inv_s = 1.0 / a00
        if do_rho:
            rho[p] = br0 * inv_s
        if do_vel:
            vel[p, 0] = bu0 * inv_s
            vel[p, 1] = bw0 * inv_s
        return METHOD_SHEPARD
    return METHOD_NONE


# arrays one by one, not in tuples: see the note above rhs._particle_rates (Numba parfors and tuples)
@njit(parallel=True, fastmath=True, cache=True)
def _extrapolate_buffer(pos, vel, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, kern,
                        zone_origin, zone_normal, zone_vel_mode, zone_rho_mode, det_min, n_shepard_min,
                        method_used):
    for p in prange(n):
        method_used[p] = extrapolate_particle(p, pos, vel, rho, mass, kind, zone, cell_start, origin, inv_cell, nx,
                                              n1, kern, zone_origin, zone_normal, zone_vel_mode, zone_rho_mode,
                                              det_min, n_shepard_min)


@njit(inline="always", cache=True)
def eliminate(a, b, k, m):
    """Solve a x = b in place for the k×k matrix ``a`` and k×m right-hand sides ``b`` by Gaussian
    elimination with partial pivoting; returns det(a) (0: singular, b untouched beyond use). On return
    the first k rows of ``b`` hold x."""
    det = 1.0
    for c in range(k):
        piv = c
        for r in range(c + 1, k):
            if abs(a[r, c]) > abs(a[piv, c]):
                piv = r
        if a[piv, c] == 0.0:
            return 0.0
        if piv != c:
            det = -det
            for q in range(k):
                t = a[c, q]
                a[c, q] = a[piv, q]
                a[piv, q] = t
            for q in range(m):
                t = b[c, q]
                b[c, q] = b[piv, q]
                b[piv, q] = t
        det *= a[c, c]
        inv = 1.0 / a[c, c]
        for r in range(c + 1, k):
            f = a[r, c] * inv
            if f != 0.0:
                for q in range(c, k):
                    a[r, q] -= f * a[c, q]
                for q in range(m):
                    b[r, q] -= f * b[c, q]
    for c in range(k - 1, -1, -1):
        inv = 1.0 / a[c, c]
        for q in range(m):
            t = b[c, q]
            for r in range(c + 1, k):
                t -= a[c, r] * b[r, q]
            b[c, q] = t * inv
    return det


@njit(inline="always", cache=True)
def corrected_system_3d(pos, vel, rho, mass, kind, cell_start, origin, inv_cell, nx, n1, n2, h, inv_h, alpha_d,
                        fac_grad, xg, a, b):
    """Fill the non-dimensional 4×4 system ``a`` and its right-hand sides ``b`` (columns ρ, v_x, v_y,
    v_z) at the 3D node ``xg`` over its FLUID neighbours (the 2D sums of :func:`corrected_sums` with
    one more axis); returns the number of neighbours."""
    for r in range(4):
        for q in range(4):
            a[r, q] = 0.0
            b[r, q] = 0.0
    support2 = 4.0 * h * h
    lo0, hi0, lo1, hi1, lo2, hi2 = stencil_3d(xg[0], xg[1], xg[2], origin, inv_cell, nx, n1, n2)
    n_nb = 0
    for j2 in range(lo2, hi2):
        for j1 in range(lo1, hi1):
            first, last = row_particles(cell_start, j1, j2, nx, n1, lo0, hi0)
            for j in range(first, last):
                if kind[j] != KIND_FLUID:
                    continue
                d0 = pos[j, 0] - xg[0]
                d1 = pos[j, 1] - xg[1]
                d2 = pos[j, 2] - xg[2]
                r2 = d0 * d0 + d1 * d1 + d2 * d2
                if r2 >= support2:
                    continue
                n_nb += 1
                vj = mass[j] / rho[j]
                w = vj * wendland_w(r2, inv_h, alpha_d)
                fh = -vj * wendland_f(r2, inv_h, fac_grad) * h  # h ∇_g W V_j = −h F x_jg V_j
                rowv0, rowv1, rowv2, rowv3 = w, fh * d0, fh * d1, fh * d2
                xi0, xi1, xi2 = d0 * inv_h, d1 * inv_h, d2 * inv_h
                a[0, 0] += rowv0
                a[0, 1] += xi0 * rowv0
                a[0, 2] += xi1 * rowv0
                a[0, 3] += xi2 * rowv0
                a[1, 0] += rowv1
                a[1, 1] += xi0 * rowv1
                a[1, 2] += xi1 * rowv1
                a[1, 3] += xi2 * rowv1
                a[2, 0] += rowv2
                a[2, 1] += xi0 * rowv2
                a[2, 2] += xi1 * rowv2
                a[2, 3] += xi2 * rowv2
                a[3, 0] += rowv3
                a[3, 1] += xi0 * rowv3
                a[3, 2] += xi1 * rowv3
                a[3, 3] += xi2 * rowv3
                f0, f1, f2, f3 = rho[j], vel[j, 0], vel[j, 1], vel[j, 2]
                b[0, 0] += f0 * rowv0
                b[1, 0] += f0 * rowv1
                b[2, 0] += f0 * rowv2
                b[3, 0] += f0 * rowv3
                b[0, 1] += f1 * rowv0
                b[1, 1] += f1 * rowv1
                b[2, 1] += f1 * rowv2
                b[3, 1] += f1 * rowv3
                b[0, 2] += f2 * rowv0
                b[1, 2] += f2 * rowv1
                b[2, 2] += f2 * rowv2
                b[3, 2] += f2 * rowv3
                b[0, 3] += f3 * rowv0
                b[1, 3] += f3 * rowv1
                b[2, 3] += f3 * rowv2
                b[3, 3] += f3 * rowv3
    return n_nb


@njit(inline="always", cache=True)
def solve_corrected_3d(a, b, n_nb, det_min, n_shepard_min):
    """Solve the 4×4 system of :func:`corrected_system_3d` in place, with the same fallbacks as the 2D one;
    returns the method used. METHOD_FIRST_ORDER: each column q of ``b`` holds (f_g, h∇f_g); METHOD_SHEPARD
    (|det Â| < det_min or fewer than ``n_shepard_min`` neighbours): (the Shepard f_g, 0, 0, 0);
    METHOD_NONE (no fluid neighbour): ``b`` is meaningless. Either way f at a point x is
    b[0, q] + Σ_k b[1 + k, q] (x_k − x_g,k)/h."""
    shepard = a[0, 0]
    s0, s1, s2, s3 = b[0, 0], b[0, 1], b[0, 2], b[0, 3]
    det = eliminate(a, b, 4, 4) if n_nb >= n_shepard_min else 0.0
    if abs(det) >= det_min:
        return METHOD_FIRST_ORDER
    if shepard > 0.0:
        b[0, 0] = s0 / shepard
        b[0, 1] = s1 / shepard
        b[0, 2] = s2 / shepard
        b[0, 3] = s3 / shepard
        for r in range(1, 4):
            for q in range(4):
                b[r, q] = 0.0
        return METHOD_SHEPARD
    return METHOD_NONE


@njit(inline="always", cache=True)
def extrapolate_particle_3d(p, zp, do_vel, do_rho, pos, vel, rho, mass, kind, cell_start, origin, inv_cell, nx, n1,
                            n2, kern, zone_origin, zone_normal, det_min, n_shepard_min, xg, a, b):
    """Extrapolate ρ (``do_rho``) and/or v (``do_vel``) of the 3D buffer particle p of zone zp in place
    (the request of :func:`extrapolation_request`); returns the method used. ``xg`` (3) and ``a``, ``b``
    (4×4) are work arrays. Written once for the CPU loop and the CUDA kernel (floodsph.cuda.boundaries)."""
    h = kern[0]
    inv_h = kern[1]
    alpha_d = kern[2]
    fac_grad = kern[3]
    xg[0], xg[1], xg[2] = ghost_node_3d(pos, p, zone_origin, zone_normal, zp)
    n_nb = corrected_system_3d(pos, vel, rho, mass, kind, cell_start, origin, inv_cell, nx, n1, n2, h, inv_h,
                               alpha_d, fac_grad, xg, a, b)
    method = solve_corrected_3d(a, b, n_nb, det_min, n_shepard_min)
    if method == METHOD_NONE:
        return method
    for q in range(4):  # f_p = f_g + (h∇f)·(x_p − x_g)/h (no gradient under Shepard)
        f = b[0, q]
        for k in range(3):
            f += b[1 + k, q] * (pos[p, k] - xg[k]) * inv_h
        if q == 0:
            if do_rho:
                rho[p] = f
        elif do_vel:
            vel[p, q - 1] = f
    return method


@njit(parallel=True, fastmath=True, cache=True)
def _extrapolate_buffer_3d(pos, vel, rho, mass, kind, zone, n, cell_start, origin, inv_cell, nx, n1, n2, kern,
                           zone_origin, zone_normal, zone_vel_mode, zone_rho_mode, det_min, n_shepard_min,
                           method_used):
    for p in prange(n):
        method_used[p] = METHOD_NONE
        zp, do_vel, do_rho = extrapolation_request(kind, zone, p, zone_vel_mode, zone_rho_mode)
        if zp < 0:
            continue
        xg = np.empty(3)
        a = np.empty((4, 4))
        b = np.empty((4, 4))
        method_used[p] = extrapolate_particle_3d(p, zp, do_vel, do_rho, pos, vel, rho, mass, kind, cell_start, origin,
                                                 inv_cell, nx, n1, n2, kern, zone_origin, zone_normal, det_min,
                                                 n_shepard_min, xg, a, b)


class BufferExtrapolator:
    """Sets the extrapolated density/velocity of open-boundary buffer particles (2D: 3×3, 3D: 4×4).

    ``kern`` is ``kernel_tuple(2, h)``. ``det_min`` is the threshold on |det Â| of the
    non-dimensional 3×3 matrix (Â ≈ I in the bulk) below which the Shepard value is used;
    ``n_shepard_min`` the minimum number of fluid neighbours of the ghost node for the
    first-order path. See the module docstring for the measured determinants behind the defaults.
    After :meth:`apply`, ``method_used[:n]`` holds 0 (kept / not extrapolated), 1 (Shepard) or
    2 (first order) per particle.
    """

    def __init__(self, kern, det_min: float = DEFAULT_DET_MIN, n_shepard_min: int = DEFAULT_N_SHEPARD_MIN):
        self.kern = tuple(float(k) for k in kern)
        self.det_min = float(det_min)
        self.n_shepard_min = int(n_shepard_min)
        self.method_used = np.zeros(0, dtype=np.int8)

    def apply(self, particles, cell_list, zones) -> np.ndarray:
        """Extrapolate in place; ``particles`` must be sorted by ``cell_list``.

        ``zones`` is the :class:`~floodsph.physics.zones.ZoneArrays` of
        :func:`~floodsph.physics.zones.pack_zones`. Returns ``method_used[:n]``.
        Pressure is not touched (recompute it from the EOS afterwards).
        """
        n = particles.n
        if self.method_used.size < particles.capacity:
            self.method_used = np.zeros(particles.capacity, dtype=np.int8)
        if len(zones.velocity_mode) == 0 or n == 0:
            self.method_used[:n] = 0
            return self.method_used[:n]
        if particles.dim == 3:
            cell_start, origin, inv_cell, nx, n1, n2 = cell_list.as_tuple()
            p = particles
            _extrapolate_buffer_3d(p.pos, p.vel, p.rho, p.mass, p.kind, p.zone, n, cell_start, origin, inv_cell,
                                   nx, n1, n2, self.kern, zones.origin, zones.normal, zones.velocity_mode,
                                   zones.density_mode, self.det_min, self.n_shepard_min, self.method_used)
            return self.method_used[:n]
        extrapolate_buffer(BufferState.of(particles), n, cell_list.as_tuple(), self.kern, zones,
                           self.det_min, self.n_shepard_min, self.method_used)
        return self.method_used[:n]
