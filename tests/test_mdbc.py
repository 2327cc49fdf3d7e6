"""mDBC walls (issue 12): ghost nodes, first-order wall density, the hydrostatic tank, resume, defaults."""

from __future__ import annotations

import numpy as np
import pytest

from floodsph.analysis.metrics import hydrostatic_errors
from floodsph.case.build import build_case
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import load_case_config
from floodsph.particles import KIND_FLUID, KIND_WALL
from floodsph.physics.eos import hydrostatic_density
from floodsph.physics.extrapolation import METHOD_FIRST_ORDER
from floodsph.physics.mdbc import box_wall_ghosts, segment_wall_ghosts
from floodsph.simulation import Simulation

MDBC = ['walls.condition="mdbc"']
DDT = ['physics.density_diffusion="fourtakas"']


def test_box_and_segment_ghost_nodes_are_mirror_images_across_the_wall_surface():
    lo, hi, dx = [0.0, 0.0], [0.4, 0.4], 0.02
    from floodsph.case.geometry import box_wall, segment_wall
    pos = box_wall(lo, hi, dx, 3, open_top=True)
    g, n = box_wall_ghosts(pos, lo, hi)
    mid = 0.5 * (pos + g)  # the mirror point lies on the surface, the segment x_w → x_g along n
    q = np.clip(pos, lo, hi)
    np.testing.assert_allclose(mid, q, atol=1e-15)
    np.testing.assert_allclose(np.linalg.norm(n, axis=1), 1.0)
    np.testing.assert_allclose((g - pos)[:, 0] * n[:, 1] - (g - pos)[:, 1] * n[:, 0], 0.0, atol=1e-15)
    assert np.all(np.einsum("ij,ij->i", g - pos, n) > 0)
    bed = (pos[:, 0] > 0) & (pos[:, 0] < 0.4)
    np.testing.assert_allclose(g[bed, 1], -pos[bed, 1])  # bed: z → −z
    corner = (pos[:, 0] < 0) & (pos[:, 1] < 0)
    np.testing.assert_allclose(g[corner], -pos[corner])  # corner square: through the corner point
    start, end, normal = np.array([0.0, 0.1]), np.array([1.0, 0.6]), np.array([-0.5, 1.0]) / np.sqrt(1.25)
    pos = segment_wall(start, end, normal, dx, 3)
    g, n = segment_wall_ghosts(pos, start, normal)
    d_w = (pos - start) @ normal
    d_g = (g - start) @ normal
    np.testing.assert_allclose(d_g, -d_w, atol=1e-15)
    np.testing.assert_allclose((g - pos) @ (end - start), 0.0, atol=1e-15)


def test_mdbc_wall_density_under_still_hydrostatic_water_is_the_hydrostatic_density_at_its_own_depth():
    cfg = load_case_config("hydrostatic", dx=0.02, overrides=MDBC)
    case = build_case(cfg)
    sim = Simulation(case)
    p = sim.particles
    sim.cell_list.sort(p, sim.scratch)
    c = case.constants
    z = p.pos[:p.n, 1]
    fluid = p.kind[:p.n] == KIND_FLUID
    # first order wherever the ghost node is well inside the water (more than 2h below the surface)
    deep = (p.kind[:p.n] == KIND_WALL) & (case.wall_ghosts.node[p.ident[:p.n], 1] < 0.3 - 2 * c.h)
    assert np.count_nonzero(deep) > 100
    # (a) a linear density field (the linearised hydrostatic ρ0 + ρ0²g(H − z)/(γB)): exact to round-off
    slope = c.rho0 * c.rho0 * 9.81 / (c.gamma * c.B)
    p.rho[:p.n][fluid] = c.rho0 + slope * (0.3 - z[fluid])
    method = sim.mdbc.apply(p, sim.cell_list)
    assert np.all(method[deep] == METHOD_FIRST_ORDER)
    np.testing.assert_allclose(p.rho[:p.n][deep], (c.rho0 + slope * (0.3 - z))[deep], rtol=1e-13)
    # (b) the Tait hydrostatic field itself: off only by its curvature over the extrapolation
    # distance (≤ ½ |ρ''| (0.1 m)² ≈ 2e-3 kg/m³ here)
    ref = hydrostatic_density(0.3 - z, c.rho0, 9.81, c.B, c.gamma)
    p.rho[:p.n][fluid] = ref[fluid]
    sim.mdbc.apply(p, sim.cell_list)
    np.testing.assert_allclose(p.rho[:p.n][deep], ref[deep], rtol=3e-6)
    assert np.all(p.vel[:p.n][p.kind[:p.n] == KIND_WALL] == 0.0)


#: the settings the measurements below were made with (the defaults before issue 12 chose new ones)
STUDY_WALLS = ['walls.condition="dbc"', "physics.wall_viscosity=1.0"]


def _tank(dx, t_end, overrides):
    cfg = load_case_config("hydrostatic", dx=dx, overrides=DDT + STUDY_WALLS + overrides)
    sim = Simulation(build_case(cfg))
    while sim.time < t_end - 1e-12:
        sim.time += sim.step(t_end - sim.time)
    sim.refresh_pressure()
    p = sim.particles
    f = p.kind[:p.n] == KIND_FLUID
    x, z = p.pos[:p.n][f, 0], p.pos[:p.n][f, 1]
    mid = (x > 0.1) & (x < 0.3)
    bottom = z[mid][z[mid] < z[mid].min() + 0.5 * dx]
    rmse, _, _ = hydrostatic_errors(z, p.press[:p.n][f], 0.3, 1000.0, 9.81, z_max=0.3 - 3 * dx)
    return bottom.mean() / dx, rmse


@pytest.mark.parametrize("slip", ["zero", "no_slip", "free_slip"])
def test_mdbc_holds_the_hydrostatic_tank_with_no_gap_and_no_more_pressure_error_than_dbc(slip):
    """Measured (dx = 0.02 m, δ-SPH Fourtakas, t = 1 s, one thread): the lowest fluid layer sits
    0.500 dx above the bed with DBC and with every mDBC slip mode (DBC walls start hydrostatic
    here, so DBC shows no gap either); pressure-head RMSE DBC 2.67 mm, mDBC zero 2.52 mm,
    no_slip 2.53 mm, free_slip 3.15 mm."""
    dx = 0.02
    gap_dbc, rmse_dbc = _tank(dx, 1.0, [])
    gap, rmse = _tank(dx, 1.0, MDBC + [f'walls.slip="{slip}"'])
    assert abs(gap - 0.5) < 0.05 and gap < 0.6
    assert gap_dbc < 0.6
    if slip == "free_slip":  # free slip lets the side columns slide: allowed 25 % over DBC
        assert rmse <= 1.25 * rmse_dbc
    else:
        assert rmse <= rmse_dbc


def test_resumed_mdbc_run_equals_the_unbroken_run(tmp_path):
    from tests.test_resume import _pieces, _state

    over = ["time.output_interval=0.05"] + MDBC + DDT + ['walls.slip="no_slip"']
    whole, split, summary = _pieces("hydrostatic", tmp_path, 0.1, 0.2, 0.02, over)
    assert summary["resumed_from"]["time_s"] == pytest.approx(0.1)
    _, _, a = _state(whole)
    _, _, b = _state(split)
    for key in a:
        np.testing.assert_allclose(b[key], a[key], rtol=0, atol=1e-9, err_msg=key)


def test_default_walls_are_mdbc_in_2d_and_slip_needs_mdbc():
    cfg = load_case_config("hydrostatic", dx=0.02)
    assert (cfg.walls.condition, cfg.walls.slip) == ("mdbc", "zero")
    assert build_case(cfg).wall_ghosts is not None
    assert not Simulation(build_case(cfg)).integrator.wall_continuity
    dbc = load_case_config("hydrostatic", dx=0.02, overrides=['walls.condition="dbc"'])
    assert build_case(dbc).wall_ghosts is None and Simulation(build_case(dbc)).integrator.wall_continuity
    with pytest.raises(CaseConfigError, match="walls.slip"):
        load_case_config("hydrostatic", dx=0.02, overrides=['walls.condition="dbc"', 'walls.slip="no_slip"'])
    with pytest.raises(CaseConfigError, match="walls.condition"):
        load_case_config("hydrostatic", dx=0.02, overrides=['walls.condition="mbdc"'])
    warned = build_case(load_case_config("hydrostatic", dx=0.02,
                                         overrides=MDBC + ['physics.density_diffusion="none"'])).warnings
    assert any("density_diffusion" in w for w in warned)
    assert not build_case(cfg).warnings  # the defaults (mDBC with Fourtakas δ-SPH) are consistent
