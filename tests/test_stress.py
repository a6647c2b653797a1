"""Stress sets (issue 7): never a wrong yes/no; an honest status where native cannot decide.

A short run of every family; ``python analysis/stress.py --full`` runs the long one and
reports the counts.
"""

from __future__ import annotations

import collections

import numpy as np
import pytest

from handgrasp import get_solver
from tests.stress_sets import FAMILIES, family_boundary, judge

N_PER_FAMILY = 4


@pytest.fixture(scope="module")
def solvers():
    return get_solver("native"), get_solver("cvxpy", form="soc", tol=1e-10)


@pytest.mark.parametrize("family", sorted(FAMILIES))
def test_no_wrong_answers(solvers, family):
    native, reference = solvers
    rng = np.random.default_rng(sum(map(ord, family)))
    counts: collections.Counter = collections.Counter()
    wrong = []
    for case in FAMILIES[family](rng, N_PER_FAMILY):
        for verdict in judge(case, native, reference):
            counts[verdict.outcome] += 1
            if verdict.outcome == "wrong":
                wrong.append((case.label, verdict))
    assert not wrong, wrong
    assert counts["agree"] >= 0.8 * sum(counts.values()), counts


def test_barely_feasible_and_barely_infeasible_box_bounds(solvers):
    """F = (1 -+ 1e-6) s* d: a relative margin of 1e-6 either way, decided correctly or honestly."""
    native, reference = solvers
    from handgrasp import CapacityProblem

    def capacity(g, d, bounds):
        r = reference.capacity(CapacityProblem(g, bounds, d))
        return r.capacity if r.status == "optimal" else np.nan

    rng = np.random.default_rng(99)
    outcomes: collections.Counter = collections.Counter()
    for case in family_boundary(rng, 6, capacity):
        for verdict in judge(case, native, reference):
            if verdict.question == "existence":
                outcomes[verdict.outcome] += 1
                assert verdict.outcome != "wrong", (case.label, verdict)
    assert sum(outcomes.values()) >= 6
