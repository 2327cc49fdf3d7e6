"""A validation problem as an ensemble: its members' perturbations, their runs on the sweep machinery, and their scores combined (median, band, the reference-in-band rule).

A single run's error is one draw from a spread (``benchmarks/metric_spread.py``: changing the Courant
number in its fourth significant digit moves the judged errors by 2–12 % of their values). An
ensemble runs the problem N times, the members differing only by such a perturbation, and judges the
median.

- Members: member ``i`` of problem P runs into ``OUT/P/member-<i>/`` (a problem made of several runs,
  the rig's tests, into ``OUT/P/member-<i>/<test>/``); ``OUT/P/sweep.toml`` and ``results.csv`` are the
  sweep's (:func:`floodsph.sweep.run_spec`). The default perturbation is
  :func:`default_perturbation` of the Courant number ``time.cfl``; ``--perturb KEY=V1,...,VN`` gives
  member i the i-th value instead.
- Resume: a member whose ``summary.json`` says ``completed`` or ``unstable`` is read, not run again; a
  folder holding something else than an ensemble is refused (nothing is deleted or overwritten that
  the ensemble did not write).
- Combining (:func:`combine_metrics`): per metric, the members' values of the number its target
  judges (:attr:`~floodsph.validation.results.Metric.judged_pct`) in member order; a member without
  a value (NaN) counts as +∞, worse than any value; median, min and max over those. The target is
  judged on the median (:func:`floodsph.analysis.metrics.judge`); ``rmse_m`` and ``mpe_pct`` of the
  combined metric are the medians of the members' own.
- Reference in band (:func:`reference_in_band`): at each point compared (a profile's stations, a
  series' reference samples, or a single value) the band is [min, max] of the members' values
  there; the reference is inside at a point if min ≤ reference ≤ max; points where the reference
  or every member has no value are not counted. Reported as "k of n points"; for a single value,
  whether it lies within [min, max].
- Figures (:func:`combine_panels`): a curve the same in every member (a reference) is drawn once; a
  curve that differs (SPH's) is interpolated onto the first member's x, its min–max over the
  members shaded and its median drawn.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Sequence

import numpy as np

from floodsph.analysis.metrics import judge
from floodsph.validation.results import Metric, Panel, ProblemResult
from floodsph.validation.spec import Problem

DEFAULT_PERTURBED_KEY = "time.cfl"  #: what the default perturbation changes: the Courant number
PERTURBED_DIGIT = 4  #: the default perturbation changes that significant digit
MEMBER_PREFIX = "member-"
#: a member whose run folder's summary.json has one of these statuses is read, not run again
FINISHED_STATUSES = ("completed", "unstable")


class EnsembleError(ValueError):
    """An ensemble that cannot be set up as asked (its flags, or its folder); nothing was run."""


# --------------------------------------------------------------------------- members


def default_perturbation(value: float, n: int, digit: int = PERTURBED_DIGIT) -> list[float]:
    """The values of N members for a setting ``value``: member 0 has ``value`` itself (the unperturbed
    run, the one ``floodsph validate`` without ``--ensemble`` makes); member 2j−1 has value − j·u and
    member 2j value + j·u, u a unit of the ``digit``-th significant digit, u = 10^(⌊log10|value|⌋ −
    digit + 1). For the Courant number 0.2: 0.2, 0.1999, 0.2001, 0.1998, 0.2002, …"""
    if n < 1:
        raise ValueError(f"an ensemble has at least one member, got {n}")
    if not math.isfinite(value) or value == 0.0:
        raise ValueError(f"cannot perturb {value!r} in its significant digits")
    unit = 10.0 ** (math.floor(math.log10(abs(value))) - digit + 1)
    steps = [0] + [(-1 if i % 2 else 1) * ((i + 1) // 2) for i in range(1, n)]
    return [float(f"{value + k * unit:.12g}") for k in steps]  # .12g: no binary round-off in the value


def member_name(i: int) -> str:
    """The folder of member ``i``: ``member-<i>``."""
    return f"{MEMBER_PREFIX}{i}"


def parse_perturb(texts: Sequence[str], n: int | None) -> tuple[int, dict[str, list[Any]]]:
    """``--perturb KEY=V1,...`` flags (TOML values, as ``floodsph sweep --vary``) → (N, {KEY: values}).
    Every flag must give N values (``n`` from ``--ensemble``, else the first flag's count); N ≥ 2.
    Raises EnsembleError naming the flag."""
    from floodsph.sweep import SweepError, parse_vary

    out: dict[str, list[Any]] = {}
    for text in texts:
        try:
            key, values = parse_vary(text)
        except SweepError as exc:
            raise EnsembleError(str(exc).replace("--vary", "--perturb")) from None
        if key in out:
            raise EnsembleError(f"--perturb {text!r}: {key} is perturbed twice")
        if n is None:
            n = len(values)
        if len(values) != n:
            raise EnsembleError(f"--perturb {text!r}: {len(values)} value(s) for an ensemble of {n} members (member i "
                                f"gets the i-th value: give exactly {n})")
        out[key] = values
    if n is None or n < 2:
        raise EnsembleError(f"--ensemble N needs N >= 2 members, got {n}")
    return n, out


def member_values(problem: Problem, n: int, perturb: dict[str, list[Any]], dx: float | None = None,
                  overrides: Sequence[str] = ()) -> list[dict[str, Any]]:
    """The overrides (key → value) of each of the N members: ``perturb``'s i-th values, or by default
    :func:`default_perturbation` of the Courant number the problem's case has with its overrides,
    ``overrides`` and ``dx`` (raises CaseConfigError for a case that does not load)."""
    if perturb:
        return [{k: v[i] for k, v in perturb.items()} for i in range(n)]
    from floodsph.config.load import load_case_config

    cfg = load_case_config(problem.case, overrides=list(problem.overrides) + list(overrides), dx=dx)
    return [{DEFAULT_PERTURBED_KEY: v} for v in default_perturbation(float(cfg.time.cfl), n)]


def describe_perturbation(values: list[dict[str, Any]]) -> str:
    """One line naming what differs between the members, e.g. ``time.cfl = 0.2, 0.1999, 0.2001``."""
    keys = list(dict.fromkeys(k for v in values for k in v))
    return "; ".join(f"{k} = {', '.join(str(v.get(k)) for v in values)}" for k in keys)


def recorded_values(folder: Path, n: int) -> list[dict[str, Any]] | None:
    """The perturbation of members 0…n−1 as ``folder/sweep.toml`` records it (a problem of several runs:
    the keys whose values differ between the members, from each member's first run); None without one."""
    from floodsph.sweep import SWEEP_FILE, SweepSpec

    toml = Path(folder) / SWEEP_FILE
    if not toml.is_file():
        return None
    members = SweepSpec.from_toml(toml.read_text(encoding="utf-8")).members
    values = []
    for i in range(n):
        name = member_name(i)
        found = next((m for m in members if m.id == name or m.id.startswith(name + "/")), None)
        values.append(dict(found.values) if found is not None else {})
    keys = [k for k in dict.fromkeys(k for v in values for k in v) if len({repr(v.get(k)) for v in values}) > 1]
    return [{k: v.get(k) for k in keys} for v in values] if keys else values


def ensemble_spec(problem: Problem, values: list[dict[str, Any]], dx: float | None = None,
                  overrides: Sequence[str] = (), threads_per_run: int = 1):
    """The :class:`floodsph.sweep.SweepSpec` of the ensemble: the problem's case, its overrides then
    ``overrides`` for every member, and per member its perturbation (a problem of several runs: one
    sweep member ``member-<i>/<run>`` per run, with that run's own overrides). The members' gauges are
    sampled as the case says (the same files a run without ``--ensemble`` scores)."""
    from floodsph.config.load import _parse_value
    from floodsph.sweep import Member, SweepSpec

    members = []
    for i, own in enumerate(values):
        if not problem.members:
            members.append(Member(member_name(i), dict(own)))
            continue
        for part in problem.members:
            sets = {k.strip(): _parse_value(v, f"{k}={v}") for k, _, v in (s.partition("=") for s in part.overrides)}
            members.append(Member(f"{member_name(i)}/{part.name}", {**sets, **own}))
    return SweepSpec(case=problem.case, members=members, dx=dx, sets=list(problem.overrides) + list(overrides),
                     threads_per_run=int(threads_per_run))


def finished(run_dir: Path) -> bool:
    """A member run that is done: its summary.json's status is one of :data:`FINISHED_STATUSES`."""
    from floodsph.validation.runs import run_cost

    return run_cost(run_dir).get("status") in FINISHED_STATUSES


def merged_spec(folder: Path, spec):
    """The spec to write into ``folder``: ``spec`` plus the members of an ensemble already there that
    ``spec`` does not have (a smaller N keeps the larger one's members). Raises EnsembleError if the
    folder holds something else than an ensemble, or one of another case, Δl or overrides, or a member
    of the same name with other values."""
    from floodsph.sweep import SWEEP_FILE, SweepSpec

    folder = Path(folder)
    toml = folder / SWEEP_FILE
    if not toml.is_file():
        if folder.exists() and (not folder.is_dir() or any(folder.iterdir())):
            raise EnsembleError(f"{folder} exists and holds no {SWEEP_FILE}: it is not an ensemble (a run of "
                                "'floodsph validate' without --ensemble?); choose another --out (floodsph never "
                                "deletes or overwrites what it did not write)")
        return spec
    old = SweepSpec.from_toml(toml.read_text(encoding="utf-8"))
    same = (old.case, old.dx, list(old.sets), old.gauge_interval) == (spec.case, spec.dx, list(spec.sets),
                                                                      spec.gauge_interval)
    clash = [m.id for m in old.members for new in spec.members if m.id == new.id and m.values != new.values]
    if not same or clash:
        what = f"members {', '.join(clash)} with other values" if clash else \
            (f"case {old.case}, Δl {old.dx}, overrides {old.sets}, not case {spec.case}, Δl {spec.dx}, "
             f"overrides {spec.sets}")
        raise EnsembleError(f"{folder} holds an ensemble of another definition ({what}): choose another --out, or "
                            f"ask for the same one to reuse its members")
    ids = {m.id for m in spec.members}
    spec.members = list(spec.members) + [m for m in old.members if m.id not in ids]
    return spec


def run_ensemble(problem: Problem, folder: Path, values: list[dict[str, Any]], dx: float | None = None,
                 overrides: Sequence[str] = (), threads_per_run: int = 1, workers: int | None = None,
                 scheduler: str | None = None, progress: bool = True, log=print) -> dict[str, str]:
    """Run the members of ``problem`` not finished yet into ``folder`` (:func:`floodsph.sweep.run_spec`);
    returns {member name: status} of the N asked for ("completed", "unstable", "failed", "interrupted";
    "completed" for one read from an earlier invocation)."""
    from floodsph.sweep import run_spec

    spec = ensemble_spec(problem, values, dx, overrides, threads_per_run)
    asked = {m.id for m in spec.members}
    spec = merged_spec(folder, spec)
    todo = [m.id for m in spec.members if m.id in asked and not finished(Path(folder) / m.id)]
    log(f"validate: {problem.name}: ensemble of {len(values)} in {folder}: {len(asked) - len(todo)} run(s) "
        f"finished before, {len(todo)} to run")
    rows = run_spec(spec, Path(folder), todo, workers=workers, scheduler=scheduler, progress=progress, log=log)
    status: dict[str, str] = {}
    for row in rows:
        name = str(row["member"]).split("/")[0]
        if name in {member_name(i) for i in range(len(values))}:
            previous = status.get(name, "completed")
            status[name] = previous if previous != "completed" else str(row.get("status"))
    return status


# --------------------------------------------------------------------------- numbers


@dataclass(frozen=True)
class EnsembleStats:
    """The members' values of one number [%] in member order; a NaN (a member without a value)
    ranks above every number: :meth:`of` computes ``median``, ``min``, ``max`` with NaN as +∞."""

    values: tuple[float, ...]
    median: float
    min: float
    max: float

    @classmethod
    def of(cls, values: Sequence[float]) -> "EnsembleStats":
        v = np.array([float(x) if x is not None else math.nan for x in values], dtype=float)
        if v.size == 0:
            raise ValueError("an ensemble statistic of no values")
        ranked = np.where(np.isnan(v), np.inf, v)
        return cls(tuple(float(x) for x in v), float(np.median(ranked)), float(ranked.min()), float(ranked.max()))

    @property
    def members(self) -> int:
        return len(self.values)

    def to_json(self) -> dict[str, Any]:
        """``{"members", "median", "min", "max", "values"}``; a non-finite number is null."""
        def num(x: float):
            return float(x) if math.isfinite(x) else None
        return {"members": self.members, "median": num(self.median), "min": num(self.min), "max": num(self.max),
                "values": [num(x) for x in self.values]}


def reference_in_band(expected, scored_members: Sequence[Any]) -> tuple[int, int] | None:
    """(points where min ≤ reference ≤ max of the members, points counted) — the rule of the module
    docstring; None if the members' values cannot be compared point by point (missing, or of
    different lengths)."""
    if expected is None or not scored_members or any(s is None for s in scored_members):
        return None
    ref = np.atleast_1d(np.asarray(expected, dtype=float))
    members = [np.atleast_1d(np.asarray(s, dtype=float)) for s in scored_members]
    if any(m.shape != ref.shape for m in members):
        return None
    stack = np.vstack(members)
    counted = np.isfinite(ref) & np.isfinite(stack).any(axis=0)
    if not counted.any():
        return 0, 0
    with np.errstate(invalid="ignore"):
        lo, hi = np.nanmin(stack[:, counted], axis=0), np.nanmax(stack[:, counted], axis=0)
    r = ref[counted]
    return int(np.count_nonzero((lo <= r) & (r <= hi))), int(counted.sum())


def _median(values: Sequence[float]) -> float:
    """The median with NaN as +∞ (:class:`EnsembleStats`), NaN if that is not finite."""
    m = EnsembleStats.of(values).median
    return m if math.isfinite(m) else math.nan


def combine_metrics(names: Sequence[str], member_metrics: Sequence[Sequence[Metric]]) -> list[Metric]:
    """One metric per (reference, time) of the first member's list, from each member's (``names``, in
    member order): the ensemble's median, band and reference-in-band (module docstring); its detail is
    the first member's."""
    keyed = [{(m.reference, m.time): m for m in ms} for ms in member_metrics]
    out = []
    for first in member_metrics[0]:
        key = (first.reference, first.time)
        found = [k.get(key) for k in keyed]
        stats = EnsembleStats.of([m.judged_pct if m is not None else math.nan for m in found])
        median = stats.median if math.isfinite(stats.median) else math.nan
        passed = None if first.passed is None else judge(median, first.tolerance_mpe_pct)
        out.append(Metric(
            reference=first.reference, time=first.time,
            rmse_m=_median([m.rmse_m if m is not None else math.nan for m in found]),
            mpe_pct=_median([m.mpe_pct if m is not None else math.nan for m in found]),
            tolerance_mpe_pct=first.tolerance_mpe_pct, passed=passed, n_points=first.n_points,
            detail=f"{names[0]}: {first.detail}" if first.detail else "", study=first.study,
            judged_value=None if first.judged_value is None else median, expected=first.expected,
            ensemble=stats, in_band=reference_in_band(first.expected, [m.scored if m else None for m in found])))
    return out


# --------------------------------------------------------------------------- figures


def _same(a, b) -> bool:
    try:
        return np.array_equal(np.asarray(a, dtype=float), np.asarray(b, dtype=float), equal_nan=True)
    except (TypeError, ValueError):
        return False


def _on(x0: np.ndarray, x, y) -> np.ndarray:
    """y(x) linearly interpolated at ``x0`` (NaN outside x's range)."""
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    if x.size < 2:
        return np.full(x0.shape, np.nan)
    order = np.argsort(x, kind="stable")
    x, y = x[order], y[order]
    return np.where((x0 < x[0]) | (x0 > x[-1]), np.nan, np.interp(x0, x, y))


def combine_panels(member_panels: Sequence[Sequence[Panel]]) -> list[Panel]:
    """The first member's figures, each curve that differs between the members replaced by its
    median and its min–max band over the members that have the figure (module docstring)."""
    out = []
    for first in member_panels[0]:
        same_fig = [p for ps in member_panels for p in ps if p.filename == first.filename]
        n = len(same_fig)
        lines, bands = [], []
        for j, ln in enumerate(first.lines):
            curves = [p.lines[j] for p in same_fig if len(p.lines) == len(first.lines)]
            if len(curves) == n and all(_same(c["x"], ln["x"]) and _same(c["y"], ln["y"]) for c in curves):
                lines.append(ln)
                continue
            x0 = np.asarray(ln["x"], dtype=float)
            stack = np.vstack([_on(x0, c["x"], c["y"]) for c in curves])
            with warnings.catch_warnings():  # a station no member reaches is NaN in the band, silently
                warnings.simplefilter("ignore", RuntimeWarning)
                lo, hi, med = np.nanmin(stack, axis=0), np.nanmax(stack, axis=0), np.nanmedian(stack, axis=0)
            label = ln.get("label") or "SPH"
            color = ln.get("color", "tab:red")
            k = len(curves)
            bands.append({"x": x0, "lo": lo, "hi": hi, "color": color, "label": f"{label}: min–max of {k} members"})
            lines.append({**ln, "y": med, "label": f"{label}: median of {k} members"})
        out.append(replace(first, lines=lines, bands=list(first.bands) + bands,
                           title=f"{first.title} — ensemble of {n}"))
    return out


# --------------------------------------------------------------------------- scoring


def score_ensemble(problem: Problem, folder: Path, n_members: int, n: int, statuses: dict[str, str] | None = None,
                   perturbation: str = "") -> ProblemResult:
    """Score each of the ``n_members`` members of ``problem`` in ``folder`` (``n`` profile stations) and
    combine them: the problem's result with the ensemble's metrics and figures. A member that is missing
    or could not be scored is named and left out; the others are scored. ``statuses``: {member: the
    sweep's status} of this invocation's runs."""
    from floodsph.validation.cli import member_cost, score_problem

    folder = Path(folder)
    statuses = statuses or {}
    names = [member_name(i) for i in range(n_members)]
    scored: list[tuple[str, ProblemResult]] = []
    left_out: list[str] = []
    for name in names:
        status = "unstable" if statuses.get(name) == "unstable" else "ok"
        r = score_problem(problem, folder / name, n=n, status=status)
        if r.status in ("missing", "error"):
            left_out.append(f"{name} ({statuses.get(name) or r.status}: {r.message})")
        else:
            scored.append((name, r))
    res = ProblemResult(name=problem.name, title=problem.title, run_dir=str(folder), tolerance=problem.tolerance,
                        ensemble={"members": n_members, "scored": [nm for nm, _ in scored],
                                  "perturbation": perturbation})
    if problem.skip_reason:
        res.status, res.message = "skipped", problem.skip_reason
        return res
    if not scored:
        res.status, res.message = "missing", "no member could be scored: " + "; ".join(left_out)
        return res
    first = scored[0][1]
    res.dx, res.cost = first.dx, member_cost([r.cost for _, r in scored])
    res.wall_time_s = res.cost.get("wall_time_s")
    unstable = [nm for nm, r in scored if r.status == "unstable"]
    if unstable:
        res.status, res.message = "unstable", f"member(s) {', '.join(unstable)} went unstable (scored from their frames)"
    res.notes.append(f"Ensemble of {n_members} members ({perturbation}); {len(scored)} scored"
                     + (f"; missing or not scored: {'; '.join(left_out)}" if left_out else "")
                     + ". Judged on the median of the members' judged numbers; a member without a value counts "
                       "as +∞. rmse_m and mpe_pct are the medians of the members' own.")
    res.notes.append("Reference in band: at each point compared (station, reference sample, or the one value) "
                     "the band is [min, max] of the members' values; the reference is inside where min ≤ reference "
                     "≤ max (points with no value in the reference or in every member are not counted).")
    seen = set(first.notes)
    res.notes.extend(first.notes)
    for nm, r in scored[1:]:
        for note in r.notes:
            if note not in seen:
                seen.add(note)
                res.notes.append(f"{nm}: {note}")
    res.metrics = combine_metrics([nm for nm, _ in scored], [r.metrics for _, r in scored])
    res.panels = combine_panels([r.panels for _, r in scored])
    return res
