"""The wall/viscosity study table: the judged errors of several `floodsph validate --json` summaries side by side.

Usage:

    python benchmarks/walls_study.py "LABEL=summary.json[,more.json]" ["LABEL=…" ...] > table.md

Each summary comes from a `floodsph validate … --json summary.json` run of the same problems with
one option set (several summaries of one set, comma-separated, are merged) (benchmarks/walls_study.sh runs the published set). For every problem the table
has one row per judged metric (its time or gauge) and one column per option, holding MPE [%] for
profiles and fronts and RMSE/H [%] for gauges (the `mpe_pct` field of the JSON), and, for the
inflow problems, the shallow-water model's error against the same reference (the row the SPH
must beat).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def load(path: Path) -> dict[str, dict]:
    """Problem name → its entry of a `floodsph validate --json` summary."""
    return {p["name"]: p for p in json.loads(Path(path).read_text(encoding="utf-8"))["problems"]}


def judged_rows(problem: dict) -> list[tuple[str, float | None]]:
    """(row label, error %) of the judged metrics of one problem, in the order of the summary."""
    rows = []
    for m in problem["metrics"]:
        if m.get("tolerance_mpe_pct") is None:
            continue
        when = f"t = {m['time']:g} s: " if m.get("time") is not None else ""
        rows.append((when + m["reference"], m.get("mpe_pct")))
    return rows


def swe_rows(problem: dict) -> list[tuple[str, float | None]]:
    """(row label, error %) of the shallow-water model against the judged reference (report rows)."""
    return [(f"t = {m['time']:g} s: {m['reference']} (shallow water)", m.get("mpe_pct")) for m in problem["metrics"]
            if m.get("tolerance_mpe_pct") is None and m["reference"].endswith("/ ANUGA 5 mm depth_m")
            and m["reference"].startswith("interFoam")]


def table(runs: dict[str, dict[str, dict]]) -> str:
    """Markdown: one table per problem of the first summary; a summary without that problem (a set
    still running, scored with --score-only) leaves its column empty."""
    labels = list(runs)
    first = runs[labels[0]]
    out = []
    for name in first:
        out += [f"### {name}", "", "| metric | " + " | ".join(labels) + " |", "|---" * (len(labels) + 1) + "|"]
        cells: dict[str, list[str]] = {}
        order: list[str] = []
        for i, label in enumerate(labels):
            for where, err in judged_rows(runs[label].get(name, {"metrics": []})):
                if where not in cells:
                    cells[where] = [""] * len(labels)
                    order.append(where)
                cells[where][i] = "–" if err is None else f"{err:.2f}"
        for where in order:
            out.append(f"| {where} | " + " | ".join(cells[where]) + " |")
        swe = swe_rows(first[name])
        for where, err in swe:
            out.append(f"| {where} | " + " | ".join([f"{err:.2f}"] * len(labels)) + " |")
        dx = " / ".join(f"{runs[label][name]['dx']:g}" if name in runs[label] else "–" for label in labels)
        out += ["", f"Δl [m]: {dx}", ""]
    return "\n".join(out)


def main(argv: list[str]) -> int:
    if not argv or any("=" not in a for a in argv):
        print(__doc__, file=sys.stderr)
        return 2
    runs = {}
    for label, paths in (a.split("=", 1) for a in argv):  # LABEL=a.json[,b.json…]: one set's summaries merged
        merged: dict[str, dict] = {}
        for path in paths.split(","):
            merged.update(load(Path(path)))
        runs[label] = merged
    print(table(runs))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
