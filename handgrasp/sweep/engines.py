"""Where the chunks of a sweep run: in this process, in a pool of processes on this machine,
or on a Dask distributed cluster. Every engine computes the same chunks with the same
function (:func:`~handgrasp.sweep.runner.compute_chunk`), so the results do not depend on it.

Each worker process uses one BLAS thread (``OMP_NUM_THREADS=1`` and friends set before it
starts, and ``threadpoolctl`` inside it): the batches are many small matrices, and one thread
per process is both the fastest and the deterministic choice.

A sample that raises is recorded as failed by the chunk itself. A worker process that dies
(a crash in compiled code, the kernel's OOM killer) takes its chunk with it: the chunks that
were running then are run again, one at a time, and a chunk that kills its worker when it
runs alone is computed sample by sample (each alone, without warm starts), so that the
sample at fault is recorded as failed with the reason and the others are computed.
"""

from __future__ import annotations

import atexit
import gc
import os
import sys
import uuid
from collections import deque
from collections.abc import Callable, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from typing import Any

from ..core.exceptions import HandgraspError
from .runner import ChunkTask, compute_chunk, failed_table

BLAS_ENV = (
    "OMP_NUM_THREADS",
    "OPENBLAS_NUM_THREADS",
    "MKL_NUM_THREADS",
    "VECLIB_MAXIMUM_THREADS",
    "NUMEXPR_NUM_THREADS",
    "NUMBA_NUM_THREADS",
)

OnResult = Callable[[ChunkTask, Any], None]


class EngineError(HandgraspError):
    """An engine cannot run (a missing package, a scheduler that does not answer)."""


_LIMITS: list[Any] = []


def limit_blas_threads() -> None:
    """One BLAS/OpenMP thread in this process from now on (worker processes)."""
    for name in BLAS_ENV:
        os.environ[name] = "1"
    if _LIMITS:
        return
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # the environment variables set before start-up do it
        _LIMITS.append(None)
        return
    _LIMITS.append(threadpool_limits(limits=1))


@contextmanager
def _blas_env():
    """Child processes started inside this block get one BLAS thread."""
    saved = {name: os.environ.get(name) for name in BLAS_ENV}
    os.environ.update({name: "1" for name in BLAS_ENV})
    try:
        yield
    finally:
        for name, value in saved.items():
            if value is None:
                os.environ.pop(name, None)
            else:
                os.environ[name] = value


def _merge(parts: Sequence[Any], task: ChunkTask) -> Any:
    import pyarrow as pa

    from .storage import META_CHUNK, META_HASH, META_TIMING

    table = pa.concat_tables([p.replace_schema_metadata(None) for p in parts])
    meta = {
        META_HASH: task.spec_hash.encode(),
        META_CHUNK: str(task.chunk).encode(),
        META_TIMING: b'{"isolated": true}',
    }
    return table.replace_schema_metadata(meta)


@dataclass
class _Scheduler:
    """The crash-handling bookkeeping shared by the pool and Dask engines."""

    on_result: OnResult
    pending: deque = field(default_factory=deque)  # tasks to run normally
    suspects: deque = field(default_factory=deque)  # tasks to run alone (were running at a crash)
    parts: dict[int, list[Any]] = field(default_factory=dict)  # chunk -> per-sample tables (isolation)
    originals: dict[int, ChunkTask] = field(default_factory=dict)

    def next_batch(self, inflight: int, capacity: int) -> list[ChunkTask]:
        """Tasks to start now: suspects only alone, the others up to ``capacity``."""
        if self.suspects:
            return [self.suspects.popleft()] if inflight == 0 else []
        out: list[ChunkTask] = []
        while self.pending and inflight + len(out) < capacity:
            out.append(self.pending.popleft())
        return out

    def done(self, task: ChunkTask, table: Any) -> None:
        if not task.isolated:
            self.on_result(task, table)
            return
        parts = self.parts[task.chunk]
        parts[self.originals[task.chunk].samples.index(task.samples[0])] = table
        if all(p is not None for p in parts):
            self.on_result(self.originals.pop(task.chunk), _merge(parts, task))
            del self.parts[task.chunk]

    def crashed(self, tasks: Sequence[ChunkTask], alone: bool, reason: str) -> None:
        """``tasks`` were running when a worker died; ``alone``: one task was running."""
        for task in tasks:
            if not alone:
                self.suspects.append(task)
            elif task.isolated:
                self.done(task, failed_table(task, f"the worker process died while computing this sample ({reason})"))
            else:
                self.originals[task.chunk] = task
                self.parts[task.chunk] = [None] * len(task.samples)
                self.suspects.extend(task.single(k) for k in range(len(task.samples)))

    @property
    def busy(self) -> bool:
        return bool(self.pending or self.suspects)


# ---------------------------------------------------------------------------------------------
# Engines


class SerialEngine:
    """Every chunk in this process, one after the other."""

    name = "serial"

    def __init__(self) -> None:
        self.workers = 1

    def run(self, tasks: Sequence[ChunkTask], on_result: OnResult) -> None:
        try:
            from threadpoolctl import threadpool_limits
        except ImportError:  # pragma: no cover
            threadpool_limits = None
        if threadpool_limits is None:
            for task in tasks:
                on_result(task, compute_chunk(task))
            return
        with threadpool_limits(limits=1):
            for task in tasks:
                on_result(task, compute_chunk(task))


def _init_pool_worker() -> None:
    """A pool worker's start: one BLAS thread, and a quick exit (:func:`_exit_now`)."""
    limit_blas_threads()
    atexit.register(_exit_now)


def _worker_chunk(task: ChunkTask) -> Any:
    """:func:`compute_chunk` in a pool worker. After the worker's first chunk (its imports,
    kernels and hand loaded), what it holds is frozen out of the garbage collector's passes
    (``gc.freeze``): a full pass over numba's and Pinocchio's objects took about 35 ms, every
    eight chunks of 256 samples here (about 20 us per sample)."""
    table = compute_chunk(task)
    if not gc.get_freeze_count():
        gc.freeze()
    return table


def _exit_now() -> None:
    """A pool worker's end without the interpreter's teardown of its modules (numba, Pinocchio,
    pyarrow: about 0.2 s here, which the pool's shutdown waits for). Its results are already
    sent (the pool's result queue writes at once) and its streams are flushed here. Exit
    handlers registered after it still run (last in, first out); those registered before it,
    the imported modules' own, are skipped."""
    for stream in (sys.stdout, sys.stderr):
        try:
            stream.flush()
        except (AttributeError, OSError, ValueError):  # closed or replaced streams
            pass
    os._exit(0)


class PoolEngine:
    """A pool of ``workers`` processes on this machine (``spawn``ed, one BLAS thread each),
    started for one sweep and shut down at its end (:class:`SweepWorkers`: kept between
    sweeps)."""

    name = "local"

    def __init__(self, workers: int) -> None:
        self.workers = max(1, int(workers))

    def _pool(self) -> Any:
        import multiprocessing
        from concurrent.futures import ProcessPoolExecutor

        return ProcessPoolExecutor(
            max_workers=self.workers, mp_context=multiprocessing.get_context("spawn"), initializer=_init_pool_worker
        )

    def run(self, tasks: Sequence[ChunkTask], on_result: OnResult) -> None:
        from concurrent.futures import FIRST_COMPLETED, wait
        from concurrent.futures.process import BrokenProcessPool

        state = _Scheduler(on_result, deque(tasks))
        inflight: dict[Any, ChunkTask] = {}
        pool = self._take_pool()
        with _blas_env():
            try:
                while state.busy or inflight:
                    if pool is None:
                        pool = self._pool()
                    for task in state.next_batch(len(inflight), 2 * self.workers):
                        inflight[pool.submit(_worker_chunk, task)] = task
                    finished, _ = wait(list(inflight), return_when=FIRST_COMPLETED)
                    broken: list[ChunkTask] = []
                    reason = ""
                    alone = len(inflight) == 1
                    for fut in finished:
                        task = inflight.pop(fut)
                        try:
                            table = fut.result()
                        except BrokenProcessPool as err:
                            broken.append(task)
                            reason = str(err) or "process pool broken"
                        except Exception as err:  # noqa: BLE001 - compute_chunk itself failed: isolate
                            state.crashed([task], True, f"{type(err).__name__}: {err}")
                        else:
                            state.done(task, table)
                    if broken:
                        for fut, task in list(inflight.items()):
                            if fut.done() and not fut.cancelled() and fut.exception() is None:
                                state.done(task, fut.result())
                            else:
                                broken.append(task)
                        inflight.clear()
                        pool.shutdown(wait=False, cancel_futures=True)
                        pool = None
                        state.crashed(broken, alone and len(broken) == 1, reason)
            finally:
                if pool is not None:
                    self._release_pool(pool, finished=not inflight)

    def _take_pool(self) -> Any:
        """The pool a sweep starts with (None: started on its first task)."""
        return None

    def _release_pool(self, pool: Any, finished: bool) -> None:
        """The end of a sweep's pool (``finished``: no task left running)."""
        pool.shutdown(wait=True, cancel_futures=True)


class SweepWorkers(PoolEngine):
    """A process pool for several sweeps in one session: ``run_sweep(..., engine=workers)``
    reuses its ``workers`` processes, which keep their imports, compiled kernels and hands
    between sweeps (a worker's start is 0.6-0.8 s here, most of a sweep of a few thousand
    samples' overhead). Use it as a context manager, or call :meth:`close`::

        with SweepWorkers(2) as workers:
            for spec in specs:
                run_sweep(spec, out / spec.stem, engine=workers)

    A pool that breaks (a worker that dies) is replaced, as for one sweep."""

    def __init__(self, workers: int) -> None:
        super().__init__(workers)
        self._kept: Any = None  # the pool between sweeps

    def _take_pool(self) -> Any:
        pool, self._kept = self._kept, None
        return pool

    def _release_pool(self, pool: Any, finished: bool) -> None:
        if finished:  # its workers keep their imports, kernels and hands
            self._kept = pool
        else:  # an interrupted sweep: tasks still running
            super()._release_pool(pool, finished)

    def close(self) -> None:
        """Shut the processes down (a later sweep starts new ones)."""
        pool = self._take_pool()
        if pool is not None:
            super()._release_pool(pool, True)

    def __enter__(self) -> SweepWorkers:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


class DaskEngine:
    """The chunks as tasks of a Dask distributed cluster: the one at ``scheduler``
    (``tcp://host:port``), or a ``LocalCluster`` of ``workers`` single-threaded processes.

    The chunk results come back to this process, which writes them: the workers need the
    handgrasp package and the hand's files, not the results folder.
    """

    name = "dask"

    def __init__(self, workers: int, scheduler: str | None = None) -> None:
        self.workers = max(1, int(workers))
        self.scheduler = scheduler

    def run(self, tasks: Sequence[ChunkTask], on_result: OnResult) -> None:
        try:
            from distributed import Client, LocalCluster
        except ImportError as err:
            raise EngineError('--engine dask needs Dask distributed: pip install "handgrasp[cluster]"') from err
        cluster = None
        with _blas_env():
            try:
                if self.scheduler:
                    try:
                        client = Client(self.scheduler, timeout="20s")
                    except OSError as err:
                        raise EngineError(f"cannot reach the Dask scheduler at {self.scheduler}: {err}") from err
                else:
                    import logging

                    cluster = LocalCluster(
                        n_workers=self.workers,
                        threads_per_worker=1,
                        processes=True,
                        dashboard_address=None,
                        silence_logs=logging.ERROR,
                    )
                    client = Client(cluster)
                try:
                    self._run(client, tasks, on_result)
                finally:
                    client.close()
            finally:
                if cluster is not None:
                    cluster.close()

    def _run(self, client: Any, tasks: Sequence[ChunkTask], on_result: OnResult) -> None:
        from distributed import as_completed

        try:
            from distributed import KilledWorker
        except ImportError:  # pragma: no cover - older distributed
            from distributed.scheduler import KilledWorker

        run_id = uuid.uuid4().hex[:8]
        capacity = max(2, 2 * sum(client.nthreads().values()) or 2 * self.workers)
        state = _Scheduler(on_result, deque(tasks))
        inflight: dict[str, ChunkTask] = {}
        futures = as_completed()
        count = 0

        def submit() -> None:
            nonlocal count
            for task in state.next_batch(len(inflight), capacity):
                count += 1
                key = f"handgrasp-sweep-{task.spec_hash[:10]}-{run_id}-{task.chunk}-{count}"
                fut = client.submit(compute_chunk, task, key=key, pure=False)
                inflight[fut.key] = task
                futures.add(fut)

        submit()
        while inflight:
            fut = next(futures)
            task = inflight.pop(fut.key)
            alone = not inflight
            try:
                table = fut.result()
            except KilledWorker:  # its message names workers and keys: not for a deterministic table
                state.crashed([task], alone, "Dask reported KilledWorker")
            except Exception as err:  # noqa: BLE001 - compute_chunk failed on the worker: isolate
                state.crashed([task], True, f"{type(err).__name__}: {err}")
            else:
                state.done(task, table)
            fut.release()
            submit()


def make_engine(engine: str | SweepWorkers, workers: int | None, scheduler: str | None, n_tasks: int) -> Any:
    """``local`` (a process pool; in this process for one worker or one chunk), ``serial``,
    or ``dask`` (``scheduler`` or a LocalCluster); a :class:`SweepWorkers` is used as it is."""
    if isinstance(engine, SweepWorkers):
        if scheduler:
            raise EngineError(f"scheduler={scheduler!r}: a SweepWorkers engine runs on its own processes")
        if workers is not None and workers != engine.workers:
            raise EngineError(f"workers={workers}: engine=SweepWorkers({engine.workers}) has {engine.workers}")
        return engine
    if workers is None:
        workers = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else (os.cpu_count() or 1)
    if engine == "dask":
        return DaskEngine(workers, scheduler)
    if scheduler:
        raise EngineError("--scheduler needs --engine dask")
    if engine == "serial" or workers <= 1 or n_tasks <= 1:
        return SerialEngine()
    if engine == "local":
        return PoolEngine(min(workers, n_tasks))
    raise EngineError(f"unknown engine {engine!r}; engines: local, serial, dask")
