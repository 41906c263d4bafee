"""Exception types of skicarve.

Every error a user can cause with bad input is an :class:`InputError`, whose
message is one line naming the offending field and the expected range.  The CLI
turns it into exit code 2.
"""

from __future__ import annotations

import math
import numbers
from typing import Literal, get_args

import numpy as np

#: Longest message an :class:`InputError` carries [characters]; longer ones are cut with "…".
MAX_MESSAGE = 200


def short(value, limit: int = 60) -> str:
    """``repr(value)`` cut to at most ``limit`` characters with "…" (for messages)."""
    try:
        text = repr(value)
    except Exception:  # pragma: no cover - a broken __repr__
        text = f"<{type(value).__name__}>"
    return text if len(text) <= limit else text[: limit - 1] + "…"


def bound(v: float) -> str:
    """A range bound for messages: ``1e5`` rather than ``100000``, ``1e10`` rather than ``1e+10``.

    Infinite bounds read ``inf`` and ``-inf``; NaN reads ``nan``.

    Examples
    --------
    >>> bound(100000.0), bound(2.5e-4), bound(0.3), bound(float("inf"))
    ('1e5', '2.5e-4', '0.3', 'inf')
    """
    if not math.isfinite(v):
        return f"{v:g}"
    if v != 0 and (abs(v) >= 1e5 or abs(v) < 1e-3):
        m, e = f"{v:.6g}".split("e") if "e" in f"{v:.6g}" else (f"{v:.6e}".split("e"))
        m = m.rstrip("0").rstrip(".") if "." in m else m
        return f"{m}e{int(e)}"
    return f"{v:g}"


def clip(text: str, limit: int = MAX_MESSAGE) -> str:
    """``text`` on one line, cut to ``limit`` characters with "…"."""
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 1] + "…"


#: Why no carved turn exists (:attr:`NoCarvedTurnError.reason`).
NoTurnReason = Literal[
    "no-real-root", "zero-radius", "negative-lateral-force", "edging-angle", "no-equilibrium"
]

#: The reasons of :data:`NoTurnReason` in words.
NO_TURN_REASONS: dict[str, str] = {
    "no-real-root": "the skiing equation has no real root (too fast: the edging angle would reach 90°)",
    "zero-radius": "the skiing equation's radius reaches 0 (too fast)",
    "negative-lateral-force": "gravity exceeds the centripetal force needed (too slow for this "
    "traverse angle)",
    "edging-angle": "the edging angle needed passes the largest one the turn search tries",
    "no-equilibrium": "no equilibrium of the ski on the snow carves the radius it is loaded for",
}


class InputError(ValueError):
    """Bad user input: one line, naming the field and the expected range.

    Attributes
    ----------
    field : str
        The argument, flag or file field at fault.
    detail : str
        The message without the field.

    Examples
    --------
    >>> import skicarve as sc
    >>> try:
    ...     sc.LinearSnow(k=-1.0)
    ... except sc.InputError as exc:
    ...     print(exc.field, "|", exc)
    k | k: expected [1e5, 1e10] N/m³, got -1
    """

    def __init__(self, field: str, message: str):
        self.field = str(field)
        self.detail = clip(message, MAX_MESSAGE - len(self.field) - 2)
        super().__init__(f"{self.field}: {self.detail}")


class NoCarvedTurnError(ValueError):
    """No purely carved turn exists for the given skier, slope and speed.

    Attributes
    ----------
    reason : str
        Why, as data: one of :data:`NoTurnReason` (described in :data:`NO_TURN_REASONS`).
        All but ``"no-equilibrium"`` come from the skiing equation (Eq. 12 of the paper).
    message : str
        Why, in words, with the numbers of the case.
    speed_limit : float or None
        The highest speed [m/s] at which a carved turn exists, where known (the
        skier is too fast).
    min_speed : float or None
        The lowest speed [m/s] at which a carved turn exists, where known (the
        skier is too slow: gravity alone turns them at this traverse angle).

    Examples
    --------
    >>> import skicarve as sc
    >>> try:
    ...     sc.carved_turn(sc.builtin_ski("A"), mass=80, speed=15, slope_deg=20, traverse_deg=90)
    ... except sc.NoCarvedTurnError as exc:
    ...     print(f"no carved turn; the limit is {exc.speed_limit:.1f} m/s")
    no carved turn; the limit is 12.1 m/s
    """

    def __init__(
        self,
        message: str,
        speed_limit: float | None = None,
        *,
        reason: NoTurnReason,
        min_speed: float | None = None,
    ):
        if reason not in get_args(NoTurnReason):
            raise ValueError(f"reason: expected one of {get_args(NoTurnReason)}, got {reason!r}")
        self.reason: NoTurnReason = reason
        self.message = message
        self.speed_limit = speed_limit
        self.min_speed = min_speed
        msg = message
        if min_speed is not None:
            msg += f" (carving needs at least {min_speed:.3f} m/s)"
        elif speed_limit is not None:
            msg += f" (carving limit: {speed_limit:.3f} m/s)"
        super().__init__(msg)

    @property
    def from_skiing_equation(self) -> bool:
        """Whether the skiing equation rules the turn out (not the equilibrium search)."""
        return self.reason != "no-equilibrium"


class Interrupted(KeyboardInterrupt):
    """A long computation was interrupted (Ctrl-C); carries what was finished.

    It is a :class:`KeyboardInterrupt`, so code that does not know it behaves as
    for any Ctrl-C; the CLI uses ``partial`` to keep the finished rows.

    Attributes
    ----------
    partial : object
        The result of the finished part (e.g. a ``TurnSweep`` or ``CarvingDiagram``
        with the rows computed so far).
    done, total : int
        Finished and planned units (``unit``, e.g. "traverse angles").
    """

    def __init__(self, partial, done: int, total: int, unit: str):
        self.partial, self.done, self.total, self.unit = partial, done, total, unit
        super().__init__(f"interrupted after {done} of {total} {unit}")


def check_finite_range(
    field: str, value: float, lo: float, hi: float, unit: str = "", *, lo_open: bool = False
) -> float:
    """Return ``float(value)`` or raise :class:`InputError` if outside ``[lo, hi]``.

    Booleans and strings are not numbers here.
    """
    if type(value) is float:  # (the common case: no other test needed)
        if (lo < value if lo_open else lo <= value) and value <= hi and math.isfinite(value):
            return value
    elif isinstance(value, (bool, np.bool_, str, bytes)):
        raise InputError(field, f"expected a number, got {short(value)}")
    try:
        v = float(value)
    except (TypeError, ValueError):
        raise InputError(field, f"expected a number, got {short(value)}") from None
    if (lo < v if lo_open else lo <= v) and v <= hi and math.isfinite(v):
        return v
    rng = f"{'(' if lo_open else '['}{bound(lo)}, {bound(hi)}] {unit}".rstrip()  # (only for the message)
    if v != v or v in (float("inf"), float("-inf")):
        raise InputError(field, f"must be finite, in {rng}; got {v}")
    raise InputError(field, f"expected {rng}, got {v:g}")


def toml_float(field: str, text: str, where: str = ""):
    """A ``parse_float`` for :func:`tomllib.loads`: ``float``, except that a literal which
    overflows (``1e400``, which ``float`` reads as inf) is an InputError naming ``field``,
    the line of ``text`` and the literal; only the words ``inf``/``nan`` are not finite.

    Examples
    --------
    >>> import tomllib
    >>> tomllib.loads("k_u = inf", parse_float=toml_float("study", "k_u = inf"))
    {'k_u': inf}
    >>> try:
    ...     tomllib.loads("k_u = 1e400", parse_float=toml_float("study", "k_u = 1e400"))
    ... except InputError as exc:
    ...     print(exc)
    study: line 1: the number 1e400 overflows a float (magnitude above 1.8e308); write inf for infinity
    """

    def parse(literal: str) -> float:
        v = float(literal)
        if math.isinf(v) and literal.lstrip("+-").lower() != "inf":
            at = text.find(literal)
            line = f"line {text.count(chr(10), 0, at) + 1}" if at >= 0 else "a number"
            place = f"{where}:{line}" if where else line
            raise InputError(
                field,
                f"{place}: the number {clip(literal, 30)} overflows a float (magnitude above 1.8e308); "
                "write inf for infinity",
            )
        return v

    return parse


def check_int(field: str, value, lo: int, hi: int | None = None) -> int:
    """Return ``int(value)`` for an integer (not a bool) in ``[lo, hi]``, else InputError."""
    if type(value) is int:  # (the common case: not a bool, no ABC check)
        v = value
    elif isinstance(value, (bool, np.bool_)) or not isinstance(value, numbers.Integral):
        raise InputError(field, f"expected an integer {_int_range(lo, hi)}, got {short(value)}")
    else:
        v = int(value)
    if v < lo or (hi is not None and v > hi):
        raise InputError(field, f"expected an integer {_int_range(lo, hi)}, got {v}")
    return v


def _int_range(lo: int, hi: int | None) -> str:
    return f"[{lo}, {hi}]" if hi is not None else f">= {lo}"


def _bad_element(values) -> object | None:
    """The first boolean, string, bytes or nested sequence in a flat sequence, else None."""
    for v in values:
        if isinstance(v, (bool, np.bool_, str, bytes, dict)) or isinstance(v, (list, tuple)):
            return v
    return None


def number_array(field: str, values, n: int | None = None, *, what: str = "a list of numbers") -> np.ndarray:
    """A finite 1-D float array from ``values``; booleans and strings are not numbers.

    Raises InputError naming ``field`` for anything else: a scalar, nested lists,
    booleans, strings, NaN or inf, or a length other than ``n``.
    """
    if (
        isinstance(values, (str, bytes, bool, np.bool_, dict))
        or (isinstance(values, np.ndarray) and values.ndim == 0)
        or not hasattr(values, "__iter__")
    ):
        raise InputError(field, f"expected {what}, got {short(values)}")
    if isinstance(values, np.ndarray):
        if values.dtype.kind not in "iuf":
            raise InputError(field, f"expected {what}, got an array of {values.dtype}")
    else:
        try:
            seq = list(values)
        except TypeError:
            raise InputError(field, f"expected {what}, got {short(values)}") from None
        bad = _bad_element(seq)
        if bad is not None:
            kind = "a nested list" if isinstance(bad, (list, tuple, dict)) else type(bad).__name__
            raise InputError(field, f"expected {what}, found {kind} {short(bad, 30)}")
        values = seq
    try:
        arr = np.array(values, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise InputError(field, f"expected {what}") from None
    if arr.ndim != 1:
        raise InputError(field, f"expected a 1-D list of numbers, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise InputError(field, f"has {arr.size} values but x has {n}; all arrays need one per station")
    if not np.all(np.isfinite(arr)):
        raise InputError(field, "expected finite numbers, found NaN or inf")
    return arr


def check_string(field: str, value) -> str:
    """``value`` if it is a string (of at most 1000 characters), else InputError."""
    if not isinstance(value, str):
        raise InputError(field, f"expected a string, got {type(value).__name__} {short(value, 40)}")
    if len(value) > 1000:
        raise InputError(field, f"expected at most 1000 characters, got {len(value)}")
    return value


def check_keys(where: str, table: dict, allowed, *, required=()) -> None:
    """Unknown keys of a parsed table are errors, with a "did you mean" suggestion (the
    nearest allowed key, whatever the case: ``Gj`` suggests ``GJ``).

    Examples
    --------
    >>> try:
    ...     check_keys("stations", {"Gj": [1.0]}, ("x", "EI", "GJ"))
    ... except InputError as exc:
    ...     print(exc)
    stations.Gj: unknown key; did you mean 'GJ'?
    """
    import difflib

    allowed = list(allowed)
    for key in table:
        if key in allowed:
            continue
        # case-blind: "Gj" is near "GJ", "stations" near "Stations"
        folded = {a.lower(): a for a in allowed}
        near = difflib.get_close_matches(str(key).strip().lower(), list(folded), n=1, cutoff=0.6)
        hint = f"; did you mean {folded[near[0]]!r}?" if near else f"; expected {', '.join(allowed)}"
        shown = str(key) if str(key).isidentifier() else short(str(key), 40)
        raise InputError(f"{where}.{shown}" if where else shown, f"unknown key{hint}")
    for key in required:
        if key not in table:
            raise InputError(f"{where}.{key}" if where else key, "is required")


def read_text(path, field: str, *, what: str = "file") -> str:
    """The UTF-8 text of the file at ``path``; every way it can fail is an InputError
    naming ``field``: empty path, missing, a folder, not a regular file, unreadable,
    not UTF-8 text (a binary file)."""
    import os
    from pathlib import Path

    text = os.fspath(path)
    if not text.strip():
        raise InputError(field, f"empty path; give a {what}")
    p = Path(text)
    shown = short(text, 80)
    if not p.exists():
        raise InputError(field, f"no such file: {shown}")
    if p.is_dir():
        raise InputError(field, f"{shown} is a folder, not a {what}")
    if not p.is_file():
        raise InputError(field, f"{shown} is not a regular file")
    try:
        data = p.read_bytes()
    except OSError as exc:
        raise InputError(field, f"cannot read {shown}: {exc.strerror or exc}") from None
    if b"\0" in data:
        raise InputError(field, f"{shown} is a binary file, not a text {what}")
    try:
        return data.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise InputError(field, f"{shown} is not UTF-8 text (byte {exc.start}): a binary file?") from None
