"""Tests for coilpath.studies.turn_clearance: the clearance through the turn and the entry-radius study."""

from types import SimpleNamespace

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.studies.turn_clearance import entry_radius_study, turn_clearance
from coilpath.turn.geometry import minimum_turn_radius, s_curve


def test_default_traversal_is_collision_free():
    c = turn_clearance()
    assert c.collision_free and c.min_clearance_m > 0.0
    assert c.min_speed_ratio > 0.0
    assert c.window_m[0] < 0.0 < c.turn.length < c.window_m[1]


def _stub_clearance(state, formation):
    # A V-shaped clearance with its minimum, 1 m, when the lead is at s = 20.3 m (off the scan grid).
    v = 1.0 + 0.01 * np.abs(state.s[:, 0] - 20.3)
    return SimpleNamespace(value=v, pair=np.tile([0, 2], (v.size, 1)))


def test_entry_radius_study_logic():
    bound = minimum_turn_radius(1.7, 2.0, 2.86)
    study = entry_radius_study(
        Formation(bench_dragon().bodies[:6]),
        entry_radii=(4.5, 4.3, 4.2),
        clearance_fn=_stub_clearance,
        scan_step=2.0,
    )
    assert [r.entry_radius for r in study.rows] == [4.5, 4.3, 4.2]
    lengths = [r.length for r in study.rows]
    assert lengths == sorted(lengths, reverse=True)  # shorter turn for a smaller entry radius
    assert [r.link_fits for r in study.rows] == [True, True, False]
    assert all(r.inside for r in study.rows)
    assert study.rows[0].min_clearance == pytest.approx(1.0, abs=1e-7)  # the stub's minimum, refined
    assert study.rows[0].at_lead_s == pytest.approx(20.3, abs=1e-5)
    assert study.link_bound == pytest.approx(bound, rel=1e-15)
    assert study.shortest.entry_radius == pytest.approx(bound, rel=1e-15)  # the link bound is active
    assert study.shortest.length == pytest.approx(s_curve(1.7, 4.5, 2.0, bound).length, rel=1e-15)
    assert study.summary()["shortest"]["feasible"]


def test_entry_radii_must_lie_inside_the_turning_circle():
    with pytest.raises(InputError) as err:
        entry_radius_study(entry_radii=(4.6,), clearance_fn=_stub_clearance)
    assert err.value.field == "entry_radius"
    with pytest.raises(InputError) as err:
        entry_radius_study(turn=s_curve(1.7, 4.0, 2.0), entry_radii=(4.2,), clearance_fn=_stub_clearance)
    assert err.value.field == "entry_radius"  # inside R = 4.5 m but not the given turn's R = 4 m
