"""coilpath.ratios: the compiled speed envelope is the placed chain's (to rounding), its errors place_chain's."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath import _chain_kernel, ratios
from coilpath.errors import InputError, PlacementError
from coilpath.formation import Body, Formation
from coilpath.kinematics import place_chain
from coilpath.ratios import speed_envelope
from coilpath.turn import s_curve, traversal

pytestmark = pytest.mark.skipif(not _chain_kernel.AVAILABLE, reason="the compiled envelope needs numba")

F = Formation([Body(3.41, 0.3, 0.275)] + [Body(2.2, 0.3, 0.275)] * 30)
PATHS, S_A, S_B = traversal(s_curve(1.7), F, 5.0)


def _numpy(path, formation, s, n, monkeypatch):
    with monkeypatch.context() as m:
        m.setattr(ratios, "_FORCE_NUMPY", True)
        return speed_envelope(path, formation, s, n)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), size=st.integers(1, 300))
def test_compiled_envelope_is_the_placed_chains(seed, size):
    rng = np.random.default_rng(seed)
    s = rng.uniform(S_A, S_B, size)
    n = rng.integers(0, F.n_bodies + 3, size)  # counts beyond the chain mean all of it
    env, arg = speed_envelope(PATHS.path, F, s, n)
    # The reference from the placed chain directly: its speeds up to handle n, max and first arg-max.
    r = place_chain(PATHS.path, F, s).speed
    r = np.where(np.arange(F.n_handles)[None, :] <= np.minimum(n, F.n_bodies)[:, None], r, -np.inf)
    np.testing.assert_allclose(env, r.max(axis=1), rtol=1e-13, atol=0)
    # The first arg-max, wherever the runner-up is not within rounding of the maximum.
    top2 = np.sort(r, axis=1)[:, -2:]
    clear = top2[:, 1] - top2[:, 0] > 1e-12
    np.testing.assert_array_equal(arg[clear], r.argmax(axis=1)[clear])


def test_numpy_path_is_the_same_function(monkeypatch):
    s = np.linspace(S_A, S_B, 400)
    env, arg = speed_envelope(PATHS.path, F, s)
    env_np, arg_np = _numpy(PATHS.path, F, s, None, monkeypatch)
    np.testing.assert_allclose(env, env_np, rtol=1e-13, atol=0)
    assert env.max() > 1.5  # a real peak
    # The handles agree wherever the runner-up is not within rounding of the maximum: with the lead and
    # its first handles on one arc their ratios are all 1 to rounding, and either solver's rounding picks one.
    r = ratios.front_ratios(PATHS.path, F, s, np.full(s.size, F.n_bodies))
    top2 = np.sort(r, axis=1)[:, -2:]
    gap = top2[:, 1] - top2[:, 0]
    assert (gap > 1e-12).sum() > 50 and (arg == arg_np).mean() > 0.5
    assert np.all(gap[arg != arg_np] <= 1e-12)


def test_the_vectorised_envelope_is_the_numpy_placement_bit_for_bit():
    # The fronts placed handle by handle at the positions that follow each: place_chain's numpy solver exactly.
    rng = np.random.default_rng(7)
    s = rng.uniform(S_A, S_B, 200)
    n = rng.integers(0, F.n_bodies + 1, s.size)
    r = ratios.front_ratios(PATHS.path, F, s, n)
    full = place_chain(PATHS.path, F, s, vectorised=True).speed
    mask = np.arange(F.n_handles)[None, :] <= n[:, None]
    np.testing.assert_array_equal(r[:, : F.n_handles][mask], full[: r.shape[0], : r.shape[1]][mask[:, : r.shape[1]]])
    assert np.all(r[~mask[:, : r.shape[1]]] == -np.inf)
    env, arg = speed_envelope(PATHS.path, F, s, n, vectorised=True)
    np.testing.assert_array_equal(env, r.max(axis=1))
    np.testing.assert_array_equal(arg, r.argmax(axis=1))


def test_a_chain_off_its_path_is_the_placements_error(monkeypatch):
    short = traversal(s_curve(1.7), Formation.uniform(2, 2.2, 0.3, 0.275), 5.0)[0].path  # room for 2 bodies behind
    s = np.array([short.s_min + 60.0, short.s_min + 1.0])
    with pytest.raises(PlacementError) as compiled:
        speed_envelope(short, F, s)
    with pytest.raises(PlacementError) as placed:
        _numpy(short, F, s, None, monkeypatch)
    assert str(compiled.value) == str(placed.value)
    with pytest.raises(PlacementError, match="off the path"):
        speed_envelope(short, F, [short.s_max + 1.0])


@pytest.mark.parametrize("n_links", [[1], [1, 2, 3], [-1, 0], [0.5, 1.0]])
def test_link_counts_are_checked(n_links):
    s = np.zeros(2)
    with pytest.raises(InputError, match="n_links"):
        speed_envelope(PATHS.path, F, s, np.array(n_links))


def test_chains_ahead_follow_the_placement_backwards():
    from coilpath.ratios import chains_ahead

    out = PATHS.outward
    s0 = out.s_min + 3.0
    lead_s, ratio = chains_ahead(out, [s0], 2.2 - 0.55, 3.41 - 0.55, 40)
    # Placing each of those chains from its lead puts handle m + 1 back at s0, at that speed ratio.
    for m in (0, 1, 17, 39):
        f = Formation([Body(3.41, 0.3, 0.275)] + [Body(2.2, 0.3, 0.275)] * m)
        st = place_chain(out, f, [lead_s[0, m]])
        assert abs(st.s[0, -1] - s0) < 1e-9
        assert abs(st.speed[0, -1] - ratio[0, m]) < 1e-12
    assert np.all(np.diff(ratio[0]) >= -1e-15)  # on an out-spiral the handle at s0 gains on the lead with every link


@pytest.mark.parametrize(
    "args, field",
    [
        ((PATHS.path, [0.0], 1.0, 1.0, 3), "segment"),
        ((PATHS.outward, [PATHS.outward.s_min - 1.0], 1.0, 1.0, 3), "s_handle"),
    ],
)
def test_chains_ahead_bad_input(args, field):
    from coilpath.ratios import chains_ahead

    with pytest.raises(InputError, match=field):
        chains_ahead(*args)


def test_chains_ahead_end_at_the_segment_end():
    from coilpath.ratios import chains_ahead

    out = PATHS.outward
    lead_s, ratio = chains_ahead(out, [out.s_max - 5.0], 1.65, 2.86, 4)
    assert np.isfinite(lead_s[0, :2]).all() and np.isnan(lead_s[0, 3]) and np.isnan(ratio[0, 3])


@settings(max_examples=25, deadline=None)
@given(
    pitch=st.floats(0.5, 3.0),
    link=st.floats(0.4, 3.0),
    lead_extra=st.floats(0.0, 2.0),
    starts=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=8),
    n_steps=st.integers(1, 60),
)
def test_the_numpy_chains_ahead_are_the_compiled_ones(pitch, link, lead_extra, starts, n_steps):
    from coilpath.paths import ArchimedeanSpiral, CompositePath
    from coilpath.ratios import chains_ahead

    # Three turns out from the 2nd, so that some chains run off its end (NaN from there, in both).
    out = CompositePath([ArchimedeanSpiral(pitch, 4.0 * np.pi, 10.0 * np.pi, clockwise=False)])
    s = out.s_min + np.asarray(starts) * (out.s_max - out.s_min)
    a, r = chains_ahead(out, s, link, link + lead_extra, n_steps)
    b, q = chains_ahead(out, s, link, link + lead_extra, n_steps, vectorised=True)
    np.testing.assert_array_equal(np.isnan(a), np.isnan(b))
    np.testing.assert_allclose(b, a, rtol=0, atol=1e-9, equal_nan=True)
    np.testing.assert_allclose(q, r, rtol=1e-12, atol=0, equal_nan=True)


def test_the_numpy_peak_search_follows_chains_forward_and_finds_the_compiled_peak():
    # The default echelon (equal followers) on the contest's S-curve: the numpy search takes the orbit scan.
    from coilpath.formation import bench_dragon
    from coilpath.turn.traversal import ORBIT_BODIES_NUMPY, peak_speed_ratio

    f = bench_dragon()
    assert ORBIT_BODIES_NUMPY <= f.n_bodies
    paths, s_a, s_b = traversal(s_curve(1.7), f, 5.0)
    peak, at, handle = peak_speed_ratio(paths, f, s_a, s_b, vectorised=True)
    peak_c, at_c, handle_c = peak_speed_ratio(paths, f, s_a, s_b)
    assert (round(peak, 6), handle) == (1.604793, 3) and handle == handle_c  # docs/validation.md
    assert abs(peak - peak_c) <= 1e-13 and abs(at - at_c) <= 1e-7


def test_the_numpy_fronts_are_refused_over_the_budget_before_they_are_placed():
    from coilpath.budget import BudgetError, limit

    s = np.linspace(S_A, S_B, 2000)
    n = np.full(s.size, F.n_bodies)
    held = 16.0 * s.size * F.n_handles  # the table of ratios and its sorted copy alone
    with limit(max_bytes=held / 2), pytest.raises(BudgetError, match="s_lead"):
        ratios.front_ratios(PATHS.path, F, s, n)
    with limit(max_bytes=4 * held):  # the estimate: the tables and one handle's working arrays
        assert ratios.front_ratios(PATHS.path, F, s, n).shape == (s.size, F.n_handles)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), size=st.integers(1, 300))
def test_the_numpy_envelope_is_the_compiled_one(seed, size):
    rng = np.random.default_rng(seed)
    s = rng.uniform(S_A, S_B, size)
    n = rng.integers(0, F.n_bodies + 3, size)
    env, arg = speed_envelope(PATHS.path, F, s, n)
    env_np, arg_np = speed_envelope(PATHS.path, F, s, n, vectorised=True)
    np.testing.assert_allclose(env_np, env, rtol=1e-13, atol=0)
    # The same first arg-max wherever the runner-up is not within rounding of the maximum.
    r = ratios.front_ratios(PATHS.path, F, s, n)
    top2 = np.sort(r, axis=1)[:, -2:] if r.shape[1] > 1 else np.hstack((r, r))
    clear = top2[:, 1] - top2[:, 0] > 1e-12
    np.testing.assert_array_equal(arg_np[clear], arg[clear])
