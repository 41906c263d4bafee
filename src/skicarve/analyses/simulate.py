"""The dynamic simulation of consecutive turns, carved and skidded (issue 16).

:func:`simulate` integrates the point-mass skier of :mod:`skicarve.model.skier` on a
plane slope with scipy's ``solve_ivp`` (DOP853, events for the edge changes, the
carve/skid switches and the stop). At every instant the ski is the quasi-static
equilibrium of :func:`skicarve.equilibrium` under the load T and the edging φ of that
instant (through :mod:`skicarve.analyses.response`): the curvature it carves, the
pressure under it and the lateral force the snow holds. The energy dissipated by
friction, drag and skidding are three more states of the ODE, so the energy balance of a
run is a check of the integration, not an assumption.

The hybrid system has two modes:

* **carving** (δ = 0): the path's curvature is the ski's carved curvature κ(T, φ), and
  the lateral force is what that path needs, ``L = m v² κ − m g sin α cos β`` (solved
  with T = sqrt(N² + L²) by Newton's method, as κ depends on the load);
* **skidding**: ``L = ±L_hold(φ)``, the largest lateral force the snow holds
  (:func:`skicarve.model.skier.skid_lateral_force`), and the skid angle δ evolves.

The snow holds while ``|L| ≤ L_hold``: ``L_hold`` is the largest lateral force within
the snow's lateral capacity at that equilibrium (by default the edge's shear capacity)
and, where there is no capacity (or with ``yield_check=True``), for which the elastic
maximum pressure stays within the snow's yield pressure (the paper's criterion, as in
:func:`skicarve.carving_limit`).

Under :class:`~skicarve.BalanceEdging` the balanced carve can cease to exist (a fold:
the carved arc tightens faster with the load than the lean follows); the skier then
holds the edging reached until the edge change. The fold is located where the
integrator's steps shrink onto the first state without a carve (the right-hand side
returns NaN there, so the step is rejected); whether a carve exists at a state is
decided without reference to earlier roots (:func:`_lower_root`).
"""

from __future__ import annotations

import logging
import math
import time
from typing import Literal

from .._errors import InputError, check_finite_range, check_int
from ..model.constants import GRAVITY
from ..model.ski import Ski
from ..model.skier import Skier
from ..model.snow import LinearSnow, SnowLaw
from ..solvers.backend import Backend, check_backend
from .controls import BalanceEdging, Control, SineEdging
from .response import Capacity, make_response
from .result import Equilibrium
from .run import Run, summarise_turns
from .sim_loop import _integrate, _sample
from .sim_model import (  # noqa: F401 (re-exported: the old import paths)
    CHATTER,
    COMPLETED,
    INTEGRATOR,
    MAX_EDGING,
    NO_BALANCE,
    NO_EDGE_CHANGE,
    OUTSIDE,
    RUN_STATUS,
    SIDEWAYS,
    STOP_SPEED,
    STOPPED,
    _Algebra,
    _lower_root,
    _Mode,
    _NoCarve,
    _Sim,
    _Stop,
)

logger = logging.getLogger(__name__)

Response = Literal["table", "direct"]


def _validate(ski, snow, skier, slope_deg, start_speed, start_heading_deg, control, n_turns, duration):
    if not isinstance(ski, Ski):
        raise InputError("ski", f"expected a skicarve.Ski, got {type(ski).__name__}")
    if not isinstance(snow, SnowLaw):
        raise InputError("snow", f"expected a snow law, got {type(snow).__name__}")
    if not isinstance(skier, Skier):
        raise InputError("skier", f"expected a skicarve.Skier, got {type(skier).__name__}")
    if not isinstance(control, (SineEdging, BalanceEdging)):
        raise InputError("control", f"expected SineEdging or BalanceEdging, got {type(control).__name__}")
    slope_deg = check_finite_range("slope_deg", slope_deg, 0.0, 60.0, "deg")
    start_speed = check_finite_range("start_speed", start_speed, STOP_SPEED, 60.0, "m/s", lo_open=True)
    start_heading_deg = check_finite_range("start_heading_deg", start_heading_deg, 0.0, 180.0, "deg")
    if (n_turns is None) == (duration is None):
        raise InputError("n_turns", "give exactly one of n_turns and duration")
    if n_turns is not None:
        n_turns = check_int("n_turns", n_turns, 1, 1000)
        if isinstance(control, SineEdging) and control.amplitude_deg == 0.0:
            raise InputError(
                "n_turns", "SineEdging with amplitude 0 never changes edges (a straight run): give a duration"
            )
    if duration is not None:
        duration = check_finite_range("duration", duration, 0.0, 3600.0, "s", lo_open=True)
    return slope_deg, start_speed, start_heading_deg, n_turns, duration


def simulate(
    ski: Ski,
    snow: SnowLaw | None = None,
    skier: Skier | None = None,
    *,
    slope_deg: float,
    start_speed: float,
    start_heading_deg: float = 30.0,
    control: Control | None = None,
    n_turns: int | None = None,
    duration: float | None = None,
    max_turn_duration: float = 30.0,
    capacity: Capacity | Literal["auto", "none"] = "auto",
    yield_check: bool | Literal["auto"] = "auto",
    response: Response = "table",
    rtol: float = 1e-6,
    sample_rate: float = 50.0,
    n_elements: int = 200,
    backend: Backend = "auto",
) -> Run:
    """Simulate a skier in consecutive turns, carving and skidding (module docstring).

    Parameters
    ----------
    ski : Ski
    snow : SnowLaw, optional
        Default ``LinearSnow()`` (no yield pressure, no shear strength: pure carving).
        With a preset use its yielding law, ``snow_preset(name, law="yielding")``: the
        linear law's groove wall is too shallow to hold a balanced turn where its
        pressure passes the yield pressure (docs/simulate.md).
    skier : Skier, optional
        Mass, drag area, friction (default ``Skier()``: 80 kg, 0.5 m², μ = 0.05).
    slope_deg : float
        Slope α [deg], in [0, 60].
    start_speed : float
        v₀ [m/s], in (0.1, 60].
    start_heading_deg : float
        The direction of motion at the start, χ₀ [deg] below the horizontal: 0 a
        traverse, 90 the fall line. The first turn turns towards larger χ.
    control : SineEdging or BalanceEdging, optional
        The edging program (default ``SineEdging()``: 45°, 4 s period).
    n_turns : int, optional
        Stop after this many turns (edge changes). Give this or ``duration``.
    duration : float, optional
        Simulated time [s].
    max_turn_duration : float
        With :class:`BalanceEdging`, the longest a turn may last before the run ends
        with status 4 (the control never changed edges) [s].
    capacity : callable, "auto" or "none"
        ``capacity(equilibrium) -> N``: the lateral force the snow holds at that
        equilibrium. "auto" (default): the edge's shear capacity
        (``Equilibrium.shear_capacity``) when the snow has a shear strength, else none;
        "none": no lateral limit.
    yield_check : bool or "auto"
        Whether the paper's pressure criterion (elastic max pressure ≤ the snow's yield
        pressure) limits the lateral force too. "auto" (default): only when there is no
        lateral capacity (the snow has no shear strength, or ``capacity="none"``). With
        the linear law and k inside the measured range the elastic peak pressure passes
        the yield pressure under the skier's weight alone, so this criterion would forbid
        every carve (docs/simulate.md, *Which criterion*); the samples report the
        pressure margin either way.
    response : {"table", "direct"}
        How the ski's equilibria are evaluated (:mod:`skicarve.analyses.response`).
    rtol : float
        Relative tolerance of the integrator (the absolute ones scale with it).
    sample_rate : float
        Samples per second of the output arrays [Hz].
    n_elements : int
        Finite elements of each equilibrium.
    backend : {"auto", "numba", "numpy"}

    Returns
    -------
    Run
        ``status`` 0 when the run completed; otherwise why it ended (``RUN_STATUS``),
        with the arrays up to that instant.

    Examples
    --------
    >>> import skicarve as sc
    >>> run = sc.simulate(
    ...     sc.builtin_ski("A"),
    ...     sc.snow_preset("hard", law="yielding"),
    ...     sc.Skier(mass=80),
    ...     slope_deg=15,
    ...     start_speed=10,
    ...     control=sc.SineEdging(amplitude_deg=40, period_s=4),
    ...     n_turns=2,
    ... )
    >>> run.status, len(run.turns)
    (0, 2)
    >>> abs(run.energy_residual) < 1e-6 * run.potential_energy_lost
    True
    """
    if snow is None:
        snow = LinearSnow()
    if skier is None:
        skier = Skier()
    if control is None:
        control = SineEdging()
    slope_deg, start_speed, start_heading_deg, n_turns, duration = _validate(
        ski, snow, skier, slope_deg, start_speed, start_heading_deg, control, n_turns, duration
    )
    if response not in ("table", "direct"):
        raise InputError("response", f"expected 'table' or 'direct', got {response!r}")
    cap = _capacity(capacity, snow)
    if yield_check == "auto":
        yield_check = cap is None
    elif not isinstance(yield_check, bool):
        raise InputError("yield_check", f"expected True, False or 'auto', got {yield_check!r}")
    rtol = check_finite_range("rtol", rtol, 1e-13, 1e-3, "", lo_open=True)
    sample_rate = check_finite_range("sample_rate", sample_rate, 0.0, 10_000.0, "Hz", lo_open=True)
    max_turn_duration = check_finite_range(
        "max_turn_duration", max_turn_duration, 0.0, 3600.0, "s", lo_open=True
    )
    alpha = math.radians(slope_deg)
    t_start = time.perf_counter()
    resp = make_response(
        response,
        ski,
        snow,
        skier.mass * GRAVITY * math.cos(alpha),
        cap,
        n_elements,
        check_backend(backend),
        yield_check=yield_check,
    )
    sim = _Sim(resp, skier, alpha, control)
    segments, status, message = _integrate(
        sim, start_speed, math.radians(start_heading_deg), n_turns, duration, max_turn_duration, rtol
    )
    run = _sample(sim, segments, status, message, sample_rate)
    logger.info("simulation: %d equilibria, %.2f s", resp.n_solves, time.perf_counter() - t_start)
    return run.finish(
        ski=ski,
        snow=snow,
        skier=skier,
        slope_deg=slope_deg,
        control=control,
        response=resp,
        n_equilibria=resp.n_solves,
        wall_time=time.perf_counter() - t_start,
    )


def edge_shear_capacity(eq: Equilibrium) -> float:
    """The edge's shear capacity of an equilibrium [N] (``Equilibrium.shear_capacity``:
    the snow's shear strength times the groove wall's area), the default ``capacity``."""
    c = getattr(eq, "shear_capacity", None)
    return math.inf if c is None else float(c)


def _capacity(capacity, snow: SnowLaw) -> Capacity | None:
    """The capacity callable of ``simulate``'s ``capacity`` argument (None: no limit)."""
    if isinstance(capacity, str):
        if capacity == "none":
            return None
        if capacity == "auto":
            return edge_shear_capacity if getattr(snow, "shear_strength", None) is not None else None
        raise InputError("capacity", f"expected a callable, 'auto' or 'none', got {capacity!r}")
    if not callable(capacity):
        raise InputError("capacity", f"expected a callable (equilibrium -> N), got {type(capacity).__name__}")
    return capacity


__all__ = ["RUN_STATUS", "Run", "simulate", "summarise_turns", "Equilibrium"]
