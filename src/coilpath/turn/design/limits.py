"""Exact vehicle limits and collision probability of a turn design over its whole traversal.

:func:`limit_scan` places the formation along the traversal every ``step`` m of lead
travel (as :func:`~coilpath.turn.traversal.clearance_scan` does), takes the exact speed
ratios and their derivatives there (:func:`coilpath.kinematics.speed_ratios`) and
refines the largest of each of three envelopes over the agents — lateral ``|κ| r²``,
tangential ``|r'|`` (1/m) and yaw ``|φ'|`` (rad/m), the accelerations and yaw rates
per ``v²`` and per ``v`` at a constant lead speed ``v`` (see
:mod:`coilpath.turn.design.constraints`) — by bracket shrinking. With ``sigma > 0`` it
also bounds the collision probability at every scanned instant
(:func:`coilpath.collision.bound.collision_probability_bound`, proven) and checks the
peak instant by Monte Carlo with its Clopper–Pearson interval.

Examples
--------
>>> from coilpath.formation import Formation
>>> from coilpath.turn.design.genes import s_curve_design
>>> from coilpath.turn.traversal import traversal
>>> f = Formation.uniform(6, 2.0, 0.3, 0.275)
>>> paths, s_a, s_b = traversal(s_curve_design(), f, 5.0)
>>> a, p = limit_scan(paths, f, s_a, s_b, step=0.5)
>>> round(a.lateral, 4), a.lateral_handle, round(a.min_path_radius, 4), p is None
(0.7531, 6, 1.5027, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...checks import check_int, check_positive
from ...collision.bound import collision_probability_bound
from ...collision.probability import collision_probability_mc, mc_interval
from ...formation import Formation
from ...kinematics import speed_ratios
from ..traversal import TurnPaths, place_on_turn

__all__ = ["AgilityPeaks", "ProbabilityPeak", "limit_scan"]

# Lead positions placed per call of the scan (memory: ~ 0.1 KiB per handle and position).
_CHUNK = 500
# Bracket shrinking: points per pass and passes (33 points shrink a bracket 16× a pass).
_ZOOM_POINTS, _ZOOM_PASSES = 33, 40


@dataclass(frozen=True)
class AgilityPeaks:
    """The largest lateral, tangential and yaw coefficients over a traversal and the agents.

    At a constant lead speed ``v`` the peaks are ``lateral·v²`` and ``tangential·v²``
    (m/s²) and ``yaw·v`` (rad/s).

    Attributes
    ----------
    lateral : float
        ``max |κ_k| r_k²`` (1/m), over handles ``k`` (the lead included).
    lateral_handle : int
    lateral_lead_s : float
        Lead arc position where it is reached (m, 0 at the entry).
    tangential : float
        ``max |r_k'|`` (1/m).
    tangential_handle : int
    tangential_lead_s : float
    yaw : float
        ``max |φ_k'|`` over bodies ``k`` (rad/m).
    yaw_body : int
    yaw_lead_s : float
    min_path_radius : float
        Smallest radius of curvature of the path the agents drive (m): the design's
        arcs and the spirals at the turn's ends.
    """

    lateral: float
    lateral_handle: int
    lateral_lead_s: float
    tangential: float
    tangential_handle: int
    tangential_lead_s: float
    yaw: float
    yaw_body: int
    yaw_lead_s: float
    min_path_radius: float

    def summary(self, lead_speed: float) -> dict:
        """The peaks at constant lead speed ``lead_speed`` (m/s): accelerations (m/s²), yaw rate (rad/s)."""
        v = float(lead_speed)
        return {
            "lead_speed_mps": v,
            "peak_lateral_accel": self.lateral * v * v,
            "peak_lateral_handle": self.lateral_handle,
            "peak_lateral_at_lead_s_m": self.lateral_lead_s,
            "peak_tangential_accel": self.tangential * v * v,
            "peak_tangential_handle": self.tangential_handle,
            "peak_tangential_at_lead_s_m": self.tangential_lead_s,
            "peak_yaw_rate": self.yaw * v,
            "peak_yaw_body": self.yaw_body,
            "peak_yaw_at_lead_s_m": self.yaw_lead_s,
            "min_path_radius_m": self.min_path_radius,
        }


@dataclass(frozen=True)
class ProbabilityPeak:
    """The collision probability's peak over a traversal: proven bound and Monte Carlo check.

    Attributes
    ----------
    peak_bound : float
        Largest per-instant upper bound on P(some non-neighbour pair within ``margin_m``).
    at_lead_s : float
        Lead arc position of that instant (m, 0 at the entry).
    bodies : tuple of 2 ints
        The pair with the largest term there.
    peak_mc : float
        Monte Carlo estimate at that instant.
    mc_ci95 : tuple of 2 floats
        Its Clopper–Pearson 95 % interval.
    mc_samples : int
    sigma_m, margin_m : float
    n_instants : int
        Instants bounded (every ``step`` m of lead travel).
    """

    peak_bound: float
    at_lead_s: float
    bodies: tuple[int, int]
    peak_mc: float
    mc_ci95: tuple[float, float]
    mc_samples: int
    sigma_m: float
    margin_m: float
    n_instants: int

    def summary(self, lead_speed: float) -> dict:
        """The ``collision_probability`` entry of design.json; times at lead speed ``lead_speed`` from the entry."""
        return {
            "sigma_m": self.sigma_m,
            "margin_m": self.margin_m,
            "peak_bound": self.peak_bound,
            "peak_mc": self.peak_mc,
            "mc_ci95": list(self.mc_ci95),
            "mc_samples": self.mc_samples,
            "at_time_s": self.at_lead_s / float(lead_speed),
            "at_lead_s_m": self.at_lead_s,
            "bodies": list(self.bodies),
            "instants": self.n_instants,
        }


def _envelopes(paths: TurnPaths, formation: Formation, s_lead: np.ndarray):
    """Per lead position: ``(values (3, T), argmax agent (3, T))`` of the lateral, tangential and yaw envelopes."""
    st = place_on_turn(paths, formation, s_lead)
    r = speed_ratios(paths.path, st)
    q = (np.abs(r.curvature) * r.ratio * r.ratio, np.abs(r.slope), np.abs(r.turn))
    return np.stack([x.max(axis=1) for x in q]), np.stack([x.argmax(axis=1) for x in q]), st


def _zoom(f, lo: float, hi: float, xtol: float) -> float:
    """Where vectorised ``f`` is largest on ``[lo, hi]``, by bracket shrinking (kinks and jumps allowed)."""
    x = 0.5 * (lo + hi)
    for _ in range(_ZOOM_PASSES):  # bounded: 40 passes shrink any bracket far below float spacing
        xs = np.linspace(lo, hi, _ZOOM_POINTS)
        j = int(np.argmax(f(xs)))
        x = float(xs[j])
        new_lo, new_hi = xs[max(j - 1, 0)], xs[min(j + 1, _ZOOM_POINTS - 1)]
        if hi - lo <= 2.0 * xtol or not new_hi - new_lo < hi - lo:
            break
        lo, hi = float(new_lo), float(new_hi)
    return x


def _min_path_radius(paths: TurnPaths) -> float:
    """Smallest radius of curvature: the curve's arcs, and each spiral where it meets the curve (tightest there)."""
    kap = [abs(float(paths.inward.curvature([paths.inward.s_max])[0]))]
    kap.append(abs(float(paths.outward.curvature([paths.outward.s_min])[0])))
    for seg in getattr(paths.curve, "segments", ()):
        kap.append(1.0 / seg.radius)
    return 1.0 / max(kap)


def limit_scan(
    paths: TurnPaths,
    formation: Formation,
    s_a: float,
    s_b: float,
    *,
    step: float = 0.1,
    sigma: float = 0.0,
    margin: float = 0.0,
    n_samples: int = 10_000,
    seed: int = 0,
    xtol: float = 1e-9,
) -> tuple[AgilityPeaks, ProbabilityPeak | None]:
    """Agility peaks (and, with ``sigma > 0``, the collision probability's peak) over lead window ``[s_a, s_b]``.

    Parameters
    ----------
    paths : TurnPaths
        Of :func:`~coilpath.turn.traversal.traversal` (its ``curve`` a design for the arcs' radii).
    formation : Formation
    s_a, s_b : float
        Lead window (m).
    step : float, default 0.1
        Scan spacing of lead positions (m), > 0; the probability is bounded at these instants.
    sigma : float, default 0
        Handle position error (m), >= 0; 0: no probability.
    margin : float, default 0
        Clearance that counts as contact for the probability (m), >= 0.
    n_samples : int, default 10000
        Monte Carlo samples at the peak instant, >= 1.
    seed : int, default 0
    xtol : float, default 1e-9
        Tolerance on the lead position of each agility peak (m), > 0.

    Returns
    -------
    AgilityPeaks, ProbabilityPeak or None

    Examples
    --------
    See the module notes.
    """
    step = check_positive("step", step, "m")
    xtol = check_positive("xtol", xtol, "m")
    n_samples = check_int("n_samples", n_samples, 1)
    grid = np.linspace(s_a, s_b, max(3, math.ceil((s_b - s_a) / step) + 1))
    vals, bounds, pairs = [], [], []
    for chunk in np.array_split(grid, max(1, grid.size // _CHUNK)):
        v, _, st = _envelopes(paths, formation, chunk)
        vals.append(v)
        if sigma > 0:
            b = collision_probability_bound(st, formation, sigma, margin=margin)
            bounds.append(b.bound)
            pairs.append(b.pair)
    env = np.concatenate(vals, axis=1)
    h = grid[1] - grid[0]
    out = []
    for q in range(3):
        i = int(np.argmax(env[q]))
        lo, hi = max(s_a, grid[i] - h), min(s_b, grid[i] + h)
        x = _zoom(lambda xs, q=q: _envelopes(paths, formation, xs)[0][q], lo, hi, xtol)
        v, k, _ = _envelopes(paths, formation, np.array([x]))
        # Keep the scanned value if the refinement's bracket missed a higher sample (never lower).
        if v[q, 0] >= env[q, i]:
            out.append((float(v[q, 0]), int(k[q, 0]), x))
        else:  # pragma: no cover - the bracket holds the sample itself
            v, k, _ = _envelopes(paths, formation, grid[i : i + 1])
            out.append((float(v[q, 0]), int(k[q, 0]), float(grid[i])))
    agility = AgilityPeaks(*out[0], *out[1], *out[2], min_path_radius=_min_path_radius(paths))
    if sigma <= 0:
        return agility, None
    bound, pair = np.concatenate(bounds), np.concatenate(pairs)
    i = int(np.argmax(bound))
    at = place_on_turn(paths, formation, grid[i : i + 1])
    p, _ = collision_probability_mc(at, formation, sigma, n_samples=n_samples, seed=seed, margin=margin)
    lo, hi = mc_interval(p, n_samples)
    peak = ProbabilityPeak(
        peak_bound=float(bound[i]),
        at_lead_s=float(grid[i]),
        bodies=(int(pair[i, 0]), int(pair[i, 1])),
        peak_mc=float(p[0]),
        mc_ci95=(float(lo[0]), float(hi[0])),
        mc_samples=n_samples,
        sigma_m=float(sigma),
        margin_m=float(margin),
        n_instants=int(grid.size),
    )
    return agility, peak
