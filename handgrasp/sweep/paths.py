"""Paths into a hand grasp document, as sweep parameters name them: ``object.position[2]``,
``contacts[*].mu``, ``posture.joint_1.0``. :func:`resolve_path` checks a path against the
base document and gives its steps, :func:`assign` puts a value there (in a copy),
:func:`path_text` writes the steps back. The spec format: :mod:`handgrasp.sweep.spec`.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any

from ..core.exceptions import InvalidInputError
from ..files.hand_document import HAND_DOCUMENT_KEYS
from ..files.stance_document import STANCE_DOCUMENT_KEYS

#: Keys of a hand grasp document (the base of a sweep).
DOCUMENT_KEYS = HAND_DOCUMENT_KEYS
#: Keys of the base document a sweep does not vary.
FIXED_KEYS = ("hand", "ik", "name", "description")


#: Per kind of base document: its keys, the keys fixed for a sweep, its name, why they are fixed,
#: and the contacts' other sweepable key.
_KINDS = {
    "hand": (DOCUMENT_KEYS, FIXED_KEYS, "hand grasp document", "the hand and the fingers in contact do not vary", "t1"),
    "stance": (
        STANCE_DOCUMENT_KEYS,
        ("robot", "name", "description"),
        "stance document",
        "the robot and the feet in contact do not vary",
        "radius",
    ),
}


class SweepSpecError(InvalidInputError):
    """A sweep spec that cannot run; ``field`` names the part at fault."""


def _fail(where: str, value: Any, reason: str) -> SweepSpecError:
    return SweepSpecError(where, value, reason)


# ---------------------------------------------------------------------------------------------
# Paths


@dataclass(frozen=True)
class Step:
    """One step of a resolved path: a mapping key, a list index, or every list item (``*``)."""

    key: str | None = None
    index: int | None = None
    every: bool = False

    def text(self) -> str:
        if self.key is not None:
            return self.key
        return "[*]" if self.every else f"[{self.index}]"


_TOKEN = re.compile(r"\[(\*|-?\d+)\]|([^.\[\]]+)|(\.)")


@dataclass(frozen=True)
class _Token:
    name: str | None = None  # a key (or part of a dotted key)
    index: int | None = None  # a list index
    every: bool = False  # [*]


def _tokens(path: str) -> list[_Token]:
    """``'contacts[*].mu'`` -> name ``contacts``, every item, name ``mu``."""
    where = f"parameters.{path}"
    out: list[_Token] = []
    pos = 0
    after_dot = True  # a name must come next (at the start, or after a '.')
    while pos < len(path):
        m = _TOKEN.match(path, pos)
        if m is None:
            raise _fail(where, path, f"cannot read the path at character {pos + 1}")
        index, name, _dot = m.groups()
        if name is not None:
            if not after_dot:
                raise _fail(where, path, "put a '.' between a ']' and the next key")
            out.append(_Token(name=name))
            after_dot = False
        elif index is not None:
            if after_dot:
                raise _fail(where, path, "an index [i] must follow a key")
            out.append(_Token(every=True) if index == "*" else _Token(index=int(index)))
        else:
            if after_dot:
                raise _fail(where, path, "empty key (two dots, or a leading dot)")
            after_dot = True
        pos = m.end()
    if not out or after_dot:
        raise _fail(where, path, "empty path or a trailing dot")
    return out


def resolve_path(doc: Mapping[str, Any], path: str, kind: str = "hand") -> tuple[Step, ...]:
    """The steps of ``path`` in ``doc``. Keys may contain dots (joint names): at a mapping the
    longest run of dotted names that is one of its keys is taken; a key not in the mapping
    (one the sweep adds) takes every name up to the end and must be the last step. ``kind``:
    ``hand`` (a hand grasp document) or ``stance`` (a stance document), whose keys it checks."""
    DOCUMENT_KEYS, FIXED_KEYS, what, fixed_why, other = _KINDS[kind]
    tokens = _tokens(path)
    where = f"parameters.{path}"
    steps: list[Step] = []
    node: Any = doc
    i = 0

    def done(extra: Step | None = None) -> str:
        return path_text(steps + ([extra] if extra else [])) or "the document"

    while i < len(tokens):
        tok = tokens[i]
        if tok.name is not None:
            if not isinstance(node, Mapping):
                raise _fail(where, path, f"{done()} is not a mapping in the base document, it has no key {tok.name!r}")
            j = i
            while j < len(tokens) and tokens[j].name is not None:
                j += 1
            names = [str(t.name) for t in tokens[i:j]]
            key, used = None, 0
            for end in range(len(names), 0, -1):
                candidate = ".".join(names[:end])
                if candidate in node:
                    key, used = candidate, end
                    break
            if key is None and not steps:  # the document's own keys have no dots
                key, used = names[0], 1
            elif key is None:
                key, used = ".".join(names), len(names)
            if not steps and key not in DOCUMENT_KEYS:
                raise _fail(
                    where,
                    path,
                    f"unknown key {key!r}; keys of a {what}: {', '.join(sorted(DOCUMENT_KEYS))}",
                )
            if key not in node:
                j = i + used
                if j < len(tokens):
                    raise _fail(
                        where,
                        path,
                        f"{done(Step(key=key))} is not in the base document, so nothing inside it can be swept; "
                        "sweep the whole value or add it to the base",
                    )
            steps.append(Step(key=key))
            node = node.get(key)
            i += used
        else:
            if not isinstance(node, list):
                item = "[*]" if tok.every else f"[{tok.index}]"
                raise _fail(where, path, f"{done()} is not a list in the base document, it has no item {item}")
            if tok.every:
                steps.append(Step(every=True))
                node = node[0] if node else None
            else:
                n = len(node)
                assert tok.index is not None
                if not -n <= tok.index < n:
                    raise _fail(where, path, f"index {tok.index} is out of range: {done()} has {n} items")
                steps.append(Step(index=tok.index % n))
                node = node[tok.index % n]
            i += 1
    top = steps[0].key
    if top not in DOCUMENT_KEYS:
        raise _fail(
            where, path, f"unknown key {top!r}; keys of a {what}: {', '.join(sorted(DOCUMENT_KEYS))}"
        )
    if top in FIXED_KEYS:
        raise _fail(where, path, f"{top!r} is fixed for a sweep ({fixed_why})")
    member, members = ("finger", "fingers") if kind == "hand" else ("foot", "feet")
    if top in ("contacts", "fingers", "feet") and (len(steps) == 1 or (len(steps) == 3 and steps[2].key == member)):
        why = f"the {members} in contact are fixed for a sweep; sweep their model, mu, mu_t or {other}"
        raise _fail(where, path, why)
    return tuple(steps)


def assign(doc: Any, steps: Sequence[Step], value: Any) -> Any:
    """A copy of ``doc`` with ``value`` at ``steps``; only the containers on the path are copied."""
    if not steps:
        return value
    step, rest = steps[0], steps[1:]
    if step.key is not None:
        out = dict(doc)
        out[step.key] = assign(doc.get(step.key), rest, value)
        return out
    items = list(doc)
    if step.every:
        return [assign(item, rest, value) for item in items]
    items[step.index] = assign(items[step.index], rest, value)  # type: ignore[index]
    return items


def path_text(steps: Sequence[Step]) -> str:
    out = ""
    for s in steps:
        if s.key is not None:
            out += ("." if out else "") + s.key
        else:
            out += s.text()
    return out


