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
    for heavy in ("matplotlib", "numba", "scipy.optimize", "scipy.integrate", "skicarve.analyses.turn"):
        assert heavy not in got["mods"], heavy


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
