"""Checks shared by the readers of grasp files and hand documents: numbers must be numbers."""

from __future__ import annotations

import numbers
from collections.abc import Mapping
from typing import Any

import numpy as np

from .exceptions import InvalidInputError


def is_number(value: Any) -> bool:
    """A real number (int, float, numpy scalar or 0-d array), not a bool and not text."""
    if isinstance(value, (bool, np.bool_)):
        return False
    if isinstance(value, np.ndarray):
        return value.ndim == 0 and value.dtype.kind in "iuf"
    return isinstance(value, numbers.Real)


def require_numbers(field: str, value: Any) -> None:
    """Raise :class:`InvalidInputError` naming ``field`` (and the index or key) when ``value``,
    a number or a nested list / mapping of numbers, holds text, a bool or ``None``.

    Only the kinds are checked here; shapes and ranges are checked where the value is used.
    """
    if isinstance(value, np.ndarray):
        if value.dtype.kind not in "iuf":
            raise InvalidInputError(field, value, "must be numbers")
        return
    if isinstance(value, Mapping):
        for key, item in value.items():
            require_numbers(f"{field}.{key}", item)
        return
    if isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            require_numbers(f"{field}[{i}]", item)
        return
    if not is_number(value):
        kind = "text" if isinstance(value, (str, bytes)) else type(value).__name__
        raise InvalidInputError(field, value, f"must be a number, not {kind}")
