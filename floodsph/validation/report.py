"""The validation report: ``report.md`` (a table per problem), its PNG figures (drawn by :mod:`floodsph.validation.figures`), and the JSON summary."""

from __future__ import annotations

import json
import math
import platform
from datetime import datetime, timezone
from pathlib import Path

from floodsph.output.atomic import atomic_write_text
from floodsph.validation.figures import draw_panel
from floodsph.validation.results import ProblemResult

FIGURES_DIR = "figures"
REPORT_NAME = "report.md"


# --------------------------------------------------------------------------- formatting


def _num(v, fmt: str = ".4g", unit: str = "") -> str:
    if v is None:
        return "–"
    try:
        f = float(v)
    except (TypeError, ValueError):
        return str(v)
    if not math.isfinite(f):
        return "NaN"
    return f"{f:{fmt}}{unit}"


def _int(v) -> str:
    if v is None:
        return "–"
    try:
        return f"{int(v):d}"
    except (TypeError, ValueError):
        return str(v)


def _verdict(passed: bool | None) -> str:
    return "report" if passed is None else ("**pass**" if passed else "**FAIL**")


def _cell(text: str) -> str:
    return str(text).replace("|", "\\|").replace("\n", " ")


def _band(m) -> str:
    """An ensemble metric's judged number: "median [min – max]" [%]."""
    e = m.ensemble
    return f"{_num(e.median, '.3f')} [{_num(e.min, '.3f')} – {_num(e.max, '.3f')}]"


def _in_band(m) -> str:
    """Where the reference lies against an ensemble metric's band (:func:`floodsph.validation.ensemble.reference_in_band`)."""
    if m.in_band is None:
        return "–"
    inside, counted = m.in_band
    if counted == 0:
        return "no points"
    if counted == 1:
        return "inside" if inside else "outside"
    return f"{inside}/{counted} points ({100.0 * inside / counted:.0f} %)"


def _ensemble_lines(r: ProblemResult) -> list[str]:
    """The problem's one line on the reference against the members' band, over its judged metrics."""
    judged = [m for m in r.judged if m.in_band is not None and m.in_band[1] > 0]
    if not judged:
        return ["- Reference inside the band: no judged metric compares point by point"]
    inside = sum(m.in_band[0] == m.in_band[1] for m in judged)
    some = sum(0 < m.in_band[0] < m.in_band[1] for m in judged)
    return [f"- Reference inside the members' band: wholly for {inside} of {len(judged)} judged metric(s), partly for "
            f"{some}, at {sum(m.in_band[0] for m in judged)} of {sum(m.in_band[1] for m in judged)} points compared "
            "(per metric in the table's last columns)"]


def json_summary(results: list[ProblemResult]) -> dict:
    """``{"problems": [{"name", "dx", "wall_time_s", "metrics": [{"reference", "time", "rmse_m",
    "mpe_pct", "tolerance_mpe_pct", "passed"}]}]}``; skipped problems are left out; NaN → null. A judged
    metric of an ensemble also has ``"ensemble": {"members", "median", "min", "max", "values"}`` (its
    judged number [%] over the members)."""
    return {"problems": [r.to_json() for r in results if r.status != "skipped"]}


def write_json(results: list[ProblemResult], path: Path) -> None:
    """Write :func:`json_summary` atomically (indent 2, strict JSON)."""
    atomic_write_text(Path(path), json.dumps(json_summary(results), indent=2, allow_nan=False, ensure_ascii=False) + "\n")


# --------------------------------------------------------------------------- markdown


def _problem_section(r: ProblemResult, out_dir: Path, figures: bool, target_dx=None) -> list[str]:
    lines = [f"## {r.name}", ""]
    if r.title:
        lines += [f"*{r.title}*", ""]
    if r.status == "skipped":
        return lines + [f"Skipped: {r.message}", ""]
    verdict = {True: "**PASS**", False: "**FAIL**", None: "report only"}[r.passed]
    lines.append(f"- Result: {verdict}" + (f" — {r.status}: {r.message}" if r.status != "ok" else ""))
    if r.tolerance:
        lines.append(f"- Tolerance: {r.tolerance}")
    if r.run_dir:
        lines.append(f"- Run folder: `{r.run_dir}`")
    c = r.cost
    if c:
        pss = c.get("particle_steps_per_s")
        lines.append(
            f"- Run cost: Δl = {_num(r.dx, '.4g')} m, {_int(c.get('particles'))} particles at most "
            f"(fluid {_int(c.get('particles_fluid'))}, wall {_int(c.get('particles_wall'))} at the end), "
            f"{_int(c.get('steps'))} steps to t = {_num(c.get('t_reached_s'))} s, wall time {_num(c.get('wall_time_s'), '.1f')} s, "
            f"{_num(pss / 1e6 if pss is not None else None, '.3g')} M particle-steps/s, {_int(c.get('threads'))} threads"
            + (f" — for the part resumed (`floodsph resume`) from t = {_num(c['resumed_from'].get('time_s'))} s only"
               if c.get("resumed_from") else "")
            + (f" — the {len(r.ensemble['scored'])} members scored together (steps and wall time summed)"
               if r.ensemble else ""))
    if target_dx is not None and r.dx is not None and abs(r.dx - target_dx) > 1e-12:
        lines.append(f"- Note: the tolerance is set for Δl = {target_dx:g} m; this run used Δl = {r.dx:g} m.")
    for note in r.notes:
        lines.append(f"- {note}")
    if r.ensemble:
        lines += _ensemble_lines(r)
    lines.append("")
    if r.metrics:
        has_study = any(m.study for m in r.metrics)
        ens = r.ensemble is not None
        head = ["time [s]", "reference / scored", "N", "RMSE [m]", "MPE [%]", "tolerance [%]", "result"]
        if ens:
            head = head[:3] + ["RMSE [m] (median)", "MPE [%] (median)",
                               f"judged [%]: median [band] of {r.ensemble['members']}", "tolerance [%]",
                               "result (median)", "reference in band"]
        if has_study:
            head.append("study (CASES.md)")
        head.append("detail")
        lines.append("| " + " | ".join(head) + " |")
        lines.append("|" + "---|" * len(head))
        for m in r.metrics:
            row = [_num(m.time, ".4g") if m.time is not None else "window", _cell(m.reference), str(m.n_points),
                   _num(m.rmse_m, ".4g"), _num(m.mpe_pct, ".3f"), _num(m.tolerance_mpe_pct, ".3g"), _verdict(m.passed)]
            if ens:
                row = row[:5] + [_band(m) if m.ensemble is not None else "–"] + row[5:] + [_in_band(m)]
            if has_study:
                row.append(_cell(m.study))
            row.append(_cell(m.detail))
            lines.append("| " + " | ".join(row) + " |")
        lines.append("")
    if figures and r.panels:
        for p in r.panels:
            lines += [f"![{p.title}]({FIGURES_DIR}/{p.filename})", ""]
    return lines


def write_report(results: list[ProblemResult], out_dir: Path, json_path: Path | None = None,
                 figures: bool = True, header: dict | None = None, target_dx: dict | None = None) -> Path:
    """Write ``out_dir/report.md`` (summary table, then one section with a table per problem),
    ``out_dir/figures/*.png`` (if ``figures``) and ``json_path`` (if given); returns report.md's path.

    ``header``: extra "key: value" lines for the top; ``target_dx``: problem name → the Δl its
    tolerance is set for (a note is added when the run differs)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    target_dx = target_dx or {}
    if figures:
        for r in results:
            for p in r.panels:
                draw_panel(p, out_dir / FIGURES_DIR / p.filename)
    lines = ["# floodsph validation report", ""]
    meta = {"generated": datetime.now(timezone.utc).strftime("%Y-%m-%d %H:%M UTC"), "python": platform.python_version()}
    meta.update(header or {})
    for k, v in meta.items():
        lines.append(f"- {k}: {v}")
    lines += ["", "RMSE = √(Σ(h_ref − η)²/N) [m]; MPE = 100/N Σ|h_ref − η|/h_ref [%] over the N stations with a "
              "wet reference; \"reference / scored\" names what is compared with what; rows marked *report* "
              "have no tolerance.", "", "## Summary", "",
              "| problem | Δl [m] | particles | steps | wall time [s] | M particle-steps/s | judged passed | result |",
              "|---|---|---|---|---|---|---|---|"]
    for r in results:
        if r.status == "skipped":
            lines.append(f"| {r.name} | – | – | – | – | – | – | skipped: {_cell(r.message)} |")
            continue
        c = r.cost
        pss = c.get("particle_steps_per_s")
        judged = r.judged
        verdict = {True: "**PASS**", False: "**FAIL**", None: "report only"}[r.passed]
        if r.status != "ok":
            verdict += f" ({r.status})"
        if r.ensemble:
            verdict += f", median of {len(r.ensemble['scored'])}/{r.ensemble['members']} members"
        lines.append(f"| {r.name} | {_num(r.dx)} | {_int(c.get('particles'))} | {_int(c.get('steps'))} | "
                     f"{_num(r.wall_time_s, '.1f')}{' (resumed part)' if c.get('resumed_from') else ''} | "
                     f"{_num(pss / 1e6 if pss is not None else None, '.3g')} | "
                     f"{sum(bool(m.passed) for m in judged)}/{len(judged)} | {verdict} |")
    lines.append("")
    for r in results:
        lines += _problem_section(r, out_dir, figures, target_dx.get(r.name))
    path = out_dir / REPORT_NAME
    atomic_write_text(path, "\n".join(lines).rstrip("\n") + "\n")
    if json_path is not None:
        write_json(results, Path(json_path))
    return path
