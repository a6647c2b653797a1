"""Small vector helpers on arrays of 3-vectors, without NumPy's per-call overheads.

``cross`` is the formula of ``np.cross`` (``a1 b2 - a2 b1``, ...: the same numbers) for
arrays of any leading shape; ``skew`` gives the matrices ``[r]x`` of many vectors at once.
"""

from __future__ import annotations

import numpy as np


def cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise ``a x b`` over the last axis, broadcasting the others."""
    a0, a1, a2 = a[..., 0], a[..., 1], a[..., 2]
    b0, b1, b2 = b[..., 0], b[..., 1], b[..., 2]
    return np.stack([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0], axis=-1)


def skew(r: np.ndarray) -> np.ndarray:
    """Skew matrices ``(..., 3, 3)`` with ``skew(r) @ v = r x v`` of the vectors ``r (..., 3)``."""
    S = np.zeros(r.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -r[..., 2], r[..., 1]
    S[..., 1, 0], S[..., 1, 2] = r[..., 2], -r[..., 0]
    S[..., 2, 0], S[..., 2, 1] = -r[..., 1], r[..., 0]
    return S
