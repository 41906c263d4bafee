"""Fuzzing the ski-file and layup-file loaders (issue 12): random TOML documents,
mutations of valid files (types, lengths, NaN, strings, nested tables, unicode)
and binary files. The loaders may only raise InputError or return a finite ski,
and every ski they load solves or says why it did not.

The example counts are modest so that CI stays fast; ``--hypothesis-seed`` and a
larger ``max_examples`` reproduce or extend a run.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np
import pytest

hypothesis = pytest.importorskip("hypothesis")
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

import skicarve as sc  # noqa: E402

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

EXAMPLES = Path(__file__).parent.parent / "examples"
SETTINGS = dict(
    deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow]
)


# ---------------------------------------------------------------- a TOML writer
def _key(k: str) -> str:
    return json.dumps(k, ensure_ascii=False)


def _value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return json.dumps(v, ensure_ascii=False)  # a TOML basic string
    if isinstance(v, list):
        return "[" + ", ".join(_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def dumps(doc: dict) -> str:
    """TOML for a dict: top-level scalars, then tables (arrays of tables for lists of dicts)."""
    lines = [
        f"{_key(k)} = {_value(v)}"
        for k, v in doc.items()
        if not isinstance(v, dict) and not (isinstance(v, list) and v and all(isinstance(x, dict) for x in v))
    ]
    for k, v in doc.items():
        if isinstance(v, dict):
            lines += ["", f"[{_key(k)}]", *(f"{_key(a)} = {_value(b)}" for a, b in v.items())]
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for x in v:
                lines += ["", f"[[{_key(k)}]]", *(f"{_key(a)} = {_value(b)}" for a, b in x.items())]
    return "\n".join(lines) + "\n"


# ------------------------------------------------------------------- strategies
scalars = st.one_of(
    st.booleans(),
    st.integers(-(10**6), 10**6),
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e3, 1e3),
    st.text(max_size=12),
    st.sampled_from(["1.0", "nan", "", "ĳ✓", "\u202e", "0x10"]),
)
values = st.recursive(
    scalars,
    lambda inner: st.one_of(
        st.lists(inner, max_size=6), st.dictionaries(st.text(max_size=6), inner, max_size=3)
    ),
    max_leaves=12,
)


def _paths(doc, prefix=()):
    for k, v in doc.items():
        yield (*prefix, k)
        if isinstance(v, dict):
            yield from _paths(v, (*prefix, k))
        elif isinstance(v, list) and v and all(isinstance(x, dict) for x in v):
            for i, x in enumerate(v):
                yield from _paths(x, (*prefix, k, i))


def _parent(doc, path):
    d = doc
    for p in path[:-1]:
        d = d[p]
    return d


@st.composite
def mutated(draw, base: dict):
    """``base`` with 1-3 mutations: a value replaced (random type), a key removed or
    misspelt, an unknown key added, an array scaled, cut, or one element spoilt."""
    doc = json.loads(json.dumps(base))
    for _ in range(draw(st.integers(1, 3))):
        paths = list(_paths(doc))
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent, key = _parent(doc, path), path[-1]
        op = draw(st.sampled_from(["replace", "delete", "rename", "add", "scale", "cut", "spoil"]))
        target = parent[key]
        if op == "replace":
            parent[key] = draw(values)
        elif op == "delete" and isinstance(parent, dict):
            del parent[key]
        elif op == "rename" and isinstance(parent, dict) and isinstance(key, str):
            parent[draw(st.sampled_from([key.upper(), key + " ", key[:-1] or "_", key.title()]))] = (
                parent.pop(key)
            )
        elif op == "add" and isinstance(parent, dict):
            parent[draw(st.text(min_size=1, max_size=8))] = draw(values)
        elif (
            op == "scale"
            and isinstance(target, list)
            and target
            and all(isinstance(x, float) for x in target)
        ):
            f = draw(st.sampled_from([0.5, 0.9, 1.1, 2.0, 1e3, 1e-3, -1.0]))
            parent[key] = [x * f for x in target]
        elif op == "cut" and isinstance(target, list) and target:
            parent[key] = target[: draw(st.integers(0, len(target) - 1))]
        elif op == "spoil" and isinstance(target, list) and target:
            i = draw(st.integers(0, len(target) - 1))
            target[i] = draw(scalars)
    return doc


def _finite_ski(ski):
    assert isinstance(ski, sc.Ski)
    for name in ("x", "half_width", "camber", "EI", "GJ", "line_density"):
        assert np.all(np.isfinite(getattr(ski, name))), name
    assert isinstance(ski.name, str)


def _solves_or_says_why(ski):
    try:
        res = sc.equilibrium(ski, sc.LinearSnow(1e7), Fz=800.0, edging_angle_deg=30.0)
    except sc.InputError as exc:  # e.g. a boot that does not fit the ski: a reason
        assert str(exc)
        return
    assert res.converged or res.message, res
    if res.converged:
        assert math.isfinite(res.Mx) and math.isfinite(res.max_pressure)


def _load(loader, tmp_path, text: str | bytes, name="f.toml"):
    p = tmp_path / name
    (p.write_bytes if isinstance(text, bytes) else p.write_text)(
        text, **({} if isinstance(text, bytes) else {"encoding": "utf-8"})
    )
    try:
        return loader(p)
    except sc.InputError as exc:
        msg = str(exc)
        assert "\n" not in msg and len(msg) <= 200, msg
        return None


@pytest.fixture(scope="module")
def ski_doc():
    return tomllib.loads(_ski_text())


def _ski_text():
    import tempfile

    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "s.toml"
        sc.save_ski(sc.builtin_ski("example").replace(name="fuzz"), p)
        return p.read_text()


@settings(max_examples=60, **SETTINGS)
@given(data=st.data())
def test_ski_loader_mutations(tmp_path, ski_doc, data):
    doc = data.draw(mutated(ski_doc))
    ski = _load(sc.load_ski, tmp_path, dumps(doc))
    if ski is not None:
        _finite_ski(ski)
        _solves_or_says_why(ski)


@settings(max_examples=25, **SETTINGS)
@given(
    factors=st.dictionaries(
        st.sampled_from(["half_width", "camber", "EI", "GJ", "line_density"]), st.floats(0.3, 3.0), min_size=1
    ),
    name=st.text(max_size=30),
)
def test_plausible_ski_files_load_and_solve_or_say_why(tmp_path, ski_doc, factors, name):
    """Scaled profiles and any unicode name: these mostly load, and every one that loads
    must solve or report why."""
    doc = json.loads(json.dumps(ski_doc))
    doc["name"] = name
    for k, f in factors.items():
        doc["stations"][k] = [v * f for v in doc["stations"][k]]
    ski = _load(sc.load_ski, tmp_path, dumps(doc))
    if ski is not None:
        assert ski.name == name
        _finite_ski(ski)
        _solves_or_says_why(ski)


@settings(max_examples=30, **SETTINGS)
@given(
    doc=st.dictionaries(
        st.sampled_from(["name", "mass", "stations", "notes", "x", "Stations"]), values, max_size=5
    )
)
def test_ski_loader_random_documents(tmp_path, doc):
    ski = _load(sc.load_ski, tmp_path, dumps(doc))
    if ski is not None:
        _finite_ski(ski)


@settings(max_examples=20, **SETTINGS)
@given(blob=st.binary(max_size=300))
def test_loaders_on_binary_files(tmp_path, blob):
    assert _load(sc.load_ski, tmp_path, blob) is None or True  # only InputError may escape
    _load(sc.load_layup, tmp_path, blob, "g.toml")
    # a ski whose stations CSV is that binary file
    (tmp_path / "st.csv").write_bytes(blob)
    ski = _load(sc.load_ski, tmp_path, 'name = "b"\nstations = "st.csv"\n', "h.toml")
    assert ski is None or np.all(np.isfinite(ski.EI))


@pytest.fixture(scope="module")
def layup_doc():
    return tomllib.loads((EXAMPLES / "layup_allmountain.toml").read_text(encoding="utf-8"))


@settings(max_examples=40, **SETTINGS)
@given(data=st.data())
def test_layup_loader_mutations(tmp_path, layup_doc, data):
    doc = data.draw(mutated(layup_doc))
    lay = _load(sc.load_layup, tmp_path, dumps(doc))
    if lay is None:
        return
    # a coarse cross-section grid keeps this fast; the numbers need only be finite
    try:
        ski, _ = sc.layup_to_ski(lay, n_y=8, n_z=4)
    except sc.InputError as exc:
        assert "\n" not in str(exc)
        return
    _finite_ski(ski)
    _solves_or_says_why(ski)


def test_the_writer_round_trips(ski_doc, layup_doc):
    assert tomllib.loads(dumps(ski_doc)) == ski_doc
    assert tomllib.loads(dumps(layup_doc)) == layup_doc
