"""Stance sweeps: a stance document (``docs/stances.md``) over a grid or random samples of its
parameters, each sample answered by :func:`~handgrasp.robot.answers.analyze_stance`.

The spec is a sweep spec whose ``base`` is a stance document (a ``robot`` key)::

    base: go2_stand.yaml                  # or the document inline
    parameters:
      base_shift[0]: {from: -0.2, to: 0.2, num: 21}
      base_shift[1]: {from: -0.2, to: 0.2, num: 21}
      "contacts[*].mu": [0.3, 0.6]
    sampling: grid                        # or {random: N, seed: S}
    analyses: {least_friction: false, push: true}
    name: go2_support

Paths and values are those of hand sweeps (:mod:`handgrasp.sweep.paths`,
:mod:`handgrasp.sweep.parameters`); ``robot`` and the feet in contact are fixed. The samples run
in this process, one after the other (a stance answers in tens of milliseconds), the robot
loaded once. ``DIR/results.parquet`` (and ``results.csv``) hold one row per sample; ``handgrasp
plot`` reads them. Columns: ``sample``, one per parameter, ``status`` (``ok``, ``invalid``: the
document does not give a stance, e.g. a foot out of reach; ``error``), ``error``, then
``can_stand``, ``existence.margin``, ``limiting`` (the bounds blamed by the certificate,
``;``-separated), ``limiting_joint`` (the first joint among them), ``com.x/y/z`` [m],
``objective``, ``torque_usage`` (largest ``|tau| / limit`` at the MAXDET optimum) and
``torque_joint``, ``payload`` [kg], ``payload.limiting_joint``, with ``push: true`` ``push``
[N] and ``push.limiting_joint``, with ``least_friction: true`` ``least_friction``.
"""

from __future__ import annotations

import json
import math
import sys
import time
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..core.exceptions import HandgraspError, InvalidInputError
from .parameters import Parameter, make_samples, parse_parameter, parse_sampling
from .paths import SweepSpecError, assign

SPEC_KEYS = ("base", "parameters", "sampling", "analyses", "name", "description", "chunk_size", "contact_ik")
ANALYSES = ("push", "least_friction")


def is_stance_sweep(path: str | Path) -> bool:
    """True when the sweep spec at ``path`` has a stance document as its base."""
    from ..files.grasp_file import read_document

    try:
        spec = read_document(path)
    except HandgraspError:  # not readable, or not a mapping: the hand sweep's checks say why
        return False
    base = spec.get("base")
    if isinstance(base, str):
        try:
            base = read_document(Path(path).parent / base)
        except HandgraspError:
            return False
    return isinstance(base, Mapping) and "robot" in base


@dataclass(frozen=True, eq=False)
class StanceSweep:
    """A parsed stance sweep: the base document, its folder, the parameters, the samples, which
    optional analyses run, and the name."""

    base: dict[str, Any]
    base_dir: Path
    parameters: tuple[Parameter, ...]
    samples: Any
    analyses: Mapping[str, bool]
    name: str

    def sample_document(self, values: Any) -> dict[str, Any]:
        doc: Any = self.base
        for p, v in zip(self.parameters, values):
            doc = assign(doc, p.steps, v)
        return doc


def load_stance_sweep(path: str | Path) -> StanceSweep:
    """Read and check a stance sweep spec (see the module's docstring)."""
    from ..files.grasp_file import read_document

    path = Path(path)
    spec = read_document(path)
    unknown = set(spec) - set(SPEC_KEYS)
    if unknown:
        key = sorted(unknown)[0]
        raise SweepSpecError(key, spec[key], f"unknown key; keys of a stance sweep: {', '.join(SPEC_KEYS)}")
    base, base_dir = spec.get("base"), path.parent
    if isinstance(base, str):
        base_path = path.parent / base
        base, base_dir = read_document(base_path), base_path.parent
    if not isinstance(base, Mapping) or "robot" not in base:
        raise SweepSpecError("base", base, "must be a stance document (with a robot key) or its path")
    sampling = parse_sampling(spec.get("sampling"))
    params = spec.get("parameters") or {}
    if not isinstance(params, Mapping):
        raise SweepSpecError("parameters", params, "must be a mapping path -> values")
    parameters = tuple(
        parse_parameter(str(p), v, base, sampling.mode == "random", kind="stance") for p, v in params.items()
    )
    analyses = spec.get("analyses") or {}
    if not isinstance(analyses, Mapping) or set(analyses) - set(ANALYSES):
        raise SweepSpecError("analyses", analyses, f"must be a mapping with keys among {', '.join(ANALYSES)} (bools)")
    flags = {k: bool(analyses.get(k, False)) for k in ANALYSES}
    return StanceSweep(
        dict(base), base_dir, parameters, make_samples(parameters, sampling), flags, str(spec.get("name", path.stem))
    )


def _joint(limiting: Any, joints: Any) -> str:
    for name, _ in limiting:
        joint = name.rsplit(" ", 1)[0]
        if joint in joints:
            return joint
    return ""


def stance_row(doc: Mapping[str, Any], base_dir: Path, analyses: Mapping[str, bool], cache: dict) -> dict[str, Any]:
    """The answers of one stance document as a table row (see the module's docstring)."""
    from ..files.stance_document import stance_from_document
    from ..robot.answers import analyze_stance

    key = json.dumps(doc.get("robot"), sort_keys=True, default=str)
    if key in cache:  # the robot once per sweep
        doc = {**doc, "robot": cache[key]}
    stance = stance_from_document(doc, base_dir)
    cache.setdefault(key, stance.robot)
    if not analyses.get("push"):
        stance = _without_push_question(stance)
    a = analyze_stance(stance, "auto", friction=bool(analyses.get("least_friction")))
    joints = stance.joint_names
    ex, opt = a.analysis.existence, a.analysis.optimization
    row: dict[str, Any] = {
        "can_stand": a.can_stand,
        "existence.margin": float(ex.margin) if ex is not None else math.nan,
        "limiting": "; ".join(name for name, _ in a.limiting),
        "limiting_joint": _joint(a.limiting, joints),
        "com.x": float(stance.com[0]),
        "com.y": float(stance.com[1]),
        "com.z": float(stance.com[2]),
        "objective": float(opt.objective) if opt is not None else math.nan,
        "torque_usage": math.nan,
        "torque_joint": "",
    }
    if opt is not None and opt.force is not None:
        tau = stance.joint_torques(opt.force)
        limit = np.where(tau >= 0, stance.effort_upper, -stance.effort_lower)
        usage = np.where(np.isfinite(limit) & (limit > 0), np.abs(tau) / np.where(limit > 0, limit, 1.0), 0.0)
        j = int(np.argmax(usage))
        row["torque_usage"], row["torque_joint"] = float(usage[j]), joints[j]
    p = a.analysis.payload
    row["payload"] = float(p.mass) if p is not None else math.nan
    row["payload.limiting_joint"] = _joint(a.payload_limiting, joints)
    if analyses.get("push"):
        row["push"] = float(a.push.mass) if a.push is not None else math.nan
        row["push.limiting_joint"] = _joint(a.push_limiting, joints)
    if analyses.get("least_friction"):
        row["least_friction"] = float(a.friction.mu) if a.friction is not None else math.nan
    return row


def _without_push_question(stance: Any) -> Any:
    import dataclasses

    return dataclasses.replace(stance, push_direction=None)


def run_stance_sweep(spec_path: str | Path, out: str | Path, csv: bool = False, progress: bool = False) -> Path:
    """Run a stance sweep into the folder ``out`` (``results.parquet``, ``sweep.json``; with
    ``csv``, ``results.csv``); return the table's path."""
    import pyarrow as pa
    import pyarrow.parquet as pq

    sweep = load_stance_sweep(spec_path)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    cache: dict = {}
    rows = []
    start = time.perf_counter()
    for i, values in enumerate(sweep.samples.values):
        doc = sweep.sample_document(values)
        row: dict[str, Any] = {"sample": i}
        row.update({p.path: v for p, v in zip(sweep.parameters, values)})
        try:
            row.update(stance_row(doc, sweep.base_dir, sweep.analyses, cache), status="ok", error="")
        except InvalidInputError as err:
            row.update(status="invalid", error=str(err))
        except HandgraspError as err:
            row.update(status="error", error=str(err))
        rows.append(row)
        if progress and sys.stderr.isatty():
            print(f"\r{i + 1}/{len(sweep.samples)} samples", end="", file=sys.stderr, flush=True)
    if progress and sys.stderr.isatty():
        print(file=sys.stderr)
    names: list[str] = []
    for row in rows:
        names += [k for k in row if k not in names]
    table = pa.table({k: [r.get(k) for r in rows] for k in names})
    path = out / "results.parquet"
    pq.write_table(table, path)
    if csv:
        import pyarrow.csv as pacsv

        pacsv.write_csv(table, out / "results.csv")
    manifest = {
        "name": sweep.name,
        "kind": "stance",
        "samples": len(rows),
        "parameters": [p.path for p in sweep.parameters],
        "status": {s: sum(r["status"] == s for r in rows) for s in ("ok", "invalid", "error")},
        "time": time.perf_counter() - start,
    }
    (out / "sweep.json").write_text(json.dumps(manifest, indent=1), encoding="utf-8")
    return path
