"""Issue 20 (start-up): ``import skicarve`` and the ``skicarve`` command import only what
is used (PEP 562 module ``__getattr__`` in ``skicarve`` and ``skicarve.cli``), and every
public name still resolves. Each check runs in a fresh interpreter, as a user's does."""

from __future__ import annotations

import json
import subprocess
import sys

import skicarve as sc
from skicarve import cli


def _fresh(code: str) -> dict:
    """Run ``code`` in a new interpreter; it prints one JSON object as its last line."""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def test_import_skicarve_imports_neither_numpy_nor_its_modules():
    got = _fresh(
        "import sys, json; import skicarve; "
        "print(json.dumps({'numpy': 'numpy' in sys.modules, "
        "'mods': sorted(m for m in sys.modules if m.startswith('skicarve'))}))"
    )
    assert got == {"numpy": False, "mods": ["skicarve"]}


def test_every_public_name_resolves_in_a_fresh_process_each():
    # one process per name would be slow: one process, and each name's own module checked
    # for the attribute right after its import (a name resolved only because another
    # import brought it along would pass here and fail alone: so the module is asked)
    got = _fresh(
        "import json, importlib, skicarve as sc\n"
        "bad = []\n"
        "for n in sc.__all__:\n"
        "    mod = importlib.import_module('skicarve.' + sc._LAZY[n])\n"
        "    if n not in sc._MODULES and not hasattr(mod, sc._ALIASES.get(n, n)):\n"
        "        bad.append(n)\n"
        "    getattr(sc, n)\n"
        "print(json.dumps({'bad': bad, 'all': sorted(sc.__all__), 'lazy': sorted(sc._LAZY)}))"
    )
    assert got["bad"] == []
    assert got["all"] == got["lazy"]  # every public name has a home, and nothing else does


def test_public_names_are_the_objects_of_their_modules():
    from skicarve.analyses import equilibrium as eq_mod
    from skicarve.model import dynamics, snow

    assert sc.equilibrium is eq_mod.equilibrium
    assert sc.Snow is sc.LinearSnow is snow.LinearSnow
    assert sc.dynamics is dynamics
    assert set(sc.__all__) <= set(dir(sc))
    try:
        sc.no_such_name  # noqa: B018
    except AttributeError as exc:
        assert "no_such_name" in str(exc)
    else:
        raise AssertionError("expected an AttributeError")


def test_the_solve_command_imports_only_its_own_command_module():
    got = _fresh(
        "import sys, json, io, contextlib\n"
        "from skicarve.cli import main\n"
        "with contextlib.redirect_stdout(io.StringIO()):\n"
        "    rc = main(['solve', 'example', '--Fz', '1200', '--edging-angle', '50'])\n"
        "print(json.dumps({'rc': rc, 'mods': sorted(sys.modules)}))"
    )
    assert got["rc"] == 0
    commands = {m for m in got["mods"] if m.startswith("skicarve.cli._") and m != "skicarve.cli._common"}
    assert commands == {"skicarve.cli._solve", "skicarve.cli._snow_ski"}
    heavy = ("matplotlib", "numba", "scipy.optimize", "scipy.integrate", "skicarve.analyses.turn")
    # scipy.sparse and scipy.linalg: ~0.3 s of start-up (their array-API layer imports
    # numpy.testing, numpy.f2py, ...); the numpy path reads skicarve.solvers._sparse instead
    for name in (*heavy, "scipy.sparse", "scipy.linalg", "scipy._lib._util"):
        assert name not in got["mods"], name


def test_the_numpy_paths_sparse_products_are_scipys_to_the_bit():
    import numpy as np
    import scipy.linalg.lapack
    import scipy.sparse
    from scipy.sparse import _sparsetools

    from skicarve.analyses.equilibrium import ski_arrays
    from skicarve.solvers import _sparse
    from skicarve.solvers.discretisation import discretise

    # the very compiled functions scipy's packages call (read without their __init__)
    assert _sparse.dgbtrf is scipy.linalg.lapack.dgbtrf
    assert _sparse.dgbtrs is scipy.linalg.lapack.dgbtrs
    assert _sparse._MATVEC is _sparsetools.csr_matvec
    rng = np.random.default_rng(20)
    for ski, ne in ((sc.builtin_ski("A"), 200), (sc.Ski.from_catalogue(sidecut_radius=13.0), 57)):
        disc = discretise(ski_arrays(ski), ne)
        c = disc.sections._c
        for name in ("K_csr", "G_h", "G_phi", "G_h_Tw", "G_phi_Tw", "grid"):
            A = disc._grid_operator if name == "grid" else c[name]
            assert isinstance(A, _sparse.CsrMatrix)
            ref = scipy.sparse.csr_matrix((A.data, A.indices, A.indptr), shape=A.shape)
            np.testing.assert_array_equal(A.toarray(), ref.toarray())
            for v in (rng.standard_normal(A.shape[1]), 1e-3 * rng.standard_normal(A.shape[1]) + 1.0):
                want = ref @ v
                assert np.array_equal(A @ v, want), name
                assert np.array_equal(A._numpy_matvec(v), want), name  # the fallback
                strided = np.repeat(v, 2)[::2]  # (the same values, every other element)
                assert not strided.flags.c_contiguous
                assert np.array_equal(A @ strided, want), name  # any strides
        try:
            c["G_h"] @ np.ones(3)
        except ValueError as exc:
            assert "expected" in str(exc)
        else:
            raise AssertionError("expected a ValueError for a vector of the wrong length")


def test_scipy_imports_as_usual_after_the_direct_loads():
    got = _fresh(
        "import json, numpy as np\n"
        "from skicarve.solvers import _sparse\n"
        "import scipy.sparse, scipy.linalg\n"
        "A = scipy.sparse.csr_matrix(np.array([[2.0, 1.0], [0.0, 3.0]]))\n"
        "x = scipy.linalg.solve(A.toarray(), np.array([3.0, 3.0]))\n"
        "print(json.dumps({'Ax': (A @ np.ones(2)).tolist(), 'x': x.tolist(),\n"
        "                  'lu': _sparse.dgbtrf is scipy.linalg.lapack.dgbtrf}))"
    )
    assert got == {"Ax": [3.0, 3.0], "x": [1.0, 1.0], "lu": True}


def test_the_registry_names_the_commands_the_full_parser_has():
    parser = cli.build_parser()
    sub = next(a for a in parser._actions if a.dest == "command")
    assert list(sub.choices) == [name for name, _, _ in cli.REGISTRY]
    assert len(cli.COMMANDS) == len(cli.REGISTRY)
    # a parser for one command has that command only; an unknown word gets them all
    one = next(a for a in cli.build_parser("turn")._actions if a.dest == "command")
    assert list(one.choices) == ["turn"]
    every = next(a for a in cli.build_parser("bogus")._actions if a.dest == "command")
    assert list(every.choices) == list(sub.choices)


def test_an_unknown_command_lists_every_command(capsys):
    assert cli.main(["bogus"]) == 2
    err = capsys.readouterr().err
    assert "invalid choice: 'bogus'" in err and "'explore'" in err and "'solve'" in err
