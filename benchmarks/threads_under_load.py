"""Throughput of `floodsph bench` on 1 and 2 threads, with and without a competing CPU-bound process.

    python benchmarks/threads_under_load.py [--particles 20000] [--steps 300] [--repeats 3] [--competitors 1]
    python benchmarks/threads_under_load.py --case dambreak-dry [--dx 0.005] [--t-end 1.0] [--repeats 2] [--competitors 1]

A laptop always has something else running. This script starts ``--competitors`` busy-looping
processes of the same priority (the "compiler in another shell" of issue 14), then alternates
`floodsph bench` on NUMBA_NUM_THREADS = 1, 2, and 2 with ``--threads auto`` (the thread count tuned as
in a run), ``--repeats`` times, and reports the median particle-steps/s of each and their ratios to 1; ``--competitors 0`` measures the idle machine. The
alternation puts both thread counts under the same load, so the ratio is meaningful on a noisy
machine even when the absolute rates are not. With ``--case`` it times whole runs instead:
`floodsph run CASE --threads 1`, ``2`` and ``auto``, each on a pool of 2 threads.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path


def _spin() -> None:  # pragma: no cover - runs in a child process until terminated
    x = 0
    while True:
        x += 1


def bench_rate(threads: int | str, particles: int, steps: int, extra: list[str]) -> dict:
    """One `floodsph bench` in a fresh process on ``threads`` Numba threads ("auto": 2, tuned by
    ``--threads auto``); its JSON result."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.json"
        if threads == "auto":
            extra = [*extra, "--threads", "auto"]
        env = dict(os.environ, NUMBA_NUM_THREADS="2" if threads == "auto" else str(threads))
        subprocess.run([sys.executable, "-m", "floodsph", "bench", "--particles", str(particles),
                        "--steps", str(steps), "--json", str(out), *extra],
                       env=env, check=True, stdout=subprocess.DEVNULL)
        return json.loads(out.read_text())


def run_rate(threads: int | str, case: str, extra: list[str]) -> dict:
    """One `floodsph run CASE EXTRA --threads THREADS` in a fresh process on a pool of 2 Numba threads; its
    summary.json (``particle_steps_per_s``: the steps after the first, output left out)."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "run"
        env = dict(os.environ, NUMBA_NUM_THREADS="2")
        subprocess.run([sys.executable, "-m", "floodsph", "run", case, "--out", str(out), "--no-progress",
                        "--threads", str(threads), *extra], env=env, check=True, stdout=subprocess.DEVNULL)
        return json.loads((out / "summary.json").read_text())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=20000)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--competitors", type=int, default=1, help="busy-looping processes beside the bench")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="passed to floodsph bench")
    p.add_argument("--case", help="time `floodsph run CASE --threads 1|2|auto` (a pool of 2 threads) instead of the "
                   "bench; its particle-steps/s from summary.json")
    p.add_argument("--dx", help="with --case: passed to floodsph run")
    p.add_argument("--t-end", help="with --case: passed to floodsph run")
    args = p.parse_args(argv)
    extra = [a for kv in args.set for a in ("--set", kv)]
    tuning: list = []  # the threads_tuning of each --threads auto run: the steps it ran at each count
    if args.case:
        extra += [a for flag, v in (("--dx", args.dx), ("--t-end", args.t_end)) if v for a in (flag, v)]
        run_rate(1, args.case, [*extra, "--t-end", "0.002"])  # JIT cache warm-up, not timed

        def rate(threads):
            summary = run_rate(threads, args.case, extra)
            tuning.append(summary.get("threads_tuning"))
            return summary["particle_steps_per_s"]
    else:
        bench_rate(1, 2000, 2, extra)  # JIT cache warm-up, not timed

        def rate(threads):
            result = bench_rate(threads, args.particles, args.steps, extra)
            tuning.append(result.get("threads_tuning"))
            return result["particle_steps_per_s"]
    spinners = [mp.Process(target=_spin, daemon=True) for _ in range(args.competitors)]
    for s in spinners:
        s.start()
    counts = (1, 2, "auto")
    rates: dict = {t: [] for t in counts}
    try:
        for _ in range(args.repeats):
            for threads in counts:
                rates[threads].append(rate(threads))
    finally:
        for s in spinners:
            s.terminate()
    best = {t: statistics.median(r) for t, r in rates.items()}
    result = {
        **({"case": args.case, "dx": args.dx, "t_end": args.t_end} if args.case else
           {"particles": args.particles, "steps": args.steps}), "competitors": args.competitors,
        "rates_1_thread": rates[1], "rates_2_threads": rates[2], "rates_auto": rates["auto"],
        "median_1_thread": best[1], "median_2_threads": best[2], "median_auto": best["auto"],
        "ratio_2_to_1": best[2] / best[1], "ratio_auto_to_1": best["auto"] / best[1],
        "auto_steps_at": [t["steps_at"] for t in tuning if t],
    }
    print(json.dumps(result, indent=2))
    print(f"competitors {args.competitors}: 1 thread {best[1] / 1e6:.2f} M, 2 threads {best[2] / 1e6:.2f} M "
          f"particle-steps/s → 2/1 = {best[2] / best[1]:.2f}; 2 threads with --threads auto {best['auto'] / 1e6:.2f} M "
          f"→ auto/1 = {best['auto'] / best[1]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
