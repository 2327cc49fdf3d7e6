"""benchmarks/metric_spread.py: a candidate's change of a metric is called inside the spread exactly when it
is no larger than the largest change of the perturbations, and a member's folder name is a safe file name."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "metric_spread.py"
sys.path.insert(0, str(SCRIPT.parent))  # as when it runs as a script: it imports walls_study beside it
_spec = importlib.util.spec_from_file_location("metric_spread", SCRIPT)
metric_spread = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(metric_spread)


def test_candidate_inside_spread_iff_its_change_is_at_most_the_perturbations_largest():
    base = {"t = 1 s: ref": 4.0, "t = 2 s: ref": 8.0}
    perturbed = [{"t = 1 s: ref": 4.4, "t = 2 s: ref": 8.08}, {"t = 1 s: ref": 3.8, "t = 2 s: ref": 7.96}]
    candidates = [("time.cfl=0.25", {"t = 1 s: ref": 4.2, "t = 2 s: ref": 8.4})]
    rows = metric_spread.table(base, perturbed, candidates)
    one_s = next(r for r in rows if r.startswith("| t = 1 s"))
    two_s = next(r for r in rows if r.startswith("| t = 2 s"))
    # 1 s: perturbations move it by up to 10 %, the candidate by 5 % → inside
    assert "3.800 – 4.400" in one_s and "10.00 %" in one_s and "(+5.00 % inside)" in one_s
    # 2 s: perturbations move it by up to 1 %, the candidate by 5 % → outside
    assert "1.00 %" in two_s and "(+5.00 % outside)" in two_s


def test_metric_missing_from_a_candidate_is_shown_as_a_dash_not_a_number():
    rows = metric_spread.table({"m": 2.0}, [{"m": 2.1}], [("x=1", {})])
    assert rows[-1].endswith("| – |")


@given(st.text(min_size=1, max_size=40))
def test_member_label_is_a_single_safe_path_component(setting):
    label = metric_spread.label_of(setting)
    assert label not in ("", ".", "..")
    assert all(ch.isalnum() or ch in ".=_-" for ch in label)


def test_rows_with_equal_errors_in_every_member_merge_and_others_stay_apart():
    base = {"t = 1 s: a": 3.0, "t = 1 s: a vs swe": 3.0, "t = 2 s: a": 3.0}
    members = [{"t = 1 s: a": 3.1, "t = 1 s: a vs swe": 3.1, "t = 2 s: a": 3.1}]
    labels = metric_spread.merged_rows(base, members)
    assert labels == {"t = 1 s: a": "t = 1 s: a; a vs swe", "t = 2 s: a": "t = 2 s: a"}
    members[0]["t = 1 s: a vs swe"] = 3.2  # differs in one member: its own row
    assert len(metric_spread.merged_rows(base, members)) == 3


def test_member_started_before_without_its_summary_is_refused_and_nothing_is_removed(tmp_path):
    (tmp_path / "baseline").mkdir()
    (tmp_path / "baseline" / "frame_00000.h5").write_bytes(b"user data")
    with pytest.raises(RuntimeError, match="did not finish.*remove"):
        metric_spread.run_member("dambreak-inflow", 0.05, "baseline", None, tmp_path, 1)
    assert (tmp_path / "baseline" / "frame_00000.h5").read_bytes() == b"user data"


def test_member_whose_summary_exists_is_read_not_run(tmp_path):
    (tmp_path / "x.json").write_text('{"problems": []}', encoding="utf-8")
    assert metric_spread.run_member("dambreak-inflow", 0.05, "x", "time.cfl=0.2", tmp_path, 1) == tmp_path / "x.json"
