"""Formations: chains of rigid bodies hinged end to end.

A formation of ``N`` bodies has ``N + 1`` handles (hinge points). Body ``k`` joins
handle ``k`` (front) and handle ``k + 1`` (rear). A body of length ``l`` with holes
``e`` from each end has link length ``L = l - 2e``; its rectangle reaches ``e``
beyond each handle along the body axis and ``w / 2`` to each side.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from functools import cached_property

import numpy as np
from numpy.typing import NDArray

from .errors import InputError, check_positive, check_range

__all__ = ["Body", "Formation", "bench_dragon", "handle_labels"]


@dataclass(frozen=True)
class Body:
    """One rigid agent.

    Parameters
    ----------
    length : float
        Overall length ``l`` (m), > 0.
    width : float
        Overall width ``w`` (m), > 0.
    hole : float
        Distance ``e`` from each end to its handle (m), ``0 <= e < l/2``.
    """

    length: float
    width: float
    hole: float

    def __post_init__(self) -> None:
        self.validate("body")

    def validate(self, field: str) -> None:
        """Check the dimensions, naming ``field`` in the error."""
        check_positive(f"{field}.length", self.length, "m")
        check_positive(f"{field}.width", self.width, "m")
        check_range(f"{field}.hole", self.hole, 0.0, self.length / 2, hi_open=True, unit="m (below half the length)")

    @property
    def link(self) -> float:
        """Distance between the body's two handles, ``l - 2e`` (m)."""
        return self.length - 2.0 * self.hole


@dataclass(frozen=True)
class Formation:
    """A chain of bodies, front (lead) first.

    Parameters
    ----------
    bodies : sequence of Body
        At least one body; body 0 is the lead.
    """

    bodies: tuple[Body, ...]

    def __init__(self, bodies: Sequence[Body]) -> None:
        bodies = tuple(bodies)
        if not bodies:
            raise InputError("formation.bodies", "at least 1 body", [])
        for i, b in enumerate(bodies):
            if not isinstance(b, Body):
                raise InputError(f"formation.bodies[{i}]", "a Body", b)
        object.__setattr__(self, "bodies", bodies)

    @classmethod
    def uniform(cls, n: int, length: float, width: float, hole: float) -> Formation:
        """``n`` identical bodies."""
        if int(n) != n or n < 1:
            raise InputError("formation.n_bodies", "an integer >= 1", n)
        return cls([Body(length, width, hole)] * int(n))

    @property
    def n_bodies(self) -> int:
        return len(self.bodies)

    @property
    def n_handles(self) -> int:
        return len(self.bodies) + 1

    @cached_property
    def links(self) -> NDArray[np.float64]:
        """Link lengths (m), shape (N,)."""
        return np.array([b.link for b in self.bodies])

    @cached_property
    def lengths(self) -> NDArray[np.float64]:
        """Body lengths (m), shape (N,)."""
        return np.array([b.length for b in self.bodies])

    @cached_property
    def widths(self) -> NDArray[np.float64]:
        """Body widths (m), shape (N,)."""
        return np.array([b.width for b in self.bodies])

    @cached_property
    def holes(self) -> NDArray[np.float64]:
        """Hole offsets (m), shape (N,)."""
        return np.array([b.hole for b in self.bodies])

    @property
    def total_link_length(self) -> float:
        """Sum of link lengths (m): no handle is further than this behind the lead along the path."""
        return float(self.links.sum())

    def labels(self, lang: str = "zh") -> list[str]:
        """Handle labels, see :func:`handle_labels`."""
        return handle_labels(self.n_bodies, lang)

    # Avoid hashing numpy arrays from cached properties.
    def __hash__(self) -> int:
        return hash(self.bodies)


def handle_labels(n_bodies: int, lang: str = "zh") -> list[str]:
    """Labels of the ``n_bodies + 1`` handles.

    ``lang="zh"`` gives the contest labels: handle 0 ``龙头``, handle n ``第n节龙身``
    (n = 1 .. N-2), handle N-1 ``龙尾`` and handle N ``龙尾（后）``. ``lang="en"``
    gives ``head``, ``body n``, ``tail``, ``tail (rear)``.
    """
    if lang not in ("zh", "en"):
        raise InputError("lang", "'zh' or 'en'", lang)
    head, mid, tail, rear = (
        ("龙头", "第{}节龙身", "龙尾", "龙尾（后）")
        if lang == "zh"
        else (
            "head",
            "body {}",
            "tail",
            "tail (rear)",
        )
    )
    if n_bodies == 1:
        return [head, rear]
    return [head] + [mid.format(n) for n in range(1, n_bodies - 1)] + [tail, rear]


def bench_dragon() -> Formation:
    """The paper's 223-agent echelon (the contest's bench dragon).

    Lead 3.41 m, the other 222 bodies 2.20 m, all 0.30 m wide with holes 0.275 m
    from each end: links of 2.86 m and 1.65 m, 224 handles.
    """
    return Formation([Body(3.41, 0.30, 0.275)] + [Body(2.20, 0.30, 0.275)] * 222)
