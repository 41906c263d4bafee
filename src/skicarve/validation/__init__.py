"""skicarve against measurements, closed forms and the paper: :func:`validate`.

``skicarve validate`` prints what this computes. Every comparison is rerun on each
call; none of the source numbers (:mod:`skicarve.validation.sources`) is produced by
skicarve. The page docs/validation.md explains each comparison and where the model is
off.

- :mod:`~skicarve.validation.sources`: the published numbers and their citations;
- :mod:`~skicarve.validation.comparisons`: the rows against measurements and Howe's limit;
- :mod:`~skicarve.validation.torsion`: the radius against GJ/EI (when torsion matters);
- :mod:`~skicarve.validation.paper_again`: the paper study on measured snow.
"""

from __future__ import annotations

import contextlib
import importlib.util
import logging
import math
import os
import time
from collections.abc import Iterator

from ..builtin import builtin_ski
from . import comparisons, sources
from .paper_again import paper_rows
from .result import TABLES, Comparison, Validation
from .torsion import TorsionSensitivity, torsion_sensitivity

logger = logging.getLogger(__name__)


def _torsion_rows(ts: TorsionSensitivity) -> list[Comparison]:
    change = ts.change()
    el = ts.elasticity()
    rows = []
    for i, phi in enumerate(ts.angles_deg):
        for j, k in enumerate(ts.ks):
            rows.append(
                Comparison(
                    "torsion",
                    f"torsion_{phi:g}_{k:.2g}",
                    f"change of r for GJ 0.5x -> 50x, φ = {phi:g}°, k = {k:.2g} N/m³",
                    "-",
                    None,
                    "GJ 'hardly matters' (no number)",
                    sources.KAPS_2001,
                    float(change[i, j]),
                    "qualitative",
                    f"{ts.ski_name}, GJ/EI = {ts.gj_over_ei[0]:.2g} to {ts.gj_over_ei[-1]:.2g}, apex load "
                    f"{ts.loads[i]:.0f} N ({ts.mass:g} kg on {ts.slope_deg:g}°), linear law",
                    f"d ln r / d ln GJ = {el[i, j]:+.3f} at the ski's own GJ: a 20 % change of GJ changes r "
                    f"by {100 * abs(el[i, j]) * math.log(1.2):.1f} %",
                )
            )
    return rows


@contextlib.contextmanager
def compile_clock() -> Iterator[list[float]]:
    """Measure the seconds numba spends compiling inside the block (the first run after
    installing compiles the kernels; later runs load them from numba's cache, which is
    not counted).

    Yields a list that holds, after the block, one float: the wall time [s] between the
    start and end of numba's outermost ``numba:compile`` events (nested compilations
    counted once), 0.0 when nothing compiled. It stays empty when the compiled kernels
    are not in use (numba not installed, or ``SKICARVE_NUMBA=0``): then nothing compiles.

    Examples
    --------
    >>> with compile_clock() as compiled:
    ...     pass
    >>> compiled in ([], [0.0])
    True
    """
    out: list[float] = []
    if os.environ.get("SKICARVE_NUMBA", "").strip() == "0" or importlib.util.find_spec("numba") is None:
        yield out
        return
    from numba.core import event

    timer = event.TimingListener()
    with event.install_listener("numba:compile", timer):
        yield out
    out.append(timer.duration if timer.done else 0.0)


def validate(*, quick: bool = False) -> Validation:
    """Rerun every comparison of skicarve with measurements, closed forms and the paper.

    Parameters
    ----------
    quick : bool
        Leave out the paper study under the groove law (about 0.3 s of CPU with the
        compiled kernels, measured 2026-12-21).

    Returns
    -------
    Validation
        One :class:`Comparison` per row (``rows``), grouped in the tables of
        :data:`TABLES`, and the GJ sweep behind the torsion rows (``torsion``).
        A comparison whose case has no converged solution has ``skicarve_value``
        None and the reason in its assumptions.

    Examples
    --------
    >>> import skicarve as sc
    >>> v = sc.validate(quick=True)  # doctest: +SKIP
    >>> row = v.row("howe_rigid_45")  # doctest: +SKIP
    >>> print(f"{row.source_value:.2f} m, skicarve {row.skicarve_value:.2f} m")  # doctest: +SKIP
    11.17 m, skicarve 11.20 m
    """
    t0 = time.perf_counter()
    with compile_clock() as compiled:
        rows, ts = _compute(quick)
    return Validation(tuple(rows), ts, time.perf_counter() - t0, compiled[0] if compiled else None)


def _compute(quick: bool) -> tuple[list[Comparison], TorsionSensitivity]:
    ski_a = builtin_ski("A")
    rows: list[Comparison] = []
    steps = [
        ("Howe's rigid limit", lambda: comparisons.howe_rows(ski_a)),
        ("edge pressure of a long turn", comparisons.pressure_rows),
        ("depth of the afterbody", comparisons.groove_rows),
        ("slalom", comparisons.slalom_rows),
        ("radius against snow hardness", lambda: comparisons.trend_rows(ski_a)),
    ]
    for what, step in steps:
        t1 = time.perf_counter()
        rows += step()
        logger.info("%s: %.2f s", what, time.perf_counter() - t1)
    t1 = time.perf_counter()
    rows += paper_rows({n: builtin_ski(n) for n in "AB"}, quick=quick)
    logger.info("paper study again: %.2f s", time.perf_counter() - t1)
    t1 = time.perf_counter()
    ts = torsion_sensitivity(ski_a)
    rows += _torsion_rows(ts)
    logger.info("torsion sensitivity: %.2f s", time.perf_counter() - t1)
    order = list(TABLES)
    rows.sort(key=lambda r: order.index(r.table))
    return rows, ts


__all__ = [
    "TABLES",
    "Comparison",
    "TorsionSensitivity",
    "Validation",
    "comparisons",
    "compile_clock",
    "sources",
    "torsion_sensitivity",
    "validate",
]
