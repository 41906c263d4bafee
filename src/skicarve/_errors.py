"""Exception types of skicarve.

Every error a user can cause with bad input is an :class:`InputError`, whose
message is one line naming the offending field and the expected range.  The CLI
turns it into exit code 2.
"""

from __future__ import annotations


class InputError(ValueError):
    """Bad user input: one line, naming the field and the expected range.

    Examples
    --------
    >>> import skicarve as sc
    >>> try:
    ...     sc.LinearSnow(k=-1.0)
    ... except sc.InputError as exc:
    ...     print(exc.field, "|", exc)
    ...
    k | k: expected [100000, 1e+10] N/m³, got -1
    """

    def __init__(self, field: str, message: str):
        self.field = field
        super().__init__(f"{field}: {message}")


class NoCarvedTurnError(ValueError):
    """No purely carved turn exists for the given skier, slope and speed.

    Attributes
    ----------
    reason : str
        Why no turn exists.
    speed_limit : float or None
        The highest speed [m/s] at which a carved turn exists, where known.

    Examples
    --------
    >>> import skicarve as sc
    >>> try:
    ...     sc.carved_turn(sc.builtin_ski("A"), mass=80, speed=15, slope_deg=20, traverse_deg=90)
    ... except sc.NoCarvedTurnError as exc:
    ...     print(f"no carved turn; the limit is {exc.speed_limit:.1f} m/s")
    ...
    no carved turn; the limit is 12.1 m/s
    """

    def __init__(self, reason: str, speed_limit: float | None = None):
        self.reason = reason
        self.speed_limit = speed_limit
        msg = reason
        if speed_limit is not None:
            msg += f" (carving limit: {speed_limit:.3f} m/s)"
        super().__init__(msg)


def check_finite_range(
    field: str, value: float, lo: float, hi: float, unit: str = "", *, lo_open: bool = False
) -> float:
    """Return ``float(value)`` or raise :class:`InputError` if outside ``[lo, hi]``."""
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(field, f"expected a number, got {value!r}") from None
    if v != v or v in (float("inf"), float("-inf")):
        raise InputError(field, f"must be finite, got {v}")
    bad = (v <= lo) if lo_open else (v < lo)
    if bad or v > hi:
        lb = "(" if lo_open else "["
        raise InputError(field, f"expected {lb}{lo:g}, {hi:g}] {unit}".rstrip() + f", got {v:g}")
    return v
