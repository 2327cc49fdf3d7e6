"""Scoring a 3D dam break on an obstacle (SPHERIC Test 2, Kleefsman et al. 2005): water heights and pressures vs the experiment.

Heights: each surface gauge's ``eta_m`` minus the first fluid block's bottom, against the column
``<gauge>_m`` of the experiment, scored by :func:`floodsph.analysis.metrics.gauge_errors` over the
experiment's samples with t in the window; ``mpe_pct`` = 100 · RMSE / depth (the RMSE as a percentage
of the initial depth, **not** a mean percentage error: the downstream gauges read 0 before the wave
arrives), pass = ≤ the tolerance.

Pressures (``pressure_pa`` of the case's pressure sensors, or of point gauges, where a sample with no
fluid within 2h is a dry sensor, p = 0): the judged sizes of the first peaks are the raw maxima over
``peak_window`` of each series as sampled (the experiment at 1 kHz, the sensors at their rate); for the
time of the first peak both series are smoothed by the same centred running mean over ``filter_s`` (the SPHERIC practice of
averaging a noisy SPH pressure over a short window; the raw peaks are reported beside). The judged
quantity is the time of the first peak of ``peak_gauge`` (the maximum over ``peak_window``):
``mpe_pct`` = 100 · |Δt| / t_exp, tolerance 100 · peak_tolerance_s / t_exp, so that it passes when
|Δt| ≤ peak_tolerance_s. Every gauge also gets a report-only RMSE over the window, as a percentage
of ρ0 g depth (``rmse_m``: as a pressure head).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from floodsph.analysis.metrics import first_peak, gauge_errors, judge
from floodsph.analysis.references import reference_columns
from floodsph.validation.figures import REPEAT_COLORS, SPH_COLOR
from floodsph.validation.gauges import sensor_pressure
from floodsph.validation.results import Metric, Panel
from floodsph.validation.runs import first_fluid_box, gauge_csv, gravity_magnitude, read_config
from floodsph.validation.spec import N_STATIONS, ImpactParams, Problem


def running_mean(t: np.ndarray, values: np.ndarray, width_s: float) -> np.ndarray:
    """Centred running mean of ``values`` sampled at times ``t`` [s] (increasing, any spacing) over a
    window ``width_s`` [s]: each sample becomes the mean of the samples within ±width_s/2 of it.
    ``width_s`` ≤ 0 returns the values unchanged."""
    t, values = np.asarray(t, float), np.asarray(values, float)
    if width_s <= 0.0 or t.size == 0:
        return values.copy()
    csum = np.concatenate([[0.0], np.cumsum(values)])
    lo = np.searchsorted(t, t - 0.5 * width_s, side="left")
    hi = np.searchsorted(t, t + 0.5 * width_s, side="right")
    return (csum[hi] - csum[lo]) / (hi - lo)


def score_impact(run_dir: Path, problem: Problem, n: int = N_STATIONS):
    """Water heights (judged) and pressures (the first peak of one gauge judged, the rest reported) of
    a run against the experiment (see the module docstring). Returns (metrics, panels, notes)."""
    prm = problem.params_as(ImpactParams)
    run_dir = Path(run_dir)
    cfg = read_config(run_dir)
    z0 = float(first_fluid_box(cfg)[0][-1])
    depth, tol, window = float(prm.depth_m), float(prm.tolerance_pct), tuple(prm.window)
    rho_g_depth = float(cfg.physics.rho0) * gravity_magnitude(cfg) * depth
    ref = reference_columns(prm.reference_file)
    t_ref = ref["time_s"]
    dx = float(cfg.particles.dx)
    metrics, panels, notes = [], [], []
    for gauge in prm.heights:
        cols = gauge_csv(run_dir, gauge)
        if cols is None:
            notes.append(f"no gauge CSV gauges/{gauge}.csv in the run folder")
            t, h = np.array([]), np.array([])
        else:
            t, h = cols["time_s"], cols["eta_m"] - z0
        column = f"{gauge}_m"
        e = gauge_errors(t, h / depth, t_ref, ref[column] / depth, depth, window)
        passed = bool(judge(e["pct"], tol)) if e["n"] else False
        metrics.append(Metric(
            reference=f"{prm.reference_label} {column} / SPH gauge {gauge} h", time=None, rmse_m=e["rmse_m"],
            mpe_pct=e["pct"], tolerance_mpe_pct=tol, passed=passed, n_points=e["n"], expected=e["ref"], scored=e["num"],
            detail=(f"RMSE = {e['pct']:.3g} % of the {depth:g} m depth over {e['n']} samples, t ∈ [{window[0]:g}, "
                    f"{window[1]:g}] s; max |Δh| = {e['max_abs_m']:.3g} m at t = {e['T_at_max']:.3g} s")))
        panels.append(Panel(
            filename=f"{problem.name}_{gauge}.png", title=f"{problem.name}: water height {gauge}, Δl = {dx:.4g} m",
            xlabel="t [s]", ylabel="h [m]", span=window, xlim=(0.0, window[1] + 0.5),
            lines=[{"x": t_ref, "y": ref[column], "label": f"{prm.reference_label} {gauge}",
                    "color": REPEAT_COLORS[0], "lw": 0.9},
                   {"x": t, "y": h, "label": f"SPH {gauge}", "color": SPH_COLOR, "lw": 1.5}]))
    width = float(prm.filter_s)
    size_tolerance = dict(prm.peak_size_tolerances_pct)
    for gauge in prm.pressures:
        t, p = sensor_pressure(run_dir, gauge)
        if t.size == 0:
            notes.append(f"no pressure in gauges/{gauge}.csv of the run folder")
        column = f"{gauge}_Pa"
        p_ref = ref[column]
        p_s, p_ref_s = running_mean(t, p, width), running_mean(t_ref, p_ref, width)
        t_pk, v_pk = first_peak(t, p_s, prm.peak_window)
        t_pk_ref, v_pk_ref = first_peak(t_ref, p_ref_s, prm.peak_window)
        raw, raw_ref = first_peak(t, p, prm.peak_window)[1], first_peak(t_ref, p_ref, prm.peak_window)[1]
        peaks = (f"first peak (max over t ∈ [{prm.peak_window[0]:g}, {prm.peak_window[1]:g}] s, {1e3 * width:g} ms "
                 f"running mean): SPH {v_pk / 1e3:.3g} kPa at {t_pk:.3f} s, experiment {v_pk_ref / 1e3:.3g} kPa at "
                 f"{t_pk_ref:.3f} s; raw peaks SPH {raw / 1e3:.3g} kPa, experiment {raw_ref / 1e3:.3g} kPa")
        if gauge == prm.peak_gauge:
            dt = abs(t_pk - t_pk_ref)
            tol_pct = 100.0 * prm.peak_tolerance_s / t_pk_ref
            metrics.append(Metric(
                reference=f"{prm.reference_label} {column} / SPH gauge {gauge}: time of the first peak", time=None,
                rmse_m=float("nan"), mpe_pct=100.0 * dt / t_pk_ref, tolerance_mpe_pct=tol_pct,
                passed=bool(math.isfinite(dt) and dt <= prm.peak_tolerance_s * (1 + 1e-12)), n_points=1,
                expected=t_pk_ref, scored=t_pk,
                detail=(f"|Δt| = {dt:.3f} s (tolerance {prm.peak_tolerance_s:g} s = {tol_pct:.3g} % of the "
                        f"experiment's {t_pk_ref:.3f} s); {peaks}")))
        if gauge in size_tolerance:
            err = 100.0 * (raw - raw_ref) / raw_ref
            metrics.append(Metric(
                reference=f"{prm.reference_label} {column} / SPH gauge {gauge}: size of the first peak", time=None,
                rmse_m=float("nan"), mpe_pct=abs(err), tolerance_mpe_pct=size_tolerance[gauge],
                passed=bool(judge(abs(err), size_tolerance[gauge])), n_points=1, expected=raw_ref, scored=raw,
                detail=(f"raw first peak SPH {raw / 1e3:.3g} kPa against the experiment's {raw_ref / 1e3:.3g} kPa "
                        f"({err:+.3g} %; tolerance {size_tolerance[gauge]:g} %), each as sampled; {peaks}")))
        e = gauge_errors(t, p_s / rho_g_depth, t_ref, p_ref_s / rho_g_depth, 1.0, window)  # in units of ρ0 g depth
        metrics.append(Metric(
            reference=f"{prm.reference_label} {column} / SPH gauge {gauge} p", time=None,
            rmse_m=e["rmse_m"] * depth, mpe_pct=e["pct"], n_points=e["n"],
            detail=(f"RMSE of the smoothed pressure = {e['pct']:.3g} % of ρ0 g depth = {rho_g_depth:.4g} Pa over "
                    f"{e['n']} samples, t ∈ [{window[0]:g}, {window[1]:g}] s (report only); {peaks}")))
        panels.append(Panel(
            filename=f"{problem.name}_{gauge}.png", title=f"{problem.name}: pressure {gauge}, Δl = {dx:.4g} m",
            xlabel="t [s]", ylabel="p [kPa]", span=prm.peak_window, xlim=(0.0, window[1] + 0.5),
            lines=[{"x": t_ref, "y": p_ref / 1e3, "label": f"{prm.reference_label} {gauge}", "color": "0.6",
                    "lw": 0.5},
                   {"x": t_ref, "y": p_ref_s / 1e3, "label": f"{prm.reference_label} {gauge}, {1e3 * width:g} ms mean",
                    "color": REPEAT_COLORS[0], "lw": 1.0},
                   {"x": t, "y": p_s / 1e3, "label": f"SPH {gauge}, {1e3 * width:g} ms mean", "color": SPH_COLOR,
                    "lw": 1.5}]))
    sample = cfg.time.gauge_interval if cfg.time.gauge_interval is not None else cfg.time.output_interval
    kinds = {g.name: g for g in cfg.gauge}
    sensor = [kinds[g] for g in prm.pressures if g in kinds and kinds[g].kind == "pressure_sensor"]
    if sensor:
        rates = sorted({f"{s.sample_rate:g} Hz" if s.sample_rate else f"every {sample:g} s" for s in sensor})
        sensors = (f"SPH wall pressure sensors (the mean fluid pressure over each sensing face, METHOD.md "
                   f"\"Pressure sensors\"), sampled at {', '.join(rates)}")
    else:
        sensors = (f"SPH point gauges (Shepard average over the fluid within 2h of the sensor: at a wall a "
                   f"one-sided average), sampled every {sample:g} s")
    notes.append(
        f"Heights: h = η − {z0:g} m (surface gauges, threshold η) at the experiment's samples with t ∈ "
        f"[{window[0]:g}, {window[1]:g}] s; mpe_pct is 100·RMSE/depth (depth {depth:g} m), not a mean percentage "
        f"error; pass = RMSE ≤ {tol:g} % of the depth at every gauge. Pressures: {sensors}; "
        f"both series smoothed by a {1e3 * width:g} ms centred running mean; judged: the time of {prm.peak_gauge}'s "
        f"first peak (smoothed) within {prm.peak_tolerance_s:g} s of the experiment's (mpe_pct = 100·|Δt|/t_exp)"
        + (f", and the raw first peaks of {', '.join(size_tolerance)} against the experiment's raw ones"
           if size_tolerance else "") + "; the other rows are report only.")
    return metrics, panels, notes
