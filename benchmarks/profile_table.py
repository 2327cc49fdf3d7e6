"""Markdown table of the per-phase profiles of runs made with ``floodsph run --profile``.

    python benchmarks/profile_table.py LABEL=RUN_DIR/summary.json [LABEL=…] > table.md

One column per run: the share of the time loop each phase took and its µs per step; the header
rows give the particles, steps and ns per particle-step.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from floodsph.profiling import PHASES


def main(argv: list[str]) -> int:
    if not argv:
        print(__doc__, file=sys.stderr)
        return 2
    runs = []
    for arg in argv:
        label, _, path = arg.partition("=")
        summary = json.loads(Path(path).read_text(encoding="utf-8"))
        if "profile" not in summary:
            print(f"error: {path} has no profile (run it with --profile)", file=sys.stderr)
            return 2
        runs.append((label, summary))
    print("| phase | " + " | ".join(label for label, _ in runs) + " |")
    print("|---|" + "---|" * len(runs))
    rows = [("particles (max)", lambda s: f"{s['particles_max']:,}"),
            ("steps profiled", lambda s: f"{s['profile']['steps']:,}"),
            ("threads", lambda s: str(s["threads"])),
            ("ns per particle-step", lambda s: f"{s['profile']['ns_per_particle_step']:.0f}")]
    for name, cell in rows:
        print(f"| {name} | " + " | ".join(cell(s) for _, s in runs) + " |")
    for name, what in [*PHASES, ("other", "Python between kernels and phases")]:
        what = what.replace("|", "\\|")  # a pipe would split the markdown cell
        cells = []
        for _, s in runs:
            ph = s["profile"]["phases"].get(name)
            cells.append(f"{100 * ph['share']:.1f} % ({ph['us_per_step']:.0f} µs)" if ph else "–")
        if any(c != "–" for c in cells):
            print(f"| `{name}` — {what} | " + " | ".join(cells) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
