"""The command line end to end, in-process: floodsph.cli.main([...]) with tiny, fast runs."""

from __future__ import annotations

import csv
import json
import re
from pathlib import Path

import h5py
import pytest

from floodsph.cli import EXIT_BAD_INPUT, EXIT_UNSTABLE, main
from floodsph.config.dump import builtin_case_text
from floodsph.config.load import builtin_cases, config_to_toml, load_case_config
from floodsph.output.gauges import point_columns
from floodsph.output.writers import read_pvd

from cli_runner import run_cli

SUMMARY_KEYS = ("particles_max", "steps", "wall_time_s", "particle_steps_per_s", "mass_initial_kg",
                "mass_final_kg", "mass_in_kg", "mass_out_kg")
BENCH_KEYS = ("particles", "steps", "wall_time_s", "particle_steps_per_s", "force_evaluations_per_s", "threads")
#: the quick run: about 500 particles, about 60 steps, frames at t = 0 and t = 0.01 s
QUICK = ["hydrostatic", "--t-end", "0.01", "--dx", "0.02", "--no-progress"]

BAD_CASE = """\
[case]
name = "bad"
[domain]
min = [-0.1, -0.1]
max = [1.1, 1.0]
[particles]
dx = 0.05
{extra}
[time]
t_end = 0.1
output_interval = 0.1
[[fluid]]
shape = "box"
min = [0.0, 0.0]
max = {fluid_max}
"""


pytestmark = pytest.mark.usefixtures("one_numba_thread")


@pytest.fixture(scope="module")
def quick_run(tmp_path_factory) -> tuple[Path, str]:
    """One quick hydrostatic run shared by the tests that inspect a run folder."""
    run_dir = tmp_path_factory.mktemp("cli") / "quick"
    code, out, err = run_cli(["run", *QUICK, "--out", run_dir])
    assert code == 0, err
    return run_dir, out


def test_cases_lists_every_builtin_case(capsys):
    assert main(["cases"]) == 0
    lines = capsys.readouterr().out.splitlines()
    names = [ln.split()[0] for ln in lines if ln.strip()]
    assert names == list(builtin_cases())
    assert {"dambreak-dry", "dambreak-stoker", "dambreak-wetbed", "hydrostatic"} <= set(names)
    for line, (_, description) in zip(lines, builtin_cases().values()):
        assert line.rstrip().endswith(description)


def test_version_prints_the_installed_version():
    from importlib.metadata import version

    import floodsph

    code, out, err = run_cli(["--version"])
    assert code == 0 and err == ""
    assert out.strip() == f"floodsph {version('floodsph')}"
    assert floodsph.__version__ == version("floodsph")


def test_version_falls_back_to_the_package_version(monkeypatch):
    import importlib.metadata

    import floodsph
    from floodsph.cli import installed_version

    def not_installed(name):
        raise importlib.metadata.PackageNotFoundError(name)

    monkeypatch.setattr(importlib.metadata, "version", not_installed)
    assert installed_version() == floodsph.__version__


def _tree(folder: Path) -> dict[str, bytes | None]:
    """Every path under ``folder`` with its bytes (None for a folder)."""
    return {str(p.relative_to(folder)): (p.read_bytes() if p.is_file() else None) for p in sorted(folder.rglob("*"))}


@pytest.mark.parametrize("name", list(builtin_cases()))
def test_dumped_case_is_the_shipped_file_and_loads_to_the_same_config(tmp_path, name):
    target = tmp_path / "edit" / f"my-{name}.toml"  # its missing folder is created
    code, out, err = run_cli(["cases", "--dump", name, target])
    assert code == 0, err
    shipped = builtin_cases()[name][0]
    assert target.read_bytes() == shipped.read_bytes()  # verbatim: every comment is kept
    assert any(line.lstrip().startswith("#") for line in target.read_text(encoding="utf-8").splitlines())
    assert str(target) in out
    dumped, builtin = load_case_config(target), load_case_config(name)
    shipped_dir, dumped_dir = shipped.parent.resolve(), target.parent.resolve()
    if builtin.coupling is not None:  # a coupled case's network is written beside it, at its relative path
        rel = Path(builtin.coupling.swmm).relative_to(shipped_dir)
        assert Path(dumped.coupling.swmm) == dumped_dir / rel
        assert Path(dumped.coupling.swmm).read_bytes() == Path(builtin.coupling.swmm).read_bytes()
        dumped.coupling.swmm = builtin.coupling.swmm
    for section in ("wall", "fluid"):  # and so are the data files of its walls and fluid blocks
        for mine, theirs in zip(getattr(dumped, section), getattr(builtin, section)):
            for field in ("file", "raster"):
                if isinstance(getattr(theirs, field, None), str):
                    rel = Path(getattr(theirs, field)).relative_to(shipped_dir)
                    assert Path(getattr(mine, field)) == dumped_dir / rel
                    assert (dumped_dir / rel).read_bytes() == Path(getattr(theirs, field)).read_bytes()
                    setattr(mine, field, getattr(theirs, field))
    assert dumped == builtin


def test_dump_without_file_prints_the_shipped_file(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    code, out, err = run_cli(["cases", "--dump", "jet-tank"])
    assert code == 0 and err == ""
    assert out == builtin_cases()["jet-tank"][0].read_text(encoding="utf-8")
    assert out.startswith("#")
    assert list(tmp_path.iterdir()) == []
    (tmp_path / "jet.toml").write_text(out, encoding="utf-8")
    assert load_case_config(tmp_path / "jet.toml") == load_case_config("jet-tank")


@pytest.mark.parametrize(
    "argv, words",
    [
        (["cases", "--dump", "no-such-case", "new.toml"], ["'no-such-case' is not a built-in case", "hydrostatic"]),
        (["cases", "--dump", "no-such-case"], ["'no-such-case' is not a built-in case"]),
        (["cases", "--dump", "hydrostatic", "taken.toml"], ["already exists", "never overwrites", "'taken-2.toml'"]),
        (["cases", "--dump", "inside", "folder"], ["'inside' is not a built-in case"]),
        (["cases", "--dump", "hydrostatic", "taken.toml/new.toml"], ["'taken.toml' is a file, not a folder"]),
        (["cases", "--dump", "hydrostatic", "taken.toml/sub/new.toml"], ["'taken.toml' is a file, not a folder"]),
        (["cases", "new.toml"], ["only written with --dump NAME"]),
    ],
)
def test_dump_refusals_exit_2_and_touch_nothing(tmp_path, monkeypatch, argv, words):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "taken.toml").write_text("# mine\n", encoding="utf-8")
    (tmp_path / "folder").mkdir()
    (tmp_path / "folder" / "inside.txt").write_text("mine", encoding="utf-8")
    before = _tree(tmp_path)
    code, out, err = run_cli(argv)
    assert code == EXIT_BAD_INPUT
    assert out == ""
    assert err.startswith("error: ") and len(err.strip().splitlines()) == 1
    assert "Traceback" not in err
    for word in words:
        assert word in err
    assert _tree(tmp_path) == before


@pytest.mark.parametrize("target", ["folder", "folder/", "new/"])
def test_dump_into_a_folder_writes_the_case_there_under_its_name_and_refuses_to_overwrite_it(tmp_path, target):
    (tmp_path / "folder").mkdir()
    code, _, err = run_cli(["cases", "--dump", "hydrostatic", f"{tmp_path}/{target}"])
    written = tmp_path / target.rstrip("/") / "hydrostatic.toml"
    assert code == 0, err
    assert written.read_text(encoding="utf-8") == builtin_case_text("hydrostatic")
    code, _, err = run_cli(["cases", "--dump", "hydrostatic", f"{tmp_path}/{target}"])
    assert code == EXIT_BAD_INPUT and "already exists" in err and "hydrostatic-2.toml" in err


def test_dump_refuses_a_dangling_link(tmp_path):
    link = tmp_path / "link.toml"
    link.symlink_to(tmp_path / "nowhere.toml")
    code, _, err = run_cli(["cases", "--dump", "hydrostatic", link])
    assert code == EXIT_BAD_INPUT and "already exists" in err
    assert not (tmp_path / "nowhere.toml").exists() and link.is_symlink()


@pytest.mark.parametrize(
    "extra, fluid_max, path, words",
    [
        ("[physics]\nviscosty = 0.1", "[0.4, 0.3]", "physics.viscosty", "unknown field"),
        ("[physics]\nalpha = \"0.1\"", "[0.4, 0.3]", "physics.alpha", "expected a number"),
        ("", "[0.4, \"high\"]", "fluid[0].max[1]", "expected a number"),
    ],
    ids=["unknown-key", "string-for-number", "wrong-type-in-union"],
)
def test_run_bad_case_file_exits_2_with_field_path(tmp_path, capsys, extra, fluid_max, path, words):
    case = tmp_path / "bad.toml"
    case.write_text(BAD_CASE.format(extra=extra, fluid_max=fluid_max))
    code = main(["run", str(case), "--out", str(tmp_path / "out"), "--no-progress"])
    captured = capsys.readouterr()
    assert code == EXIT_BAD_INPUT
    assert path in captured.err and words in captured.err, captured.err
    assert "Traceback" not in captured.err
    assert not (tmp_path / "out").exists()  # rejected before anything is written


def test_run_unknown_case_name_exits_2(tmp_path, capsys):
    assert main(["run", "no-such-case", "--out", str(tmp_path / "out")]) == EXIT_BAD_INPUT
    err = capsys.readouterr().err
    assert "no-such-case" in err and "hydrostatic" in err and "Traceback" not in err


def test_run_writes_the_whole_run_folder(quick_run):
    run_dir, out = quick_run
    assert f"run folder: {run_dir}" in out
    assert (run_dir / "config.toml").is_file()

    frames = sorted((run_dir / "frames").glob("frame_*.h5"))
    assert [f.name for f in frames] == ["frame_00000.h5", "frame_00001.h5"]
    with h5py.File(frames[-1], "r") as f:
        assert f.attrs["time"] == pytest.approx(0.01)
        assert f.attrs["index"] == 1
        for name in ("position", "velocity", "density", "pressure", "mass", "kind", "id"):
            assert f[name].shape[0] == f.attrs["n"]

    vtus = sorted((run_dir / "vtk").glob("*.vtu"))
    assert [v.name for v in vtus] == ["frame_00000.vtu", "frame_00001.vtu"]
    pvd = read_pvd(run_dir / "frames.pvd")
    assert [file for _, file in pvd] == ["vtk/frame_00000.vtu", "vtk/frame_00001.vtu"]
    assert [t for t, _ in pvd] == pytest.approx([0.0, 0.01])
    assert all((run_dir / file).is_file() for _, file in pvd)

    cfg = load_case_config("hydrostatic", dx=0.02, t_end=0.01)
    gauges = {p.stem: p for p in (run_dir / "gauges").glob("*.csv")}
    assert set(gauges) == {g.name for g in cfg.gauge}
    for g in cfg.gauge:
        lines = gauges[g.name].read_text().splitlines()
        assert lines[0].startswith(f"# floodsph gauge {g.name}:")
        header = ["time_s", "eta_m"] if g.kind == "surface" else point_columns(g.quantities, 2)
        rows = list(csv.reader(lines[1:]))
        assert rows[0] == header and len(rows) == 1 + len(frames)
        assert [float(r[0]) for r in rows[1:]] == pytest.approx([0.0, 0.01])

    summary = json.loads((run_dir / "summary.json").read_text())
    for key in SUMMARY_KEYS:
        assert key in summary, key
    assert summary["status"] == "completed"
    assert summary["particles_max"] == summary["particles_fluid"] + summary["particles_wall"] > 0
    assert summary["steps"] > 0 and summary["frames"] == 2
    assert summary["mass_final_kg"] == summary["mass_initial_kg"]
    assert summary["mass_in_kg"] == 0.0 and summary["mass_out_kg"] == 0.0


def test_the_written_config_is_a_load_write_fixed_point_and_runs_again(quick_run, tmp_path):
    run_dir, _ = quick_run
    text = (run_dir / "config.toml").read_text()
    cfg = load_case_config(run_dir / "config.toml")
    assert config_to_toml(cfg) == text  # the written file is a fixed point of load → write
    original = load_case_config("hydrostatic", dx=0.02, t_end=0.01)
    for j, wall in enumerate(original.wall):  # config.toml spells out the default wall layers
        wall.layers = original.wall_layers(j)
    assert cfg.model_dump() == original.model_dump()
    code, _, err = run_cli(["run", run_dir / "config.toml", "--t-end", "0.002", "--no-progress",
                            "--out", tmp_path / "again"])
    assert code == 0, err
    assert (tmp_path / "again" / "frames" / "frame_00001.h5").is_file()


def test_set_override_reaches_the_written_config(tmp_path):
    code, _, err = run_cli(["run", "hydrostatic", "--t-end", "0.001", "--dx", "0.02", "--no-progress",
                            "--set", "physics.alpha=0.05", "--out", tmp_path / "r"])
    assert code == 0, err
    text = (tmp_path / "r" / "config.toml").read_text()
    assert re.search(r"^alpha = 0\.05$", text, re.M), text
    assert load_case_config(tmp_path / "r" / "config.toml").physics.alpha == 0.05


def _csv_rows(path: Path) -> list[str]:
    lines = path.read_text().splitlines()
    assert lines[0].startswith("# floodsph free-surface profile") and lines[1] == "x_m,eta_m"
    return [ln for ln in lines[2:] if ln]


def test_profile_writes_a_csv_at_the_still_water_depth_and_a_png(quick_run, tmp_path, capsys):
    run_dir, _ = quick_run
    csv_path, png_path = tmp_path / "f.csv", tmp_path / "f.png"
    code = main(["profile", str(run_dir), "--time", "0.01", "--csv", str(csv_path), "--png", str(png_path)])
    assert code == 0, capsys.readouterr().err
    rows = _csv_rows(csv_path)
    assert len(rows) == 1000
    depth = load_case_config(run_dir / "config.toml").fluid[0].max[-1]
    eta = [float(r.split(",")[1]) for r in rows]
    assert sum(abs(e - depth) < 0.02 for e in eta) > 900  # still water
    assert png_path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

    code = main(["profile", str(run_dir), "--time", "0", "--n", "50", "--csv", str(tmp_path / "g.csv")])
    assert code == 0
    assert len(_csv_rows(tmp_path / "g.csv")) == 50


def test_profile_at_a_time_without_frame_exits_2(quick_run, tmp_path, capsys):
    run_dir, _ = quick_run
    code = main(["profile", str(run_dir), "--time", "0.005", "--csv", str(tmp_path / "x.csv")])
    err = capsys.readouterr().err
    assert code == EXIT_BAD_INPUT
    assert "0.005" in err and "available: 0, 0.01 s" in err, err
    assert "Traceback" not in err
    assert not (tmp_path / "x.csv").exists()


def test_bench_writes_a_json_with_every_key_and_the_requested_size(tmp_path, capsys):
    path = tmp_path / "b.json"
    assert main(["bench", "--particles", "3000", "--steps", "5", "--json", str(path)]) == 0
    out = capsys.readouterr().out
    assert "particle-steps/s" in out
    result = json.loads(path.read_text())
    for key in BENCH_KEYS:
        assert key in result, key
    assert result["steps"] == 5
    assert abs(result["particles"] - 3000) <= 0.05 * 3000
    assert result["wall_time_s"] > 0 and result["particle_steps_per_s"] > 0
    assert result["force_evaluations_per_s"] == pytest.approx(2 * result["particle_steps_per_s"])
    assert result["threads"] >= 1
    from floodsph.bench import scaled_case
    from floodsph.particles import KIND_FLUID

    p = scaled_case(3000).particles  # the dry dam break has no open boundary: the mix stays as built
    assert result["fluid_fraction"] == pytest.approx(p.count(KIND_FLUID) / p.n)
    assert result["fluid_particle_steps_per_s"] == pytest.approx(result["fluid_fraction"]
                                                                 * result["particle_steps_per_s"])


def test_unstable_run_exits_3_and_keeps_frames(tmp_path):
    """The water is thrown upwards at 15 m/s and leaves the domain through its top (z = 0.7 m in
    the built-in case, reached at t ≈ 0.024 s, after about 220 steps and 5 frames)."""
    run_dir = tmp_path / "unstable"
    code, _, err = run_cli(["run", "hydrostatic", "--dx", "0.02", "--t-end", "0.1", "--no-progress",
                            "--set", "fluid.0.velocity=[0.0, 15.0]", "--set", "time.output_interval=0.005",
                            "--out", run_dir])
    assert code == EXIT_UNSTABLE
    assert "Traceback" not in err
    assert "unstable" in err and "position outside the domain" in err, err
    assert re.search(r"fluid particle id \d+ at \([-\d.e]+, [-\d.e]+\) m", err), err

    summary = json.loads((run_dir / "summary.json").read_text())
    assert summary["status"] == "unstable"
    assert "position outside the domain" in summary["message"]
    instability = summary["instability"]
    assert instability["problem"] == "position outside the domain"
    assert 0.01 < instability["time_s"] < 0.1
    assert len(instability["examples"][0]["position_m"]) == 2

    frames = sorted(p.name for p in (run_dir / "frames").glob("frame_*.h5"))
    assert len(frames) == summary["frames"] >= 3  # t = 0, 0.005, 0.01 s at least
    assert frames == [f"frame_{i:05d}.h5" for i in range(len(frames))]
    assert len(read_pvd(run_dir / "frames.pvd")) == len(frames)
    for g in load_case_config(run_dir / "config.toml").gauge:  # gauges recorded up to the failure
        rows = (run_dir / "gauges" / f"{g.name}.csv").read_text().splitlines()[2:]
        assert len(rows) == len(frames)


def test_bench_scaling_reports_each_size_as_the_median_of_rounds_of_the_same_steps(tmp_path, capsys):
    """Every round of a size times the same steps of the same case (the same simulated time as one
    bench of that size), and its row is the median round, with all rounds and their spread."""
    from floodsph.bench import run_bench, run_scaling, write_scaling

    rows = run_scaling(sizes=(2000, 4000), particle_steps=4e4, repeats=3)
    assert [r["steps"] for r in rows] == [20, 10]
    for size, r in zip((2000, 4000), rows):
        rates = r["rounds_particle_steps_per_s"]
        assert len(rates) == 3
        assert r["particle_steps_per_s"] == sorted(rates)[1]
        assert r["round_spread"] == pytest.approx(max(rates) / min(rates) - 1.0)
        assert r["wall_per_step_s"] == pytest.approx(r["wall_time_s"] / r["steps"])
        single = run_bench(size, r["steps"])
        assert single["particles"] == r["particles"] and single["dx_m"] == r["dx_m"]
        assert single["simulated_time_s"] == r["simulated_time_s"]
    csv, png = tmp_path / "s.csv", tmp_path / "s.png"
    write_scaling(rows, csv, png)
    header, *lines = [line for line in csv.read_text().splitlines() if not line.startswith("#")]
    cols = header.split(",")
    assert len(lines) == 2 and {"rounds", "round_spread", "lowest_round_particle_steps_per_s"} <= set(cols)
    assert [int(line.split(",")[cols.index("rounds")]) for line in lines] == [3, 3]
    assert png.stat().st_size > 0
    with pytest.raises(ValueError, match="repeats"):
        run_scaling(sizes=(2000,), repeats=0)
