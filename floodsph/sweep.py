"""Scenario ensembles on Dask: run_sweep / `floodsph sweep` runs the members of a sweep in worker processes and tabulates their results.

A sweep is a case and a list of members, each a set of overrides (the ``--set`` syntax): the
Cartesian product of ``--vary KEY=V1,V2,...`` lists, or the named scenarios of a ``--grid`` file.
Every member is a normal run folder ``DIR/<member-id>/``; ``DIR/sweep.toml`` is the sweep's
definition and ``DIR/results.csv`` (and ``results.parquet`` where pyarrow is installed) one row per
member: its varied values, status, cost, and per gauge the maximum water depth, its time and the
first arrival time, per open boundary the volume in and out, per coupled manhole the volume
exchanged each way. The gauges of a member whose case sets no ``time.gauge_interval`` are sampled
every tenth of its output interval (``gauge_interval``), so that the arrival times resolve to that
rather than to the frames.

Execution is dask.distributed: a ``LocalCluster`` of ``workers`` processes with one task thread each
and Numba pinned to ``threads_per_run`` threads (``NUMBA_NUM_THREADS`` in the workers' environment,
and ``numba.set_num_threads`` in the task, as Numba ignores the ``OMP_NUM_THREADS`` Dask sets), or the
scheduler at ``scheduler`` (its workers must see ``DIR`` at the same path and have floodsph
installed). A member runs in one worker process at a time, so pyswmm's one-simulation-per-process
rule holds. A member that fails, goes unstable or is lost with its worker is recorded as such and
the others go on; Ctrl-C stops the sweep, records the members not done as ``interrupted``, and
``resume=True`` (``floodsph sweep --resume DIR``) runs only the members not ``completed``.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
import re
import time as _time
import tomllib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Iterable, Sequence

import numpy as np

from .config.errors import CaseConfigError
from .config.load import _toml_value, load_case_config, resolve_case_source
from .interrupt import stop_on_signals
from .output.atomic import atomic_write_bytes, atomic_write_text
from .output.hazard import first_arrival

SWEEP_FILE = "sweep.toml"
RESULTS_CSV = "results.csv"
RESULTS_PARQUET = "results.parquet"
SWEEP_PNG = "sweep.png"
STATUSES = ("completed", "unstable", "failed", "interrupted")
#: default depth rise [m] over a gauge's initial depth that counts as the flood's arrival (maps.wet_depth's default)
ARRIVAL_DEPTH_M = 0.01
#: a member whose case sets no time.gauge_interval samples its gauges every output_interval / this
GAUGE_SAMPLES_PER_FRAME = 10
_ID_RE = re.compile(r"^[A-Za-z0-9_.+-]+$")


class SweepError(ValueError):
    """A sweep that cannot be set up as asked (a bad --vary, grid file or folder); nothing was run."""


@dataclass(frozen=True)
class Member:
    """One member of a sweep: its id (its folder's name) and its overrides (key → TOML value)."""

    id: str
    values: dict[str, Any]

    def overrides(self) -> list[str]:
        """The member's overrides in the ``--set`` syntax."""
        return [f"{k}={_toml_value(v)}" for k, v in self.values.items()]


def parse_vary(text: str) -> tuple[str, list[Any]]:
    """``KEY=V1,V2,...`` → (KEY, [V1, V2, ...]): the values are TOML values as for ``--set``; a right-hand
    side that is one TOML array gives its elements (``KEY=[[0,0.25],[0,0.5]]``: two values), else it is
    split at its top-level commas (``KEY=0.01,0.02``, ``KEY="dbc","mdbc"``; bare words are strings)."""
    key, sep, rhs = text.partition("=")
    key = key.strip()
    if not sep or not key or not all(p.strip() for p in key.split(".")):
        raise SweepError(f"--vary {text!r}: expected KEY=V1,V2,... (e.g. physics.alpha=0.01,0.02)")
    rhs = rhs.strip()
    values = None
    try:
        whole = tomllib.loads(f"v = {rhs}")["v"]
        if isinstance(whole, list):
            values = whole
    except tomllib.TOMLDecodeError:
        pass
    if values is None:
        try:
            values = tomllib.loads(f"v = [{rhs}]")["v"]
        except tomllib.TOMLDecodeError:
            values = [_bare(v) for v in _split_top_level(rhs)]
    if not values:
        raise SweepError(f"--vary {text!r}: no values")
    return key, values


def _bare(text: str) -> Any:
    try:
        return tomllib.loads(f"v = {text}")["v"]
    except tomllib.TOMLDecodeError:
        return text.strip()


def _split_top_level(text: str) -> list[str]:
    out, depth, cur = [], 0, ""
    for ch in text:
        depth += ch in "[{"
        depth -= ch in "]}"
        if ch == "," and depth == 0:
            out.append(cur)
            cur = ""
        else:
            cur += ch
    return [v for v in (out + [cur]) if v.strip()]


def members_of_vary(vary: Sequence[tuple[str, list[Any]]]) -> list[Member]:
    """The Cartesian product of the ``--vary`` lists, ids m000, m001, … (the last key varies fastest)."""
    keys = [k for k, _ in vary]
    if len(set(keys)) != len(keys):
        raise SweepError(f"a key is varied twice: {keys}")
    combos = list(itertools.product(*(values for _, values in vary)))
    width = max(3, len(str(len(combos) - 1)))
    return [Member(f"m{i:0{width}d}", dict(zip(keys, combo))) for i, combo in enumerate(combos)]


def read_grid(path: Path) -> list[Member]:
    """Named scenarios from a TOML file: ``[[scenario]]`` tables with ``name`` and a table ``set`` of
    ``"KEY" = value`` overrides."""
    path = Path(path)
    try:
        data = tomllib.loads(path.read_text(encoding="utf-8"))
    except (OSError, tomllib.TOMLDecodeError) as e:
        raise SweepError(f"--grid {path}: {e}") from None
    scenarios = data.get("scenario")
    if not isinstance(scenarios, list) or not scenarios:
        raise SweepError(f"--grid {path}: expected [[scenario]] tables with name and set")
    out, seen = [], set()
    for i, s in enumerate(scenarios):
        name, values = s.get("name"), s.get("set", {})
        if not isinstance(name, str) or not _ID_RE.match(name) or name in seen:
            raise SweepError(f"--grid {path}: scenario[{i}].name {name!r} must be a unique name of letters, digits, "
                             "_ . + - (it names the member's folder)")
        extra = set(s) - {"name", "set"}
        if extra or not isinstance(values, dict):
            raise SweepError(f"--grid {path}: scenario[{i}] takes name and set only (got {sorted(set(s))})")
        seen.add(name)
        out.append(Member(name, dict(values)))
    return out


@dataclass
class SweepSpec:
    """What a sweep runs: the case (a file or a built-in name), ``dx`` [m] and ``t_end`` [s] for every
    member (None: the case's), base ``sets`` for every member, the members, the arrival threshold
    [m], the Numba threads per member and ``gauge_interval`` [s], the sampling of the gauges given to
    every member (None: the case's own; a member varying time.gauge_interval keeps its value)."""

    case: str
    members: list[Member]
    dx: float | None = None
    t_end: float | None = None
    sets: list[str] = field(default_factory=list)
    arrival_depth_m: float = ARRIVAL_DEPTH_M
    threads_per_run: int = 1
    gauge_interval: float | None = None

    def base_overrides(self) -> list[str]:
        """The overrides of every member before its own: ``sets``, then the gauge interval."""
        extra = [f"time.gauge_interval={self.gauge_interval!r}"] if self.gauge_interval is not None else []
        return list(self.sets) + extra

    def varied_keys(self) -> list[str]:
        return list(dict.fromkeys(k for m in self.members for k in m.values))

    def to_toml(self) -> str:
        lines = ["# floodsph sweep definition (floodsph sweep --resume DIR reads it)", "[sweep]",
                 f"case = {_toml_value(self.case)}", f"arrival_depth_m = {self.arrival_depth_m!r}",
                 f"threads_per_run = {self.threads_per_run}"]
        if self.dx is not None:
            lines.append(f"dx = {self.dx!r}")
        if self.t_end is not None:
            lines.append(f"t_end = {self.t_end!r}")
        if self.gauge_interval is not None:
            lines.append(f"gauge_interval = {self.gauge_interval!r}")
        lines.append(f"sets = {_toml_value(list(self.sets))}")
        for m in self.members:
            lines += ["", "[[member]]", f"id = {_toml_value(m.id)}", "[member.set]"]
            lines += [f"{_toml_value(k)} = {_toml_value(v)}" for k, v in m.values.items()]
        return "\n".join(lines) + "\n"

    @classmethod
    def from_toml(cls, text: str) -> "SweepSpec":
        d = tomllib.loads(text)
        s = d["sweep"]
        members = [Member(m["id"], dict(m.get("set", {}))) for m in d.get("member", [])]
        return cls(case=s["case"], members=members, dx=s.get("dx"), t_end=s.get("t_end"), sets=list(s.get("sets", [])),
                   arrival_depth_m=float(s.get("arrival_depth_m", ARRIVAL_DEPTH_M)),
                   threads_per_run=int(s.get("threads_per_run", 1)), gauge_interval=s.get("gauge_interval"))


def default_gauge_interval(spec: SweepSpec) -> float | None:
    """The gauge sampling a sweep gives its members [s]: None where the case (with ``sets``) has its own
    time.gauge_interval, else its output interval / :data:`GAUGE_SAMPLES_PER_FRAME`, so that arrival times
    resolve finer than the frames (the sampling never changes a step: the runs are the same)."""
    try:
        cfg = load_case_config(spec.case, overrides=list(spec.sets), dx=spec.dx, t_end=spec.t_end)
    except CaseConfigError:
        return None  # check_members reports it, per member
    if cfg.time.gauge_interval is not None or not cfg.gauge:
        return None
    return cfg.time.output_interval / GAUGE_SAMPLES_PER_FRAME


def check_members(spec: SweepSpec):
    """Every member's configuration, validated before anything runs (CaseConfigError naming the member)."""
    out = []
    for m in spec.members:
        try:
            out.append(load_case_config(spec.case, overrides=spec.base_overrides() + m.overrides(), dx=spec.dx,
                                        t_end=spec.t_end))
        except CaseConfigError as exc:
            raise CaseConfigError(exc.problems, source=f"{exc.source or spec.case} (sweep member {m.id}: "
                                  f"{', '.join(m.overrides())})") from None
    return out


# ----------------------------------------------------------------------------------- one member
def run_member(spec_toml: str, member_id: str, out_dir: str) -> dict:
    """Run one member in this process (a Dask task) and return its row; never raises for the run's
    own outcome (unstable, failed, interrupted are statuses)."""
    import numba

    from .runner import RunInterrupted, run_case
    from .simulation import SimulationUnstable

    spec = SweepSpec.from_toml(spec_toml)
    member = next(m for m in spec.members if m.id == member_id)
    numba.set_num_threads(max(1, min(spec.threads_per_run, numba.config.NUMBA_NUM_THREADS)))
    run_dir = Path(out_dir) / member.id
    row: dict[str, Any] = {"member": member.id, **{k: _cell(v) for k, v in member.values.items()},
                           "threads": numba.get_num_threads(), "pid": os.getpid()}
    t0 = _time.perf_counter()
    messages: list[str] = []
    try:
        run_case(spec.case, out=run_dir, dx=spec.dx, t_end=spec.t_end,
                 overrides=spec.base_overrides() + member.overrides(), progress=False, log=messages.append)
        row["status"], row["message"] = "completed", ""
    except SimulationUnstable as exc:
        row["status"], row["message"] = "unstable", str(exc).splitlines()[0]
    except (RunInterrupted, KeyboardInterrupt) as exc:
        row["status"], row["message"] = "interrupted", str(exc).splitlines()[0] if str(exc) else "interrupted"
    except Exception as exc:  # a member's failure is its row, never the sweep's
        row["status"], row["message"] = "failed", f"{type(exc).__name__}: {exc}".splitlines()[0]
    row["wall_time_s"] = _time.perf_counter() - t0
    try:
        cfg = load_case_config(spec.case, overrides=spec.base_overrides() + member.overrides(), dx=spec.dx,
                               t_end=spec.t_end)
        row.update(member_results(run_dir, cfg, spec.arrival_depth_m))
    except Exception as exc:  # a run that left no folder has no results
        row.setdefault("message", str(exc))
    return row


def _cell(v: Any) -> Any:
    """A varied value as a table cell: numbers and strings as they are, anything else as TOML text."""
    return v if isinstance(v, (int, float, str)) and not isinstance(v, bool) else _toml_value(v)


def gauge_bed(cfg, x) -> float:
    """Bed elevation [m] under a surface gauge at x: the top of the solid in its column (the highest
    wall or buffer particle within dx/2 of x below the lowest fluid particle there; a buffer is the
    bed of an opening), plus dx/2."""
    from .case.build import build_case
    from .particles import KIND_BUFFER, KIND_FLUID, KIND_WALL

    p = build_case(cfg).particles
    n, dx = p.n, cfg.particles.dx
    pos, kind = p.pos[:n], p.kind[:n]
    where = np.atleast_1d(np.asarray(x, float))
    col = np.all(np.abs(pos[:, :len(where)] - where) < 0.5 * dx + 1e-12, axis=1)
    water = col & (kind == KIND_FLUID)
    floor = pos[water, -1].min() if water.any() else np.inf
    walls = col & ((kind == KIND_WALL) | (kind == KIND_BUFFER)) & (pos[:, -1] < floor)
    return float(pos[walls, -1].max() + 0.5 * dx) if walls.any() else float("nan")


def member_results(run_dir: Path, cfg, arrival_depth_m: float = ARRIVAL_DEPTH_M) -> dict:
    """What a flood engineer compares, from a member's run folder: per surface gauge the maximum depth
    [m] and its time [s] and the first arrival time [s] (the arrival rule of the maps,
    :func:`floodsph.output.hazard.first_arrival`: the first sample where the depth is more than
    ``arrival_depth_m`` above its first sample's; NaN if never), over the gauge's samples (every
    time.gauge_interval, else the output times); per open boundary the volume in and out
    [m³ per metre of width in 2D]; per coupled manhole the volume up and down [m³]; the run's cost."""
    import json

    from .output.gauges import read_gauge_csv

    run_dir = Path(run_dir)
    out: dict[str, Any] = {}
    summary_path = run_dir / "summary.json"
    s = json.loads(summary_path.read_text(encoding="utf-8")) if summary_path.is_file() else {}
    out["steps"] = s.get("steps", float("nan"))
    out["particles"] = s.get("particles_max", float("nan"))
    out["t_reached_s"] = s.get("t_reached_s", float("nan"))
    rho0 = cfg.physics.rho0
    for g in cfg.gauge:
        if g.kind != "surface":
            continue
        cols = {}
        path = run_dir / "gauges" / f"{g.name}.csv"
        if path.is_file():
            _, cols = read_gauge_csv(path)
        t, eta = cols.get("time_s", np.zeros(0)), cols.get("eta_m", np.zeros(0))
        bed = gauge_bed(cfg, g.horizontal())
        depth = np.maximum(np.nan_to_num(eta - bed, nan=0.0), 0.0)
        if depth.size:
            k = int(np.argmax(depth))
            out[f"{g.name}_depth_max_m"] = float(depth[k])
            out[f"{g.name}_depth_max_time_s"] = float(t[k])
            out[f"{g.name}_arrival_s"] = first_arrival(t, depth, arrival_depth_m)
        else:
            out.update({f"{g.name}_depth_max_m": float("nan"), f"{g.name}_depth_max_time_s": float("nan"),
                        f"{g.name}_arrival_s": float("nan")})
    zones = {z["name"]: z for z in s.get("zones", [])}
    for o in cfg.open_boundary:
        z = zones.get(o.name, {})
        out[f"{o.name}_volume_in_m2"] = z.get("mass_in_kg", float("nan")) / rho0
        out[f"{o.name}_volume_out_m2"] = z.get("mass_out_kg", float("nan")) / rho0
    if cfg.coupling is not None:
        nodes = s.get("coupling", {}).get("nodes", {})
        for m in cfg.coupling.manhole:
            e = nodes.get(m.node, {})
            out[f"{m.node}_volume_to_street_m3"] = e.get("volume_to_street_m3", float("nan"))
            out[f"{m.node}_volume_to_sewer_m3"] = e.get("volume_to_sewer_m3", float("nan"))
    return out


# ----------------------------------------------------------------------------------- the sweep
def default_sweep_dir(case: str) -> Path:
    """runs/sweep-<case name>/"""
    return Path("runs") / f"sweep-{Path(case).stem if case.endswith('.toml') else case}"


def _check_folder(out: Path, resume: bool) -> None:
    if resume:
        if not (out / SWEEP_FILE).is_file():
            raise SweepError(f"{out} holds no {SWEEP_FILE}: not a floodsph sweep folder to resume")
        return
    if (out / SWEEP_FILE).is_file():
        raise SweepError(f"{out} already holds a sweep: continue it with 'floodsph sweep --resume {out}', or "
                         "choose another --out")
    if out.exists() and (not out.is_dir() or any(out.iterdir())):
        raise SweepError(f"{out} exists and is not empty: floodsph writes a sweep into a new or empty folder "
                         "(it never deletes what it did not write)")


def run_sweep(case: str | None = None, vary: Iterable[str | tuple[str, list]] = (), grid: Path | None = None,
              dx: float | None = None, t_end: float | None = None, sets: Sequence[str] = (),
              out: Path | None = None, workers: int | None = None, threads_per_run: int = 1,
              scheduler: str | None = None, resume: Path | None = None, arrival_depth_m: float = ARRIVAL_DEPTH_M,
              gauge_interval: float | None = None, progress: bool = True, log=print) -> list[dict]:
    """Run a sweep (see the module docstring) and return its rows, one dict per member in member order
    (``results_frame`` turns them into a pandas DataFrame). ``resume``: a sweep folder whose members
    not ``completed`` run again (its sweep.toml gives everything else). ``gauge_interval`` [s]: the
    sampling of every member's gauges (default: the case's time.gauge_interval, else its output interval
    / :data:`GAUGE_SAMPLES_PER_FRAME`). Raises :class:`SweepError` or
    :class:`~floodsph.config.errors.CaseConfigError` before anything runs; KeyboardInterrupt after
    recording the members not done as ``interrupted``."""
    if resume is not None:
        out = Path(resume)
        _check_folder(out, True)
        spec = SweepSpec.from_toml((out / SWEEP_FILE).read_text(encoding="utf-8"))
    else:
        if case is None:
            raise SweepError("a sweep needs a CASE (or --resume DIR)")
        vary = [v if isinstance(v, tuple) else parse_vary(v) for v in vary]
        if grid is not None and vary:
            raise SweepError("give --vary or --grid, not both")
        members = read_grid(grid) if grid is not None else members_of_vary(vary)
        if not members or (grid is None and not vary):
            raise SweepError("a sweep needs at least one --vary KEY=V1,V2,... or a --grid file")
        source = resolve_case_source(case)
        case_ref = str(source.resolve()) if Path(case).suffix == ".toml" or Path(case).exists() else case
        spec = SweepSpec(case=case_ref, members=members, dx=dx, t_end=t_end, sets=list(sets),
                         arrival_depth_m=arrival_depth_m, threads_per_run=int(threads_per_run))
        spec.gauge_interval = gauge_interval if gauge_interval is not None else default_gauge_interval(spec)
        out = Path(out) if out is not None else default_sweep_dir(case)
        _check_folder(out, False)
    if spec.threads_per_run < 1:
        raise SweepError(f"--threads-per-run must be >= 1, got {spec.threads_per_run}")
    check_members(spec)
    previous = {r["member"]: r for r in read_results(out)} if resume is not None else {}
    todo = [m for m in spec.members if previous.get(m.id, {}).get("status") != "completed"]
    out.mkdir(parents=True, exist_ok=True)
    spec_toml = spec.to_toml()
    if resume is None:
        atomic_write_text(out / SWEEP_FILE, spec_toml)
    rows = {m.id: previous[m.id] for m in spec.members if m.id in previous and m not in todo}
    log(f"floodsph: sweep of {spec.case} → {out}: {len(spec.members)} member(s), {len(todo)} to run, "
        f"{spec.threads_per_run} thread(s) each")
    t0 = _time.perf_counter()
    if todo:
        _execute(spec, spec_toml, todo, out, rows, workers, scheduler, progress, log)
    ordered = [rows[m.id] for m in spec.members if m.id in rows]
    write_results(out, ordered, spec)
    done = sum(r.get("status") == "completed" for r in ordered)
    log(f"  sweep: {done}/{len(spec.members)} completed in {_time.perf_counter() - t0:.1f} s; "
        f"{out / RESULTS_CSV}" + (f", {out / SWEEP_PNG}" if (out / SWEEP_PNG).is_file() else ""))
    return ordered


def run_spec(spec: SweepSpec, out: Path, todo: Sequence[str], workers: int | None = None,
             scheduler: str | None = None, progress: bool = True, log=print) -> list[dict]:
    """Run the members of ``spec`` whose ids are in ``todo`` into ``out/<member id>/`` on the sweep's
    machinery (``workers``, ``spec.threads_per_run``, ``scheduler`` as for :func:`run_sweep`), for a
    caller that decides itself which members are done (``floodsph validate --ensemble``). Writes
    ``out/sweep.toml`` (``spec``) and ``out/results.csv``, keeping the earlier rows of the members not
    run; returns the rows in member order. Raises CaseConfigError naming the member before anything
    runs; KeyboardInterrupt as :func:`run_sweep`."""
    out = Path(out)
    if spec.threads_per_run < 1:
        raise SweepError(f"--threads-per-run must be >= 1, got {spec.threads_per_run}")
    check_members(spec)
    run = [m for m in spec.members if m.id in set(todo)]
    previous = {r["member"]: r for r in read_results(out)}
    rows = {m.id: previous.get(m.id, {"member": m.id, **{k: _cell(v) for k, v in m.values.items()},
                                      "status": "completed", "message": "run before"})
            for m in spec.members if m not in run}
    out.mkdir(parents=True, exist_ok=True)
    spec_toml = spec.to_toml()
    atomic_write_text(out / SWEEP_FILE, spec_toml)
    if run:
        _execute(spec, spec_toml, run, out, rows, workers, scheduler, progress, log)
    ordered = [rows[m.id] for m in spec.members if m.id in rows]
    write_results(out, ordered, spec, figure=False)
    return ordered


def _execute(spec, spec_toml, todo, out, rows, workers, scheduler, progress, log) -> None:
    """Submit the members to Dask; collect rows as they finish; on Ctrl-C record the rest as interrupted."""
    from distributed import Client, LocalCluster, as_completed
    from tqdm import tqdm

    cluster = None
    if scheduler is None:
        cores = os.cpu_count() or 1
        n = workers if workers is not None else max(1, cores // spec.threads_per_run)
        n = max(1, min(int(n), len(todo)))
        cluster = LocalCluster(n_workers=n, threads_per_worker=1, processes=True, dashboard_address=":0",
                               env={"NUMBA_NUM_THREADS": str(spec.threads_per_run)}, silence_logs=40)
        client = Client(cluster)
    else:
        client = Client(scheduler)
    try:
        if _has_dashboard():
            log(f"  Dask dashboard: {client.dashboard_link}")
        futures = {client.submit(run_member, spec_toml, m.id, str(out.resolve()), key=f"floodsph-{m.id}-{_time.time_ns()}",
                                 pure=False, retries=0): m for m in todo}
        bar = tqdm(total=len(todo), desc="sweep", unit="member", disable=not progress, dynamic_ncols=True)
        failed = 0
        stop: list[str] = []  # SIGINT / SIGTERM: a flag the loop looks at, wherever the signal lands
        pending = as_completed(futures)
        try:
            with stop_on_signals(stop.append, "stopping the sweep: the members not done are recorded as "
                                 "interrupted (send it again to stop at once)"):
                while not pending.is_empty():
                    if stop:
                        raise KeyboardInterrupt(stop[0])
                    batch = pending.next_batch(block=False) if pending.has_ready() else []
                    if not batch:
                        _time.sleep(0.1)
                        continue
                    for fut in batch:
                        m = futures[fut]
                        try:
                            row = fut.result()
                        except Exception as exc:  # the worker died under it (a crash, memory)
                            row = {"member": m.id, **{k: _cell(v) for k, v in m.values.items()}, "status": "failed",
                                   "message": f"worker lost: {type(exc).__name__}: {exc}".splitlines()[0]}
                        rows[m.id] = row
                        failed += row["status"] != "completed"
                        running = sum(1 for f in futures if f.status == "pending")
                        bar.set_postfix_str(f"done {len(rows)}, running {min(running, len(client.nthreads()))}, "
                                            f"failed {failed}")
                        bar.update(1)
                        write_results(out, [rows[x.id] for x in spec.members if x.id in rows], spec, figure=False)
        except KeyboardInterrupt:
            for fut, m in futures.items():
                if m.id not in rows:
                    fut.cancel()
                    rows[m.id] = {"member": m.id, **{k: _cell(v) for k, v in m.values.items()},
                                  "status": "interrupted", "message": "the sweep was stopped (Ctrl-C)"}
            write_results(out, [rows[x.id] for x in spec.members if x.id in rows], spec)
            raise KeyboardInterrupt(f"sweep stopped; the members not done are marked interrupted in {out / RESULTS_CSV}; "
                                    f"continue with: floodsph sweep --resume {out}") from None
        finally:
            bar.close()
    finally:
        client.close()
        if cluster is not None:
            cluster.close()


def _has_dashboard() -> bool:
    try:
        import bokeh  # noqa: F401
    except ImportError:
        return False
    return True


# ----------------------------------------------------------------------------------- the table
def result_columns(spec: SweepSpec, rows: list[dict]) -> list[str]:
    head = ["member", *spec.varied_keys(), "status", "message", "wall_time_s", "steps", "particles", "t_reached_s"]
    rest = list(dict.fromkeys(k for r in rows for k in r if k not in head and k not in ("threads", "pid")))
    return head + rest + ["threads", "pid"]


def write_results(out: Path, rows: list[dict], spec: SweepSpec, figure: bool = True) -> None:
    """results.csv (atomically), results.parquet where pyarrow is installed, and sweep.png."""
    cols = result_columns(spec, rows)
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in rows:
        w.writerow(["" if r.get(c) is None else (repr(r[c]) if isinstance(r.get(c), float) else r[c]) for c in cols])
    atomic_write_text(Path(out) / RESULTS_CSV, buf.getvalue(), fsync=False)
    try:
        import pyarrow as pa
        import pyarrow.parquet as pq
    except ImportError:
        pa = None
    if pa is not None and rows:
        table = pa.table({c: [None if r.get(c) is None else str(r[c]) if isinstance(r.get(c), (list, dict))
                              else r.get(c) for r in rows] for c in cols})
        sink = pa.BufferOutputStream()
        pq.write_table(table, sink)
        atomic_write_bytes(Path(out) / RESULTS_PARQUET, sink.getvalue().to_pybytes())
    if figure and rows:
        try:
            plot_sweep(rows, spec, Path(out) / SWEEP_PNG)
        except Exception:  # a figure must not cost the sweep its table
            pass


def read_results(out: Path) -> list[dict]:
    """The rows of a sweep folder's results.csv (numbers as floats where they parse); [] if none."""
    path = Path(out) / RESULTS_CSV
    if not path.is_file():
        return []
    with path.open(encoding="utf-8", newline="") as f:
        rows = list(csv.DictReader(f))
    return [{k: _number(v) for k, v in r.items()} for r in rows]


def _number(v: str) -> Any:
    try:
        return float(v)
    except (TypeError, ValueError):
        return v


def results_frame(rows: list[dict]):
    """The rows as a pandas DataFrame (pandas must be installed)."""
    import pandas as pd

    return pd.DataFrame(rows)


def plot_sweep(rows: list[dict], spec: SweepSpec, png: Path) -> None:
    """sweep.png: for one varied key, each gauge's maximum depth and arrival time and the wall time
    against the varied value; for more, a table of the members and their headline results."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    keys = spec.varied_keys()
    depth_cols = [c for c in (rows[0] if rows else {}) if c.endswith("_depth_max_m")]
    if len(keys) == 1:
        key = keys[0]
        labels = [str(r.get(key)) for r in rows]
        x = np.arange(len(rows))
        numeric = all(isinstance(r.get(key), (int, float)) for r in rows)
        xs = np.array([r[key] for r in rows], float) if numeric else x
        fig, axes = plt.subplots(1, 3, figsize=(15, 4.2))
        for c in depth_cols:
            g = c[: -len("_depth_max_m")]
            axes[0].plot(xs, [_f(r.get(c)) for r in rows], "o-", label=g)
            axes[1].plot(xs, [_f(r.get(f"{g}_arrival_s")) for r in rows], "o-", label=g)
        axes[2].bar(xs if numeric else x, [_f(r.get("wall_time_s")) for r in rows],
                    width=(np.ptp(xs) / max(len(xs), 1) * 0.5 if numeric and np.ptp(xs) > 0 else 0.6),
                    color=["tab:green" if r.get("status") == "completed" else "tab:red" for r in rows])
        for ax, title in zip(axes, ("maximum depth [m]", "arrival time [s]", "wall time [s] (red: not completed)")):
            ax.set_title(title)
            ax.set_xlabel(key)
            if not numeric:
                ax.set_xticks(x, labels, rotation=20, fontsize=8)
            if depth_cols and ax is not axes[2]:
                ax.legend(fontsize=8)
    else:
        cols = ["member", *keys, "status", "wall_time_s", *depth_cols[:4]]
        fig, ax = plt.subplots(figsize=(min(2.2 * len(cols), 20), 0.4 * len(rows) + 1.2))
        ax.axis("off")
        cells = [[_fmt(r.get(c)) for c in cols] for r in rows]
        table = ax.table(cellText=cells, colLabels=cols, loc="center")
        table.auto_set_font_size(False)
        table.set_fontsize(8)
    fig.suptitle(f"sweep of {Path(spec.case).name}: {len(rows)} member(s)")
    fig.tight_layout()
    buf = io.BytesIO()
    fig.savefig(buf, format="png", dpi=100)
    plt.close(fig)
    atomic_write_bytes(png, buf.getvalue())


def _f(v: Any) -> float:
    try:
        return float(v)
    except (TypeError, ValueError):
        return math.nan


def _fmt(v: Any) -> str:
    return f"{v:.4g}" if isinstance(v, float) else str(v)
