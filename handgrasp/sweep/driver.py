"""Run a sweep: check the spec, open the results folder, compute the missing chunks on an
engine with a progress bar, and assemble the table.

    from handgrasp.sweep import run_sweep
    report = run_sweep("examples/sweeps/allegro_spheres.yaml", "out/allegro", workers=2)
    print(report.table_path, report.statuses)
"""

from __future__ import annotations

import hashlib
import sys
import time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..core.exceptions import InvalidInputError
from .engines import SweepWorkers, make_engine
from .runner import _CONTEXTS, chunk_task, load_spec_hand, make_context, table_columns
from .samples import validate
from .spec import FORMAT_VERSION, SweepSpec, SweepSpecError, load_sweep_spec
from .storage import SweepStore


@dataclass(frozen=True)
class PreparedSweep:
    """A checked spec, its hand and its hash (what identifies its results)."""

    spec: SweepSpec
    hand: Any
    spec_hash: str


@dataclass(frozen=True)
class SweepReport:
    """What a run did: where the table is, how many chunks it computed and found done, the
    row statuses, the wall time [s] and the engine."""

    directory: Path
    table_path: Path
    csv_path: Path | None
    n_samples: int
    n_chunks: int
    computed_chunks: int
    resumed_chunks: int
    statuses: dict[str, int] = field(default_factory=dict)
    seconds: float = 0.0
    engine: str = ""
    workers: int = 1

    def summary(self) -> str:
        counts = ", ".join(f"{k} {v}" for k, v in sorted(self.statuses.items()))
        return (
            f"{self.n_samples} samples in {self.n_chunks} chunks ({self.computed_chunks} computed, "
            f"{self.resumed_chunks} already done) in {self.seconds:.1f} s on {self.engine}"
            f"{f' ({self.workers} workers)' if self.engine != 'serial' else ''}; rows: {counts}; "
            f"table: {self.table_path}"
        )


def prepare(spec: str | Path | SweepSpec, chunk_size: int | None = None) -> PreparedSweep:
    """Read and check a spec before any work: paths, values, the hand, every parameter value."""
    if not isinstance(spec, SweepSpec):
        spec = load_sweep_spec(spec, chunk_size)
    elif chunk_size is not None and chunk_size != spec.chunk_size:
        payload = dict(spec.to_payload(), chunk_size=chunk_size)
        spec = SweepSpec.from_payload(payload)
    try:
        hand = load_spec_hand(spec)
    except InvalidInputError as err:
        raise SweepSpecError(f"base.{err.field}", err.value, err.reason) from err
    validate(spec, hand)
    urdf = Path(hand.urdf_path)
    extra = {"urdf": hashlib.sha256(urdf.read_bytes()).hexdigest() if urdf.is_file() else str(urdf)}
    return PreparedSweep(spec, hand, spec.spec_hash(extra))


def _progress(total: int, initial: int, desc: str, enabled: bool) -> Any:
    try:
        from tqdm import tqdm
    except ImportError:  # pragma: no cover - tqdm is in the sweep extra
        enabled = False
    if not enabled:
        return _NoBar()
    return tqdm(
        total=total, initial=initial, unit="sample", desc=desc, file=sys.stderr, dynamic_ncols=True, smoothing=0.05
    )


class _NoBar:
    def update(self, n: int) -> None:
        pass

    def close(self) -> None:
        pass


def run_sweep(
    spec: str | Path | SweepSpec | PreparedSweep,
    out: str | Path,
    *,
    csv: bool = False,
    workers: int | None = None,
    engine: str | SweepWorkers = "local",
    scheduler: str | None = None,
    chunk_size: int | None = None,
    progress: bool = True,
    overwrite: bool = False,
) -> SweepReport:
    """Compute every chunk of ``spec`` not yet in ``out`` and write ``out/results.parquet``.

    engine: ``local`` (a process pool of ``workers``, default all cores; this process for one
    worker), ``serial``, ``dask`` (the cluster at ``scheduler``, else a LocalCluster of
    ``workers`` processes), or a :class:`~handgrasp.sweep.engines.SweepWorkers` pool kept
    between sweeps; chunk_size overrides the spec's (it is part of the spec: results of
    another chunk size are another sweep).
    """
    start = time.perf_counter()
    prepared = spec if isinstance(spec, PreparedSweep) else prepare(spec, chunk_size)
    s, spec_hash = prepared.spec, prepared.spec_hash
    payload = s.to_payload()
    store = SweepStore(out, spec_hash, s.n_samples, s.n_chunks, s.chunk_size)
    from .. import __version__

    manifest = {
        "format": FORMAT_VERSION,
        "spec_hash": spec_hash,
        "name": s.name,
        "description": s.description,
        "source": s.source,
        "n_samples": s.n_samples,
        "n_chunks": s.n_chunks,
        "chunk_size": s.chunk_size,
        "parameters": [p.path for p in s.parameters],
        "columns": table_columns(s, prepared.hand),
        "spec": payload,
        "handgrasp": __version__,
    }
    store.open(manifest, overwrite=overwrite)
    done = store.done_chunks()
    missing = [c for c in range(s.n_chunks) if c not in done]
    eng = make_engine(engine, workers, scheduler, len(missing))
    if eng.name == "serial" and spec_hash not in _CONTEXTS:
        _CONTEXTS[spec_hash] = make_context(SweepSpec.from_payload(payload), prepared.hand)
    done_rows = sum(store.expected_rows(c) for c in done)
    bar = _progress(s.n_samples, done_rows, s.name or "sweep", progress)
    computed = 0

    def on_result(task: Any, table: Any) -> None:
        nonlocal computed
        store.write_chunk(task.chunk, table)
        computed += 1
        bar.update(table.num_rows)

    try:
        if missing:
            tasks = (chunk_task(s, spec_hash, c, payload) for c in missing)
            eng.run(list(tasks), on_result)
    finally:
        bar.close()
    table_path = store.assemble(csv=csv)
    import pyarrow.parquet as pq

    statuses = Counter(pq.read_table(table_path, columns=["status"]).column("status").to_pylist())
    return SweepReport(
        Path(out),
        table_path,
        Path(out) / "results.csv" if csv else None,
        s.n_samples,
        s.n_chunks,
        computed,
        len(done),
        dict(statuses),
        time.perf_counter() - start,
        eng.name,
        getattr(eng, "workers", 1),
    )
