"""The fast model's vehicle limits and collision probability, from the chain configurations it samples.

:func:`coilpath.turn.design.fast.fast_evaluate` samples every configuration of the
region around the turn: the *steady* chains (a virtual chain of identical links behind
the first handle past the region, its handle ``j`` at ``S[j]``, speed ratio at most
``steady[j]``) and the *lead* chains (the lead at ``s_lead`` with handle 1 at ``S[j]``,
the ratio of handle ``j + t`` then ``ρ₀ C[j + t] / C[j]``). The same samples give:

* the lateral coefficient ``max |κ| r²`` (1/m) — each handle's curvature times its ratio
  squared, the lead included (``r = 1``);
* the yaw coefficient ``max |φ'|`` (rad/m) — body ``k`` from handle ``k`` to ``k + 1``
  turns at ``r_k (d × (T_k − ρ_k T_{k+1}))/|d|²`` per metre of lead travel (``ρ_k`` the
  link ratio, :mod:`coilpath.motion`);
* the collision probability's proven per-instant bound
  (:func:`coilpath.collision.bound.collision_probability_bound`) on the region's bodies
  of every sampled configuration.

These are the GA's view (sampled, not refined; the bodies past the region and ahead of
the first handle past it are left out, design-independent); the exact verification
(:mod:`coilpath.turn.design.limits`) computes every one over the whole traversal and
the whole formation, and only what it finds decides feasibility.

Examples
--------
>>> from coilpath.turn.design.constraints import DesignConstraints
>>> from coilpath.turn.design.fast import fast_evaluate, make_context
>>> from coilpath.turn.design.genes import s_curve_design
>>> fe = fast_evaluate(s_curve_design(), make_context(constraints=DesignConstraints(max_lateral_accel=1.0)))
>>> round(fe.lateral, 3), round(fe.yaw, 3)  # exact over the traversal: 1.615, 1.037
(1.615, 1.037)
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from ...collision.bound import collision_probability_bound
from ...formation import Body, Formation

__all__ = ["LEAD_STRIDE", "lead_probability", "sampled_agility", "steady_probability"]

#: The lead chains' probability is bounded at every LEAD_STRIDE-th sampled lead position (the GA's
#: view; the exact verification bounds every instant).
LEAD_STRIDE = 4

FloatArray = NDArray[np.float64]


def _cross(a: FloatArray, b: FloatArray) -> FloatArray:
    return a[..., 0] * b[..., 1] - a[..., 1] * b[..., 0]


def _turn(front: FloatArray, t_front: FloatArray, rear: FloatArray, t_rear: FloatArray, rho: FloatArray):
    """``|d × (T_f − ρ T_r)| / |d|²``: a body's turn per metre of its front handle's travel (rad/m)."""
    d = front - rear
    dd = t_front - rho[..., None] * t_rear
    return np.abs(_cross(d, dd)) / (d * d).sum(-1)


def _rev_cummax(x: FloatArray) -> FloatArray:
    """``out[j] = max(x[j:])`` along axis 0."""
    return np.maximum.accumulate(x[::-1], axis=0)[::-1]


def sampled_agility(
    kappa: FloatArray,
    xy: FloatArray,
    tan: FloatArray,
    C: FloatArray,
    rho: FloatArray,
    steady: FloatArray,
    lead: tuple[FloatArray, FloatArray, FloatArray, FloatArray, FloatArray] | None,
) -> tuple[float, float]:
    """The sampled lateral (1/m) and yaw (rad/m) coefficients of the steady and lead chains.

    Parameters
    ----------
    kappa : ndarray, shape (J, n)
        ``|κ|`` at the virtual handles ``S``.
    xy, tan : ndarray, shape (J, n, 2)
        Their positions (m) and unit tangents.
    C : ndarray, shape (J, n)
        Their speed relative to the first (``C[0] = 1``).
    rho : ndarray, shape (J − 1, n)
        Link ratios ``v_{j+1}/v_j``.
    steady : ndarray, shape (J, n)
        Largest speed ratio of a real handle at ``S[j]`` (``−inf`` where none can be).
    lead : tuple or None
        ``(ok, kappa_lead, p_lead, t_lead, rho0)`` of the lead chains, each shape (J − 1, n)
        (positions and tangents (J − 1, n, 2)); ``ok`` marks the sampled ones.

    Returns
    -------
    lateral, yaw : float

    Examples
    --------
    One straight chain: nothing turns.

    >>> xy = np.array([[[2.0, 0.0]], [[0.0, 0.0]]])
    >>> tan = np.array([[[1.0, 0.0]], [[1.0, 0.0]]])
    >>> sampled_agility(np.zeros((2, 1)), xy, tan, np.ones((2, 1)), np.ones((1, 1)), np.ones((2, 1)), None)
    (0.0, 0.0)
    """
    real = np.isfinite(steady)
    r = np.where(real, steady, 0.0)
    lateral = float((kappa * r * r).max(initial=0.0))
    w = _turn(xy[:-1], tan[:-1], xy[1:], tan[1:], rho)  # (J - 1, n), per unit ratio of the front handle
    yaw = float((w * r[:-1]).max(initial=0.0))
    if lead is None:
        return lateral, yaw
    ok, kappa_lead, p_lead, t_lead, rho0 = lead
    if not ok.any():
        return lateral, yaw
    # Handle j + t behind handle 1 (at S[j]) moves at ρ₀ C[j + t] / C[j] of the lead.
    c1 = C[1:]
    lat_behind = _rev_cummax(kappa * C * C)[1:] / (c1 * c1)
    lat = np.maximum(kappa_lead, rho0 * rho0 * lat_behind)
    wc = np.vstack((_rev_cummax(w * C[:-1]), np.zeros((1, C.shape[1]))))[1:] / c1
    w0 = _turn(p_lead, t_lead, xy[1:], tan[1:], rho0)  # the lead body itself (ratio 1)
    yw = np.maximum(w0, rho0 * wc)
    with np.errstate(invalid="ignore"):
        lateral = max(lateral, float(np.where(ok, lat, 0.0).max()))
        yaw = max(yaw, float(np.where(ok, yw, 0.0).max()))
    return lateral, yaw


def steady_probability(xy: FloatArray, body: Body, sigma: float, margin: float) -> float:
    """Largest bound on P(contact) over the steady chains: the ``J − 1`` bodies of every sample.

    Parameters
    ----------
    xy : ndarray, shape (J, n, 2)
        Virtual handles (m) of ``n`` sampled chains.
    body : Body
        The repeated body.
    sigma, margin : float
        Handle error and contact margin (m).

    Examples
    --------
    >>> from coilpath.formation import bench_dragon
    >>> xy = np.array([[[3.3, 0.0]], [[1.65, 0.0]], [[0.0, 0.0]]])  # a straight chain of two bodies
    >>> steady_probability(xy, bench_dragon().bodies[1], 0.05, 0.0) < 1e-11  # the bound's far-pair allowance
    True
    """
    f = Formation([body] * (xy.shape[0] - 1))
    return float(collision_probability_bound(xy.transpose(1, 0, 2), f, sigma, margin=margin).bound.max())


def lead_probability(
    ok: FloatArray, p_lead: FloatArray, xy: FloatArray, lead: Body, body: Body, sigma: float, margin: float
) -> float:
    """Largest bound on P(contact) over the sampled lead chains: the lead body and the virtual bodies behind it.

    Every :data:`LEAD_STRIDE`-th sampled lead position of each row.

    Parameters
    ----------
    ok : ndarray of bool, shape (J − 1, n)
        Sampled lead chains (handle 1 at ``xy[j + 1]``).
    p_lead : ndarray, shape (J − 1, n, 2)
        Lead positions (m).
    xy : ndarray, shape (J, n, 2)
        Virtual handles (m).
    lead, body : Body
        The lead body and the repeated one.
    sigma, margin : float

    Examples
    --------
    >>> from coilpath.formation import bench_dragon
    >>> b = bench_dragon().bodies
    >>> xy = np.array([[[4.0, 0.0]], [[3.3, 0.0]], [[1.65, 0.0]], [[0.0, 0.0]]])
    >>> lead_probability(np.array([[True], [False], [False]]), np.array([[[6.16, 0.0]]] * 3), xy, b[0], b[1],
    ...                  0.05, 0.0) < 1e-11
    True
    """
    worst = 0.0
    # Every LEAD_STRIDE-th sampled lead position: each row's chain repeats the steady chains' bodies
    # behind handle 1, so its cost is theirs again; the lead body's own pairs are what it adds.
    ok = ok & (np.arange(ok.shape[1]) % LEAD_STRIDE == 0)[None, :]
    for j in np.flatnonzero(ok.any(axis=1)):
        cols = np.flatnonzero(ok[j])
        rest = xy[j + 1 :, cols]  # handle 1 and the virtual handles behind it
        if rest.shape[0] < 2:
            continue
        state = np.concatenate((p_lead[j, cols][None], rest)).transpose(1, 0, 2)
        f = Formation([lead] + [body] * (rest.shape[0] - 1))
        worst = max(worst, float(collision_probability_bound(state, f, sigma, margin=margin).bound.max()))
    return worst if math.isfinite(worst) else 1.0
