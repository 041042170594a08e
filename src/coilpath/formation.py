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

from .checks import check_int, check_positive, check_range
from .errors import InputError

__all__ = ["MAX_BODIES", "MAX_BODY_SIZE", "Body", "Formation", "bench_dragon", "handle_labels"]

#: Largest body length or width (m).
MAX_BODY_SIZE = 1e9
#: Most bodies a formation may have (counts stay exact in float64 arithmetic well below 2⁵³).
MAX_BODIES = 10**12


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

    Examples
    --------
    >>> body = Body(2.2, 0.3, 0.275)
    >>> round(body.link, 12), body.validated("body")
    (1.65, (2.2, 0.3, 0.275))
    """

    length: float
    width: float
    hole: float

    def __post_init__(self) -> None:
        self.validate("body")

    def validate(self, field: str) -> None:
        """Check the dimensions, naming ``field`` in the error."""
        self.validated(field)

    def validated(self, field: str) -> tuple[float, float, float]:
        """The checked dimensions ``(length, width, hole)`` as floats, naming ``field`` in an error."""
        return _check_dims(field, self.length, self.width, self.hole)

    @property
    def link(self) -> float:
        """Distance between the body's two handles, ``l - 2e`` (m)."""
        return self.length - 2.0 * self.hole


def _check_dims(field: str, length: float, width: float, hole: float) -> tuple[float, float, float]:
    length = check_positive(f"{field}.length", length, "m")
    width = check_positive(f"{field}.width", width, "m")
    for name, x in (("length", length), ("width", width)):
        if x > MAX_BODY_SIZE:  # larger bodies would overflow squared distances of their paths
            raise InputError(f"{field}.{name}", f"(0, {MAX_BODY_SIZE:g}] m", x)
    hole = check_range(f"{field}.hole", hole, 0.0, length / 2, hi_open=True, unit="m (below half the length)")
    return length, width, hole


#: Bytes per body of the expanded per-body arrays (links, lengths, widths, holes, float64 each).
_BYTES_PER_BODY = 4 * 8


class Formation:
    """A chain of bodies, front (lead) first.

    Stored as *runs* of identical consecutive bodies (``count, length, width, hole``),
    so a formation of millions of equal bodies costs a few numbers to build; the
    per-body arrays (:attr:`links`, :attr:`lengths`, …) and the :attr:`bodies` tuple
    are expanded on first use (and refused over the compute budget). Two formations
    are equal when their bodies are, body by body.

    Parameters
    ----------
    bodies : sequence of Body
        At least one body; body 0 is the lead.

    See Also
    --------
    Formation.from_runs : build from ``(count, length, width, hole)`` runs.

    Examples
    --------
    >>> f = Formation([Body(3.41, 0.3, 0.275)] + [Body(2.2, 0.3, 0.275)] * 2)
    >>> f, f.n_handles, f.runs[1]
    (Formation(3 bodies: 1×(3.41, 0.3, 0.275), 2×(2.2, 0.3, 0.275)), 4, (2, 2.2, 0.3, 0.275))
    >>> f.links.round(12).tolist(), round(f.total_link_length, 12)
    ([2.86, 1.65, 1.65], 6.16)
    """

    def __init__(self, bodies: Sequence[Body]) -> None:
        if isinstance(bodies, Formation):
            bodies = bodies.bodies
        try:
            bodies = tuple(bodies)
        except TypeError:
            raise InputError("formation.bodies", "a sequence of Body", bodies) from None
        if not bodies:
            raise InputError("formation.bodies", "at least 1 body", [])
        counts: list[int] = []
        dims: list[tuple[float, float, float]] = []
        prev = None
        for i, b in enumerate(bodies):
            if b is prev:  # [Body(...)] * n repeats one object: the common, fast case
                counts[-1] += 1
                continue
            if not isinstance(b, Body):
                raise InputError(f"formation.bodies[{i}]", "a Body", b)
            d = (float(b.length), float(b.width), float(b.hole))
            if dims and d == dims[-1]:
                counts[-1] += 1
            else:
                counts.append(1)
                dims.append(d)
            prev = b
        self._set_runs(np.array(counts, dtype=np.int64), np.array(dims, dtype=np.float64).reshape(-1, 3))

    def _set_runs(self, counts: NDArray[np.int64], dims: NDArray[np.float64]) -> None:
        # Canonical form: adjacent equal runs merged, so equality is a comparison of runs.
        keep = np.ones(counts.size, dtype=bool)
        if counts.size > 1:
            keep[1:] = np.any(dims[1:] != dims[:-1], axis=1)
        group = np.cumsum(keep) - 1
        merged = np.zeros(int(keep.sum()), dtype=np.int64)
        np.add.at(merged, group, counts)
        d = dims[keep]
        for name, value in (("_counts", merged), ("_length", d[:, 0]), ("_width", d[:, 1]), ("_hole", d[:, 2])):
            value.setflags(write=False)
            object.__setattr__(self, name, value)

    def __setattr__(self, name: str, value: object) -> None:
        raise AttributeError("Formation is immutable")

    def __reduce__(self):
        dims = np.stack((self._length, self._width, self._hole), axis=-1)
        return (_from_canonical_runs, (self._counts.copy(), dims))

    @classmethod
    def from_runs(cls, runs: Sequence[Sequence[float]], field: str = "formation.bodies") -> Formation:
        """A formation from runs of identical bodies, in O(number of runs).

        Parameters
        ----------
        runs : sequence of (count, length, width, hole)
            ``count`` identical bodies (an integer >= 1) of length ``l`` (m), width
            ``w`` (m) and holes ``e`` from each end (m, ``0 <= e < l/2``), front first.
        field : str, default "formation.bodies"
            Prefix of the field names in errors, e.g. ``formation.bodies[2].count``.

        Returns
        -------
        Formation

        Examples
        --------
        >>> f = Formation.from_runs([(1, 3.41, 0.30, 0.275), (222, 2.20, 0.30, 0.275)])
        >>> f == bench_dragon(), f.n_bodies
        (True, 223)
        """
        try:
            runs = list(runs)
        except TypeError:
            raise InputError(field, "a sequence of (count, length, width, hole) runs", runs) from None
        if not runs:
            raise InputError(field, "at least 1 body", [])
        counts = np.empty(len(runs), dtype=np.int64)
        dims = np.empty((len(runs), 3))
        for i, run in enumerate(runs):
            try:
                count, length, width, hole = run
            except (TypeError, ValueError):
                raise InputError(f"{field}[{i}]", "(count, length, width, hole)", run) from None
            counts[i] = check_int(f"{field}[{i}].count", count, 1, MAX_BODIES)
            dims[i] = _check_dims(f"{field}[{i}]", length, width, hole)
        total = int(counts.sum())
        if total > MAX_BODIES:
            raise InputError(f"{field}", f"at most {MAX_BODIES:.3g} bodies in all", total)
        self = cls.__new__(cls)
        self._set_runs(counts, dims)
        return self

    @classmethod
    def uniform(cls, n: int, length: float, width: float, hole: float) -> Formation:
        """``n`` identical bodies.

        Examples
        --------
        >>> Formation.uniform(10_000, 2.2, 0.3, 0.275)
        Formation(10000 bodies: 10000×(2.2, 0.3, 0.275))
        """
        n = check_int("formation.n_bodies", n, 1, MAX_BODIES)
        return cls.from_runs([(n, length, width, hole)])

    @property
    def runs(self) -> tuple[tuple[int, float, float, float], ...]:
        """The runs of identical consecutive bodies, ``(count, length, width, hole)``, front first."""
        return tuple(
            (int(c), float(a), float(b), float(e))
            for c, a, b, e in zip(self._counts, self._length, self._width, self._hole, strict=True)
        )

    @property
    def run_counts(self) -> NDArray[np.int64]:
        """Bodies in each run, shape (R,)."""
        return self._counts

    @property
    def run_links(self) -> NDArray[np.float64]:
        """Link length of each run's bodies (m), shape (R,)."""
        return self._length - 2.0 * self._hole

    @cached_property
    def n_bodies(self) -> int:
        return int(self._counts.sum())

    @property
    def n_handles(self) -> int:
        return self.n_bodies + 1

    @property
    def shortest_link(self) -> float:
        """Shortest link (m)."""
        return float(self.run_links.min())

    @property
    def longest_link(self) -> float:
        """Longest link (m)."""
        return float(self.run_links.max())

    def _expand(self, values: NDArray[np.float64]) -> NDArray[np.float64]:
        from .budget import Cost, require  # local: budget imports errors, not formation

        n = self.n_bodies
        require(Cost(bytes=n * _BYTES_PER_BODY, what=f"the per-body arrays of {n} bodies"), "formation")
        out = np.repeat(values, self._counts)
        out.setflags(write=False)
        return out

    @cached_property
    def bodies(self) -> tuple[Body, ...]:
        """The bodies, front first (one :class:`Body` object per run, repeated)."""
        from .budget import Cost, require

        n = self.n_bodies
        # 8 B a pointer in the list and again in the tuple, ~10 ns each to fill.
        cost = Cost(bytes=16.0 * n + 200.0 * self._counts.size, seconds=2e-8 * n, what=f"a tuple of {n:,} bodies")
        require(cost, "formation")
        out: list[Body] = []
        for c, a, b, e in zip(self._counts, self._length, self._width, self._hole, strict=True):
            out.extend([Body(float(a), float(b), float(e))] * int(c))
        return tuple(out)

    @cached_property
    def links(self) -> NDArray[np.float64]:
        """Link lengths (m), shape (N,)."""
        return self._expand(self._length - 2.0 * self._hole)

    @cached_property
    def lengths(self) -> NDArray[np.float64]:
        """Body lengths (m), shape (N,)."""
        return self._expand(self._length)

    @cached_property
    def widths(self) -> NDArray[np.float64]:
        """Body widths (m), shape (N,)."""
        return self._expand(self._width)

    @cached_property
    def holes(self) -> NDArray[np.float64]:
        """Hole offsets (m), shape (N,)."""
        return self._expand(self._hole)

    @property
    def total_link_length(self) -> float:
        """Sum of link lengths (m): no handle is further than this behind the lead along the path."""
        return float(self.links.sum())

    def sub(self, start: int = 0, stop: int | None = None) -> Formation:
        """Bodies ``start`` to ``stop - 1`` as a formation (``formation.bodies[start:stop]``), in O(runs).

        Examples
        --------
        >>> bench_dragon().sub(0, 3)
        Formation(3 bodies: 1×(3.41, 0.3, 0.275), 2×(2.2, 0.3, 0.275))
        """
        n = self.n_bodies
        start = check_int("start", start, 0, n - 1)
        stop = n if stop is None else check_int("stop", stop, start + 1, n)
        if start == 0 and stop == n:
            return self
        ends = np.cumsum(self._counts)
        begins = ends - self._counts
        c = np.minimum(ends, stop) - np.maximum(begins, start)
        keep = c > 0
        dims = np.stack((self._length, self._width, self._hole), axis=-1)[keep]
        return _from_canonical_runs(c[keep].astype(np.int64), dims)

    def labels(self, lang: str = "zh") -> list[str]:
        """Handle labels, see :func:`handle_labels`.

        Examples
        --------
        >>> bench_dragon().labels("en")[-2:]
        ['tail', 'tail (rear)']
        """
        return handle_labels(self.n_bodies, lang)

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, Formation):
            return NotImplemented
        return (
            np.array_equal(self._counts, other._counts)
            and np.array_equal(self._length, other._length)
            and np.array_equal(self._width, other._width)
            and np.array_equal(self._hole, other._hole)
        )

    def __hash__(self) -> int:
        return hash((self._counts.tobytes(), self._length.tobytes(), self._width.tobytes(), self._hole.tobytes()))

    def __repr__(self) -> str:
        runs = ", ".join(f"{c}×({a:g}, {b:g}, {e:g})" for c, a, b, e in self.runs[:4])
        more = ", …" if self._counts.size > 4 else ""
        return f"Formation({self.n_bodies} bodies: {runs}{more})"


def _from_canonical_runs(counts: NDArray[np.int64], dims: NDArray[np.float64]) -> Formation:
    f = Formation.__new__(Formation)
    f._set_runs(np.asarray(counts, dtype=np.int64), np.asarray(dims, dtype=np.float64).reshape(-1, 3))
    return f


def handle_labels(n_bodies: int, lang: str = "zh") -> list[str]:
    """Labels of the ``n_bodies + 1`` handles.

    ``lang="zh"`` gives the contest labels: handle 0 ``龙头``, handle n ``第n节龙身``
    (n = 1 .. N-2), handle N-1 ``龙尾`` and handle N ``龙尾（后）``. ``lang="en"``
    gives ``head``, ``body n``, ``tail``, ``tail (rear)``.

    Examples
    --------
    >>> handle_labels(3, "en")
    ['head', 'body 1', 'tail', 'tail (rear)']
    >>> handle_labels(3)
    ['龙头', '第1节龙身', '龙尾', '龙尾（后）']
    """
    n_bodies = check_int("n_bodies", n_bodies, 1)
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

    Examples
    --------
    >>> f = bench_dragon()
    >>> f.n_handles, round(f.longest_link, 12), round(f.shortest_link, 12)
    (224, 2.86, 1.65)
    """
    return Formation.from_runs([(1, 3.41, 0.30, 0.275), (222, 2.20, 0.30, 0.275)])
