"""Each pair term of physics/pair_terms.py against a direct NumPy evaluation of its METHOD.md formula
on random pairs (brute force, independent of ``wendland_f``), and the dynamic-boundary rules."""

import numpy as np
import pytest

from floodsph.particles import KIND_BUFFER, KIND_DEAD, KIND_FLUID, KIND_WALL
from floodsph.physics.pair_terms import (
    artificial_viscosity,
    continuity_term,
    density_diffusion_psi,
    density_diffusion_psi_pair,
    density_diffusion_term,
    gets_acceleration,
    gets_density_rate,
    in_support,
    momentum_coefficient,
    pair_diffuses,
    pair_interacts,
    viscous_dt_term,
    viscous_mu,
)
from floodsph.physics.terms import DDT_FOURTAKAS, DDT_MOLTENI

from kernel_reference import grad_w, gradient_factor

H = 0.014
RHO0 = 1000.0
GAMMA = 7.0
C0 = 40.0
G = 9.81
B = C0 * C0 * RHO0 / GAMMA
ALPHA = 0.1
ETA2 = 0.01 * H * H


def _pairs(n=300, seed=0):
    """Random pairs inside the support: r_ab, v_ab, and per-particle ρ, m, c, P."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.02, 1.99, n) * H
    angle = rng.uniform(0, 2 * np.pi, n)
    rab = np.c_[r * np.cos(angle), r * np.sin(angle)]
    vab = rng.normal(0, 0.5, (n, 2))
    rho = RHO0 + rng.uniform(-10, 10, (n, 2))
    m = RHO0 * (H / np.sqrt(2)) ** 2 * rng.uniform(0.9, 1.1, (n, 2))
    c = C0 * rng.uniform(0.95, 1.05, (n, 2))
    p = B * ((rho / RHO0) ** GAMMA - 1.0)
    return rab, vab, rho, m, c, p


def _mu(rab, vab):
    return H * (vab * rab).sum(1) / ((rab * rab).sum(1) + ETA2)


def _pi_monaghan(rab, vab, rho, c):
    """Π_ab = −α c̄ μ/ρ̄ for v_ab·r_ab < 0, else 0; c̄, ρ̄ the pair means (eq. 8)."""
    pi = -ALPHA * 0.5 * (c[:, 0] + c[:, 1]) * _mu(rab, vab) / (0.5 * (rho[:, 0] + rho[:, 1]))
    return np.where((vab * rab).sum(1) < 0, pi, 0.0)


def test_continuity_term_is_mass_times_velocity_dot_kernel_gradient():
    rab, vab, rho, m, c, p = _pairs()
    ref = m[:, 1] * (vab * grad_w(rab, H)).sum(1)
    fab = gradient_factor(rab, H)
    vr = (vab * rab).sum(1)
    got = np.array([continuity_term(m[i, 1], vr[i], fab[i]) for i in range(len(vr))])
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.abs(ref).max())
    # particle b: m_a v_ba·∇_b W_ba (both signs flip)
    ref_b = m[:, 0] * ((-vab) * grad_w(-rab, H)).sum(1)
    got_b = np.array([continuity_term(m[i, 0], vr[i], fab[i]) for i in range(len(vr))])
    np.testing.assert_allclose(got_b, ref_b, rtol=1e-12, atol=1e-12 * np.abs(ref_b).max())


def test_viscous_mu_and_time_step_term_are_h_v_dot_r_over_r2_plus_eta2():
    rab, vab, *_ = _pairs(seed=1)
    vr = (vab * rab).sum(1)
    r2 = (rab * rab).sum(1)
    mu = np.array([viscous_mu(H, vr[i], 1.0 / (r2[i] + ETA2)) for i in range(len(vr))])
    np.testing.assert_allclose(mu, _mu(rab, vab), rtol=1e-12)
    np.testing.assert_allclose([viscous_dt_term(x) for x in mu], np.abs(_mu(rab, vab)), rtol=1e-12)


def test_artificial_viscosity_is_monaghan_pi_for_approaching_pairs_only():
    rab, vab, rho, m, c, p = _pairs(seed=2)
    ref = _pi_monaghan(rab, vab, rho, c)
    mu = _mu(rab, vab)
    got = np.array([artificial_viscosity(mu[i], c[i, 0], c[i, 1], rho[i, 0], rho[i, 1], ALPHA) for i in range(len(mu))])
    assert np.count_nonzero(ref) > 50 and np.count_nonzero(ref == 0) > 50  # both branches exercised
    np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-15)


def test_momentum_coefficient_gives_the_symmetric_pressure_and_viscosity_force():
    rab, vab, rho, m, c, p = _pairs(seed=3)
    pi = _pi_monaghan(rab, vab, rho, c)
    coef = p[:, 0] / rho[:, 0] ** 2 + p[:, 1] / rho[:, 1] ** 2 + pi
    ref_a = -m[:, 1, None] * coef[:, None] * grad_w(rab, H)  # dv_a/dt (eq. 7)
    ref_b = -m[:, 0, None] * coef[:, None] * grad_w(-rab, H)  # dv_b/dt
    fab = gradient_factor(rab, H)
    prr = p / rho**2
    cab = np.array([momentum_coefficient(prr[i, 0], prr[i, 1], pi[i], fab[i]) for i in range(len(fab))])
    got_a = -m[:, 1, None] * cab[:, None] * rab
    got_b = m[:, 0, None] * cab[:, None] * rab  # what the symmetric loop gives b
    scale = np.abs(ref_a).max()
    np.testing.assert_allclose(got_a, ref_a, rtol=1e-11, atol=1e-12 * scale)
    np.testing.assert_allclose(got_b, ref_b, rtol=1e-11, atol=1e-12 * scale)


@pytest.mark.parametrize("mode", [DDT_MOLTENI, DDT_FOURTAKAS])
def test_density_diffusion_term_matches_the_delta_sph_sum_for_both_members(mode):
    rab, vab, rho, m, c, p = _pairs(seed=4)
    dz = rab[:, 1]  # z_a − z_b
    r2 = (rab * rab).sum(1)

    def psi_ref(rho_a, rho_b, dz_ab):
        psi = rho_b - rho_a
        if mode == DDT_FOURTAKAS:  # exact power, not the series
            psi = psi - RHO0 * ((1.0 + RHO0 * G * dz_ab / B) ** (1.0 / GAMMA) - 1.0)
        return psi

    gw = grad_w(rab, H)
    ref_a = psi_ref(rho[:, 0], rho[:, 1], dz) * ((-rab) * gw).sum(1) / (r2 + ETA2) * m[:, 1] / rho[:, 1]
    ref_b = psi_ref(rho[:, 1], rho[:, 0], -dz) * (rab * grad_w(-rab, H)).sum(1) / (r2 + ETA2) * m[:, 0] / rho[:, 0]
    fab = gradient_factor(rab, H)
    hydro = RHO0 * G / B
    got_a, got_b = [], []
    for i in range(len(fab)):
        inv_r2e = 1.0 / (r2[i] + ETA2)
        psi_ab = density_diffusion_psi(mode, rho[i, 0], rho[i, 1], dz[i], RHO0, hydro, 1.0 / GAMMA)
        psi_ba = density_diffusion_psi(mode, rho[i, 1], rho[i, 0], -dz[i], RHO0, hydro, 1.0 / GAMMA)
        got_a.append(density_diffusion_term(psi_ab, fab[i], r2[i], inv_r2e, m[i, 1] / rho[i, 1]))
        got_b.append(density_diffusion_term(psi_ba, fab[i], r2[i], inv_r2e, m[i, 0] / rho[i, 0]))
    scale = np.abs(ref_a).max()
    np.testing.assert_allclose(got_a, ref_a, rtol=1e-8, atol=1e-9 * scale)
    np.testing.assert_allclose(got_b, ref_b, rtol=1e-8, atol=1e-9 * scale)


@pytest.mark.parametrize("mode", [DDT_MOLTENI, DDT_FOURTAKAS])
def test_psi_of_both_pair_members_at_once_equals_two_separate_evaluations(mode):
    """The symmetric loop's (ψ_ab, ψ_ba) from one series equals ψ(ρ_a, ρ_b, dz) and ψ(ρ_b, ρ_a, −dz) to round-off."""
    rab, _, rho, _, _, _ = _pairs(seed=5)
    hydro = RHO0 * G / B
    for i in range(len(rab)):
        dz = rab[i, 1] * 50.0  # also far beyond a support, where the series' even part is large
        ab, ba = density_diffusion_psi_pair(mode, rho[i, 0], rho[i, 1], dz, RHO0, hydro, 1.0 / GAMMA)
        assert ab == pytest.approx(density_diffusion_psi(mode, rho[i, 0], rho[i, 1], dz, RHO0, hydro, 1.0 / GAMMA),
                                   rel=1e-12, abs=1e-12 * RHO0)
        assert ba == pytest.approx(density_diffusion_psi(mode, rho[i, 1], rho[i, 0], -dz, RHO0, hydro, 1.0 / GAMMA),
                                   rel=1e-12, abs=1e-12 * RHO0)


def test_support_excludes_coincident_and_distant_pairs():
    s2 = 4.0 * H * H
    assert in_support(0.5 * s2, s2) and in_support(1e-18, s2)
    assert not in_support(s2, s2) and not in_support(2 * s2, s2) and not in_support(0.0, s2)


def test_walls_get_only_density_rates_from_non_walls_and_buffers_get_nothing():
    kinds = (KIND_FLUID, KIND_WALL, KIND_BUFFER, KIND_DEAD)
    assert [gets_density_rate(k) for k in kinds] == [True, True, False, False]
    assert [gets_acceleration(k) for k in kinds] == [True, False, False, False]
    for ka in kinds:
        for kb in kinds:
            assert pair_interacts(ka, kb) == (not (ka == KIND_WALL and kb == KIND_WALL))
            assert pair_diffuses(ka, kb) == (ka == KIND_FLUID and kb == KIND_FLUID)


def test_wall_viscosity_factor_scales_only_pairs_with_a_wall():
    from floodsph.particles import KIND_BUFFER, KIND_FLUID, KIND_WALL
    from floodsph.physics.pair_terms import viscosity_factor

    for f in (0.0, 0.3, 1.0):
        assert viscosity_factor(KIND_FLUID, KIND_FLUID, f) == 1.0
        assert viscosity_factor(KIND_FLUID, KIND_BUFFER, f) == 1.0
        assert viscosity_factor(KIND_FLUID, KIND_WALL, f) == f == viscosity_factor(KIND_WALL, KIND_FLUID, f)


def test_wall_viscosity_reaches_the_pair_loops_from_the_case_file():
    from floodsph.case.build import build_case
    from floodsph.config.errors import CaseConfigError
    from floodsph.config.load import load_case_config
    from floodsph.physics.forces import pair_constants

    case = build_case(load_case_config("hydrostatic", dx=0.02, overrides=["physics.wall_viscosity=1.0"]))
    assert case.constants.wall_viscosity == 1.0 and pair_constants(case.constants).wall_visc == 1.0  # the study's
    assert build_case(load_case_config("hydrostatic", dx=0.02)).constants.wall_viscosity == 0.0  # the default
    with pytest.raises(CaseConfigError, match="physics.wall_viscosity"):
        load_case_config("hydrostatic", overrides=["physics.wall_viscosity=-1.0"])
