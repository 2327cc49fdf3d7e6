"""How far a problem's judged metrics move for reasons that do not matter, against how far a lever moves them.

Usage:

    python benchmarks/metric_spread.py --problem dambreak-inflow --dx 0.01 --out runs/spread \\
        --perturb time.cfl=0.1999 --perturb time.cfl=0.2001 --perturb time.cfl=0.2002 \\
        --candidate time.cfl=0.25 --candidate physics.coef_sound=16.0 --jobs 2 > spread.md

It runs ``floodsph validate PROBLEM --dx DX`` once as it is (the baseline), once per ``--perturb``
(settings meant to change nothing that matters, e.g. the Courant number in its fourth digit) and once
per ``--candidate`` (a lever, e.g. a larger Courant number), each as ``--set KEY=VALUE`` into its own
folder ``OUT/<label>`` with its JSON summary ``OUT/<label>.json``; ``--jobs`` of them at a time, each on
``--threads`` Numba threads; ``--round-off-threads N`` also runs the baseline on N threads, the same
run with its sums in another order (a perturbation of round-off size). A member whose JSON summary is
already there is read, not run again, so a study can be extended by more members; one that was
started and did not finish is named with what to remove, for the script never deletes or overwrites
anything.

It prints a Markdown table: per judged metric, the baseline's error, the perturbations' range and
their largest change relative to the baseline (the spread: how much the metric moves for nothing),
and each candidate's error and change. Then per member the steps to t_end, the largest Mach number
(summary.json), and over the output frames the largest |ρ/ρ0 − 1| of the fluid and its largest 99th
percentile. A candidate's change that lies inside the spread cannot be told from the perturbations by
this metric.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import numpy as np
from walls_study import judged_rows, load  # beside this script: the judged rows of a validate summary


def label_of(setting: str | None) -> str:
    """Folder name of a member: ``baseline``, or its ``KEY=VALUE`` with anything odd replaced by ``_``."""
    if setting is None:
        return "baseline"
    label = re.sub(r"[^A-Za-z0-9.=_-]", "_", setting)
    return label if label.strip(".") else "_" + label  # never "." or ".." (a folder outside OUT)


def run_member(problem: str, dx: float | None, label: str, setting: str | None, out: Path, threads: int) -> Path:
    """Run (or find) one member; returns its JSON summary. Raises if the validate run did not write one."""
    summary = out / f"{label}.json"
    if summary.is_file():
        return summary
    cmd = [sys.executable, "-m", "floodsph", "validate", problem, "--out", str(out / label), "--json", str(summary),
           "--no-figures", "--no-progress"]
    if dx is not None:
        cmd += ["--dx", repr(dx)]
    if setting is not None:
        cmd += ["--set", setting]
    env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
    log = out / f"{label}.log"
    if log.exists() or (out / label).exists():
        raise RuntimeError(f"member {label!r} was started before and did not finish (no {summary.name}): "
                           f"remove {out / label} and {log} to run it again")
    with log.open("x", encoding="utf-8") as fh:
        proc = subprocess.run(cmd, stdout=fh, stderr=subprocess.STDOUT, env=env, check=False)
    # validate exits 1 when a judged metric fails; that is a result, not an error of this study
    if proc.returncode not in (0, 1) or not summary.is_file():
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode} without {summary}; see {log}")
    return summary


def judged_metrics(summary: Path, problem: str) -> dict[str, float]:
    """Row label → error [%] of the judged metrics of ``problem`` in one summary that have an error
    (``walls_study.judged_rows``)."""
    return {row: error for row, error in judged_rows(load(summary)[problem]) if error is not None}


def run_facts(run_dir: Path) -> dict[str, float]:
    """Steps, largest Mach (summary.json), and over the output frames of one run the largest |ρ/ρ0 − 1| of the
    fluid (one particle: a splash's impact sets it) and the largest 99th percentile of it (the bulk)."""
    from floodsph.output.reader import frame_times, read_frame
    from floodsph.particles import KIND_FLUID

    summary = json.loads((run_dir / "summary.json").read_text(encoding="utf-8"))
    worst = bulk = 0.0
    for _, _, path in frame_times(run_dir):
        frame = read_frame(path)
        fluid = frame["kind"] == KIND_FLUID
        if fluid.any():
            variation = np.abs(frame["density"][fluid] / frame["rho0"] - 1.0)
            worst = max(worst, float(variation.max()))
            bulk = max(bulk, float(np.percentile(variation, 99.0)))
    return {"steps": summary["steps"], "mach_max": summary["time_step"]["mach_max"], "density_variation": worst,
            "density_variation_p99": bulk}


def relative_change(value: float, base: float) -> float:
    """(value − base)/base [%]."""
    return 100.0 * (value - base) / base


def merged_rows(base: dict, members: list[dict]) -> dict[str, str]:
    """Row key → its label in the table: the baseline's rows, a row at the same time that holds the same
    errors in every member as an earlier one merged into that one's label (a problem may judge one error
    against two tolerances, e.g. a fixed one and the shallow-water model's)."""
    first_of: dict[tuple, str] = {}
    labels: dict[str, str] = {}
    for row, value in base.items():
        when, _, what = row.partition(": ") if row.startswith("t = ") else ("", "", row)
        key = (when, value, *(m.get(row) for m in members))
        if when and key in first_of:
            labels[first_of[key]] += f"; {what}"
            continue
        first_of[key] = row
        labels[row] = row
    return labels


def table(base: dict, perturbed: list[dict], candidates: list[tuple[str, dict]],
          round_off: list[tuple[str, dict]] = ()) -> list[str]:
    """The Markdown rows of the metric table (see the module docstring); ``round_off``: (label, metrics) of
    the baseline on other thread counts, each a column of its own before the perturbations."""
    head = ["metric [MPE %]", "baseline", *(f"{label} (change)" for label, _ in round_off),
            "perturbations: range", "spread (largest change)"]
    head += [f"`{label}` (change)" for label, _ in candidates]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    others = [*(m for _, m in round_off), *perturbed, *(m for _, m in candidates)]
    for row, label in merged_rows(base, others).items():
        base_value = base[row]
        values = [p[row] for p in perturbed if row in p]
        cells = [label, f"{base_value:.3f}"]
        for _, metrics in round_off:
            cells.append(f"{metrics[row]:.3f} ({relative_change(metrics[row], base_value):+.2f} %)"
                         if row in metrics else "–")
        if values:
            spread = max(abs(relative_change(v, base_value)) for v in values)
            cells += [f"{min(values):.3f} – {max(values):.3f}", f"{spread:.2f} %"]
        else:
            spread = None
            cells += ["–", "–"]
        for _, metrics in candidates:
            if row not in metrics:
                cells.append("–")
                continue
            change = relative_change(metrics[row], base_value)
            inside = "" if spread is None else (" inside" if abs(change) <= spread else " outside")
            cells.append(f"{metrics[row]:.3f} ({change:+.2f} %{inside})")
        lines.append("| " + " | ".join(cells) + " |")
    return lines


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--problem", default="dambreak-inflow", help="a floodsph validate problem")
    ap.add_argument("--dx", type=float, default=None, help="particle spacing [m] (default: the case file's)")
    ap.add_argument("--out", type=Path, required=True, help="study folder (members go to OUT/<label>)")
    ap.add_argument("--perturb", action="append", default=[], metavar="KEY=VALUE",
                    help="a setting that should change nothing that matters (repeatable)")
    ap.add_argument("--candidate", action="append", default=[], metavar="KEY=VALUE",
                    help="a lever to compare with the spread (repeatable)")
    ap.add_argument("--jobs", type=int, default=1, help="members run at a time")
    ap.add_argument("--threads", type=int, default=1, help="Numba threads of each member")
    ap.add_argument("--round-off-threads", type=int, action="append", default=[], metavar="N",
                    help="also run the baseline on N threads: the same run summed in another order (repeatable)")
    args = ap.parse_args(argv)
    if not args.perturb:
        ap.error("give at least one --perturb: the spread is measured from them")
    if args.threads in args.round_off_threads or min([args.threads, *args.round_off_threads]) < 1:
        ap.error("--round-off-threads N: N ≥ 1 and other than --threads")
    # (label, setting, threads): the baseline, its round-off copies, the perturbations, the candidates
    members = [("baseline", None, args.threads)]
    members += [(f"baseline-threads{n}", None, n) for n in args.round_off_threads]
    members += [(label_of(s), s, args.threads) for s in [*args.perturb, *args.candidate]]
    if len({label for label, _, _ in members}) != len(members):
        ap.error("two members share a label: give each --perturb/--candidate/--round-off-threads once")
    args.out.mkdir(parents=True, exist_ok=True)
    with ThreadPoolExecutor(max_workers=max(1, args.jobs)) as pool:
        summaries = list(pool.map(lambda m: run_member(args.problem, args.dx, *m[:2], args.out, m[2]), members))
    metrics = [judged_metrics(s, args.problem) for s in summaries]
    n_round, n_pert = len(args.round_off_threads), len(args.perturb)
    base = metrics[0]
    round_off = [(f"{n} threads", m) for n, m in zip(args.round_off_threads, metrics[1:1 + n_round])]
    perturbed = metrics[1 + n_round:1 + n_round + n_pert]
    cands = metrics[1 + n_round + n_pert:]
    dx_text = f"--dx {args.dx:g}" if args.dx is not None else "(the case file's Δl)"
    print(f"# `{args.problem}` {dx_text}: the judged metrics against their spread\n")
    print("Perturbations: " + ", ".join(f"`{p}`" for p in args.perturb) + "\n")
    print("\n".join(table(base, perturbed, list(zip(args.candidate, cands)), round_off)))
    print("\n| member | steps | largest Mach | largest \\|ρ/ρ0 − 1\\| of the fluid at the frames | "
          "largest 99th percentile of it |")
    print("|---|---|---|---|---|")
    for label, setting, threads in members:
        facts = run_facts(args.out / label / args.problem)
        name = setting or ("baseline" if threads == args.threads else f"baseline on {threads} threads")
        print(f"| `{name}` | {facts['steps']} | {facts['mach_max']:.3f} | "
              f"{100 * facts['density_variation']:.2f} % | {100 * facts['density_variation_p99']:.2f} % |")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
