"""Scoring validation runs against their references: results, error measures, per-problem scorers.

Every scorer reads a finished run folder (HDF5 frames through :mod:`floodsph.output.reader`, the
resolved ``config.toml``, ``summary.json``) and the packaged reference data
(:func:`floodsph.analysis.references.load_reference_csv`), and returns a list of :class:`Metric`
(the numbers), :class:`Panel` (the data of one figure) and notes. Definitions of every measure:

- **Profile RMSE / MPE** (:func:`profile_errors`, the study's eqs. 1–2): the SPH free-surface height
  η(x) at N = 1000 cell-centred stations over the problem's x range
  (:func:`floodsph.analysis.metrics.stations`), the reference linearly interpolated at the same
  stations (:func:`floodsph.analysis.metrics.sample_reference`);
  RMSE = √(Σ (h_ref − η)² / N) [m]; MPE = 100/N' Σ |h_ref − η| / h_ref [%] over the N' stations
  with a wet reference (h_ref > 1e-9 m). A NaN (dry) SPH station propagates to both (it fails).
  η is computed by both definitions of :func:`floodsph.analysis.surface.free_surface_profile`
  ("threshold": fluid-fraction crossing of the frame's ``surface_threshold``; "integral": bed
  height plus the integrated fluid fraction, like VOF Σα dz), sampled at dz = Δl/4 from 2h below
  the domain's z_min to h above its z_max (as ``floodsph profile``).
- **Jet spread** (:mod:`floodsph.validation.jet`): max |x − 0.6 m| over dyed fluid particles within
  0.03 m of the local free surface. Scored as one value per time: ``rmse_m`` = |s − s_ref| [m],
  ``mpe_pct`` = 100 |s − s_ref| / s_ref; the tolerance "within 20 % or 0.03 m, whichever is larger"
  is written as ``tolerance_mpe_pct`` = 100 · max(0.20, 0.03 m / s_ref).
- **Surge front** (:func:`surge_front_series`): x_front = max x of the fluid particles + Δl/2 in
  every saved frame; Z = (x_front − x_wall)/L, T = t √(2g/L) (L the column width, x_wall its left
  edge, g the run's gravity); Z_SPH is interpolated linearly in T at each reference point with
  T ∈ [0.8, 2.5]; relative error e_i = |Z_SPH − Z_ref| / Z_ref. ``mpe_pct`` = 100 mean e_i,
  ``rmse_m`` = L · √(mean (Z_SPH − Z_ref)²) [m]; pass = max e_i ≤ 5 % (the max is in the detail);
  ``time`` is null (the metric covers the window).
- **Hydrostatic** (:func:`hydrostatic_errors`): in the last frame, over the fluid particles more
  than 3 Δl below the still-water depth H (the initial fluid box top), the pressure head error
  p/(ρ0 g) − (H − z): ``rmse_m`` its RMS [m of water], ``mpe_pct`` = 100 mean
  |p − ρ0 g (H − z)| / (ρ0 g (H − z)).
- **Gauge water levels** (:func:`gauge_errors`, :func:`score_gauges`): each surface gauge's
  ``time_s,eta_m`` CSV as T = t √(g/H), h/H (h = η − the fluid box's bottom, H the initial column
  height, g the run's gravity); the SPH series is interpolated linearly in T at every sample of each
  experimental column for that gauge with T in the window [0, 6] (NaN outside the SPH time range or
  where the gauge read no surface: it fails). ``rmse_m`` = H · RMS(Δ h/H) [m]; ``mpe_pct`` =
  100 · RMSE / H — the RMSE as a percentage of H, **not** a mean percentage error (the experiment's h
  is 0 before the wave arrives); pass = 100 · RMSE / H ≤ 10 %; ``time`` is null (a window).
"""

from __future__ import annotations

import functools
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from floodsph.analysis.metrics import mpe_details, rmse, sample_reference, stations
from floodsph.analysis.profile import profile_parameters, read_run_config
from floodsph.analysis.references import load_reference_csv, stoker_depth
from floodsph.analysis.surface import free_surface_profile
from floodsph.output.reader import frame_at_time, frame_times, read_frame
from floodsph.particles import KIND_FLUID, KIND_WALL
from floodsph.validation.jet import jet_spread, spread_any
from floodsph.validation.problems import N_STATIONS

if TYPE_CHECKING:  # pragma: no cover
    from floodsph.validation.problems import Problem, ProfileRef

FRAME_TOL_S = 1e-6  #: a frame counts as "at t" within this many seconds
JSON_METRIC_KEYS = ("reference", "time", "rmse_m", "mpe_pct", "tolerance_mpe_pct", "passed")
JSON_PROBLEM_KEYS = ("name", "dx", "wall_time_s", "metrics")


# --------------------------------------------------------------------------- results


def judge(mpe_pct: float, tolerance_pct: float | None) -> bool | None:
    """None (report only) without a tolerance, else mpe ≤ tolerance (NaN fails)."""
    if tolerance_pct is None:
        return None
    return bool(math.isfinite(mpe_pct) and mpe_pct <= tolerance_pct * (1.0 + 1e-12))


@dataclass
class Metric:
    """One scored comparison. ``reference`` names both sides: "<reference> / <what is scored>".

    ``passed`` is None for report-only rows; ``time`` [s] is None for a metric over a time window.
    ``n_points``, ``detail`` and ``study`` (the study's own values, shown beside) are report-only
    and not written to the JSON (which has exactly :data:`JSON_METRIC_KEYS`)."""

    reference: str
    time: float | None
    rmse_m: float
    mpe_pct: float
    tolerance_mpe_pct: float | None = None
    passed: bool | None = None
    n_points: int = 0
    detail: str = ""
    study: str = ""

    def to_json(self) -> dict[str, Any]:
        def num(v):
            return None if v is None or not math.isfinite(float(v)) else float(v)

        return {
            "reference": self.reference,
            "time": num(self.time),
            "rmse_m": num(self.rmse_m),
            "mpe_pct": num(self.mpe_pct),
            "tolerance_mpe_pct": num(self.tolerance_mpe_pct),
            "passed": None if self.passed is None else bool(self.passed),
        }


@dataclass
class Panel:
    """Data of one figure (drawn by :mod:`floodsph.validation.report`).

    ``scatter``: {"x", "y", "c" (colour values or None), "clabel", "cmap"} for the fluid, optional
    "wall_x", "wall_y" drawn grey; ``lines``: dicts {"x", "y", "label"} plus optional matplotlib
    keywords ("color", "ls", "lw", "marker"); ``vlines``: {"x", "label", "color", "ls"};
    ``span``: (x0, x1) shaded; ``xlim``/``ylim``; ``equal``: equal aspect."""

    filename: str
    title: str
    xlabel: str = "x [m]"
    ylabel: str = "z [m]"
    scatter: dict | None = None
    lines: list[dict] = field(default_factory=list)
    vlines: list[dict] = field(default_factory=list)
    span: tuple[float, float] | None = None
    xlim: tuple[float, float] | None = None
    ylim: tuple[float, float] | None = None
    equal: bool = False
    caption: str = ""


@dataclass
class ProblemResult:
    """Everything the report says about one problem. ``status``: "ok", "unstable" (scored from the
    frames written before the failure), "missing" (no run to score), "error" (bad input) or
    "skipped" (not set up)."""

    name: str
    title: str = ""
    dx: float | None = None
    wall_time_s: float | None = None
    status: str = "ok"
    message: str = ""
    run_dir: str | None = None
    cost: dict[str, Any] = field(default_factory=dict)
    metrics: list[Metric] = field(default_factory=list)
    panels: list[Panel] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    tolerance: str = ""

    @property
    def judged(self) -> list[Metric]:
        return [m for m in self.metrics if m.passed is not None]

    @property
    def passed(self) -> bool | None:
        """True if every judged metric passed, False if one failed (or the run failed), None if
        nothing is judged (report-only problem)."""
        if self.status in ("missing", "error"):
            return False
        judged = self.judged
        if not judged:
            return None
        return all(m.passed for m in judged)

    def to_json(self) -> dict[str, Any]:
        def num(v):
            return None if v is None or not math.isfinite(float(v)) else float(v)

        return {"name": self.name, "dx": num(self.dx), "wall_time_s": num(self.wall_time_s),
                "metrics": [m.to_json() for m in self.metrics]}


# --------------------------------------------------------------------------- error measures


def profile_errors(x, eta, x_ref, h_ref, min_depth: float = 1e-9) -> tuple[float, float, int]:
    """(RMSE [m], MPE [%], stations used for the MPE) of η at stations ``x`` [m] against the
    reference (x_ref, h_ref) interpolated linearly at the same stations (see the module docstring)."""
    h = sample_reference(x_ref, h_ref, x)
    return profile_errors_sampled(h, eta, min_depth)


def profile_errors_sampled(h_ref, eta, min_depth: float = 1e-9) -> tuple[float, float, int]:
    """(RMSE [m], MPE [%], points used) of η against a reference already at the same stations."""
    m, n_used = mpe_details(h_ref, eta, min_depth)
    return rmse(h_ref, eta), m, n_used


def spread_errors(spread: float, spread_ref: float, rel_tol: float = 0.20,
                  abs_tol_m: float = 0.03) -> tuple[float, float, float, bool]:
    """(|s − s_ref| [m], 100 |s − s_ref|/s_ref [%], tolerance [%] = 100 max(rel_tol, abs_tol/s_ref),
    passed) for one jet-spread value; NaN spread fails."""
    err = abs(spread - spread_ref)
    pct = 100.0 * err / spread_ref
    tol = 100.0 * max(rel_tol, abs_tol_m / spread_ref)
    return err, pct, tol, bool(judge(pct, tol))


def surge_errors(T_sph, Z_sph, T_ref, Z_ref, window=(0.8, 2.5), L: float = 1.0) -> dict[str, Any]:
    """Surge-front errors over the reference points with T in ``window``: Z_SPH interpolated
    linearly in T (NaN outside the SPH time range). Returns {"n", "T", "Z_ref", "Z_num", "rel"
    (fractions), "mean_pct", "max_pct", "T_at_max", "rmse_m" (= L · RMS of the Z error)}."""
    T_sph, Z_sph = np.asarray(T_sph, float), np.asarray(Z_sph, float)
    T_ref, Z_ref = np.asarray(T_ref, float), np.asarray(Z_ref, float)
    use = (T_ref >= window[0]) & (T_ref <= window[1])
    T, Zr = T_ref[use], Z_ref[use]
    if T_sph.size >= 2:
        order = np.argsort(T_sph, kind="stable")
        Ts, Zs = T_sph[order], Z_sph[order]
        Zn = np.interp(T, Ts, Zs)
        Zn = np.where((T < Ts[0]) | (T > Ts[-1]), np.nan, Zn)
    else:
        Zn = np.full(T.shape, np.nan)
    rel = np.abs(Zn - Zr) / Zr
    if T.size == 0:
        return {"n": 0, "T": T, "Z_ref": Zr, "Z_num": Zn, "rel": rel, "mean_pct": float("nan"),
                "max_pct": float("nan"), "T_at_max": float("nan"), "rmse_m": float("nan")}
    bad = ~np.isfinite(rel)
    i_max = int(np.argmax(np.where(bad, np.inf, rel)))
    return {
        "n": int(T.size), "T": T, "Z_ref": Zr, "Z_num": Zn, "rel": rel,
        "mean_pct": float(100.0 * np.mean(rel)),
        "max_pct": float("nan") if bad.any() else float(100.0 * rel.max()),
        "T_at_max": float(T[i_max]),
        "rmse_m": float(L * np.sqrt(np.mean((Zn - Zr) ** 2))),
        **_surge_lead_and_speed(T_sph, Z_sph, T, Zr),
    }


def _surge_lead_and_speed(T_sph, Z_sph, T, Zr) -> dict[str, float]:
    """Diagnostics separating a timing offset from a speed error: ``lead_T`` = mean over the
    reference points of T_ref − T_SPH(Z_ref) (how much earlier the SPH front reaches each measured
    position; > 0: SPH ahead), and ``speed_ratio`` = dZ/dT of SPH / of the reference, both fitted
    by least squares over the same points (NaN with fewer than 2 points)."""
    nan = {"lead_T": float("nan"), "speed_ratio": float("nan")}
    if T.size < 2 or T_sph.size < 2:
        return nan
    order = np.argsort(T_sph, kind="stable")
    Ts, Zs = T_sph[order], Z_sph[order]
    inside = (T >= Ts[0]) & (T <= Ts[-1])
    if inside.sum() < 2:
        return nan
    Zm = np.maximum.accumulate(Zs)  # the front position as a monotone function of time
    T_at = np.interp(Zr[inside], Zm, Ts, left=np.nan, right=np.nan)
    slope_sph = np.polyfit(T[inside], np.interp(T[inside], Ts, Zs), 1)[0]
    slope_ref = np.polyfit(T[inside], Zr[inside], 1)[0]
    return {"lead_T": float(np.nanmean(T[inside] - T_at)), "speed_ratio": float(slope_sph / slope_ref)}


def gauge_errors(T_sph, hH_sph, T_ref, hH_ref, H: float, window=(0.0, 6.0)) -> dict[str, Any]:
    """Water-level errors of one SPH gauge series (T, h/H) against one experimental series over the
    reference samples with T in ``window``: h/H of SPH interpolated linearly in T (NaN outside the
    SPH time range). Returns {"n", "T", "ref", "num", "rmse_m" (= H · RMS of the h/H error),
    "pct" (= 100 · RMSE / H), "max_abs_m", "T_at_max"}."""
    T_sph, hH_sph = np.asarray(T_sph, float), np.asarray(hH_sph, float)
    T_ref, hH_ref = np.asarray(T_ref, float), np.asarray(hH_ref, float)
    use = (T_ref >= window[0]) & (T_ref <= window[1]) & np.isfinite(hH_ref)
    T, r = T_ref[use], hH_ref[use]
    if T_sph.size >= 2:
        order = np.argsort(T_sph, kind="stable")
        Ts, hs = T_sph[order], hH_sph[order]
        num = np.interp(T, Ts, hs)
        # a NaN sample poisons the points interpolated from it (np.interp would hide it partly)
        bad = ~np.isfinite(hs)
        if bad.any():
            j = np.clip(np.searchsorted(Ts, T, side="right"), 1, Ts.size - 1)
            num = np.where(bad[j] | bad[j - 1], np.nan, num)
        num = np.where((T < Ts[0] - 1e-12) | (T > Ts[-1] + 1e-12), np.nan, num)
    else:
        num = np.full(T.shape, np.nan)
    if T.size == 0:
        return {"n": 0, "T": T, "ref": r, "num": num, "rmse_m": float("nan"), "pct": float("nan"),
                "max_abs_m": float("nan"), "T_at_max": float("nan")}
    err = num - r
    rms = float(np.sqrt(np.mean(err ** 2)))
    finite = np.isfinite(err)
    i_max = int(np.argmax(np.where(finite, np.abs(err), np.inf)))
    return {"n": int(T.size), "T": T, "ref": r, "num": num, "rmse_m": H * rms, "pct": 100.0 * rms,
            "max_abs_m": float(H * np.abs(err[i_max])) if finite.all() else float("nan"),
            "T_at_max": float(T[i_max])}


def hydrostatic_errors(z, p, H: float, rho0: float, g: float, z_max: float | None = None) -> tuple[float, float, int]:
    """(RMSE of the pressure head p/(ρ0 g) − (H − z) [m], mean |p − ρ0 g (H−z)| / (ρ0 g (H−z)) [%],
    particles used) over the particles with z < ``z_max`` (default H)."""
    z, p = np.asarray(z, float), np.asarray(p, float)
    use = z < (H if z_max is None else z_max)
    use &= (H - z) > 0
    if not use.any():
        return float("nan"), float("nan"), 0
    expected = rho0 * g * (H - z[use])
    head_err = p[use] / (rho0 * g) - (H - z[use])
    return (float(np.sqrt(np.mean(head_err ** 2))),
            float(100.0 * np.mean(np.abs(p[use] - expected) / expected)), int(use.sum()))


# --------------------------------------------------------------------------- reading runs


@functools.lru_cache(maxsize=64)
def _reference(name: str) -> tuple[str, dict[str, np.ndarray]]:
    return load_reference_csv(name)


def reference_columns(name: str) -> dict[str, np.ndarray]:
    """Columns of a packaged reference CSV (cached)."""
    return _reference(name)[1]


def time_key(mapping, t: float):
    """The value of ``mapping`` whose float key is within 1e-9 of ``t``, else None."""
    for k, v in mapping.items():
        if abs(float(k) - t) <= 1e-9:
            return v
    return None


def run_cost(run_dir: Path) -> dict[str, Any]:
    """particles (max), fluid, wall, steps, wall_time_s, particle_steps_per_s, threads, status,
    t_reached_s, dx_m, resumed_from (a run continued by ``floodsph resume``: its counters cover
    the resumed part only) from the run's ``summary.json`` ({} if it has none)."""
    p = Path(run_dir) / "summary.json"
    if not p.is_file():
        return {}
    s = json.loads(p.read_text(encoding="utf-8"))
    keys = {"particles": "particles_max", "particles_fluid": "particles_fluid", "particles_wall": "particles_wall",
            "steps": "steps", "wall_time_s": "wall_time_s", "particle_steps_per_s": "particle_steps_per_s",
            "threads": "threads", "status": "status", "t_reached_s": "t_reached_s", "t_end_s": "t_end_s",
            "dx_m": "dx_m", "message": "message", "resumed_from": "resumed_from"}
    return {k: s.get(v) for k, v in keys.items()}


def load_frame_at(run_dir: Path, t: float) -> dict | None:
    """The frame at ``t`` [s] (within :data:`FRAME_TOL_S`), or None if the run has none there."""
    try:
        _, _, path = frame_at_time(run_dir, t, tol=FRAME_TOL_S, exact=True)
    except (ValueError, FileNotFoundError):
        return None
    return read_frame(path)


def frame_profiles(frame: dict, cfg: dict, x: np.ndarray, methods=("integral", "threshold")) -> dict[str, np.ndarray]:
    """η [m] at stations ``x`` of a 2D frame by each method (same sampling as ``floodsph profile``)."""
    dim = int(frame["dim"])
    if dim != 2:
        raise ValueError("validation profiles are 2D only")
    p = profile_parameters(frame, cfg, dim)
    h = p["h"]
    return {m: free_surface_profile(frame["position"], frame["mass"], frame["density"], frame["kind"], h, dim,
                                    x, p["z_min"] - 2.0 * h, p["z_max"] + h, p["dx"] / 4.0, p["threshold"], m)
            for m in methods}


def _particle_scatter(frame: dict, colour: str = "speed", max_points: int = 200_000) -> dict:
    kind = np.asarray(frame["kind"])
    pos = np.asarray(frame["position"], dtype=np.float64)
    fluid, wall = kind == KIND_FLUID, kind == KIND_WALL
    if colour == "tracer":
        c = np.asarray(frame["tracer"])[fluid].astype(np.float32)
        clabel, cmap = "tracer (dye)", "coolwarm"
    else:
        c = np.sqrt((np.asarray(frame["velocity"], dtype=np.float64)[fluid] ** 2).sum(axis=1)).astype(np.float32)
        clabel, cmap = "speed [m/s]", "viridis"
    fx, fz = pos[fluid, 0].astype(np.float32), pos[fluid, -1].astype(np.float32)
    if fx.size > max_points:  # a regular subsample keeps the figure light
        step = int(math.ceil(fx.size / max_points))
        fx, fz, c = fx[::step], fz[::step], c[::step]
    return {"x": fx, "y": fz, "c": c, "clabel": clabel, "cmap": cmap,
            "wall_x": pos[wall, 0].astype(np.float32), "wall_y": pos[wall, -1].astype(np.float32),
            "dx": float(frame.get("dx", 0.0) or 0.0)}


def _cfg_get(cfg: dict, dotted: str, default=None):
    node: Any = cfg
    for part in dotted.split("."):
        if isinstance(node, list):
            try:
                node = node[int(part)]
            except (ValueError, IndexError):
                return default
        elif isinstance(node, dict) and part in node:
            node = node[part]
        else:
            return default
    return node


def _gravity(cfg: dict) -> float:
    g = _cfg_get(cfg, "physics.gravity")
    return float(np.linalg.norm(g)) if g else 9.81


def _fmt_t(t: float) -> str:
    return f"{t:.4g}"


# --------------------------------------------------------------------------- scorers


def _ref_profile(ref: "ProfileRef", t: float, x: np.ndarray) -> np.ndarray | None:
    """The reference heights at stations ``x`` at time ``t``, or None if it has none at t."""
    if ref.stoker is not None:
        if ref.times is not None and time_key({tt: 1 for tt in ref.times}, t) is None:
            return None
        h_l, h_r, x0 = ref.stoker
        return stoker_depth(x, t, h_l, h_r, x0)
    name = time_key(ref.files, t)
    if name is None:
        return None
    cols = reference_columns(name)
    return sample_reference(cols[ref.x_column], cols[ref.column], x)


def _front(x: np.ndarray, eta: np.ndarray, depth: float) -> float:
    """The largest station x [m] where η exceeds ``depth`` (NaN if none): a bore's front."""
    wet = np.flatnonzero(np.nan_to_num(eta, nan=0.0) > depth)
    return float(x[wet[-1]]) if wet.size else float("nan")


def score_profiles(run_dir: Path, problem: "Problem", n: int = N_STATIONS):
    """Free-surface profiles at the problem's times against each of its :class:`ProfileRef` (both η
    definitions where the reference asks; the tolerance on ``judged_method``), plus the shallow-water
    baseline if the problem has one. Returns (metrics, panels, notes)."""
    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    metrics: list[Metric] = []
    panels: list[Panel] = []
    notes: list[str] = []
    x = None
    for t in problem.times:
        frame = load_frame_at(run_dir, t)
        if frame is None:
            notes.append(f"no frame at t = {_fmt_t(t)} s: its metrics are NaN (failed where judged)")
        if x is None and frame is not None:
            lo, hi = problem.x_range or (float(frame["profile_x_min"]), float(frame["profile_x_max"]))
            x = stations(lo, hi, n)
        xs = x if x is not None else stations(*(problem.x_range or (0.0, 1.0)), n)
        methods = sorted({m for r in problem.references for m in r.methods} | ({problem.baseline.method}
                         if problem.baseline else set()))
        etas = frame_profiles(frame, cfg, xs, methods) if frame is not None else {m: np.full(n, np.nan) for m in methods}
        lines = []
        for ref in problem.references:
            h = _ref_profile(ref, t, xs)
            if h is None:
                continue
            for method in ref.methods:
                r, m, used = profile_errors_sampled(h, etas[method])
                tol = ref.tolerance_mpe_pct if method == ref.judged_method else None
                detail = f"{n} stations x ∈ [{xs[0] - 0.5 * (xs[1] - xs[0]):.4g}, {xs[-1] + 0.5 * (xs[1] - xs[0]):.4g}] m"
                if ("front_depth" in problem.params and method == ref.judged_method
                        and time_key({tt: 1 for tt in problem.params.get("front_times", (t,))}, t) is not None):
                    d = problem.params["front_depth"]
                    detail += (f"; bore front (last x with η > {d:g} m): SPH {_front(xs, etas[method], d):.3f} m, "
                               f"reference {_front(xs, h, d):.3f} m")
                metrics.append(Metric(
                    reference=f"{ref.name} / SPH {method}", time=t, rmse_m=r, mpe_pct=m,
                    tolerance_mpe_pct=tol, passed=judge(m, tol), n_points=used,
                    detail=detail,
                    study=(time_key(ref.study, t) or "") if method == ref.judged_method else ""))
            if ref.plot:
                lines.append({"x": xs, "y": h, "label": ref.name, **ref.style})
        if problem.baseline is not None:
            b = problem.baseline
            truth = problem.references[b.truth]
            h_truth = _ref_profile(truth, t, xs)
            name = time_key(b.files, t)
            if h_truth is not None and name is not None:
                cols = reference_columns(name)
                h_b = sample_reference(cols[b.x_column], cols[b.column], xs)
                rb, mb, ub = profile_errors_sampled(h_truth, h_b)
                metrics.append(Metric(reference=f"{truth.name} / {b.name}", time=t, rmse_m=rb, mpe_pct=mb,
                                      n_points=ub, detail="the shallow-water baseline's own score"))
                r, m, used = profile_errors_sampled(h_truth, etas[b.method])
                metrics.append(Metric(
                    reference=f"{truth.name} / SPH {b.method} vs {b.label}", time=t, rmse_m=r, mpe_pct=m,
                    tolerance_mpe_pct=mb if math.isfinite(mb) else None,
                    passed=bool(math.isfinite(m) and math.isfinite(mb) and m <= mb), n_points=used,
                    detail=f"pass = SPH MPE ≤ {b.label}'s ({mb:.3g} %)"))
                lines.append({"x": xs, "y": h_b, "label": b.name, **b.style})
                # how far the shallow-water answer is from SPH as well (SPH as the reference)
                rs, ms, us = profile_errors_sampled(etas[b.method], h_b)
                metrics.append(Metric(reference=f"SPH {b.method} / {b.name}", time=t, rmse_m=rs, mpe_pct=ms,
                                      n_points=us, detail="the shallow-water answer against SPH (report only)"))
        if problem.mesh_check is not None:
            mc = problem.mesh_check
            h_truth = _ref_profile(problem.references[mc.truth], t, xs)
            name = time_key(mc.files, t)
            if h_truth is not None and name is not None:
                cols = reference_columns(name)
                rc, mc_pct, uc = profile_errors_sampled(h_truth, sample_reference(cols[mc.x_column], cols[mc.column], xs))
                metrics.append(Metric(reference=f"{problem.references[mc.truth].name} / {mc.name}", time=t, rmse_m=rc,
                                      mpe_pct=mc_pct, n_points=uc,
                                      detail="the reference's own mesh uncertainty (report only)"))
        if frame is not None:
            sph_lines = [{"x": xs, "y": etas[m], "label": f"SPH η ({m})",
                          "color": "crimson" if m == "integral" else "darkorange",
                          "ls": "-" if m == "integral" else "--", "lw": 1.2} for m in methods]
            ymax = max([np.nanmax(l["y"]) for l in lines + sph_lines if np.isfinite(l["y"]).any()] + [0.01])
            panels.append(Panel(
                filename=f"{problem.name}_t{_fmt_t(t)}.png",
                title=f"{problem.name}: t = {_fmt_t(t)} s, Δl = {float(frame['dx']):.4g} m",
                scatter=_particle_scatter(frame, problem.color_by), lines=lines + sph_lines,
                xlim=(float(frame["profile_x_min"]), float(frame["profile_x_max"])),
                ylim=(-0.02 * ymax, 1.35 * ymax)))
    return metrics, panels, notes


def score_jet(run_dir: Path, problem: "Problem", n: int = N_STATIONS):
    """Dyed-jet spread at the free surface at the problem's times vs interFoam (judged) and the
    study's quoted values (report only). Returns (metrics, panels, notes)."""
    run_dir = Path(run_dir)
    prm = problem.params
    cfg = read_run_config(run_dir)
    cols = reference_columns(prm["reference_file"])
    ref_t, ref_s = cols["time"], cols[prm["reference_column"]]
    metrics, panels, notes = [], [], []
    notes.append(f"spread = max |x − {prm['x_jet']:g} m| over fluid particles with tracer > 0 and "
                 f"z ≥ η(x) − {prm['layer']:g} m (η: threshold profile of the same frame, {n} stations); "
                 "the interFoam reference uses the same definition on its cells (dye > 0.1, α > 0.5).")
    notes.append("Reconstructed set-up (tank and jet dimensions not public): the study's values are context, "
                 "not a target.")
    for t in problem.times:
        i = np.flatnonzero(np.abs(ref_t - t) <= 1e-9)
        s_ref = float(ref_s[i[0]]) if i.size else float("nan")
        study = time_key(prm["study"], t)
        frame = load_frame_at(run_dir, t)
        if frame is None:
            notes.append(f"no frame at t = {_fmt_t(t)} s")
            s = s_any = float("nan")
        else:
            x = stations(float(frame["profile_x_min"]), float(frame["profile_x_max"]), n)
            eta = frame_profiles(frame, cfg, x, ("threshold",))["threshold"]
            s = jet_spread(frame["position"], frame["tracer"], frame["kind"], x, eta, prm["x_jet"], prm["layer"])
            s_any = spread_any(frame["position"], frame["tracer"], frame["kind"], prm["x_jet"])
        err, pct, tol, ok = spread_errors(s, s_ref, prm["rel_tol"], prm["abs_tol_m"])
        metrics.append(Metric(
            reference=f"{prm['reference_label']} / SPH spread", time=t, rmse_m=err, mpe_pct=pct,
            tolerance_mpe_pct=tol, passed=ok, n_points=1,
            detail=f"SPH {s:.4g} m (any depth {s_any:.4g} m), interFoam {s_ref:.4g} m; "
                   f"tolerance max(20 %, 0.03 m) = {max(prm['rel_tol'] * s_ref, prm['abs_tol_m']):.3g} m",
            study=f"study {study:g} m" if study is not None else ""))
        if study is not None:
            metrics.append(Metric(
                reference="Espa & Frattini 2002 (study, as quoted) / SPH spread", time=t,
                rmse_m=abs(s - study), mpe_pct=100.0 * abs(s - study) / study, n_points=1,
                detail=f"SPH {s:.4g} m vs study {study:g} m (context only)"))
        level_lines = []
        if frame is not None and prm.get("level_file"):
            level_lines = _jet_level(frame, cfg, t, prm, n, metrics)
        if frame is not None:
            x0 = prm["x_jet"]
            vl = []
            for val, lab, col, ls in ((s, "SPH spread", "crimson", "-"), (s_ref, "interFoam spread", "k", "--"),
                                      (study if study is not None else float("nan"), "study (quoted)", "0.4", ":")):
                if math.isfinite(val):
                    vl.append({"x": x0 - val, "label": lab, "color": col, "ls": ls})
                    vl.append({"x": x0 + val, "label": None, "color": col, "ls": ls})
            panels.append(Panel(
                filename=f"{problem.name}_t{_fmt_t(t)}.png",
                title=f"{problem.name}: t = {_fmt_t(t)} s, Δl = {float(frame['dx']):.4g} m (dye in red)",
                scatter=_particle_scatter(frame, "tracer"),
                lines=[{"x": x, "y": eta, "label": "SPH η (threshold)", "color": "k", "lw": 0.8}, *level_lines],
                vlines=vl, xlim=(float(frame["profile_x_min"]), float(frame["profile_x_max"])),
                ylim=(-0.01, 0.25), equal=True))
    return metrics, panels, notes


def _jet_level(frame: dict, cfg: dict, t: float, prm: dict, n: int, metrics: list) -> list[dict]:
    """Report-only: the tank's water level (integral η) against interFoam's at time t — mean over
    x ∈ ``level_range`` (the outlets' hold on the level decides how deep the jet rises) and the
    profile MPE. Appends the Metric; returns the interFoam line for the figure."""
    name = prm["level_file"].format(t=f"{t:.2f}")
    try:
        cols = reference_columns(name)
    except FileNotFoundError:
        return []
    x0, x1 = prm.get("level_range", (0.05, 1.15))
    x = stations(x0, x1, n)
    h_ref = sample_reference(cols["x"], cols["eta_integral"], x)
    eta = frame_profiles(frame, cfg, x, ("integral",))["integral"]
    r, m, used = profile_errors_sampled(h_ref, eta)
    metrics.append(Metric(
        reference="interFoam 5 mm eta_integral / SPH integral η (water level)", time=t, rmse_m=r, mpe_pct=m,
        n_points=used,
        detail=f"mean level SPH {np.nanmean(eta):.4g} m, interFoam {np.mean(h_ref):.4g} m over x ∈ [{x0:g}, {x1:g}] m "
               "(report only: the level the outlets hold)"))
    return [{"x": x, "y": h_ref, "label": "interFoam η (integral)", "color": "tab:blue", "ls": "--", "lw": 0.9}]


def surge_front_series(run_dir: Path) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """(T, Z, geometry) of the dry dam-break surge front over every saved frame of a run:
    x_front = max x of the fluid + Δl/2, Z = (x_front − x_wall)/L, T = t √(2g/L); L and x_wall from
    the run's first fluid box, g from its gravity."""
    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    fmin = _cfg_get(cfg, "fluid.0.min", [0.0, 0.0])
    fmax = _cfg_get(cfg, "fluid.0.max", [0.146, 0.292])
    x_wall, L = float(fmin[0]), float(fmax[0]) - float(fmin[0])
    g = _gravity(cfg)
    scale = math.sqrt(2.0 * g / L)
    T, Z = [], []
    dx = float(_cfg_get(cfg, "particles.dx", 0.0))
    for _, t, path in frame_times(run_dir):
        f = read_frame(path)
        dx = float(f.get("dx", dx))
        fluid = np.asarray(f["kind"]) == KIND_FLUID
        if not fluid.any():
            continue
        xf = float(np.asarray(f["position"])[fluid, 0].max()) + 0.5 * dx
        T.append(t * scale)
        Z.append((xf - x_wall) / L)
    return np.array(T), np.array(Z), {"L": L, "x_wall": x_wall, "g": g, "dx": dx}


def score_surge(run_dir: Path, problem: "Problem", n: int = N_STATIONS):
    """Dry dam-break surge front vs the experiments over T ∈ window; pass = max relative error ≤
    the tolerance. Returns (metrics, panels, notes)."""
    prm = problem.params
    T, Z, geo = surge_front_series(run_dir)
    window = tuple(prm["window"])
    metrics, lines = [], [{"x": T, "y": Z, "label": "SPH front", "color": "crimson", "lw": 1.5}]
    dT = float(np.median(np.diff(T))) if T.size > 1 else float("nan")
    notes = [f"front = max x of the fluid + Δl/2 over {T.size} frames (every ΔT ≈ {dT:.2g}); Z = x/L, T = t√(2g/L), L = {geo['L']:.4g} m; "
             f"pass = max relative error over the reference points with T ∈ [{window[0]:g}, {window[1]:g}] ≤ "
             f"{prm['max_rel_err_pct']:g} % (mpe_pct is the mean, the max is in the detail); rmse_m = L·RMS(ΔZ)."]
    for ref in prm["references"]:
        cols = reference_columns(ref["file"])
        sel = np.ones(len(cols[ref["T"]]), dtype=bool)
        if ref.get("series"):
            sel = cols["series"] == ref["series"]
        T_ref, Z_ref = cols[ref["T"]][sel], cols[ref["Z"]][sel]
        e = surge_errors(T, Z, T_ref, Z_ref, window, geo["L"])
        passed = bool(math.isfinite(e["max_pct"]) and e["max_pct"] <= prm["max_rel_err_pct"]) if e["n"] else False
        metrics.append(Metric(
            reference=f"{ref['label']} / SPH surge front", time=None, rmse_m=e["rmse_m"], mpe_pct=e["mean_pct"],
            tolerance_mpe_pct=prm["max_rel_err_pct"], passed=passed, n_points=e["n"],
            detail=(f"max {e['max_pct']:.3g} % at T = {e['T_at_max']:.3g}; {e['n']} points, T ∈ [{window[0]:g}, "
                    f"{window[1]:g}]; judged on the max; SPH reaches the measured positions ΔT = "
                    f"{e['lead_T']:.2g} earlier, front speed dZ/dT {e['speed_ratio']:.3g} × the measured")))
        lines.append({"x": T_ref, "y": Z_ref, "label": ref["label"], "ls": "none", "marker": ref.get("marker", "o"),
                      "color": ref.get("color", "k")})
    panels = [Panel(filename=f"{problem.name}_front.png", title=f"{problem.name}: surge front, Δl = {geo['dx']:.4g} m",
                    xlabel="T = t √(2g/L)", ylabel="Z = x_front / L", lines=lines, span=window,
                    xlim=(0.0, max(4.0, float(T.max()) if T.size else 4.0)), ylim=(0.8, 5.0))]
    return metrics, panels, notes


def score_hydrostatic(run_dir: Path, problem: "Problem", n: int = N_STATIONS):
    """Pressure in the last frame vs ρ0 g (H − z) (report only). Returns (metrics, panels, notes)."""
    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    frames = frame_times(run_dir)
    if not frames:
        return [Metric("rho0 g (H - z) / SPH pressure", None, float("nan"), float("nan"))], [], ["no frames"]
    _, t, path = frames[-1]
    f = read_frame(path)
    H = float(_cfg_get(cfg, "fluid.0.max", [0.0, 0.3])[-1])
    z0 = float(_cfg_get(cfg, "fluid.0.min", [0.0, 0.0])[-1])
    g = _gravity(cfg)
    rho0 = float(f.get("rho0", _cfg_get(cfg, "physics.rho0", 1000.0)))
    dx = float(f["dx"])
    margin = problem.params.get("surface_margin_dx", 3.0)
    fluid = np.asarray(f["kind"]) == KIND_FLUID
    z = np.asarray(f["position"])[fluid, -1] - z0
    p = np.asarray(f["pressure"])[fluid]
    depth = H - z0
    r, m, used = hydrostatic_errors(z, p, depth, rho0, g, z_max=depth - margin * dx)
    metrics = [Metric("rho0 g (H - z) / SPH pressure", t, r, m, n_points=used,
                      detail=f"last frame t = {_fmt_t(t)} s; {used} fluid particles more than {margin:g} Δl below "
                             f"H = {depth:g} m; rmse_m is the RMS pressure-head error")]
    zz = np.linspace(0.0, depth, 50)
    panels = [Panel(filename=f"{problem.name}_pressure.png", title=f"{problem.name}: pressure at t = {_fmt_t(t)} s",
                    xlabel="pressure [Pa]", ylabel="z [m]",
                    scatter={"x": p, "y": z, "c": None, "clabel": "", "cmap": None, "dx": 0.0},
                    lines=[{"x": rho0 * g * (depth - zz), "y": zz, "label": "ρ0 g (H − z)", "color": "k"}])]
    notes = [f"H = {depth:g} m (the initial fluid depth), ρ0 = {rho0:g} kg/m³, g = {g:g} m/s²"]
    return metrics, panels, notes


def gauge_series(run_dir: Path, name: str) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """(T = t √(g/H), h/H, geometry) of surface gauge ``name`` of a run: h = η − the first fluid
    box's bottom, H its height, g the run's gravity. Empty arrays if the gauge CSV is missing."""
    from floodsph.output.gauges import GAUGES_DIR, read_gauge_csv

    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    fmin = _cfg_get(cfg, "fluid.0.min", [0.0, 0.0])
    fmax = _cfg_get(cfg, "fluid.0.max", [0.6, 0.3])
    z0, H = float(fmin[-1]), float(fmax[-1]) - float(fmin[-1])
    g = _gravity(cfg)
    geo = {"H": H, "z0": z0, "g": g, "dx": float(_cfg_get(cfg, "particles.dx", float("nan")))}
    path = run_dir / GAUGES_DIR / f"{name}.csv"
    if not path.is_file():
        return np.array([]), np.array([]), geo
    _, cols = read_gauge_csv(path)
    t, eta = cols["time_s"], cols["eta_m"]
    return t * math.sqrt(g / H), (eta - z0) / H, geo


def score_gauges(run_dir: Path, problem: "Problem", n: int = N_STATIONS):
    """Surface-gauge water levels vs every experimental series of the same gauge over T ∈ window;
    pass = 100 · RMSE / H ≤ the tolerance. Returns (metrics, panels, notes)."""
    prm = problem.params
    window = tuple(prm.get("window", (0.0, 6.0)))
    tol = float(prm.get("tolerance_pct", 10.0))
    label = prm.get("reference_label", "experiment")
    cols = reference_columns(prm["reference_file"])
    T_ref = cols[prm.get("T_column", "t_sqrt_g_over_H")]
    metrics, panels, notes = [], [], []
    geo = None
    colors = ("k", "0.45", "tab:blue", "tab:green")
    for gauge in prm["gauges"]:
        T, hH, geo = gauge_series(run_dir, gauge)
        if T.size == 0:
            notes.append(f"no gauge CSV gauges/{gauge}.csv in the run folder")
        refs = [c for c in cols if f"_{gauge}_" in c]
        if not refs:
            notes.append(f"no experimental column for gauge {gauge}")
        lines = []
        for k, c in enumerate(refs):
            e = gauge_errors(T, hH, T_ref, cols[c], geo["H"], window)
            passed = bool(math.isfinite(e["pct"]) and e["pct"] <= tol * (1.0 + 1e-12)) if e["n"] else False
            metrics.append(Metric(
                reference=f"{label} {c} / SPH gauge {gauge} h", time=None, rmse_m=e["rmse_m"], mpe_pct=e["pct"],
                tolerance_mpe_pct=tol, passed=passed, n_points=e["n"],
                detail=(f"RMSE = {e['pct']:.3g} % of H over {e['n']} points, T ∈ [{window[0]:g}, {window[1]:g}]; "
                        f"max |Δh| = {e['max_abs_m']:.3g} m at T = {e['T_at_max']:.3g}")))
            lines.append({"x": T_ref, "y": cols[c], "label": f"{label} {c.split('_', 2)[-1]}",
                          "color": colors[k % len(colors)], "lw": 0.9, "ls": "-" if k == 0 else "--"})
        lines.append({"x": T, "y": hH, "label": f"SPH {gauge}", "color": "crimson", "lw": 1.5})
        ymax = max([float(np.nanmax(l["y"])) for l in lines if np.size(l["y"]) and np.isfinite(l["y"]).any()]
                   + [0.1])
        panels.append(Panel(
            filename=f"{problem.name}_{gauge}.png",
            title=f"{problem.name}: gauge {gauge}, Δl = {geo['dx']:.4g} m",
            xlabel="T = t √(g/H)", ylabel="h / H", lines=lines, span=window,
            xlim=(0.0, window[1] + 0.5), ylim=(0.0, 1.15 * ymax)))
    if geo is not None:
        notes.append(
            f"h = η − {geo['z0']:g} m (surface gauges, threshold η), T = t√(g/H), H = {geo['H']:g} m, g = {geo['g']:g} m/s²; "
            f"SPH interpolated at the experiment's samples with T ∈ [{window[0]:g}, {window[1]:g}]. "
            "mpe_pct here is 100·RMSE/H (the RMSE as a % of H), not a mean percentage error: the experiment's "
            f"h is 0 before the wave arrives. pass = RMSE ≤ {tol:g} % of H for every experimental series.")
    return metrics, panels, notes
