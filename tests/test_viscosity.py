"""Physical viscosity (physics.viscosity = "laminar" | "laminar_sps"): each new pair term against a direct
NumPy evaluation of its METHOD.md formula on random pairs (both members), the SPS closure, the two pair
loops against each other, the SPS stress of a uniform shear, Stokes' first problem, the viscous time-step
limit, the case-file fields, and the default artificial viscosity unchanged bit for bit."""

import math

import numpy as np
import pytest

from floodsph.integrate.symplectic import StepWork, viscous_nu_max
from floodsph.integrate.timestep import variable_time_step, viscous_time_step
from floodsph.particles import KIND_FLUID, KIND_WALL, ParticleSet
from floodsph.physics.constants import PhysicsConstants, smoothing_length
from floodsph.physics.forces import pair_constants
from floodsph.physics.kernels import kernel_normalisation
from floodsph.physics.pair_terms import laminar_viscosity, sps_force, velocity_gradient_term
from floodsph.physics.viscosity import sps_closure

from kernel_reference import grad_w, gradient_factor
from particle_blocks import evaluate_rates, random_block

pytestmark = pytest.mark.usefixtures("one_numba_thread")

H = 0.014
RHO0 = 1000.0
NU = 1.0e-3
ETA2 = 0.01 * H * H
DX = H / math.sqrt(2.0)
C_S = 0.12
C_I = 0.0066

erfc = np.vectorize(math.erfc, otypes=[float])  #: the complementary error function on arrays (stdlib)


def _pairs(n=300, seed=0, dim=2):
    """Random pairs inside the support: r_ab, v_ab, and per-particle ρ, m (columns: a, b)."""
    rng = np.random.default_rng(seed)
    r = rng.uniform(0.02, 1.99, n) * H
    u = rng.normal(size=(n, dim))
    rab = r[:, None] * u / np.linalg.norm(u, axis=1)[:, None]
    vab = rng.normal(0, 0.5, (n, dim))
    rho = RHO0 + rng.uniform(-10, 10, (n, 2))
    m = RHO0 * DX**dim * rng.uniform(0.9, 1.1, (n, 2))
    return rab, vab, rho, m


def test_laminar_term_is_lo_shao_for_both_members_of_a_pair():
    rab, vab, rho, m = _pairs()
    r2 = (rab * rab).sum(1)
    # dv_a/dt ∋ m_b 4ν0 (r_ab·∇_a W_ab)/((ρ_a + ρ_b)(r² + η²)) v_ab; b the same with a ↔ b
    ref_a = (m[:, 1] * 4 * NU * (rab * grad_w(rab, H)).sum(1) / ((rho[:, 0] + rho[:, 1]) * (r2 + ETA2)))[:, None] * vab
    ref_b = (m[:, 0] * 4 * NU * ((-rab) * grad_w(-rab, H)).sum(1) / ((rho[:, 1] + rho[:, 0]) * (r2 + ETA2)))[:, None] * (-vab)
    fab = gradient_factor(rab, H)
    lam = np.array([laminar_viscosity(NU, rho[i, 0], rho[i, 1], fab[i], r2[i], 1.0 / (r2[i] + ETA2))
                    for i in range(len(r2))])
    got_a = (m[:, 1] * lam)[:, None] * vab
    got_b = -(m[:, 0] * lam)[:, None] * vab  # what the symmetric loop gives b
    scale = np.abs(ref_a).max()
    np.testing.assert_allclose(got_a, ref_a, rtol=1e-11, atol=1e-12 * scale)
    np.testing.assert_allclose(got_b, ref_b, rtol=1e-11, atol=1e-12 * scale)
    assert np.all((got_a * vab).sum(1) < 0)  # dissipative: a is pulled towards b's velocity


def test_velocity_gradient_term_is_the_sph_gradient_for_both_members_of_a_pair():
    rab, vab, rho, m = _pairs(seed=1)
    vol = m / rho
    fab = gradient_factor(rab, H)
    gw_a, gw_b = grad_w(rab, H), grad_w(-rab, H)
    for i in range(2):
        for j in range(2):
            ref_a = vol[:, 1] * (-vab[:, i]) * gw_a[:, j]  # V_b (v_b − v_a)_i (∇_a W_ab)_j
            ref_b = vol[:, 0] * vab[:, i] * gw_b[:, j]  # V_a (v_a − v_b)_i (∇_b W_ba)_j
            got_a = [velocity_gradient_term(vol[k, 1], vab[k, i], fab[k], rab[k, j]) for k in range(len(fab))]
            got_b = [velocity_gradient_term(vol[k, 0], -vab[k, i], fab[k], -rab[k, j]) for k in range(len(fab))]
            np.testing.assert_allclose(got_a, ref_a, rtol=1e-11, atol=1e-12 * np.abs(ref_a).max())
            np.testing.assert_allclose(got_b, ref_b, rtol=1e-11, atol=1e-12 * np.abs(ref_b).max())


def _random_symmetric(rng, n, dim, scale=1.0):
    t = rng.normal(0, scale, (n, dim, dim))
    return 0.5 * (t + t.transpose(0, 2, 1))


@pytest.mark.parametrize("dim", [2, 3])
def test_sps_force_is_the_stress_pair_sum_dotted_with_the_kernel_gradient_for_both_members(dim):
    rab, vab, rho, m = _pairs(seed=2, dim=dim)
    rng = np.random.default_rng(7)
    tau_a, tau_b = _random_symmetric(rng, len(rab), dim), _random_symmetric(rng, len(rab), dim)
    s = tau_a / rho[:, 0, None, None] ** 2 + tau_b / rho[:, 1, None, None] ** 2
    if dim == 2:
        fab = gradient_factor(rab, H)
        gw = grad_w(rab, H)
        np.testing.assert_allclose(gw, fab[:, None] * rab, rtol=1e-11)  # ∇_a W_ab = F r_ab
    else:  # the algebra only: any scalar F
        fab = -rng.uniform(1e6, 1e7, len(rab))
        gw = fab[:, None] * rab
    ref_a = m[:, 1, None] * np.einsum("nij,nj->ni", s, gw)  # m_b (τ_a/ρ_a² + τ_b/ρ_b²)·∇_a W_ab
    ref_b = m[:, 0, None] * np.einsum("nij,nj->ni", s, -gw)  # m_a (τ_b/ρ_b² + τ_a/ρ_a²)·∇_b W_ba
    got = []
    for k in range(len(rab)):
        c = s[k]
        d = np.r_[rab[k], 0.0] if dim == 2 else rab[k]
        s22, s02, s12 = (c[2, 2], c[0, 2], c[1, 2]) if dim == 3 else (0.0, 0.0, 0.0)
        got.append(sps_force(c[0, 0], c[1, 1], s22, c[0, 1], s02, s12, d[0], d[1], d[2], fab[k])[:dim])
    got = np.array(got)
    scale = np.abs(ref_a).max()
    np.testing.assert_allclose(m[:, 1, None] * got, ref_a, rtol=1e-10, atol=1e-12 * scale)
    np.testing.assert_allclose(-m[:, 0, None] * got, ref_b, rtol=1e-10, atol=1e-12 * scale)


def test_sps_closure_is_the_dalrymple_rogers_smagorinsky_stress():
    rng = np.random.default_rng(3)
    smag2, blin = (C_S * DX) ** 2, (2.0 / 3.0) * C_I * DX**2
    for S in _random_symmetric(rng, 50, 3, scale=20.0):
        s_abs = math.sqrt(2.0 * (S * S).sum())
        nu_t = smag2 * s_abs
        ref = 2 * nu_t * S - (2 / 3) * nu_t * np.trace(S) * np.eye(3) - (2 / 3) * C_I * DX**2 * s_abs**2 * np.eye(3)
        got = sps_closure(S[0, 0], S[1, 1], S[2, 2], S[0, 1], S[0, 2], S[1, 2], smag2, blin)
        np.testing.assert_allclose(got[:6], [ref[0, 0], ref[1, 1], ref[2, 2], ref[0, 1], ref[0, 2], ref[1, 2]],
                                   rtol=1e-12, atol=1e-14 * np.abs(ref).max())
        assert got[6] == pytest.approx(nu_t, rel=1e-12)


# --- the pair loops ----------------------------------------------------------------------------------

def _constants(dx=0.01, **kw):
    args = dict(dim=2, dx=dx, h=smoothing_length(dx, 2, 1.0), rho0=1000.0, gamma=7.0, c0=15.0, alpha=0.1,
                gravity=(0.0, -9.81))
    args.update(kw)
    return PhysicsConstants(**args)


def _evaluate(ps, c, pair_loop="symmetric"):
    """Rates of ``ps`` (sorted in place) with constants ``c``: (acc, drho, work)."""
    w = evaluate_rates(ps, c, pair_loop)
    return w.acc[: ps.n].copy(), w.drho[: ps.n].copy(), w


def _rates_by_ident(ps, c, pair_loop):
    acc, drho, _ = _evaluate(ps, c, pair_loop)
    order = np.argsort(ps.ident[: ps.n])
    return acc[order], drho[order]


@pytest.mark.parametrize("wall_viscosity", [1.0, 0.3, 0.0])
def test_gather_and_symmetric_loops_give_the_same_laminar_and_sps_rates(wall_viscosity):
    """Each physical term, isolated as the difference of two runs, agrees between the loops to round-off."""
    kw = dict(nu=1e-2, wall_viscosity=wall_viscosity, sps_smagorinsky=0.5)
    rates = {}
    for loop in ("symmetric", "gather"):
        for mode, extra in (("artificial", dict(alpha=0.0)), ("laminar", {}), ("laminar_sps", {})):
            block = random_block(seed=5, sliding_walls=True)
            rates[loop, mode] = _rates_by_ident(block, _constants(viscosity=mode, **kw, **extra), loop)
    for loop in ("symmetric", "gather"):  # the rates differ by the physical terms only
        assert np.array_equal(rates[loop, "laminar"][1], rates[loop, "artificial"][1])
    for term, (hi, lo) in {"laminar": ("laminar", "artificial"), "sps": ("laminar_sps", "laminar")}.items():
        d_sym = rates["symmetric", hi][0] - rates["symmetric", lo][0]
        d_gat = rates["gather", hi][0] - rates["gather", lo][0]
        scale = np.abs(d_gat).max()
        assert scale > 1e-3 * np.abs(rates["gather", hi][0]).max(), term  # the term is there
        np.testing.assert_allclose(d_sym, d_gat, rtol=1e-7, atol=1e-8 * scale, err_msg=term)


def test_laminar_and_sps_forces_conserve_momentum_without_gravity():
    ps = random_block(seed=3, sliding_walls=True)
    ps.kind[: ps.n] = KIND_FLUID  # all fluid: internal forces cancel pairwise
    c = _constants(viscosity="laminar_sps", nu=1e-2, sps_smagorinsky=0.5, gravity=(0.0, 0.0), alpha=0.0)
    acc, _, _ = _evaluate(ps, c)
    m = ps.mass[: ps.n, None]
    assert np.all(np.abs((m * acc).sum(0)) < 1e-12 * (m * np.abs(acc)).sum(0))


def test_sps_stress_of_a_uniform_shear_is_the_analytical_tau_in_the_bulk():
    """u = γ̇ z: S_xz = γ̇/2, |S| = γ̇, so τ_xz/ρ = (C_s Δl)² γ̇², τ_xx/ρ = τ_zz/ρ = −(2/3) C_I Δl² γ̇².

    In the bulk of a lattice the SPH gradient of a linear field is γ̇ M, M = −Σ_b V_b z_ab ∂_z W_ab the
    kernel's first moment on the lattice (NumPy below; 0.992 for Wendland C2, h = √2 Δl): τ matches the
    formula with M γ̇ to round-off and the continuum value within 2 %."""
    dx, n_side, shear = 0.01, 24, 3.0
    g = (np.arange(n_side) + 0.5) * dx
    X, Z = np.meshgrid(g, g)
    pos = np.c_[X.ravel(), Z.ravel()]
    vel = np.c_[shear * pos[:, 1], np.zeros(len(pos))]
    ps = ParticleSet.from_arrays(pos, np.full(len(pos), KIND_FLUID), np.full(len(pos), 1000.0 * dx * dx),
                                 np.full(len(pos), 1000.0), vel=vel)
    c = _constants(dx=dx, viscosity="laminar_sps", gravity=(0.0, 0.0))
    _, _, w = _evaluate(ps, c)
    n = ps.n
    tau = w.sps_tau[:n] * ps.rho[:n, None]  # stored τ/ρ², so τ/ρ
    bulk = np.all(np.abs(ps.pos[:n] - 0.5 * n_side * dx) < 0.5 * n_side * dx - 3 * dx, axis=1)
    assert bulk.sum() > 200
    # the lattice moment M from the kernel formula (independent of the solver's kernels)
    k = np.arange(-3, 4)
    K0, K1 = np.meshgrid(k * dx, k * dx)
    r = np.hypot(K0, K1).ravel()
    z = K1.ravel()
    q = r / c.h
    inside = (q < 2) & (r > 0)
    dw_dr = kernel_normalisation(2, c.h) / c.h * (-5.0 * q[inside]) * (1.0 - 0.5 * q[inside]) ** 3
    moment = -(dx * dx * (-z[inside]) * dw_dr * (-z[inside]) / r[inside]).sum()  # −Σ V_b z_ab ∂_z W_ab
    for rate, rtol in ((moment * shear, 1e-9), (shear, 0.02)):
        t_xz = (C_S * dx) ** 2 * rate**2
        t_iso = -(2 / 3) * C_I * dx**2 * rate**2
        np.testing.assert_allclose(tau[bulk, 2], t_xz, rtol=rtol)
        np.testing.assert_allclose(tau[bulk, 0], t_iso, rtol=rtol)
        np.testing.assert_allclose(tau[bulk, 1], t_iso, rtol=rtol)
    assert w.sps_nu_t_max >= (C_S * dx) ** 2 * moment * shear * (1 - 1e-9)  # max ν_t feeds the time step


# --- Stokes' first problem ------------------------------------------------------------------------------

def _stokes_case(n_diff, wall_viscosity=1.0, dx=0.01, nu=1e-2, length=2.0, speed=0.1):
    """Still fluid (no gravity) on a wall plate that moves along x at ``speed`` from t = 0; run to the time
    t at which √(ν t) = ``n_diff``·Δl. Returns (simulation, t)."""
    from floodsph.case.build import build_case
    from floodsph.config.load import validate_config
    from floodsph.simulation import Simulation

    t_end = (n_diff * dx) ** 2 / nu
    depth = 6 * n_diff * dx  # u/U = erfc(3) = 2e-5 at the free surface
    data = {"case": {"name": "stokes-first-problem"}, "domain": {"min": [-0.2, -0.1], "max": [length + 0.2, depth + 0.1]},
            "particles": {"dx": dx},
            "physics": {"gravity": [0.0, 0.0], "c0": 10 * speed, "viscosity": "laminar", "nu": nu,
                        "wall_viscosity": wall_viscosity},
            "time": {"t_end": t_end, "output_interval": t_end},
            "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [length, depth], "hydrostatic": False}],
            "wall": [{"shape": "segment", "start": [-0.1, 0.0], "end": [length + 0.1, 0.0], "normal": [0.0, 1.0]}],
            # a moving plate needs DBC walls (mDBC sets the wall velocity from the fluid every step); no
            # density diffusion, as when the tolerances below were measured
            "walls": {"condition": "dbc"}}
    data["physics"]["density_diffusion"] = "none"
    sim = Simulation(build_case(validate_config(data)))
    p = sim.particles
    p.vel[: p.n][p.kind[: p.n] == KIND_WALL, 0] = speed
    dt_nu = viscous_time_step(sim.constants.h, nu)
    while sim.time < t_end * (1 - 1e-12):
        dt = sim.step(t_end - sim.time)
        assert dt <= dt_nu * (1 + 1e-12)  # the viscous limit 0.125 h²/ν holds
        sim.time += dt
    return sim, t_end


def _middle_profile(sim, length=2.0, half_width=0.1):
    p = sim.particles
    n = p.n
    fluid = (p.kind[:n] == KIND_FLUID) & (np.abs(p.pos[:n, 0] - 0.5 * length) < half_width)
    return p.pos[:n][fluid, 1], p.vel[:n][fluid, 0], p.vel[: p.n][p.kind[: p.n] == KIND_WALL]


def test_laminar_viscosity_reproduces_stokes_first_problem_within_3_percent():
    """u(y, t) = U erfc(y/(2√(ν t))) above a wall set moving at U, sampled mid-box (|x − L/2| < 0.1 m,
    1 m from the ends), √(ν t) = 12.5 Δl: the max error 2.9 % of U is the DBC wall's ≈ 0.6 Δl offset."""
    speed = 0.1
    sim, t = _stokes_case(12.5, speed=speed)
    y, u, wall_vel = _middle_profile(sim)
    assert np.all(wall_vel[:, 0] == speed) and np.all(wall_vel[:, 1] == 0.0)  # the step left the walls alone
    exact = speed * erfc(y / (2 * math.sqrt(sim.constants.nu * t)))
    err = np.abs(u - exact) / speed
    assert len(y) > 1000
    assert err.max() < 0.035
    assert math.sqrt(np.mean(err**2)) < 0.02


def test_free_slip_walls_do_not_drag_the_fluid():
    """physics.wall_viscosity = 0: the moving wall exerts no viscous force, the fluid stays at rest."""
    sim, _ = _stokes_case(4.0, wall_viscosity=0.0)
    y, u, _ = _middle_profile(sim)
    assert np.abs(u).max() < 1e-6


# --- time step, configuration, and the default unchanged --------------------------------------------------

def test_viscous_time_step_limits_only_with_physical_viscosity():
    h, c0 = 0.01, 10.0
    base = variable_time_step(h, c0, 5.0, 0.3, 0.2)
    assert variable_time_step(h, c0, 5.0, 0.3, 0.2, 0.0) == base  # artificial: eq. (16) bit for bit
    assert variable_time_step(h, c0, 5.0, 0.3, 0.2, 1e-6) == base  # water: Δt_ν = 12.5 s does not bind
    assert variable_time_step(h, c0, 5.0, 0.3, 0.2, 0.5) == 0.125 * h * h / 0.5 < base  # binds, not scaled by C


def test_sps_time_step_counts_the_eddy_viscosity():
    ps = random_block(seed=1, sliding_walls=True)
    c = _constants(viscosity="laminar_sps", sps_smagorinsky=0.5)
    _, _, w = _evaluate(ps, c)
    assert w.sps_nu_t_max > 0 and viscous_nu_max(c, w) == c.nu + w.sps_nu_t_max
    assert viscous_nu_max(_constants(viscosity="laminar", nu=2e-6), StepWork(1, 2)) == 2e-6


def test_viscosity_fields_reach_the_pair_loops_and_bad_values_are_refused():
    from floodsph.case.build import build_case
    from floodsph.config.consistency import warnings_of
    from floodsph.config.errors import CaseConfigError
    from floodsph.config.load import load_case_config

    cfg = load_case_config("hydrostatic", dx=0.02, overrides=['physics.viscosity="laminar_sps"', "physics.nu=2e-6",
                                                              "physics.sps_smagorinsky=0.2", "physics.sps_blin=0.01"])
    c = build_case(cfg).constants
    pc = pair_constants(c)
    assert (c.viscosity, c.nu, c.sps_smagorinsky, c.sps_blin) == ("laminar_sps", 2e-6, 0.2, 0.01)
    assert pc.alpha == 0.0 and pc.nu0 == 2e-6  # α is not applied with a physical viscosity
    assert pc.sps_smag2 == pytest.approx((0.2 * 0.02) ** 2) and pc.sps_blin == pytest.approx(2 / 3 * 0.01 * 0.02**2)
    assert any(w.startswith("physics.alpha: ignored") for w in warnings_of(cfg))  # hydrostatic sets alpha = 0.02
    default = load_case_config("dambreak-dry")
    assert default.physics.viscosity == "artificial" and not any("ignored" in w for w in warnings_of(default))
    assert pair_constants(build_case(load_case_config("hydrostatic", dx=0.02)).constants).alpha == 0.02
    for bad, field in (('physics.viscosity="sps"', "physics.viscosity"), ("physics.nu=0.0", "physics.nu"),
                       ("physics.sps_smagorinsky=-0.1", "physics.sps_smagorinsky"),
                       ("physics.sps_blin=-1.0", "physics.sps_blin")):
        with pytest.raises(CaseConfigError, match=field):
            load_case_config("hydrostatic", overrides=[bad])


@pytest.mark.parametrize("pair_loop", ["symmetric", "gather"])
def test_artificial_viscosity_default_rates_are_bit_identical_to_the_alpha_only_run(pair_loop):
    """The default ("artificial") ignores every physical-viscosity field: the same rates, bit for bit, as
    constants given α only, with no SPS pre-pass, work array or viscous time-step limit."""
    alpha_only = _constants(wall_viscosity=0.3, density_diffusion="fourtakas")
    explicit = _constants(wall_viscosity=0.3, density_diffusion="fourtakas", viscosity="artificial", nu=5e-3,
                          sps_smagorinsky=0.5, sps_blin=0.1)
    acc0, drho0, w0 = _evaluate(random_block(seed=2, sliding_walls=True), alpha_only, pair_loop)
    acc1, drho1, w1 = _evaluate(random_block(seed=2, sliding_walls=True), explicit, pair_loop)
    assert np.array_equal(acc0, acc1) and np.array_equal(drho0, drho1)
    assert pair_constants(explicit) == pair_constants(alpha_only)
    assert w1.sps_tau.size == 0 and w1.sps_nu_t_max == 0.0 and viscous_nu_max(explicit, w1) == 0.0
