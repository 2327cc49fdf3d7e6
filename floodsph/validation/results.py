"""Result types of a validation: Metric (one scored comparison), Panel (one figure's data), ProblemResult."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

JSON_METRIC_KEYS = ("reference", "time", "rmse_m", "mpe_pct", "tolerance_mpe_pct", "passed")
JSON_ENSEMBLE_KEYS = ("members", "median", "min", "max", "values")  #: a judged metric's "ensemble" entry
JSON_PROBLEM_KEYS = ("name", "dx", "wall_time_s", "metrics")


def _json_number(v) -> float | None:
    """A float for the JSON, None for a missing or non-finite value (strict JSON has no NaN)."""
    return None if v is None or not math.isfinite(float(v)) else float(v)


@dataclass
class Metric:
    """One scored comparison. ``reference`` names both sides: "<reference> / <what is scored>".

    ``time`` [s] is None for a metric over a time window; ``rmse_m`` [m], ``mpe_pct`` and
    ``tolerance_mpe_pct`` [%]; ``passed`` is None for report-only rows. ``n_points``, ``detail``
    and ``study`` (the study's own values, shown beside) are report-only and not written to the
    JSON (which has exactly :data:`JSON_METRIC_KEYS`, and ``"ensemble"`` for a judged metric of an
    ensemble).

    ``judged_value`` [%]: the number the target judges where it is not ``mpe_pct`` (the surge front's
    maximum error); ``expected`` / ``scored``: the reference's and SPH's values at the points compared
    (stations, reference samples, or one value), for the ensemble's reference-in-band rule
    (:mod:`floodsph.validation.ensemble`); ``ensemble``: the members' spread of the judged number
    (:class:`floodsph.validation.ensemble.EnsembleStats`) and ``in_band`` (reference points inside the
    members' band, points compared), set on an ensemble's metrics only."""

    reference: str
    time: float | None
    rmse_m: float
    mpe_pct: float
    tolerance_mpe_pct: float | None = None
    passed: bool | None = None
    n_points: int = 0
    detail: str = ""
    study: str = ""
    judged_value: float | None = None
    expected: Any = None
    scored: Any = None
    ensemble: Any = None
    in_band: tuple[int, int] | None = None

    @property
    def judged_pct(self) -> float:
        """The number the target judges [%]: ``judged_value`` where set, else ``mpe_pct``."""
        return self.mpe_pct if self.judged_value is None else self.judged_value

    def to_json(self) -> dict[str, Any]:
        out = {
            "reference": self.reference,
            "time": _json_number(self.time),
            "rmse_m": _json_number(self.rmse_m),
            "mpe_pct": _json_number(self.mpe_pct),
            "tolerance_mpe_pct": _json_number(self.tolerance_mpe_pct),
            "passed": None if self.passed is None else bool(self.passed),
        }
        if self.ensemble is not None and self.passed is not None:
            out["ensemble"] = self.ensemble.to_json()
        return out


@dataclass
class Panel:
    """Data of one figure (drawn by :func:`floodsph.validation.figures.draw_panel`).

    ``scatter``: {"x", "y", "c" (colour values or None), "clabel", "cmap"} for the fluid, optional
    "wall_x", "wall_y" drawn grey; ``lines``: dicts {"x", "y", "label"} plus optional matplotlib
    keywords ("color", "ls", "lw", "marker"); ``vlines``: {"x", "label", "color", "ls"};
    ``span``: (x0, x1) shaded; ``xlim``/``ylim``; ``equal``: equal aspect; ``bands``: {"x", "lo",
    "hi", "label", "color"} shaded between lo and hi (an ensemble's members' curves)."""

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
    bands: list[dict] = field(default_factory=list)


@dataclass
class ProblemResult:
    """Everything the report says about one problem. ``status``: "ok", "unstable" (scored from the
    frames written before the failure), "missing" (no run to score), "error" (bad input) or
    "skipped" (not set up). ``dx`` [m], ``wall_time_s`` [s]. ``ensemble``: for a problem run as an
    ensemble, {"members": N asked, "scored": names of the members scored, "perturbation": what
    differs between them} (None otherwise)."""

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
    ensemble: dict[str, Any] | None = None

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
        return {"name": self.name, "dx": _json_number(self.dx), "wall_time_s": _json_number(self.wall_time_s),
                "metrics": [m.to_json() for m in self.metrics]}
