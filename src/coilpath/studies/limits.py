"""Vehicle limits at constant lead speed: what each agent does per unit lead speed, its peaks and the speed caps.

At a constant lead speed ``v`` every agent's motion scales with ``v`` at the same lead
arc position ``s`` (:mod:`coilpath.motion`): handle ``k`` moves at ``r_k v``, its
tangential acceleration is ``r_k' v²``, its lateral acceleration ``κ_k r_k² v²`` and
body ``k`` turns at ``(dφ_k/ds) v``. So each limit gives a closed-form cap on ``v`` from
the peak over the turn of its quantity per unit speed, ``q = |r|, |r'|, |κ| r², |dφ/ds|``
with power ``n = 1, 2, 2, 1``: ``v ≤ (limit / max q)^(1/n)``. The largest admissible
constant speed is the smallest cap; the smallest radius of curvature of the path
(``min_turn_radius``) does not depend on the speed, so it either holds or no speed does.

Examples
--------
>>> QUANTITIES["lateral_accel"].power, cap_speed("lateral_accel", 1.0, 0.25)
(2, 2.0)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..checks import check_positive
from ..errors import InputError
from ..formation import Formation
from ..kinematics import SpeedRatios, place_chain, speed_ratios
from ..paths import CompositePath
from ..turn.traversal import PeakSearch, TurnPaths, place_on_turn

__all__ = [
    "QUANTITIES",
    "Envelope",
    "LimitCap",
    "Quantity",
    "VehicleLimits",
    "cap_speed",
    "check_limits",
    "min_path_radius",
    "refine_peaks",
    "unit_quantities",
    "window_peaks",
]


@dataclass(frozen=True)
class Quantity:
    """One agility quantity: its limit's argument name, unit, power of the lead speed and whose it is."""

    name: str
    limit: str  # the argument (and ``[limits]`` field) that bounds it
    unit: str
    power: int  # the quantity at constant lead speed v is (its value per unit speed) × v**power
    of: str  # "handle" or "body"


#: The four quantities, in report order.
QUANTITIES = {
    "speed": Quantity("speed", "speed_limit", "m/s", 1, "handle"),
    "accel": Quantity("accel", "max_accel", "m/s²", 2, "handle"),
    "lateral_accel": Quantity("lateral_accel", "max_lateral_accel", "m/s²", 2, "handle"),
    "yaw_rate": Quantity("yaw_rate", "max_yaw_rate", "rad/s", 1, "body"),
}

_ZOOM_POINTS = 33  # lead positions per refinement call: the bracket shrinks 16× per call
_ZOOM_CALLS = 20  # at most (16**20 covers any bracket down to any tolerance above 1e-24 of it)
_CHUNK_HANDLE_STEPS = 50_000  # handle positions per placement call of the scan (bounded working memory)
_RADIUS_SAMPLES = 4001  # curvature samples of the path between its joints


@dataclass(frozen=True)
class VehicleLimits:
    """The ``[limits]`` of a formation, each ``None`` when not given (m/s, m/s², m/s², rad/s, m).

    Examples
    --------
    >>> check_limits(max_accel=0.5).given()
    {'max_accel': 0.5}
    """

    speed_limit: float | None = None
    max_accel: float | None = None
    max_lateral_accel: float | None = None
    max_yaw_rate: float | None = None
    min_turn_radius: float | None = None

    def given(self) -> dict[str, float]:
        """The limits that were given, by argument name, in field order."""
        names = ("speed_limit", "max_accel", "max_lateral_accel", "max_yaw_rate", "min_turn_radius")
        return {k: getattr(self, k) for k in names if getattr(self, k) is not None}


def check_limits(
    speed_limit: float | None = None,
    max_accel: float | None = None,
    max_lateral_accel: float | None = None,
    max_yaw_rate: float | None = None,
    min_turn_radius: float | None = None,
) -> VehicleLimits:
    """The limits checked: each ``None`` or a finite number > 0 (an :class:`InputError` names the one that is not).

    Examples
    --------
    >>> check_limits(max_yaw_rate=-1.0)
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: max_yaw_rate = -1.0 is out of range: allowed > 0 rad/s
    """
    units = {"speed_limit": "m/s", "max_accel": "m/s²", "max_lateral_accel": "m/s²", "max_yaw_rate": "rad/s"}
    units["min_turn_radius"] = "m"
    values = (speed_limit, max_accel, max_lateral_accel, max_yaw_rate, min_turn_radius)
    return VehicleLimits(
        **{k: None if v is None else check_positive(k, v, u) for (k, u), v in zip(units.items(), values, strict=True)}
    )


def cap_speed(name: str, limit: float, peak: float) -> float:
    """The largest constant lead speed (m/s) at which quantity ``name`` with ``peak`` per unit speed stays <= ``limit``.

    ``(limit / peak)^(1/power)``; ``inf`` when the quantity is zero everywhere.

    Examples
    --------
    >>> cap_speed("speed", 2.0, 1.6), cap_speed("accel", 1.0, 0.25), cap_speed("accel", 1.0, 0.0)
    (1.25, 2.0, inf)
    """
    if not peak > 0.0:
        return math.inf
    return (limit / peak) ** (1.0 / QUANTITIES[name].power)


def unit_quantities(r: SpeedRatios) -> dict[str, np.ndarray]:
    """Every agent's quantities per unit constant lead speed.

    ``|r|``, ``|r'|`` and ``|κ| r²`` of the handles, shape (T, H), and ``|dφ/ds|`` of the bodies, (T, H − 1).

    Examples
    --------
    >>> r = SpeedRatios(np.ones((1, 2)), np.zeros((1, 2)), np.full((1, 2), 0.5), np.full((1, 1), 0.5))
    >>> {k: v.tolist() for k, v in unit_quantities(r).items()}["lateral_accel"]
    [[0.5, 0.5]]
    """
    return {
        "speed": np.abs(r.ratio),
        "accel": np.abs(r.slope),
        "lateral_accel": np.abs(r.curvature) * r.ratio * r.ratio,
        "yaw_rate": np.abs(r.turn),
    }


@dataclass(frozen=True)
class LimitCap:
    """What one limit allows at constant lead speed.

    Attributes
    ----------
    name : str
        The quantity (a key of :data:`QUANTITIES`).
    limit : float
        The limit (its unit).
    peak : float
        Peak over the window and the agents of the quantity per unit lead speed (its unit per (m/s)^power).
    at_lead_s_m : float
        Lead arc position of the peak (m, 0 at the entry).
    agent : int
        Handle (speed, accelerations) or body (yaw rate) attaining it.
    speed_mps : float
        The cap: the largest constant lead speed at which the limit holds (m/s; ``inf`` if it never binds).
    """

    name: str
    limit: float
    peak: float
    at_lead_s_m: float
    agent: int
    speed_mps: float

    def summary(self) -> dict:
        """Plain numbers (``speed_mps`` None when the limit never binds)."""
        return {
            "limit": self.limit,
            "peak_per_unit_speed": self.peak,
            "at_lead_s_m": self.at_lead_s_m,
            "agent": self.agent,
            "speed_mps": self.speed_mps if math.isfinite(self.speed_mps) else None,
        }


@dataclass(frozen=True)
class Envelope:
    """One quantity's envelope over the agents at lead positions ``s``, kept as three vectors of shape (P,).

    Attributes
    ----------
    value : ndarray
        The largest value over the agents.
    first : ndarray of int
        The first agent attaining it (agents within 1e-12 of it share it).
    last_near : ndarray of int
        The last agent within 5 % of it: the agents a refinement bracket's peak may belong to.
    """

    value: np.ndarray
    first: np.ndarray
    last_near: np.ndarray

    @classmethod
    def of(cls, q: np.ndarray) -> Envelope:
        """The envelope of ``q``, shape (P, agents).

        Examples
        --------
        >>> e = Envelope.of(np.array([[1.0, 3.0, 2.9], [2.0, 1.0, 0.0]]))
        >>> e.value.tolist(), e.first.tolist(), e.last_near.tolist()
        ([3.0, 2.0], [1, 0], [2, 0])
        """
        top = q.max(axis=1, keepdims=True)
        first = np.argmax(q >= top * (1.0 - 1e-12), axis=1)
        last = q.shape[1] - 1 - np.argmax((q >= 0.95 * top)[:, ::-1], axis=1)
        return cls(top[:, 0], first, last)

    @classmethod
    def join(cls, parts: list[Envelope]) -> Envelope:
        """The envelopes of consecutive batches of lead positions as one."""
        return cls(*(np.concatenate([getattr(e, k) for e in parts]) for k in ("value", "first", "last_near")))


def _place(path: CompositePath | TurnPaths, formation: Formation, s: np.ndarray):
    if isinstance(path, TurnPaths):
        return path.path, place_on_turn(path, formation, s)
    return path, place_chain(path, formation, s)


def _scan(path, formation: Formation, s: np.ndarray, names: tuple[str, ...]) -> dict[str, Envelope]:
    """The envelope of each quantity ``names`` at lead positions ``s``, placed in chunks of bounded size."""
    n = max(1, _CHUNK_HANDLE_STEPS // formation.n_handles)
    parts: dict[str, list] = {k: [] for k in names}
    for i in range(0, s.size, n):
        q = unit_quantities(speed_ratios(*_place(path, formation, s[i : i + n])))
        for k in names:
            parts[k].append(Envelope.of(q[k]))
    return {k: Envelope.join(v) for k, v in parts.items()}


def _refine(path, formation, name: str, lo: float, hi: float, xtol: float) -> tuple[float, float, int]:
    """The largest envelope ``max_agents q`` on ``[lo, hi]`` by bracket shrinking: (peak, lead s, agent)."""
    best = (-math.inf, lo, 0)
    for _ in range(_ZOOM_CALLS):
        xs = np.linspace(lo, hi, _ZOOM_POINTS)
        env = _scan(path, formation, xs, (name,))[name]
        i = int(np.argmax(env.value))
        if env.value[i] > best[0]:
            best = (float(env.value[i]), float(xs[i]), int(env.first[i]))
        h = xs[1] - xs[0]
        lo, hi = max(lo, xs[i] - h), min(hi, xs[i] + h)
        if hi - lo <= xtol:
            break
    return best


def _front(formation: Formation, last: int, name: str) -> Formation:
    """The chain up to agent ``last``: an agent's motion depends on the agents ahead of it only."""
    bodies = last + 1 if QUANTITIES[name].of == "body" else max(last, 1)
    return formation.sub(0, bodies) if bodies < formation.n_bodies else formation


def refine_peaks(
    path: CompositePath | TurnPaths,
    formation: Formation,
    s: np.ndarray,
    envelopes: dict[str, Envelope],
    search: PeakSearch,
) -> dict[str, tuple[float, float, int]]:
    """Each quantity's peak per unit speed between lead positions ``s`` (increasing, (P,)), from its envelope there.

    The best ``search.n_candidates`` local maxima of each envelope (ends included) are refined by
    bracket shrinking between their neighbours to ``search.xtol`` (at a joint of the path, where the
    curvature and so ``r'`` jump, the bracket closes on the high side), on the chain up to the last
    agent near the envelope there.

    Returns
    -------
    dict
        ``name → (peak, lead arc position (m), agent)``.
    """
    out = {}
    last = s.size - 1
    for name, g in envelopes.items():
        env = g.value
        j = int(np.argmax(env))
        best = (float(env[j]), float(s[j]), int(g.first[j]))
        if s.size >= 3:
            inner = np.flatnonzero((env[1:-1] >= env[:-2]) & (env[1:-1] >= env[2:])) + 1
            ends = [i for i, n in ((0, 1), (last, last - 1)) if env[i] >= env[n]]
            cands = np.concatenate((inner, ends)).astype(int)
        else:
            cands = np.arange(s.size)
        for i in cands[np.argsort(env[cands])[::-1][: search.n_candidates]]:
            lo, hi = max(i - 1, 0), min(i + 1, last)
            front = _front(formation, int(g.last_near[lo : hi + 1].max()), name)
            got = _refine(path, front, name, float(s[lo]), float(s[hi]), search.xtol)
            if got[0] > best[0]:
                best = got
        out[name] = best
    return out


def window_peaks(
    paths: TurnPaths, formation: Formation, s_a: float, s_b: float, names, search: PeakSearch
) -> dict[str, tuple[float, float, int]]:
    """Peak over lead positions ``[s_a, s_b]`` and the agents of each quantity per unit speed.

    A scan at ``search.step``, then :func:`refine_peaks`.

    Returns
    -------
    dict
        ``name → (peak, lead arc position (m), agent)``.

    Examples
    --------
    >>> from coilpath.turn.geometry import s_curve
    >>> from coilpath.turn.traversal import traversal
    >>> f = Formation.uniform(2, 2.0, 0.3, 0.275)
    >>> paths, s_a, s_b = traversal(s_curve(1.7), f, 5.0)
    >>> peak, s, agent = window_peaks(paths, f, s_a, s_b, ("lateral_accel",), PeakSearch(step=0.5))["lateral_accel"]
    >>> round(peak, 6), agent, round(s, 3)  # the rear handle, faster than the lead, on the tighter arc
    (0.752308, 2, 15.63)
    """
    names = tuple(names)
    if not names:
        return {}
    n = math.ceil((s_b - s_a) / search.step) + 1
    xs = np.linspace(s_a, s_b, max(n, 3))
    return refine_peaks(paths, formation, xs, _scan(paths, formation, xs, names), search)


def min_path_radius(path: CompositePath, s_lo: float, s_hi: float) -> tuple[float, float]:
    """Smallest radius of curvature ``1 / max|κ|`` of ``path`` on ``[s_lo, s_hi]`` (m) and where (m).

    The path's pieces (spirals, arcs, lines) have monotone curvature, so the largest
    ``|κ|`` is at an end of a piece: both sides of every joint in the range and the
    range's ends are sampled, with an even grid between them (for any other curve).

    Examples
    --------
    >>> from coilpath.turn.geometry import s_curve, turnaround_path
    >>> radius, at = min_path_radius(turnaround_path(s_curve(1.7), 10.0, 10.0), -10.0, 23.0)
    >>> round(radius, 6)  # the S-curve's tighter arc
    1.502709
    """
    lo, hi = max(float(s_lo), path.s_min), min(float(s_hi), path.s_max)
    if not hi >= lo:
        raise InputError("s_hi", f">= s_lo = {s_lo:g} m, on the path", s_hi)
    j = path.joints
    j = j[(j > lo) & (j < hi)]
    eps = 1e-9 * (1.0 + abs(lo) + abs(hi))
    s = np.concatenate((np.linspace(lo, hi, _RADIUS_SAMPLES), j - eps, j + eps))
    k = np.abs(path.curvature(np.clip(s, lo, hi)))
    i = int(np.argmax(k))
    return (1.0 / float(k[i]) if k[i] > 0 else math.inf), float(s[i])
