"""Contacts and friction-cone LMIs: P(x) >= 0 exactly when the physical cone inequality holds."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp import Contact, InvalidInputError, cone_basis_matrices, lmi_block, lmi_matrix
from handgrasp.core.cones import cone_inequality, cone_margin, dual_cone_margin, log_det_block

MODELS = ("pcwf", "sfce", "sfcl")


def make(model: str, mu: float = 0.6, mu_t: float = 0.08) -> Contact:
    return Contact([0.1, -0.2, 0.3], [0.2, 0.1, -1.0], model, mu, None if model == "pcwf" else mu_t)


def explicit_block(c: Contact, x: np.ndarray) -> np.ndarray:
    """the cone table of docs/concepts.md, written out entry by entry."""
    if c.model == "pcwf":
        m3 = c.mu * x[2]
        return np.array([[m3, 0, x[0]], [0, m3, x[1]], [x[0], x[1], m3]])
    if c.model == "sfce":
        a, b = 1 / c.mu, 1 / c.mu_t
        x1, x2, x3, x4 = x
        return np.array([[x3, 0, 0, a * x1], [0, x3, 0, a * x2], [0, 0, x3, b * x4], [a * x1, a * x2, b * x4, x3]])
    x1, x2, x3, x4 = x
    zeta, eta = c.mu * (x3 + x4 / c.mu_t), c.mu * (x3 - x4 / c.mu_t)
    P = np.zeros((7, 7))
    P[0, 0] = x3
    for at, s in ((1, zeta), (4, eta)):
        P[at : at + 3, at : at + 3] = [[s, 0, x1], [0, s, x2], [x1, x2, s]]
    return P


@pytest.mark.parametrize("model", MODELS)
def test_basis_matrices_are_symmetric_and_rebuild_the_table(model):
    c = make(model)
    S = cone_basis_matrices(c)
    assert S.shape[0] == c.dim
    assert np.allclose(S, np.transpose(S, (0, 2, 1)))
    rng = np.random.default_rng(1)
    for _ in range(20):
        x = rng.normal(size=c.dim)
        assert np.allclose(lmi_block(c, x), explicit_block(c, x), atol=1e-14)


def boundary_sample(c: Contact, rng: np.random.Generator) -> np.ndarray:
    """A point exactly on the cone boundary, from the physical inequality."""
    x3 = rng.uniform(0.1, 3.0)
    angle = rng.uniform(0, 2 * np.pi)
    if c.model == "pcwf":
        return np.array([c.mu * x3 * np.cos(angle), c.mu * x3 * np.sin(angle), x3])
    if c.model == "sfce":
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        return np.array([c.mu * x3 * v[0], c.mu * x3 * v[1], x3, c.mu_t * x3 * v[2]])
    share = rng.choice([0.0, 1.0, rng.uniform(0, 1)])  # the extreme rays, and in between
    xt = c.mu * share * x3
    return np.array([xt * np.cos(angle), xt * np.sin(angle), x3, c.mu_t * (1 - share) * x3 * rng.choice([-1, 1])])


@pytest.mark.parametrize("model", MODELS)
def test_psd_exactly_when_cone_inequality_holds_on_both_sides_of_the_boundary(model):
    """Points pushed 1e-6 relative inside and outside the boundary: the LMI and the physical
    inequality agree on every one (smallest eigenvalue by LAPACK, not by our closed form)."""
    c = make(model)
    rng = np.random.default_rng(7)
    inside = outside = 0
    for _ in range(400):
        x = boundary_sample(c, rng)
        for factor in (1 - 1e-6, 1 + 1e-6):  # scale the normal component: in, then out
            y = x.copy()
            y[2] = x[2] / factor
            lam = np.linalg.eigvalsh(lmi_block(c, y)).min()
            holds = cone_inequality(c, y) <= 0
            assert (lam >= 0) == holds, (y, lam)
            inside += holds
            outside += not holds
        z = rng.normal(size=c.dim) * 2  # and a generic random point
        assert (np.linalg.eigvalsh(lmi_block(c, z)).min() >= 0) == (cone_inequality(c, z) <= 0)
    assert inside == 400 and outside == 400


@pytest.mark.parametrize("model", MODELS)
def test_closed_forms_match_lapack(model):
    c = make(model)
    rng = np.random.default_rng(3)
    for _ in range(50):
        x = boundary_sample(c, rng)
        x[2] *= 1.3  # strictly inside
        P = lmi_block(c, x)
        assert cone_margin(c, x) == pytest.approx(np.linalg.eigvalsh(P).min(), abs=1e-12)
        sign, logdet = np.linalg.slogdet(P)
        assert sign > 0
        assert log_det_block(c, x) == pytest.approx(logdet, rel=1e-10, abs=1e-10)


@pytest.mark.parametrize("model", MODELS)
def test_dual_cone_closed_form_against_sampling(model):
    """s in K* iff s.x >= 0 for all x in K: check the closed form against boundary samples."""
    c = make(model)
    rng = np.random.default_rng(5)
    samples = np.array([boundary_sample(c, rng) for _ in range(4000)])
    for _ in range(200):
        s = rng.normal(size=c.dim)
        worst = (samples @ s / np.linalg.norm(samples, axis=1)).min()
        margin = dual_cone_margin(c, s)
        if margin > 1e-2:
            assert worst >= 0
        elif margin < -1e-2:
            assert worst < 0


def test_lmi_matrix_is_block_diagonal():
    cs = [make("pcwf"), make("sfce"), make("sfcl")]
    x = np.arange(11, dtype=float)
    P = lmi_matrix(cs, x)
    assert P.shape == (14, 14)
    assert np.allclose(P[:3, :3], explicit_block(cs[0], x[:3]))
    assert np.allclose(P[3:7, 3:7], explicit_block(cs[1], x[3:7]))
    assert np.allclose(P[7:, 7:], explicit_block(cs[2], x[7:]))
    assert not P[:3, 3:].any()


def test_contact_frame_is_orthonormal_right_handed_and_canonical():
    c = Contact([0, 0, 0], [0, 0, 2.0])
    R = c.frame
    assert np.allclose(R.T @ R, np.eye(3))
    assert np.allclose(np.cross(R[:, 0], R[:, 1]), R[:, 2])
    assert np.allclose(c.normal, [0, 0, 1])
    assert np.allclose(R[:, 0], [1, 0, 0])  # argmin |n_k| -> first on ties
    c2 = Contact([0, 0, 0], [1.0, 0.2, 0.1])
    assert abs(c2.frame[2, 0]) > 0.9  # e_z is the least-aligned axis
    c3 = Contact([0, 0, 0], [0, 0, 1], t1=[1, 1, 5])
    assert np.allclose(c3.frame[:, 0], np.array([1, 1, 0]) / np.sqrt(2))


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(position=[0, np.nan, 0], normal=[0, 0, 1]), "position"),
        (dict(position=[0, 0], normal=[0, 0, 1]), "position"),
        (dict(position=[0, 0, 0], normal=[0, 0, 0]), "normal"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], mu=0), "mu"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], mu=-1), "mu"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="sfce"), "mu_t"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="sfcl", mu_t=0), "mu_t"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], model="soft"), "model"),
        (dict(position=[0, 0, 0], normal=[0, 0, 1], t1=[0, 0, 3]), "t1"),
    ],
)
def test_invalid_contacts_name_the_field(kwargs, field):
    with pytest.raises(InvalidInputError) as info:
        Contact(**kwargs)
    assert info.value.field == field
    assert field in str(info.value)


@pytest.mark.parametrize("model", MODELS)
def test_dual_arrow_pieces_describe_the_dual_cone(model):
    from handgrasp.core.cones import dual_arrow_pieces

    c = make(model)
    rng = np.random.default_rng(6)
    for _ in range(500):
        s = rng.normal(size=c.dim)
        inside = all(p.c @ s - np.linalg.norm(p.D @ s) >= 0 for p in dual_arrow_pieces(c))
        assert inside == (dual_cone_margin(c, s) >= 0)


def test_grasp_map_columns_follow_the_design():
    """G's columns written one by one from docs/concepts.md: [t1; p x t1], [t2; p x t2], [n; p x n], [0; n]."""
    from handgrasp import Grasp

    rng = np.random.default_rng(21)
    contacts = [
        Contact(rng.normal(size=3), rng.normal(size=3), m, 0.5, None if m == "pcwf" else 0.02)
        for m in ("pcwf", "sfce", "sfcl", "pcwf")
    ]
    cols = []
    for c in contacts:
        for d in c.frame.T:
            cols.append(np.concatenate([d, np.cross(c.position, d)]))
        if c.model != "pcwf":
            cols.append(np.concatenate([np.zeros(3), c.normal]))
    assert np.allclose(Grasp(tuple(contacts)).G, np.array(cols).T, atol=1e-15)
