"""The native solver's two caches: what depends on one grasp alone, kept on the (immutable)
grasp; and what depends on read-only arrays (a ``Bounds``' rows, a grasp's barrier maps), kept
per array object."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

T = TypeVar("T")


def on_grasp(grasp: Any, key: str, make: Callable[[Any], T]) -> T:
    """``make(grasp)``, computed once per grasp and kept in its ``__dict__`` under ``key`` (a
    Grasp is immutable: safe to memoize; nothing downstream writes into what is kept)."""
    value = grasp.__dict__.get(key)
    if value is None:
        value = make(grasp)
        grasp.__dict__[key] = value
    return value


def per_object(cache: dict, objects: tuple, make: Callable[[], T], size: int, extra: tuple = ()) -> T:
    """``make()``, kept in ``cache`` per the identity of ``objects`` (and the hashable ``extra``):
    the entry holds the objects, so their ids stay theirs while it lives; the oldest entry is
    dropped beyond ``size``. Give only objects that cannot change (read-only arrays)."""
    key = tuple(id(o) for o in objects) + extra
    entry = cache.get(key)
    if entry is not None and all(a is b for a, b in zip(entry[0], objects)):
        return entry[1]
    value = make()
    if len(cache) >= size:
        cache.pop(next(iter(cache)))
    cache[key] = (objects, value)
    return value
