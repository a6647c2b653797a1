"""One chunk of a sweep: its samples brought into contact one after the other, then analyzed
in batches. A chunk's result depends only on the spec and the chunk: the same on any worker.

For each sample, in order: its document is parsed (:mod:`.samples`); the contact IK starts
from the posture of the nearest sample already in contact in this chunk (or the document's
posture) and brings the fingertips onto the object (:func:`handgrasp.hand.contact_ik.contact_ik`); the grasp at the
final posture is assembled (contacts, ``G``, ``J``, ``g(q)``, bounds, task wrench). Then every
analysis runs once over all samples in contact (:mod:`.analyses`).

Row status: ``ok``; ``ik_failed`` (some finger could not reach the object); ``not_in_contact``
(no IK, and a fingertip is farther than ``contact_tolerance``); ``invalid`` (the sample's
document is not valid, the message says why); ``error`` (something raised while computing
the sample, or its worker died: the message says what). The analyses of a failed sample are
left empty (NaN / null) with status ``skipped``.
"""

from __future__ import annotations

import json
import math
import multiprocessing
import os
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..core.exceptions import InvalidInputError
from ..hand.contact_ik import contact_ik, solve_contact_ik
from ..hand.hand_grasp import GraspInputs, grasps_at_postures
from ..hand.kinematics import FingerSet, HandKinematics
from .analyses import Assembled, Rows, analysis_columns, run_analyses
from .samples import SampleBuilder, SampleSetup
from .spec import SweepSpec

#: Environment variable for tests: ``raise:3,8`` makes samples 3 and 8 raise, ``exit:5`` makes
#: the worker process computing sample 5 die (in the main process it raises instead),
#: ``slow:4`` makes sample 4 take half a second longer; kinds are separated by ``;``.
FAULT_ENV = "HANDGRASP_SWEEP_FAULT"

STATUS_OK = "ok"
STATUS_IK_FAILED = "ik_failed"
STATUS_NOT_IN_CONTACT = "not_in_contact"
STATUS_INVALID = "invalid"
STATUS_ERROR = "error"


@dataclass(frozen=True, eq=False)
class ChunkTask:
    """What a worker needs to compute a chunk: the spec (payload and hash), the chunk's index,
    its samples' ids, parameter values and normalized coordinates."""

    spec_hash: str
    payload: dict[str, Any]
    chunk: int
    samples: tuple[int, ...]
    values: tuple[tuple[Any, ...], ...]
    coords: tuple[tuple[float, ...], ...]
    isolated: bool = False  # one sample of a chunk whose worker died, computed alone

    def single(self, k: int) -> ChunkTask:
        """The ``k``-th sample alone (no warm start from its chunk)."""
        return ChunkTask(
            self.spec_hash,
            self.payload,
            self.chunk,
            self.samples[k : k + 1],
            self.values[k : k + 1],
            self.coords[k : k + 1],
            True,
        )


def chunk_task(spec: SweepSpec, spec_hash: str, chunk: int, payload: dict[str, Any] | None = None) -> ChunkTask:
    samples = spec.samples
    ids = tuple(spec.chunk_range(chunk))
    return ChunkTask(
        spec_hash,
        payload if payload is not None else spec.to_payload(),
        chunk,
        ids,
        tuple(samples.values[i] for i in ids),
        tuple(tuple(float(c) for c in samples.coords[i]) for i in ids),
    )


# ---------------------------------------------------------------------------------------------
# Per-process context


@dataclass(eq=False)
class Context:
    """A sweep's hand, kinematics workspace, document parser, columns and solver, built once
    per process and reused for all its chunks."""

    spec: SweepSpec
    hand: Any
    kinematics: HandKinematics
    builder: SampleBuilder
    contact_tips: FingerSet
    ik_tips: FingerSet | None
    ik_in_contacts: np.ndarray  # index of each IK finger among the contact fingers (or -1)
    columns: list[tuple[str, str]]
    solver: Any
    fingers: tuple[str, ...] = field(default=())


_CONTEXTS: dict[str, Context] = {}


def load_spec_hand(spec: SweepSpec) -> Any:
    """The sweep's hand, as the base document names it (``hand`` and ``effort_limits`` aside)."""
    from pathlib import Path

    from ..files.hand_document import hand_from_document

    return hand_from_document(spec.base["hand"], Path(spec.base_dir))


def make_context(spec: SweepSpec, hand: Any = None) -> Context:
    from ..solvers.fallback import FallbackSolver

    hand = hand if hand is not None else load_spec_hand(spec)
    kin = HandKinematics(hand)
    fingers = tuple(hand.fingertip(f).finger for f in spec.contact_fingers)
    contact_tips = FingerSet(hand, fingers)
    ik_tips = None if spec.ik.fingers is None else FingerSet(hand, spec.ik.fingers)
    where = np.array([fingers.index(f) if f in fingers else -1 for f in (ik_tips.fingers if ik_tips else ())])
    return Context(
        spec,
        hand,
        kin,
        SampleBuilder(spec, hand),
        contact_tips,
        ik_tips,
        where,
        table_columns(spec, hand),
        FallbackSolver(),  # native, and cvxpy where native cannot decide (solvers/fallback.py)
        fingers,
    )


def context(task: ChunkTask) -> Context:
    ctx = _CONTEXTS.get(task.spec_hash)
    if ctx is None:
        if len(_CONTEXTS) > 2:
            _CONTEXTS.clear()
        ctx = make_context(SweepSpec.from_payload(task.payload))
        _CONTEXTS[task.spec_hash] = ctx
    return ctx


def table_columns(spec: SweepSpec, hand: Any) -> list[tuple[str, str]]:
    """Every column of the table, in order, with its kind (``float``, ``int``, ``bool``, ``str``).

    ``sample``; one per parameter (named by its path); ``status``, ``error``; the IK:
    ``ik.success``, ``ik.iterations``, ``ik.start`` (the sample warm-started from, -1 for the
    document's posture), ``ik.max_gap`` and ``ik.gap.<finger>`` [m] for each finger in contact,
    ``ik.time`` [s]; ``q.<joint>`` the final posture [rad]; ``kinematics.time`` [s] (grasp at
    the posture: contacts, G, J, g); then the analyses' columns.
    """
    fingers = tuple(hand.fingertip(f).finger for f in spec.contact_fingers)
    cols: list[tuple[str, str]] = [("sample", "int")]
    cols += [(p.path, "str" if p.kind == "json" else p.kind) for p in spec.parameters]
    cols += [("status", "str"), ("error", "str")]
    cols += [("ik.success", "bool"), ("ik.iterations", "int"), ("ik.start", "int"), ("ik.max_gap", "float")]
    cols += [(f"ik.gap.{f}", "float") for f in fingers]
    cols += [("ik.time", "float")]
    if spec.ik.collision_margin is not None:
        cols += [("ik.blocking", "str")]  # the links in the way of a collision-aware IK (empty: none)
    cols += [(f"q.{j}", "float") for j in hand.joint_names]
    cols += [("kinematics.time", "float")]
    cols += analysis_columns(spec.analyses, fingers, hand.joint_names)
    return cols


# ---------------------------------------------------------------------------------------------
# Faults (tests)


def _faults() -> dict[int, str]:
    text = os.environ.get(FAULT_ENV, "")
    out: dict[int, str] = {}
    for part in text.split(";"):
        kind, _, ids = part.partition(":")
        for i in ids.split(","):
            if i.strip():
                out[int(i)] = kind.strip()
    return out


def _inject(sample: int, faults: dict[int, str]) -> None:
    kind = faults.get(sample)
    if kind is None:
        return
    if kind == "slow":
        time.sleep(0.5)
        return
    if kind == "exit" and multiprocessing.parent_process() is not None:
        os._exit(70)
    raise RuntimeError(f"injected fault at sample {sample}")


# ---------------------------------------------------------------------------------------------
# The chunk


def _nearest_done(coords: np.ndarray, done: list[int], r: int) -> int:
    """The row among ``done`` nearest to row ``r`` (squared distance; ties: the latest)."""
    c = coords[done]
    d = np.einsum("ij,ij->i", c - coords[r], c - coords[r])
    k = len(d) - 1 - int(np.argmin(d[::-1]))
    return done[k]


def grasp_inputs(setup: SampleSetup, values: np.ndarray) -> GraspInputs:
    fcs = setup.contacts
    return GraspInputs(
        values,
        setup.object,
        setup.layout,
        tuple(fc.mu for fc in fcs),
        tuple(fc.mu_t for fc in fcs),
        tuple(None if fc.t1 is None else np.asarray(fc.t1, dtype=float) for fc in fcs),
        setup.gravity,
        setup.force_lower,
        setup.force_upper,
        setup.effort,
        setup.tolerance,
    )


def assemble(ctx: Context, setups: Sequence[SampleSetup], values: Sequence[np.ndarray]) -> list[Any]:
    """The grasps of samples at their final postures (:func:`~handgrasp.hand.hand_grasp.grasps_at_postures`)."""
    inputs = [grasp_inputs(s, v) for s, v in zip(setups, values)]
    return grasps_at_postures(ctx.kinematics, ctx.contact_tips, inputs)


def compute_chunk(task: ChunkTask) -> Any:
    """The chunk's rows as a ``pyarrow.Table`` (schema :func:`table_columns`), with the spec
    hash, the chunk index and its timing in the table's metadata."""
    t_start = time.perf_counter()
    cpu_start = time.process_time()
    ctx = context(task)
    spec = ctx.spec
    n = len(task.samples)
    rows = Rows(ctx.columns, n)
    coords = np.array(task.coords, dtype=float).reshape(n, len(spec.parameters))
    faults = _faults()
    hand = ctx.hand
    pending: list[tuple[int, SampleSetup, np.ndarray]] = []
    finals: dict[int, np.ndarray] = {}
    done: list[int] = []
    totals = {"setup": 0.0, "ik": 0.0, "kinematics": 0.0}
    for r in range(n):
        sample = task.samples[r]
        rows.set(r, "sample", sample)
        for p, v in zip(spec.parameters, task.values[r]):
            rows.set(r, p.path, json.dumps(v, sort_keys=True) if p.kind == "json" else v)
        rows.set(r, "status", STATUS_OK)
        rows.set(r, "error", "")
        try:
            _inject(sample, faults)
            t0 = time.perf_counter()
            setup = ctx.builder.build(task.values[r])
            t1 = time.perf_counter()
            values, start, ik_ok = _posture(ctx, setup, rows, r, coords, done, finals)
            t2 = time.perf_counter()
            totals["setup"] += t1 - t0
            totals["ik"] += t2 - t1
            rows.set(r, "ik.time", t2 - t1)
            for j, name in enumerate(hand.joint_names):
                rows.set(r, f"q.{name}", values[j])
            if not ik_ok:
                rows.set(r, "status", STATUS_IK_FAILED)
                rows.set(r, "error", _gap_message(ctx, rows, r))
                continue
            pending.append((r, setup, values))
        except InvalidInputError as err:
            rows.set(r, "status", STATUS_INVALID)
            rows.set(r, "error", str(err))
        except Exception as err:  # noqa: BLE001 - a sample that fails is a row, the sweep goes on
            rows.fail(r, f"{type(err).__name__}: {err}")
    t_kin = time.perf_counter()
    items = _assemble_rows(ctx, rows, pending)
    t_an = time.perf_counter()
    totals["kinematics"] = t_an - t_kin
    for r, _, _ in pending:
        rows.set(r, "kinematics.time", (t_an - t_kin) / len(pending))
    run_analyses(spec.analyses, rows, items, ctx.fingers, hand.joint_names, ctx.solver)
    if spec.analyses.collisions:
        _collision_columns(ctx, rows, pending, {item.row for item in items})
    t_end = time.perf_counter()
    solver_time = sum(
        v
        for name, kind in ctx.columns
        if name.endswith(".time") and name not in ("ik.time", "kinematics.time")
        for v in rows.data[name]
        if v is not None and not math.isnan(v)
    )
    _mark_skipped(rows, ctx.columns)
    timing = dict(
        totals,
        analyses=t_end - t_an,
        solver=solver_time,
        total=t_end - t_start,
        cpu=time.process_time() - cpu_start,
        samples=n,
    )
    from .storage import rows_to_table

    return rows_to_table(rows, ctx.columns, task.spec_hash, task.chunk, timing)


def _assemble_rows(ctx: Context, rows: Rows, pending: list[tuple[int, SampleSetup, np.ndarray]]) -> list[Assembled]:
    """The grasps of the samples in contact, in one batch (one by one if the batch raises)."""
    try:
        grasps = assemble(ctx, [p[1] for p in pending], [p[2] for p in pending])
    except Exception:  # noqa: BLE001 - find the sample at fault
        grasps = []
        for r, setup, values in pending:
            try:
                grasps.append(assemble(ctx, [setup], [values])[0])
            except InvalidInputError as err:
                rows.set(r, "status", STATUS_INVALID)
                rows.set(r, "error", str(err))
                grasps.append(None)
            except Exception as err:  # noqa: BLE001
                rows.fail(r, f"{type(err).__name__}: {err}")
                grasps.append(None)
    items = []
    for (r, setup, _), a in zip(pending, grasps):
        if a is None:
            continue
        for f, gap in zip(ctx.fingers, a.gaps):
            rows.set(r, f"ik.gap.{f}", gap)
        rows.set(r, "ik.max_gap", float(np.max(np.abs(a.gaps))))
        if a.grasp is None:
            rows.set(r, "status", STATUS_NOT_IN_CONTACT)
            rows.set(r, "error", _gap_message(ctx, rows, r, setup.tolerance))
            continue
        items.append(Assembled(r, a.grasp, a.bounds, setup.task_wrench, setup.gravity, setup.weights))
    return items


def _collision_columns(
    ctx: Context, rows: Rows, pending: list[tuple[int, SampleSetup, np.ndarray]], in_contact: set[int]
) -> None:
    """``collisions.depth`` [m] (the deepest pair: > 0 inside, else minus the smallest
    distance), ``collisions.link`` and ``collisions.other`` of each sample in contact: every
    hand link against the object (the contact fingertips left out) and, unless
    ``analyses.collisions.self`` is false, against the other links."""
    from ..hand.collisions import collision_model

    model = collision_model(ctx.hand)
    for r, setup, values in pending:
        if r not in in_contact:
            continue
        depth, link, other = model.deepest(
            values, setup.object, contact_fingers=ctx.fingers, self_collision=ctx.spec.analyses.self_collision
        )
        rows.set(r, "collisions.depth", depth)
        rows.set(r, "collisions.link", link)
        rows.set(r, "collisions.other", other)


def _posture(
    ctx: Context,
    setup: SampleSetup,
    rows: Rows,
    r: int,
    coords: np.ndarray,
    done: list[int],
    finals: dict[int, np.ndarray],
) -> tuple[np.ndarray, int, bool]:
    """Contact IK for row ``r`` (warm-started); returns the final joint values, the row it
    started from (-1: the document's posture) and whether every IK finger reached the object."""
    spec = ctx.spec
    tips = ctx.ik_tips
    base = np.array(setup.posture, dtype=float)
    if tips is None:
        rows.set(r, "ik.success", True)
        rows.set(r, "ik.iterations", 0)
        rows.set(r, "ik.start", -1)
        return base, -1, True
    kw: dict[str, Any] = {"tolerance": spec.ik.tolerance, "max_iterations": spec.ik.max_iterations}
    start_row = -1
    if spec.ik.warm_start and done:
        start_row = _nearest_done(coords, done, r)
        keep = tips.movable & ~ctx.builder.swept_joints
        kw.update(warm_start=finals[start_row], warm_joints=keep, retry=spec.ik.retry)
    out = contact_ik(ctx.kinematics, tips, base, setup.object, **kw)
    iterations = out.iterations
    if not out.warm:
        start_row = -1
    values, gaps, success = out.values, out.gaps, out.success
    margin = spec.ik.collision_margin
    if success and margin is not None:  # then keep the other links off the object, from there
        kept = solve_contact_ik(
            ctx.hand,
            ctx.hand.at(values, check_limits=False),
            setup.object,
            tips.fingers,
            tolerance=spec.ik.tolerance,
            max_iterations=spec.ik.max_iterations,
            collision_margin=margin,
        )
        values, success = np.array(kept.posture.values), kept.success
        gaps = np.array([kept.gaps[f] for f in tips.fingers])
        iterations += kept.iterations
        rows.set(r, "ik.blocking", ", ".join(f"{link} ({d * 1000:.3g} mm)" for link, d in kept.blocking.items()))
    rows.set(r, "ik.success", success)
    rows.set(r, "ik.iterations", iterations)
    rows.set(r, "ik.start", -1 if start_row < 0 else int(rows.get(start_row, "sample")))
    for f, gap in zip(tips.fingers, gaps):
        if f in ctx.fingers:
            rows.set(r, f"ik.gap.{f}", gap)
    rows.set(r, "ik.max_gap", float(np.max(np.abs(gaps))))
    if success:
        finals[r] = values
        done.append(r)
    return values, start_row, success


def _gap_message(ctx: Context, rows: Rows, r: int, tolerance: float | None = None) -> str:
    gaps = [(f, rows.get(r, f"ik.gap.{f}")) for f in ctx.fingers]
    if tolerance is None:
        assert ctx.ik_tips is not None
        bad = [(f, g) for f, g in gaps if f in ctx.ik_tips.fingers and abs(g) > ctx.spec.ik.tolerance]
        text = "fingers that could not reach the object: " + ", ".join(f"{f} (gap {g:.4g} m)" for f, g in bad)
        blocking = rows.get(r, "ik.blocking") if ctx.spec.ik.collision_margin is not None else None
        if blocking:
            margin = 1000 * ctx.spec.ik.collision_margin
            way = f"links in the way (at or inside the {margin:.3g} mm margin): {blocking}"
            text = f"{text}; {way}" if bad else way
        return text
    bad = [(f, g) for f, g in gaps if abs(g) > tolerance]
    return f"fingertips beyond the contact tolerance {tolerance:g} m: " + ", ".join(
        f"{f} (gap {g:.4g} m)" for f, g in bad
    )


def _mark_skipped(rows: Rows, columns: Sequence[tuple[str, str]]) -> None:
    statuses = [name for name, _ in columns if name.endswith(".status")]
    for r in range(rows.n):
        for name in statuses:
            if rows.data[name][r] is None:
                rows.data[name][r] = "skipped"


def failed_table(task: ChunkTask, message: str) -> Any:
    """Rows for samples that could not be computed at all (their worker died)."""
    ctx = context(task)
    spec = ctx.spec
    n = len(task.samples)
    rows = Rows(ctx.columns, n)
    for r in range(n):
        rows.set(r, "sample", task.samples[r])
        for p, v in zip(spec.parameters, task.values[r]):
            rows.set(r, p.path, json.dumps(v, sort_keys=True) if p.kind == "json" else v)
        rows.set(r, "status", STATUS_ERROR)
        rows.set(r, "error", message)
    _mark_skipped(rows, ctx.columns)
    from .storage import rows_to_table

    return rows_to_table(rows, ctx.columns, task.spec_hash, task.chunk, {"samples": n})
