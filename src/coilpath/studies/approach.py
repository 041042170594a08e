"""The approach to first contact: the formation and its true clearance over the last stretch before it touches.

The first-contact scan keeps its level-0 clearance only up to its search horizon
(0.1 m by default), which is what it needs to find the contact; this study gives the
clearance of the closing stretch itself, sample by sample, saturated only at a horizon
chosen for the picture (0.5 m), with the pair that attains it. The video of the
approach (``coilpath run --animate``) draws it as its live curve.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..budget import Cost, arguments, require, same_parameters
from ..checks import check_int, check_positive
from ..collision import check_horizon, clearance, clearance_cost
from ..formation import Formation
from ..kinematics import ChainState
from ..paths import CompositePath
from .trajectory import DEFAULT_THETA_LEAD, check_formation, trajectory, trajectory_cost

__all__ = ["ApproachResult", "approach", "approach_cost"]

_MAX_SAMPLES = 100_000


@dataclass(frozen=True)
class ApproachResult:
    """Result of :func:`approach`.

    Attributes
    ----------
    state : ChainState
        Every handle at the ``F`` sample times ``state.t`` (s), the last one ``t_end``.
    clearance_m : ndarray, shape (F,)
        Minimum signed separation of non-neighbour bodies (m), saturated at ``horizon_m``.
    pair : ndarray of int, shape (F, 2)
        The bodies attaining it; ``(-1, -1)`` where saturated.
    horizon_m : float
    path : CompositePath
        The spiral the lead is on.
    """

    state: ChainState
    clearance_m: np.ndarray
    pair: np.ndarray
    horizon_m: float
    path: CompositePath

    @property
    def t(self) -> np.ndarray:
        """Sample times (s), shape (F,)."""
        return self.state.t


def _window(t_end: float, window: float, samples: int) -> dict:
    t_end = check_positive("t_end", t_end, "s")
    window = check_positive("window", window, "s")
    samples = check_int("samples", samples, 2, _MAX_SAMPLES)
    t0 = max(0.0, t_end - window)
    return {"t_start": t0, "t_end": t_end, "dt": (t_end - t0) / (samples - 1)}


def approach(
    formation: Formation | None = None,
    *,
    t_end: float,
    window: float = 90.0,
    samples: int = 150,
    horizon: float = 0.5,
    pitch: float = 0.55,
    lead_speed: float = 1.0,
    theta_lead: float = DEFAULT_THETA_LEAD,
    clockwise: bool = True,
) -> ApproachResult:
    """The formation and its clearance at ``samples`` times evenly spread over ``[t_end − window, t_end]``.

    Parameters
    ----------
    formation : Formation, optional
        Default: the paper's 223-agent echelon.
    t_end : float
        End of the approach (s), > 0: the first-contact time.
    window : float, default 90
        Length of the approach (s), > 0; it starts at 0 s at the earliest.
    samples : int, default 150
        Sample times (>= 2), both ends included.
    horizon : float, default 0.5
        Saturation of the clearance (m), > 0.
    pitch, lead_speed, theta_lead, clockwise
        The run, as in :func:`coilpath.studies.trajectory.trajectory`.

    Returns
    -------
    ApproachResult

    Examples
    --------
    The last 10 s before the first contact of the default run (412.473838 s, the lead against body 8):

    >>> a = approach(t_end=412.473838, window=10.0, samples=3)
    >>> a.t.round(3).tolist(), a.clearance_m[:2].round(4).tolist(), a.pair[-1].tolist()
    ([402.474, 407.474, 412.474], [0.0199, 0.0061], [0, 8])
    >>> bool(abs(a.clearance_m[-1]) < 1e-6)  # touching at the end
    True
    """
    kw = _window(t_end, window, samples)
    horizon = check_horizon(horizon)
    cost = approach_cost(
        formation, t_end=t_end, window=window, samples=samples, horizon=horizon, pitch=pitch,
        lead_speed=lead_speed, theta_lead=theta_lead, clockwise=clockwise,
    )  # fmt: skip
    require(cost, cost.field)
    tr = trajectory(formation, pitch=pitch, lead_speed=lead_speed, theta_lead=theta_lead, clockwise=clockwise, **kw)
    cl = clearance(tr.state, tr.formation, horizon=horizon)
    return ApproachResult(tr.state, cl.value, cl.pair, float(horizon), tr.path)


@same_parameters(approach)
def approach_cost(*args, **kwargs) -> Cost:
    """What :func:`approach` with the same arguments would cost, without doing it.

    The placement of the samples (:func:`coilpath.studies.trajectory.trajectory_cost`, which
    also checks the lead is still on the spiral at ``t_end``) and their clearance
    (:func:`coilpath.collision.clearance_cost`); ``field`` is ``"samples"``.

    Examples
    --------
    >>> c = approach_cost(t_end=412.473838)
    >>> c.field, c.seconds < 1.0
    ('samples', True)
    """
    a = arguments(approach, args, kwargs)
    kw = _window(a["t_end"], a["window"], a["samples"])
    horizon = check_horizon(a["horizon"])
    formation = check_formation(a["formation"])
    run = {k: a[k] for k in ("pitch", "lead_speed", "theta_lead", "clockwise")}
    placed = trajectory_cost(formation, **run, **kw)
    cost = placed + clearance_cost(a["samples"], formation.n_bodies, horizon)
    return Cost(cost.bytes, cost.seconds, what=f"the approach: {a['samples']:,} samples", field="samples")
