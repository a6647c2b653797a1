"""Small API contracts of :class:`handgrasp.core.grasp.Grasp`."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp.core.contacts import Contact
from handgrasp.core.exceptions import InvalidInputError
from handgrasp.core.grasp import Grasp


def _grasp() -> Grasp:
    return Grasp((Contact([0, 0, 1], [0, 0, -1]), Contact([0, 0, -1], [0, 0, 1], "sfce", 0.5, 0.1)))


def test_normal_forces_of_no_force_is_an_input_error():
    g = _grasp()
    with pytest.raises(InvalidInputError) as err:
        g.normal_forces(None)  # the force of an infeasible result
    assert err.value.field == "x" and "no contact wrench" in str(err.value)


def test_normal_forces_checks_the_length():
    g = _grasp()
    with pytest.raises(InvalidInputError) as err:
        g.normal_forces(np.zeros(3))
    assert err.value.field == "x" and "m = 7" in str(err.value)


def test_normal_forces_picks_x3_of_each_contact():
    g = _grasp()
    x = np.arange(7.0)
    np.testing.assert_array_equal(g.normal_forces(x), [2.0, 5.0])
    np.testing.assert_array_equal(g.normal_forces(np.stack([x, 2 * x])), [[2.0, 5.0], [4.0, 10.0]])


def test_tiny_grasps_decide_range_without_overflow() -> None:
    """Contacts at 1e-158 m give row weights of 1e158: the range verdict and the separating
    wrench are computed on weights scaled to 1 (warnings are errors in this suite)."""
    import numpy as np

    from handgrasp import Contact, Grasp, check_existence

    grasp = Grasp((Contact([0.0, 0.0, 1.39e-158], [0.0, 0.0, 1.0], "pcwf", mu=1.0),))
    F = np.array([0.0, 0.0, 0.0, 0.0, 0.0, 1.0])  # a moment about z: not in range(G)
    assert not grasp.in_range(F) and grasp.range_residual(F) > 0.5
    result = check_existence(grasp, F)
    assert result.status == "infeasible" and result.verify_certificate()


def test_frames_and_grasp_maps_of_few_contacts_equal_the_vectorized_ones():
    """A grasp of a few contacts takes its frames and G on plain floats (contacts._frames_scalar,
    grasp._grasp_map_scalar); many at once take NumPy. The same operations in the same order:
    equal to the bit, given tangents, ties of the canonical tangent and soft contacts included."""
    from handgrasp.core.contacts import SCALAR_CONTACTS, contact_frames, layout_of
    from handgrasp.core.grasp import grasp_maps

    rng = np.random.default_rng(17)
    kinds = ("pcwf", "sfce", "sfcl")
    for trial in range(400):
        k = int(rng.integers(1, SCALAR_CONTACTS + 1))
        N = rng.normal(size=(k, 3)) * 10.0 ** rng.uniform(-3, 3)
        if trial % 5 == 0:
            N[0] = [1.0, -1.0, 0.0]  # a tie in |n_k|: the first index wins in both
        T = np.full((k, 3), np.nan)
        if trial % 3 == 0:
            T[-1] = rng.normal(size=3)
        n1, F1 = contact_frames(N, T)
        n2, F2 = contact_frames(N[None], T[None])
        assert np.array_equal(n1, n2[0]) and np.array_equal(F1, F2[0])
        layout = layout_of(tuple(kinds[i] for i in rng.integers(0, 3, size=k)))
        P = rng.normal(size=(k, 3))
        assert np.array_equal(grasp_maps(P, F1, layout), grasp_maps(P[None], F1[None], layout)[0])
    with pytest.raises(InvalidInputError, match=r"contacts\[0\].t1"):
        contact_frames(np.array([[0, 0, 1.0]]), np.array([[0, 0, 2.0]]))
