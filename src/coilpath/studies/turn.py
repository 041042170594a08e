"""Turnaround studies: the S-curve geometry and the motion through the turn. The
clearance through the turn and the entry-radius study are in
:mod:`coilpath.studies.turn_clearance`, the maximum lead speed in
:mod:`coilpath.studies.turn_speed`.

Each study validates its parameters, builds the S-curve
(:func:`coilpath.turn.geometry.s_curve`) and runs the traversal engine
(:mod:`coilpath.turn.traversal`) on it; each has a ``_cost`` twin with the same
parameters (see :mod:`coilpath.studies`).

Conventions
-----------
* Arc length ``s = 0`` at the entry point ``P``; the join of the two arcs is at
  ``turn.s_join`` and the exit ``−P`` at ``turn.s_exit = turn.length``.
* Time ``t = 0`` when the lead reaches ``P``.
* **Traversal window.** The formation "traverses the turn" while the lead goes from
  ``margin`` metres of arc before the entry point to the position at which the
  last handle (the tail's rear handle) is ``margin`` metres past the exit point
  (default ``margin = 5 m``; :func:`coilpath.turn.traversal.traversal`).

Examples
--------
>>> round(turnaround_geometry(1.7, 4.5, 2.0).length, 6)
13.621245
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_positive
from ..formation import Formation
from ..kinematics import (
    NUMPY_SECONDS_PER_HANDLE,
    ChainState,
    placement_cost,
    time_grid,
    time_grid_size,
    vectorised_formation,
)
from ..paths import CompositePath
from ..turn.geometry import Turnaround, check_turn, s_curve
from ..turn.sizing import check_path_resolution
from ..turn.traversal import (
    chain_extent,
    chain_extent_estimate,
    place_on_turn,
    turn_paths,
)
from .trajectory import check_formation, window_field

__all__ = [
    "TurnMotionResult",
    "turn_motion",
    "turn_motion_cost",
    "turnaround_geometry",
]


# ---------------------------------------------------------------------------
# Geometry
# ---------------------------------------------------------------------------


def turnaround_geometry(
    pitch: float = 1.7,
    turn_radius: float = 4.5,
    ratio: float = 2.0,
    entry_radius: float | None = None,
) -> Turnaround:
    """The S-curve of the turnaround (see :func:`coilpath.turn.geometry.s_curve`).

    Parameters
    ----------
    pitch : float, default 1.7
        Spiral pitch (m), > 0.
    turn_radius : float, default 4.5
        Turning-circle radius ``R`` (m), > 0.
    ratio : float, default 2
        ``k = r1/r2``, > 0.
    entry_radius : float, optional
        Entry radius ``R'`` in ``(0, R]`` (m); default ``R``.

    Returns
    -------
    Turnaround
        Frozen; ``summary()`` gives ``length_m, radii_m, entry_m, exit_m, join_m,
        centres_m, sweeps_rad`` (and the entry and largest radius).

    Examples
    --------
    >>> g = turnaround_geometry(1.7, 4.5, 2.0)
    >>> round(g.length, 6), [round(r, 6) for r in g.radii]
    (13.621245, [3.005418, 1.502709])
    """
    return s_curve(pitch, turn_radius, ratio, entry_radius)


# ---------------------------------------------------------------------------
# Motion through the turn
# ---------------------------------------------------------------------------


@dataclass(frozen=True)
class TurnMotionResult:
    """Result of :func:`turn_motion`.

    Attributes
    ----------
    state : ChainState
        Positions ``(T, H, 2)`` (m) and exact speeds ``(T, H)`` (m/s); ``state.t`` (s)
        with ``t = 0`` when the lead reaches the entry point; ``state.segment`` is
        0 (in-spiral), 1 (arc 1), 2 (arc 2) or 3 (out-spiral) — the paper's four
        situations for the lead are ``state.segment[:, 0]``.
    formation : Formation
    turn : Turnaround
    path : CompositePath
    lead_speed : float
        m/s.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = turn_motion(Formation(bench_dragon().bodies[:5]), t_start=-2.0, t_end=2.0)
    >>> r.summary()["handles"], r.t.tolist()
    (6, [-2.0, -1.0, 0.0, 1.0, 2.0])
    """

    state: ChainState
    formation: Formation
    turn: Turnaround
    path: CompositePath
    lead_speed: float

    @property
    def t(self) -> np.ndarray:
        return self.state.t

    def summary(self) -> dict:
        """Plain-number summary."""
        t = self.state.t
        return {
            "t_start_s": float(t[0]),
            "t_end_s": float(t[-1]),
            "dt_s": float(t[1] - t[0]) if t.size > 1 else 0.0,
            "handles": int(self.state.n_handles),
            "lead_speed_mps": self.lead_speed,
            "exit_time_s": self.turn.length / self.lead_speed,
        }


def turn_motion(
    formation: Formation | None = None,
    *,
    turn: Turnaround | None = None,
    lead_speed: float = 1.0,
    t_start: float = -100.0,
    t_end: float = 100.0,
    dt: float = 1.0,
) -> TurnMotionResult:
    """Every handle's position and exact speed while the formation coils in, turns and coils out.

    Parameters
    ----------
    formation : Formation, optional
        Default: the 223-agent echelon.
    turn : Turnaround, optional
        The turn (:func:`turnaround_geometry`); default the contest's S-curve
        (pitch 1.7 m, R = 4.5 m, k = 2). Its tighter arc must hold the longest link.
    lead_speed : float, default 1
        Constant lead speed (m/s), > 0.
    t_start, t_end, dt : float
        Time grid (s), ``t = 0`` when the lead reaches the entry point.

    Returns
    -------
    TurnMotionResult

    Raises
    ------
    InputError
        On a parameter out of range, including a turning (entry) radius too small
        for the longest link (:func:`coilpath.turn.geometry.minimum_turn_radius`).

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> r = turn_motion(Formation(bench_dragon().bodies[:5]), t_start=-1.0, t_end=20.0, dt=7.0)
    >>> r.state.segment[:, 0].tolist()  # the lead on the in-spiral, arc 1, arc 2, the out-spiral
    [0, 1, 2, 3]
    """
    formation, v, turn, vec, cost = _turn_motion_plan(formation, turn, lead_speed, t_start, t_end, dt)
    require(cost)
    t = time_grid(t_start, t_end, dt)
    before = max(0.0, -float(t[0]) * v) + chain_extent(formation)
    after = max(0.0, float(t[-1]) * v - turn.length) + 5.0
    paths = turn_paths(turn, before, after)
    state = place_on_turn(paths, formation, v * t, lead_speed=v, t=t, vectorised=vec)
    return TurnMotionResult(state, formation, turn, paths.path, v)


def _turn_motion_plan(formation, turn, lead_speed, t_start, t_end, dt):
    formation = check_formation(formation)
    v = check_positive("lead_speed", lead_speed, "m/s")
    turn = check_turn(turn, link=formation.longest_link)
    t0, step, n = time_grid_size(t_start, t_end, dt)
    t_last = t0 + step * (n - 1.0)
    H = formation.n_handles
    cost = placement_cost(n, H, field="formation" if H > n else window_field(step, 1.0, t0, float(t_end)))
    vec = vectorised_formation(H, cost.seconds)  # a small table: numpy, no numba
    if vec:  # each handle's call then has its own overhead too
        cost = dataclasses.replace(cost, seconds=cost.seconds + NUMPY_SECONDS_PER_HANDLE * H)
    chain = chain_extent_estimate(formation)
    before = max(0.0, -t0 * v) + chain
    after = max(0.0, t_last * v - turn.length) + 5.0
    field, value = ("t_start", t0) if before > after else ("t_end", t_end)
    if chain > max(before - chain, after):  # the chain itself is what makes the path long
        field, value = "formation", f"{formation.n_bodies:,} bodies"
    check_path_resolution(formation, turn, max(before, after), field, value)
    return formation, v, turn, vec, cost


@same_parameters(turn_motion)
def turn_motion_cost(*args, **kwargs) -> Cost:
    """What :func:`turn_motion` with the same arguments would cost, without doing it.

    The same validation (and errors) as :func:`turn_motion`; the estimate is the
    handle-steps ``times × handles`` at the measured placement throughput.
    ``field`` is ``"dt"`` (below 1 s) or the window end further from the entry
    (``"t_start"`` / ``"t_end"``) for too many times, ``"formation"`` for too many bodies.

    Examples
    --------
    >>> c = turn_motion_cost()
    >>> c.field, c.what
    ('formation', 'placing 201 times × 224 handles')
    >>> turn_motion_cost(dt=0.01).field
    'dt'
    """
    return _turn_motion_plan(**arguments(turn_motion, args, kwargs))[-1]
