"""The exact motion of every handle or agent, as the exports write it, and its store in a results folder.

A :class:`MotionTable` holds, for one motion of a run (the spiral trajectory, the turnaround)
and every handle or every agent, position, heading, speed, tangential acceleration, path
curvature and yaw rate at each time. Nothing is differentiated numerically:

* a **handle** moves along the path: its heading is the path tangent, its speed the chain's
  exact speed, its tangential acceleration ``r' v² + r a`` and its curvature the path's, from
  :func:`coilpath.kinematics.speed_ratios` (:class:`coilpath.motion.SpeedRatios`); its yaw
  rate is the tangent's turn rate ``κ v``;
* an **agent** (body ``k``, between handles ``k`` and ``k + 1``) is followed at its centre,
  the mid-point of its two handles (each handle sits ``hole`` from its end of the body). Its
  velocity and acceleration are the mean of its handles' (``v T`` and ``a T + κ v² N``); its
  speed, tangential acceleration ``V·A/|V|`` and curvature ``V×A/|V|³`` follow; its heading is
  the body axis (rear handle to front handle) and its yaw rate ``u×u̇/|u|²`` of that axis ``u``.

Headings are in rad, counter-clockwise from the local x axis; curvature is positive turning
left. :func:`write_motion_store` keeps the handle tables of a run in ``export/motion.npz``
(float64, exactly the run's values); :func:`read_motion_store` reads them back for
``coilpath export``.

Examples
--------
Two bodies on a straight line at 0.5 m/s: every heading 0, no acceleration, no curvature.

>>> from coilpath.formation import Formation
>>> from coilpath.kinematics import simulate
>>> from coilpath.paths import CompositePath, LineSegment
>>> path = CompositePath([LineSegment((0.0, 0.0), (10.0, 0.0))])
>>> st = simulate(path, Formation.uniform(2, 2.0, 0.3, 0.2), [0.0, 1.0], 0.5, s0=4.0)
>>> h = handle_motion("line", path, st, ["a", "b", "c"])
>>> h.x.round(9).tolist(), h.speed[0].tolist(), float(abs(h.heading).max()), float(abs(h.curvature).max())
([[4.0, 2.4, 0.8], [4.5, 2.9, 1.3]], [0.5, 0.5, 0.5], 0.0, 0.0)
>>> a = agent_motion(h)
>>> a.kind, a.labels, a.x.round(9).tolist()
('agent', ('a', 'b'), [[3.2, 1.6], [3.7, 2.1]])
"""

from __future__ import annotations

import json
import zipfile
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from ..errors import CoilpathError
from ..kinematics import ChainState, speed_ratios

__all__ = ["MOTION_STORE", "MotionTable", "agent_motion", "handle_motion", "read_motion_store", "write_motion_store"]

FloatArray = NDArray[np.float64]

#: Where a run keeps its exact handle motions for ``coilpath export`` (inside the results folder).
MOTION_STORE = "export/motion.npz"
# What the store's meta entry says it is; the arrays each motion keeps.
_STORE_FORMAT = "coilpath-motion-1"
_ARRAYS = ("t", "x", "y", "heading", "speed", "accel", "curvature", "yaw_rate")
# A store's meta entry is small: a larger one is not ours (and is not read into memory).
_META_MAX_BYTES = 16 * 2**20


@dataclass(frozen=True)
class MotionTable:
    """One motion of every handle or agent, sampled at times ``t``.

    Attributes
    ----------
    name : str
        The motion: ``"trajectory"`` (the spiral) or ``"turnaround"``.
    kind : str
        ``"handle"`` or ``"agent"``.
    labels : tuple of str, length N
        The handles' or agents' labels, front first.
    t : ndarray, shape (T,)
        Times (s).
    x, y : ndarray, shape (T, N)
        Positions in the local frame (m).
    heading : ndarray, shape (T, N)
        Direction of the path tangent (handles) or the body axis (agents), rad counter-clockwise from x.
    speed : ndarray, shape (T, N)
        Speed (m/s).
    accel : ndarray, shape (T, N)
        Tangential acceleration, the rate of change of the speed (m/s²).
    curvature : ndarray, shape (T, N)
        Signed curvature of the point's path (1/m, positive turning left).
    yaw_rate : ndarray, shape (T, N)
        Rate of change of ``heading`` (rad/s, positive counter-clockwise).
    """

    name: str
    kind: str
    labels: tuple[str, ...]
    t: FloatArray
    x: FloatArray
    y: FloatArray
    heading: FloatArray
    speed: FloatArray
    accel: FloatArray
    curvature: FloatArray
    yaw_rate: FloatArray

    @property
    def n_times(self) -> int:
        return self.x.shape[0]

    @property
    def n_points(self) -> int:
        """Number of handles or agents."""
        return self.x.shape[1]


def handle_motion(name: str, path, state: ChainState, labels: Sequence[str]) -> MotionTable:
    """The exact motion of every handle of ``state``, placed on ``path``.

    Parameters
    ----------
    name : str
        The motion's name (``"trajectory"``, ``"turnaround"``).
    path : CompositePath
        The path ``state`` was placed on.
    state : ChainState
        At constant lead speed, or along a lead schedule (then with its accelerations).
    labels : sequence of str, length H
        The handles' labels.

    Returns
    -------
    MotionTable
        ``kind = "handle"``; heading from the path tangent, acceleration and curvature from
        :func:`coilpath.kinematics.speed_ratios`.

    Examples
    --------
    Round a circle of radius 2 m at 1 m/s, the lead feels no tangential acceleration and a
    curvature of 1/2 m:

    >>> from coilpath.formation import Formation
    >>> from coilpath.kinematics import simulate
    >>> from coilpath.paths import CircularArc, CompositePath
    >>> path = CompositePath([CircularArc((0.0, 0.0), 2.0, 0.0, 2 * np.pi)])
    >>> st = simulate(path, Formation.uniform(1, 1.0, 0.3, 0.1), [1.0], 1.0, s0=2.0)
    >>> h = handle_motion("circle", path, st, ["front", "rear"])
    >>> h.accel.round(12).tolist(), h.curvature.round(12).tolist(), float(h.yaw_rate[0, 0].round(12))
    ([[0.0, 0.0]], [[0.5, 0.5]], 0.5)
    """
    r = speed_ratios(path, state)
    v_lead = state.speed[:, 0]
    # A state without accelerations was placed at a constant lead speed: the lead's is 0.
    accel = r.tangential(v_lead, 0.0) if state.accel_tangential is None else state.accel_tangential
    curvature = np.asarray(r.curvature, dtype=float)
    return MotionTable(
        name=name,
        kind="handle",
        labels=tuple(labels),
        t=np.asarray(state.t, dtype=float),
        x=state.xy[..., 0],
        y=state.xy[..., 1],
        heading=np.arctan2(state.tangent[..., 1], state.tangent[..., 0]),
        speed=state.speed,
        accel=np.asarray(accel, dtype=float),
        curvature=curvature,
        yaw_rate=curvature * state.speed,
    )


def agent_motion(handles: MotionTable) -> MotionTable:
    """The motion of every agent's centre (the mid-point of its two handles), from the handles' exactly.

    Parameters
    ----------
    handles : MotionTable
        ``kind = "handle"``, H handles.

    Returns
    -------
    MotionTable
        ``kind = "agent"``, H − 1 agents labelled as their front handles; heading along the body
        axis. Where an agent is at rest (a lead at rest on a schedule) its tangential acceleration
        is the one along its axis and its curvature 0.

    Examples
    --------
    A body of 2 m between handles at (1, 0) and (-1, 0), both moving up at 1 m/s: the centre
    moves up, the body faces along x and does not turn.

    >>> h = MotionTable("demo", "handle", ("front", "rear"), np.zeros(1), np.array([[1.0, -1.0]]),
    ...     np.zeros((1, 2)), np.full((1, 2), np.pi / 2), np.ones((1, 2)), np.zeros((1, 2)),
    ...     np.zeros((1, 2)), np.zeros((1, 2)))
    >>> a = agent_motion(h)
    >>> a.x.tolist(), a.heading.tolist(), a.speed.tolist(), a.yaw_rate.tolist()
    ([[0.0]], [[0.0]], [[1.0]], [[0.0]])
    """
    if handles.kind != "handle":
        raise CoilpathError(f"agent_motion takes a table of handles, not of {handles.kind}s")
    c, s = np.cos(handles.heading), np.sin(handles.heading)
    v, a = handles.speed, handles.accel
    lat = handles.curvature * v * v  # lateral acceleration, along the left normal (-sin, cos)
    vx, vy = v * c, v * s
    ax, ay = a * c - lat * s, a * s + lat * c

    def mid(q: FloatArray) -> FloatArray:
        return 0.5 * (q[:, :-1] + q[:, 1:])

    def rel(q: FloatArray) -> FloatArray:
        return q[:, :-1] - q[:, 1:]

    cvx, cvy, cax, cay = mid(vx), mid(vy), mid(ax), mid(ay)
    speed = np.hypot(cvx, cvy)
    ux, uy = rel(handles.x), rel(handles.y)  # body axis, rear handle to front handle
    dux, duy = rel(vx), rel(vy)
    heading = np.arctan2(uy, ux)
    moving = speed > 0
    safe = np.where(moving, speed, 1.0)
    accel = np.where(moving, (cvx * cax + cvy * cay) / safe, cax * np.cos(heading) + cay * np.sin(heading))
    curvature = np.where(moving, (cvx * cay - cvy * cax) / (safe * safe * safe), 0.0)
    return MotionTable(
        name=handles.name,
        kind="agent",
        labels=handles.labels[:-1],
        t=handles.t,
        x=mid(handles.x),
        y=mid(handles.y),
        heading=heading,
        speed=speed,
        accel=accel,
        curvature=curvature,
        yaw_rate=(ux * duy - uy * dux) / (ux * ux + uy * uy),
    )


def write_motion_store(path: Path, tables: Sequence[MotionTable], meta: dict | None = None) -> None:
    """Keep handle tables in one ``.npz`` (float64, uncompressed: exactly the values given).

    Parameters
    ----------
    path : Path
        The file (``<results>/`` :data:`MOTION_STORE` in a run).
    tables : sequence of MotionTable
        ``kind = "handle"``, with distinct names.
    meta : dict, optional
        JSON-able facts kept beside (the run's geodetic origin).

    Examples
    --------
    >>> import pathlib, tempfile
    >>> t = MotionTable("m", "handle", ("a",), np.array([0.0]), *(np.full((1, 1), 0.1),) * 7)
    >>> p = pathlib.Path(tempfile.mkdtemp()) / "motion.npz"
    >>> write_motion_store(p, [t], {"origin": None})
    >>> back, meta = read_motion_store(p)
    >>> bool(np.array_equal(back[0].speed, t.speed)), back[0].labels, meta
    (True, ('a',), {'origin': None})
    """
    arrays: dict[str, np.ndarray] = {}
    for tab in tables:
        if tab.kind != "handle":
            raise CoilpathError("the motion store keeps handle tables only (agents follow from them)")
        for key in _ARRAYS:
            arrays[f"{tab.name}.{key}"] = np.ascontiguousarray(getattr(tab, key), dtype=np.float64)
    head = {"format": _STORE_FORMAT, "motions": [{"name": t.name, "labels": list(t.labels)} for t in tables]}
    doc = json.dumps({**head, "meta": meta or {}}, ensure_ascii=False)
    with open(path, "wb") as fh:
        np.savez(fh, meta=np.frombuffer(doc.encode("utf-8"), dtype=np.uint8), **arrays)


def read_motion_store(path: Path) -> tuple[list[MotionTable], dict]:
    """The handle tables and meta facts of a store written by :func:`write_motion_store`.

    Raises
    ------
    CoilpathError
        If the file is not such a store (named in the message); no pickled object is ever loaded.
    """
    bad = CoilpathError(f"{path} is not a motion store coilpath wrote (written by `coilpath run` with an export)")
    try:
        with np.load(path, allow_pickle=False) as z:
            if (
                not isinstance(z, np.lib.npyio.NpzFile)
                or "meta" not in z.files
                or z["meta"].dtype != np.uint8
                or z["meta"].size > _META_MAX_BYTES
            ):
                raise bad
            doc = json.loads(z["meta"].tobytes().decode("utf-8"))
            if not isinstance(doc, dict) or doc.get("format") != _STORE_FORMAT:
                raise bad
            tables = []
            for m in doc["motions"]:
                a = {k: z[f"{m['name']}.{k}"] for k in _ARRAYS}
                T, N = a["t"].shape[0], len(m["labels"])
                if a["t"].shape != (T,) or any(a[k].shape != (T, N) for k in _ARRAYS[1:]):
                    raise bad
                tables.append(MotionTable(m["name"], "handle", tuple(m["labels"]), **a))
    except (OSError, EOFError, ValueError, KeyError, TypeError, AttributeError, zipfile.BadZipFile, UnicodeDecodeError):
        raise bad from None
    return tables, doc.get("meta", {})
