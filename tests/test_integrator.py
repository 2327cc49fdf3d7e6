"""Symplectic predictor–corrector: second-order convergence on problems with known solutions."""

import math

import numpy as np
import pytest

from floodsph.integrate.symplectic import SymplecticIntegrator
from floodsph.integrate.timestep import variable_time_step
from floodsph.particles import KIND_FLUID, ParticleSet
from floodsph.physics.constants import PhysicsConstants


class OscillatorRates:
    """dv/dt = −ω² x (harmonic oscillator), dρ/dt = −k ρ (exponential decay): exact solutions known."""

    omega = 2.0
    decay = 0.7

    def evaluate(self, pos, vel, rho, particles, cell_list, work, neighbours="walk"):
        n = particles.n
        work.acc[:n] = -self.omega**2 * pos[:n]
        work.drho[:n] = -self.decay * rho[:n]

    def limits(self, work, particles):
        return 0.0, 0.0

    def can_reuse(self, cell_list, n, max_displacement):
        return False  # no neighbours to reuse: each evaluation is exact


def _run(n_steps, t_end=2.0):
    ps = ParticleSet.from_arrays(np.array([[1.0, 0.5]]), np.array([KIND_FLUID]), np.ones(1), np.array([1000.0]))
    c = PhysicsConstants(dim=2, dx=1.0, h=1e6, rho0=1.0, gamma=7.0, c0=1.0, alpha=0.0, gravity=(0.0, 0.0))
    integ = SymplecticIntegrator(c, OscillatorRates())
    dt = t_end / n_steps
    for _ in range(n_steps):
        taken = integ.step(ps, None, dt)
        assert taken == dt
    w, k = OscillatorRates.omega, OscillatorRates.decay
    x_exact = np.array([1.0, 0.5]) * math.cos(w * t_end)
    rho_exact = 1000.0 * math.exp(-k * t_end)
    return np.abs(ps.pos[0] - x_exact).max(), abs(ps.rho[0] - rho_exact)


def test_symplectic_scheme_is_second_order():
    errs = [_run(n) for n in (50, 100, 200, 400)]
    pos_err = np.array([e[0] for e in errs])
    rho_err = np.array([e[1] for e in errs])
    pos_order = np.log2(pos_err[:-1] / pos_err[1:])
    rho_order = np.log2(rho_err[:-1] / rho_err[1:])
    assert np.all(pos_order > 1.9) and np.all(pos_order < 2.1), pos_order
    assert np.all(rho_order > 1.9) and np.all(rho_order < 2.1), rho_order


def test_variable_time_step_takes_the_stricter_criterion():
    h, c0 = 0.01, 20.0
    # viscous/CFL limit: h/(c0 + visc)
    assert variable_time_step(h, c0, 0.0, 0.0, 0.2) == 0.2 * h / c0
    # a huge acceleration makes the force criterion √(h/|a|) govern
    assert variable_time_step(h, c0, 1e6, 0.0, 0.2) == 0.2 * math.sqrt(h / 1e6)
    assert variable_time_step(h, c0, 0.0, 5.0, 0.2) == 0.2 * h / 25.0


def test_time_step_stats_count_the_limit_that_set_each_step():
    import math

    from floodsph.integrate.timestep import TimeStepStats, time_step_limits

    stats = TimeStepStats()
    assert stats.record((1e-4, 2e-4, math.inf), 1.0) == 1e-4
    assert stats.record((3e-4, 2e-4, math.inf), 1.0) == 2e-4
    assert stats.record((3e-4, 2e-4, 1e-5), 1.0) == 1e-5
    assert stats.record((3e-4, 2e-4, 1e-5), 1e-6) == 1e-6
    report = stats.report()
    assert report["steps_set_by"] == {"force": 1, "acoustic": 1, "viscous": 1, "cap": 1}
    assert report["dt_mean_s"] == pytest.approx((1e-4 + 2e-4 + 1e-5 + 1e-6) / 4)
    # the capped step (landing on an output time) is no collapse of the step: the diagnosis sees 1e-5 s
    assert report["dt_min_limit_s"] == 1e-5 and report["dt_max_limit_s"] == 2e-4
    h, c0 = 0.01, 20.0
    assert min(time_step_limits(h, c0, 5.0, 0.3, 0.2)) == variable_time_step(h, c0, 5.0, 0.3, 0.2)
    assert time_step_limits(h, c0, 0.0, 0.0, 0.2) == (math.inf, 0.2 * h / c0, math.inf)


def test_a_run_reports_which_limit_set_its_steps_and_its_mach_number(tmp_path):
    from floodsph.runner import run_case

    summary, _ = run_case("dambreak-dry", out=tmp_path / "r", dx=0.02, t_end=0.1, progress=False, log=lambda m: None)
    ts = summary["time_step"]
    assert sum(ts["steps_set_by"].values()) == summary["steps"]
    assert ts["steps_set_by"]["cap"] >= 1 and ts["steps_set_by"]["acoustic"] > 0.9 * summary["steps"]
    assert summary["dt_min_s"] <= ts["dt_mean_s"] <= summary["dt_max_s"]
    assert ts["dt_mean_s"] * summary["steps"] == pytest.approx(0.1, rel=1e-9)
    assert 0.0 < ts["mach_max"] == pytest.approx(ts["speed_max_ms"] / summary["c0_ms"])
