"""MAXDET by a primal-dual interior-point method in the contact space (the native fast path).

Problem (docs/concepts.md, the paper's Sec. 4.3), in scaled units ``x = x_phys / scale``:

    min  w.x - sum_j ln det_j(x)   s.t.  Gr x = Fr,  lo <= x <= hi,  Ag x <= bg

``Gr (r x m)`` has orthonormal rows spanning the row space of the row-balanced ``W G``
(``Gr = U_r^T W G``, ``Fr = U_r^T W F``), so a rank-deficient ``G`` needs no special case.
Every contact is padded to 4 components (a point contact's 4th is a dummy held at 0) so that
a batch of grasps of one shape is a set of ``(B, k, 4)`` arrays.

The cone barrier *is* the objective: it stays with weight 1 and is minimized by Newton's
method; only the bound rows get slacks ``s``, duals ``z`` and a complementarity ``s z -> 0``
(Mehrotra predictor-corrector). The start is infeasible (the point of every cone's axis,
``Gr x != Fr``, slacks pushed inside): no phase I. A Newton step solves

    [K  Gr^T] [dx]   [g]        K = H_cone + diag(z/s)_box + Ag^T diag(z/s) Ag
    [Gr   0 ] [dn] = [-r_e]

by the Schur complement ``Gr K^-1 Gr^T`` (r x r). Without general rows ``K`` is block diagonal,
one 4 x 4 block per contact: the work per iteration is linear in the number of contacts.

A run that has not converged to tight KKT residuals (infeasible, no interior, unbounded, or
just slow) reports so; the caller then falls back to the robust phase I / path-following.
Two implementations give the same iterates: NumPy (vectorized over the batch, here) and a
compiled one (``kernels.py``, numba, one problem per loop iteration, parallel over problems).
"""

from __future__ import annotations

import functools
from dataclasses import dataclass

import numpy as np

from ...core.cones import ContactFriction, arrow_margin, arrow_pieces, arrow_step, friction_layout
from ...core.contacts import MODEL_DIMS
from ...core.grasp import Grasp
from .constants import (
    CENTERING_FLOOR,
    COLD,
    CONVERGED,
    DIVERGED,
    DIVERGENCE,
    INSIDE_RTOL,
    MAX_ITER,
    MAX_ITERATIONS,
    MU_TOL,
    NUMERICAL,
    RESIDUAL_TOL,
    SHIFT,
    SLACK_FLOOR,
    STEP_FRACTION,
    WARM_FLOOR,
    WARM_STATE,
    WARM_X,
    run_in_parallel,
)
from .memo import on_grasp, per_object


@dataclass(frozen=True, eq=False)
class GraspShape:
    """What a batch of grasps of one shape shares: pieces, padding, the contact layout."""

    models: tuple[str, ...]
    rank: int
    piece_contact: np.ndarray  # (np,) contact of each arrow piece
    q: np.ndarray  # (np,) block size of each piece, float
    pad: np.ndarray  # (k, 4) True on dummy components
    index: np.ndarray  # (m,) flat padded index (contact * 4 + component) of each x component

    @property
    def k(self) -> int:
        return len(self.models)


def grasp_shape(grasp: Grasp) -> GraspShape:
    """The :class:`GraspShape` of ``grasp`` (kept on the grasp; shared by the grasps of one
    tuple of models and rank)."""
    return on_grasp(grasp, "_maxdet_shape", lambda g: _grasp_shape(g.models, g.rank))


@functools.lru_cache(maxsize=256)
def _grasp_shape(models: tuple[str, ...], rank: int) -> GraspShape:
    pc, q = [], []
    pad = np.ones((len(models), 4), dtype=bool)
    index = []
    for i, model in enumerate(models):
        dim = MODEL_DIMS[model]
        for piece in arrow_pieces(ContactFriction(model, 0.5, 0.5)):  # sizes: the model's alone
            pc.append(i)
            q.append(float(piece.q))
        pad[i, :dim] = False
        index.extend(4 * i + j for j in range(dim))
    return GraspShape(models, rank, np.array(pc), np.array(q), pad, np.array(index))


def piece_maps(grasp: Grasp) -> np.ndarray:
    """``L (np, 4, 4)``: ``(s, u1, u2, u3) = L_j x_i`` on the padded contact components (kept
    on the grasp, shared by the grasps of one friction layout: do not write into it)."""
    return on_grasp(grasp, "_maxdet_piece_maps", lambda g: _piece_maps(friction_layout(g.contacts)))


@functools.lru_cache(maxsize=256)
def _piece_maps(layout: tuple[tuple[str, float, float | None], ...]) -> np.ndarray:
    out = []
    for model, mu, mu_t in layout:
        dim = MODEL_DIMS[model]
        for piece in arrow_pieces(ContactFriction(model, mu, mu_t)):  # type: ignore[arg-type]
            L = np.zeros((4, 4))
            L[0, :dim] = piece.c
            L[1 : 1 + piece.D.shape[0], :dim] = piece.D
            out.append(L)
    return np.array(out)  # shared: never written (writeable for the numba kernels' types)


def reduced_equality(grasp: Grasp) -> np.ndarray:
    """``Gr = U_r^T W G`` on the padded layout, ``(r, 4k)``; ``Fr = U_r^T W F`` (kept on the
    grasp: do not write into it)."""
    return on_grasp(grasp, "_maxdet_reduced_equality", _reduced_equality)


def _reduced_equality(grasp: Grasp) -> np.ndarray:
    U = grasp._svd[0][:, : grasp.rank]
    Gr = U.T @ (grasp.row_weights[:, None] * grasp.G)
    out = np.zeros((grasp.rank, 4 * grasp.k))
    out[:, grasp_shape_index(grasp)] = Gr
    return out


def grasp_shape_index(grasp: Grasp) -> np.ndarray:
    return grasp_shape(grasp).index


def reduced_wrench(grasp: Grasp, wrench: np.ndarray) -> np.ndarray:
    U = grasp._svd[0][:, : grasp.rank]
    return U.T @ (grasp.row_weights * np.asarray(wrench, dtype=float))


@dataclass(frozen=True, eq=False)
class BoundLayout:
    """Where each row of ``A x <= b`` goes: the box (``x_j <= b_i`` or ``-x_j <= b_i``, ``j`` in
    the padded layout) or the general rows ``Ag x <= bg``."""

    n: int
    hi_rows: np.ndarray
    hi_at: np.ndarray
    lo_rows: np.ndarray
    lo_at: np.ndarray
    general_rows: np.ndarray
    Ag: np.ndarray  # (ng, n)

    def split(self, b: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """``lo, hi`` (n,) with infinities where unbounded, ``Ag``, ``bg`` for the rows' ``b``."""
        hi = np.full(self.n, np.inf)
        lo = np.full(self.n, -np.inf)
        np.minimum.at(hi, self.hi_at, b[self.hi_rows])
        np.maximum.at(lo, self.lo_at, -b[self.lo_rows])
        return lo, hi, self.Ag, b[self.general_rows]


def bound_layout(A: np.ndarray, index: np.ndarray, n: int) -> BoundLayout:
    """Sort the rows of ``A``: unit rows ``+-e_j`` go to the box, the rest are general rows."""
    A = np.asarray(A, dtype=float)
    if A.shape[0] == 0:
        empty = np.zeros(0, dtype=int)
        return BoundLayout(n, empty, empty, empty, empty, empty, np.zeros((0, n)))
    nonzero = A != 0
    count = nonzero.sum(axis=1)
    col = np.argmax(nonzero, axis=1)  # the one non-zero column of a unit row
    value = A[np.arange(A.shape[0]), col]
    unit = (count == 1) & (np.abs(value) == 1.0)
    hi_rows = np.flatnonzero(unit & (value > 0))
    lo_rows = np.flatnonzero(unit & (value < 0))
    general = np.flatnonzero(~unit)
    Ag = np.zeros((general.size, n))
    if general.size:
        Ag[:, index] = A[general]
    return BoundLayout(n, hi_rows, index[col[hi_rows]], lo_rows, index[col[lo_rows]], general, Ag)


#: Bound layouts kept per read-only row array ``A`` (the oldest dropped beyond this).
_LAYOUT_CACHE_SIZE = 32
_layouts: dict = {}


def cached_bound_layout(A: np.ndarray, index: np.ndarray, n: int) -> BoundLayout:
    """:func:`bound_layout`, kept per read-only ``A`` object (the rows of one ``Bounds``,
    shared by every grasp of that shape and layout); other arrays are sorted afresh."""
    if not isinstance(A, np.ndarray) or A.flags.writeable:
        return bound_layout(A, index, n)
    return per_object(_layouts, (A,), lambda: bound_layout(A, index, n), _LAYOUT_CACHE_SIZE, (index.tobytes(), n))


def split_bounds(A: np.ndarray, b: np.ndarray, index: np.ndarray, n: int):
    """Rows ``A x <= b`` as a box ``lo <= x <= hi`` (padded layout) and the general rest."""
    return cached_bound_layout(A, index, n).split(np.asarray(b, dtype=float))


@dataclass(eq=False)
class MaxdetBatch:
    """The scaled arrays of a batch of MAXDET problems of one shape (see module docstring)."""

    shape: GraspShape
    L: np.ndarray  # (B, np, 4, 4)
    w: np.ndarray  # (B, n)
    Gr: np.ndarray  # (B, r, n)
    Fr: np.ndarray  # (B, r)
    lo: np.ndarray  # (B, n)
    hi: np.ndarray  # (B, n)
    Ag: np.ndarray  # (B, ng, n)
    bg: np.ndarray  # (B, ng)

    @property
    def size(self) -> int:
        return self.w.shape[0]


@dataclass(eq=False)
class MaxdetState:
    """Primal-dual iterate: ``x (B, n)``, multipliers ``nu (B, r)``, box slacks/duals
    ``s_hi, z_hi, s_lo, z_lo (B, n)``, general rows ``s_g, z_g (B, ng)``."""

    x: np.ndarray
    nu: np.ndarray
    s_hi: np.ndarray
    z_hi: np.ndarray
    s_lo: np.ndarray
    z_lo: np.ndarray
    s_g: np.ndarray
    z_g: np.ndarray

    def copy(self) -> MaxdetState:
        return MaxdetState(*(a.copy() for a in self.arrays()))

    def arrays(self) -> tuple[np.ndarray, ...]:
        return (self.x, self.nu, self.s_hi, self.z_hi, self.s_lo, self.z_lo, self.s_g, self.z_g)


def axis_point(batch: MaxdetBatch) -> np.ndarray:
    """The start on every cone's axis: ``x_i3`` at the optimum of ``w_i x_i3 - deg_i ln x_i3``
    (the MAXDET of one contact alone), kept within half the box; other components 0."""
    shape = batch.shape
    B, n = batch.w.shape
    k = shape.k
    deg = np.zeros(k)
    np.add.at(deg, shape.piece_contact, shape.q)
    wn = batch.w.reshape(B, k, 4)[:, :, 2]
    with np.errstate(divide="ignore"):
        x3 = np.where(wn > 0, deg / np.where(wn > 0, wn, 1.0), 1.0)
    hi3 = batch.hi.reshape(B, k, 4)[:, :, 2]
    lo3 = batch.lo.reshape(B, k, 4)[:, :, 2]
    x3 = np.where(np.isfinite(hi3) & (hi3 > 0), np.minimum(x3, 0.5 * hi3), x3)
    with np.errstate(invalid="ignore"):
        x3 = np.where(np.isfinite(lo3) & (lo3 > 0), np.maximum(x3, 1.5 * lo3), x3)
    x = np.zeros((B, k, 4))
    x[:, :, 2] = x3
    return x.reshape(B, n)


def initial_state(batch: MaxdetBatch, x: np.ndarray) -> MaxdetState:
    """Slacks ``max(b - A x, floor)`` and duals ``1 / s`` (``mu = 1``) around ``x``."""
    B, n = batch.w.shape
    fin_hi, fin_lo = np.isfinite(batch.hi), np.isfinite(batch.lo)
    floor = SLACK_FLOOR
    with np.errstate(invalid="ignore"):
        s_hi = np.where(fin_hi, np.maximum(batch.hi - x, floor), 1.0)
        s_lo = np.where(fin_lo, np.maximum(x - batch.lo, floor), 1.0)
    s_g = np.maximum(batch.bg - np.einsum("bgn,bn->bg", batch.Ag, x), floor)
    z_hi = np.where(fin_hi, 1.0 / s_hi, 0.0)
    z_lo = np.where(fin_lo, 1.0 / s_lo, 0.0)
    z_g = 1.0 / s_g
    nu = np.zeros(batch.Fr.shape)
    return MaxdetState(x.copy(), nu, s_hi, z_hi, s_lo, z_lo, s_g, z_g)



def start(batch: MaxdetBatch, state: MaxdetState, modes: np.ndarray) -> MaxdetState:
    """The starting point of each problem: ``COLD`` (``axis_point``, ``initial_state``);
    ``WARM_X`` (``state.x`` if strictly inside the cones, slacks as ``initial_state``);
    ``WARM_STATE`` (the whole state, slacks and duals lifted to ``WARM_FLOOR``). A warm ``x``
    outside the open cones falls back to the cold start."""
    inside = (modes > COLD) & strictly_inside(batch, state.x)
    x = np.where(inside[:, None], state.x, axis_point(batch))
    out = initial_state(batch, x)
    keep = inside & (modes == WARM_STATE)
    if np.any(keep):
        fin_hi, fin_lo = np.isfinite(batch.hi), np.isfinite(batch.lo)
        lifted = (
            np.where(fin_hi, np.maximum(state.s_hi, WARM_FLOOR), 1.0),
            np.where(fin_hi, np.maximum(state.z_hi, WARM_FLOOR), 0.0),
            np.where(fin_lo, np.maximum(state.s_lo, WARM_FLOOR), 1.0),
            np.where(fin_lo, np.maximum(state.z_lo, WARM_FLOOR), 0.0),
            np.maximum(state.s_g, WARM_FLOOR),
            np.maximum(state.z_g, WARM_FLOOR),
        )
        for name, value in zip(("s_hi", "z_hi", "s_lo", "z_lo", "s_g", "z_g"), lifted):
            getattr(out, name)[keep] = value[keep]
        out.nu[keep] = state.nu[keep]
    return out


def objective(batch: MaxdetBatch, x: np.ndarray) -> np.ndarray:
    """Scaled objective ``w.x - sum_j ln det_j`` per problem (``nan`` outside the cones)."""
    y = _pieces(batch, x)
    s = y[..., 0]
    with np.errstate(invalid="ignore", divide="ignore"):
        logdet = (batch.shape.q - 2) * np.log(s) + np.log(s * s - np.sum(y[..., 1:] ** 2, axis=-1))
    return np.einsum("bn,bn->b", batch.w, x) - logdet.sum(axis=1)


# ---------------------------------------------------------------------- NumPy implementation
def _pieces(batch: MaxdetBatch, x: np.ndarray) -> np.ndarray:
    """``(s, u)`` of every piece, (B, np, 4)."""
    xc = x.reshape(x.shape[0], batch.shape.k, 4)[:, batch.shape.piece_contact]
    return np.einsum("Bjac,Bjc->Bja", batch.L, xc)


def _cone_step(y: np.ndarray, dy: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Largest ``alpha`` with ``y + alpha dy`` strictly in every piece's cone, per problem."""
    return arrow_step(y[..., 0], y[..., 1:], dy[..., 0], dy[..., 1:], q).min(axis=1)


def _ratio(s: np.ndarray, ds: np.ndarray, mask: np.ndarray | None = None) -> np.ndarray:
    with np.errstate(invalid="ignore", divide="ignore"):
        r = np.where(ds < 0, -s / ds, np.inf)
    if mask is not None:
        r = np.where(mask, r, np.inf)
    return r.min(axis=1, initial=np.inf)


def solve_numpy(
    batch: MaxdetBatch,
    state: MaxdetState,
    max_iter: int = MAX_ITERATIONS,
    history: list[np.ndarray] | None = None,
) -> tuple[MaxdetState, np.ndarray, np.ndarray]:
    """Run the method from ``state`` on every problem; returns state, iterations and codes.

    Problems stop independently (a stopped one is frozen), so a problem's iterates do not
    depend on the rest of its batch.
    """
    shape = batch.shape
    B, n = batch.w.shape
    k = shape.k
    r = batch.Fr.shape[1]
    ng = batch.bg.shape[1]
    st = state.copy()
    q = shape.q
    pc = shape.piece_contact
    npc = q.shape[0]
    # scatter matrix piece -> contact
    P = np.zeros((k, npc))
    P[pc, np.arange(npc)] = 1.0
    fin_hi = np.isfinite(batch.hi).astype(float)
    fin_lo = np.isfinite(batch.lo).astype(float)
    hi = np.where(fin_hi > 0, batch.hi, 0.0)
    lo = np.where(fin_lo > 0, batch.lo, 0.0)
    n_rows = fin_hi.sum(axis=1) + fin_lo.sum(axis=1) + ng
    pad = np.broadcast_to(shape.pad.reshape(n), (B, n)).astype(float)
    eye4 = np.eye(4)
    scale_p = 1.0 + np.abs(batch.Fr).max(axis=1, initial=0.0)
    scale_b = 1.0 + np.maximum(
        np.max(np.abs(hi), axis=1, initial=0.0),
        np.maximum(np.max(np.abs(lo), axis=1, initial=0.0), np.max(np.abs(batch.bg), axis=1, initial=0.0)),
    )
    w_max = np.abs(batch.w).max(axis=1)
    iterations = np.zeros(B, dtype=int)
    code = np.full(B, MAX_ITER)
    active = np.ones(B, dtype=bool)
    GrT = np.swapaxes(batch.Gr, 1, 2)
    # a diverging or failed problem meets 1/0 and inf - inf on its way out: an expected outcome,
    # handled below (``bad``: non-finite iterates or residuals end that problem as NUMERICAL, and
    # its step is zeroed); the other problems of the batch are not affected
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        for it in range(max_iter + 1):
            x = st.x
            y = _pieces(batch, x)
            s_, u_ = y[..., 0], y[..., 1:]
            delta = s_ * s_ - np.sum(u_ * u_, axis=-1)
            inv_d = 1.0 / delta
            gs = -((q - 2) / s_ + 2.0 * s_ * inv_d)
            gu = 2.0 * u_ * inv_d[..., None]
            gy = np.concatenate([gs[..., None], gu], axis=-1)  # (B, np, 4)
            Hy = np.empty(s_.shape + (4, 4))
            Hy[..., 0, 0] = (q - 2) / (s_ * s_) - 2.0 * inv_d + 4.0 * s_ * s_ * inv_d**2
            hsu = -4.0 * s_[..., None] * u_ * (inv_d**2)[..., None]
            Hy[..., 0, 1:] = hsu
            Hy[..., 1:, 0] = hsu
            Hy[..., 1:, 1:] = 2.0 * inv_d[..., None, None] * np.eye(3) + 4.0 * (inv_d**2)[..., None, None] * (
                u_[..., :, None] * u_[..., None, :]
            )
            gx_p = np.einsum("Bjac,Bja->Bjc", batch.L, gy)  # (B, np, 4)
            Hx_p = np.einsum("Bjac,Bjad,Bjde->Bjce", batch.L, Hy, batch.L, optimize=True)
            grad = np.einsum("cj,Bja->Bca", P, gx_p).reshape(B, n) * (1.0 - pad)
            Hc = np.einsum("cj,Bjad->Bcad", P, Hx_p)  # (B, k, 4, 4)
            # residuals
            r_d = batch.w * (1.0 - pad) + grad + np.einsum("brn,br->bn", batch.Gr, st.nu) + st.z_hi - st.z_lo
            if ng:
                r_d = r_d + np.einsum("bgn,bg->bn", batch.Ag, st.z_g)
            r_e = np.einsum("brn,bn->br", batch.Gr, x) - batch.Fr
            r_hi = fin_hi * (x + st.s_hi - hi)
            r_lo = fin_lo * (-x + st.s_lo + lo)
            r_g = np.einsum("bgn,bn->bg", batch.Ag, x) + st.s_g - batch.bg if ng else np.zeros((B, 0))
            comp = np.sum(fin_hi * st.s_hi * st.z_hi + fin_lo * st.s_lo * st.z_lo, axis=1)
            comp = comp + np.sum(st.s_g * st.z_g, axis=1)
            mu = np.where(n_rows > 0, comp / np.maximum(n_rows, 1), 0.0)
            res_p = np.abs(r_e).max(axis=1, initial=0.0) / scale_p
            res_b = np.maximum(
                np.maximum(np.abs(r_hi).max(axis=1, initial=0.0), np.abs(r_lo).max(axis=1, initial=0.0)),
                np.abs(r_g).max(axis=1, initial=0.0),
            ) / scale_b
            scale_d = 1.0 + np.maximum(w_max, np.abs(grad).max(axis=1))
            res_d = np.abs(r_d).max(axis=1) / scale_d
            done = (res_p <= RESIDUAL_TOL) & (res_b <= RESIDUAL_TOL) & (res_d <= RESIDUAL_TOL) & (mu <= MU_TOL)
            bad = ~np.all(np.isfinite(x), axis=1) | ~np.isfinite(res_d)
            big = np.abs(x).max(axis=1) > DIVERGENCE
            newly = active & done
            code[newly] = CONVERGED
            code[active & ~done & bad] = NUMERICAL
            code[active & ~done & ~bad & big] = DIVERGED
            active &= ~done & ~bad & ~big
            if not np.any(active) or it == max_iter:
                break
            # Newton matrix
            d_hi = fin_hi * st.z_hi / st.s_hi
            d_lo = fin_lo * st.z_lo / st.s_lo
            dbox = (d_hi + d_lo + pad).reshape(B, k, 4)
            Kb = Hc + dbox[..., None] * eye4
            dense = ng > 0
            if dense:
                d_g = st.z_g / st.s_g
                K = np.zeros((B, n, n))
                for c in range(k):
                    K[:, 4 * c : 4 * c + 4, 4 * c : 4 * c + 4] = Kb[:, c]
                K += np.einsum("bgn,bg,bgm->bnm", batch.Ag, d_g, batch.Ag)
                Kf = _guard(K, active)
            else:
                d_g = np.zeros((B, 0))
                Kf = _guard(Kb, active)

            def kinv(v: np.ndarray) -> np.ndarray:
                """K^-1 v for v (B, n, c)."""
                if dense:
                    return _solve(Kf, v)
                vb = v.reshape(B, k, 4, -1)
                return _solve(Kf, vb).reshape(B, n, -1)

            KiG = kinv(GrT)  # (B, n, r)
            S = _guard(np.einsum("brn,bns->brs", batch.Gr, KiG), active) if r else None

            def direction(rc_hi, rc_lo, rc_g):
                g = -r_d.copy()
                with np.errstate(invalid="ignore", divide="ignore"):
                    g -= fin_hi * (rc_hi / st.s_hi + d_hi * r_hi)
                    g += fin_lo * (rc_lo / st.s_lo + d_lo * r_lo)
                    if ng:
                        g -= np.einsum("bgn,bg->bn", batch.Ag, rc_g / st.s_g + d_g * r_g)
                g *= 1.0 - pad
                Kig = kinv(g[..., None])[..., 0]
                if r:
                    rhs = np.einsum("brn,bn->br", batch.Gr, Kig) + r_e
                    dnu = _solve(S, rhs[..., None])[..., 0]
                    dx = Kig - np.einsum("bnr,br->bn", KiG, dnu)
                else:
                    dnu = np.zeros((B, 0))
                    dx = Kig
                ds_hi = fin_hi * (-r_hi - dx)
                ds_lo = fin_lo * (-r_lo + dx)
                with np.errstate(invalid="ignore", divide="ignore"):
                    dz_hi = fin_hi * (rc_hi - st.z_hi * ds_hi) / st.s_hi
                    dz_lo = fin_lo * (rc_lo - st.z_lo * ds_lo) / st.s_lo
                    if ng:
                        ds_g = -r_g - np.einsum("bgn,bn->bg", batch.Ag, dx)
                        dz_g = (rc_g - st.z_g * ds_g) / st.s_g
                    else:
                        ds_g = dz_g = np.zeros((B, 0))
                return dx, dnu, ds_hi, dz_hi, ds_lo, dz_lo, ds_g, dz_g

            def step_length(d):
                dx, _, ds_hi, dz_hi, ds_lo, dz_lo, ds_g, dz_g = d
                dy = _pieces(batch, dx)
                a = _cone_step(y, dy, q)
                a = np.minimum(a, _ratio(st.s_hi, ds_hi, fin_hi > 0))
                a = np.minimum(a, _ratio(st.s_lo, ds_lo, fin_lo > 0))
                a = np.minimum(a, _ratio(st.z_hi, dz_hi, fin_hi > 0))
                a = np.minimum(a, _ratio(st.z_lo, dz_lo, fin_lo > 0))
                if ng:
                    a = np.minimum(a, _ratio(st.s_g, ds_g))
                    a = np.minimum(a, _ratio(st.z_g, dz_g))
                return a

            has_rows = n_rows > 0
            if np.any(has_rows):
                aff = direction(-fin_hi * st.s_hi * st.z_hi, -fin_lo * st.s_lo * st.z_lo, -st.s_g * st.z_g)
                a_aff = np.minimum(1.0, step_length(aff))
                _, _, ds_hi, dz_hi, ds_lo, dz_lo, ds_g, dz_g = aff
                comp_aff = np.sum(
                    fin_hi * (st.s_hi + a_aff[:, None] * ds_hi) * (st.z_hi + a_aff[:, None] * dz_hi)
                    + fin_lo * (st.s_lo + a_aff[:, None] * ds_lo) * (st.z_lo + a_aff[:, None] * dz_lo),
                    axis=1,
                ) + np.sum((st.s_g + a_aff[:, None] * ds_g) * (st.z_g + a_aff[:, None] * dz_g), axis=1)
                mu_aff = comp_aff / np.maximum(n_rows, 1)
                with np.errstate(invalid="ignore", divide="ignore"):
                    sigma = np.where(mu > 0, np.clip(mu_aff / mu, 0.0, 1.0) ** 3, 0.0)
                sm = np.maximum(sigma * mu, CENTERING_FLOOR * MU_TOL)[:, None]
                d = direction(
                    fin_hi * (sm - st.s_hi * st.z_hi - ds_hi * dz_hi),
                    fin_lo * (sm - st.s_lo * st.z_lo - ds_lo * dz_lo),
                    sm - st.s_g * st.z_g - ds_g * dz_g,
                )
            else:
                d = direction(np.zeros((B, n)), np.zeros((B, n)), np.zeros((B, 0)))
            alpha = np.minimum(1.0, STEP_FRACTION * step_length(d))
            alpha = np.where(active & np.isfinite(alpha), alpha, 0.0)
            arrays = st.arrays()
            new = []
            for a_, d_ in zip(arrays, d):
                new.append(a_ + (alpha.reshape((B,) + (1,) * (a_.ndim - 1))) * np.nan_to_num(d_) if a_.size else a_)
            st = MaxdetState(*new)
            iterations += active
            if history is not None:
                history.append(st.x.copy())
    return st, iterations, code


def _guard(M: np.ndarray, active: np.ndarray) -> np.ndarray:
    """Inactive (or non-finite) problems get the identity, so a batched solve never fails."""
    ok = active & np.all(np.isfinite(M), axis=tuple(range(1, M.ndim)))
    return np.where(ok.reshape((-1,) + (1,) * (M.ndim - 1)), M, np.eye(M.shape[-1]))


def _solve(M: np.ndarray, v: np.ndarray) -> np.ndarray:
    """Batched ``M^-1 v``; a singular matrix gets a tiny diagonal shift."""
    try:
        return np.linalg.solve(M, v)
    except np.linalg.LinAlgError:
        scale = np.maximum(np.abs(np.einsum("...ii->...", M)) / M.shape[-1], 1e-300)
        return np.linalg.solve(M + (SHIFT * scale)[..., None, None] * np.eye(M.shape[-1]), v)


def scale_of(*arrays: np.ndarray) -> float:
    """The largest finite magnitude among ``arrays`` (1 if none, or if it is subnormal): the unit
    of the scaled problem."""
    sizes = np.abs(np.concatenate([np.ravel(a) for a in arrays])) if arrays else np.zeros(0)
    scale = float(sizes.max(initial=0.0))
    if not scale < np.inf:  # NaN or infinities among them (the rare case): left out
        sizes = sizes[sizes < np.inf]
        scale = float(sizes.max()) if sizes.size else 0.0
    # a subnormal scale (a wrench of 1e-309 N) would overflow 1 / scale: such forces are 0 here
    return scale if scale >= _SMALLEST_NORMAL else 1.0


_SMALLEST_NORMAL = float(np.finfo(float).tiny)


def scales_of(*arrays: np.ndarray) -> np.ndarray:
    """:func:`scale_of` of each row of ``arrays`` (each ``(b, n_k)``): ``(b,)``."""
    each = [np.abs(a).max(axis=1, initial=0.0) for a in arrays]
    largest = np.maximum.reduce(each) if len(each) > 1 else each[0]
    finite = np.all([e < np.inf for e in each], axis=0)  # NaN fails the test, as in scale_of
    out = np.where(largest >= _SMALLEST_NORMAL, largest, 1.0)
    for i in np.flatnonzero(~finite).tolist():
        out[i] = scale_of(*(a[i] for a in arrays))
    return out


def build_batch(problems, scales: np.ndarray, splits=None) -> MaxdetBatch:
    """The scaled arrays of MAXDET problems of one shape (same models, rank, bound layout).

    splits: per problem ``split_bounds`` of its unscaled rows (computed when not given).
    """
    g0 = problems[0].grasp
    shape = grasp_shape(g0)
    n = 4 * g0.k
    B = len(problems)
    L = np.array([piece_maps(p.grasp) for p in problems])
    w = np.zeros((B, n))
    lo = np.empty((B, n))
    hi = np.empty((B, n))
    Gr = np.empty((B, shape.rank, n))
    Fr = np.empty((B, shape.rank))
    general = []
    for i, p in enumerate(problems):
        g = p.grasp
        w[i, shape.index] = p.weight_vector * scales[i]
        Gr[i] = reduced_equality(g)
        Fr[i] = reduced_wrench(g, p.wrench) / scales[i]
        if splits is None:
            A, b, _ = p.inequalities
            lo_i, hi_i, Ag, bg = split_bounds(A, b, shape.index, n)
        else:
            lo_i, hi_i, Ag, bg = splits[i]
        lo[i], hi[i] = lo_i / scales[i], hi_i / scales[i]
        general.append((Ag, bg / scales[i]))
    ng = general[0][1].shape[0]
    Ag = np.array([a for a, _ in general]).reshape(B, ng, n)
    bg = np.array([b for _, b in general]).reshape(B, ng)
    return MaxdetBatch(shape, L, w, Gr, Fr, lo, hi, Ag, bg)


def strictly_inside(batch: MaxdetBatch, x: np.ndarray, rtol: float = INSIDE_RTOL) -> np.ndarray:
    """Per problem: is ``x`` (B, n) strictly inside every cone (margin above ``rtol |x|``)?"""
    y = _pieces(batch, x)
    s = y[..., 0]
    margin = arrow_margin(s, y[..., 1:], batch.shape.q)
    size = np.abs(x).max(axis=1, initial=0.0)
    return np.all(np.isfinite(x), axis=1) & (margin.min(axis=1) > rtol * np.maximum(size, 1e-300))


def solve_one(problem, record_history: bool = False, warm_start=None):
    """:func:`solve_problems` of one problem on the compiled kernel: the same scaled arrays by
    the same operations, without the batch's bookkeeping (the single question's path).
    Returns ``(x, iterations, history)`` or None where the method did not converge."""
    from . import kernels as _kernels

    g = problem.grasp
    shape = grasp_shape(g)
    n = 4 * shape.k
    A, b, _ = problem.inequalities
    lo, hi, Ag, bg = split_bounds(A, b, shape.index, n)
    scale = scale_of(g.particular_force(problem.wrench), b)
    w = np.zeros(n)
    w[shape.index] = problem.weight_vector * scale
    x = np.zeros(n)
    mode = COLD
    if warm_start is not None:
        xi = np.asarray(warm_start, dtype=float).reshape(-1)
        if xi.shape == (shape.index.size,):
            x[shape.index] = xi / scale
            mode = WARM_X
    ng = bg.shape[0]
    r = shape.rank
    # cold and warm-x starts set every slack, dual and multiplier (kernels.start_one)
    nu, s_g, z_g = np.empty(r), np.empty(ng), np.empty(ng)
    s_hi, z_hi, s_lo, z_lo = np.empty(n), np.empty(n), np.empty(n), np.empty(n)
    hist = np.empty((MAX_ITERATIONS + 1, n) if record_history else (1, 1))
    it, code, _ = _kernels.maxdet_one(
        piece_maps(g), shape.q, shape.piece_contact, shape.pad.reshape(-1), w, reduced_equality(g),
        reduced_wrench(g, problem.wrench) / scale, lo / scale, hi / scale, Ag, bg / scale,
        x, nu, s_hi, z_hi, s_lo, z_lo, s_g, z_g,
        mode, WARM_FLOOR, MAX_ITERATIONS, RESIDUAL_TOL, MU_TOL, STEP_FRACTION, DIVERGENCE, hist, record_history,
    )  # fmt: skip
    if code != CONVERGED:
        return None
    history = None
    if record_history:
        history = hist[:it, shape.index][:, g.normal_index] * scale
    return x[shape.index] * scale, int(it), history


def solve_problems(problems, kernel: str, record_history: bool = False, warm_start=None):
    """MAXDET problems of one shape (wrenches in range(G)), by the primal-dual method.

    Returns per problem ``(x, iterations, history)`` (physical units; history: the normal
    forces after each iteration, when asked for a single problem) or None where the method did
    not converge: the caller then uses the barrier method, which also classifies the failure.
    """
    B = len(problems)
    shape = grasp_shape(problems[0].grasp)
    n = 4 * shape.k
    splits, scales = [], np.empty(B)
    for i, p in enumerate(problems):
        A, b, _ = p.inequalities
        splits.append(split_bounds(A, b, shape.index, n))
        scales[i] = scale_of(p.grasp.particular_force(p.wrench), b)
    groups: dict[int, list[int]] = {}
    for i, sp in enumerate(splits):
        groups.setdefault(sp[3].shape[0], []).append(i)
    out: list = [None] * B
    for idx in groups.values():
        sub = [problems[i] for i in idx]
        sc = scales[idx]
        batch = build_batch(sub, sc, [splits[i] for i in idx])
        x = np.zeros((len(idx), n))
        modes = np.full(len(idx), COLD)
        if warm_start is not None:
            for j, i in enumerate(idx):
                if warm_start[i] is not None:
                    xi = np.asarray(warm_start[i], dtype=float).reshape(-1)
                    if xi.shape == (shape.index.size,):
                        x[j, shape.index] = xi / sc[j]
                        modes[j] = WARM_X
        history: list[np.ndarray] | None = [] if (record_history and len(idx) == 1) else None
        state, iterations, codes, _ = solve(batch, initial_state(batch, x), kernel, modes, history=history)
        for j, i in enumerate(idx):
            if codes[j] != CONVERGED:
                continue
            xp = state.x[j, shape.index] * sc[j]
            hist = None
            if history is not None:
                normal = problems[i].grasp.normal_index
                hist = np.array([h[0, shape.index][normal] * sc[j] for h in history]).reshape(-1, normal.size)
            out[i] = (xp, int(iterations[j]), hist)
    return out


KERNELS = ("auto", "numba", "numpy")


def compiled_available() -> bool:
    """Whether the numba kernels can be used (numba installed and importable)."""
    from . import kernels as _kernels

    return _kernels.AVAILABLE


def resolve_kernel(kernel: str) -> str:
    """``auto`` -> ``numba`` when numba is installed, else ``numpy``."""
    if kernel not in KERNELS:
        from ...core.exceptions import InvalidInputError

        raise InvalidInputError("kernel", kernel, f"choose one of {', '.join(KERNELS)}")
    if kernel == "auto":
        return "numba" if compiled_available() else "numpy"
    if kernel == "numba" and not compiled_available():
        from ...core.exceptions import SolverNotAvailableError

        raise SolverNotAvailableError("kernel 'numba' needs numba: pip install handgrasp[fast]")
    return kernel


def solve(
    batch: MaxdetBatch,
    state: MaxdetState,
    kernel: str = "numpy",
    modes: np.ndarray | int = COLD,
    max_iter: int = MAX_ITERATIONS,
    history: list[np.ndarray] | None = None,
) -> tuple[MaxdetState, np.ndarray, np.ndarray, np.ndarray]:
    """Start (``modes``: one per problem, or one for all) and run the method with the chosen
    implementation. Returns the final state, iterations, outcome codes and scaled objectives
    (``nan`` where not converged). ``state`` is not modified."""
    B = batch.size
    modes = np.broadcast_to(np.asarray(modes, dtype=np.int64), (B,))
    if kernel == "numpy":
        st, iterations, codes = solve_numpy(batch, start(batch, state, modes), max_iter, history)
        obj = np.where(codes == CONVERGED, objective(batch, st.x), np.nan)
        return st, iterations, codes, obj
    from . import kernels as _kernels

    st = state.copy()
    sh = batch.shape
    pad = sh.pad.reshape(-1)
    if B == 1:
        record = history is not None
        hist = np.empty((max_iter + 1, batch.w.shape[1]) if record else (1, 1))
        it, code, obj = _kernels.maxdet_one(
            batch.L[0], sh.q, sh.piece_contact, pad, batch.w[0], batch.Gr[0], batch.Fr[0],
            batch.lo[0], batch.hi[0], batch.Ag[0], batch.bg[0],
            st.x[0], st.nu[0], st.s_hi[0], st.z_hi[0], st.s_lo[0], st.z_lo[0], st.s_g[0], st.z_g[0],
            int(modes[0]), WARM_FLOOR, max_iter, RESIDUAL_TOL, MU_TOL, STEP_FRACTION, DIVERGENCE, hist, record,
        )
        if record:
            history.extend(hist[i][None] for i in range(it))  # type: ignore[union-attr]
        return st, np.array([it]), np.array([code]), np.array([obj])
    iterations = np.zeros(B, dtype=np.int64)
    codes = np.zeros(B, dtype=np.int64)
    objectives = np.zeros(B)
    run = _kernels.maxdet_batch if run_in_parallel(B) else _kernels.maxdet_serial
    run(
        batch.L, sh.q, sh.piece_contact, pad, batch.w, batch.Gr, batch.Fr, batch.lo, batch.hi,
        batch.Ag, batch.bg, st.x, st.nu, st.s_hi, st.z_hi, st.s_lo, st.z_lo, st.s_g, st.z_g,
        np.ascontiguousarray(modes), WARM_FLOOR, max_iter, RESIDUAL_TOL, MU_TOL, STEP_FRACTION, DIVERGENCE,
        iterations, codes, objectives,
    )
    return st, iterations, codes, objectives
