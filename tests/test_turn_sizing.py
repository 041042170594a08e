"""Tests for coilpath.turn.sizing: the traversal's sizes and checks, computed without placing anything."""

import numpy as np
import pytest

from coilpath.errors import InputError
from coilpath.formation import Formation, bench_dragon
from coilpath.turn.geometry import s_curve
from coilpath.turn.sizing import (
    check_path_resolution,
    check_traversal_resolution,
    handles_within,
    traversal_estimate,
)
from coilpath.turn.traversal import traversal

SHORT = Formation(bench_dragon().bodies[:12])


def test_the_estimate_brackets_the_window_from_the_right():
    turn = s_curve(1.7)
    for margin in (2.0, 5.0, 12.0):
        _, s_a, s_b = traversal(turn, SHORT, margin)  # the window, placed
        e_a, e_b = traversal_estimate(SHORT, turn.s_exit, margin)
        assert e_a == s_a and s_b < e_b < s_b + 0.1 * SHORT.total_link_length


def test_handles_within_counts_the_front():
    f = bench_dragon()
    cum = np.concatenate(([0.0], np.cumsum(f.links)))  # links in front of every handle
    for reach in (0.0, 1.0, 2.86, 10.0, 80.0, 1e4):
        expected = min(int(np.sum(cum <= reach)) + 1, f.n_handles)  # those handles and the next
        assert handles_within(f, [reach])[0] == expected, reach


def test_the_resolution_checks_name_the_field_that_makes_the_path_too_long():
    f, turn = Formation.uniform(4, 2.0, 0.3, 0.275), s_curve(1.7)
    check_path_resolution(f, turn, 100.0, "margin", 5.0)  # resolved: no error
    check_traversal_resolution(f, turn, 5.0)
    with pytest.raises(InputError) as err:
        check_path_resolution(f, turn, 1e15, "t_end", 1e15)
    assert err.value.field == "t_end"
    with pytest.raises(InputError) as err:
        check_traversal_resolution(f, turn, 1e15)
    assert err.value.field == "margin"
