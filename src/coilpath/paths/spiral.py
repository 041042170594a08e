"""Archimedean spirals: closed-form arc length, its inverse, float resolution, the inward spiral path.

The spiral ``r = bφ`` (``b = pitch/2π``) has arc length from the centre
``S(φ) = (b/2)(φ√(1+φ²) + asinh φ)``; the paper's eq. (1)–(3) in
:func:`spiral_arc_length`, :func:`spiral_arc_length_inverse` and
:class:`ArchimedeanSpiral`.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ..checks import check_array, check_bool, check_finite, check_positive
from ..errors import InputError
from .composite import CompositePath
from .segments import PolarSegment

__all__ = ["ArchimedeanSpiral", "inward_spiral", "spiral_arc_length", "spiral_arc_length_inverse", "spiral_resolution"]

FloatArray = NDArray[np.float64]


def _arc_S(phi: FloatArray, b: float) -> FloatArray:
    # Unchecked S(φ) for the solver's hot paths (arguments already validated).
    return 0.5 * b * (phi * np.sqrt(1.0 + phi * phi) + np.arcsinh(phi))


def spiral_arc_length(phi: ArrayLike, b: float) -> FloatArray:
    """Arc length of ``r = b φ`` from the centre to unrolled angle ``φ``.

    Parameters
    ----------
    phi : array_like
        Unrolled angle(s) ``φ >= 0`` (rad), finite.
    b : float
        Spiral constant ``pitch / 2π`` (m/rad), > 0.

    Returns
    -------
    ndarray
        ``S(φ) = (b/2)(φ√(1+φ²) + asinh φ)`` in metres, same shape as ``phi``.

    Raises
    ------
    InputError
        A negative or non-finite angle, a bad ``b``, or an arc length beyond the float range.

    Examples
    --------
    The first turn of a 0.55 m pitch spiral is 1.86 m long:

    >>> spiral_arc_length([0.0, 2 * np.pi], 0.55 / (2 * np.pi)).round(6).tolist()
    [0.0, 1.860674]
    """
    b = check_positive("b", b, "m/rad")
    phi = check_array("phi", phi)
    if phi.size and phi.min() < 0:
        raise InputError("phi", ">= 0 rad (unrolled angle from the centre)", float(phi.min()))
    with np.errstate(over="ignore", invalid="ignore"):
        out = _arc_S(phi, b)
    if out.size and not np.isfinite(out).all():
        raise InputError("phi", f"an angle whose arc length is a finite number at b = {b:g} m/rad", float(phi.max()))
    return out


def spiral_arc_length_inverse(s: ArrayLike, b: float) -> FloatArray:
    """Invert :func:`spiral_arc_length`: the unrolled angle ``φ`` with ``S(φ) = s``.

    Newton's method from ``φ = √(2s/b)``, which lies right of the root because
    ``S(φ) >= bφ²/2``; ``S`` is increasing and convex, so the iteration decreases
    monotonically to the root (at most 60 steps).

    Parameters
    ----------
    s : array_like
        Arc length(s) from the centre, ``s >= 0`` (m), finite.
    b : float
        Spiral constant ``pitch / 2π`` (m/rad), > 0.

    Returns
    -------
    ndarray
        ``φ`` (rad), same shape as ``s``.

    Examples
    --------
    >>> b = 0.55 / (2 * np.pi)
    >>> float(spiral_arc_length_inverse(spiral_arc_length(32 * np.pi, b), b) / np.pi)
    32.0
    """
    b = check_positive("b", b, "m/rad")
    s = check_array("s", s)
    if s.size and s.min() < 0:
        raise InputError("s", ">= 0 m (arc length from the centre)", float(s.min()))
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        finite = np.isfinite(np.sqrt(2.0 * s / b)).all()
    if s.size and not finite:
        raise InputError("s", f"an arc length whose angle is a finite number at b = {b:g} m/rad", float(s.max()))
    return _arc_S_inverse(s, b)


def _arc_S_inverse(s: FloatArray, b: float) -> FloatArray:
    # Unchecked inverse of S (arguments validated by the caller); s < 0 by rounding counts as 0.
    phi = np.sqrt(2.0 * np.maximum(s, 0.0) / b)
    for _ in range(60):
        root = np.sqrt(1.0 + phi * phi)
        step = (0.5 * b * (phi * root + np.arcsinh(phi)) - s) / (b * root)
        phi = phi - step
        if np.all(np.abs(step) <= 1e-15 * (1.0 + phi)):
            break
    return np.maximum(phi, 0.0)


def spiral_resolution(pitch: float, theta: float) -> float:
    """Float resolution (m) of positions on the spiral ``r = bθ`` near spiral angle ``θ``.

    The solver works in the unrolled angle and in arc length from the centre, so a
    position is known to about ``spacing(θ)·ds/dθ + spacing(S(θ)) + spacing(r)``:
    one unit in the last place of each (``np.spacing``) turned into metres.

    Parameters
    ----------
    pitch : float
        m, > 0.
    theta : float
        Spiral angle (rad), >= 0.

    Returns
    -------
    float
        m; ``inf`` where the numbers overflow.

    Examples
    --------
    On the 16th turn positions are known to 2e-13 m; 2·10⁸ turns out, only to 34 m:

    >>> f"{spiral_resolution(0.55, 32 * np.pi):.1e}", round(spiral_resolution(0.55, 2 * np.pi * 2e8))
    ('1.8e-13', 34)
    """
    b = check_positive("pitch", pitch, "m") / (2.0 * np.pi)
    th = abs(check_finite("theta", theta))
    with np.errstate(over="ignore", invalid="ignore"):
        speed = b * np.hypot(1.0, th)
        S = _arc_S(np.float64(th), b)
        res = np.spacing(th) * speed + np.spacing(S) + np.spacing(b * th)
    return float(res) if np.isfinite(res) else float("inf")


@dataclass(frozen=True)
class ArchimedeanSpiral(PolarSegment):
    """Piece of the Archimedean spiral ``r = r0 + bθ`` with ``b = pitch/2π``.

    The point at spiral angle ``θ`` is ``r(θ)(cos α, sin α)`` with polar angle
    ``α = rotation ± θ``, the sign chosen so that the curve turns clockwise or
    counter-clockwise as it is travelled from ``theta_start`` to ``theta_end``.
    Travel is inward when ``theta_end < theta_start``.

    Parameters
    ----------
    pitch : float
        Distance between successive turns (m), > 0.
    theta_start, theta_end : float
        Spiral angle where travel starts and ends (rad); ``r`` must be >= 0 on the range.
    r0 : float, default 0
        Radius at ``θ = 0`` (m).
    clockwise : bool, default True
        Rotation sense during travel.
    rotation : float, default 0
        Rotation of the whole spiral about the origin (rad).

    Notes
    -----
    Native parameter: ``q = ±φ`` with the unrolled angle ``φ = θ + r0/b`` (``r = bφ``),
    the sign making ``q`` increase with travel. Arc length uses the closed form
    :func:`spiral_arc_length`.

    Examples
    --------
    The 16th turn of a 0.55 m pitch spiral, coiled in clockwise from (8.8, 0):

    >>> turn = ArchimedeanSpiral(0.55, 32 * np.pi, 30 * np.pi)
    >>> round(turn.length, 6), turn.point([0.0, turn.length]).round(6).tolist()
    (53.566979, [[8.8, -0.0], [8.25, -0.0]])
    >>> float(turn.theta_of_q(turn.q_of_theta(31 * np.pi)) / np.pi)
    31.0
    """

    pitch: float
    theta_start: float
    theta_end: float
    r0: float = 0.0
    clockwise: bool = True
    rotation: float = 0.0
    b: float = field(init=False, repr=False)
    _d: float = field(init=False, repr=False)  # +1 outward, -1 inward
    _S_start: float = field(init=False, repr=False)

    def __post_init__(self) -> None:
        check_positive("pitch", self.pitch, "m")
        ts = check_finite("theta_start", self.theta_start)
        te = check_finite("theta_end", self.theta_end)
        check_finite("r0", self.r0)
        check_finite("rotation", self.rotation)
        check_bool("clockwise", self.clockwise)
        if ts == te:
            raise InputError("theta_end", "!= theta_start (a spiral piece of zero length)", te)
        b = self.pitch / (2.0 * np.pi)
        phi0 = self.r0 / b
        for name, th in (("theta_start", ts), ("theta_end", te)):
            if th + phi0 < 0:
                raise InputError(name, f">= {-phi0:g} rad (radius r0 + bθ must be >= 0)", th)
        d = 1.0 if te > ts else -1.0
        m = -d if self.clockwise else d  # polar angle = rotation + m θ
        set_ = object.__setattr__
        set_(self, "b", b)
        set_(self, "_d", d)
        with np.errstate(over="ignore", invalid="ignore"):
            S_start = float(_arc_S(np.asarray(ts + phi0, dtype=float), b))
            S_end = float(_arc_S(np.asarray(te + phi0, dtype=float), b))
        for name, th, S in (("theta_start", ts, S_start), ("theta_end", te, S_end)):
            if not np.isfinite(S):
                raise InputError(
                    name, f"an angle whose arc length from the centre is finite at pitch {self.pitch:g} m", th
                )
        set_(self, "_S_start", S_start)
        # r = bφ = (b d) q and α = (d m) q + rotation − m φ0.
        coef = (0.0, 0.0, 0.0, b * d, d * m, self.rotation - m * phi0)
        self._derive(d * (ts + phi0), d * (te + phi0), abs(S_end - S_start), coef)

    def speed_q(self, q: FloatArray) -> FloatArray:
        q = np.asarray(q, dtype=float)
        return self.b * np.sqrt(1.0 + q * q)

    def u_of_q(self, q: FloatArray) -> FloatArray:
        phi = self._d * np.asarray(q, dtype=float)
        return self._d * (_arc_S(phi, self.b) - self._S_start)

    def q_of_u(self, u: FloatArray) -> FloatArray:
        target = self._S_start + self._d * np.asarray(u, dtype=float)
        return self._d * _arc_S_inverse(target, self.b)

    @property
    def resolution(self) -> float:
        # Local arc lengths are differences of S(φ) from the centre: add one ulp of those.
        S_end = self._S_start + self._d * self.length
        return super().resolution + float(np.spacing(max(abs(self._S_start), abs(S_end))))

    def theta_of_q(self, q: ArrayLike) -> FloatArray:
        """Spiral angle θ (rad) at native parameter ``q``."""
        return self._d * np.asarray(q, dtype=float) - self.r0 / self.b

    def q_of_theta(self, theta: ArrayLike) -> FloatArray:
        """Native parameter at spiral angle θ (rad)."""
        return self._d * (np.asarray(theta, dtype=float) + self.r0 / self.b)


def inward_spiral(
    pitch: float,
    theta_lead: float,
    trail: float,
    *,
    r0: float = 0.0,
    clockwise: bool = True,
    theta_end: float | None = None,
) -> CompositePath:
    """An inward spiral path with ``s = 0`` at spiral angle ``theta_lead``.

    The path starts ``trail`` metres of arc behind the lead's start (so a formation
    whose links add up to at most ``trail`` fits behind it) and runs in to
    ``theta_end`` (default: the centre, ``r = 0``).

    Parameters
    ----------
    pitch : float
        Spiral pitch (m), > 0.
    theta_lead : float
        Spiral angle of the lead at ``s = 0`` (rad), e.g. ``32π`` for the 16th turn.
    trail : float
        Arc length (m) the path must extend behind ``s = 0``, >= 0.
    r0 : float, default 0
        Radius at θ = 0 (m).
    clockwise : bool, default True
        Rotation sense while coiling in.
    theta_end : float, optional
        Where the path ends (rad), < ``theta_lead``.

    Returns
    -------
    CompositePath
        One :class:`ArchimedeanSpiral` segment; ``s`` increases inward.

    Examples
    --------
    >>> path = inward_spiral(0.55, 32 * np.pi, 10.0)
    >>> round(path.s_min, 6), round(path.s_max, 3), path.point([0.0]).round(6).tolist()
    (-11.0, 442.59, [[8.8, -0.0]])
    """
    pitch = check_positive("pitch", pitch, "m")
    theta_lead = check_finite("theta_lead", theta_lead)
    trail = check_finite("trail", trail)
    r0 = check_finite("r0", r0)
    check_bool("clockwise", clockwise)
    if trail < 0:
        raise InputError("trail", ">= 0 m", trail)
    b = pitch / (2.0 * np.pi)
    phi0 = r0 / b
    if not np.isfinite(phi0):
        raise InputError("r0", f"a radius at θ = 0 that is a finite number of turns at pitch {pitch:g} m", r0)
    if theta_lead + phi0 <= 0:
        raise InputError("theta_lead", f"> {-phi0:g} rad (the lead must start off the spiral centre)", theta_lead)
    theta_end = -phi0 if theta_end is None else check_finite("theta_end", theta_end)
    if theta_end >= theta_lead:
        raise InputError("theta_end", f"< theta_lead = {theta_lead:g} rad", theta_end)
    with np.errstate(over="ignore", invalid="ignore"):
        S_lead = float(_arc_S(np.asarray(theta_lead + phi0, dtype=float), b))
    if not np.isfinite(S_lead):
        raise InputError(
            "theta_lead", f"an angle whose arc length from the centre is finite at pitch {pitch:g} m", theta_lead
        )
    # 1 m of slack so a lead at s = 0 never sits on the path's first point.
    try:
        phi_far = float(spiral_arc_length_inverse(S_lead + trail + 1.0, b))
    except InputError:  # the far end's angle is beyond the float range
        raise InputError("trail", "an arc length behind the lead whose spiral angle is finite (m)", trail) from None
    seg = ArchimedeanSpiral(pitch, phi_far - phi0, theta_end, r0=r0, clockwise=clockwise)
    return CompositePath([seg], s_start=-(float(spiral_arc_length(phi_far, b)) - S_lead))
