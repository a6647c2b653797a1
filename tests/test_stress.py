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
    # a reference without an answer (NaN margin, a failed MAXDET) is counted, not taken as agreement
    assert counts["unclear"] <= 0.1 * sum(counts.values()), counts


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
    # cases dropped because the reference capacity failed (NaN) are counted: at most one of six
    assert sum(outcomes.values()) >= 2 * 6 - 2, outcomes


def test_a_nan_reference_is_unclear_not_agreement(solvers):
    """judge must not count a reference that gave no answer (NaN margin) as agreeing."""
    from types import SimpleNamespace

    from handgrasp import ForceClosureProblem

    native, _ = solvers
    rng = np.random.default_rng(5)
    case = next(iter(FAMILIES["contacts"](rng, 1)))
    yes = native.force_closure(ForceClosureProblem(case.grasp)).has_force_closure
    nan_reference = SimpleNamespace(
        force_closure=lambda p: SimpleNamespace(has_force_closure=yes, margin=np.nan, status="error"),
        existence=lambda p: SimpleNamespace(feasible=False, margin=np.nan, status="error"),
    )
    verdicts = judge(case, native, nan_reference)
    closure = next(v for v in verdicts if v.question == "closure")
    assert closure.outcome == "unclear" and "nan" in closure.detail
