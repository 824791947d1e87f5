"""Command line: ``orchestrator run|validate|info FILE.ssp`` (also ``python -m orchestrator``).

Exit codes: 0 success; 1 an error of the package, the system structure, the
experiment or the simulation (one message on stderr, no traceback); 2 bad usage
(argparse); 130 or 143 stopped by SIGINT or SIGTERM.
"""

from __future__ import annotations

import argparse
import contextlib
import signal
import sys
import threading
import time
import warnings
from collections.abc import Sequence

from orchestrator.errors import Interrupted, PlacementError, SspError, SspWarning

EXPERIMENT_RULE = """\
experiment rule: start time = --start-time, else the SSD DefaultExperiment startTime,
else 0 s; stop time = --stop-time, else the SSD stopTime, else an error; step size =
--step-size, else the SSD (the stepSize of a FixedStepMaster element in an annotation
of the DefaultExperiment or of the top-level system, as OMSimulator writes it, or
libcosim's osp:FixedStepAlgorithm baseStepSize), else the smallest DefaultExperiment
stepSize of the FMUs, else an error. The run makes the whole steps of h that end by
stop (within 1e-9 h), t_k = start + k*h from an integer counter, then, when stop lies
between two of these points, one shorter step to stop (if every FMU can handle a
variable communication step size; else it ends before stop, with a warning). A start
time other than 0 starts every FMU at that time from its initial state (its parameters
and start values): it shifts the experiment's clock, it does not resume a run from its
state at that time."""


def _positive_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None
    if not value > 0.0:
        raise argparse.ArgumentTypeError(f"must be > 0, got {text}")
    return value


def _float(text: str) -> float:
    try:
        return float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not a number: {text!r}") from None


class _SetAction(argparse.Action):
    """``--set NAME=VALUE``, repeatable, into a dict; a name given twice is an error."""

    def __call__(self, parser, namespace, text, option_string=None):
        name, sep, value = text.partition("=")
        name = name.strip()
        if not sep or not name:
            parser.error(f"argument --set: expected NAME=VALUE, got {text!r}")
        values = dict(getattr(namespace, self.dest) or {})
        if name in values:
            parser.error(f"argument --set: {name} is given twice "
                         f"({name}={values[name]} and {text})")
        values[name] = value
        setattr(namespace, self.dest, values)


def _jobs(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"not an integer: {text!r}") from None
    if value < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1, got {text}")
    return value


class _PlaceAction(argparse.Action):
    """``--place COMPONENT=K``, repeatable, into a dict; a component given twice is an error."""

    def __call__(self, parser, namespace, text, option_string=None):
        name, sep, value = text.partition("=")
        name = name.strip()
        try:
            process = int(value)
        except ValueError:
            process = -1
        if not sep or not name or process < 0:
            parser.error(f"argument --place: expected COMPONENT=K with K a process number "
                         f"(0, 1, ...), got {text!r}")
        places = dict(getattr(namespace, self.dest) or {})
        if name in places:
            parser.error(f"argument --place: {name} is placed twice")
        places[name] = process
        setattr(namespace, self.dest, places)


def add_override_arguments(parser: argparse.ArgumentParser) -> None:
    """``--parameter-set FILE.ssv`` and ``--set NAME=VALUE``; :func:`overrides` reads them."""
    parser.add_argument("--parameter-set", metavar="SSV", action="append", default=[],
                        dest="parameter_sets",
                        help="an .ssv file (outside the package) whose values override the "
                             "package's parameter bindings; names relative to the top-level "
                             "system, e.g. 'controller.Kc[1]'; repeatable, later files win")
    parser.add_argument("--set", metavar="NAME=VALUE", action=_SetAction, default={},
                        dest="overrides",
                        help="override one parameter or input start value, after the "
                             "--parameter-set files: 'controller.Kc[1]=0.001', in the unit "
                             "of the FMU variable (see `info`; of the system connector for "
                             "a connector's name); repeatable")


def overrides(args: argparse.Namespace) -> dict:
    """``--parameter-set`` and ``--set`` as keyword arguments of run/load/info."""
    return {"parameter_sets": args.parameter_sets, "parameters": args.overrides}


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``orchestrator`` command."""
    parser = argparse.ArgumentParser(
        prog="orchestrator",
        description="Strict fixed-step runner of SSP 1.0/2.0 systems of FMI 2.0 "
                    "co-simulation FMUs. Running a Python (pythonfmu) FMU runs its code "
                    "in this process: only run packages you trust.",
        epilog="exit codes: 0 success, 1 error (package, structure, experiment, "
               "simulation), 2 bad usage, 130 or 143 stopped by SIGINT or SIGTERM "
               "(the rows so far are kept)")
    commands = parser.add_subparsers(dest="command", required=True, metavar="COMMAND")

    def package_args(sub: argparse.ArgumentParser) -> None:
        sub.add_argument("file", metavar="FILE",
                         help="SSP package: a .ssp archive, an unpacked package folder, or "
                              "one .ssd file (its folder is the package)")
        sub.add_argument("--ssd", metavar="NAME", default=None,
                         help="SSD file inside the package (default: SystemStructure.ssd)")
        add_override_arguments(sub)

    run = commands.add_parser(
        "run", help="simulate a package and write the results CSV",
        description="Validate, build, initialize and step the system; stream the recorded\n"
                    "variables to a CSV file (first column time in s, then\n"
                    "<component>.<variable>, each in its FMU variable's unit). The FMUs'\n"
                    "warnings (a saturated sensor, a joint at its stop) are printed to\n"
                    "stderr after the run, at most 20, and counted in its summary line.",
        epilog=EXPERIMENT_RULE, formatter_class=argparse.RawDescriptionHelpFormatter)
    package_args(run)
    run.add_argument("--start-time", metavar="T0", type=_float, default=None,
                     help="start time in s (default: SSD DefaultExperiment startTime, else 0)")
    run.add_argument("--stop-time", metavar="T", type=_float, default=None,
                     help="stop time in s (default: SSD DefaultExperiment stopTime)")
    run.add_argument("--step-size", metavar="H", type=_positive_float, default=None,
                     help="communication step size in s (default: the SSD's annotation, "
                          "a FixedStepMaster stepSize or libcosim's baseStepSize, else the "
                          "smallest FMU DefaultExperiment stepSize)")
    run.add_argument("--algorithm", choices=("jacobi", "gauss-seidel"), default="jacobi",
                     help="master algorithm (default: jacobi). jacobi: every FMU reads "
                          "the outputs of t_k, one step of delay per connection; "
                          "gauss-seidel: FMUs in dependency order read the newest outputs")
    run.add_argument("--loop", choices=("error", "iterate"), default="error",
                     help="algebraic loops (cycles of direct feedthrough): report them "
                          "(default) or solve them by fixed-point iteration: at "
                          "initialization, and with gauss-seidel also after every step "
                          "(jacobi delays every connection by a step, so its steps keep "
                          "that delay in a loop too)")
    run.add_argument("--output", "-o", metavar="CSV", default="results.csv",
                     help="results CSV file, written while running (default: results.csv)")
    run.add_argument("--record", metavar="PATTERN", nargs="+", default=None,
                     help="recorded variables, glob patterns on <component>.<variable> "
                          "(* any text, ? one character, [1..3] an index range as "
                          "`info` lists vectors, brackets literal otherwise: "
                          "'irb2000.q[*]'); default: every output")
    run.add_argument("--jobs", "-j", metavar="N", type=_jobs, default=1,
                     help="processes stepping the FMUs (Jacobi only; default 1): N > 1 "
                          "starts N-1 worker processes and steps their components at the "
                          "same time as this one's; the results are the same to the bit. "
                          "Each process keeps a core busy while the run lasts")
    run.add_argument("--place", metavar="COMPONENT=K", action=_PlaceAction, default={},
                     help="run COMPONENT in process K (0 this one, 1..N-1 the workers); "
                          "repeatable; above the SSD's own placement for N processes (an "
                          "annotation; cooperative.ssp has one for 2), and the components "
                          "neither places are dealt out in SSD order, starting with the "
                          "last worker. Balance the processes' work for the best speed: "
                          "--timing suggests a placement")
    run.add_argument("--timing", action="store_true",
                     help="after the run, print (to stderr) the microseconds per step "
                          "spent in each component's FMI calls, per process, and a "
                          "balanced --place for --jobs N (N = 2 when --jobs is 1); the "
                          "timed run steps in Python, not with the C step")
    run.add_argument("--no-progress", action="store_true",
                     help="no progress bar (it is shown only when stderr is a terminal)")
    run.add_argument("--quiet", "-q", action="store_true",
                     help="no summary line (it gives the simulated time, the run's seconds "
                          "from its load on and the real-time factor, then those of the steps "
                          "alone)")

    validate = commands.add_parser(
        "validate", help="check a package without instantiating any FMU",
        description="Check schema, structure, FMUs, parameters, units, algebraic "
                    "loops and the DefaultExperiment; report every problem together. "
                    "Unconnected inputs are listed as warnings (they keep their start "
                    "values), and so are FMUs without a binary for this platform.")
    package_args(validate)
    validate.add_argument("--loop", choices=("error", "iterate"), default="error",
                          help="treat algebraic loops as errors (default) or accept them "
                               "as solvable by iteration")

    info = commands.add_parser(
        "info", help="describe a package: components, connections, parameters, experiment",
        description="List the SSD files of the package and, for the selected SSD, its "
                    "components (FMU, model), connections, the parameter values after "
                    "all bindings (SI values as the FMUs receive them; a value the "
                    "overrides change is marked with the one the package gives), the "
                    "outputs with their units (the columns of `run`'s CSV) and the "
                    "experiment (start, stop, step in s).")
    package_args(info)
    return parser


def _subparser(name: str) -> argparse.ArgumentParser:
    """The parser of command ``name``: its ``error`` prints that command's usage."""
    commands = next(a for a in build_parser()._actions
                    if isinstance(a, argparse._SubParsersAction))
    return commands.choices[name]


def _run(args: argparse.Namespace) -> int:
    from orchestrator.run import run

    if args.jobs > 1 and args.algorithm != "jacobi":
        _subparser("run").error(f"--jobs {args.jobs} needs --algorithm jacobi (Gauss-Seidel "
                                "steps one component after the other)")
    if args.place and args.jobs == 1:
        _subparser("run").error("--place needs --jobs N with N > 1")

    bar = None
    progress = None
    if not args.no_progress and sys.stderr.isatty():
        from tqdm import tqdm

        bar = tqdm(total=None, unit="step", file=sys.stderr, leave=False)

        def progress(done: int, total: int) -> None:
            if bar.total != total:
                bar.total = total
            bar.n = done
            bar.refresh()
    started = time.perf_counter()
    timing = {} if args.timing else None
    log: list[str] = []
    phases: dict = {}
    try:
        with stop_on_signals():
            run(args.file, ssd=args.ssd, stop_time=args.stop_time, step_size=args.step_size,
                start_time=args.start_time, algorithm=args.algorithm, loop=args.loop,
                output=args.output, record=args.record, in_memory=False, progress=progress,
                jobs=args.jobs, placement=args.place, timing=timing, log=log,
                phases=phases, **overrides(args))
        if bar is not None:
            bar.close()
            bar = None
        if not args.quiet:
            processes = f", {args.jobs} processes" if args.jobs > 1 else ""
            n = _warning_count(_fmu_warnings(log))
            said = f", {n} FMU warning{'s' * (n != 1)}" if n else ""
            print(f"wrote {args.output} ({args.algorithm}{processes}, "
                  f"{run_speed(time.perf_counter() - started, phases)}{said})", flush=True)
    finally:
        if bar is not None:
            bar.close()
        print_fmu_warnings(log)
        if timing:  # also after a failure: the steps up to it
            from orchestrator.parallel import format_timing

            print(format_timing(timing, args.jobs), file=sys.stderr)
    return 0


#: FMU messages the CLI prints after a run; the rest are counted.
MAX_PRINTED_MESSAGES = 20


def _fmu_warnings(log: list[str]) -> list[str]:
    """The FMUs' warnings and the teardown's problems (a failed fmi2Terminate), and the
    lines that count the messages an FMU's log did not keep."""
    return [line for line in log
            if line.startswith(("[fmi2Warning]", "[teardown]", "[dropped]"))]


def _warning_count(lines: list[str]) -> int:
    """How many warnings :func:`_fmu_warnings` stand for, those not kept included."""
    from orchestrator.build import dropped_counts

    return sum(dropped_counts(line).get("fmi2Warning", 0) if line.startswith("[dropped]")
               else 1 for line in lines)


def print_fmu_warnings(log: list[str], who: str = "orchestrator run") -> None:
    """The FMUs' warnings of a run (``run(..., log=...)``), to stderr, each line after
    ``who:``; at most :data:`MAX_PRINTED_MESSAGES`, the others counted (errors are in the
    run's error message)."""
    warnings_ = _fmu_warnings(log)
    for line in warnings_[:MAX_PRINTED_MESSAGES]:
        print(f"{who}: {line}", file=sys.stderr)
    more = _warning_count(warnings_[MAX_PRINTED_MESSAGES:])
    if more:
        print(f"{who}: ... and {more} more FMU warnings", file=sys.stderr)


#: The signals :func:`stop_on_signals` received during the current command.
_SIGNALLED: list[int] = []


@contextlib.contextmanager
def stop_on_signals():
    """SIGINT and SIGTERM end a run cleanly: the first asks the master to stop
    (:func:`orchestrator.master.request_stop`: the rows so far are written, every FMU is
    freed, the exit status is 130 or 143); from then on that signal has its default
    action again, so a second one ends a run stuck in an FMU call at once."""
    from orchestrator.master import clear_stop_request, request_stop

    def handler(signum, frame):
        signal.signal(signum, signal.default_int_handler if signum == signal.SIGINT
                      else signal.SIG_DFL)
        _SIGNALLED.append(signum)
        request_stop(signal.Signals(signum).name)

    clear_stop_request()
    previous = {}
    if threading.current_thread() is threading.main_thread():
        for sig in (signal.SIGINT, signal.SIGTERM):
            previous[sig] = signal.signal(sig, handler)
    try:
        yield
    finally:
        for sig, old in previous.items():
            if old is not None:  # None: a handler not installed from Python
                signal.signal(sig, old)
        clear_stop_request()


def _validate(args: argparse.Namespace) -> int:
    from orchestrator.build import missing_binary, read_model_info
    from orchestrator.loader import load
    from orchestrator.master import Master
    from orchestrator.run import MAX_STEPS, _Described, resolve_experiment

    config = load(args.file, args.ssd, **overrides(args))
    try:
        models = {name: read_model_info(c.fmu) for name, c in config.components.items()}
        t0, stop, h, _ = resolve_experiment(config, models=models, required=False)
        if stop is not None and h is not None and (stop - t0) / h > MAX_STEPS:
            print(f"orchestrator validate: warning: the package's experiment, {stop - t0:g} s "
                  f"at a step of {h:g} s, is more than {MAX_STEPS:.0e} steps: a run needs "
                  "--stop-time or --step-size", file=sys.stderr)
        master = Master(config, _Described(models), loop=args.loop)
        for name, c in config.components.items():
            missing = missing_binary(c.fmu, models[name])
            if missing:
                print(f"orchestrator validate: warning: component {name!r}: {missing}",
                      file=sys.stderr)
        for ref in master.unconnected_inputs():
            bound = config.components[ref.component].parameters
            if ref.variable in bound:  # a start value chosen on purpose
                print(f"orchestrator validate: note: input {ref} is not connected: it keeps "
                      f"the value {bound[ref.variable]!r} the bindings give it",
                      file=sys.stderr)
            else:
                start = models[ref.component].variables[ref.variable].start
                print(f"orchestrator validate: warning: input {ref} is not connected: it "
                      f"keeps its start value {start!r}", file=sys.stderr)
        which = f" ({args.ssd})" if args.ssd else ""
        print(f"{args.file}{which}: valid ({len(config.components)} components, "
              f"{len(config.connections)} connections)")
    finally:
        config.close()
    return 0


def _info(args: argparse.Namespace) -> int:
    from orchestrator.loader import format_info, info

    print(format_info(info(args.file, args.ssd, **overrides(args))))
    return 0


def show_warning(who: str):
    """``warnings.showwarning`` printing an :class:`SspWarning` as a CLI's other
    messages (``who`` ``warning: ...``, ``who`` as ``"orchestrator run: "``), others as
    Python does."""
    default = warnings.showwarning

    def show(message, category, filename, lineno, file=None, line=None):
        if issubclass(category, SspWarning):
            print(f"{who}warning: {message}", file=sys.stderr)
        else:
            default(message, category, filename, lineno, file, line)
    return show


#: Options whose value may be a negative number.
TIME_OPTIONS = ("--start-time", "--stop-time", "--step-size")


def join_negative_numbers(argv: list[str], options: Sequence[str]) -> list[str]:
    """``--start-time -1e3`` as ``--start-time=-1e3``: argparse takes a value that starts
    with "-" and is no plain decimal (``-1e3``, ``-inf``) for an option, and refused it."""
    joined: list[str] = []
    k = 0
    while k < len(argv):
        if argv[k] in options and k + 1 < len(argv) and argv[k + 1].startswith("-"):
            try:
                float(argv[k + 1])
            except ValueError:
                pass
            else:
                joined.append(f"{argv[k]}={argv[k + 1]}")
                k += 2
                continue
        joined.append(argv[k])
        k += 1
    return joined


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``orchestrator`` console script.

    Parameters
    ----------
    argv : sequence of str, optional
        Arguments without the program name (default ``sys.argv[1:]``).

    Returns
    -------
    int
        The exit code.
    """
    args = build_parser().parse_args(
        join_negative_numbers(sys.argv[1:] if argv is None else list(argv), TIME_OPTIONS))
    handlers = {"run": _run, "validate": _validate, "info": _info}
    _SIGNALLED.clear()
    try:
        with warnings.catch_warnings():
            warnings.showwarning = show_warning(f"orchestrator {args.command}: ")
            return handlers[args.command](args)
    except Interrupted as exc:
        print(f"orchestrator {args.command}: interrupted: {exc}", file=sys.stderr)
        return 128 + int(getattr(signal, exc.reason, signal.SIGINT))
    except PlacementError as exc:  # a --place naming no component or process: bad usage
        print(f"orchestrator {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except SspError as exc:
        if _SIGNALLED:  # stopping: a second Ctrl-C ended a Python FMU's call (fmi2Fatal)
            print(f"orchestrator {args.command}: interrupted in an FMU call: {exc}",
                  file=sys.stderr)
            return 128 + _SIGNALLED[-1]
        print(f"orchestrator {args.command}: error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print(f"orchestrator {args.command}: interrupted", file=sys.stderr)
        return 130


def run_speed(wall: float, phases: dict) -> str:
    """``"8 s in 0.99 s = 8.1x real time, the steps alone 0.64 s = 12.4x"`` from the wall
    seconds of a run and its ``phases`` (the steps without the load, the instantiation and
    the teardown), or ``"0.99 s"`` when no step was timed."""
    step, simulated = phases.get("step", 0.0), phases.get("simulated", 0.0)
    if not (step > 0.0 and simulated > 0.0 and wall > 0.0):
        return f"{wall:.2f} s"
    return (f"{simulated:g} s in {wall:.2f} s = {simulated / wall:.1f}x real time, the steps "
            f"alone {step:.2f} s = {simulated / step:.1f}x")


def entry() -> None:
    """The ``orchestrator`` console script: :func:`main`, then
    :func:`orchestrator.process.exit_process` (around pythonfmu's exit-time bug)."""
    import faulthandler

    from orchestrator.process import exit_process

    # A crash in an FMU's native code in this process (SIGSEGV) prints where it happened
    # instead of ending in silence.
    faulthandler.enable()
    try:
        code = main()
        sys.stdout.flush()  # a closed pipe shows here for buffered output, not at exit
    except BrokenPipeError:  # `orchestrator info ... | head`: the reader has what it wanted
        code = 128 + signal.SIGPIPE  # (exit_process's own flush ignores the closed pipe)
    exit_process(code)


if __name__ == "__main__":
    entry()
