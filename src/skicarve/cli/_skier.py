"""The skier's flags shared by ``skicarve turn``, ``limit`` and ``diagram`` (SKI, --mass,
--speed, --slope, --traverse, --angulation), their checks, the choice of backend by the
number of turns a command computes, and the small cells and partial-output phrase the
three share."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from .._errors import InputError
from ..analyses.groove_balance import reintegration_note
from ..solvers.backend import Backend, preferred
from ._common import check_cells, check_range, fmt_num, integer, number, parse_span, stderr_line
from ._snow_ski import SNOW_FLAGS

FLAGS = {
    **SNOW_FLAGS,
    "mass": "--mass",
    "speed": "--speed",
    "slope_deg": "--slope",
    "traverse_deg": "--traverse",
    "angulation_deg": "--angulation",
    "speeds": "--speeds",
    "n_elements": "--n-elements",
}

#: Loading the compiled kernels costs ~0.7 s per process; they save ~7 ms per carved turn
#: (benchmarks/bench_turn_paper.py with and without them), so commands use them only for
#: more than KERNEL_LOAD_S / TURN_SAVING_S turns (unless SKICARVE_NUMBA says otherwise).
KERNEL_LOAD_S = 0.7
TURN_SAVING_S = 0.007


def _prefer_kernels(n_turns: int) -> Backend:
    """The backend of a command: the compiled kernels if its ``n_turns`` carved turns repay
    loading them (or ``SKICARVE_NUMBA=1`` asks for them), else the numpy code."""
    return preferred(n_turns * TURN_SAVING_S > KERNEL_LOAD_S)


#: Loading the kernels from numba's cache takes ~0.5-1.5 s; a load still running after
#: this many seconds is compiling them, and :func:`ready_kernels` says so.
WAIT_NOTICE_S = 3.0
#: What :func:`ready_kernels` says.
COMPILING = (
    "skicarve: compiling the kernels (about a minute, once per installation; "
    "'skicarve warm-up' builds them ahead) ..."
)
FAILED = (
    "skicarve: the background build of the compiled kernels failed: the numpy code runs; "
    "'skicarve warm-up' builds them and shows why"
)
BUILDING = (
    "skicarve: the compiled kernels are being built in the background (about a minute, once per "
    "installation; 'skicarve warm-up' builds them ahead): the numpy code runs meanwhile"
)


def ready_kernels(backend: Backend, notice_s: float = WAIT_NOTICE_S) -> str | None:
    """Load the compiled kernels for ``backend`` now, before a command starts its clock
    (a diagram's time is then its cells' alone), with one line on stderr when that waits
    for a compilation (:data:`COMPILING`, once the load has taken ``notice_s`` [s]) or
    when ``"auto"`` runs the numpy code while the kernels are built in the background
    (:data:`BUILDING`) or because that build failed (:data:`FAILED`). Returns the line
    said, or None."""
    import importlib.util
    import threading

    from ..solvers._kernels import stamp
    from ..solvers.backend import kernels, numba_off

    if backend == "numpy" or (backend == "auto" and numba_off()) or importlib.util.find_spec("numba") is None:
        return None
    folder = stamp.cache_dir()
    if backend == "auto" and folder is not None and stamp.background_enabled() and not stamp.is_ready(folder):
        if kernels(backend) is not None:  # (the build finished just now)
            return None
        failed = stamp._read(folder / stamp.FAILED) == stamp.build_key()
        line = FAILED if failed else BUILDING
        stderr_line(line)
        return line
    said: list[str] = []

    def notice() -> None:
        said.append(COMPILING)
        stderr_line(COMPILING)

    timer = threading.Timer(notice_s, notice)
    timer.daemon = True
    timer.start()
    try:
        kernels(backend)
    finally:
        timer.cancel()
    return said[0] if said else None


def _add_skier_args(p, *, speed: bool, traverse: str, traverse_help: str) -> None:
    """SKI, --mass, [--speed], --slope, --traverse, --angulation, --n-elements (turn, limit,
    diagram)."""
    p.add_argument("ski", metavar="SKI", help="ski file (.toml, or .csv of stations) or a built-in name")
    p.add_argument("--mass", type=number, required=True, help="skier mass [kg], (0, 300]")
    if speed:
        p.add_argument("--speed", type=number, required=True, help="speed [m/s], (0, 60]")
    p.add_argument("--slope", type=number, required=True, help="slope [deg], 0 to 60")
    p.add_argument("--traverse", default=traverse, help=traverse_help)
    p.add_argument("--angulation", type=number, default=0.0, help="angulation [deg], 0 to 60 (default 0)")
    p.add_argument(
        "--n-elements",
        type=integer,
        default=200,
        help="finite elements of each equilibrium, 10 to 100000 (default 200)",
    )


def _check_skier(args) -> None:
    """The ranges of carved_turn, checked before the ski is loaded (same units)."""
    check_range("--mass", args.mass, 0.0, 300.0, "kg", lo_open=True)
    if getattr(args, "speed", None) is not None:
        check_range("--speed", args.speed, 0.0, 60.0, "m/s", lo_open=True)
    check_range("--slope", args.slope, 0.0, 60.0, "deg")
    check_range("--angulation", args.angulation, 0.0, 60.0, "deg")
    n = getattr(args, "n_elements", None)
    if n is not None and not 10 <= n <= 100_000:  # (solve's range and words)
        raise InputError("--n-elements", f"expected [10, 100000], got {n}")


def parse_angles(text: str, *, force: bool = True) -> list[float]:
    """``90`` or ``start:stop:step`` (inclusive) in degrees, within [0, 180]."""
    span = parse_span("--traverse", text, 0.0, 180.0, "deg")
    check_cells("--traverse", span.n, force, "traverse angles")
    return span.values()


def _ratio(v: float | None, width: int = 6) -> str:
    """A margin as a fixed-width cell; "-" without its criterion."""
    return f"{'-':>{width}}" if v is None else fmt_num(v, f">{width}.2f")


def _keep_partial(path: Path | None, write: Callable[[Path], object]) -> str:
    """Write the partial results with ``write(path)`` if an output was asked for; the
    phrase that says where."""
    if path is None:
        return "no output file was asked for (the finished rows are on stdout)"
    write(path)
    return f"partial results in {path}"


def turn_reintegration_note(t, mass: float) -> str | None:
    """``solve``'s warning sentence when the final equilibrium of the turn ``t`` misses
    its load by more than 1 % re-integrated independently (the groove law), else None
    (``mass``: the ski's [kg])."""
    eq = t.equilibrium
    return reintegration_note(eq.reintegrated_force_residual, eq.Fz, mass)


def reintegration_warning(labelled_turns, total: int, what: str, n_elements: int, mass: float) -> str | None:
    """One stderr line for the converged turns of ``labelled_turns`` (``(traverse [°],
    Turn or None)`` pairs, ``total`` of them asked for) whose final equilibrium misses
    its load by more than 1 % re-integrated independently (the groove law without
    spring-back: :func:`~skicarve.analyses.groove_balance.reintegration_note`): how many,
    the first one's angle and its sentence; None when none does. ``what`` names the
    results ("turns", "carving limits' turns")."""
    missed = []
    for b, t in labelled_turns:
        if t is None or not t.converged:
            continue
        note = turn_reintegration_note(t, mass)
        if note is not None:
            missed.append((b, note))
    if not missed:
        return None
    return (
        f"skicarve: warning: {len(missed)} of {total} {what} (first at {missed[0][0]:g}°): "
        f"{missed[0][1]} (--n-elements; now {n_elements})"
    )
