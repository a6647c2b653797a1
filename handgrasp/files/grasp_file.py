"""Grasp files (JSON or YAML): plain grasps (docs/grasp_files.md), and hand grasps.

A document with a ``hand`` key is a hand grasp (URDF hand, posture, object; see
``handgrasp.hand.hand_grasp``), one with a ``robot`` key a stance (``handgrasp.robot.stance``);
any other is a plain grasp::

    {"contacts": [{"position": [0, 0, -1], "normal": [0, 0, 1], "model": "sfce",
                   "mu": 0.5, "mu_t": 0.05, "t1": [1, 0, 0]}],
     "wrench": [0, 0, -9.81, 0, 0, 0], "force_bounds": [-10, 10],
     "jacobian": [[...]], "gravity": [...], "effort_bounds": [[...], [...]],
     "weights": [1.0]}
"""

from __future__ import annotations

import dataclasses
import json
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

from ..core.contacts import Contact
from ..core.exceptions import GraspFileError, InvalidInputError
from ..core.grasp import Grasp
from ..core.problems import Bounds, as_wrench
from ..core.spec import GraspSpec
from ..core.validate import require_numbers

PLAIN_FIELDS = {
    "contacts",
    "wrench",
    "force_bounds",
    "jacobian",
    "gravity",
    "effort_bounds",
    "weights",
    "joint_names",
    "name",
    "description",
}
CONTACT_FIELDS = {"position", "normal", "model", "mu", "mu_t", "t1", "name"}


def read_document(path: str | Path) -> dict[str, Any]:
    """Read a JSON or YAML file into a mapping; errors name the file and the problem."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise GraspFileError(f"{path}: no such file") from None
    except IsADirectoryError:
        raise GraspFileError(f"{path}: is a directory, not a grasp file") from None
    except (OSError, UnicodeDecodeError) as err:
        raise GraspFileError(f"{path}: cannot read: {err}") from None
    if path.suffix.lower() in (".yaml", ".yml"):
        import yaml

        try:
            document = yaml.safe_load(text)
        except yaml.YAMLError as err:
            mark = getattr(err, "problem_mark", None)
            where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark else ""
            raise GraspFileError(f"{path}: invalid YAML{where}: {getattr(err, 'problem', err)}") from None
    else:
        try:
            document = json.loads(text)
        except json.JSONDecodeError as err:
            raise GraspFileError(f"{path}: invalid JSON at line {err.lineno}, column {err.colno}: {err.msg}") from None
    if not isinstance(document, Mapping):
        raise GraspFileError(f"{path}: the top level must be a mapping (an object with 'contacts' or 'hand')")
    return dict(document)


def load_grasp_file(path: str | Path) -> GraspSpec:
    """Read a plain or hand grasp file into a :class:`GraspSpec`."""
    path = Path(path)
    document = read_document(path)
    if "hand" in document:
        from .hand_document import spec_from_hand_document

        spec = spec_from_hand_document(document, path.parent)
    elif "robot" in document:
        from .stance_document import stance_from_document

        spec = stance_from_document(document, path.parent).to_spec()
    else:
        spec = spec_from_document(document)
    return dataclasses.replace(spec, source=str(path), description=str(document.get("description", "")))


def _prefixed(prefix: str, err: InvalidInputError) -> InvalidInputError:
    return InvalidInputError(f"{prefix}.{err.field}" if prefix else err.field, err.value, err.reason)


def _matrix(name: str, value: Any, ndim: int) -> np.ndarray:
    require_numbers(name, value)
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "must be a rectangular array of numbers") from None
    if array.ndim != ndim:
        raise InvalidInputError(
            name, value, f"must be {'a list' if ndim == 1 else 'a matrix (list of rows)'} of numbers"
        )
    if not np.all(np.isfinite(array)):
        raise InvalidInputError(name, value, "must be finite (no NaN or infinity)")
    return array


def parse_contact(entry: Any, index: int) -> Contact:
    where = f"contacts[{index}]"
    if not isinstance(entry, Mapping):
        raise InvalidInputError(where, entry, "must be a mapping with position, normal, model, mu")
    unknown = set(entry) - CONTACT_FIELDS
    if unknown:
        raise InvalidInputError(
            f"{where}.{sorted(unknown)[0]}",
            entry[sorted(unknown)[0]],
            f"unknown field; known: {', '.join(sorted(CONTACT_FIELDS))}",
        )
    for required in ("position", "normal"):
        if required not in entry:
            raise InvalidInputError(f"{where}.{required}", None, "is required")
    try:
        return Contact(
            entry["position"],
            entry["normal"],
            entry.get("model", "pcwf"),
            entry.get("mu", 0.5),
            entry.get("mu_t"),
            entry.get("t1"),
        )
    except InvalidInputError as err:
        raise _prefixed(where, err) from None


def spec_from_document(document: Mapping[str, Any]) -> GraspSpec:
    """A plain grasp document (docs/grasp_files.md) as a :class:`GraspSpec`."""
    unknown = set(document) - PLAIN_FIELDS
    if unknown:
        key = sorted(unknown)[0]
        raise InvalidInputError(key, document[key], f"unknown field; known: {', '.join(sorted(PLAIN_FIELDS))}")
    entries = document.get("contacts")
    if not isinstance(entries, list) or not entries:
        raise InvalidInputError("contacts", entries, "must be a non-empty list of contacts")
    grasp = Grasp(tuple(parse_contact(e, i) for i, e in enumerate(entries)))
    m = grasp.m
    wrench = None
    if document.get("wrench") is not None:
        wrench = as_wrench(_matrix("wrench", document["wrench"], 1))
    lower = upper = None
    if document.get("force_bounds") is not None:
        fb = document["force_bounds"]
        if not isinstance(fb, list) or len(fb) != 2:
            raise InvalidInputError("force_bounds", fb, "must be [lower, upper] (numbers or lists of m numbers)")
        lower, upper = (_force_bound(f"force_bounds[{i}]", v, m) for i, v in enumerate(fb))
        if np.any(np.asarray(lower) > np.asarray(upper)):
            raise InvalidInputError("force_bounds", fb, "lower bound above upper bound")
    J = g = tau_l = tau_u = None
    if document.get("jacobian") is not None:
        J = _matrix("jacobian", document["jacobian"], 2)
        if J.shape[0] != m:
            raise InvalidInputError(
                "jacobian", f"{J.shape[0]} x {J.shape[1]}", f"must have m = {m} rows, one per contact wrench component"
            )
        n = J.shape[1]
        if document.get("gravity") is not None:
            g = _matrix("gravity", document["gravity"], 1)
            if g.shape != (n,):
                raise InvalidInputError(
                    "gravity", document["gravity"], f"must have n = {n} numbers (the Jacobian's columns)"
                )
        eb = document.get("effort_bounds")
        if eb is not None:
            if not isinstance(eb, list) or len(eb) != 2:
                raise InvalidInputError("effort_bounds", eb, "must be [lower, upper], each n numbers")
            tau_l, tau_u = (_vector_or_scalar(f"effort_bounds[{i}]", v, n) for i, v in enumerate(eb))
            if np.any(tau_l > tau_u):
                raise InvalidInputError("effort_bounds", eb, "lower bound above upper bound")
    else:
        for key in ("gravity", "effort_bounds"):
            if document.get(key) is not None:
                raise InvalidInputError(key, document[key], "needs a 'jacobian'")
    bounds = Bounds(lower, upper, J, g, tau_l, tau_u)
    weights = None
    if document.get("weights") is not None:
        weights = _matrix("weights", document["weights"], 1)
        if weights.shape != (grasp.k,):
            raise InvalidInputError("weights", document["weights"], f"must have one number per contact ({grasp.k})")
        if np.any(weights < 0):
            raise InvalidInputError("weights", document["weights"], "must be >= 0")
    joint_names = None
    if document.get("joint_names") is not None:
        joint_names = tuple(str(n) for n in document["joint_names"])
        if J is None or len(joint_names) != J.shape[1]:
            raise InvalidInputError("joint_names", document["joint_names"], "must name each Jacobian column")
    return GraspSpec(grasp, wrench, bounds, weights, joint_names)


def _force_bound(name: str, value: Any, m: int) -> np.ndarray | float:
    if isinstance(value, (int, float)) and not isinstance(value, bool):
        if np.isnan(value):
            raise InvalidInputError(name, value, "must not be NaN")
        return float(value)
    return _vector_or_scalar(name, value, m, allow_inf=True)


def _vector_or_scalar(name: str, value: Any, n: int, allow_inf: bool = True) -> np.ndarray:
    require_numbers(name, value)
    try:
        array = np.array(value, dtype=float)
    except (TypeError, ValueError):
        raise InvalidInputError(name, value, "must be numbers") from None
    if array.ndim == 0:
        array = np.full(n, float(array))
    if array.shape != (n,):
        raise InvalidInputError(name, value, f"must be a number or {n} numbers")
    if np.any(np.isnan(array)):
        raise InvalidInputError(name, value, "must not contain NaN")
    return array
