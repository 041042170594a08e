"""Studies: each takes plain parameters and returns a frozen result object.

Studies compose the numerical core (paths, formation, kinematics, collision,
turnaround); they never print or touch files.
"""

from .contact import (
    FirstContactResult,
    MinPitchResult,
    ProbabilityPeakResult,
    collision_probability_peak,
    first_contact,
    min_pitch,
)
from .trajectory import TrajectoryResult, default_spiral_path, trajectory
from .turn import (
    EntryRadiusStudy,
    MaxHeadSpeedResult,
    TurnClearanceResult,
    TurnMotionResult,
    entry_radius_study,
    max_head_speed,
    turn_clearance,
    turn_motion,
    turnaround_geometry,
)

__all__ = [
    "EntryRadiusStudy",
    "FirstContactResult",
    "MaxHeadSpeedResult",
    "MinPitchResult",
    "ProbabilityPeakResult",
    "TrajectoryResult",
    "TurnClearanceResult",
    "TurnMotionResult",
    "collision_probability_peak",
    "default_spiral_path",
    "entry_radius_study",
    "first_contact",
    "max_head_speed",
    "min_pitch",
    "trajectory",
    "turn_clearance",
    "turn_motion",
    "turnaround_geometry",
]
