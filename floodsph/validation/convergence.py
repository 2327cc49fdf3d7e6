"""Convergence tables: the same validation metrics at several resolutions, from ``--json`` summaries.

Each input is a JSON summary written by ``floodsph validate --json`` (one or more problems, each
with its ``dx``). Metrics are matched by (problem, reference, time); per match the table lists the
error (``mpe_pct``) at every Δl, coarse to fine, and a trend from the last two resolutions:
"improves" / "worsens" when the error changes by more than ``flat_rel`` (relative) and more than
``flat_abs`` percentage points, otherwise "flat" — where the answer has stopped improving.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

FLAT_REL = 0.10  #: relative change of the error below which the trend is "flat"
FLAT_ABS = 0.2  #: change in percentage points below which the trend is "flat"


def load_summaries(paths) -> list[dict]:
    """The ``problems`` entries of every JSON summary (later files win for the same name and Δl)."""
    out: dict[tuple[str, float], dict] = {}
    for path in paths:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
        for p in data.get("problems", []):
            if p.get("dx") is None:
                continue
            out[(p["name"], float(p["dx"]))] = p
    return list(out.values())


def trend(errors: list[float], flat_rel: float = FLAT_REL, flat_abs: float = FLAT_ABS) -> str:
    """'improves', 'worsens' or 'flat' from the last two finite errors (coarse → fine); '–' if fewer."""
    vals = [e for e in errors if e is not None and math.isfinite(e)]
    if len(vals) < 2:
        return "–"
    coarse, fine = vals[-2], vals[-1]
    change = fine - coarse
    if abs(change) <= flat_abs or abs(change) <= flat_rel * max(abs(coarse), 1e-12):
        return "flat"
    return "improves" if change < 0 else "worsens"


def convergence_rows(problems: list[dict]) -> dict[str, tuple[list[float], list[tuple]]]:
    """Per problem name: (the Δl values coarse → fine, rows (reference, time, [mpe or None per Δl],
    [passed per Δl], trend))."""
    by_name: dict[str, dict[float, dict]] = {}
    for p in problems:
        by_name.setdefault(p["name"], {})[float(p["dx"])] = p
    out = {}
    for name, runs in by_name.items():
        dxs = sorted(runs, reverse=True)
        keys: list[tuple] = []
        for dx in dxs:
            for m in runs[dx]["metrics"]:
                key = (m["reference"], m["time"])
                if key not in keys:
                    keys.append(key)
        rows = []
        for ref, t in keys:
            errs, passes = [], []
            for dx in dxs:
                hit = next((m for m in runs[dx]["metrics"] if (m["reference"], m["time"]) == (ref, t)), None)
                errs.append(None if hit is None else hit["mpe_pct"])
                passes.append(None if hit is None else hit["passed"])
            rows.append((ref, t, errs, passes, trend(errs)))
        out[name] = (dxs, rows)
    return out


def _cell(err, passed) -> str:
    if err is None:
        return "–"
    mark = {True: " ✓", False: " ✗", None: ""}[passed]
    return f"{err:.3g}{mark}"


def convergence_markdown(problems: list[dict], sources=()) -> str:
    """The convergence report: one table per problem (error in % per Δl, ✓/✗ against its tolerance)."""
    lines = ["# floodsph validation: convergence", ""]
    if sources:
        lines += ["Summaries: " + ", ".join(f"`{s}`" for s in sources), ""]
    lines += [f"Error = the metric's `mpe_pct` (MPE in %, or the problem's own % measure); ✓/✗ pass/fail "
              f"against its tolerance. Trend from the two finest resolutions: 'flat' when the error changes by "
              f"≤ {FLAT_REL:.0%} or ≤ {FLAT_ABS:g} points.", ""]
    for name, (dxs, rows) in convergence_rows(problems).items():
        lines += [f"## {name}", ""]
        head = "| reference / scored | time [s] | " + " | ".join(f"Δl = {dx * 1000:g} mm" for dx in dxs) + " | trend |"
        lines += [head, "|" + "---|" * (len(dxs) + 3)]
        for ref, t, errs, passes, tr in rows:
            ts = "window" if t is None else f"{t:g}"
            cells = " | ".join(_cell(e, p) for e, p in zip(errs, passes))
            lines.append(f"| {ref} | {ts} | {cells} | {tr} |")
        lines.append("")
    return "\n".join(lines)


def write_convergence(json_paths, out_dir: Path) -> Path:
    """Write ``out_dir/convergence.md`` from the JSON summaries (atomically); returns its path."""
    from floodsph.output.atomic import atomic_write_text

    text = convergence_markdown(load_summaries(json_paths), [str(p) for p in json_paths])
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    path = out_dir / "convergence.md"
    atomic_write_text(path, text)
    return path
