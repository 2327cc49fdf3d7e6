"""Time `floodsph bench` on two commits, alternated: the speed of a change as a ratio on a noisy machine.

    python benchmarks/compare_trees.py BASE [--head HEAD] [--repeats 3] [--threads 1] -- BENCH-ARGS...

``BASE`` (and ``--head``, default: this working tree) is any git revision. Each is checked out into a
temporary git worktree, unless it is the working tree itself, and run with its own sources first on
``PYTHONPATH`` (each tree keeps its own Numba cache, so the first round, which compiles, is not timed).
The two trees then run ``floodsph bench BENCH-ARGS`` one after the other, ``--repeats`` times, so that
both see the same load. Printed: each run's M particle-steps/s, the medians and head/base.
The worktrees are removed at the end.

Example (the pair batches of docs/performance.md)::

    python benchmarks/compare_trees.py f4e5f7d --head 5cb1876 --repeats 3 --threads 1 -- --particles 20000 --steps 300
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]


def _bench(tree: Path, threads: int, args: list[str], out: Path) -> float:
    env = dict(os.environ, PYTHONPATH=str(tree), NUMBA_NUM_THREADS=str(threads))
    subprocess.run([sys.executable, "-m", "floodsph", "bench", *args, "--json", str(out)], cwd=tree, env=env,
                   check=True, stdout=subprocess.DEVNULL)
    return json.loads(out.read_text())["particle_steps_per_s"] / 1e6


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    bench_args = argv[argv.index("--") + 1:] if "--" in argv else []
    own = argv[: argv.index("--")] if "--" in argv else argv
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("base", help="git revision of the baseline")
    p.add_argument("--head", default=None, help="git revision to compare (default: the working tree)")
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--threads", type=int, default=1, help="NUMBA_NUM_THREADS of both (default 1)")
    args = p.parse_args(own)
    with tempfile.TemporaryDirectory(prefix="floodsph-trees-") as tmp:
        trees = {}
        added = []
        try:
            for name, rev in (("base", args.base), ("head", args.head)):
                if rev is None:
                    trees[name] = REPO
                    continue
                path = Path(tmp) / name
                made = subprocess.run(["git", "-C", str(REPO), "worktree", "add", "--detach", str(path), rev],
                                      stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
                if made.returncode != 0:
                    print(f"compare_trees: cannot check out {rev!r}: {made.stderr.strip()}", file=sys.stderr)
                    return 2
                added.append(path)
                trees[name] = path
            out = Path(tmp) / "bench.json"
            for tree in trees.values():  # compile (or load the cache), not timed
                _bench(tree, args.threads, [*bench_args, "--steps", "2"], out)
            rates = {name: [] for name in trees}
            for _ in range(args.repeats):
                for name, tree in trees.items():
                    rates[name].append(_bench(tree, args.threads, bench_args, out))
                    print(f"{name}: {rates[name][-1]:.3f} M particle-steps/s", flush=True)
        finally:  # every worktree this script added, also when a later step failed
            for path in added:
                subprocess.run(["git", "-C", str(REPO), "worktree", "remove", "--force", str(path)], check=False)
    med = {name: statistics.median(v) for name, v in rates.items()}
    print(f"{args.threads} thread(s), floodsph bench {' '.join(bench_args)}")
    print(f"medians: base {med['base']:.3f}, head {med['head']:.3f} M particle-steps/s; head/base {med['head'] / med['base']:.3f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
