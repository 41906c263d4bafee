"""``skicarve sweep``: run a study file (docs/sweeps.md) serially or on Dask."""

from __future__ import annotations

import importlib.util
import os
import sys
import time

from .._errors import InputError, short
from ..analyses.scheduler import EXTRA_HINT
from ..studies import MAX_CELLS, load_study, sweep
from ..studies._engine import RunInfo, check_scheduler, plan
from ._common import EXIT_INTERRUPTED, EXIT_OK, check_output, integer, stderr_line
from ._snow_ski import check_input_file

#: ``--scheduler auto`` runs a LocalCluster from this many cells on (when Dask is installed
#: and there are two cores or more): below it, starting the workers (~2-4 s) costs more
#: than it saves.
AUTO_LOCAL_CELLS = 400

# "sweep" (the library's name for the run itself: a missing xarray) is not mapped to STUDY:
# that error is about the installation, not the study file
FLAGS = {"study": "STUDY", "scheduler": "--scheduler", "out": "--out"}


def register(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a study file: a sweep over skis, snows and conditions (NetCDF/Zarr results)",
        description="Run a study file (TOML: compute = turn | equilibrium | limit, and [axes]); "
        "the results are an xarray Dataset saved as NetCDF (.nc) or Zarr (.zarr). Finished tasks "
        "are kept in OUT.parts/ as they complete: rerunning an interrupted study resumes it. "
        "See docs/sweeps.md.",
    )
    p.add_argument("study", metavar="STUDY", help="study file (TOML)")
    p.add_argument("--out", required=True, help="results file: .nc (NetCDF 3) or .zarr (needs zarr)")
    p.add_argument(
        "--scheduler",
        default="auto",
        help="serial (this process), local (a Dask LocalCluster, one worker process per core), "
        "the address of a Dask scheduler (tcp://host:8786), or auto (default: local from "
        f"{AUTO_LOCAL_CELLS} cells on when Dask is installed, else serial)",
    )
    p.add_argument(
        "--workers", type=integer, default=None, help="worker processes of --scheduler local (default: cores)"
    )
    p.add_argument("--force", action="store_true", help=f"run a study of more than {MAX_CELLS:,} cells")
    p.add_argument("--keep-parts", action="store_true", help="keep OUT.parts/ after the results are written")
    p.add_argument(
        "--dry-run", action="store_true", help="check the study and print its size; compute nothing"
    )
    p.add_argument(
        "--progress",
        action="store_true",
        help="progress lines on stderr even when it is not a terminal (a bar on a terminal is the default)",
    )
    p.add_argument("--quiet", action="store_true", help="no progress bar and no summary")
    p.set_defaults(func=cmd_sweep, flags=FLAGS)


def _scheduler(text: str, n_cells: int, n_tasks: int) -> str:
    if text != "auto":
        return check_scheduler(text)
    cores = os.cpu_count() or 1
    if importlib.util.find_spec("distributed") and cores > 1 and n_cells >= AUTO_LOCAL_CELLS and n_tasks > 1:
        return "local"
    return "serial"


def _check_reachable(scheduler: str) -> None:
    """What a run would find first, for ``--dry-run``: ``local`` needs Dask installed, an
    address must answer (within the run's connection timeout; the client is closed
    again). An InputError naming ``scheduler`` (``--scheduler``) otherwise."""
    from ..analyses.scheduler import _need_extra, open_client

    if scheduler == "local":
        _need_extra("distributed")
    elif scheduler != "serial":
        with open_client(scheduler):
            pass


class _Bar:
    """The tqdm bar, made at the first progress call (when the total is known)."""

    bar = None

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None


def _progress(args):
    """tqdm on a terminal (cells, rate, time left), plain lines with --progress, else nothing."""
    if args.quiet:
        return None, None
    if sys.stderr.isatty():
        try:
            from tqdm import tqdm  # type: ignore[import-untyped]
        except ImportError:
            tqdm = None
        if tqdm is not None:
            holder = _Bar()

            def update(done, total):
                if holder.bar is None:  # the first call: the cells loaded from an earlier run
                    holder.bar = tqdm(
                        total=total, initial=done, unit="cell", file=sys.stderr, dynamic_ncols=True
                    )
                else:
                    holder.bar.update(done - holder.bar.n)

            return update, holder
    if args.progress or sys.stderr.isatty():
        last = [0.0]

        def lines(done, total):
            now = time.monotonic()
            if done == total or now - last[0] >= 2.0:
                last[0] = now
                print(f"  progress: {done}/{total} cells", file=sys.stderr, flush=True)

        return lines, None
    return None, None


def _quiet_dask() -> None:
    """Dask logs at INFO on stderr (its own handlers, in every worker too): only errors,
    unless ``skicarve -v``."""
    import logging

    os.environ.setdefault("DASK_LOGGING__DISTRIBUTED", "error")  # the workers, started later
    logging.getLogger("distributed").setLevel(logging.ERROR)


def cmd_sweep(args) -> int:
    t0 = time.perf_counter()  # the summary's time: the command's, imports and worker start-up included
    path = check_input_file("STUDY", args.study)
    study = load_study(path)
    out = args.out
    if not out.lower().endswith((".nc", ".zarr")):
        raise InputError("--out", f"expected a .nc or .zarr file, got {short(out, 60)}")
    check_output("--out", out, inputs=[("STUDY", path)], folder=out.lower().endswith(".zarr"))
    if args.workers is not None and not 1 <= args.workers <= 4096:
        raise InputError("--workers", f"expected 1 to 4096, got {args.workers}")
    n = study.n_cells
    if n > MAX_CELLS and not args.force:
        raise InputError(
            "STUDY", f"{n:,} cells exceed the maximum {MAX_CELLS:,}; use --force to run it anyway"
        )
    tasks = plan(study)
    scheduler = _scheduler(args.scheduler, n, len(tasks))
    if args.dry_run:
        _check_reachable(scheduler)
        print(
            f"{study!r}: {len(tasks):,} tasks of {study.lines_per_task} line(s) along "
            f"{study.inner or 'one cell'}; scheduler {scheduler}"
        )
        if importlib.util.find_spec("xarray") is None:  # a study may be checked where it is not run
            stderr_line(
                "skicarve: note: the run itself needs the sweep extra (xarray is not installed): "
                + EXTRA_HINT
            )
        return EXIT_OK
    if scheduler != "serial" and not args.verbose:
        _quiet_dask()
    update, bar = _progress(args)
    info = RunInfo()
    try:
        ds = sweep(
            study,
            scheduler=scheduler,
            out=out,
            force=args.force,
            progress=update,
            n_workers=args.workers,
            keep_parts=args.keep_parts,
            info=info,
        )
    except KeyboardInterrupt:
        if bar is not None:
            bar.close()
        stderr_line(
            f"skicarve: interrupted (sweep): the finished tasks are kept in {short(out, 60)}.parts/; "
            "rerun the same command to resume"
        )
        return EXIT_INTERRUPTED
    finally:
        if bar is not None:
            bar.close()
    if not args.quiet:
        counts = _status_counts(ds, study.compute)
        loaded = f" ({info.cells_loaded:,} from an earlier run)" if info.cells_loaded else ""
        took = time.perf_counter() - t0
        print(f"{n:,} cells{loaded} in {took:.1f} s on {scheduler}: {counts}; saved to {out}")
    return EXIT_OK


def _status_counts(ds, compute) -> str:
    """The cells per status, in the words the other commands use ("528 converged, 96 no
    carved turn (skiing equation)")."""
    import numpy as np

    from ..analyses.sweep import cell_status_text

    names = cell_status_text(compute)
    vals, cnt = np.unique(ds["status"].values, return_counts=True)
    return ", ".join(f"{c:,} {names.get(int(v), f'status {v}')}" for v, c in zip(vals, cnt, strict=True))
