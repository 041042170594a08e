"""The finite space: exact clearance of body rectangles to a boundary polygon (or circle) and to obstacles.

A :class:`Space` is a site: an optional *boundary* (a simple polygon, or a circle of
radius ``R`` about the origin, today's turning circle) that every body must stay
inside, and any number of *obstacle* polygons that no body may touch. Polygons are
simple (no two edges cross, no vertex repeats), in either sense on input, stored
counter-clockwise and open (the first vertex is not repeated at the end).

Obstacle clearance
    The Euclidean distance between a body rectangle and an obstacle polygon (the
    filled region): ``0`` when they touch, cross or one contains the other. Two
    disjoint polygons are closest at a vertex of one and an edge of the other, so
    the distance is the least of the rectangle's 4 corners to the polygon's edges
    and of the polygon's vertices to the rectangle (exact, no sampling).
Boundary clearance (signed)
    ``+d`` when the rectangle lies wholly inside the boundary: ``d`` is its distance
    to the boundary's edges (how far it may still move in any direction);
    ``0`` when it touches or crosses the boundary (or covers the whole site);
    ``−d`` when it lies wholly outside: ``d`` is its distance to the site. The value
    is continuous in the corners: it falls through 0 when a body first touches the
    boundary, stays 0 while it crosses and turns negative once it is out.
Circle boundary
    The same, with the disk ``|p| <= R``: inside, the farthest point of a rectangle
    from the centre is a corner, so ``d = R − max |corner|``; outside,
    ``d = min over the rectangle |p| − R`` (the rectangle's distance to the centre).

The polygon clearance is one compiled loop (numba) over any batch of rectangles (times ×
bodies) and the polygon's edges, with no temporaries beyond the result; an edge whose bounding
box is further from the rectangle's than the best distance so far is skipped (it can neither
cross, nor hold a vertex in, nor come closer). The circle's is vectorised numpy. shapely is
the test oracle (tests/test_collision_space.py: equal to 1e-9 m on random non-convex cases).

Examples
--------
>>> sq = make_space(boundary=[[0, 0], [10, 0], [10, 10], [0, 10]], obstacles=[[[4, 4], [6, 4], [5, 6]]])
>>> r = np.array([[[2.0, 2.0], [1.0, 2.0], [1.0, 1.0], [2.0, 1.0]]])  # a unit square at (1..2, 1..2)
>>> b, o = body_space_clearance(r, sq)
>>> float(b[0]), float(o[0, 0])
(1.0, 2.8284271247461903)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit
from numpy.typing import ArrayLike, NDArray

from ..budget import Cost
from ..checks import check_array, check_positive
from ..errors import InputError

__all__ = [
    "MAX_COORDINATE",
    "MAX_POLYGON_VERTICES",
    "Space",
    "body_space_clearance",
    "check_polygon",
    "make_space",
    "polygon_clearance_cost",
    "rect_circle_clearance",
    "rect_polygon_clearance",
]

FloatArray = NDArray[np.float64]

#: Most vertices of one boundary or obstacle polygon (the simplicity check is quadratic in them).
MAX_POLYGON_VERTICES = 2000
#: Largest |x| or |y| of a vertex (m): 10,000 km keeps every product of the kernel far from overflow.
MAX_COORDINATE = 1e7
# Throughput of the compiled kernel with its bounding-box pruning, measured on the 2-core Xeon of
# docs/performance.md at load 11-13: 88 / 35 / 24 ns per rectangle-edge at 4 / 40 / 400 edges
# (66,000 random rectangles), 20-31 ns on the default trajectory against 47 / 400 edges; rounded up
# from the many-edge figures (with few edges the per-rectangle work of the callers dominates);
# memory: the corners (64 B), the result and the callers' temporaries per rectangle.
_SECONDS_PER_RECT_EDGE = 3e-8
_BYTES_PER_RECTANGLE = 200.0


def _cross(ax, ay, bx, by):
    return ax * by - ay * bx


def check_polygon(field: str, points: ArrayLike) -> FloatArray:
    """A simple polygon from its vertices, counter-clockwise and open; an InputError naming the vertex at fault.

    Parameters
    ----------
    field : str
        The name errors give the polygon (e.g. ``"space.obstacles[1]"``); a vertex is
        named ``field[k]``.
    points : array_like, shape (P, 2)
        Vertices (m) in order, either sense; the first may be repeated at the end
        (a closed ring). At least 3 distinct vertices, at most
        :data:`MAX_POLYGON_VERTICES`, each within ±:data:`MAX_COORDINATE` m.

    Returns
    -------
    ndarray, shape (P', 2)
        The vertices counter-clockwise, the closing repeat dropped.

    Raises
    ------
    InputError
        Not finite, too few or too many vertices, a vertex repeating its predecessor,
        zero area, or two edges that touch or cross (the message names both edges by
        their first vertices as given).

    Examples
    --------
    >>> check_polygon("b", [[0, 0], [0, 1], [1, 1], [1, 0], [0, 0]]).tolist()  # clockwise, closed
    [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]]
    >>> check_polygon("b", [[0, 0], [1, 1], [1, 0], [0, 1]])
    Traceback (most recent call last):
        ...
    coilpath.errors.InputError: b[0] = ...: allowed a simple polygon (edges [0]-[1] and [2]-[3] cross)
    """
    p = check_array(field, points, ndim=2, last=2)
    if p.shape[0] >= 2 and np.array_equal(p[0], p[-1]):
        p = p[:-1]  # a closed ring
    n = p.shape[0]
    far = np.flatnonzero((np.abs(p) > MAX_COORDINATE).any(axis=1))
    if far.size:
        raise InputError(f"{field}[{int(far[0])}]", f"a vertex within ±{MAX_COORDINATE:g} m", p[far[0]].tolist())
    if not 3 <= n <= MAX_POLYGON_VERTICES:
        raise InputError(field, f"3 to {MAX_POLYGON_VERTICES} distinct vertices [x, y] (m)", f"{n} vertices")
    step = np.roll(p, -1, axis=0) - p
    repeat = np.flatnonzero((step == 0).all(axis=1))
    if repeat.size:
        k = (int(repeat[0]) + 1) % n
        raise InputError(f"{field}[{k}]", "a vertex different from the one before it", p[k].tolist())
    area2 = float(np.sum(_cross(p[:, 0], p[:, 1], np.roll(p, -1, axis=0)[:, 0], np.roll(p, -1, axis=0)[:, 1])))
    _check_simple(field, p, step)
    if not abs(area2) > 0:
        raise InputError(field, "a polygon of positive area", "zero area")
    return p if area2 > 0 else p[::-1].copy()


def _segment_gap2(ax, ay, dx, dy, qx, qy):
    """Squared distance of point ``q`` to the segment ``a → a + d``."""
    f = min(max(((qx - ax) * dx + (qy - ay) * dy) / (dx * dx + dy * dy), 0.0), 1.0)
    gx, gy = qx - ax - f * dx, qy - ay - f * dy
    return gx * gx + gy * gy


def _first_bad_pair(p, step):
    """The first pair of edges ``(i, j, kind)`` (``i < j``) that breaks simplicity, else ``(-1, -1, 0)``.

    Non-adjacent edges may not even touch (kind 1: they cross or touch); adjacent ones may
    not fold back onto each other (kind 2). Edges whose bounding boxes are apart are skipped.
    """
    n = p.shape[0]
    for i in range(n):
        ax, ay, dax, day = p[i, 0], p[i, 1], step[i, 0], step[i, 1]
        for j in range(i + 1, n):
            bx, by, dbx, dby = p[j, 0], p[j, 1], step[j, 0], step[j, 1]
            adjacent = j == i + 1 or (i == 0 and j == n - 1)
            if not adjacent and (
                max(ax, ax + dax) < min(bx, bx + dbx)
                or max(bx, bx + dbx) < min(ax, ax + dax)
                or max(ay, ay + day) < min(by, by + dby)
                or max(by, by + dby) < min(ay, ay + day)
            ):
                continue
            # Orientation of each edge's endpoints against the other edge's line.
            o1 = dax * (by - ay) - day * (bx - ax)
            o2 = dax * (by + dby - ay) - day * (bx + dbx - ax)
            if adjacent:
                if o1 == 0.0 and o2 == 0.0 and dax * dbx + day * dby < 0.0:
                    return i, j, 2
                continue
            o3 = dbx * (ay - by) - dby * (ax - bx)
            o4 = dbx * (ay + day - by) - dby * (ax + dax - bx)
            touch = min(
                min(_segment_gap2(ax, ay, dax, day, bx, by), _segment_gap2(ax, ay, dax, day, bx + dbx, by + dby)),
                min(_segment_gap2(bx, by, dbx, dby, ax, ay), _segment_gap2(bx, by, dbx, dby, ax + dax, ay + day)),
            )
            if (o1 * o2 < 0.0 and o3 * o4 < 0.0) or touch <= 0.0:
                return i, j, 1
    return -1, -1, 0


# Compiled (numba): the check is quadratic in the vertices (2,000 vertices: 2 million pairs).
_segment_gap2 = njit(cache=True)(_segment_gap2)
_first_bad_pair_compiled = njit(cache=True)(_first_bad_pair)


def _check_simple(field: str, p: FloatArray, step: FloatArray) -> None:
    """No two non-adjacent edges touch or cross, and adjacent edges do not fold back onto each other."""
    n = p.shape[0]
    a, b, kind = _first_bad_pair_compiled(np.ascontiguousarray(p), np.ascontiguousarray(step))
    if kind:
        what = f"edges [{a}]-[{(a + 1) % n}] and [{b}]-[{(b + 1) % n}] {'cross' if kind == 1 else 'fold back'}"
        raise InputError(f"{field}[{a}]", f"a simple polygon ({what})", "a self-intersecting polygon")


@dataclass(frozen=True)
class Space:
    """A site: an optional boundary (polygon or circle) and obstacle polygons (m). Made by :func:`make_space`.

    Attributes
    ----------
    boundary : ndarray, shape (P, 2), or None
        The boundary polygon, counter-clockwise, open.
    obstacles : tuple of ndarray, shapes (Q_k, 2)
        The obstacle polygons, counter-clockwise, open.
    circle : float or None
        Radius (m) of a circular boundary about the origin (instead of a polygon).
    """

    boundary: FloatArray | None
    obstacles: tuple[FloatArray, ...]
    circle: float | None

    @property
    def has_boundary(self) -> bool:
        """True when the space has a boundary (polygon or circle)."""
        return self.boundary is not None or self.circle is not None

    @property
    def n_edges(self) -> int:
        """Polygon edges of the boundary and the obstacles together (a circle counts as 1)."""
        b = 0 if self.boundary is None else self.boundary.shape[0]
        return b + (self.circle is not None) + sum(o.shape[0] for o in self.obstacles)

    def outline(self, n_circle: int = 361) -> FloatArray | None:
        """The boundary as a closed polyline (m), shape (P + 1, 2); a circle as ``n_circle`` points; None if none."""
        if self.boundary is not None:
            return np.vstack((self.boundary, self.boundary[:1]))
        if self.circle is not None:
            a = np.linspace(0.0, 2.0 * math.pi, n_circle)
            return self.circle * np.stack((np.cos(a), np.sin(a)), axis=1)
        return None

    def summary(self) -> dict:
        """The space for summary.json: the boundary's kind and size, the obstacles' vertex counts."""
        kind = "polygon" if self.boundary is not None else "circle" if self.circle is not None else "none"
        return {
            "boundary": kind,
            "boundary_vertices": 0 if self.boundary is None else int(self.boundary.shape[0]),
            "circle_radius_m": self.circle,
            "obstacle_vertices": [int(o.shape[0]) for o in self.obstacles],
        }


def make_space(
    boundary: ArrayLike | None = None, obstacles: ArrayLike | list = (), circle: float | None = None
) -> Space:
    """A checked :class:`Space`; errors name ``boundary[k]``, ``obstacles[i][k]`` or ``circle``.

    Parameters
    ----------
    boundary : array_like, shape (P, 2), optional
        A simple polygon (m), either sense, open or closed.
    obstacles : sequence of array_like, shapes (Q_k, 2)
        Simple polygons (m).
    circle : float, optional
        Radius (m) of a circular boundary about the origin; not together with ``boundary``.

    Returns
    -------
    Space

    Examples
    --------
    >>> s = make_space(circle=4.5, obstacles=[[[0, 0], [1, 0], [0, 1]]])
    >>> s.has_boundary, s.n_edges, s.summary()["boundary"]
    (True, 4, 'circle')
    >>> make_space(obstacles=[[[0, 0], [1, 0], [1, 0], [0, 1]]])
    Traceback (most recent call last):
        ...
    coilpath.errors.InputError: obstacles[0][2] = [1.0, 0.0] is out of range: allowed a vertex different from ...
    """
    if boundary is not None and circle is not None:
        raise InputError("circle", "a circle or a boundary polygon, not both", circle)
    b = None if boundary is None else check_polygon("boundary", boundary)
    c = None if circle is None else check_positive("circle", circle, "m")
    if isinstance(obstacles, np.ndarray) and obstacles.ndim == 3:
        obstacles = list(obstacles)
    if not isinstance(obstacles, list | tuple):
        raise InputError("obstacles", "a list of polygons [[x, y], ...]", type(obstacles).__name__)
    obs = tuple(check_polygon(f"obstacles[{k}]", o) for k, o in enumerate(obstacles))
    return Space(b, obs, c)


def polygon_clearance_cost(n_rectangles: float, space: Space, *, field: str = "state") -> Cost:
    """Time and peak memory of :func:`body_space_clearance` on ``n_rectangles`` rectangles (no allocation).

    Examples
    --------
    >>> c = polygon_clearance_cost(301 * 223, make_space(boundary=[[0, 0], [9, 0], [9, 9], [0, 9]]))
    >>> round(c.seconds, 3), c.field
    (0.008, 'state')
    """
    work = float(n_rectangles) * max(1, space.n_edges)
    return Cost(
        bytes=_BYTES_PER_RECTANGLE * float(n_rectangles),
        seconds=_SECONDS_PER_RECT_EDGE * work,
        what=f"the clearance of {n_rectangles:,.0f} rectangles to {space.n_edges:,} edges",
        field=field,
    )


def _frames(c: FloatArray):
    """Centre, unit axis and normal, half-length and half-width of rectangles from corners (..., 4, 2)."""
    centre = 0.5 * (c[..., 0, :] + c[..., 2, :])
    e1, e2 = c[..., 0, :] - c[..., 1, :], c[..., 1, :] - c[..., 2, :]
    a, h = np.hypot(e1[..., 0], e1[..., 1]), np.hypot(e2[..., 0], e2[..., 1])
    u = e1 / np.where(a > 0, a, 1.0)[..., None]
    v = e2 / np.where(h > 0, h, 1.0)[..., None]
    return centre, u, v, 0.5 * a, 0.5 * h


def _rect_polygon_loop(c, q, boundary, out):
    """The clearance of each rectangle ``c[m] (4, 2)`` to polygon ``q (E, 2)`` into ``out[m]`` (scalar loop).

    Per rectangle, in one pass over the polygon's edges: the least distance of its
    corners to the edges and of the polygon's vertices to the rectangle (in its
    frame), whether the boundaries properly cross, whether a polygon vertex lies in
    the rectangle, and whether corner 0 lies inside the polygon (crossing number).
    """
    E = q.shape[0]
    for m in range(c.shape[0]):
        cx, cy = 0.5 * (c[m, 0, 0] + c[m, 2, 0]), 0.5 * (c[m, 0, 1] + c[m, 2, 1])
        ux, uy = c[m, 0, 0] - c[m, 1, 0], c[m, 0, 1] - c[m, 1, 1]
        vx, vy = c[m, 1, 0] - c[m, 2, 0], c[m, 1, 1] - c[m, 2, 1]
        la, lh = math.hypot(ux, uy), math.hypot(vx, vy)
        ux, uy, vx, vy = ux / la, uy / la, vx / lh, vy / lh
        a, h = 0.5 * la, 0.5 * lh
        px, py = c[m, 0, 0], c[m, 0, 1]
        bx0, bx1 = (
            min(c[m, 0, 0], c[m, 1, 0], c[m, 2, 0], c[m, 3, 0]),
            max(c[m, 0, 0], c[m, 1, 0], c[m, 2, 0], c[m, 3, 0]),
        )
        by0, by1 = (
            min(c[m, 0, 1], c[m, 1, 1], c[m, 2, 1], c[m, 3, 1]),
            max(c[m, 0, 1], c[m, 1, 1], c[m, 2, 1], c[m, 3, 1]),
        )
        best, cross, vertex_in, inside = math.inf, False, False, False  # best: a squared distance
        for e in range(E):
            x0, y0 = q[e, 0], q[e, 1]
            x1, y1 = q[(e + 1) % E, 0], q[(e + 1) % E, 1]
            dx, dy = x1 - x0, y1 - y0
            if (y0 > py) != (y1 > py) and x0 + (py - y0) * dx / (y1 - y0) > px:
                inside = not inside
            # An edge whose bounding box is further from the rectangle's than the best distance so far can
            # neither cross it nor hold a vertex in it nor come closer: skip it (the answer is unchanged).
            gx = max(min(x0, x1) - bx1, bx0 - max(x0, x1), 0.0)
            gy = max(min(y0, y1) - by1, by0 - max(y0, y1), 0.0)
            if (gx > 0.0 or gy > 0.0) and gx * gx + gy * gy >= best:
                continue
            rx, ry = x0 - cx, y0 - cy
            lx, ly = abs(rx * ux + ry * uy) - a, abs(rx * vx + ry * vy) - h
            if lx <= 0.0 and ly <= 0.0:
                vertex_in = True
            lx, ly = max(lx, 0.0), max(ly, 0.0)
            best = min(best, lx * lx + ly * ly)
            dd = dx * dx + dy * dy
            for k in range(4):
                ax, ay = c[m, k, 0], c[m, k, 1]
                bx, by = c[m, (k + 1) % 4, 0], c[m, (k + 1) % 4, 1]
                f = min(max(((ax - x0) * dx + (ay - y0) * dy) / dd, 0.0), 1.0)
                gx, gy = ax - x0 - f * dx, ay - y0 - f * dy
                best = min(best, gx * gx + gy * gy)
                o1 = dx * (ay - y0) - dy * (ax - x0)
                o2 = dx * (by - y0) - dy * (bx - x0)
                if o1 * o2 < 0.0:
                    o3 = (bx - ax) * (y0 - ay) - (by - ay) * (x0 - ax)
                    o4 = (bx - ax) * (y1 - ay) - (by - ay) * (x1 - ax)
                    if o3 * o4 < 0.0:
                        cross = True
        best = math.sqrt(best)
        if cross or vertex_in:
            out[m] = 0.0
        elif boundary:
            out[m] = best if inside else -best
        else:
            out[m] = 0.0 if inside else best


# Compiled (numba, a dependency): about 20 times the vectorised form's speed (docs/performance.md).
_rect_polygon_compiled = njit(cache=True)(_rect_polygon_loop)


def rect_polygon_clearance(corners: ArrayLike, polygon: ArrayLike, *, boundary: bool = False) -> FloatArray:
    """Exact clearance of rectangles to one polygon: an obstacle's distance, or the signed boundary clearance.

    Parameters
    ----------
    corners : array_like, shape (..., 4, 2)
        Rectangle corners in order around each (m), e.g. :func:`coilpath.geometry.body_corners`.
    polygon : array_like, shape (P, 2)
        A simple polygon (m), as :func:`check_polygon` returns it (not checked here).
    boundary : bool, default False
        False: the distance to the filled polygon (0 on contact or overlap). True: the
        signed boundary clearance (``+`` inside, 0 touching or crossing, ``−`` outside;
        see the module's notes).

    Returns
    -------
    ndarray, shape (...)
        Clearance (m).

    Examples
    --------
    >>> sq = [[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.0, 4.0]]
    >>> r = np.array([[3.0, 2.0], [1.0, 2.0], [1.0, 1.0], [3.0, 1.0]])
    >>> float(rect_polygon_clearance(r, sq)), float(rect_polygon_clearance(r, sq, boundary=True))
    (0.0, 1.0)
    >>> float(rect_polygon_clearance(r + [5.0, 0.0], sq, boundary=True))  # 2 m to the right of the site
    -2.0
    """
    c = np.asarray(corners, dtype=float)
    q = np.ascontiguousarray(polygon, dtype=float)
    flat = np.ascontiguousarray(c.reshape(-1, 4, 2))
    out = np.empty(flat.shape[0])
    _rect_polygon_compiled(flat, q, bool(boundary), out)
    return out.reshape(c.shape[:-2])


def rect_circle_clearance(corners: ArrayLike, radius: float) -> FloatArray:
    """Signed clearance of rectangles to the boundary circle ``|p| = radius`` about the origin.

    ``radius − max |corner|`` inside (> 0); 0 touching or crossing; ``−(dist(0, rect) − radius)``
    outside.

    Parameters
    ----------
    corners : array_like, shape (..., 4, 2)
    radius : float
        m, > 0.

    Returns
    -------
    ndarray, shape (...)

    Examples
    --------
    >>> r = np.array([[1.0, 0.5], [0.0, 0.5], [0.0, -0.5], [1.0, -0.5]])
    >>> round(float(rect_circle_clearance(r, 3.0)), 12), float(rect_circle_clearance(r + [5.0, 0.0], 3.0))
    (1.88196601125, -2.0)
    """
    c = np.asarray(corners, dtype=float)
    far = np.hypot(c[..., 0], c[..., 1]).max(axis=-1)
    centre, u, v, a, h = _frames(c)
    x = np.abs(centre[..., 0] * u[..., 0] + centre[..., 1] * u[..., 1])
    y = np.abs(centre[..., 0] * v[..., 0] + centre[..., 1] * v[..., 1])
    near = np.hypot(np.maximum(x - a, 0.0), np.maximum(y - h, 0.0))
    return np.where(far <= radius, radius - far, np.where(near > radius, radius - near, 0.0))


def body_space_clearance(corners: ArrayLike, space: Space) -> tuple[FloatArray | None, FloatArray]:
    """The clearance of every rectangle to the space's boundary and to each obstacle.

    Parameters
    ----------
    corners : array_like, shape (..., 4, 2)
        Rectangle corners (m).
    space : Space

    Returns
    -------
    boundary : ndarray, shape (...), or None
        Signed boundary clearance (m); None when the space has no boundary.
    obstacles : ndarray, shape (..., K)
        Distance to each of the ``K`` obstacles (m), 0 on contact.

    Examples
    --------
    >>> s = make_space(circle=10.0, obstacles=[[[3, -1], [4, -1], [4, 1], [3, 1]]])
    >>> r = np.array([[1.0, 0.5], [0.0, 0.5], [0.0, -0.5], [1.0, -0.5]])
    >>> b, o = body_space_clearance(r, s)
    >>> round(float(b), 9), o.tolist()
    (8.881966011, [2.0])
    """
    if not isinstance(space, Space):
        raise InputError("space", "a Space (make_space)", type(space).__name__)
    c = check_array("corners", corners, last=2)
    if c.ndim < 2 or c.shape[-2] != 4:
        raise InputError("corners", "rectangle corners of shape (..., 4, 2)", c.shape)
    b = None
    if space.boundary is not None:
        b = rect_polygon_clearance(c, space.boundary, boundary=True)
    elif space.circle is not None:
        b = rect_circle_clearance(c, space.circle)
    obs = [rect_polygon_clearance(c, o) for o in space.obstacles]
    return b, (np.stack(obs, axis=-1) if obs else np.empty((*c.shape[:-2], 0)))
