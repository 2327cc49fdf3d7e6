"""``floodsph validate``: run the validation problems, score them, write the report folder."""

from __future__ import annotations

import argparse
import sys
import traceback
from pathlib import Path

from floodsph.argtypes import (
    existing_folder,
    output_file,
    output_folder,
    positive_float,
    positive_int,
)
from floodsph.validation.problems import N_STATIONS, PROBLEMS, Problem

DEFAULT_OUT = Path("runs") / "validation"


def ensemble_size(text: str) -> int:
    """``--ensemble N``: an integer N ≥ 2 (argparse type)."""
    n = positive_int(text)
    if n < 2:
        raise argparse.ArgumentTypeError(f"{text!r}: an ensemble needs N >= 2 members")
    return n
EXIT_OK = 0
EXIT_FAILED = 1  #: a judged metric failed (or a run is missing)
EXIT_BAD_INPUT = 2  #: unknown problem name, or a case failed validation
EXIT_UNSTABLE = 3  #: a run went unstable (it is still scored from the frames it wrote)


def _run_problem(problem: Problem, run_dir: Path, dx, overrides, progress: bool, log) -> tuple[str, str]:
    """Run the problem's case into ``run_dir``; returns (status, message)."""
    from floodsph.config.errors import CaseConfigError
    from floodsph.runner import run_case
    from floodsph.simulation import SimulationUnstable

    members = problem.members or (None,)
    status, messages = "ok", []
    for member, member_dir in zip(members, problem.run_dirs(run_dir)):
        extra = list(member.overrides) if member is not None else []
        label = f"{member.name}: " if member is not None else ""
        if member is not None:
            log(f"validate: {problem.name}: member {member.name} → {member_dir}")
        try:
            run_case(problem.case, out=member_dir, dx=dx, progress=progress,
                     overrides=list(problem.overrides) + extra + list(overrides), log=log)
        except SimulationUnstable as exc:
            status = "unstable" if status == "ok" else status
            messages.append(f"{label}{exc}")
        except CaseConfigError as exc:
            return "error", f"{label}invalid case: {exc}"
    return status, "; ".join(messages)


def score_problem(problem: Problem, run_dir: Path, n: int = N_STATIONS, status: str = "ok",
                  message: str = ""):
    """Score an existing run folder for ``problem`` (nothing is run); returns a
    :class:`floodsph.validation.results.ProblemResult`."""
    from floodsph.config.errors import CaseConfigError
    from floodsph.validation.results import ProblemResult
    from floodsph.validation.runs import RunConfigMissing, read_config, run_cost

    run_dir = Path(run_dir)
    res = ProblemResult(name=problem.name, title=problem.title, status=status, message=message,
                        run_dir=str(run_dir), tolerance=problem.tolerance)
    if problem.skip_reason:
        res.status, res.message = "skipped", problem.skip_reason
        return res
    if status == "error":
        return res
    dirs = problem.run_dirs(run_dir)
    absent = [d for d in dirs if not (d / "frames").is_dir()]
    if len(absent) == len(dirs):
        res.status, res.message = "missing", f"no run folder with frames at {', '.join(str(d) for d in dirs)}"
        return res
    if absent:
        res.notes.append(f"warning: {len(absent)} of {len(dirs)} member runs are missing: "
                         f"{', '.join(d.name for d in absent)}")
    present = [d for d in dirs if d not in absent]
    try:
        cfg = read_config(present[0])
    except (RunConfigMissing, CaseConfigError) as exc:
        res.status, res.message = "error", f"cannot score the run folder: {exc}"
        return res
    if cfg.case.name != problem.case:
        res.notes.append(f"warning: the run folder holds case {cfg.case.name!r}, not {problem.case!r}")
    res.cost = run_cost(present[0]) if not problem.members else member_cost([run_cost(d) for d in present])
    res.dx = res.cost.get("dx_m") or cfg.particles.dx
    res.wall_time_s = res.cost.get("wall_time_s")
    if res.cost.get("status") not in (None, "completed") and res.status == "ok":
        res.notes.append(f"run status: {res.cost.get('status')} {res.cost.get('message') or ''}".strip())
    res.notes.extend(problem.notes)
    try:
        metrics, panels, notes = problem.score(run_dir, problem, n)
    except Exception as exc:  # one broken problem must not lose the others' report
        traceback.print_exc(file=sys.stderr)
        res.status, res.message = "error", f"scoring failed: {exc!r}"
        return res
    res.metrics, res.panels = metrics, panels
    res.notes.extend(notes)
    return res


def member_cost(costs: list[dict]) -> dict:
    """The cost of a problem's member runs together: steps and wall time summed, particles the largest,
    the rest from the first; ``members`` their number."""
    out = dict(costs[0]) if costs else {}
    for key in ("steps", "wall_time_s"):
        vals = [c.get(key) for c in costs]
        out[key] = sum(vals) if vals and all(v is not None for v in vals) else None
    for key in ("particles", "particles_fluid", "particles_wall"):
        vals = [c.get(key) for c in costs if c.get(key) is not None]
        out[key] = max(vals) if vals else None
    statuses = {c.get("status") for c in costs}
    out["status"] = "completed" if statuses == {"completed"} else ", ".join(sorted(str(x) for x in statuses))
    out["members"] = len(costs)
    return out


def _problems_and_folder(names, out, score_only) -> tuple[list[str], Path]:
    """The problems to run (all by default; an unknown name is a KeyError naming the known ones) and the
    report's folder: ``out``, else ``score_only``, else DEFAULT_OUT."""
    names = list(names) if names else list(PROBLEMS)
    unknown = [nm for nm in names if nm not in PROBLEMS]
    if unknown:
        raise KeyError(f"unknown validation problem(s): {', '.join(unknown)}; known: {', '.join(PROBLEMS)}")
    if out is None:
        out = Path(score_only) if score_only is not None else DEFAULT_OUT
    return names, Path(out)


def _skipped(name: str, log):
    """The "skipped" result of problem ``name`` if it cannot run here (logged), else None."""
    from floodsph.validation.results import ProblemResult

    problem = PROBLEMS[name]
    if not problem.skip_reason:
        return None
    log(f"validate: {name}: skipped ({problem.skip_reason})")
    return ProblemResult(name=name, title=problem.title, status="skipped", message=problem.skip_reason)


def validate(names=None, out: Path | None = None, dx: float | None = None, json_path: Path | None = None,
             score_only: Path | None = None, overrides=(), progress: bool = True, n: int = N_STATIONS,
             figures: bool = True, log=print, ensemble: int | None = None, perturb=(), workers: int | None = None,
             threads_per_run: int = 1, scheduler: str | None = None) -> tuple[list, Path, int]:
    """Run (unless ``score_only``) and score the named problems (all by default), write the report.

    Runs go to ``out/<name>`` (``out`` default ``runs/validation``); with ``score_only`` the run
    folders ``score_only/<name>`` are scored as they are and the report goes to ``out`` (default
    ``score_only``). Returns (results, report path, exit code: 0 all judged metrics pass, 1 one
    failed or a run is missing, 2 bad input, 3 a run went unstable).

    ``ensemble`` N (or ``perturb``, ``--perturb KEY=V1,...`` texts, N values each): every problem runs
    as N members into ``out/<name>/member-<i>/`` on the sweep machinery (``workers``,
    ``threads_per_run``, ``scheduler``), members finished before are read, and each problem is judged
    on the members' median (:mod:`floodsph.validation.ensemble`). Raises EnsembleError for bad
    ensemble flags or folders, before anything runs."""

    if ensemble is not None or perturb:
        return _validate_ensemble(names, out, dx, json_path, score_only, overrides, progress, n, figures, log,
                                  ensemble, perturb, workers, threads_per_run, scheduler)
    if workers is not None or scheduler is not None or threads_per_run != 1:
        from floodsph.validation.ensemble import EnsembleError

        raise EnsembleError("--workers, --threads-per-run and --scheduler run the members of an ensemble: "
                            "give --ensemble N")

    names, out = _problems_and_folder(names, out, score_only)
    results: list = []
    for name in names:
        problem = PROBLEMS[name]
        if (skipped := _skipped(name, log)) is not None:
            results.append(skipped)
            continue
        if score_only is not None:
            run_dir, status, message = Path(score_only) / name, "ok", ""
        else:
            run_dir = out / name
            log(f"validate: running {name} (case {problem.case}, Δl = {f'{dx:g} m' if dx is not None else 'case default'}) → {run_dir}")
            status, message = _run_problem(problem, run_dir, dx, overrides, progress, log)
        log(f"validate: scoring {name} from {run_dir}")
        res = score_problem(problem, run_dir, n=n, status=status, message=message)
        results.append(res)
        verdict = {True: "pass", False: "FAIL", None: "report only"}[res.passed]
        log(f"validate: {name}: {verdict}" + (f" ({res.status}: {res.message})" if res.status != "ok" else ""))
    return _finish(results, out, dx, json_path, score_only, overrides, figures)


def _finish(results: list, out: Path, dx, json_path, score_only, overrides, figures: bool,
            extra_header: dict | None = None) -> tuple[list, Path, int]:
    """Write the report (and JSON) of ``results``; returns (results, report path, exit code)."""
    from floodsph.validation.report import write_report

    header = {"mode": f"score-only from {score_only}" if score_only is not None else f"runs in {out}",
              "Δl": f"{dx:g} m for every problem" if dx is not None else "each case file's"}
    try:
        from importlib.metadata import version

        header["floodsph"] = version("floodsph")
    except Exception:  # pragma: no cover - not installed
        pass
    if overrides:
        header["overrides"] = ", ".join(f"`{o}`" for o in overrides)
    header.update(extra_header or {})
    report = write_report(results, out, json_path=json_path, figures=figures, header=header,
                          target_dx={nm: p.target_dx for nm, p in PROBLEMS.items() if p.target_dx})
    code = EXIT_OK
    if any(r.status == "error" for r in results):
        code = EXIT_BAD_INPUT
    elif any(r.status == "unstable" for r in results):
        code = EXIT_UNSTABLE
    elif any(r.passed is False for r in results):
        code = EXIT_FAILED
    return results, report, code


def _validate_ensemble(names, out, dx, json_path, score_only, overrides, progress, n, figures, log, ensemble,
                       perturb, workers, threads_per_run, scheduler) -> tuple[list, Path, int]:
    """:func:`validate` with ``ensemble`` / ``perturb``: every problem as an ensemble (its docstring)."""
    from floodsph.validation.ensemble import (
        describe_perturbation,
        ensemble_spec,
        member_values,
        merged_spec,
        parse_perturb,
        recorded_values,
        run_ensemble,
        score_ensemble,
    )

    n_members, perturb_values = parse_perturb(list(perturb), ensemble)
    names, out = _problems_and_folder(names, out, score_only)
    plans = {}
    for name in names:  # every problem's members and folder checked before anything runs
        problem = PROBLEMS[name]
        if problem.skip_reason:
            continue
        values = member_values(problem, n_members, perturb_values, dx, overrides)
        if score_only is None:
            merged_spec(out / name, ensemble_spec(problem, values, dx, overrides, threads_per_run))
        plans[name] = values
    results: list = []
    for name in names:
        problem = PROBLEMS[name]
        if (skipped := _skipped(name, log)) is not None:
            results.append(skipped)
            continue
        values = plans[name]
        folder, statuses = (Path(score_only) if score_only is not None else out) / name, {}
        if score_only is None:
            statuses = run_ensemble(problem, folder, values, dx, overrides, threads_per_run, workers, scheduler,
                                    progress, log)
        log(f"validate: scoring the {n_members} members of {name} in {folder}")
        recorded = recorded_values(folder, n_members) if score_only is not None else None
        res = score_ensemble(problem, folder, n_members, n, statuses, describe_perturbation(recorded or values))
        results.append(res)
        verdict = {True: "pass", False: "FAIL", None: "report only"}[res.passed]
        log(f"validate: {name}: {verdict} (median of {n_members})"
            + (f" ({res.status}: {res.message})" if res.status != "ok" else ""))
    extra = {"ensemble": f"{n_members} members per problem (each problem's notes name the perturbation); judged "
                         "on the members' median"}
    return _finish(results, out, dx, json_path, score_only, overrides, figures, extra)


def cmd_validate(args) -> int:
    """The ``validate`` subcommand (argparse ``func``)."""
    from floodsph.validation.ensemble import EnsembleError

    if args.convergence:
        return _cmd_convergence(args)
    try:
        results, report, code = validate(
            args.names, out=args.out, dx=args.dx, json_path=args.json, score_only=args.score_only,
            overrides=args.set or (), progress=not args.no_progress, n=args.n, figures=not args.no_figures,
            ensemble=args.ensemble, perturb=args.perturb or (), workers=args.workers,
            threads_per_run=args.threads_per_run, scheduler=args.scheduler)
    except KeyError as exc:
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except EnsembleError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    for r in results:
        if r.status == "skipped":
            print(f"{r.name:<16} skipped  {r.message}")
            continue
        verdict = {True: "pass", False: "FAIL", None: "report"}[r.passed]
        judged = r.judged
        print(f"{r.name:<16} {verdict:<8} {sum(bool(m.passed) for m in judged)}/{len(judged)} judged metrics passed"
              + (f" (on the median of {r.ensemble['members']} members)" if r.ensemble else "")
              + (f"  [{r.status}: {r.message}]" if r.status != "ok" else ""))
    print(f"report: {report}" + (f"; JSON: {args.json}" if args.json else ""))
    return code


def _cmd_convergence(args) -> int:
    """``--convergence JSON ...``: tables of the same metrics at several Δl (nothing is run)."""
    from floodsph.validation.convergence import write_convergence

    missing = [str(p) for p in args.convergence if not Path(p).is_file()]
    if missing:
        print(f"error: --convergence: no such JSON summary: {', '.join(missing)}", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        path = write_convergence(args.convergence, args.out if args.out is not None else DEFAULT_OUT)
    except (ValueError, KeyError) as exc:
        print(f"error: --convergence: not a floodsph validate JSON summary ({exc})", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(path.read_text(encoding="utf-8"))
    print(f"convergence report: {path}")
    return EXIT_OK


def add_validate_parser(subparsers, parents=()) -> argparse.ArgumentParser:
    """Register ``validate`` on an argparse subparsers object (``floodsph.cli.build_parser``), with the
    options of the ``parents`` parsers."""
    v = subparsers.add_parser(
        "validate", parents=list(parents), help="run and score the validation problems, write a report",
        description="Run the named validation problems (all by default), score them against their "
                    "references and write report.md, PNG figures and (--json) a JSON summary. "
                    f"Problems: {', '.join(PROBLEMS)}. Exit code 0 if every judged metric passes, 1 if "
                    "one fails, 2 for bad input, 3 if a run went unstable.")
    v.add_argument("names", nargs="*", metavar="NAME", help="problems to run (default: all)")
    v.add_argument("--dx", type=positive_float, help="particle spacing for every problem [m] (default: each case file's)")
    v.add_argument("--out", type=output_folder,
                   help=f"report folder; runs go to OUT/<name> (default {DEFAULT_OUT}, or RUN_ROOT with --score-only)")
    v.add_argument("--json", type=output_file, metavar="FILE", help="also write the scores as JSON")
    v.add_argument("--score-only", type=existing_folder, metavar="RUN_ROOT",
                   help="score the existing run folders RUN_ROOT/<name> without running")
    v.add_argument("--set", action="append", metavar="KEY=VALUE", help="override a field in every problem's case")
    v.add_argument("--n", type=positive_int, default=N_STATIONS, help=f"profile stations (default {N_STATIONS})")
    v.add_argument("--no-figures", action="store_true", help="no PNG figures")
    v.add_argument("--no-progress", action="store_true", help="no progress bars")
    v.add_argument("--ensemble", type=ensemble_size, metavar="N",
                   help="run every problem as N ≥ 2 members differing only by a perturbation (default: the Courant "
                        "number time.cfl in its fourth significant digit, member 0 unperturbed) into "
                        "OUT/<name>/member-<i>/, judge the members' median and report their band; members finished "
                        "before are reused")
    v.add_argument("--perturb", action="append", metavar="KEY=V1,V2,...",
                   help="with --ensemble: the field the members differ by, member i getting the i-th of N values "
                        "(TOML values as for 'sweep --vary'; implies --ensemble N; repeatable, each with N values)")
    v.add_argument("--workers", type=positive_int, help="with --ensemble: worker processes running the members "
                   "(default: cores // --threads-per-run)")
    v.add_argument("--threads-per-run", type=positive_int, default=1,
                   help="with --ensemble: Numba threads per member (default 1)")
    v.add_argument("--scheduler", metavar="ADDRESS", help="with --ensemble: a running Dask scheduler (tcp://host:port) "
                   "instead of a local cluster; its workers must see OUT at the same path")
    v.add_argument("--convergence", nargs="+", type=Path, metavar="JSON",
                   help="instead of running: write OUT/convergence.md comparing the --json summaries of "
                        "runs at different Δl")
    v.set_defaults(func=cmd_validate)
    return v
