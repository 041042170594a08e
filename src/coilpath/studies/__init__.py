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

from .agility import AgilityResult, agility, agility_cost, agility_of_motion
from .first_contact import FirstContactResult, first_contact, first_contact_cost
from .min_pitch import MinPitchResult, min_pitch, min_pitch_cost, time_to_radius
from .probability import ProbabilityPeakResult, collision_probability_peak, collision_probability_peak_cost
from .route import (
    RouteContactResult,
    RouteSpeedResult,
    route_contact,
    route_contact_cost,
    route_max_speed,
    route_max_speed_cost,
)
from .space import SpaceClearanceResult, space_clearance, space_clearance_cost
from .speed_profile import SpeedProfileResult, speed_profile, speed_profile_cost, time_optimal_profile
from .trajectory import TrajectoryResult, default_spiral_path, trajectory, trajectory_cost
from .turn import TurnMotionResult, turn_motion, turn_motion_cost, turnaround_geometry
from .turn_clearance import (
    EntryRadiusStudy,
    TurnClearanceResult,
    entry_radius_study,
    entry_radius_study_cost,
    turn_clearance,
    turn_clearance_cost,
)
from .turn_speed import MaxLeadSpeedResult, max_lead_speed, max_lead_speed_cost

__all__ = [
    "AgilityResult",
    "EntryRadiusStudy",
    "FirstContactResult",
    "MaxLeadSpeedResult",
    "MinPitchResult",
    "ProbabilityPeakResult",
    "RouteContactResult",
    "RouteSpeedResult",
    "SpaceClearanceResult",
    "SpeedProfileResult",
    "TrajectoryResult",
    "TurnClearanceResult",
    "TurnMotionResult",
    "agility",
    "agility_cost",
    "agility_of_motion",
    "collision_probability_peak",
    "collision_probability_peak_cost",
    "default_spiral_path",
    "entry_radius_study",
    "entry_radius_study_cost",
    "first_contact",
    "first_contact_cost",
    "max_lead_speed",
    "max_lead_speed_cost",
    "min_pitch",
    "min_pitch_cost",
    "route_contact",
    "route_contact_cost",
    "route_max_speed",
    "route_max_speed_cost",
    "space_clearance",
    "space_clearance_cost",
    "speed_profile",
    "speed_profile_cost",
    "time_optimal_profile",
    "time_to_radius",
    "trajectory",
    "trajectory_cost",
    "turn_clearance",
    "turn_clearance_cost",
    "turn_motion",
    "turn_motion_cost",
    "turnaround_geometry",
]
