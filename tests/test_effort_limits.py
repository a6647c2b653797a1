"""Effort limits of a hand grasp: a number, a mapping joint -> number or [lower, upper], a list in
model order of numbers or pairs; in documents and in the API."""

from __future__ import annotations

import numpy as np
import pytest

from handgrasp.core.exceptions import InvalidInputError
from handgrasp.core.solve import check_existence
from handgrasp.files.hand_document import spec_from_hand_document
from handgrasp.hand.hand_grasp import effort_bounds
from handgrasp.hand.model import load_hand


@pytest.fixture(scope="module")
def three():
    return load_hand("three_finger_hand")


def _doc(**changes):
    doc = {
        "hand": "three_finger_hand",
        "posture": [0.0] * 9,
        "object": {"type": "sphere", "radius": 0.03, "position": [0, 0, 0.12], "mass": 0.1},
        "contacts": [{"finger": f, "mu": 0.5} for f in ("f0", "f1", "f2")],
    }
    doc.update(changes)
    return doc


def test_the_forms_of_effort_limits(three):
    urdf = np.array(three.effort_limits)
    lo, hi = effort_bounds(three, None)
    np.testing.assert_array_equal(hi, urdf) and np.testing.assert_array_equal(lo, -urdf)
    lo, hi = effort_bounds(three, 0.5)
    assert np.all(hi == 0.5) and np.all(lo == -0.5)
    lo, hi = effort_bounds(three, {"f0_j1": 0.2, "f1_j2": [-0.1, 0.3]})
    j0, j1 = three.joint_index("f0_j1"), three.joint_index("f1_j2")
    assert (lo[j0], hi[j0], lo[j1], hi[j1]) == (-0.2, 0.2, -0.1, 0.3)
    others = [i for i in range(three.n) if i not in (j0, j1)]
    np.testing.assert_array_equal(hi[others], urdf[others])
    pairs = [[-0.1 * (i + 1), 0.2] for i in range(three.n)]
    lo, hi = effort_bounds(three, pairs)
    np.testing.assert_allclose(lo, [-0.1 * (i + 1) for i in range(three.n)]) and np.all(hi == 0.2)
    lo, hi = effort_bounds(three, [0.3] * three.n)
    assert np.all(hi == 0.3) and np.all(lo == -0.3)


@pytest.mark.parametrize(
    "value, field",
    [
        ({"f0_j1": [0.3, 0.1]}, "effort_limits.f0_j1"),
        ({"f0_j9": [0.0, 0.1]}, "effort_limits.f0_j9"),
        ({"f0_j1": -1.0}, "effort_limits.f0_j1"),
        ([[0, 1]] * 3, "effort_limits"),
    ],
)
def test_bad_effort_limits_name_the_field(three, value, field):
    with pytest.raises(InvalidInputError) as err:
        effort_bounds(three, value)
    assert err.value.field == field


def test_asymmetric_limits_in_a_document_bound_the_right_side(tmp_path):
    """f0's first joint must give about +0.37 N m to hold 0.1 kg (see test_hand_grasp): an upper
    limit of 0.02 blocks the payload, a lower limit of -0.02 does not."""
    spec = spec_from_hand_document(_doc(effort_limits={"f0_j1": [-1.0, 0.02]}), tmp_path)
    assert not check_existence(spec.grasp, spec.wrench, spec.bounds).feasible
    spec = spec_from_hand_document(_doc(effort_limits={"f0_j1": [-0.02, 1.0]}), tmp_path)
    assert spec.bounds.effort_lower[0] == -0.02 and spec.bounds.effort_upper[0] == 1.0
    assert check_existence(spec.grasp, spec.wrench, spec.bounds).feasible
    # a pair equal to the symmetric number gives the same bounds
    a = spec_from_hand_document(_doc(effort_limits={"f0_j1": [-0.5, 0.5]}), tmp_path).bounds
    b = spec_from_hand_document(_doc(effort_limits={"f0_j1": 0.5}), tmp_path).bounds
    np.testing.assert_array_equal(a.effort_lower, b.effort_lower)
    np.testing.assert_array_equal(a.effort_upper, b.effort_upper)


def test_hand_with_limits_is_the_api_route(three):
    hand = three.with_limits(effort_limits={"f0_j1": 0.25})
    assert hand.effort_limits[three.joint_index("f0_j1")] == 0.25
    assert "with_limits" in (effort_bounds.__doc__ or "")
