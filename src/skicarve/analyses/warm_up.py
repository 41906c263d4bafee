"""Compiling the kernels ahead of their first use (issue 20): :func:`warm_up`.

``skicarve warm-up`` (the command line) and ``python -m skicarve.analyses.warm_up``
(:func:`main`; also what the background build of ``backend="auto"`` runs, see
:mod:`skicarve.solvers._kernels.stamp`) compile every kernel into numba's cache and stamp
it, so that no later process waits for a compilation.
"""

from __future__ import annotations

import argparse
import logging
import sys
import time

from .._errors import InputError
from ..model.groove import GrooveSnow
from ..model.ski import Ski
from ..model.snow import LinearSnow
from ..solvers._kernels import stamp
from ..solvers.backend import kernels, numba_off
from .equilibrium import solve_equilibrium, trial_solver
from .result import Method

logger = logging.getLogger(__name__)

#: The steps of a full :func:`warm_up` (``"load"`` and one solve of each kind).
STEPS = ("load", "fe", "shooting", "groove", "groove-shooting")


def warm_up(ski: Ski, *, groove: bool = True, shooting: bool = True) -> dict[str, float]:
    """Compile every compiled kernel (the first run of an installation; afterwards they
    load from numba's cache), by solving one case of each kind of ``ski`` on the compiled
    backend: the FE equilibrium and a turn's trial (:func:`trial_solver`), multiple
    shooting (the RK45 kernel), the groove law (:mod:`skicarve.solvers._kernels.groove`,
    otherwise compiled on its first use: the equilibrium compiles its Newton loop
    ``groove_loop.groove_newton`` and with it, for the same argument types, the kernels
    the Python loop and the turn call one by one) and its multiple shooting
    (``rk45_groove`` and the groove law's signatures of the RK45 kernels).

    Returns the CPU time [s] of each step (:data:`STEPS`; ``"load"``: importing numba and
    building the kernels of :func:`skicarve.solvers._kernels.load`; ``"fe"``,
    ``"shooting"``, ``"groove"``, ``"groove-shooting"``), or an empty dict when the
    compiled kernels are not available (numba missing, ``SKICARVE_NUMBA=0``, or a failed
    build). With every step (the defaults) it stamps numba's cache
    (:func:`skicarve.solvers._kernels.stamp.mark_ready`): the kernels are ready for
    ``backend="auto"`` in every later process.

    Examples
    --------
    >>> import skicarve as sc
    >>> from skicarve.analyses.warm_up import warm_up
    >>> times = warm_up(sc.builtin_ski("example"), groove=False, shooting=False)
    >>> sorted(times) if times else ["fe", "load"]
    ['fe', 'load']
    """
    out: dict[str, float] = {}
    t = time.process_time()
    try:  # ("numba": compiled here whatever the background build does)
        if numba_off() or kernels("numba") is None:
            return out
    except InputError:
        return out
    out["load"] = time.process_time() - t
    snow = LinearSnow(1e7)
    steps = [("fe", lambda: trial_solver(ski, snow, backend="numba")(1000.0, 40.0).full().converged)]
    if shooting:
        steps.append(("shooting", lambda: _solve(ski, snow, "multiple-shooting")))
    if groove:
        steps.append(("groove", lambda: _solve(ski, GrooveSnow(1e8), "fem")))
    if groove and shooting:  # (the groove law's shooting kernels: rk45_groove, its signatures)
        steps.append(("groove-shooting", lambda: _solve(ski, GrooveSnow(1e8), "multiple-shooting")))
    for name, run in steps:
        t = time.process_time()
        run()
        out[name] = time.process_time() - t
    if groove and shooting:
        stamp.mark_ready()
    return out


def _solve(ski: Ski, snow: LinearSnow | GrooveSnow, method: Method) -> bool:
    """One equilibrium at 1000 N and 40 degrees on the compiled backend, post-processed
    (the groove law's line reaction is a kernel too): converged?"""
    res = solve_equilibrium(ski, snow, Fz=1000.0, edging_angle_deg=40.0, method=method, backend="numba")
    eq = res.full()
    if not eq.converged:
        logger.warning("warm-up: the %s case (%s) did not converge", method, type(snow).__name__)
    return bool(eq.converged)


def main(argv: list[str] | None = None) -> int:
    """``python -m skicarve.analyses.warm_up [--background]``: compile every kernel
    (:func:`warm_up` on a catalogue ski) under the build lock and stamp the cache; with
    ``--background`` (the build ``backend="auto"`` starts) without waiting for another
    build, niced, output to the log. Exit 0 when the kernels are ready (or another build
    is running, in the background), 1 when they failed to build."""
    ap = argparse.ArgumentParser(prog="python -m skicarve.analyses.warm_up", description=main.__doc__)
    ap.add_argument("--background", action="store_true", help="run as the background build")
    args = ap.parse_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s: %(message)s")

    def build() -> bool:
        times = warm_up(Ski.from_catalogue())  # (any ski: the kernels' types are the same)
        logging.getLogger(__name__).info("warm-up CPU times [s]: %s", times)
        return len(times) == len(STEPS)

    return stamp.run_build(build, wait=not args.background)


if __name__ == "__main__":
    sys.exit(main())
