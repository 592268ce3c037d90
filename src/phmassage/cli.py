"""Command-line entry point ``phmassage`` (a thin layer over :mod:`phmassage.tasks`).

``phmassage run`` with no arguments runs the default massage (pressing, lying) and writes its
data, figures and report into ``results/pressing-lying/``.
"""

from __future__ import annotations

import argparse
import sys

from . import __version__
from .errors import PHMassageError
from .tasks.names import BACKENDS, CONTROLLERS, SAMPLINGS, SCENARIOS, TASKS


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="phmassage",
        description="Port-Hamiltonian simulation of a compliant robot arm massaging a human body.",
    )
    parser.add_argument("--version", action="version", version=f"phmassage {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")

    run = sub.add_parser(
        "run",
        help="simulate a massage task and write its data, figures and report",
        description="Simulate a massage task in a scenario; write .npz/CSV data, forces.png, "
        "energy.png, contact.png, report.md and report.json into DIR.",
    )
    run.add_argument("--task", choices=TASKS, default="pressing", help="massage motion (default: pressing)")
    run.add_argument("--scenario", choices=SCENARIOS, default="lying", help="set-up (default: lying)")
    run.add_argument("--duration", type=float, default=None, metavar="S", help="simulated time, s")
    run.add_argument(
        "--controller", choices=CONTROLLERS, default="A", help="impedance controller variant (default: A)"
    )
    run.add_argument(
        "--out", default=None, metavar="DIR", help="output folder (default results/<task>-<scenario>)"
    )
    run.add_argument(
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="override a parameter by dotted name, e.g. tissue.stiffness=6e3 (repeatable)",
    )
    run.add_argument("--all", action="store_true", help="run all 5 tasks × 2 scenarios and a summary")
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    run.add_argument(
        "--list-parameters", action="store_true", help="print the overridable parameters and exit"
    )
    _add_sweep_parser(sub)
    return parser


def _add_sweep_parser(sub) -> None:
    sweep = sub.add_parser(
        "sweep",
        help="run a task over a grid or sample of parameters; write a table and maps",
        description="Run one task at many points of parameter space (any dotted name of "
        "--list-parameters); write sweep.csv, sweep.parquet and heat maps or line plots into DIR. "
        "An interrupted sweep, run again with the same arguments, resumes from its journal.",
    )
    sweep.add_argument("--task", choices=TASKS, default="pressing", help="massage motion (default: pressing)")
    sweep.add_argument("--scenario", choices=SCENARIOS, default="lying", help="set-up (default: lying)")
    sweep.add_argument(
        "--controller", choices=CONTROLLERS, default="A", help="impedance controller variant (default: A)"
    )
    sweep.add_argument("--duration", type=float, default=None, metavar="S", help="simulated time per run, s")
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
        "--set",
        dest="overrides",
        action="append",
        default=[],
        metavar="NAME=VALUE",
        help="fixed parameter override at every point (repeatable)",
    )
    sweep.add_argument(
        "--out", default=None, metavar="DIR", help="output folder (default results/sweep-<task>-<scenario>)"
    )
    sweep.add_argument(
        "--backend",
        choices=BACKENDS,
        default=None,
        help="serial, local processes (default) or Dask (implied by --scheduler/--dask-local)",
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
    sweep.add_argument("--no-plots", action="store_true", help="skip the figures")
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
        backend = "dask" if (args.scheduler or args.dask_local) else "processes"
    out = args.out if args.out is not None else f"results/sweep-{args.task}-{args.scenario}"
    result = run_sweep(
        spec,
        out,
        backend=backend,
        workers=args.workers,
        scheduler=args.scheduler,
        dask_local=args.dask_local,
        progress=False if args.quiet else None,
    )
    if not args.no_plots:
        from .sweep_plots import plot_sweep

        result.figures = plot_sweep(
            result.rows, result.folder, parameters=spec.parameters, metric=args.metric, x=args.x, y=args.y
        )
    print(result.summary_text())
    for path in result.figures:
        print(f"  figure: {path}")
    return 0


def _run(args) -> int:
    from .tasks.run import list_parameters, run_all, run_task

    if args.list_parameters:
        print(list_parameters(args.scenario, args.task, controller=args.controller))
        return 0
    if args.all:
        summary = run_all(
            duration=args.duration,
            controller=args.controller,
            out=args.out,
            overrides=args.overrides,
            plots=not args.no_plots,
        )
        print(summary)
        return 0
    report = run_task(
        args.task,
        args.scenario,
        duration=args.duration,
        controller=args.controller,
        out=args.out,
        overrides=args.overrides,
        plots=not args.no_plots,
    )
    print(report.summary_text())
    return 0


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    try:
        if args.command == "run":
            return _run(args)
        if args.command == "sweep":
            return _sweep(args)
    except PHMassageError as exc:
        print(f"phmassage: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
