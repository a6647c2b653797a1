"""numba's caches of the compiled kernels, dropped when a source they compile from changes.

numba keys a cached kernel on its own source file alone. A kernel that calls into another
module (``setup_kernels`` runs ``pd_kernels``' method) or reads a constant of ``constants.py``
keeps its old compiled code after those files change (an edit, a ``git pull`` of an editable
install), so two paths to one answer could run two versions of a method. Before the first
kernel is defined, :func:`drop_stale_caches` compares a hash of every source the kernels compile
from with the one stored beside the caches, and removes the caches when it differs: they are
then compiled afresh, once. With ``NUMBA_CACHE_DIR`` set (caches elsewhere) or a read-only
install it does nothing.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

#: The modules whose code the cached kernels are compiled from.
SOURCES = (
    "constants.py",
    "linalg_kernels.py",
    "kernels.py",
    "barrier_kernels.py",
    "pd_kernels.py",
    "setup_kernels.py",
    "block_kernels.py",
    "block_closure.py",
    "block_existence.py",
)
#: The file beside the caches that holds the hash of :data:`SOURCES` they were compiled from.
STAMP = "kernel_sources.sha1"


def sources_digest(folder: Path) -> str:
    """The SHA-1 of the kernel sources in ``folder`` (names and bytes)."""
    digest = hashlib.sha1()
    for name in SOURCES:
        digest.update(name.encode())
        try:
            digest.update((folder / name).read_bytes())
        except OSError:
            digest.update(b"missing")
    return digest.hexdigest()


def drop_stale_caches(folder: Path | None = None) -> bool:
    """Remove numba's caches in ``folder/__pycache__`` (default: this package's) when the kernel
    sources changed since they were written; True when it removed them."""
    if os.environ.get("NUMBA_CACHE_DIR"):
        return False
    folder = Path(__file__).resolve().parent if folder is None else folder
    cache = folder / "__pycache__"
    stamp = cache / STAMP
    digest = sources_digest(folder)
    try:
        if stamp.read_text() == digest:
            return False
    except OSError:
        pass
    try:
        cache.mkdir(exist_ok=True)
        for entry in list(cache.glob("*.nbi")) + list(cache.glob("*.nbc")):
            entry.unlink(missing_ok=True)
        stamp.write_text(digest)
    except OSError:  # a read-only install: numba cannot cache here either
        return False
    return True
