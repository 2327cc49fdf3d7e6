"""Scoring surface-gauge water-level time series against experiments (Lobovsky et al. 2014).

Each surface gauge's ``time_s,eta_m`` CSV of the run as T = t √(g/H), h/H (h = η − the first
fluid block's bottom, H its height, g the run's gravity, all from its config), scored by
:func:`floodsph.analysis.metrics.gauge_errors` against every experimental column for that gauge
with T in the window (NaN outside the SPH time range or where the gauge read no surface: it fails).
``rmse_m`` = H · RMS(Δ h/H) [m]; ``mpe_pct`` = 100 · RMSE / H — the RMSE as a percentage of H,
**not** a mean percentage error (the experiment's h is 0 before the wave arrives); pass =
100 · RMSE / H ≤ the tolerance; ``time`` is null (a window).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from floodsph.analysis.metrics import first_peak, gauge_errors, judge
from floodsph.analysis.references import reference_columns
from floodsph.validation.figures import REPEAT_COLORS, SPH_COLOR
from floodsph.validation.results import Metric, Panel
from floodsph.validation.runs import (
    first_fluid_box,
    gauge_csv,
    gravity_magnitude,
    read_config,
)
from floodsph.validation.spec import N_STATIONS, GaugeParams, Problem


def run_scales(run_dir: Path) -> dict[str, float]:
    """The scales of a run's gauges from its config.toml: {"H", "z0" [m] (the first fluid block's
    height and bottom), "g" [m/s²], "dx" [m], "rho0" [kg/m³]}."""
    cfg = read_config(Path(run_dir))
    lower, upper = first_fluid_box(cfg)
    return {"H": float(upper[-1]) - float(lower[-1]), "z0": float(lower[-1]), "g": gravity_magnitude(cfg),
            "dx": float(cfg.particles.dx), "rho0": float(cfg.physics.rho0)}


def gauge_series(run_dir: Path, name: str) -> tuple[np.ndarray, np.ndarray, dict[str, float]]:
    """(T = t √(g/H), h/H, geometry :func:`run_scales`) of surface gauge ``name``
    of a run (see the module docstring). Empty arrays if the gauge CSV is missing."""
    run_dir = Path(run_dir)
    geo = run_scales(run_dir)
    z0, H, g = geo["z0"], geo["H"], geo["g"]
    cols = gauge_csv(run_dir, name)
    if cols is None:
        return np.array([]), np.array([]), geo
    t, eta = cols["time_s"], cols["eta_m"]
    return t * math.sqrt(g / H), (eta - z0) / H, geo


def sensor_pressure(run_dir: Path, name: str) -> tuple[np.ndarray, np.ndarray]:
    """(t [s], p [Pa]) of point gauge ``name`` of a run; empty arrays if the gauge CSV is missing or has no
    pressure. A sample with no fluid within 2h (NaN in the CSV) is a dry sensor: p = 0, as the
    experiment's gauge pressure."""
    cols = gauge_csv(Path(run_dir), name)
    if cols is None or "pressure_pa" not in cols:
        return np.array([]), np.array([])
    return cols["time_s"], np.nan_to_num(cols["pressure_pa"], nan=0.0)


def pressure_series(run_dir: Path, name: str, scales: dict[str, float] | None = None) -> tuple[np.ndarray, np.ndarray]:
    """(T = t √(g/H), p/(ρ0 g H)) of point gauge ``name`` of a run (``scales``: :func:`run_scales`, read
    from the run when not given), by :func:`sensor_pressure`."""
    geo = run_scales(run_dir) if scales is None else scales
    H, g = geo["H"], geo["g"]
    t, p = sensor_pressure(run_dir, name)
    return t * math.sqrt(g / H), p / (geo["rho0"] * g * H)


#: p/(ρ g H) that marks the wave's arrival at a pressure sensor (reported, not scored)
IMPACT_LEVEL = 0.5


def first_at_or_above(T: np.ndarray, values: np.ndarray, level: float) -> float:
    """The first T [-] with ``values`` ≥ ``level`` (NaN if never)."""
    hit = np.flatnonzero(np.asarray(values) >= level)
    return float(np.asarray(T)[hit[0]]) if hit.size else float("nan")


def score_pressures(run_dir: Path, prm: GaugeParams) -> tuple[list[Metric], list[Panel], list[str]]:
    """Wall pressures: each gauge of ``prm.pressure_gauges`` against its experimental column over each
    window of ``prm.pressure_windows`` (report only; ``mpe_pct`` = 100 · RMSE of p/(ρ g H), ``rmse_m``
    the RMSE as a pressure head [m]); the gauges of ``prm.pressure_peak_tolerances_pct``: the raw peak
    over the first window against the experiment's, judged (``mpe_pct`` = 100 · |error| of the peak)."""
    if not prm.pressure_file:
        return [], [], []
    cols = reference_columns(prm.pressure_file)
    T_ref = cols[prm.T_column]
    scales = run_scales(run_dir)
    H = scales["H"]
    metrics, panels, notes = [], [], []
    peak_tolerance = dict(prm.pressure_peak_tolerances_pct)
    for gauge, column in prm.pressure_gauges:
        T, pn = pressure_series(run_dir, gauge, scales)
        if T.size == 0:
            notes.append(f"no pressure in gauges/{gauge}.csv of the run folder")
        if gauge in peak_tolerance:
            _, lo, hi = prm.pressure_windows[0]
            metrics.append(_peak_metric(T, pn, T_ref, cols[column], (lo, hi), peak_tolerance[gauge],
                                        f"{prm.pressure_label} {column.rsplit('_', 1)[-1]} / SPH gauge {gauge}"))
        arrival = (f"first p ≥ {IMPACT_LEVEL:g} ρgH at T = {first_at_or_above(T, pn, IMPACT_LEVEL):.3g} (SPH), "
                   f"{first_at_or_above(T_ref, cols[column], IMPACT_LEVEL):.3g} (experiment)")
        for label, lo, hi in prm.pressure_windows:
            e = gauge_errors(T, pn, T_ref, cols[column], H, (lo, hi))
            metrics.append(Metric(
                reference=f"{prm.pressure_label} {column.rsplit('_', 1)[-1]} / SPH gauge {gauge} p, {label}",
                time=None, rmse_m=e["rmse_m"], mpe_pct=e["pct"], n_points=e["n"],
                detail=(f"RMSE = {e['pct']:.3g} % of ρgH over {e['n']} samples, T ∈ [{lo:g}, {hi:g}]; "
                        f"max |Δp|/ρgH = {e['max_abs_m'] / H:.3g} at T = {e['T_at_max']:.3g}; {arrival}")))
        lines = [{"x": T_ref, "y": cols[column], "label": f"{prm.pressure_label} {column.rsplit('_', 1)[-1]}",
                  "color": REPEAT_COLORS[0], "lw": 0.6},
                 {"x": T, "y": pn, "label": f"SPH {gauge}", "color": SPH_COLOR, "lw": 1.5}]
        panels.append(Panel(
            filename=f"lobovsky_{gauge}.png", title=f"wall pressure {gauge}", xlabel="T = t √(g/H)",
            ylabel="p / (ρ g H)", lines=lines, span=(prm.pressure_windows[0][1], prm.pressure_windows[-1][2]),
            xlim=(0.0, prm.window[1] + 0.5), ylim=(-0.2, 3.5)))
    judged = ", ".join(peak_tolerance)
    notes.append("Wall pressures: mpe_pct is 100·RMSE of p/(ρgH) over each window (report only)"
                 + (f"; the peak of {judged} over the first window is judged against the experiment's, each series "
                    "as sampled (mpe_pct = 100·|error| of the peak)" if judged else "") + ".")
    return metrics, panels, notes


def _peak_metric(T, pn, T_ref, p_ref, window: tuple[float, float], tolerance_pct: float, reference: str) -> Metric:
    """The judged size of a wall pressure's peak over T ∈ ``window``: SPH's raw maximum of p/(ρgH) against
    the experiment's."""
    (t_s, p_s), (t_e, p_e) = first_peak(T, pn, window), first_peak(T_ref, p_ref, window)
    err = 100.0 * (p_s - p_e) / p_e
    return Metric(reference=f"{reference}: peak", time=None, rmse_m=float("nan"), mpe_pct=abs(err),
                  tolerance_mpe_pct=tolerance_pct, passed=bool(judge(abs(err), tolerance_pct)), expected=p_e, scored=p_s,
                  n_points=1, detail=(f"peak p/(ρgH) over T ∈ [{window[0]:g}, {window[1]:g}]: SPH {p_s:.3g} at T = "
                                      f"{t_s:.3g}, experiment {p_e:.3g} at T = {t_e:.3g} ({err:+.3g} %; tolerance "
                                      f"{tolerance_pct:g} %)"))


def score_gauges(run_dir: Path, problem: Problem, n: int = N_STATIONS):
    """Surface-gauge water levels vs every experimental series of the same gauge over T ∈ window;
    pass = 100 · RMSE / H ≤ the tolerance. Returns (metrics, panels, notes)."""
    prm = problem.params_as(GaugeParams)
    window = tuple(prm.window)
    tol = float(prm.tolerance_pct)
    label = prm.reference_label
    cols = reference_columns(prm.reference_file)
    T_ref = cols[prm.T_column]
    metrics, panels, notes = [], [], []
    geo = None
    for gauge in prm.gauges:
        T, hH, geo = gauge_series(run_dir, gauge)
        if T.size == 0:
            notes.append(f"no gauge CSV gauges/{gauge}.csv in the run folder")
        refs = [c for c in cols if f"_{gauge}_" in c]
        if not refs:
            notes.append(f"no experimental column for gauge {gauge}")
        lines = []
        for k, c in enumerate(refs):
            e = gauge_errors(T, hH, T_ref, cols[c], geo["H"], window)
            passed = bool(judge(e["pct"], tol)) if e["n"] else False
            metrics.append(Metric(
                reference=f"{label} {c} / SPH gauge {gauge} h", time=None, rmse_m=e["rmse_m"], mpe_pct=e["pct"],
                tolerance_mpe_pct=tol, passed=passed, n_points=e["n"], expected=e["ref"], scored=e["num"],
                detail=(f"RMSE = {e['pct']:.3g} % of H over {e['n']} points, T ∈ [{window[0]:g}, {window[1]:g}]; "
                        f"max |Δh| = {e['max_abs_m']:.3g} m at T = {e['T_at_max']:.3g}")))
            lines.append({"x": T_ref, "y": cols[c], "label": f"{label} {c.split('_', 2)[-1]}",
                          "color": REPEAT_COLORS[k % len(REPEAT_COLORS)], "lw": 0.9, "ls": "-" if k == 0 else "--"})
        lines.append({"x": T, "y": hH, "label": f"SPH {gauge}", "color": SPH_COLOR, "lw": 1.5})
        ymax = max([float(np.nanmax(ln["y"])) for ln in lines if np.size(ln["y"]) and np.isfinite(ln["y"]).any()]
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
    p_metrics, p_panels, p_notes = score_pressures(run_dir, prm)
    return metrics + p_metrics, panels + p_panels, notes + p_notes
