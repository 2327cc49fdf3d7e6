"""RateEvaluator: binds the resolved constants to the compiled pair loop (variants chosen once)."""

from __future__ import annotations

import numba
import numpy as np

from ..profiling import NULL_TIMER
from .constants import PhysicsConstants
from .eos import update_pressure
from .kernels import kernel_tuple
from .pair_terms import PairConstants
from .rhs import RateOutput, RateState, particle_rates, particle_volumes, time_step_limits
from .rhs_symmetric import particle_rates_symmetric
from .terms import DENSITY_DIFFUSION_MODE
from .viscosity import VISC_ARTIFICIAL, VISC_LAMINAR_SPS, VISCOSITY_MODE, sps_stress

PAIR_LOOPS = ("symmetric", "gather")


def pair_constants(c: PhysicsConstants) -> PairConstants:
    """The constant tuple of the pair loops for the resolved constants ``c``."""
    h, inv_h, _, fac_grad = kernel_tuple(c.dim, c.h)
    diffusion = c.density_diffusion != "none"
    mode = VISCOSITY_MODE[c.viscosity]
    sps = mode == VISC_LAMINAR_SPS
    return PairConstants(
        h=h, inv_h=inv_h, fac_grad=fac_grad, support2=4.0 * h * h,
        alpha=float(c.alpha) if mode == VISC_ARTIFICIAL else 0.0,  # physical viscosity replaces Π_ab
        eta2=c.eta2,
        ddt_mode=DENSITY_DIFFUSION_MODE[c.density_diffusion],
        ddt_coef=c.delta * 2.0 * c.h * c.c0 if diffusion else 0.0,
        rho0=float(c.rho0), hydro_coef=c.rho0 * c.g / c.B, inv_gamma=1.0 / c.gamma,
        wall_visc=float(c.wall_viscosity),
        visc_mode=mode, nu0=float(c.nu) if mode != VISC_ARTIFICIAL else 0.0,
        sps_smag2=(c.sps_smagorinsky * c.dx) ** 2 if sps else 0.0,
        sps_blin=(2.0 / 3.0) * c.sps_blin * c.dx * c.dx if sps else 0.0,
    )


class RateEvaluator:
    """Evaluates dρ/dt and dv/dt for all live particles with one fused pass.

    ``pair_loop``: "symmetric" (default; each pair once, rhs_symmetric.py) or "gather" (each
    particle sums over all its neighbours, rhs.py — the straightforward reference path).
    """

    def __init__(self, constants: PhysicsConstants, pair_loop: str = "symmetric"):
        if pair_loop not in PAIR_LOOPS:
            raise ValueError(f"pair_loop must be one of {PAIR_LOOPS}, got {pair_loop!r}")
        self.pair_loop = pair_loop
        self._partial = np.zeros((0, 0, 0))
        c = constants
        self.constants = c
        self.kern = kernel_tuple(c.dim, c.h)
        self.pair_constants = pair_constants(c)
        self.gravity = tuple(float(g) for g in c.gravity)
        self.timer = NULL_TIMER  #: a floodsph.profiling.PhaseTimer for ``run --profile``

    def work_arrays(self) -> list[np.ndarray]:
        """The particle-sized work arrays this evaluator holds (the symmetric loop's per-thread buffers)."""
        return [self._partial]

    def evaluate(self, pos, vel, rho, particles, cell_list, work) -> None:
        """Fill ``work.acc``, ``work.drho``, ``work.visc_max`` (and EOS arrays) at state (pos, vel, rho)."""
        c = self.constants
        n = particles.n
        timer = self.timer
        with timer.phase("eos"):
            update_pressure(rho, work.press, work.sound, work.prr, n, c.rho0, c.B, c.c0, c.gamma)
            particle_volumes(particles.mass, rho, n, work.vol)
        state = RateState(pos, vel, rho, particles.mass, particles.kind, work.prr, work.sound, work.sps_tau, work.vol)
        out = RateOutput(work.acc, work.drho, work.visc_max)
        cells = cell_list.as_tuple()
        if self.pair_constants.visc_mode == VISC_LAMINAR_SPS:  # the pre-pass: τ/ρ² of every fluid particle
            if work.sps_tau.shape[0] < n:
                raise ValueError("physics.viscosity = 'laminar_sps' needs StepWork(..., sps=True)")
            with timer.phase("sps"):
                work.sps_nu_t_max = sps_stress(state, n, cells, self.pair_constants, c.dim, work.sps_tau)
        with timer.phase("pair_loop"):
            if self.pair_loop == "gather":
                particle_rates(state, n, cells, self.pair_constants, self.gravity, out)
                return
            threads = numba.get_num_threads()
            shape = (threads, particles.capacity, c.dim + 3)
            if self._partial.shape != shape:
                self._partial = np.zeros(shape)
            particle_rates_symmetric(state, n, cell_list.cell_of, cells, self.pair_constants, self.gravity, out,
                                     self._partial)

    def limits(self, work, particles) -> tuple[float, float]:
        """(max |a|, max viscous term) over fluid particles."""
        return time_step_limits(work.acc, work.visc_max, particles.kind, particles.n)
