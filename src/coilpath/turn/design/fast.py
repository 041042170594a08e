"""Fast (tabulated) fitness of turnaround designs: curve tables, follower maps, chunk evaluation.

Fitness
-------
Objectives: the turn length (m), and/or the admissible lead speed
``speed_limit / peak speed ratio`` over the traversal. Constraints (pymoo, ``G <= 0``):

* ``g0 = max|Γ| − R`` — the curve stays inside the turning circle (analytic per arc);
* ``g1 = clearance_margin − min clearance`` — no contact between non-neighbour bodies
  over the whole traversal;
* ``g2 = peak ratio × lead_speed − speed_limit`` — every handle under the limit at the
  chosen lead speed;
* ``g3 = ratio_floor − min speed ratio`` — the chain can follow the curve (a ratio ``<= 0``
  means the first-point-behind root jumps: a handle would move backwards or teleport);
* ``g4 = lead_speed − v_agility`` — every agent within the lateral-acceleration and yaw-rate
  limits at the lead speed (``v_agility`` the largest lead speed they allow, from the sampled
  coefficients of :mod:`coilpath.turn.design.envelope`; 0 without such limits;
  ``max_accel`` is checked by the exact verification only);
* ``g5 = min_turn_radius − min path radius`` (m; 0 without that limit);
* ``g6 = log10(P_bound / p_max)`` — the proven per-instant bound on the collision
  probability, over the sampled configurations (0 with ``sigma = 0``; computed only for
  designs that clear the margin, 1 otherwise).

With ``screen=True`` a design that leaves the circle is not simulated: its other
constraints are reported as satisfied (0), so the constraint violation pymoo ranks it
by is its distance outside the circle (staged evaluation; no penalty is added to the
objectives).

The fast evaluation (:func:`evaluate_chunk`) and its error against the exact models
(:func:`coilpath.turn.design.verify.verify_design`) are described in
``docs/validation.md`` (section "The genetic turnaround designer"). Contacts use the
one separating-axis routine, :func:`coilpath.geometry.sat_separation`, on the body
rectangles of :func:`coilpath.geometry.rectangle_frames`.

Examples
--------
>>> from coilpath.turn.design.genes import s_curve_genes
>>> ctx = make_context()
>>> r = evaluate_chunk(s_curve_genes()[None], ctx)
>>> round(float(r.F[0, 0]), 6), bool((r.G <= 0).all())
(13.621245, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import ArrayLike, NDArray

from ...checks import check_finite, check_positive
from ...errors import CoilpathError, InputError
from ...formation import Formation, bench_dragon
from ...geometry import rectangle_frames, sat_separation
from ...kinematics import place_chain
from ...paths import ArchimedeanSpiral, CompositePath, spiral_arc_length, spiral_arc_length_inverse
from ..geometry import Turnaround, check_turn
from ._batch_kernel import evaluate_genes
from ._fast_kernel import AVAILABLE as KERNEL
from ._fast_kernel import OK, UNFOLLOWABLE, clearance, peak_tables
from .constraints import DesignConstraints, check_constraints
from .envelope import lead_probability, sampled_agility, steady_probability
from .genes import GENE_LOWER, GENE_UPPER, N_GENES, Design, decode
from .tables import CurveTable, follower_map

__all__ = [
    "N_CONSTRAINTS",
    "OBJECTIVES",
    "ChunkResult",
    "DesignContext",
    "FastEvaluation",
    "FastModel",
    "evaluate_chunk",
    "fast_evaluate",
    "make_context",
]

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------------------------------
# Fast evaluation
# ----------------------------------------------------------------------------------------------

#: The objectives a design can be optimised for (see the module notes).
OBJECTIVES = ("length", "speed", "pareto")
#: Number of constraints (see the module notes).
N_CONSTRAINTS = 7
# Constraint value used when the chain cannot be simulated at all (m or dimensionless).
_BROKEN = 1e3


@dataclass(frozen=True)
class DesignContext:
    """Everything the fast evaluation needs, scenario-wide and picklable (no global state).

    Build it with :func:`make_context`. Attributes are SI (m, m/s); ``prefactor[m, i]`` is
    the speed ratio ``v_m / v_lead`` when handle ``m`` is at ``steady_offsets[i]`` past the
    out-spiral's crossing of the region radius and everything ahead is on the out-spiral
    (design-independent), ``lead_offset[m, i]`` the lead's position there; ``turn`` is
    the S-curve of the space, the baseline the designs are compared with.

    Examples
    --------
    >>> ctx = make_context()
    >>> ctx.n_bodies, ctx.region_radius, ctx.n_objectives
    (223, 5.5, 1)
    """

    pitch: float
    turn_radius: float
    speed_limit: float
    lead_speed: float
    objective: str
    margin: float
    region_margin: float
    horizon: float
    clearance_margin: float
    ratio_floor: float
    screen: bool
    h: float
    n_bodies: int
    link0: float
    link1: float
    hole0: float
    hole1: float
    width0: float
    width1: float
    steady_offsets: FloatArray = field(repr=False)
    delta: float = 0.0
    prefactor: FloatArray = field(repr=False, default=None)
    lead_offset: FloatArray = field(repr=False, default=None)
    turn: Turnaround | None = field(repr=False, default=None)
    limits: DesignConstraints = field(repr=False, default_factory=DesignConstraints)
    bodies: tuple = field(repr=False, default=())
    probability_floor: float = 0.0
    compiled: bool = True

    @property
    def region_radius(self) -> float:
        """Radius of the region whose bodies are checked for contact (m)."""
        return self.turn_radius + self.region_margin

    @property
    def n_objectives(self) -> int:
        return 2 if self.objective == "pareto" else 1


def _uniform_rest(formation: Formation) -> None:
    b = formation.bodies
    if len(b) < 3 or any(x != b[1] for x in b[2:]):
        raise InputError(
            "formation",
            "a lead body followed by >= 2 identical bodies (the fast evaluation tabulates one follower "
            "map per link length; use verify_design for other formations)",
            f"{len(b)} bodies",
        )


@dataclass(frozen=True)
class FastModel:
    """Scope and resolution of the fast (tabulated) evaluation.

    Parameters
    ----------
    margin : float, default 5
        Traversal window margin before the entry / past the exit (m), as in
        :mod:`coilpath.turn.traversal`.
    region_margin : float, default 1
        Bodies with a handle within ``turn_radius + region_margin`` of the centre are
        checked for contact. A body with both handles outside stays > 0.2 m from every
        body on the curve (default bodies, R = 4.5 m), so contacts (clearance < 0) are
        never missed; clearances above ~0.2 m may be overestimated by the fast model.
    horizon : float, default 0.5
        Clearances are saturated at this value (m).
    screen : bool, default True
        Do not simulate designs that leave the turning circle.
    table_step : float, default 0.1
        Knot spacing of the curve and follower tables (m).
    n_steady : int, default 32
        Chain configurations per period of the steady phase (lead-phase resolution
        ``≈ 1.65 m / n_steady`` of lead travel), >= 4.
    compiled : bool, default True
        Follower maps, chains, peak and contacts in compiled loops
        (:mod:`coilpath.turn.design._fast_kernel`, numba) instead of numpy calls; the same
        numbers to rounding, ~5x faster. Ignored where numba is not installed.

    Examples
    --------
    >>> FastModel(n_steady=3)
    Traceback (most recent call last):
    ...
    coilpath.errors.InputError: n_steady = 3 is out of range: allowed an integer >= 4
    """

    margin: float = 5.0
    region_margin: float = 1.0
    horizon: float = 0.5
    screen: bool = True
    table_step: float = 0.1
    n_steady: int = 32
    compiled: bool = True

    def __post_init__(self) -> None:
        for name, unit in (("margin", "m"), ("region_margin", "m"), ("horizon", "m"), ("table_step", "m")):
            object.__setattr__(self, name, check_positive(name, getattr(self, name), unit))
        if isinstance(self.n_steady, bool) or int(self.n_steady) != self.n_steady or self.n_steady < 4:
            raise InputError("n_steady", "an integer >= 4", self.n_steady)
        object.__setattr__(self, "n_steady", int(self.n_steady))
        object.__setattr__(self, "screen", bool(self.screen))
        object.__setattr__(self, "compiled", bool(self.compiled))


def make_context(
    formation: Formation | None = None,
    turn: Turnaround | None = None,
    constraints: DesignConstraints | None = None,
    *,
    objective: str = "length",
    model: FastModel | None = None,
    ratio_floor: float = 0.0,
    probability_floor: float = 0.0,
) -> DesignContext:
    """Build the :class:`DesignContext` of a scenario (≈ 0.1 s: the out-spiral prefactor table).

    Parameters
    ----------
    formation : Formation, optional
        Default :func:`~coilpath.formation.bench_dragon`; bodies 1.. must be identical.
    turn : Turnaround, optional
        The S-curve of the space (:func:`coilpath.turn.geometry.s_curve`): designs fit its
        pitch and turning radius and are compared with it. Default: the contest's.
    constraints : DesignConstraints, optional
        Speed limit, lead speed and clearance margin; default :class:`DesignConstraints`.
    objective : {"length", "speed", "pareto"}
    model : FastModel, optional
        Scope and resolution of the fast evaluation; default :class:`FastModel`.
    ratio_floor : float, default 0
        Smallest admissible link speed ratio.
    probability_floor : float, default 0
        Added to the fast collision-probability bound of every design: the part of the
        bound from bodies outside the region the fast model samples (the in- and
        out-spiral turns side by side), as the GA calibrates it on the S-curve.

    Examples
    --------
    >>> ctx = make_context(constraints=DesignConstraints(lead_speed=1.2), objective="pareto")
    >>> ctx.n_objectives, ctx.prefactor.shape
    (2, (224, 32))
    """
    formation = bench_dragon() if formation is None else formation
    _uniform_rest(formation)
    if objective not in OBJECTIVES:
        raise InputError("objective", "one of 'length', 'speed', 'pareto'", objective)
    turn = check_turn(turn)
    c = check_constraints(constraints)
    if model is None:
        model = FastModel()
    elif not isinstance(model, FastModel):
        raise InputError("model", "a FastModel", type(model).__name__)
    p, R, rm, n_steady = turn.pitch, turn.turn_radius, model.region_margin, model.n_steady
    b0, b1 = formation.bodies[0], formation.bodies[1]
    N = formation.n_bodies
    # Universal out-spiral: s = 0 where it crosses the region radius.
    bb = p / (2.0 * math.pi)
    th_c = (R + rm) / bb
    ahead = 1.05 * formation.total_link_length + 20.0
    Sc = float(spiral_arc_length(th_c, bb))
    th_a = float(spiral_arc_length_inverse(max(Sc - 3.0 * b0.link - 2.0, 1e-3), bb))
    th_b = float(spiral_arc_length_inverse(Sc + ahead, bb))
    sp = ArchimedeanSpiral(p, th_a, th_b, clockwise=False)
    path = CompositePath([sp], s_start=-(Sc - float(spiral_arc_length(th_a, bb))))
    grid = np.arange(-0.5, ahead - 3.0 * b0.link, 0.05)
    t1 = place_chain(path, Formation([b1]), grid)
    t0 = place_chain(path, Formation([b0]), grid)
    f1r, r1 = t1.s[:, 1], t1.speed[:, 1]
    f0r, r0 = t0.s[:, 1], t0.speed[:, 1]
    delta = float(np.interp(0.0, f1r, grid))  # front whose follower is at 0
    offs = delta * np.arange(n_steady) / n_steady
    P = np.full((N + 1, n_steady), np.nan)
    Y = np.full((N + 1, n_steady), np.nan)
    y = offs.copy()
    cum = np.ones(n_steady)
    for m in range(1, N + 1):
        # Handle m at offs; y = position of handle 1 (after m - 1 forward steps).
        lead = np.interp(y, f0r, grid)
        P[m] = np.interp(lead, grid, r0) * cum
        Y[m] = lead
        y = np.interp(y, f1r, grid)
        cum = cum * np.interp(y, grid, r1)
    return DesignContext(
        pitch=p,
        turn_radius=R,
        speed_limit=c.speed_limit,
        lead_speed=c.lead_speed,
        objective=objective,
        margin=model.margin,
        region_margin=rm,
        horizon=model.horizon,
        clearance_margin=c.clearance_margin,
        ratio_floor=float(check_finite("ratio_floor", ratio_floor)),
        screen=model.screen,
        h=model.table_step,
        n_bodies=N,
        link0=b0.link,
        link1=b1.link,
        hole0=b0.hole,
        hole1=b1.hole,
        width0=b0.width,
        width1=b1.width,
        steady_offsets=offs,
        delta=delta,
        prefactor=P,
        lead_offset=Y,
        turn=turn,
        limits=c,
        bodies=(b0, b1),
        probability_floor=float(check_finite("probability_floor", probability_floor)),
        compiled=model.compiled,
    )


@dataclass(frozen=True)
class FastEvaluation:
    """Fast (tabulated) evaluation of one design.

    Attributes
    ----------
    length : float
        m.
    max_radius : float
        m.
    peak_ratio : float
        Largest handle speed ratio over the traversal (inf if the chain cannot follow).
    peak_lead_s : float
        Lead arc position of the peak (m, 0 at the entry).
    peak_handle : int
    min_clearance : float
        Smallest separation of non-neighbour bodies (m), saturated at the horizon.
    min_link_ratio : float
        Smallest link speed ratio ``v_{k+1}/v_k`` on the traversal.
    simulated : bool
        False when the design was screened out (outside the circle) or could not be followed.
    lateral, yaw : float
        Sampled ``max |κ| r²`` (1/m) and ``max |φ'|`` (rad/m) over the agents
        (:mod:`coilpath.turn.design.envelope`; NaN when not simulated).
    min_path_radius : float
        Smallest radius of curvature of the curve and the spirals at its ends (m).
    peak_bound : float
        Sampled peak of the proven collision-probability bound (NaN when not computed).

    Examples
    --------
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> fe = fast_evaluate(s_curve_design(), make_context())
    >>> round(fe.admissible_speed(2.0), 4)
    1.2463
    """

    length: float
    max_radius: float
    peak_ratio: float
    peak_lead_s: float
    peak_handle: int
    min_clearance: float
    min_link_ratio: float
    simulated: bool
    lateral: float = math.nan
    yaw: float = math.nan
    min_path_radius: float = math.nan
    peak_bound: float = math.nan

    def admissible_speed(self, speed_limit: float, limits: DesignConstraints | None = None) -> float:
        """The admissible lead speed (m/s): ``speed_limit / peak_ratio``, capped by ``limits``' agility limits.

        0 if the chain cannot follow; the tangential limit is not part of the fast model.
        """
        v = speed_limit / self.peak_ratio if math.isfinite(self.peak_ratio) and self.peak_ratio > 0 else 0.0
        if limits is None or not limits.agile:
            return v
        return min(v, limits.admissible_speed(self.peak_ratio, self.lateral, 0.0, self.yaw)[0])


def _min_sep(cA, uA, aA, hA, cB, uB, aB, hB, reach: float) -> float:
    """Smallest separation over broadcast pairs, broad phase on centre distance (inf if none near)."""
    cA, cB = np.broadcast_arrays(cA, cB)
    uA, uB = np.broadcast_arrays(uA, uB)
    aA, aB = np.broadcast_arrays(aA, aB)
    d2 = ((cA - cB) ** 2).sum(-1)
    lim = np.sqrt(aA * aA + hA * hA) + np.sqrt(aB * aB + hB * hB) + reach
    near = d2 < lim * lim
    if not near.any():
        return math.inf
    return float(sat_separation(cA[near], uA[near], aA[near], hA, cB[near], uB[near], aB[near], hB).min())


def _link_ratio(pf, tf, pr, tr):
    """``v_rear / v_front = (T_f·u)/(T_r·u)`` of links from their end points and unit tangents."""
    ux, uy = pf[..., 0] - pr[..., 0], pf[..., 1] - pr[..., 1]
    with np.errstate(divide="ignore", invalid="ignore"):
        return (tf[..., 0] * ux + tf[..., 1] * uy) / (tr[..., 0] * ux + tr[..., 1] * uy)


def fast_evaluate(design: Design, ctx: DesignContext, *, compiled: bool | None = None) -> FastEvaluation:
    """Evaluate one design with the tabulated follower maps (see the module notes).

    The state of the chain depends only on where its handles are along the path, and
    the rear hinge of a link only on its front hinge: per design, the follower map
    ``s_rear = F_L(s_front)`` and the link ratio ``ρ_L = F_L'`` are tabulated once per
    link length on knots every ``ctx.h`` m (plus the joints and the fronts whose rear is
    on a joint; exact first-root-behind solves on the exact curve, cubic Hermite
    between knots). Bodies 1.. are identical, so every configuration of the region
    around the turn is fixed by the position ``x`` of the first handle past the region on
    the out-spiral (one period of ``x``, ``ctx.n_steady`` samples), and the lead phase is
    read off the same chains with handle 1 at each sampled position. Speed ratios:
    products of link ratios times the out-spiral prefactor of ``ctx``; the peak is refined
    locally. Contacts: exact SAT on all non-neighbour pairs in the region (broad phase on
    centre distance).

    With ``compiled`` (default: ``ctx.compiled``; numba installed) the follower maps, the chain and the peak are
    computed by :func:`coilpath.turn.design._fast_kernel.peak_tables` (scalar loops, the
    same operations in the same order: equal to rounding), otherwise with numpy.

    Examples
    --------
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> fe = fast_evaluate(s_curve_design(), make_context())
    >>> fe.simulated, round(fe.peak_ratio, 5), round(fe.min_clearance, 5)  # exact: 1.604793, 0.279043
    (True, 1.60479, 0.27905)
    """
    R = ctx.turn_radius
    compiled = (ctx.compiled if compiled is None else bool(compiled)) and KERNEL
    length, rmax = design.length, design.max_radius
    if ctx.screen and rmax > R * (1.0 + 1e-12):
        return FastEvaluation(length, rmax, math.inf, math.nan, -1, math.nan, math.nan, False)
    b = ctx.pitch / (2.0 * math.pi)
    E = float(spiral_arc_length((R + ctx.region_margin) / b, b) - spiral_arc_length(design.theta_entry, b))
    X0 = length + E
    L0, L1, h = ctx.link0, ctx.link1, ctx.h
    x_ref = X0 + ctx.steady_offsets
    lo = -E - 2.2 * max(L0, L1) - 2.0
    hi = X0 + ctx.delta + 2.2 * L0 + 2.0
    path = design.path(-lo + 1.0, hi - length + 1.0)
    ct = CurveTable.build(path, lo, hi, h)
    ranges = (-E - h, X0 + ctx.delta + h, -ctx.margin - h, X0 + 1.5 * L0 + h)
    peak_fn = peak_tables if compiled else _peak_numpy
    status, min_rho, S, xy, tan, rho, C, steady, s_lead, lead_ok, p_lead, t_lead, rho0, best = peak_fn(
        ct, *ranges, x_ref, E, X0, ctx
    )
    if status != OK:
        return FastEvaluation(length, rmax, math.inf, math.nan, -1, math.nan, min_rho, False)
    peak, peak_s, peak_h = best
    if compiled:
        clear = clearance(S, xy, p_lead, lead_ok, E, length, ctx)
    else:
        clear = _clearance_numpy(S, xy, ct, s_lead, lead_ok, E, length, ctx)
    clear = min(clear, ctx.horizon)
    lim = ctx.limits
    lateral = yaw = math.nan
    if lim.agile:
        kap = np.abs(path.curvature(S))
        lead = (lead_ok, np.abs(path.curvature(s_lead)), p_lead, t_lead, rho0)
        lateral, yaw = sampled_agility(kap, xy, tan, C, rho, steady, lead)
    bound = math.nan
    if lim.probabilistic:
        bound = 1.0  # a design that does not clear the margin is not bounded: it fails the constraint anyway
        if clear > ctx.clearance_margin:
            b0, b1 = ctx.bodies
            bound = steady_probability(xy, b1, lim.sigma, lim.clearance_margin)
            if bound + ctx.probability_floor <= lim.p_max:  # staged: the lead chains only when the steady ones pass
                bound = max(bound, lead_probability(lead_ok, p_lead, xy, b0, b1, lim.sigma, lim.clearance_margin))
            bound = bound + ctx.probability_floor
    r_min = 1.0 / max(max(1.0 / a.radius for a in design.segments), _spiral_curvature(design.entry_radius, b))
    return FastEvaluation(length, rmax, peak, peak_s, peak_h, clear, min_rho, True, lateral, yaw, r_min, bound)


def _peak_numpy(ct: CurveTable, lo1: float, hi1: float, lo0: float, hi0: float, x_ref, E: float, X0: float, ctx):
    """Follower maps, virtual chain and peak of one design, numpy path (the compiled one: ``peak_tables``)."""
    try:
        f1 = follower_map(ct, lo1, hi1, ctx.link1)
        f0 = follower_map(ct, lo0, hi0, ctx.link0)
    except (CoilpathError, IndexError, ValueError):  # pragma: no cover - defensive
        f1 = f0 = None
    if f1 is None or not (f1.ok and f0.ok):
        mr = -math.inf if f1 is None else min(f1.min_rho, f0.min_rho)
        return (UNFOLLOWABLE, mr) + (None,) * 12
    min_rho = min(f1.min_rho, f0.min_rho)
    # Virtual chain of identical links behind x (handle 0 at x), until all are behind the region.
    rows = [x_ref]
    while rows[-1].max() >= -E and len(rows) < 4 * ctx.n_bodies:
        rows.append(f1(rows[-1]))
    S = np.array(rows)  # (J, n)
    J, n = S.shape
    # Link ratios from the interpolated positions and tangents (more accurate than
    # interpolating the tabulated ratio, which flattens peaks).
    xy, tan = ct.point(S, deriv=True)  # (J, n, 2)
    rho = _link_ratio(xy[:-1], tan[:-1], xy[1:], tan[1:])  # (J-1, n)
    C = np.vstack((np.ones(n), np.cumprod(rho, axis=0)))  # v_j / v_x
    # Steady phase: handle x is m = N - j of the real chain (largest prefactor).
    N = ctx.n_bodies
    jj = np.arange(J)
    m = N - jj
    okm = m >= 1
    Pm = ctx.prefactor[np.clip(m, 1, N)]  # (J, n)
    steady = np.where(okm[:, None], Pm * C, -np.inf)
    k = int(np.argmax(steady))
    ks, ki = divmod(k, n)
    best = (float(steady[ks, ki]), float(X0 + ctx.lead_offset[N - ks, ki]), int(N))
    # Lead phase: handle 1 at S[j, i] (j >= 1) with the lead ahead of it.
    y = S[1:]
    s_lead = f0.inverse(y)
    lead_ok = (s_lead >= -ctx.margin) & (y <= X0)
    rm = np.maximum.accumulate(C[::-1], axis=0)[::-1]  # max over handles behind
    p_lead, t_lead = ct.point(s_lead, deriv=True)
    rho0 = _link_ratio(p_lead, t_lead, xy[1:], tan[1:])
    lead_ratio = rho0 * rm[1:] / C[1:]
    lead_ratio = np.where(lead_ok, lead_ratio, -np.inf)
    if lead_ratio.size and np.isfinite(lead_ratio).any():
        k = int(np.argmax(lead_ratio))
        kj, ki = divmod(k, n)
        if lead_ratio[kj, ki] > best[0]:
            # Refine by bracket shrinking (the envelope has kinks where a handle
            # crosses a joint, so the peak can be a cusp between samples).
            y0 = float(y[kj, ki])

            def lead_env(yy):
                sl = f0.inverse(yy)
                ok = (sl >= -ctx.margin) & (yy <= X0)
                env = np.ones_like(yy)
                cur = yy
                pc, tc = ct.point(cur, deriv=True)
                cum = np.ones_like(yy)
                handle = np.ones(yy.shape, dtype=np.intp)
                for t in range(1, 4 * ctx.n_bodies):
                    nxt = f1(cur)
                    pn, tn = ct.point(nxt, deriv=True)
                    cum = cum * _link_ratio(pc, tc, pn, tn)
                    better = cum > env * (1.0 + 1e-9)
                    env = np.where(better, cum, env)
                    handle = np.where(better, t + 1, handle)
                    cur, pc, tc = nxt, pn, tn
                    if cur.max() < 0.0:  # all links now on the in-spiral: ratios <= 1 (Vogt)
                        break
                pl, tl = ct.point(sl, deriv=True)
                pyy, tyy = ct.point(yy, deriv=True)
                tot = np.where(ok, _link_ratio(pl, tl, pyy, tyy) * env, -np.inf)
                return tot, sl, handle

            w = 1.5 * ctx.delta / n
            lo_y, hi_y = y0 - w, y0 + w
            while True:
                yy = np.linspace(lo_y, hi_y, 33)
                tot, sl, handle = lead_env(yy)
                q = int(np.argmax(tot))
                if np.isfinite(tot[q]) and tot[q] > best[0]:
                    best = (float(tot[q]), float(sl[q]), int(handle[q]))
                if hi_y - lo_y <= 2e-4:
                    break
                lo_y, hi_y = yy[max(q - 1, 0)], yy[min(q + 1, yy.size - 1)]
    if steady[ks, ki] >= 0.98 * best[0]:
        # The steady phase may hold the peak: refine it the same way over x.
        xo = ctx.steady_offsets

        def steady_env(xx):
            cur = xx
            pc, tc = ct.point(cur, deriv=True)
            cum = np.ones_like(xx)
            env = np.interp(xx - X0, xo, ctx.prefactor[N])
            for j in range(1, N):
                nxt = f1(cur)
                pn, tn = ct.point(nxt, deriv=True)
                cum = cum * _link_ratio(pc, tc, pn, tn)
                env = np.maximum(env, np.interp(xx - X0, xo, ctx.prefactor[N - j]) * cum)
                cur, pc, tc = nxt, pn, tn
                if cur.max() < 0.0:
                    break
            return env

        w = ctx.delta / n
        lo_x, hi_x = float(x_ref[ki]) - w, float(x_ref[ki]) + w
        while True:
            xx = np.linspace(lo_x, hi_x, 33)
            env = steady_env(xx)
            q = int(np.argmax(env))
            if env[q] > best[0]:
                best = (float(env[q]), best[1], int(N))
            if hi_x - lo_x <= 2e-4:
                break
            lo_x, hi_x = xx[max(q - 1, 0)], xx[min(q + 1, xx.size - 1)]
    return OK, min_rho, S, xy, tan, rho, C, steady, s_lead, lead_ok, p_lead, t_lead, rho0, best


def _clearance_numpy(S, xy, ct: CurveTable, s_lead, lead_ok, E: float, length: float, ctx: DesignContext) -> float:
    """Smallest separation of non-neighbour bodies around the turn, numpy path (compiled: ``clearance``)."""
    J = S.shape[0]
    # Contacts, steady phase: non-neighbour pairs of region bodies. Pairs of bodies that
    # stay on the same spiral are skipped (their clearance does not depend on the design:
    # consecutive turns are a pitch apart); the rest pass a bounding-box test over the
    # samples before the exact SAT at every sample.
    c, u, a = rectangle_frames(xy[:-1], xy[1:], ctx.hole1)  # bodies (J-1, n)
    nb = J - 1
    hw = 0.5 * ctx.width1
    reach = math.sqrt(2.0) * ctx.horizon
    inreg = (S[:-1] >= -E).any(axis=1)
    on_in = S[:-1].max(axis=1) < 0.0
    on_out = S[1:].min(axis=1) > length
    rad = np.sqrt(a.max(axis=1) ** 2 + hw * hw) + 0.5 * reach
    lo_b, hi_b = c.min(axis=1) - rad[:, None], c.max(axis=1) + rad[:, None]
    ia, ib = np.triu_indices(nb, 2)
    keep = inreg[ia] & inreg[ib] & ~(on_in[ia] & on_in[ib]) & ~(on_out[ia] & on_out[ib])
    keep &= np.all((lo_b[ia] <= hi_b[ib]) & (lo_b[ib] <= hi_b[ia]), axis=1)
    ia, ib = ia[keep], ib[keep]
    clear = _min_sep(c[ia], u[ia], a[ia], hw, c[ib], u[ib], a[ib], hw, reach) if ia.size else math.inf
    # Lead phase: body 0 (lead at s_lead, handle 1 at S[j]) against virtual bodies j+1 ...
    if lead_ok.any():
        jl, il = np.nonzero(lead_ok)  # jl is j - 1
        j1 = jl + 1
        p0 = ct.point(s_lead[jl, il])
        c0, u0, a0 = rectangle_frames(p0, xy[j1, il], ctx.hole0)
        r0 = math.sqrt(float(a0.max()) ** 2 + 0.25 * ctx.width0**2)
        off = np.arange(1, nb)
        bj = j1[:, None] + off[None, :]
        valid = bj < nb
        bjc = np.minimum(bj, nb - 1)
        ilc = np.broadcast_to(il[:, None], bjc.shape)
        cb = c[bjc, ilc]
        d2 = ((cb - c0[:, None, :]) ** 2).sum(-1)
        lim = r0 + rad[bjc] + 0.5 * reach
        near = valid & inreg[bjc] & (d2 < lim * lim)
        if near.any():
            q0, q1 = np.nonzero(near)
            bq, iq = bjc[q0, q1], ilc[q0, q1]
            cl = float(
                sat_separation(c0[q0], u0[q0], a0[q0], 0.5 * ctx.width0, c[bq, iq], u[bq, iq], a[bq, iq], hw).min()
            )
            clear = min(clear, cl)
    return clear


def _spiral_curvature(r: float, b: float) -> float:
    """Curvature of the Archimedean spiral ``ρ = bθ`` at radius ``r`` (1/m): ``(r² + 2b²)/(r² + b²)^{3/2}``."""
    return (r * r + 2.0 * b * b) / (r * r + b * b) ** 1.5


# ----------------------------------------------------------------------------------------------
# Chunk evaluation (pure, picklable: map it over population chunks, e.g. with Dask)
# ----------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class ChunkResult:
    """Objectives and constraints of a chunk of designs.

    Attributes
    ----------
    F : ndarray, shape (n, n_obj)
        Minimised objectives: ``length`` (m) and/or ``−admissible lead speed`` (m/s).
    G : ndarray, shape (n, 7)
        Constraints, feasible when ``<= 0`` (see the module notes).
    info : ndarray, shape (n, 6)
        ``length, admissible speed, peak ratio, min clearance, min link ratio, max radius``.

    Examples
    --------
    >>> from coilpath.turn.design.operators import initial_population
    >>> r = evaluate_chunk(initial_population(3, seed=0), make_context())
    >>> r.F.shape, r.G.shape, r.info.shape
    ((3, 1), (3, 7), (3, 6))
    """

    F: FloatArray
    G: FloatArray
    info: FloatArray


def _objectives(ctx: DesignContext, length: float, v_adm: float) -> list[float]:
    if ctx.objective == "length":
        return [length]
    if ctx.objective == "speed":
        return [-v_adm]
    return [length, -v_adm]


def _limit_constraints(ctx: DesignContext, ev: FastEvaluation | None) -> tuple[float, float, float]:
    """``g4, g5, g6`` (module notes); for a chain that cannot be simulated, each active one is broken."""
    lim = ctx.limits
    if ev is None:
        return tuple(_BROKEN if on else 0.0 for on in (lim.agile, lim.min_turn_radius is not None, lim.probabilistic))
    # Clamped below: a limit that does not bind (an infinite speed) is simply satisfied.
    g4 = max(ctx.lead_speed - lim.agility_speed(ev.lateral, 0.0, ev.yaw)[0], -ctx.lead_speed) if lim.agile else 0.0
    g5 = lim.min_turn_radius - ev.min_path_radius if lim.min_turn_radius is not None else 0.0
    g6 = math.log10(max(ev.peak_bound, 1e-300) / lim.p_max) if lim.probabilistic else 0.0
    return g4, g5, g6


def evaluate_chunk(genes: ArrayLike, ctx: DesignContext, *, batch: bool = True) -> ChunkResult:
    """Fast evaluation of a chunk of gene vectors (pure function of its arguments).

    With ``batch`` (and a compiled context without agility or probability constraints) the
    whole chunk goes through one compiled pipeline, designs in parallel on all cores
    (:mod:`coilpath.turn.design._batch_kernel`): the same numbers bit for bit as one
    :func:`decode` and :func:`fast_evaluate` per design, which ``batch=False`` runs.

    Parameters
    ----------
    genes : array_like, shape (n, 10)
        Gene vectors within the bounds.
    ctx : DesignContext
    batch : bool, default True
        Evaluate the chunk in one compiled batch where it applies.

    Returns
    -------
    ChunkResult

    Examples
    --------
    >>> from coilpath.turn.design.genes import s_curve_genes
    >>> r = evaluate_chunk(s_curve_genes()[None], make_context(objective="speed"))
    >>> round(-float(r.F[0, 0]), 4)  # the admissible lead speed (m/s), minimised as its negative
    1.2463
    """
    X = np.atleast_2d(np.asarray(genes, dtype=float))
    n = X.shape[0]
    R, lim = ctx.turn_radius, ctx.limits
    # The whole chunk in one compiled batch (the same numbers bit for bit, on all cores), except
    # what it does not cover: the sampled agility and probability constraints, genes the decoder
    # refuses (it raises below) and the rare designs it hands back.
    batch = batch and ctx.compiled and KERNEL and not lim.agile and not lim.probabilistic and X.ndim == 2
    if batch and X.shape[1] == N_GENES and np.all(np.isfinite(X) & (X >= GENE_LOWER) & (X <= GENE_UPPER)):
        F, G, info, redo = evaluate_genes(X, ctx, _BROKEN)
        rows = np.flatnonzero(redo)
    else:
        F = np.empty((n, ctx.n_objectives))
        G = np.empty((n, N_CONSTRAINTS))
        info = np.empty((n, 6))
        rows = range(n)
    for i in rows:
        d = decode(X[i], pitch=ctx.pitch, turn_radius=R)
        ev = fast_evaluate(d, ctx)
        v_adm = ev.admissible_speed(ctx.speed_limit, ctx.limits)
        F[i] = _objectives(ctx, d.length, v_adm)
        g0 = d.max_radius - R * (1.0 + 1e-12)  # rounding: an S-curve touches the circle at P
        if not ev.simulated and ctx.screen and g0 > 0:
            G[i] = (g0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0)  # staged: the cheap constraint alone ranks it
        elif not ev.simulated:  # the chain cannot follow the curve
            G[i] = (
                g0,
                _BROKEN,
                _BROKEN,
                _BROKEN if not math.isfinite(ev.min_link_ratio) else ctx.ratio_floor - ev.min_link_ratio + 1.0,
                *_limit_constraints(ctx, None),
            )
        else:
            G[i] = (
                g0,
                ctx.clearance_margin - ev.min_clearance,
                ev.peak_ratio * ctx.lead_speed - ctx.speed_limit,
                ctx.ratio_floor - ev.min_link_ratio,
                *_limit_constraints(ctx, ev),
            )
        info[i] = (d.length, v_adm, ev.peak_ratio, ev.min_clearance, ev.min_link_ratio, d.max_radius)
    return ChunkResult(F, G, info)
