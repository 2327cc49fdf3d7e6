"""The dyed jet's lateral spread at the free surface (study problem 2, the jet tank), scored against interFoam.

Definition (the SPH counterpart of the interFoam reference ``vof/jet_tank_spread.csv``, whose
``spread_surface_m`` is max |x − x0| over cells with dye > 0.1, α > 0.5 and centre
y ≥ η(x) − 0.03 m, η the topmost α = 0.5 crossing of the cell column):

    spread = max |x_i − x_jet|  over the FLUID particles i with tracer_i > 0 (the dye: jet-inlet
             particles carry tracer 1) and z_i ≥ η(x_i) − layer,

where η(x) is the free-surface height of the same frame by the fluid-fraction threshold method
(:func:`floodsph.sampling.surface.free_surface_profile`, ``method="threshold"``, the analogue of
interFoam's α = 0.5 contour) evaluated at the particle's x by linear interpolation between the
profile stations, ``x_jet`` = 0.6 m (the slot centre) and ``layer`` = 0.03 m (the reference's top
layer; 12 particle spacings at the case's Δl = 2.5 mm). Particle positions are used as they are
(as the reference uses cell centres). Where η is NaN (a dry line) no particle there qualifies.
No qualifying particle (the dye has not reached the surface layer yet) gives NaN.

``spread_any`` is the same maximum over every dyed fluid particle (the reference's ``spread_max_m``).

Scored (:func:`score_jet`) as one value per time by :func:`floodsph.analysis.metrics.spread_errors`:
``rmse_m`` = |s − s_ref| [m], ``mpe_pct`` = 100 |s − s_ref| / s_ref; the tolerance "within 20 % or
0.03 m, whichever is larger" is written as ``tolerance_mpe_pct`` = 100 · max(0.20, 0.03 m / s_ref).
The study's quoted values and the tank's water level against interFoam's are report-only rows.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from floodsph.analysis.metrics import (
    profile_errors_sampled,
    sample_reference,
    spread_errors,
    stations,
)
from floodsph.analysis.references import reference_columns
from floodsph.particles import KIND_FLUID
from floodsph.validation.figures import SPH_COLOR, particle_scatter, time_label
from floodsph.validation.results import Metric, Panel
from floodsph.validation.runs import frame_profiles, load_frame_at, read_config
from floodsph.validation.spec import N_STATIONS, JetParams, Problem, value_at_time

X_JET = 0.6  #: slot centre of the built-in jet-tank case [m]
LAYER = 0.03  #: depth of the surface layer of the interFoam reference definition [m]


def surface_layer_mask(pos, tracer, kind, x_eta, eta, layer: float = LAYER) -> np.ndarray:
    """Boolean mask of the dyed fluid particles within ``layer`` [m] of the local free surface:
    kind = fluid, tracer > 0 and z ≥ η(x) − layer, η interpolated linearly in x from the profile
    (``x_eta`` stations [m], ``eta`` heights [m], NaN = dry: such particles are excluded)."""
    pos = np.asarray(pos, dtype=np.float64)
    tracer = np.asarray(tracer)
    kind = np.asarray(kind)
    x_eta = np.asarray(x_eta, dtype=np.float64)
    eta = np.asarray(eta, dtype=np.float64)
    if x_eta.shape != eta.shape or x_eta.ndim != 1 or x_eta.size < 1:
        raise ValueError("x_eta and eta must be 1-D arrays of the same length (≥ 1)")
    if not layer >= 0:
        raise ValueError(f"layer must be ≥ 0, got {layer}")
    order = np.argsort(x_eta, kind="stable")
    x_eta, eta = x_eta[order], eta[order]
    dyed = (kind == KIND_FLUID) & (tracer > 0)
    x, z = pos[:, 0], pos[:, -1]
    # np.interp spreads a NaN station over its neighbour intervals: a particle next to a dry line is dropped
    eta_at = np.interp(x, x_eta, eta) if eta.size > 1 else np.full(x.shape, eta[0])
    with np.errstate(invalid="ignore"):
        near = z >= eta_at - layer
    return dyed & near & np.isfinite(eta_at)


def jet_spread(pos, tracer, kind, x_eta, eta, x_jet: float = X_JET, layer: float = LAYER) -> float:
    """Lateral spread of the dye at the free surface [m]: max |x − x_jet| over the particles of
    :func:`surface_layer_mask`; NaN if there is none (see the module docstring)."""
    mask = surface_layer_mask(pos, tracer, kind, x_eta, eta, layer)
    if not mask.any():
        return float("nan")
    return float(np.max(np.abs(np.asarray(pos, dtype=np.float64)[mask, 0] - x_jet)))


def spread_any(pos, tracer, kind, x_jet: float = X_JET) -> float:
    """max |x − x_jet| over every dyed fluid particle, at any depth [m]; NaN if there is none."""
    pos = np.asarray(pos, dtype=np.float64)
    dyed = (np.asarray(kind) == KIND_FLUID) & (np.asarray(tracer) > 0)
    if not dyed.any():
        return float("nan")
    return float(np.max(np.abs(pos[dyed, 0] - x_jet)))


def score_jet(run_dir: Path, problem: Problem, n: int = N_STATIONS):
    """Dyed-jet spread at the free surface at the problem's times vs interFoam (judged) and the
    study's quoted values (report only). Returns (metrics, panels, notes)."""
    run_dir = Path(run_dir)
    prm = problem.params_as(JetParams)
    cfg = read_config(run_dir)
    cols = reference_columns(prm.reference_file)
    ref_t, ref_s = cols["time"], cols[prm.reference_column]
    metrics, panels, notes = [], [], []
    notes.append(f"spread = max |x − {prm.x_jet:g} m| over fluid particles with tracer > 0 and "
                 f"z ≥ η(x) − {prm.layer:g} m (η: threshold profile of the same frame, {n} stations); "
                 "the interFoam reference uses the same definition on its cells (dye > 0.1, α > 0.5).")
    notes.append("Reconstructed set-up (tank and jet dimensions not public): the study's values are context, "
                 "not a target.")
    for t in problem.times:
        i = np.flatnonzero(np.abs(ref_t - t) <= 1e-9)
        s_ref = float(ref_s[i[0]]) if i.size else float("nan")
        study = value_at_time(prm.study, t)
        frame = load_frame_at(run_dir, t)
        if frame is None:
            notes.append(f"no frame at t = {time_label(t)} s")
            s = s_any = float("nan")
        else:
            x = stations(float(frame["profile_x_min"]), float(frame["profile_x_max"]), n)
            eta = frame_profiles(frame, cfg, x, ("threshold",))["threshold"]
            s = jet_spread(frame["position"], frame["tracer"], frame["kind"], x, eta, prm.x_jet, prm.layer)
            s_any = spread_any(frame["position"], frame["tracer"], frame["kind"], prm.x_jet)
        err, pct, tol, ok = spread_errors(s, s_ref, prm.rel_tol, prm.abs_tol_m)
        metrics.append(Metric(
            reference=f"{prm.reference_label} / SPH spread", time=t, rmse_m=err, mpe_pct=pct,
            tolerance_mpe_pct=tol, passed=ok, n_points=1, expected=s_ref, scored=s,
            detail=f"SPH {s:.4g} m (any depth {s_any:.4g} m), interFoam {s_ref:.4g} m; "
                   f"tolerance max(20 %, 0.03 m) = {max(prm.rel_tol * s_ref, prm.abs_tol_m):.3g} m",
            study=f"study {study:g} m" if study is not None else ""))
        if study is not None:
            metrics.append(Metric(
                reference="Espa & Frattini 2002 (study, as quoted) / SPH spread", time=t,
                rmse_m=abs(s - study), mpe_pct=100.0 * abs(s - study) / study, n_points=1,
                detail=f"SPH {s:.4g} m vs study {study:g} m (context only)"))
        level_lines = []
        if frame is not None and prm.level_file:
            level_lines = _jet_level(frame, cfg, t, prm, n, metrics)
        if frame is not None:
            x0 = prm.x_jet
            vl = []
            for val, lab, col, ls in ((s, "SPH spread", SPH_COLOR, "-"), (s_ref, "interFoam spread", "k", "--"),
                                      (study if study is not None else float("nan"), "study (quoted)", "0.4", ":")):
                if math.isfinite(val):
                    vl.append({"x": x0 - val, "label": lab, "color": col, "ls": ls})
                    vl.append({"x": x0 + val, "label": None, "color": col, "ls": ls})
            panels.append(Panel(
                filename=f"{problem.name}_t{time_label(t)}.png",
                title=f"{problem.name}: t = {time_label(t)} s, Δl = {float(frame['dx']):.4g} m (dye in red)",
                scatter=particle_scatter(frame, "tracer"),
                lines=[{"x": x, "y": eta, "label": "SPH η (threshold)", "color": "k", "lw": 0.8}, *level_lines],
                vlines=vl, xlim=(float(frame["profile_x_min"]), float(frame["profile_x_max"])),
                ylim=(-0.01, 0.25), equal=True))
    return metrics, panels, notes


def _jet_level(frame: dict, cfg, t: float, prm: JetParams, n: int, metrics: list) -> list[dict]:
    """Report-only: the tank's water level (integral η) against interFoam's at time t [s] — mean
    over x ∈ ``level_range`` (the outlets' hold on the level decides how deep the jet rises) and the
    profile MPE. Appends the Metric; returns the interFoam line for the figure."""
    try:
        cols = reference_columns(prm.level_file_at(t))
    except FileNotFoundError:
        return []
    x0, x1 = prm.level_range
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
