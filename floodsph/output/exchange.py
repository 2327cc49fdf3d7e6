"""exchange.csv and exchange.png of a coupled run: the manholes' discharge, sewer head and street level per routing step."""

from __future__ import annotations

import csv
import io
from pathlib import Path

import numpy as np

from ..coupling.coupler import EXCHANGE_COLUMNS
from .atomic import atomic_write_bytes, atomic_write_text, recorded

EXCHANGE_NAME = "exchange.csv"
EXCHANGE_PNG = "exchange.png"
#: the figure shows the exchanged discharge as a running mean over this many routing steps
MEAN_STEPS = 10
#: what each column of exchange.csv holds (the header comment)
EXCHANGE_HEADER = (
    "# floodsph sewer exchange, one row per manhole per SWMM routing step. time_s: end of the step [s]; "
    "head_sewer_m, level_surface_m: SWMM's node head (in floodsph's frame) and the street's level over the "
    "opening at time_s [m]; discharge_m3s: the mean discharge that crossed the opening over the step "
    "(> 0 up into the street; both books hold it) [m3/s]; regime and discharge_target_m3s: the exchange "
    "law's regime and relaxed, capped discharge imposed over the step [m3/s]; discharge_sewer_m3s: what SWMM was given "
    "over the step (the exchanged volume smoothed over a few steps; the totals agree) [m3/s]"
)


def format_rows(rows) -> str:
    """exchange.csv's text for ``rows`` (dicts with EXCHANGE_COLUMNS)."""
    buf = io.StringIO()
    buf.write(EXCHANGE_HEADER + "\n")
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(EXCHANGE_COLUMNS)
    for r in rows:
        w.writerow([r[c] if isinstance(r[c], str) else repr(float(r[c])) for c in EXCHANGE_COLUMNS])  # exact: resume replays it
    return buf.getvalue()


def write_exchange_csv(run_dir: Path, rows, manifest=None) -> Path:
    """Write ``run_dir/exchange.csv`` atomically (listed in ``manifest``)."""
    path = Path(run_dir) / EXCHANGE_NAME
    with recorded(manifest, path):
        atomic_write_text(path, format_rows(rows), fsync=False)
    return path


def read_exchange_csv(path: Path) -> list[dict]:
    """The rows of an exchange.csv (numbers as floats, node and regime as strings); a truncated last
    line (a crash mid-write of an older file) is dropped."""
    lines = [line for line in Path(path).read_text(encoding="utf-8").splitlines() if line and not line.startswith("#")]
    if not lines:
        return []
    reader = csv.reader(lines)
    header = next(reader)
    missing = [c for c in EXCHANGE_COLUMNS if c not in header]
    if missing:
        raise ValueError(f"{path} lacks the column(s) {missing}")
    rows = []
    for fields in reader:
        if len(fields) != len(header):
            continue
        r = dict(zip(header, fields))
        try:
            rows.append({c: (r[c] if c in ("node", "regime") else float(r[c])) for c in EXCHANGE_COLUMNS})
        except ValueError:
            continue
    return rows


def plot_exchange(rows, png: Path, crests: dict[str, float], manifest=None) -> Path | None:
    """exchange.png: per manhole, the exchanged discharge over time (above) and the sewer head against
    the street level and the crest (below). None if there are no rows."""
    if not rows:
        return None
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    nodes = list(dict.fromkeys(r["node"] for r in rows))
    fig, axes = plt.subplots(2, len(nodes), figsize=(6.0 * len(nodes), 6.5), sharex=True, squeeze=False)
    for j, node in enumerate(nodes):
        sel = [r for r in rows if r["node"] == node]
        t = np.array([r["time_s"] for r in sel])
        q = np.array([r["discharge_m3s"] for r in sel])
        qt = np.array([r["discharge_target_m3s"] for r in sel])
        ax = axes[0, j]
        ax.axhline(0.0, color="0.6", lw=0.8)
        # whole particles cross in layers: the exchanged discharge is shown as a running mean over MEAN_STEPS steps
        dt = np.diff(np.concatenate([[0.0], t]))
        volume = np.concatenate([[0.0], np.cumsum(q * dt)])
        k = min(MEAN_STEPS, len(t))
        t_all = np.concatenate([[t[0] - dt[0]], t])
        qm = (volume[k:] - volume[:-k]) / (t_all[k:] - t_all[:-k])
        tm = 0.5 * (t_all[k:] + t_all[:-k])
        ax.fill_between(tm, 0.0, qm, where=qm >= 0, color="tab:blue", alpha=0.35, label="sewer → street")
        ax.fill_between(tm, 0.0, qm, where=qm <= 0, color="tab:orange", alpha=0.35, label="street → sewer")
        ax.plot(tm, qm, color="tab:blue", lw=0.8, label=f"exchanged (mean over {k} routing steps)")
        ax.step(t, qt, where="pre", color="k", lw=0.9, label="exchange law (relaxed, capped)")
        ax.set_ylabel("discharge Q [m³/s]")
        ax.set_title(f"manhole {node}")
        ax.legend(loc="best", fontsize=8)
        ax = axes[1, j]
        ax.plot(t, [r["head_sewer_m"] for r in sel], color="tab:blue", label="sewer head H1")
        ax.plot(t, [r["level_surface_m"] for r in sel], color="tab:green", label="street level H2")
        if node in crests:
            ax.axhline(crests[node], color="0.3", ls="--", lw=0.9, label="crest Z")
        ax.set_xlabel("time [s]")
        ax.set_ylabel("elevation [m]")
        ax.legend(loc="best", fontsize=8)
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=110)
    plt.close(fig)
    png = Path(png)
    with recorded(manifest, png):
        atomic_write_bytes(png, buf.getvalue())
    return png
