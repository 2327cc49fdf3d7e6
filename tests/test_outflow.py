"""Outlet pressure feedback (physics/outflow.py): exact on analytical pressure fields, off where it must be."""

import math

import numpy as np
import pytest

from floodsph.case.build import build_case
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import validate_config
from floodsph.nnps.cell_list import CellGrid, CellList
from floodsph.particles import KIND_BUFFER, KIND_FLUID, ParticleSet
from floodsph.physics.constants import PhysicsConstants
from floodsph.physics.kernels import kernel_tuple
from floodsph.physics.outflow import OutflowFeedback
from floodsph.physics.zones import (
    DENSITY_HYDROSTATIC,
    DENSITY_IMPOSED,
    VELOCITY_EXTRAPOLATED,
    OpenBoundaryZone,
    pack_zones,
)

DX = 0.01
H = math.sqrt(2.0) * DX
RHO0 = 1000.0
C0 = 20.0
C_REF = 1.0
NX = 20


def _constants(gravity):
    return PhysicsConstants(2, DX, H, RHO0, 7.0, C0, 0.02, gravity)


def _zone(rho_mode, density_value=RHO0, water_level=0.0, feedback_speed=C_REF):
    return OpenBoundaryZone(
        index=0, name="drain", is_inlet=False,
        origin=np.array([0.0, 0.0]), tangent=np.array([1.0, 0.0]), normal=np.array([0.0, 1.0]),
        length=NX * DX, layers=3, width=3 * DX, tracer=0,
        velocity_mode=VELOCITY_EXTRAPOLATED, velocity_table=np.zeros((1, 3)),
        density_mode=rho_mode, density_value=density_value, water_level=water_level, feedback_speed=feedback_speed,
    )


def _density(c, pressure):
    """Inverse Tait EOS [kg/m³] of a pressure [Pa]."""
    return RHO0 * (1.0 + pressure / c.B) ** (1.0 / c.gamma)


def _setup(c, fluid_pressure, jitter, seed=0):
    """Jittered fluid lattice above z = 0 with the given pressure field, three buffer layers below it
    (velocity (0.1, −0.2) m/s), sorted with its cell list."""
    rng = np.random.default_rng(seed)
    i, k = np.meshgrid(np.arange(NX), np.arange(12), indexing="ij")
    fluid = np.c_[(i.ravel() + 0.5) * DX, (k.ravel() + 0.5) * DX]
    fluid += rng.uniform(-jitter, jitter, fluid.shape) * DX
    fluid[:, 1] = np.abs(fluid[:, 1])  # stay above the line
    i, k = np.meshgrid(np.arange(NX), np.arange(3), indexing="ij")
    buffer = np.c_[(i.ravel() + 0.5) * DX, -(k.ravel() + 0.5) * DX]
    pos = np.vstack([fluid, buffer])
    nf, nb = len(fluid), len(buffer)
    kind = np.r_[np.full(nf, KIND_FLUID), np.full(nb, KIND_BUFFER)]
    zone = np.r_[np.full(nf, -1), np.zeros(nb)]
    rho = np.r_[_density(c, fluid_pressure(fluid)), np.full(nb, RHO0)]
    vel = np.vstack([np.zeros((nf, 2)), np.tile([0.1, -0.2], (nb, 1))])
    mass = np.full(nf + nb, RHO0 * DX * DX)
    cap = nf + nb + 4
    ps = ParticleSet.from_arrays(pos, kind, mass, rho, vel=vel, capacity=cap, zone=zone)
    cl = CellList(CellGrid.covering(pos.min(axis=0), pos.max(axis=0), 2 * H * 1.02), cap)
    cl.sort(ps, ParticleSet.empty(2, cap))
    return ps, cl


def _apply(c, zone, ps, cl):
    fb = OutflowFeedback(kernel_tuple(2, H), c)
    correction = fb.apply(ps, cl, pack_zones([zone], 2))
    buf = ps.kind[: ps.n] == KIND_BUFFER
    return correction, ps.vel[: ps.n][buf], fb


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_fluid_hydrostatic_at_the_imposed_pressure_leaves_the_velocity_alone(jitter):
    """Fluid hydrostatic with P = 1500 Pa on the boundary line, outlet imposing 1500 Pa: ΔP = 0 to
    round-off for any arrangement (the reference is averaged like the pressure), velocity unchanged."""
    c = _constants((0.0, -9.81))
    p_line = 1500.0
    zone = _zone(DENSITY_IMPOSED, density_value=_density(c, p_line))
    ps, cl = _setup(c, lambda x: p_line - RHO0 * 9.81 * x[:, 1], jitter)
    correction, vel, fb = _apply(c, zone, ps, cl)
    assert fb.valid[: ps.n].sum() == 60  # every buffer particle's ghost node lies in the fluid
    assert abs(correction[0]) < 1e-9
    np.testing.assert_allclose(vel, np.tile([0.1, -0.2], (60, 1)), atol=1e-9)


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_hydrostatic_mode_reference_is_the_water_level(jitter):
    """Hydrostatic mode below z_s = 0.1 m with fluid hydrostatic under z_s + 0.02 m: ΔP = ρ0 g 0.02 m
    exactly, so every buffer particle gets ΔP/(ρ0 c_ref) = 0.1962 m/s more outflow (along −n)."""
    c = _constants((0.0, -9.81))
    zone = _zone(DENSITY_HYDROSTATIC, water_level=0.1)
    ps, cl = _setup(c, lambda x: RHO0 * 9.81 * (0.12 - x[:, 1]), jitter, seed=2)
    correction, vel, _ = _apply(c, zone, ps, cl)
    du = RHO0 * 9.81 * 0.02 / (RHO0 * C_REF)
    assert correction[0] == pytest.approx(du, rel=1e-9)
    np.testing.assert_allclose(vel, np.tile([0.1, -0.2 - du], (60, 1)), rtol=0, atol=1e-9)


def test_pressure_deficit_draws_water_back_and_no_feedback_speed_means_none():
    """No gravity: a fluid 50 Pa below the imposed pressure slows the outflow by 50/(ρ0 c_ref); a zone
    with feedback_speed 0 (pure extrapolation) is left untouched."""
    c = _constants((0.0, 0.0))
    ps, cl = _setup(c, lambda x: np.full(len(x), 950.0), 0.2, seed=4)
    correction, vel, _ = _apply(c, _zone(DENSITY_IMPOSED, density_value=_density(c, 1000.0)), ps, cl)
    assert correction[0] == pytest.approx(-0.05, rel=1e-9)
    np.testing.assert_allclose(vel[:, 1], -0.2 + 0.05, atol=1e-12)
    ps, cl = _setup(c, lambda x: np.full(len(x), 950.0), 0.2, seed=4)
    correction, vel, _ = _apply(c, _zone(DENSITY_IMPOSED, feedback_speed=0.0), ps, cl)
    assert correction[0] == 0.0
    np.testing.assert_array_equal(vel, np.tile([0.1, -0.2], (60, 1)))


def _tank(velocity, density=None, kind="outlet"):
    ob = {"name": "drain", "kind": kind, "start": [0.25, 0.0], "end": [0.35, 0.0], "normal": [0.0, 1.0],
          "velocity": velocity}
    if density is not None:
        ob["density"] = density
    return {
        "case": {"name": "tank"}, "domain": {"min": [-0.1, -0.15], "max": [0.5, 0.5]},
        "particles": {"dx": DX}, "time": {"t_end": 0.1, "output_interval": 0.05},
        "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.1]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.35],
                  "openings": [{"start": [0.25, 0.0], "end": [0.35, 0.0]}]}],
        "open_boundary": [ob],
    }


def test_feedback_is_on_by_default_for_pressure_outlets_with_the_long_wave_speed():
    """c_ref = √(g H_max) over the deepest water (the 0.1 m block); sound speed c0 without gravity."""
    case = build_case(validate_config(_tank({"mode": "extrapolated"}, {"mode": "pressure", "value": 981.0})))
    assert case.zones[0].feedback_speed == pytest.approx(math.sqrt(9.81 * 0.1))
    cfg = _tank({"mode": "extrapolated"}, {"mode": "imposed"})
    cfg["physics"] = {"gravity": [0.0, 0.0], "c0": 15.0}
    case = build_case(validate_config(cfg))
    assert case.zones[0].feedback_speed == 15.0
    case = build_case(validate_config(_tank({"mode": "extrapolated", "pressure_feedback": False},
                                            {"mode": "pressure", "value": 981.0})))
    assert case.zones[0].feedback_speed == 0.0


@pytest.mark.parametrize("velocity,density,kind", [
    ({"mode": "extrapolated", "pressure_feedback": True}, {"mode": "extrapolated"}, "outlet"),
    ({"mode": "extrapolated", "pressure_feedback": True}, None, "inlet"),
])
def test_feedback_where_it_cannot_apply_is_a_load_error(velocity, density, kind):
    with pytest.raises(CaseConfigError, match="pressure_feedback.*needs an outlet with an imposed density"):
        validate_config(_tank(velocity, density, kind))


# ----------------------------------------------------------------------------- 3D

def _setup_3d(c, fluid_pressure, jitter, seed=0, n=8):
    """The 3D twin of _setup: a jittered n × n × 12 fluid lattice above the plane z = 0, three buffer layers
    below it (velocity (0.1, 0.05, −0.2) m/s), sorted with its cell list."""
    rng = np.random.default_rng(seed)
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(12), indexing="ij")
    fluid = np.c_[(i.ravel() + 0.5) * DX, (j.ravel() + 0.5) * DX, (k.ravel() + 0.5) * DX]
    fluid += rng.uniform(-jitter, jitter, fluid.shape) * DX
    fluid[:, 2] = np.abs(fluid[:, 2])
    i, j, k = np.meshgrid(np.arange(n), np.arange(n), np.arange(3), indexing="ij")
    buffer = np.c_[(i.ravel() + 0.5) * DX, (j.ravel() + 0.5) * DX, -(k.ravel() + 0.5) * DX]
    pos = np.vstack([fluid, buffer])
    nf, nb = len(fluid), len(buffer)
    kind = np.r_[np.full(nf, KIND_FLUID), np.full(nb, KIND_BUFFER)]
    zone = np.r_[np.full(nf, -1), np.zeros(nb)]
    rho = np.r_[_density(c, fluid_pressure(fluid)), np.full(nb, RHO0)]
    vel = np.vstack([np.zeros((nf, 3)), np.tile([0.1, 0.05, -0.2], (nb, 1))])
    mass = np.full(nf + nb, RHO0 * DX**3)
    cap = nf + nb + 4
    ps = ParticleSet.from_arrays(pos, kind, mass, rho, vel=vel, capacity=cap, zone=zone)
    cl = CellList(CellGrid.covering(pos.min(axis=0), pos.max(axis=0), 2 * H3 * 1.02), cap)
    cl.sort(ps, ParticleSet.empty(3, cap))
    return ps, cl


H3 = 1.5 * DX


def _zone_3d(rho_mode, density_value=RHO0, water_level=0.0, n=8):
    half = 0.5 * n * DX
    return OpenBoundaryZone(
        index=0, name="drain", is_inlet=False, origin=np.array([half, half, 0.0]), tangent=np.array([1.0, 0.0, 0.0]),
        normal=np.array([0.0, 0.0, 1.0]), length=0.0, layers=3, width=3 * DX, tracer=0,
        velocity_mode=VELOCITY_EXTRAPOLATED, velocity_table=np.zeros((1, 4)), density_mode=rho_mode,
        density_value=density_value, water_level=water_level, feedback_speed=C_REF, shape=2,
        tangent2=np.array([0.0, 1.0, 0.0]), half_a=half, half_b=half)


@pytest.mark.parametrize("jitter", [0.0, 0.3])
def test_3d_outlet_feedback_is_zero_at_the_imposed_pressure_and_exact_for_a_higher_water_level(jitter):
    """The 3D ghost-node pass: fluid hydrostatic with 1500 Pa on the outlet's plane and the outlet imposing
    1500 Pa leaves every buffer velocity alone; a hydrostatic outlet below z_s = 0.1 m under fluid hydrostatic
    to z_s + 0.02 m drains ρ0 g 0.02 m / (ρ0 c_ref) = 0.1962 m/s faster along −n, for any arrangement."""
    c = PhysicsConstants(3, DX, H3, RHO0, 7.0, C0, 0.02, (0.0, 0.0, -9.81))
    p_line = 1500.0
    fb = OutflowFeedback(kernel_tuple(3, H3), c)
    ps, cl = _setup_3d(c, lambda x: p_line - RHO0 * 9.81 * x[:, 2], jitter)
    correction = fb.apply(ps, cl, pack_zones([_zone_3d(DENSITY_IMPOSED, density_value=_density(c, p_line))], 3))
    buf = ps.kind[: ps.n] == KIND_BUFFER
    assert fb.valid[: ps.n].sum() == 192  # every buffer particle's ghost node lies in the fluid
    assert abs(correction[0]) < 1e-9
    np.testing.assert_allclose(ps.vel[: ps.n][buf], np.tile([0.1, 0.05, -0.2], (192, 1)), atol=1e-9)
    ps, cl = _setup_3d(c, lambda x: RHO0 * 9.81 * (0.12 - x[:, 2]), jitter, seed=2)
    correction = fb.apply(ps, cl, pack_zones([_zone_3d(DENSITY_HYDROSTATIC, water_level=0.1)], 3))
    buf = ps.kind[: ps.n] == KIND_BUFFER  # this set's own sort order
    du = RHO0 * 9.81 * 0.02 / (RHO0 * C_REF)
    assert correction[0] == pytest.approx(du, rel=1e-9)
    np.testing.assert_allclose(ps.vel[: ps.n][buf], np.tile([0.1, 0.05, -0.2 - du], (192, 1)), rtol=0, atol=1e-9)
