"""Studies: each takes plain parameters and returns a frozen result object.

Studies compose the numerical core (paths, formation, kinematics, collision,
turnaround); they never print or touch files.

Every study ``name`` has a ``name_cost`` with the same parameters: it validates
them as the study does (the same errors), checks the cheap preconditions and
returns a :class:`coilpath.budget.Cost` (estimated peak memory and time, and the
parameter to change) without allocating anything proportional to the work. Each
study calls :func:`coilpath.budget.require` on it before it allocates (the
parameters are written once, on the study: see :func:`coilpath.budget.same_parameters`).

Modules: :mod:`~coilpath.studies.trajectory` (and the helpers every spiral study
shares), :mod:`~coilpath.studies.first_contact`, :mod:`~coilpath.studies.min_pitch`
(both on the contact scan of :mod:`~coilpath.studies.contact_scan`),
:mod:`~coilpath.studies.probability`, the turn studies and the time-optimal lead speed
(:mod:`~coilpath.studies.speed_profile`), the agility of every agent against the vehicle limits
(:mod:`~coilpath.studies.agility`, on :mod:`~coilpath.studies.limits`), the clearance to
the site's boundary and obstacles (:mod:`~coilpath.studies.space`).
"""

import sys
import types

from ..lazy import lazy_exports

#: Every public name and the module that defines it, loaded on first use: `coilpath trajectory`
#: does not import the collision, turn and probability studies it never runs.
_EXPORTS = lazy_exports(
    sys.modules[__name__],
    {
        ".agility": "AgilityResult agility agility_cost agility_of_motion",
        ".first_contact": "FirstContactResult first_contact first_contact_cost",
        ".min_pitch": "MinPitchResult min_pitch min_pitch_cost time_to_radius",
        ".probability": "ProbabilityPeakResult collision_probability_peak collision_probability_peak_cost",
        ".route": (
            "RouteContactResult RouteSpeedResult route_contact route_contact_cost route_max_speed route_max_speed_cost"
        ),
        ".space": "SpaceClearanceResult space_clearance space_clearance_cost",
        ".speed_profile": "SpeedProfileResult speed_profile speed_profile_cost time_optimal_profile",
        ".trajectory": "TrajectoryResult default_spiral_path trajectory trajectory_cost",
        ".turn": "TurnMotionResult turn_motion turn_motion_cost turnaround_geometry",
        ".turn_clearance": (
            "EntryRadiusStudy TurnClearanceResult entry_radius_study entry_radius_study_cost turn_clearance "
            "turn_clearance_cost"
        ),
        ".turn_speed": "MaxLeadSpeedResult max_lead_speed max_lead_speed_cost",
    },
)
__all__ = _EXPORTS.names
__dir__ = _EXPORTS.dir


def __getattr__(name: str) -> object:  # a def: readers of the source see the names are lazy
    return _EXPORTS.load(name)


class _Studies(types.ModuleType):
    """This package: a study keeps its name when its submodule of the same name is imported."""

    def __setattr__(self, name: str, value: object) -> None:
        # The import system binds a submodule on its package when it is first loaded; where a
        # submodule shares its name with its study (trajectory, first_contact, min_pitch, agility,
        # speed_profile) the package keeps the study, as the eager `from .trajectory import trajectory` did.
        if name in _EXPORTS.where and isinstance(value, types.ModuleType):
            return
        super().__setattr__(name, value)


sys.modules[__name__].__class__ = _Studies
