"""Every ``>>>`` example in the package's docstrings runs (doctest over every handgrasp module).

A module whose optional dependency is missing is skipped by name (it is reported, not hidden);
every other import error fails.
"""

from __future__ import annotations

import doctest
import importlib
import pkgutil

import pytest

import handgrasp

#: optional packages (extras) a module may need; a module failing to import one is skipped
OPTIONAL = {"meshcat", "dask", "distributed", "pyarrow", "tqdm", "numba", "threadpoolctl", "trimesh", "scs", "mujoco"}


def _module_names() -> list[str]:
    return ["handgrasp"] + sorted(m.name for m in pkgutil.walk_packages(handgrasp.__path__, "handgrasp."))


@pytest.mark.parametrize("name", _module_names())
def test_docstring_examples_run(name, monkeypatch, tmp_path):
    monkeypatch.chdir(tmp_path)  # examples must not depend on the current folder
    try:
        module = importlib.import_module(name)
    except ModuleNotFoundError as err:
        if err.name and err.name.split(".")[0] in OPTIONAL:
            pytest.skip(f"optional dependency {err.name} missing")
        raise
    finder = doctest.DocTestFinder(exclude_empty=True)
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    tests = [t for t in finder.find(module, name) if t.examples]
    for test in tests:
        runner.run(test)
    results = runner.summarize(verbose=False)
    assert results.failed == 0, f"{results.failed} of {results.attempted} docstring examples failed in {name}"


def test_the_package_has_examples():
    """The test above looks at something: the examples of viz and files.examples are found."""
    finder = doctest.DocTestFinder(exclude_empty=True)
    for name in ("handgrasp.viz", "handgrasp.files.examples"):
        module = importlib.import_module(name)
        assert any(t.examples for t in finder.find(module, name)), name
