"""Command-line entry point ``phmassage`` (a thin layer over :mod:`phmassage.tasks`).

``phmassage run`` with no arguments runs the default massage (pressing, lying) and writes its
data, figures and report into ``results/pressing-lying/``.

Every failure is one line on stderr (``phmassage: error: …``; a traceback only with
``--debug``) and an exit code that says what kind of failure it was:

* 0: success;
* 1: internal error (a bug: please report it with the ``--debug`` traceback);
* 2: bad input: a parameter, a value, an option (the message names it); nothing ran;
* 3: a run failed: the simulation (``SimulationError``, ``EnergyBalanceError``), or any run of
  ``run --all`` or any point of ``sweep`` (the others are written);
* 4: input/output: an output folder that cannot be written, a file that cannot be read or is
  not what it should be, an unreachable scheduler, a missing optional dependency;
* 130: interrupted (Ctrl-C); 143: terminated (SIGTERM).

Warnings (:class:`~phmassage.errors.PHMassageWarning`: values outside their physical range) are
one line each, ``phmassage: warning: …``; ``--allow-implausible`` silences them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import signal
import sys
import warnings

from .errors import (
    EnergyBalanceError,
    FileFormatError,
    PHMassageError,
    PHMassageWarning,
    ResourceError,
    SimulationError,
)
from .kernels import KINDS
from .tasks.names import BACKENDS, CONTROLLERS, SAMPLINGS, SCENARIOS, TASKS

__all__ = ["main", "console_main", "build_parser", "EXIT_CODES"]

#: exit code by kind of outcome (module docstring)
EXIT_CODES = {
    "ok": 0,
    "internal": 1,
    "bad_input": 2,
    "run_failed": 3,
    "io": 4,
    "interrupted": 130,
    "terminated": 143,
}


class _Parser(argparse.ArgumentParser):
    """An argument parser whose errors are one line (exit code 2, bad input)."""

    def error(self, message):
        self.exit(EXIT_CODES["bad_input"], f"{self.prog}: error: {message} (see `{self.prog} --help`)\n")


class _Version(argparse.Action):
    """``--version``: the package version, read (importlib.metadata) only when asked for."""

    def __init__(self, option_strings, dest=argparse.SUPPRESS, default=argparse.SUPPRESS, help=None):
        super().__init__(option_strings, dest=dest, default=default, nargs=0, help=help)

    def __call__(self, parser, namespace, values, option_string=None):
        from . import __version__

        print(f"phmassage {__version__}")  # on stdout, as argparse's "version" action
        parser.exit()


class _Terminated(BaseException):
    """SIGTERM, raised in the main thread so that cleanup code runs as for Ctrl-C."""


def _debug_parent() -> argparse.ArgumentParser:
    parent = _Parser(add_help=False)
    parent.add_argument(
        "--debug", action="store_true", default=argparse.SUPPRESS, help="print the traceback of a failure"
    )
    return parent


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(
        prog="phmassage",
        description="Port-Hamiltonian simulation of a compliant robot arm massaging a human body.",
        epilog="Exit codes: 0 ok, 1 internal error, 2 bad input, 3 a run failed, 4 input/output, "
        "130 interrupted.",
    )
    parser.add_argument("--version", action=_Version, help="show the version and exit")
    parser.add_argument("--debug", action="store_true", help="print the traceback of a failure")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser(
        "run",
        parents=[_debug_parent()],
        help="simulate a massage task and write its data, figures and report",
        description="Simulate a massage task in a scenario; write .npz/CSV data, forces.png, "
        "energy.png, contact.png, report.md and report.json into DIR.",
    )
    _add_common_arguments(
        run,
        duration_help="simulated time, s",
        set_help="override a parameter by dotted name, e.g. tissue.stiffness=6e3 (repeatable)",
        out_default="results/<task>-<scenario>",
    )
    _add_time_limit(
        run, "--timeout", "the simulation (not the build before it)", "past it the run fails, exit code 3"
    )
    run.add_argument("--all", action="store_true", help="run all 5 tasks × 2 scenarios and a summary")
    run.add_argument(
        "--animate", action="store_true", help="also write animation.html and animation.gif (3-D)"
    )
    run.add_argument(
        "--list-parameters", action="store_true", help="print the overridable parameters and exit"
    )
    _add_sweep_parser(sub)
    _add_animate_parser(sub)
    return parser


def _add_common_arguments(parser, *, duration_help: str, set_help: str, out_default: str) -> None:
    """The arguments `run` and `sweep` share: what to run, its overrides, where and how to write."""
    parser.add_argument("--task", choices=TASKS, default=None, help="massage motion (default: pressing)")
    parser.add_argument("--scenario", choices=SCENARIOS, default=None, help="set-up (default: lying)")
    parser.add_argument(
        "--controller", choices=CONTROLLERS, default="A", help="impedance controller variant (default: A)"
    )
    parser.add_argument("--duration", type=float, default=None, metavar="S", help=duration_help)
    parser.add_argument(
        "--set", dest="overrides", action="append", default=[], metavar="NAME=VALUE", help=set_help
    )
    parser.add_argument(
        "--kernels",
        choices=KINDS,
        default=None,
        help="how the components' law kernels run: compiled by numba, plain Python (the same results "
        "to round-off), or auto (the default: the kind $PHMASSAGE_KERNELS names, else python); "
        "the same as --set sim.kernels=KIND",
    )
    parser.add_argument("--out", default=None, metavar="DIR", help=f"output folder (default {out_default})")
    parser.add_argument("--no-plots", action="store_true", help="skip the figures")
    parser.add_argument(
        "--allow-implausible",
        action="store_true",
        help="run settings the plausibility rules call implausible (the same as --set "
        "sim.allow_implausible=true): values outside their physical range without a warning, the "
        "step, memory and reference limits as warnings",
    )


def _add_time_limit(parser, flag: str, what: str, past: str) -> None:
    """`flag` S: the wall-clock limit of `what`, seconds (a float; default None: no limit)."""
    help_text = f"wall-clock limit of {what}, s: {past} (default: no limit)"
    parser.add_argument(flag, type=float, default=None, metavar="S", help=help_text)


def _add_animate_parser(sub) -> None:
    animate = sub.add_parser(
        "animate",
        parents=[_debug_parent()],
        help="write the 3-D animation of a run folder (animation.html, animation.gif)",
        description="Rebuild the scenario of a folder written by `phmassage run` (report.json) and "
        "write animation.html (a self-contained page that plays offline) and animation.gif into it.",
    )
    animate.add_argument("result_dir", metavar="RESULT_DIR", help="output folder of `phmassage run`")
    animate.add_argument("--out", default=None, metavar="DIR", help="write here instead of RESULT_DIR")
    animate.add_argument(
        "--max-frames", type=int, default=None, metavar="N", help="decimate the page to N frames"
    )
    animate.add_argument("--gif-frames", type=int, default=100, metavar="N", help="GIF frames (≥ 50)")
    animate.add_argument("--no-gif", action="store_true", help="write the page only")
    animate.add_argument("--urdf", default=None, metavar="PATH", help="URDF of the arm's visual geometry")


def _animate(args) -> int:
    from .animation import write_animation
    from .animation.gif import check_gif_frames

    check_gif_frames(args.gif_frames, "--gif-frames")  # named as typed, before anything is written
    files = write_animation(
        args.result_dir,
        args.out,
        gif=not args.no_gif,
        gif_frames=args.gif_frames,
        max_frames=args.max_frames,
        urdf=args.urdf,
    )
    for path in (files.html, files.gif):
        if path is not None:
            print(f"  animation: {path}")
    return 0


def _add_sweep_parser(sub) -> None:
    sweep = sub.add_parser(
        "sweep",
        parents=[_debug_parent()],
        help="run a task over a grid or sample of parameters; write a table and maps",
        description="Run one task at many points of parameter space (any dotted name of "
        "--list-parameters); write sweep.csv, sweep.parquet and heat maps or line plots into DIR. "
        "An interrupted sweep, run again with the same arguments, resumes from its journal and "
        "retries the points that failed.",
    )
    _add_common_arguments(
        sweep,
        duration_help="simulated time per run, s",
        set_help="fixed parameter override at every point (repeatable)",
        out_default="results/sweep-<task>-<scenario>",
    )
    points = sweep.add_mutually_exclusive_group(required=True)
    points.add_argument(
        "--grid",
        action="append",
        metavar="NAME=V1,V2,...",
        help="grid values of a parameter (or NAME=LO:HI:N); repeat for a Cartesian product",
    )
    points.add_argument(
        "--sample",
        action="append",
        metavar="NAME=LO:HI[:log]",
        help="range of a sampled parameter (repeatable); with --n and --seed",
    )
    sweep.add_argument("--n", type=int, default=None, help="number of sample points")
    sweep.add_argument("--seed", type=int, default=0, help="seed of the sample (default 0)")
    sweep.add_argument(
        "--sampling",
        choices=SAMPLINGS,
        default="lhs",
        help="Latin hypercube or uniform (default lhs)",
    )
    sweep.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="serial, local processes (default) or Dask (implied by --scheduler/--dask-local/--dashboard)",
    )
    sweep.add_argument(
        "--workers", type=int, default=None, metavar="N", help="worker processes (default: all cores)"
    )
    dask = sweep.add_mutually_exclusive_group()
    dask.add_argument(
        "--scheduler", default=None, metavar="ADDRESS", help="address of a running Dask scheduler"
    )
    dask.add_argument(
        "--dask-local", type=int, default=None, metavar="N", help="start a local Dask cluster of N workers"
    )
    sweep.add_argument(
        "--metric", default=None, help="column to map (default: coupled_stable and peak_normal_force_N)"
    )
    sweep.add_argument(
        "--x", default=None, metavar="NAME", help="parameter on the x axis (default: the first)"
    )
    sweep.add_argument(
        "--y", default=None, metavar="NAME", help="parameter on the y axis (default: the second)"
    )
    sweep.add_argument(
        "--dashboard",
        action="store_true",
        help="serve the dashboard of the local Dask cluster (on 127.0.0.1, a free port; off by default)",
    )
    _add_time_limit(sweep, "--point-timeout", "one point", "a point past it is a failed row")
    sweep.add_argument("--quiet", action="store_true", help="no progress output")


def _sweep(args) -> int:
    from .errors import ParameterError
    from .tasks.sweep import make_spec, parse_grid, parse_sample, run_sweep

    grid = [parse_grid(g) for g in args.grid] if args.grid else None
    sample = [parse_sample(s) for s in args.sample] if args.sample else None
    spec = make_spec(
        args.task,
        args.scenario,
        controller=args.controller,
        duration=args.duration,
        grid=grid,
        sample=sample,
        n=args.n,
        seed=args.seed,
        method=args.sampling,
        fixed=args.overrides,
    )
    for arg, name in (("--x", args.x), ("--y", args.y)):
        if name is not None and name not in spec.parameters:
            raise ParameterError(
                f"`{arg}` = {name!r} is not a swept parameter ({', '.join(spec.parameters)})."
            )
    if args.metric is not None and args.metric not in spec.columns():
        raise ParameterError(
            f"`--metric` = {args.metric!r} is not a column; columns: {', '.join(spec.columns())}."
        )
    backend = args.backend
    if backend is None:
        backend = "dask" if (args.scheduler or args.dask_local or args.dashboard) else "processes"
    out = args.out if args.out is not None else f"results/sweep-{args.task}-{args.scenario}"
    result = run_sweep(
        spec,
        out,
        backend=backend,
        workers=args.workers,
        scheduler=args.scheduler,
        dask_local=args.dask_local,
        progress=False if args.quiet else None,
        dashboard=args.dashboard,
        point_timeout=args.point_timeout,
    )
    if not args.no_plots:
        from .sweep_plots import plot_sweep

        result.figures = plot_sweep(
            result.rows, result.folder, parameters=spec.parameters, metric=args.metric, x=args.x, y=args.y
        )
    print(result.summary_text())
    for path in result.figures:
        print(f"  figure: {path}")
    if result.n_failed:
        print(
            f"phmassage: error: {result.n_failed} of {len(result.rows)} points failed "
            f"(their messages are in the `error` column of {result.csv_path})",
            file=sys.stderr,
        )
        return EXIT_CODES["run_failed"]
    return 0


def _run(args) -> int:
    figures = None
    if not (args.no_plots or args.all or args.list_parameters):
        from .plotting import FigureProcess

        figures = FigureProcess.start()  # imports matplotlib while this process imports the rest
    try:
        return _run_with(args, figures)
    finally:
        if figures is not None:
            figures.close()


def _run_with(args, figures) -> int:
    from .tasks.run import list_parameters, run_grid, run_task

    if args.list_parameters:
        print(list_parameters(args.scenario, args.task, controller=args.controller))
        return 0
    options = dict(  # what one run and the grid of runs take alike
        duration=args.duration,
        controller=args.controller,
        out=args.out,
        overrides=args.overrides,
        plots=not args.no_plots,
        timeout_s=args.timeout,
        animate=args.animate,
    )
    if args.all:
        grid = run_grid(**options, rename_options=lambda text: _cli_names("run", text))
        print(grid.table)
        if grid.n_failed:
            print(
                f"phmassage: error: {grid.n_failed} of {len(grid.rows)} runs failed (see the table)",
                file=sys.stderr,
            )
            return EXIT_CODES["run_failed"]
        return 0
    _note_first_compile(args.overrides)
    report = run_task(args.task, args.scenario, **options, figures=figures)
    print(report.summary_text())
    if args.animate:
        print(f"  animation: {report.output / 'animation.html'}, {report.output / 'animation.gif'}")
    return 0


def _note_first_compile(overrides) -> None:
    """Say on stderr that this run compiles the law kernels (a fresh install's first run)."""
    from .kernels import cache_present, resolve_kind
    from .tasks.config import parse_assignment

    try:
        kind = dict(parse_assignment(item) for item in overrides or ()).get("sim.kernels", "auto")
        compiled = resolve_kind(kind) == "numba"
    except Exception:  # a bad override or kind is reported by the run itself
        return
    if compiled and not cache_present():
        print(
            "phmassage: compiling the law kernels with numba (first run only, about 10-30 s; cached "
            "for later runs; --kernels python skips it)",
            file=sys.stderr,
        )


#: the library's names of what a command's options set, as the messages should name them
_OPTION_NAMES = {
    "run": {"`timeout_s`": "`--timeout`"},
    "sweep": {"`point_timeout`": "`--point-timeout`"},
}


def _cli_names(command: str, text: str) -> str:
    """`text` with the library's argument names replaced by the options of `command` that set them."""
    for name, option in _OPTION_NAMES.get(command, {}).items():
        text = text.replace(name, option)
    return text


def _resolve_run_options(args) -> None:
    """The task and scenario (``--all`` takes neither), and the flags that are overrides too.

    ``--allow-implausible`` is ``--set sim.allow_implausible=true`` and ``--kernels KIND`` is
    ``--set sim.kernels=KIND``: given both ways with the same value they are one setting;
    with different values they are refused, naming both.
    """
    from .errors import ParameterError

    if getattr(args, "all", False) and (args.task is not None or args.scenario is not None):
        given = " ".join(f"--{k} {getattr(args, k)}" for k in ("task", "scenario") if getattr(args, k))
        raise ParameterError(
            f"`--all` runs every task in every scenario; it takes no `--task` or `--scenario` (got {given})."
        )
    args.task = "pressing" if args.task is None else args.task
    args.scenario = "lying" if args.scenario is None else args.scenario
    flags = []
    if args.allow_implausible:
        flags.append(("--allow-implausible", "sim.allow_implausible", True))
    if args.kernels is not None:
        flags.append((f"--kernels {args.kernels}", "sim.kernels", args.kernels))
    if flags:  # numpy only then: a plain run starts its figure process before it imports numpy
        from .tasks.config import coerce_value, parse_assignment
    for flag, name, value in flags:
        same = [parse_assignment(o)[1] for o in args.overrides if o.split("=", 1)[0].strip() == name]
        if not same:
            args.overrides = [*args.overrides, f"{name}={value}"]
            continue
        for given in same:  # a name given twice by --set is refused by the overrides themselves
            if coerce_value(name, given, value) != value:
                shown, meant = (str(v).lower() if isinstance(v, bool) else v for v in (given, value))
                raise ParameterError(
                    f"`{flag}` and `--set {name}={shown}` disagree; give one of them (`{flag}` is the "
                    f"same as `--set {name}={meant}`)."
                )


def _exit_code(exc: BaseException) -> int:
    if isinstance(exc, SimulationError | EnergyBalanceError):
        return EXIT_CODES["run_failed"]
    if isinstance(exc, ResourceError | FileFormatError | OSError):
        return EXIT_CODES["io"]
    if isinstance(exc, PHMassageError):
        return EXIT_CODES["bad_input"]
    return EXIT_CODES["internal"]


def _one_line(text: str) -> str:
    return " ".join(str(text).split())


def _show_warning(message, category, filename, lineno, file=None, line=None):
    """Warnings as one line on stderr: ``phmassage: warning: …`` (others as Python prints them)."""
    if issubclass(category, PHMassageWarning):
        print(f"phmassage: warning: {_one_line(message)}", file=sys.stderr)
    else:
        print(warnings.formatwarning(message, category, filename, lineno, line), end="", file=sys.stderr)


def _on_sigterm(signum, frame):
    raise _Terminated


def _stopped_by_signal(exc: BaseException):
    """``("terminated", "terminated")`` or ``("interrupted", "interrupted")`` when `exc` was caused
    by SIGTERM or Ctrl-C (its cause or context chain holds the signal's exception), else None."""
    seen = set()
    while exc is not None and id(exc) not in seen:
        seen.add(id(exc))
        if isinstance(exc, _Terminated):
            return "terminated", "terminated"
        if isinstance(exc, KeyboardInterrupt):
            return "interrupted", "interrupted"
        exc = exc.__cause__ or exc.__context__
    return None


def main(argv: list[str] | None = None) -> int:
    """Run the command line `argv` (default ``sys.argv[1:]``); return the exit code (module docstring)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    debug = bool(getattr(args, "debug", False))
    previous = None
    with contextlib.suppress(ValueError):  # not the main thread: leave SIGTERM alone
        previous = signal.signal(signal.SIGTERM, _on_sigterm)
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _show_warning
            warnings.simplefilter("default", PHMassageWarning)  # shown once each, never raised
            if args.command in ("run", "sweep"):
                _resolve_run_options(args)
            if args.command == "run":
                return _run(args)
            if args.command == "sweep":
                return _sweep(args)
            if args.command == "animate":
                return _animate(args)
    except KeyboardInterrupt:
        print("phmassage: interrupted", file=sys.stderr)
        return EXIT_CODES["interrupted"]
    except _Terminated:
        print("phmassage: terminated", file=sys.stderr)
        return EXIT_CODES["terminated"]
    except Exception as exc:
        # a signal that arrives while an extension module initializes surfaces as that import's
        # ImportError ("initialization failed"), with the signal's exception as its context
        stopped = _stopped_by_signal(exc)
        if stopped is not None:
            word, key = stopped
            print(f"phmassage: {word}", file=sys.stderr)
            return EXIT_CODES[key]
        if debug:
            import traceback

            traceback.print_exc()
        code = _exit_code(exc)
        if code == EXIT_CODES["internal"]:
            text = f"internal error: {type(exc).__name__}: {_one_line(exc)}"
            hint = "" if debug else " (run with --debug for the traceback, and please report it)"
            print(f"phmassage: {text}{hint}", file=sys.stderr)
        else:
            print(f"phmassage: error: {_cli_names(args.command, _one_line(exc))}", file=sys.stderr)
        return code
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)
    return 0


def _command(argv: list[str]) -> str | None:
    """The subcommand of `argv`: its first word that is not an option (the global options take
    no value)."""
    return next((a for a in argv if not a.startswith("-")), None)


def console_main() -> None:
    """The ``phmassage`` console script: :func:`main` on ``sys.argv[1:]``, then the exit.

    After ``phmassage run`` every file is written, closed and moved into place; the teardown of
    the interpreter (finalizing numpy, scipy, Pinocchio, matplotlib) would add 0.1–0.5 s that
    the run does not need, so the process ends with ``os._exit`` once stdout and stderr are
    flushed. The other commands (``sweep``: worker pools, a Dask cluster; ``animate``) exit
    normally.
    """
    argv = sys.argv[1:]
    code = main(argv)
    if _command(argv) == "run":
        with contextlib.suppress(OSError, ValueError):  # a closed pipe: nothing left to say
            sys.stdout.flush()
            sys.stderr.flush()
        os._exit(code)
    sys.exit(code)


if __name__ == "__main__":  # pragma: no cover
    console_main()
