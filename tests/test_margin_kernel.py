"""The compiled phase-I path of a single problem (``barrier_kernels.maximize_margin_one``) and
the NumPy loop of ``margins.maximize_margin`` (with the same compiled centering) give the same
runs, bit for bit: closure, existence (with a box and with joint-effort bounds, also stopping at the first
positive margin as the optimization does) and capacity margins."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp import Bounds, check_force_closure
from handgrasp.core.problems import ExistenceProblem, ForceClosureProblem
from handgrasp.solvers.native import NativeSolver
from handgrasp.solvers.native import margins as _margins
from handgrasp.solvers.native.barrier import build_barrier
from handgrasp.solvers.native.constants import PULL
from handgrasp.solvers.native.maxdet import scale_of
from tests.problems import random_grasp, random_interior_force

pytest.importorskip("numba")

MODELS = (("pcwf",), ("sfce",), ("sfcl",), ("pcwf", "sfce", "sfcl"))


def bounds_for(rng, g, kind):
    if kind == "none":
        return Bounds()
    if kind == "box":
        return Bounds(-4.0, 4.0)
    n = 2 * g.k
    return Bounds(
        -6.0, 6.0, rng.normal(size=(g.m, n)) * 0.05, rng.normal(size=n) * 0.02, -np.full(n, 0.3), np.full(n, 0.3)
    )


def barriers(seed):
    """(name, barrier, p, stop_when_positive) of closure, existence and capacity margins."""
    rng = np.random.default_rng(seed)
    k = 2 + seed % 11
    g = random_grasp(rng, k, MODELS[seed % 4])
    out = []
    x0, N, _ = _margins.closure_basis(g)
    bar = build_barrier([g], x0[None], N[None], np.zeros((1, 0, g.m)), np.zeros((1, 0)), margin=True)
    out.append(("closure", bar, N.shape[1], False, False))
    opts = NativeSolver()
    for kind in ("none", "box", "effort"):
        bounds = bounds_for(rng, g, kind)
        F = g.G @ random_interior_force(rng, g, fill=0.3, normal_range=(0.2, 0.6))
        if seed % 3 == 0:
            F = F * 50.0  # beyond the bounds: negative margins
        if not g.in_range(F):
            continue
        prob = ExistenceProblem(g, bounds, F)
        run, scales, X0, Nn, A, b = _margins.existence_phase1(opts, [prob])
        out.append((f"existence {kind}", run.bar, Nn.shape[2], False, True))  # capped: the t <= 1 row
        out.append((f"existence {kind} stop", run.bar, Nn.shape[2], True, True))
        # the capacity's phase I (solver._capacity_group)
        d = np.zeros(6)
        d[seed % 6] = 1.0
        if g.in_range(d):
            A1, b1 = prob.inequalities[:2]
            Xb, Xd = g.particular_force(F), g.particular_force(d)
            sc = scale_of(Xb, Xd, b1)
            Nc = np.concatenate([g.null_space, (Xd / sc)[:, None]], axis=1)
            bar1 = build_barrier(
                [g], (Xb / sc)[None], Nc[None], A1.reshape(1, -1, g.m), (b1 / sc).reshape(1, -1), margin=True, pull=PULL
            )
            out.append((f"capacity {kind}", bar1, Nc.shape[1], True, False))
    return out


@pytest.mark.parametrize("seed", range(36))
def test_compiled_path_equals_the_loop(seed):
    for name, bar, p, stop, capped in barriers(seed):
        a = _margins.maximize_margin(bar, p, stop_when_positive=stop, kernel="numba", capped=capped, primal_dual=False)
        v0 = _margins.initial_margin_point(bar, p)
        b = _margins._maximize_margin_loop(bar, v0, stop, _margins.GAP_TOL, 10.0, 60, "numba", 100, capped)
        assert a.iterations.tolist() == b.iterations.tolist(), name
        assert a.converged.tolist() == b.converged.tolist(), name
        assert a.unbounded.tolist() == b.unbounded.tolist(), name
        assert a.tau.tolist() == b.tau.tolist(), name
        # bit for bit: the predictor step is rounded as NumPy rounds it (``_max_step_numpy_order``);
        # near the precision floor of the last centerings the path is chaotic (a last-bit change
        # of one step length moves iteration counts by 100 on the stress set "boundary")
        assert np.array_equal(a.v, b.v) and np.array_equal(a.t, b.t), name


@pytest.mark.parametrize("seed", range(0, 36, 3))
def test_solver_answers_with_and_without_the_compiled_path(seed, monkeypatch):
    """Closure, existence (its certificates' phase I too: seed % 3 == 0 asks for too much) and
    capacity through the solver, the compiled path switched on and off."""
    from handgrasp.core.problems import CapacityProblem, ForceClosureProblem

    rng = np.random.default_rng(100 + seed)
    g = random_grasp(rng, 2 + seed % 11, MODELS[seed % 4])
    problems = [ForceClosureProblem(g)]
    for kind in ("none", "box", "effort"):
        bounds = bounds_for(rng, g, kind)
        F = 50.0 * g.G @ random_interior_force(rng, g, fill=0.3, normal_range=(0.2, 0.6))
        problems.append(ExistenceProblem(g, bounds, F))
        problems.append(ExistenceProblem(g, bounds, F / 50.0))
        problems.append(CapacityProblem(g, bounds, direction=np.eye(6)[seed % 6]))
    solver = NativeSolver(kernel="numba")
    solve = {
        ForceClosureProblem: solver.force_closure,
        ExistenceProblem: solver.existence,
        CapacityProblem: solver.capacity,
    }
    runs = []
    for compiled in (True, False):
        monkeypatch.setattr(_margins, "COMPILED_PATH", compiled)
        runs.append([solve[type(p)](p) for p in problems])
    for a, b in zip(*runs):
        assert a.status == b.status
        assert a.iterations == b.iterations
        for name in ("margin", "capacity"):
            if hasattr(b, name):
                x, y = getattr(a, name), getattr(b, name)
                same = x == y or (np.isnan(x) and np.isnan(y))
                assert same, (type(b).__name__, name, x, y)


def test_predictor_step_is_rounded_as_numpy_rounds_it():
    from handgrasp.solvers.native import barrier_kernels as _kernels

    rng = np.random.default_rng(5)
    for seed in range(0, 36, 5):
        for name, bar, p, _stop, _capped in barriers(seed):
            for scale in (1e-3, 1.0, 1e3):
                v = _margins.initial_margin_point(bar, p) + 0.01 * rng.normal(size=(1, p + 1))
                dv = scale * rng.normal(size=v.shape)
                a = bar.max_step(v, dv)[0]
                b = _kernels._max_step_numpy_order(
                    bar.s0[0], bar.Sv[0], bar.u0[0], bar.Uv[0], bar.q, bar.r0[0], bar.Rv[0], v[0], dv[0]
                )
                assert a == b or (np.isnan(a) and np.isnan(b)), name


def test_compiled_path_is_used_for_one_problem_only():
    rng = np.random.default_rng(0)
    g = random_grasp(rng, 4)
    x0, N, _ = _margins.closure_basis(g)
    bar = build_barrier(
        [g, g], np.stack([x0, x0]), np.stack([N, N]), np.zeros((2, 0, g.m)), np.zeros((2, 0)), margin=True
    )
    both = _margins.maximize_margin(bar, N.shape[1], kernel="numba")  # a batch: the loop
    one = _margins.maximize_margin(
        build_barrier([g], x0[None], N[None], np.zeros((1, 0, g.m)), np.zeros((1, 0)), margin=True),
        N.shape[1],
        kernel="numba",
    )
    assert both.iterations.tolist() == [one.iterations[0]] * 2
    assert np.abs(both.t - one.t[0]).max() <= 1e-12


@pytest.mark.parametrize("seed", range(0, 36, 2))
def test_the_primal_dual_method_finds_the_paths_margins(seed):
    """The primal-dual method (``pd_kernels``) and the path following are two methods for the
    same margin: their ``t*`` agree to 1e-9 (in scaled units) wherever the primal-dual method
    answers, and it answers every problem here, an existence "no" (``t* < 0``) included."""
    answered = total = 0
    for name, bar, p, _stop, capped in barriers(seed):
        path = _margins.maximize_margin(bar, p, kernel="numba", capped=capped, primal_dual=False)
        v0 = _margins.initial_margin_point(bar, p)
        pd, accepted = _margins._maximize_margin_primal_dual(bar, v0, _margins.GAP_TOL, capped, False, 100)
        if name == "capacity none" and not accepted[0]:
            continue  # the capacity's phase I without bounds, mostly t* = inf: the method diverges
        total += 1
        if accepted[0]:
            answered += 1
            assert pd.t[0] == pytest.approx(path.t[0], abs=1e-9), name
            assert pd.converged[0] and path.converged[0], name
    assert answered == total


def test_without_margin_equals_the_barrier_built_without_it():
    """The capacity's phase II barrier is phase I's without the margin column
    (``barrier.without_margin``): the same arrays, to the bit, as building it afresh."""
    from handgrasp.solvers.native.barrier import without_margin

    rng = np.random.default_rng(5)
    for seed in range(20):
        g = random_grasp(rng, 2 + seed % 5, MODELS[seed % 4])
        B, p, nl = 3, 1 + seed % 6, seed % 8
        X0, N = rng.normal(size=(B, g.m)), rng.normal(size=(B, g.m, p))
        A, b = rng.normal(size=(B, nl, g.m)), rng.normal(size=(B, nl))
        made = build_barrier([g] * B, X0, N, A, b, margin=False, pull=PULL)
        derived = without_margin(build_barrier([g] * B, X0, N, A, b, margin=True, pull=PULL))
        for name in ("s0", "Sv", "u0", "Uv", "q", "r0", "Rv", "c0"):
            assert np.array_equal(getattr(made, name), getattr(derived, name)), name
        assert made.pull == derived.pull


@pytest.mark.parametrize("seed", range(12))
def test_compiled_existence_start_equals_numpy(seed):
    """A single existence problem's barrier offsets and starting point, compiled
    (``barrier_kernels.existence_start_one``), equal the NumPy lines they replace, to the bit."""
    from handgrasp.solvers.native import barrier_kernels as _kernels

    rng = np.random.default_rng(100 + seed)
    g = random_grasp(rng, 2 + seed % 11, MODELS[seed % 4])
    for kind in ("none", "box", "effort"):
        F = g.G @ random_interior_force(rng, g) * (50.0 if seed % 3 == 0 else 1.0)
        prob = ExistenceProblem(g, bounds_for(rng, g, kind), F)
        C, D, _, N, _, _, _ = _margins._existence_fixed(g)
        A0, b0, _ = prob.inequalities
        A, _ = _margins._existence_rows(g, _margins._existence_fixed(g), A0)
        x0 = g.particular_force(F)
        scale = scale_of(x0, b0)
        X0, b = (x0 / scale)[None], (b0 / scale).reshape(1, -1)
        s0, u0, r0, v = _kernels.existence_start_one(C[0], D[0], A[0], X0[0], b[0], 1.0 / scale, N.shape[2])
        assert np.array_equal(s0, np.einsum("bjm,bm->bj", C, X0))
        assert np.array_equal(u0, np.einsum("bjam,bm->bja", D, X0))
        r0_numpy = np.concatenate([b - np.einsum("bkm,bm->bk", A, X0), np.array([[1.0 / scale]])], axis=1)
        assert np.array_equal(r0, r0_numpy)
        bar = build_barrier([g], X0, N, A[:, :, :], b, margin=True, t_cap=np.array([1.0 / scale]), pull=PULL)
        assert np.array_equal(v, _margins.initial_margin_point(bar, N.shape[2]))


@pytest.mark.parametrize("seed", range(12))
def test_compiled_closure_setup_agrees_with_numpy(seed):
    """The compiled closure set-up (``setup_kernels``: basis, barrier, starting point) and the
    NumPy one (stacked bases, ``build_barrier``, ``initial_margin_point``) are two roundings of
    the same formulas: they agree to 1e-13 of the arrays' size, and the margins solved from
    either agree to 1e-10."""
    from handgrasp.solvers.native import setup_kernels as _setup

    rng = np.random.default_rng(300 + seed)
    g = random_grasp(rng, 2 + seed % 11, MODELS[seed % 4])
    x0, N, _ = _margins._closure_bases([g])[0]
    cx0, cN, norm_a = _setup.closure_basis_one(g.null_space, g.normal_index)
    if norm_a <= _margins.CLOSURE_NORMALIZATION_RTOL * np.sqrt(g.k):
        pytest.skip("normalization barely reachable: the SVD route, the same in both")
    assert np.abs(cx0 - x0).max() <= 1e-13 * max(1.0, np.abs(x0).max())
    assert cN.shape == N.shape and np.abs(cN - N).max(initial=0.0) <= 1e-13
    bar = build_barrier([g], x0[None], N[None], np.zeros((1, 0, g.m)), np.zeros((1, 0)), margin=True)
    s0, Sv, u0, Uv, v = _setup.closure_barrier_one(cx0, cN, g.cones.C, g.cones.D)
    for mine, theirs in ((s0, bar.s0[0]), (Sv, bar.Sv[0]), (u0, bar.u0[0]), (Uv, bar.Uv[0])):
        assert mine.shape == theirs.shape
        assert np.abs(mine - theirs).max(initial=0.0) <= 1e-13 * max(1.0, np.abs(theirs).max(initial=0.0))
    assert abs(v[-1] - _margins.initial_margin_point(bar, N.shape[1])[0, -1]) <= 1e-13 * max(1.0, abs(v[-1]))
    numpy_margin = _margins.maximize_margin(bar, N.shape[1], kernel="numba").t[0]
    assert abs(check_force_closure(g, solver="native").margin - numpy_margin) <= 1e-10


@pytest.mark.parametrize("seed", range(8))
def test_compiled_existence_maps_agree_and_a_batch_answers_as_one(seed):
    """The compiled maps of the existence barrier (``setup_kernels.margin_maps_one``,
    ``rows_map_one``) agree with ``build_barrier``'s to 1e-13; a problem gets the same margin,
    to the bit, alone and in a batch (a sweep's chunk)."""
    rng = np.random.default_rng(500 + seed)
    g = random_grasp(rng, 2 + seed % 11, MODELS[seed % 4])
    problems = []
    for kind in ("none", "box", "effort"):
        bounds = bounds_for(rng, g, kind)
        F = g.G @ random_interior_force(rng, g) * (30.0 if seed % 2 else 1.0)
        problems.append(ExistenceProblem(g, bounds, F))
        _, _, _, N, Sv, Uv, c0 = _margins._existence_fixed(g)
        A0, b0, _ = problems[-1].inequalities
        _, Rv = _margins._existence_rows(g, _margins._existence_fixed(g), A0)
        x0 = g.particular_force(F)
        bar = build_barrier(
            [g], x0[None], N, A0.reshape(1, -1, g.m), b0.reshape(1, -1), margin=True, t_cap=np.ones(1), pull=PULL
        )
        for mine, theirs in ((Sv, bar.Sv), (Uv, bar.Uv), (c0, bar.c0), (Rv, bar.Rv)):
            assert mine.shape == theirs.shape
            assert np.abs(mine - theirs).max(initial=0.0) <= 1e-13 * max(1.0, np.abs(theirs).max(initial=0.0))
    solver = NativeSolver()
    for prob in problems:
        alone = solver.existence(prob)
        batch = solver.existence_batch([prob] * 3 + [ExistenceProblem(g, prob.bounds, 0.5 * prob.wrench)])
        assert all(r.margin == alone.margin and r.status == alone.status for r in batch[:3])


@pytest.mark.parametrize("seed", range(8))
def test_compiled_capacity_setup_and_conic_form(seed):
    """The capacity's compiled phase I set-up (``setup_kernels.capacity_setup_batch``) agrees
    with ``build_barrier`` to 1e-13, a problem gets the same capacity alone and in a batch, and
    the compiled conic form of one barrier (``conic_form_one``) equals NumPy's to the bit."""
    from handgrasp import CapacityProblem
    from handgrasp.solvers.native import setup_kernels as _setup

    rng = np.random.default_rng(700 + seed)
    g = random_grasp(rng, 2 + seed % 11, MODELS[seed % 4])
    for kind in ("none", "box", "effort"):
        bounds = bounds_for(rng, g, kind)
        A0, b0, _ = ExistenceProblem(g, bounds, np.zeros(6)).inequalities
        Xb = g.particular_force(g.G @ random_interior_force(rng, g, fill=0.2, normal_range=(0.1, 0.3)))
        d = g.G @ rng.normal(size=g.m)
        N = np.concatenate([g.null_space, g.particular_force(d)[:, None]], axis=1)[None]
        A, b = A0.reshape(1, -1, g.m), b0.reshape(1, -1)
        ref = build_barrier([g], Xb[None], N, A, b, margin=True, pull=PULL)
        C, D = g.cones.C[None], g.cones.D[None]
        s0, Sv, u0, Uv, r0, Rv, c0, v = _setup.capacity_setup_batch(C, D, N, A, Xb[None], b, PULL)
        pairs = ((s0, ref.s0), (Sv, ref.Sv), (u0, ref.u0), (Uv, ref.Uv), (r0, ref.r0), (Rv, ref.Rv), (c0, ref.c0))
        for mine, theirs in pairs:
            assert mine.shape == theirs.shape
            assert np.abs(mine - theirs).max(initial=0.0) <= 1e-13 * max(1.0, np.abs(theirs).max(initial=0.0))
        t0 = _margins.initial_margin_point(ref, N.shape[2] + 1)[0, -1]
        assert abs(v[0, -1] - t0) <= 1e-12 * max(1.0, abs(t0))
        # the conic form: compiled for one barrier, NumPy's batch of two
        G1, h1, off1, dim1 = _margins.conic_form(ref)
        two = ref.take(np.array([0, 0]))
        G2, h2, off2, dim2 = _margins.conic_form(two)
        assert np.array_equal(G1[0], G2[0]) and np.array_equal(h1[0], h2[0])
        assert np.array_equal(off1, off2) and np.array_equal(dim1, dim2)
        prob = CapacityProblem(g, bounds, d, g.G @ Xb)
        alone = NativeSolver().capacity(prob)
        batch = NativeSolver().capacity_batch([prob, CapacityProblem(g, bounds, 2 * d, g.G @ Xb), prob])
        assert batch[0].capacity == alone.capacity == batch[2].capacity and batch[0].status == alone.status


@pytest.mark.parametrize("seed", range(10))
def test_force_closure_alone_equals_the_batch(seed):
    """A grasp's force closure alone (one compiled call, ``setup_kernels.closure_solve_one``)
    and in a batch (the general path): the same margin, internal force and iterations, to the
    bit."""
    rng = np.random.default_rng(900 + seed)
    grasps = [random_grasp(rng, 2 + (seed + i) % 9, MODELS[(seed + i) % 4]) for i in range(4)]
    solver = NativeSolver()
    for g in grasps:
        alone = solver.force_closure(ForceClosureProblem(g))
        others = [ForceClosureProblem(h) for h in grasps if h.models == g.models]
        batch = solver.force_closure_batch([ForceClosureProblem(g)] + others)
        assert batch[0].margin == alone.margin and batch[0].iterations == alone.iterations
        assert batch[0].status == alone.status and batch[0].has_force_closure == alone.has_force_closure
        if alone.internal_force is not None:
            assert np.array_equal(batch[0].internal_force, alone.internal_force)


@pytest.mark.parametrize("seed", range(10))
def test_existence_alone_equals_the_batch(seed):
    """An existence question alone (a "yes" in one compiled call,
    ``setup_kernels.existence_solve_one``; a "no" by the general path) and in a batch: the same
    margin, force, status and iterations, to the bit."""
    rng = np.random.default_rng(1100 + seed)
    g = random_grasp(rng, 2 + seed % 9, MODELS[seed % 4])
    solver = NativeSolver()
    for kind in ("none", "box", "effort"):
        bounds = bounds_for(rng, g, kind)
        F = g.G @ random_interior_force(rng, g)
        for scale in (1.0, 0.3, 40.0):  # at the cap, below it, beyond the bounds ("no")
            prob = ExistenceProblem(g, bounds, scale * F)
            alone = solver.existence(prob)
            batch = solver.existence_batch([prob, ExistenceProblem(g, bounds, 0.5 * F)])
            assert batch[0].margin == alone.margin and batch[0].iterations == alone.iterations
            assert batch[0].status == alone.status and batch[0].feasible == alone.feasible
            if alone.force is not None:
                assert np.array_equal(batch[0].force, alone.force)


def _hard_capacity_problems():
    """Six payload capacities of the Allegro sphere sweep (``tests/data/capacity_hard_ends.json``:
    four soft contacts, a force box, joint-effort limits)."""
    import json
    from pathlib import Path

    from handgrasp import Contact, Grasp
    from handgrasp.core.problems import CapacityProblem

    doc = json.loads((Path(__file__).parent / "data" / "capacity_hard_ends.json").read_text())
    problems = []
    for p in doc["problems"]:
        contacts = [
            Contact(
                position=np.array(c["position"]), normal=np.array(c["normal"]), model=c["model"], mu=c["mu"],
                mu_t=c["mu_t"],
            )
            for c in p["contacts"]
        ]  # fmt: skip
        b = {k: np.asarray(v) for k, v in p["bounds"].items()}
        bounds = Bounds(
            float(b["force_lower"]), float(b["force_upper"]), b["jacobian"], b["gravity"], b["effort_lower"],
            b["effort_upper"],
        )  # fmt: skip
        problems.append(CapacityProblem(Grasp(contacts), bounds, np.array(p["direction"]), np.array(p["base_wrench"])))
    return problems


def test_capacities_whose_primal_dual_runs_end_badly(monkeypatch):
    """On these six the primal-dual method of phase II stalls near the optimum (the dual
    residual lost to 1e-8 while the gap is 1e-13), ends on the boundary in floating point (a
    cone slack of 0 computed from its point), or loses the Cholesky factorization; before, each
    went to the barrier path (35-42 iterations). The polish from the method's best point (moved
    back from the boundary where it must be) answers all six in the stacked path, alone as in
    the batch to the bit, and as the barrier path alone does to 1e-12 relative (forces to 1e-6)."""
    problems = _hard_capacity_problems()
    solver = NativeSolver(kernel="numba")
    left = []
    general = solver._capacity_general

    def counted(rest, quick=True):
        left.append(len(rest))
        return general(rest, quick)

    monkeypatch.setattr(solver, "_capacity_general", counted)
    batch = solver.capacity_batch(problems)
    assert left == []  # nothing left to the general path
    alone = [solver.capacity(p) for p in problems]
    monkeypatch.setattr(_margins, "PRIMAL_DUAL", False)
    path = [solver.capacity(p) for p in problems]
    for a, b, c in zip(batch, alone, path):
        assert a.status == b.status == c.status == "optimal"
        assert a.capacity == b.capacity and np.array_equal(a.force, b.force)
        assert abs(a.capacity - c.capacity) <= 1e-12 * abs(c.capacity), (a.capacity, c.capacity)
        assert np.max(np.abs(a.force - c.force)) <= 1e-6
        assert a.iterations < c.iterations


@pytest.mark.parametrize("seed", range(6))
def test_an_existence_no_is_the_primal_dual_methods_with_a_certificate(seed, monkeypatch):
    """An existence "no" (a wrench beyond the bounds) is answered by the primal-dual method and
    its polish, without the path following: status infeasible, a certificate that verifies, and
    the margin the path alone finds, to 1e-9 relative. Below the blocks' size the compiled
    kernel's point is the certificate's start, alone and in a batch (no general path at all)."""
    from handgrasp.core.results import INFEASIBLE
    from handgrasp.solvers.native.blocks import uses_blocks

    rng = np.random.default_rng(200 + seed)
    g = random_grasp(rng, 3 + seed, MODELS[seed % 4])
    bounds = bounds_for(rng, g, ("box", "effort")[seed % 2])
    F = 400.0 * g.G @ random_interior_force(rng, g, fill=0.3, normal_range=(0.2, 0.6))
    problems = [ExistenceProblem(g, bounds, F), ExistenceProblem(g, bounds, 1.5 * F)]
    solver = NativeSolver(kernel="numba")
    paths, general = [], []
    for name in ("_maximize_margin_compiled", "_maximize_margin_loop"):
        real = getattr(_margins, name)
        monkeypatch.setattr(_margins, name, lambda *a, _real=real, **k: paths.append(1) or _real(*a, **k))
    real_path = solver._existence_path
    monkeypatch.setattr(solver, "_existence_path", lambda *a: general.append(1) or real_path(*a))
    answers = [solver.existence(problems[0]), *solver.existence_batch(problems)]
    assert paths == []  # no path following
    assert general == [] or uses_blocks(g.m)
    monkeypatch.setattr(_margins, "PRIMAL_DUAL", False)
    alone = [solver.existence(p) for p in problems]
    for r, ref in zip(answers, [alone[0], *alone]):
        assert r.status == ref.status == INFEASIBLE and not r.feasible
        assert r.verify_certificate()
        assert r.margin == pytest.approx(ref.margin, rel=1e-9, abs=1e-12)


def test_the_certificates_centering_starts_inside_near_the_end():
    """``certificates._toward_start``: from phase I's end toward its strictly feasible start,
    the margin exactly ``gap`` below the end's (while the start's is lower still), every slack
    positive; no move when the start is not below."""
    from handgrasp.solvers.native import certificates

    rng = np.random.default_rng(7)
    g = random_grasp(rng, 4, ("pcwf",))
    F = 400.0 * g.G @ random_interior_force(rng, g, fill=0.3, normal_range=(0.2, 0.6))
    run, scales, X0, N, A, b = _margins.existence_phase1(
        NativeSolver(kernel="numba"), [ExistenceProblem(g, Bounds(-4.0, 4.0), F)]
    )
    assert run.t[0] < 0 and run.start is not None
    gap = 1e-3 * abs(run.t[0])
    v = certificates._toward_start(run.v[:1], run.start[:1], gap)
    assert v[0, -1] == pytest.approx(run.v[0, -1] - gap, rel=1e-12)
    s, u, r = run.bar.pieces(v)
    assert np.all(s - np.linalg.norm(u, axis=-1) > 0) and np.all(r > 0)
    assert np.array_equal(certificates._toward_start(run.v[:1], run.v[:1], gap), run.v[:1])
