"""Command line: floodsph run | resume | cases | profile | maps | bench | sweep | validate, and floodsph --version."""

from __future__ import annotations

import argparse
import os
import sys
import traceback
from pathlib import Path

from .argtypes import finite_float, output_file, positive_float, positive_int, thread_count
from .config.errors import BudgetExceeded, CaseConfigError
from .validation.cli import add_validate_parser

EXIT_OK = 0
EXIT_INTERNAL_ERROR = 1  #: an unexpected error inside floodsph (a bug: --debug shows the traceback)
EXIT_BAD_INPUT = 2  #: bad input, a path that cannot be written, or a refused budget
EXIT_UNSTABLE = 3  #: the run went unstable (frames, summary and a diagnostic frame are kept)
EXIT_INTERRUPTED = 130  #: stopped by Ctrl-C / SIGTERM (128 + SIGINT); the run folder can be resumed

#: the smallest and largest particle counts `floodsph bench` accepts
BENCH_PARTICLES = (100, 10_000_000)


def _silence_stdout() -> None:
    """Send further standard output to the null device (the reader of a pipe went away)."""
    try:
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
    except (OSError, ValueError, AttributeError):
        pass
    sys.stdout = open(os.devnull, "w", encoding="utf-8")


def log_line(message: str) -> None:
    """Print one log line; if standard output is a pipe whose reader has gone (``| head``), keep
    running silently instead of failing."""
    try:
        print(message, flush=True)
    except BrokenPipeError:
        _silence_stdout()


def _run_reporting(start, bad_input: tuple[type[Exception], ...] = ()) -> int:
    """Run ``start()`` (returns (summary, run_dir)); print the run folder, or the diagnosis of an
    unstable run (exit 3), of an interrupted one (exit 130, with the resume command), of an output
    that could not be written or of a ``bad_input`` error (exit 2; a bad case file is reported by main)."""
    from .runner import OutputWriteError, RunInterrupted
    from .simulation import SimulationUnstable

    try:
        _, run_dir = start()
    except SimulationUnstable as exc:
        print(f"error: {exc}", file=sys.stderr)
        print("every frame written before the failure is kept; summary.json records the diagnosis",
              file=sys.stderr)
        return EXIT_UNSTABLE
    except RunInterrupted as exc:
        print(f"floodsph: {exc}", file=sys.stderr)
        return EXIT_INTERRUPTED
    except OutputWriteError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CaseConfigError:
        raise
    except bad_input as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    log_line(f"run folder: {run_dir}")
    return EXIT_OK


def _cmd_run(args) -> int:
    from .coupling.swmm import SewerNetworkError
    from .output.run_folder import RunFolderError
    from .runner import run_case

    overrides = list(args.set or ()) + ([f'physics.backend="{args.backend}"'] if args.backend else [])
    return _run_reporting(lambda: run_case(args.case, out=args.out, dx=args.dx, t_end=args.t_end,
                                           overrides=overrides, progress=not args.no_progress,
                                           overwrite=args.overwrite, limits=_limits(args), log=log_line,
                                           profile=args.profile, threads=args.threads),
                          bad_input=(RunFolderError, SewerNetworkError))


def _cmd_resume(args) -> int:
    from .coupling.swmm import SewerNetworkError
    from .runner import resume_run

    return _run_reporting(lambda: resume_run(args.run_dir, t_end=args.t_end, progress=not args.no_progress,
                                             limits=_limits(args), log=log_line, profile=args.profile,
                                             backend=args.backend, threads=args.threads),
                          bad_input=(ValueError, SewerNetworkError))


def _cmd_sweep(args) -> int:
    from .sweep import SweepError, run_sweep

    if (args.case is None) == (args.resume is None):
        print("error: give a CASE, or --resume DIR (not both)", file=sys.stderr)
        return EXIT_BAD_INPUT
    if args.resume is not None and (args.vary or args.grid or args.set or args.dx or args.t_end or args.gauge_interval):
        print("error: --resume DIR reruns the sweep as DIR/sweep.toml defines it: no --vary, --grid, --set, --dx, "
              "--t-end or --gauge-interval", file=sys.stderr)
        return EXIT_BAD_INPUT
    try:
        rows = run_sweep(args.case, vary=args.vary or (), grid=args.grid, dx=args.dx, t_end=args.t_end,
                         sets=args.set or (), out=args.out, workers=args.workers,
                         threads_per_run=args.threads_per_run, scheduler=args.scheduler, resume=args.resume,
                         arrival_depth_m=args.arrival_depth, gauge_interval=args.gauge_interval,
                         progress=not args.no_progress, log=log_line)
    except SweepError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    return EXIT_OK if all(r.get("status") == "completed" for r in rows) else EXIT_UNSTABLE


def _add_budget_flags(parser: argparse.ArgumentParser) -> None:
    """--max-memory-gib, --max-output-gib, --max-frames, --max-steps: the run's budget limits."""
    from .budget import BudgetLimits

    d = BudgetLimits()
    parser.add_argument("--max-memory-gib", type=positive_float, default=d.memory_gib,
                        help=f"refuse a run estimated to need more memory [GiB] (default {d.memory_gib:g})")
    parser.add_argument("--max-output-gib", type=positive_float, default=d.output_gib,
                        help=f"refuse a run estimated to write more output [GiB] (default {d.output_gib:g})")
    parser.add_argument("--max-frames", type=positive_int, default=d.frames,
                        help=f"refuse a run writing more frames (default {d.frames})")
    parser.add_argument("--max-steps", type=positive_float, default=d.steps,
                        help=f"refuse a run estimated to take more time steps (default {d.steps:g})")


def _limits(args):
    from .budget import BudgetLimits

    return BudgetLimits(args.max_memory_gib, args.max_output_gib, args.max_frames, args.max_steps)


def _cmd_cases(args) -> int:
    from .config.dump import CaseDumpRefused, builtin_case_text, dump_builtin_case
    from .config.load import builtin_cases

    if args.dump is None:
        if args.file is not None:
            print(f"error: {args.file!r}: a FILE is only written with --dump NAME "
                  f"(floodsph cases --dump NAME FILE)", file=sys.stderr)
            return EXIT_BAD_INPUT
        cases = builtin_cases()
        width = max(len(n) for n in cases)
        for name, (_, description) in cases.items():
            print(f"{name:<{width}}  {description}")
        return 0
    try:
        if args.file is None:
            sys.stdout.write(builtin_case_text(args.dump))
            sys.stdout.flush()
            return 0
        path = dump_builtin_case(args.dump, args.file)
    except CaseDumpRefused as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    log_line(f"built-in case {args.dump} written to {path}; edit it, then 'floodsph run {path}'")
    return 0


def _cmd_profile(args) -> int:
    from .analysis.profile import profile_run

    try:
        if args.grid is not None:
            from .analysis.profile import surface_grid

            surface_grid(Path(args.run_dir), args.time, args.grid[0], args.grid[1], args.csv, args.png,
                         method=args.method)
        else:
            profile_run(Path(args.run_dir), args.time, n=args.n, csv_path=args.csv,
                        png_path=args.png, color_by=args.color_by,
                        method=args.method, y=args.y)
    except (FileNotFoundError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    what = "free-surface grid" if args.grid is not None else "profile"
    print(f"{what} at t = {args.time:g} s written to {args.csv}" + (f" and {args.png}" if args.png else ""))
    return 0


def _cmd_maps(args) -> int:
    from .analysis.maps import rebuild_maps
    from .config.errors import RunConfigMissing

    try:
        m = rebuild_maps(Path(args.run_dir), png=args.png, out_dir=args.out, log=log_line)
    except (RunConfigMissing, ValueError) as exc:  # RunFolderError is a ValueError
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    area = (f"{m['wetted_area_m2']:.4g} m² wetted" if "wetted_area_m2" in m else f"{m['wetted_length_m']:.4g} m wetted")
    log_line(f"maps of {m['frames']} frames: {area}, depth up to {m['depth_max_m']:.3g} m, worst hazard "
             f"{m['hazard_class_max']}; written: {', '.join(m['files'])}")
    return EXIT_OK


def _cmd_bench(args) -> int:
    from .bench import run_bench
    from .output.summary import write_summary

    overrides = [f"physics.density_diffusion=\"{args.density_diffusion}\""] if args.density_diffusion else []
    overrides += args.set or []
    if args.scaling:
        from .bench import run_scaling, scaling_spread, write_scaling

        rows = run_scaling(overrides=overrides, pair_loop=args.pair_loop, dim=args.dim, backend=args.backend,
                           precision=args.precision, reuse_neighbours=not args.walk_neighbours,
                           repeats=args.scaling_repeats)
        for r in rows:
            rounds = "" if len(r["rounds_particle_steps_per_s"]) == 1 else (
                "  rounds " + " ".join(f"{x / 1e6:.3f}" for x in r["rounds_particle_steps_per_s"]))
            print(f"{r['particles']:>9d} particles  {r['steps']:>4d} steps  {r['wall_per_step_s'] * 1e3:9.2f} ms/step  "
                  f"{r['particle_steps_per_s'] / 1e6:6.3f} M particle-steps/s  {r['memory_per_particle_bytes']:.0f} B/particle"
                  + rounds)
        print(f"highest over lowest rate: {1.0 + scaling_spread(rows):.3f}")
        write_scaling(rows, args.scaling_csv, args.scaling_png)
        print(f"scaling written to {args.scaling_csv} and {args.scaling_png}")
        if args.json:
            write_summary(args.json, {"scaling": rows})
        return 0
    lo, hi = BENCH_PARTICLES
    if not lo <= args.particles <= hi:
        print(f"error: --particles {args.particles}: the bench takes {lo} to {hi:,} particles", file=sys.stderr)
        return EXIT_BAD_INPUT
    result = run_bench(args.particles, args.steps, overrides=overrides, pair_loop=args.pair_loop, dim=args.dim,
                       backend=args.backend, precision=args.precision, reuse_neighbours=not args.walk_neighbours,
                       threads=args.threads)
    print(f"case                   {result['case']}")
    print(f"particles              {result['particles']}")
    print(f"steps                  {result['steps']}")
    print(f"wall time              {result['wall_time_s']:.3f} s  (JIT warm-up {result['warmup_s']:.1f} s)")
    print(f"particle-steps/s       {result['particle_steps_per_s'] / 1e6:.3f} M")
    print(f"force evaluations/s    {result['force_evaluations_per_s'] / 1e6:.3f} M")
    print(f"fluid particle-steps/s {result['fluid_particle_steps_per_s'] / 1e6:.3f} M  "
          f"(fluid {100 * result['fluid_fraction']:.0f} % of the particles)")
    print(f"backend                {result['backend']}" + (f" ({result['device']})" if result["device"] else ""))
    if result.get("backend_note"):
        print(f"note                   {result['backend_note']}")
    if result["backend"] == "cuda":
        print(f"precision              {result['precision']}")
    print(f"threads                {result['threads']}")
    if "threads_tuning" in result:
        at = result["threads_tuning"]["steps_at"]
        print("threads tuned          steps on " + ", ".join(f"{k}: {v}" for k, v in at.items()))
    print(f"density diffusion      {result['density_diffusion']}")
    reuse = (f" (second evaluation from the first's neighbours in {100 * result['neighbour_reuse']:.0f} % of the steps)"
             if result["backend"] == "cpu" and result["pair_loop"] == "symmetric" else "")
    print(f"pair loop              {result['pair_loop']}{reuse}")
    print(f"memory per particle    {result['memory_per_particle_bytes']:.0f} B")
    if args.json:
        write_summary(args.json, result)
    return 0


def installed_version() -> str:
    """floodsph's version: the installed distribution's, else the package's ``__version__``."""
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("floodsph")
    except PackageNotFoundError:
        from . import __version__

        return __version__


#: the help of the --threads of 'run' and 'resume'
THREADS_HELP = ("CPU threads: auto (default) times the steps on every thread and on fewer from time to time and runs "
                "on the fastest (fewer win beside another busy program; the results are the same), or a fixed count "
                "up to NUMBA_NUM_THREADS")


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="floodsph", description="Weakly compressible SPH for urban flooding.")
    p.add_argument("--version", action="version", version=f"floodsph {installed_version()}")
    p.add_argument("--debug", action="store_true", help="show the full traceback of an unexpected error")
    common = argparse.ArgumentParser(add_help=False)  # --debug is accepted after the subcommand too
    common.add_argument("--debug", action="store_true", default=argparse.SUPPRESS, help=argparse.SUPPRESS)
    sub = p.add_subparsers(dest="command", required=True)

    r = sub.add_parser("run", parents=[common], help="run a case file or a built-in case")
    r.add_argument("case", help="path of a TOML case file, or a built-in case name (see 'floodsph cases')")
    r.add_argument("--out", type=Path, help="run folder (default runs/<case name>)")
    r.add_argument("--dx", type=positive_float, help="override particles.dx, the particle spacing [m]")
    r.add_argument("--t-end", type=positive_float, help="override time.t_end [s]")
    r.add_argument("--set", action="append", metavar="KEY=VALUE", help="override any field, e.g. physics.alpha=0.05")
    r.add_argument("--no-progress", action="store_true", help="no progress bar")
    r.add_argument("--backend", choices=("cpu", "cuda"),
                   help="override physics.backend: cpu (Numba threads) or cuda (an NVIDIA GPU, docs/gpu.md)")
    r.add_argument("--overwrite", action="store_true",
                   help="write into a non-empty folder floodsph did not write (its files are kept; "
                        "refused if one is where a product goes)")
    r.add_argument("--profile", action="store_true",
                   help="time every phase of the step and print the table at the end (also in summary.json)")
    r.add_argument("--threads", type=thread_count, default="auto", metavar="auto|N",
                   help=THREADS_HELP)
    _add_budget_flags(r)
    r.set_defaults(func=_cmd_run)

    rs = sub.add_parser("resume", parents=[common], help="continue a stopped or crashed run from its last frame")
    rs.add_argument("run_dir", type=Path, help="run folder written by 'floodsph run'")
    rs.add_argument("--t-end", type=positive_float, help="run on to this time [s] instead of the run's own t_end")
    rs.add_argument("--no-progress", action="store_true", help="no progress bar")
    rs.add_argument("--backend", choices=("cpu", "cuda"), help="run the rest on this backend instead of the run's own")
    rs.add_argument("--profile", action="store_true",
                    help="time every phase of the step and print the table at the end (also in summary.json)")
    rs.add_argument("--threads", type=thread_count, default="auto", metavar="auto|N",
                    help=THREADS_HELP)
    _add_budget_flags(rs)
    rs.set_defaults(func=_cmd_resume)

    c = sub.add_parser("cases", parents=[common], help="list the built-in cases, or write one out to edit")
    c.add_argument("--dump", metavar="NAME",
                   help="write the built-in case NAME as a TOML file, comments included, with the data files "
                        "it names beside it, to FILE or into a folder as NAME.toml (never overwritten), or the "
                        "case alone to standard output")
    c.add_argument("file", nargs="?", metavar="FILE", help="new file, or a folder, for --dump (default: standard "
                   "output)")
    c.set_defaults(func=_cmd_cases)

    pr = sub.add_parser("profile", parents=[common], help="free-surface profile η(x) of a run at a time")
    pr.add_argument("run_dir", help="run folder written by 'floodsph run'")
    pr.add_argument("--time", type=finite_float, required=True, help="output time [s]")
    pr.add_argument("--n", type=positive_int, default=1000, help="number of stations (default 1000)")
    pr.add_argument("--csv", type=output_file, required=True, help="CSV file to write (x_m, eta_m)")
    pr.add_argument("--png", type=output_file, help="also draw the particles with the profile over them")
    pr.add_argument("--y", type=finite_float, help="3D: the profile along x at this y [m] (default: the tank's middle)")
    pr.add_argument("--grid", type=positive_int, nargs=2, metavar=("NX", "NY"),
                    help="3D: η(x, y) on NX × NY stations over the tank instead (CSV x_m,y_m,eta_m; --png: a map)")
    pr.add_argument("--color-by", choices=("pressure", "speed"), default="pressure",
                    help="particle colouring of the picture (default pressure)")
    pr.add_argument("--method", choices=("threshold", "integral"), default="threshold",
                    help="free-surface definition: fluid-fraction threshold crossing, or integrated depth "
                         "(default threshold)")
    pr.set_defaults(func=_cmd_profile)

    mp = sub.add_parser("maps", parents=[common], help="rebuild the flood maps of a run from its frames",
                        description="Rebuild the flood maps of a finished run (maximum depth, speed, depth x speed, "
                        "hazard rating and class, arrival time) from its frames, with the run's [maps] settings (or "
                        "their defaults): GeoTIFFs in 3D, maxima.csv in 2D. Every frame is one sample, so the maps "
                        "are coarser in time than those a run with [maps] samples itself (docs/run-folder.md).")
    mp.add_argument("run_dir", help="run folder written by 'floodsph run'")
    mp.add_argument("--png", action="store_true", help="also draw each map as a PNG")
    mp.add_argument("--out", type=Path, help="folder for the maps (default RUN_DIR/maps; required when the run "
                    "sampled its own maps there)")
    mp.set_defaults(func=_cmd_maps)

    b = sub.add_parser("bench", parents=[common], help="time the dry dam break at about N particles")
    b.add_argument("--particles", type=positive_int, default=20000, help="approximate particle count (default 20000)")
    b.add_argument("--steps", type=positive_int, default=200, help="timed steps after one warm-up step (default 200)")
    b.add_argument("--density-diffusion", choices=("none", "molteni", "fourtakas"),
                   help="density-diffusion variant (default: the case file's, fourtakas)")
    b.add_argument("--set", action="append", metavar="KEY=VALUE",
                   help="override a field of the bench case, e.g. physics.wall_viscosity=1 (as for 'run')")
    b.add_argument("--dim", type=int, choices=(2, 3), default=2,
                   help="2 (default) or 3: the dam break extruded 0.146 m along y, DBC walls")
    b.add_argument("--pair-loop", choices=("symmetric", "gather"), default="symmetric",
                   help="pair loop to time: each pair once (default) or the gather reference path")
    b.add_argument("--walk-neighbours", action="store_true",
                   help="the symmetric loop walks the cells in both evaluations of a step instead of reusing "
                   "the candidates the first recorded (the same rates; to time the difference)")
    b.add_argument("--backend", choices=("cpu", "cuda"), default="cpu",
                   help="cpu (default) or cuda: the whole step on an NVIDIA GPU (the device is named in the output)")
    b.add_argument("--precision", choices=("float64", "float32"), default="float64",
                   help="the CUDA backend's particle arrays (default float64)")
    b.add_argument("--threads", type=thread_count, default=None, metavar="auto|N",
                   help="CPU threads of the timed steps: a fixed count up to NUMBA_NUM_THREADS (default: all), or "
                   "auto, tuned as in 'floodsph run' (the bench of --scaling always uses all)")
    b.add_argument("--json", type=output_file, help="also write the results to this JSON file")
    b.add_argument("--scaling", action="store_true",
                   help="run 1e4, 3e4, 1e5, 3e5 and 1e6 particles and write a CSV and a log-log PNG")
    b.add_argument("--scaling-repeats", type=positive_int, default=3, metavar="R",
                   help="rounds of --scaling, the sizes one after the other in each; each size's median round "
                   "is reported (default 3)")
    b.add_argument("--scaling-csv", type=output_file, default="bench_scaling.csv",
                   help="CSV of --scaling (default bench_scaling.csv)")
    b.add_argument("--scaling-png", type=output_file, default="bench_scaling.png",
                   help="plot of --scaling (default bench_scaling.png)")
    b.set_defaults(func=_cmd_bench)

    sw = sub.add_parser("sweep", parents=[common], help="run many variants of a case in parallel (Dask)",
                        description="Run the members of a scenario ensemble in parallel worker processes "
                        "(dask.distributed: a LocalCluster, or the scheduler at --scheduler) and tabulate "
                        "what each gives: OUT/<member>/ run folders, OUT/sweep.toml, OUT/results.csv, "
                        "OUT/sweep.png (docs/sweeps.md).")
    sw.add_argument("case", nargs="?", help="case file or built-in case name (not with --resume)")
    sw.add_argument("--vary", action="append", metavar="KEY=V1,V2,...",
                    help="a field and its values (TOML values as for --set; KEY=[v1, v2] also works, e.g. "
                         "open_boundary.0.velocity.value=[[0,0.25],[0,0.5]]); several --vary: every combination")
    sw.add_argument("--grid", type=Path, metavar="FILE.toml",
                    help='named scenarios instead of --vary: [[scenario]] name = "..." with a table set = {"KEY" = value}')
    sw.add_argument("--dx", type=positive_float, help="particles.dx of every member [m]")
    sw.add_argument("--t-end", type=positive_float, help="time.t_end of every member [s]")
    sw.add_argument("--set", action="append", metavar="KEY=VALUE", help="an override for every member (as for 'run')")
    sw.add_argument("--out", type=Path, help="sweep folder (default runs/sweep-<case>); a new or empty folder")
    sw.add_argument("--workers", type=positive_int, help="worker processes of the local cluster "
                    "(default: cores // --threads-per-run)")
    sw.add_argument("--threads-per-run", type=positive_int, default=1, help="Numba threads per member (default 1)")
    sw.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (tcp://host:port) instead of a "
                    "local cluster; its workers must see OUT at the same path")
    sw.add_argument("--arrival-depth", type=positive_float, default=0.01,
                    help="depth rise over a gauge's initial depth that counts as arrival [m] (default 0.01)")
    sw.add_argument("--gauge-interval", type=positive_float, metavar="S",
                    help="sample every member's gauges every S seconds, the resolution of the arrival times "
                    "(default: the case's time.gauge_interval, else a tenth of its output interval)")
    sw.add_argument("--resume", type=Path, metavar="DIR", help="run the members of the sweep in DIR that are not completed")
    sw.add_argument("--no-progress", action="store_true", help="no progress bar")
    sw.set_defaults(func=_cmd_sweep)

    add_validate_parser(sub, parents=[common])
    return p


def main(argv=None) -> int:
    """The whole command line; every error ends here as one message and an exit code (0, 1, 2, 3, 130)."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except BudgetExceeded as exc:  # a valid case over its budget: the message names the flag that allows it
        print(f"error: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except CaseConfigError as exc:
        print(f"error: invalid case\n{exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except KeyboardInterrupt as exc:  # a run's own RunInterrupted says where it stopped and how to go on
        print(f"floodsph: {exc}" if str(exc) else "floodsph: interrupted; files written so far are kept (a run "
              "folder with frames continues with 'floodsph resume RUN_DIR')", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:
        _silence_stdout()
        return EXIT_OK
    except OSError as exc:  # a plain OSError names its path; floodsph's own (OutputWriteError) says it all
        where = f"{exc.filename}: " if exc.filename else ""
        print(f"error: {where}{exc.strerror or exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    except Exception as exc:  # the one top-level handler: no traceback unless asked for
        if getattr(args, "debug", False):
            traceback.print_exc()
        else:
            print(f"error: unexpected {type(exc).__name__}: {exc} (run with --debug for the traceback)",
                  file=sys.stderr)
        return EXIT_INTERNAL_ERROR


if __name__ == "__main__":
    sys.exit(main())
