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
