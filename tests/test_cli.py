"""The command line as a user meets it: the JSON object of docs/json_output.md, tables, and bad input."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from handgrasp.cli import main

ROOT = Path(__file__).resolve().parents[1]
EXAMPLES = sorted((ROOT / "examples" / "grasps").glob("*.json"))


def run(capsys, *argv):
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("path", EXAMPLES, ids=lambda p: p.stem)
def test_every_example_prints_the_design_object(capsys, path):
    code, out, err = run(capsys, "analyze", str(path), "--json")
    assert code == 0, err
    obj = json.loads(out)
    assert set(obj) >= {"rank", "force_closure"}
    assert set(obj["force_closure"]) >= {"has_force_closure", "margin", "internal_force"}
    assert isinstance(obj["rank"], int)
    assert "existence" in obj  # every example has a wrench
    assert set(obj["existence"]) >= {"feasible", "margin", "force"}
    if obj["existence"]["feasible"]:
        opt = obj["optimization"]
        assert set(opt) >= {"status", "objective", "force", "joint_torques", "iterations"}
        assert opt["status"] == "optimal"
    else:
        assert "optimization" not in obj
        assert obj["existence"]["certificate"]["y"]


def test_json_matches_the_python_api(capsys):
    from handgrasp.core.analyze import analyze
    from handgrasp.files.grasp_file import load_grasp_file

    path = ROOT / "examples" / "grasps" / "four_finger_box.json"
    code, out, _ = run(capsys, "analyze", str(path), "--json")
    obj = json.loads(out)
    a = analyze(load_grasp_file(path))
    assert obj["optimization"]["objective"] == pytest.approx(a.optimization.objective, rel=1e-12)
    x = np.array(obj["optimization"]["force"])
    assert np.abs(a.spec.grasp.G @ x - a.spec.wrench).max() < 1e-9


def test_table_output_is_readable(capsys):
    code, out, _ = run(capsys, "analyze", str(ROOT / "examples" / "grasps" / "three_finger_equilateral.json"))
    assert code == 0
    assert "existence     : no" in out and "certificate" in out and "verified: yes" in out


def test_matrices_flag_adds_the_grasp_map(capsys):
    code, out, _ = run(capsys, "analyze", str(EXAMPLES[0]), "--json", "--matrices")
    obj = json.loads(out)
    assert np.array(obj["grasp_map"]).shape[0] == 6
    assert len(obj["contacts"]) >= 2 and "frame" in obj["contacts"][0]


def write(tmp_path, name, text):
    path = tmp_path / name
    path.write_text(text)
    return str(path)


GOOD = {
    "contacts": [
        {"position": [0, 0, 1], "normal": [0, 0, -1], "model": "sfce", "mu": 0.5, "mu_t": 0.1},
        {"position": [0, 0, -1], "normal": [0, 0, 1], "model": "sfce", "mu": 0.5, "mu_t": 0.1},
    ],
    "wrench": [0, 0, 1, 0, 0, 0],
}


def variant(**changes):
    doc = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        if key.startswith("c0_"):
            doc["contacts"][0][key[3:]] = value
        else:
            doc[key] = value
    return json.dumps(doc)


@pytest.mark.parametrize(
    "name, text, needle",
    [
        ("bad.json", '{"contacts": [', "invalid JSON"),
        ("bad.yaml", "contacts: [\n  - {position: [0, 0", "invalid YAML"),
        ("model.json", variant(c0_model="soft"), "contacts[0].model"),
        ("mu.json", variant(c0_mu=-0.1), "contacts[0].mu"),
        ("nan.json", variant(c0_position=[0, float("nan"), 1]).replace("NaN", "NaN"), "contacts[0].position"),
        ("wrench.json", variant(wrench=[1, 2, 3]), "wrench"),
        ("wrenchnan.json", variant(wrench=[0, 0, float("nan"), 0, 0, 0]), "wrench"),
        ("jac.json", variant(jacobian=[[1, 0], [0, 1]]), "jacobian"),
        ("grav.json", variant(jacobian=np.zeros((8, 2)).tolist(), gravity=[1, 2, 3]), "gravity"),
        ("fb.json", variant(force_bounds=[10, -10]), "force_bounds"),
        ("fb3.json", variant(force_bounds=[1, 2, 3]), "force_bounds"),
        ("weights.json", variant(weights=[1]), "weights"),
        ("typo.json", variant(wrnch=[0, 0, 0, 0, 0, 0]), "wrnch"),
        ("empty.json", '{"contacts": []}', "contacts"),
        ("list.json", "[1, 2]", "top level"),
        ("normal.json", variant(c0_normal=[0, 0, 0]), "contacts[0].normal"),
    ],
)
def test_bad_input_exits_2_with_one_line_naming_the_field(capsys, tmp_path, name, text, needle):
    code, out, err = run(capsys, "analyze", write(tmp_path, name, text), "--json")
    assert code == 2
    assert out == ""
    assert err.count("\n") == 1 and needle in err and "Traceback" not in err


def test_missing_file(capsys, tmp_path):
    code, _, err = run(capsys, "analyze", str(tmp_path / "nope.json"))
    assert code == 2 and "no such file" in err


def test_console_script_runs_in_a_fresh_process(tmp_path):
    path = write(
        tmp_path,
        "g.yaml",
        "contacts:\n"
        + "".join(
            f"  - {{position: {c['position']}, normal: {c['normal']}, model: sfce, mu: 0.5, mu_t: 0.1}}\n"
            for c in GOOD["contacts"]
        )
        + "wrench: [0, 0, 1, 0, 0, 0]\n",
    )
    done = subprocess.run(
        [sys.executable, "-m", "handgrasp.cli", "analyze", path, "--json"], capture_output=True, text=True, timeout=120
    )
    assert done.returncode == 0, done.stderr
    assert json.loads(done.stdout)["force_closure"]["has_force_closure"] is True


@pytest.mark.parametrize("solver", ["cvxpy", "linearized"])
def test_other_solvers_answer_the_same_question(capsys, solver):
    path = ROOT / "examples" / "grasps" / "three_finger_antipodal.json"
    code, out, err = run(capsys, "analyze", str(path), "--json", "--solver", solver)
    assert code == 0, err
    obj = json.loads(out)
    assert obj["force_closure"]["has_force_closure"] is True
    assert obj["existence"]["feasible"] is True
