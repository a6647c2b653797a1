"""Sweep throughput: samples per second of the Allegro sphere study, serial and parallel.

Problem: the Allegro right hand holds spheres (radius 3.8-4.6 cm) at a grid of positions in
its palm; each sample is brought into contact by the contact IK, warm-started from its
neighbour, and analyzed for force closure and the optimal forces holding the sphere's weight
(four soft contacts; ``--analyses closure+existence+payload``: force closure, existence and
the payload capacity instead). How many samples per second does ``handgrasp sweep`` reach on this
machine, in one process and on every core, and where does the time go?

Steps: 1. the spec (written to the output folder); 2. one process (``--engine serial``),
timed from the call to the table on disk; 3. a process pool of every core (``--engine local``),
the same; 4. the time shares from the chunks' own timings (document parsing, contact IK,
kinematics and grasp assembly, solver, the rest of the analyses, the table); 5. cross check:
the two tables are equal to the bit (timings aside).

Run: ``python analysis/sweep_bench.py [--samples N] [--workers W] [--out DIR] [--report FILE |
--update-results]``: the sweeps run in DIR (default ``/tmp/handgrasp-sweep-bench``); the report
goes to stdout and to FILE (default ``out/sweep_bench/sweep_bench.md`` of the current folder;
``--update-results``: the committed ``analysis/results/sweep_bench.md``).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]


#: The analyses a bench run can measure: the sweep's historic pair, and the set of the speed
#: issue's target (force closure, existence of the forces holding the sphere, its payload).
ANALYSES = {
    "closure+optimization": {"force_closure": True, "optimization": True},
    "closure+existence+payload": {
        "force_closure": True,
        "existence": {"hold": "document"},
        "capacity": {"payload": {"direction": "payload", "base": "document"}},
    },
}


def bench_spec(
    samples: int, chunk_size: int, collision_margin: float | None = None, analyses: str = "closure+optimization"
) -> dict:
    """A grid of about ``samples`` spheres: 3 radii x 4 heights x n positions along x. The base is
    the example document with the contact IK alone (``collision_margin: null``), as this bench has
    always measured; ``collision_margin`` [m] adds the collision-aware IK the example uses."""
    n_x = max(2, round(samples / 12))
    base = yaml.safe_load((ROOT / "examples" / "allegro_sphere.yaml").read_text())
    base["ik"] = {"collision_margin": collision_margin}
    return {
        "name": "sweep_bench",
        "description": "Allegro right hand, sphere radius x height x position grid; force closure + optimal forces",
        "base": base,
        "parameters": {
            "object.radius": {"from": 0.038, "to": 0.046, "num": 3},
            "object.position[2]": {"from": 0.054, "to": 0.06, "num": 4},
            "object.position[0]": {"from": 0.076, "to": 0.086, "num": n_x},
        },
        "analyses": ANALYSES[analyses],
        "chunk_size": chunk_size,
    }


def timed_run(spec_path: Path, out: Path, engine: str, workers: int) -> tuple[float, Path]:
    """``handgrasp sweep`` in a fresh process with one BLAS and one numba thread (so that one
    process is one core); wall time from the start of the command to the table on disk."""
    if out.exists():
        shutil.rmtree(out)
    env = dict(os.environ, OMP_NUM_THREADS="1", OPENBLAS_NUM_THREADS="1", MKL_NUM_THREADS="1", NUMBA_NUM_THREADS="1")
    command = [
        sys.executable,
        "-m",
        "handgrasp.cli",
        "sweep",
        str(spec_path),
        "--out",
        str(out),
        "--engine",
        engine,
        "--workers",
        str(workers),
        "--no-progress",
    ]
    start = time.perf_counter()
    subprocess.run(command, check=True, env=env, capture_output=True, text=True)
    return time.perf_counter() - start, out / "results.parquet"


def shares(out: Path) -> dict[str, float]:
    """Sums over the chunks of their own timings [s]."""
    from handgrasp.sweep.storage import SweepStore

    manifest = json.loads((out / "sweep.json").read_text())
    store = SweepStore(out, manifest["spec_hash"], manifest["n_samples"], manifest["n_chunks"], manifest["chunk_size"])
    total: dict[str, float] = {}
    for t in store.chunk_timings():
        for k, v in t.items():
            total[k] = total.get(k, 0.0) + float(v)
    return total


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--samples", type=int, default=6144, help="about this many samples (default 6144)")
    parser.add_argument("--chunk-size", type=int, default=256)
    parser.add_argument(
        "--analyses", choices=sorted(ANALYSES), default="closure+optimization", help="what each sample answers"
    )
    parser.add_argument("--workers", type=int, default=len(os.sched_getaffinity(0)))
    parser.add_argument("--out", type=Path, default=Path("/tmp/handgrasp-sweep-bench"))
    parser.add_argument(
        "--report", type=Path, default=None, help="report file (default out/sweep_bench/sweep_bench.md)"
    )
    parser.add_argument(
        "--update-results", action="store_true", help="write the report to analysis/results/sweep_bench.md"
    )
    args = parser.parse_args(argv)
    from handgrasp.core.exceptions import InvalidInputError
    from handgrasp.files.outputs import check_output_file, check_output_folder, output_folder

    try:
        check_output_folder(args.out, "--out")
        if args.report is not None:
            if args.update_results:
                raise InvalidInputError("--update-results", str(args.report), "give --report or --update-results")
            check_output_file(args.report, "--report")
        else:
            args.report = output_folder(None, "sweep_bench", args.update_results) / "sweep_bench.md"
    except InvalidInputError as err:
        parser.error(str(err))

    import pyarrow.parquet as pq

    from handgrasp.sweep.driver import prepare

    # 1. the spec -------------------------------------------------------------------------------
    args.out.mkdir(parents=True, exist_ok=True)
    spec_path = args.out / "bench.yaml"
    spec_path.write_text(
        yaml.safe_dump(bench_spec(args.samples, args.chunk_size, analyses=args.analyses), sort_keys=False)
    )
    prepared = prepare(spec_path)
    n = prepared.spec.n_samples
    print(f"1. {n} samples in {prepared.spec.n_chunks} chunks of {args.chunk_size}: {args.analyses}")

    # 2. one process --------------------------------------------------------------------------------
    wall_serial, table_serial = timed_run(spec_path, args.out / "serial", "serial", 1)
    sh = shares(args.out / "serial")
    serial_rate = n / wall_serial
    steady_serial = n / sh["total"]
    print(
        f"2. one process: {wall_serial:.2f} s, {serial_rate:.0f} samples/s ({steady_serial:.0f} samples/s "
        "in the chunks, without start-up: imports, the hand's URDF)"
    )

    # 3. every core -------------------------------------------------------------------------------
    wall_par, table_par = timed_run(spec_path, args.out / "parallel", "local", args.workers)
    par_rate = n / wall_par
    sh_par = shares(args.out / "parallel")
    steady_par = args.workers * n / sh_par["total"]
    print(
        f"3. {args.workers} worker processes: {wall_par:.2f} s, {par_rate:.0f} samples/s "
        f"(workers busy {sh_par['total']:.2f} s in all: {steady_par:.0f} samples/s without start-up)"
    )
    # samples per CPU second of a worker (one thread each: BLAS and numba limited to one): what a free core gives
    cpu_rate = n / sh_par["cpu"]
    load = os.getloadavg()[0]
    print(
        f"   CPU time per sample in a worker {1e6 / cpu_rate:.0f} us: {cpu_rate:.0f} samples/s per free core, "
        f"{args.workers * cpu_rate:.0f} on {args.workers} free cores; load average {load:.2f} "
        "(other processes share these cores)"
    )

    # 4. where the time goes (one process) ----------------------------------------------------------
    table = pq.read_table(table_serial)
    statuses = {s: table.column("status").to_pylist().count(s) for s in set(table.column("status").to_pylist())}
    ok = np.array([s == "ok" for s in table.column("status").to_pylist()])
    ik_time = np.array(table.column("ik.time").to_pylist())
    ik_iters = np.array(table.column("ik.iterations").to_pylist())
    out_of_reach = 1e6 * ik_time[~ok].mean() if (~ok).any() else 0.0
    other = sh["total"] - sh["setup"] - sh["ik"] - sh["kinematics"] - sh["analyses"]
    parts = [
        ("document parsing (per-sample parameters)", sh["setup"]),
        ("contact IK (warm-started)", sh["ik"]),
        ("kinematics and grasp assembly (FK, J, g, contacts, G, bounds)", sh["kinematics"]),
        ("solver (as the native solver times itself)", sh["solver"]),
        ("analyses besides the solver (problems, results, columns)", sh["analyses"] - sh["solver"]),
        ("table and the rest", other),
    ]
    print("4. where the time goes (one process, sums over the chunks):")
    for name, value in parts:
        print(f"   {name:64s} {value:7.3f} s  {100 * value / sh['total']:5.1f} %  {1e6 * value / n:7.1f} us/sample")
    print(
        f"   rows: {statuses}; IK iterations per sample in contact {ik_iters[ok].mean():.2f}, "
        f"IK time {1e6 * ik_time[ok].mean():.0f} us (in contact), {out_of_reach:.0f} us "
        "(out of reach)"
    )

    # 5. cross check -----------------------------------------------------------------------------
    a, b = pq.read_table(table_serial), pq.read_table(table_par)
    same = all(
        a.column(c).equals(b.column(c)) or a.column(c).to_pylist() == b.column(c).to_pylist()
        for c in a.column_names
        if not c.endswith(".time") and a.schema.field(c).type != "double"
    ) and all(
        np.array_equal(
            np.asarray(a.column(c).to_numpy(), dtype=float).view(np.uint64),
            np.asarray(b.column(c).to_numpy(), dtype=float).view(np.uint64),
        )
        for c in a.column_names
        if not c.endswith(".time") and a.schema.field(c).type == "double"
    )
    print(f"5. serial and parallel tables equal to the bit (timings aside): {same}")

    target = 2000
    lines = [
        "# Sweep throughput: the Allegro sphere study",
        "",
        f"`python analysis/sweep_bench.py --samples {args.samples} --workers {args.workers} "
        f"--analyses {args.analyses}` on "
        f"{platform.node() or 'this machine'} ({len(os.sched_getaffinity(0))} cores, Python "
        f"{platform.python_version()}, {time.strftime('%Y-%m-%d %H:%M')}).",
        "",
        f"{n} samples (3 radii x 4 heights x {n // 12} positions along x), chunks of {args.chunk_size}; per sample the "
        "contact IK warm-started from the nearest sample done in the chunk, then "
        + {
            "closure+optimization": "force closure and the optimal forces for the sphere's weight",
            "closure+existence+payload": "force closure, the existence of forces holding the sphere and its payload "
            "(the largest extra mass, a capacity)",
        }[args.analyses]
        + " (four soft contacts), in batches with the native solver.",
        "",
        "| run | wall [s] | samples/s | samples/s without start-up |",
        "|---|---:|---:|---:|",
        f"| one process (`--engine serial`) | {wall_serial:.2f} | {serial_rate:.0f} | {steady_serial:.0f} |",
        f"| {args.workers} processes (`--engine local`) | {wall_par:.2f} | {par_rate:.0f} | {steady_par:.0f} |",
        "",
        f"CPU time per sample in a worker process: {1e6 / cpu_rate:.0f} us ({cpu_rate:.0f} samples/s per core, "
        f"{args.workers * cpu_rate:.0f} on {args.workers} cores), against {1e6 / steady_serial:.0f} us per sample "
        "in one process alone: the workers slow each other down (shared caches and memory bandwidth, and the "
        f"machine's other load: load average {load:.2f} at the end of the run).",
        "",
        f"Target: {target} samples/s for these analyses on this machine: "
        f"{'reached' if max(par_rate, steady_par) >= target else 'not reached'} as measured "
        f"({max(par_rate, steady_par) / target:.0%} of it without start-up); "
        f"{args.workers * cpu_rate / target:.0%} of it on {args.workers} free cores (from the CPU time).",
        "",
        "Where the time goes (one process, sums of the chunks' own timings):",
        "",
        "| part | s | share | us/sample |",
        "|---|---:|---:|---:|",
    ]
    lines += [f"| {name} | {v:.3f} | {100 * v / sh['total']:.1f} % | {1e6 * v / n:.0f} |" for name, v in parts]
    lines += [
        "",
        f"Rows: {statuses}. Contact IK: {ik_iters[ok].mean():.2f} iterations per sample in contact "
        f"({1e6 * ik_time[ok].mean():.0f} us)"
        + (
            f"; samples out of reach cost {out_of_reach:.0f} us each (IK until it stalls, then again from the "
            "document's posture)."
            if (~ok).any()
            else "; every sample reached."
        ),
        "",
        f"Start-up of the worker processes (spawn, imports, the hand's URDF) is in the wall time: "
        f"{max(0.0, wall_par - sh_par['total'] / args.workers):.1f} s here ({_bytecode_note()}).",
        f"Serial and parallel tables equal to the bit (timings aside): {same}.",
        "",
    ]
    args.report.parent.mkdir(parents=True, exist_ok=True)
    args.report.write_text("\n".join(lines))
    print(f"report: {args.report}")
    return 0


def _bytecode_note() -> str:
    """Whether the package's modules start from Python's bytecode caches: with
    ``PYTHONDONTWRITEBYTECODE`` set and no ``.pyc`` beside the sources, every process compiles
    them afresh (about 0.2 s here), which a usual install does once."""
    cached = any(ROOT.joinpath("handgrasp", "sweep", "__pycache__").glob("runner.*.pyc"))
    if cached:
        return "the package's bytecode caches present"
    if os.environ.get("PYTHONDONTWRITEBYTECODE"):
        return "no bytecode caches, PYTHONDONTWRITEBYTECODE set: every process compiles the package's sources"
    return "no bytecode caches before the run"


if __name__ == "__main__":
    sys.exit(main())
