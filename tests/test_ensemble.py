"""`floodsph validate --ensemble N`: members differ by their perturbation only, the median is judged and the band
reported, a second invocation reruns nothing, a missing member is named and the rest scored, the flags are
checked before anything runs, and without --ensemble the output keeps its form."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pytest

from floodsph.config.load import load_case_config
from floodsph.validation.cli import score_problem
from floodsph.validation.ensemble import (
    EnsembleStats,
    combine_metrics,
    combine_panels,
    default_perturbation,
    member_values,
    parse_perturb,
    reference_in_band,
)
from floodsph.validation.problems import PROBLEMS
from floodsph.validation.results import JSON_ENSEMBLE_KEYS, JSON_METRIC_KEYS, Metric, Panel

from cli_runner import run_cli

pytestmark = pytest.mark.usefixtures("one_numba_thread")

#: the dry dam break at its coarsest useful Δl, to just past the scored window T ≤ 2.5 (t ≈ 0.216 s)
DRY = ["dambreak-dry", "--dx", "0.025", "--set", "time.t_end=0.25", "--no-progress"]


# --------------------------------------------------------------------------- synthetic numbers


def test_default_perturbation_keeps_member_0_and_steps_the_fourth_significant_digit_either_way():
    assert default_perturbation(0.2, 5) == [0.2, 0.1999, 0.2001, 0.1998, 0.2002]
    assert default_perturbation(0.25, 3) == [0.25, 0.2499, 0.2501]
    assert default_perturbation(1.5, 2) == [1.5, 1.499]
    values = default_perturbation(0.2, 12)
    assert len(set(values)) == 12 and max(abs(v - 0.2) for v in values) == pytest.approx(6e-4)


def test_default_members_perturb_the_courant_number_the_problem_runs_with():
    dry = PROBLEMS["dambreak-dry"]
    assert member_values(dry, 3, {}) == [{"time.cfl": 0.2}, {"time.cfl": 0.1999}, {"time.cfl": 0.2001}]
    assert member_values(dry, 2, {}, overrides=["time.cfl=0.3"]) == [{"time.cfl": 0.3}, {"time.cfl": 0.2999}]
    assert member_values(dry, 2, {"physics.alpha": [0.1, 0.2]}) == [{"physics.alpha": 0.1}, {"physics.alpha": 0.2}]


def test_a_problem_of_several_runs_gets_each_run_per_member_with_its_own_overrides_and_the_perturbation():
    from floodsph.validation.ensemble import ensemble_spec

    rig = PROBLEMS["rubinato-manhole"]
    spec = ensemble_spec(rig, [{"time.cfl": 0.2}, {"time.cfl": 0.1999}])
    assert [m.id for m in spec.members] == [f"member-{i}/{t.name}" for i in range(2) for t in rig.members]
    first, test = spec.members[0], rig.members[0]
    assert first.overrides()[-1] == "time.cfl=0.2" and spec.members[len(rig.members)].values["time.cfl"] == 0.1999
    assert [o.replace(" ", "") for o in first.overrides()[:-1]] == [o.replace(" ", "") for o in test.overrides]
    assert spec.sets == list(rig.overrides)


def test_ensemble_stats_are_the_median_min_max_of_the_values_in_member_order_with_nan_ranked_worst():
    s = EnsembleStats.of([3.0, 1.0, 2.0])
    assert s.to_json() == {"members": 3, "median": 2.0, "min": 1.0, "max": 3.0, "values": [3.0, 1.0, 2.0]}
    assert tuple(s.to_json()) == JSON_ENSEMBLE_KEYS
    assert EnsembleStats.of([4.0, 1.0, 2.0, 3.0]).median == 2.5
    one_nan = EnsembleStats.of([1.0, math.nan, 2.0]).to_json()  # a member without a value counts as +∞
    assert one_nan == {"members": 3, "median": 2.0, "min": 1.0, "max": None, "values": [1.0, None, 2.0]}
    assert EnsembleStats.of([math.nan, math.nan, 1.0]).to_json()["median"] is None


def test_reference_is_inside_the_band_where_min_le_reference_le_max_of_the_members():
    members = [np.array([-1.0, 1.0, 3.0, 5.0, 0.0]), np.array([1.0, 2.0, 2.5, 4.0, np.nan])]
    # band [-1, 1], [1, 2], [2.5, 3], [4, 5], [0, 0]: 0 and 1 inside (edges count), 2 and 3 not, the NaN reference
    # point not counted
    assert reference_in_band([0.0, 1.0, 2.0, 3.0, np.nan], members) == (2, 4)
    assert reference_in_band(0.2, [0.1, 0.3, 0.25]) == (1, 1)
    assert reference_in_band(0.2, [0.25, 0.3]) == (0, 1)
    assert reference_in_band([1.0, 2.0], [[1.0], [1.0, 2.0]]) is None  # not comparable point by point
    assert reference_in_band([1.0], [None, [1.0]]) is None


def _metric(judged: float, mpe: float | None = None, tol: float | None = 5.0, **kw) -> Metric:
    from floodsph.analysis.metrics import judge

    return Metric("ref / SPH", 1.0, rmse_m=0.01 * judged, mpe_pct=judged if mpe is None else mpe,
                  tolerance_mpe_pct=tol, passed=judge(judged, tol), judged_value=None if mpe is None else judged, **kw)


def test_the_target_is_judged_on_the_median_not_on_any_one_member():
    (m,) = combine_metrics(["a", "b", "c"], [[_metric(4.0)], [_metric(6.0)], [_metric(4.5)]])
    assert m.passed is True and m.mpe_pct == 4.5 and m.rmse_m == pytest.approx(0.045)
    assert m.to_json()["ensemble"] == {"members": 3, "median": 4.5, "min": 4.0, "max": 6.0, "values": [4.0, 6.0, 4.5]}
    (m,) = combine_metrics(["a", "b", "c"], [[_metric(6.0)], [_metric(4.0)], [_metric(5.5)]])
    assert m.passed is False and m.ensemble.median == 5.5
    # a judged number other than the MPE (the surge front's max error) is what the ensemble holds and judges
    (m,) = combine_metrics(["a", "b"], [[_metric(6.0, mpe=1.0)], [_metric(7.0, mpe=2.0)]])
    assert m.passed is False and m.ensemble.values == (6.0, 7.0) and m.mpe_pct == 1.5 and m.judged_value == 6.5
    # a member that lacks the metric counts as +∞: with two of three lacking it, the median fails
    (m,) = combine_metrics(["a", "b", "c"], [[_metric(1.0)], [], []])
    assert m.passed is False and m.to_json()["ensemble"]["values"] == [1.0, None, None]


def test_a_report_only_metric_gets_no_ensemble_entry_in_the_json():
    (m,) = combine_metrics(["a", "b"], [[_metric(4.0, tol=None)], [_metric(6.0, tol=None)]])
    assert m.passed is None and m.ensemble.median == 5.0
    assert tuple(m.to_json()) == JSON_METRIC_KEYS


def test_combined_metric_reports_the_reference_inside_the_members_band():
    members = [[_metric(4.0, expected=np.array([1.0, 2.0]), scored=np.array([0.9, 2.2]))],
               [_metric(4.0, expected=np.array([1.0, 2.0]), scored=np.array([1.1, 2.1]))]]
    (m,) = combine_metrics(["a", "b"], members)
    assert m.in_band == (1, 2)  # 1.0 ∈ [0.9, 1.1]; 2.0 ∉ [2.1, 2.2]


def test_figures_keep_a_reference_once_and_shade_the_min_max_of_the_members_curves():
    x = np.linspace(0.0, 1.0, 5)
    ref = {"x": x, "y": np.ones(5), "label": "reference", "color": "k"}

    def panel(shift):
        return Panel("f.png", "t", lines=[ref, {"x": x + 0.0, "y": x + shift, "label": "SPH", "color": "r"}])

    (p,) = combine_panels([[panel(0.0)], [panel(0.3)], [panel(0.1)]])
    assert p.lines[0] is ref and p.lines[1]["label"] == "SPH: median of 3 members"
    np.testing.assert_allclose(p.lines[1]["y"], x + 0.1)
    (band,) = p.bands
    np.testing.assert_allclose(band["lo"], x)
    np.testing.assert_allclose(band["hi"], x + 0.3)
    # a series sampled at other times is interpolated onto the first member's, NaN outside its range
    other = Panel("f.png", "t", lines=[ref, {"x": np.array([0.0, 0.5]), "y": np.array([2.0, 2.0]), "label": "SPH"}])
    (p,) = combine_panels([[panel(0.0)], [other]])
    np.testing.assert_allclose(p.bands[0]["hi"], [2.0, 2.0, 2.0, 0.75, 1.0])


# --------------------------------------------------------------------------- flags, checked before anything runs


def test_perturb_values_must_number_the_members(tmp_path):
    code, _, err = run_cli(["validate", *DRY, "--ensemble", 3, "--perturb", "time.cfl=0.2,0.21", "--out", tmp_path])
    assert code == 2 and "--perturb" in err and "2 value(s)" in err and "3 members" in err
    code, _, err = run_cli(["validate", *DRY, "--perturb", "time.cfl=0.2", "--out", tmp_path])
    assert code == 2 and "N >= 2" in err
    code, _, err = run_cli(["validate", *DRY, "--ensemble", 1, "--out", tmp_path])
    assert code == 2 and "--ensemble" in err
    code, _, err = run_cli(["validate", *DRY, "--workers", 2, "--out", tmp_path])
    assert code == 2 and "--ensemble" in err
    assert list(tmp_path.iterdir()) == []  # nothing was run or written
    assert parse_perturb(["time.cfl=0.2,0.3", "physics.alpha=0.1,0.2"], None) == \
        (2, {"time.cfl": [0.2, 0.3], "physics.alpha": [0.1, 0.2]})


def test_an_ensemble_is_not_written_into_a_folder_it_did_not_write(tmp_path):
    (tmp_path / "dambreak-dry").mkdir()
    (tmp_path / "dambreak-dry" / "notes.txt").write_text("mine", encoding="utf-8")
    code, _, err = run_cli(["validate", *DRY, "--ensemble", 2, "--out", tmp_path])
    assert code == 2 and "not an ensemble" in err
    assert sorted(p.name for p in (tmp_path / "dambreak-dry").iterdir()) == ["notes.txt"]


# --------------------------------------------------------------------------- runs


@pytest.fixture(scope="module")
def dry_ensemble(tmp_path_factory):
    """The dry dam break as an ensemble of 3 (default perturbation) on 2 workers, run twice, and once
    without --ensemble."""
    root = tmp_path_factory.mktemp("runs")
    out = root / "ens"
    first = run_cli(["validate", *DRY, "--ensemble", 3, "--workers", 2, "--out", out, "--json", root / "e.json"])
    mtimes = {p: p.stat().st_mtime_ns for p in out.glob("dambreak-dry/member-*/**/*") if p.is_file()}
    again = run_cli(["validate", *DRY, "--ensemble", 3, "--workers", 2, "--out", out, "--json", root / "e2.json"])
    plain = run_cli(["validate", *DRY, "--out", root / "plain", "--json", root / "p.json"])
    return {"root": root, "out": out, "first": first, "again": again, "plain": plain, "mtimes": mtimes}


def test_three_members_give_each_judged_metric_an_ensemble_of_their_own_scores(dry_ensemble):
    code, stdout, stderr = dry_ensemble["first"]
    assert code in (0, 1), stderr
    folder = dry_ensemble["out"] / "dambreak-dry"
    members = [score_problem(PROBLEMS["dambreak-dry"], folder / f"member-{i}") for i in range(3)]
    (p,) = json.loads((dry_ensemble["root"] / "e.json").read_text(encoding="utf-8"))["problems"]
    assert len(p["metrics"]) == 2
    for k, m in enumerate(p["metrics"]):
        e = m["ensemble"]
        assert tuple(e) == JSON_ENSEMBLE_KEYS and e["members"] == 3
        assert e["values"] == pytest.approx([r.metrics[k].judged_pct for r in members], rel=1e-12)
        assert e["median"] == pytest.approx(sorted(e["values"])[1]) and e["min"] == min(e["values"])
        assert e["max"] == max(e["values"]) and e["min"] < e["max"]  # the members differ
        assert m["passed"] is (e["median"] <= m["tolerance_mpe_pct"])
        assert m["mpe_pct"] == pytest.approx(float(np.median([r.metrics[k].mpe_pct for r in members])))
    cfl = [load_case_config(folder / f"member-{i}" / "config.toml").time.cfl for i in range(3)]
    assert cfl == [0.2, 0.1999, 0.2001]
    text = (dry_ensemble["out"] / "report.md").read_text(encoding="utf-8")
    assert "median [band] of 3" in text and "reference in band" in text and "Reference inside the members' band" in text
    assert "time.cfl = 0.2, 0.1999, 0.2001" in text
    assert (dry_ensemble["out"] / "figures" / "dambreak-dry_front.png").is_file()


def test_a_second_invocation_reruns_no_member_and_gives_the_same_json(dry_ensemble):
    code, stdout, stderr = dry_ensemble["again"]
    assert code == dry_ensemble["first"][0], stderr
    assert dry_ensemble["mtimes"] and all(p.stat().st_mtime_ns == t for p, t in dry_ensemble["mtimes"].items())
    root = dry_ensemble["root"]
    assert json.loads((root / "e2.json").read_text()) == json.loads((root / "e.json").read_text())


def test_member_0_is_the_run_without_ensemble_whose_json_and_report_keep_their_form(dry_ensemble):
    code, _, stderr = dry_ensemble["plain"]
    assert code == dry_ensemble["first"][0], stderr
    (p,) = json.loads((dry_ensemble["root"] / "p.json").read_text(encoding="utf-8"))["problems"]
    assert all(tuple(m) == JSON_METRIC_KEYS for m in p["metrics"])  # no "ensemble" key
    member0 = score_problem(PROBLEMS["dambreak-dry"], dry_ensemble["out"] / "dambreak-dry" / "member-0")
    assert [m["mpe_pct"] for m in p["metrics"]] == [m.mpe_pct for m in member0.metrics]
    text = (dry_ensemble["root"] / "plain" / "report.md").read_text(encoding="utf-8")
    assert "| time [s] | reference / scored | N | RMSE [m] | MPE [%] | tolerance [%] | result | detail |" in text
    assert "ensemble" not in text and "band" not in text


def test_a_missing_member_is_named_and_the_others_are_scored(dry_ensemble, tmp_path):
    root = tmp_path / "root"
    shutil.copytree(dry_ensemble["out"] / "dambreak-dry", root / "dambreak-dry")
    shutil.rmtree(root / "dambreak-dry" / "member-1")
    code, _, stderr = run_cli(["validate", "dambreak-dry", "--ensemble", 3, "--score-only", root, "--out",
                               tmp_path / "report", "--json", tmp_path / "s.json", "--no-figures"])
    assert code in (0, 1), stderr
    (p,) = json.loads((tmp_path / "s.json").read_text(encoding="utf-8"))["problems"]
    full = json.loads((dry_ensemble["root"] / "e.json").read_text(encoding="utf-8"))["problems"][0]
    for m, f in zip(p["metrics"], full["metrics"]):
        assert m["ensemble"]["values"] == [f["ensemble"]["values"][0], f["ensemble"]["values"][2]]
        assert m["ensemble"]["members"] == 2
    text = (tmp_path / "report" / "report.md").read_text(encoding="utf-8")
    assert "missing or not scored: member-1" in text and "median of 2/3 members" in text


def test_perturb_gives_member_i_the_ith_value(tmp_path):
    out = tmp_path / "ens"
    code, _, stderr = run_cli(["validate", "hydrostatic", "--dx", "0.03", "--set", "time.t_end=0.1", "--no-progress",
                               "--perturb", "physics.alpha=0.02,0.03,0.05", "--workers", 2, "--out", out,
                               "--no-figures"])
    assert code == 0, stderr
    alphas = [load_case_config(out / "hydrostatic" / f"member-{i}" / "config.toml").physics.alpha for i in range(3)]
    assert alphas == [0.02, 0.03, 0.05]
    assert "physics.alpha = 0.02, 0.03, 0.05" in (out / "report.md").read_text(encoding="utf-8")
    # rescored without the flag, the report names the perturbation the folder's sweep.toml records
    code, _, stderr = run_cli(["validate", "hydrostatic", "--ensemble", 3, "--score-only", out, "--out",
                               tmp_path / "re", "--no-figures"])
    assert code == 0, stderr
    assert "physics.alpha = 0.02, 0.03, 0.05" in (tmp_path / "re" / "report.md").read_text(encoding="utf-8")
