"""``handgrasp analyze --json --gradients`` against central differences done through the
command line: documents at the posture moved by 1e-5 rad per joint, ``ik: false``."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from handgrasp.cli import main
from handgrasp.files.grasp_file import read_document
from handgrasp.files.hand_document import document_at_posture, hand_grasp_from_document, write_document

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"
STEP = 1e-5


def _analyze(capsys, path: Path, *flags: str) -> dict:
    assert main(["analyze", str(path), "--json", "--solver", "native", *flags]) == 0
    return json.loads(capsys.readouterr().out)


def _score(out: dict, name: str) -> float:
    if name == "force_closure_margin":
        return out["force_closure"]["margin"]
    if name == "existence_margin":
        return out["existence"]["margin"]
    if name == "payload":
        return out["payload"]["mass"]
    return out["optimization"]["objective"]


@pytest.mark.parametrize(
    "example, names",
    [
        ("three_finger_sphere.yaml", ["force_closure_margin", "existence_margin", "payload", "objective"]),
        ("allegro_sphere.yaml", ["force_closure_margin", "payload", "objective"]),  # existence: capped at 1
    ],
)
def test_cli_gradients_match_central_differences_through_the_cli(tmp_path, capsys, example, names):
    source = EXAMPLES / example
    doc = read_document(source)
    posture = hand_grasp_from_document(doc, EXAMPLES).posture.as_dict()
    at = write_document(document_at_posture(doc, posture), tmp_path / "at.yaml")
    out = _analyze(capsys, at, "--gradients")
    grads = out["gradients"]
    assert all(grads[n] is not None for n in names), grads["reasons"]
    read = hand_grasp_from_document(doc, EXAMPLES).posture.hand
    fd = {n: {} for n in names}

    def at(joint: str, offset: float) -> dict:
        moved = dict(posture)
        moved[joint] += offset
        return _analyze(capsys, write_document(document_at_posture(doc, moved), tmp_path / "moved.yaml"))

    for i, joint in enumerate(posture):
        if posture[joint] + STEP > read.upper_limits[i]:  # at its upper limit: one-sided, second order
            s0, s1, s2 = out, at(joint, -STEP), at(joint, -2 * STEP)
            weights = (3.0, -4.0, 1.0)
        elif posture[joint] - STEP < read.lower_limits[i]:
            s0, s1, s2 = out, at(joint, STEP), at(joint, 2 * STEP)
            weights = (-3.0, 4.0, -1.0)
        else:
            s0, s1, s2 = at(joint, STEP), at(joint, -STEP), out
            weights = (1.0, -1.0, 0.0)
        for n in names:
            fd[n][joint] = sum(w * _score(s, n) for w, s in zip(weights, (s0, s1, s2))) / (2 * STEP)
    for n in names:
        exact = np.array([grads[n][j] for j in posture])
        numeric = np.array([fd[n][j] for j in posture])
        assert np.abs(exact - numeric).max() <= 1e-5 * np.abs(exact).max(), n


def test_cli_gradients_need_a_hand_document(capsys):
    assert main(["analyze", str(EXAMPLES / "grasps" / "two_finger_pcwf.json"), "--gradients"]) == 2
    assert "hand grasp document" in capsys.readouterr().err


def test_cli_gradients_table_names_the_reason(capsys):
    assert main(["analyze", str(EXAMPLES / "allegro_sphere.yaml"), "--gradients", "--solver", "native"]) == 0
    text = capsys.readouterr().out
    assert "derivatives per joint" in text and "capped at 1" in text


@pytest.mark.parametrize("suffix", [".yaml", ".json"])
def test_written_documents_read_back_the_same_posture(tmp_path, suffix):
    doc = read_document(EXAMPLES / "three_finger_sphere.yaml")
    posture = {j: 0.1 + 0.2 + i * 1e-13 for i, j in enumerate(doc["posture"])}
    back = read_document(write_document(document_at_posture(doc, posture), tmp_path / f"d{suffix}"))
    assert back["posture"] == posture and back["ik"] is False
    assert {k: v for k, v in back.items() if k not in ("posture", "ik")} == {
        k: v for k, v in doc.items() if k not in ("posture", "ik")
    }
