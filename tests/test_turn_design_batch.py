"""Tests for coilpath.turn.design._batch_kernel and .verifiers: the compiled batch equals the per-design path.

The batch keeps the Python and numpy code's operations in their order, so every number a
chunk gives the GA (objectives, constraints, info) is the same bit for bit as one
``decode`` and ``fast_evaluate`` per design, whatever the chunking or the number of threads.
"""

import dataclasses
import json
import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from coilpath.formation import Formation
from coilpath.paths import spiral_arc_length_inverse
from coilpath.turn.design import _batch_kernel as bk
from coilpath.turn.design import genes as genes_module
from coilpath.turn.design.constraints import DesignConstraints
from coilpath.turn.design.fast import FastModel, evaluate_chunk, make_context
from coilpath.turn.design.genes import GENE_LOWER, GENE_UPPER, decode, s_curve_genes
from coilpath.turn.design.operators import initial_population
from coilpath.turn.design.verifiers import Verifiers, fork_safe

pytestmark = pytest.mark.skipif(not bk.AVAILABLE, reason="numba is not installed: no compiled batch")

_SPAN = GENE_UPPER - GENE_LOWER


@pytest.fixture(scope="module")
def ctx():
    return make_context()


def _designs(n: int, seed: int) -> np.ndarray:
    """GA-like designs (S-curves perturbed by 1.5 % of the ranges: most simulated) and random ones (most screened)."""
    rng = np.random.default_rng(seed)
    near = np.clip(s_curve_genes() + 0.015 * _SPAN * rng.standard_normal((n, _SPAN.size)), GENE_LOWER, GENE_UPPER)
    return np.vstack((near, initial_population(n, seed=seed)))


def _same(a, b) -> None:
    for name in ("F", "G", "info"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)  # NaN equal to NaN


def test_the_batch_equals_one_design_at_a_time_bit_for_bit(ctx):
    X = _designs(40, seed=11)
    batch, single = evaluate_chunk(X, ctx), evaluate_chunk(X, ctx, batch=False)
    _same(batch, single)
    info = batch.info
    assert np.isfinite(info[:, 3]).sum() >= 25  # the comparison covers simulated designs (a clearance),
    assert (np.isinf(info[:, 2]) & (batch.G[:, 0] > 0)).sum() >= 10  # screened ones
    assert (batch.G[:, 1] == 1e3).sum() >= 10  # and chains that cannot follow the curve


@pytest.mark.parametrize("objective", ["speed", "pareto"])
def test_the_batch_equals_one_design_at_a_time_for_every_objective_and_the_turn_radius_limit(objective):
    ctx = make_context(constraints=DesignConstraints(min_turn_radius=1.2, lead_speed=1.1), objective=objective)
    X = _designs(15, seed=12)
    _same(evaluate_chunk(X, ctx), evaluate_chunk(X, ctx, batch=False))


def test_the_batch_equals_one_design_at_a_time_without_screening():
    # Designs outside the circle are simulated too: some cannot be followed (the broken constraints).
    ctx = make_context(model=FastModel(screen=False))
    X = _designs(15, seed=13)
    batch = evaluate_chunk(X, ctx)
    _same(batch, evaluate_chunk(X, ctx, batch=False))
    assert (batch.G[:, 1] == 1e3).sum() >= 5 and np.isfinite(batch.info[:, 3]).sum() >= 5


def test_chunks_and_threads_do_not_change_a_bit(ctx):
    import numba

    X = _designs(12, seed=14)
    whole = evaluate_chunk(X, ctx)
    parts = [evaluate_chunk(X[i : i + 5], ctx) for i in range(0, len(X), 5)]
    for name in ("F", "G", "info"):
        np.testing.assert_array_equal(getattr(whole, name), np.vstack([getattr(p, name) for p in parts]))
    threads = numba.get_num_threads()
    try:
        numba.set_num_threads(1)
        one = evaluate_chunk(X, ctx)
    finally:
        numba.set_num_threads(threads)
    _same(whole, one)


def test_genes_out_of_bounds_raise_the_decoders_error(ctx):
    X = np.vstack((s_curve_genes(), GENE_UPPER + 1.0))
    with pytest.raises(Exception, match=r"genes\[0\] \(entry_radius_fraction\)"):
        evaluate_chunk(X, ctx)


def test_contexts_the_batch_does_not_cover_take_the_per_design_path():
    ctx = make_context(constraints=DesignConstraints(max_lateral_accel=1.0), objective="speed")
    X = _designs(3, seed=15)
    _same(evaluate_chunk(X, ctx), evaluate_chunk(X, ctx, batch=False))
    assert evaluate_chunk(X, dataclasses.replace(ctx, compiled=False)).F.shape == (6, 1)


def test_the_constants_are_the_decoders():
    assert (bk._SWEEP_MIN, bk._LEG_MIN, bk._NUDGES) == (
        genes_module._SWEEP_MIN,
        genes_module._LEG_MIN,
        genes_module._NUDGES,
    )


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(0.0, 1.0), min_size=10, max_size=10), st.floats(0.0, 1.0))
def test_decode_batch_is_decode_bit_for_bit_anywhere_in_the_box(u, spread):
    g = GENE_LOWER + np.asarray(u) * _SPAN
    x = np.clip(s_curve_genes() + spread * (g - s_curve_genes()), GENE_LOWER, GENE_UPPER)
    d = decode(x)
    status, arcs, na, nv, length, rmax, theta, _ = bk.decode_batch(x[None], 1.7, 4.5, math.inf)
    assert status[0] == 0 and na[0] == len(d.segments) and nv[0] == d.n_via
    ref = [[s.center[0], s.center[1], s.radius, s.start_angle, s.sweep] for s in d.segments]
    np.testing.assert_array_equal(arcs[0, : na[0]], np.array(ref))
    assert (length[0], rmax[0], theta[0]) == (d.length, d.max_radius, d.theta_entry)


_FLOATS = st.floats(allow_nan=False, allow_infinity=False, min_value=-1e300, max_value=1e300)


@settings(max_examples=300, deadline=None)
@given(_FLOATS, _FLOATS)
def test_the_ports_of_pythons_float_functions_are_exact(x, y):
    assert bk._py_hypot(x, y) == math.hypot(x, y)  # CPython's own correctly rounded norm, not libm's
    assert bk._dot(x * 1e-160, y * 1e-160, y * 1e-160, x * 1e-160) == float(
        np.array([x * 1e-160, y * 1e-160]) @ np.array([y * 1e-160, x * 1e-160])
    )
    if y != 0.0:
        assert bk._py_mod(x, abs(y)) == x % abs(y)
        assert bk._abs_remainder(x, abs(y)) == abs(math.remainder(x, abs(y)))


def test_the_hypot_port_on_subnormals_zeros_and_infinities():
    for x, y in ((5e-324, 3e-320), (0.0, -0.0), (0.0, 2e-310), (math.inf, 1.0), (-3.0, 4.0)):
        assert bk._py_hypot(x, y) == math.hypot(x, y)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(0.0, 5e3), min_size=1, max_size=12), st.integers(1, 4))
def test_spiral_angles_stop_each_group_as_one_call_would(s, n_groups):
    s = np.asarray(s)
    group = np.arange(s.size) % n_groups
    b = 1.7 / (2.0 * math.pi)
    got = bk.spiral_angles(s, group, n_groups, b)
    for g in range(n_groups):
        if (group == g).any():
            np.testing.assert_array_equal(got[group == g], spiral_arc_length_inverse(s[group == g], b))


def test_fork_safe_is_false_once_the_compiled_threads_run(ctx):
    evaluate_chunk(s_curve_genes()[None], ctx)  # the batch's prange has started numba's thread pool
    assert fork_safe() is False
    with Verifiers(Formation.uniform(6, 2.2, 0.3, 0.275), None, 0.5, n_procs=2) as v:
        assert not v.forked  # the verifications then run here, when asked for


_CHILD = """
import json, sys
from coilpath.formation import Formation
from coilpath.turn.design.ga import design_turnaround
from coilpath.turn.design.verifiers import Verifiers
f = Formation.uniform(10, 2.2, 0.3, 0.275)
with Verifiers(f, None, 0.5, n_procs=2) as v:
    forked = v.forked
r = design_turnaround(f, population=6, generations=2, seed=1, n_verify=2, scan_step=0.5)
print(json.dumps({"forked": forked, "summary": r.summary()}))
"""


def test_forked_verifications_give_the_same_design_as_in_process():
    # A fresh process forks its verifiers (no compiled threads yet); this one, whose threads run, does not.
    from coilpath.turn.design.ga import design_turnaround

    out = subprocess.run([sys.executable, "-c", _CHILD], capture_output=True, text=True, timeout=300, check=True)
    child = json.loads(out.stdout.strip().splitlines()[-1])
    assert child["forked"] is (sys.platform.startswith("linux"))
    here = design_turnaround(
        Formation.uniform(10, 2.2, 0.3, 0.275), population=6, generations=2, seed=1, n_verify=2, scan_step=0.5
    )
    assert child["summary"] == json.loads(json.dumps(here.summary()))


def test_a_process_pool_after_the_compiled_threads_run_gives_the_same_design():
    # This process's numba pool runs: design_turnaround's workers are spawned, not forked (no hang).
    from coilpath.turn.design.ga import design_turnaround

    evaluate_chunk(s_curve_genes()[None], make_context())
    assert fork_safe() is False
    f = Formation.uniform(8, 2.2, 0.3, 0.275)
    kw = dict(population=6, generations=2, seed=2, n_verify=1, scan_step=0.5)
    assert design_turnaround(f, workers=2, **kw).summary() == design_turnaround(f, **kw).summary()
