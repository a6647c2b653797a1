"""The four questions of many grasps of one layout on stacked arrays, without ``Grasp``
objects.

``GraspLoop``'s batches of ``(B, k, 3)`` arrays come here (from positions and normals:
:func:`factor`), and so do the native solver's batch methods (from their grasps' maps:
:func:`factor_maps`, via ``stacked.py``); numba installed. One stacked SVD, the
pseudo-inverses and particular forces as stacked products, then per grasp the compiled set-up
and solve of a single question (``setup_kernels``), the grasps in parallel. Every step is the
arithmetic a ``Grasp`` and ``NativeSolver`` use, so the answers are theirs to the bit
(``tests/test_grasp_loop.py``, ``tests/test_stacked_batches.py``). A grasp this path does not
answer (a normalization barely reachable, a wrench outside range(G), the primal-dual method
not converging) is marked, and the caller asks the general path for it; an existence "no" comes
with the kernel's point (``ExistenceArrays.nos``), from which ``stacked.py`` takes its
certificate (``GraspLoop`` asks the general path).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ...core.cones import stack_friction_layout
from ...core.contacts import ContactLayout, contact_frames
from ...core.grasp import RANK_RTOL, grasp_maps, range_verdicts, stacked_matvec
from . import blocks as _blocks
from . import maxdet as _maxdet
from .constants import NEWTON_TOL, PULL, UNBOUNDED_LIMIT, run_in_parallel
from .margins import CLOSURE_NORMALIZATION_RTOL, PRIMAL_DUAL_MAX_ITER, last_tau
from .maxdet import scales_of
from .parallel_svd import stacked_svd


@dataclass(frozen=True)
class ClosureArrays:
    """Force closure of ``B`` grasps: ``margin (B,)`` (NaN where not answered here),
    ``answered (B,)``, ``iterations (B,)``, ``internal_force (B, m)`` (NaN rows where not
    answered), ``rank (B,)``."""

    margin: np.ndarray
    answered: np.ndarray
    iterations: np.ndarray
    internal_force: np.ndarray
    rank: np.ndarray


def length_scales(P: np.ndarray) -> np.ndarray:
    """``Grasp.length_scale`` of ``(B, k, 3)`` positions: ``max |p|``, 1 where all are 0."""
    x, y, z = P[..., 0], P[..., 1], P[..., 2]
    scale = np.sqrt(np.max(x * x + y * y + z * z, axis=-1))
    return np.where(scale > 0.0, scale, 1.0)


@dataclass(frozen=True)
class Factored:
    """The grasps of stacked arrays as far as the questions need them: ``G (B, 6, m)``, the row
    weights ``W (B, 6)``, the SVD of ``W G`` (``U, sv, Vt``) and the rank per grasp."""

    G: np.ndarray
    W: np.ndarray
    U: np.ndarray
    sv: np.ndarray
    Vt: np.ndarray
    rank: np.ndarray


def factor(P: np.ndarray, N: np.ndarray, layout: ContactLayout) -> Factored:
    """``Grasp``'s ``G``, row weights, SVD and rank of each grasp of ``P``, ``N`` ``(B, k, 3)``."""
    _, F = contact_frames(N)
    return factor_maps(grasp_maps(P, F, layout), length_scales(P))


def factor_maps(G: np.ndarray, L: np.ndarray) -> Factored:
    """:func:`factor` of grasp maps ``G (B, 6, m)`` and length scales ``L (B,)`` [m] (as
    ``Grasp.length_scale``)."""
    W = row_weights(L)
    U, sv, Vt = stacked_svd(W[:, :, None] * G)
    return factored_from(G, W, U, sv, Vt)


def row_weights(L: np.ndarray) -> np.ndarray:
    """``Grasp.row_weights`` of length scales ``L (B,)`` [m]: ``(B, 6)``."""
    W = np.ones((L.shape[0], 6))
    W[:, 3:] = (1.0 / L)[:, None]
    return W


def factored_from(G: np.ndarray, W: np.ndarray, U: np.ndarray, sv: np.ndarray, Vt: np.ndarray) -> Factored:
    """:func:`factor_maps` of grasp maps whose row weights ``W`` and SVDs of ``W G``
    (``U, sv, Vt``) are known."""
    first = sv[:, 0]
    rank = np.where(first == 0.0, 0, np.sum(sv > RANK_RTOL * first[:, None], axis=1))
    return Factored(G, W, U, sv, Vt, rank)


@dataclass(frozen=True)
class ExistenceArrays:
    """Existence of ``B`` grasps: ``margin (B,)`` (capped at 1; NaN where not answered here),
    ``answered (B,)`` (a "yes"), ``iterations (B,)``, ``force (B, m)`` (NaN rows where not
    answered); ``nos``: per row whose margin the null-space kernel found negative (a "no"), its
    point ``v = (z, t)`` in scaled units and its iterations, for the caller's certificate."""

    margin: np.ndarray
    answered: np.ndarray
    iterations: np.ndarray
    force: np.ndarray
    nos: dict[int, tuple[np.ndarray, int]] = field(default_factory=dict)


def existence_arrays(
    P: np.ndarray,
    N: np.ndarray,
    wrenches: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    bounds,
    gap_tol: float,
    max_iter: int,
) -> ExistenceArrays:
    """Existence of ``wrenches (B, 6)`` [N, N m] on the grasps of ``P``, ``N`` under one
    ``bounds`` for all: the "yes" answers (a "no" needs the general path's certificate)."""
    A, b = rows_of(bounds, layout.m, P.shape[0])
    return existence_factored(factor(P, N, layout), wrenches, layout, mu, mu_t, A, b, gap_tol, max_iter)


def rows_of(bounds, m: int, B: int) -> tuple[np.ndarray, np.ndarray]:
    """The rows ``A x <= b`` of one ``bounds`` for ``B`` problems: ``A (B, nl, m)``, ``b (B, nl)``."""
    A0, b0, _ = bounds.inequalities(m)
    A = np.ascontiguousarray(np.broadcast_to(A0, (B,) + A0.shape))
    return A, np.ascontiguousarray(np.broadcast_to(b0, (B,) + b0.shape))


def _layout_arrays(layout: ContactLayout, mu, mu_t, max_iter: int):
    """The stacked cone pieces of a layout, their dimensions ``q`` as floats, and the
    primal-dual method's iteration limit."""
    cones = stack_friction_layout(tuple(zip(layout.models, mu, mu_t)))
    return cones, cones.q.astype(float), min(PRIMAL_DUAL_MAX_ITER, int(max_iter))


def _no_answers(B: int, m: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """A batch's answers before any: values NaN ``(B,)``, answered False, iterations 0, forces
    NaN ``(B, m)``."""
    return np.full(B, np.nan), np.zeros(B, dtype=bool), np.zeros(B, dtype=np.int64), np.full((B, m), np.nan)


def _solve_stack(kind, C, D, q, N, A, X0, b, t_cap, ok, pull, gap_tol, limit, tau, max_iter):
    """``setup_kernels.solve_stack_serial`` (or its parallel twin for a large batch with more
    than one numba thread) with the native solver's constants."""
    from . import setup_kernels as _setup

    solve = _setup.solve_stack_parallel if run_in_parallel(X0.shape[0]) else _setup.solve_stack_serial
    return solve(
        kind, C, D, q, N, A, X0, b, t_cap, ok, pull, float(gap_tol), limit, UNBOUNDED_LIMIT, tau, NEWTON_TOL,
        int(max_iter),
    )


def _pseudo_inverses(f: Factored, idx: np.ndarray, r: int) -> np.ndarray:
    """``Grasp.pseudo_inverse`` of the grasps ``idx`` (rank ``r``), stacked ``(b, m, 6)``:
    ``pseudo_inverse_of`` per grasp, as one matmul (NumPy's takes one matrix at a time, so the
    same numbers)."""
    Vt, U = f.Vt[idx, :r], f.U[idx, :, :r]
    return np.matmul(np.swapaxes(Vt, 1, 2) / f.sv[idx, None, :r], np.swapaxes(U, 1, 2)) * f.W[idx, None, :]


def _particular(f: Factored, idx: np.ndarray, pinv: np.ndarray, wrenches: np.ndarray):
    """``Grasp.in_range`` and ``particular_force`` of one wrench per grasp ``idx``
    (``wrenches (b, 6)``): verdicts ``(b,)`` and forces ``(b, m)``."""
    X = stacked_matvec(pinv, wrenches)
    return range_verdicts(f.G[idx], X, f.W[idx], wrenches), X


def existence_factored(
    f: Factored,
    wrenches: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    A: np.ndarray,
    b: np.ndarray,
    gap_tol: float,
    max_iter: int,
) -> ExistenceArrays:
    """:func:`existence_arrays` of grasps already factored (:func:`factor`, :func:`factor_maps`),
    each with its rows ``A (B, nl, m)``, ``b (B, nl)`` (C-contiguous)."""
    from . import setup_kernels as _setup

    m = layout.m
    cones, q, limit = _layout_arrays(layout, mu, mu_t, max_iter)
    margin, answered, iterations, force = _no_answers(f.G.shape[0], m)
    nos: dict[int, tuple[np.ndarray, int]] = {}
    tau = last_tau(float(q.sum() + A.shape[1] + 1), gap_tol)
    for r in np.unique(f.rank):
        idx = np.flatnonzero(f.rank == r)
        # Grasp.in_range and particular_force of each grasp, the scale of single.existence_one
        ok, X0 = _particular(f, idx, _pseudo_inverses(f, idx, r), wrenches[idx])
        scales = scales_of(X0, b[idx])
        X0 = X0 / scales[:, None]
        bs = b[idx] / scales[:, None]
        row_contact = _blocks.rows_by_contact(A[idx], layout.offsets) if _blocks.uses_blocks(m) else None
        if row_contact is not None:  # many contacts, rows of one contact each: as a single question
            friction = tuple(zip(layout.models, mu, mu_t))
            codes, v, its = _blocks.existence_margins(
                f.Vt[idx], np.full(idx.size, r), friction, A[idx], row_contact, bs, 1.0 / scales, X0, ok, gap_tol,
                max_iter,
            )  # fmt: skip
            t = v[:, -1] * scales
            yes = np.flatnonzero(ok & (codes == 0) & (t >= -gap_tol * 10 * scales))
            i = idx[yes]
            margin[i] = np.minimum(t[yes], 1.0)
            answered[i] = True
            iterations[i] = its[yes]
            force[i] = scales[yes, None] * v[yes, :-1]
            # what the blocks did not answer goes on by the null-space kernels, as a single
            # question does; a "no" (code 2) goes to the general path, which asks the blocks
            # for its certificate as a single question does
            ok = ok & (codes == 1)
            if not ok.any():
                continue
        V = np.ascontiguousarray(np.swapaxes(f.Vt[idx, r:, :], 1, 2))  # Grasp.null_space
        codes, v, its = _solve_stack(
            _setup.EXISTENCE, cones.C, cones.D, q, V, A[idx], X0, bs, 1.0 / scales, ok, PULL, gap_tol, limit, tau,
            max_iter,
        )  # fmt: skip
        t = v[:, -1] * scales
        feasible = t >= -gap_tol * 10 * scales  # as the general path decides
        yes = np.flatnonzero(ok & (codes == 0) & feasible)
        if yes.size:
            i = idx[yes]
            margin[i] = np.minimum(t[yes], 1.0)
            answered[i] = True
            iterations[i] = its[yes]
            # as single.existence_one computes it
            force[i] = scales[yes, None] * (X0[yes] + stacked_matvec(V[yes], v[yes, :-1]))
        for j in np.flatnonzero(ok & (codes == 0) & ~feasible).tolist():
            nos[int(idx[j])] = (v[j].copy(), int(its[j]))
    return ExistenceArrays(margin, answered, iterations, force, nos)


@dataclass(frozen=True)
class CapacityArrays:
    """Wrench capacity of ``B`` problems: ``capacity (B,)`` (NaN where not answered here),
    ``answered (B,)``, ``iterations (B,)``, ``force (B, m)`` (NaN rows where not answered)."""

    capacity: np.ndarray
    answered: np.ndarray
    iterations: np.ndarray
    force: np.ndarray


def capacity_factored(
    f: Factored,
    directions: np.ndarray,
    bases: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    A: np.ndarray,
    b: np.ndarray,
    gap_tol: float,
    max_iter: int,
) -> CapacityArrays:
    """The largest ``s`` with ``bases + s directions`` (``(B, 6)`` [N, N m]) feasible on grasps
    already factored, each with its rows ``A (B, nl, m)``, ``b (B, nl)``: both phases where the
    primal-dual method answers them, as ``single.capacity_one`` (a direction outside range(G),
    an infeasible or unbounded problem: not answered here)."""
    from . import setup_kernels as _setup

    m = layout.m
    cones, q, limit = _layout_arrays(layout, mu, mu_t, max_iter)
    capacity, answered, iterations, force = _no_answers(f.G.shape[0], m)
    tau2 = last_tau(float(q.sum() + A.shape[1]), gap_tol)  # phase II's last tau
    for r in np.unique(f.rank):
        idx = np.flatnonzero(f.rank == r)
        # as single.capacity_one: the direction in range(G), the particular forces, the scale
        pinv = _pseudo_inverses(f, idx, r)
        ok, Xd = _particular(f, idx, pinv, directions[idx])
        Xb = stacked_matvec(pinv, bases[idx])
        scales = scales_of(Xb, Xd, b[idx])
        Xb = Xb / scales[:, None]
        bs = b[idx] / scales[:, None]
        row_contact = _blocks.rows_by_contact(A[idx], layout.offsets) if _blocks.uses_blocks(m) else None
        if row_contact is not None:  # many contacts, rows of one contact each: as a single question
            friction = tuple(zip(layout.models, mu, mu_t))
            codes, v, its = _blocks.capacity_margins(
                f.Vt[idx], np.full(idx.size, r), friction, A[idx], row_contact, bs, Xb, Xd / scales[:, None], ok,
                gap_tol, max_iter,
            )  # fmt: skip
            yes = np.flatnonzero(ok & (codes == 0))
            i = idx[yes]
            capacity[i] = v[yes, -1]
            answered[i] = True
            iterations[i] = its[yes]
            force[i] = scales[yes, None] * v[yes, :-1]
            ok = ok & (codes != 0)  # the rest (no strictly feasible force at the base wrench
            if not ok.any():  # alone, ...) by the null-space kernels, as a single question
                continue
        Nd = np.empty((idx.size, m, m - r + 1))
        Nd[:, :, :-1] = np.swapaxes(f.Vt[idx, r:, :], 1, 2)  # Grasp.null_space
        Nd[:, :, -1] = Xd / scales[:, None]
        codes, v, its = _solve_stack(
            _setup.CAPACITY, cones.C, cones.D, q, Nd, A[idx], Xb, bs, np.ones(idx.size), ok, PULL, gap_tol, limit,
            tau2, max_iter,
        )  # fmt: skip
        yes = np.flatnonzero(ok & (codes == 0))
        if yes.size:
            i = idx[yes]
            capacity[i] = v[yes, -1]
            answered[i] = True
            iterations[i] = its[yes]
            # as single.capacity_one computes it
            force[i] = scales[yes, None] * (Xb[yes] + stacked_matvec(Nd[yes], v[yes]))
    return CapacityArrays(capacity, answered, iterations, force)


def force_closure_arrays(
    P: np.ndarray,
    N: np.ndarray,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    gap_tol: float,
    max_iter: int,
) -> ClosureArrays:
    """Force closure of the grasps of positions ``P (B, k, 3)`` [m] and non-zero normals
    ``N (B, k, 3)`` (checked by the caller), contacts of ``layout`` with friction ``mu``,
    ``mu_t``; the native solver's ``gap_tol`` and ``max_iter``."""
    return closure_factored(factor(P, N, layout), layout, mu, mu_t, gap_tol, max_iter)


def closure_factored(
    f: Factored,
    layout: ContactLayout,
    mu: tuple[float, ...],
    mu_t: tuple[float | None, ...],
    gap_tol: float,
    max_iter: int,
) -> ClosureArrays:
    """:func:`force_closure_arrays` of grasps already factored (:func:`factor`,
    :func:`factor_maps`)."""
    from . import setup_kernels as _setup

    rank, Vt = f.rank, f.Vt
    cones, q, limit = _layout_arrays(layout, mu, mu_t, max_iter)
    normal = layout.offsets[:-1] + 2
    margin, answered, iterations, force = _no_answers(f.G.shape[0], layout.m)
    tau = last_tau(float(cones.q.sum()), gap_tol)
    for r in np.unique(rank):
        idx = np.flatnonzero(rank == r)
        if layout.m - r < 2:  # no room for a basis of the rest: the general path decides
            continue
        if _blocks.uses_blocks(layout.m):  # many contacts: by blocks, as a single question
            friction = tuple(zip(layout.models, mu, mu_t))
            codes, v, its = _blocks.closure_margins(Vt[idx], rank[idx], friction, gap_tol, max_iter)
            yes = np.flatnonzero(codes == 0)
            i = idx[yes]
            margin[i] = v[yes, -1]
            answered[i] = True
            iterations[i] = its[yes]
            force[i] = v[yes, :-1]
            idx = idx[codes != 0]  # the rest by the null-space kernels, as a single question
            if not idx.size:
                continue
        V = np.ascontiguousarray(np.swapaxes(Vt[idx, r:, :], 1, 2))  # (b, m, p): Grasp.null_space
        x0, Nz, norm_a = _setup.closure_basis_batch(V, normal)
        ok = norm_a > CLOSURE_NORMALIZATION_RTOL * np.sqrt(normal.size)
        codes, v, its = _solve_stack(
            _setup.CLOSURE, cones.C, cones.D, q, Nz, np.zeros((idx.size, 0, layout.m)), x0, np.zeros((idx.size, 0)),
            np.ones(idx.size), ok, 0.0, gap_tol, limit, tau, max_iter,
        )  # fmt: skip
        yes = np.flatnonzero(ok & (codes == 0))
        if yes.size:
            i = idx[yes]
            margin[i] = v[yes, -1]
            answered[i] = True
            iterations[i] = its[yes]
            force[i] = x0[yes] + stacked_matvec(Nz[yes], v[yes, :-1])  # as the general path computes it
    return ClosureArrays(margin, answered, iterations, force, rank)


@dataclass(frozen=True)
class MaxdetArrays:
    """MAXDET forces of ``B`` problems: ``force (B, m)`` (NaN rows where the primal-dual method
    did not converge or the wrench is outside range(G)), ``answered (B,)``, ``iterations (B,)``."""

    force: np.ndarray
    answered: np.ndarray
    iterations: np.ndarray


def maxdet_factored(
    f: Factored,
    wrenches: np.ndarray,
    weights: np.ndarray,
    layout: ContactLayout,
    friction: tuple[tuple[str, float, float | None], ...],
    rows: list[tuple[np.ndarray, np.ndarray]],
) -> MaxdetArrays:
    """``min w.x - ln det P(x)`` s.t. ``G x = F``, ``A x <= b`` on grasps already factored:
    ``wrenches (B, 6)`` [N, N m], weights ``w`` in x-space ``(B, m)``, each problem's rows
    ``(A, b)`` (the arrays of its ``Bounds``: their layout is kept per read-only ``A``). The
    arrays and the method of ``maxdet.solve_problems``, so the same forces, to the bit."""
    _, answered, iterations, force = _no_answers(f.G.shape[0], layout.m)
    L_one = _maxdet._piece_maps(friction)
    for r in np.unique(f.rank):
        shape = _maxdet._grasp_shape(layout.models, int(r))
        n = 4 * shape.k
        idx = np.flatnonzero(f.rank == r)
        ok, X = _particular(f, idx, _pseudo_inverses(f, idx, r), wrenches[idx])
        idx, X = idx[ok], X[ok]  # the rest: the caller's general path says "not in range"
        # one split per (A, b) objects (problems of one Bounds share theirs), then the groups by
        # the number of general rows, as solve_problems groups
        splits: dict = {}
        for i in idx.tolist():
            A, b = rows[i]
            if (id(A), id(b)) not in splits:
                splits[id(A), id(b)] = (_maxdet.split_bounds(A, b, shape.index, n), b)
        which = [splits[id(rows[i][0]), id(rows[i][1])] for i in idx.tolist()]
        for ng in sorted({split[3].shape[0] for split, _ in which}):
            sel = np.array([j for j, (split, _) in enumerate(which) if split[3].shape[0] == ng], dtype=np.int64)
            members, k = idx[sel], sel.size
            parts = [which[j] for j in sel.tolist()]
            b_rows = np.array([b for _, b in parts]).reshape(k, -1)
            scales = scales_of(X[sel], b_rows)  # maxdet.scale_of(particular force, b) per problem
            U = np.swapaxes(f.U[members, :, :r], 1, 2)  # maxdet.reduced_equality and reduced_wrench
            W = f.W[members]
            w = np.zeros((k, n))
            w[:, shape.index] = weights[members] * scales[:, None]
            Gr = np.zeros((k, shape.rank, n))
            Gr[:, :, shape.index] = np.matmul(U, W[:, :, None] * f.G[members])
            Fr = stacked_matvec(U, W * wrenches[members]) / scales[:, None]
            lo = np.array([split[0] for split, _ in parts]) / scales[:, None]
            hi = np.array([split[1] for split, _ in parts]) / scales[:, None]
            Ag = np.array([split[2] for split, _ in parts]).reshape(k, ng, n)
            bg = np.array([split[3] for split, _ in parts]).reshape(k, ng) / scales[:, None]
            L = np.ascontiguousarray(np.broadcast_to(L_one, (k,) + L_one.shape))
            batch = _maxdet.MaxdetBatch(shape, L, w, Gr, Fr, lo, hi, Ag, bg)
            state, its, codes, _ = _maxdet.solve(batch, _maxdet.initial_state(batch, np.zeros((k, n))), "numba")
            done = np.flatnonzero(codes == _maxdet.CONVERGED)
            force[members[done]] = state.x[done][:, shape.index] * scales[done, None]
            answered[members[done]] = True
            iterations[members[done]] = its[done]
    return MaxdetArrays(force, answered, iterations)
