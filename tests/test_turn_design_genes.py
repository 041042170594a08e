"""Tests for coilpath.turn.design.genes: the gene space, decoding, the S-curve as genes."""

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilpath.errors import InputError
from coilpath.turn.design.genes import (
    GENE_LOWER,
    GENE_NAMES,
    GENE_UPPER,
    Design,
    decode,
    s_curve_design,
    s_curve_genes,
)
from coilpath.turn.geometry import s_curve

PITCH, R = 1.7, 4.5
REF_LENGTH = 13.621245


def _angle(a, b):
    return abs(math.atan2(a[0] * b[1] - a[1] * b[0], a[0] * b[0] + a[1] * b[1]))


genes_strategy = st.lists(st.floats(0.0, 1.0), min_size=10, max_size=10).map(
    lambda u: GENE_LOWER + np.array(u) * (GENE_UPPER - GENE_LOWER)
)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(genes_strategy)
def test_decode_always_tangent_to_both_spirals(genes):
    d = decode(genes, pitch=PITCH, turn_radius=R)
    P, T = np.array(d.entry), np.array(d.tangent)
    # Ends: P and -P, tangent T at both (the travel tangent of both spirals there).
    assert np.allclose(d.turn.point(0.0), P, atol=1e-9)
    assert np.allclose(d.turn.point(d.length), -P, atol=1e-9)
    assert _angle(d.turn.tangent(0.0), T) < 1e-9
    assert _angle(d.turn.tangent(d.length), T) < 1e-9
    # The whole path (spirals + curve) is G1: CompositePath checks every joint at 1e-9.
    path = d.path(5.0, 5.0)
    sp_in, sp_out = path.segments[0], path.segments[-1]
    assert np.allclose(sp_in.end, P, atol=1e-9) and np.allclose(sp_out.start, -P, atol=1e-9)
    assert _angle(sp_in.end_tangent(), T) < 1e-9 and _angle(sp_out.start_tangent(), T) < 1e-9
    segs = path.segments
    for a, b in itertools.pairwise(segs):  # G1 at every joint
        assert np.allclose(a.end, b.start, atol=1e-9)
        assert _angle(a.end_tangent(), b.start_tangent()) < 1e-9
    # Entry radius and length are consistent.
    assert math.isclose(d.entry_radius, genes[0] * R, rel_tol=1e-12)
    assert d.length > 2 * d.entry_radius * 0.999  # no shorter than the chord P -> -P


def test_s_curve_is_representable():
    d = s_curve_design()
    assert d.length == pytest.approx(REF_LENGTH, abs=1e-6)
    assert d.max_radius == pytest.approx(R, abs=1e-9)
    g = s_curve_genes()
    assert np.all(g >= GENE_LOWER) and np.all(g <= GENE_UPPER)
    # Arc radii are r1 (three arcs) and r2 (three arcs).
    radii = sorted(round(s.radius, 6) for s in d.segments)
    assert radii == [1.502709] * 3 + [3.005418] * 3


def test_gene_bounds_named_in_error():
    g = s_curve_genes()
    for i in (0, 3, 9):
        bad = g.copy()
        bad[i] = GENE_UPPER[i] + 0.1
        with pytest.raises(InputError, match=GENE_NAMES[i]):
            decode(bad)
    with pytest.raises(InputError, match="genes"):
        decode(g[:9])
    bad = g.copy()
    bad[1] = np.nan
    with pytest.raises(InputError, match="via1_radius_fraction"):
        decode(bad)


def test_design_is_a_turn_curve():
    d = s_curve_design()
    assert isinstance(d, Design) and d.s_exit == d.length
    path = d.path(10.0, 20.0)
    assert path.s_min == pytest.approx(-10.0, abs=1e-9) and path.s_max == pytest.approx(d.length + 20.0, abs=1e-9)
    # The decoded S-curve is the S-curve: the same points along the turn.
    turn = s_curve(PITCH, R)
    s = np.linspace(0.0, d.length, 101)
    np.testing.assert_allclose(d.turn.point(s), turn.path(5.0, 5.0).point(s), rtol=0, atol=1e-9)
    assert d.polyline(50).shape == (50, 2)
    with pytest.raises(InputError) as err:
        d.path(0.0, 5.0)
    assert err.value.field == "before"
