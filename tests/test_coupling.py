"""Two-way sewer coupling (floodsph.coupling.coupler): the steady level of a fed and drained street, a
falling sewer head turning a manhole round, books closed on both sides, exact resume, clear errors."""

from __future__ import annotations

import json
import math
import shutil
from pathlib import Path

import numpy as np
import pytest

from floodsph.case.build import build_case
from floodsph.config.errors import CaseConfigError
from floodsph.config.load import validate_config
from floodsph.output.exchange import read_exchange_csv
from floodsph.output.gauges import read_gauge_csv
from floodsph.output.reader import frame_times, read_frame
from floodsph.particles import KIND_BUFFER, KIND_DEAD
from floodsph.physics.manhole import ExchangeLaw, exchange
from floodsph.runner import resume_run, run_case
from floodsph.simulation import Simulation

DATA = Path(__file__).parent / "data"
QUIET = {"progress": False, "log": lambda message: None}


def _street(length=0.6, depth=0.08, openings=((0.04, 0.16), (0.44, 0.56)), t_end=20.0, dx=0.02):
    """A closed flat street section ``length`` m long with ``depth`` m of water and manhole openings (x ranges)."""
    return {
        "case": {"name": "coupled-street"},
        "domain": {"min": [-0.1, -0.15], "max": [length + 0.1, 0.5]},
        "particles": {"dx": dx},
        "physics": {"alpha": 0.02, "c0": 15.0, "density_diffusion": "fourtakas"},
        "time": {"t_end": t_end, "output_interval": 0.5},
        "fluid": [{"shape": "box", "min": [0.0, 0.0], "max": [length, depth]}],
        "wall": [{"shape": "box", "min": [0.0, 0.0], "max": [length, 0.4],
                  "openings": [{"start": [a, 0.0], "end": [b, 0.0]} for a, b in openings]}],
        "open_boundary": [{"name": f"opening{k}", "kind": "manhole", "start": [a, 0.0], "end": [b, 0.0],
                           "normal": [0.0, 1.0]} for k, (a, b) in enumerate(openings)],
        "output": {"vtk": False},
    }


def _write_case(tmp_path: Path, cfg: dict, network: str) -> Path:
    """The case as a TOML file beside a copy of the network ``network`` (a file of tests/data)."""
    from floodsph.config.load import config_to_toml

    shutil.copy(DATA / network, tmp_path / network)
    cfg = dict(cfg)
    coupling = cfg.pop("coupling")
    text = config_to_toml(validate_config(cfg))
    text += f'\n[coupling]\nswmm = "{network}"\n'
    for key, value in coupling.items():
        if key != "manhole":
            text += f"{key} = {value!r}\n"
    for m in coupling["manhole"]:
        text += "\n[[coupling.manhole]]\n" + "".join(
            f"{k} = {json.dumps(v)}\n" for k, v in m.items())
    path = tmp_path / "case.toml"
    path.write_text(text)
    return path


def _by_node(rows, node, column):
    return np.array([r[column] for r in rows if r["node"] == node])


def _steady_case(t_end=20.0):
    cfg = _street(t_end=t_end)
    cfg["coupling"] = {"manhole": [
        {"node": "H", "opening": "opening0", "area": 0.05, "perimeter": 0.8, "crest": 0.0, "rim": 0.0,
         "street_width": 1.0},
        {"node": "D1", "opening": "opening1", "area": 0.2, "perimeter": 0.3, "crest": 0.0, "street_width": 1.0}]}
    return cfg


@pytest.mark.long
def test_a_street_fed_by_an_orifice_and_drained_by_a_weir_settles_where_the_two_discharges_balance(tmp_path):
    """A fixed sewer head H1 = 0.30 m feeds the street through an orifice (A = 0.05 m²); a drain whose node lies
    far below the crest takes it back over a free weir (w = 0.3 m). The level over both openings converges to
    the h where C_o A √(2g(H1 − h)) = ⅔ C_w w √(2g) h^{3/2} (h ≈ 0.105 m, from 0.08 m), within 2 %, and the
    discharge to the law's within 3 %."""
    case = _write_case(tmp_path, _steady_case(), "steady_exchange.inp")
    summary, run_dir = run_case(case, out=tmp_path / "run", **QUIET)
    rows = read_exchange_csv(run_dir / "exchange.csv")
    law = ExchangeLaw()
    head = float(_by_node(rows, "H", "head_sewer_m")[-1])
    assert head == pytest.approx(0.30, abs=1e-4)
    assert np.all(_by_node(rows, "D1", "head_sewer_m") < -0.3)  # the drain's node stays far below the crest

    def net(h):
        return float(exchange(head, h, 0.0, 0.05, 0.8, law)[0] + exchange(-0.45, h, 0.0, 0.2, 0.3, law)[0])

    lo, hi = 1e-4, head - 1e-4  # net > 0 (the orifice wins) at lo, < 0 at hi: bisect
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if net(mid) > 0 else (lo, mid)
    h_star = 0.5 * (lo + hi)
    q_star = float(exchange(head, h_star, 0.0, 0.05, 0.8, law)[0])
    assert h_star == pytest.approx(0.105, abs=0.002)
    t = _by_node(rows, "H", "time_s")
    late = t > 12.0  # five relaxation times (≈ 2 s) after the start
    for node, sign, regime in (("H", 1.0, "orifice_up"), ("D1", -1.0, "free_weir")):
        level = _by_node(rows, node, "level_surface_m")[late].mean()
        q = _by_node(rows, node, "discharge_m3s")[late].mean()
        assert level == pytest.approx(h_star, rel=0.02), node
        assert sign * q == pytest.approx(q_star, rel=0.03), node
        assert set(np.array([r["regime"] for r in rows if r["node"] == node])[late]) == {regime}
    books = summary["coupling"]
    for node in ("H", "D1"):
        assert books["nodes"][node]["books_difference_pct"] < 0.1
    assert abs(books["flow_routing_error_pct"]) < 1.0
    assert books["intervals"] == 200 and books["routing_step_s"] == pytest.approx(0.1)
    assert (run_dir / "exchange.png").stat().st_size > 10_000
    for name in ("swmm.inp", "swmm.rpt", "swmm.out"):
        assert (run_dir / name).is_file(), name


@pytest.mark.long
def test_a_falling_sewer_head_drains_the_flooded_manhole_back_without_a_particle_burst(tmp_path):
    """Storage S empties through its outlet: the manhole first floods the street (orifice), then, once the sewer
    head is below the street's level, takes the water back (submerged weir). The buffer keeps its particles
    through the turn, the fluid count changes by at most one layer over the opening per output interval more
    than the exchanged volume says, and both books close."""
    cfg = _street(depth=0.04, openings=((0.24, 0.36),), t_end=12.0)
    cfg["coupling"] = {"manhole": [{"node": "S", "opening": "opening0", "area": 0.03, "perimeter": 0.6,
                                    "rim": 0.0, "street_width": 1.0}]}
    case = _write_case(tmp_path, cfg, "falling_head.inp")
    counts = []

    summary, run_dir = run_case(case, out=tmp_path / "run", **QUIET)
    for _, _, path in frame_times(run_dir):
        f = read_frame(path)
        kind = f["kind"]
        counts.append((np.count_nonzero(kind == KIND_BUFFER), np.count_nonzero((kind != KIND_BUFFER)
                                                                                & (kind != KIND_DEAD))))
    rows = read_exchange_csv(run_dir / "exchange.csv")
    q = _by_node(rows, "S", "discharge_m3s")
    regimes = [r["regime"] for r in rows]
    assert "orifice_up" in regimes and "submerged_weir" in regimes
    t = _by_node(rows, "S", "time_s")
    assert q[t < 3.0].sum() > 0 and q[t > 6.0].sum() < 0  # up first, back down later
    heads, levels = _by_node(rows, "S", "head_sewer_m"), _by_node(rows, "S", "level_surface_m")
    assert heads[0] > levels[0] and heads[-1] < levels[-1]
    buffers = {b for b, _ in counts}
    assert buffers == {6 * 3}  # 6 columns × 3 layers, whatever the direction
    _, mb = read_gauge_csv(run_dir / "mass_balance.csv")
    assert np.max(np.abs(mb["balance_error_kg"])) < 1e-9 * mb["fluid_mass_kg"][0]
    layer_kg = 1000.0 * 0.02 * 0.12
    volume = np.cumsum(q) * 0.1  # m³ per metre of street (width 1 m) up to each routing step
    frame_t = mb["time_s"]
    expected_kg = np.interp(frame_t, np.concatenate([[0.0], t]), np.concatenate([[0.0], volume])) * 1000.0
    assert np.max(np.abs(mb["fluid_mass_kg"] - mb["fluid_mass_kg"][0] - expected_kg)) < 1e-6  # the books are one
    assert np.max(np.abs(np.diff(mb["fluid_mass_kg"]))) < 0.0075 * 0.5 * 1000.0 + layer_kg  # no burst
    s = summary["coupling"]["nodes"]["S"]
    assert s["volume_to_street_m3"] > 0.005 and s["volume_to_sewer_m3"] > 0.005
    assert s["books_difference_pct"] < 0.1
    assert abs(summary["coupling"]["flow_routing_error_pct"]) < 1.0


def test_a_manhole_opening_under_a_signed_velocity_table_fills_drains_and_closes_with_its_books_exact():
    """No sewer: the opening's velocity table turns it from inlet (+0.2 m/s) to drain (−0.2 m/s) to closed.
    The buffer keeps its particle count, the mass balance is exact, and each direction moves the mass of the
    table's integral ρ0 L ∫ v dt within one particle layer over the opening (ρ0 dx L = 1 kg/m)."""
    cfg = _street(length=0.6, depth=0.1, openings=((0.25, 0.35),), t_end=1.5, dx=0.01)
    cfg["time"]["output_interval"] = 0.05
    cfg["physics"] = {"alpha": 0.05, "coef_sound": 15.0, "density_diffusion": "fourtakas"}
    cfg["open_boundary"][0]["velocity"] = {"mode": "imposed", "table": [[0.0, 0.0, 0.2], [0.5, 0.0, 0.2],
                                                                          [0.55, 0.0, -0.2], [1.0, 0.0, -0.2],
                                                                          [1.05, 0.0, 0.0], [1.5, 0.0, 0.0]]}
    sim = Simulation(build_case(validate_config(cfg)))
    rows = []

    def record(index, time, p):
        kind = p.kind[:p.n]
        rows.append((time, p.fluid_mass(), sim.mass_in_kg, sim.mass_out_kg, np.count_nonzero(kind == KIND_BUFFER)))

    sim.on_frame.append(record)
    sim.run()
    r = np.array(rows)
    t, fluid, m_in, m_out, buffers = r.T
    assert set(buffers) == {10 * 3}
    assert np.max(np.abs(fluid - (fluid[0] + m_in - m_out))) < 1e-9 * fluid[0]
    rho_l, layer = 1000.0 * 0.1, 1000.0 * 0.01 * 0.1  # kg/m per m of velocity integral; one layer [kg/m]
    up = 0.2 * 0.5 + 0.2 * 0.025 / 2  # ∫ max(v, 0) dt [m]: 0.5 s at 0.2 m/s, the first half of the turn
    down = 0.2 * 0.025 / 2 + 0.2 * 0.45 + 0.2 * 0.05 / 2  # the turn's second half, 0.45 s, the closing ramp
    assert abs(m_in[-1] - rho_l * up) <= layer
    assert abs(m_out[-1] - rho_l * down) <= layer
    closed = t >= 1.1
    assert np.ptp(m_out[closed]) == 0.0 and np.ptp(m_in[closed]) == 0.0


def test_a_resumed_coupled_run_replays_the_sewer_and_equals_the_unbroken_run(tmp_path):
    case = _write_case(tmp_path, _steady_case(t_end=2.0), "steady_exchange.inp")
    whole = tmp_path / "whole"
    run_case(case, out=whole, **QUIET)
    split = tmp_path / "split"
    run_case(case, out=split, t_end=1.0, **QUIET)
    summary, _ = resume_run(split, t_end=2.0, **QUIET)
    assert summary["resumed_from"]["time_s"] == pytest.approx(1.0)
    a, b = read_exchange_csv(whole / "exchange.csv"), read_exchange_csv(split / "exchange.csv")
    assert len(a) == len(b) == 2 * 20
    for ra, rb in zip(a, b):
        assert ra["node"] == rb["node"] and ra["regime"] == rb["regime"]
        for key in ("time_s", "head_sewer_m", "level_surface_m", "discharge_m3s", "discharge_target_m3s"):
            assert rb[key] == pytest.approx(ra[key], rel=1e-9, abs=1e-12), key
    fa, fb = read_frame(frame_times(whole)[-1][2]), read_frame(frame_times(split)[-1][2])
    oa, ob = np.argsort(fa["id"]), np.argsort(fb["id"])
    np.testing.assert_allclose(fb["position"][ob], fa["position"][oa], rtol=0, atol=1e-9)
    sa = json.loads((whole / "summary.json").read_text())["coupling"]["nodes"]
    sb = summary["coupling"]["nodes"]
    for node in sa:
        assert sb[node]["volume_to_street_m3"] == pytest.approx(sa[node]["volume_to_street_m3"], rel=1e-9)
        assert sb[node]["books_difference_pct"] < 0.1


def test_a_profiled_coupled_run_times_the_coupling_as_a_phase(tmp_path):
    case = _write_case(tmp_path, _steady_case(t_end=0.5), "steady_exchange.inp")
    summary, _ = run_case(case, out=tmp_path / "run", profile=True, **QUIET)
    phase = summary["profile"]["phases"]["coupling"]
    assert phase["calls"] == 5 and phase["seconds"] > 0.0  # one per routing step of 0.1 s
    assert summary["coupling"]["time_s"] >= phase["seconds"]  # the coupler's own clock also counts its start


@pytest.mark.long
def test_street_surcharge_short_run_closes_both_books(tmp_path):
    """The built-in case's first 5 s (the surcharge starts at ≈ 2.7 s): what floodsph received and gave
    equals what SWMM booked for M1 within 0.1 %, SWMM's continuity error is below 1 %."""
    summary, run_dir = run_case("street-surcharge", out=tmp_path / "run", t_end=5.0, **QUIET)
    c = summary["coupling"]
    m1 = c["nodes"]["M1"]
    assert m1["volume_to_street_m3"] > 0.05
    assert m1["books_difference_pct"] < 0.1
    assert abs(c["flow_routing_error_pct"]) < 1.0
    assert c["intervals"] == 50 and c["spinup_s"] == 300.0
    street_gain = (summary["mass_final_kg"] - summary["mass_initial_kg"]) / 1000.0 * 2.0  # m³ over the 2 m width
    assert street_gain == pytest.approx(m1["volume_to_street_m3"] - m1["volume_to_sewer_m3"], rel=1e-9)
    assert 0.0 < c["time_fraction"] < 0.05  # the coupling costs little beside the SPH steps


# ---------------------------------------------------------------------------------------------- errors
def _coupled(tmp_path, **changes):
    cfg = _steady_case(t_end=1.0)
    for key, value in changes.items():
        section, _, field = key.partition(".")
        if section == "manhole0":
            cfg["coupling"]["manhole"][0][field] = value
        elif section == "coupling":
            cfg["coupling"][field] = value
        else:
            cfg[section][field] = value
    return cfg


@pytest.mark.parametrize("change, field, words", [
    ({"manhole0.opening": "nowhere"}, "coupling.manhole[0].opening", "not an [[open_boundary]]"),
    ({"manhole0.node": "D1"}, "coupling.manhole[1].node", "already coupled"),
])
def test_a_coupling_that_names_a_wrong_opening_or_node_twice_is_refused_with_its_field(tmp_path, change, field, words):
    cfg = _coupled(tmp_path, **change)
    cfg["coupling"]["swmm"] = str(DATA / "steady_exchange.inp")
    with pytest.raises(CaseConfigError) as err:
        validate_config(cfg)
    assert any(p == field and words in m for p, m in err.value.problems), err.value.problems


def test_a_coupled_opening_must_be_a_manhole_and_a_manhole_needs_its_size():
    cfg = _steady_case()
    cfg["coupling"]["swmm"] = "x.inp"
    cfg["open_boundary"][0]["kind"] = "inlet"
    cfg["open_boundary"][0]["velocity"] = {"mode": "imposed", "value": [0.0, 0.1]}
    with pytest.raises(CaseConfigError) as err:
        validate_config(cfg)
    assert any("kind = \"manhole\"" in m for _, m in err.value.problems)
    cfg = _steady_case()
    cfg["coupling"]["swmm"] = "x.inp"
    del cfg["coupling"]["manhole"][0]["area"]
    with pytest.raises(CaseConfigError) as err:
        validate_config(cfg)
    assert any("area missing" in m for _, m in err.value.problems)


@pytest.mark.parametrize("network, change, field, words", [
    ("missing.inp", {}, "coupling.swmm", "not found"),
    ("steady_exchange.inp", {"manhole0.node": "NOPE"}, "coupling.manhole", "not in"),
    ("steady_exchange.inp", {"time.output_interval": 0.25}, "time.output_interval", "multiple of SWMM's routing step"),
    ("steady_exchange.inp", {"coupling.spinup": 0.05}, "coupling.spinup", "multiple"),
    ("steady_exchange.inp", {"time.t_end": 130.0}, "coupling.swmm", "end time"),
    ("surcharge_network.inp", {"manhole0.node": "M1", "manhole0.rim": 1.8}, "coupling.swmm", "VARIABLE_STEP 0"),
])
def test_a_network_that_cannot_serve_the_case_is_refused_before_any_compute(tmp_path, network, change, field, words):
    cfg = _coupled(tmp_path, **change)
    if network == "surcharge_network.inp":
        cfg["coupling"]["manhole"] = cfg["coupling"]["manhole"][:1]
    if network != "missing.inp":
        shutil.copy(DATA / network, tmp_path / network)
    cfg["coupling"]["swmm"] = network
    path = tmp_path / "case.toml"
    from floodsph.config.load import config_to_toml

    body = {k: v for k, v in cfg.items() if k != "coupling"}
    text = config_to_toml(validate_config(body)) + f'\n[coupling]\nswmm = "{network}"\n'
    text += "".join(f"{k} = {v!r}\n" for k, v in cfg["coupling"].items() if k not in ("swmm", "manhole"))
    for m in cfg["coupling"]["manhole"]:
        text += "\n[[coupling.manhole]]\n" + "".join(f"{k} = {json.dumps(v)}\n" for k, v in m.items())
    path.write_text(text)
    out = tmp_path / "run"
    with pytest.raises(CaseConfigError) as err:
        run_case(path, out=out, **QUIET)
    assert any(p.startswith(field) and words in m for p, m in err.value.problems), err.value.problems
    assert not out.exists()  # refused before the run folder was made


def test_the_exchange_csv_round_trips_and_drops_a_torn_last_line(tmp_path):
    from floodsph.output.exchange import format_rows

    rows = [{"time_s": 0.1 * k, "node": "M1", "head_sewer_m": 0.2, "level_surface_m": 0.05,
             "discharge_m3s": 0.01 * (-1) ** k, "regime": "orifice_up", "discharge_target_m3s": math.pi,
             "discharge_sewer_m3s": 0.1 / 3}
            for k in range(1, 4)]
    text = format_rows(rows)
    path = tmp_path / "exchange.csv"
    path.write_text(text + "0.4,M1,0.2")
    back = read_exchange_csv(path)
    assert len(back) == 3
    for a, b in zip(rows, back):
        for key, value in a.items():
            assert b[key] == (value if isinstance(value, str) else pytest.approx(value, rel=1e-11))


def test_dumping_a_coupled_case_writes_its_network_beside_it_and_never_overwrites_another(tmp_path):
    from floodsph.config.dump import CaseDumpRefused, dump_builtin_case
    from floodsph.config.load import load_case_config

    path = dump_builtin_case("street-surcharge", str(tmp_path / "a" / "my-street.toml"))
    network = tmp_path / "a" / "street-surcharge.inp"
    assert network.read_bytes() == (Path(__file__).parents[1] / "floodsph/cases/street-surcharge.inp").read_bytes()
    assert load_case_config(path).coupling.swmm == str(network.resolve())
    again = dump_builtin_case("street-surcharge", str(tmp_path / "a" / "second.toml"))  # same network: kept
    assert again.is_file()
    other = tmp_path / "b"
    other.mkdir()
    (other / "street-surcharge.inp").write_text("my own network\n")
    with pytest.raises(CaseDumpRefused, match="already exists with other content"):
        dump_builtin_case("street-surcharge", str(other / "my-street.toml"))
    assert sorted(p.name for p in other.iterdir()) == ["street-surcharge.inp"]
    assert (other / "street-surcharge.inp").read_text() == "my own network\n"


# ---------------------------------------------------------------------------------------------- 3D
def _street_3d(t_end=1.0, dx=0.02):
    """A closed street 0.6 × 0.3 m with 0.08 m of water (3D): a plate bed with two circular manholes
    (radius 0.06 m at x = 0.1 and 0.5 m), disk openings under them, fed and drained by steady_exchange.inp."""
    holes = (0.1, 0.5)
    return {
        "case": {"name": "coupled-street-3d"},
        "domain": {"min": [-0.1, -0.1, -0.15], "max": [0.7, 0.4, 0.4]},
        "particles": {"dx": dx},
        "physics": {"alpha": 0.02, "c0": 15.0, "density_diffusion": "fourtakas"},
        "time": {"t_end": t_end, "output_interval": 0.5},
        "fluid": [{"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.6, 0.3, 0.08]}],
        "wall": [{"shape": "plate", "min": [0.0, 0.0], "max": [0.6, 0.3], "z": 0.0,
                  "openings": [{"center": [x, 0.15], "radius": 0.06} for x in holes]},
                 {"shape": "box", "min": [0.0, 0.0, 0.0], "max": [0.6, 0.3, 0.3], "floor": False}],
        "open_boundary": [{"name": f"opening{k}", "kind": "manhole", "center": [x, 0.15, 0.0], "radius": 0.06,
                           "normal": [0.0, 0.0, 1.0]} for k, x in enumerate(holes)],
        "output": {"vtk": False},
        "coupling": {"manhole": [
            {"node": "H", "opening": "opening0", "area": 0.005, "perimeter": 0.25, "crest": 0.0, "rim": 0.0},
            {"node": "D1", "opening": "opening1", "area": 0.02, "perimeter": 0.05, "crest": 0.0}]},
    }


@pytest.mark.long
def test_a_3d_street_exchanges_through_two_circular_manholes_with_both_books_closed(tmp_path):
    """The coupling in 3D: discharges in m³/s through disk openings (no street width), the level averaged
    over each disk's buffer columns. The sewer feeds the street through H and takes water back through D1;
    the street's mass changes by exactly the net exchange, and SWMM books the same volumes within 0.1 %."""
    case = _write_case(tmp_path, _street_3d(), "steady_exchange.inp")
    summary, run_dir = run_case(case, out=tmp_path / "run", **QUIET)
    c = summary["coupling"]
    up, down = c["nodes"]["H"], c["nodes"]["D1"]
    assert up["volume_to_street_m3"] > 1e-4 and up["volume_to_sewer_m3"] == 0.0
    assert down["volume_to_sewer_m3"] > 1e-4 and down["volume_to_street_m3"] == 0.0
    net = sum(e["volume_to_street_m3"] - e["volume_to_sewer_m3"] for e in c["nodes"].values())
    assert (summary["mass_final_kg"] - summary["mass_initial_kg"]) / 1000.0 == pytest.approx(net, rel=1e-9, abs=1e-12)
    for e in (up, down):
        assert e["books_difference_pct"] < 0.1
    rows = read_exchange_csv(run_dir / "exchange.csv")
    levels = _by_node(rows, "H", "level_surface_m")
    assert np.all(np.abs(levels - 0.08) < 0.03)  # the street's level over the disk, 8 cm to start


def test_a_3d_coupled_manhole_refuses_a_street_width_and_an_opening_that_does_not_face_up():
    def problems(cfg):
        cfg["coupling"]["swmm"] = "steady_exchange.inp"  # the file itself is checked when a run opens it
        with pytest.raises(CaseConfigError) as err:
            validate_config(cfg)
        return err.value.problems

    cfg = _street_3d()
    cfg["coupling"]["manhole"][0]["street_width"] = 1.0
    assert any(p == "coupling.manhole[0].street_width" and "3D" in m for p, m in problems(cfg))
    cfg = _street_3d()
    cfg["open_boundary"][1]["normal"] = [1.0, 0.0, 0.0]
    assert any(p == "coupling.manhole[1].opening" and "facing up" in m for p, m in problems(cfg))
    flat = _steady_case()
    del flat["coupling"]["manhole"][1]["street_width"]
    assert any(p == "coupling.manhole[1].street_width" and "required in 2D" in m for p, m in problems(flat))
