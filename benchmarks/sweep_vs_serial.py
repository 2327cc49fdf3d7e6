"""Wall time of a `floodsph sweep` against the same members run one after another, in one invocation.

    python benchmarks/sweep_vs_serial.py [--out DIR] [--workers 2] [--dx 0.02] [--t-end 2.0] [--four]

The sweep is issue 16's: dambreak-inflow with the slot velocity 0.25, 0.5 and 1.0 m/s (``--four``:
0.25, 0.5, 0.75 and 1.0 m/s, two members per worker on 2 workers). It runs as
`floodsph sweep ... --workers W` (one Numba thread per member), then the three members run one after
another with `floodsph run`, once with one thread each (the members' own setting) and once with
every core (what a user would otherwise do). Each figure is the wall time of the whole command,
start-up included; the ratios are taken within this one invocation. Writes DIR/sweep_vs_serial.json.
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

THREE = ["[0,0.25]", "[0,0.5]", "[0,1.0]"]
FOUR = ["[0,0.25]", "[0,0.5]", "[0,0.75]", "[0,1.0]"]
KEY = "open_boundary.0.velocity.value"


def _timed(cmd: list[str], env: dict) -> float:
    t0 = time.perf_counter()
    subprocess.run(cmd, check=True, env=env, stdout=subprocess.DEVNULL)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=Path("runs/bench-sweep"))
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--dx", default="0.02")
    ap.add_argument("--t-end", default="2.0")
    ap.add_argument("--four", action="store_true", help="four members instead of issue 16's three")
    args = ap.parse_args()
    values = FOUR if args.four else THREE
    if args.out.exists():
        shutil.rmtree(args.out)  # the benchmark's own scratch folder
    args.out.mkdir(parents=True)
    exe = [sys.executable, "-m", "floodsph"]
    common = ["--dx", args.dx, "--t-end", args.t_end, "--no-progress"]
    env = dict(os.environ)
    sweep_s = _timed(exe + ["sweep", "dambreak-inflow", "--vary", f"{KEY}=[{','.join(values)}]", "--workers",
                            str(args.workers), "--out", str(args.out / "sweep")] + common, env)
    serial = {}
    for threads in (1, os.cpu_count() or 1):
        env_t = {**env, "NUMBA_NUM_THREADS": str(threads)}
        total = 0.0
        for i, v in enumerate(values):
            total += _timed(exe + ["run", "dambreak-inflow", "--set", f"{KEY}={v}", "--out",
                                   str(args.out / f"serial-{threads}t-{i}")] + common, env_t)
        serial[threads] = total
    result = {"members": len(values), "workers": args.workers, "dx": float(args.dx), "t_end": float(args.t_end),
              "sweep_s": sweep_s, **{f"serial_{t}_threads_s": s for t, s in serial.items()},
              **{f"sweep_over_serial_{t}_threads": sweep_s / s for t, s in serial.items()}}
    (args.out / "sweep_vs_serial.json").write_text(json.dumps(result, indent=1) + "\n")
    print(json.dumps(result, indent=1))


if __name__ == "__main__":
    main()
