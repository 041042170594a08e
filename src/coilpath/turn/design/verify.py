"""Exact verification of a turnaround design: the studies' traversal engine on its path.

Examples
--------
>>> from coilpath.formation import Formation
>>> from coilpath.turn.design.genes import s_curve_design
>>> e = verify_design(s_curve_design(), Formation.uniform(12, 2.2, 0.3, 0.275), scan_step=0.5)
>>> round(e.peak_ratio, 6), e.peak_handle
(1.114302, 11)
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...checks import check_positive
from ...errors import InputError
from ...formation import Formation, bench_dragon
from ...kinematics import place_chain
from ..traversal import PeakSearch, clearance_scan, peak_speed_ratio, traversal
from .constraints import DesignConstraints, check_constraints
from .genes import Design
from .limits import AgilityPeaks, ProbabilityPeak, limit_scan

__all__ = ["DesignEvaluation", "verify_design"]

FloatArray = NDArray[np.float64]


@dataclass(frozen=True)
class DesignEvaluation:
    """Exact evaluation of one design (full resolution, exact kinematics and SAT collision).

    Attributes
    ----------
    design : Design
    length : float
        m.
    max_radius : float
        m.
    inside : bool
        Curve inside the turning circle.
    peak_ratio : float
        Largest handle speed ratio over the traversal.
    peak_lead_s : float
        Lead arc position of the peak (m, 0 at the entry; = time at 1 m/s).
    peak_handle : int
    admissible_speed : float
        The largest constant lead speed at which every agent is within every limit
        (m/s): ``speed_limit / peak_ratio`` without agility limits (see
        :mod:`coilpath.turn.design.constraints`).
    min_clearance : float
        Smallest separation between non-neighbour bodies over the traversal (m).
    clearance_lead_s : float
        Lead arc position of the minimum clearance (m).
    clearance_pair : tuple of 2 ints
    min_speed_ratio : float
        Smallest handle speed ratio (<= 0: the chain cannot follow).
    speed_limit, lead_speed : float
        m/s.
    clearance_margin : float
        The smallest admissible clearance it was verified against (m).
    window_m : tuple of 2 floats
        Lead window of the traversal (m).
    tightest_xy : ndarray, shape (H, 2)
        Handle positions at the minimum clearance (m): the formation at its tightest
        moment, as the design figure draws it.
    tightest_speed : ndarray, shape (H,)
        Handle speed ratios there.
    tightest_path_xy : ndarray, shape (K, 2)
        The path around it, 80 m of arc behind to 20 m ahead of the lead (m).
    agility : AgilityPeaks or None
        The lateral, tangential and yaw peaks over the traversal (per ``v²``, ``v``).
    probability : ProbabilityPeak or None
        The collision probability's peak (proven bound, Monte Carlo), when ``sigma > 0``.
    limiting : str
        The limit that sets ``admissible_speed``.
    constraints : DesignConstraints or None
        What it was verified against.

    Examples
    --------
    >>> from coilpath.formation import Formation, bench_dragon
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> e = verify_design(s_curve_design(), Formation(bench_dragon().bodies[:12]), scan_step=0.5)
    >>> e.feasible, round(e.admissible_speed, 6), e.summary()["min_clearance_pair"]
    (True, 1.246266, [0, 2])
    """

    design: Design
    length: float
    max_radius: float
    inside: bool
    peak_ratio: float
    peak_lead_s: float
    peak_handle: int
    admissible_speed: float
    min_clearance: float
    clearance_lead_s: float
    clearance_pair: tuple[int, int]
    min_speed_ratio: float
    speed_limit: float
    lead_speed: float
    window_m: tuple[float, float]
    clearance_margin: float = 0.0
    tightest_xy: FloatArray = field(default_factory=lambda: np.empty((0, 2)), repr=False, compare=False)
    tightest_speed: FloatArray = field(default_factory=lambda: np.empty(0), repr=False, compare=False)
    tightest_path_xy: FloatArray = field(default_factory=lambda: np.empty((0, 2)), repr=False, compare=False)
    agility: AgilityPeaks | None = None
    probability: ProbabilityPeak | None = None
    limiting: str = "speed_limit"
    constraints: DesignConstraints | None = field(default=None, repr=False)

    @property
    def feasible(self) -> bool:
        """Inside, collision-free, chain can follow, every agent within every limit at the lead speed.

        With a probability constraint, the proven bound's peak is at most ``p_max``; with
        ``min_turn_radius``, no part of the path curves tighter.
        """
        c = self.constraints
        ok = (
            self.inside
            and self.min_clearance > self.clearance_margin
            and self.min_speed_ratio > 0.0
            and self.peak_ratio * self.lead_speed <= self.speed_limit
            and (self.limiting == "speed_limit" or self.admissible_speed >= self.lead_speed)
        )
        if c is not None and c.min_turn_radius is not None and self.agility is not None:
            ok = ok and self.agility.min_path_radius >= c.min_turn_radius
        if c is not None and c.probabilistic and self.probability is not None:
            ok = ok and self.probability.peak_bound <= c.p_max
        return ok

    def summary(self) -> dict:
        extra = {}
        if self.agility is not None:
            extra["agility"] = {**self.agility.summary(self.admissible_speed), "limiting": self.limiting}
        if self.probability is not None:
            p_max = None if self.constraints is None else self.constraints.p_max
            extra["collision_probability"] = {**self.probability.summary(self.lead_speed), "p_max": p_max}
        return {
            "length_m": self.length,
            "admissible_lead_speed_mps": self.admissible_speed,
            "peak_ratio": self.peak_ratio,
            "peak_at_lead_s_m": self.peak_lead_s,
            "peak_handle": self.peak_handle,
            "min_clearance_m": self.min_clearance,
            "min_clearance_at_lead_s_m": self.clearance_lead_s,
            "min_clearance_pair": list(self.clearance_pair),
            "min_speed_ratio": self.min_speed_ratio,
            "max_radius_m": self.max_radius,
            "inside": self.inside,
            "feasible": self.feasible,
            **extra,
        }


def verify_design(
    design: Design,
    formation: Formation | None = None,
    constraints: DesignConstraints | None = None,
    *,
    margin: float = 5.0,
    scan_step: float = 0.1,
    speed_search: PeakSearch | None = None,
    n_samples: int = 10_000,
    seed: int = 0,
) -> DesignEvaluation:
    """Evaluate a design exactly, as :mod:`coilpath.studies.turn` evaluates the S-curve.

    The traversal engine of :mod:`coilpath.turn.traversal` on the design's turn path.
    Traversal: the lead from ``margin`` m before the entry until the last handle is
    ``margin`` m past the exit (:func:`~coilpath.turn.traversal.traversal`). Speed:
    :func:`~coilpath.turn.traversal.peak_speed_ratio`, a scan of the envelope
    ``max_k v_k/v_lead`` (front handles only, Vogt), its best local maxima refined, as
    the maximum-lead-speed study searches it (``speed_search``). Clearance:
    :func:`~coilpath.turn.traversal.clearance_scan` with the exact SAT clearance of
    :mod:`coilpath.collision` on every ``scan_step`` m of lead travel, three lowest
    minima refined by Brent. Vehicle limits and collision probability:
    :func:`~coilpath.turn.design.limits.limit_scan` on the same ``scan_step`` grid (the
    probability's peak checked by ``n_samples`` Monte Carlo samples, ``seed``). Costs
    ~3 s for the default formation (more with ``sigma > 0``).

    Parameters
    ----------
    design : Design
    formation : Formation, optional
        Default: the 223-agent echelon.
    constraints : DesignConstraints, optional
        Speed limit, lead speed and clearance margin the design is verified against;
        default :class:`~coilpath.turn.design.constraints.DesignConstraints`.
    margin : float, default 5
        Window margin (m), > 0.
    scan_step : float, default 0.1
        Lead-position spacing of the clearance scan (m), > 0.
    speed_search : PeakSearch, optional
        How the speed envelope's peak is searched; default
        :class:`~coilpath.turn.traversal.PeakSearch` (0.25 m scan, 4 maxima, 1e-9 m).
    n_samples : int, default 10000
        Monte Carlo samples at the collision probability's peak instant (``sigma > 0``).
    seed : int, default 0
        Seed of that Monte Carlo.

    Returns
    -------
    DesignEvaluation

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> e = verify_design(s_curve_design(), Formation.uniform(12, 2.2, 0.3, 0.275), scan_step=0.5)
    >>> round(e.length, 6), e.feasible, e.tightest_xy.shape
    (13.621245, True, (13, 2))
    """
    if not isinstance(design, Design):
        raise InputError("design", "a Design (see decode)", type(design).__name__)
    formation = bench_dragon() if formation is None else formation
    limits = check_constraints(constraints)
    margin = check_positive("margin", margin, "m")
    scan_step = check_positive("scan_step", scan_step, "m")
    paths, s_a, s_b = traversal(design, formation, margin)
    # Speed envelope and clearance, exactly as max_lead_speed and turn_clearance.
    peak, best_x, handle = peak_speed_ratio(paths, formation, s_a, s_b, speed_search)
    c = clearance_scan(paths, formation, s_a, s_b, step=scan_step)
    agility, probability = limit_scan(
        paths,
        formation,
        s_a,
        s_b,
        step=scan_step,
        sigma=limits.sigma,
        margin=max(limits.clearance_margin, 0.0),
        n_samples=n_samples,
        seed=seed,
    )
    v_adm, limiting = limits.admissible_speed(peak, agility.lateral, agility.tangential, agility.yaw)
    xy, speed, path_xy = _tightest(design, formation, c.at_lead_s)
    return DesignEvaluation(
        design=design,
        length=design.length,
        max_radius=design.max_radius,
        inside=design.inside,
        peak_ratio=peak,
        peak_lead_s=float(best_x),
        peak_handle=handle,
        admissible_speed=v_adm,
        min_clearance=float(c.min_clearance),
        clearance_lead_s=float(c.at_lead_s),
        clearance_pair=c.pair,
        min_speed_ratio=float(c.min_speed_ratio),
        speed_limit=limits.speed_limit,
        lead_speed=limits.lead_speed,
        window_m=(float(s_a), float(s_b)),
        clearance_margin=limits.clearance_margin,
        tightest_xy=xy,
        tightest_speed=speed,
        tightest_path_xy=path_xy,
        agility=agility,
        probability=probability,
        limiting=limiting,
        constraints=limits,
    )


def _tightest(design: Design, formation: Formation, s_lead: float) -> tuple[FloatArray, FloatArray, FloatArray]:
    """The formation at lead position ``s_lead`` (clamped to a path that holds it) and the path around it."""
    chain = formation.total_link_length * 1.2
    path = design.path(chain + 10.0, 30.0)
    s = min(max(s_lead, path.s_min + chain), path.s_max)
    st = place_chain(path, formation, [s])
    path_xy = path.point(np.linspace(max(path.s_min, s - 80.0), min(path.s_max, s + 20.0), 1500))
    return st.xy[0], st.speed[0], path_xy
