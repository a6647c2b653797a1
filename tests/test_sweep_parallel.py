"""Sweeps on several processes: a process pool and a Dask cluster give the same table as
one process, to the bit; a sweep killed at any moment resumes and ends with the same table;
a worker that dies on a sample records it as failed and the sweep goes on."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest

from handgrasp.sweep.driver import run_sweep
from tests.test_sweep import write_spec

ROOT = Path(__file__).resolve().parents[1]

ANALYSES = {
    "force_closure": True,
    "optimization": {"joint_torques": True},
    "capacity": {"payload": {"direction": "payload", "limiting": True}},
}
PARAMETERS = {"object.position[2]": [0.06, 0.075], "object.position[0]": [0.075, 0.08, 0.085]}


def assert_same_table(a, b):
    """Every column but the timings (``*.time``) equal to the bit, row for row."""
    assert a.column_names == b.column_names and a.num_rows == b.num_rows
    for name in a.column_names:
        if name.endswith(".time"):
            continue
        x, y = a.column(name), b.column(name)
        if x.type == "double":
            bits_x = np.asarray(x.to_numpy(zero_copy_only=False), dtype=np.float64).view(np.uint64)
            bits_y = np.asarray(y.to_numpy(zero_copy_only=False), dtype=np.float64).view(np.uint64)
            assert np.array_equal(bits_x, bits_y), name
        else:
            assert x.to_pylist() == y.to_pylist(), name


@pytest.fixture(scope="module")
def spec_file(tmp_path_factory):
    folder = tmp_path_factory.mktemp("parallel")
    return write_spec(folder, parameters=PARAMETERS, analyses=ANALYSES, chunk_size=2)


@pytest.fixture(scope="module")
def serial(spec_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("serial") / "out"
    report = run_sweep(spec_file, out, engine="serial", progress=False)
    return pq.read_table(report.table_path)


@pytest.fixture(scope="module")
def local(spec_file, tmp_path_factory):
    out = tmp_path_factory.mktemp("local") / "out"
    report = run_sweep(spec_file, out, engine="local", workers=2, progress=False)
    assert report.engine == "local" and report.workers == 2
    return pq.read_table(report.table_path)


def test_process_pool_equals_one_process(serial, local):
    statuses = local.column("status").to_pylist()
    assert "ok" in statuses and "ik_failed" in statuses  # both kinds of rows are compared
    assert_same_table(local, serial)


def test_dask_cluster_equals_local_engine(spec_file, local, tmp_path):
    distributed = pytest.importorskip("distributed")
    import logging

    with distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR
    ) as cluster:
        report = run_sweep(
            spec_file, tmp_path / "dask", engine="dask", scheduler=cluster.scheduler_address, progress=False
        )
        assert report.engine == "dask" and report.computed_chunks == 3
        assert_same_table(pq.read_table(report.table_path), local)


def test_dask_engine_starts_its_own_cluster(spec_file, local, tmp_path, capsys):
    pytest.importorskip("distributed")
    from handgrasp.cli import main

    code = main(
        ["sweep", str(spec_file), "--out", str(tmp_path / "d"), "--engine", "dask", "--workers", "2", "--no-progress"]
    )
    out, err = capsys.readouterr()
    assert code == 0, err
    assert "on dask (2 workers)" in out
    assert_same_table(pq.read_table(tmp_path / "d" / "results.parquet"), local)


def _chunks(out: Path) -> list[str]:
    folder = out / "chunks"
    return sorted(p.name for p in folder.glob("chunk-*.parquet")) if folder.is_dir() else []


def test_killed_sweep_resumes_to_the_same_table(spec_file, serial, tmp_path):
    out = tmp_path / "killed"
    command = [
        sys.executable,
        "-m",
        "handgrasp.cli",
        "sweep",
        str(spec_file),
        "--out",
        str(out),
        "--workers",
        "2",
        "--no-progress",
    ]
    # samples 2-5 take half a second longer: the kill lands while chunks are being computed
    env = dict(os.environ, HANDGRASP_SWEEP_FAULT="slow:2,3,4,5")
    proc = subprocess.Popen(command, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    try:
        deadline = time.monotonic() + 120
        while not _chunks(out) and time.monotonic() < deadline and proc.poll() is None:
            time.sleep(0.01)
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the sweep and its workers, at once
        proc.wait()
    written = _chunks(out)
    assert 1 <= len(written) < 3, written  # killed part way
    assert not (out / "results.parquet").exists()
    # a half-written file, as a kill during a write leaves it
    (out / "chunks" / ".chunk-000002.parquet.xyz.tmp").write_bytes(b"PAR1 partial")
    again = subprocess.run(command, capture_output=True, text=True, timeout=240)
    assert again.returncode == 0, again.stderr
    assert f"({3 - len(written)} computed, {len(written)} already done)" in again.stdout
    assert not list((out / "chunks").glob(".*.tmp"))
    assert_same_table(pq.read_table(out / "results.parquet"), serial)


def test_corrupt_chunk_is_computed_again(spec_file, serial, tmp_path):
    out = tmp_path / "corrupt"
    run_sweep(spec_file, out, engine="serial", progress=False)
    (out / "chunks" / "chunk-000001.parquet").write_bytes(b"not parquet")
    (out / "results.parquet").unlink()
    report = run_sweep(spec_file, out, engine="serial", progress=False)
    assert (report.computed_chunks, report.resumed_chunks) == (1, 2)
    assert_same_table(pq.read_table(report.table_path), serial)


def test_worker_that_dies_on_a_sample(spec_file, serial, tmp_path, monkeypatch):
    monkeypatch.setenv("HANDGRASP_SWEEP_FAULT", "exit:3")
    report = run_sweep(spec_file, tmp_path / "crash", engine="local", workers=2, progress=False)
    table = pq.read_table(report.table_path)
    rows = table.to_pylist()
    assert len(rows) == 6
    assert rows[3]["status"] == "error" and "worker process died" in rows[3]["error"]
    assert rows[3]["force_closure.status"] == "skipped"
    reference = serial.to_pylist()
    for i in (0, 1, 4, 5):  # the other chunks: as if nothing happened
        assert_same_table(table.slice(i, 1), serial.slice(i, 1))
    # the dead sample's chunk-mate was computed alone (no warm start)
    assert rows[2]["status"] == reference[2]["status"] and rows[2]["ik.start"] == -1


def test_pool_workers_freeze_their_objects_after_the_first_chunk(spec_file, serial):
    """A pool worker's chunks (``engines._worker_chunk``) freeze what the worker holds after its
    first chunk (``gc.freeze``): the garbage collector's full passes then skip numba's and
    Pinocchio's objects. The rows are those of one process, to the bit."""
    import multiprocessing
    from concurrent.futures import ProcessPoolExecutor

    from handgrasp.sweep.driver import prepare
    from handgrasp.sweep.engines import _init_pool_worker, _worker_chunk
    from handgrasp.sweep.runner import chunk_task

    prepared = prepare(spec_file)
    tasks = [chunk_task(prepared.spec, prepared.spec_hash, c) for c in range(2)]
    with ProcessPoolExecutor(1, mp_context=multiprocessing.get_context("spawn"), initializer=_init_pool_worker) as pool:
        first = pool.submit(_worker_chunk, tasks[0]).result()
        frozen = pool.submit(_frozen_count).result()
        second = pool.submit(_worker_chunk, tasks[1]).result()
    assert frozen > 10_000  # the worker's modules, kernels and hand
    import pyarrow as pa

    rows = pa.concat_tables([first, second])
    assert_same_table(rows.replace_schema_metadata(None), serial.slice(0, rows.num_rows).replace_schema_metadata(None))


def _frozen_count() -> int:
    import gc

    return gc.get_freeze_count()


def test_sweep_workers_are_kept_between_sweeps(spec_file, serial, tmp_path):
    """``SweepWorkers`` keeps its processes between sweeps (the same worker processes answer
    the second sweep, which needs no start-up) and each sweep's table equals one process's;
    ``close`` shuts them down."""
    from handgrasp.sweep import SweepWorkers

    with SweepWorkers(2) as workers:
        first = run_sweep(spec_file, tmp_path / "a", engine=workers, progress=False)
        pids = set(workers._kept._processes)
        second = run_sweep(spec_file, tmp_path / "b", engine=workers, progress=False)
        assert set(workers._kept._processes) == pids and len(pids) == 2
        with pytest.raises(Exception, match=r"workers=3: engine=SweepWorkers\(2\) has 2"):
            run_sweep(spec_file, tmp_path / "c", engine=workers, workers=3, progress=False)
    assert workers._kept is None
    for report in (first, second):
        assert (report.engine, report.workers) == ("local", 2)
        assert_same_table(pq.read_table(report.table_path), serial)
