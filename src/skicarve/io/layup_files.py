"""Reading layups from TOML files (the format is in :mod:`skicarve.analyses.stiffness`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._errors import InputError, check_keys, check_string, number_array, short
from ..model.layup import MATERIALS, Layer, Layup, Material
from ..model.ski import Ski
from .ski_files import read_toml

#: Keys of a layup file, of its tables and of a layer.
LAYUP_KEYS = ("name", "notes", "planform", "materials", "layers")
PLANFORM_KEYS = ("x", "half_width", "camber")
MATERIAL_KEYS = ("E", "G", "density", "source")
LAYER_KEYS = ("name", "material", "thickness", "width", "level", "E", "G", "density")


def _is_number(v) -> bool:
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def _width_spec(value, where: str) -> tuple:
    if value is None or value == "full":
        return ("full", 0.0)
    if isinstance(value, dict) and len(value) == 1:
        ((kind, s),) = value.items()
        if kind in ("strip", "edges", "inner") and _is_number(s) and 0 < s < 0.2:
            return (kind, float(s))
    raise InputError(
        f"{where}.width",
        'expected "full", {strip = s}, {edges = s} or {inner = s} '
        f"with s in (0, 0.2) m, got {short(value, 40)}",
    )


def _thickness_spec(value, where: str):
    if _is_number(value):
        if not 0 <= value <= 0.05:
            hint = ": looks like millimetres; give it in m" if 0.05 < value <= 50 else ""
            raise InputError(f"{where}.thickness", f"expected [0, 0.05] m, got {value:g}{hint}")
        return float(value)
    if isinstance(value, dict) and set(value) == {"x", "value"}:
        xs = number_array(f"{where}.thickness.x", value["x"])
        vs = number_array(f"{where}.thickness.value", value["value"])
        if xs.shape != vs.shape or xs.size < 2 or np.any(np.diff(xs) <= 0):
            raise InputError(
                f"{where}.thickness",
                "needs x (strictly increasing, >= 2 points) and value lists of equal length",
            )
        if np.any(vs < 0) or np.any(vs > 0.05):
            raise InputError(f"{where}.thickness", "values must lie in [0, 0.05] m")
        return (xs, vs)
    raise InputError(
        f"{where}.thickness", f"expected a number [m] or {{x = [...], value = [...]}}, got {short(value, 40)}"
    )


def _material(name: str, table: dict, where: str, source: str) -> Material:
    for key in ("E", "G", "density"):
        if key not in table:
            raise InputError(f"{where}.{key}", "missing (SI units: Pa, Pa, kg/m³)")
        v = table[key]
        if not _is_number(v):
            raise InputError(f"{where}.{key}", f"expected a number (SI units), got {short(v, 30)}")
    E = table["E"]
    if 0 < E < 1e6:  # the unit mistakes: E in GPa or in MPa (N/mm²)
        unit = "GPa" if E < 1e2 else "MPa (N/mm²)"
        raise InputError(
            f"{where}.E", f"expected [1e6, 1e12] Pa, got {E:g}: E looks like {unit}; give it in Pa"
        )
    return Material(name, table["E"], table["G"], table["density"], source)


def layup_from_dict(data: dict, *, name: str = "layup") -> Layup:
    """Build a :class:`Layup` from the parsed TOML structure (see the module docstring).

    Types are strict (numbers are numbers, names strings) and an unknown key is an
    error that suggests the nearest known one.
    """
    if not isinstance(data, dict):
        raise InputError("LAYUP", f"expected a table, got {type(data).__name__}")
    check_keys("", data, LAYUP_KEYS)
    if "planform" not in data or not isinstance(data["planform"], dict):
        raise InputError("planform", "missing table [planform] with x and half_width")
    pf = data["planform"]
    check_keys("planform", pf, PLANFORM_KEYS, required=("x", "half_width"))
    x = number_array("planform.x", pf["x"])
    w = number_array("planform.half_width", pf["half_width"], x.size)
    c = number_array("planform.camber", pf["camber"], x.size) if "camber" in pf else np.zeros_like(x)
    if x.size < 5:
        raise InputError("planform.x", f"need at least 5 stations, got {x.size}")
    mats = dict(MATERIALS)
    materials = data.get("materials", {})
    if not isinstance(materials, dict):
        raise InputError("materials", f"expected tables [materials.NAME], got {short(materials, 30)}")
    for mname, md in materials.items():
        where = f"materials.{short(mname, 30) if not str(mname).isidentifier() else mname}"
        if not isinstance(md, dict):
            raise InputError(where, "expected a table with E, G, density")
        check_keys(where, md, MATERIAL_KEYS)
        src = check_string(f"{where}.source", md["source"]) if "source" in md else ""
        mats[mname] = _material(mname, md, where, src)
    layers_in = data.get("layers")
    if not isinstance(layers_in, list) or not layers_in:
        raise InputError("layers", "expected at least one [[layers]] table")
    if len(layers_in) > 200:
        raise InputError("layers", f"expected at most 200 layers, got {len(layers_in)}")
    layers = []
    for i, ld in enumerate(layers_in):
        where = f"layers[{i}]"
        if not isinstance(ld, dict):
            raise InputError(where, f"expected a [[layers]] table, got {short(ld, 30)}")
        check_keys(where, ld, LAYER_KEYS)
        lname = check_string(f"{where}.name", ld["name"]) if "name" in ld else f"layer {i}"
        if "material" in ld:
            given = check_string(f"{where}.material", ld["material"])
            key = given.lower().replace("_", "-").replace(" ", "-")
            if key not in mats and given not in mats:
                raise InputError(
                    f"{where}.material",
                    f"unknown material {short(given, 30)}; "
                    f"expected one of {', '.join(mats)} or a [materials.NAME] table",
                )
            mat = mats[key] if key in mats else mats[given]
        else:
            mat = _material(lname, ld, where, "given in the layup")
        if "thickness" not in ld:
            raise InputError(f"{where}.thickness", "missing")
        level = ld.get("level", "stack")
        if level not in ("stack", "previous") or (level == "previous" and i == 0):
            raise InputError(f"{where}.level", 'expected "stack" or "previous" (not on the first layer)')
        layers.append(
            Layer(
                lname,
                mat,
                _thickness_spec(ld["thickness"], where),
                _width_spec(ld.get("width"), where),
                level,
            )
        )
    lay_name = check_string("name", data["name"]) if "name" in data else name
    notes = check_string("notes", data["notes"]) if "notes" in data else ""
    lay = Layup(lay_name, x, w, c, tuple(layers), notes)
    # validate the planform through the Ski checks (units, ordering) early
    Ski(
        x=x,
        half_width=w,
        camber=c,
        EI=np.full_like(x, 100.0),
        GJ=np.full_like(x, 100.0),
        line_density=np.ones_like(x),
        name=lay.name,
    )
    return lay


def load_layup(path) -> Layup:
    """Read a layup TOML file (see the module docstring).

    Parameters
    ----------
    path : str or path-like
        The TOML file: ``[planform]`` (x, half_width, camber [m]), optional
        ``[materials.NAME]`` (E, G [Pa], density [kg/m³], source) and the
        ``[[layers]]`` from the base up.

    Returns
    -------
    Layup

    Raises
    ------
    InputError
        For a missing, unreadable or inconsistent file (one line, naming the field).

    Examples
    --------
    >>> import skicarve as sc
    >>> layup = sc.load_layup("examples/layup_allmountain.toml")  # a file of the repository
    >>> [layer.name for layer in layup.layers][:4]
    ['base', 'steel edges', 'bottom laminate', 'titanal']
    >>> print(f"{layup.x[0]:.2f} to {layup.x[-1]:.2f} m, {len(layup.layers)} layers")
    -0.80 to 0.90 m, 7 layers
    """
    return layup_from_dict(read_toml(path, "LAYUP"), name=Path(path).stem)
