"""Tests for coilpath.turn.design._fast_kernel: the compiled fast evaluation equals the numpy one.

The compiled follower maps, chain, peak refinement and contacts keep the numpy path's
operations in their order, so every number of a design's fast evaluation agrees to
rounding (in practice bit for bit) and the GA's trajectory for a seed is unchanged.
"""

import dataclasses
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilpath.formation import Body, Formation
from coilpath.turn.design import _fast_kernel
from coilpath.turn.design.constraints import DesignConstraints
from coilpath.turn.design.fast import FastModel, evaluate_chunk, fast_evaluate, make_context
from coilpath.turn.design.ga import design_turnaround
from coilpath.turn.design.genes import GENE_LOWER, GENE_UPPER, decode, s_curve_genes
from coilpath.turn.design.operators import initial_population

pytestmark = pytest.mark.skipif(not _fast_kernel.AVAILABLE, reason="numba is not installed: nothing compiled")

_FIELDS = ("length", "max_radius", "peak_ratio", "peak_lead_s", "min_clearance", "min_link_ratio", "lateral", "yaw")
_FIELDS += ("min_path_radius", "peak_bound")


@pytest.fixture(scope="module")
def ctx():
    return make_context()


def _designs(n: int, seed: int) -> np.ndarray:
    """GA-like designs: S-curves perturbed by 2 % of the gene ranges (most are simulated), and random ones."""
    rng = np.random.default_rng(seed)
    span = GENE_UPPER - GENE_LOWER
    near = np.clip(s_curve_genes() + 0.02 * span * rng.standard_normal((n, span.size)), GENE_LOWER, GENE_UPPER)
    return np.vstack((near, initial_population(n, seed=seed)))


def _assert_same(a, b) -> None:
    assert a.simulated == b.simulated and a.peak_handle == b.peak_handle
    for name in _FIELDS:
        x, y = getattr(a, name), getattr(b, name)
        if math.isnan(x) or math.isinf(x):
            assert math.isnan(y) if math.isnan(x) else x == y, name
        else:
            assert y == pytest.approx(x, rel=1e-12, abs=1e-12), name


def test_compiled_equals_numpy_on_designs_the_ga_meets(ctx):
    X = _designs(12, seed=4)
    simulated = 0
    for x in X:
        d = decode(x, pitch=ctx.pitch, turn_radius=ctx.turn_radius)
        a, b = fast_evaluate(d, ctx, compiled=False), fast_evaluate(d, ctx, compiled=True)
        _assert_same(a, b)
        simulated += a.simulated
    assert simulated >= 6  # the comparison covers the follower maps, the chain, the peak and the contacts
    # The chunk results (objectives, constraints, info) the GA ranks by.
    slow = evaluate_chunk(X, dataclasses.replace(ctx, compiled=False))
    fast = evaluate_chunk(X, ctx)
    for p, q in ((slow.F, fast.F), (slow.G, fast.G), (slow.info, fast.info)):
        np.testing.assert_allclose(q, p, rtol=1e-12, atol=1e-12)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(st.lists(st.floats(0.0, 1.0), min_size=10, max_size=10), st.floats(0.0, 0.08))
def test_compiled_equals_numpy_anywhere_in_the_gene_space(ctx, u, spread):
    # A point of the box pulled towards the S-curve by `spread` (0: the S-curve itself).
    g = GENE_LOWER + np.asarray(u) * (GENE_UPPER - GENE_LOWER)
    x = np.clip(s_curve_genes() + spread / 0.08 * (g - s_curve_genes()), GENE_LOWER, GENE_UPPER)
    d = decode(x, pitch=ctx.pitch, turn_radius=ctx.turn_radius)
    _assert_same(fast_evaluate(d, ctx, compiled=False), fast_evaluate(d, ctx, compiled=True))


def test_compiled_equals_numpy_under_limits_and_probability():
    # The agility envelope and the probability bound read the compiled chain's arrays.
    c = DesignConstraints(lead_speed=1.0, max_lateral_accel=1.0, max_yaw_rate=1.5, sigma=0.05, p_max=1e-3)
    ctx = make_context(constraints=c, objective="speed")
    simulated = 0
    for x in (s_curve_genes(), s_curve_genes(ratio=1.5), s_curve_genes(ratio=2.5, entry_radius=4.4)):
        d = decode(x, pitch=ctx.pitch, turn_radius=ctx.turn_radius)
        a, b = fast_evaluate(d, ctx, compiled=False), fast_evaluate(d, ctx, compiled=True)
        _assert_same(a, b)
        simulated += a.simulated and math.isfinite(b.lateral) and math.isfinite(b.peak_bound)
    assert simulated >= 2


def test_the_ga_follows_the_same_trajectory_compiled_or_not():
    # A short echelon keeps the exact verification cheap; the GA's every ranking goes through the fast model.
    head = Formation([Body(3.41, 0.3, 0.275)] + [Body(2.2, 0.3, 0.275)] * 9)
    kw = dict(population=10, generations=3, seed=3, n_verify=1, scan_step=0.5)
    a = design_turnaround(head, model=FastModel(compiled=False), **kw)
    b = design_turnaround(head, model=FastModel(compiled=True), **kw)
    assert a.summary() == b.summary()
    assert np.array_equal(np.asarray(a.generation_best), np.asarray(b.generation_best))
    assert a.history_best == b.history_best and a.n_evaluations == b.n_evaluations == 30


def test_the_model_switch_is_a_bool_carried_by_the_context():
    assert FastModel().compiled is True and FastModel(compiled=0).compiled is False
    assert make_context(model=FastModel(compiled=False)).compiled is False
