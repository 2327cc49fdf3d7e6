"""Lobovsky's wall pressures side by side: for each run folder of the lobovsky case (one per wall/viscosity
option set), the wave's arrival at sensors 1–4 and the RMSE of p/(ρgH) in the impact and after-impact windows.

    python benchmarks/wall_pressures.py "LABEL=RUN_DIR" ["LABEL=RUN_DIR" ...] > table.md

RUN_DIR is the lobovsky run folder (e.g. ROOT/lobovsky of `floodsph validate lobovsky --out ROOT`). The
scoring is the validation's own (floodsph.validation.gauges.score_pressures): arrival = first sample with
p ≥ 0.5 ρgH, T = t √(g/H).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from floodsph.analysis.metrics import gauge_errors
from floodsph.analysis.references import reference_columns
from floodsph.validation.gauges import IMPACT_LEVEL, first_at_or_above, pressure_series
from floodsph.validation.problems import PROBLEMS


def main(argv: list[str]) -> int:
    if not argv or any("=" not in a for a in argv):
        print(__doc__, file=sys.stderr)
        return 2
    runs = [a.split("=", 1) for a in argv]
    prm = PROBLEMS["lobovsky"].params
    cols = reference_columns(prm.pressure_file)
    T_ref = cols[prm.T_column]
    print("| sensor | quantity | experiment | " + " | ".join(label for label, _ in runs) + " |")
    print("|---|---|---|" + "---|" * len(runs))
    for gauge, column in prm.pressure_gauges:
        series = [pressure_series(Path(run), gauge) for _, run in runs]
        arrival = [first_at_or_above(T, p, IMPACT_LEVEL) for T, p in series]
        exp = first_at_or_above(T_ref, cols[column], IMPACT_LEVEL)
        print(f"| {gauge} | arrival T | {exp:.2f} | " + " | ".join(f"{a:.2f}" for a in arrival) + " |")
        for name, lo, hi in prm.pressure_windows:
            errs = [gauge_errors(T, p, T_ref, cols[column], 1.0, (lo, hi))["pct"] for T, p in series]
            print(f"| {gauge} | RMSE/ρgH {name} [%] | – | " + " | ".join(
                "–" if not np.isfinite(e) else f"{e:.1f}" for e in errs) + " |")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
