"""What a turn design must satisfy besides fitting the space: the designer's constraints as one object.

The fast evaluation (:func:`~coilpath.turn.design.fast.make_context`), the exact
verification (:func:`~coilpath.turn.design.verify.verify_design`) and the GA
(:func:`~coilpath.turn.design.ga.design_turnaround`) all take one
:class:`DesignConstraints`, so a constraint is stated once and a winner is
re-verified against exactly what it was selected under.

Examples
--------
>>> c = DesignConstraints(speed_limit=1.5)
>>> c.speed_limit, c.lead_speed, c.clearance_margin
(1.5, 1.0, 0.0)
"""

from __future__ import annotations

from dataclasses import dataclass

from ...checks import check_finite, check_positive
from ...errors import InputError

__all__ = ["DesignConstraints", "check_constraints"]


@dataclass(frozen=True)
class DesignConstraints:
    """The constraints of a feasible turn design (besides lying inside the turning circle).

    Parameters
    ----------
    speed_limit : float, default 2
        Largest admissible handle speed (m/s), > 0.
    lead_speed : float, default 1
        Lead speed at which every handle must stay under ``speed_limit`` (m/s), > 0.
    clearance_margin : float, default 0
        Smallest admissible clearance between non-neighbour bodies (m), finite: a
        design is collision-free when its minimum clearance exceeds it.

    Raises
    ------
    InputError
        A field out of range, named.

    Examples
    --------
    >>> DesignConstraints(lead_speed=0.0)
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: lead_speed = 0.0 is out of range: allowed > 0 m/s
    """

    speed_limit: float = 2.0
    lead_speed: float = 1.0
    clearance_margin: float = 0.0

    def __post_init__(self) -> None:
        object.__setattr__(self, "speed_limit", check_positive("speed_limit", self.speed_limit, "m/s"))
        object.__setattr__(self, "lead_speed", check_positive("lead_speed", self.lead_speed, "m/s"))
        object.__setattr__(self, "clearance_margin", float(check_finite("clearance_margin", self.clearance_margin)))


def check_constraints(constraints: DesignConstraints | None) -> DesignConstraints:
    """``constraints`` if it is a :class:`DesignConstraints`; the defaults for ``None``.

    Examples
    --------
    >>> check_constraints(None).speed_limit
    2.0
    >>> check_constraints({"speed_limit": 2.0})
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: constraints = 'dict' is out of range: allowed a DesignConstraints
    """
    if constraints is None:
        return DesignConstraints()
    if not isinstance(constraints, DesignConstraints):
        raise InputError("constraints", "a DesignConstraints", type(constraints).__name__)
    return constraints
