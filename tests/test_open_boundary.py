"""Open boundaries: inflow flux, steady channel flow, mass balance, level control, bookkeeping."""

import numpy as np
import pytest

from floodsph.case.build import build_case
from floodsph.config.load import load_case_config, validate_config
from floodsph.particles import KIND_BUFFER, KIND_DEAD, KIND_FLUID, KIND_WALL
from floodsph.simulation import Simulation

RHO0 = 1000.0


def _tank_with_slot(dx=0.01, u=0.2, t_end=0.5, extra_zones=()):
    """A 0.6 m tank with 0.1 m of water and a 0.1 m bottom slot injecting u m/s upward."""
    return {
        "case": {"name": "slot-tank"},
        "domain": {"min": [-0.1, -0.15], "max": [0.7, 0.6]},
        "particles": {"dx": dx},
        "physics": {"alpha": 0.05, "coef_sound": 15.0},
        "time": {"t_end": t_end, "output_interval": 0.05},
        "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [0.6, 0.1]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0], "max": [0.6, 0.45],
                  "openings": [{"start": [0.25, 0.0], "end": [0.35, 0.0]}]}],
        "open_boundary": [{"name": "slot", "kind": "inlet", "start": [0.25, 0.0], "end": [0.35, 0.0],
                           "normal": [0.0, 1.0], "velocity": {"mode": "imposed", "value": [0.0, u]}},
                          *extra_zones],
    }


class Recorder:
    """Per output time: fluid mass, mass in/out, and invariants of the particle arrays."""

    def __init__(self, sim):
        self.sim = sim
        self.rows = []

    def __call__(self, index, time, p):
        n = p.n
        kind = p.kind[:n]
        live = kind != KIND_DEAD
        ids = p.ident[:n][live]
        assert np.unique(ids).size == ids.size, "particle ids must stay unique"
        assert n <= p.capacity
        self.rows.append((time, p.fluid_mass(), self.sim.mass_in_kg, self.sim.mass_out_kg))


def _run(cfg_dict):
    case = build_case(validate_config(cfg_dict))
    sim = Simulation(case)
    rec = Recorder(sim)
    sim.on_frame.append(rec)
    sim.run()
    return sim, np.array(rec.rows)


def test_imposed_velocity_inlet_delivers_the_prescribed_flux():
    dx, u, width = 0.01, 0.2, 0.1
    sim, rows = _run(_tank_with_slot(dx=dx, u=u, t_end=0.5))
    t, m_in = rows[:, 0], rows[:, 2]
    # average over [0.1, 0.5] s: a whole number (8) of particle layers dx/u = 0.05 s
    i0, i1 = np.searchsorted(t, 0.1 - 1e-9), np.searchsorted(t, 0.5 - 1e-9)
    flux = (m_in[i1] - m_in[i0]) / (t[i1] - t[i0])
    assert flux == pytest.approx(RHO0 * u * width, rel=0.01)


def test_mass_balance_closes_exactly_with_inlet_and_outlet():
    outlet = {"name": "drain", "kind": "outlet", "start": [0.5, 0.0], "end": [0.6, 0.0], "normal": [0.0, 1.0],
              "density": {"mode": "hydrostatic", "water_level": 0.1}}
    dx = 0.01
    cfg = _tank_with_slot(dx=dx, u=0.2, t_end=0.6, extra_zones=[outlet])
    cfg["wall"][0]["openings"].append({"start": [0.5, 0.0], "end": [0.6, 0.0]})
    sim, rows = _run(cfg)
    initial = rows[0, 1]
    fluid, m_in, m_out = rows[:, 1], rows[:, 2], rows[:, 3]
    assert m_in[-1] > 0 and m_out[-1] > 0
    assert np.allclose(fluid, initial + m_in - m_out, rtol=0, atol=1e-9 * initial)
    s = sim.summary()
    assert s["mass_final_kg"] == pytest.approx(s["mass_initial_kg"] + s["mass_in_kg"] - s["mass_out_kg"], abs=1e-9)
    # no fluid particle inside the bed or the tank walls
    p = sim.particles
    f = p.kind[: p.n] == KIND_FLUID
    x, z = p.pos[: p.n, 0][f], p.pos[: p.n, 1][f]
    assert z.min() > -0.5 * dx and x.min() > 0.0 and x.max() < 0.6


@pytest.mark.long
def test_channel_flow_reaches_the_imposed_steady_state():
    dx = 0.01
    case = build_case(load_case_config("channel-flow", dx=dx, t_end=2.0, overrides=["time.output_interval=0.02"]))
    u_in = float(np.linalg.norm(case.zones[0].velocity_table[-1, 1:]))
    length = case.zones[1].origin[0]
    c0 = case.constants.c0
    samples = []

    def sample(index, time, p):
        n = p.n
        f = p.kind[:n] == KIND_FLUID
        x = p.pos[:n, 0][f]
        mid = (x > 0.3 * length) & (x < 0.7 * length)
        rho = p.rho[:n][f]
        press = case.constants.B * ((rho / RHO0) ** case.constants.gamma - 1.0)
        fit = (x > 0.2 * length) & (x < 0.9 * length)
        slope, intercept = np.polyfit(x[fit], press[fit], 1)
        samples.append((time, np.mean(p.vel[:n, 0][f][mid]), intercept + slope * length, slope,
                        sim.mass_in_kg, sim.mass_out_kg))

    sim = Simulation(case, on_frame=[sample])
    sim.run()
    t, u_mid, p_out, dpdx, m_in, m_out = np.array(samples).T
    late = t >= 1.0 - 1e-9
    # mean velocity (time average over the last 1 s, through the residual acoustic ringing of
    # a few %) is the imposed one
    assert np.mean(u_mid[late]) == pytest.approx(u_in, rel=0.02)
    # the pressure line p(x) fitted along the conduit meets the imposed 0 Pa at the outlet; it
    # falls towards the outlet (a viscous loss). Measured at dx = 10 mm: +9 Pa = 0.46 % of the
    # inflow's water-hammer pressure ρ0 c0 U (at 5 mm 0.20 %, `floodsph validate channel-flow`);
    # before the walls lining the buffers carried the buffers' density: 3.1 % (10 mm), 1.99 % (5 mm).
    scale = RHO0 * c0 * u_in
    assert abs(np.mean(p_out[late])) <= 0.02 * scale, p_out[late]
    assert np.mean(dpdx[late]) < 0
    # steady mass flux: in = out = ρ0 U H over the last 1 s, within 2 % (slopes fitted through the
    # 50 samples, since mass crosses in whole particle layers of 1 kg/m)
    q = RHO0 * u_in * 0.1
    assert np.polyfit(t[late], m_in[late], 1)[0] == pytest.approx(q, rel=0.02)
    assert np.polyfit(t[late], m_out[late], 1)[0] == pytest.approx(q, rel=0.02)


@pytest.mark.long
def test_jet_tank_outlets_hold_the_water_level():
    """Over 4.2 s (the study's 2.52 s and as long again) the 1500 Pa outlets hold the level within 2 Δl
    of the level they impose (z_s = p / ρ0 g = 0.153 m) and, after the start-up (t ≥ 0.84 s), drain at
    least 85 % of what the jet brings in, the rest raising the level by a few mm toward the jet's head
    (a level that only rises slowly, with closed outlets, would stay within 2 Δl for a while).
    Measured at Δl = 10 mm (``floodsph run jet-tank --dx 0.01 --t-end 4.2 --set
    time.output_interval=0.14``, its mass_balance.csv): net drainage 31.4 of the jet's 33.6 kg/m (93 %);
    with the study's pure extrapolation (``pressure_feedback = false``) 35 % over 0.84–2.52 s."""
    dx = 0.01
    cfg = load_case_config("jet-tank", dx=dx, overrides=["time.output_interval=0.14", "time.t_end=4.2"])
    case = build_case(cfg)
    z_s = 1500.0 / (RHO0 * 9.81)
    levels, books = [], []

    def record(index, time, p):
        f = p.kind[: p.n] == KIND_FLUID
        x, z = p.pos[: p.n, 0][f], p.pos[: p.n, 1][f]
        away = (np.abs(x - 0.6) > 0.2) & (x > 0.1) & (x < 1.1)  # away from the jet's mound and outlets
        levels.append(np.percentile(z[away], 99.5) + 0.5 * dx)
        obc = sim.open_bc
        books.append((time, obc.mass_in[0], (obc.mass_out[1:] - obc.mass_in[1:]).sum()))

    sim = Simulation(case, on_frame=[record])
    sim.run()
    levels = np.array(levels)
    t, fed, drained = np.array(books).T
    late = t >= 0.84 - 1e-9
    jet_in = fed[-1] - fed[late][0]
    net_out = drained[-1] - drained[late][0]
    assert np.all(np.abs(levels - z_s) <= 2 * dx), levels
    assert net_out >= 0.85 * jet_in, (net_out, jet_in)


@pytest.mark.long
def test_pressure_outlet_holds_a_fed_tank_at_the_imposed_level():
    """A 0.4 m tank filled to the level z_s = 0.1 m that its 0.1 m bottom outlet imposes (p = ρ0 g z_s),
    fed through a 0.05 m bottom inlet at 0.2 m/s (the tank would rise 5 cm in 2 s without the outlet):
    the level stays within 2 Δl of z_s over the whole run (measured at Δl = 10 mm: −0.0043 to
    +0.0168 m), and the outlet drains most of the inflow on balance (water also comes back through
    it: that counts as inflow of the outlet zone)."""
    dx, z_s = 0.01, 0.1
    cfg = {
        "case": {"name": "fed-tank"},
        "domain": {"min": [-0.1, -0.15], "max": [0.5, 0.5]},
        "particles": {"dx": dx},
        "physics": {"alpha": 0.05, "density_diffusion": "fourtakas"},
        "time": {"t_end": 2.0, "output_interval": 0.1},
        "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [0.4, z_s]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0], "max": [0.4, 0.35],
                  "openings": [{"start": [0.05, 0.0], "end": [0.1, 0.0]}, {"start": [0.25, 0.0], "end": [0.35, 0.0]}]}],
        "open_boundary": [
            {"name": "feed", "kind": "inlet", "start": [0.05, 0.0], "end": [0.1, 0.0], "normal": [0.0, 1.0],
             "velocity": {"mode": "imposed", "value": [0.0, 0.2]}},
            {"name": "drain", "kind": "outlet", "start": [0.25, 0.0], "end": [0.35, 0.0], "normal": [0.0, 1.0],
             "velocity": {"mode": "extrapolated"}, "density": {"mode": "pressure", "value": RHO0 * 9.81 * z_s}}],
    }
    sim, rows = _run(cfg)
    level = rows[:, 1] / (RHO0 * 0.4)  # mean level from the fluid mass [m]
    assert np.all(np.abs(level - z_s) <= 2 * dx), level
    fed = sim.open_bc.mass_in[0]
    drained = sim.open_bc.mass_out[1] - sim.open_bc.mass_in[1]
    assert fed == pytest.approx(RHO0 * 0.2 * 0.05 * 2.0, rel=0.01)
    assert drained > 0.5 * fed  # net drainage, not only an exchange through the outlet


@pytest.mark.parametrize("name", ["channel-flow", "jet-tank", "inflow-wetbed", "dambreak-inflow"])
def test_each_open_boundary_case_builds_buffers_and_completes_a_short_run(name):
    cfg = load_case_config(name, dx=0.02, t_end=0.01)
    case = build_case(cfg)
    assert case.particles.count(KIND_BUFFER) > 0
    sim = Simulation(case)
    sim.run()
    assert sim.stats.status == "completed" and sim.stats.steps > 3


def test_backflow_into_an_inlet_leaves_the_domain_and_keeps_the_buffer_lattice():
    """A fluid particle entering an inlet buffer is removed (mass out of that inlet); one entering
    an outlet buffer joins it. Either way the books balance and the inlet lattice keeps its size."""
    from floodsph.physics.open_bc import OpenBoundaries

    cfg = _tank_with_slot(dx=0.01, u=0.2, t_end=0.1)
    outlet = {"name": "drain", "kind": "outlet", "start": [0.5, 0.0], "end": [0.6, 0.0], "normal": [0.0, 1.0],
              "density": {"mode": "hydrostatic", "water_level": 0.1}}
    cfg["open_boundary"].append(outlet)
    cfg["wall"][0]["openings"].append({"start": [0.5, 0.0], "end": [0.6, 0.0]})
    case = build_case(validate_config(cfg))
    p = case.particles
    obc = OpenBoundaries(case.zones, case.constants)
    n0 = p.n
    inlet_buffer = int(np.count_nonzero((p.kind[:n0] == KIND_BUFFER) & (p.zone[:n0] == 0)))
    outlet_buffer = int(np.count_nonzero((p.kind[:n0] == KIND_BUFFER) & (p.zone[:n0] == 1)))
    fluid = np.flatnonzero(p.kind[:n0] == KIND_FLUID)
    a, b = fluid[0], fluid[1]
    p.pos[a] = [0.3, -0.004]  # inside the inlet's buffer band
    p.pos[b] = [0.55, -0.004]  # inside the outlet's buffer band
    m_fluid = p.fluid_mass()
    obc.update(p)
    n = p.n
    assert p.kind[a] == KIND_DEAD and p.kind[b] == KIND_BUFFER and p.zone[b] == 1
    assert np.count_nonzero((p.kind[:n] == KIND_BUFFER) & (p.zone[:n] == 0)) == inlet_buffer
    assert np.count_nonzero((p.kind[:n] == KIND_BUFFER) & (p.zone[:n] == 1)) == outlet_buffer + 1
    assert obc.mass_out[0] == p.mass[a] and obc.mass_out[1] == p.mass[b]
    assert p.fluid_mass() == pytest.approx(m_fluid - obc.mass_out.sum(), abs=1e-12)


def test_walls_lining_a_buffer_carry_its_density():
    """Wall particles behind the boundary line, at most the buffer's depth plus 2h behind it and within 2h
    of the opening, take the zone's mean buffer density (the walls of the inlet pipe carry the buffer's
    pressure); other walls keep theirs."""
    from floodsph.physics.open_bc import set_lining_wall_density
    from floodsph.physics.zones import pack_zones

    dx = 0.01
    case = build_case(validate_config(_tank_with_slot(dx=dx, t_end=0.1)))
    p, h = case.particles, case.constants.h
    n = p.n
    buffer = (p.kind[:n] == KIND_BUFFER) & (p.zone[:n] == 0)
    p.rho[:n][buffer] = np.linspace(1004.0, 1008.0, buffer.sum())  # mean 1006
    wall = p.kind[:n] == KIND_WALL
    p.rho[:n][wall] = 1020.0
    a = pack_zones(case.zones, 2)
    set_lining_wall_density(p.pos, p.rho, p.kind, p.zone, n, a.origin, a.tangent, a.normal, a.length,
                            a.width, 2.0 * h, a.tangent2, a.shape, a.half_a, a.half_b)
    x, z = p.pos[:n, 0], p.pos[:n, 1]
    width = case.zones[0].width
    lining = wall & (z < 0.0) & (z >= -width - 2 * h) & (x >= 0.25 - 2 * h) & (x <= 0.35 + 2 * h)
    assert lining.sum() >= 2 * case.zones[0].layers  # both sides of the slot
    np.testing.assert_allclose(p.rho[:n][lining], 1006.0)
    np.testing.assert_array_equal(p.rho[:n][wall & ~lining], 1020.0)
    np.testing.assert_allclose(p.rho[:n][buffer].mean(), 1006.0)
