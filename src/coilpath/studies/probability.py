"""The collision-probability study: the peak probability of contact along a trajectory, and when.

Handle positions carry independent Gaussian errors of standard deviation
``sigma``; the closed form of :func:`coilpath.collision.collision_probability`
at every time finds the peak, and a seeded Monte Carlo
(:func:`coilpath.collision.collision_probability_mc`) checks it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_int
from ..collision import PROBABILITY_BATCH, check_sigma, collision_probability, collision_probability_mc
from ..errors import InputError
from ..formation import Formation
from ..kinematics import ChainState
from .trajectory import check_formation

__all__ = ["ProbabilityPeakResult", "collision_probability_peak", "collision_probability_peak_cost"]

_MAX_SAMPLES = 10**9  # most Monte Carlo samples
_Z_MAX = 8.0  # collision_probability's default reach, in units of 3σ
# Collision probability, measured on the default trajectory (301 × 223) with sigma 0.01–0.05
# m (tracemalloc and wall time on the 2-core Xeon of docs/performance.md), rounded up:
_PROB_SECONDS_PER_BODY_TIME = 5e-6  # broad phase of the near pairs (3.7 µs)
_PROB_BYTES_PER_BODY_TIME = 400.0  # body frames and candidates over all times at once
_PROB_SECONDS_PER_PAIR = 8e-5  # closed form per near pair (46–75 µs)
_PROB_BYTES_PER_PAIR = 10_000.0  # its (32 features × 8 coordinates) gradients, a batch at a time
_MC_SECONDS_PER_PAIR_SAMPLE = 5e-7  # Monte Carlo per near pair and sample at the peak (0.24–0.4 µs)
_MC_BATCH_BYTES = 2_000_000 * 16 * 3.0  # its noise batches (2·10⁶ handle-samples of (x, y))


@dataclass(frozen=True)
class ProbabilityPeakResult:
    """Result of :func:`collision_probability_peak`.

    Attributes
    ----------
    sigma_m : float
    probability : ndarray, shape (T,)
        Closed-form probability of any overlap at every time.
    peak_probability : float
        Its maximum.
    peak_index : int
    peak_time_s : float
        Time of the peak (NaN if the state has no times).
    peak_pair : tuple of int
        The pair contributing most at the peak (``(-1, -1)`` if none).
    mc_probability, mc_stderr : float
        Monte Carlo estimate at the peak and its standard error.

    See Also
    --------
    collision_probability_peak : computes it.
    """

    sigma_m: float
    probability: np.ndarray = field(repr=False)
    peak_probability: float = 0.0
    peak_index: int = 0
    peak_time_s: float = math.nan
    peak_pair: tuple[int, int] = (-1, -1)
    mc_probability: float = 0.0
    mc_stderr: float = 0.0

    def summary(self) -> dict:
        """The ``"collision_probability"`` entry of summary.json."""
        return {
            "sigma_m": self.sigma_m,
            "peak_probability": self.peak_probability,
            "peak_time_s": self.peak_time_s,
            "peak_pair": list(self.peak_pair),
            "mc_probability": self.mc_probability,
            "mc_stderr": self.mc_stderr,
        }


def _probability_plan(state, formation, sigma, n_samples, seed):
    """The arguments checked (``state`` may be a number of times), and the cost of the closed form and Monte Carlo."""
    if isinstance(state, ChainState):
        T = state.n_times
        if state.n_handles != check_formation(formation).n_handles:
            raise InputError(
                "state", f"a state of the formation's {formation.n_handles} handles", f"{state.n_handles} handles"
            )
    else:
        T = check_int("state", state, 1)  # the number of times of a trajectory still to be computed
    if T < 1:
        raise InputError("state", "a trajectory of at least one time", f"{T} times")
    formation = check_formation(formation)
    sigma = check_sigma(sigma)
    n_samples = check_int("n_samples", n_samples, 1, _MAX_SAMPLES)
    seed = check_int("seed", seed, 0)
    N = formation.n_bodies
    # Pairs within z_max·3σ of touching, per body and time: about 2 + 6/m × that reach on the
    # dense default coil (measured: 2.1 at 0.24 m, 2.7 at 0.48 m, 7.2 at 1.2 m, 14.7 at 2.4 m);
    # none below the gap between turns. The exact count is checked again once the pairs are known.
    pairs = float(T) * N * (2.0 + 6.0 * _Z_MAX * 3.0 * sigma) if sigma > 0 else 0.0
    pairs_peak = pairs / T
    closed = Cost(
        bytes=_PROB_BYTES_PER_BODY_TIME * float(T) * N + _PROB_BYTES_PER_PAIR * min(pairs, float(PROBABILITY_BATCH)),
        seconds=_PROB_SECONDS_PER_BODY_TIME * float(T) * N + _PROB_SECONDS_PER_PAIR * pairs,
        what=f"the collision probability of {T:,} times × {N:,} bodies",
        field="formation" if N > T else "sigma",
    )
    mc = Cost(
        bytes=_MC_BATCH_BYTES,
        seconds=_MC_SECONDS_PER_PAIR_SAMPLE * pairs_peak * n_samples,
        what=f"a Monte Carlo check of {n_samples:,} samples",
        field="n_samples",
    )
    return formation, sigma, n_samples, seed, closed + mc


def collision_probability_peak(
    state: ChainState,
    formation: Formation,
    sigma: float,
    *,
    n_samples: int = 4000,
    seed: int = 0,
) -> ProbabilityPeakResult:
    """Peak collision probability along a trajectory and when it occurs.

    The closed form (:func:`coilpath.collision.collision_probability`) at every time
    of ``state``, then a seeded Monte Carlo check
    (:func:`coilpath.collision.collision_probability_mc`) at the peak.

    Parameters
    ----------
    state : ChainState
        The trajectory, shape (T, H), T >= 1.
    formation : Formation
    sigma : float
        Handle position error (m), >= 0.
    n_samples : int, default 4000
        Monte Carlo samples, >= 1.
    seed : int, default 0
        >= 0.

    Returns
    -------
    ProbabilityPeakResult

    Examples
    --------
    >>> from coilpath.studies.trajectory import trajectory
    >>> tr = trajectory(t_start=405.0, t_end=409.0, dt=2.0)
    >>> pk = collision_probability_peak(tr.state, tr.formation, 0.02, n_samples=500)
    >>> round(pk.peak_probability, 4), pk.peak_time_s, pk.peak_pair
    (0.4833, 407.0, (0, 9))
    >>> abs(pk.mc_probability - pk.peak_probability) < 4 * pk.mc_stderr + 0.05
    True
    """
    if not isinstance(state, ChainState):
        raise InputError("state", "a ChainState (a trajectory)", type(state).__name__)
    formation, sigma, n_samples, seed, cost = _probability_plan(state, formation, sigma, n_samples, seed)
    require(cost)
    p, best = collision_probability(state, formation, sigma)
    k = int(np.argmax(p))
    t = float(state.t[k])
    pk = (int(best[k, 0]), int(best[k, 1]))
    mc, se = collision_probability_mc(state.at(k), formation, sigma, n_samples=n_samples, seed=seed)
    return ProbabilityPeakResult(float(sigma), p, float(p[k]), k, t, pk, float(mc[0]), float(se[0]))


@same_parameters(collision_probability_peak)
def collision_probability_peak_cost(*args, **kwargs) -> Cost:
    """What :func:`collision_probability_peak` would cost, without doing it.

    The parameters of :func:`collision_probability_peak`, validated the same way,
    except that ``state`` may also be just the number of times of a trajectory not
    yet computed (an int).

    Returns
    -------
    Cost
        The closed form over every time (from an estimate of the pairs within
        reach of touching, which grows with ``sigma``) then the Monte Carlo at the
        peak; ``field`` is ``"n_samples"`` when the Monte Carlo dominates.

    Examples
    --------
    >>> c = collision_probability_peak_cost(301, None, 0.02)
    >>> c.field, collision_probability_peak_cost(301, None, 0.2).seconds > c.seconds
    ('n_samples', True)
    """
    return _probability_plan(**arguments(collision_probability_peak, args, kwargs))[-1]
