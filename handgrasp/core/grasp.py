"""The grasp: contacts on an object, its grasp map ``G``, rank and null space."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .cones import ConeStructure, friction_layout, stack_cone_pieces
from .contacts import SCALAR_CONTACTS, Contact, ContactLayout, contact_frames, friction_parameters, layout_of
from .exceptions import InvalidInputError
from .vectors import cross

#: Relative tolerance on singular values for the rank of ``G``.
RANK_RTOL = 1e-9
#: The one tolerance of the "wrench outside range(G)" verdict of every backend: ``F`` is
#: outside when its row-balanced residual ``|W (F - G G^+ F)|`` exceeds this times ``|W F|``
#: (``Grasp.in_range``, ``wrenches_in_range``).
RANGE_RTOL = 1e-9


def grasp_maps(positions: np.ndarray, frames: np.ndarray, layout: ContactLayout) -> np.ndarray:
    """``G (..., 6, m)`` of many grasps at once: contact positions ``(..., k, 3)`` [m] and frames
    ``(..., k, 3, 3)`` (columns t1, t2, n), models in ``layout``. Per contact the columns
    ``[d; p x d]`` for ``d`` = t1, t2, n, then ``[0; n]`` for a soft finger."""
    P = np.asarray(positions, dtype=float)
    F = np.asarray(frames, dtype=float)
    lead = P.shape[:-2]
    k = layout.k
    if not lead and k <= SCALAR_CONTACTS:
        return _grasp_map_scalar(P, F, layout)
    D = np.swapaxes(F, -1, -2)  # (..., k, axis, xyz)
    G = np.zeros(lead + (6, layout.m))
    cols = layout.trans.reshape(-1)
    G[..., :3, cols] = np.swapaxes(D.reshape(lead + (3 * k, 3)), -1, -2)
    G[..., 3:, cols] = np.swapaxes(cross(P[..., :, None, :], D).reshape(lead + (3 * k, 3)), -1, -2)
    G[..., 3:, layout.torsion] = np.swapaxes(F[..., 2][..., layout.soft, :], -1, -2)  # the soft normals
    return G


def pseudo_inverse_of(U: np.ndarray, s: np.ndarray, Vt: np.ndarray, rank: int, W: np.ndarray) -> np.ndarray:
    """``(W G)^+ W`` at ``rank`` from the SVD ``U, s, Vt`` of ``W G`` (``W``: the row weights):
    :attr:`Grasp.pseudo_inverse`, also for grasps kept as stacked arrays."""
    return ((Vt[:rank].T / s[:rank]) @ U[:, :rank].T) * W[None, :]


def range_verdict(G: np.ndarray, pinv: np.ndarray, B: np.ndarray, F: np.ndarray, rtol: float = RANGE_RTOL) -> bool:
    """:meth:`Grasp.in_range` of ``F`` from ``G``, its pseudo-inverse and the balanced row
    weights ``B = W / max W`` (no overflow for tiny grasps):
    ``|B (F - G G^+ F)| <= rtol |B F|``."""
    BF = B * F
    Br = B * (F - G @ (pinv @ F))
    # sqrt(v.v) is np.linalg.norm(v), without its call overhead
    return float(np.sqrt(Br @ Br)) <= rtol * max(float(np.sqrt(BF @ BF)), 1e-300)


def range_verdicts(G: np.ndarray, X: np.ndarray, W: np.ndarray, F: np.ndarray, rtol: float = RANGE_RTOL) -> np.ndarray:
    """:func:`range_verdict` of stacks: ``G (b, 6, m)``, the particular forces ``X = G^+ F``
    ``(b, m)``, row weights ``W (b, 6)`` and wrenches ``F (b, 6)``; the same numbers per grasp
    (NumPy's matmul takes one matrix at a time)."""
    B = W / W.max(axis=1, keepdims=True)
    BF = B * F
    Br = B * (F - stacked_matvec(G, X))
    return np.sqrt(stacked_matvec(Br[:, None, :], Br)[:, 0]) <= rtol * np.maximum(
        np.sqrt(stacked_matvec(BF[:, None, :], BF)[:, 0]), 1e-300
    )


def stacked_matvec(M: np.ndarray, x: np.ndarray) -> np.ndarray:
    """``M[i] @ x[i]`` for ``M (b, n, k)``, ``x (b, k)``: ``(b, n)``, each as ``M[i] @ x[i]``."""
    return np.matmul(M, x[:, :, None])[:, :, 0]


def _grasp_map_scalar(P: np.ndarray, F: np.ndarray, layout: ContactLayout) -> np.ndarray:
    """:func:`grasp_maps` of one grasp of a few contacts on floats: the same products and
    differences (``vectors.cross``), so the same numbers to the bit."""
    m = layout.m
    G = [0.0] * (6 * m)  # row by row
    trans, torsion_cols, softs = layout.as_lists
    torsion = iter(torsion_cols)
    for i, ((p0, p1, p2), frame, soft) in enumerate(zip(P.tolist(), F.tolist(), softs)):
        for a in range(3):
            d0, d1, d2 = frame[0][a], frame[1][a], frame[2][a]
            col = trans[i][a]
            G[col], G[m + col], G[2 * m + col] = d0, d1, d2
            G[3 * m + col] = p1 * d2 - p2 * d1
            G[4 * m + col] = p2 * d0 - p0 * d2
            G[5 * m + col] = p0 * d1 - p1 * d0
        if soft:
            col = next(torsion)
            G[3 * m + col], G[4 * m + col], G[5 * m + col] = frame[0][2], frame[1][2], frame[2][2]
    return np.array(G).reshape(6, m)


def _one_value(value: object) -> bool:
    """Whether a ``mu`` or ``mu_t`` argument is one value for all contacts (not a sequence)."""
    return value is None or type(value) is float or np.ndim(value) == 0


def compute_grasp_map(contacts: Sequence[Contact]) -> np.ndarray:
    """``G (6 x m)``: per contact ``[t1; p x t1], [t2; p x t2], [n; p x n]`` (+ ``[0; n]``)."""
    layout = layout_of(tuple(c.model for c in contacts))
    return grasp_maps(np.array([c.position for c in contacts]), np.array([c.frame for c in contacts]), layout)


@dataclass(frozen=True, eq=False)
class Grasp:
    """Contacts on one object; wrenches are about the object reference point (the origin)."""

    contacts: tuple[Contact, ...]
    rank_rtol: float = RANK_RTOL
    G: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        contacts = tuple(self.contacts)
        if not contacts:
            raise InvalidInputError("contacts", [], "a grasp needs at least one contact")
        for i, c in enumerate(contacts):
            if not isinstance(c, Contact):
                raise InvalidInputError(f"contacts[{i}]", c, "must be a Contact")
        G = compute_grasp_map(contacts)
        G.setflags(write=False)
        object.__setattr__(self, "contacts", contacts)
        object.__setattr__(self, "G", G)

    @classmethod
    def trusted(cls, contacts: Sequence[Contact], G: np.ndarray | None = None, rank_rtol: float = RANK_RTOL) -> Grasp:
        """The grasp of ``contacts`` (:class:`Contact` objects, at least one) without checking
        them again; ``G``: their grasp map when already computed (:func:`grasp_maps`, shared:
        made read-only here)."""
        contacts = tuple(contacts)
        if G is None:
            G = compute_grasp_map(contacts)
        if G.flags.writeable:
            G.setflags(write=False)
        grasp = object.__new__(cls)
        grasp.__dict__.update(contacts=contacts, rank_rtol=rank_rtol, G=G)
        return grasp

    @classmethod
    def from_arrays(
        cls,
        positions: np.ndarray,
        normals: np.ndarray,
        models: Sequence[str],
        mu: Sequence[float] | float = 0.5,
        mu_t: Sequence[float | None] | float | None = None,
        t1: Sequence[Sequence[float] | None] | None = None,
    ) -> Grasp:
        """The grasp of ``k`` contacts given as arrays: positions ``(k, 3)`` [m] about the
        reference point, inward normals ``(k, 3)``, a model per contact, ``mu`` and ``mu_t``
        (one per contact or one for all), optional first tangents (None entries: canonical).
        Checked as :class:`Contact` checks them, then built at once: the same contacts and ``G``."""
        P = np.asarray(positions, dtype=float)
        N = np.asarray(normals, dtype=float)
        k = len(models)
        if k == 0:
            raise InvalidInputError("contacts", [], "a grasp needs at least one contact")
        for name, a in (("position", P), ("normal", N)):
            if a.shape != (k, 3) or not np.isfinite(a).all():
                raise InvalidInputError(f"contacts.{name}", a.tolist(), f"must be {k} rows of 3 finite numbers")
        layout = layout_of(tuple(models))
        mus = [mu] * k if _one_value(mu) else list(mu)  # type: ignore[arg-type]
        mu_ts = [mu_t] * k if _one_value(mu_t) else list(mu_t)  # type: ignore[arg-type]
        tangents = [None] * k if t1 is None else list(t1)
        if not len(mus) == len(mu_ts) == len(tangents) == k:
            raise InvalidInputError("contacts", k, "mu, mu_t and t1 need one entry per contact")
        # squared: |n| < 1e-12 is |n|^2 < 1e-24
        lengths = [x * x + y * y + z * z for x, y, z in N.tolist()]
        any_tangent = t1 is not None and any(t is not None for t in tangents)
        T = np.full((k, 3), np.nan) if any_tangent else None
        for i in range(k):  # the parameters, as the constructor checks them
            if not lengths[i] >= 1e-24:
                raise InvalidInputError(f"contacts[{i}].normal", N[i].tolist(), "must be non-zero")
            mus[i], mu_ts[i] = friction_parameters(models[i], mus[i], mu_ts[i], f"contacts[{i}].")
            if tangents[i] is not None:
                assert T is not None
                T[i] = tangents[i]
                if not np.isfinite(T[i]).all():
                    raise InvalidInputError(f"contacts[{i}].t1", list(tangents[i]), "must be 3 finite numbers")
        given = [None if t is None else T[i].copy() for i, t in enumerate(tangents)] if T is not None else None
        return cls.assemble(P, N, layout, mus, mu_ts, T, given)

    @classmethod
    def assemble(
        cls,
        positions: np.ndarray,
        normals: np.ndarray,
        layout: ContactLayout,
        mu: Sequence[float],
        mu_t: Sequence[float | None],
        t1: np.ndarray | None = None,
        given: Sequence[np.ndarray | None] | None = None,
    ) -> Grasp:
        """The grasp of checked arrays, as :meth:`from_arrays` builds it after its checks:
        positions ``(k, 3)`` [m], finite non-zero normals ``(k, 3)``, the models of ``layout``,
        checked ``mu``/``mu_t`` (:func:`friction_parameters`), ``t1`` ``(k, 3)`` with NaN rows for
        "none given" (None: none) and ``given``, the tangents as the user gave them."""
        n, F = contact_frames(normals, t1)
        n.setflags(write=False)  # new arrays, shared by the contacts as they are
        F.setflags(write=False)
        contacts = layout.contacts(positions, n, F, mu, mu_t, given)
        return cls.trusted(contacts, grasp_maps(positions, F, layout))

    def with_friction(self, mu: float) -> Grasp:
        """The same grasp with friction coefficient ``mu`` at every contact (``G`` shared)."""
        first = self.contacts[0].with_friction(mu)
        contacts = (first,) + tuple(c.with_friction(first.mu) for c in self.contacts[1:])
        return Grasp.trusted(contacts, self.G, self.rank_rtol)

    @property
    def m(self) -> int:
        """Number of contact wrench components."""
        return self.G.shape[1]

    @property
    def k(self) -> int:
        """Number of contacts."""
        return len(self.contacts)

    @cached_property
    def offsets(self) -> np.ndarray:
        """Start index of each contact's components in ``x`` (length k + 1)."""
        return layout_of(self.models).offsets  # shared per tuple of models (read-only)

    @cached_property
    def normal_index(self) -> np.ndarray:
        """Index in ``x`` of each contact's normal component ``x_i3``."""
        return self.offsets[:-1] + 2

    @cached_property
    def length_scale(self) -> float:
        """Largest contact distance from the reference point [m] (1 when all are at it)."""
        # max |p| as sqrt(max (x x + y y) + z z), the sum in this order (as arrays.length_scales)
        scale = math.sqrt(max(x * x + y * y + z * z for x, y, z in (c.position.tolist() for c in self.contacts)))
        return scale if scale > 0.0 else 1.0

    @cached_property
    def row_weights(self) -> np.ndarray:
        """``W = diag(1,1,1,1/L,1/L,1/L)``: rank and range are computed on ``W G``, whose
        rows share one unit, so they do not depend on the length unit."""
        return np.array([1.0, 1.0, 1.0] + [1.0 / self.length_scale] * 3)

    @cached_property
    def _svd(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        U, s, Vt = np.linalg.svd(self.row_weights[:, None] * self.G, full_matrices=True)
        return U, s, Vt

    @cached_property
    def singular_values(self) -> np.ndarray:
        return self._svd[1]

    @cached_property
    def rank(self) -> int:
        s = self.singular_values
        if s.size == 0 or s[0] == 0.0:
            return 0
        return int(np.sum(s > self.rank_rtol * s[0]))

    @cached_property
    def null_space(self) -> np.ndarray:
        """Orthonormal basis ``V (m x (m - r))`` of the null space of ``G``."""
        V = self._svd[2][self.rank :].T.copy()
        V.setflags(write=False)
        return V

    @cached_property
    def range_basis(self) -> np.ndarray:
        """Orthonormal basis ``(6 x r)`` of the range of ``G`` (``W^-1`` times that of ``W G``)."""
        Q, _ = np.linalg.qr(self._svd[0][:, : self.rank] / self.row_weights[:, None])
        return Q

    @cached_property
    def pseudo_inverse(self) -> np.ndarray:
        """A generalized inverse of ``G`` at the grasp's rank: ``(W G)^+ W``.

        ``G (G^+ F) = F`` whenever ``F`` is in range(G); the minimum-norm solution.
        """
        return pseudo_inverse_of(*self._svd, self.rank, self.row_weights)

    @cached_property
    def cones(self) -> ConeStructure:
        return stack_cone_pieces(self.contacts)

    @cached_property
    def friction(self) -> tuple[tuple[str, float, float | None], ...]:
        """Each contact's model, ``mu`` and ``mu_t``: what the cones depend on
        (``cones.friction_layout``; a batch groups its problems by it)."""
        return friction_layout(self.contacts)

    @property
    def models(self) -> tuple[str, ...]:
        return tuple(c.model for c in self.contacts)

    def particular_force(self, wrench: np.ndarray) -> np.ndarray:
        """``x0 = G^+ F``: the least-squares contact wrench producing ``F``."""
        return self.pseudo_inverse @ np.asarray(wrench, dtype=float)

    def wrench_residual(self, wrench: np.ndarray) -> np.ndarray:
        """Part of ``F`` outside range(G) (zero when some ``x`` has ``G x = F``)."""
        F = np.asarray(wrench, dtype=float)
        return F - self.G @ (self.pseudo_inverse @ F)

    def separating_wrench(self, wrench: np.ndarray) -> np.ndarray:
        """A unit ``y`` with ``G^T y = 0`` and ``y.F > 0`` when ``F`` is not in range(G):
        ``W^2 (F - G x0)``, orthogonal to range(G) because ``W r`` is orthogonal to range(W G)."""
        W = self._balanced_weights  # the same direction, no overflow for tiny grasps
        y = W**2 * self.wrench_residual(wrench)
        y = y / np.abs(y).max()
        return y / np.linalg.norm(y)

    def range_residual(self, wrench: np.ndarray) -> float:
        """The relative row-balanced part of ``F`` outside range(G): ``|W r| / |W F|`` (0 for ``F = 0``)."""
        F = np.asarray(wrench, dtype=float)
        W = self._balanced_weights  # the same ratio; no overflow for tiny grasps
        size = float(np.linalg.norm(W * F))
        return float(np.linalg.norm(W * self.wrench_residual(F))) / max(size, 1e-300)

    def in_range(self, wrench: np.ndarray, rtol: float = RANGE_RTOL) -> bool:
        """Is ``F`` in range(G)? The verdict of every backend: ``range_residual(F) <= rtol``."""
        F = np.asarray(wrench, dtype=float)
        return range_verdict(self.G, self.pseudo_inverse, self._balanced_weights, F, rtol)

    @cached_property
    def _balanced_weights(self) -> np.ndarray:
        """``row_weights`` over their largest (the unit-free weights of the range checks)."""
        return self.row_weights / self.row_weights.max()

    def split(self, x: np.ndarray) -> list[np.ndarray]:
        """Per-contact slices of ``x``."""
        o = self.offsets
        return [np.asarray(x)[o[i] : o[i + 1]] for i in range(self.k)]

    def normal_forces(self, x: np.ndarray) -> np.ndarray:
        """The normal components ``x_i3`` of a contact wrench ``x`` (``(..., m)``), one per contact [N].

        Raises :class:`InvalidInputError` (field ``x``) when ``x`` is None (the force of a result
        that has none, e.g. an infeasible existence problem) or its last axis is not ``m`` long.
        """
        if x is None:
            raise InvalidInputError("x", None, "no contact wrench (a result without a force, e.g. infeasible)")
        x = np.asarray(x)
        if x.ndim == 0 or x.shape[-1] != self.m:
            raise InvalidInputError("x", x, f"must have m = {self.m} components (last axis), got shape {x.shape}")
        return x[..., self.normal_index]

    def rotated(self, R: np.ndarray) -> Grasp:
        """The same grasp expressed in a frame rotated by ``R`` (wrenches rotate with it)."""
        contacts = tuple(
            Contact(R @ c.position, R @ c.normal, c.model, c.mu, c.mu_t, R @ c.tangent1) for c in self.contacts
        )
        return Grasp(contacts, self.rank_rtol)


def wrenches_in_range(
    G: np.ndarray, pseudo_inverse: np.ndarray, row_weights: np.ndarray, F: np.ndarray, rtol: float = RANGE_RTOL
) -> np.ndarray:
    """``Grasp.in_range`` for a batch of grasps at once: G (B, 6, m), pseudo_inverse (B, m, 6),
    row_weights (B, 6), F (B, 6); the same test and tolerance."""
    row_weights = row_weights / row_weights.max(axis=1, keepdims=True)  # as in_range: no overflow
    residual = row_weights * (F - np.einsum("bkm,bm->bk", G, np.einsum("bmk,bk->bm", pseudo_inverse, F)))
    size = np.linalg.norm(row_weights * F, axis=1)
    return np.linalg.norm(residual, axis=1) <= rtol * np.maximum(size, 1e-300)
