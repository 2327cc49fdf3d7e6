"""Cylinder shapes (3D): water in a vertical cylinder or a pipe along x, y or z ([[fluid]] shape = "cylinder",
"pipe"), and the cylindrical shells round them ([[wall]] shape = "cylinder", "pipe"), fluid inside the radius, their
layers outside it. A pipe is a cylinder in its own frame (:func:`pipe_frame`): the vertical-cylinder functions
apply to it with the axes permuted."""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from floodsph.case.geometry import TOL, box_lattice, lattice_row_span, round_float
from floodsph.case.shapes.base import FluidShape, WallShape, register_fluid, register_wall


def pipe_frame(pipe) -> tuple[list[int], list[float], float, float]:
    """(perm, centre, s_min, s_max) of a pipe entry (fluid or wall, its axis along x, y or z from ``start`` to
    ``end``, as the schema checks): the axis runs along global axis perm[2]; a point's local coordinates
    pos[:, perm] are (the two across it, the one along it); ``centre`` is the axis in the first two, [s_min,
    s_max] its extent along it [m]. A vertical pipe's frame is the cylinder's."""
    axis = next(k for k in range(3) if pipe.end[k] != pipe.start[k])
    perm = [k for k in range(3) if k != axis] + [axis]
    return perm, [pipe.start[perm[0]], pipe.start[perm[1]]], pipe.start[axis], pipe.end[axis]


def to_local(pos: np.ndarray, perm) -> np.ndarray:
    """Points [m] in a pipe's frame (:func:`pipe_frame`): columns ``perm``, the
    axis last, so the vertical-cylinder functions apply to a pipe along any axis."""
    return pos[:, list(perm)]


def to_global(local: np.ndarray, perm) -> np.ndarray:
    """Inverse of :func:`to_local`."""
    out = np.empty_like(local)
    out[:, list(perm)] = local
    return out


def cylinder_fill(center, radius: float, z_min: float, z_max: float, dx: float) -> np.ndarray:
    """Lattice points inside a vertical cylinder [m] (3D): the block's own lattice, symmetric about the
    axis (x, y) = center + (i + ½)·dx and z = z_min + (k + ½)·dx, round((z_max − z_min)/dx) layers (as a
    box fills its own extent), r < radius."""
    m = int(np.ceil(radius / dx))
    ring = (np.arange(-m, m) + 0.5) * dx
    nz = max(int(np.rint((z_max - z_min) / dx)), 0)
    zs = z_min + (np.arange(nz) + 0.5) * dx
    g = np.meshgrid(center[0] + ring, center[1] + ring, zs, indexing="ij")
    pts = np.stack([a.ravel() for a in g], axis=1)
    return pts[np.hypot(pts[:, 0] - center[0], pts[:, 1] - center[1]) < radius - TOL * dx]


def in_cylinder(pos: np.ndarray, center, radius: float, z_min: float, z_max: float, tol: float = 0.0) -> np.ndarray:
    """Mask of points strictly inside a vertical cylinder (shrunk by ``tol`` [m])."""
    r = np.hypot(pos[:, 0] - center[0], pos[:, 1] - center[1])
    return (r < radius - tol) & (pos[:, 2] > z_min + tol) & (pos[:, 2] < z_max - tol)


def cylinder_wall(center, radius: float, z_min: float, z_max: float, dx: float, layers: int,
                  bottom: bool = False) -> np.ndarray:
    """Wall particles [m] of a vertical cylindrical shell, fluid inside ``radius``: layer k is a ring of
    radius r_k = radius + (k + ½)·dx with round(2π r_k/dx) points (staggered by half a step on odd
    layers), repeated every dx from z_min + dx/2 to z_max; ``bottom`` adds a disk of ``layers``
    lattice layers below z_min under the whole shell."""
    cx, cy = center
    nz = max(int(np.rint((z_max - z_min) / dx)), 0)
    zs = z_min + (np.arange(nz) + 0.5) * dx
    rings = []
    for k in range(layers):
        r = radius + (k + 0.5) * dx
        n = max(3, int(np.rint(2 * np.pi * r / dx)))
        th = (np.arange(n) + 0.5 * (k % 2)) * 2 * np.pi / n
        ring = np.column_stack([cx + r * np.cos(th), cy + r * np.sin(th)])
        rings.append(np.column_stack([np.repeat(ring, nz, axis=0), np.tile(zs, n)]))
    out = np.concatenate(rings) if rings else np.zeros((0, 3))
    if bottom:
        outer = radius + layers * dx
        disk = box_lattice([cx - outer, cy - outer], [cx + outer, cy + outer], dx)
        disk = disk[np.hypot(disk[:, 0] - cx, disk[:, 1] - cy) < outer]
        out = np.concatenate([out] + [np.column_stack([disk, np.full(len(disk), z_min - (k + 0.5) * dx)])
                                      for k in range(layers)])
    return out


def cylinder_wall_volumes(pos: np.ndarray, center, radius: float, z_min: float, dx: float) -> np.ndarray:
    """Cell volume [m³] of each :func:`cylinder_wall` point: a shell point on ring k of radius
    r_k = radius + (k + ½)·dx has the arc 2π r_k / n_k of its ring × dx × dx; a bottom-disk point
    (below z_min) dx³."""
    r = np.hypot(pos[:, 0] - center[0], pos[:, 1] - center[1])
    k = np.maximum(np.rint((r - radius) / dx - 0.5), 0.0)
    r_k = radius + (k + 0.5) * dx
    n_k = np.maximum(3, np.rint(2 * np.pi * r_k / dx))
    shell = (2 * np.pi * r_k / n_k) * dx * dx
    return np.where(pos[:, 2] < z_min - TOL * dx, dx**3, shell)


def in_cylinder_band(pos: np.ndarray, center, radius: float, z_min: float, z_max: float, band: float,
                     bottom: bool, dx: float) -> np.ndarray:
    """Mask of points inside a cylindrical shell's solid band: radius < r < radius + band for z in
    [z_min, z_max], and with ``bottom`` the disk r < radius + band, z in [z_min − band, z_min]."""
    tol = TOL * dx
    r = np.hypot(pos[:, 0] - center[0], pos[:, 1] - center[1])
    z = pos[:, 2]
    shell = (r > radius + tol) & (r < radius + band - tol) & (z > z_min - tol) & (z < z_max + tol)
    if bottom:
        shell |= (r < radius + band - tol) & (z > z_min - band + tol) & (z < z_min + tol)
    return shell


def cylinder_wall_ghosts(pos: np.ndarray, center, radius: float, z_min: float, z_max: float) -> tuple[np.ndarray,
                                                                                                      np.ndarray]:
    """(x_g, n) of particles ``pos`` of a cylindrical shell (3D; fluid inside the radius, its bottom disk
    below ``z_min`` if it has one): the mirror image through the nearest point q of the interior solid
    cylinder r ≤ radius, z_min ≤ z ≤ z_max, x_g = 2q − x_w, n = (q − x_w)/|q − x_w|. Beside the shell q is
    on the same radius line at the inner radius, under the bottom it is the foot on the disk, and in the
    ring where the two meet it is on the circle r = radius, z = z_min."""
    c = np.asarray(center, float)
    d = pos[:, :2] - c
    r = np.hypot(d[:, 0], d[:, 1])
    scale = np.where(r > radius, radius / np.where(r > 0.0, r, 1.0), 1.0)
    q = np.empty_like(pos)
    q[:, :2] = c + d * scale[:, None]
    q[:, 2] = np.clip(pos[:, 2], z_min, z_max)
    v = q - pos
    return 2.0 * q - pos, v / np.linalg.norm(v, axis=1, keepdims=True)


def shell_count(radius: float, length: float, dx: float, layers: int) -> float:
    """Particles of a cylindrical shell (:func:`cylinder_wall`): rings of round(2π r_k/dx) per layer, every dx."""
    rings = sum(max(3, round_float(2 * math.pi * (radius + (k + 0.5) * dx) / dx)) for k in range(layers))
    return rings * max(round_float(length / dx), 0.0)


def pipe_length_in_shaft(pipe, shaft: tuple[list[float], float, float, float]) -> float:
    """Length [m] of a horizontal pipe's axis inside a vertical shell's interior ``shaft`` = (axis [x, y],
    radius, z_min, z_max) [m] (build_case leaves the pipe's particles there out: a pipe through the foot of a
    manhole shaft); 0 for a vertical pipe."""
    (centre, radius, z_min, z_max) = shaft
    perm, (a, b), s0, s1 = pipe_frame(pipe)
    if perm[2] == 2 or not z_min <= b <= z_max:
        return 0.0
    # a horizontal pipe's frame is (its horizontal cross axis, z, its axis): the shaft's axis in those
    across, along = centre[perm[0]], centre[perm[2]]
    d = abs(a - across)
    if d >= radius:
        return 0.0
    half = math.sqrt(radius**2 - d**2)
    return max(0.0, min(s1, along + half) - max(s0, along - half))


@register_fluid("cylinder")
class CylinderFluid(FluidShape):
    """Water in a vertical cylinder (a manhole shaft) on its own lattice, symmetric about the axis
    (:func:`cylinder_fill`)."""

    def positions(self) -> np.ndarray:
        f = self.model
        return cylinder_fill(f.center, f.radius, f.z_min, f.z_max, self.lattice.dx)

    def inside(self, pos: np.ndarray) -> np.ndarray:
        f = self.model
        return in_cylinder(pos, f.center, f.radius, f.z_min, f.z_max, TOL * self.lattice.dx)

    def budget_count(self) -> float:
        """The cylinder's volume / dx³."""
        f = self.model
        return math.pi * f.radius**2 * (f.z_max - f.z_min) / self.lattice.dx**3

    def row_span(self) -> tuple[float, float] | None:
        """round((z_max − z_min)/dx) rows from z_min."""
        lo, hi = self.model.bounds()
        return lattice_row_span(lo[-1], hi[-1], self.lattice.dx)


@register_fluid("pipe")
class PipeFluid(FluidShape):
    """Water filling a circular pipe along x, y or z (a full sewer): a cylinder block in the pipe's frame."""

    def positions(self) -> np.ndarray:
        f = self.model
        perm, c, s0, s1 = pipe_frame(f)
        return to_global(cylinder_fill(c, f.radius, s0, s1, self.lattice.dx), perm)

    def inside(self, pos: np.ndarray) -> np.ndarray:
        f = self.model
        perm, c, s0, s1 = pipe_frame(f)
        return in_cylinder(to_local(pos, perm), c, f.radius, s0, s1, TOL * self.lattice.dx)

    def budget_count(self) -> float:
        """The pipe's volume / dx³."""
        f = self.model
        _, _, s0, s1 = pipe_frame(f)
        return math.pi * f.radius**2 * (s1 - s0) / self.lattice.dx**3

    def row_span(self) -> tuple[float, float] | None:
        """A vertical pipe: its rows from the bottom, as a cylinder; a horizontal one: its rows at (k + ½)·dx
        about the axis, within the radius."""
        f, dx = self.model, self.lattice.dx
        perm, centre, _, _ = pipe_frame(f)
        if perm[2] == 2:
            lo, hi = f.bounds()
            return lattice_row_span(lo[-1], hi[-1], dx)
        k = 0
        while math.hypot((k + 1.5) * dx, 0.5 * dx) < f.radius - 1e-6 * dx:
            k += 1
        if math.hypot(0.5 * dx, 0.5 * dx) < f.radius - 1e-6 * dx:
            return centre[1] - (k + 1) * dx, centre[1] + (k + 1) * dx
        return None


@register_wall("cylinder")
class CylinderWall(WallShape):
    """A vertical cylindrical shell (a manhole shaft, a round tank): ``layers`` rings outside the radius from
    z_min to z_max, with ``bottom`` a disk of layers below z_min; ghosts mirrored through the nearest point of the
    interior cylinder."""

    shell = True
    joins_by_distance = True

    def positions(self) -> np.ndarray:
        w = self.model
        return cylinder_wall(w.center, w.radius, w.z_min, w.z_max, self.lattice.dx, self.layers, w.bottom)

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        w = self.model
        return cylinder_wall_volumes(pos, w.center, w.radius, w.z_min, self.lattice.dx)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = self.model
        return cylinder_wall_ghosts(pos, w.center, w.radius, w.z_min, w.z_max)

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        w = self.model
        return in_cylinder_band(pos, w.center, w.radius, w.z_min, w.z_max, self.band, w.bottom, self.lattice.dx)

    def interior_mask(self, pos: np.ndarray) -> np.ndarray:
        w = self.model
        return in_cylinder(pos, w.center, w.radius, w.z_min, w.z_max, TOL * self.lattice.dx)

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """With its bottom: z_min strictly inside the radius (to 1e-6·dx); none without."""
        w = self.model
        if not w.bottom:
            return super().bed_height(xy)
        xy = np.asarray(xy, float)
        inside = np.hypot(xy[:, 0] - w.center[0], xy[:, 1] - w.center[1]) < w.radius - TOL * self.lattice.dx
        return np.where(inside, float(w.z_min), np.nan)

    def band_bounds(self) -> tuple[list[float], list[float]]:
        w, t = self.model, self.band
        (x, y), r = w.center, w.radius + t
        return [x - r, y - r, w.z_min - (t if w.bottom else 0.0)], [x + r, y + r, w.z_max]

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """The shell's rings (:func:`shell_count`), and a bottom disk's area / dx² × layers."""
        w, dx, layers = self.model, self.lattice.dx, self.layers
        shell = shell_count(w.radius, w.z_max - w.z_min, dx, layers)
        if not w.bottom:
            return (shell,)
        return shell, math.pi * (w.radius + layers * dx) ** 2 / dx**2 * layers

    def shaft(self) -> tuple[list[float], float, float, float] | None:
        w = self.model
        return list(w.center), w.radius, w.z_min, w.z_max


@register_wall("pipe")
class PipeWall(WallShape):
    """A circular pipe's shell along x, y or z, both ends open: a cylinder's shell in the pipe's frame."""

    shell = True
    joins_by_distance = True

    def positions(self) -> np.ndarray:
        w = self.model
        perm, c, s0, s1 = pipe_frame(w)
        return to_global(cylinder_wall(c, w.radius, s0, s1, self.lattice.dx, self.layers), perm)

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        w = self.model
        perm, c, s0, _ = pipe_frame(w)
        return cylinder_wall_volumes(to_local(pos, perm), c, w.radius, s0, self.lattice.dx)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        w = self.model
        perm, c, s0, s1 = pipe_frame(w)
        node, normal = cylinder_wall_ghosts(to_local(pos, perm), c, w.radius, s0, s1)
        return to_global(node, perm), to_global(normal, perm)

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        w = self.model
        perm, c, s0, s1 = pipe_frame(w)
        return in_cylinder_band(to_local(pos, perm), c, w.radius, s0, s1, self.band, False, self.lattice.dx)

    def interior_mask(self, pos: np.ndarray) -> np.ndarray:
        w = self.model
        perm, c, s0, s1 = pipe_frame(w)
        return in_cylinder(to_local(pos, perm), c, w.radius, s0, s1, TOL * self.lattice.dx)

    def band_bounds(self) -> tuple[list[float], list[float]]:
        """The pipe's bounding box, its radius grown by the band across the axis, not along it."""
        perm, c, s0, s1 = pipe_frame(self.model)
        r = self.model.radius + self.band
        lo, hi = [0.0] * 3, [0.0] * 3
        for k, (a, b) in zip(perm, ((c[0] - r, c[0] + r), (c[1] - r, c[1] + r), (s0, s1))):
            lo[k], hi[k] = a, b
        return lo, hi

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """The shell's rings (:func:`shell_count`) over its length less what lies inside vertical shafts."""
        w = self.model
        _, _, s0, s1 = pipe_frame(w)
        inside = sum(pipe_length_in_shaft(w, shaft) for shaft in (o.shaft() for o in walls) if shaft is not None)
        return (shell_count(w.radius, max(s1 - s0 - inside, 0.0), self.lattice.dx, self.layers),)
