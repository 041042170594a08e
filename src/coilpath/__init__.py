"""coilpath: plan and simulate echelons of rigid agents hinged end to end.

The numerical core (``paths``, ``formation``, ``kinematics``, ``collision``,
``turnaround``, ``design``, ``studies``) is pure functions and frozen dataclasses on
numpy arrays; ``scenario``, ``io``, ``plot`` and ``cli`` are the interfaces.
"""

from .errors import CoilpathError, InputError, PathDomainError, PlacementError

__version__ = "0.2.0"

__all__ = ["CoilpathError", "InputError", "PathDomainError", "PlacementError", "__version__"]
