"""The collision-probability study: a proven upper bound on P(contact) at every instant of a window, and its peak.

Handle positions carry independent Gaussian errors of standard deviation
``sigma``. Over the instants of any motion (the coil-in of the trajectory study,
or coil-in, turn and coil-out of :func:`coilpath.studies.turn_motion`), the study
evaluates :func:`coilpath.collision.bound.collision_probability_bound` (an
upper bound on the probability that two non-neighbour bodies come within
``margin``), finds its peak, and checks the peak instant by a seeded Monte Carlo
(:func:`coilpath.collision.probability.collision_probability_mc`) with its exact
95 % interval.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_finite, check_int
from ..collision.probability import check_margin, check_sigma, collision_probability_mc, mc_interval
from ..errors import InputError
from ..formation import Formation
from ..kinematics import ChainState
from .trajectory import blame, check_formation

__all__ = ["ProbabilityPeakResult", "collision_probability_peak", "collision_probability_peak_cost", "safety_envelope"]

_MAX_SAMPLES = 10**9  # most Monte Carlo samples
_MC_Z_MAX = 4.0  # the Monte Carlo's pairs: nominal separation below margin + 4·3σ
# Measured on the default turn (2001 times × 223 bodies) on the 2-core Xeon of docs/performance.md
# (tracemalloc and wall time, load 0.7–2.5): the bound took 0.62 / 3.6 / 48 s and 225 / 481 / 904 MB
# at sigma 0.02 / 0.05 / 0.1 m (its reach, about 20σ, takes in more pairs: the neighbouring coils
# from 0.1 m on); the estimates below are 2.3 / 1.5 / 1.4× those times and 1.1× the memory.
_BOUND_SECONDS_PER_BODY_TIME = 3e-6
_BOUND_SECONDS_PER_BODY_TIME_PER_SIGMA4 = 1.5  # per m⁴ of sigma⁴
_BOUND_BYTES_PER_BODY_TIME = 150.0
_BOUND_BYTES_PER_BODY_TIME_PER_SIGMA = 2e4  # per m of sigma
# The Monte Carlo at the peak: 0.68 s for 10⁴ samples at sigma 0.05 and 0.1 m (pairs within 12σ).
_MC_SECONDS_PER_SAMPLE = 1e-4
_MC_BATCH_BYTES = 2_000_000 * 16 * 3.0


def safety_envelope(formation: Formation | None, margin: float) -> Formation:
    """The formation with every body grown by ``margin/2`` on every side: its safety envelope.

    Lengths and widths grow by ``margin`` and the holes by ``margin/2``, so the links (the
    hinges' distances) stay. Two envelopes touch as soon as the bodies' SAT clearance is at
    most ``margin`` (each of the four SAT gaps shrinks by at least ``margin``), and exactly then
    when a corner meets a face: the first contact and the minimum pitch "with a margin" are
    those of the envelope (:func:`coilpath.studies.first_contact`, :func:`coilpath.studies.min_pitch`).

    Parameters
    ----------
    formation : Formation or None
        None: the 223-agent echelon.
    margin : float
        m, >= 0.

    Returns
    -------
    Formation

    Examples
    --------
    >>> import numpy as np
    >>> env = safety_envelope(None, 0.1)
    >>> [round(x, 12) for x in env.runs[0]], bool(np.allclose(env.links, safety_envelope(None, 0.0).links))
    ([1, 3.51, 0.4, 0.325], True)
    """
    formation = check_formation(formation)
    m = check_margin(margin)
    if m == 0.0:
        return formation
    return Formation.from_runs([(c, le + m, w + m, e + 0.5 * m) for c, le, w, e in formation.runs], field="margin")


@dataclass(frozen=True)
class ProbabilityPeakResult:
    """Result of :func:`collision_probability_peak`.

    Attributes
    ----------
    sigma_m, margin_m : float
        The handle error and the clearance that counts as contact (m).
    t : ndarray, shape (T,)
        Times (s).
    bound : ndarray, shape (T,)
        Upper bound on P(two non-neighbour bodies within ``margin_m``) at every time.
    pair : ndarray of int, shape (T, 2)
        The pair with the largest term at every time (``(-1, -1)`` if none is near).
    peak_index : int
    peak_bound : float
    at_time_s : float
        Time of the peak (s).
    bodies : tuple of int
        The pair with the largest term at the peak.
    mc_probability : float
        Monte Carlo estimate at the peak instant.
    mc_ci95 : tuple of float
        Its Clopper–Pearson 95 % interval.
    mc_samples : int
    p_max : float or None
        The limit the bound is compared with (``uncertainty.probability_bound``).

    See Also
    --------
    collision_probability_peak : computes it.
    """

    sigma_m: float
    margin_m: float
    t: np.ndarray = field(repr=False)
    bound: np.ndarray = field(repr=False)
    pair: np.ndarray = field(repr=False)
    peak_index: int = 0
    peak_bound: float = 0.0
    at_time_s: float = math.nan
    bodies: tuple[int, int] = (-1, -1)
    mc_probability: float = 0.0
    mc_ci95: tuple[float, float] = (0.0, 1.0)
    mc_samples: int = 0
    p_max: float | None = None

    @property
    def within_limit(self) -> bool | None:
        """Whether the peak bound is at most ``p_max`` (``None`` without a limit)."""
        return None if self.p_max is None else bool(self.peak_bound <= self.p_max)

    def summary(self) -> dict:
        """The ``"collision_probability"`` entry of summary.json."""
        return {
            "sigma_m": self.sigma_m,
            "margin_m": self.margin_m,
            "peak_bound": self.peak_bound,
            "peak_mc": self.mc_probability,
            "mc_ci95": list(self.mc_ci95),
            "mc_samples": self.mc_samples,
            "at_time_s": self.at_time_s,
            "bodies": list(self.bodies),
            "window_s": [float(self.t[0]), float(self.t[-1])],
            "p_max": self.p_max,
            "within_p_max": self.within_limit,
        }

    def rows(self) -> list[dict]:
        """One row per time: ``t_s, bound, pair_i, pair_j`` (the tidy CSV)."""
        return [
            {"t_s": float(t), "bound": float(b), "pair_i": int(p[0]), "pair_j": int(p[1])}
            for t, b, p in zip(self.t, self.bound, self.pair, strict=True)
        ]


def _probability_plan(state, formation, sigma, margin, n_samples, seed, p_max):
    """The arguments checked (``state`` may be a number of times) and the cost of the bound and the Monte Carlo."""
    formation = check_formation(formation)
    if isinstance(state, ChainState):
        T = state.n_times
        if state.n_handles != formation.n_handles:
            raise InputError(
                "state", f"a state of the formation's {formation.n_handles} handles", f"{state.n_handles} handles"
            )
    else:
        T = check_int("state", state, 1)  # the number of times of a motion still to be computed
    if T < 1:
        raise InputError("state", "a motion of at least one time", f"{T} times")
    sigma = check_sigma(sigma)
    margin = check_margin(margin)
    n_samples = check_int("n_samples", n_samples, 1, _MAX_SAMPLES)
    seed = check_int("seed", seed, 0)
    if p_max is not None:
        p_max = check_finite("p_max", p_max)
        if not 0.0 < p_max < 1.0:
            raise InputError("p_max", "a probability in (0, 1)", p_max)
    N = formation.n_bodies
    body_times = float(T) * N
    bound = Cost(
        bytes=body_times * (_BOUND_BYTES_PER_BODY_TIME + _BOUND_BYTES_PER_BODY_TIME_PER_SIGMA * sigma),
        seconds=body_times * (_BOUND_SECONDS_PER_BODY_TIME + _BOUND_SECONDS_PER_BODY_TIME_PER_SIGMA4 * sigma**4),
        what=f"the collision-probability bound of {T:,} times × {N:,} bodies",
        # What to change: the formation, the window's times or σ (the reach and so the pairs grow with it).
        field=blame(formation=N / 223.0, state=T / 2001.0, sigma=sigma / 0.05),
    )
    mc = Cost(
        bytes=_MC_BATCH_BYTES,
        seconds=_MC_SECONDS_PER_SAMPLE * n_samples * (sigma > 0),
        what=f"a Monte Carlo check of {n_samples:,} samples",
        field="n_samples",
    )
    total = bound + mc
    # The field of the part that takes longer (Cost.__add__ picks the larger memory).
    total = Cost(total.bytes, total.seconds, total.what, mc.field if mc.seconds > bound.seconds else bound.field)
    return formation, sigma, margin, n_samples, seed, p_max, total


def collision_probability_peak(
    state: ChainState,
    formation: Formation,
    sigma: float,
    *,
    margin: float = 0.0,  # m
    n_samples: int = 10_000,  # Monte Carlo at the peak
    seed: int = 0,
    p_max: float | None = None,
) -> ProbabilityPeakResult:
    """Upper bound on the collision probability at every time of a motion, its peak, and a Monte Carlo check.

    Parameters
    ----------
    state : ChainState
        The motion, shape (T, H), T >= 1: a trajectory on the spiral or the motion
        through the turn (:func:`coilpath.studies.turn_motion`).
    formation : Formation
    sigma : float
        Handle position error (m), >= 0.
    margin : float, default 0
        Clearance (m) below which two bodies count as colliding, >= 0.
    n_samples : int, default 10000
        Monte Carlo samples at the peak instant, >= 1.
    seed : int, default 0
        >= 0; the same seed gives the same estimate.
    p_max : float, optional
        A limit in (0, 1) to compare the peak with (reported, and drawn on the figure).

    Returns
    -------
    ProbabilityPeakResult

    Examples
    --------
    Four seconds on the spiral near the first contact, 2 cm errors (the bound is
    0.203, 0.557 and 0.598 at the three times; Monte Carlo with 4000 samples gives
    0.158, 0.491 and 0.475):

    >>> from coilpath.studies.trajectory import trajectory
    >>> tr = trajectory(t_start=405.0, t_end=409.0, dt=2.0)
    >>> pk = collision_probability_peak(tr.state, tr.formation, 0.02, n_samples=500)
    >>> pk.at_time_s, pk.bodies, pk.peak_bound >= pk.mc_ci95[0]
    (409.0, (0, 11), True)
    """
    if not isinstance(state, ChainState):
        raise InputError("state", "a ChainState (a motion)", type(state).__name__)
    formation, sigma, margin, n_samples, seed, p_max, cost = _probability_plan(
        state, formation, sigma, margin, n_samples, seed, p_max
    )
    require(cost)
    # The bound's module imports scipy (~0.3 s): loaded here, not by the spiral studies' safety_envelope.
    from ..collision.bound import collision_probability_bound

    b = collision_probability_bound(state, formation, sigma, margin=margin)
    k = int(np.argmax(b.bound))
    # The Monte Carlo tests the pairs within 12σ of the margin (z_max = 4 of 3σ): further pairs add less
    # than 1e-12 together (the bound's own terms for them), far below what 10⁴–10⁷ samples resolve.
    p, _ = collision_probability_mc(
        state.at(k), formation, sigma, n_samples=n_samples, seed=seed, margin=margin, z_max=_MC_Z_MAX
    )
    lo, hi = mc_interval(p, n_samples)
    return ProbabilityPeakResult(
        sigma_m=float(sigma),
        margin_m=float(margin),
        t=np.asarray(state.t, dtype=float),
        bound=b.bound,
        pair=b.pair,
        peak_index=k,
        peak_bound=float(b.bound[k]),
        at_time_s=float(state.t[k]),
        bodies=(int(b.pair[k, 0]), int(b.pair[k, 1])),
        mc_probability=float(p[0]),
        mc_ci95=(float(lo[0]), float(hi[0])),
        mc_samples=n_samples,
        p_max=p_max,
    )


@same_parameters(collision_probability_peak)
def collision_probability_peak_cost(*args, **kwargs) -> Cost:
    """What :func:`collision_probability_peak` would cost, without doing it.

    The parameters of :func:`collision_probability_peak`, validated the same way,
    except that ``state`` may also be just the number of times of a motion not yet
    computed (an int).

    Returns
    -------
    Cost
        The bound over every time (growing with ``sigma``: its reach is about 24σ)
        and the Monte Carlo at the peak; ``field`` is ``"n_samples"`` when the
        Monte Carlo dominates, else ``"formation"``, ``"state"`` (the times) or
        ``"sigma"``, whichever is largest against the default manoeuvre.

    Examples
    --------
    >>> c = collision_probability_peak_cost(20001, None, 0.05)  # ten times the default window's instants
    >>> c.field, collision_probability_peak_cost(2001, None, 0.05, n_samples=10**8).field
    ('state', 'n_samples')
    """
    return _probability_plan(**arguments(collision_probability_peak, args, kwargs))[-1]
