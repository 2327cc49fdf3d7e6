"""The manhole exchange law (physics/manhole.py) against Rubinato et al.'s (2017) 36 steady tests: the law's ratio to each measurement."""

from __future__ import annotations

import csv
import math
import statistics
from pathlib import Path

from floodsph.analysis.references import data_dir
from floodsph.physics.manhole import REGIME_NAMES, ExchangeLaw, exchange

#: the packaged table (floodsph/data/validation/), the paper's Table 2
RUBINATO_STEADY = "validation/rubinato2017_manhole_exchange_steady.csv"
#: the rig: a circular manhole of this diameter [m], its crest this far above the pipe invert [m]
RUBINATO_DIAMETER_M = 0.24
RUBINATO_CREST_M = 0.478


def rubinato_ratios(path: Path | None = None, law: ExchangeLaw = ExchangeLaw()) -> list[dict]:
    """One dict per steady test: scenario, measured and law discharge [l/s], law ÷ measured, the law's
    regime. H1 is the pipe's pressure head (S1 is not surcharged: below the crest), H2 = Z + h_s
    (S4 floods a dry floodplain: H2 = Z). ``path`` defaults to the packaged table."""
    path = Path(path) if path is not None else data_dir() / RUBINATO_STEADY
    z = RUBINATO_CREST_M
    area, perimeter = math.pi * RUBINATO_DIAMETER_M**2 / 4, math.pi * RUBINATO_DIAMETER_M
    with path.open() as fh:
        rows = list(csv.DictReader(line for line in fh if not line.startswith("#")))
    out = []
    for row in rows:
        hs = float(row["h_s_m"]) if row["h_s_m"] else 0.0
        h1 = float(row["h_p_m"]) if row["h_p_m"] else z - 1.0
        q, regime = exchange(h1, z + hs, z, area, perimeter, law)
        measured = float(row["q_e_lps"])
        law_lps = abs(float(q)) * 1000.0
        out.append({"scenario": row["scenario"], "measured_lps": measured, "law_lps": law_lps,
                    "ratio": law_lps / measured, "upward": bool(q > 0), "regime": REGIME_NAMES[int(regime)],
                    "h_s_m": hs, "head_above_crest_m": h1 - z if row["h_p_m"] else None})
    return out


def ratio_table(rows: list[dict]) -> list[str]:
    """Markdown lines: per scenario, the number of tests, min / median / max of law ÷ measured, the regimes."""
    lines = ["| scenario | tests | law / measured: min | median | max | regimes of the law |",
             "|---|---|---|---|---|---|"]
    for sc in sorted({r["scenario"] for r in rows}):
        rs = [r["ratio"] for r in rows if r["scenario"] == sc]
        regimes = ", ".join(sorted({r["regime"] for r in rows if r["scenario"] == sc}))
        lines.append(f"| {sc} | {len(rs)} | {min(rs):.3f} | {statistics.median(rs):.3f} | {max(rs):.3f} | {regimes} |")
    return lines
