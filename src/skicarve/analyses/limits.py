"""Will it carve or skid? Carving limits and the carving diagram.

The paper computes the pressure under the ski to know whether the snow holds
(Section 1 and the discussion of [1]_): where it exceeds the snow's yield
pressure p_y, the turn cannot be purely carved and the ski skids. The lateral
criterion (:mod:`skicarve.analyses.skid`, after Mössner et al. 2013 [2]_) asks
whether the groove wall beside the edge holds the lateral force. This module
turns both checks into the two answers a designer or a coach asks for:

* :func:`carving_limit`: the highest speed at which the equilibrium carved turn
  (:func:`skicarve.carved_turn`) keeps ``max k e ≤ p_y`` and ``L ≤ C``, and what
  limits it (the yield of the snow, the shear of the groove wall, the skiing
  equation, or the equilibrium itself);
* :func:`carving_diagram`: the maximum pressure over speed and traverse angle,
  with the yield contour and the regions without a carved turn
  (:mod:`skicarve.analyses.diagram`).

By topic: this module holds :func:`carving_limit` (its checks and its setup), with the
result :class:`CarvingLimit` and the table :data:`LIMITS` in
:mod:`~skicarve.analyses.limits_result` and the search's named steps (the scan, Brent's
method on the crossing, the bisection of the end of carving) in
:mod:`~skicarve.analyses.limits_search`; all importable from here under their old names.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
.. [2] M. Mössner et al., "Measurement of mechanical properties of snow for
   simulation of skiing", Journal of Glaciology 59 (2013).
"""

from __future__ import annotations

import math

import numpy as np

from .._errors import InputError
from ..model import dynamics
from ..model.ski import Ski
from ..model.snow import SnowLaw
from ..solvers.backend import Backend, check_backend

# the carving diagram, under its old names here
from .diagram import DIAGRAM_SPEEDS, CarvingDiagram, carving_diagram
from .diagram import _is_seq_limit as _is_seq_limit  # the tests use it

# the result and the search, under their old names here
from .limits_result import CARVING_LIMIT_STATUS, LIMITS, CarvingLimit, LimitedBy
from .limits_search import PRESSURE_RTOL, _Evaluator, _scan
from .limits_search import _end_of_carving as _end_of_carving
from .limits_search import _refine_start as _refine_start
from .limits_search import _seq_feasible as _seq_feasible
from .limits_search import _solve_crossing as _solve_crossing
from .skid import SkidCriteria
from .turn import _validate as _validate_turn

__all__ = [
    "CARVING_LIMIT_STATUS",
    "DIAGRAM_SPEEDS",
    "LIMITS",
    "PRESSURE_RTOL",
    "CarvingDiagram",
    "CarvingLimit",
    "LimitedBy",
    "carving_diagram",
    "carving_limit",
]


def _check_snow(snow, criterion: str = "both") -> SkidCriteria:
    if not isinstance(snow, SnowLaw):
        raise InputError("snow", f"expected a snow law, got {type(snow).__name__}")
    return SkidCriteria(snow.yield_pressure, snow.shear_strength, criterion)


def carving_limit(
    ski: Ski,
    snow: SnowLaw,
    mass: float,
    slope_deg: float,
    traverse_deg: float,
    *,
    angulation_deg: float = 0.0,
    criterion: str = "both",
    n_scan: int = 12,
    n_elements: int = 200,
    backend: Backend = "auto",
) -> CarvingLimit:
    """Highest speed at which the equilibrium carved turn carves: max p ≤ p_y (the
    pressure criterion) and L ≤ C (the lateral force within the groove wall's shear
    capacity, :mod:`skicarve.analyses.skid`).

    The speed is scanned upward from 5 % of the skiing-equation limit (``n_scan``
    carved turns, each warm-started from the previous), then the first crossing of
    the larger margin (``max k e / p_y`` or ``L / C``) through 1 is bracketed and
    solved by Brent's method to ``|margin − 1| < 1e-3``; ``limited_by`` names the
    criterion that binds. If carving ends first, the end of carving is located by
    bisection and reported as the limit, with what ended it.

    Parameters
    ----------
    ski : Ski
    snow : SnowLaw
        With a finite ``yield_pressure`` [Pa] or a ``shear_strength`` [Pa], or both
        (see :func:`skicarve.snow_preset`).
    mass : float
        Skier mass [kg].
    slope_deg, traverse_deg : float
        Slope α and traverse angle β [deg], as in :func:`skicarve.carved_turn`.
    angulation_deg : float
        Angulation [deg] added to the edging angle.
    criterion : {"both", "pressure", "shear"}
        "both" (default) applies every criterion the snow has a parameter for; the
        others apply one (e.g. the shear limit of a snow whose pressure binds first).
    n_scan : int
        Speeds in the coarse scan, 4 to 200.
    n_elements : int
        Finite elements of each equilibrium.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (:mod:`skicarve.solvers.backend`).

    Returns
    -------
    CarvingLimit

    Notes
    -----
    "Highest speed" is the first crossing from below: the speed up to which the
    turn carves without interruption. Max pressure and L / C rise with speed in
    every case we have computed (more edging and more force), so this is also the
    highest such speed.

    Examples
    --------
    >>> import skicarve as sc
    >>> lim = sc.carving_limit(
    ...     sc.builtin_ski("A"), sc.snow_preset("hard"), mass=80, slope_deg=20, traverse_deg=90
    ... )
    >>> print(f"carves up to {lim.speed:.1f} m/s, limited by {lim.limited_by}")
    carves up to 2.5 m/s, limited by yield
    >>> shear = sc.carving_limit(
    ...     sc.builtin_ski("A"),
    ...     sc.snow_preset("hard"),
    ...     mass=80,
    ...     slope_deg=20,
    ...     traverse_deg=90,
    ...     criterion="shear",
    ... )
    >>> print(f"the groove wall alone holds up to {shear.speed:.1f} m/s")
    the groove wall alone holds up to 8.0 m/s
    """
    crit = _check_snow(snow, criterion)
    mass, _, slope_deg, traverse_deg, angulation_deg = _validate_turn(
        ski, snow, mass, 1.0, slope_deg, traverse_deg, angulation_deg
    )
    if isinstance(n_scan, bool) or not isinstance(n_scan, (int, np.integer)) or not 4 <= n_scan <= 200:
        raise InputError("n_scan", f"expected an integer in [4, 200], got {n_scan!r}")
    alpha, beta, ang = map(math.radians, (slope_deg, traverse_deg, angulation_deg))
    R = ski.sidecut_radius
    v_seq = float(dynamics.carving_speed_limit(R, alpha, beta))
    ev = _Evaluator(
        ski, snow, mass, slope_deg, traverse_deg, angulation_deg, n_elements, check_backend(backend)
    )
    common = dict(
        yield_pressure=crit.yield_pressure,
        shear_strength=crit.shear_strength,
        criterion=criterion,
        skiing_equation_limit=v_seq,
        mass=mass,
        slope_deg=slope_deg,
        traverse_deg=traverse_deg,
    )

    def result(speed, by, turn, v_min, v_max, msg):
        return CarvingLimit(
            speed=speed,
            limited_by=by,
            max_pressure=None if turn is None else turn.equilibrium.elastic_max_pressure,
            turn=turn,
            carving_speed_max=v_max,
            carving_speed_min=v_min,
            evaluations=ev.calls,
            message=msg,
            **common,
        )

    speeds = np.linspace(0.05, 0.999, n_scan) * v_seq
    return _scan(ev, speeds, crit, result, (R, alpha, beta, ang), v_seq)
