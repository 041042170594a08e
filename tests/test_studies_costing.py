"""Tests of the cost twins (coilpath.budget.same_parameters): every cost takes exactly its study's parameters."""

from __future__ import annotations

import inspect

import pytest

from coilpath import studies as S
from coilpath.budget import arguments, same_parameters

PAIRS = [(getattr(S, n[: -len("_cost")]), getattr(S, n)) for n in S.__all__ if n.endswith("_cost")]


def test_there_is_a_cost_function_for_every_study_with_one():
    names = {study.__name__ for study, _ in PAIRS}
    assert {"trajectory", "first_contact", "min_pitch", "collision_probability_peak"} <= names
    assert len(PAIRS) >= 8


@pytest.mark.parametrize(("study", "cost"), PAIRS, ids=[c.__name__ for _, c in PAIRS])
def test_cost_function_has_the_studys_parameters(study, cost):
    ps, pc = inspect.signature(study).parameters, inspect.signature(cost).parameters
    assert list(pc) == list(ps)
    for name in ps:
        assert (pc[name].kind, pc[name].default) == (ps[name].kind, ps[name].default), name
    assert cost.__doc__ and cost.__module__ == study.__module__


def test_a_call_the_study_refuses_is_refused_the_same_way():
    with pytest.raises(TypeError, match="unexpected keyword argument 'pich'"):
        S.first_contact_cost(pich=0.5)
    with pytest.raises(TypeError, match="positional"):
        S.min_pitch_cost(None, 4.5)  # turn_radius is keyword-only, as in min_pitch
    with pytest.raises(TypeError, match="missing"):
        S.collision_probability_peak_cost()


def test_arguments_fill_defaults_in_parameter_order():
    def study(a, b=2, *, c=3):
        """A study."""

    @same_parameters(study)
    def study_cost(*args, **kwargs):
        """Its cost."""
        return arguments(study, args, kwargs)

    assert study_cost(1, c=4) == {"a": 1, "b": 2, "c": 4}
    assert list(study_cost(1)) == ["a", "b", "c"]
    assert str(inspect.signature(study_cost)) == "(a, b=2, *, c=3) -> 'Cost'"
    assert study_cost.__name__ == "study_cost" and study_cost.__doc__ == "Its cost."
