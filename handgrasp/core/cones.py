"""Friction cones as linear matrix inequalities (docs/concepts.md; the paper's eqs. 7-15).

Every contact block ``P_i(x_i) = sum_j x_ij S_ij`` is block diagonal in *arrow* matrices
``[[s I, u], [u^T, s]]`` with ``s`` linear and ``u`` a linear vector of ``x_i``. Such an arrow
block of size ``q`` is PSD exactly when ``||u|| <= s``; its eigenvalues are ``s`` (``q - 2``
times) and ``s +- ||u||``; its log determinant is ``(q - 2) ln s + ln(s^2 - ||u||^2)``.
The arrow pieces (``s = c^T x_i``, ``u = D x_i``) are what the native solver works on.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .contacts import MODEL_DIMS, Contact


def _unit(n: int, rows: Sequence[int], cols: Sequence[int]) -> np.ndarray:
    E = np.zeros((n, n))
    for r, c in zip(rows, cols):
        E[r, c] = 1.0
    return E


def _sym(n: int, pairs: Sequence[tuple[int, int]]) -> np.ndarray:
    """Sum of ``E_bc + E_cb`` over 1-based index pairs."""
    E = np.zeros((n, n))
    for b, c in pairs:
        E[b - 1, c - 1] += 1.0
        E[c - 1, b - 1] += 1.0
    return E


def cone_basis_matrices(contact: Contact) -> np.ndarray:
    """The constant symmetric matrices ``S_ij`` of eqs. 11-13, shape ``(m_i, q_i, q_i)``.

    With the correction of docs/concepts.md, ``a = 1/mu``, ``b = 1/mu_t`` for the elliptic soft finger.
    """
    mu = contact.mu
    if contact.model == "pcwf":
        return np.array([_sym(3, [(1, 3)]), _sym(3, [(2, 3)]), mu * np.eye(3)])
    mu_t = contact.mu_t
    assert mu_t is not None
    if contact.model == "sfce":
        a, b = 1.0 / mu, 1.0 / mu_t
        return np.array([a * _sym(4, [(1, 4)]), a * _sym(4, [(2, 4)]), np.eye(4), b * _sym(4, [(3, 4)])])
    # sfcl: blockdiag(x3, A(zeta), A(eta)), zeta = mu (x3 + x4/mu_t), eta = mu (x3 - x4/mu_t)
    S3 = np.diag([1.0] + [mu] * 6)
    S4 = (mu / mu_t) * np.diag([0.0, 1, 1, 1, -1, -1, -1])
    return np.array([_sym(7, [(2, 4), (5, 7)]), _sym(7, [(3, 4), (6, 7)]), S3, S4])


def lmi_block(contact: Contact, x_i: np.ndarray) -> np.ndarray:
    """``P_i(x_i) = sum_j x_ij S_ij``."""
    return np.tensordot(np.asarray(x_i, dtype=float), cone_basis_matrices(contact), axes=1)


def lmi_matrix(contacts: Sequence[Contact], x: np.ndarray) -> np.ndarray:
    """``P(x) = blockdiag(P_1 .. P_k) = sum_l x_l S_l`` (eq. 14)."""
    blocks = [lmi_block(c, xi) for c, xi in zip(contacts, split_force(contacts, x))]
    size = sum(b.shape[0] for b in blocks)
    P = np.zeros((size, size))
    at = 0
    for block in blocks:
        q = block.shape[0]
        P[at : at + q, at : at + q] = block
        at += q
    return P


def split_force(contacts: Sequence[Contact], x: np.ndarray) -> list[np.ndarray]:
    """Split the stacked contact wrench ``x`` into the per-contact ``x_i``."""
    x = np.asarray(x, dtype=float)
    out, at = [], 0
    for c in contacts:
        out.append(x[at : at + c.dim])
        at += c.dim
    if at != x.shape[0]:
        raise ValueError(f"force has {x.shape[0]} components, the contacts need {at}")
    return out


@dataclass(frozen=True)
class ArrowPiece:
    """One arrow block of a contact: ``s = c . x_i``, ``u = D x_i``, block size ``q``."""

    c: np.ndarray
    D: np.ndarray
    q: int


def arrow_pieces(contact: Contact) -> list[ArrowPiece]:
    """The arrow blocks of ``P_i``, in the order in which they appear on its diagonal."""
    mu = contact.mu
    if contact.model == "pcwf":
        return [ArrowPiece(np.array([0, 0, mu]), np.array([[1.0, 0, 0], [0, 1, 0]]), 3)]
    mu_t = contact.mu_t
    assert mu_t is not None
    if contact.model == "sfce":
        a, b = 1.0 / mu, 1.0 / mu_t
        D = np.array([[a, 0, 0, 0], [0, a, 0, 0], [0, 0, 0, b]])
        return [ArrowPiece(np.array([0, 0, 1.0, 0]), D, 4)]
    Dt = np.array([[1.0, 0, 0, 0], [0, 1, 0, 0]])
    return [
        ArrowPiece(np.array([0, 0, 1.0, 0]), np.zeros((0, 4)), 1),
        ArrowPiece(np.array([0, 0, mu, mu / mu_t]), Dt, 3),
        ArrowPiece(np.array([0, 0, mu, -mu / mu_t]), Dt, 3),
    ]


def arrow_step(s: np.ndarray, u: np.ndarray, ds: np.ndarray, du: np.ndarray, q: np.ndarray) -> np.ndarray:
    """Largest ``alpha`` keeping each arrow piece strictly inside: ``s + alpha ds > |u + alpha du|``.

    Elementwise over pieces (``s, ds`` (..., np); ``u, du`` (..., np, 3); ``q`` (np,) block sizes):
    the smallest positive root of ``(s + a ds)^2 - |u + a du|^2``, in a cancellation-free form,
    and ``s + a ds > 0``; a first-order piece (``q = 1``) only needs the latter. ``inf`` if none.
    """
    a = ds * ds - np.sum(du * du, axis=-1)
    b = 2.0 * (s * ds - np.sum(u * du, axis=-1))
    c = s * s - np.sum(u * u, axis=-1)
    with np.errstate(invalid="ignore", divide="ignore"):
        disc = np.sqrt(np.maximum(b * b - 4.0 * a * c, 0.0))
        qroot = -0.5 * (b + np.copysign(disc, b))
        r1 = np.where(qroot != 0, c / qroot, np.inf)
        r2 = np.where(a != 0, qroot / a, np.inf)
        r1 = np.where(r1 > 0, r1, np.inf)
        r2 = np.where(r2 > 0, r2, np.inf)
        positive = np.where(ds < 0, -s / ds, np.inf)  # s itself stays positive (not the other nappe)
        return np.where(q == 1, positive, np.minimum(np.minimum(r1, r2), positive))


def arrow_margin(s: np.ndarray, u: np.ndarray, q: np.ndarray | None = None) -> np.ndarray:
    """Smallest eigenvalue of each arrow piece, elementwise: ``s - |u|`` (``s`` for a 1 x 1 piece).

    The one home of the cone's smallest eigenvalue: ``s`` (..., np), ``u`` (..., np, 3) zero-padded,
    ``q`` (np,) block sizes (a 1 x 1 piece has ``u = 0``, so ``q`` may be left out). The numba
    kernels inline the same formula (``kernels.start_one``), checked against this by a test.
    """
    norm = np.linalg.norm(u, axis=-1)
    return s - norm if q is None else np.where(q == 1, s, s - norm)


def cone_margin(contact: Contact, x_i: np.ndarray) -> float:
    """Smallest eigenvalue of ``P_i(x_i)`` in closed form: ``>= 0`` iff ``x_i`` is in the cone."""
    x_i = np.asarray(x_i, dtype=float)
    pieces = arrow_pieces(contact)
    s = np.array([float(p.c @ x_i) for p in pieces])
    u = np.zeros((len(pieces), 3))
    for j, p in enumerate(pieces):
        u[j, : p.D.shape[0]] = p.D @ x_i
    return float(arrow_margin(s, u, np.array([p.q for p in pieces])).min())


def cone_inequality(contact: Contact, x_i: np.ndarray) -> float:
    """The cone inequality of the cone table of docs/concepts.md as ``lhs - rhs`` (``<= 0`` inside the cone).

    Written from the physical inequalities, independently of the LMI blocks.
    """
    x1, x2, x3 = (float(v) for v in x_i[:3])
    tangential = np.hypot(x1, x2)
    if contact.model == "pcwf":
        return tangential - contact.mu * x3
    x4 = float(x_i[3])
    assert contact.mu_t is not None
    if contact.model == "sfce":
        return float(np.sqrt((x1**2 + x2**2) / contact.mu**2 + x4**2 / contact.mu_t**2)) - x3
    return tangential / contact.mu + abs(x4) / contact.mu_t - x3


def log_det_block(contact: Contact, x_i: np.ndarray) -> float:
    """``ln det P_i(x_i)`` by the closed forms of docs/concepts.md; ``-inf`` outside the open cone."""
    total = 0.0
    for p in arrow_pieces(contact):
        s = float(p.c @ x_i)
        uu = float(np.sum((p.D @ x_i) ** 2))
        if s <= 0.0 or s * s - uu <= 0.0:
            return -np.inf
        total += (p.q - 2) * np.log(s) + np.log(s * s - uu)
    return total


def dual_cone_margin(contact: Contact, s_i: np.ndarray) -> float:
    """How far ``s_i`` lies inside the dual cone ``K_i*`` (``>= 0`` iff ``s_i . x >= 0`` on K_i).

    Closed forms: pcwf ``s3 - mu |s_t|``; sfce ``s3 - |(mu s1, mu s2, mu_t s4)|``;
    sfcl ``s3 - max(mu |s_t|, mu_t |s4|)`` (the cone's cross-section is the convex hull of
    the friction disk and the two torsion points).
    """
    s_i = np.asarray(s_i, dtype=float)
    st = float(np.hypot(s_i[0], s_i[1]))
    if contact.model == "pcwf":
        return float(s_i[2] - contact.mu * st)
    assert contact.mu_t is not None
    if contact.model == "sfce":
        return float(s_i[2] - np.linalg.norm([contact.mu * s_i[0], contact.mu * s_i[1], contact.mu_t * s_i[3]]))
    return float(s_i[2] - max(contact.mu * st, contact.mu_t * abs(s_i[3])))


def dual_arrow_pieces(contact: Contact) -> list[ArrowPiece]:
    """The dual cone ``K_i*`` as arrow pieces ``c . s >= |D s|`` (see :func:`dual_cone_margin`).

    pcwf ``s3 >= mu |s_t|``; sfce ``s3 >= |(mu s1, mu s2, mu_t s4)|``; sfcl both
    ``s3 >= mu |s_t|`` and ``s3 >= mu_t |s4|``.
    """
    mu = contact.mu
    if contact.model == "pcwf":
        return [ArrowPiece(np.array([0, 0, 1.0]), mu * np.array([[1.0, 0, 0], [0, 1, 0]]), 3)]
    mu_t = contact.mu_t
    assert mu_t is not None
    if contact.model == "sfce":
        D = np.array([[mu, 0, 0, 0], [0, mu, 0, 0], [0, 0, 0, mu_t]])
        return [ArrowPiece(np.array([0, 0, 1.0, 0]), D, 4)]
    return [
        ArrowPiece(np.array([0, 0, 1.0, 0]), mu * np.array([[1.0, 0, 0, 0], [0, 1, 0, 0]]), 3),
        ArrowPiece(np.array([0, 0, 1.0, 0]), np.array([[0, 0, 0, mu_t]]), 2),
    ]


@dataclass(frozen=True, eq=False)
class ConeStructure:
    """All arrow pieces of a grasp, stacked for vectorized work.

    C: (n_pieces, m) so that ``s = C x``; D: (n_pieces, 3, m), ``u_j = D[j] x`` (zero-padded);
    q: block sizes (sum = size of ``P``); contact: the contact index of each piece.
    """

    C: np.ndarray
    D: np.ndarray
    q: np.ndarray
    contact: np.ndarray

    @property
    def degree(self) -> int:
        """Barrier degree of ``-ln det P``: the size of ``P``."""
        return int(self.q.sum())


def stack_cone_pieces(contacts: Sequence[Contact], dual: bool = False) -> ConeStructure:
    """The arrow pieces of every contact (of the dual cones with ``dual=True``), stacked.

    The pieces depend on each contact's model and friction alone (they act on ``x`` in the
    contact frames), so grasps with the same models and coefficients share one read-only
    structure, kept for the last :data:`CONE_CACHE_SIZE` such layouts.
    """
    return _stacked(dual, friction_layout(contacts))


def stack_friction_layout(friction: tuple[tuple[str, float, float | None], ...], dual: bool = False) -> ConeStructure:
    """:func:`stack_cone_pieces` of contacts given by their ``(model, mu, mu_t)`` alone."""
    return _stacked(dual, friction)


def friction_layout(contacts: Sequence[Contact]) -> tuple[tuple[str, float, float | None], ...]:
    """What the arrow pieces of ``contacts`` depend on: each one's model, ``mu`` and ``mu_t``."""
    return tuple((c.model, c.mu, c.mu_t) for c in contacts)


#: Layouts (models and friction coefficients) whose stacked cone pieces are kept.
CONE_CACHE_SIZE = 256


@functools.lru_cache(maxsize=CONE_CACHE_SIZE)
def _stacked(dual: bool, layout: tuple[tuple[str, float, float | None], ...]) -> ConeStructure:
    pieces_of = dual_arrow_pieces if dual else arrow_pieces
    contacts = [ContactFriction(*entry) for entry in layout]
    m = sum(c.dim for c in contacts)
    rows_c, rows_d, qs, owner = [], [], [], []
    at = 0
    for index, contact in enumerate(contacts):
        for piece in pieces_of(contact):  # type: ignore[arg-type]
            c = np.zeros(m)
            c[at : at + contact.dim] = piece.c
            D = np.zeros((3, m))
            D[: piece.D.shape[0], at : at + contact.dim] = piece.D
            rows_c.append(c)
            rows_d.append(D)
            qs.append(piece.q)
            owner.append(index)
        at += contact.dim
    arrays = [np.array(rows_c), np.array(rows_d), np.array(qs), np.array(owner)]
    for a in arrays:
        a.setflags(write=False)
    return ConeStructure(*arrays)


@dataclass(frozen=True)
class ContactFriction:
    """What the arrow pieces read of a contact: its model and friction coefficients."""

    model: str
    mu: float
    mu_t: float | None

    @property
    def dim(self) -> int:
        return MODEL_DIMS[self.model]
