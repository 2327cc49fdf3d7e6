"""RateEvaluator: binds the resolved constants to the compiled pair loop (variants chosen once)."""

from __future__ import annotations

import numba
import numpy as np

from .constants import PhysicsConstants
from .eos import update_pressure
from .kernels import kernel_tuple
from .rhs import particle_rates, time_step_limits
from .rhs_symmetric import particle_rates_symmetric

PAIR_LOOPS = ("symmetric", "gather")
from .terms import DENSITY_DIFFUSION_MODE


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
        self.ddt_mode = DENSITY_DIFFUSION_MODE[c.density_diffusion]
        self.ddt_coef = c.delta * 2.0 * c.h * c.c0 if c.density_diffusion != "none" else 0.0
        self.psi_params = (c.rho0, c.rho0 * c.g / c.B, 1.0 / c.gamma)
        self.gravity = tuple(float(g) for g in c.gravity)

    def evaluate(self, pos, vel, rho, particles, cell_list, work) -> None:
        """Fill ``work.acc``, ``work.drho``, ``work.visc_max`` (and EOS arrays) at state (pos, vel, rho)."""
        c = self.constants
        n = particles.n
        update_pressure(rho, work.press, work.sound, work.prr, n, c.rho0, c.B, c.c0, c.gamma)
        origin, inv_cell, nx, n1, n2 = cell_list.grid.as_tuple()
        if self.pair_loop == "gather":
            particle_rates(
                pos, vel, rho, particles.mass, particles.kind, work.prr, work.sound, n,
                cell_list.cell_start, origin, inv_cell, nx, n1, n2,
                self.kern, c.alpha, c.eta2, self.ddt_coef, self.ddt_mode, self.psi_params, self.gravity,
                work.acc, work.drho, work.visc_max,
            )
            return
        threads = numba.get_num_threads()
        shape = (threads, particles.capacity, c.dim + 3)
        if self._partial.shape != shape:
            self._partial = np.zeros(shape)
        particle_rates_symmetric(
            pos, vel, rho, particles.mass, particles.kind, work.prr, work.sound, n, cell_list.cell_of,
            cell_list.cell_start, nx, n1, n2,
            self.kern, c.alpha, c.eta2, self.ddt_coef, self.ddt_mode, self.psi_params, self.gravity,
            work.acc, work.drho, work.visc_max, self._partial,
        )

    def limits(self, work, particles) -> tuple[float, float]:
        """(max |a|, max viscous term) over fluid particles."""
        return time_step_limits(work.acc, work.visc_max, particles.kind, particles.n)
