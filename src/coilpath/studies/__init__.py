"""Studies: each takes plain parameters and returns a frozen result object.

Studies compose the numerical core (paths, formation, kinematics, collision,
turnaround); they never print or touch files.
"""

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
    "MaxHeadSpeedResult",
    "TrajectoryResult",
    "TurnClearanceResult",
    "TurnMotionResult",
    "default_spiral_path",
    "entry_radius_study",
    "max_head_speed",
    "trajectory",
    "turn_clearance",
    "turn_motion",
    "turnaround_geometry",
]
