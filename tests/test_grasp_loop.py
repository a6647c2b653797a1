"""GraspLoop (arrays in, arrays out) gives the answers of the one-call functions on the grasps
that Grasp.from_arrays builds from the same arrays: to the bit, one grasp at a time and in
batches; NaN where the solver does not decide; errors that name the field."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp import (
    Bounds,
    Grasp,
    GraspLoop,
    InvalidInputError,
    check_existence,
    check_force_closure,
    optimize_forces,
    wrench_capacity,
)
from handgrasp.files.examples import example_grasp_path
from handgrasp.files.grasp_file import load_grasp_file


def box_grasp():
    spec = load_grasp_file(example_grasp_path("four_finger_box"))
    g = spec.grasp
    P = np.array([c.position for c in g.contacts])
    N = np.array([c.normal for c in g.contacts])
    return g, P, N, np.asarray(spec.wrench, dtype=float), spec.bounds


def moved(P, N, count, seed=0):
    rng = np.random.default_rng(seed)
    return P + rng.normal(size=(count,) + P.shape) * 2e-3, N + rng.normal(size=(count,) + N.shape) * 5e-2


@pytest.mark.parametrize("models", [("pcwf",) * 4, ("sfce", "pcwf", "sfce", "sfcl")])
def test_loop_equals_the_one_call_functions_to_the_bit(models):
    _, P, N, F, B = box_grasp()
    mu_t = None if set(models) == {"pcwf"} else 0.01
    loop = GraspLoop(models, 0.5, mu_t, bounds=B)
    PB, NB = moved(P, N, 6)
    d = np.array([0, 0, -1.0, 0, 0, 0])
    fc, ex, cap = loop.force_closure(PB, NB), loop.existence(PB, NB, F), loop.capacity(PB, NB, d)
    forces = loop.optimal_forces(PB, NB, F)
    assert fc.shape == ex.shape == cap.shape == (6,) and forces.shape == (6, loop.m)
    for i in range(6):
        g = Grasp.from_arrays(PB[i], NB[i], models, 0.5, mu_t)
        assert loop.grasp(PB[i], NB[i]).G.tobytes() == g.G.tobytes()
        assert loop.force_closure(PB[i], NB[i]) == fc[i] == check_force_closure(g).margin
        assert loop.existence(PB[i], NB[i], F) == ex[i] == check_existence(g, F, B).margin
        assert loop.capacity(PB[i], NB[i], d) == cap[i] == wrench_capacity(g, d, B).capacity
        r = optimize_forces(g, F, B)
        assert r.status == "optimal"
        assert np.array_equal(loop.optimal_forces(PB[i], NB[i], F, warm_start=False), r.force)
        assert np.array_equal(forces[i], r.force)


def test_warm_started_forces_are_the_same_optimum():
    """A warm start (the last call's answer) changes the path, not the optimum: the forces
    agree with a cold solve to 1e-6 of the force scale over a drifting control loop."""
    _, P, N, F, B = box_grasp()
    loop = GraspLoop(("pcwf",) * 4, 0.5, bounds=B)
    rng = np.random.default_rng(3)
    for _ in range(20):
        P = P + rng.normal(size=P.shape) * 2e-5
        N = N + rng.normal(size=N.shape) * 2e-4
        x = loop.optimal_forces(P, N, F, warm_start=True)
        cold = optimize_forces(Grasp.from_arrays(P, N, loop.models, 0.5), F, B)
        assert np.abs(x - cold.force).max() <= 1e-6 * np.abs(cold.force).max()


def test_per_grasp_wrenches_and_bounds():
    g, P, N, F, B = box_grasp()
    loop = GraspLoop(g.models, 0.5)
    PB, NB = moved(P, N, 3, seed=1)
    W = np.array([F, 2 * F, 40 * F])
    tight = [B, B, Bounds(-1.0, 1.0)]
    ex = loop.existence(PB, NB, W, bounds=tight)
    for i in range(3):
        gi = Grasp.from_arrays(PB[i], NB[i], g.models, 0.5)
        assert ex[i] == check_existence(gi, W[i], tight[i]).margin
    assert ex[2] < 0  # forty times the wrench under a 1 N box: no force
    assert loop.last_results[2].status == "infeasible" and loop.last_results[2].certificate is not None
    assert np.all(np.isnan(loop.optimal_forces(PB, NB, W, bounds=tight)[2]))


def test_undecided_answers_are_nan():
    g, P, N, F, B = box_grasp()
    loop = GraspLoop(g.models, 0.5, bounds=B, solver="native", max_iter=1)
    assert np.isnan(loop.force_closure(P, N))
    assert loop.last_results[0].status == "max_iterations"


def test_errors_name_the_field():
    g, P, N, F, B = box_grasp()
    with pytest.raises(InvalidInputError, match="positions"):
        GraspLoop(g.models).force_closure(P[:3], N[:3])
    with pytest.raises(InvalidInputError, match="normals"):
        GraspLoop(g.models).force_closure(P, np.vstack([N[:3], np.zeros(3)]))
    with pytest.raises(InvalidInputError, match="normals"):
        GraspLoop(g.models).force_closure(P, np.full_like(N, np.nan))
    with pytest.raises(InvalidInputError, match=r"contacts\[1\].mu"):
        GraspLoop(g.models, [0.5, -1.0, 0.5, 0.5])
    with pytest.raises(InvalidInputError, match="mu_t"):
        GraspLoop(("sfce",), 0.5)
    with pytest.raises(InvalidInputError, match="model"):
        GraspLoop(("pcwf", "hard"))
    with pytest.raises(InvalidInputError, match="wrench"):
        GraspLoop(g.models).existence(P, N, F[:5])
    with pytest.raises(InvalidInputError, match="bounds"):
        GraspLoop(g.models).existence(*moved(P, N, 2), F, bounds=[B])


def test_batches_on_arrays_give_the_results_of_the_one_call_function():
    """A batch of force-closure questions goes through stacked arrays (no Grasp objects) and
    comes back with the one-call function's results: the same margins, internal forces, ranks
    and verdicts, to the bit; a layout that path does not answer (two pinching contacts: a
    null space of one dimension) goes the general way with the same outcome."""
    from handgrasp.solvers.native.arrays import force_closure_arrays

    _, P, N, _, _ = box_grasp()
    for models in (("pcwf",) * 4, ("sfce", "pcwf", "sfce", "sfcl")):
        mu_t = None if set(models) == {"pcwf"} else 0.01
        loop = GraspLoop(models, 0.5, mu_t)
        PB, NB = moved(P, N, 12, seed=4)
        NB[3, :2] = -NB[3, :2]  # two contacts pushing the wrong way: no force closure
        margins = loop.force_closure(PB, NB)
        direct = force_closure_arrays(PB, NB, loop.layout, loop.mu, loop.mu_t, 1e-9, 100)
        assert direct.answered.sum() >= 11  # the arrays path answered (nearly) all of them
        for i, r in enumerate(loop.last_results):
            ref = check_force_closure(Grasp.from_arrays(PB[i], NB[i], models, 0.5, mu_t))
            assert margins[i] == r.margin == ref.margin
            assert (r.status, r.rank, r.has_force_closure, r.iterations) == (
                ref.status,
                ref.rank,
                ref.has_force_closure,
                ref.iterations,
            )
            assert np.array_equal(r.internal_force, ref.internal_force)
        assert not loop.last_results[3].has_force_closure
    pinch = GraspLoop(("pcwf", "pcwf"), 0.5)
    P2 = np.array([[[0.05, 0, 0], [-0.05, 0, 0]]] * 3) + np.arange(3)[:, None, None] * 1e-3
    N2 = np.array([[[-1.0, 0, 0], [1.0, 0, 0]]] * 3)
    out = force_closure_arrays(P2, N2, pinch.layout, pinch.mu, pinch.mu_t, 1e-9, 100)
    assert not out.answered.any()
    got = pinch.force_closure(P2, N2)
    for i in range(3):
        ref = check_force_closure(Grasp.from_arrays(P2[i], N2[i], ("pcwf", "pcwf"), 0.5))
        assert (got[i] == ref.margin) or (np.isnan(got[i]) and ref.status != "optimal")
        assert pinch.last_results[i].status == ref.status and not ref.has_force_closure


def test_existence_batches_on_arrays_give_the_results_of_the_one_call_function():
    """Existence batches on arrays answer their "yes" questions there and pass the "no"s (with
    their certificates) to the general path: every result equals the one-call function's, to
    the bit."""
    _, P, N, F, B = box_grasp()
    loop = GraspLoop(("pcwf",) * 4, 0.5, bounds=B)
    PB, NB = moved(P, N, 10, seed=6)
    W = np.array([F * s for s in (1.0, 0.5, 3.0, 40.0, 1.0, 60.0, 0.2, 1.0, 2.0, 1.0)])
    margins = loop.existence(PB, NB, W)
    statuses = set()
    for i, r in enumerate(loop.last_results):
        ref = check_existence(Grasp.from_arrays(PB[i], NB[i], loop.models, 0.5), W[i], B)
        assert margins[i] == r.margin == ref.margin
        assert (r.status, r.feasible, r.iterations) == (ref.status, ref.feasible, ref.iterations)
        assert (r.force is None) == (ref.force is None) and (r.certificate is None) == (ref.certificate is None)
        if ref.force is not None:
            assert np.array_equal(r.force, ref.force)
        statuses.add(r.status)
    assert statuses == {"optimal", "infeasible"}  # both ways were taken


def test_capacity_and_maxdet_batches_on_arrays_give_the_results_of_the_one_call_functions():
    """Capacity and MAXDET batches on arrays (no Grasp objects) answer where the primal-dual
    method does and pass the rest (an infeasible grasp, a direction outside range(G), a wrench
    the bounds cannot hold) to the general path: every result equals the one-call function's,
    to the bit."""
    from handgrasp.solvers.native import arrays

    _, P, N, F, B = box_grasp()
    loop = GraspLoop(("pcwf",) * 4, 0.5, bounds=B)
    PB, NB = moved(P, N, 10, seed=8)
    d = np.array([0, 0, -1.0, 0, 0, 0])
    base = np.array([F * s for s in (0.0, 0.5, 1.0, 0.0, 0.0, 0.0, 80.0, 0.0, 0.2, 0.0)])
    base[4] = [200.0, 0, 0, 0, 0, 0]  # a push the force box cannot hold: capacity -inf
    calls = []
    real = arrays.capacity_factored
    arrays.capacity_factored = lambda f, *a: calls.append(f.G.shape[0]) or real(f, *a)
    try:
        caps = loop.capacity(PB, NB, d, base)
    finally:
        arrays.capacity_factored = real
    assert calls[0] == 10  # the arrays path ran on the batch
    statuses = set()
    for i, r in enumerate(loop.last_results):
        ref = wrench_capacity(Grasp.from_arrays(PB[i], NB[i], loop.models, 0.5), d, B, base[i])
        assert (r.status, r.iterations) == (ref.status, ref.iterations)
        assert caps[i] == r.capacity == ref.capacity or (
            np.isnan(caps[i]) and ref.status not in ("optimal", "infeasible", "unbounded")
        )
        assert (r.force is None) == (ref.force is None)
        if ref.force is not None:
            assert np.array_equal(r.force, ref.force)
        statuses.add(r.status)
    assert "optimal" in statuses and len(statuses) > 1
    W = np.array([F * s for s in (1.0, 0.5, 3.0, 1.0, 1.0, 60.0, 0.2, 1.0, 2.0, 1.0)])
    W[4] = [0, 0, 0, 0, 0, 5.0]  # a twist the force box cannot hold: no MAXDET force
    real_maxdet = arrays.maxdet_factored
    arrays.maxdet_factored = lambda f, *a: calls.append(-f.G.shape[0]) or real_maxdet(f, *a)
    try:
        forces = loop.optimal_forces(PB, NB, W)
    finally:
        arrays.maxdet_factored = real_maxdet
    assert calls[-1] == -10  # the arrays path ran on the batch
    statuses = set()
    for i, r in enumerate(loop.last_results):
        ref = optimize_forces(Grasp.from_arrays(PB[i], NB[i], loop.models, 0.5), W[i], B)
        assert (r.status, r.iterations) == (ref.status, ref.iterations)
        if ref.status == "optimal":
            assert r.objective == ref.objective and np.array_equal(forces[i], ref.force)
        else:
            assert np.isnan(forces[i]).all()
        statuses.add(r.status)
    assert "optimal" in statuses and len(statuses) > 1
