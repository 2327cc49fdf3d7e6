"""Flood maps ([site], [maps], floodsph.output.maps): a still pool maps to its depth, the GeoTIFFs carry the site's
CRS and transform, arrival times follow the dam-break front, the hazard formulas give the hand values, bad input is
refused on the field before any compute, a resumed run keeps the maxima, and maps rebuilt from frames say so."""

from __future__ import annotations

import math

import numpy as np
import pytest

from floodsph.case.build import build_case
from floodsph.case.site import MapGrid, SiteFrame
from floodsph.config.load import load_case_config
from floodsph.config.mapping import LAND_USES
from floodsph.output.hazard import (
    DEBRIS_TABLE,
    arrived,
    debris_factor,
    first_arrival,
    hazard_class,
    hazard_rating,
)
from floodsph.output.map_files import read_maxima_csv
from floodsph.output.maps import MapRecorder
from floodsph.output.summary import read_summary
from floodsph.runner import resume_run, run_case
from floodsph.sampling.columns import ColumnSampler
from floodsph.sampling.surface import free_surface_profile
from floodsph.simulation import Simulation

from cli_runner import run_cli

QUIET = {"progress": False, "log": lambda message: None, "threads": 1}
POOL_DEPTH = 0.1  #: [m]
POOL = f"""
[case]
name = "still-pool"
[domain]
min = [-0.08, -0.08, -0.08]
max = [0.38, 0.38, 0.3]
[particles]
dx = 0.02
[time]
t_end = 0.03
output_interval = 0.015
[[fluid]]
shape = "box"
min = [0.0, 0.0, 0.0]
max = [0.3, 0.3, {POOL_DEPTH}]
[[wall]]
shape = "box"
min = [0.0, 0.0, 0.0]
max = [0.3, 0.3, 0.2]
open_top = true
[site]
crs = "EPSG:27700"
origin = [530000.0, 180000.0, 12.5]
[maps]
interval = 0.005
cell = 0.05
min = [0.0, 0.0]
max = [0.3, 0.3]
"""


@pytest.fixture(scope="module")
def pool_run(tmp_path_factory):
    """A 3D still pool (0.3 × 0.3 m, 0.1 m deep, dx = 0.02 m) run for 0.03 s with maps every 0.005 s."""
    folder = tmp_path_factory.mktemp("pool")
    case = folder / "pool.toml"
    case.write_text(POOL, encoding="utf-8")
    summary, run_dir = run_case(case, out=folder / "run", **QUIET)
    return summary, run_dir


def _read(path):
    import rasterio

    with rasterio.open(path) as ds:
        return ds.read(1), ds.crs, ds.transform, ds.nodata, ds.tags()


def test_still_pool_maps_its_analytical_depth_within_2_mm(pool_run):
    summary, run_dir = pool_run
    depth, _, _, nodata, _ = _read(run_dir / "maps" / "max_depth_m.tif")
    assert depth.shape == (6, 6) and nodata == -9999.0
    # cells 2h = 0.06 m or more from the side walls: the kernel of the surface and the bed sees the floor only
    interior = depth[1:-1, 1:-1]
    assert np.all(np.abs(interior - POOL_DEPTH) < 0.002), interior
    # beside a side wall both the bed and the surface read the wall's kernel too: still within a few mm
    assert np.all(np.abs(depth - POOL_DEPTH) < 0.005), depth
    speed = _read(run_dir / "maps" / "max_speed_ms.tif")[0]
    assert speed.max() < 0.02  # at rest
    hr, classes = _read(run_dir / "maps" / "hazard_rating.tif")[0], _read(run_dir / "maps" / "hazard_class.tif")[0]
    # DF = 0 below 0.25 m (urban): HR = d (v + 0.5), at most the product of the maxima
    assert np.all(hr <= depth * (speed + 0.5) + 1e-6) and np.allclose(hr, 0.5 * depth, atol=0.002)
    assert set(np.unique(classes)) == {1}
    arrival = _read(run_dir / "maps" / "arrival_time_s.tif")[0]
    assert np.all(arrival == -9999.0)  # the pool was there from the start: no water arrived
    m = summary["maps"]
    assert m["wetted_area_m2"] == pytest.approx(0.09) and m["hazard_class_max"] == "Low"
    assert m["samples"] == 7 and m["source"] == "run" and m["crs"] == "EPSG:27700"
    assert m["depth_max_m"] == pytest.approx(POOL_DEPTH, abs=0.005)
    assert sorted(m["files"]) == sorted(f"maps/{s}.{e}" for s in ("max_depth_m", "max_speed_ms",
                                        "max_depth_velocity_m2s", "hazard_rating", "arrival_time_s", "hazard_class")
                                        for e in ("tif", "png"))


def test_geotiffs_round_trip_the_site_crs_and_transform(pool_run):
    from pyproj import CRS

    _, run_dir = pool_run
    for name in ("max_depth_m", "hazard_class", "arrival_time_s"):
        _, crs, transform, _, tags = _read(run_dir / "maps" / f"{name}.tif")
        assert CRS.from_wkt(crs.to_wkt()).equals(CRS.from_user_input("EPSG:27700"))
        # the top-left corner is the window's (x_min, y_max) shifted by the origin; 0.05 m pixels, north up
        assert transform.a == pytest.approx(0.05) and transform.e == pytest.approx(-0.05)
        assert transform.c == pytest.approx(530000.0) and transform.f == pytest.approx(180000.3)
        assert tags["floodsph_source"] == "run" and "sampled during the run every 0.005 s" in tags["floodsph_sampling"]
    manifest = (run_dir / "floodsph-run.json").read_text()
    assert '"maps/max_depth_m.tif"' in manifest and '"maps/state.npz"' in manifest


def test_maps_rebuilt_from_frames_say_they_are_coarser_and_never_replace_the_run_maps(pool_run, tmp_path):
    _, run_dir = pool_run
    code, _, err = run_cli(["maps", run_dir])
    assert code == 2 and "--out" in err  # the run's own maps are finer in time
    code, out, _ = run_cli(["maps", run_dir, "--out", tmp_path / "rebuilt", "--png"])
    assert code == 0 and "coarser in time" in out
    depth, crs, _, _, tags = _read(tmp_path / "rebuilt" / "max_depth_m.tif")
    assert tags["floodsph_source"] == "frames" and "rebuilt from 3 frames" in tags["floodsph_sampling"]
    assert np.all(np.abs(depth[1:-1, 1:-1] - POOL_DEPTH) < 0.002)
    assert (tmp_path / "rebuilt" / "hazard_class.png").stat().st_size > 5_000


def test_column_surface_equals_the_gauges_free_surface_and_the_bed_is_the_floor():
    cfg = load_case_config("dambreak-dry", dx=0.02)
    p = build_case(cfg).particles
    n, h, dx = p.n, cfg.h, cfg.particles.dx
    x = np.linspace(0.01, 0.57, 57)
    z_lo, z_hi = cfg.domain.min[-1] - 2 * h, cfg.domain.max[-1]
    sampler = ColumnSampler(x[:, None], h, 2, (z_lo, z_hi), dx / 4)
    bed = sampler.bed(p.pos[:n], p.mass[:n], p.rho[:n], p.kind[:n])
    eta, u = sampler.water(p.pos[:n], p.mass[:n], p.rho[:n], p.vel[:n], p.kind[:n], bed)
    ref = free_surface_profile(p.pos[:n], p.mass[:n], p.rho[:n], p.kind[:n], h, 2, x, z_lo, z_hi, dx / 4)
    assert np.allclose(eta, ref, rtol=0, atol=1e-12)
    inside = (x > 2 * h) & (x < 0.584 - 2 * h)  # 2h from the side walls, whose kernel lifts the bed beside them
    assert np.all(np.abs(bed[inside]) < 0.05 * dx) and np.all(np.abs(bed) < 0.5 * dx)  # the floor's top at z = 0
    water = x < 0.146 - 2 * h
    # beside the wall the wall's kernel lifts the surface as much as the bed: the depth stays the column's
    assert np.all(np.abs(eta[water] - bed[water] - 0.292) < 0.1 * dx) and np.all(u[water] == 0.0)
    assert np.all(np.isnan(u[x > 0.146 + 2 * h]))  # a dry bed: no fluid in the column


def test_hazard_rating_and_classes_match_hand_values():
    d = np.array([0.0, 0.2, 0.3, 0.5, 0.1, 0.8])
    v = np.array([3.0, 1.0, 1.0, 2.5, 2.5, 0.5])
    # urban: DF 0 up to 0.25 m, 1 beyond it or above 2 m/s (Defra 2008 / FD2321)
    assert np.allclose(hazard_rating(d, v, "urban"), [0.0, 0.3, 1.45, 2.5, 1.3, 1.8])
    assert list(hazard_class(hazard_rating(d, v, "urban"))) == [1, 1, 3, 4, 3, 3]
    assert np.allclose(debris_factor(d, v, "woodland"), [1.0, 0.0, 0.5, 1.0, 1.0, 1.0])
    assert np.allclose(debris_factor(d, v, "pasture"), [0.5, 0.0, 0.0, 0.5, 0.5, 0.5])
    assert np.allclose(hazard_rating([0.5], [0.5], "woodland"), [1.0]) and list(hazard_class([1.0])) == [2]
    assert np.allclose(hazard_rating(d, v, 0.5), np.where(d > 0, d * (v + 0.5) + 0.5, 0.0))
    assert list(hazard_class([0.7499, 0.75, 1.2499, 1.25, 2.0, 2.0001, np.nan])) == [1, 2, 2, 3, 3, 4, 0]
    assert set(DEBRIS_TABLE) == set(LAND_USES)


def test_arrival_counts_a_rise_over_the_initial_depth_not_the_initial_water():
    t = [0.0, 0.1, 0.2, 0.3]
    assert first_arrival(t, [0.02, 0.025, 0.031, 0.05], 0.01) == pytest.approx(0.2)  # a 2 cm wet bed arrives when it rises
    assert math.isnan(first_arrival(t, [0.3, 0.3, 0.3, 0.3], 0.01))  # a pool that stays
    assert first_arrival(t, [0.0, 0.0, 0.011, 0.02], 0.01) == pytest.approx(0.2)
    assert list(arrived([np.nan, 0.02, 0.05], [0.0, 0.0, 0.04], 0.01)) == [False, True, False]


def test_site_frame_shifts_by_the_origin_and_reprojects_points():
    site = SiteFrame("EPSG:27700", [530000.0, 180000.0, 12.5])
    pts = np.array([[1.0, 2.0, 3.0], [-4.0, 0.5, 0.0]])
    assert np.allclose(site.to_site(pts), pts + [530000.0, 180000.0, 12.5])
    assert np.allclose(site.to_case(site.to_site(pts)), pts)
    from pyproj import Transformer

    lonlat = Transformer.from_crs("EPSG:27700", "EPSG:4326", always_xy=True).transform(530010.0, 180020.0)
    assert np.allclose(site.from_crs(np.array([lonlat]), "EPSG:4326"), [[10.0, 20.0]], atol=1e-3)
    grid = MapGrid((0.0, -1.0), 0.5, (4, 2))
    assert site.raster_corner(grid) == (530000.0, 180000.0)
    assert SiteFrame().crs is None and np.allclose(SiteFrame().to_site(pts), pts)


def test_map_grid_covers_the_window_in_whole_cells():
    cfg = load_case_config("dambreak-dry", dx=0.02, overrides=["maps.min=[0.0]", "maps.max=[0.5]", "maps.cell=0.03"])
    grid = MapGrid.from_config(cfg)
    assert grid.shape == (17,) and grid.upper()[0] == pytest.approx(0.51)
    assert np.allclose(grid.axis_centres(0)[:2], [0.015, 0.045])
    default = MapGrid.from_config(load_case_config("dambreak-dry", dx=0.02, overrides=["maps.wet_depth=0.02"]))
    assert default.cell == pytest.approx(0.04) and default.lower == (-0.1,)  # 2 dx over the domain


@pytest.mark.parametrize("setting, field", [
    ('site.crs="not-a-crs"', "site.crs"), ('site.crs="EPSG:4326"', "site.crs"), ("maps.cell=0", "maps.cell"),
    ("maps.cell=-0.1", "maps.cell"), ("maps.wet_depth=0", "maps.wet_depth"), ('maps.debris_factor="city"',
                                                                               "maps.debris_factor"),
    ("maps.debris_factor=-1", "maps.debris_factor"), ("maps.min=[0.0, 0.0]", "maps.min"),
    ("maps.max=[9.0]", "maps.max"), ("maps.cell=1e-8", "maps.cell"), ("maps.interval=-1", "maps.interval"),
])
def test_bad_site_and_map_input_exits_2_naming_the_field_before_any_compute(tmp_path, setting, field):
    sets = [setting] + (['site.origin=[0.0, 0.0]'] if setting.startswith("site.") else [])
    argv = ["run", "dambreak-dry", "--out", tmp_path / "run", "--no-progress"]
    for s in sets:
        argv += ["--set", s]
    code, _, err = run_cli(argv)
    assert code == 2 and f"{field}:" in err, err
    assert not (tmp_path / "run").exists()


def test_a_site_needs_its_origin_and_takes_two_or_three_numbers(tmp_path):
    code, _, err = run_cli(["run", "dambreak-dry", "--set", 'site.crs="EPSG:27700"', "--out", tmp_path / "r"])
    assert code == 2 and "site.origin:" in err
    code, _, err = run_cli(["run", "dambreak-dry", "--set", 'site.crs="EPSG:27700"', "--set", "site.origin=[1.0]",
                            "--out", tmp_path / "r"])
    assert code == 2 and "site.origin:" in err


DAM = {"dx": 0.02, "t_end": 0.1}  # the dry dam break: 253 particles


def test_a_resumed_run_keeps_the_map_maxima(tmp_path):
    sets = ["maps.interval=0.01"]
    run_case("dambreak-dry", out=tmp_path / "whole", overrides=sets, **DAM, **QUIET)
    run_case("dambreak-dry", out=tmp_path / "parts", overrides=sets, dx=0.02, t_end=0.06, **QUIET)
    part = read_maxima_csv(tmp_path / "parts" / "maps" / "maxima.csv")
    resume_run(tmp_path / "parts", t_end=0.1, **QUIET)
    whole = read_maxima_csv(tmp_path / "whole" / "maps" / "maxima.csv")
    resumed = read_maxima_csv(tmp_path / "parts" / "maps" / "maxima.csv")
    for col, values in whole.items():
        assert np.array_equal(values, resumed[col], equal_nan=True), col
    assert np.nansum(part["max_depth_m"]) < np.nansum(resumed["max_depth_m"])  # the front went on after the resume
    assert np.sum(~np.isnan(part["arrival_time_s"])) < np.sum(~np.isnan(resumed["arrival_time_s"]))
    s = read_summary(tmp_path / "parts" / "summary.json")["maps"]
    assert s["samples"] == 11 and s["from_s"] == 0.0 and s["to_s"] == pytest.approx(0.1)


def test_a_resume_without_the_saved_maxima_says_its_maps_start_there(tmp_path):
    run_case("dambreak-dry", out=tmp_path / "run", overrides=["maps.interval=0.01"], dx=0.02, t_end=0.06, **QUIET)
    (tmp_path / "run" / "maps" / "state.npz").unlink()
    lines = []
    resume_run(tmp_path / "run", t_end=0.1, progress=False, log=lines.append, threads=1)
    assert any("maps" in ln and "start again at t = 0.06 s" in ln for ln in lines), lines
    s = read_summary(tmp_path / "run" / "summary.json")["maps"]
    assert s["from_s"] == pytest.approx(0.06) and s["samples"] == 5


def test_dam_break_arrival_times_follow_the_particle_front():
    """Arrival at a station is the first map sample with the depth 1 cm over its initial depth; the front is
    the farthest fluid particle at the same samples. The kernel surface reaches 2h = 2.8 dx beyond the
    particles, so arrival lies between the front's passage 2h before the station and 2h after it, to one
    sampling interval."""
    interval = 0.004
    cfg = load_case_config("dambreak-dry", dx=0.01, t_end=0.2, overrides=[f"maps.interval={interval}", "maps.cell=0.01"])
    case = build_case(cfg)
    maps = MapRecorder("unused", case, log=lambda m: None)
    sim = Simulation(case, threads=1)
    fronts = []
    sim.samples.add(interval, maps.sample)
    sim.samples.add(interval, lambda t, p: fronts.append((t, p.pos[:p.n][p.kind[:p.n] == 0, 0].max())))
    sim.run()
    t, front = np.array(fronts).T
    x = maps.grid.axis_centres(0)
    arrival = maps.state.arrival
    h = cfg.h
    checked = 0
    for xi, ta in zip(x, arrival):
        if not 0.146 + 2 * h < xi < front[-1] - 4 * h:
            continue
        earlier = t[np.argmax(front >= xi - 2 * h)]  # the tip 2h before the station
        later = t[np.argmax(front >= xi + 2 * h)]  # and 2h past it
        assert earlier - 1e-12 <= ta <= later + interval + 1e-12, (xi, ta, earlier, later)
        checked += 1
    assert checked >= 10


def test_a_building_summary_covers_the_wet_cells_of_the_strip_around_its_outline_only():
    """A 10 × 10 grid of 1 m cells, a building on cells [3, 5) × [3, 5), water 0.2 m deep at 1 m/s on every cell
    with x < 4 m and 0.8 m deep on the building's own cells (which lie inside it, not around it): the 1 m strip
    around the outline holds 12 cells, 6 of them wet; none of the building's own cells counts."""
    import shapely

    from floodsph.output.maps import MapState, building_summaries

    grid = MapGrid(lower=(0.0, 0.0), cell=1.0, shape=(10, 10))
    state = MapState(grid.size)
    x, y = grid.centres().T
    inside = (x > 3) & (x < 5) & (y > 3) & (y < 5)
    depth = np.where(x < 4.0, 0.2, 0.0)
    depth[inside] = 0.8
    state.update(1.0, depth, np.where(depth > 0, 1.0, 0.0), 0.01, "urban")
    (name, summary), = building_summaries(state, grid, 0.01, [("b/1", shapely.box(3.0, 3.0, 5.0, 5.0))], 1.0).items()
    assert name == "b/1"
    assert summary["wetted_area_m2"] == 6.0  # the strip's cells with x < 4: x = 2.5 (4 cells) and 3.5 (2 cells)
    assert summary["depth_max_m"] == pytest.approx(0.2)
    hr = 0.2 * (1.0 + 0.5) + float(debris_factor(0.2, 1.0, "urban"))
    assert summary["hazard_class_max"] == hazard_class_name_of(hr)


def hazard_class_name_of(hr: float) -> str:
    from floodsph.output.hazard import hazard_class_name

    return hazard_class_name(int(hazard_class(np.array([hr]))[0]))
