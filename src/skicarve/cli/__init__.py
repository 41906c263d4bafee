"""The ``skicarve`` command line.

Exit codes (the same for every command):

====  ===========================================================================
0     success
2     bad input: one line on stderr naming the flag or file field and the range
3     a solver or turn did not converge (the reason on stderr)
4     no carved turn is possible (with the limiting speed where known)
5     partial result: a sweep stopped early; its finished rows are valid
130   interrupted (Ctrl-C); a sweep, limit or diagram keeps its finished rows
====  ===========================================================================

A closed stdout (``skicarve ... | head``) ends the command quietly with 0.

Every command is a module with a ``register(subparsers)`` function; to add one,
write it and list it in :data:`REGISTRY` (``COMMANDS`` gives the register functions).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
from collections.abc import Callable
from typing import Any

from .. import __version__
from .._errors import InputError, NoCarvedTurnError
from ._common import (
    EXIT_INPUT,
    EXIT_INTERRUPTED,
    EXIT_NO_TURN,
    EXIT_NOT_CONVERGED,
    EXIT_OK,
    EXIT_PARTIAL,
    Parser,
    fix_negative_numbers,
    stderr_line,
    value_options,
)

#: The subcommands, in the order of ``skicarve --help``: the command's name, its module
#: and the module's ``register(subparsers)`` function. A command's module is imported only
#: when the command runs (or for ``skicarve --help``), so that a command does not pay for
#: importing every other command's dependencies (issue 20).
REGISTRY: list[tuple[str, str, str]] = [
    ("solve", "_solve", "register"),
    ("turn", "_turns", "register_turn"),
    ("paper", "_paper", "register"),
    ("limit", "_turns", "register_limit"),
    ("diagram", "_turns", "register_diagram"),
    ("sweep", "_sweep", "register"),
    ("layup", "_stiffness", "register_layup"),
    ("fit-ei", "_stiffness", "register_fit_ei"),
    ("simulate", "_simulate", "register"),
    ("validate", "_validate", "register"),
    ("ski", "_ski", "register"),
    ("compare", "_compare", "register"),
    ("design", "_design", "register"),
    ("explore", "_explore", "register"),
    ("warm-up", "_warm_up", "register"),
]

#: Names this package re-exports from its modules (imported on first access).
_LAZY = {
    "MAX_CELLS": "_common",
    "print_table": "_common",
    "add_snow_args": "_snow_ski",
    "describe_snow": "_snow_ski",
    "resolve_ski": "_snow_ski",
    "snow_from_args": "_snow_ski",
    "KERNEL_LOAD_S": "_turns",
    "TURN_SAVING_S": "_turns",
    "_prefer_kernels": "_turns",
    "parse_angles": "_turns",
    "parse_speeds": "_turns",
}


def _register_function(module: str, name: str) -> Callable:
    return getattr(importlib.import_module(f"{__name__}.{module}"), name)


def __getattr__(name: str) -> Any:
    # COMMANDS (every command's register function) imports every command module
    if name == "COMMANDS":
        return [_register_function(m, f) for _, m, f in REGISTRY]
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{mod}"), name)
    globals()[name] = value
    return value


def _command_of(argv: list[str]) -> str | None:
    """The subcommand named in ``argv`` (the first word that is not an option: the
    top-level options take no values), or None."""
    for a in argv:
        if not a.startswith("-"):
            return a
    return None


def build_parser(command: str | None = None) -> argparse.ArgumentParser:
    """The ``skicarve`` argument parser with every subcommand, or with only ``command``
    when that is one of them (what :func:`main` parses a command line with: it imports
    only that command's module)."""
    p = Parser(
        prog="skicarve",
        description="Ski-snow interaction in carved turns (Kaps, Mössner, Nachbauer & Stenberg 2001).",
        epilog="exit codes: 0 ok, 2 bad input, 3 not converged, 4 no carved turn, "
        "5 partial result (a sweep stopped early), 130 interrupted",
    )
    p.add_argument("--version", action="version", version=f"skicarve {__version__}")
    p.add_argument("-v", "--verbose", action="store_true", help="log solver progress")
    sub = p.add_subparsers(dest="command", parser_class=Parser)
    known = {name for name, _, _ in REGISTRY}
    for name, module, fn in REGISTRY:
        if command not in known or name == command:
            _register_function(module, fn)(sub)
    return p


def _quiet_stdout() -> None:
    """After a closed pipe: point stdout at /dev/null so that the exit flush is silent."""
    try:
        fd = os.open(os.devnull, os.O_WRONLY)
        os.dup2(fd, sys.stdout.fileno())
        os.close(fd)
    except (OSError, ValueError):
        pass


def _run(args) -> int:
    try:
        rc = args.func(args)
        sys.stdout.flush()
        return rc
    except InputError as exc:
        flag = getattr(args, "flags", {}).get(exc.field, exc.field)
        stderr_line(f"skicarve: error: {flag}: {exc.detail}")
        return EXIT_INPUT
    except NoCarvedTurnError as exc:
        stderr_line(f"skicarve: no carved turn: {exc}")
        return EXIT_NO_TURN
    except BrokenPipeError:
        raise
    except OSError as exc:  # a file that cannot be read or written after the checks (disk full, ...)
        where = f" {exc.filename}" if exc.filename else ""
        stderr_line(f"skicarve: error:{where}: {exc.strerror or exc}")
        return EXIT_INPUT


def main(argv: list[str] | None = None) -> int:
    """Run the command line; returns the exit code."""
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_command_of(argv))
    try:
        args = parser.parse_args(fix_negative_numbers(argv, value_options(parser)))
    except SystemExit as exc:  # argparse: --help, --version or a usage error
        return int(exc.code or 0)
    if args.command is None:
        parser.print_help()
        return EXIT_INPUT
    logging.basicConfig(
        level=logging.INFO if args.verbose else logging.ERROR, format="%(levelname)s %(name)s: %(message)s"
    )
    logging.captureWarnings(True)  # RuntimeWarnings etc. only with -v, never before an error
    try:
        return _run(args)
    except KeyboardInterrupt:
        stderr_line(f"skicarve: interrupted ({args.command})")
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # stdout closed by the reader (| head): end quietly, as Unix tools do
        _quiet_stdout()
        return EXIT_OK
    finally:
        logging.captureWarnings(False)


__all__ = [
    "COMMANDS",
    "REGISTRY",
    "EXIT_INPUT",
    "EXIT_INTERRUPTED",
    "EXIT_NOT_CONVERGED",
    "EXIT_NO_TURN",
    "EXIT_OK",
    "EXIT_PARTIAL",
    "KERNEL_LOAD_S",
    "MAX_CELLS",
    "TURN_SAVING_S",
    "add_snow_args",
    "build_parser",
    "describe_snow",
    "main",
    "parse_angles",
    "parse_speeds",
    "print_table",
    "resolve_ski",
    "snow_from_args",
    "_prefer_kernels",
]
