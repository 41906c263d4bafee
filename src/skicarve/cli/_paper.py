"""``skicarve paper``: the paper's study of ski A and ski B."""

from __future__ import annotations

import contextlib
import os
import shutil
import sys
import tempfile
from pathlib import Path

from .._errors import bound
from ..model.snow import K_RANGE
from ._common import (
    EXIT_INTERRUPTED,
    EXIT_NOT_CONVERGED,
    check_output,
    check_range,
    number,
    sigint_ignored,
    stderr_line,
)
from ._skier import _prefer_kernels
from ._snow_ski import check_input_file, resolve_ski

FLAGS = {"k": "--k", "yield_pressure": "--yield-pressure", "ski": "--ski"}


def register(sub) -> None:
    pp = sub.add_parser("paper", help="reproduce the paper's study of ski A and ski B")
    pp.add_argument(
        "--out",
        default="skicarve-paper",
        help="output folder (default %(default)s; its parent folder must exist)",
    )
    pp.add_argument(
        "--k",
        type=number,
        default=None,
        help=f"snow stiffness [N/m³], {bound(K_RANGE[0])} to {bound(K_RANGE[1])} "
        "(default: the calibrated value)",
    )
    pp.add_argument(
        "--ski",
        action="append",
        default=None,
        help="ski to study (repeatable; built-in name, .toml or .csv of stations; default A and B)",
    )
    pp.add_argument(
        "--yield-pressure",
        type=number,
        default=40.0,
        metavar="KPA",
        help="yield pressure for the carve-or-skid check [kPa], in (0, 1e6] (default %(default)g, "
        "the paper's soft snow)",
    )
    pp.add_argument("--no-yield-check", action="store_true", help="skip the yield check and Fig. 14")
    pp.set_defaults(func=cmd_paper, flags=FLAGS)


def _merge_into(src: Path, dst: Path) -> None:
    """Move every file of ``src`` into ``dst`` (each by one rename), then remove ``src``."""
    dst.mkdir(exist_ok=True)
    for root, _dirs, files in os.walk(src):
        rel = Path(root).relative_to(src)
        (dst / rel).mkdir(parents=True, exist_ok=True)
        for f in files:
            os.replace(Path(root) / f, dst / rel / f)
    shutil.rmtree(src, ignore_errors=True)


def cmd_paper(args) -> int:
    import matplotlib

    matplotlib.use("Agg")  # files only: the CLI chooses the backend, the library never does
    from ..paper import run_study, tables
    from ..paper.report import reproduce_command, write_files

    check_range("--k", args.k, *K_RANGE, "N/m³")
    py = None
    if not args.no_yield_check:
        check_range("--yield-pressure", args.yield_pressure, 0.0, 1e6, "kPa", lo_open=True)
        py = args.yield_pressure * 1e3
    out = check_output(
        "--out", args.out, folder=True, inputs=[("--ski", s) for s in (args.ski or []) if Path(s).exists()]
    )
    names = args.ski or ["A", "B"]
    for s in names:
        if Path(s).suffix.lower() == ".toml":
            check_input_file("--ski", s)
    skis = [resolve_ski(s, "--ski") for s in names]
    backend = _prefer_kernels(7 * len(skis))  # schuss and 6 turns per ski (the figures take the time)
    # the study writes into a hidden folder beside --out, moved in when it is complete:
    # an interrupted or failed run leaves --out as it was
    parent = out if out.is_dir() else out.parent
    tmp = Path(tempfile.mkdtemp(dir=parent, prefix=f".{out.name or 'paper'}.partial-"))
    steps = [0]

    def prog(msg):
        steps[0] += 1
        print(f"  {msg}", file=sys.stderr, flush=True)

    try:
        # compute, then write the files (their provenance names --out, not the hidden folder)
        study = run_study(skis, None, k=args.k, yield_pressure=py, progress=prog, backend=backend)
        write_files(study, tmp, tables(study), command=reproduce_command(study, out, names), progress=prog)
    except KeyboardInterrupt:
        shutil.rmtree(tmp, ignore_errors=True)
        stderr_line(
            f"skicarve: interrupted after {steps[0]} steps of the paper study; nothing "
            f"written to {out} (it is as it was)"
        )
        return EXIT_INTERRUPTED
    except BaseException:
        with contextlib.suppress(OSError):
            shutil.rmtree(tmp, ignore_errors=True)
        raise
    with sigint_ignored():
        _merge_into(tmp, out)
    print(study.text_report)
    print(f"\nwritten to {out.resolve()}/ (report.html, tables, figures)")
    if not study.all_converged:
        stderr_line("skicarve: some cases of the study did not converge (see the report)")
        return EXIT_NOT_CONVERGED
    return 0
