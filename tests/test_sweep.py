"""Sweeps in one process: the batched kinematics against the reference route (contact IK, hand
grasp documents), the table's rows and columns, failed samples kept as rows, the analyses'
answers against direct solver calls, the command line and its bad input, plots."""

from __future__ import annotations

import dataclasses
import json
import math
from pathlib import Path

import numpy as np
import pyarrow.parquet as pq
import pytest
import yaml

from handgrasp import (
    Bounds,
    CapacityProblem,
    Contact,
    ExistenceProblem,
    ForceClosureProblem,
    Grasp,
    OptimizationProblem,
)
from handgrasp.cli import main
from handgrasp.core.contacts import ContactLayout, contact_frames
from handgrasp.files.hand_document import spec_from_hand_document
from handgrasp.hand.contact_ik import contact_ik, solve_contact_ik
from handgrasp.hand.hand_grasp import (
    FingerContact,
    GraspInputs,
    contact_jacobians,
    grasp_at_posture,
    grasps_at_postures,
)
from handgrasp.hand.kinematics import FingerSet, HandKinematics
from handgrasp.hand.model import load_hand
from handgrasp.hand.objects import Box, Cylinder, Pose, Sphere
from handgrasp.solvers.native.solver import NativeSolver
from handgrasp.sweep.driver import prepare, run_sweep

ROOT = Path(__file__).resolve().parents[1]
BASE = ROOT / "examples" / "allegro_sphere.yaml"
ROUGH = {f"joint_{i}.0": v for i, v in enumerate([0, 0.6, 0.6, 0.6] * 3 + [1.0, 0.6, 0.5, 0.5])}


def write_spec(folder: Path, name: str = "spec.yaml", **fields) -> Path:
    doc = {
        "name": "small",
        "base": str(BASE),
        "parameters": {"object.position[2]": [0.06, 0.075], "object.position[0]": [0.075, 0.08, 0.085]},
        "analyses": {"force_closure": True, "optimization": {"joint_torques": True}},
        "chunk_size": 2,
    }
    doc.update(fields)
    path = folder / name
    path.write_text(yaml.safe_dump(doc, sort_keys=False))
    return path


@pytest.fixture(scope="module")
def hand():
    return load_hand("allegro_right_hand")


@pytest.fixture(scope="module")
def study(tmp_path_factory):
    """A small sweep with every analysis, run once in this process."""
    folder = tmp_path_factory.mktemp("study")
    spec = write_spec(
        folder,
        parameters={"object.radius": [0.035, 0.04], "object.position[0]": [0.075, 0.08]},
        analyses={
            "force_closure": True,
            "optimization": {"joint_torques": True},
            "existence": {"hold": "document", "push": [0, 0, 40, 0, 0, 0]},
            "capacity": {"payload": {"direction": "payload", "limiting": True}},
            "min_friction": {"lower": 0.02, "upper": 1.5, "tolerance": 0.01},
        },
    )
    report = run_sweep(spec, folder / "out", engine="serial", progress=False)
    return report, pq.read_table(report.table_path).to_pylist(), prepare(spec)


# ---------------------------------------------------------------------------------------------
# The batched kinematics against the reference route


@pytest.mark.parametrize(
    "obj",
    [
        Sphere(0.04, pose=Pose.from_rpy([0.08, 0.0, 0.06], [0.3, -0.2, 0.5])),
        Box(np.array([0.05, 0.03, 0.04]), pose=Pose.from_rpy([0.1, 0.0, 0.05], [0.3, 0.2, 0.1])),
        Cylinder(0.03, 0.1, pose=Pose.from_rpy([0.1, 0.01, 0.05], [0.3, 0.2, 0.1])),
    ],
    ids=["sphere", "box", "cylinder"],
)
def test_closest_surfaces_match_the_objects(obj):
    rng = np.random.default_rng(1)
    points = obj.pose.position + rng.normal(size=(300, 3)) * 0.04
    d, q, n = obj.closest_surfaces(points)
    for i, p in enumerate(points):
        ref = obj.closest_surface(p)
        assert abs(ref.distance - d[i]) < 1e-15
        assert np.abs(ref.point - q[i]).max() < 1e-15 and np.abs(ref.normal - n[i]).max() < 1e-14


def test_contact_ik_and_grasp_match_the_reference(hand):
    sphere = Sphere(0.04, pose=Pose(np.array([0.08, 0.0, 0.06])), mass=0.1)
    ws = HandKinematics(hand)
    tips = FingerSet(hand, hand.fingers)
    ref = solve_contact_ik(hand, hand.at(ROUGH), sphere)
    out = contact_ik(ws, tips, hand.values(ROUGH), sphere)
    assert out.success and ref.success and out.iterations == ref.iterations
    assert np.abs(out.values - ref.posture.values).max() < 1e-12
    assert np.allclose(out.gaps, list(ref.gaps.values()), atol=1e-15)

    fingers = [
        FingerContact(f, m, 0.5, 0.005, t1)
        for f, m, t1 in zip(hand.fingers, ["sfce", "pcwf", "sfcl", "sfce"], [None, None, (0.0, 1.0, 0.0), None])
    ]
    hg = grasp_at_posture(hand.at(out.values), sphere, fingers)
    ws.update(out.values)
    d, points, outward = sphere.closest_surfaces(ws.centers(tips))
    layout = ContactLayout([f.model for f in fingers])
    t1 = [None if f.t1 is None else np.array(f.t1) for f in fingers]
    normals, frames = contact_frames(-outward, np.array([np.full(3, np.nan) if t is None else t for t in t1]))
    contacts = layout.contacts(points - sphere.pose.position, normals, frames, [0.5] * 4, [0.005] * 4, t1)
    grasp = Grasp.trusted(contacts)
    from_arrays = Grasp.from_arrays(points - sphere.pose.position, -outward, layout.models, 0.5, 0.005, t1)
    for c, r in zip(from_arrays.contacts, contacts):
        for name in ("position", "normal", "frame"):
            assert np.array_equal(getattr(c, name), getattr(r, name)) and not getattr(c, name).flags.writeable
        assert (c.model, c.mu, c.mu_t, c.t1 is None) == (r.model, r.mu, r.mu_t, r.t1 is None)
    assert np.array_equal(from_arrays.G, grasp.G)
    for c, r in zip(contacts, hg.grasp.contacts):
        fresh = Contact(c.position, c.normal, c.model, c.mu, c.mu_t, c.t1)  # the constructor on the same data
        for name in ("position", "normal", "frame"):
            assert np.abs(getattr(c, name) - getattr(fresh, name)).max() < 1e-15
            assert np.abs(getattr(c, name) - getattr(r, name)).max() < 1e-15
        assert (c.model, c.mu, c.mu_t) == (fresh.model, fresh.mu, fresh.mu_t)
        assert (c.t1 is None) == (r.t1 is None)
    assert np.abs(grasp.G - hg.grasp.G).max() < 1e-15
    assert np.abs(grasp.G - Grasp(grasp.contacts).G).max() < 1e-16
    J = contact_jacobians(ws.point_jacobians(tips, points), frames, layout)
    assert np.abs(J - hg.jacobian).max() < 1e-15
    assert np.abs(ws.gravity_torques(out.values, np.array([0, 0, -9.81])) - hg.gravity_torques).max() < 1e-15
    g = ws.gravity_torques(out.values, np.array([0, 0, -9.81]))
    for lo, hi in ((None, None), (np.array(-20.0), np.array(20.0)), (np.full(15, -3.0), np.full(15, 4.0))):
        fast = Bounds.from_hand(lo, hi, J, g, hand.effort_limits)
        ref = Bounds(lo, hi, J, g, -hand.effort_limits, hand.effort_limits)
        for name in ("force_lower", "force_upper", "jacobian", "gravity", "effort_lower", "effort_upper"):
            a, b = getattr(fast, name), getattr(ref, name)
            assert (a is None and b is None) or (np.array_equal(a, b) and not a.flags.writeable), name
        A1, b1, l1 = fast.inequalities(15)
        A2, b2, l2 = ref.inequalities(15)
        assert np.array_equal(A1, A2) and np.array_equal(b1, b2) and l1 == l2
    slippery = grasp.with_friction(0.2)
    assert [c.mu for c in slippery.contacts] == [0.2] * 4 and slippery.G is grasp.G
    assert [c.mu for c in grasp.contacts] == [0.5] * 4


def test_batch_assembly_matches_grasp_at_posture(hand):
    """Several samples at once (sphere, box, cylinder; mixed contact models; a given t1) give
    what ``grasp_at_posture`` gives for each."""
    ws = HandKinematics(hand)
    tips = FingerSet(hand, hand.fingers)
    objects = [
        Sphere(0.04, pose=Pose(np.array([0.08, 0.0, 0.06])), mass=0.1),
        Box(np.array([0.06, 0.08, 0.06]), pose=Pose.from_rpy([0.085, 0.0, 0.05], [0.0, 0.0, 0.1])),
        Cylinder(0.035, 0.12, pose=Pose.from_rpy([0.08, 0.0, 0.055], [1.5708, 0.0, 0.0])),
        Sphere(0.035, pose=Pose(np.array([0.075, 0.0, 0.05]))),
    ]
    models = [("sfce", "pcwf", "sfcl", "sfce"), ("pcwf",) * 4, ("sfce",) * 4, ("sfcl", "sfce", "pcwf", "pcwf")]
    t1s = [(None, None, (0.0, 1.0, 0.0), None), (None,) * 4, ((1.0, 0.0, 0.0), None, None, None), (None,) * 4]
    inputs, refs = [], []
    for obj, mods, t1 in zip(objects, models, t1s):
        out = contact_ik(ws, tips, hand.values(ROUGH), obj)
        assert out.success, type(obj).__name__
        fingers = [FingerContact(f, m, 0.6, 0.004, t) for f, m, t in zip(hand.fingers, mods, t1)]
        refs.append(grasp_at_posture(hand.at(out.values), obj, fingers, force_bounds=[-20, 20]))
        inputs.append(
            GraspInputs(
                out.values,
                obj,
                ContactLayout(mods),
                (0.6,) * 4,
                (0.004,) * 4,
                tuple(None if t is None else np.array(t) for t in t1),
                np.array([0.0, 0.0, -9.81]),
                np.array(-20.0),
                np.array(20.0),
                hand.effort_limits,
                1e-3,
            )
        )
    far = dataclasses.replace(inputs[0], object=Sphere(0.03, pose=Pose(np.array([0.2, 0.0, 0.0]))))
    batch = grasps_at_postures(ws, tips, inputs + [far])
    assert batch[-1].grasp is None and batch[-1].gaps.min() > 0.01  # apart: no grasp, the gaps tell
    for got, ref in zip(batch, refs):
        assert np.abs(got.grasp.G - ref.grasp.G).max() < 1e-15
        for c, r in zip(got.grasp.contacts, ref.grasp.contacts):
            for name in ("position", "normal", "frame"):
                assert np.abs(getattr(c, name) - getattr(r, name)).max() < 1e-15, name
            assert (c.model, c.mu, c.mu_t, c.t1 is None) == (r.model, r.mu, r.mu_t, r.t1 is None)
        assert got.grasp.models == ref.grasp.models and got.grasp.m == ref.grasp.m
        assert np.abs(got.bounds.jacobian - ref.jacobian).max() < 1e-15
        assert np.abs(got.bounds.gravity - ref.gravity_torques).max() < 1e-15
        A1, b1, l1 = got.bounds.inequalities(got.grasp.m)
        A2, b2, l2 = ref.bounds.inequalities(ref.grasp.m)
        assert np.abs(A1 - A2).max() < 1e-15 and np.abs(b1 - b2).max() < 1e-13 and l1 == l2
        assert np.abs(got.gaps - [lc.gap for lc in ref.located]).max() < 1e-15


def test_sample_grasp_matches_the_hand_grasp_document(study, hand):
    """A sample's grasp equals what ``spec_from_hand_document`` makes of its document at the
    posture the sweep found."""
    from handgrasp.sweep import runner

    report, rows, prepared = study
    spec = prepared.spec
    ctx = runner.make_context(spec, prepared.hand)
    ok = [row for row in rows if row["status"] == "ok"]
    assert len(ok) >= 2
    values = [spec.samples.values[row["sample"]] for row in ok]
    postures = [np.array([row[f"q.{j}"] for j in hand.joint_names]) for row in ok]
    setups = [ctx.builder.build(v) for v in values]
    batch = runner.assemble(ctx, setups, postures)  # all at once
    for v, q, setup, item in zip(values, postures, setups, batch):
        doc = dict(spec.sample_document(v), posture=dict(zip(hand.joint_names, q.tolist())), ik=False)
        ref = spec_from_hand_document(doc, BASE.parent)
        assert np.abs(item.grasp.G - ref.grasp.G).max() < 1e-15
        for c, r in zip(item.grasp.contacts, ref.grasp.contacts):
            assert np.abs(c.frame - r.frame).max() < 1e-15 and np.abs(c.position - r.position).max() < 1e-15
            assert (c.model, c.mu, c.mu_t) == (r.model, r.mu, r.mu_t)
        assert np.abs(item.bounds.jacobian - ref.bounds.jacobian).max() < 1e-15
        assert np.abs(item.bounds.gravity - ref.bounds.gravity).max() < 1e-15
        assert np.array_equal(item.bounds.effort_upper, ref.bounds.effort_upper)
        assert np.abs(setup.task_wrench - ref.wrench).max() < 1e-15
        assert np.abs(item.gaps).max() < 1e-6
        A, b, _ = item.bounds.inequalities(item.grasp.m)
        A2, b2, _ = ref.bounds.inequalities(ref.grasp.m)
        assert np.abs(A - A2).max() < 1e-15 and np.abs(b - b2).max() < 1e-13


# ---------------------------------------------------------------------------------------------
# The table


def test_one_row_per_sample_with_ik_and_analyses(study):
    report, rows, prepared = study
    spec = prepared.spec
    assert [r["sample"] for r in rows] == list(range(spec.n_samples)) == list(range(4))
    assert report.computed_chunks == 2 and report.resumed_chunks == 0
    for r, values in zip(rows, spec.samples.values):
        assert (r["object.radius"], r["object.position[0]"]) == values
        assert r["status"] in ("ok", "ik_failed")
        assert r["ik.time"] > 0
        if r["status"] == "ok":
            assert r["ik.success"] and r["ik.max_gap"] <= 1e-6 and r["error"] == ""
            assert all(abs(r[f"ik.gap.{f}"]) <= 1e-6 for f in ("index", "middle", "ring", "thumb"))
            for a in ("force_closure", "optimization", "existence.hold", "capacity.payload", "min_friction"):
                assert r[f"{a}.status"] not in (None, "skipped", "error"), a
                assert r[f"{a}.time"] >= 0
    assert rows[3]["ik.start"] == 2  # warm start from the neighbour in the chunk
    assert rows[2]["ik.start"] == -1  # the first of a chunk starts from the document's posture
    assert rows[1]["status"] == "ik_failed" and "thumb" in rows[1]["error"]  # r = 3.5 cm at x = 8 cm: out of reach


def test_answers_match_direct_solver_calls(study, hand):
    report, rows, prepared = study
    spec = prepared.spec
    solver = NativeSolver()
    from handgrasp.sweep import runner

    ctx = runner.make_context(spec, prepared.hand)
    ok = [r for r in rows if r["status"] == "ok"]
    assert ok
    for row in ok:
        q = np.array([row[f"q.{j}"] for j in hand.joint_names])
        setup = ctx.builder.build(spec.samples.values[row["sample"]])
        item = runner.assemble(ctx, [setup], [q])[0]
        g, b, F = item.grasp, item.bounds, setup.task_wrench
        fc = solver.force_closure(ForceClosureProblem(g))
        assert row["force_closure.answer"] == fc.has_force_closure and row["force_closure.rank"] == 6
        assert math.isclose(row["force_closure.margin"], fc.margin, rel_tol=1e-7)
        opt = solver.optimization(OptimizationProblem(g, b, F))
        assert math.isclose(row["optimization.answer"], opt.objective, rel_tol=1e-8)
        tau = b.joint_torques(opt.force)
        usage = np.abs(tau) / 15.0
        assert math.isclose(row["optimization.torque_usage"], usage.max(), rel_tol=1e-5)
        assert row["optimization.torque_joint"] == hand.joint_names[int(np.argmax(usage))]
        assert np.allclose([row[f"optimization.tau.{j}"] for j in hand.joint_names], tau, atol=1e-6)
        normals = [row[f"optimization.normal.{f}"] for f in ("index", "middle", "ring", "thumb")]
        assert np.allclose(normals, g.normal_forces(opt.force), rtol=1e-5)
        assert row["existence.hold.answer"] is True and row["existence.push.answer"] is False
        assert row["existence.push.limiting"]  # the bounds that block 40 N
        cap = row["capacity.payload.answer"]
        d = np.array([0, 0, 9.81, 0, 0, 0])
        ref = solver.capacity(CapacityProblem(g, b, d, F))
        assert math.isclose(cap, ref.capacity, rel_tol=1e-6)
        above = solver.existence(ExistenceProblem(g, b, F + 1.01 * cap * d))
        assert not above.feasible and row["capacity.payload.margin"] < 0
        first = row["capacity.payload.limiting_bound"]
        assert first and first in row["capacity.payload.limiting"]
        mu = row["min_friction.answer"]
        assert row["min_friction.status"] in ("optimal", "at_lower")
        assert solver.force_closure(ForceClosureProblem(g.with_friction(mu))).has_force_closure
        if row["min_friction.status"] == "optimal":
            below = g.with_friction(mu - 0.01)
            assert not solver.force_closure(ForceClosureProblem(below)).has_force_closure


def test_failed_samples_are_rows_with_their_status(tmp_path):
    # z = 0.075: the thumb cannot reach; no IK at all: the fingertips are apart
    spec = write_spec(tmp_path, parameters={"object.position[2]": [0.06, 0.075]}, chunk_size=4)
    report = run_sweep(spec, tmp_path / "a", engine="serial", progress=False)
    rows = pq.read_table(report.table_path).to_pylist()
    assert [r["status"] for r in rows] == ["ok", "ik_failed"]
    bad = rows[1]
    assert "thumb" in bad["error"] and bad["ik.success"] is False and bad["ik.max_gap"] > 1e-6
    assert bad["force_closure.status"] == "skipped" and bad["force_closure.answer"] is None
    assert math.isnan(bad["optimization.answer"])

    spec = write_spec(tmp_path, "noik.yaml", parameters={"object.position[2]": [0.06]}, contact_ik=False)
    rows = pq.read_table(run_sweep(spec, tmp_path / "b", engine="serial", progress=False).table_path).to_pylist()
    assert rows[0]["status"] == "not_in_contact" and "contact tolerance" in rows[0]["error"]


def test_a_sample_that_raises_is_recorded_and_the_sweep_goes_on(tmp_path, monkeypatch):
    monkeypatch.setenv("HANDGRASP_SWEEP_FAULT", "raise:1")
    spec = write_spec(tmp_path)
    report = run_sweep(spec, tmp_path / "out", engine="serial", progress=False)
    rows = pq.read_table(report.table_path).to_pylist()
    assert len(rows) == 6
    assert rows[1]["status"] == "error" and "injected fault at sample 1" in rows[1]["error"]
    assert rows[0]["status"] == "ok" and rows[2]["status"] == "ok"
    assert rows[1]["force_closure.status"] == "skipped"


def test_solver_failure_on_one_sample_is_recorded(tmp_path, monkeypatch):
    """A batch that raises is solved problem by problem: only the culprit fails."""
    from handgrasp.solvers.native import solver as native

    original = native.NativeSolver.force_closure_batch
    calls = []
    culprit = []

    def flaky(self, problems):
        calls.append(len(problems))
        if not culprit:
            culprit.append(problems[-1].grasp)  # the last sample of the first batch
        if any(p.grasp is culprit[0] for p in problems):
            raise FloatingPointError("boom")
        return original(self, problems)

    monkeypatch.setattr(native.NativeSolver, "force_closure_batch", flaky)
    spec = write_spec(tmp_path, parameters={"object.position[0]": [0.075, 0.085]}, chunk_size=2)
    rows = pq.read_table(run_sweep(spec, tmp_path / "o", engine="serial", progress=False).table_path).to_pylist()
    assert calls[0] == 2 and calls[1:] == [1, 1]
    statuses = [r["force_closure.status"] for r in rows]
    assert statuses == ["optimal", "error"]
    bad = rows[1]
    assert bad["status"] == "error" and "FloatingPointError: boom" in bad["error"]
    assert bad["optimization.status"] == "optimal"  # the other analyses still ran


# ---------------------------------------------------------------------------------------------
# Command line


def test_cli_sweep_writes_table_and_csv(tmp_path, capsys):
    spec = write_spec(tmp_path)
    out = tmp_path / "out"
    code = main(["sweep", str(spec), "--out", str(out), "--csv", "--engine", "serial", "--no-progress"])
    stdout, stderr = capsys.readouterr()
    assert code == 0, stderr
    assert "6 samples in 3 chunks (3 computed, 0 already done)" in stdout
    assert sorted(p.name for p in (out / "chunks").iterdir()) == [f"chunk-00000{i}.parquet" for i in range(3)]
    manifest = json.loads((out / "sweep.json").read_text())
    assert manifest["n_samples"] == 6 and manifest["chunk_size"] == 2 and len(manifest["spec_hash"]) == 64
    table = pq.read_table(out / "results.parquet")
    assert table.num_rows == 6
    csv = (out / "results.csv").read_text().splitlines()
    assert len(csv) == 7 and '"object.position[2]"' in csv[0]
    # again: nothing to compute
    code = main(["sweep", str(spec), "--out", str(out), "--engine", "serial", "--no-progress"])
    assert code == 0 and "(0 computed, 3 already done)" in capsys.readouterr().out
    # another chunk size is another sweep
    code = main(["sweep", str(spec), "--out", str(out), "--chunk-size", "3", "--no-progress"])
    err = capsys.readouterr().err.strip()
    assert code == 2 and "another sweep spec" in err and "chunk size 2" in err and "\n" not in err


@pytest.mark.parametrize(
    "fields, words",
    [
        ({"parameters": {"object.radiu": [0.03]}}, "parameters.object.radiu"),
        ({"parameters": {"posture.joint_1.O": [0.1]}}, "unknown joint 'joint_1.O'"),
        ({"parameters": {"objekt.radius": [0.03]}}, "unknown key 'objekt'"),
        ({"parameters": {"object.radius": []}}, "empty list"),
        ({"parameters": {"object.radius": {"from": 0.03, "to": 0.05, "num": 0}}}, "empty range"),
        ({"parameters": {"contacts[*].mu": [0.5, -1]}}, "contacts[0].mu: must be a finite number > 0"),
        ({"parameters": {"posture.joint_1.0": [0.5, 3.0]}}, "outside the joint limits"),
        (
            {
                "base": {
                    "hand": "no_such_hand",
                    "posture": {},
                    "object": {"type": "sphere", "radius": 0.04},
                    "contacts": ["index"],
                },
                "parameters": {},
            },
            "base.hand: unknown hand",
        ),
        (
            {
                "base": {
                    "hand": "allegro_right_hand",
                    "posture": ROUGH,
                    "object": {"type": "pyramid"},
                    "contacts": ["index"],
                },
                "parameters": {},
            },
            "base.object.type",
        ),
        (
            {
                "base": {
                    "hand": "allegro_right_hand",
                    "posture": ROUGH,
                    "object": {"type": "sphere", "radius": 0.04},
                    "contacts": ["pinky"],
                },
                "parameters": {},
            },
            "unknown finger",
        ),
        ({"base": "no/such/file.yaml"}, "base: no such file"),
    ],
)
def test_cli_bad_input_one_line_exit_2_before_any_work(tmp_path, capsys, fields, words):
    spec = write_spec(tmp_path, **fields)
    out = tmp_path / "out"
    code = main(["sweep", str(spec), "--out", str(out), "--no-progress"])
    stdout, stderr = capsys.readouterr()
    assert code == 2
    lines = stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("handgrasp: error:") and words in lines[0], stderr
    assert not out.exists()  # nothing was started


def test_cli_bad_command_line(tmp_path, capsys):
    spec = write_spec(tmp_path)
    assert main(["sweep", str(tmp_path / "missing.yaml"), "--out", str(tmp_path / "o")]) == 2
    assert "no such file" in capsys.readouterr().err
    assert main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--scheduler", "tcp://1.2.3.4:1"]) == 2
    assert "--scheduler needs --engine dask" in capsys.readouterr().err
    with pytest.raises(SystemExit):
        main(["sweep", str(spec), "--out", str(tmp_path / "o"), "--workers", "0"])


# ---------------------------------------------------------------------------------------------
# Plots


def test_plots(study, tmp_path, capsys):
    report, rows, prepared = study
    out = report.directory
    code = main(
        ["plot", str(out), "--x", "object.position[0]", "--y", "object.radius", "--value", "force_closure.margin"]
    )
    path = Path(capsys.readouterr().out.splitlines()[0].strip())
    assert code == 0 and path.parent == out and path.read_bytes()[:4] == b"\x89PNG"
    line = tmp_path / "line.png"
    code = main(
        [
            "plot",
            str(out),
            "--x",
            "object.position[0]",
            "--by",
            "object.radius",
            "--value",
            "force_closure.answer",
            "--out",
            str(line),
            "--where",
            "status=ok",
        ]
    )
    assert code == 0 and line.read_bytes()[:4] == b"\x89PNG"
    code = main(
        [
            "plot",
            str(out),
            "--x",
            "object.position[0]",
            "--value",
            "capacity.payload.answer",
            "--where",
            "object.radius=0.04",
            "--out",
            str(tmp_path / "cap.png"),
        ]
    )
    assert code == 0
    binned = tmp_path / "binned.png"
    code = main(
        [
            "plot",
            str(out),
            "--x",
            "object.position[0]",
            "--y",
            "object.radius",
            "--bins",
            "2",
            "--value",
            "min_friction.answer",
            "--agg",
            "max",
            "--out",
            str(binned),
        ]
    )
    assert code == 0 and binned.read_bytes()[:4] == b"\x89PNG"
    code = main(["plot", str(out), "--x", "object.radiuss", "--value", "force_closure.margin"])
    err = capsys.readouterr().err
    assert code == 2 and "no such column" in err and "object.radius" in err
    code = main(["plot", str(out), "--x", "object.radius", "--value", "status"])
    assert code == 2 and "numeric or boolean" in capsys.readouterr().err


def _table_with_failures():
    """9 samples over two parameters, 3 of them failed in the IK, 1 more not in contact."""
    import pyarrow as pa

    status = ["ok", "ik_failed", "ok", "ok", "ik_failed", "not_in_contact", "ok", "ik_failed", "ok"]
    margin = [0.1 * (i + 1) if st == "ok" else None for i, st in enumerate(status)]
    return pa.table(
        {
            "sample": list(range(9)),
            "object.radius": [0.03, 0.03, 0.03, 0.04, 0.04, 0.04, 0.05, 0.05, 0.05],
            "object.position[0]": [0.07, 0.08, 0.09] * 3,
            "status": status,
            "error": ["" if st == "ok" else "failed" for st in status],
            "force_closure.margin": pa.array(margin, type=pa.float64()),
        }
    )


def test_plot_says_how_many_samples_failed(tmp_path, capsys):
    """The mean over the samples that survived the IK is marked as such: the figure and stdout
    give the counts shown and failed, by status."""
    from handgrasp.sweep.plots import plot_sweep_report

    table = _table_with_failures()
    report = plot_sweep_report(table, "object.position[0]", "force_closure.margin", out=tmp_path / "a.png")
    assert (report.total, report.shown, dict(report.failed)) == (9, 5, {"ik_failed": 3, "not_in_contact": 1})
    expected = "5 of 9 samples shown; 4 failed: 3 IK failed (a finger could not reach the object), 1 not in contact"
    assert report.summary == expected
    assert expected in [t.get_text() for t in report.figure.texts]
    x, value, only = "object.position[0]", "force_closure.margin", ["object.radius=0.04"]
    heat = plot_sweep_report(table, x, value, y="object.radius", where=only, out=tmp_path / "b.png")
    ik = "IK failed (a finger could not reach the object)"
    assert heat.summary == f"1 of 3 samples shown; 2 failed: 1 {ik}, 1 not in contact"
    assert heat.summary in [t.get_text() for t in heat.figure.texts]
    path = tmp_path / "results.parquet"
    import pyarrow.parquet as pq

    pq.write_table(table, path)
    assert main(["plot", str(path), "--x", "object.radius", "--value", "force_closure.margin"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert Path(lines[0]).is_file() and lines[1] == expected


def test_plot_out_into_a_missing_folder_says_it_creates_it(tmp_path, capsys):
    path = tmp_path / "results.parquet"
    import pyarrow.parquet as pq

    pq.write_table(_table_with_failures(), path)
    target = tmp_path / "figures" / "sweep" / "fc.png"
    plot = ["plot", str(path), "--x", "object.radius", "--value", "force_closure.margin", "--out"]
    assert main([*plot, str(target)]) == 0
    captured = capsys.readouterr()
    assert target.read_bytes()[:4] == b"\x89PNG"
    assert f"created folder {tmp_path / 'figures'} (for --out)" in captured.err
    assert f"created folder {tmp_path / 'figures' / 'sweep'} (for --out)" in captured.err
    assert captured.out.splitlines()[0] == str(target)
    # an existing folder: nothing said about folders
    assert main([*plot, str(target)]) == 0
    assert "created folder" not in capsys.readouterr().err
    # a file where the folder should be: exit 2 naming --out
    blocker = tmp_path / "plain"
    blocker.write_text("x")
    code = main([*plot, str(blocker / "fc.png")])
    assert code == 2 and "--out" in capsys.readouterr().err


def test_sweeping_models_mass_limits_and_a_joint(tmp_path):
    """Contact models, the object's mass, the effort limits and one joint of a finger out of
    contact: each lands where it should."""
    base = yaml.safe_load(BASE.read_text())
    base["contacts"] = [c for c in base["contacts"] if c["finger"] != "ring"]
    base.pop("force_bounds")
    base["ik"] = {"collision_margin": None}  # the ring finger, out of contact and not moved, stays where set
    spec = write_spec(
        tmp_path,
        base=base,
        parameters={
            "contacts[*].model": ["pcwf", "sfce"],
            "object.mass": [0.1, 0.6],
            "effort_limits": [15.0, 5.0],
            "posture.joint_9.0": [0.3, 0.9],  # the ring finger: not in contact, not moved
        },
        analyses={"force_closure": True, "capacity": {"payload": {"direction": "payload"}}},
        chunk_size=16,
    )
    rows = pq.read_table(run_sweep(spec, tmp_path / "o", engine="serial", progress=False).table_path).to_pylist()
    assert len(rows) == 16 and all(r["status"] == "ok" for r in rows)
    assert [r["q.joint_9.0"] for r in rows] == [0.3, 0.9] * 8
    assert {r["contacts[*].model"] for r in rows} == {"pcwf", "sfce"}

    def cap(model, mass, limit):
        (r,) = [
            r["capacity.payload.answer"]
            for r in rows
            if (r["contacts[*].model"], r["object.mass"], r["effort_limits"], r["posture.joint_9.0"])
            == (model, mass, limit, 0.3)
        ]
        return r

    for model in ("pcwf", "sfce"):
        # the payload on top of the sphere: 0.5 kg less for a sphere 0.5 kg heavier
        assert math.isclose(cap(model, 0.1, 15.0) - cap(model, 0.6, 15.0), 0.5, rel_tol=1e-6)
        # a third of the torque, a third of the payload (gravity torques of the fingers aside)
        assert cap(model, 0.1, 5.0) < 0.5 * cap(model, 0.1, 15.0)
    assert cap("sfce", 0.1, 15.0) >= cap("pcwf", 0.1, 15.0)  # torsional friction can only help
