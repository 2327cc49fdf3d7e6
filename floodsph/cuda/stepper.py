"""CudaStepper: the particle state on the device and the whole time step there (sort → mDBC → open
boundaries → symplectic step with two rate evaluations → bookkeeping → health check).

The state comes back to the host only when the simulation asks for it (:meth:`CudaStepper.download`:
output frames, gauges, the sewer coupling, a stop, the end of the run). Per step, two small copies
cross the bus: the time-step limits (two floats) and the health counts.
"""

from __future__ import annotations

import numpy as np

from ..integrate.symplectic import viscous_nu_max
from ..integrate.timestep import time_step_limits
from ..particles import KIND_DEAD, PARTICLE_FIELDS
from ..physics.viscosity import VISC_LAMINAR_SPS, sps_width
from . import kernels as K
from .runtime import blocks, cuda_module, require_device
from .scan import MAX_CHUNKS, inclusive_scan

cuda = cuda_module()

#: the float fields of the particle table and of the step's work arrays follow physics.precision
PRECISIONS = {"float64": np.float64, "float32": np.float32}


class DeviceParticles:
    """Device twins of the particle field table (floodsph.particles.PARTICLE_FIELDS), with the live
    count ``n`` and the next free id ``next_id`` kept on the host."""

    def __init__(self, particles, float_dtype=np.float64, capacity: int | None = None):
        self.dim = particles.dim
        self.n = int(particles.n)
        self.next_id = int(particles.next_id)
        self.float_dtype = float_dtype
        cap = max(int(capacity or particles.capacity), 1)
        for f in PARTICLE_FIELDS:
            host = getattr(particles, f.name)
            dtype = float_dtype if f.dtype == np.float64 else f.dtype
            full = np.full((cap,) + host.shape[1:], f.fill, dtype=dtype)
            full[:self.n] = host[:self.n]
            setattr(self, f.name, cuda.to_device(full))

    @property
    def capacity(self) -> int:
        return self.rho.shape[0]

    def download(self, particles) -> None:
        """Copy the live state into the host ParticleSet ``particles`` (grown if needed)."""
        particles.ensure_capacity(self.n)
        for f in PARTICLE_FIELDS:
            host = getattr(particles, f.name)
            host[:self.n] = getattr(self, f.name)[:self.n].copy_to_host().astype(f.dtype, copy=False)
            host[self.n:particles.n] = f.fill
        particles.n = self.n
        particles.next_id = self.next_id

    def grow(self, needed: int) -> None:
        """Reallocate every field for at least ``needed`` particles, keeping the live rows (as
        ParticleSet.ensure_capacity: 1.5× and 16 more)."""
        if needed <= self.capacity:
            return
        cap = max(needed, int(self.capacity * 1.5) + 16)
        for f in PARTICLE_FIELDS:
            old = getattr(self, f.name)
            host = np.full((cap,) + old.shape[1:], f.fill, dtype=old.dtype)
            host[:self.n] = old[:self.n].copy_to_host()
            setattr(self, f.name, cuda.to_device(host))

    def swap(self, other: "DeviceParticles") -> None:
        """Exchange the field arrays with ``other`` (the sort's scratch twin)."""
        for f in PARTICLE_FIELDS:
            a, b = getattr(self, f.name), getattr(other, f.name)
            setattr(self, f.name, b)
            setattr(other, f.name, a)


class CudaStepper:
    """Runs the steps of a :class:`floodsph.simulation.Simulation` on the device.

    It takes from the simulation its constants, cell grid, pair constants (``sim.rates``), mDBC walls,
    open boundaries, health bounds and time-step statistics, so both backends share one configuration.
    ``precision``: "float64" (default) or "float32" for the particle arrays and the step's work arrays
    (sums are accumulated in float64 either way).
    """

    def __init__(self, sim, precision: str = "float64"):
        self.device_name = require_device()
        if precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {tuple(PRECISIONS)}, got {precision!r}")
        self.precision = precision
        self.sim = sim
        self.constants = sim.constants
        self.pair_constants = sim.rates.pair_constants
        self.gravity = sim.rates.gravity
        self.float_dtype = PRECISIONS[precision]
        grid = sim.grid
        self.grid_tuple = grid.as_tuple()
        self.n_cells = grid.n_cells
        self.origin = cuda.to_device(np.asarray(grid.origin, dtype=np.float64))
        self.cell_start = cuda.device_array(self.n_cells + 2, dtype=np.int64)
        self.scan_partial = cuda.device_array(MAX_CHUNKS + 1, dtype=np.int64)
        self.sps = self.pair_constants.visc_mode == VISC_LAMINAR_SPS
        self.mdbc = None
        self.open_bc = None
        if sim.mdbc is not None:
            from .boundaries import DeviceMdbc

            self.mdbc = DeviceMdbc(sim.mdbc)
        if sim.open_bc is not None:
            from .boundaries import DeviceOpenBoundaries

            self.open_bc = DeviceOpenBoundaries(sim.open_bc)
        h = sim.health
        self.health_lo = cuda.to_device(np.asarray(h.lo, dtype=np.float64))
        self.health_hi = cuda.to_device(np.asarray(h.hi, dtype=np.float64))
        self.rho_lo, self.rho_hi = float(h.rho_lo), float(h.rho_hi)
        self.limits_out = cuda.device_array(2, dtype=np.float64)
        self.nu_t_out = cuda.device_array(1, dtype=np.float64)
        self.health_counts = cuda.device_array(3, dtype=np.int64)
        self.removed_mass = cuda.device_array(1, dtype=np.float64)
        self.removed = (0, 0, 0.0)
        self.sps_nu_t_max = 0.0  #: max ν_t [m²/s] of the last rate evaluation (0 without SPS)
        self.dev: DeviceParticles | None = None
        self.scratch: DeviceParticles | None = None
        self._work_capacity = -1

    # --- state ----------------------------------------------------------------------------------

    def upload(self, particles) -> None:
        """Put the host state (sorted or not) on the device, with its work arrays."""
        self.dev = DeviceParticles(particles, self.float_dtype)
        self.scratch = DeviceParticles(particles, self.float_dtype, capacity=self.dev.capacity)
        self.scratch.n = 0
        self._ensure_work()
        if self.open_bc is not None:
            self.open_bc.upload_masses()

    def download(self, particles) -> None:
        """The device state into the host ParticleSet (and the open boundaries' mass books)."""
        self.dev.download(particles)
        if self.open_bc is not None:
            self.open_bc.download_masses()

    def _ensure_work(self) -> None:
        cap = self.dev.capacity
        if cap == self._work_capacity:
            return
        dim, fd = self.dev.dim, self.float_dtype
        da = cuda.device_array
        self.pos_h, self.vel_h = da((cap, dim), fd), da((cap, dim), fd)
        self.rho_h, self.acc, self.drho = da(cap, fd), da((cap, dim), fd), da(cap, fd)
        self.visc_max, self.press, self.sound, self.prr, self.vol = (da(cap, fd) for _ in range(5))
        self.tau = da((cap if self.sps else 1, sps_width(dim)), fd)
        self.cell, self.rank, self.order, self.cell_of = (da(cap, np.int64) for _ in range(4))
        self.problem = da(cap, np.int8)
        if self.scratch.capacity < cap:
            self.scratch.grow(cap)
        self._work_capacity = cap

    def ensure_capacity(self, needed: int) -> None:
        """Grow the device arrays so ``needed`` particles fit."""
        if needed > self.dev.capacity:
            self.dev.grow(needed)
            self.scratch.grow(self.dev.capacity)
            self._ensure_work()
            self.sim.log(f"device particle capacity grown to {self.dev.capacity} (needed {needed})")

    # --- the phases -----------------------------------------------------------------------------

    def cells(self) -> tuple:
        """The sorted cell list as the kernels take it: (cell_start, origin, inv_cell, nx, n1, n2)."""
        _, inv_cell, nx, n1, n2 = self.grid_tuple
        return self.cell_start, self.origin, inv_cell, nx, n1, n2

    def sort(self) -> None:
        """Counting sort by cell on the device (dead slots dropped), in the CPU sort's stable order."""
        d, s = self.dev, self.scratch
        n = d.n
        _, inv_cell, nx, n1, n2 = self.grid_tuple
        m = self.n_cells + 2
        K.fill[blocks(m), K.THREADS](self.cell_start, m, 0)
        if n:
            K.bin_particles[blocks(n), K.THREADS](d.pos, d.kind, n, self.origin, inv_cell, nx, n1, n2, self.cell,
                                                  self.rank, self.cell_start)
        inclusive_scan(self.cell_start, m, self.scan_partial)
        if n:
            K.scatter_order[blocks(n), K.THREADS](self.cell, self.rank, n, self.cell_start, self.order)
            K.stable_cells[blocks(self.n_cells + 1), K.THREADS](self.cell_start, self.n_cells + 1, self.order)
        n_live = int(self.cell_start[self.n_cells:self.n_cells + 1].copy_to_host()[0])
        if n_live:
            K.gather_sorted[blocks(n_live), K.THREADS](
                self.order, n_live, self.cell, self.cell_of, d.pos, d.vel, d.rho, d.press, d.mass, d.kind, d.ident,
                d.zone, d.tracer, s.pos, s.vel, s.rho, s.press, s.mass, s.kind, s.ident, s.zone, s.tracer)
        d.swap(s)
        if n > n_live:
            K.mark_dead_tail[blocks(n - n_live), K.THREADS](d.kind, n_live, n, KIND_DEAD)
        d.n = n_live

    def rates(self, pos, vel, rho) -> None:
        """EOS state, then (with SPS) the stress pre-pass, then the pair loop at the state (pos, vel, rho)."""
        c = self.constants
        d = self.dev
        n = d.n
        if n == 0:
            return
        with self.sim.timer.phase("eos"):
            K.particle_state[blocks(n), K.THREADS](rho, d.mass, n, c.rho0, c.B, c.c0, c.gamma, self.press,
                                                   self.sound, self.prr, self.vol)
            self._sync()
        cell_start, origin, inv_cell, nx, n1, n2 = self.cells()
        pc = self.pair_constants
        if self.sps:
            with self.sim.timer.phase("sps"):
                self.nu_t_out.copy_to_device(np.zeros(1))
                K.sps_stress[blocks(n), K.THREADS](pos, vel, rho, d.mass, d.kind, n, cell_start, origin, inv_cell,
                                                   nx, n1, n2, pc.inv_h, pc.fac_grad, pc.support2, pc.wall_visc,
                                                   pc.sps_smag2, pc.sps_blin, d.dim, self.tau, self.nu_t_out)
                self.sps_nu_t_max = float(self.nu_t_out.copy_to_host()[0])
        with self.sim.timer.phase("pair_loop"):
            K.particle_rates[blocks(n), K.THREADS](pos, vel, rho, d.mass, d.kind, self.prr, self.sound, self.tau,
                                                   self.vol, n, cell_start, origin, inv_cell, nx, n1, n2, pc,
                                                   self.gravity, self.acc, self.drho, self.visc_max)
            self._sync()

    def _sync(self) -> None:
        """Wait for the device when phases are timed (kernels are asynchronous)."""
        if self.sim.timer.enabled:
            cuda.synchronize()

    def step(self, dt_cap: float, time: float) -> float:
        """One step of at most ``dt_cap`` s from time ``time`` [s]; returns the step taken."""
        sim = self.sim
        timer = sim.timer
        c = self.constants
        d = self.dev
        if self.open_bc is not None and d.n + sim._spawn_bound > d.capacity:
            self.ensure_capacity(d.n + sim._spawn_bound)
        with timer.phase("sort"):
            self.sort()
        if self.mdbc is not None:
            with timer.phase("mdbc"):
                self.mdbc.apply(d, self.cells())
                self._sync()
        if self.open_bc is not None:
            with timer.phase("open_boundaries_assign"):
                self.open_bc.assign(d, self.cells(), sim.open_bc.zone_velocities(time))
                self._sync()
        n = d.n
        wall_continuity = sim.integrator.wall_continuity
        self.sps_nu_t_max = 0.0
        self.rates(d.pos, d.vel, d.rho)
        with timer.phase("time_step"):
            self.limits_out.copy_to_device(np.zeros(2))
            if n:
                K.step_limits[blocks(n), K.THREADS](self.acc, self.visc_max, d.kind, n, self.limits_out)
            acc2_max, visc_max = (float(v) for v in self.limits_out.copy_to_host())
            limits = time_step_limits(c.h, c.c0, float(np.sqrt(acc2_max)), visc_max, c.cfl, viscous_nu_max(c, self))
            dt = sim.integrator.dt_stats.record(limits, dt_cap)
        with timer.phase("update"):
            if n:
                K.predictor[blocks(n), K.THREADS](d.pos, d.vel, d.rho, self.acc, self.drho, d.kind, n, dt, c.rho0,
                                                  self.pos_h, self.vel_h, self.rho_h, wall_continuity)
            self._sync()
        self.rates(self.pos_h, self.vel_h, self.rho_h)
        with timer.phase("update"):
            if n:
                K.corrector[blocks(n), K.THREADS](d.pos, d.vel, d.rho, self.acc, self.drho, self.rho_h, d.kind, n, dt,
                                                  c.rho0, wall_continuity)
            self._sync()
        if self.open_bc is not None:
            with timer.phase("open_boundaries_update"):
                while self.open_bc.update(d):  # no room for the new buffer particles: grow, then book them
                    self.ensure_capacity(d.n + sim._spawn_bound)
                self._ensure_work()
        return dt

    def check(self, remove: bool) -> int:
        """The health check on the device: the count of failing particles (0: healthy); with ``remove``,
        fluid out of the box or the density bounds is marked dead and :attr:`removed` says how much
        (count outside, count out of the density bounds, mass [kg/m in 2D])."""
        d = self.dev
        self.health_counts.copy_to_device(np.zeros(3, dtype=np.int64))
        self.removed_mass.copy_to_device(np.zeros(1))
        if d.n:
            K.classify[blocks(d.n), K.THREADS](d.pos, d.vel, d.rho, d.kind, d.mass, d.n, self.health_lo,
                                               self.health_hi, self.rho_lo, self.rho_hi, bool(remove), self.problem,
                                               self.health_counts, self.removed_mass)
        bad, n_out, n_rho = (int(v) for v in self.health_counts.copy_to_host())
        self.removed = (n_out, n_rho, float(self.removed_mass.copy_to_host()[0]))
        return bad
