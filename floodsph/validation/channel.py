"""Scoring the channel-flow run: steady velocity, outlet pressure and mass flux against the open boundaries' imposed values.

Definitions (every frame with t ≥ ``t_steady``, the run's own zones and constants):

- **mean velocity**: mean x-velocity of the fluid particles with x ∈ ``mid`` · L (L = conduit
  length from the inlet to the outlet line), time-averaged; error = |ū − U| / U with U the
  inlet's imposed speed at the end of its table.
- **outlet pressure**: the straight line p(x) fitted (least squares) to the fluid particles'
  Tait pressure over x ∈ ``fit`` · L, evaluated at the outlet line x = L and time-averaged;
  error = |p(L) − p_imposed| / (ρ0 c0 U), the inflow's water-hammer pressure (the scale of the
  pressure waves the start-up sends through the conduit). p_imposed is the outlet's imposed
  density through the Tait EOS (:func:`floodsph.physics.eos.tait_pressure`).
- **mass flux in / out**: slopes of mass_in / mass_out (mass_balance.csv) against time over the
  same window, least squares; error relative to ρ0 U H (H = inlet length).

``Metric.rmse_m`` has no length meaning here and is left empty (null in the JSON); the
percentage is in ``mpe_pct``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from floodsph.analysis.metrics import judge
from floodsph.particles import KIND_FLUID
from floodsph.validation.figures import SPH_COLOR
from floodsph.validation.results import Metric, Panel
from floodsph.validation.runs import frames, mass_balance, read_config, read_frame
from floodsph.validation.spec import N_STATIONS, ChannelParams, Problem


def _zones_and_constants(run_dir: Path):
    """The run's open-boundary zones and physical constants, rebuilt from its config.toml."""
    from floodsph.case.build import build_case

    case = build_case(read_config(run_dir))
    return case.zones, case.constants


def channel_series(run_dir: Path, t_steady: float, fit=(0.2, 0.9), mid=(0.3, 0.7)) -> dict:
    """Per frame with t ≥ t_steady: time, mean mid-conduit velocity, fitted pressure at the outlet
    line and its slope, plus the geometry and imposed values (see the module docstring)."""
    from floodsph.physics.eos import tait_pressure

    zones, c = _zones_and_constants(run_dir)
    inlet = next(z for z in zones if z.is_inlet)
    outlet = next(z for z in zones if not z.is_inlet)
    axis = inlet.normal
    x_in = float(inlet.origin @ axis)
    length = float(outlet.origin @ axis) - x_in
    u_in = float(np.linalg.norm(inlet.velocity_table[-1, 1:]))
    p_imposed = tait_pressure(float(outlet.density_value), c.rho0, c.B, c.gamma)
    rows = []
    for _, t, path in frames(run_dir):
        if t < t_steady - 1e-9:
            continue
        f = read_frame(path)
        fluid = np.asarray(f["kind"]) == KIND_FLUID
        s = (np.asarray(f["position"])[fluid] @ axis - x_in) / length
        u = np.asarray(f["velocity"])[fluid] @ axis
        p = np.asarray(f["pressure"])[fluid]
        in_fit = (s > fit[0]) & (s < fit[1])
        in_mid = (s > mid[0]) & (s < mid[1])
        if in_fit.sum() < 2 or not in_mid.any():
            continue
        slope, intercept = np.polyfit(s[in_fit] * length, p[in_fit], 1)
        rows.append((t, float(u[in_mid].mean()), float(intercept + slope * length), float(slope)))
    arr = np.array(rows).reshape(-1, 4)
    return {"t": arr[:, 0], "u_mid": arr[:, 1], "p_outlet": arr[:, 2], "dpdx": arr[:, 3], "length": length,
            "height": float(inlet.length), "u_in": u_in, "p_imposed": float(p_imposed), "rho0": c.rho0,
            "c0": c.c0, "inlet": inlet.name, "outlet": outlet.name}


def _flux_slope(t: np.ndarray, m: np.ndarray, t_steady: float) -> float:
    late = t >= t_steady - 1e-9
    return float(np.polyfit(t[late], m[late], 1)[0]) if late.sum() >= 2 else float("nan")


def score_channel(run_dir: Path, problem: Problem, n: int = N_STATIONS):
    """Steady channel flow vs the imposed inlet velocity and outlet pressure (module docstring);
    pass = every error ≤ ``tolerance_pct``. Returns (metrics, panels, notes)."""
    prm = problem.params_as(ChannelParams)
    t0 = float(prm.t_steady)
    tol = float(prm.tolerance_pct)
    s = channel_series(Path(run_dir), t0, tuple(prm.fit), tuple(prm.mid))
    nan = float("nan")
    metrics = []

    def judged(value_pct: float) -> bool:
        return bool(judge(value_pct, tol))

    window = f"t ∈ [{t0:g}, {s['t'].max():g}] s over {s['t'].size} frames" if s["t"].size else "no frames"
    u_mean = float(np.mean(s["u_mid"])) if s["t"].size else nan
    u_err = 100.0 * abs(u_mean - s["u_in"]) / s["u_in"]
    metrics.append(Metric(f"imposed inlet velocity {s['u_in']:g} m/s / SPH mean velocity", None, nan, u_err,
                          tol, judged(u_err), int(s["t"].size), expected=s["u_in"], scored=u_mean,
                          detail=f"ū = {u_mean:.5g} m/s over x ∈ [{prm.mid[0]:g}, {prm.mid[1]:g}] L, {window}"))
    scale = s["rho0"] * s["c0"] * s["u_in"]
    p_mean = float(np.mean(s["p_outlet"])) if s["t"].size else nan
    p_err = 100.0 * abs(p_mean - s["p_imposed"]) / scale
    metrics.append(Metric(f"imposed outlet pressure {s['p_imposed']:g} Pa / SPH fitted p(L)", None, nan, p_err,
                          tol, judged(p_err), int(s["t"].size), expected=s["p_imposed"], scored=p_mean,
                          detail=f"p(L) = {p_mean:.4g} Pa (scale ρ0 c0 U = {scale:.4g} Pa), fitted slope "
                                 f"{np.mean(s['dpdx']) if s['t'].size else nan:.4g} Pa/m, {window}"))
    mb = mass_balance(Path(run_dir))
    q = s["rho0"] * s["u_in"] * s["height"]
    for side, key in (("in", f"{s['inlet']}_in_kg"), ("out", f"{s['outlet']}_out_kg")):
        slope = _flux_slope(mb["time_s"], mb[key], t0) if key in mb else nan
        err = 100.0 * abs(slope - q) / q
        metrics.append(Metric(f"imposed mass flux ρ0 U H = {q:g} kg/s per m / SPH mass flux {side}", None, nan, err,
                              tol, judged(err), int(np.sum(mb["time_s"] >= t0 - 1e-9)) if mb else 0,
                              expected=q, scored=slope,
                              detail=f"slope of {key} = {slope:.5g} kg/s per m over t ≥ {t0:g} s"))
    lines = [{"x": s["t"], "y": s["p_outlet"], "label": "SPH fitted p(L)", "color": SPH_COLOR, "lw": 1.5},
             {"x": s["t"], "y": np.full(s["t"].shape, s["p_imposed"]), "label": "imposed", "color": "k", "ls": "--"}]
    panels = [Panel(filename=f"{problem.name}_outlet_pressure.png",
                    title=f"{problem.name}: pressure at the outlet line (fitted), ±{tol:g} % of ρ0 c0 U",
                    xlabel="t [s]", ylabel="p [Pa]", lines=lines,
                    ylim=(s["p_imposed"] - 4 * tol / 100 * scale, s["p_imposed"] + 4 * tol / 100 * scale))]
    notes = [f"Conduit L = {s['length']:g} m, H = {s['height']:g} m, U = {s['u_in']:g} m/s, c0 = {s['c0']:.4g} m/s; "
             f"steady window t ≥ {t0:g} s. Pressure scale ρ0 c0 U = {scale:.4g} Pa (see floodsph.validation.channel)."]
    return metrics, panels, notes
