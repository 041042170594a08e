"""The first-contact study: when the coiling formation first touches itself on the inward spiral.

The lead coils in at constant speed from spiral angle ``theta_lead``; the
contact scan of :mod:`coilpath.studies.contact_scan` finds the earliest time at
which two non-neighbour bodies touch (exact SAT model), and which.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_bool, check_positive
from ..collision import body_corners, body_frames, body_points, pointset_grid
from ..formation import Formation
from ..kinematics import ChainState, vectorised_formation
from ..paths import CompositePath, check_length
from .contact_scan import DS_SCAN, MapFn, check_scan, contact_scan, scan_cost
from .probability import safety_envelope
from .trajectory import DEFAULT_THETA_LEAD, blame, check_formation, check_theta_lead, default_spiral_path

__all__ = ["POINTSET_DENSITY", "FirstContactResult", "first_contact", "first_contact_cost"]

#: Points per metre of the paper's point sets drawn at first contact (its Fig. 4).
POINTSET_DENSITY = 20.0


@dataclass(frozen=True)
class FirstContactResult:
    """Result of :func:`first_contact`.

    Attributes
    ----------
    found : bool
        False when no non-neighbour bodies touch in the scanned window (a result, not an error).
    time_s : float or None
        Earliest contact time (s).
    bodies : tuple of int or None
        The two bodies ``(i, j)`` that touch, ``i < j``, 0-based (body 0 is the lead).
    lead_polar_angle_rad : float or None
        The lead's *spiral angle* θ at contact (rad): the unwrapped polar angle of the
        spiral ``r = bθ``, which starts at ``theta_lead`` (32π) and decreases while coiling in.
    lead_polar_angle_wrapped_rad : float or None
        The ordinary polar angle ``atan2(y, x)`` of the lead, in ``[0, 2π)``.
    lead_xy_m : tuple of float or None
        Lead handle position (m).
    state : ChainState or None
        Every handle at the contact time (one time), e.g. for result2.xlsx.
    t_window_s : tuple of float
        Scanned time window (s).
    verified : bool
        The whole formation is clear at ``t − 1e-6 s`` and in contact at ``t + 1e-6 s``.
    pitch, lead_speed, theta_lead : float
    scan_t, scan_clearance : ndarray
        Level-0 scan times (s) and clearance (m, saturated at the scan horizon).
    scan_horizon_m : float
        That horizon (m): a clearance equal to it means "at least this much".
    contact_corners : ndarray, shape (2, 4, 2), or None
        The two touching bodies' rectangles at the contact (m, :func:`coilpath.geometry.body_corners`).
    contact_points : ndarray, shape (2, P, 2), or None
        Their point sets in the paper's model (:func:`coilpath.collision.pointset_grid` at
        ``pointset_density``), placed on the bodies (m); a body with fewer points repeats its first.
    contact_points_inside : ndarray of bool, shape (2, P), or None
        Which points of each body lie in the other's rectangle (the paper's point-in-rectangle test).
    pointset_density : float
        Points per metre of those point sets.

    See Also
    --------
    first_contact : computes it.
    """

    found: bool
    time_s: float | None
    bodies: tuple[int, int] | None
    lead_polar_angle_rad: float | None
    lead_polar_angle_wrapped_rad: float | None
    lead_xy_m: tuple[float, float] | None
    state: ChainState | None
    t_window_s: tuple[float, float]
    verified: bool
    pitch: float
    lead_speed: float
    theta_lead: float
    scan_t: np.ndarray = field(repr=False)
    scan_clearance: np.ndarray = field(repr=False)
    scan_horizon_m: float = math.nan
    contact_corners: np.ndarray | None = field(default=None, repr=False)
    contact_points: np.ndarray | None = field(default=None, repr=False)
    contact_points_inside: np.ndarray | None = field(default=None, repr=False)
    pointset_density: float = POINTSET_DENSITY

    def summary(self) -> dict:
        """The ``"first_contact"`` entry of summary.json."""
        return {
            "time_s": self.time_s,
            "bodies": list(self.bodies) if self.bodies is not None else None,
            "lead_polar_angle_rad": self.lead_polar_angle_rad,
            "lead_xy_m": list(self.lead_xy_m) if self.lead_xy_m is not None else None,
        }


@dataclass(frozen=True)
class _ContactPlan:
    formation: Formation
    path: CompositePath
    pitch: float
    theta_lead: float
    v: float
    dt: float
    rate: float
    t_end: float
    cost: Cost


def _first_contact_plan(
    formation, pitch, lead_speed, theta_lead, t_max, dt_scan, rate, clockwise, margin=0.0, map_fn=None
) -> _ContactPlan:
    formation = safety_envelope(check_formation(formation), margin)  # margin 0: the formation itself
    pitch = check_length("pitch", pitch)
    theta_lead = check_theta_lead(theta_lead)
    check_bool("clockwise", clockwise)
    v, dt, r = check_scan(lead_speed, dt_scan, rate)
    if t_max is not None:
        t_max = check_positive("t_max", t_max, "s")
    path = default_spiral_path(formation, pitch, theta_lead, clockwise=clockwise)
    t_end = path.s_max / v if t_max is None else min(path.s_max / v, t_max)
    H = formation.n_handles
    samples = t_end / dt
    field = blame(
        formation=H / 224.0,
        **{"dt_scan" if dt_scan is not None and dt < DS_SCAN / v else "t_max": samples / 220.0},
    )
    return _ContactPlan(formation, path, pitch, theta_lead, v, dt, r, t_end, scan_cost(H, t_end, dt, 1.0, field))


def first_contact(
    formation: Formation | None = None,
    *,
    pitch: float = 0.55,
    lead_speed: float = 1.0,
    theta_lead: float = DEFAULT_THETA_LEAD,
    t_max: float | None = None,
    dt_scan: float | None = None,
    rate: float | None = None,
    clockwise: bool = True,
    margin: float = 0.0,
    map_fn: MapFn | None = None,
) -> FirstContactResult:
    """Earliest time at which any non-neighbour bodies touch on the inward spiral.

    Parameters
    ----------
    formation, pitch, lead_speed, theta_lead
        The run, as in :func:`coilpath.studies.trajectory.trajectory` (default: the
        223-agent echelon on a 0.55 m pitch at 1 m/s from the 16th turn).
    t_max : float, optional
        End of the scan window (s), > 0. The window also ends when the lead reaches
        the spiral centre.
    dt_scan : float, optional
        Level-0 sampling step (s); default 2 m of lead travel.
    rate : float, optional
        Bound on how fast a separation falls, in m per m of lead travel (default 0.1);
        see :mod:`coilpath.studies.contact_scan`.
    clockwise : bool, default True
        Sense of coiling; the mirror image has the same contact time and bodies.
    margin : float, default 0
        Safety margin (m), >= 0: the first time the bodies' clearance falls to ``margin``,
        i.e. their envelopes grown by ``margin/2`` touch
        (:func:`coilpath.studies.probability.safety_envelope`; exactly the SAT clearance
        for a corner against a face, earlier for corner against corner).
    map_fn : callable, optional
        ``map_fn(fn, chunks)`` in order (e.g. a :class:`coilpath.parallel.DaskPool`): the scan's
        chunks of samples as tasks, with the same result (:func:`~coilpath.studies.contact_scan.contact_scan`).

    Returns
    -------
    FirstContactResult
        ``found=False`` when nothing touches in the window.

    Examples
    --------
    >>> fc = first_contact()
    >>> round(fc.time_s, 6), fc.bodies, [round(c, 6) for c in fc.lead_xy_m], fc.verified
    (412.473838, (0, 8), [1.209931, 1.942784], True)
    >>> first_contact(t_max=100.0).found
    False
    """
    plan = _first_contact_plan(formation, pitch, lead_speed, theta_lead, t_max, dt_scan, rate, clockwise, margin)
    require(plan.cost)
    path, v, t_end = plan.path, plan.v, plan.t_end
    vec = vectorised_formation(plan.formation.n_handles, plan.cost.seconds)  # a small scan: numpy, no numba
    opts = {"dt_scan": plan.dt, "rate": plan.rate, "map_fn": map_fn, "vectorised": vec}
    out = contact_scan(path, plan.formation, v, 0.0, t_end, **opts)
    run = {"t_window_s": (0.0, t_end), "pitch": plan.pitch, "lead_speed": v, "theta_lead": plan.theta_lead}
    scan = {"scan_t": out.t_grid, "scan_clearance": out.clearance.value, "scan_horizon_m": out.clearance.horizon}
    if out.time_s is None:
        return FirstContactResult(False, None, None, None, None, None, None, verified=True, **run, **scan)
    st = out.state
    _, q = path.locate(st.s[0, :1])
    theta = float(path.segments[0].theta_of_q(q)[0])
    x, y = (float(c) for c in st.xy[0, 0])
    wrapped = float(math.atan2(y, x) % (2 * math.pi))
    sets = _contact_pointsets(st.xy[0], plan.formation, out.pair)
    return FirstContactResult(
        True, out.time_s, out.pair, theta, wrapped, (x, y), st, verified=out.verified, **run, **scan, **sets
    )


def _contact_pointsets(xy: np.ndarray, formation: Formation, pair: tuple[int, int]) -> dict:
    """The paper's point sets of the two bodies of ``pair`` at handle positions ``xy`` (H, 2), for its Fig. 4.

    Each body's grid (:func:`coilpath.collision.pointset_grid`, stretched to its rectangle
    by :func:`coilpath.collision.body_points`) placed in the plane, and which of its points
    lie in the other rectangle: ``|x| <= a``, ``|y| <= h`` in that body's frame.
    """
    bodies = np.array(pair)
    c, u, a, h = body_frames(xy, formation)
    c, u, a, h = c[bodies], u[bodies], a[bodies], h[bodies]
    local = body_points(pointset_grid(formation, POINTSET_DENSITY), formation, bodies, a)  # (2, P, 2)
    n = np.stack((-u[:, 1], u[:, 0]), axis=-1)  # left normals
    world = c[:, None, :] + local[..., :1] * u[:, None, :] + local[..., 1:] * n[:, None, :]
    inside = np.zeros(world.shape[:2], dtype=bool)
    for k, other in ((0, 1), (1, 0)):
        d = world[k] - c[other]
        inside[k] = (np.abs(d @ u[other]) <= a[other]) & (np.abs(d @ n[other]) <= h[other])
    corners = body_corners(xy, formation)[bodies]
    return {"contact_corners": corners, "contact_points": world, "contact_points_inside": inside}


@same_parameters(first_contact)
def first_contact_cost(*args, **kwargs) -> Cost:
    """What :func:`first_contact` with the same arguments would cost, without doing it.

    The same parameters, validation and errors as :func:`first_contact`; the
    estimate is the level-0 samples of the scan window times the handles at the
    measured scan throughput
    (:data:`coilpath.studies.contact_scan.CONTACT_SECONDS_PER_HANDLE_SAMPLE`).
    ``field`` is ``"formation"``, ``"dt_scan"`` (when given below its default) or
    ``"t_max"``.

    Examples
    --------
    >>> c = first_contact_cost()
    >>> round(c.seconds, 2), c.field
    (0.15, 't_max')
    >>> first_contact_cost(dt_scan=0.01).field
    'dt_scan'
    """
    return _first_contact_plan(**arguments(first_contact, args, kwargs)).cost
