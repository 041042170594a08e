"""What a turn design must satisfy besides fitting the space: the designer's constraints as one object.

The fast evaluation (:func:`~coilpath.turn.design.fast.make_context`), the exact
verification (:func:`~coilpath.turn.design.verify.verify_design`) and the GA
(:func:`~coilpath.turn.design.ga.design_turnaround`) all take one
:class:`DesignConstraints`, so a constraint is stated once and a winner is
re-verified against exactly what it was selected under.

Admissible lead speed
---------------------
At a constant lead speed ``v`` every handle ``k`` moves at ``r_k v`` (``r_k`` its
speed ratio), its tangential acceleration is ``r_k' v²``, its lateral acceleration
``κ_k r_k² v²`` and body ``k`` yaws at ``φ_k' v`` (``'`` = d/ds of the lead's arc
position, :mod:`coilpath.motion`). So with the peaks over the whole traversal and over
every agent, ``ρ = max r``, ``λ = max |κ| r²`` (1/m), ``τ = max |r'|`` (1/m) and
``ω = max |φ'|`` (rad/m), the design's **admissible lead speed** — the largest constant
lead speed at which every agent is within every limit given — is

    v_adm = min(speed_limit / ρ, √(max_lateral_accel / λ), √(max_accel / τ), max_yaw_rate / ω),

each term present only when its limit is. The lead itself is one of the agents, so
``v_adm² <= max_lateral_accel · r_min`` for the smallest arc radius ``r_min`` the lead
drives. ``min_turn_radius`` is a limit of the path, not of the speed: every arc and
spiral of the design must curve no tighter. ``sigma`` and ``p_max`` bound the collision
probability over the manoeuvre (:mod:`coilpath.collision.bound`): positions only, so at
any speed. A feasible design must admit ``lead_speed``: ``v_adm >= lead_speed``.

Examples
--------
>>> c = DesignConstraints(speed_limit=1.5)
>>> c.speed_limit, c.lead_speed, c.clearance_margin
(1.5, 1.0, 0.0)
>>> c = DesignConstraints(max_lateral_accel=1.0)
>>> v, limit = c.admissible_speed(peak_ratio=1.6, lateral=1.615)
>>> round(v, 4), limit
(0.7869, 'max_lateral_accel')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from ...checks import check_finite, check_positive, check_range
from ...errors import InputError

__all__ = ["LIMITS", "DesignConstraints", "check_constraints"]

#: The agility limits of :class:`DesignConstraints` that cap the admissible lead speed, besides the speed limit.
LIMITS = ("max_lateral_accel", "max_accel", "max_yaw_rate")


def _optional_positive(name: str, value: float | None, unit: str) -> float | None:
    return None if value is None else check_positive(name, value, unit)


@dataclass(frozen=True)
class DesignConstraints:
    """The constraints of a feasible turn design (besides lying inside the turning circle).

    Parameters
    ----------
    speed_limit : float, default 2
        Largest admissible handle speed (m/s), > 0.
    lead_speed : float, default 1
        Constant lead speed a feasible design must admit (m/s), > 0: every agent within
        every limit at it (see the module notes).
    clearance_margin : float, default 0
        Smallest admissible clearance between non-neighbour bodies (m), finite: a
        design is collision-free when its minimum clearance exceeds it. With ``sigma > 0``
        it is also the margin of the collision probability (P(clearance <= margin)), so
        it must then be >= 0.
    sigma : float, default 0
        Standard deviation of every handle's Gaussian position error (m), >= 0; 0: no
        probability constraint.
    p_max : float, optional
        Largest admissible proven upper bound on P(some non-neighbour pair within
        ``clearance_margin``) at any instant of the manoeuvre, in (0, 1); required when
        ``sigma > 0``.
    max_lateral_accel, max_accel : float, optional
        Lateral and tangential acceleration limits of every agent (m/s²), > 0.
    max_yaw_rate : float, optional
        Yaw-rate limit of every body (rad/s), > 0.
    min_turn_radius : float, optional
        Smallest radius of curvature the path may have (m), > 0.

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
    >>> DesignConstraints(sigma=0.05).p_max
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: p_max = None is out of range: allowed a probability in (0, 1) when sigma > 0
    """

    speed_limit: float = 2.0
    lead_speed: float = 1.0
    clearance_margin: float = 0.0
    sigma: float = 0.0
    p_max: float | None = None
    max_lateral_accel: float | None = None
    max_accel: float | None = None
    max_yaw_rate: float | None = None
    min_turn_radius: float | None = None

    def __post_init__(self) -> None:
        put = object.__setattr__
        put(self, "speed_limit", check_positive("speed_limit", self.speed_limit, "m/s"))
        put(self, "lead_speed", check_positive("lead_speed", self.lead_speed, "m/s"))
        put(self, "clearance_margin", float(check_finite("clearance_margin", self.clearance_margin)))
        put(self, "sigma", check_range("sigma", self.sigma, 0.0, unit="m"))
        if self.p_max is not None:
            put(self, "p_max", check_range("p_max", self.p_max, 0.0, 1.0, lo_open=True, hi_open=True))
        elif self.sigma > 0:
            raise InputError("p_max", "a probability in (0, 1) when sigma > 0", None)
        if self.sigma > 0 and self.clearance_margin < 0:
            allowed = ">= 0 m when sigma > 0 (the probability's margin)"
            raise InputError("clearance_margin", allowed, self.clearance_margin)
        for name, unit in (("max_lateral_accel", "m/s²"), ("max_accel", "m/s²"), ("max_yaw_rate", "rad/s")):
            put(self, name, _optional_positive(name, getattr(self, name), unit))
        put(self, "min_turn_radius", _optional_positive("min_turn_radius", self.min_turn_radius, "m"))

    @property
    def probabilistic(self) -> bool:
        """Whether the collision probability is constrained (``sigma > 0``)."""
        return self.sigma > 0.0

    @property
    def agile(self) -> bool:
        """Whether an acceleration or yaw-rate limit is given (besides the speed limit)."""
        return any(getattr(self, name) is not None for name in LIMITS)

    def admissible_speed(
        self, peak_ratio: float, lateral: float = 0.0, tangential: float = 0.0, yaw: float = 0.0
    ) -> tuple[float, str]:
        """The admissible constant lead speed (m/s) and the limit that sets it (module notes).

        Parameters
        ----------
        peak_ratio : float
            Largest handle speed ratio ``ρ`` over the traversal.
        lateral, tangential : float, default 0
            Largest ``|κ| r²`` and ``|r'|`` over the traversal and the agents (1/m).
        yaw : float, default 0
            Largest body turn rate per metre of lead travel ``|φ'|`` (rad/m).

        Returns
        -------
        v : float
            m/s; 0 if the chain cannot follow (a non-finite or non-positive peak).
        limit : str
            ``"speed_limit"`` or one of :data:`LIMITS`.

        Examples
        --------
        >>> DesignConstraints().admissible_speed(1.6)
        (1.25, 'speed_limit')
        >>> DesignConstraints(max_yaw_rate=0.5).admissible_speed(1.6, yaw=1.0)
        (0.5, 'max_yaw_rate')
        """
        if not (math.isfinite(peak_ratio) and peak_ratio > 0):
            return 0.0, "speed_limit"
        v, name = self.agility_speed(lateral, tangential, yaw)
        return (v, name) if v < self.speed_limit / peak_ratio else (self.speed_limit / peak_ratio, "speed_limit")

    def agility_speed(self, lateral: float = 0.0, tangential: float = 0.0, yaw: float = 0.0) -> tuple[float, str]:
        """The largest constant lead speed (m/s) the acceleration and yaw-rate limits allow, and which sets it.

        ``(inf, "")`` without such limits; arguments as in :meth:`admissible_speed`.

        Examples
        --------
        >>> DesignConstraints(max_accel=2.0, max_lateral_accel=1.0).agility_speed(1.0, 0.5)
        (1.0, 'max_lateral_accel')
        """
        best = (math.inf, "")
        caps = (
            ("max_lateral_accel", lateral, lambda lim, q: math.sqrt(lim / q)),
            ("max_accel", tangential, lambda lim, q: math.sqrt(lim / q)),
            ("max_yaw_rate", yaw, lambda lim, q: lim / q),
        )
        for name, q, cap in caps:
            lim = getattr(self, name)
            if lim is None:
                continue
            v = 0.0 if not math.isfinite(q) else (math.inf if q <= 0 else cap(lim, q))
            if v < best[0]:
                best = (v, name)
        return best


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
