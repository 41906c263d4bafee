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


def warm_up(ski: Ski, *, groove: bool = True, shooting: bool = True) -> dict[str, float]:
    """Compile every compiled kernel (the first run of an installation; afterwards they
    load from numba's cache), by solving one case of each kind of ``ski`` on the compiled
    backend: the FE equilibrium and a turn's trial (:func:`trial_solver`), multiple
    shooting (the RK45 kernel) and the groove law (:mod:`skicarve.solvers._kernels.groove`,
    otherwise compiled on its first use).

    Returns the CPU time [s] of each step (``"load"``: importing numba and building the
    kernels of :func:`skicarve.solvers._kernels.load`; ``"fe"``, ``"shooting"``,
    ``"groove"``), or an empty dict when the compiled kernels are not available (numba
    missing, ``SKICARVE_NUMBA=0``, or a failed build). With every step (the defaults) it
    stamps numba's cache (:func:`skicarve.solvers._kernels.stamp.mark_ready`): the
    kernels are ready for ``backend="auto"`` in every later process.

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
        steps.append(
            (
                "shooting",
                lambda: (
                    solve_equilibrium(
                        ski,
                        snow,
                        Fz=1000.0,
                        edging_angle_deg=40.0,
                        method="multiple-shooting",
                        backend="numba",
                    ).converged
                ),
            )
        )
    if groove:
        steps.append(
            (
                "groove",
                lambda: (
                    solve_equilibrium(
                        ski, GrooveSnow(1e8), Fz=1000.0, edging_angle_deg=40.0, backend="numba"
                    ).converged
                ),
            )
        )
    for name, run in steps:
        t = time.process_time()
        run()
        out[name] = time.process_time() - t
    if groove and shooting:
        stamp.mark_ready()
    return out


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
        return len(times) == 4

    return stamp.run_build(build, wait=not args.background)


if __name__ == "__main__":
    sys.exit(main())
