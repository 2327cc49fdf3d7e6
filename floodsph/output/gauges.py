"""GaugeRecorder: surface-height and point gauges sampled during a run, each kept as an atomic CSV."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from floodsph.config.schema import GAUGE_NAME_PATTERN, POINT_QUANTITIES
from floodsph.output.atomic import atomic_write_text, recorded
from floodsph.particles import KIND_FLUID, ParticleSet
from floodsph.sampling.kernel_sum import shepard
from floodsph.sampling.surface import free_surface_profile

GAUGES_DIR = "gauges"
_NAME_RE = re.compile(GAUGE_NAME_PATTERN)
_AXES = {2: ("x", "z"), 3: ("x", "y", "z")}


def _get(obj: Any, key: str, default: Any = None) -> Any:
    if isinstance(obj, dict):
        return obj.get(key, default)
    return getattr(obj, key, default)


def point_columns(quantities, dim: int) -> list[str]:
    """CSV column names of a point gauge, in canonical order: pressure_pa, velocity_<axis>_ms…, density_kgm3."""
    unknown = set(quantities) - set(POINT_QUANTITIES)
    if unknown:
        raise ValueError(f"unknown point-gauge quantities {sorted(unknown)}; allowed: {POINT_QUANTITIES}")
    cols = ["time_s"]
    if "pressure" in quantities:
        cols.append("pressure_pa")
    if "velocity" in quantities:
        cols += [f"velocity_{a}_ms" for a in _AXES[dim]]
    if "density" in quantities:
        cols.append("density_kgm3")
    return cols


def _fmt(v: float) -> str:
    return "nan" if math.isnan(v) else f"{v:.10g}"


class _Gauge:
    def __init__(self, spec: Any, dim: int, h: float, threshold: float):
        self.kind = _get(spec, "kind")
        self.name = str(_get(spec, "name"))
        if not _NAME_RE.match(self.name):
            raise ValueError(f"gauge name {self.name!r} must match {_NAME_RE.pattern} (it names a file)")
        if self.kind == "surface":
            y = _get(spec, "y")  # 3D: the line at (x, y)
            x = np.atleast_1d(np.asarray(_get(spec, "x") if y is None else [_get(spec, "x"), y], dtype=np.float64))
            if x.size != dim - 1:
                raise ValueError(f"surface gauge {self.name}: x needs {dim - 1} coordinate(s), got {x.tolist()}")
            self.where = x
            self.columns = ["time_s", "eta_m"]
            at = ", ".join(f"{a}={c:g}" for a, c in zip(_AXES[dim], x))
            self.comment = (
                f"# floodsph gauge {self.name}: surface height at {at} m; time [s], eta [m] (free-surface "
                f"height: first drop of the kernel fluid fraction below {threshold:g}, walls solid)"
            )
        elif self.kind == "point":
            p = np.asarray(_get(spec, "position"), dtype=np.float64).ravel()
            if p.size != dim:
                raise ValueError(f"point gauge {self.name}: position needs {dim} coordinates, got {p.tolist()}")
            q = tuple(_get(spec, "quantities", POINT_QUANTITIES) or ())
            if not q:
                raise ValueError(f"point gauge {self.name}: no quantities requested")
            self.where = p
            self.quantities = q
            self.columns = point_columns(q, dim)
            units = {"pressure": "pressure [Pa]", "velocity": "velocity [m/s]", "density": "density [kg/m^3]"}
            self.comment = (
                f"# floodsph gauge {self.name}: point at ({', '.join(f'{c:g}' for c in p)}) m; time [s], "
                + ", ".join(units[k] for k in POINT_QUANTITIES if k in q)
                + f"; Shepard interpolation over fluid particles within 2h = {2 * h:g} m (nan: none)"
            )
        else:
            raise ValueError(f"gauge {self.name}: kind must be 'surface' or 'point', got {self.kind!r}")
        self.rows: list[list[float]] = []


class GaugeRecorder:
    """Samples gauges and keeps ``run_dir/gauges/<name>.csv`` for each, rewritten atomically at each
    record (or, for samples taken with ``write=False``, at the next :meth:`flush`).

    ``gauges``: objects (or dicts) with ``kind`` = "surface" (``name``, ``x`` [m]; (x, y) in 3D) or
    "point" (``name``, ``position`` [m], ``quantities`` ⊂ {"pressure", "velocity", "density"}).
    Surface heights use :func:`free_surface_profile` (threshold method) on vertical lines sampled at
    ``dz`` (default dx/4) [m] from 2h below ``z_range[0]`` up to ``z_range[1]`` [m], so the bed's
    wall particles are always seen. Point values are Shepard interpolations
    Σ V_j f_j W / Σ V_j W over FLUID particles within 2h (NaN when there is none).
    With ``resume=True`` existing CSV rows are loaded and those at or after the next recorded time
    are dropped (restart from a checkpoint). With a ``manifest``
    (:class:`floodsph.output.run_folder.RunManifest`) the CSVs are listed in it and their hashes recorded.
    """

    def __init__(
        self,
        run_dir: Path,
        gauges: list[Any],
        h: float,
        dim: int,
        z_range: tuple[float, float],
        dx: float,
        threshold: float = 0.5,
        dz: float | None = None,
        resume: bool = False,
        manifest=None,
    ):
        self.dir = Path(run_dir) / GAUGES_DIR
        self.manifest = manifest
        self.h, self.dim, self.dx, self.threshold = float(h), int(dim), float(dx), float(threshold)
        self.z_lo, self.z_hi = float(z_range[0]) - 2.0 * self.h, float(z_range[1])
        self.dz = float(dz) if dz is not None else self.dx / 4.0
        self.gauges = [_Gauge(g, self.dim, self.h, self.threshold) for g in gauges]
        names = [g.name for g in self.gauges]
        if len(set(names)) != len(names):
            raise ValueError(f"gauge names must be unique, got {names}")
        self._unwritten = False  #: rows sampled since the CSVs were last written
        self.surface = [g for g in self.gauges if g.kind == "surface"]
        self.point = [g for g in self.gauges if g.kind == "point"]
        if self.gauges:
            self.dir.mkdir(parents=True, exist_ok=True)
        if resume:
            for g in self.gauges:
                g.rows = _read_rows(self.path(g.name), len(g.columns))

    def path(self, name: str) -> Path:
        return self.dir / f"{name}.csv"

    def record(self, time: float, particles: ParticleSet, write: bool = True) -> dict[str, list[float]]:
        """Sample every gauge at simulated time ``time`` [s]; returns {name: row}. The rows at or after
        ``time`` (a resumed run's) are replaced; ``write``: rewrite the CSVs now (else at :meth:`flush`)."""
        if not self.gauges:
            return {}
        n = particles.n
        pos, kind = particles.pos[:n], particles.kind[:n]
        mass, rho = particles.mass[:n], particles.rho[:n]
        out: dict[str, list[float]] = {}
        if self.surface:
            xs = np.array([g.where for g in self.surface])
            eta = free_surface_profile(
                pos, mass, rho, kind, self.h, self.dim, xs if self.dim > 2 else xs[:, 0],
                self.z_lo, self.z_hi, self.dz, self.threshold, "threshold",
            )
            for g, e in zip(self.surface, eta):
                out[g.name] = [float(time), float(e)]
        if self.point:
            fluid = kind == KIND_FLUID
            values = np.column_stack([particles.press[:n], particles.vel[:n], rho])[fluid]
            pts = np.array([g.where for g in self.point])
            interp = shepard(pts, pos[fluid], mass[fluid] / rho[fluid], values, self.h, self.dim)
            for g, v in zip(self.point, interp):
                row = [float(time)]
                if "pressure" in g.quantities:
                    row.append(float(v[0]))
                if "velocity" in g.quantities:
                    row += [float(c) for c in v[1 : 1 + self.dim]]
                if "density" in g.quantities:
                    row.append(float(v[1 + self.dim]))
                out[g.name] = row
        for g in self.gauges:
            if g.rows and g.rows[-1][0] >= time:
                g.rows = [r for r in g.rows if r[0] < time]
            g.rows.append(out[g.name])
        self._unwritten = True
        if write:
            self.flush()
        return out

    def flush(self) -> None:
        """Rewrite every gauge CSV (atomically) with the rows sampled so far, if any is not written yet."""
        if not self.gauges or not self._unwritten:
            return
        with recorded(self.manifest, *(self.path(g.name) for g in self.gauges)):
            for g in self.gauges:
                self._write(g)
        self._unwritten = False

    def _write(self, g: _Gauge) -> None:
        lines = [g.comment, ",".join(g.columns)] + [",".join(_fmt(v) for v in r) for r in g.rows]
        atomic_write_text(self.path(g.name), "\n".join(lines) + "\n")

    def close(self) -> None:
        """Write the rows sampled since the last flush."""
        self.flush()


def _read_rows(path: Path, ncol: int) -> list[list[float]]:
    if not path.is_file():
        return []
    rows = []
    for line in path.read_text(encoding="utf-8").splitlines():
        if not line or line.startswith("#") or line.startswith("time_s"):
            continue
        vals = [float(v) for v in line.split(",")]
        if len(vals) == ncol:
            rows.append(vals)
    return rows


def read_gauge_csv(path: Path) -> tuple[str, dict[str, np.ndarray]]:
    """(comment line, {column: array}) of a gauge CSV written by :class:`GaugeRecorder`."""
    lines = Path(path).read_text(encoding="utf-8").splitlines()
    comment = "\n".join(ln for ln in lines if ln.startswith("#"))
    body = [ln for ln in lines if ln and not ln.startswith("#")]
    names = body[0].split(",")
    data = np.array([[float(v) for v in ln.split(",")] for ln in body[1:]]).reshape(-1, len(names))
    return comment, {name: data[:, i] for i, name in enumerate(names)}
