"""Functions and modules of ``src/skicarve`` past the size limits of issue 13.

The project's style (``HELPERS``/issue 13, "Done when"): no function over ~80 lines, no
module over ~500. This script scans the source with :mod:`ast` and prints, sorted
longest first,

- every function or method whose body spans more than ``--function-lines`` lines
  (default 80), counted from the ``def`` line (decorators excluded) to its last line,
  minus the lines of its docstring;
- every module with more than ``--module-lines`` lines (default 500), all lines counted.

Prints only (exit 0 whatever it finds): the limits are a review aid, not a test, while
modules are being split.

Run: ``python scripts/size_report.py [--root src/skicarve] [--function-lines 80]
[--module-lines 500]``
"""

from __future__ import annotations

import argparse
import ast
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent / "src" / "skicarve"


def docstring_lines(node: ast.AST) -> int:
    """Lines taken by the docstring of ``node`` (0 if it has none)."""
    body = getattr(node, "body", None)
    if not body:
        return 0
    first = body[0]
    if (
        isinstance(first, ast.Expr)
        and isinstance(first.value, ast.Constant)
        and isinstance(first.value.value, str)
    ):
        return (first.end_lineno or first.lineno) - first.lineno + 1
    return 0


def function_sizes(path: Path) -> list[tuple[int, str]]:
    """``(code lines, qualified name)`` of every function in the module at ``path``."""
    tree = ast.parse(path.read_text(encoding="utf-8"), filename=str(path))
    out: list[tuple[int, str]] = []

    def visit(node: ast.AST, prefix: str) -> None:
        for child in ast.iter_child_nodes(node):
            if isinstance(child, (ast.FunctionDef, ast.AsyncFunctionDef)):
                name = f"{prefix}{child.name}"
                span = (child.end_lineno or child.lineno) - child.lineno + 1
                out.append((span - docstring_lines(child), name))
                visit(child, f"{name}.")
            elif isinstance(child, ast.ClassDef):
                visit(child, f"{prefix}{child.name}.")
            else:
                visit(child, prefix)

    visit(tree, "")
    return out


def scan(root: Path, function_lines: int, module_lines: int) -> tuple[list, list]:
    """The functions and modules under ``root`` past the limits, longest first."""
    functions, modules = [], []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root.parent).as_posix()
        n_lines = len(path.read_text(encoding="utf-8").splitlines())
        if n_lines > module_lines:
            modules.append((n_lines, rel))
        for n, name in function_sizes(path):
            if n > function_lines:
                functions.append((n, f"{rel}:{name}"))
    functions.sort(key=lambda t: (-t[0], t[1]))
    modules.sort(key=lambda t: (-t[0], t[1]))
    return functions, modules


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--root", type=Path, default=ROOT, help="package folder to scan")
    ap.add_argument("--function-lines", type=int, default=80, help="limit on a function's code lines")
    ap.add_argument("--module-lines", type=int, default=500, help="limit on a module's lines")
    args = ap.parse_args()
    functions, modules = scan(args.root, args.function_lines, args.module_lines)
    print(f"functions over {args.function_lines} code lines (docstring excluded): {len(functions)}")
    for n, name in functions:
        print(f"  {n:5d}  {name}")
    print(f"modules over {args.module_lines} lines: {len(modules)}")
    for n, rel in modules:
        print(f"  {n:5d}  {rel}")


if __name__ == "__main__":
    main()
