"""``handgrasp improve``: the written document's analysis confirms the printed score."""

from __future__ import annotations

import json
import re
from pathlib import Path

import numpy as np
import pytest

from handgrasp.cli import main
from handgrasp.core.exceptions import InvalidInputError
from handgrasp.files.grasp_file import read_document
from handgrasp.files.hand_document import load_hand_grasp, rebase_paths
from handgrasp.gradients.improve import improve_grasp

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def _analyze(capsys, path: Path) -> dict:
    assert main(["analyze", str(path), "--json"]) == 0
    return json.loads(capsys.readouterr().out)


def test_improve_raises_the_allegro_margin_by_15_percent_confirmed_by_analyze(tmp_path, capsys):
    source = EXAMPLES / "allegro_sphere.yaml"
    before = _analyze(capsys, source)["force_closure"]["margin"]
    out = tmp_path / "better.yaml"
    assert main(["improve", str(source), "--out", str(out), "--max-iterations", "15"]) == 0
    printed = capsys.readouterr().out
    after_printed = float(re.search(r"after\s*:\s*(\S+)", printed).group(1))
    assert float(re.search(r"before\s*:\s*(\S+)", printed).group(1)) == pytest.approx(before, rel=1e-9)
    assert re.search(r"\d+ evaluations", printed)
    written = read_document(out)
    original = read_document(source)
    assert list(written) == list(original) and written["ik"] is False
    assert {k: v for k, v in written.items() if k not in ("posture", "ik")} == {
        k: v for k, v in original.items() if k not in ("posture", "ik")
    }
    analysis = _analyze(capsys, out)
    after = analysis["force_closure"]["margin"]
    assert after == pytest.approx(after_printed, rel=1e-9)
    assert after >= 1.15 * before
    assert all(c["depth"] <= 0 for c in analysis["collisions"])  # no link inside the sphere or another link
    read = load_hand_grasp(out)
    hand = read.hand
    values = read.grasp.posture.values
    assert np.all(values >= hand.lower_limits - 1e-12) and np.all(values <= hand.upper_limits + 1e-12)
    assert max(abs(lc.gap) for lc in read.grasp.located) <= 1e-6


@pytest.mark.parametrize("objective, sign", [("payload", 1.0), ("objective", -1.0)])
def test_improve_api_climbs_payload_and_maxdet_objective(objective, sign):
    read = load_hand_grasp(EXAMPLES / "three_finger_sphere.yaml")
    result = improve_grasp(read.grasp, read.at, objective, collision_margin=None, max_iterations=5)
    assert result.iterations >= 1
    assert sign * (result.after - result.before) > 0 and result.gain > 0
    scores = [result.before] + [h.score for h in result.history]
    assert all(sign * (b - a) > 0 for a, b in zip(scores, scores[1:]))  # every kept step helps
    assert result.evaluations >= 2 * result.iterations


def test_improve_rejects_an_unknown_objective():
    read = load_hand_grasp(EXAMPLES / "three_finger_sphere.yaml")
    with pytest.raises(InvalidInputError, match="objective"):
        improve_grasp(read.grasp, read.at, "existence_margin")


def test_improve_needs_a_hand_document(tmp_path, capsys):
    plain = EXAMPLES / "grasps" / "two_finger_pcwf.json"
    assert main(["improve", str(plain), "--out", str(tmp_path / "x.yaml")]) == 2
    assert "hand grasp document" in capsys.readouterr().err


def test_rebase_paths_keeps_the_files_found(tmp_path):
    doc = {"hand": {"urdf": "hands/h.urdf"}, "object": {"type": "mesh", "file": "m/obj.stl"}, "posture": {}}
    moved = rebase_paths(doc, tmp_path / "a", tmp_path / "b" / "c")
    assert (tmp_path / "b" / "c" / moved["hand"]["urdf"]).resolve() == (tmp_path / "a" / "hands" / "h.urdf").resolve()
    assert (tmp_path / "b" / "c" / moved["object"]["file"]).resolve() == (tmp_path / "a" / "m" / "obj.stl").resolve()
    assert (tmp_path / "b" / "c" / moved["hand"]["package_dirs"][0]).resolve() == (tmp_path / "a").resolve()


def test_improve_html_shows_before_and_after(tmp_path, capsys):
    pytest.importorskip("meshcat")
    page = tmp_path / "page.html"
    source = EXAMPLES / "three_finger_sphere.yaml"
    args = ["improve", str(source), "--out", str(tmp_path / "b.json"), "--max-iterations", "2", "--html", str(page)]
    assert main(args) == 0
    assert f"wrote {page}" in capsys.readouterr().out
    text = page.read_text(encoding="utf-8")
    assert "(before)" in text and "(after)" in text
    assert read_document(tmp_path / "b.json")["ik"] is False
