"""Simulation: the time loop composing cell list → integrator → health check → scheduled output."""

from __future__ import annotations

import contextlib
import math
import time as _time
from dataclasses import dataclass, field

import numba
import numpy as np

from .diagnostics import HealthCheck, Instability
from .integrate.symplectic import SymplecticIntegrator
from .nnps.cell_list import CellGrid, CellList
from .output.schedule import OutputSchedule, SampleStreams
from .particles import KIND_BUFFER, KIND_FLUID, KIND_WALL, ParticleSet
from .physics.eos import update_pressure
from .physics.forces import RateEvaluator
from .physics.mdbc import FALLBACKS, SLIP_MODES, MdbcWalls
from .physics.open_bc import OpenBoundaries
from .profiling import NULL_TIMER, PhaseTimer
from .threads import ThreadTuner, check_thread_count

#: cells are this much wider than the support 2h, so the half-step evaluation on the cell list
#: built at step start still finds every pair (a particle moves ≪ 1 % of h per half step).
CELL_MARGIN = 1.02

#: the values of physics.backend
BACKENDS = ("cpu", "cuda")


class SimulationUnstable(RuntimeError):
    """Raised when the health check fails; carries the :class:`Instability` diagnosis."""

    def __init__(self, instability: Instability):
        super().__init__(str(instability))
        self.instability = instability


class SimulationInterrupted(RuntimeError):
    """Raised by :meth:`Simulation.run` after a stop request (Ctrl-C, SIGTERM) was honoured at the
    end of a step; the state at ``time`` [s] was written as a frame, so the run can be resumed."""

    def __init__(self, reason: str, time: float, step: int):
        super().__init__(f"{reason} at t = {time:.6g} s (step {step})")
        self.reason, self.time, self.step = reason, time, step


@dataclass
class RunStats:
    """Counters of a run (wall times in s)."""

    steps: int = 0
    particle_steps: int = 0
    particles_max: int = 0
    loop_time_s: float = 0.0
    output_time_s: float = 0.0
    first_step_s: float = 0.0
    first_step_particles: int = 0
    dt_min_s: float = float("inf")
    dt_max_s: float = 0.0
    t_reached_s: float = 0.0
    frames: int = 0
    status: str = "running"
    message: str = ""
    extra: dict = field(default_factory=dict)


class Simulation:
    """Runs a built :class:`floodsph.case.build.Case` to ``t_end``.

    ``on_frame(index, time, particles)`` callbacks (writers, gauges) fire at every output time,
    including t = 0; ``progress`` is an object with ``update(dt, t, steps)`` and ``close()``.
    ``pair_loop`` selects the RateEvaluator's pair loop ("symmetric" or the "gather" reference).
    ``reuse_neighbours``: the symmetric loop's second evaluation of a step walks the candidates its first
    recorded (physics.rhs_symmetric; the same rates bit for bit); False walks the cells in both.
    ``profile``: time every phase of the step (floodsph.profiling); the summary then has a "profile" entry.
    ``samples`` (:class:`floodsph.output.schedule.SampleStreams`): observers sampled between the frames, each
    on its own interval (gauges at ``time.gauge_interval``, pressure sensors at their rate, wall loads), at
    t = 0 and after the first step at or after each multiple of it; the sampling never shortens a step.
    ``coupler``: an exchange with a sewer network (floodsph.coupling.coupler.SewerCoupler) that the time
    loop steps to exactly and calls at each of its exchange times; a stop request then waits for one.
    ``backend``: "cpu" (default) or "cuda" (the whole step on an NVIDIA GPU, floodsph.cuda; the state comes
    back to ``particles`` for the frames, gauges, coupling and at the end). Without a usable device the run
    goes on on the CPU and says why (``backend_note`` in the summary). ``precision``: the CUDA backend's
    particle arrays, "float64" (default) or "float32".
    ``threads``: None (default) runs on Numba's current thread count; a whole number runs :meth:`run` on
    that many; "auto" lets a :class:`floodsph.threads.ThreadTuner` pick, from time to time, the count
    of the current one or fewer that steps fastest (fewer win beside a competing process; the results
    are the same whatever it picks). The count in force before is restored at the end of :meth:`run`.
    """

    def __init__(self, case, on_frame=(), progress=None, log=None, extrapolator=None, pair_loop: str = "symmetric",
                 profile: bool = False, coupler=None, backend: str = "cpu", precision: str = "float64",
                 reuse_neighbours: bool = True, threads: int | str | None = None):
        self.case = case
        self.log = log or (lambda message: None)
        self.constants = case.constants
        self.particles: ParticleSet = case.particles
        c = self.constants
        self.grid = CellGrid.covering(case.domain_min, case.domain_max, 2.0 * c.h * CELL_MARGIN)
        self.cell_list = CellList(self.grid, self.particles.capacity)
        self.scratch = ParticleSet.empty(self.particles.dim, self.particles.capacity)
        self.rates = RateEvaluator(c, pair_loop=pair_loop, reuse_neighbours=reuse_neighbours)
        self.thread_tuner = None
        self._threads_given = numba.get_num_threads()  # restored at the end of run()
        self._threads_fixed = None
        if threads == "auto":
            if self._threads_given > 1:
                self.thread_tuner = ThreadTuner(self._threads_given, numba.set_num_threads)
                self.rates.chunk_threads = self._threads_given
        elif threads is not None:
            self._threads_fixed = check_thread_count(threads)
        walls = case.config.walls
        self.mdbc = None
        if walls.condition == "mdbc":
            self.mdbc = MdbcWalls(case.wall_ghosts, self.rates.kern, c.rho0, SLIP_MODES[walls.slip],
                                  fallback=FALLBACKS[walls.fallback], b_tait=c.B, gamma=c.gamma, gravity=c.gravity)
        self.integrator = SymplecticIntegrator(c, self.rates, wall_continuity=self.mdbc is None)
        self.timer = PhaseTimer() if profile else NULL_TIMER
        self._profile_t0: float | None = None
        self._profile_s = 0.0
        self.rates.timer = self.integrator.timer = self.timer
        self.health = HealthCheck(case.domain_min, case.domain_max, c.rho0, self.particles.capacity)
        tcfg = case.config.time
        self.schedule = OutputSchedule(tcfg.t_end, tcfg.output_interval, tcfg.output_times)
        self.on_frame = list(on_frame)
        self.samples = SampleStreams()
        self.progress = progress
        self.time = 0.0
        self.stats = RunStats()
        self.stop_reason: str | None = None  #: set by :meth:`request_stop`; honoured after the current step
        self._last_frame_time = -math.inf
        self.mass_initial_kg = self.particles.fluid_mass()
        self.speed_max_ms = 0.0  #: largest fluid speed seen at an output frame [m/s] (the Mach check)
        self.speed_max_time_s = 0.0
        self.remove_leavers = case.config.domain.on_exit == "remove"
        self.mass_removed_kg = 0.0  #: fluid mass removed by domain.on_exit = "remove" [kg/m in 2D]
        self.particles_left_domain = 0  #: of those, outside the box
        self.particles_density_out = 0  #: of those, out of the density bounds (spray)
        self.coupler = coupler
        zones = getattr(case, "zones", [])
        self.open_bc = None
        self._spawn_bound = 0
        if zones:
            if extrapolator is None:
                from .physics.extrapolation import BufferExtrapolator

                extrapolator = BufferExtrapolator(self.rates.kern)
            self.open_bc = OpenBoundaries(zones, c, extrapolator)
            self._spawn_bound = self.open_bc.spawn_bound(self.particles)
        self.backend = "cpu"
        self.backend_note = ""
        self.device = None  #: the floodsph.cuda.stepper.CudaStepper of backend "cuda"
        self._host_stale = False  #: the device holds a newer state than ``particles``
        if backend not in BACKENDS:
            raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
        if backend == "cuda":
            from .cuda.runtime import CudaUnavailable

            try:
                from .cuda.stepper import CudaStepper

                self.device = CudaStepper(self, precision)
                self.backend = "cuda"
                self.backend_note = self.device.device_name
            except CudaUnavailable as exc:
                self.backend_note = f"{exc}; running on the CPU"
                self.log(self.backend_note)

    def ensure_capacity(self, needed: int) -> None:
        """Grow every particle-sized array (outside the hot loop) so ``needed`` particles fit."""
        p = self.particles
        if p.ensure_capacity(needed):
            self.scratch = ParticleSet.empty(p.dim, p.capacity)
            self.cell_list.resize(p.capacity)
            self.log(f"particle capacity grown to {p.capacity} (needed {needed})")

    def resume_at(self, time: float, frame_index: int, mass_initial_kg: float, zone_mass_in, zone_mass_out,
                  mass_removed_kg: float = 0.0) -> None:
        """Continue a run from its frame ``frame_index`` at ``time`` [s], whose state ``case.particles``
        already holds: the clock, the frame numbering, the output times already written, the initial
        fluid mass, the cumulative mass in / out through each open boundary [kg/m in 2D, one
        value per zone; empty without zones] and the mass removed by ``domain.on_exit`` are restored.
        ``run()`` then rewrites that frame (the same state) and goes on from it."""
        self.time = float(time)
        self.stats.frames = int(frame_index)
        self.stats.t_reached_s = self.time
        self.schedule.skip_through(self.time)
        self.samples.restart_at(self.time)
        self.mass_initial_kg = float(mass_initial_kg)
        self.mass_removed_kg = float(mass_removed_kg)
        if self.open_bc is not None:
            self.open_bc.mass_in[:] = zone_mass_in
            self.open_bc.mass_out[:] = zone_mass_out
            self._spawn_bound = self.open_bc.spawn_bound(self.particles)
        self.stats.extra["resumed_from"] = {"frame": int(frame_index), "time_s": self.time}

    def request_stop(self, reason: str = "interrupted") -> None:
        """Ask the run to stop cleanly at the end of the current step (safe from a signal handler)."""
        if self.stop_reason is None:
            self.stop_reason = reason

    def refresh_pressure(self) -> None:
        """Pressure of every live particle from its density (Tait EOS) for output."""
        c = self.constants
        p = self.particles
        sound = np.empty(p.n)
        prr = np.empty(p.n)
        update_pressure(p.rho, p.press, sound, prr, p.n, c.rho0, c.B, c.c0, c.gamma)

    def _sample_due(self) -> bool:
        """Whether a stream of ``samples`` is due at the current time (see the class docstring)."""
        return bool(self.samples) and self.samples.due(self.time)

    @property
    def n_live(self) -> int:
        """Live particles now (on the device with the CUDA backend)."""
        return self.device.dev.n if self.device is not None else self.particles.n

    def prepare(self) -> None:
        """Sort the particles and, with the CUDA backend, put them on the device: what :meth:`run` does
        first, for callers that drive :meth:`step` themselves (the bench)."""
        self.cell_list.sort(self.particles, self.scratch)
        if self.device is not None:
            self.device.upload(self.particles)

    def pull(self) -> None:
        """Bring the device's state into ``particles`` (CUDA backend; nothing to do on the CPU)."""
        if self.device is not None and self._host_stale:
            self.device.download(self.particles)
            self._host_stale = False

    def _sample(self) -> None:
        """Sample the streams of ``samples`` due at the current time."""
        t0 = _time.perf_counter()
        self.pull()
        self.refresh_pressure()
        self.samples.fire(self.time, self.particles)
        self.stats.output_time_s += _time.perf_counter() - t0

    def _emit_frame(self) -> None:
        t0 = _time.perf_counter()
        self.pull()
        self.refresh_pressure()
        p = self.particles
        fluid = p.kind[:p.n] == KIND_FLUID
        if fluid.any():
            v = p.vel[:p.n][fluid]
            speed = float(np.sqrt(np.max(np.einsum("ij,ij->i", v, v))))
            if speed > self.speed_max_ms:
                self.speed_max_ms, self.speed_max_time_s = speed, self.time
        for callback in self.on_frame:
            callback(self.stats.frames, self.time, self.particles)
        self.stats.frames += 1
        self._last_frame_time = self.time
        self.stats.output_time_s += _time.perf_counter() - t0

    @contextlib.contextmanager
    def threads_in_force(self):
        """The run's thread count while the block runs (``threads`` = N: N; "auto": the tuner's, which it
        changes), and the count given before it afterwards."""
        if self._threads_fixed is not None:
            numba.set_num_threads(self._threads_fixed)
        try:
            yield
        finally:
            numba.set_num_threads(self._threads_given)

    def step(self, dt_cap: float) -> float:
        """Advance one step of at most ``dt_cap`` s; returns the step taken.

        cell list (sort) → mDBC wall density/velocity at t → buffer quantities at t (the walls
        lining a buffer take its density, over mDBC's) → symplectic step → open-boundary bookkeeping.
        """
        if self.device is not None:
            self._host_stale = True
            return self.device.step(dt_cap, self.time)
        p = self.particles
        timer = self.timer
        if self.open_bc is not None and p.n + self._spawn_bound > p.capacity:
            self.ensure_capacity(p.n + self._spawn_bound)
        with timer.phase("sort"):
            self.cell_list.sort(p, self.scratch)
        if self.mdbc is not None:
            with timer.phase("mdbc"):
                self.mdbc.apply(p, self.cell_list)
        if self.open_bc is not None:
            with timer.phase("open_boundaries_assign"):
                self.open_bc.assign(p, self.cell_list, self.time)
        dt = self.integrator.step(p, self.cell_list, dt_cap)
        if self.open_bc is not None:
            with timer.phase("open_boundaries_update"):
                grown = self.open_bc.update(p)
            if grown:
                self.ensure_capacity(p.n + self._spawn_bound)
        return dt

    @property
    def mass_in_kg(self) -> float:
        """Fluid mass that entered through open boundaries so far [kg/m in 2D]."""
        return float(self.open_bc.mass_in.sum()) if self.open_bc is not None else 0.0

    @property
    def mass_out_kg(self) -> float:
        """Fluid mass that left through open boundaries so far [kg/m in 2D]."""
        return float(self.open_bc.mass_out.sum()) if self.open_bc is not None else 0.0

    def zone_masses(self) -> list[dict]:
        """Per-zone cumulative mass in/out [kg/m in 2D]."""
        if self.open_bc is None:
            return []
        return [{"name": z.name, "kind": z.kind,
                 "mass_in_kg": float(self.open_bc.mass_in[i]), "mass_out_kg": float(self.open_bc.mass_out[i])}
                for i, z in enumerate(self.open_bc.zones)]

    def run(self) -> RunStats:
        """Step to t_end, writing every scheduled output.

        Raises :class:`SimulationUnstable` when the health check fails and
        :class:`SimulationInterrupted` after a :meth:`request_stop`: the run stops at the end of the
        step in progress and writes the state reached as a frame (unless a frame at that time was just
        written), so ``floodsph resume`` continues it exactly.
        """
        s = self.stats
        self.prepare()
        coupler = self.coupler
        if coupler is not None:
            coupler.begin(self)
        if self._sample_due():
            self._sample()
        self._emit_frame()
        s.output_time_s = 0.0  # count only output written inside the time loop
        loop_start = _time.perf_counter()
        timer = self.timer
        tuner = self.thread_tuner if self.device is None else None
        with self.threads_in_force():
            try:
                while not self.schedule.done:
                    t_next = self.schedule.next_time()
                    if coupler is not None:
                        t_next = min(t_next, coupler.next_time())
                    t_step = _time.perf_counter()
                    n = self.n_live
                    dt = self.step(t_next - self.time)
                    t_new = self.time + dt
                    if t_next - t_new <= self.schedule.tol * max(1.0, t_next):
                        t_new = t_next
                    s.steps += 1
                    if s.steps == 1:
                        s.first_step_s = _time.perf_counter() - t_step
                        s.first_step_particles = n
                    s.particle_steps += n
                    s.particles_max = max(s.particles_max, n)
                    s.dt_min_s = min(s.dt_min_s, dt)
                    s.dt_max_s = max(s.dt_max_s, dt)
                    with timer.phase("health"):
                        problem = self._check_health(t_new, s.steps)
                    if self.remove_leavers:
                        n_out, n_rho, mass = self.health.removed
                        self.particles_left_domain += n_out
                        self.particles_density_out += n_rho
                        self.mass_removed_kg += mass
                    if problem is not None:
                        s.status = "unstable"
                        s.message = str(problem)
                        s.extra["instability"] = {"time_s": problem.time, "step": problem.step,
                                                  "count": problem.count, "problem": problem.problem,
                                                  "examples": problem.examples}
                        raise SimulationUnstable(problem)
                    if tuner is not None:
                        tuner.record(_time.perf_counter() - t_step, n)
                    self.time = t_new
                    s.t_reached_s = t_new
                    if coupler is not None and coupler.reached(t_new):
                        with timer.phase("coupling"):
                            self.pull()
                            coupler.sync(self)
                    if self._sample_due():
                        with timer.phase("output"):
                            self._sample()
                    if self.schedule.reached(t_new):
                        with timer.phase("output"):
                            self._emit_frame()
                    if self.progress is not None:
                        with timer.phase("progress"):
                            self.progress.update(dt, self.time, s.steps)
                    if s.steps == 1:  # the profile leaves out the first step: it carries the JIT compile / cache load
                        self.timer.reset()
                        self._profile_t0 = _time.perf_counter()
                    if (self.stop_reason is not None and not self.schedule.done
                            and (coupler is None or coupler.at_sync(self.time))):
                        self._stop_here()
                s.status = "completed"
            finally:
                self.pull()
                loop_end = _time.perf_counter()
                s.loop_time_s = loop_end - loop_start
                self._profile_s = loop_end - self._profile_t0 if self._profile_t0 is not None else 0.0
                if self.progress is not None:
                    self.progress.close()
        return s

    def _check_health(self, time: float, step: int):
        """The health check after a step (on the device with the CUDA backend, whose failures are then
        diagnosed on the host copy); None if healthy, else the Instability."""
        if self.device is None:
            return self.health.check(self.particles, time, step, remove=self.remove_leavers)
        bad = self.device.check(self.remove_leavers)
        self.health.removed = self.device.removed
        self._host_stale = True  # the check may have removed particles on the device
        if bad == 0:
            return None
        self.pull()
        return self.health.check(self.particles, time, step)

    def _stop_here(self) -> None:
        """Honour a stop request: save the state reached as a frame and raise SimulationInterrupted."""
        s = self.stats
        if self.time > self._last_frame_time:
            self._emit_frame()
        s.status = "interrupted"
        s.message = f"{self.stop_reason} at t = {self.time:.6g} s (step {s.steps})"
        raise SimulationInterrupted(self.stop_reason, self.time, s.steps)

    def summary(self) -> dict:
        """The run summary (``summary.json``); 2D masses are per metre of width."""
        s = self.stats
        p = self.particles
        c = self.constants
        # throughput excludes the first step, which carries the JIT compile / cache load
        compute_s = max(s.loop_time_s - s.first_step_s - s.output_time_s, 1e-12)
        steady_steps = s.particle_steps - s.first_step_particles
        return {
            "case": self.case.config.case.name,
            "status": s.status,
            "message": s.message,
            "t_end_s": self.case.config.time.t_end,
            "t_reached_s": s.t_reached_s,
            "steps": s.steps,
            "frames": s.frames,
            "particles_max": s.particles_max,
            "particles_fluid": p.count(KIND_FLUID),
            "particles_wall": p.count(KIND_WALL),
            "wall_time_s": s.loop_time_s,
            "first_step_s": s.first_step_s,
            "output_time_s": s.output_time_s,
            "particle_steps_per_s": steady_steps / compute_s if s.steps > 1 else 0.0,
            "threads": self._threads_fixed or self._threads_given,
            **({"threads_tuning": self.thread_tuner.report()}
               if self.thread_tuner is not None and self.device is None else {}),
            "backend": self.backend,
            **({"backend_note": self.backend_note} if self.backend_note else {}),
            "dt_min_s": s.dt_min_s if s.steps else 0.0,
            "dt_max_s": s.dt_max_s,
            "dx_m": c.dx,
            "h_m": c.h,
            "c0_ms": c.c0,
            "mass_initial_kg": self.mass_initial_kg,
            "mass_final_kg": p.fluid_mass(),
            "warnings": list(getattr(self.case, "warnings", [])),
            "mass_in_kg": self.mass_in_kg,
            "mass_out_kg": self.mass_out_kg,
            "mass_removed_kg": self.mass_removed_kg,
            "particles_left_domain": self.particles_left_domain,
            "particles_density_out": self.particles_density_out,
            "particles_buffer": p.count(KIND_BUFFER),
            "zones": self.zone_masses(),
            "time_step": {**self.integrator.dt_stats.report(), "speed_max_ms": self.speed_max_ms,
                          "speed_max_time_s": self.speed_max_time_s, "mach_max": self.speed_max_ms / c.c0},
            **({"profile": self.timer.report(self._profile_s, max(s.steps - 1, 0), steady_steps)}
               if self.timer.enabled else {}),
            **({"coupling": self.coupler.summary(s.loop_time_s, s.steps)} if self.coupler is not None else {}),
            **s.extra,
        }
