"""Scoring free-surface profiles η(x) against mesh (VOF), shallow-water and analytical (Stoker) references.

At each of the problem's times the frame's η is computed at N = 1000 cell-centred stations over the
problem's x range (:func:`floodsph.analysis.metrics.stations`) by both definitions of
:func:`floodsph.sampling.surface.free_surface_profile` ("threshold": fluid-fraction crossing of the
frame's ``surface_threshold``; "integral": bed height plus the integrated fluid fraction, like VOF
Σα dz), sampled at dz = Δl/4 from 2h below the domain's z_min to h above its z_max (as
``floodsph profile``), and scored by the profile RMSE / MPE of :mod:`floodsph.analysis.metrics`
against every :class:`~floodsph.validation.spec.ProfileRef`. A shallow-water :class:`Baseline`
is scored against the same truth, and SPH passes its second criterion if its MPE is not larger;
a mesh check scores the reference's second mesh against it (report only).
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from floodsph.analysis.metrics import (
    judge,
    profile_errors_sampled,
    sample_reference,
    stations,
)
from floodsph.analysis.references import reference_columns, stoker_depth
from floodsph.validation.figures import particle_scatter, sph_profile_style, time_label
from floodsph.validation.results import Metric, Panel
from floodsph.validation.runs import frame_profiles, load_frame_at, read_config
from floodsph.validation.spec import (
    N_STATIONS,
    Problem,
    ProfileParams,
    ProfileRef,
    value_at_time,
)


def reference_profile(ref: ProfileRef, t: float, x: np.ndarray) -> np.ndarray | None:
    """The reference heights [m] at stations ``x`` [m] at time ``t`` [s], or None if it has none at t."""
    if ref.stoker is not None:
        if ref.times is not None and value_at_time({tt: 1 for tt in ref.times}, t) is None:
            return None
        h_l, h_r, x0 = ref.stoker
        return stoker_depth(x, t, h_l, h_r, x0)
    name = value_at_time(ref.files, t)
    if name is None:
        return None
    cols = reference_columns(name)
    return sample_reference(cols[ref.x_column], cols[ref.column], x)


def bore_front(x: np.ndarray, eta: np.ndarray, depth: float) -> float:
    """The largest station x [m] where η exceeds ``depth`` [m] (NaN if none): a bore's front."""
    wet = np.flatnonzero(np.nan_to_num(eta, nan=0.0) > depth)
    return float(x[wet[-1]]) if wet.size else float("nan")


def score_profiles(run_dir: Path, problem: Problem, n: int = N_STATIONS):
    """Free-surface profiles at the problem's times against each of its :class:`ProfileRef` (both η
    definitions where the reference asks; the tolerance on ``judged_method``), plus the shallow-water
    baseline if the problem has one. Returns (metrics, panels, notes)."""
    run_dir = Path(run_dir)
    prm = problem.params_as(ProfileParams)
    cfg = read_config(run_dir)
    metrics: list[Metric] = []
    panels: list[Panel] = []
    notes: list[str] = []
    x = None
    for t in problem.times:
        frame = load_frame_at(run_dir, t)
        if frame is None:
            notes.append(f"no frame at t = {time_label(t)} s: its metrics are NaN (failed where judged)")
        if x is None and frame is not None:
            lo, hi = problem.x_range or (float(frame["profile_x_min"]), float(frame["profile_x_max"]))
            x = stations(lo, hi, n)
        xs = x if x is not None else stations(*(problem.x_range or (0.0, 1.0)), n)
        methods = sorted({m for r in problem.references for m in r.methods} | ({problem.baseline.method}
                         if problem.baseline else set()))
        etas = frame_profiles(frame, cfg, xs, methods) if frame is not None else {m: np.full(n, np.nan) for m in methods}
        lines = []
        for ref in problem.references:
            h = reference_profile(ref, t, xs)
            if h is None:
                continue
            for method in ref.methods:
                r, m, used = profile_errors_sampled(h, etas[method])
                tol = ref.tolerance_mpe_pct if method == ref.judged_method else None
                detail = f"{n} stations x ∈ [{xs[0] - 0.5 * (xs[1] - xs[0]):.4g}, {xs[-1] + 0.5 * (xs[1] - xs[0]):.4g}] m"
                if (prm.front_depth is not None and method == ref.judged_method
                        and value_at_time({tt: 1 for tt in (prm.front_times or (t,))}, t) is not None):
                    d = prm.front_depth
                    detail += (f"; bore front (last x with η > {d:g} m): SPH {bore_front(xs, etas[method], d):.3f} m, "
                               f"reference {bore_front(xs, h, d):.3f} m")
                metrics.append(Metric(
                    reference=f"{ref.name} / SPH {method}", time=t, rmse_m=r, mpe_pct=m,
                    tolerance_mpe_pct=tol, passed=judge(m, tol), n_points=used,
                    detail=detail, expected=h, scored=etas[method],
                    study=(value_at_time(ref.study, t) or "") if method == ref.judged_method else ""))
            if ref.plot:
                lines.append({"x": xs, "y": h, "label": ref.name, **ref.style})
        if problem.baseline is not None:
            b = problem.baseline
            truth = problem.references[b.truth]
            h_truth = reference_profile(truth, t, xs)
            name = value_at_time(b.files, t)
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
                    detail=f"pass = SPH MPE ≤ {b.label}'s ({mb:.3g} %)", expected=h_truth, scored=etas[b.method]))
                lines.append({"x": xs, "y": h_b, "label": b.name, **b.style})
                # how far the shallow-water answer is from SPH as well (SPH as the reference)
                rs, ms, us = profile_errors_sampled(etas[b.method], h_b)
                metrics.append(Metric(reference=f"SPH {b.method} / {b.name}", time=t, rmse_m=rs, mpe_pct=ms,
                                      n_points=us, detail="the shallow-water answer against SPH (report only)"))
        if problem.mesh_check is not None:
            mc = problem.mesh_check
            h_truth = reference_profile(problem.references[mc.truth], t, xs)
            name = value_at_time(mc.files, t)
            if h_truth is not None and name is not None:
                cols = reference_columns(name)
                rc, mc_pct, uc = profile_errors_sampled(h_truth, sample_reference(cols[mc.x_column], cols[mc.column], xs))
                metrics.append(Metric(reference=f"{problem.references[mc.truth].name} / {mc.name}", time=t, rmse_m=rc,
                                      mpe_pct=mc_pct, n_points=uc,
                                      detail="the reference's own mesh uncertainty (report only)"))
        if frame is not None:
            sph_lines = [{"x": xs, "y": etas[m], "label": f"SPH η ({m})", **sph_profile_style(m)} for m in methods]
            ymax = max([np.nanmax(ln["y"]) for ln in lines + sph_lines if np.isfinite(ln["y"]).any()] + [0.01])
            panels.append(Panel(
                filename=f"{problem.name}_t{time_label(t)}.png",
                title=f"{problem.name}: t = {time_label(t)} s, Δl = {float(frame['dx']):.4g} m",
                scatter=particle_scatter(frame, problem.color_by), lines=lines + sph_lines,
                xlim=(float(frame["profile_x_min"]), float(frame["profile_x_max"])),
                ylim=(-0.02 * ymax, 1.35 * ymax)))
    return metrics, panels, notes
