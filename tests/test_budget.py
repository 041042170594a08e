"""Tests for coilpath.budget: the worker processes a machine may start (the costs are tested with each study)."""

import os

import pytest

from coilpath.budget import WORKER_BYTES, BudgetError, check_workers, limit, machine_cores
from coilpath.errors import InputError


def test_machine_cores_is_the_affinity():
    assert machine_cores() == len(os.sched_getaffinity(0)) >= 1


def test_worker_counts_up_to_four_per_core_are_accepted():
    top = 4 * machine_cores()
    assert check_workers(1) == 1 and check_workers(top) == top


@pytest.mark.parametrize("bad", [0, -3, 10**5, True, 2.0, "2", None])
def test_other_worker_counts_are_refused_naming_the_field(bad):
    with pytest.raises(InputError) as err:
        check_workers(bad, "--workers")
    assert err.value.field == "--workers"
    assert f"from 1 to {4 * machine_cores()}" in str(err.value)


def test_workers_that_do_not_fit_in_memory_are_refused():
    n = min(2, 4 * machine_cores())
    with limit(max_bytes=(n - 0.5) * WORKER_BYTES), pytest.raises(BudgetError) as err:
        check_workers(n, "n_workers")
    assert err.value.field == "n_workers" and f"{n} worker processes" in str(err.value)
    with limit(max_bytes=n * WORKER_BYTES):
        assert check_workers(n) == n
