"""The trajectory study: every handle's position and speed on the inward spiral."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InputError, check_finite, check_positive
from ..formation import Formation, bench_dragon
from ..kinematics import ChainState, simulate, time_grid
from ..paths import CompositePath, inward_spiral

__all__ = ["DEFAULT_THETA_HEAD", "TrajectoryResult", "default_spiral_path", "trajectory"]

#: The lead starts on the 16th turn, θ = 32π (point (8.8, 0) for pitch 0.55 m).
DEFAULT_THETA_HEAD = 32.0 * np.pi


def default_spiral_path(
    formation: Formation, pitch: float = 0.55, theta_head: float = DEFAULT_THETA_HEAD, *, clockwise: bool = True
) -> CompositePath:
    """The inward spiral with ``s = 0`` at the lead's start and room for the whole formation behind it.

    A link's arc is longer than its chord. Behind the lead the spiral's curvature
    only decreases, so no link needs more arc than on a circle of the lead's
    curvature κ: ``(2/κ) asin(Lκ/2)`` (or ``πL/2`` when ``Lκ >= 2``); the path
    extends the sum of those behind the lead.
    """
    pitch = check_positive("pitch", pitch, "m")
    b = pitch / (2.0 * np.pi)
    phi = max(float(theta_head), 1e-9)
    kappa = (2.0 + phi * phi) / (b * (1.0 + phi * phi) ** 1.5)
    half = 0.5 * formation.links * kappa
    arcs = np.where(half < 1.0, 2.0 * np.arcsin(np.minimum(half, 1.0)) / kappa, 0.5 * np.pi * formation.links)
    return inward_spiral(pitch, theta_head, float(arcs.sum()), clockwise=clockwise)


@dataclass(frozen=True)
class TrajectoryResult:
    """Result of :func:`trajectory`.

    Attributes
    ----------
    state : ChainState
        Positions ``(T, H, 2)`` and speeds ``(T, H)`` at the times ``state.t``.
    formation : Formation
    path : CompositePath
    pitch : float
        m.
    head_speed : float
        m/s.
    theta_head : float
        Spiral angle of the lead at t = 0 (rad).
    """

    state: ChainState
    formation: Formation
    path: CompositePath
    pitch: float
    head_speed: float
    theta_head: float

    @property
    def t(self) -> np.ndarray:
        return self.state.t

    def summary(self) -> dict:
        """The ``"trajectory"`` entry of summary.json."""
        t = self.state.t
        dt = float(t[1] - t[0]) if t.size > 1 else 0.0
        return {
            "t_start_s": float(t[0]),
            "t_end_s": float(t[-1]),
            "dt_s": dt,
            "handles": int(self.state.n_handles),
        }


def trajectory(
    formation: Formation | None = None,
    *,
    pitch: float = 0.55,
    head_speed: float = 1.0,
    theta_head: float = DEFAULT_THETA_HEAD,
    t_start: float = 0.0,
    t_end: float = 300.0,
    dt: float = 1.0,
    clockwise: bool = True,
) -> TrajectoryResult:
    """Every handle's position and exact speed while the lead coils in at constant speed.

    Parameters
    ----------
    formation : Formation, optional
        Default: the paper's 223-agent echelon.
    pitch : float, default 0.55
        Spiral pitch (m), > 0.
    head_speed : float, default 1
        Lead speed (m/s), > 0.
    theta_head : float, default 32π
        Spiral angle of the lead at t = 0 (rad), > 0.
    t_start, t_end, dt : float
        Time grid (s): ``t_start, t_start + dt, …, t_end``; ``dt > 0``.
    clockwise : bool, default True
        Sense of coiling in (counter-clockwise gives the mirror image, y → −y).

    Returns
    -------
    TrajectoryResult

    Raises
    ------
    InputError
        On a parameter out of range.
    PathDomainError, PlacementError
        If the lead would pass the spiral centre within the time window.
    """
    formation = bench_dragon() if formation is None else formation
    pitch = check_positive("pitch", pitch, "m")
    head_speed = check_positive("head_speed", head_speed, "m/s")
    theta_head = check_finite("theta_head", theta_head)
    if theta_head <= 0:
        raise InputError("theta_head", "> 0 rad (the lead must start on the spiral, off its centre)", theta_head)
    t = time_grid(t_start, t_end, dt)
    path = default_spiral_path(formation, pitch, theta_head, clockwise=clockwise)
    if t[-1] * head_speed > path.s_max or t[0] * head_speed < path.s_min:
        bad = t[-1] if t[-1] * head_speed > path.s_max else t[0]
        raise InputError(
            "t_end" if bad == t[-1] else "t_start",
            f"a time at which the lead is still on the spiral: [{path.s_min / head_speed:.6g}, "
            f"{path.s_max / head_speed:.6g}] s",
            float(bad),
        )
    state = simulate(path, formation, t, head_speed=head_speed)
    return TrajectoryResult(state, formation, path, pitch, head_speed, theta_head)
