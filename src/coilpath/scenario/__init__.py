"""Scenario files: a formation, its paths, limits, the studies to run and the outputs wanted.

A scenario is a TOML file validated with pydantic in strict mode: a number field takes
a TOML integer or float (never a boolean or a string), a boolean takes ``true`` or
``false``, every float is finite. Every field has a default, so a file with only a
``name`` is the default scenario (the paper's 223-agent echelon), identical to running
with no file. See docs/scenarios.md for every field.

Reading a file is bounded: at most :data:`MAX_FILE_BYTES` are read (so ``/dev/zero``
is refused at once), nesting and dotted keys are limited before the TOML parser sees
the text (so no input can exhaust the recursion limit or the parser's time), and
every problem is reported as one line naming the file and the field path (or line).

The package holds :mod:`~coilpath.scenario.model` (the sections, their defaults and
limits), :mod:`~coilpath.scenario.reading` (bounded reading and TOML parsing),
:mod:`~coilpath.scenario.messages` (the problem texts and :class:`ScenarioError`) and
:mod:`~coilpath.scenario.fields` (what a field path accepts).

Examples
--------
>>> sc = parse_scenario('name = "wide"\\n[path]\\npitch = 0.6')
>>> sc.name, sc.path.pitch, sc.turn.radius
('wide', 0.6, 4.5)
>>> sc.with_overrides({"turn.radius": 5.0}).turn.radius
5.0
"""

from . import model
from .messages import MAX_PROBLEMS, ScenarioError
from .model import *  # noqa: F403 - the sections, their defaults and limits: everything in model.__all__
from .reading import MAX_FILE_BYTES, load_scenario, parse_scenario

__all__ = [*model.__all__, "MAX_FILE_BYTES", "MAX_PROBLEMS", "ScenarioError", "load_scenario", "parse_scenario"]
