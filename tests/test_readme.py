"""The README cannot drift: set-up commands, CI script, case-file reference, help texts, summary keys."""

from __future__ import annotations

import contextlib
import io
import os
import re
from pathlib import Path

import pytest

from floodsph.case.build import build_case
from floodsph.cli import main
from floodsph.config.load import load_case_config
from floodsph.config.reference import case_file_reference_markdown
from floodsph.simulation import Simulation

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
CI_RUN = ROOT / ".ci" / "run"
RUN_COMMAND = "pip install -e . && floodsph run dambreak-dry"
TEST_COMMAND = 'pip install -e ".[test]" && python -m pytest'
START, END = "<!-- case-reference:start -->", "<!-- case-reference:end -->"
FENCE = re.compile(r"^```([^\n`]*)\n(.*?)^```[ \t]*$", re.M | re.S)


@pytest.fixture(scope="module")
def readme() -> str:
    return README.read_text(encoding="utf-8")


def fenced_blocks(text: str) -> list[str]:
    """Contents of the fenced code blocks, in order (without the fences and the final newline)."""
    return [m.group(2).rstrip("\n") for m in FENCE.finditer(text)]


def cli_output(argv: list[str]) -> str:
    out = io.StringIO()
    with contextlib.redirect_stdout(out):
        try:
            main(argv)
        except SystemExit:  # --help exits
            pass
    return out.getvalue().rstrip("\n")


def test_first_two_code_blocks_are_the_setup_commands(readme):
    blocks = fenced_blocks(readme)
    assert blocks[:2] == [RUN_COMMAND, TEST_COMMAND]
    # and they come first: only the title and the one-sentence description precede them
    before = readme[: readme.index("```")]
    assert before.startswith("# floodsph\n")
    assert "## " not in before


def test_ci_script_runs_the_readme_test_command():
    text = CI_RUN.read_text(encoding="utf-8")
    assert text.startswith("#!/usr/bin/env bash\n") or text.startswith("#!/bin/bash\n")
    lines = [ln.strip() for ln in text.splitlines()]
    assert "set -euo pipefail" in lines
    assert 'cd "$(dirname "$0")/.."' in lines
    assert TEST_COMMAND in lines
    assert os.access(CI_RUN, os.X_OK), ".ci/run must be executable"


def test_case_reference_block_matches_the_schema(readme):
    assert readme.count(START) == 1 and readme.count(END) == 1
    block = readme.split(START, 1)[1].split(END, 1)[0]
    expected = case_file_reference_markdown()
    assert block.strip("\n") == expected.strip("\n"), (
        "README case-file reference is out of date: paste the output of "
        "`python -m floodsph.config.reference` between the case-reference markers"
    )


def test_case_reference_covers_every_section_and_field():
    from floodsph.config import schema

    text = case_file_reference_markdown()
    parts = re.split(r"^### `(.*)`$", text, flags=re.M)
    sections = dict(zip(parts[1::2], parts[2::2]))
    expected = {
        "[case]": schema.CaseInfo, "[domain]": schema.Domain, "[particles]": schema.Particles,
        "[physics]": schema.Physics, "[time]": schema.Time,
        '[[fluid]] shape = "box"': schema.FluidBox, '[[fluid]] shape = "polygon"': schema.FluidPolygon,
        '[[wall]] shape = "box"': schema.WallBox, '[[wall]] shape = "segment"': schema.WallSegment,
        '[[gauge]] kind = "surface"': schema.SurfaceGauge, '[[gauge]] kind = "point"': schema.PointGauge,
        "[output]": schema.Output,
    }
    order = [h for h in sections if h in expected]
    assert order == list(expected), "sections missing or out of order"
    assert len(sections) == len(parts[1::2]), "duplicate headings"
    for heading, model in expected.items():
        rows = [ln for ln in sections[heading].splitlines() if ln.startswith("| `")]
        names = [re.match(r"\| `(\w+)`", r).group(1) for r in rows]
        assert set(names) == set(model.model_fields), heading
        if " = " in heading:  # a variant: its discriminator comes first
            assert names[0] == heading.split()[1], heading
        for row in rows:
            cells = [c.strip() for c in re.split(r"(?<!\\)\|", row.strip().strip("|"))]
            assert len(cells) == 4 and all(cells), row
    assert "| `dx` | float, > 0 | required |" in text
    assert "| `alpha` | float, >= 0 | `0.01` |" in text
    assert "| `cfl` | float, in (0, 1] | `0.2` |" in text
    assert '| `quantities` | array of >= 1 strings from `"pressure"`, `"velocity"`, `"density"` | `["pressure"]` |' in text


@pytest.mark.parametrize("command", ["", "run", "resume", "cases", "profile", "bench", "validate"])
def test_help_texts_in_readme_match_the_cli(readme, monkeypatch, command):
    monkeypatch.setenv("COLUMNS", "80")  # argparse wraps to the terminal width
    expected = cli_output(([command] if command else []) + ["--help"])
    prog = f"usage: floodsph {command} [-h]" if command else "usage: floodsph [-h]"
    shown = [b for b in fenced_blocks(readme) if b.startswith(prog)]
    assert shown == [expected], f"README help text of 'floodsph {command}' is out of date"


def test_cases_block_matches_the_cli(readme):
    expected = cli_output(["cases"])
    assert expected in fenced_blocks(readme)


def test_readme_lists_every_summary_key(readme):
    cfg = load_case_config("hydrostatic", dx=0.02)
    keys = set(Simulation(build_case(cfg)).summary())
    table = readme.split("**summary.json** keys:", 1)[1].split("\n## ", 1)[0]
    documented = set(re.findall(r"^\| `(\w+)`(?:, `(\w+)`)?", table, re.M))
    documented = {k for pair in documented for k in pair if k}
    assert keys <= documented, f"undocumented summary.json keys: {sorted(keys - documented)}"
    assert "instability" in documented


def test_readme_documents_open_boundaries_and_benchmarks(readme):
    text = " ".join(readme.split())
    assert "Open boundaries" in text and "[[open_boundary]]" in text and "mass_balance.csv" in text
    assert "Measured figures: see the latest closing note" in text
    for command in ("floodsph bench --particles 20000", "floodsph bench --particles 100000"):
        assert command in text


def test_update_readme_rewrites_only_the_block(tmp_path):
    from floodsph.config.reference import update_readme

    path = tmp_path / "R.md"
    path.write_text(f"# t\n\nbefore\n\n{START}\nstale\n{END}\n\nafter\n", encoding="utf-8")
    assert update_readme(path) is True
    text = path.read_text(encoding="utf-8")
    assert text.startswith("# t\n\nbefore\n\n") and text.endswith(f"{END}\n\nafter\n")
    assert text.split(START, 1)[1].split(END, 1)[0].strip("\n") == case_file_reference_markdown().strip("\n")
    assert update_readme(path) is False
