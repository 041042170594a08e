"""coilpath: plan and simulate echelons of rigid agents hinged end to end.

The numerical core (``paths``, ``formation``, ``geometry``, ``kinematics``,
``collision``, ``turn``, ``studies``) is pure functions and frozen dataclasses on numpy
arrays; ``scenario``, ``runner``, ``output``, ``io``, ``plot``, ``parallel``, ``sweep``
and ``cli`` are the interfaces (docs/architecture.md). The main entry points are
importable from here; each is loaded on first use, so ``import coilpath`` stays light.

Examples
--------
>>> import math
>>> import coilpath
>>> f = coilpath.bench_dragon()
>>> f.n_bodies, f.n_handles
(223, 224)
>>> state = coilpath.trajectory(f, pitch=0.55, theta_lead=32 * math.pi, t_end=300.0, dt=300.0).state
>>> state.xy[-1, 0].round(6).tolist()  # the lead at 300 s: the published (4.420274, 2.320429)
[4.420274, 2.320429]
>>> round(coilpath.s_curve(1.7).length, 6)  # the S-curve of pitch 1.7 m inside R = 4.5 m
13.621245
>>> sc = coilpath.load_scenario(None)
>>> sc.turn.radius
4.5
"""

from __future__ import annotations

import importlib

from .errors import CoilpathError, InputError, PathDomainError, PlacementError

__version__ = "0.2.0"

#: Public names loaded on first use, by the module that defines (or re-exports) them.
_LAZY = {
    "coilpath.budget": ("BudgetError", "limit"),
    "coilpath.collision": ("clearance", "collision_probability", "pointset_contact"),
    "coilpath.formation": ("Formation", "bench_dragon"),
    "coilpath.kinematics": ("ChainState", "place_chain", "simulate", "time_grid"),
    "coilpath.paths": ("ArchimedeanSpiral", "CircularArc", "CompositePath", "LineSegment", "inward_spiral"),
    "coilpath.runner": ("run_scenario", "run_study"),
    "coilpath.scenario": ("Scenario", "ScenarioError", "load_scenario", "parse_scenario"),
    "coilpath.studies": (
        "collision_probability_peak",
        "entry_radius_study",
        "first_contact",
        "max_lead_speed",
        "min_pitch",
        "trajectory",
        "turn_clearance",
        "turn_motion",
    ),
    "coilpath.turn": ("s_curve", "turnaround_path"),
}
_WHERE = {name: module for module, names in _LAZY.items() for name in names}

__all__ = [
    "CoilpathError",
    "InputError",
    "PathDomainError",
    "PlacementError",
    "__version__",
    *sorted(_WHERE),
]


def __getattr__(name: str) -> object:
    """Load a public name (or a submodule such as ``coilpath.studies``) on first access."""
    module = _WHERE.get(name)
    if module is None:
        if name.startswith("__"):  # probes such as __wrapped__ or __path__ of a tool: not submodules
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
        try:
            return importlib.import_module(f"{__name__}.{name}")
        except ModuleNotFoundError as e:
            if e.name != f"{__name__}.{name}":
                raise  # a submodule that exists failed to import: not a missing attribute
            raise AttributeError(f"module {__name__!r} has no attribute {name!r}") from None
    value = getattr(importlib.import_module(module), name)
    globals()[name] = value  # later accesses skip this function
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
