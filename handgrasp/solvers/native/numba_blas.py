"""numba's BLAS and LAPACK modules without the import of all of ``scipy.linalg``.

The first compiled kernel a process loads makes numba (0.68 here) check that
``scipy.linalg.cython_blas`` imports: numba takes its BLAS and LAPACK functions from SciPy's
two Cython modules ``cython_blas`` and ``cython_lapack``. Importing them the usual way runs
``scipy/linalg/__init__.py`` first, the whole of ``scipy.linalg`` (and SciPy's array-API layer,
which imports ``numpy.f2py``): about 0.2 s of every process's start, a sweep worker's or a
command's, for two extension modules that need nothing of it.

:func:`load_blas_modules` loads the two extension modules themselves, under their own names,
before numba looks for them; numba (and any Cython module that uses them) then finds them in
``sys.modules``. A later ``import scipy.linalg`` runs as usual and keeps these two modules (as
without numba, ``scipy.linalg.cython_blas`` is then an import away: ``from scipy.linalg import
cython_blas``, not an attribute of ``scipy.linalg`` from the start).
Where anything is not as expected (SciPy absent, another layout, ``scipy.linalg`` already
imported), it does nothing and numba imports them its own way.
"""

from __future__ import annotations

import importlib.machinery
import importlib.util
import sys
from pathlib import Path

#: The two Cython modules numba takes its BLAS and LAPACK functions from.
MODULES = ("scipy.linalg.cython_blas", "scipy.linalg.cython_lapack")


def load_blas_modules() -> bool:
    """Load :data:`MODULES` from their files without ``scipy.linalg``'s ``__init__``.
    True when both are in ``sys.modules`` afterwards."""
    if "scipy.linalg" in sys.modules or all(name in sys.modules for name in MODULES):
        return all(name in sys.modules for name in MODULES)
    try:
        scipy = importlib.util.find_spec("scipy")
        if scipy is None or not scipy.submodule_search_locations:
            return False
        folder = Path(next(iter(scipy.submodule_search_locations))) / "linalg"
        found = []
        for name in MODULES:
            files = [folder / (name.rsplit(".", 1)[1] + s) for s in importlib.machinery.EXTENSION_SUFFIXES]
            path = next((f for f in files if f.is_file()), None)
            if path is None:
                return False
            found.append((name, path))
        for name, path in found:
            if name in sys.modules:
                continue
            spec = importlib.util.spec_from_file_location(name, path)
            assert spec is not None and spec.loader is not None
            module = importlib.util.module_from_spec(spec)
            spec.loader.exec_module(module)
            sys.modules[name] = module
    except Exception:  # noqa: BLE001 - numba then imports them the usual way
        return False
    return True
