"""Posture sweep studies: a hand grasp document, parameters varied over a grid or random
samples, contact IK per sample, the analyses in batches, results in a Parquet table.

The spec format is documented in :mod:`handgrasp.sweep.spec`; the command line is
``handgrasp sweep SPEC --out DIR`` and ``handgrasp plot DIR --x ... --value ...``
(:mod:`handgrasp.sweep.command`). Importing this package is cheap: the hand, Pinocchio,
pyarrow and Dask are loaded where they are used.
"""

from __future__ import annotations

from typing import Any

_LAZY = {
    "SweepSpec": "handgrasp.sweep.spec",
    "SweepSpecError": "handgrasp.sweep.paths",
    "load_sweep_spec": "handgrasp.sweep.spec",
    "parse_sweep_spec": "handgrasp.sweep.spec",
    "run_sweep": "handgrasp.sweep.driver",
    "prepare": "handgrasp.sweep.driver",
    "SweepReport": "handgrasp.sweep.driver",
    "SweepWorkers": "handgrasp.sweep.engines",
    "read_table": "handgrasp.sweep.storage",
    "SweepStorageError": "handgrasp.sweep.storage",
    "plot_sweep": "handgrasp.sweep.plots",
}

__all__ = list(_LAZY)


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        from importlib import import_module

        return getattr(import_module(_LAZY[name]), name)
    raise AttributeError(f"module 'handgrasp.sweep' has no attribute {name!r}")
