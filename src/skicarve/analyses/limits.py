"""Will it carve or skid? Carving limits and the carving diagram.

The paper computes the pressure under the ski to know whether the snow holds
(Section 1 and the discussion of [1]_): where it exceeds the snow's yield (shear)
pressure p_y, the turn cannot be purely carved and the ski skids.  This module
turns that check into the two answers a designer or a coach asks for:

* :func:`carving_limit`: the highest speed at which the equilibrium carved turn
  (:func:`skicarve.carved_turn`) keeps ``max k e ≤ p_y``, and what limits it
  (the yield of the snow, the skiing equation, or the equilibrium itself);
* :func:`carving_diagram`: the maximum pressure over speed and traverse angle,
  with the yield contour and the regions without a carved turn.

References
----------
.. [1] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

from .._errors import InputError, Interrupted, NoCarvedTurnError
from .._format import html_table, text_table
from ..model import dynamics
from ..model.ski import Ski
from ..model.snow import SnowLaw
from ..solvers.backend import Backend, check_backend
from .turn import MAX_EDGING_DEG, Turn, carved_turn
from .turn import _validate as _validate_turn

logger = logging.getLogger(__name__)

#: What stops carving (:attr:`CarvingLimit.limited_by`).
LimitedBy = Literal["yield", "skiing-equation", "equilibrium", "yield-at-every-speed", "no-carved-turn"]

#: What stops carving, as reported in :attr:`CarvingLimit.limited_by`; in this order,
#: the keys are the codes 0, 1, ... of :attr:`CarvingLimit.status`.
LIMITS: dict[LimitedBy, str] = {
    "yield": "the snow yields (max pressure reaches p_y)",
    "skiing-equation": "the skiing equation (the edging angle needed passes "
    f"{MAX_EDGING_DEG:g}° or the equation has no root)",
    "equilibrium": "no equilibrium of the ski on the snow",
    "yield-at-every-speed": "the snow yields at every speed at which a carved turn exists",
    "no-carved-turn": "no carved turn at any speed",
}

#: Relative accuracy of the limit speed's pressure: |max p / p_y - 1| below this.
PRESSURE_RTOL = 1e-3


#: :attr:`CarvingLimit.status`: the code of each :data:`LIMITS` key (scipy style).
CARVING_LIMIT_STATUS: dict[int, str] = dict(enumerate(LIMITS.values()))


@dataclass(frozen=True, eq=False)
class CarvingLimit:
    """Result of :func:`carving_limit`. SI units. Frozen.

    Attributes
    ----------
    speed : float or None
        Highest speed [m/s] up to which the carved turn keeps max p ≤ p_y
        (None when the snow yields at every speed, or no carved turn exists).
    limited_by : str
        One of :data:`LIMITS`: ``"yield"`` when p_y is reached first,
        ``"skiing-equation"`` or ``"equilibrium"`` when carving ends before the
        snow yields, ``"yield-at-every-speed"``, ``"no-carved-turn"``. The same as a
        number: :attr:`status` (the table :data:`CARVING_LIMIT_STATUS`).
    max_pressure : float or None
        max k e [Pa] of the turn at ``speed``.
    yield_pressure : float
        p_y [Pa].
    skiing_equation_limit : float
        Speed [m/s] at which the skiing equation loses its root (Eq. 12).
    carving_speed_max : float or None
        Highest speed [m/s] found with a carved equilibrium turn.
    carving_speed_min : float or None
        Lowest speed [m/s] with a carved turn (above 0 when gravity alone turns the
        skier at low speed, β < 90°).
    turn : Turn or None
        The turn at ``speed``.
    evaluations : int
        Carved turns computed.
    message : str

    Examples
    --------
    >>> import skicarve as sc
    >>> lim = sc.carving_limit(
    ...     sc.builtin_ski("A"), sc.snow_preset("medium"), mass=80, slope_deg=20, traverse_deg=45
    ... )
    >>> print(f"{lim.speed:.2f} m/s; the skiing equation allows up to {lim.skiing_equation_limit:.1f} m/s")
    7.52 m/s; the skiing equation allows up to 12.3 m/s
    >>> round(lim.max_pressure / lim.yield_pressure, 2)
    1.0
    """

    speed: float | None
    limited_by: LimitedBy
    max_pressure: float | None
    yield_pressure: float
    skiing_equation_limit: float
    carving_speed_max: float | None
    carving_speed_min: float | None
    turn: Turn | None = field(repr=False)
    evaluations: int
    message: str
    mass: float = 0.0
    slope_deg: float = 0.0
    traverse_deg: float = 0.0

    @property
    def status(self) -> int:
        """:attr:`limited_by` as a code: 0 the snow yields (a limit speed within carving),
        1 to 4 the other keys of :data:`LIMITS` in order."""
        return list(LIMITS).index(self.limited_by)

    def __repr__(self) -> str:
        v = "no limit speed" if self.speed is None else f"{self.speed:.3f} m/s"
        return (
            f"<CarvingLimit {self.mass:g} kg, slope {self.slope_deg:g}°, traverse "
            f"{self.traverse_deg:g}°: {v}, limited by {self.limited_by} "
            f"(p_y = {self.yield_pressure / 1e3:.0f} kPa, {self.evaluations} turns)>"
        )

    def table(self) -> str:
        """:meth:`summary` as a two-column text table (name, value)."""
        return text_table(self.summary(), title="Carving limit")

    def _repr_html_(self) -> str:
        return html_table(self.summary(), title="Carving limit")

    def summary(self) -> dict:
        """Scalars with units in the keys (the CLI's table and CSV)."""
        return {
            "traverse_deg": self.traverse_deg,
            "limit_speed_m_s": self.speed,
            "limited_by": self.limited_by,
            "max_pressure_kPa": None if self.max_pressure is None else self.max_pressure / 1e3,
            "yield_pressure_kPa": self.yield_pressure / 1e3,
            "turn_radius_m": None if self.turn is None else self.turn.radius,
            "edging_angle_deg": None if self.turn is None else self.turn.edging_angle_deg,
            "skiing_equation_limit_m_s": self.skiing_equation_limit,
            "carving_speed_min_m_s": self.carving_speed_min,
            "carving_speed_max_m_s": self.carving_speed_max,
            "evaluations": self.evaluations,
        }


def _check_snow(snow) -> float:
    if not isinstance(snow, SnowLaw):
        raise InputError("snow", f"expected a snow law, got {type(snow).__name__}")
    py = snow.yield_pressure
    if py is None or not math.isfinite(py):
        raise InputError(
            "snow",
            "needs a finite yield_pressure (Pa): use a preset, e.g. "
            "snow_preset('hard'), or LinearSnow(k, yield_pressure=...)",
        )
    return float(py)


class _Evaluator:
    """Carved turns at given speeds, warm-started from the nearest solved one."""

    def __init__(self, ski, snow, mass, slope_deg, traverse_deg, angulation_deg, n_elements, backend):
        self.kw = dict(
            mass=mass,
            slope_deg=slope_deg,
            traverse_deg=traverse_deg,
            angulation_deg=angulation_deg,
            n_elements=n_elements,
            backend=backend,
        )
        self.ski, self.snow = ski, snow
        self.solved: dict[float, Turn] = {}
        self.calls = 0

    def warm(self, v) -> Turn | None:
        """The solved turn at the nearest speed (its equilibrium and effective radius)."""
        if not self.solved:
            return None
        vn = min(self.solved, key=lambda s: abs(s - v))
        return self.solved[vn]

    def __call__(self, v: float) -> Turn | None:
        """The converged turn at v, or None (no carved turn or no equilibrium)."""
        self.calls += 1
        try:
            t = carved_turn(self.ski, self.snow, speed=v, warm_start=self.warm(v), **self.kw)
        except NoCarvedTurnError as exc:
            logger.debug("no carved turn at %.4g m/s: %s", v, exc)
            return None
        if not t.converged:
            logger.debug("turn at %.4g m/s did not converge: %s", v, t.message)
            return None
        self.solved[v] = t
        return t


def _seq_feasible(R, v, alpha, beta, ang) -> bool:
    """Whether the skiing equation gives a carved turn within MAX_EDGING_DEG at v."""
    try:
        r = dynamics.skiing_equation_radius(R, v, alpha, beta)
    except NoCarvedTurnError:
        return False
    N = dynamics.normal_force(1.0, alpha)
    L = dynamics.lateral_force(1.0, v, r, alpha, beta)
    return math.degrees(float(dynamics.edging_angle(N, L)) + ang) <= MAX_EDGING_DEG


def carving_limit(
    ski: Ski,
    snow: SnowLaw,
    mass: float,
    slope_deg: float,
    traverse_deg: float,
    *,
    angulation_deg: float = 0.0,
    n_scan: int = 12,
    n_elements: int = 200,
    backend: Backend = "auto",
) -> CarvingLimit:
    """Highest speed at which the equilibrium carved turn keeps max p ≤ p_y.

    The speed is scanned upward from 5 % of the skiing-equation limit (``n_scan``
    carved turns, each warm-started from the previous), then the first crossing
    of ``max k e = p_y`` is bracketed and solved by Brent's method to
    ``|max p / p_y − 1| < 1e-3``. If carving ends first, the end of carving is
    located by bisection and reported as the limit, with what ended it.

    Parameters
    ----------
    ski : Ski
    snow : SnowLaw
        With a finite ``yield_pressure`` [Pa] (see :func:`skicarve.snow_preset`).
    mass : float
        Skier mass [kg].
    slope_deg, traverse_deg : float
        Slope α and traverse angle β [deg], as in :func:`skicarve.carved_turn`.
    angulation_deg : float
        Angulation [deg] added to the edging angle.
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
    turn carves without interruption. Max pressure rises with speed in every
    case we have computed (more edging and more force), so this is also the
    highest such speed.

    Examples
    --------
    >>> import skicarve as sc
    >>> lim = sc.carving_limit(
    ...     sc.builtin_ski("A"), sc.snow_preset("hard"), mass=80, slope_deg=20, traverse_deg=90
    ... )
    >>> print(f"carves up to {lim.speed:.1f} m/s, limited by {lim.limited_by}")
    carves up to 3.9 m/s, limited by yield
    """
    py = _check_snow(snow)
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
        yield_pressure=py,
        skiing_equation_limit=v_seq,
        mass=mass,
        slope_deg=slope_deg,
        traverse_deg=traverse_deg,
    )

    def pm(t: Turn) -> float:
        return t.equilibrium.elastic_max_pressure

    def result(speed, by, turn, v_min, v_max, msg):
        return CarvingLimit(
            speed=speed,
            limited_by=by,
            max_pressure=None if turn is None else pm(turn),
            turn=turn,
            carving_speed_max=v_max,
            carving_speed_min=v_min,
            evaluations=ev.calls,
            message=msg,
            **common,
        )

    speeds = np.linspace(0.05, 0.999, n_scan) * v_seq
    return _scan(ev, speeds, py, pm, result, (R, alpha, beta, ang), v_seq)


def _scan(
    ev: _Evaluator,
    speeds: np.ndarray,
    py: float,
    pm: Callable[[Turn], float],
    result: Callable[..., CarvingLimit],
    case: tuple[float, float, float, float],
    v_seq: float,
) -> CarvingLimit:
    """Scan the speeds upward for the first yielding turn (then Brent's method on the
    crossing) or the end of carving (then bisection); ``case`` is (R, α, β, angulation)."""
    last_low = None  # highest infeasible speed below the first feasible one
    prev: tuple[float, Turn] | None = None
    v_min = None
    for v in speeds:
        t = ev(float(v))
        if t is None:
            if prev is None:
                last_low = float(v)
                continue
            # carving ended between prev and v: locate the end by bisection
            R, alpha, beta, ang = case
            return _end_of_carving(ev, R, alpha, beta, ang, prev, float(v), py, pm, result, v_min)
        if prev is None:
            if last_low is not None:
                t, v = _refine_start(ev, last_low, float(v), t)
            v_min = float(v)
            if pm(t) > py:
                return result(
                    None,
                    "yield-at-every-speed",
                    t,
                    v_min,
                    None,
                    f"max pressure {pm(t) / 1e3:.0f} kPa exceeds p_y = {py / 1e3:.0f} kPa "
                    f"already at the lowest carving speed {v_min:.2f} m/s",
                )
            prev = (float(v), t)
            continue
        if pm(t) > py:
            return _solve_crossing(ev, prev, (float(v), t), py, pm, result, v_min)
        prev = (float(v), t)
    if prev is None:
        return result(
            None,
            "no-carved-turn",
            None,
            None,
            None,
            "no carved turn at any speed up to the skiing-equation limit",
        )
    return result(
        prev[0],
        "skiing-equation",
        prev[1],
        v_min,
        prev[0],
        f"carving ends at the skiing-equation limit ({v_seq:.2f} m/s) before the snow yields",
    )


def _refine_start(ev, v_lo, v_hi, t_hi, n=6):
    """Bisect the lowest carving speed between an infeasible v_lo and a feasible v_hi."""
    for _ in range(n):
        vm = 0.5 * (v_lo + v_hi)
        tm = ev(vm)
        if tm is None:
            v_lo = vm
        else:
            v_hi, t_hi = vm, tm
    return t_hi, v_hi


def _solve_crossing(ev, lo, hi, py, pm, result, v_min):
    """Brent's method on max p(v) / p_y − 1 between a carving lo and a yielding hi."""
    cache = {lo[0]: lo[1], hi[0]: hi[1]}
    failed = []

    def g(v):
        t = cache.get(v) or ev(v)
        if t is None:  # should not happen inside a carving bracket; treat as yielding
            failed.append(v)
            return 1.0
        cache[v] = t
        return pm(t) / py - 1.0

    from scipy.optimize import brentq  # here, not at import: 0.1 s of start-up

    v = brentq(g, lo[0], hi[0], xtol=1e-9, rtol=1e-10, maxiter=60)
    # the root's turn: the cached speed nearest v whose pressure is within tolerance
    best = min(cache, key=lambda s: abs(s - v))
    t = cache[best]
    if abs(pm(t) / py - 1.0) > PRESSURE_RTOL:
        t = ev(v)
        best = v
    msg = f"the snow yields above {best:.3f} m/s"
    if failed:
        msg += f" (equilibrium failed at {len(failed)} speed(s) inside the bracket)"
    return result(best, "yield", t, v_min, None, msg)


def _end_of_carving(ev, R, alpha, beta, ang, prev, v_bad, py, pm, result, v_min, n=12):
    """Bisect the end of carving between a carving prev and a failing v_bad; switch to the
    yield crossing if a midpoint yields."""
    v_ok, t_ok = prev
    for _ in range(n):
        vm = 0.5 * (v_ok + v_bad)
        tm = ev(vm)
        if tm is None:
            v_bad = vm
        elif pm(tm) > py:
            return _solve_crossing(ev, (v_ok, t_ok), (vm, tm), py, pm, result, v_min)
        else:
            v_ok, t_ok = vm, tm
    by = "equilibrium" if _seq_feasible(R, v_bad, alpha, beta, ang) else "skiing-equation"
    return result(
        v_ok, by, t_ok, v_min, v_ok, f"carving ends at {v_ok:.3f} m/s ({LIMITS[by]}) before the snow yields"
    )


@dataclass(frozen=True, eq=False)
class CarvingDiagram:
    """Max pressure over speed × traverse angle (:func:`carving_diagram`).

    Attributes
    ----------
    speed : ndarray (ns,)
        Speeds [m/s].
    traverse_deg : ndarray (nb,)
        Traverse angles [deg].
    max_pressure : ndarray (nb, ns)
        max k e [Pa]; NaN where there is no carved turn.
    status : ndarray (nb, ns) of int
        0 carved turn, 1 no carved turn by the skiing equation (too fast, or too
        slow for the traverse angle), 2 no equilibrium (solver or turn search failed).
    yield_pressure : float or None
        p_y [Pa].
    skiing_equation_limit : ndarray (nb,)
        Speed limit [m/s] of the skiing equation per traverse angle.
    seconds : float
        Wall time of the computation [s].
    """

    speed: np.ndarray
    traverse_deg: np.ndarray
    max_pressure: np.ndarray
    status: np.ndarray
    yield_pressure: float | None
    skiing_equation_limit: np.ndarray
    seconds: float
    ski_name: str = ""
    snow_label: str = ""
    mass: float = 0.0
    slope_deg: float = 0.0

    def __repr__(self) -> str:
        carved = int((self.status == 0).sum())
        return (
            f"<CarvingDiagram {self.ski_name!r}, {self.mass:g} kg, slope {self.slope_deg:g}°: "
            f"{self.traverse_deg.size} traverse angles x {self.speed.size} speeds, {carved} "
            f"carved cells, {self.seconds:.1f} s>"
        )

    @property
    def per_cell_ms(self) -> float:
        """Wall time per cell [ms]."""
        return 1e3 * self.seconds / self.max_pressure.size


def _grid(name, values, lo, hi, unit):
    arr = np.asarray(values, float).ravel()
    if arr.size < 2 or not np.all(np.isfinite(arr)) or np.any(np.diff(arr) <= 0):
        raise InputError(name, f"expected at least 2 increasing finite values in [{lo:g}, {hi:g}] {unit}")
    if arr[0] < lo or arr[-1] > hi:
        raise InputError(name, f"expected values in [{lo:g}, {hi:g}] {unit}, got {arr[0]:g} to {arr[-1]:g}")
    return arr


#: Speeds of the default carving diagram.
DIAGRAM_SPEEDS = 40


def carving_diagram(
    ski: Ski,
    snow: SnowLaw,
    *,
    mass: float,
    slope_deg: float,
    speeds: Sequence[float] | None = None,
    traverse_deg: Sequence[float] | None = None,
    angulation_deg: float = 0.0,
    n_elements: int = 200,
    progress: Callable[[int, int], None] | None = None,
    backend: Backend = "auto",
) -> CarvingDiagram:
    """The carving diagram: max pressure of the equilibrium turn over speed and traverse.

    Each traverse angle is swept from low to high speed, every turn warm-started
    from the previous one.

    Parameters
    ----------
    speeds : sequence of float, optional
        Speeds [m/s], increasing, in (0, 60]. Default DIAGRAM_SPEEDS (40) from 1 m/s to 5 %
        beyond the largest skiing-equation limit.
    traverse_deg : sequence of float, optional
        Traverse angles [deg], increasing, in [0, 180]. Default 0 to 180 by 5 (37).
    progress : callable(i, n), optional
        Called after each traverse angle.
    backend : {"auto", "numba", "numpy"}
        The compiled kernels or the numpy code (:mod:`skicarve.solvers.backend`).

    Examples
    --------
    >>> import skicarve as sc
    >>> d = sc.carving_diagram(
    ...     sc.builtin_ski("A"),
    ...     sc.snow_preset("hard"),
    ...     mass=80,
    ...     slope_deg=20,
    ...     speeds=[3, 6, 9],
    ...     traverse_deg=[45, 90, 135],
    ... )
    >>> d.max_pressure.shape
    (3, 3)
    >>> (d.max_pressure / 1e3).round(-1)
    array([[ nan,  nan, 370.],
           [170., 320., 530.],
           [360., 460., 730.]])
    >>> d.status
    array([[1, 1, 0],
           [0, 0, 0],
           [0, 0, 0]])
    """
    import time

    backend = check_backend(backend)
    mass, _, slope_deg, _, angulation_deg = _validate_turn(
        ski, snow, mass, 1.0, slope_deg, None, angulation_deg
    )
    alpha = math.radians(slope_deg)
    R = ski.sidecut_radius
    betas = _grid(
        "traverse_deg",
        np.arange(0.0, 181.0, 5.0) if traverse_deg is None else traverse_deg,
        0.0,
        180.0,
        "deg",
    )
    v_lim = np.asarray(dynamics.carving_speed_limit(R, alpha, np.radians(betas)), float)
    vs = _grid(
        "speeds",
        np.linspace(1.0, 1.05 * float(v_lim.max()), DIAGRAM_SPEEDS) if speeds is None else speeds,
        1e-3,
        60.0,
        "m/s",
    )
    pmax = np.full((betas.size, vs.size), np.nan)
    status = np.zeros((betas.size, vs.size), int)
    t0 = time.perf_counter()

    def result(n_rows):
        secs = time.perf_counter() - t0
        return CarvingDiagram(
            vs,
            betas[:n_rows],
            pmax[:n_rows],
            status[:n_rows],
            snow.yield_pressure,
            v_lim[:n_rows],
            secs,
            ski_name=ski.name,
            snow_label=_snow_label(snow),
            mass=mass,
            slope_deg=slope_deg,
        )

    n_done = 0
    try:
        for i, b in enumerate(betas):
            warm = None
            for j, v in enumerate(vs):
                try:
                    t = carved_turn(
                        ski,
                        snow,
                        mass=mass,
                        speed=float(v),
                        slope_deg=slope_deg,
                        traverse_deg=float(b),
                        angulation_deg=angulation_deg,
                        warm_start=warm,
                        n_elements=n_elements,
                        backend=backend,
                    )
                except NoCarvedTurnError as exc:
                    status[i, j] = 1 if _is_seq_limit(exc) else 2
                    continue
                if not t.converged:
                    status[i, j] = 2
                    continue
                pmax[i, j] = t.equilibrium.elastic_max_pressure
                warm = t
            n_done = i + 1
            if progress:
                progress(n_done, betas.size)
    except KeyboardInterrupt:
        raise Interrupted(result(n_done), n_done, betas.size, "traverse angles") from None
    diag = result(betas.size)
    logger.info("carving diagram %d x %d in %.1f s", betas.size, vs.size, diag.seconds)
    return diag


def _is_seq_limit(exc: NoCarvedTurnError) -> bool:
    """NoCarvedTurnError from the skiing equation (vs. from the equilibrium search)."""
    return exc.from_skiing_equation


def _snow_label(snow: SnowLaw) -> str:
    py = snow.yield_pressure
    s = f"{type(snow).__name__}, k = {snow.k:.3g} N/m³"
    if py is not None and math.isfinite(py):
        s += f", p_y = {py / 1e3:.0f} kPa"
    return s
