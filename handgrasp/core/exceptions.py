"""Exceptions of handgrasp: one root, specific subclasses with actionable messages."""

from __future__ import annotations

from typing import Any


class HandgraspError(Exception):
    """Root of every error handgrasp raises on purpose."""


class InvalidInputError(HandgraspError, ValueError):
    """A user-supplied value is invalid. ``field`` names it, ``value`` is what was given."""

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}: {reason} (got {_short(value)})")


class GraspFileError(HandgraspError):
    """A grasp file cannot be read or parsed."""


class SolverNotAvailableError(HandgraspError, ImportError):
    """A solver backend or one of its optional packages is not installed."""


class UnknownSolverError(HandgraspError, ValueError):
    """A solver name that handgrasp does not know."""


class SolverError(HandgraspError):
    """A backend failed; the original exception is chained as ``__cause__``."""


class SimulationError(HandgraspError, ValueError):
    """A grasp the physics simulation (MuJoCo) cannot pose as given: a contact model without a
    MuJoCo counterpart (``sfcl``), an object without a mass, a fingertip MuJoCo has no body
    for. ``field`` names what is wrong, ``value`` is what was given."""

    def __init__(self, field: str, value: Any, reason: str) -> None:
        self.field = field
        self.value = value
        self.reason = reason
        super().__init__(f"{field}: {reason} (got {_short(value)})")


def _plain(value: Any) -> Any:
    """``value`` with numpy arrays and scalars (also inside lists, tuples, dicts) as plain Python."""
    if type(value).__module__ == "numpy" and hasattr(value, "tolist"):
        return value.tolist()
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


def _short(value: Any, limit: int = 80) -> str:
    """``repr`` of ``value`` cut to ``limit`` characters; numpy arrays print as plain lists."""
    text = repr(_plain(value))
    return text if len(text) <= limit else text[: limit - 3] + "..."
