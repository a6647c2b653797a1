"""The grasp: contacts on an object, its grasp map ``G``, rank and null space."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from .cones import ConeStructure, stack_cone_pieces
from .contacts import Contact
from .exceptions import InvalidInputError

#: Relative tolerance on singular values for the rank of ``G``.
RANK_RTOL = 1e-9


def compute_grasp_map(contacts: Sequence[Contact]) -> np.ndarray:
    """``G (6 x m)``: per contact ``[t1; p x t1], [t2; p x t2], [n; p x n]`` (+ ``[0; n]``)."""
    P = np.array([c.position for c in contacts])  # (k, 3)
    R = np.array([c.frame for c in contacts])  # (k, 3, 3), columns t1, t2, n
    moments = np.cross(P[:, :, None], R, axisa=1, axisb=1, axisc=1)  # p x each column
    blocks = np.concatenate([R, moments], axis=1)  # (k, 6, 3)
    columns = []
    for c, block in zip(contacts, blocks):
        columns.append(block)
        if c.is_soft:
            columns.append(np.concatenate([np.zeros(3), c.normal])[:, None])
    return np.concatenate(columns, axis=1)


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
        return np.concatenate([[0], np.cumsum([c.dim for c in self.contacts])]).astype(int)

    @cached_property
    def normal_index(self) -> np.ndarray:
        """Index in ``x`` of each contact's normal component ``x_i3``."""
        return self.offsets[:-1] + 2

    @cached_property
    def length_scale(self) -> float:
        """Largest contact distance from the reference point [m] (1 when all are at it)."""
        scale = max(float(np.linalg.norm(c.position)) for c in self.contacts)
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
        U, s, Vt = self._svd
        r = self.rank
        return ((Vt[:r].T / s[:r]) @ U[:, :r].T) * self.row_weights[None, :]

    @cached_property
    def cones(self) -> ConeStructure:
        return stack_cone_pieces(self.contacts)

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
        y = self.row_weights**2 * self.wrench_residual(wrench)
        return y / np.linalg.norm(y)

    def in_range(self, wrench: np.ndarray, rtol: float = 1e-9) -> bool:
        """Is ``F`` in range(G), up to ``rtol`` relative to ``|F|`` (row-balanced)?"""
        F = np.asarray(wrench, dtype=float)
        W = self.row_weights
        size = float(np.linalg.norm(W * F))
        return float(np.linalg.norm(W * self.wrench_residual(F))) <= rtol * max(size, 1e-300)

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
