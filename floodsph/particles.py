"""ParticleSet: the structure-of-arrays particle state with a fixed capacity and an active count."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# Particle kind codes (int8). Kept as plain module constants so Numba kernels can use them.
KIND_FLUID = 0  #: integrated by continuity and momentum
KIND_WALL = 1  #: fixed boundary particle (dynamic boundary condition)
KIND_BUFFER = 2  #: open-boundary buffer particle (imposed/extrapolated quantities)
KIND_DEAD = 3  #: slot marked for removal; compacted away at the next sort

KIND_NAMES = {KIND_FLUID: "fluid", KIND_WALL: "wall", KIND_BUFFER: "buffer", KIND_DEAD: "dead"}


@dataclass
class ParticleSet:
    """Particle arrays of length ``capacity``; only the first ``n`` entries are live.

    Fields (SI units): ``pos`` [m] and ``vel`` [m/s] of shape (capacity, dim), ``rho`` density
    [kg/m^3], ``press`` pressure [Pa], ``mass`` [kg per metre of width in 2D], ``kind`` (int8 kind
    code), ``ident`` unique int64 id, ``zone`` open-boundary zone index (-1: none), ``tracer``
    int16 tag (0: none; inlets tag the particles they create).
    """

    dim: int
    n: int
    pos: np.ndarray
    vel: np.ndarray
    rho: np.ndarray
    press: np.ndarray
    mass: np.ndarray
    kind: np.ndarray
    ident: np.ndarray
    zone: np.ndarray
    tracer: np.ndarray
    next_id: int

    @property
    def capacity(self) -> int:
        return self.rho.shape[0]

    @classmethod
    def empty(cls, dim: int, capacity: int) -> "ParticleSet":
        """Allocate a set with room for ``capacity`` particles and none active."""
        if dim not in (2, 3):
            raise ValueError(f"dim must be 2 or 3, got {dim}")
        return cls(
            dim=dim,
            n=0,
            pos=np.zeros((capacity, dim)),
            vel=np.zeros((capacity, dim)),
            rho=np.zeros(capacity),
            press=np.zeros(capacity),
            mass=np.zeros(capacity),
            kind=np.full(capacity, KIND_DEAD, dtype=np.int8),
            ident=np.full(capacity, -1, dtype=np.int64),
            zone=np.full(capacity, -1, dtype=np.int16),
            tracer=np.zeros(capacity, dtype=np.int16),
            next_id=0,
        )

    @classmethod
    def from_arrays(
        cls,
        pos: np.ndarray,
        kind: np.ndarray,
        mass: np.ndarray,
        rho: np.ndarray,
        vel: np.ndarray | None = None,
        capacity: int | None = None,
        tracer: np.ndarray | None = None,
        zone: np.ndarray | None = None,
    ) -> "ParticleSet":
        """Build a set from per-particle arrays; ids are 0..n-1, pressure is left at 0."""
        pos = np.asarray(pos, dtype=np.float64)
        n, dim = pos.shape
        cap = n if capacity is None else int(capacity)
        if cap < n:
            raise ValueError(f"capacity {cap} is smaller than the {n} particles given")
        ps = cls.empty(dim, cap)
        ps.n = n
        ps.pos[:n] = pos
        if vel is not None:
            ps.vel[:n] = vel
        ps.kind[:n] = kind
        ps.mass[:n] = mass
        ps.rho[:n] = rho
        if tracer is not None:
            ps.tracer[:n] = tracer
        if zone is not None:
            ps.zone[:n] = zone
        ps.ident[:n] = np.arange(n)
        ps.next_id = n
        return ps

    def count(self, kind: int) -> int:
        """Number of live particles of a kind."""
        return int(np.count_nonzero(self.kind[: self.n] == kind))

    def fluid_mass(self) -> float:
        """Total mass of live fluid particles [kg per metre in 2D]."""
        live = self.kind[: self.n] == KIND_FLUID
        return float(self.mass[: self.n][live].sum())

    def ensure_capacity(self, needed: int) -> bool:
        """Grow the arrays (outside the hot loop) so that ``needed`` particles fit; True if grown."""
        if needed <= self.capacity:
            return False
        new_cap = max(needed, int(self.capacity * 1.5) + 16)
        for name in ("pos", "vel", "rho", "press", "mass", "kind", "ident", "zone", "tracer"):
            old = getattr(self, name)
            fill = {"kind": KIND_DEAD, "ident": -1, "zone": -1}.get(name, 0)
            new = np.full((new_cap,) + old.shape[1:], fill, dtype=old.dtype)
            new[: self.n] = old[: self.n]
            setattr(self, name, new)
        return True

    def copy(self) -> "ParticleSet":
        """Deep copy (used to keep the last good state)."""
        return ParticleSet(
            dim=self.dim,
            n=self.n,
            pos=self.pos.copy(),
            vel=self.vel.copy(),
            rho=self.rho.copy(),
            press=self.press.copy(),
            mass=self.mass.copy(),
            kind=self.kind.copy(),
            ident=self.ident.copy(),
            zone=self.zone.copy(),
            tracer=self.tracer.copy(),
            next_id=self.next_id,
        )
