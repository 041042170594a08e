"""Studies: each takes plain parameters and returns a frozen result object.

Studies compose the numerical core (paths, formation, kinematics, collision,
turnaround); they never print or touch files.
"""

from .trajectory import TrajectoryResult, default_spiral_path, trajectory

__all__ = ["TrajectoryResult", "default_spiral_path", "trajectory"]
