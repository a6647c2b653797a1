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
