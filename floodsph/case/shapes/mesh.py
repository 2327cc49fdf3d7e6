"""Mesh shapes (3D): the solid inside a closed triangle mesh read from a file (STL, OBJ or PLY, through trimesh), as a
wall ([[wall]] shape = "mesh": the lattice points within layers·dx inside its surface, fluid outside) or as water
([[fluid]] shape = "mesh": the lattice points inside it); the file's reading, checks and placement."""

from __future__ import annotations

import functools
import math
import os
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from floodsph.case.geometry import TOL, inside_box
from floodsph.case.shapes.base import FluidShape, WallShape, register_fluid, register_wall
from floodsph.case.site import SiteFrame
from floodsph.config.errors import CaseConfigError

# trimesh (and the rtree and scipy its ray and proximity queries need) is imported where it is used: a case without
# a mesh validates without them

MESH_SUFFIXES = (".stl", ".obj", ".ply")  #: the mesh formats read (trimesh)
#: the largest turning angle [rad] between the faces of a convex edge counted in a band's budget
#: (:func:`band_volume`): the wedge that a knife edge's two slabs share is bounded by the solid, not by tan(β/2)
MAX_WEDGE_ANGLE = 2.0 * math.pi / 3.0
#: the sideways shifts of a vertical ray cast again (:func:`column_hits`), × the mesh's largest extent
RECAST_SHIFTS = ((0.0, 0.0), (1.0e-6, 1.618e-6), (-1.414e-6, 0.577e-6))


def _refuse(file: str, why: str) -> CaseConfigError:
    """The CaseConfigError on the field ``file`` (its entry prefixes the index: config/load.py) naming the file."""
    return CaseConfigError([("file", f"{file!r}: {why}")])


def mesh_problem(mesh) -> str | None:
    """Why the trimesh ``mesh`` bounds no solid, or None: it has no triangles; it is not closed (watertight: every
    edge on exactly two triangles); its triangles are wound inconsistently; or it encloses no or a negative volume
    (wound inward: the normals point into the solid). Nothing is repaired: the message names trimesh's repair."""
    if len(mesh.faces) == 0:
        return "holds no triangles (not a mesh, or an empty one)"
    _, on = np.unique(mesh.edges_sorted, axis=0, return_counts=True)
    boundary, shared = int((on == 1).sum()), int((on > 2).sum())
    if boundary or shared:
        what = ([f"{boundary} boundary edge{'s' if boundary != 1 else ''} on one triangle only"] if boundary else []) \
            + ([f"{shared} edge{'s' if shared != 1 else ''} on more than two triangles"] if shared else [])
        return (f"the mesh is not closed (not watertight: {', '.join(what)}), so it bounds no solid; close it in "
                "the modeller (trimesh.repair.fill_holes could close small holes; floodsph repairs nothing)")
    if not mesh.is_winding_consistent:
        return ("its triangles are wound inconsistently (some normals point into the solid, some out); "
                "trimesh.repair.fix_normals could orient them")
    volume = float(mesh.volume)
    if volume == 0.0 or abs(volume) <= 1e-12 * float(np.ptp(mesh.bounds, axis=0).max()) ** 3:
        return "the closed mesh encloses no volume"
    if volume < 0.0:
        return (f"its triangles are wound inward (volume {volume:.4g} < 0: the normals point into the solid); "
                "trimesh.repair.fix_normals or mesh.invert() turns them outward")
    return None


@functools.lru_cache(maxsize=16)
def _read_mesh(file: str, modified_ns: int, size: int):
    """The checked mesh of ``file`` at its modification time and size (the cache key: an edited file is read anew)."""
    import trimesh

    suffix = Path(file).suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise _refuse(file, f"a mesh file is STL, OBJ or PLY ({', '.join(MESH_SUFFIXES)}), not "
                      f"{suffix or 'a file without a suffix'}")
    try:
        mesh = trimesh.load(file, force="mesh")  # vertices merged: an STL's triangles share their edges
    except Exception as exc:  # trimesh raises many kinds for a file it cannot parse
        raise _refuse(file, f"cannot be read as a {suffix[1:].upper()} mesh ({type(exc).__name__}: {exc})") from None
    why = mesh_problem(mesh)
    if why:
        raise _refuse(file, why)
    return mesh


def _file_key(file: str) -> tuple[str, int, int]:
    """(file, modification time [ns], size [bytes]); a missing file is a CaseConfigError on ``file``."""
    try:
        st = os.stat(file)
    except OSError:
        raise CaseConfigError([("file", f"data file {file!r} not found (the path is relative to the case "
                                "file)")]) from None
    return file, st.st_mtime_ns, st.st_size


def read_mesh(file: str):
    """The closed mesh of ``file`` as trimesh reads it, in the file's own coordinates, read and checked
    (:func:`mesh_problem`) once per file; a file that cannot be read or bounds no solid is a CaseConfigError on
    ``file`` naming it."""
    return _read_mesh(*_file_key(file))


@functools.lru_cache(maxsize=16)
def _placed_mesh(file: str, modified_ns: int, size: int, scale: float, translate: tuple[float, ...],
                 site_origin: tuple[float, ...]):
    mesh = _read_mesh(file, modified_ns, size).copy()
    # x_case = scale·x_file + translate, then less the [site] origin (SiteFrame.to_case; zero unless georeferenced)
    mesh.vertices = SiteFrame(origin=site_origin).to_case(scale * np.asarray(mesh.vertices) + np.asarray(translate))
    return mesh


def placed_mesh(file: str, scale: float, translate: Sequence[float], site_origin: Sequence[float] = (0.0, 0.0, 0.0)):
    """The mesh of ``file`` in the case frame [m]: its coordinates × ``scale``, plus ``translate`` [m], then less
    ``site_origin`` [m] (the [site] origin of a georeferenced mesh, case/site.py). Placed once per (file, scale,
    translate, origin); shared, so never modified by its users."""
    return _placed_mesh(*_file_key(file), float(scale), tuple(float(c) for c in translate),
                        tuple(float(c) for c in site_origin))


def column_hits(mesh, xy: np.ndarray) -> np.ndarray:
    """Heights z [m] where the vertical lines through the points ``xy`` (m, 2) [m] cross the surface of the closed
    ``mesh``, sorted up each line and NaN-padded, (m, k): pairs (in, out) of the solid, one ray cast up each line
    (trimesh's ray casting). A closed surface is crossed an even number of times; a line through an edge or a vertex
    where the surface turns over (its silhouette) can count a crossing once, so a line with an odd count is cast
    again a hair aside (:data:`RECAST_SHIFTS`), and counts as crossing nothing if it is odd each time."""
    xy = np.asarray(xy, float).reshape(-1, 2)
    lo, hi = mesh.bounds
    size = float(np.max(hi - lo))
    lines = np.nonzero(inside_box(xy, lo[:2], hi[:2], 1e-9 * size))[0]
    line_of, z_of = [np.zeros(0, np.int64)], [np.zeros(0)]
    for shift in RECAST_SHIFTS:
        if len(lines) == 0:
            break
        origins = np.column_stack([xy[lines] + np.asarray(shift) * size, np.full(len(lines), lo[2] - 1.0 - size)])
        up = np.tile([0.0, 0.0, 1.0], (len(lines), 1))
        where, ray, _ = mesh.ray.intersects_location(origins, up, multiple_hits=True)  # unique hits per ray
        even = np.bincount(ray, minlength=len(lines)) % 2 == 0
        line_of.append(lines[ray[even[ray]]])
        z_of.append(where[even[ray], 2])
        lines = lines[~even]
    line_of, z_of = np.concatenate(line_of), np.concatenate(z_of)
    order = np.lexsort((z_of, line_of))
    line_of, z_of = line_of[order], z_of[order]
    count = np.bincount(line_of, minlength=len(xy))
    out = np.full((len(xy), int(count.max(initial=0))), np.nan)
    first = np.cumsum(count) - count
    out[line_of, np.arange(len(line_of)) - first[line_of]] = z_of
    return out


def inside_mesh(mesh, pos: np.ndarray, tol: float) -> np.ndarray:
    """Mask of the points ``pos`` (n, 3) [m] inside the closed ``mesh`` by more than ``tol`` [m] up and down their
    vertical line (:func:`column_hits`, one ray per distinct (x, y))."""
    pos = np.asarray(pos, float).reshape(-1, 3)
    out = np.zeros(len(pos), bool)
    lo, hi = mesh.bounds
    near = np.nonzero(inside_box(pos, lo, hi))[0]
    if len(near) == 0:
        return out
    xy, line = np.unique(pos[near, :2], axis=0, return_inverse=True)
    z = column_hits(mesh, xy)[line.ravel()]
    zp = pos[near, 2:3]
    out[near] = ((z[:, 0::2] + tol < zp) & (zp < z[:, 1::2] - tol)).any(axis=1)
    return out


def lattice_inside(mesh, origin, dx: float) -> np.ndarray:
    """Integer indices (n, 3) of the points origin + (i + ½)·dx of the global lattice strictly inside the closed
    ``mesh`` (by more than 1e-6·dx): each lattice column's runs of rows between the crossings of its vertical line
    (:func:`column_hits`), so that no lattice over the mesh's whole box is allocated."""
    o = np.asarray(origin, float)
    lo, hi = mesh.bounds
    first = np.ceil((lo - o) / dx - 0.5).astype(np.int64)  # the lowest index whose point is >= lo, per axis
    last = np.floor((hi - o) / dx - 0.5).astype(np.int64)
    n = last[:2] - first[:2] + 1
    if np.any(n <= 0):
        return np.zeros((0, 3), np.int64)
    ij = np.stack(np.meshgrid(np.arange(first[0], last[0] + 1), np.arange(first[1], last[1] + 1), indexing="ij"),
                  axis=-1).reshape(-1, 2)
    z = column_hits(mesh, o[:2] + (ij + 0.5) * dx)
    line, pair = np.nonzero(~np.isnan(z[:, 0::2]))
    tol = TOL * dx
    # rows k with z_in + tol < o_z + (k + ½)·dx < z_out − tol
    k_in = np.floor((z[line, 2 * pair] + tol - o[2]) / dx - 0.5).astype(np.int64) + 1
    k_out = np.ceil((z[line, 2 * pair + 1] - tol - o[2]) / dx - 0.5).astype(np.int64) - 1
    rows = np.maximum(k_out - k_in + 1, 0)
    run = np.repeat(np.arange(len(rows)), rows)
    k = k_in[run] + np.arange(len(run)) - np.repeat(np.cumsum(rows) - rows, rows)
    return np.column_stack([ij[line[run]], k])


def near_surface(idx: np.ndarray, steps: int) -> np.ndarray:
    """Mask of the lattice indices ``idx`` (n, 3) of a solid within ``steps`` lattice steps (along every axis at
    once: the Chebyshev distance) of a lattice point not in ``idx`` (scipy.ndimage erosion by a 3×3×3 cube)."""
    from scipy import ndimage

    if len(idx) == 0:
        return np.zeros(0, bool)
    low = idx.min(axis=0) - 1
    solid = np.zeros(tuple(idx.max(axis=0) - low + 2), bool)  # a free layer all round
    cell = tuple((idx - low).T)
    solid[cell] = True
    deep = ndimage.binary_erosion(solid, structure=np.ones((3, 3, 3), bool), iterations=steps)
    return ~deep[cell]


def surface_distance(mesh, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(closest surface points (n, 3) [m], distances (n,) [m], their triangles (n,)) of the points ``pos``
    (trimesh.proximity.closest_point)."""
    import trimesh

    pos = np.asarray(pos, float).reshape(-1, 3)
    if len(pos) == 0:
        return np.zeros((0, 3)), np.zeros(0), np.zeros(0, np.int64)
    closest, distance, triangle = trimesh.proximity.closest_point(mesh, pos)
    return np.asarray(closest, float), np.asarray(distance, float), np.asarray(triangle, np.int64)


def mesh_wall(mesh, origin, dx: float, layers: int) -> np.ndarray:
    """Wall particles [m] of the solid inside a closed ``mesh``: the points origin + (i + ½)·dx of the global
    lattice inside it (:func:`lattice_inside`) whose distance d to its surface is 1e-6·dx < d < layers·dx. Only the
    points within layers + 2 lattice steps of the outside (:func:`near_surface`) are measured: a point nearer the
    surface than layers·dx has a lattice point outside within layers·dx + √3/2·dx, unless a gap thinner than dx
    lies between."""
    idx = lattice_inside(mesh, origin, dx)
    pts = np.asarray(origin, float) + (idx[near_surface(idx, layers + 2)] + 0.5) * dx
    _, d, _ = surface_distance(mesh, pts)
    return pts[(d > TOL * dx) & (d < layers * dx)]


def mesh_wall_ghosts(mesh, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(x_g, n) of wall particles ``pos`` inside a closed ``mesh``: mirrored through the closest surface point p_s,
    x_g = x_w + 2 d n = 2 p_s − x_w, with d = |p_s − x_w| and n = (p_s − x_w)/d the outward unit normal there (into
    the fluid); a particle on the surface (d ≤ 1e-12 m) takes its triangle's normal."""
    closest, d, triangle = surface_distance(mesh, pos)
    on = d <= 1e-12
    n = np.empty_like(closest)
    n[~on] = (closest[~on] - pos[~on]) / d[~on, None]
    n[on] = np.asarray(mesh.face_normals)[triangle[on]]
    return pos + 2.0 * d[:, None] * n, n


def band_volume(mesh, band: float) -> float:
    """Volume [m³] within ``band`` = t [m] inside the surface of the closed ``mesh``, from its faces, edges and
    vertices: V_t ≈ A t − t² Σ_convex ℓ tan(β/2) + t² Σ_concave ℓ β/2 + (t³/3) Σ δ, with A its area, ℓ and β each
    edge's length and the angle between its two faces' normals, δ each vertex's angle defect. The slabs behind
    the faces of a convex edge overlap in a wedge of t² tan(β/2) per length (β at most
    :data:`MAX_WEDGE_ANGLE`), a concave edge's leave a sector of t² β/2 between them; the corners' term is a
    smooth surface's (Steiner: 4π t³/3 for a sphere, where a box's square corners make 8t³). Between 0 and
    the volume (a thin solid is band through and through)."""
    beta = np.asarray(mesh.face_adjacency_angles, float)
    ends = np.asarray(mesh.vertices)[mesh.face_adjacency_edges]
    length = np.linalg.norm(ends[:, 1] - ends[:, 0], axis=1)
    wedge = np.where(mesh.face_adjacency_convex, np.tan(0.5 * np.minimum(beta, MAX_WEDGE_ANGLE)), -0.5 * beta)
    corners = float(np.sum(mesh.vertex_defects)) / 3.0
    volume = float(mesh.area) * band - band**2 * float(np.sum(length * wedge)) + band**3 * corners
    return min(max(volume, 0.0), float(mesh.volume))


@register_wall("mesh")
class MeshWall(WallShape):
    """The solid inside a closed triangle mesh (a building, a bridge pier from a model): the global lattice points
    within ``layers``·dx inside its surface; ghosts mirrored through the closest surface point."""

    joins_by_distance = True  # off the other walls' lattice where they meet

    @property
    def mesh(self):
        return self.model.mesh()

    def positions(self) -> np.ndarray:
        return mesh_wall(self.mesh, self.lattice.origin, self.lattice.dx, self.layers)

    def volumes(self, pos: np.ndarray) -> np.ndarray:
        """dx³: the global lattice's cell."""
        return np.full(len(pos), self.lattice.dx**3)

    def ghosts(self, pos: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return mesh_wall_ghosts(self.mesh, pos)

    def band_mask(self, pos: np.ndarray) -> np.ndarray:
        """Inside the solid (by 1e-6·dx) and within layers·dx of its surface."""
        inside = self.solid_mask(pos)
        _, d, _ = surface_distance(self.mesh, np.asarray(pos, float)[inside])
        inside[np.nonzero(inside)[0][d >= self.band]] = False
        return inside

    def solid_mask(self, pos: np.ndarray) -> np.ndarray:
        """Inside the solid (by 1e-6·dx along the vertical)."""
        return inside_mesh(self.mesh, pos, TOL * self.lattice.dx)

    def bed_height(self, xy: np.ndarray) -> np.ndarray:
        """The solid's highest crossing over each (x, y), its top (the last crossing up a vertical ray through a
        closed surface leaves the solid upward); NaN off it."""
        z = column_hits(self.mesh, xy)
        top = np.full(len(z), np.nan)
        on = ~np.isnan(z[:, 0]) if z.shape[1] else np.zeros(len(z), bool)  # the crossings come first on a line
        if on.any():
            top[on] = np.nanmax(z[on], axis=1)
        return top

    def band_bounds(self) -> tuple[list[float], list[float]]:
        """The mesh's bounding box: its layers lie inside it."""
        return self.model.bounds()

    def budget_counts(self, walls: Sequence[WallShape]) -> tuple[float, ...]:
        """The volume within layers·dx inside the surface (:func:`band_volume`) / dx³."""
        return (band_volume(self.mesh, self.band) / self.lattice.dx**3,)


@register_fluid("mesh")
class MeshFluid(FluidShape):
    """Water filling a closed triangle mesh (a basin, a tank from a model): the global lattice points inside it."""

    @property
    def mesh(self):
        return self.model.mesh()

    def positions(self) -> np.ndarray:
        lat = self.lattice
        return np.asarray(lat.origin, float) + (lattice_inside(self.mesh, lat.origin, lat.dx) + 0.5) * lat.dx

    def inside(self, pos: np.ndarray) -> np.ndarray:
        return inside_mesh(self.mesh, pos, TOL * self.lattice.dx)

    def budget_count(self) -> float:
        """The mesh's volume / dx³."""
        return float(self.mesh.volume) / self.lattice.dx**3

    def row_span(self) -> tuple[float, float] | None:
        """The mesh's extent along z (at least dx)."""
        lo, hi = self.model.bounds()
        return lo[-1], max(hi[-1], lo[-1] + self.lattice.dx)
