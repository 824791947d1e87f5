"""python -m scenarios: pack the SSP files, run the experiments of 5.6, write results and plots.

Commands
--------
pack  write build/ssp/cooperative.ssp from the built FMUs (make build does it).
demo  run the default experiment (admittance control, F_ref = 0, 10 N pulse: Fig. 5.12),
      write its CSV, plot and 3D animation, and print where they are.
all   run all 14 experiments, write results/<experiment>.csv and .png and
      results/summary.csv.
run   run the named experiments only, and write their figures to
      results/summary_run.csv.
"""

from __future__ import annotations

import argparse
import signal
import sys
import time
import warnings
from pathlib import Path

from orchestrator.cli import (
    add_override_arguments,
    join_negative_numbers,
    show_warning,
    stop_on_signals,
)
from orchestrator.cli import overrides as override_kwargs
from orchestrator.errors import Interrupted, SspError
from robotics.errors import RoboticsError
from scenarios import experiments as ex
from scenarios import sspfiles
from scenarios.plots import plot_run
from scenarios.summary import twins, write_summary


def run_one(ssp: Path, exp: ex.Experiment, out: Path, step_size: float | None = None,
            algorithm: str = "jacobi", overrides: dict | None = None, jobs: int = 1,
            ref_twin=None, stop_time: float | None = None):
    """Run one experiment through the orchestrator; write its CSV and plot. Returns the result.

    ``overrides``: ``parameter_sets`` and ``parameters`` of :func:`orchestrator.run.run`;
    ``jobs``: processes, the components placed by :func:`scenarios.experiments.placement`;
    ``ref_twin``: the result of the same run with F_ref = 0, for the plot's panels of the
    response to the reference. The FMUs' warnings are printed after the run (stderr)."""
    from orchestrator.cli import print_fmu_warnings, run_speed
    from orchestrator.run import run

    csv_path = out / f"{exp.name}.csv"
    t0 = time.perf_counter()
    log: list[str] = []
    phases: dict = {}
    try:
        result = run(ssp, ssd=exp.ssd, output=csv_path, step_size=step_size,
                     stop_time=stop_time, algorithm=algorithm, jobs=jobs,
                     placement=ex.placement(jobs, exp.scheme), log=log, phases=phases,
                     **(overrides or {}))
    finally:
        print_fmu_warnings(log, exp.name)
    wall = time.perf_counter() - t0
    if len(result) < 2:  # the stop time is the start time: nothing to plot
        (out / f"{exp.name}.png").unlink(missing_ok=True)  # an earlier run's is not this one
        print(f"{exp.name:28s} {wall:6.1f} s wall, no step -> {csv_path} (no plot)")
        return result
    pulse = (ex.PULSE["start"], ex.PULSE["duration"]) if exp.pulse else None
    title = f"{exp.name}: {exp.title}"
    changed = run_changes(step_size, stop_time, algorithm, overrides or {})
    if changed:
        title += f"\nchanged: {changed}"
    plot_run(result, title, out / f"{exp.name}.png", pulse, ref_twin)
    print(f"{exp.name:28s} {run_speed(wall, phases)} -> {csv_path}, "
          f"{out / (exp.name + '.png')}")
    return result


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(prog="python -m scenarios", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("command", choices=("pack", "demo", "all", "run"))
    ap.add_argument("names", nargs="*",
                    help="experiments for `run`: " + ", ".join(
                        e.name for e in ex.all_experiments()))
    ap.add_argument("--ssp", type=Path, default=Path("build/ssp/cooperative.ssp"),
                    help="SSP package (default: build/ssp/cooperative.ssp)")
    ap.add_argument("--fmus", type=Path, default=Path("build/fmus"),
                    help="built FMUs, for `pack` (default: build/fmus)")
    ap.add_argument("--out", type=Path, default=Path("results"),
                    help="output folder (default: results; build/ssp for `pack`)")
    ap.add_argument("--step-size", type=float, default=None,
                    help=f"communication step in s (default: the SSD's, {ex.STEP_SIZE})")
    ap.add_argument("--stop-time", type=float, default=None,
                    help=f"stop time in s (default: the SSD's, {ex.STOP_TIME}); for a "
                         "trajectory that lasts longer")
    ap.add_argument("--trajectory", type=Path, default=None, metavar="CSV",
                    help="another trajectory table (written by `python -m robotics."
                         "trajectory`): sets trajectory.table_file and both robots' "
                         "initial joints irb6.q0, irb2000.q0 to its first row; these "
                         "rank as --set values, above --parameter-set files, and a --set "
                         "of one of them wins")
    ap.add_argument("--algorithm", choices=("jacobi", "gauss-seidel"), default="jacobi",
                    help="master algorithm (default: jacobi)")
    ap.add_argument("--jobs", "-j", type=int, default=1, metavar="N",
                    help="processes stepping the FMUs of a run (Jacobi only; default 1; "
                         "2 places the components as scenarios.experiments.placement "
                         "says); the results are the same")
    ap.add_argument("--no-animation", action="store_true",
                    help="demo: skip the 3D animation")
    add_override_arguments(ap)
    args = ap.parse_args(join_negative_numbers(sys.argv[1:] if argv is None else list(argv),
                                               ("--stop-time", "--step-size")))
    if args.jobs < 1:
        ap.error(f"--jobs must be >= 1, got {args.jobs}")
    if args.jobs > 1 and args.algorithm != "jacobi":
        ap.error(f"--jobs {args.jobs} needs --algorithm jacobi")
    overrides = override_kwargs(args)
    try:
        if args.trajectory is not None:
            overrides["parameters"] = {**trajectory_parameters(args.trajectory),
                                       **overrides["parameters"]}
        with stop_on_signals(), warnings.catch_warnings():
            warnings.showwarning = show_warning("")  # as the errors: "warning: ..."
            return _command(args, overrides)
    except Interrupted as exc:
        print(f"interrupted: {exc}", file=sys.stderr)
        return 128 + int(getattr(signal, exc.reason, signal.SIGINT))
    except KeyError as exc:  # an unknown experiment name; str() of a KeyError quotes it
        print(f"error: {exc.args[0]}", file=sys.stderr)
        return 2
    except (SspError, OSError, RoboticsError) as exc:  # as the orchestrator: status 1
        which = getattr(exc, "experiment", None)
        print(f"error: {f'experiment {which}: ' if which else ''}{exc}", file=sys.stderr)
        return 1


def run_changes(step_size: float | None, stop_time: float | None, algorithm: str,
                overrides: dict) -> str:
    """What a run changes from its SSD, for the plot's title and the summary: ``step
    0.002 s, my/gains.ssv, controller.D[1]=350, trajectory t.csv`` ("" for none), the
    numbers as given (``repr``), the files as named. The initial joints that
    ``--trajectory`` sets go with the table."""
    parts = [] if step_size is None else [f"step {step_size!r} s"]
    if stop_time is not None:
        parts.append(f"stop {stop_time!r} s")
    if algorithm != "jacobi":
        parts.append(algorithm)
    parts += [str(p) for p in overrides.get("parameter_sets", ())]
    values = dict(overrides.get("parameters") or {})
    table = values.pop("trajectory.table_file", None)
    if table:
        start = trajectory_parameters(Path(table)) if Path(table).is_file() else {}
        values = {k: v for k, v in values.items() if k not in start or start[k] != v}
    parts += [f"{k}={v!r}" if isinstance(v, float) else f"{k}={v}" for k, v in values.items()]
    if table:
        parts.append(f"trajectory {Path(table).name}")
    return ", ".join(parts)


def trajectory_parameters(table: Path) -> dict[str, object]:
    """``--set`` values that run a trajectory table: its path, and the first row's joints
    as the robots' initial joints (else the robots start at the default table's first
    row and jump to the new one's at the first step)."""
    from robotics.trajectory import load_table

    if not table.is_file():
        raise FileNotFoundError(f"--trajectory: {table}: no such file")
    _, q6, q_nom, _ = load_table(table)
    values: dict[str, object] = {"trajectory.table_file": str(table.resolve())}
    values.update({f"irb6.q0[{i + 1}]": float(v) for i, v in enumerate(q6[0])})
    values.update({f"irb2000.q0[{i + 1}]": float(v) for i, v in enumerate(q_nom[0])})
    return values


def _check_overrides(ssp: Path, chosen: list, overrides: dict) -> None:
    """Every chosen experiment loads with the overrides, before any of them runs."""
    from orchestrator.errors import SystemStructureError
    from orchestrator.loader import load

    if not (overrides["parameter_sets"] or overrides["parameters"]):
        return
    problems = []
    for exp in chosen:
        try:
            load(ssp, exp.ssd, **overrides).close()
        except SystemStructureError as exc:
            problems.extend(f"{exp.name}: {p}" for p in exc.problems)
    if problems:
        raise SystemStructureError(problems, str(ssp), "the parameter overrides of the "
                                   "chosen experiments (each must apply to all of them)")


def _command(args, overrides: dict) -> int:
    """One command of :func:`main`; returns the exit status."""
    if args.names and args.command != "run":
        print(f"error: `{args.command}` takes no experiment names (got "
              f"{' '.join(args.names)}); `run NAME ...` runs chosen ones", file=sys.stderr)
        return 2
    if args.command == "pack":
        out = args.out if args.out != Path("results") else Path("build/ssp")
        print(f"wrote {sspfiles.pack(args.fmus, out)}")
        return 0
    if not args.ssp.is_file():
        print(f"error: {args.ssp} does not exist (relative to the working directory): run "
              f"`make build` first, or give --ssp", file=sys.stderr)
        return 2
    if args.out.exists() and not args.out.is_dir():
        print(f"error: --out {args.out} is a file, not a folder", file=sys.stderr)
        return 2
    args.out.mkdir(parents=True, exist_ok=True)
    if args.command == "demo":
        exp = ex.experiment(ex.DEFAULT_EXPERIMENT)
        run_one(args.ssp, exp, args.out, args.step_size, args.algorithm, overrides, args.jobs,
                stop_time=args.stop_time)
        print(f"results: {args.out / (exp.name + '.csv')}")
        if (args.out / f"{exp.name}.png").is_file():
            print(f"plot:    {args.out / (exp.name + '.png')}")
        if not args.no_animation:
            from robotics import viz

            gif = args.out / f"{exp.name}.gif"
            if viz.main([str(args.out / f"{exp.name}.csv"), "--out", str(gif)]) != 0:
                return 2
            print(f"3D view: {gif}")
        return 0
    if args.command == "all":
        chosen = ex.all_experiments()
    else:
        if not args.names:
            known = ", ".join(e.name for e in ex.all_experiments())
            print(f"error: `run` needs experiment names (known: {known})", file=sys.stderr)
            return 2
        chosen = [ex.experiment(n) for n in args.names]
    _check_overrides(args.ssp, chosen, overrides)
    # The F_ref = 0 twins first (the plots of the runs with a reference need them); the
    # figure order otherwise.
    needed = {t.name for t in (twins(e)[1] for e in chosen) if t is not None}
    names = {e.name for e in chosen}
    for e in chosen:
        twin = twins(e)[1]
        if twin is not None and twin.name not in names:
            print(f"note: the plot of {e.name} has no panels of the response to F_ref: that "
                  f"needs the same run with F_ref = 0, {twin.name}; add it to the command",
                  file=sys.stderr)
    results: dict[str, object] = {}
    for e in sorted(chosen, key=lambda e: e.name not in needed):
        twin = twins(e)[1]
        try:
            results[e.name] = run_one(args.ssp, e, args.out, args.step_size, args.algorithm,
                                      overrides, args.jobs,
                                      results.get(twin.name) if twin is not None else None,
                                      args.stop_time)
        except (SspError, OSError, RoboticsError) as exc:
            exc.experiment = e.name  # for main's message
            raise
    # The figures' order; a run without a step (stop = start) has no figures.
    in_order = {e.name: results[e.name] for e in chosen if len(results[e.name]) > 1}
    if in_order:
        _summarize(args, in_order, run_changes(args.step_size, args.stop_time,
                                               args.algorithm, overrides))
    return 0


def _summarize(args, done: dict[str, object], changed: str) -> None:
    """Write the figures of the runs ``done`` to ``--out``: ``summary.csv`` for ``all``,
    ``summary_run.csv`` for ``run`` (so that a few runs with other settings leave the
    14 of ``all`` alone). A figure that needs a twin (the same run without the pulse, or
    with F_ref = 0) is measured against the twin of this command only, else blank, with
    a note."""
    name = "summary.csv" if args.command == "all" else "summary_run.csv"
    for exp in done:
        for twin in twins(ex.experiment(exp)):
            if twin is not None and twin.name not in done:
                print(f"note: the figures of {exp} that compare it with {twin.name} are "
                      f"blank in {name}: run both in one command", file=sys.stderr)
    print(f"summary: {write_summary(done, args.out / name, dict.fromkeys(done, changed))}")

if __name__ == "__main__":
    from orchestrator.process import exit_process

    exit_process(main())  # not sys.exit: pythonfmu's exit-time bug (orchestrator.process)
