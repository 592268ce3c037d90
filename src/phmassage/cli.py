"""Command-line entry point ``phmassage`` (a thin layer over :mod:`phmassage.tasks`).

``phmassage run`` with no arguments runs the default massage (pressing, lying) and writes its
data, figures and report into ``results/pressing-lying/``.
"""

from __future__ import annotations

import argparse
import sys

from . import __version__
from .errors import PHMassageError

TASKS = ("pressing", "kneading", "plucking")
SCENARIOS = ("lying", "sitting")
CONTROLLERS = ("A", "B", "C")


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
    run.add_argument("--all", action="store_true", help="run the 3 × 2 task × scenario grid and a summary")
    run.add_argument("--no-plots", action="store_true", help="skip the figures")
    run.add_argument(
        "--list-parameters", action="store_true", help="print the overridable parameters and exit"
    )
    return parser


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
    except PHMassageError as exc:
        print(f"phmassage: error: {exc}", file=sys.stderr)
        return 2
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
