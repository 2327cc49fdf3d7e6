"""Wall loads ([[force]]) and pressure sensors ([[gauge]] kind = "pressure_sensor"): still water, a jet, the books."""

from __future__ import annotations

import json

import numpy as np
import pytest

from floodsph.config.errors import CaseConfigError
from floodsph.config.load import validate_config
from floodsph.output.forces import FORCE_COLUMNS
from floodsph.output.gauges import read_gauge_csv
from floodsph.runner import resume_run, run_case
from floodsph.sampling.wall_sensor import face_points

RHO, G = 1000.0, 9.81


def _tank(dim: int, dx: float, depth: float, condition: str, t_end: float = 0.6) -> dict:
    """Still water ``depth`` deep beside a block that stands for the tank's right side (2D: x–z; 3D: 0.1 m
    wide in y). The block is listed first and reaches through the floor band (and in 3D the side walls'),
    so the wall particles of the corners where the water meets it are the block's: its load is then the
    whole load on the side, ½ ρ g H² (per metre, or times the width)."""
    layers = 3 * dx
    if dim == 2:
        lo, hi = [0.0, 0.0], [0.3, 0.3]
        block = {"min": [0.2, -layers], "max": [0.3 + layers, 0.3]}
        water = {"min": [0.0, 0.0], "max": [0.2, depth]}
        sensors = [{"position": [0.1, 0.0], "normal": [0.0, 1.0]}, {"position": [0.2, depth / 2], "normal": [-1.0, 0.0],
                                                                     "sample_rate": 100.0}]
        moment_point = [0.2, 0.0]
    else:
        lo, hi = [0.0, 0.0, 0.0], [0.3, 0.1, 0.3]
        block = {"min": [0.2, -layers, -layers], "max": [0.3 + layers, 0.1 + layers, 0.3]}
        water = {"min": [0.0, 0.0, 0.0], "max": [0.2, 0.1, depth]}
        sensors = [{"position": [0.1, 0.05, 0.0], "normal": [0.0, 0.0, 1.0], "diameter": 0.04},
                   {"position": [0.2, 0.05, depth / 2], "normal": [-1.0, 0.0, 0.0], "sample_rate": 100.0}]
        moment_point = [0.2, 0.05, 0.0]
    pad = layers + dx
    return {
        "case": {"name": f"tank-load-{dim}d"},
        "domain": {"min": [c - pad for c in lo], "max": [c + pad for c in hi]},
        "particles": {"dx": dx}, "walls": {"condition": condition}, "physics": {"alpha": 0.02},
        "time": {"t_end": t_end, "output_interval": t_end / 2, "gauge_interval": 0.005},
        "fluid": [{"shape": "box", **water, "hydrostatic": True}],
        "wall": [{"shape": "block", "name": "side", **block},
                 {"shape": "box", "name": "tank", "min": lo, "max": hi}],
        "force": [{"name": "side", "walls": ["side"], "moment_point": moment_point},
                  {"name": "all", "walls": ["tank", "side"]}],
        "gauge": [{"kind": "pressure_sensor", "name": n, **s} for n, s in zip(("bed", "side"), sensors)],
    }


def _late_mean(path, t_from: float) -> dict[str, float]:
    _, cols = read_gauge_csv(path)
    late = cols["time_s"] >= t_from
    return {k: float(v[late].mean()) for k, v in cols.items()}


def _run(tmp_path, case: dict, name: str = "run"):
    cfg = validate_config(case)
    summary, run_dir = run_case_config(cfg, tmp_path / name)
    return summary, run_dir


def run_case_config(cfg, out):
    path = out.with_suffix(".toml")
    from floodsph.config.load import config_to_toml

    path.write_text(config_to_toml(cfg), encoding="utf-8")
    return run_case(path, out=out, progress=False, log=lambda m: None, threads=1)


@pytest.mark.long
@pytest.mark.parametrize("dim, dx, condition", [(2, 0.01, "mdbc"), (2, 0.01, "dbc"), (3, 0.02, "dbc"),
                                                (3, 0.02, "mdbc")])
def test_still_water_loads_a_tank_side_with_half_rho_g_h_squared_and_its_bed_with_its_weight(tmp_path, dim, dx,
                                                                                              condition):
    """Still water H = 0.2 m deep: over t ∈ [0.3, 0.6] s the load on the side is ½ ρ g H² (× the width
    B = 0.1 m in 3D) within 2 % and its moment about the side's foot ½ ρ g H² · H/3 within 2 %; the
    load on every wall together is the water's weight, down, within 0.1 % (in still water the walls
    hold it all), with no horizontal resultant; the pressure sensors on the bed and on the side read
    ρ g depth within 2 %, and the side one, at 100 Hz, is sampled at the end of the first step at or
    after each multiple of 10 ms."""
    depth = 0.2
    width = 1.0 if dim == 2 else 0.1
    summary, run_dir = _run(tmp_path, _tank(dim, dx, depth, condition))
    side = _late_mean(run_dir / "forces" / "side.csv", 0.3)
    total = _late_mean(run_dir / "forces" / "all.csv", 0.3)
    f_side = 0.5 * RHO * G * depth**2 * width
    assert side["fx_n"] == pytest.approx(f_side, rel=0.02)
    assert side["my_nm"] == pytest.approx(f_side * depth / 3.0, rel=0.02)
    weight = RHO * G * depth * 0.2 * width
    assert total["fz_n"] == pytest.approx(-weight, rel=1e-3)
    assert abs(total["fx_n"]) < 1e-3 * weight
    assert _late_mean(run_dir / "gauges" / "bed.csv", 0.3)["pressure_pa"] == pytest.approx(RHO * G * depth, rel=0.02)
    side_p = read_gauge_csv(run_dir / "gauges" / "side.csv")[1]
    assert side_p["pressure_pa"][side_p["time_s"] >= 0.3].mean() == pytest.approx(RHO * G * depth / 2, rel=0.02)
    late_by = side_p["time_s"] - 0.01 * np.arange(61)  # each sample at the end of the first step at or after k/100 s
    assert len(late_by) == 61 and late_by.min() >= -1e-12 and late_by.max() < 1e-3
    assert read_gauge_csv(run_dir / "forces" / "side.csv")[1].keys() == set(FORCE_COLUMNS[dim])
    peaks = summary["forces"]["side"]
    assert peaks["samples"] == 121 and peaks["fx_n"]["max"] >= side["fx_n"] >= peaks["fx_n"]["min"]


def _jet(dx: float = 0.005, t_end: float = 1.0) -> dict:
    """A free jet b = 0.05 m wide at U = 1 m/s, without gravity, onto a plate 0.15 m downstream that spans
    the domain, so that the two sheets it turns into leave the run parallel to the plate."""
    return {
        "case": {"name": "jet-on-a-plate"},
        "domain": {"min": [-0.1, -0.25], "max": [0.5, 0.25], "on_exit": "remove"},
        "particles": {"dx": dx}, "physics": {"alpha": 0.02, "gravity": [0.0, 0.0], "c0": 15.0},
        "time": {"t_end": t_end, "output_interval": 0.25, "gauge_interval": 0.005},
        "fluid": [{"shape": "box", "min": [0.0, -0.025], "max": [0.1, 0.025], "velocity": [1.0, 0.0]}],
        "wall": [{"shape": "block", "name": "plate", "min": [0.15, -0.25], "max": [0.2, 0.25]}],
        "open_boundary": [{"name": "jet", "kind": "inlet", "start": [0.0, -0.025], "end": [0.0, 0.025],
                           "normal": [1.0, 0.0], "velocity": {"mode": "imposed", "value": [1.0, 0.0]},
                           "density": {"mode": "imposed"}}],
        "force": [{"name": "plate", "walls": ["plate"]}],
    }


@pytest.mark.long
def test_a_steady_jet_pushes_a_plate_with_its_momentum_flux_rho_q_u(tmp_path):
    """The jet's momentum flux ρ Q U = ρ b U² = 50 N/m, all turned parallel to the plate, is the plate's
    load: its mean over t ∈ [0.5, 1] s within 5 % (measured −3.4 % at dx = 5 mm: the sheets leave with
    a little forward speed), and no net load along the plate (the flow is symmetric)."""
    _, run_dir = _run(tmp_path, _jet())
    load = _late_mean(run_dir / "forces" / "plate.csv", 0.5)
    assert load["fx_n"] == pytest.approx(RHO * 0.05 * 1.0**2, rel=0.05)
    assert abs(load["fz_n"]) < 0.01 * load["fx_n"]


def test_forces_resume_carries_on_the_rows_of_the_run_that_stopped(tmp_path):
    """A run resumed from its middle frame writes the same force rows after it as one that never stopped,
    and keeps those before it."""
    case = _tank(2, 0.02, 0.1, "dbc", t_end=0.1)
    whole = _run(tmp_path, case, "whole")[1]
    half = validate_config({**case, "time": {**case["time"], "t_end": 0.05}})
    part = run_case_config(half, tmp_path / "part")[1]
    resume_run(part, t_end=0.1, progress=False, log=lambda m: None, threads=1)
    a = read_gauge_csv(whole / "forces" / "side.csv")[1]
    b = read_gauge_csv(part / "forces" / "side.csv")[1]
    np.testing.assert_array_equal(a["time_s"], b["time_s"])
    np.testing.assert_allclose(b["fx_n"], a["fx_n"], rtol=1e-9)
    assert json.loads((part / "summary.json").read_text())["forces"]["side"]["samples"] == len(a["time_s"])


@pytest.mark.parametrize("change, field, words", [
    ({"force": [{"name": "f", "walls": ["nope"]}]}, "force[0].walls[0]", "not the name of a [[wall]]"),
    ({"force": [{"name": "f", "walls": ["side"], "moment_point": [0.0, 0.0, 0.0]}]}, "force[0].moment_point",
     "expected 2"),
    ({"force": [{"name": "f", "walls": ["side", "side"]}]}, "force[0].walls", "twice"),
    ({"wall_names": ["a", "a"]}, "wall[1].name", "duplicate name"),
    ({"gauge": [{"kind": "pressure_sensor", "name": "s", "position": [0.1, 0.0], "normal": [0.0, 0.0]}]},
     "gauge[0].normal", "zero vector"),
    ({"gauge": [{"kind": "pressure_sensor", "name": "s", "position": [0.1, 0.0], "normal": [0.0, 1.0],
                 "diameter": -0.01}]}, "gauge[0].diameter", ""),
    ({"gauge": [{"kind": "pressure_sensor", "name": "s", "position": [9.0, 0.0], "normal": [0.0, 1.0]}]},
     "gauge[0].position", "outside the domain"),
])
def test_bad_force_and_sensor_entries_are_refused_on_their_field(change, field, words):
    case = _tank(2, 0.02, 0.1, "dbc")
    if "wall_names" in change:
        for w, name in zip(case["wall"], change.pop("wall_names")):
            w["name"] = name
        case["force"] = []
    case.update(change)
    with pytest.raises(CaseConfigError) as err:
        validate_config(case)
    assert any(p.startswith(field) and words in m for p, m in err.value.problems), err.value.problems


def test_a_sensing_face_is_covered_by_points_spaced_a_quarter_spacing_apart_on_the_face():
    """2D: points on the segment perpendicular to the normal, centred, spanning the length; 3D: points in
    the disk of the diameter, in the plane of the face, their centroid at the centre, each standing for a
    cell of the lattice, which together make up the disk's area within 5 %."""
    pts = face_points([0.2, 0.1], [-1.0, 0.0], 0.02, 0.01)
    assert len(pts) == 8 and np.allclose(pts[:, 0], 0.2) and pts[:, 1].mean() == pytest.approx(0.1)
    assert pts[:, 1].max() - pts[:, 1].min() == pytest.approx(0.02 * 7 / 8)
    disk = face_points([0.5, 0.5, 0.2], [0.0, 0.0, 1.0], 0.04, 0.02)
    assert np.allclose(disk[:, 2], 0.2) and np.allclose(disk[:, :2].mean(axis=0), 0.5)
    assert np.hypot(disk[:, 0] - 0.5, disk[:, 1] - 0.5).max() <= 0.02
    assert len(disk) * (0.04 / 8) ** 2 == pytest.approx(np.pi * 0.02**2, rel=0.05)
