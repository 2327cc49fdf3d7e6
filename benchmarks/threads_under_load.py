"""Throughput of `floodsph bench` on 1 and 2 threads, with and without a competing CPU-bound process.

    python benchmarks/threads_under_load.py [--particles 20000] [--steps 300] [--repeats 3] [--competitors 1]

A laptop always has something else running. This script starts ``--competitors`` busy-looping
processes of the same priority (the "compiler in another shell" of issue 14), then alternates
`floodsph bench` on NUMBA_NUM_THREADS = 1 and 2, ``--repeats`` times, and reports the median
particle-steps/s of each and their ratio; ``--competitors 0`` measures the idle machine. The
alternation puts both thread counts under the same load, so the ratio is meaningful on a noisy
machine even when the absolute rates are not.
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


def bench_rate(threads: int, particles: int, steps: int, extra: list[str]) -> dict:
    """One `floodsph bench` in a fresh process on ``threads`` Numba threads; its JSON result."""
    with tempfile.TemporaryDirectory() as tmp:
        out = Path(tmp) / "bench.json"
        env = dict(os.environ, NUMBA_NUM_THREADS=str(threads))
        subprocess.run([sys.executable, "-m", "floodsph", "bench", "--particles", str(particles),
                        "--steps", str(steps), "--json", str(out), *extra],
                       env=env, check=True, stdout=subprocess.DEVNULL)
        return json.loads(out.read_text())


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("--particles", type=int, default=20000)
    p.add_argument("--steps", type=int, default=300)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--competitors", type=int, default=1, help="busy-looping processes beside the bench")
    p.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="passed to floodsph bench")
    args = p.parse_args(argv)
    extra = [a for kv in args.set for a in ("--set", kv)]
    bench_rate(1, 2000, 2, extra)  # JIT cache warm-up, not timed
    spinners = [mp.Process(target=_spin, daemon=True) for _ in range(args.competitors)]
    for s in spinners:
        s.start()
    rates: dict[int, list[float]] = {1: [], 2: []}
    try:
        for _ in range(args.repeats):
            for threads in (1, 2):
                rates[threads].append(bench_rate(threads, args.particles, args.steps, extra)["particle_steps_per_s"])
    finally:
        for s in spinners:
            s.terminate()
    best = {t: statistics.median(r) for t, r in rates.items()}
    result = {
        "particles": args.particles, "steps": args.steps, "competitors": args.competitors,
        "rates_1_thread": rates[1], "rates_2_threads": rates[2],
        "median_1_thread": best[1], "median_2_threads": best[2], "ratio_2_to_1": best[2] / best[1],
    }
    print(json.dumps(result, indent=2))
    print(f"competitors {args.competitors}: 1 thread {best[1] / 1e6:.2f} M, 2 threads {best[2] / 1e6:.2f} M "
          f"particle-steps/s → 2/1 = {best[2] / best[1]:.2f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
