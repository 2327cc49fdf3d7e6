"""OpenBoundaryZone: a resolved inlet/outlet (segment, inward normal, buffer, per-quantity modes)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

SHAPE_SEGMENT = 0  #: 2D: the segment origin + s·tangent, 0 ≤ s ≤ length
SHAPE_DISK = 1  #: 3D: the disk of radius half_a about origin in the plane ⟂ normal
SHAPE_RECTANGLE = 2  #: 3D: |s·tangent| ≤ half_a, |s·tangent2| ≤ half_b about origin


def plane_axes(normal) -> tuple[list[float], list[float]]:
    """The two in-plane unit axes (t1, t2) of a planar opening with unit ``normal`` (3 components): t1 is
    x projected onto the plane (y where the normal is along x), t2 = normal × t1."""
    n = [float(c) for c in normal]
    ref = [1.0, 0.0, 0.0] if abs(n[0]) < 0.9 else [0.0, 1.0, 0.0]
    d = sum(a * b for a, b in zip(ref, n))
    t1 = [r - d * c for r, c in zip(ref, n)]
    ln = sum(c * c for c in t1) ** 0.5
    t1 = [c / ln for c in t1]
    t2 = [n[1] * t1[2] - n[2] * t1[1], n[2] * t1[0] - n[0] * t1[2], n[0] * t1[1] - n[1] * t1[0]]
    return t1, t2


VELOCITY_IMPOSED = 0  #: velocity from ``velocity_table`` (constant, time series or flow rate)
VELOCITY_EXTRAPOLATED = 1  #: velocity extrapolated from the fluid at the mirrored ghost node

DENSITY_IMPOSED = 0  #: constant ``density_value`` (ρ0, or from an imposed pressure via the Tait EOS)
DENSITY_HYDROSTATIC = 1  #: ρ0(1 + ρ0 g (z_s − z)/B)^(1/γ) below ``water_level`` z_s
DENSITY_EXTRAPOLATED = 2  #: density extrapolated from the fluid at the mirrored ghost node


@dataclass(frozen=True)
class OpenBoundaryZone:
    """One open boundary, all SI units.

    The boundary is the segment ``origin + s·tangent``, 0 ≤ s ≤ ``length`` [m] (2D; a planar
    rectangle in 3D later), ``normal`` points into the fluid. Its buffer is the band of
    ``layers`` particle layers behind it: −``width`` ≤ (x − origin)·normal < 0 with
    ``width = layers·dx``. ``velocity_table`` has rows (t [s], v_x, v_z [m/s]) interpolated
    linearly in time and held constant outside its range (one row = constant velocity).
    ``feedback_speed`` c_ref [m/s] > 0 switches on the outlet's pressure feedback on the
    extrapolated velocity (physics/outflow.py); 0: pure extrapolation.
    """

    index: int
    name: str
    is_inlet: bool
    origin: np.ndarray
    tangent: np.ndarray
    normal: np.ndarray
    length: float
    layers: int
    width: float
    tracer: int
    velocity_mode: int
    velocity_table: np.ndarray
    density_mode: int
    density_value: float = 1000.0
    water_level: float = 0.0
    feedback_speed: float = 0.0
    kind: str = "inlet"  #: "inlet", "outlet" or "manhole" (the [[open_boundary]] kind)
    shape: int = SHAPE_SEGMENT  #: SHAPE_* code
    tangent2: np.ndarray | None = None  #: 3D: the second in-plane axis (None in 2D)
    half_a: float = 0.0  #: 3D: the disk's radius, or the rectangle's half-size along tangent [m]
    half_b: float = 0.0  #: 3D: the rectangle's half-size along tangent2 [m]
    #: 3D: (N, 3) centres of the buffer's columns on the opening's plane [m]; N·dx² is the area its flow carries
    columns: np.ndarray | None = None

    def velocity_at(self, t: float) -> np.ndarray:
        """Imposed velocity [m/s] at time t (zero vector if the velocity is extrapolated)."""
        dim = self.origin.size
        if self.velocity_mode != VELOCITY_IMPOSED:
            return np.zeros(dim)
        table = self.velocity_table
        return np.array([np.interp(t, table[:, 0], table[:, 1 + k]) for k in range(dim)])

    def max_imposed_speed(self) -> float:
        """Largest imposed speed [m/s] over the table (for the sound speed c0)."""
        if self.velocity_mode != VELOCITY_IMPOSED:
            return 0.0
        return float(np.linalg.norm(self.velocity_table[:, 1:], axis=1).max())


class ZoneArrays(NamedTuple):
    """Zone parameters as arrays for the Numba kernels (index = zone number), from :func:`pack_zones`."""

    origin: np.ndarray  #: (n_zones, dim) a point of each boundary line [m]
    tangent: np.ndarray  #: (n_zones, dim) unit tangent along the opening
    normal: np.ndarray  #: (n_zones, dim) unit normal into the fluid
    length: np.ndarray  #: opening length [m]
    width: np.ndarray  #: buffer width [m]
    is_inlet: np.ndarray  #: bool
    tracer: np.ndarray  #: int16 tracer given to fluid entering through an inlet
    velocity_mode: np.ndarray  #: int64 VELOCITY_* code
    density_mode: np.ndarray  #: int64 DENSITY_* code
    density_value: np.ndarray  #: imposed density [kg/m³]
    water_level: np.ndarray  #: hydrostatic water level z_s [m]
    feedback_speed: np.ndarray  #: outlet pressure-feedback speed c_ref [m/s] (0: off)
    shape: np.ndarray  #: int64 SHAPE_* code
    tangent2: np.ndarray  #: (n_zones, dim) second in-plane axis (zeros in 2D)
    half_a: np.ndarray  #: disk radius / rectangle half-size along tangent [m]
    half_b: np.ndarray  #: rectangle half-size along tangent2 [m]


def pack_zones(zones: list[OpenBoundaryZone], dim: int) -> ZoneArrays:
    """Zone parameters as arrays for the Numba kernels (index = zone number)."""
    nz = len(zones)
    out = ZoneArrays(
        origin=np.zeros((nz, dim)),
        tangent=np.zeros((nz, dim)),
        normal=np.zeros((nz, dim)),
        length=np.zeros(nz),
        width=np.zeros(nz),
        is_inlet=np.zeros(nz, dtype=np.bool_),
        tracer=np.zeros(nz, dtype=np.int16),
        velocity_mode=np.zeros(nz, dtype=np.int64),
        density_mode=np.zeros(nz, dtype=np.int64),
        density_value=np.zeros(nz),
        water_level=np.zeros(nz),
        feedback_speed=np.zeros(nz),
        shape=np.zeros(nz, dtype=np.int64),
        tangent2=np.zeros((nz, dim)),
        half_a=np.zeros(nz),
        half_b=np.zeros(nz),
    )
    for z in zones:
        for field in ZoneArrays._fields:  # each field is the zone attribute of the same name
            value = getattr(z, field)
            if value is not None:
                getattr(out, field)[z.index] = value
    return out
