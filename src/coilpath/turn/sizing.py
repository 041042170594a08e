"""The traversal's sizes without placing anything: the studies' cost estimates and their checks.

How far the lead travels while a formation traverses a turn, how many handles an
envelope chunk places, and whether a spiral resolves the positions well enough: what
the studies of :mod:`coilpath.studies` need to know before they allocate (their
``*_cost`` twins), computed from the formation and the turn alone.

Examples
--------
>>> from coilpath.formation import Formation
>>> s_a, s_b = traversal_estimate(Formation.uniform(4, 2.0, 0.3, 0.275), 13.6, 5.0)
>>> s_a
-5.0
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ..errors import InputError
from ..formation import Formation
from ..kinematics import RESOLUTION_FRACTION
from ..paths import spiral_resolution
from .geometry import Turnaround
from .traversal import chain_extent_estimate

__all__ = ["check_path_resolution", "check_traversal_resolution", "handles_within", "traversal_estimate"]


def traversal_estimate(formation: Formation, s_exit: float, margin: float) -> tuple[float, float]:
    """The lead window ``[s_a, s_b]`` of :func:`traversal`, estimated from the runs without placing anything.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> s_a, s_b = traversal_estimate(Formation.uniform(4, 2.0, 0.3, 0.275), 13.6, 5.0)
    >>> s_a, round(s_b, 6)
    (-5.0, 24.69)
    """
    total = float(np.sum(formation.run_counts * formation.run_links))
    return -margin, s_exit + margin + 1.05 * total


def handles_within(formation: Formation, reach: ArrayLike) -> np.ndarray:
    """Handles of the chain's front down to ``reach`` m of links behind the lead, from the runs.

    Every handle whose links in front of it add up to at most ``reach``, and the next
    one (the rear handle of the link that crosses ``reach``): the handles a placement
    of a front reaching that far must include.

    Parameters
    ----------
    formation : Formation
    reach : array_like, shape (n,)
        Arc lengths behind the lead (m).

    Returns
    -------
    ndarray, shape (n,)
        Counts of handles (floats), at most ``formation.n_handles``.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> handles_within(Formation.uniform(4, 2.0, 0.3, 0.275), [0.0, 1.5, 3.0, 100.0]).tolist()
    [2.0, 3.0, 4.0, 5.0]
    """
    counts, links = formation.run_counts.astype(float), formation.run_links
    ends = np.cumsum(counts * links)  # arc of chain behind the lead at each run's end
    starts = ends - counts * links
    r = np.maximum(np.asarray(reach, dtype=float), 0.0)[:, None]
    inside = np.clip(np.floor((r - starts[None, :]) / links[None, :]) + 1.0, 0.0, counts[None, :])
    return np.minimum(1.0 + inside.sum(axis=1), formation.n_handles)


def check_path_resolution(formation: Formation, turn: Turnaround, extent: float, field: str, value: Any) -> None:
    """Refuse a turn path ``extent`` m of spiral long whose far end float precision cannot resolve.

    The far end of a spiral ``extent`` metres of arc beyond the entry is at
    ``S(φ) ≈ S(θ_entry) + extent`` with ``S ≈ bφ²/2``; one ulp there (in angle, arc
    length and position, :func:`coilpath.paths.spiral_resolution`) must be at most
    :data:`~coilpath.kinematics.RESOLUTION_FRACTION` of the shortest link.

    Raises
    ------
    InputError
        Naming ``field`` (the parameter that makes the path long) and ``value``.

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.geometry import s_curve
    >>> f = Formation.uniform(4, 2.0, 0.3, 0.275)
    >>> check_path_resolution(f, s_curve(1.7), 100.0, "margin", 5.0)  # fine: no error
    >>> check_path_resolution(f, s_curve(1.7), 1e15, "margin", 1e15)  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: margin = ... is out of range: allowed a window whose path float precision ...
    """
    b = turn.pitch / (2.0 * math.pi)
    far = math.sqrt(2.0 * (0.5 * b * turn.theta_entry**2 + extent + 1.0) / b) + turn.theta_entry
    res = spiral_resolution(turn.pitch, far) if math.isfinite(far) else math.inf
    L = formation.shortest_link
    if not res <= RESOLUTION_FRACTION * L:
        raise InputError(
            field,
            f"a window whose path float precision can resolve: {extent:.3g} m of spiral beyond the turn is "
            f"resolved only to {res:.3g} m, over {RESOLUTION_FRACTION:g} of the {L:g} m link",
            value,
        )


def check_traversal_resolution(formation: Formation, turn: Turnaround, margin: float) -> None:
    """:func:`check_path_resolution` of a traversal's paths, naming the margin or the formation (the longer).

    Examples
    --------
    >>> from coilpath.formation import Formation
    >>> from coilpath.turn.geometry import s_curve
    >>> check_traversal_resolution(Formation.uniform(4, 2.0, 0.3, 0.275), s_curve(1.7), 5.0)  # fine: no error
    """
    s_a, s_b = traversal_estimate(formation, turn.s_exit, margin)
    chain = chain_extent_estimate(formation)
    field, value = ("formation", f"{formation.n_bodies:,} bodies") if chain > margin else ("margin", margin)
    check_path_resolution(formation, turn, max(-s_a, s_b) + chain + 10.0, field, value)
