"""coilpath.collision.exact at scale: the batched broad phase is exact, and chunking over time changes nothing.

The property tests fold random chains in the plane (accordion folds, tight coils and
random walks) so that many non-neighbour bodies touch, and compare the broad phase
with all-pairs testing: the same contacts (pairs with ``sep <= 0``), the same
clearance minima and pairs, bit for bit.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilpath import collision as C
from coilpath.collision import exact
from coilpath.errors import InputError
from coilpath.formation import Body, Formation, bench_dragon
from coilpath.kinematics import simulate
from coilpath.studies.trajectory import default_spiral_path
from coilpath.turn import s_curve, turnaround_path


def folded_chain(seed: int, n_bodies: int, n_times: int, fold: float, lead_scale: float):
    """A random formation and handle positions folded so that non-neighbours overlap.

    Each hinge turns by ``±(π − δ)`` (an accordion fold, the body lies back along its
    predecessor) with probability ``fold``, else by a random angle; the lead may be
    ``lead_scale`` times longer than the others (the broad phase treats it apart).
    """
    rng = np.random.default_rng(seed)
    lengths = rng.uniform(0.5, 3.0, n_bodies)
    lengths[0] *= lead_scale
    widths = rng.uniform(0.05, 0.8, n_bodies)
    holes = rng.uniform(0.0, 0.45, n_bodies) * lengths
    f = Formation([Body(float(a), float(w), float(e)) for a, w, e in zip(lengths, widths, holes, strict=True)])
    folds = rng.random((n_times, n_bodies)) < fold
    sign = rng.choice([-1.0, 1.0], (n_times, n_bodies))
    turn = np.where(
        folds, sign * (math.pi - rng.uniform(0.0, 0.6, (n_times, n_bodies))), rng.normal(0.0, 0.8, (n_times, n_bodies))
    )
    ang = rng.uniform(-math.pi, math.pi, (n_times, 1)) + np.cumsum(turn, axis=1)
    xy = np.zeros((n_times, n_bodies + 1, 2))
    xy[:, 0] = rng.uniform(-50.0, 50.0, (n_times, 2))
    xy[:, 1:] = xy[:, :1] + np.cumsum(f.links[None, :, None] * np.stack((np.cos(ang), np.sin(ang)), -1), axis=1)
    return f, xy


def all_pairs_contacts(xy, f):
    """Every ``(t, i, j)``, ``j − i >= 2``, with ``sep <= 0``, by testing every pair."""
    n = f.n_bodies
    i, j = np.triu_indices(n, 2)
    sep = C.pair_separation(xy, f, i, j)  # (T, M)
    t, k = np.nonzero(sep <= 0.0)
    return {(int(a), int(i[b]), int(j[b])) for a, b in zip(t, k, strict=True)}, sep


chains = st.builds(
    folded_chain,
    seed=st.integers(0, 2**32 - 1),
    n_bodies=st.integers(3, 80),
    n_times=st.integers(1, 6),
    fold=st.floats(0.0, 1.0),
    lead_scale=st.sampled_from([1.0, 1.0, 2.5, 6.0]),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(chain=chains, horizon=st.sampled_from([1e-3, 0.05, 0.5, 2.0]) | st.floats(1e-4, 3.0), chunk=st.integers(1, 7))
def test_broad_phase_finds_exactly_the_all_pairs_contacts(chain, horizon, chunk):
    f, xy = chain
    ref_contacts, sep_all = all_pairs_contacts(xy, f)
    # The broad phase itself: every contact is a candidate, with the same separation.
    tt, i, j = C.candidate_pairs(*_centres_radii(xy, f), math.sqrt(2.0) * horizon)
    sep = C.pair_separation(xy, f, i, j, tt)
    got = {(int(a), int(b), int(c)) for a, b, c, s in zip(tt, i, j, sep, strict=True) if s <= 0.0}
    assert got == ref_contacts
    # Exact separation of every candidate equals the all-pairs one; nothing closer than the horizon is missed.
    n = f.n_bodies
    col = {(int(a), int(b)): k for k, (a, b) in enumerate(zip(*np.triu_indices(n, 2), strict=True))}
    idx = np.array([col[int(b), int(c)] for b, c in zip(i, j, strict=True)], dtype=np.intp)
    np.testing.assert_array_equal(sep, sep_all[tt, idx] if idx.size else sep)
    ii, jj = np.triu_indices(n, 2)
    t_near, k_near = np.nonzero(sep_all < horizon)
    near = set(zip(t_near.tolist(), ii[k_near].tolist(), jj[k_near].tolist(), strict=True))
    assert near <= set(zip(tt.tolist(), i.tolist(), j.tolist(), strict=True))
    # The clearance minima and their pairs, bit for bit, whatever the time batching.
    ref = C.clearance_all_pairs(xy, f, horizon=horizon)
    for cl in (C.clearance(xy, f, horizon=horizon), C.clearance(xy, f, horizon=horizon, chunk=chunk)):
        np.testing.assert_array_equal(cl.value, ref.value)
        np.testing.assert_array_equal(cl.pair, ref.pair)
    # And the unsaturated minimum of all pairs.
    if sep_all.shape[1]:
        np.testing.assert_array_equal(ref.value, np.minimum(sep_all.min(axis=1), horizon))


def _centres_radii(xy, f):
    c, _, a, h = C.body_frames(xy, f)
    return c, np.sqrt(a * a + h * h)


def near_set(xy, f, horizon):
    """``(t, i, j)`` of the pairs with ``sep < horizon``: by all pairs, and by the library's batched broad phase."""
    _, sep_all = all_pairs_contacts(xy, f)
    ii, jj = np.triu_indices(f.n_bodies, 2)
    t, k = np.nonzero(sep_all < horizon)
    ref = set(zip(t.tolist(), ii[k].tolist(), jj[k].tolist(), strict=True))
    ps = C.pair_separations(xy, f, horizon)
    near = ps.sep < horizon
    return ref, set(zip(ps.t_index[near].tolist(), ps.i[near].tolist(), ps.j[near].tolist(), strict=True))


@settings(max_examples=300, deadline=None)
@given(chain=chains, horizon=st.floats(1e-4, 3.0))
def test_broad_phase_keeps_every_pair_within_the_horizon(chain, horizon):
    f, xy = chain
    ref, got = near_set(xy, f, horizon)
    assert got == ref
    # Every pair whose circumscribed circles, grown by √2·horizon, meet is a candidate.
    c, r = _centres_radii(xy, f)
    tt, i, j = C.candidate_pairs(c, r, math.sqrt(2.0) * horizon)
    ii, jj = np.triu_indices(f.n_bodies, 2)
    d = np.hypot(*(c[:, jj] - c[:, ii]).transpose(2, 0, 1))
    t, k = np.nonzero(d < r[:, ii] + r[:, jj] + math.sqrt(2.0) * horizon)
    assert set(zip(t.tolist(), ii[k].tolist(), jj[k].tolist(), strict=True)) <= set(
        zip(tt.tolist(), i.tolist(), j.tolist(), strict=True)
    )


@settings(max_examples=300, deadline=None)
@given(
    length=st.floats(0.6, 3.0),
    aspect=st.floats(0.05, 1.0),
    hole=st.floats(0.0, 0.4),
    phi=st.floats(-math.pi, math.pi),
    corner=st.sampled_from([(1, 1), (1, -1), (-1, 1), (-1, -1)]),
    gap=st.floats(0.0, 1.6 * math.sqrt(2.0)),
    tilt=st.floats(-0.3, 0.3),
    flip=st.booleans(),
    beta=st.floats(-1.0, 1.0),
    side=st.booleans(),
    horizon=st.floats(0.01, 1.0),
)
def test_corner_to_corner_near_misses(length, aspect, hole, phi, corner, gap, tilt, flip, beta, side, horizon):
    """Bodies 0 and 4 corner to corner along their diagonals, the worst case of the circle bound.

    Their centres are then ``r_0 + r_4 + δ`` apart, δ the corner gap, while the
    separation may still be below the horizon for ``δ`` up to ``√2·horizon``: a broad
    phase with a smaller reach misses such pairs.
    """
    width = aspect * length
    e = hole * length
    f = Formation([Body(length, width, e)] * 5)
    L, a, h = f.links[0], 0.5 * length, 0.5 * width
    r = math.hypot(a, h)
    u = np.array([math.cos(phi), math.sin(phi)])
    n = np.array([-u[1], u[0]])
    h0, h1 = 0.5 * L * u, -0.5 * L * u
    dvec = (corner[0] * a * u + corner[1] * h * n) / r
    cB = (2.0 * r + gap * horizon) * dvec
    ct, sn = math.cos(tilt), math.sin(tilt)
    uB = np.array([ct * u[0] - sn * u[1], sn * u[0] + ct * u[1]]) * (-1.0 if flip else 1.0)
    # Body 4: A translated along its diagonal, turned by a small tilt about its centre (either way round).
    h4, h5 = cB + 0.5 * L * uB, cB - 0.5 * L * uB
    span = np.linalg.norm(h4 - h1)
    if span > 3.0 * L * 0.999:
        h4, h5 = h5, h4
        span = np.linalg.norm(h4 - h1)
    if not (span <= 3.0 * L * 0.999 and span > 1e-6):
        return
    # Bodies 1..3 bridge h1 → h4: a first link towards h4 (turned by beta), then a two-link elbow.
    w_ = (h4 - h1) / span
    for b_ in (beta, 0.0):
        cb, sb = math.cos(b_), math.sin(b_)
        h2 = h1 + L * np.array([cb * w_[0] - sb * w_[1], sb * w_[0] + cb * w_[1]])
        m = np.linalg.norm(h4 - h2)
        if 1e-9 < m <= 2.0 * L:
            break
    else:
        return
    mid = 0.5 * (h2 + h4)
    off = math.sqrt(max(L * L - 0.25 * m * m, 0.0))
    perp = np.array([-(h4 - h2)[1], (h4 - h2)[0]]) / m
    h3 = mid + (off if side else -off) * perp
    xy = np.array([[h0, h1, h2, h3, h4, h5]])
    ref, got = near_set(xy, f, horizon)
    assert got == ref
    cl, ref_cl = C.clearance(xy, f, horizon=horizon), C.clearance_all_pairs(xy, f, horizon=horizon)
    np.testing.assert_array_equal(cl.value, ref_cl.value)
    np.testing.assert_array_equal(cl.pair, ref_cl.pair)


def test_folded_chains_have_many_contacts():
    """The property test is not vacuous: folded chains put many non-neighbour bodies in contact."""
    total = 0
    for seed in range(10):
        f, xy = folded_chain(seed, 40, 3, 0.7, 1.0)
        total += len(all_pairs_contacts(xy, f)[0])
    assert total > 10 * 3 * 10


@pytest.mark.parametrize("horizon", [0.05, 0.5])
def test_clearance_batching_is_exact_on_a_coil(horizon, monkeypatch):
    """Tiny batches (a tree per time, a few pairs per SAT batch) give the same clearance as one batch."""
    f = bench_dragon()
    path = default_spiral_path(f, 0.55)
    st_ = simulate(path, f, np.arange(380.0, 420.0))
    ref = C.clearance(st_, f, horizon=horizon, chunk=40)
    monkeypatch.setattr(exact, "_NARROW_BATCH", 61)
    for chunk in (1, 3, None):
        cl = C.clearance(st_, f, horizon=horizon, chunk=chunk)
        np.testing.assert_array_equal(cl.value, ref.value)
        np.testing.assert_array_equal(cl.pair, ref.pair)
    assert ref.contact.any() and not ref.contact.all()
    # All pairs (infinite horizon) in batches of 1 time too.
    monkeypatch.undo()
    st_ = simulate(path, f, np.arange(405.0, 412.0))
    ref = C.clearance_all_pairs(st_, f)
    np.testing.assert_array_equal(C.clearance(st_, f, horizon=math.inf, chunk=1).value, ref.value)
    np.testing.assert_array_equal(C.clearance(st_, f, horizon=math.inf, chunk=1).pair, ref.pair)


@pytest.mark.parametrize("chunk", [3, 7, 64, None])
def test_chunked_clearance_equals_unchunked(chunk):
    """Simulating and testing in time chunks gives exactly the clearance of the whole run."""
    f = bench_dragon()
    path = default_spiral_path(f, 0.55)
    t = np.arange(340.0, 430.0, 0.5)
    ref = C.clearance(simulate(path, f, t, 1.0), f)
    cl = C.clearance_chunked(path, f, t, lead_speed=1.0, chunk=chunk)
    np.testing.assert_array_equal(cl.value, ref.value)
    np.testing.assert_array_equal(cl.pair, ref.pair)
    assert cl.horizon == ref.horizon
    assert ref.contact.any()  # the run reaches first contact


def test_chunked_clearance_on_a_large_uniform_coil():
    """2,000 bodies, chunk of 5 times: equals the unchunked clearance; no contact on the outer turns."""
    f = Formation.uniform(2000, 2.2, 0.3, 0.275)
    path = default_spiral_path(f, 0.55, 80.0 * math.pi)
    t = np.arange(0.0, 20.0)
    ref = C.clearance(simulate(path, f, t), f)
    cl = C.clearance_chunked(path, f, t, chunk=5)
    np.testing.assert_array_equal(cl.value, ref.value)
    np.testing.assert_array_equal(cl.pair, ref.pair)
    assert 0.0 < ref.value.min() < 0.5


def test_chunked_clearance_follows_a_lead_schedule():
    """The lead's motion is passed on whole: a schedule chunked gives its unchunked clearance; a typo fails first."""
    from coilpath.motion import LeadSchedule

    f = Formation.uniform(30, 2.2, 0.3, 0.275)
    path = default_spiral_path(f, 0.55)
    schedule = LeadSchedule.from_speeds([0.0, 40.0, 80.0], [0.5, 1.5, 1.0])
    t = np.linspace(0.0, schedule.duration, 23)
    ref = C.clearance(simulate(path, f, t, schedule=schedule), f, horizon=math.inf)
    cl = C.clearance_chunked(path, f, t, chunk=4, horizon=math.inf, schedule=schedule)
    np.testing.assert_allclose(cl.value, ref.value, rtol=1e-13, atol=0)  # to rounding (1 ulp seen), see the docstring
    np.testing.assert_array_equal(cl.pair, ref.pair)
    const = C.clearance(simulate(path, f, t), f, horizon=math.inf)
    assert not np.array_equal(ref.value, const.value)  # the schedule mattered
    with pytest.raises(TypeError):
        C.clearance_chunked(path, f, t, lead_sped=1.0)


def test_chunk_arguments_are_checked():
    f = Formation.uniform(5, 2.2, 0.3, 0.275)
    path = default_spiral_path(f, 0.55)
    for bad in (0, -1, 2.5):
        with pytest.raises(InputError, match="chunk"):
            C.clearance_chunked(path, f, [0.0, 1.0], chunk=bad)
        with pytest.raises(InputError, match="chunk"):
            C.clearance(simulate(path, f, [0.0]), f, chunk=bad)


@pytest.mark.parametrize("chunk", [4, 37])
def test_chunked_positions_equal_unchunked_through_the_turnaround(chunk):
    """Through the S-curve (links straddling joints, partial convergence), positions do not depend on the batch."""
    f = bench_dragon()
    turn = s_curve(1.7, 4.5, 2.0)
    path = turnaround_path(turn, 1.2 * float(f.links.sum()) + 10.0, 60.0)
    t = np.linspace(-5.0, 25.0, 61)
    ref = simulate(path, f, t)
    for k in range(0, t.size, chunk):
        part = simulate(path, f, t[k : k + chunk])
        np.testing.assert_array_equal(part.xy, ref.xy[k : k + chunk])
        np.testing.assert_array_equal(part.speed, ref.speed[k : k + chunk])
    cl = C.clearance_chunked(path, f, t, chunk=chunk)
    ref_cl = C.clearance(ref, f)
    np.testing.assert_array_equal(cl.value, ref_cl.value)
    np.testing.assert_array_equal(cl.pair, ref_cl.pair)
