"""The linearized (pyramid) backend, and the two faults of linearized friction cones it shows.

Han, Trinkle & Li's introduction names the faults: (1) the linearized cone must be
conservative, so it rejects wrenches that the friction cone accepts; (2) the orientation of the
tangent axes changes the answers, although Coulomb friction is isotropic. The tests below show
both with numbers, against exact references that do not use the pyramid: closed forms (the
two-finger antipodal grasp), explicit forces checked with the closed-form cone inequality, and
the cvxpy backend where it is installed. The LPs themselves are checked against HiGHS
(``scipy.optimize.linprog``) with facet rows built here from the formulas, not from the module.

Run with ``-s`` to see the tables of numbers.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.optimize import linprog

from handgrasp import (
    Bounds,
    Contact,
    Grasp,
    InvalidInputError,
    check_existence,
    check_force_closure,
    cone_margin,
    get_solver,
    optimize_forces,
    wrench_capacity,
)
from handgrasp.core.cones import cone_inequality
from handgrasp.solvers.linearized import (
    LINEAR_OBJECTIVE_MESSAGE,
    LinearizedSolver,
    pyramid_facets,
    pyramid_margin,
)

MU = 0.5
UPPER = 10.0  # contact-force box of the antipodal grasp [N]
BOX = Bounds(-UPPER, UPPER)


# -- references that do not use the module ---------------------------------------------------


def reference_facets(contact: Contact, k: int) -> np.ndarray:
    """Facet slack rows written from the formulas (slack = row . x_i >= 0 inside)."""
    c = math.cos(math.pi / k)
    rows = []
    for j in range(k):
        th = 2 * math.pi * j / k + math.pi / k
        if contact.model == "pcwf":
            # (cos th x1 + sin th x2) <= mu x3 cos(pi/k), divided by cos(pi/k)
            rows.append([-math.cos(th) / c, -math.sin(th) / c, contact.mu])
            continue
        for sign in (1.0, -1.0):
            # (n_j . x_t) / (mu cos(pi/k)) + sign x4 / mu_t <= x3
            row = [
                -math.cos(th) / (contact.mu * c),
                -math.sin(th) / (contact.mu * c),
                1.0,
                -sign / contact.mu_t,
            ]
            if contact.model == "sfcl":
                row = [contact.mu * v for v in row]  # the sfcl LMI's scale: mu x3 - |x_t| - ...
            rows.append(row)
    if contact.model == "sfcl":
        rows.append([0.0, 0.0, 1.0, 0.0])
    return np.array(rows)


def reference_rows(grasp: Grasp, k: int) -> np.ndarray:
    blocks, at = [], 0
    for c in grasp.contacts:
        R = reference_facets(c, k)
        block = np.zeros((R.shape[0], grasp.m))
        block[:, at : at + c.dim] = R
        blocks.append(block)
        at += c.dim
    return np.vstack(blocks)


def highs(c, A_ub, b_ub, A_eq, b_eq):
    res = linprog(
        c,
        A_ub=A_ub,
        b_ub=b_ub,
        A_eq=A_eq,
        b_eq=b_eq,
        bounds=[(None, None)] * c.size,
        method="highs",
    )
    return res


def rho(psi: float, k: int) -> float:
    """Radius of the unit-circumradius regular k-gon (a vertex at angle 0) in direction psi."""
    phi = psi % (2 * math.pi / k)
    return math.cos(math.pi / k) / math.cos(phi - math.pi / k)


def antipodal(beta: float | None = None, mu: float = MU) -> Grasp:
    """Two point contacts at (+-1, 0, 0) pushing towards each other; t1 = (0, cos b, sin b)."""
    t1 = None if beta is None else np.array([0.0, math.cos(beta), math.sin(beta)])
    return Grasp(
        (
            Contact([1, 0, 0], [-1, 0, 0], "pcwf", mu, t1=t1),
            Contact([-1, 0, 0], [1, 0, 0], "pcwf", mu, t1=t1),
        )
    )


def antipodal_capacity(theta: float, beta: float, k: int | None) -> float:
    """Closed form: load (0, cos th, sin th) on the antipodal grasp with normals <= UPPER.

    Torque balance forces each contact to carry half the load tangentially, so
    ``s/2 <= mu N rho``; the exact cone has ``rho = 1``. In the frame of each contact the load
    lies at angle ``+-(theta - beta)``, and the k-gon is symmetric about ``t1``.
    """
    return 2 * MU * UPPER * (1.0 if k is None else rho(theta - beta, k))


def tilted_three_finger(beta: float, model: str = "pcwf") -> Grasp:
    """Three fingers in a plane whose normals miss the centre: internal forces need friction."""
    contacts = []
    for i, a in enumerate((0.0, 2 * math.pi / 3, 4 * math.pi / 3)):
        p = np.array([math.cos(a), math.sin(a), 0.0])
        z = np.array([0.0, 0.0, 1.0])
        n = (
            -p * math.cos(0.35)
            + np.cross(z, p) * math.sin(0.35) * (1 if i != 1 else -0.5)
            + z * 0.2 * (i - 1)
        )
        c0 = Contact(p, n, model, MU, None if model == "pcwf" else 0.05)
        contacts.append(
            c0.with_tangent(math.cos(beta) * c0.tangent1 + math.sin(beta) * c0.tangent2)
        )
    return Grasp(tuple(contacts))


def random_grasp(rng: np.random.Generator) -> Grasp:
    contacts = []
    for _ in range(int(rng.integers(3, 5))):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        n = -p + 0.5 * rng.normal(size=3)
        model = str(rng.choice(["pcwf", "sfce", "sfcl"]))
        contacts.append(
            Contact(
                p,
                n,
                model,
                float(rng.uniform(0.3, 1.0)),
                None if model == "pcwf" else float(rng.uniform(0.02, 0.1)),
                rng.normal(size=3),
            )
        )
    return Grasp(tuple(contacts))


@pytest.fixture(scope="module")
def exact_solvers():
    """The exact backends (cvxpy, native), both required dependencies: a backend that cannot
    be built fails the tests that compare with it, instead of leaving them without a reference."""
    return {name: get_solver(name) for name in ("cvxpy", "native")}


@pytest.fixture(scope="module")
def exact_or_none(exact_solvers):
    """One exact backend (cvxpy preferred); never None now that both are required."""
    return next(iter(exact_solvers.values()), None)


# -- the pyramids ------------------------------------------------------------------------------


@pytest.mark.parametrize("model", ["pcwf", "sfce", "sfcl"])
@pytest.mark.parametrize("k", [3, 4, 8, 17])
def test_facets_follow_the_formulas(model, k):
    rng = np.random.default_rng(k)
    c = Contact(
        [0, 0, 0], [0, 0, 1], model, 0.7, None if model == "pcwf" else 0.04, rng.normal(size=3)
    )
    F = pyramid_facets(c, k)
    R = reference_facets(c, k)
    assert F.shape == R.shape
    order = lambda M: M[np.lexsort(np.round(M, 9).T)]  # the same rows, in any order  # noqa: E731
    np.testing.assert_allclose(order(F), order(R), atol=1e-12)
    assert F.shape[0] == {"pcwf": k, "sfce": 2 * k, "sfcl": 2 * k + 1}[model]


@pytest.mark.parametrize("k", [3, 4, 8])
def test_pcwf_pyramid_is_inscribed_with_vertices_on_the_cone(k):
    c = Contact([0, 0, 0], [0, 0, 1], "pcwf", MU)
    for j in range(k):  # vertices at 2 pi j / k from t1, on the circle of radius mu x3
        a = 2 * math.pi * j / k
        x = np.array([MU * math.cos(a), MU * math.sin(a), 1.0])
        assert pyramid_margin(c, x, k) == pytest.approx(0.0, abs=1e-12)
        assert cone_inequality(c, x) == pytest.approx(0.0, abs=1e-12)
        # facet midpoints: on the pyramid, strictly inside the cone by mu (1 - cos(pi/k))
        b = a + math.pi / k
        xm = np.array(
            [
                MU * math.cos(math.pi / k) * math.cos(b),
                MU * math.cos(math.pi / k) * math.sin(b),
                1.0,
            ]
        )
        assert pyramid_margin(c, xm, k) == pytest.approx(0.0, abs=1e-12)
        assert cone_inequality(c, xm) == pytest.approx(-MU * (1 - math.cos(math.pi / k)), abs=1e-12)


@pytest.mark.parametrize("model", ["pcwf", "sfce", "sfcl"])
def test_pyramid_margin_is_a_lower_bound_on_the_exact_margin(model):
    """For every x, the facet slack (force units) <= the smallest eigenvalue of P_i(x)."""
    rng = np.random.default_rng(1)
    for k in (3, 4, 8, 32):
        c = Contact(
            [0, 0, 0], [0, 0, 1], model, 0.8, None if model == "pcwf" else 0.05, rng.normal(size=3)
        )
        for _ in range(300):
            x = rng.normal(size=c.dim) * np.array([1, 1, 1, 0.05][: c.dim]) + np.eye(c.dim)[2] * 1.5
            pm, em = pyramid_margin(c, x, k), cone_margin(c, x)
            assert pm <= em + 1e-12
            if pm >= 0:
                assert cone_inequality(c, x) <= 1e-12


def test_bicone_is_inscribed_in_both_soft_finger_cones():
    """The sfce and sfcl pyramids are one bicone: inside both cones, touching both."""
    rng = np.random.default_rng(2)
    mu, mu_t, k = 0.6, 0.03, 6
    sfce = Contact([0, 0, 0], [0, 0, 1], "sfce", mu, mu_t)
    sfcl = Contact([0, 0, 0], [0, 0, 1], "sfcl", mu, mu_t)
    inside = 0
    for _ in range(2000):
        x = np.array([*rng.uniform(-mu, mu, 2), 1.0, rng.uniform(-mu_t, mu_t)])
        a, b = pyramid_margin(sfce, x, k), pyramid_margin(sfcl, x, k)
        assert (a >= 0) == (b >= 0)  # the same set, scaled rows
        if a >= 0:
            inside += 1
            assert cone_inequality(sfcl, x) <= 1e-12 and cone_inequality(sfce, x) <= 1e-12
    assert inside > 100
    for x in ([mu, 0, 1, 0], [0, 0, 1, mu_t], [0, 0, 1, -mu_t]):  # touching points
        for c in (sfce, sfcl):
            assert pyramid_margin(c, x, k) == pytest.approx(0.0, abs=1e-12)
            assert cone_inequality(c, x) == pytest.approx(0.0, abs=1e-12)


def test_bad_parameters_fail_in_the_constructor():
    for k in (2, 0, 3.5, "8", True):
        with pytest.raises(InvalidInputError, match="k"):
            LinearizedSolver(k=k)
    with pytest.raises(InvalidInputError):
        LinearizedSolver(eps_abs=0)
    with pytest.raises(InvalidInputError):
        LinearizedSolver(max_iter=0)
    solver = get_solver("linearized", k=4)
    assert isinstance(solver, LinearizedSolver) and solver.k == 4


# -- ProxSuite's LP answers against HiGHS ----------------------------------------------------------


@pytest.mark.parametrize("seed", range(6))
def test_lp_answers_agree_with_highs(seed):
    rng = np.random.default_rng(100 + seed)
    grasp = random_grasp(rng)
    k = int(rng.choice([4, 8]))
    solver = LinearizedSolver(k=k)
    G, m = grasp.G, grasp.m
    Wr = reference_rows(grasp, k)
    nw = Wr.shape[0]
    normals = np.zeros(m)
    normals[grasp.normal_index] = 1.0

    # force closure margin: max t, G x = 0, sum normals = 1, W x >= t
    fc = check_force_closure(grasp, solver=solver)
    c = np.r_[np.zeros(m), -1.0]
    ref = highs(
        c,
        np.hstack([-Wr, np.ones((nw, 1))]),
        np.zeros(nw),
        np.vstack([np.hstack([G, np.zeros((6, 1))]), np.r_[normals, 0.0]]),
        np.r_[np.zeros(6), 1.0],
    )
    assert fc.status == "optimal" and fc.solver == "linearized"
    assert fc.margin == pytest.approx(-ref.fun, abs=1e-7)
    assert np.linalg.norm(G @ fc.internal_force) < 1e-8
    assert normals @ fc.internal_force == pytest.approx(1.0, abs=1e-8)
    assert fc.has_force_closure == (grasp.rank == 6 and -ref.fun > 1e-7)

    # existence margin with a box: max t, G x = F, W x >= t, x + t <= 3, -x + t <= 3, t <= 1
    bounds = Bounds(-3.0, 3.0)
    A = np.vstack([np.eye(m), -np.eye(m)])
    b = np.full(2 * m, 3.0)
    F = rng.normal(size=6) * 2.0
    ex = check_existence(grasp, F, bounds, solver=solver)
    C = np.vstack(
        [
            np.hstack([-Wr, np.ones((nw, 1))]),
            np.hstack([A, np.ones((2 * m, 1))]),
            np.r_[np.zeros(m), 1.0],
        ]
    )
    ref = highs(c, C, np.r_[np.zeros(nw), b, 1.0], np.hstack([G, np.zeros((6, 1))]), F)
    if ref.status == 2:  # F outside range(G)
        assert not ex.feasible and ex.margin == -np.inf and ex.verify_certificate()
    else:
        assert ex.margin == pytest.approx(-ref.fun, abs=1e-7)
        assert ex.feasible == (-ref.fun >= -1e-7 * max(1, np.abs(F).max()))

    # capacity from 0 along d: max s, G x = s d, W x >= 0, |x| <= 3
    d = rng.normal(size=6)
    cap = wrench_capacity(grasp, d, bounds, solver=solver)
    ref = highs(
        np.r_[np.zeros(m), -1.0],
        np.vstack([np.hstack([-Wr, np.zeros((nw, 1))]), np.hstack([A, np.zeros((2 * m, 1))])]),
        np.r_[np.zeros(nw), b],
        np.hstack([G, -d[:, None]]),
        np.zeros(6),
    )
    assert cap.status == "optimal"
    assert cap.capacity == pytest.approx(-ref.fun, abs=1e-6)
    assert cap.check().ok(1e-6)  # and the pyramid force is a witness for the exact cones

    # linear objective: min w.x over the pyramids at 0.5 * the capacity wrench
    Fo = 0.5 * cap.capacity * d
    opt = optimize_forces(grasp, Fo, bounds, objective="linear", solver=solver)
    ref = highs(normals, np.vstack([-Wr, A]), np.r_[np.zeros(nw), b], G, Fo)
    assert opt.status == "optimal" and opt.message == LINEAR_OBJECTIVE_MESSAGE
    assert opt.objective == pytest.approx(ref.fun, abs=1e-6 * max(1.0, abs(ref.fun)))
    assert opt.check().ok(1e-6)


# -- fault 1: the pyramid is conservative ----------------------------------------------------


def test_fault1_explicit_wrench_the_cone_accepts_and_the_pyramid_rejects(exact_or_none):
    """Antipodal grasp, mu = 0.5, normals <= 10 N: load 9.5 N at 22.5 deg in the y-z plane.

    Exact capacity along it is 10 N (closed form); the pyramids hold 7.65 N (k = 4) and
    9.24 N (k = 8): both reject 9.5 N, which an explicit force shows the cone accepts.
    """
    theta = math.radians(22.5)
    d = np.array([0.0, math.cos(theta), math.sin(theta), 0, 0, 0])
    F = 9.5 * d
    grasp = antipodal()
    # an explicit force: both fingers squeeze with 10 N and each carries half the load
    x = np.concatenate([c.frame.T @ (UPPER * c.normal + F[:3] / 2) for c in grasp.contacts])
    assert np.linalg.norm(grasp.G @ x - F) < 1e-12
    assert all(
        cone_inequality(c, xi) < -0.2 for c, xi in zip(grasp.contacts, grasp.split(x), strict=True)
    )  # 4.75 <= 5
    assert np.all(np.abs(x) <= UPPER + 1e-12)

    rows = [("exact (closed form)", antipodal_capacity(theta, 0.0, None))]
    for k in (4, 8):
        solver = LinearizedSolver(k=k)
        cap = wrench_capacity(grasp, d, BOX, solver=solver)
        assert cap.capacity == pytest.approx(antipodal_capacity(theta, 0.0, k), abs=1e-6)
        ex = check_existence(grasp, F, BOX, solver=solver)
        assert not ex.feasible and ex.status == "infeasible" and ex.margin < -0.05
        # no exact certificate can exist: the cone accepts F
        assert ex.certificate is None and "no certificate" in ex.message
        # HiGHS on the same pyramid LP agrees that t* < 0
        Wr = reference_rows(grasp, k)
        nw, m = Wr.shape[0], grasp.m
        A = np.vstack([np.eye(m), -np.eye(m)])
        C = np.vstack(
            [
                np.hstack([-Wr, np.ones((nw, 1))]),
                np.hstack([A, np.ones((2 * m, 1))]),
                np.r_[np.zeros(m), 1.0],
            ]
        )
        ref = highs(
            np.r_[np.zeros(m), -1.0],
            C,
            np.r_[np.zeros(nw), np.full(2 * m, UPPER), 1.0],
            np.hstack([grasp.G, np.zeros((6, 1))]),
            F,
        )
        assert ex.margin == pytest.approx(-ref.fun, abs=1e-7)
        rows.append((f"pyramid k={k}", cap.capacity))
    if exact_or_none is not None:
        e = check_existence(grasp, F, BOX, solver=exact_or_none)
        c = wrench_capacity(grasp, d, BOX, solver=exact_or_none)
        assert e.feasible and c.capacity == pytest.approx(10.0, abs=1e-6)
        rows.append(("exact (cvxpy)", c.capacity))
    print("\nfault 1, capacity along 22.5 deg [N]:", ", ".join(f"{n}: {v:.4f}" for n, v in rows))


def test_fault1_random_pyramid_never_says_yes_when_the_cone_says_no(exact_or_none):
    """Seeded random grasps: every pyramid "yes" carries a force that the exact cones accept,
    so the pyramid never answers "yes" to a wrench the cones reject; its capacity is a lower
    bound; with the cvxpy backend, wrenches between the two capacities are the cone's "yes"
    and the pyramid's "no"."""
    rng = np.random.default_rng(7)
    bounds = Bounds(-5.0, 5.0)
    solvers = {k: LinearizedSolver(k=k) for k in (4, 8)}
    yes_no, checked, gaps = 0, 0, {4: [], 8: []}
    for _ in range(12):
        grasp = random_grasp(rng)
        d = rng.normal(size=6)
        d /= np.linalg.norm(d)
        caps = {}
        for k, solver in solvers.items():
            cap = wrench_capacity(grasp, d, bounds, solver=solver)
            assert cap.status == "optimal"
            assert cap.check().ok(1e-6), "the pyramid force must satisfy the exact cones"
            caps[k] = cap.capacity
        assert caps[4] <= caps[8] + 1e-6  # the 4-gon's vertices are vertices of the 8-gon
        for _ in range(3):  # random wrenches
            F = rng.normal(size=6) * 2.0
            for solver in solvers.values():
                ex = check_existence(grasp, F, bounds, solver=solver)
                if ex.feasible:
                    assert ex.check().ok(1e-6)
                    assert all(
                        cone_inequality(c, xi) <= 1e-6
                        for c, xi in zip(grasp.contacts, grasp.split(ex.force), strict=True)
                    )
                    checked += 1
                if exact_or_none is not None:
                    ee = check_existence(grasp, F, bounds, solver=exact_or_none)
                    assert ex.margin <= ee.margin + 1e-6
                    assert not (ex.feasible and not ee.feasible)
        if exact_or_none is None:
            continue
        ce = wrench_capacity(grasp, d, bounds, solver=exact_or_none).capacity
        for k in solvers:
            assert caps[k] <= ce + 1e-6 * max(1.0, abs(ce))
            gaps[k].append(ce - caps[k])
            if ce - caps[k] > 1e-3:
                F = 0.5 * (ce + caps[k]) * d
                assert check_existence(grasp, F, bounds, solver=exact_or_none).feasible
                assert not check_existence(grasp, F, bounds, solver=solvers[k]).feasible
                yes_no += 1
        beyond = (ce + 0.05 * max(abs(ce), 1.0)) * d  # rejected by the cones
        assert not check_existence(grasp, beyond, bounds, solver=exact_or_none).feasible
        assert not any(
            check_existence(grasp, beyond, bounds, solver=s).feasible for s in solvers.values()
        )
    assert checked > 0
    if exact_or_none is not None:
        assert yes_no >= 6
        print(
            f"\nfault 1, random: {yes_no} wrenches the cones accept and the pyramids reject; "
            + "; ".join(
                f"k={k}: exact - pyramid capacity max {max(g):.3f}, mean {np.mean(g):.3f}"
                for k, g in gaps.items()
            )
        )


def test_fault1_pyramid_objective_is_no_better_than_the_cone(exact_or_none):
    """min sum of normal forces: over the pyramid it costs more than over the cone (k = 4: 13.07 N
    against 10 N for a 5 N load at 22.5 deg on the antipodal grasp, closed forms)."""
    theta = math.radians(22.5)
    F = 5.0 * np.array([0.0, math.cos(theta), math.sin(theta), 0, 0, 0])
    grasp = antipodal()
    for k in (4, 8):
        for objective in ("linear", "maxdet"):
            opt = optimize_forces(grasp, F, BOX, objective=objective, solver=LinearizedSolver(k=k))
            assert opt.message == LINEAR_OBJECTIVE_MESSAGE and opt.solver == "linearized"
            # each finger needs N >= (5/2) / (mu rho): objective 2 N
            assert opt.objective == pytest.approx(2 * 2.5 / (MU * rho(theta, k)), abs=1e-6)
            assert opt.objective == pytest.approx(opt.problem.weight_vector @ opt.force, abs=1e-12)
    if exact_or_none is not None:
        e = optimize_forces(grasp, F, BOX, objective="linear", solver=exact_or_none)
        assert e.objective == pytest.approx(10.0, abs=1e-5)


# -- fault 2: the answers depend on the tangent axes -------------------------------------------


def test_fault2_capacity_depends_on_tangent_axes_the_exact_capacity_does_not(exact_solvers):
    """Rotating t1 of both contacts by beta: the exact capacity stays 10 N, the pyramid's moves
    between 2 mu N cos(pi/k) and 2 mu N (k = 4: 7.07..10 N, k = 8: 9.24..10 N)."""
    theta = math.pi / 2  # a vertical load
    d = np.array([0.0, 0.0, 1.0, 0, 0, 0])
    betas = np.linspace(0.0, math.pi / 2, 13)
    spreads = {}
    for k in (4, 8):
        solver = LinearizedSolver(k=k)
        caps = []
        for beta in betas:
            cap = wrench_capacity(antipodal(beta), d, BOX, solver=solver).capacity
            assert cap == pytest.approx(antipodal_capacity(theta, beta, k), abs=1e-6)
            caps.append(cap)
        spreads[k] = (min(caps), max(caps))
        assert max(caps) - min(caps) == pytest.approx(
            2 * MU * UPPER * (1 - math.cos(math.pi / k)), abs=1e-6
        )
        # and the margin of one wrench flips sign with the axes: 9.5 N vertical
        answers = {
            check_existence(antipodal(b), 9.5 * d, BOX, solver=solver).feasible for b in betas
        }
        assert answers == {True, False}
    exact = [antipodal_capacity(theta, b, None) for b in betas]
    assert np.ptp(exact) == 0.0
    line = "; ".join(f"k={k}: {lo:.4f}..{hi:.4f}" for k, (lo, hi) in spreads.items())
    for name, solver in exact_solvers.items():
        ce = [wrench_capacity(antipodal(b), d, BOX, solver=solver).capacity for b in betas]
        assert np.ptp(ce) < 1e-6 and ce[0] == pytest.approx(10.0, abs=1e-6)
        assert all(
            check_existence(antipodal(b), 9.5 * d, BOX, solver=solver).feasible for b in betas
        )
        line += f"; {name} {ce[0]:.6f} (spread {np.ptp(ce):.1e})"
    print(f"\nfault 2, vertical capacity over 13 tangent rotations [N]: exact 10; {line}")


@pytest.mark.parametrize("model", ["pcwf", "sfce", "sfcl"])
def test_fault2_force_closure_margin_depends_on_tangent_axes(model, exact_solvers):
    """A three-finger grasp whose internal forces need friction: the pyramid margin moves with
    the tangent axes; the exact margin does not (cvxpy, native), and it bounds every pyramid
    margin."""
    betas = np.linspace(0.0, math.pi / 2, 7)
    pyramid = {}
    for k in (4, 8):
        solver = LinearizedSolver(k=k)
        margins = []
        for beta in betas:
            fc = check_force_closure(tilted_three_finger(beta, model), solver=solver)
            assert fc.has_force_closure and fc.rank == 6
            # the pyramid's internal force is a witness: its exact margin is at least t*_pyramid
            assert fc.check().min_cone_margin >= fc.margin - 1e-9
            margins.append(fc.margin)
        pyramid[k] = margins
        assert np.ptp(margins) > 1e-3
    line = f"\nfault 2, closure margin ({model}) over 7 rotations: " + "; ".join(
        f"k={k}: {min(v):.5f}..{max(v):.5f}" for k, v in pyramid.items()
    )
    for name, solver in exact_solvers.items():
        em = [
            check_force_closure(tilted_three_finger(b, model), solver=solver).margin for b in betas
        ]
        assert np.ptp(em) < 1e-6
        assert max(max(v) for v in pyramid.values()) <= em[0] + 1e-7
        line += f"; {name} {em[0]:.5f} (spread {np.ptp(em):.1e})"
    print(line)


# -- more facets: closer, from below ---------------------------------------------------------------


def test_capacity_approaches_the_exact_one_from_below_as_k_grows(exact_or_none):
    theta, beta = 0.1, 0.3  # a load direction that is a vertex for none of the k
    d = np.array([0.0, math.cos(theta), math.sin(theta), 0, 0, 0])
    grasp = antipodal(beta)
    exact = antipodal_capacity(theta, beta, None)
    caps = []
    for k in (4, 8, 32, 128):
        cap = wrench_capacity(grasp, d, BOX, solver=LinearizedSolver(k=k)).capacity
        assert cap == pytest.approx(antipodal_capacity(theta, beta, k), abs=1e-6)
        caps.append(cap)
    assert all(
        a < b for a, b in zip(caps[:-1], caps[1:], strict=True)
    )  # nested polygons: strictly closer here
    assert (
        caps[-1] < exact
        and exact - caps[-1] <= 2 * MU * UPPER * (1 - math.cos(math.pi / 128)) + 1e-9
    )
    if exact_or_none is not None:
        assert wrench_capacity(grasp, d, BOX, solver=exact_or_none).capacity == pytest.approx(
            exact, abs=1e-6
        )
    print(
        "\ncapacity vs k [N]: "
        + ", ".join(f"k={k}: {c:.5f}" for k, c in zip((4, 8, 32, 128), caps, strict=True))
        + f", exact {exact:.5f}"
    )


# -- statuses, certificates, result fields -------------------------------------------------------


def test_statuses_and_certificates():
    solver = LinearizedSolver(k=8)
    grasp = antipodal()
    # unbounded: no bounds, push along the second finger's normal
    cap = wrench_capacity(grasp, [1, 0, 0, 0, 0, 0], solver=solver)
    assert cap.status == "unbounded" and cap.capacity == np.inf and cap.force is None
    # infeasible for every s: one finger that would have to pull
    single = Grasp((Contact([0, 0, 0], [0, 0, 1], "pcwf", MU),))
    cap = wrench_capacity(
        single, [1, 0, 0, 0, 0, 0], base_wrench=[0, 0, -1, 0, 0, 0], solver=solver
    )
    assert cap.status == "infeasible" and cap.capacity == -np.inf
    # a wrench outside range(G): torque about the fingers' axis; exact certificate
    ex = check_existence(grasp, [0, 0, 0, 1, 0, 0], solver=solver)
    assert ex.status == "infeasible" and ex.margin == -np.inf and ex.verify_certificate()
    # a wrench the exact cones reject too: pulling; the LP dual verifies as an exact certificate
    ex = check_existence(single, [0, 0, -1, 0, 0, 0], solver=solver)
    assert not ex.feasible and ex.margin == pytest.approx(-MU, abs=1e-7) and ex.verify_certificate()
    # beyond the box: 12 N vertical needs 6 N of friction from 10 N squeezes
    ex = check_existence(grasp, [0, 0, 12, 0, 0, 0], BOX, solver=solver)
    assert not ex.feasible and ex.verify_certificate()
    assert ex.certificate.active_bounds(BOX, grasp.m)
    # a feasible one: fields and the recheck
    ex = check_existence(grasp, [0, 0, 5, 0, 0, 0], BOX, solver=solver)
    assert ex.feasible and ex.status == "optimal" and 0 < ex.margin <= 1 and ex.check().ok(1e-7)
    assert ex.solver == "linearized" and ex.iterations > 0 and ex.solve_time > 0
    # optimization of an infeasible wrench
    opt = optimize_forces(grasp, [0, 0, 12, 0, 0, 0], BOX, solver=solver)
    assert (
        opt.status == "infeasible"
        and opt.force is None
        and opt.message.startswith(LINEAR_OBJECTIVE_MESSAGE)
    )
    # force closure needs rank 6: two point contacts cannot resist torque about their axis
    fc = check_force_closure(grasp, solver=solver)
    assert (
        fc.rank == 5 and not fc.has_force_closure and fc.margin == pytest.approx(MU / 2, abs=1e-8)
    )
