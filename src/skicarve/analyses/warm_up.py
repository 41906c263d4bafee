"""Compiling the kernels ahead of their first use (issue 20): :func:`warm_up`."""

from __future__ import annotations

import time

from ..model.groove import GrooveSnow
from ..model.ski import Ski
from ..model.snow import LinearSnow
from ..solvers.backend import kernels
from .equilibrium import solve_equilibrium, trial_solver


def warm_up(ski: Ski, *, groove: bool = True, shooting: bool = True) -> dict[str, float]:
    """Compile every compiled kernel (the first run of an installation; afterwards they
    load from numba's cache), by solving one case of each kind of ``ski`` on the compiled
    backend: the FE equilibrium and a turn's trial (:func:`trial_solver`), multiple
    shooting (the RK45 kernel) and the groove law (:mod:`skicarve.solvers._kernels.groove`,
    otherwise compiled on its first use).

    Returns the CPU time [s] of each step (``"load"``: importing numba and building the
    kernels of :func:`skicarve.solvers._kernels.load`; ``"fe"``, ``"shooting"``,
    ``"groove"``), or an empty dict when the compiled kernels are not available.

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
    if kernels("auto") is None:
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
    return out
