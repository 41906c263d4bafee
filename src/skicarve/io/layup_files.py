"""Reading layups from TOML files (the format is in :mod:`skicarve.analyses.stiffness`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._errors import InputError
from ..analyses.stiffness import MATERIALS, Layer, Layup, Material
from ..model.ski import Ski
from .ski_files import read_toml


def _width_spec(value, where: str) -> tuple:
    if value is None or value == "full":
        return ("full", 0.0)
    if isinstance(value, dict) and len(value) == 1:
        (kind, s), = value.items()
        if kind in ("strip", "edges", "inner") and isinstance(s, (int, float)) and 0 < s < 0.2:
            return (kind, float(s))
    raise InputError(f"{where}.width", "expected \"full\", {strip = s}, {edges = s} or {inner = s} "
                                       f"with s in (0, 0.2) m, got {value!r}")


def _thickness_spec(value, where: str):
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if not 0 <= value <= 0.05:
            raise InputError(f"{where}.thickness", f"expected [0, 0.05] m, got {value:g}")
        return float(value)
    if isinstance(value, dict) and set(value) == {"x", "value"}:
        try:
            xs = np.array(value["x"], float)
            vs = np.array(value["value"], float)
        except (TypeError, ValueError):
            raise InputError(f"{where}.thickness", "x and value must be lists of numbers") from None
        if xs.ndim != 1 or xs.shape != vs.shape or xs.size < 2 or np.any(np.diff(xs) <= 0):
            raise InputError(f"{where}.thickness", "needs x (strictly increasing, >= 2 points) "
                                                   "and value lists of equal length")
        if np.any(vs < 0) or np.any(vs > 0.05) or not np.all(np.isfinite(vs)):
            raise InputError(f"{where}.thickness", "values must lie in [0, 0.05] m")
        return (xs, vs)
    raise InputError(f"{where}.thickness", f"expected a number [m] or {{x = [...], value = [...]}}, "
                                           f"got {value!r}")


def layup_from_dict(data: dict, *, name: str = "layup") -> Layup:
    """Build a :class:`Layup` from the parsed TOML structure (see the module docstring)."""
    if "planform" not in data or not isinstance(data["planform"], dict):
        raise InputError("planform", "missing table [planform] with x and half_width")
    pf = data["planform"]
    try:
        x = np.array(pf["x"], float)
        w = np.array(pf["half_width"], float)
        c = np.array(pf.get("camber", np.zeros_like(x)), float)
    except KeyError as exc:
        raise InputError(f"planform.{exc.args[0]}", "missing") from None
    except (TypeError, ValueError):
        raise InputError("planform", "x, half_width and camber must be lists of numbers") from None
    if x.ndim != 1 or x.size < 5 or w.shape != x.shape or c.shape != x.shape:
        raise InputError("planform", "x, half_width (and camber) need equal lengths, >= 5 stations")
    mats = dict(MATERIALS)
    for mname, md in (data.get("materials") or {}).items():
        if not isinstance(md, dict):
            raise InputError(f"materials.{mname}", "expected a table with E, G, density")
        try:
            mats[mname] = Material(mname, md["E"], md["G"], md["density"], str(md.get("source", "")))
        except KeyError as exc:
            raise InputError(f"materials.{mname}.{exc.args[0]}", "missing (SI units)") from None
    layers_in = data.get("layers")
    if not isinstance(layers_in, list) or not layers_in:
        raise InputError("layers", "expected at least one [[layers]] table")
    layers = []
    for i, ld in enumerate(layers_in):
        where = f"layers[{i}]"
        lname = str(ld.get("name", f"layer {i}"))
        if "material" in ld:
            key = str(ld["material"]).lower().replace("_", "-").replace(" ", "-")
            if key not in mats and ld["material"] not in mats:
                raise InputError(f"{where}.material", f"unknown material {ld['material']!r}; "
                                 f"expected one of {', '.join(mats)} or a [materials.NAME] table")
            mat = mats.get(key, mats.get(ld["material"]))
        else:
            try:
                mat = Material(lname, ld["E"], ld["G"], ld["density"], "given in the layup")
            except KeyError as exc:
                raise InputError(f"{where}.{exc.args[0]}", "missing: give a material or E, G, "
                                                           "density") from None
        if "thickness" not in ld:
            raise InputError(f"{where}.thickness", "missing")
        level = ld.get("level", "stack")
        if level not in ("stack", "previous") or (level == "previous" and i == 0):
            raise InputError(f"{where}.level", "expected \"stack\" or \"previous\" (not on the "
                                               "first layer)")
        layers.append(Layer(lname, mat, _thickness_spec(ld["thickness"], where),
                            _width_spec(ld.get("width"), where), level))
    lay = Layup(str(data.get("name", name)), x, w, c, tuple(layers), str(data.get("notes", "")))
    # validate the planform through the Ski checks (units, ordering) early
    Ski(x=x, half_width=w, camber=c, EI=np.full_like(x, 100.0), GJ=np.full_like(x, 100.0),
        line_density=np.ones_like(x), name=lay.name)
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
