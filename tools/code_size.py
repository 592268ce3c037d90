#!/usr/bin/env python3
"""Report modules over a line budget and functions over a length budget (stdlib only).

    python3 tools/code_size.py [--module-lines 800] [--function-lines 150] [src/phmassage]

Exits 1 when anything is over budget, listing it; a function's length is counted from its
``def`` line to its last line (decorators and docstring included), as ``ast`` reports them.
"""

from __future__ import annotations

import argparse
import ast
import sys
from pathlib import Path


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("root", nargs="?", default="src/phmassage")
    ap.add_argument("--module-lines", type=int, default=800)
    ap.add_argument("--function-lines", type=int, default=150)
    a = ap.parse_args(argv)
    over = []
    longest_module = longest_function = (0, "")
    for path in sorted(Path(a.root).rglob("*.py")):
        text = path.read_text(encoding="utf-8")
        n = len(text.splitlines())
        longest_module = max(longest_module, (n, str(path)))
        if n > a.module_lines:
            over.append(f"module {path}: {n} lines")
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
                length = node.end_lineno - node.lineno + 1
                where = f"{path}:{node.lineno} {node.name}"
                longest_function = max(longest_function, (length, where))
                if length > a.function_lines:
                    over.append(f"function {where}: {length} lines")
    print(f"longest module: {longest_module[1]} ({longest_module[0]} lines)")
    print(f"longest function: {longest_function[1]} ({longest_function[0]} lines)")
    for line in over:
        print("over budget:", line)
    return 1 if over else 0


if __name__ == "__main__":
    sys.exit(main())
