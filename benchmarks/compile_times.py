"""Where a cold start's JIT time goes: the Numba compile time of each function a floodsph command compiles.

    python benchmarks/compile_times.py run dambreak-dry --dx 0.025 --t-end 0.01 --out runs/jit --no-progress
    python benchmarks/compile_times.py --top 10 bench --dim 3 --particles 3000 --steps 2

Everything after the options is a floodsph command line, run in this process with an empty Numba cache
(a temporary NUMBA_CACHE_DIR, so nothing is loaded from an earlier compile; ``--cache-dir`` keeps one).
Prints the command's wall time and, per Python function, the seconds spent compiling it (a function's
time includes that of the functions it compiles in turn; inlined ones are part of their caller's) and
how many signatures it was compiled for. Numba's ``numba:compile`` events give the times.
"""

from __future__ import annotations

import argparse
import collections
import os
import sys
import tempfile
import time


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--top", type=int, default=20, help="how many functions to list (default 20)")
    parser.add_argument("--cache-dir", help="NUMBA_CACHE_DIR to use (default: a new empty folder)")
    parser.add_argument("command", nargs=argparse.REMAINDER, help="the floodsph command line")
    args = parser.parse_args(argv)
    if not args.command:
        parser.error("give a floodsph command, e.g. run dambreak-dry --dx 0.025 --t-end 0.01")
    with tempfile.TemporaryDirectory(prefix="floodsph-jit-") as empty:
        os.environ["NUMBA_CACHE_DIR"] = args.cache_dir or empty  # before numba is first imported
        from numba.core import event

        seconds = collections.Counter()
        signatures = collections.Counter()

        class CompileTimes(event.Listener):
            def __init__(self):
                self.started = {}

            def on_start(self, ev):
                self.started[id(ev.data["dispatcher"]), str(ev.data["args"])] = time.perf_counter()

            def on_end(self, ev):
                key = (id(ev.data["dispatcher"]), str(ev.data["args"]))
                name = ev.data["dispatcher"].py_func.__qualname__
                seconds[name] += time.perf_counter() - self.started.pop(key)
                signatures[name] += 1

        event.register("numba:compile", CompileTimes())
        from floodsph.cli import main as floodsph_main

        t0 = time.perf_counter()
        try:
            code = floodsph_main(args.command)
        except SystemExit as exc:
            code = exc.code
        wall = time.perf_counter() - t0
    print(f"floodsph {' '.join(args.command)}: exit {code}, {wall:.1f} s wall")
    print(f"{'compile [s]':>12}  signatures  function")
    for name, s in seconds.most_common(args.top):
        print(f"{s:12.2f}  {signatures[name]:10d}  {name}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
