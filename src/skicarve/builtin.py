"""Built-in skis.

* ``"A"``, ``"B"``: reconstructions of the paper's skis; every choice and its reason
  is in :mod:`skicarve.paper.skis`.
* ``"example"``: a documented parametric 2001-style carving ski built with
  :meth:`Ski.from_catalogue` defaults (170 cm, 110/66/100 mm, R ≈ 15 m).
"""

from __future__ import annotations

from functools import cache

from ._errors import InputError, short
from .model.ski import Ski

#: Names accepted by :func:`builtin_ski`, with a one-line description.
BUILTIN_SKIS = {
    "A": "the paper's ski A, reconstructed (R = 15.8 m, EI max 763 / mean 246 N m²)",
    "B": "the paper's ski B, reconstructed (R = 20.9 m, EI max 631 / mean 235 N m²)",
    "example": "parametric 170 cm carving ski, 110/66/100 mm, R ≈ 15 m (Ski.from_catalogue defaults)",
}


def builtin_ski(name: str = "example") -> Ski:
    """Return a built-in ski by name (see :data:`BUILTIN_SKIS`).

    Examples
    --------
    >>> import skicarve as sc
    >>> ski = sc.builtin_ski("A")
    >>> print(f"{ski.name}: R = {ski.sidecut_radius:.1f} m, mean EI {ski.mean_EI:.0f} N m²")
    ski A (reconstruction): R = 15.8 m, mean EI 246 N m²
    >>> sorted(sc.BUILTIN_SKIS)
    ['A', 'B', 'example']
    """
    if not isinstance(name, str):
        raise InputError(
            "ski",
            f"expected the name of a built-in ski ({', '.join(BUILTIN_SKIS)}), "
            f"got {type(name).__name__} {short(name, 30)}",
        )
    return _builtin_ski(name)


@cache
def _builtin_ski(name: str) -> Ski:
    key = name
    if key not in BUILTIN_SKIS:
        raise InputError(
            "ski",
            f"unknown built-in ski {name!r}; expected one of "
            f"{', '.join(BUILTIN_SKIS)} or a path to a .toml file",
        )
    if key == "example":
        return Ski.from_catalogue(name="example")
    from .paper.skis import catalogue_parameters

    return Ski.from_catalogue(**catalogue_parameters(key))
