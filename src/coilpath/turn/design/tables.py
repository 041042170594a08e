"""Curve tables and follower maps of the fast design evaluation.

A :class:`CurveTable` holds exact points and unit tangents of a design's path at
knots every ``h`` m (plus the joints), with a cubic Hermite interpolant in between;
a :class:`FollowerMap` tabulates, for one link length ``L``, where the rear hinge of
a link is for every front hinge position (the first point behind at chord ``L``) and
the link's speed ratio. :func:`coilpath.turn.design.fast.fast_evaluate` chains them.

Examples
--------
>>> from coilpath.turn.design.genes import s_curve_design
>>> path = s_curve_design().path(20.0, 20.0)
>>> ct = CurveTable.build(path, -15.0, 30.0, 0.1)
>>> f = follower_map(ct, -5.0, 25.0, 1.65)
>>> f.ok, round(float(f.min_rho), 3)
(True, 0.886)
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from ...paths import CompositePath

__all__ = ["CubicHermite", "CurveTable", "FollowerMap", "follower_map"]

FloatArray = NDArray[np.float64]


# ----------------------------------------------------------------------------------------------
# Curve tables: exact knots, cubic Hermite in between
# ----------------------------------------------------------------------------------------------


class CubicHermite:
    """Piecewise cubic Hermite interpolant, coefficients per interval (values (n,) or (n, c)).

    Examples
    --------
    >>> x = np.array([0.0, 1.0, 2.0])
    >>> c = CubicHermite(x, x**3, 3 * x**2)  # exact on a cubic
    >>> c(np.array([0.5, 1.5])).tolist()
    [0.125, 3.375]
    """

    __slots__ = ("c0", "c1", "c2", "c3", "xk")

    def __init__(self, xk: FloatArray, yk: FloatArray, dk: FloatArray) -> None:
        hh = np.diff(xk)
        if yk.ndim == 2:
            hh = hh[:, None]
        y0, y1, d0, d1 = yk[:-1], yk[1:], dk[:-1], dk[1:]
        m = (y1 - y0) / hh
        self.xk = xk
        self.c0, self.c1 = np.asfortranarray(y0), np.asfortranarray(d0)
        self.c2 = np.asfortranarray((3.0 * m - 2.0 * d0 - d1) / hh)
        self.c3 = np.asfortranarray((d0 + d1 - 2.0 * m) / (hh * hh))

    def __call__(self, x: FloatArray, deriv: bool = False):
        i = np.searchsorted(self.xk, x, side="right") - 1
        np.minimum(i, self.xk.size - 2, out=i)
        np.maximum(i, 0, out=i)
        t = x - self.xk[i]
        if self.c0.ndim == 2:  # columns separately: 1-D gathers are much faster
            out, der = [], []
            for k in range(self.c0.shape[1]):
                c1, c2, c3 = self.c1[:, k][i], self.c2[:, k][i], self.c3[:, k][i]
                out.append(self.c0[:, k][i] + t * (c1 + t * (c2 + t * c3)))
                if deriv:
                    der.append(c1 + t * (2.0 * c2 + 3.0 * t * c3))
            val = np.stack(out, -1)
            return (val, np.stack(der, -1)) if deriv else val
        c1, c2, c3 = self.c1[i], self.c2[i], self.c3[i]
        val = self.c0[i] + t * (c1 + t * (c2 + t * c3))
        if not deriv:
            return val
        return val, c1 + t * (2.0 * c2 + 3.0 * t * c3)


def _hermite(xk: FloatArray, yk: FloatArray, dk: FloatArray, x: FloatArray, deriv: bool = False):
    """Cubic Hermite interpolation of knot values ``yk`` with slopes ``dk`` at ``x`` (one-off)."""
    return CubicHermite(xk, yk, dk)(x, deriv)


@dataclass
class CurveTable:
    """Exact points and unit tangents of a path at knots (uniform spacing ``h`` plus the joints).

    Examples
    --------
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> path = s_curve_design().path(20.0, 20.0)
    >>> ct = CurveTable.build(path, -10.0, 20.0, 0.1)
    >>> bool(np.allclose(ct.point(np.array([3.33])), path.point([3.33]), atol=1e-6))
    True
    """

    s0: float
    h: float
    n: int  # uniform knots s0 + i h, i < n
    sk: FloatArray  # all knots (uniform + joints), sorted
    pk: FloatArray  # (K, 2)
    tk: FloatArray  # (K, 2)
    pu: FloatArray  # (n, 2) points at the uniform knots
    cubic: CubicHermite = field(repr=False, default=None)

    @classmethod
    def build(cls, path: CompositePath, lo: float, hi: float, h: float) -> CurveTable:
        n = math.ceil((hi - lo) / h) + 1
        su = lo + h * np.arange(n)
        su = su[su <= path.s_max]
        n = su.size
        j = path.joints
        j = j[(j > lo) & (j < su[-1])]
        sk = np.unique(np.concatenate((su, j)))
        seg, q = path.locate(sk)
        x, y, dx, dy = path.frame_q(seg, q)
        nrm = np.sqrt(dx * dx + dy * dy)
        pk = np.stack((x, y), -1)
        tk = np.stack((dx / nrm, dy / nrm), -1)
        iu = np.searchsorted(sk, su)
        return cls(float(lo), float(h), n, sk, pk, tk, pk[iu], CubicHermite(sk, pk, tk))

    def point(self, s: FloatArray, deriv: bool = False):
        return self.cubic(s, deriv)


@dataclass
class FollowerMap:
    """Follower map ``s_rear = F(s_front)`` at chord ``L`` and link speed ratio ``ρ = F'``, tabulated.

    Examples
    --------
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> f = follower_map(CurveTable.build(s_curve_design().path(20.0, 20.0), -15.0, 30.0, 0.1), -5.0, 25.0, 1.65)
    >>> round(float(f(np.array([-2.0]))[0]), 6)  # on the in-spiral: the chord is 1.65 m, the arc a little longer
    -3.658748
    """

    sf: FloatArray  # front knots
    sr: FloatArray  # rear positions
    rho: FloatArray  # speed ratios v_rear / v_front
    ok: bool  # every knot found its first root behind within 2L of arc, F monotone
    min_rho: float
    cubic: CubicHermite = field(repr=False, default=None)

    def __post_init__(self) -> None:
        self.cubic = CubicHermite(self.sf, self.sr, self.rho)

    def __call__(self, s: FloatArray) -> FloatArray:
        return self.cubic(s)

    def ratio(self, s: FloatArray) -> FloatArray:
        return np.interp(s, self.sf, self.rho)

    def inverse(self, s: FloatArray) -> FloatArray:
        """Front position whose follower is at ``s`` (needs ``ok``)."""
        return _hermite(self.sr, self.sf, 1.0 / self.rho, s)


def _rear(ct: CurveTable, sf: FloatArray, pf: FloatArray, L: float):
    """First point behind fronts ``sf`` (points ``pf``) at chord ``L``: positions, found mask."""
    h, s0 = ct.h, ct.s0
    jf = np.ceil((sf - L - s0) / h - 1e-12).astype(np.intp)  # arc <= L: certainly short
    K = math.ceil(L / h) + 2
    j = jf - K  # deterministic where no knot is far enough (the map is then not ok)
    found = np.zeros(sf.size, dtype=bool)
    rows = np.arange(sf.size)
    for lo_t, hi_t in ((1, min(4, K)), (1, K)):  # most roots are within a few knots
        if rows.size == 0:
            break
        idx = jf[rows, None] - np.arange(lo_t, hi_t + 1)[None, :]
        valid = idx >= 0
        ic = np.clip(idx, 0, ct.n - 1)
        dx = ct.pu[:, 0][ic] - pf[rows, 0, None]
        dy = ct.pu[:, 1][ic] - pf[rows, 1, None]
        far = (dx * dx + dy * dy >= L * L) & valid
        hit = far.any(axis=1)
        t = np.argmax(far, axis=1)
        j[rows[hit]] = idx[np.flatnonzero(hit), t[hit]]
        found[rows[hit]] = True
        rows = rows[~hit]
    a = s0 + h * np.clip(j, 0, ct.n - 1)
    b = np.minimum(a + h, sf)
    # Regula falsi start, then safeguarded Newton on the Hermite curve.
    pa, pb = ct.pu[np.clip(j, 0, ct.n - 1)], ct.pu[np.clip(j + 1, 0, ct.n - 1)]
    ga = np.sqrt(((pa - pf) ** 2).sum(-1)) - L
    gb = np.sqrt(((pb - pf) ** 2).sum(-1)) - L
    with np.errstate(divide="ignore", invalid="ignore"):
        x = np.where(ga - gb > 0, a + (b - a) * ga / (ga - gb), 0.5 * (a + b))
        for _ in range(3):
            p, d = ct.point(x, deriv=True)
            ex, ey = p[:, 0] - pf[:, 0], p[:, 1] - pf[:, 1]
            dist = np.sqrt(ex * ex + ey * ey)
            step = (dist - L) * dist / (ex * d[:, 0] + ey * d[:, 1])
            x = np.minimum(np.maximum(x - np.where(np.isfinite(step), step, 0.0), a), b)
    return x, found


def follower_map(ct: CurveTable, lo: float, hi: float, L: float) -> FollowerMap:
    """Tabulate the follower map of links of chord ``L`` for front positions in ``[lo, hi]``.

    Knots: the table's uniform knots in the range, its joints, and the fronts whose rear
    hinge is on a joint (where ``F''`` has a kink). The rear hinge of every knot is the
    first point behind at chord ``L`` on the Hermite curve; the speed ratio
    ``ρ = (T_f·u)/(T_r·u)`` comes from the tangents. ``ok`` is False when a knot finds
    no rear within reach, or the first root behind jumps (an increment inconsistent with
    ``ρ``, or a rear moving backwards): the chain cannot follow the curve there.

    Parameters
    ----------
    ct : CurveTable
    lo, hi : float
        Range of front positions (m), inside the table.
    L : float
        Chord (hinge-to-hinge length) of the links (m), > 0.

    Returns
    -------
    FollowerMap

    Examples
    --------
    >>> from coilpath.turn.design.genes import s_curve_design
    >>> f = follower_map(CurveTable.build(s_curve_design().path(20.0, 20.0), -15.0, 30.0, 0.1), -5.0, 25.0, 1.65)
    >>> f.ok, bool(np.all(np.diff(f.sr) > 0))
    (True, True)
    """
    su = ct.s0 + ct.h * np.arange(ct.n)
    sf = su[(su >= lo) & (su <= hi)]
    j = ct.sk[(ct.sk > sf[0]) & (ct.sk < sf[-1])]
    sf = np.unique(np.concatenate((sf, j)))
    pf, tf = ct.point(sf, deriv=True)
    sr, found = _rear(ct, sf, pf, L)
    # Knots where the rear handle crosses a joint (the map has a kink in F'' there).
    joints = ct.sk[~np.isin(ct.sk, su)]
    if joints.size:
        hit_i, hit_j = np.nonzero((sr[:-1, None] < joints[None, :]) & (sr[1:, None] >= joints[None, :]))
        if hit_i.size:
            sj = joints[hit_j]
            pj = ct.point(sj)
            a, b = sf[hit_i], sf[hit_i + 1]
            x = a + (b - a) * (sj - sr[hit_i]) / np.maximum(sr[hit_i + 1] - sr[hit_i], 1e-300)
            with np.errstate(divide="ignore", invalid="ignore"):
                for _ in range(4):
                    p, d = ct.point(x, deriv=True)
                    e = p - pj
                    dist = np.sqrt((e * e).sum(-1))
                    step = (dist - L) * dist / (e * d).sum(-1)
                    x = np.clip(x - np.where(np.isfinite(step), step, 0.0), a, b)
            keep = ~np.isin(x, sf)
            sf = np.concatenate((sf, x[keep]))
            sr = np.concatenate((sr, sj[keep]))
            found = np.concatenate((found, np.ones(int(keep.sum()), bool)))
            o = np.argsort(sf, kind="stable")
            sf, sr, found = sf[o], sr[o], found[o]
            pf, tf = ct.point(sf, deriv=True)
    pr, tr = ct.point(sr, deriv=True)
    u = (pf - pr) / L
    with np.errstate(divide="ignore", invalid="ignore"):
        rho = (tf * u).sum(-1) / (tr * u).sum(-1)
    ok = bool(found.all()) and bool(np.all(np.isfinite(rho)))
    if ok:
        # A jump of the first root behind shows as an increment inconsistent with F' = ρ.
        ds = np.diff(sf)
        inc = np.diff(sr)
        pred = 0.5 * (rho[:-1] + rho[1:]) * ds
        ok = bool(np.all(np.abs(inc - pred) <= 0.05 * ds + 1e-9)) and bool(np.all(inc >= 0))
    # Unknown (-inf) where a knot found no rear hinge: its ratio would come from no root at all.
    min_rho = float(np.min(rho)) if found.all() and np.all(np.isfinite(rho)) else -math.inf
    rho = np.where(np.isfinite(rho), rho, 1e6)
    return FollowerMap(sf, sr, rho, ok, min_rho)
