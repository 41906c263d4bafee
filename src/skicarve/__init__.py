"""skicarve: the ski–snow interaction in carved turns.

An implementation of P. Kaps, M. Mössner, W. Nachbauer and R. Stenberg,
*Pressure Distribution Under a Ski During Carved Turns* (Science and Skiing II,
2001), and beyond.

The public names (``__all__``) are imported on first access (PEP 562 module
``__getattr__``): ``import skicarve`` itself costs almost nothing, and a program, or a
command of the ``skicarve`` CLI, pays only for the parts it uses (issue 20: numpy,
scipy and ~100 modules of skicarve are not all needed by every command).
"""

from __future__ import annotations

import importlib
import logging
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:  # (what the names are, for mypy and the editors)
    from ._errors import InputError, NoCarvedTurnError
    from .analyses.bending import BendingFit, fit_bending_stiffness
    from .analyses.compare import ComparisonTable, SkiComparison, compare, comparison
    from .analyses.controls import BalanceEdging, SineEdging
    from .analyses.design import DesignProblem, DesignResult, DesignTarget, ParetoFront, design, pareto_front
    from .analyses.equilibrium import equilibrium
    from .analyses.limits import CarvingDiagram, CarvingLimit, carving_diagram, carving_limit
    from .analyses.result import Equilibrium
    from .analyses.run import Run, TurnSummary
    from .analyses.simulate import RUN_STATUS, simulate
    from .analyses.stiffness import Layup, layup_to_ski
    from .analyses.turn import Turn, TurnSweep, carved_turn, schuss, turn_sweep
    from .builtin import BUILTIN_SKIS, builtin_ski
    from .io.layup_files import load_layup
    from .io.ski_files import load_ski, save_ski
    from .model import dynamics
    from .model.constants import DEFAULT_SNOW_STIFFNESS, GRAVITY
    from .model.groove import GrooveSnow
    from .model.shear import edge_shear_capacity
    from .model.ski import Ski
    from .model.skier import Skier
    from .model.snow import SNOW_PRESETS, LinearSnow, SnowLaw, YieldingSnow, snow_preset
    from .studies import load_study, sweep
    from .validation import validate

    #: The snow law with the optional yield check (``Snow(k, yield_pressure)``).
    Snow = LinearSnow

__version__ = "0.1.0"

logging.getLogger(__name__).addHandler(logging.NullHandler())

#: Where each public name lives (the module under ``skicarve``).
_LAZY: dict[str, str] = {
    "InputError": "_errors",
    "NoCarvedTurnError": "_errors",
    "BendingFit": "analyses.bending",
    "fit_bending_stiffness": "analyses.bending",
    "ComparisonTable": "analyses.compare",
    "SkiComparison": "analyses.compare",
    "compare": "analyses.compare",
    "comparison": "analyses.compare",
    "BalanceEdging": "analyses.controls",
    "SineEdging": "analyses.controls",
    "DesignProblem": "analyses.design",
    "DesignResult": "analyses.design",
    "DesignTarget": "analyses.design",
    "ParetoFront": "analyses.design",
    "design": "analyses.design",
    "pareto_front": "analyses.design",
    "equilibrium": "analyses.equilibrium",
    "CarvingDiagram": "analyses.limits",
    "CarvingLimit": "analyses.limits",
    "carving_diagram": "analyses.limits",
    "carving_limit": "analyses.limits",
    "Equilibrium": "analyses.result",
    "Run": "analyses.run",
    "TurnSummary": "analyses.run",
    "RUN_STATUS": "analyses.simulate",
    "simulate": "analyses.simulate",
    "Layup": "analyses.stiffness",
    "layup_to_ski": "analyses.stiffness",
    "Turn": "analyses.turn",
    "TurnSweep": "analyses.turn",
    "carved_turn": "analyses.turn",
    "schuss": "analyses.turn",
    "turn_sweep": "analyses.turn",
    "BUILTIN_SKIS": "builtin",
    "builtin_ski": "builtin",
    "load_layup": "io.layup_files",
    "load_ski": "io.ski_files",
    "save_ski": "io.ski_files",
    "dynamics": "model.dynamics",  # (a module)
    "DEFAULT_SNOW_STIFFNESS": "model.constants",
    "GRAVITY": "model.constants",
    "GrooveSnow": "model.groove",
    "edge_shear_capacity": "model.shear",
    "Ski": "model.ski",
    "Skier": "model.skier",
    "SNOW_PRESETS": "model.snow",
    "LinearSnow": "model.snow",
    "SnowLaw": "model.snow",
    "YieldingSnow": "model.snow",
    "snow_preset": "model.snow",
    "load_study": "studies",
    "sweep": "studies",
    "validate": "validation",  # (the paper study and matplotlib: only on first use)
    "Snow": "model.snow",
}
_ALIASES = {"Snow": "LinearSnow"}
_MODULES = {"dynamics"}


def __getattr__(name: str) -> Any:
    """A public name, imported on its first access, then kept in the module's namespace."""
    mod = _LAZY.get(name)
    if mod is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    module = importlib.import_module(f"{__name__}.{mod}")
    value = module if name in _MODULES else getattr(module, _ALIASES.get(name, name))
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))


__all__ = [
    "BendingFit",
    "SkiComparison",
    "ComparisonTable",
    "compare",
    "comparison",
    "DesignProblem",
    "DesignResult",
    "DesignTarget",
    "ParetoFront",
    "design",
    "pareto_front",
    "Layup",
    "fit_bending_stiffness",
    "layup_to_ski",
    "load_layup",
    "BUILTIN_SKIS",
    "SNOW_PRESETS",
    "CarvingDiagram",
    "CarvingLimit",
    "Snow",
    "YieldingSnow",
    "GrooveSnow",
    "carving_diagram",
    "carving_limit",
    "edge_shear_capacity",
    "snow_preset",
    "DEFAULT_SNOW_STIFFNESS",
    "GRAVITY",
    "Equilibrium",
    "InputError",
    "LinearSnow",
    "NoCarvedTurnError",
    "Ski",
    "Turn",
    "TurnSweep",
    "carved_turn",
    "dynamics",
    "schuss",
    "turn_sweep",
    "validate",
    "SnowLaw",
    "builtin_ski",
    "equilibrium",
    "load_ski",
    "save_ski",
    "load_study",
    "sweep",
    "simulate",
    "Run",
    "TurnSummary",
    "RUN_STATUS",
    "Skier",
    "SineEdging",
    "BalanceEdging",
]
