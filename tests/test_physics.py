"""Physics against analytical solutions and experiments at coarse resolution (hydrostatic, dam breaks)."""

import math

import numpy as np
import pytest

from floodsph.analysis.metrics import rmse
from floodsph.analysis.references import load_reference_csv, stoker_depth
from floodsph.case.build import build_case
from floodsph.config.load import load_case_config
from floodsph.particles import KIND_FLUID
from floodsph.sampling.surface import free_surface_profile
from floodsph.simulation import Simulation


def _run(name, dx, t_end, overrides=(), on_frame=()):
    case = build_case(load_case_config(name, dx=dx, t_end=t_end, overrides=list(overrides)))
    sim = Simulation(case, on_frame=list(on_frame))
    sim.run()
    sim.refresh_pressure()
    return sim


def _fluid(sim):
    p = sim.particles
    f = p.kind[: p.n] == KIND_FLUID
    return p, f


def test_hydrostatic_pressure_matches_rho_g_h_and_no_particle_enters_a_wall():
    dx, depth, width = 0.02, 0.3, 0.4
    sim = _run("hydrostatic", dx, 1.5)
    p, f = _fluid(sim)
    z = p.pos[: p.n, 1][f]
    x = p.pos[: p.n, 0][f]
    press = p.press[: p.n][f]
    # away from the free surface (more than 3 dx below it), binned by depth
    for z_lo in np.arange(0.0, depth - 3 * dx, 2 * dx):
        sel = (z >= z_lo) & (z < z_lo + 2 * dx)
        expected = 1000.0 * 9.81 * (depth - z[sel])
        assert np.mean(press[sel]) == pytest.approx(np.mean(expected), rel=0.03), z_lo
    # no particle inside the bed or the side walls (wall surfaces at z = 0, x = 0, x = 0.4)
    assert z.min() > 0.0 and x.min() > 0.0 and x.max() < width
    # at rest: speeds tiny compared with √(g H)
    assert np.abs(p.vel[: p.n][f]).max() < 0.01 * math.sqrt(9.81 * depth)


#: the wall treatment of the study (DBC walls with the fluid's artificial viscosity on them)
STUDY_WALLS = ['walls.condition="dbc"', "physics.wall_viscosity=1.0", 'physics.density_diffusion="none"']


def _dry_front(overrides):
    """(T = t √(2g/L), Z = front/L) of the dry dam break at dx = L/20, L = 0.146 m."""
    L = 0.146
    dx = L / 20
    t_scale = math.sqrt(L / (2 * 9.81))
    fronts = []

    def record(index, time, particles):
        p = particles
        f = p.kind[: p.n] == KIND_FLUID
        fronts.append((time / t_scale, (p.pos[: p.n, 0][f].max() + 0.5 * dx) / L))

    _run("dambreak-dry", dx, 2.6 * t_scale, overrides=["time.output_interval=0.005"] + list(overrides),
         on_frame=[record])
    return np.array(fronts).T


def test_dry_dam_break_surge_front_follows_martin_moyce_and_koshizuka_oka():
    """With the study's walls; the default walls (no wall drag) run further ahead: the next test."""
    T_sph, Z_sph = _dry_front(STUDY_WALLS)
    _, ko = load_reference_csv("validation/koshizuka_oka1996_surge_front_pysph")
    _, mm = load_reference_csv("validation/martin_moyce1952_surge_front_pysph")
    refs = [(ko["T_t_sqrt_2g_over_L"], ko["Z_z_over_L"])]
    sel = mm["series"] == "n2_2_a2p25in"
    refs.append((mm["T_t_sqrt_2g_over_a"][sel], mm["Z_z_over_a"][sel]))
    for T_ref, Z_ref in refs:
        use = (T_ref >= 0.8) & (T_ref <= 2.5)  # past the gate-opening phase, before the far wall (Z = 4)
        Z_num = np.interp(T_ref[use], T_sph, Z_sph)
        assert np.all(np.abs(Z_num - Z_ref[use]) <= 0.10 * Z_ref[use]), (T_ref[use], Z_num, Z_ref[use])


def test_dry_dam_break_front_without_wall_drag_runs_ahead_of_the_front_with_it():
    """The measured cause of the default's faster dry front (docs/validation/walls.md): the viscous drag
    of the walls holds the front back; without it (the defaults) the front is ahead at every time."""
    T_drag, Z_drag = _dry_front(STUDY_WALLS)
    T_free, Z_free = _dry_front([])
    T = np.linspace(0.8, 2.5, 18)  # past the gate-opening phase, before the far wall
    ahead = np.interp(T, T_free, Z_free) - np.interp(T, T_drag, Z_drag)
    assert np.all(ahead > 0.0), ahead


@pytest.mark.long
def test_stoker_wet_bed_dam_break_profile_within_ten_percent_of_h_l():
    h_l, h_r, x0, dx, t = 0.25, 0.025, 3.0, 0.0125, 1.0
    # shortened channel x ∈ [1, 5]: at t = 1 s no wave has reached either end
    shorten = ["fluid.0.min=[1.0, 0.0]", "fluid.1.max=[5.0, 0.025]", "wall.0.min=[1.0, 0.0]", "wall.0.max=[5.0, 0.35]"]
    # c0 = 10 √(g h_l) = 15.7 m/s keeps Mach ≤ 0.1 for the bore (1.55 m/s) and halves the steps
    sim = _run("dambreak-stoker", dx, t, overrides=shorten + ["physics.coef_sound=10"])
    p = sim.particles
    n = p.n
    x = np.linspace(1.6, 4.6, 1000)
    eta = free_surface_profile(p.pos[:n], p.mass[:n], p.rho[:n], p.kind[:n], sim.constants.h, 2, x,
                               -0.1, 0.4, dx / 4)
    err = rmse(stoker_depth(x, t, h_l, h_r, x0), eta)
    assert err < 0.10 * h_l, err


def test_fluid_mass_is_exactly_conserved_without_open_boundaries():
    sim = _run("hydrostatic", 0.02, 0.05)
    s = sim.summary()
    assert s["mass_final_kg"] == s["mass_initial_kg"]
    assert s["particles_fluid"] == build_case(load_case_config("hydrostatic", dx=0.02)).particles.count(KIND_FLUID)
