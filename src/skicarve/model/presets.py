"""Named snows: stiffness, yield pressure and shear strength, each with its source.

Sources (numbers, and how far each was read):

* Mössner et al. (2013) [1]_, 236 penetration and 108 shear tests on groomed slopes
  with a ski-shaped tool: the penetration force grows with the displaced volume, with
  the snow hardness HV = 0.04 to 90 N/mm³; for a flat base pressed by e that is
  ``p = HV e``, so HV is skicarve's k, 4e7 to 9e10 N/m³. The failure shear force is
  the failure shear stress S_f times the penetration depth times the tool's length
  (the form of :func:`skicarve.model.shear.edge_shear_capacity`). The range of S_f is
  cut off in the text we could read (it starts "between 0." in N/mm², i.e. below
  1 MPa); skicarve uses the seed paper's values instead.
* Kaps et al. (2001) [2]_, the seed paper: "maximum shear strengths of 40 kPa for soft
  snow and 340 kPa for very hard snow" from the group's preliminary measurements, and
  yielding that "may start" at these pressures, "depending on the shear strength";
  prepared world-cup slopes "might even be higher". The paper uses one number for the
  yield pressure and the shear strength, and so do the presets.

Where no source gives a number for a snow, the value is a skicarve choice, and its
source string says so. Every stiffness lies inside the measured range except the
``paper`` snow: the paper's own k is lost, and skicarve's calibration of the paper
study to its surviving numbers needs 1.2e7 N/m³, below the softest groomed slope
measured (see :data:`skicarve.paper.skis.PAPER_K`).

References
----------
.. [1] M. Mössner, G. Innerhofer, K. Schindelwig, P. Kaps, H. Schretter,
   W. Nachbauer, "Measurement of mechanical properties of snow for simulation of
   skiing", Journal of Glaciology 59 (2013).
.. [2] P. Kaps, M. Mössner, W. Nachbauer, R. Stenberg, "Pressure distribution
   under a ski during carved turns", Science and Skiing II, 2001.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, NamedTuple

from .._errors import InputError
from .constants import DEFAULT_SNOW_STIFFNESS

if TYPE_CHECKING:  # .snow re-exports this module: import its laws where they are used
    from .snow import SnowLaw, SnowLawName

#: The hardness range measured on groomed slopes by Mössner et al. (2013), as k [N/m³].
MEASURED_K_RANGE = (4.0e7, 9.0e10)


class SnowPreset(NamedTuple):
    """A named snow: stiffness, yield pressure, shear strength and where each comes from."""

    name: str
    k: float  #: [N/m³]
    yield_pressure: float  #: p_y [Pa]
    description: str
    k_source: str
    yield_source: str
    shear_strength: float  #: S_f [Pa]
    shear_source: str


_MOESSNER_2013 = (
    "Mössner et al., 'Measurement of mechanical properties of snow for simulation of "
    "skiing', J. Glaciology 59 (2013): snow hardness on groomed slopes 0.04 to 90 N/mm³ "
    "(4e7 to 9e10 N/m³)"
)
_KAPS_2001 = "Kaps et al. 2001, citing Mössner & Nachbauer's shear tests"
_SHEAR_FORM = "; the wall's capacity S_f × depth × length is the form Mössner et al. (2013) measured"


def _preset(name, k, tau, description, k_source, value_source) -> SnowPreset:
    """A preset whose yield pressure and shear strength are one number (as in the paper)."""
    return SnowPreset(name, k, tau, description, k_source, value_source, tau, value_source + _SHEAR_FORM)


#: Named snows, from soft to hard. k is a skicarve choice inside the measured range
#: wherever no source gives the value for that snow; each entry says which.
SNOW_PRESETS: dict[str, SnowPreset] = {
    p.name: p
    for p in (
        _preset(
            "paper",
            1.2e7,
            40e3,
            "the paper study's snow ('rather soft'), below the measured range",
            "skicarve calibration of the paper study (the paper's k is lost); below the "
            f"lower end 4e7 N/m³ of {_MOESSNER_2013}; see skicarve.paper.skis.PAPER_K",
            f"{_KAPS_2001}: 40 kPa in soft snow, the paper's classification of its snow",
        ),
        _preset(
            "soft",
            4e7,
            40e3,
            "soft groomed snow",
            f"lower end of the hardness measured by {_MOESSNER_2013}",
            f"{_KAPS_2001}: maximum shear strength 40 kPa in soft snow",
        ),
        _preset(
            "medium",
            1e8,
            120e3,
            "well-groomed piste",
            f"skicarve choice inside the range of {_MOESSNER_2013}",
            "skicarve choice: the geometric middle of the paper's 40 and 340 kPa",
        ),
        _preset(
            "hard",
            3e8,
            220e3,
            "hard, cold piste",
            f"skicarve choice inside the range of {_MOESSNER_2013}",
            "skicarve choice between the paper's 40 and 340 kPa",
        ),
        _preset(
            "very-hard",
            1e9,
            340e3,
            "very hard snow",
            f"skicarve choice inside the range of {_MOESSNER_2013}",
            f"{_KAPS_2001}: maximum shear strength 340 kPa in very hard snow",
        ),
        _preset(
            "world-cup",
            3e9,
            500e3,
            "injected race slope",
            f"skicarve choice inside the range of {_MOESSNER_2013} (its upper end, 9e10, "
            "is ice-like and past what the default mesh resolves)",
            "skicarve choice: the paper says prepared world-cup slopes 'might even be higher' than 340 kPa",
        ),
    )
}


def _preset_key(name: str) -> str:
    return str(name).strip().lower().replace("_", "-").replace(" ", "-")


def snow_preset(
    name: str,
    *,
    law: SnowLawName = "linear",
    k: float | None = None,
    yield_pressure: float | None = None,
    shear_strength: float | None = None,
    unloading_stiffness: float | None = None,
) -> SnowLaw:
    """A snow law from a named preset (see :data:`SNOW_PRESETS`).

    Parameters
    ----------
    name : str
        ``"paper"``, ``"soft"``, ``"medium"``, ``"hard"``, ``"very-hard"`` or
        ``"world-cup"`` (case, spaces and underscores do not matter).
    law : {"linear", "yielding", "groove"}
        :class:`LinearSnow` with the yield check, :class:`YieldingSnow`, or
        :class:`~skicarve.model.groove.GrooveSnow` (the snow remembers the groove of
        the stations ahead) with the preset's k as its loading stiffness and the
        preset's yield pressure and shear strength for the checks: the snow of the
        command line's ``--snow NAME --law groove``.
    k, yield_pressure, shear_strength : float, optional
        Override the preset's stiffness [N/m³], yield pressure [Pa] or shear
        strength [Pa].
    unloading_stiffness : float, optional
        ``law="groove"`` only: k_u [N/m³] in [k, 1e6 k] or ``inf``; default 10 k
        (as :class:`~skicarve.model.groove.GrooveSnow`).

    Examples
    --------
    >>> import skicarve as sc
    >>> snow = sc.snow_preset("hard")
    >>> snow.k, snow.yield_pressure, snow.shear_strength
    (300000000.0, 220000.0, 220000.0)
    >>> sc.snow_preset("hard", law="yielding", k=2e8)
    YieldingSnow(k=200000000.0, yield_pressure=220000.0, shear_strength=220000.0)
    >>> groove = sc.snow_preset("hard", law="groove")
    >>> groove.k, groove.unloading_stiffness, groove.yield_pressure
    (300000000.0, 3000000000.0, 220000.0)
    """
    key = _preset_key(name)
    if key not in SNOW_PRESETS:
        raise InputError("snow", f"unknown preset {name!r}; expected one of {', '.join(SNOW_PRESETS)}")
    p = SNOW_PRESETS[key]
    return make_snow(
        law,
        k=p.k if k is None else k,
        yield_pressure=p.yield_pressure if yield_pressure is None else yield_pressure,
        shear_strength=p.shear_strength if shear_strength is None else shear_strength,
        unloading_stiffness=unloading_stiffness,
    )


def make_snow(
    law: SnowLawName = "linear",
    *,
    k: float = DEFAULT_SNOW_STIFFNESS,
    yield_pressure: float | None = None,
    shear_strength: float | None = None,
    unloading_stiffness: float | None = None,
) -> SnowLaw:
    """:class:`LinearSnow`, :class:`YieldingSnow` or
    :class:`~skicarve.model.groove.GrooveSnow` by name (``unloading_stiffness`` [N/m³]
    is the groove law's k_u, default 10 k)."""
    from .snow import LinearSnow, YieldingSnow

    if unloading_stiffness is not None and law != "groove":
        raise InputError("unloading_stiffness", f"is a parameter of law='groove', not of {law!r}")
    if law == "linear":
        return LinearSnow(k, yield_pressure, shear_strength)
    if law == "yielding":
        if yield_pressure is None:
            raise InputError("yield_pressure", "the yielding law needs a yield pressure in (0, 1e9] Pa")
        return YieldingSnow(k, yield_pressure, shear_strength)
    if law == "groove":
        from .groove import GrooveSnow  # the groove model imports this module's snow laws

        return GrooveSnow(
            k, unloading_stiffness, yield_pressure=yield_pressure, shear_strength=shear_strength
        )
    raise InputError("law", f"expected 'linear', 'yielding' or 'groove', got {law!r}")
