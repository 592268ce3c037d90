"""Command-line entry point ``phmassage`` (a thin layer over :mod:`phmassage.tasks`)."""

from __future__ import annotations

import argparse
import sys

from . import __version__


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="phmassage",
        description="Port-Hamiltonian simulation of a compliant robot arm massaging a human body.",
    )
    parser.add_argument("--version", action="version", version=f"phmassage {__version__}")
    parser.add_subparsers(dest="command", metavar="COMMAND")
    return parser


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if args.command is None:
        parser.print_help()
        return 0
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
