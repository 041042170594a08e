"""The trajectory study: every handle's position and speed on the inward spiral.

Also the pieces every spiral study shares: the default formation
(:func:`check_formation`), the start angle check, the spiral path with room for
the formation behind the lead (:func:`default_spiral_path`) and the choice of the
parameter a cost error names (:func:`blame`, :func:`window_field`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_bool, check_finite, check_positive
from ..errors import InputError
from ..formation import Formation, bench_dragon
from ..kinematics import (
    RESOLUTION_FRACTION,
    ChainState,
    placement_cost,
    simulate,
    time_grid,
    time_grid_size,
    vectorised_formation,
)
from ..paths import CompositePath, check_length, inward_spiral, spiral_resolution

__all__ = [
    "DEFAULT_THETA_LEAD",
    "VECTORISED_PLACEMENT_FACTOR",
    "TrajectoryResult",
    "blame",
    "check_formation",
    "check_theta_lead",
    "default_spiral_path",
    "path_placement_cost",
    "trajectory",
    "trajectory_cost",
    "window_field",
]

#: The lead starts on the 16th turn, θ = 32π (point (8.8, 0) for pitch 0.55 m).
DEFAULT_THETA_LEAD = 32.0 * np.pi


def check_formation(formation: Formation | None) -> Formation:
    """``formation``, or the paper's 223-agent echelon for ``None``; anything else is an :class:`InputError`.

    Examples
    --------
    >>> check_formation(None).n_bodies
    223
    """
    if formation is None:
        return bench_dragon()
    if not isinstance(formation, Formation):
        raise InputError("formation", "a Formation (or None for the 223-agent echelon)", type(formation).__name__)
    return formation


def check_theta_lead(theta_lead: float) -> float:
    """The lead's start angle on the spiral (rad): a finite number > 0, else an InputError naming ``theta_lead``.

    Examples
    --------
    >>> check_theta_lead(DEFAULT_THETA_LEAD) == 32 * np.pi
    True
    """
    theta_lead = check_finite("theta_lead", theta_lead)
    if theta_lead <= 0:
        raise InputError("theta_lead", "> 0 rad (the lead must start on the spiral, off its centre)", theta_lead)
    return theta_lead


def _resolution_error(formation: Formation, pitch: float, theta_lead: float, res: float) -> InputError:
    # Blame the pitch when even the default start cannot be resolved at it, else the start angle.
    L = formation.shortest_link
    default_ok = spiral_resolution(pitch, DEFAULT_THETA_LEAD) <= RESOLUTION_FRACTION * L
    field, value = ("theta_lead", theta_lead) if default_ok else ("pitch", pitch)
    return InputError(
        field,
        f"a spiral on which float precision resolves the shortest link: positions there are resolved only to "
        f"{res:.3g} m, over {RESOLUTION_FRACTION:g} of the {L:g} m link",
        value,
    )


def default_spiral_path(
    formation: Formation, pitch: float = 0.55, theta_lead: float = DEFAULT_THETA_LEAD, *, clockwise: bool = True
) -> CompositePath:
    """The inward spiral with ``s = 0`` at the lead's start and room for the whole formation behind it.

    A link's arc is longer than its chord. Behind the lead the spiral's curvature
    only decreases, so no link needs more arc than on a circle of the lead's
    curvature κ: ``(2/κ) asin(Lκ/2)`` (or ``πL/2`` when ``Lκ >= 2``); the path
    extends the sum of those behind the lead.

    Raises
    ------
    InputError
        A bad argument, or a spiral so large (``pitch``) or a start so far out
        (``theta_lead``) that float precision cannot resolve the shortest link
        (see :func:`coilpath.kinematics.check_resolution`).

    Examples
    --------
    >>> from coilpath.formation import bench_dragon
    >>> path = default_spiral_path(bench_dragon(), 0.55)
    >>> round(float(np.hypot(*path.point([0.0])[0])), 6), round(path.s_min, 3)
    (8.8, -370.711)
    """
    formation = check_formation(formation)
    pitch = check_length("pitch", pitch)
    theta_lead = check_theta_lead(theta_lead)
    check_bool("clockwise", clockwise)
    res = spiral_resolution(pitch, theta_lead)  # scalars: refuse before building anything
    if not res <= RESOLUTION_FRACTION * formation.shortest_link:
        raise _resolution_error(formation, pitch, theta_lead, res)
    b = pitch / (2.0 * np.pi)
    phi = max(theta_lead, 1e-9)
    kappa = (2.0 + phi * phi) / (b * (1.0 + phi * phi) ** 1.5)
    half = 0.5 * formation.links * kappa
    arcs = np.where(half < 1.0, 2.0 * np.arcsin(np.minimum(half, 1.0)) / kappa, 0.5 * np.pi * formation.links)
    path = inward_spiral(pitch, theta_lead, float(arcs.sum()), clockwise=clockwise)
    if not path.resolution <= RESOLUTION_FRACTION * formation.shortest_link:  # the far end, behind the lead
        raise _resolution_error(formation, pitch, theta_lead, path.resolution)
    return path


#: The vectorised follower solver's time per handle-step over the compiled kernel's estimate, on paths the kernel
#: does not know (routes with clothoids, one C¹ segment for the solver): 1.9 µs per handle-step measured for the
#: 20-waypoint route of benchmarks/run.py at load 9 against the kernel's 0.6 µs (docs/performance.md, "Routes").
VECTORISED_PLACEMENT_FACTOR = 3.0


def path_placement_cost(path: CompositePath, n_times: float, n_handles: float, *, field: str = "") -> Cost:
    """:func:`~coilpath.kinematics.placement_cost` on ``path``: slower by :data:`VECTORISED_PLACEMENT_FACTOR`
    where the compiled kernel cannot place the chain (a path that is not all of the polar family).

    Examples
    --------
    >>> from coilpath.paths import route_path
    >>> line = route_path({"segments": [{"kind": "line", "length": 5.0}]})
    >>> bend = route_path({"segments": [{"kind": "clothoid", "length": 5.0, "curvature_rate": 0.01}]})
    >>> round(path_placement_cost(bend, 100, 10).seconds / path_placement_cost(line, 100, 10).seconds, 6)
    3.0
    """
    cost = placement_cost(n_times, n_handles, field=field)
    if path.table.polar:
        return cost
    return Cost(bytes=cost.bytes, seconds=cost.seconds * VECTORISED_PLACEMENT_FACTOR, what=cost.what, field=cost.field)


def window_field(dt: float, dt_default: float, t_start: float, t_end: float) -> str:
    """The time-grid parameter a user would change for a grid that is too big.

    ``dt`` when it is below the study's default, else the end of the window that is
    further from ``t = 0``.

    Examples
    --------
    >>> window_field(0.01, 1.0, 0.0, 300.0), window_field(1.0, 1.0, -500.0, 100.0)
    ('dt', 't_start')
    """
    if dt < dt_default:
        return "dt"
    return "t_start" if abs(t_start) > abs(t_end) else "t_end"


def blame(**factors: float) -> str:
    """The parameter whose factor (its size over the default's) is largest: the one a user would change.

    Examples
    --------
    >>> blame(formation=1.0, dt=40.0, t_end=2.0)
    'dt'
    """
    return max(factors.items(), key=lambda kv: kv[1])[0]


@dataclass(frozen=True)
class _Plan:
    """A trajectory validated and sized, before anything big is allocated."""

    formation: Formation
    path: CompositePath
    pitch: float
    lead_speed: float
    theta_lead: float
    cost: Cost


def _plan(formation, pitch, lead_speed, theta_lead, t_start, t_end, dt, clockwise, path=None) -> _Plan:
    """The trajectory's arguments checked, its path built and its cost estimated."""
    formation = check_formation(formation)
    pitch = check_length("pitch", pitch)
    lead_speed = check_positive("lead_speed", lead_speed, "m/s")
    theta_lead = check_theta_lead(theta_lead)
    check_bool("clockwise", clockwise)
    t0, step, n = time_grid_size(t_start, t_end, dt)
    if path is None:
        path, on = default_spiral_path(formation, pitch, theta_lead, clockwise=clockwise), "spiral"
    elif isinstance(path, CompositePath):
        on = "path"  # a route (coilpath.paths.route_path): s = 0 where the lead starts
    else:
        raise InputError("path", "a CompositePath (e.g. coilpath.paths.route_path) or None", type(path).__name__)
    t_last = t0 + step * (n - 1.0)  # the grid's last time, as time_grid computes it
    if t_last * lead_speed > path.s_max or t0 * lead_speed < path.s_min:
        late = t_last * lead_speed > path.s_max
        raise InputError(
            "t_end" if late else "t_start",
            f"a time at which the lead is still on the {on}: [{path.s_min / lead_speed:.6g}, "
            f"{path.s_max / lead_speed:.6g}] s",
            float(t_end if late else t0),
        )
    H = formation.n_handles
    field = "formation" if H > n else window_field(step, 1.0, t0, float(t_end))
    cost = path_placement_cost(path, n, H, field=field)
    return _Plan(formation, path, pitch, lead_speed, theta_lead, cost)


@dataclass(frozen=True)
class TrajectoryResult:
    """Result of :func:`trajectory`.

    Attributes
    ----------
    state : ChainState
        Positions ``(T, H, 2)`` and speeds ``(T, H)`` at the times ``state.t``.
    formation : Formation
    path : CompositePath
    pitch : float
        m.
    lead_speed : float
        m/s.
    theta_lead : float
        Spiral angle of the lead at t = 0 (rad).
    """

    state: ChainState
    formation: Formation
    path: CompositePath
    pitch: float
    lead_speed: float
    theta_lead: float

    @property
    def t(self) -> np.ndarray:
        """Times (s), shape (T,)."""
        return self.state.t

    def summary(self) -> dict:
        """The ``"trajectory"`` entry of summary.json."""
        t = self.state.t
        dt = float(t[1] - t[0]) if t.size > 1 else 0.0
        return {
            "t_start_s": float(t[0]),
            "t_end_s": float(t[-1]),
            "dt_s": dt,
            "handles": int(self.state.n_handles),
        }


def trajectory(
    formation: Formation | None = None,
    *,
    pitch: float = 0.55,
    lead_speed: float = 1.0,
    theta_lead: float = DEFAULT_THETA_LEAD,
    t_start: float = 0.0,
    t_end: float = 300.0,
    dt: float = 1.0,
    clockwise: bool = True,
    path: CompositePath | None = None,
) -> TrajectoryResult:
    """Every handle's position and exact speed while the lead coils in at constant speed (or follows ``path``).

    Parameters
    ----------
    formation : Formation, optional
        Default: the paper's 223-agent echelon.
    pitch : float, default 0.55
        Spiral pitch (m), > 0.
    lead_speed : float, default 1
        Lead speed (m/s), > 0.
    theta_lead : float, default 32π
        Spiral angle of the lead at t = 0 (rad), > 0.
    t_start, t_end, dt : float
        Time grid (s): ``t_start, t_start + dt, …, t_end``; ``dt > 0``.
    clockwise : bool, default True
        Sense of coiling in (counter-clockwise gives the mirror image, y → −y).
    path : CompositePath, optional
        The lead's path instead of the spiral, ``s = 0`` where the lead is at t = 0 and
        room for the formation behind it (a route: :func:`coilpath.paths.route_path` with
        a lead-in); ``pitch``, ``theta_lead`` and ``clockwise`` are then checked but not used.

    Returns
    -------
    TrajectoryResult

    Raises
    ------
    InputError
        On a parameter out of range, or a window in which the lead leaves the spiral.
    BudgetError
        If the table is over the compute budget (see :func:`trajectory_cost`).

    Examples
    --------
    >>> tr = trajectory(t_end=100.0, dt=50.0)
    >>> tr.t.tolist(), tr.state.xy.shape
    ([0.0, 50.0, 100.0], (3, 224, 2))
    >>> np.hypot(*tr.state.xy[:, 0].T).round(3).tolist(), tr.summary()["handles"]
    ([8.8, 8.288, 7.742], 224)
    """
    plan = _plan(formation, pitch, lead_speed, theta_lead, t_start, t_end, dt, clockwise, path)
    require(plan.cost)
    t = time_grid(t_start, t_end, dt)
    # A small table in numpy whatever its shape (a few handles or instants: numba's start, ~0.6 s, is most of it).
    vec = vectorised_formation(plan.formation.n_handles, plan.cost.seconds)
    state = simulate(plan.path, plan.formation, t, lead_speed=plan.lead_speed, vectorised=vec)
    return TrajectoryResult(state, plan.formation, plan.path, plan.pitch, plan.lead_speed, plan.theta_lead)


@same_parameters(trajectory)
def trajectory_cost(*args, **kwargs) -> Cost:
    """What :func:`trajectory` with the same arguments would cost, without doing it.

    Takes the parameters of :func:`trajectory`, validates every one exactly as it
    does (the same :class:`~coilpath.errors.InputError`) and checks that the lead
    stays on the spiral over the window; allocates nothing proportional to the work.

    Returns
    -------
    Cost
        Handle-steps ``times × handles`` at the measured placement throughput
        (:func:`coilpath.kinematics.placement_cost`); ``field`` is ``"dt"`` (or the
        window end, ``"t_start"`` / ``"t_end"``, when ``dt`` is not below 1 s) for
        too many times, ``"formation"`` for too many bodies.

    Examples
    --------
    >>> c = trajectory_cost()
    >>> c.bytes, c.field
    (11866624.0, 't_end')
    >>> trajectory_cost(dt=1e-3).field
    'dt'
    """
    return _plan(**arguments(trajectory, args, kwargs)).cost
