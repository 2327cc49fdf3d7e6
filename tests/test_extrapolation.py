"""Open-boundary buffer extrapolation: first-order corrected ghost-node interpolation and fallbacks."""

import math

import numpy as np
import pytest

from floodsph.nnps.cell_list import CellGrid, CellList
from floodsph.particles import KIND_BUFFER, KIND_FLUID, KIND_WALL, ParticleSet
from floodsph.physics.extrapolation import (
    METHOD_FIRST_ORDER,
    METHOD_NONE,
    METHOD_SHEPARD,
    BufferExtrapolator,
)
from floodsph.physics.kernels import kernel_tuple
from floodsph.physics.zones import (
    DENSITY_EXTRAPOLATED,
    DENSITY_HYDROSTATIC,
    DENSITY_IMPOSED,
    VELOCITY_EXTRAPOLATED,
    VELOCITY_IMPOSED,
    OpenBoundaryZone,
    pack_zones,
)

DX = 0.01
H = math.sqrt(2.0) * DX
RHO0 = 1000.0
NX = 30  # lattice columns, x in (0, 30 dx)
SENTINEL_RHO = 777.0
SENTINEL_VEL = (0.5, -0.25)


def _zone(vel_mode=VELOCITY_EXTRAPOLATED, rho_mode=DENSITY_EXTRAPOLATED, index=0):
    return OpenBoundaryZone(
        index=index, name=f"z{index}", is_inlet=True,
        origin=np.array([0.0, 0.0]), tangent=np.array([1.0, 0.0]), normal=np.array([0.0, 1.0]),
        length=NX * DX, layers=3, width=3 * DX, tracer=1,
        velocity_mode=vel_mode, velocity_table=np.array([[0.0, *SENTINEL_VEL]]),
        density_mode=rho_mode, density_value=RHO0,
    )


def _lattice(z_rows, jitter=0.0, seed=0):
    """Square lattice of NX columns at x = (i + ½) dx and the given row heights (in dx)."""
    i, k = np.meshgrid(np.arange(NX), np.asarray(z_rows, dtype=float), indexing="ij")
    pos = np.c_[(i.ravel() + 0.5) * DX, k.ravel() * DX]
    if jitter:
        pos += np.random.default_rng(seed).uniform(-jitter, jitter, pos.shape) * DX
    return pos


def _build(fluid_pos, buffer_pos, field_rho, field_vel, wall_pos=None, wall_rho=1500.0, wall_vel=(9.0, 9.0)):
    """Sorted ParticleSet (fluid with the given fields, buffer with sentinel values) and its cell list."""
    parts = [fluid_pos, buffer_pos] + ([wall_pos] if wall_pos is not None else [])
    pos = np.vstack(parts)
    nf, nb = len(fluid_pos), len(buffer_pos)
    nw = 0 if wall_pos is None else len(wall_pos)
    n = nf + nb + nw
    kind = np.r_[np.full(nf, KIND_FLUID), np.full(nb, KIND_BUFFER), np.full(nw, KIND_WALL)]
    zone = np.r_[np.full(nf, -1), np.zeros(nb), np.full(nw, -1)]
    rho = np.r_[field_rho(fluid_pos), np.full(nb, SENTINEL_RHO), np.full(nw, wall_rho)]
    vel = np.vstack([field_vel(fluid_pos), np.tile(SENTINEL_VEL, (nb, 1)), np.tile(wall_vel, (nw, 1))])
    mass = np.full(n, RHO0 * DX * DX)
    cap = n + 8
    ps = ParticleSet.from_arrays(pos, kind, mass, rho, vel=vel, capacity=cap, zone=zone)
    lo, hi = pos.min(axis=0), pos.max(axis=0)
    cl = CellList(CellGrid.covering(lo, hi, 2 * H * 1.02), cap)
    cl.sort(ps, ParticleSet.empty(2, cap))
    return ps, cl


def _buffer_pos(layers=3, jitter=0.0, seed=1):
    pos = _lattice([-(k + 0.5) for k in range(layers)])
    if jitter:
        pos += np.random.default_rng(seed).uniform(-jitter, jitter, pos.shape) * DX
    return pos


def _rho_lin(p):
    return 1000.0 + 200.0 * p[:, 0] - 300.0 * p[:, 1]


def _vel_lin(p):
    return np.c_[0.1 + 2.0 * p[:, 0] - 3.0 * p[:, 1], -0.2 + 1.5 * p[:, 0] + 0.5 * p[:, 1]]


def _buffers(ps):
    return np.flatnonzero(ps.kind[: ps.n] == KIND_BUFFER)


def _ghost(ps, b):
    g = ps.pos[b].copy()
    g[:, 1] = -g[:, 1]  # boundary z = 0, normal +z: x_g = x_p + 2 s n
    return g


def _apply(ps, cl, zones, **kw):
    ext = BufferExtrapolator(kernel_tuple(2, H), **kw)
    return ext.apply(ps, cl, pack_zones(zones, 2)).copy()


@pytest.mark.parametrize("jitter", [0.0, 0.2])
def test_linear_field_reproduced_exactly_where_the_ghost_support_is_full(jitter):
    fluid = _lattice(np.arange(20) + 0.5, jitter=jitter, seed=3)
    ps, cl = _build(fluid, _buffer_pos(jitter=0.5 * jitter), _rho_lin, _vel_lin)
    method = _apply(ps, cl, [_zone()])
    b = _buffers(ps)
    g = _ghost(ps, b)
    # ghost support (radius 2h) fully inside the fluid block x ∈ (0, 30dx), z ∈ (0, 20dx)
    inside = (g[:, 0] > 2 * H + 0.3 * DX) & (g[:, 0] < NX * DX - 2 * H - 0.3 * DX) & (g[:, 1] > 0.0)
    assert inside.sum() > 30
    assert np.all(method[b[inside]] == METHOD_FIRST_ORDER)
    first = b[method[b] == METHOD_FIRST_ORDER]
    p = ps.pos[first]
    np.testing.assert_allclose(ps.rho[first], _rho_lin(p), rtol=1e-10, atol=0.0)
    np.testing.assert_allclose(ps.vel[first], _vel_lin(p), rtol=0.0, atol=1e-10)
    # non-buffer particles are reported as untouched
    assert np.all(method[ps.kind[: ps.n] != KIND_BUFFER] == METHOD_NONE)


def test_thin_layer_falls_back_to_shepard_within_the_neighbour_range():
    fluid = _lattice([0.5])  # one row: the first ghost row lies on the free surface row
    ps, cl = _build(fluid, _buffer_pos(), _rho_lin, _vel_lin)
    method = _apply(ps, cl, [_zone()])
    b = _buffers(ps)
    g = _ghost(ps, b)
    interior = (g[:, 0] > 3 * DX) & (g[:, 0] < (NX - 3) * DX)
    assert np.all(method[b[interior]] == METHOD_SHEPARD)
    f = np.flatnonzero(ps.kind[: ps.n] == KIND_FLUID)
    for k, a in enumerate(b[interior]):
        gk = g[interior][k]
        nb = f[np.linalg.norm(ps.pos[f] - gk, axis=1) < 2 * H]
        assert nb.size > 0
        assert ps.rho[nb].min() - 1e-9 <= ps.rho[a] <= ps.rho[nb].max() + 1e-9
        for c in range(2):
            assert ps.vel[nb, c].min() - 1e-12 <= ps.vel[a, c] <= ps.vel[nb, c].max() + 1e-12


def test_default_threshold_first_order_with_a_cut_support_shepard_when_degenerate():
    # two rows, free surface at z = 2dx. Ghost rows at z = 0.5dx and 1.5dx: support cut by the
    # boundary line and the surface, still first order (exact); z = 2.5dx: above the surface, only
    # the kernel tail reaches the fluid (|det Â| ≈ 2e-3) -> Shepard
    fluid = _lattice([0.5, 1.5])
    ps, cl = _build(fluid, _buffer_pos(), _rho_lin, _vel_lin)
    method = _apply(ps, cl, [_zone()])
    b = _buffers(ps)
    g = _ghost(ps, b)
    interior = (g[:, 0] > 3 * DX) & (g[:, 0] < (NX - 3) * DX)
    layer = np.rint(g[:, 1] / DX - 0.5).astype(int)
    first = b[interior & (layer <= 1)]
    assert np.all(method[first] == METHOD_FIRST_ORDER)
    np.testing.assert_allclose(ps.rho[first], _rho_lin(ps.pos[first]), rtol=1e-10)
    assert np.all(method[b[interior & (layer == 2)]] == METHOD_SHEPARD)


def test_few_neighbours_fall_back_to_shepard():
    # three fluid particles near the first ghost node: |det Â| ~ 1e-2 < det_min and < n_shepard_min
    fluid = np.array([[14.5, 0.5], [15.5, 0.5], [14.5, 1.5]]) * DX
    buf = np.array([[14.5, -0.5]]) * DX
    ps, cl = _build(fluid, buf, _rho_lin, _vel_lin)
    method = _apply(ps, cl, [_zone()])
    b = _buffers(ps)
    assert method[b[0]] == METHOD_SHEPARD
    f = np.flatnonzero(ps.kind[: ps.n] == KIND_FLUID)
    assert ps.rho[f].min() <= ps.rho[b[0]] <= ps.rho[f].max()
    # with the neighbour-count rule disabled and a tiny threshold the 3×3 solve runs and is exact
    ps, cl = _build(fluid, buf, _rho_lin, _vel_lin)
    method = _apply(ps, cl, [_zone()], det_min=1e-6, n_shepard_min=3)
    b = _buffers(ps)
    assert method[b[0]] == METHOD_FIRST_ORDER
    np.testing.assert_allclose(ps.rho[b], _rho_lin(ps.pos[b]), rtol=1e-10)


def test_no_fluid_neighbour_keeps_the_previous_value():
    fluid = _lattice(np.arange(10, 15) + 0.5)  # starts 10 dx above the boundary: out of reach
    ps, cl = _build(fluid, _buffer_pos(), _rho_lin, _vel_lin)
    method = _apply(ps, cl, [_zone()])
    b = _buffers(ps)
    assert np.all(method[b] == METHOD_NONE)
    assert np.all(ps.rho[b] == SENTINEL_RHO)
    assert np.all(ps.vel[b] == np.array(SENTINEL_VEL))


@pytest.mark.parametrize(
    "vel_mode, rho_mode",
    [(VELOCITY_IMPOSED, DENSITY_EXTRAPOLATED), (VELOCITY_EXTRAPOLATED, DENSITY_HYDROSTATIC),
     (VELOCITY_IMPOSED, DENSITY_IMPOSED)],
)
def test_only_extrapolated_quantities_are_written(vel_mode, rho_mode):
    fluid = _lattice(np.arange(20) + 0.5)
    ps, cl = _build(fluid, _buffer_pos(), _rho_lin, _vel_lin)
    method = _apply(ps, cl, [_zone(vel_mode, rho_mode)])
    b = _buffers(ps)
    p = ps.pos[b]
    if rho_mode == DENSITY_EXTRAPOLATED:
        assert np.all(ps.rho[b] != SENTINEL_RHO)
        np.testing.assert_allclose(ps.rho[b], _rho_lin(p), rtol=1e-10)
    else:
        assert np.all(ps.rho[b] == SENTINEL_RHO)
    if vel_mode == VELOCITY_EXTRAPOLATED:
        np.testing.assert_allclose(ps.vel[b], _vel_lin(p), atol=1e-10)
    else:
        assert np.all(ps.vel[b] == np.array(SENTINEL_VEL))
    if vel_mode == VELOCITY_IMPOSED and rho_mode != DENSITY_EXTRAPOLATED:
        assert np.all(method[b] == METHOD_NONE)
    else:
        assert np.all(method[b] == METHOD_FIRST_ORDER)


@pytest.mark.parametrize("rows, expected", [(np.arange(20) + 0.5, METHOD_FIRST_ORDER), ([0.5], METHOD_SHEPARD)])
def test_constant_field_is_reproduced_on_both_branches_and_walls_are_ignored(rows, expected):
    fluid = _lattice(rows, jitter=0.15, seed=7)
    # wall particles right next to the ghost nodes, with other values: must not be used
    walls = _lattice([0.2]) + np.array([0.5 * DX, 0.0])
    ps, cl = _build(
        fluid, _buffer_pos(), lambda p: np.full(len(p), 1003.5), lambda p: np.tile([0.3, -0.7], (len(p), 1)),
        wall_pos=walls,
    )
    method = _apply(ps, cl, [_zone()])
    b = _buffers(ps)
    g = _ghost(ps, b)
    interior = (g[:, 0] > 3 * DX) & (g[:, 0] < (NX - 3) * DX)
    sel = b[interior & (g[:, 1] < DX)]  # first buffer layer
    assert np.all(method[sel] == expected)
    touched = b[method[b] != METHOD_NONE]
    np.testing.assert_allclose(ps.rho[touched], 1003.5, rtol=1e-12)
    np.testing.assert_allclose(ps.vel[touched], np.tile([0.3, -0.7], (touched.size, 1)), rtol=0, atol=1e-12)


def test_a_3d_particle_set_without_zones_is_left_alone():
    """3D sets take the 4×4 path (tests/test_three_d.py checks it); with no zone there is nothing to do."""
    ps = ParticleSet.empty(3, 4)
    cl = CellList(CellGrid.covering(np.zeros(3), np.ones(3), 0.5), 4)
    assert BufferExtrapolator(kernel_tuple(3, 0.1)).apply(ps, cl, pack_zones([], 3)).size == 0
