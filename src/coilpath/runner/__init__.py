"""The one pipeline of every command: scenario → pre-flight → studies → result files.

Interface layer. :func:`preflight` validates every enabled study's parameters and
preconditions and checks its cost against the budget without computing anything
big (``coilpath validate`` stops there); :func:`run_scenario` then runs the studies
through :func:`run_study` and writes their files with the writers of
:mod:`coilpath.io` and the figures of :mod:`coilpath.plot` into a staging folder
that :func:`coilpath.output.staged_output` publishes only when everything succeeded.
The study commands (``coilpath trajectory``, ``contact``, …) are ``run`` with one
study enabled.

:mod:`.plan` holds what a run will do (study arguments, the pre-flight), :mod:`.stages`
the study stages, :mod:`.run` the run itself and the writers of sweeps and designs.
"""

from .plan import (
    STUDY_FIELDS,
    in_scenario_terms,
    planned_studies,
    preflight,
    run_study,
    scenario_field,
    study_arguments,
)
from .run import STAGES, run_default, run_scenario, write_design, write_sweep
from .stages import RunReport

__all__ = [
    "STAGES",
    "STUDY_FIELDS",
    "RunReport",
    "in_scenario_terms",
    "planned_studies",
    "preflight",
    "run_default",
    "run_scenario",
    "run_study",
    "scenario_field",
    "study_arguments",
    "write_design",
    "write_sweep",
]
