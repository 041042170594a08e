"""What the viewer shows, computed in Python: every body's corners, speed, clearance and nearest body per frame.

The page (:mod:`coilpath.viewer.page`) only interpolates and draws: the corners come from
:func:`coilpath.geometry.body_corners`, the minimum clearance and each body's nearest
non-adjacent body from the exact separations of :func:`coilpath.collision.pair_separations`
(the same numbers :func:`coilpath.collision.clearance` gives), all at the sampled times of
the result objects a run already computed: the trajectory (coil-in), the approach to the
first contact (the same spiral, placed from the trajectory's end to the contact instant) and
the turn motion (coil-in, the S-curve, coil-out).

Frames are sampled so that bodies × frames stays under :data:`MAX_BODY_FRAMES` (the page
then stays under about 15 MB); the first-contact frame is always kept.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ..budget import Cost
from ..checks import check_int
from ..collision import Clearance, clearance_cost, pair_separations
from ..errors import InputError
from ..formation import Formation
from ..geometry import body_corners
from ..kinematics import ChainState, placement_cost, simulate, vectorised_formation
from ..plot import body_speeds

__all__ = [
    "APPROACH_FRAMES",
    "MAX_BODY_FRAMES",
    "VIEWER_HORIZON",
    "ViewerData",
    "ViewerScene",
    "nearest_bodies",
    "sample_frames",
    "scene_from_state",
    "viewer_cost",
    "viewer_data",
]

#: Search horizon of the clearance and of the nearest body (m): a larger gap is shown as "≥ 1 m".
VIEWER_HORIZON = 1.0
#: Bodies × frames over all scenes: float32 corners, speeds and neighbours at ~17 B each, base64, < ~15 MB.
MAX_BODY_FRAMES = 600_000
#: Most frames placed between the trajectory's end and the first contact.
APPROACH_FRAMES = 240
#: The lead's situation on the turn path, by segment index (the paper's four motion situations).
PHASES = ("coil-in", "arc 1", "arc 2", "coil-out")

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class ViewerScene:
    """One timeline of the viewer: the formation at ``F`` sampled times on one path.

    Attributes
    ----------
    name, title : str
    t : ndarray, shape (F,)
        Times (s), increasing.
    corners : ndarray of float32, shape (F, N, 4, 2)
        Body corners (m), front-left, rear-left, rear-right, front-right.
    speed : ndarray of float32, shape (F, N)
        Body speeds (m/s): the mean of the two handles' exact speeds (as the figures colour them).
    max_speed : ndarray, shape (F,)
        Largest handle speed (m/s) and ``max_handle`` (F,) the handle attaining it.
    clearance : Clearance
        Minimum separation of non-adjacent bodies per frame (m, saturated at ``horizon``) and its pair.
    nearest : ndarray of int32, shape (F, N)
        Each body's nearest non-adjacent body (-1: none within the horizon), and
        ``nearest_sep`` (F, N) float32, its separation (m).
    path_xy : ndarray, shape (P, 2)
        The path polyline (m).
    turn_radius : float or None
        Radius of the turning area (m), centred on the origin; None: no turning area (a route's).
    contact : dict or None
        ``{"time_s", "bodies", "frame"}`` of the first contact when this timeline holds it.
    phase : tuple of str or None
        The lead's situation per frame (turn scenes).
    outlines : tuple of ndarray, shapes (P_k, 2)
        Closed polylines of the site (m): the ``[space]`` boundary polygon and obstacles.
    """

    name: str
    title: str
    t: FloatArray
    corners: NDArray[np.float32] = field(repr=False)
    speed: NDArray[np.float32] = field(repr=False)
    max_speed: FloatArray = field(repr=False)
    max_handle: NDArray[np.intp] = field(repr=False)
    clearance: Clearance = field(repr=False)
    nearest: NDArray[np.int32] = field(repr=False)
    nearest_sep: NDArray[np.float32] = field(repr=False)
    path_xy: FloatArray = field(repr=False)
    turn_radius: float | None
    contact: dict | None = None
    phase: tuple[str, ...] | None = None
    outlines: tuple[FloatArray, ...] = field(default=(), repr=False)

    @property
    def n_frames(self) -> int:
        return int(self.t.size)

    @property
    def n_bodies(self) -> int:
        return int(self.corners.shape[1])


@dataclass(frozen=True)
class ViewerData:
    """Everything the page draws: body labels and the scenes (coil-in, turn).

    Attributes
    ----------
    title : str
    labels : tuple of str
        Body labels, shape (N,) (body ``k`` is named after its front handle).
    scenes : tuple of ViewerScene
    horizon : float
        Search horizon of the clearance and the nearest body (m).
    """

    title: str
    labels: tuple[str, ...]
    scenes: tuple[ViewerScene, ...]
    horizon: float = VIEWER_HORIZON


def sample_frames(n: int, most: int, keep: tuple[int, ...] = ()) -> NDArray[np.intp]:
    """At most ``most`` (plus ``keep``) evenly spaced frame indices of ``n``, always the first and last.

    Examples
    --------
    >>> sample_frames(10, 4).tolist(), sample_frames(10, 4, keep=(6,)).tolist(), sample_frames(3, 5).tolist()
    ([0, 3, 6, 9], [0, 3, 6, 9], [0, 1, 2])
    >>> sample_frames(10, 3, keep=(7,)).tolist()
    [0, 4, 7, 9]
    """
    n, most = check_int("n", n, 1), check_int("most", most, 2)
    idx = np.unique(np.linspace(0, n - 1, min(n, most)).round().astype(np.intp))
    return np.union1d(idx, np.asarray([k for k in keep if 0 <= k < n], dtype=np.intp))


def nearest_bodies(
    ps, n_times: int, n_bodies: int, horizon: float = math.inf
) -> tuple[NDArray[np.int32], NDArray[np.float64]]:
    """Each body's nearest non-adjacent body and their separation, from candidate pair separations.

    Parameters
    ----------
    ps : PairSeparations
        At least every pair below the horizon (:func:`coilpath.collision.pair_separations`).
    n_times, n_bodies : int
    horizon : float, default inf
        Pairs at or beyond it are left out (m).

    Returns
    -------
    nearest : ndarray of int32, shape (T, N)
        -1 where no pair below the horizon holds the body; ties go to the smaller index.
    separation : ndarray, shape (T, N)
        m; ``inf`` where ``nearest`` is -1.

    Examples
    --------
    >>> from coilpath.collision import PairSeparations
    >>> ps = PairSeparations(np.array([0, 0]), np.array([0, 1]), np.array([2, 3]), np.array([0.3, 0.1]))
    >>> n, s = nearest_bodies(ps, 1, 4)
    >>> n.tolist(), s.tolist()
    ([[2, 3, 0, 1]], [[0.3, 0.1, 0.3, 0.1]])
    >>> nearest_bodies(ps, 1, 4, horizon=0.2)[0].tolist()
    [[-1, 3, -1, 1]]
    """
    T, N = n_times, n_bodies
    below = ps.sep < horizon
    base = ps.t_index[below].astype(np.int64) * N
    # Both ends of every pair: the smallest separation per body-time, then the smallest other body attaining it.
    key = np.concatenate((base + ps.i[below], base + ps.j[below]))
    other = np.concatenate((ps.j[below], ps.i[below])).astype(np.int64)
    s = np.concatenate((ps.sep[below], ps.sep[below]))
    sep = np.full(T * N, np.inf)
    np.minimum.at(sep, key, s)
    hit = s == sep[key]
    who = np.full(T * N, np.iinfo(np.int64).max)
    np.minimum.at(who, key[hit], other[hit])
    who[np.isinf(sep)] = -1
    return who.reshape(T, N).astype(np.int32), sep.reshape(T, N)


def scene_from_state(
    name: str,
    title: str,
    state: ChainState,
    formation: Formation,
    path_xy: FloatArray,
    turn_radius: float | None,
    *,
    contact: dict | None = None,
    phase: tuple[str, ...] | None = None,
    horizon: float = VIEWER_HORIZON,
    outlines=(),
    vectorised: bool | None = None,
) -> ViewerScene:
    """A scene of every frame of ``state``: corners, body speeds, exact clearance and nearest bodies.

    Parameters
    ----------
    name, title : str
    state : ChainState
        ``F`` times of ``H`` handles.
    formation : Formation
    path_xy : ndarray, shape (P, 2)
        Path polyline (m).
    turn_radius : float or None
        m; None: no turning area.
    contact : dict, optional
        ``{"time_s", "bodies"}``; the frame at that time is looked up.
    phase : tuple of str, optional
        One label per frame.
    horizon : float, default :data:`VIEWER_HORIZON`
        m.
    outlines : sequence of array_like, shapes (P_k, 2)
        The site's polylines (m), drawn as they are.
    vectorised : bool, optional
        The clearance's broad phase in numpy (True, a small formation's: no numba) or compiled
        (default); the same pairs and separations (:func:`coilpath.collision.pair_separations`).

    Returns
    -------
    ViewerScene

    Examples
    --------
    >>> from coilpath.paths import CompositePath, LineSegment
    >>> from coilpath.kinematics import place_chain
    >>> f = Formation.uniform(3, 1.0, 0.2, 0.2)
    >>> st = place_chain(CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))]), f, [5.0, 6.0])
    >>> sc = scene_from_state("line", "a line", st, f, np.zeros((2, 2)), 5.0)
    >>> sc.n_frames, sc.n_bodies, sc.corners.dtype.name, sc.nearest[0].tolist()
    (2, 3, 'float32', [2, -1, 0])
    >>> sc.clearance.value.round(6).tolist(), sc.clearance.pair.tolist()
    ([0.2, 0.2], [[0, 2], [0, 2]])
    """
    T, N = state.n_times, formation.n_bodies
    ps = pair_separations(state.xy, formation, horizon, vectorised=vectorised)
    near, near_sep = nearest_bodies(ps, T, N, horizon)
    k = np.argmax(state.speed, axis=1)
    if contact is not None:
        frame = int(np.argmin(np.abs(state.t - contact["time_s"])))
        contact = {"time_s": float(contact["time_s"]), "bodies": [int(b) for b in contact["bodies"]], "frame": frame}
    return ViewerScene(
        name=name,
        title=title,
        t=np.asarray(state.t, dtype=float),
        corners=body_corners(state.xy, formation).astype(np.float32),
        speed=body_speeds(state.speed, N).astype(np.float32),
        max_speed=state.speed[np.arange(T), k],
        max_handle=k,
        clearance=Clearance.from_pairs(T, ps, horizon),
        nearest=near,
        nearest_sep=np.minimum(near_sep, horizon).astype(np.float32),
        path_xy=np.asarray(path_xy, dtype=float),
        turn_radius=None if turn_radius is None else float(turn_radius),
        contact=contact,
        phase=phase,
        outlines=tuple(np.asarray(o, dtype=float).reshape(-1, 2) for o in outlines),
    )


def _path_polyline(path, state: ChainState, n: int = 2000) -> FloatArray:
    """The path from the tail's earliest position to the lead's latest (+2 m), as a polyline of ``n`` points."""
    lo = max(path.s_min, float(state.s.min()))
    hi = min(path.s_max, float(state.s.max()) + 2.0)
    return path.point(np.linspace(lo, hi, n))


def _coil_in(formation, trajectory, first_contact, most: int, vectorised: bool | None = None) -> ChainState | None:
    """The trajectory's frames (sampled), the approach to the first contact and the contact instant, in time order."""
    contact = first_contact if first_contact is not None and first_contact.found else None
    parts = []
    if trajectory is not None:
        st = trajectory.state
        parts.append(st.at(sample_frames(st.n_times, most)))
        if contact is not None and contact.time_s > st.t[-1]:
            # The same spiral as the trajectory (both studies read path.pitch, start_turns, clockwise and the
            # lead speed), placed from the trajectory's end to just before the contact at about its own step.
            dt = float(st.t[1] - st.t[0]) if st.n_times > 1 else 1.0
            span = contact.time_s - float(st.t[-1])
            n = min(APPROACH_FRAMES, max(1, math.ceil(span / dt) - 1))
            t = float(st.t[-1]) + span * np.arange(1, n + 1) / (n + 1)
            v = trajectory.lead_speed
            parts.append(simulate(trajectory.path, formation, t, lead_speed=v, vectorised=vectorised))
    if contact is not None:
        parts.append(contact.state)
    if not parts:
        return None
    cat = {k: np.concatenate([getattr(p, k) for p in parts]) for k in ("t", "s", "xy", "tangent", "speed", "segment")}
    order = np.argsort(cat["t"], kind="stable")
    return ChainState(**{k: v[order] for k, v in cat.items()})


def viewer_data(
    formation: Formation,
    labels,
    *,
    trajectory=None,
    first_contact=None,
    turn=None,
    turn_radius: float | None,
    title: str = "",
    route: bool = False,
    outlines=(),
) -> ViewerData:
    """The viewer's scenes from a run's result objects.

    Parameters
    ----------
    formation : Formation
    labels : sequence of str
        Handle labels, shape (H,) (``formation.labels()``); a body takes its front handle's.
    trajectory : TrajectoryResult, optional
        The coil-in; with ``first_contact``, extended to the contact instant on the same spiral.
    first_contact : FirstContactResult, optional
        Marked on the coil-in timeline when a contact was found.
    turn : TurnMotionResult, optional
        The turn scene (coil-in, the two arcs, coil-out).
    turn_radius : float or None
        Radius of the turning area (m); None: none drawn (a route's, unless its space is that circle).
    title : str
    route : bool, default False
        ``trajectory`` follows a ``[route]``: its scene is ``"route"``, not the coil-in.
    outlines : sequence of array_like, shapes (P_k, 2)
        The site's closed polylines (m; the ``[space]`` boundary and obstacles), drawn in every scene.

    Returns
    -------
    ViewerData
        No scene when none of the results is given.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> from coilpath.studies import turn_motion
    >>> f = Formation(bench_dragon().bodies[:6])
    >>> d = viewer_data(f, f.labels("en"), turn=turn_motion(f, t_start=-4.0, t_end=4.0), turn_radius=4.5)
    >>> [(s.name, s.n_frames, s.n_bodies) for s in d.scenes], d.scenes[0].phase[-1], d.labels[0]
    ([('turn', 9, 6)], 'arc 1', 'head')
    """
    labels = tuple(str(x) for x in labels)
    if len(labels) != formation.n_handles:
        raise InputError("labels", f"{formation.n_handles} handle labels", len(labels))
    N = formation.n_bodies
    n_scenes = (trajectory is not None or first_contact is not None) + (turn is not None)
    most = max(2, MAX_BODY_FRAMES // (N * max(n_scenes, 1)) - APPROACH_FRAMES * (first_contact is not None))
    scenes = []
    # A small formation's placements and clearance in numpy, as its studies': a run of it then never starts numba.
    shown = sum(min(r.state.n_times, most) for r in (trajectory, turn) if r is not None)
    approach = first_contact is not None and first_contact.found
    vec = vectorised_formation(formation.n_handles, viewer_cost(formation, shown, approach=approach).seconds)
    coil = _coil_in(formation, trajectory, first_contact, most, vec)
    if coil is not None:
        fc = first_contact if first_contact is not None and first_contact.found else None
        path = trajectory.path if trajectory is not None else None
        pitch = trajectory.pitch if trajectory is not None else first_contact.pitch
        coiling = f"coiling in on the {pitch:g} m spiral" + (" to the first contact" if fc is not None else "")
        scenes.append(
            scene_from_state(
                "route" if route else "coil-in",
                "along the route" if route else coiling,
                coil,
                formation,
                _path_polyline(path, coil) if path is not None else coil.xy[0],
                turn_radius,
                contact=None if fc is None else {"time_s": fc.time_s, "bodies": fc.bodies},
                outlines=outlines,
                vectorised=vec,
            )
        )
    if turn is not None:
        st = turn.state
        st = st.at(sample_frames(st.n_times, most))
        scenes.append(
            scene_from_state(
                "turn",
                f"the turnaround on the {turn.turn.pitch:g} m spiral: coil-in, the S-curve, coil-out",
                st,
                formation,
                _path_polyline(turn.path, st),
                turn.turn.turn_radius,
                phase=tuple(PHASES[min(int(g), 3)] for g in st.segment[:, 0]),
                outlines=outlines,
                vectorised=vec,
            )
        )
    return ViewerData(title=title, labels=labels[:N], scenes=tuple(scenes))


def viewer_cost(formation: Formation, n_frames: int, *, approach: bool = False, field: str = "formation") -> Cost:
    """What :func:`viewer_data` of about ``n_frames`` sampled times would cost, without doing it.

    Parameters
    ----------
    formation : Formation
    n_frames : int
        Frames of the results shown (before sampling), >= 0.
    approach : bool
        The approach to a first contact is placed too (at most :data:`APPROACH_FRAMES` frames).
    field : str
        Named when the estimate is over the budget.

    Returns
    -------
    Cost
        The exact clearance of the sampled frames and the placement of the approach;
        memory: the float64 corners of a frame batch and the pairs.

    Examples
    --------
    >>> from coilpath.formation import bench_dragon
    >>> c = viewer_cost(bench_dragon(), 502, approach=True)
    >>> 0.05 < c.seconds < 10, c.bytes < 2**30, c.field  # 0.18 s: the compiled clearance
    (True, True, 'formation')
    """
    n = check_int("n_frames", n_frames, 0)
    N, H = formation.n_bodies, formation.n_handles
    frames = min(n, MAX_BODY_FRAMES // N + 2) + (APPROACH_FRAMES + 1) * bool(approach)
    cost = clearance_cost(frames, N, VIEWER_HORIZON, field=field)
    if approach:
        cost = cost + placement_cost(APPROACH_FRAMES, H, field=field)
    # Corners (float64 then float32), speeds and neighbours, the page's base64 text: ~150 B per body-frame.
    extra = Cost(bytes=150.0 * frames * N, seconds=2e-7 * frames * N, what="the viewer page", field=field)
    return cost + extra
