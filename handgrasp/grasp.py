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
    columns = []
    for c in contacts:
        p = c.position
        for axis in range(3):
            d = c.frame[:, axis]
            columns.append(np.concatenate([d, np.cross(p, d)]))
        if c.is_soft:
            columns.append(np.concatenate([np.zeros(3), c.normal]))
    return np.array(columns).T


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
    def _svd(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        U, s, Vt = np.linalg.svd(self.G, full_matrices=True)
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
        """Orthonormal basis ``(6 x r)`` of the range of ``G``."""
        return self._svd[0][:, : self.rank]

    @cached_property
    def pseudo_inverse(self) -> np.ndarray:
        """``G^+`` at the grasp's rank."""
        U, s, Vt = self._svd
        r = self.rank
        return (Vt[:r].T / s[:r]) @ U[:, :r].T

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
        B = self.range_basis
        return F - B @ (B.T @ F)

    def split(self, x: np.ndarray) -> list[np.ndarray]:
        """Per-contact slices of ``x``."""
        o = self.offsets
        return [np.asarray(x)[o[i] : o[i + 1]] for i in range(self.k)]

    def normal_forces(self, x: np.ndarray) -> np.ndarray:
        return np.asarray(x)[..., self.normal_index]

    def rotated(self, R: np.ndarray) -> Grasp:
        """The same grasp expressed in a frame rotated by ``R`` (wrenches rotate with it)."""
        contacts = tuple(
            Contact(R @ c.position, R @ c.normal, c.model, c.mu, c.mu_t, R @ c.tangent1)
            for c in self.contacts
        )
        return Grasp(contacts, self.rank_rtol)
