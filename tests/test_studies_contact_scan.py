"""Tests of coilpath.studies.contact_scan: the scan's result does not depend on how it is chunked,
level 0 alone is coarser, an empty window is a result, and its parameters are checked."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.collision import Clearance, pair_separations
from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.kinematics import place_chain
from coilpath.studies.contact_scan import (
    CHUNK_HANDLE_SAMPLES,
    DS_SCAN,
    check_scan,
    chunk_samples,
    contact_scan,
    contact_scans,
    front,
    positions,
)
from coilpath.studies.trajectory import default_spiral_path

F = bench_dragon()
PATH = default_spiral_path(F, 0.55)
T_CONTACT = 412.473838  # the reference first contact (docs/validation.md)


def test_scan_finds_the_reference_contact_whatever_the_chunking():
    a = contact_scan(PATH, F, 1.0, 380.0, 420.0, dt_scan=2.0, rate=0.1)
    b = contact_scan(PATH, F, 1.0, 380.0, 420.0, dt_scan=2.0, rate=0.1, chunk=3)
    assert a.time_s == pytest.approx(T_CONTACT, abs=1e-6) and a.pair == (0, 8) and a.verified
    assert b.time_s == a.time_s and b.pair == a.pair
    # The level-0 grid stops at the end of the chunk holding the contact: the smaller
    # chunks scanned a prefix of the same grid, with the same clearance.
    n = b.t_grid.size
    assert a.t_grid[0] == 380.0 and a.time_s <= b.t_grid[-1] <= a.t_grid[-1]
    np.testing.assert_array_equal(b.t_grid, a.t_grid[:n])
    np.testing.assert_array_equal(b.clearance.value, a.clearance.value[:n])
    assert a.state.xy.shape == (1, F.n_handles, 2) and a.state.t[0] == a.time_s


def test_level_zero_only_reports_the_first_sample_in_contact():
    fine = contact_scan(PATH, F, 1.0, 380.0, 420.0, dt_scan=2.0, rate=0.1)
    coarse = contact_scan(PATH, F, 1.0, 380.0, 420.0, dt_scan=2.0, rate=0.1, levels=0, verify=False)
    assert coarse.time_s in coarse.t_grid
    assert fine.time_s < coarse.time_s <= fine.time_s + 2.0


def test_an_empty_window_is_a_result_with_its_clearance():
    out = contact_scan(PATH, F, 1.0, 0.0, 100.0, dt_scan=2.0, rate=0.1)
    assert out.time_s is None and out.pair is None and out.state is None and out.verified
    assert out.t_grid.tolist() == [2.0 * k for k in range(51)]
    assert out.clearance.value.shape == (51,) and out.clearance.value.min() > 0


def test_front_keeps_the_first_bodies():
    f = Formation.uniform(5, 2.0, 0.3, 0.2)
    assert front(f, 2) == f.sub(0, 2)
    assert front(f, 5) is f and front(f, 99) is f and front(f, 0).n_bodies == 1


def test_check_scan_defaults_and_errors():
    assert check_scan(2.0, None, None) == (2.0, DS_SCAN / 2.0, 0.1)
    assert check_scan(1.0, 0.5, 0.2) == (1.0, 0.5, 0.2)
    for args, field in (((0.0, None, None), "lead_speed"), ((1.0, -1.0, None), "dt_scan")):
        with pytest.raises(InputError, match=field):
            check_scan(*args)
    for rate in (0.0, 101.0, float("nan")):
        with pytest.raises(InputError, match="rate"):
            check_scan(1.0, None, rate)


_DRAGON = bench_dragon()
_PATH = default_spiral_path(_DRAGON, 0.55)
_WHOLE = contact_scan(_PATH, _DRAGON, 1.0, 380.0, 420.0, dt_scan=1.0, rate=0.1)


@settings(max_examples=5, deadline=None)
@given(chunk=st.integers(1, 45))
def test_the_outcome_does_not_depend_on_the_chunks_or_where_they_run(chunk):
    """Chunks of any size, run here one by one or all at once through a map (as on Dask), give the
    level-0 clearance bit for bit and the same first contact (the zoom's brackets follow the chunks)."""
    eager = lambda fn, chunks: [fn(c) for c in chunks]  # noqa: E731  (every chunk computed, then used in order)
    for map_fn in (None, eager):
        out = contact_scan(_PATH, _DRAGON, 1.0, 380.0, 420.0, dt_scan=1.0, rate=0.1, chunk=chunk, map_fn=map_fn)
        n = out.clearance.value.size
        assert 0 < n <= _WHOLE.clearance.value.size
        np.testing.assert_array_equal(out.clearance.value, _WHOLE.clearance.value[:n])
        np.testing.assert_array_equal(out.clearance.pair, _WHOLE.clearance.pair[:n])
        assert out.pair == _WHOLE.pair == (0, 8) and out.verified
        assert out.time_s == pytest.approx(_WHOLE.time_s, abs=1e-9)
    assert contact_scans([{"path": _PATH, "formation": _DRAGON, "lead_speed": 1.0, "t_start": 380.0, "t_end": 420.0,
                           "dt_scan": 1.0, "rate": 0.1, "chunk": chunk}], eager)[0].time_s == out.time_s  # fmt: skip


def test_chunk_samples_bound_the_handle_samples():
    assert chunk_samples(224) == chunk_samples(1024) == 512  # the default run's chunks
    for h in (1025, 10_001, 100_001):
        c = chunk_samples(h)
        assert 16 <= c < 512 and (c * h <= CHUNK_HANDLE_SAMPLES or c == 16)
    assert chunk_samples(10_001, chunk=8) == 8


@pytest.mark.parametrize("vectorised", [True, None])
def test_the_verification_times_placed_one_by_one_are_one_placements(vectorised):
    # The verification places t* and t* ± 1e-6 s each on its own: the state and the verdict of one
    # placement of the three times.
    f = bench_dragon()
    path = default_spiral_path(f, 0.55)
    out = contact_scan(path, f, 1.0, 400.0, 420.0, dt_scan=2.0, rate=0.1, vectorised=vectorised)
    tv = np.array([out.time_s, out.time_s - 1e-6, out.time_s + 1e-6])
    st3 = place_chain(path, f, tv, t=tv, vectorised=vectorised)
    for name in ("t", "s", "xy", "tangent", "speed", "segment"):
        assert getattr(out.state, name).tobytes() == getattr(st3.at(0), name).tobytes(), name
    h = out.clearance.horizon
    cv = Clearance.from_pairs(3, pair_separations(st3.xy, f, h, vectorised=vectorised), h)
    assert out.verified and cv.value[1] > 0 >= cv.value[2]


@settings(max_examples=25, deadline=None)
@given(
    t=st.lists(st.floats(0.0, 440.0), min_size=1, max_size=40),
    n_bodies=st.integers(1, 223),
    vectorised=st.sampled_from([True, None]),
)
def test_the_scans_positions_are_place_chains(t, n_bodies, vectorised):
    f = front(bench_dragon(), n_bodies)
    path, t = default_spiral_path(bench_dragon(), 0.55), np.array(t)
    want = place_chain(path, f, 1.0 * t, lead_speed=1.0, t=t, vectorised=vectorised).xy
    assert positions(path, f, 1.0, t, vectorised).tobytes() == want.tobytes()
