"""Numbers must be numbers and contact models names, in grasp files, hand documents and the API;
error messages print plain lists, never numpy reprs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from handgrasp.cli import main
from handgrasp.core.contacts import Contact
from handgrasp.core.exceptions import InvalidInputError, _short
from handgrasp.files.hand_document import spec_from_hand_document
from handgrasp.hand.hand_grasp import FingerContact

GOOD = {
    "contacts": [
        {"position": [0, 0, 1], "normal": [0, 0, -1], "model": "sfce", "mu": 0.5, "mu_t": 0.1},
        {"position": [0, 0, -1], "normal": [0, 0, 1], "model": "sfce", "mu": 0.5, "mu_t": 0.1},
    ],
    "wrench": [0, 0, 1, 0, 0, 0],
}


def _variant(**changes: object) -> dict:
    doc = json.loads(json.dumps(GOOD))
    for key, value in changes.items():
        if key.startswith("c0_"):
            doc["contacts"][0][key[3:]] = value
        else:
            doc[key] = value
    return doc


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"c0_model": ["sfce"]}, "contacts[0].model"),
        ({"c0_model": {"name": "sfce"}}, "contacts[0].model"),
        ({"c0_model": 3}, "contacts[0].model"),
        ({"c0_mu": "0.5"}, "contacts[0].mu"),
        ({"c0_mu": True}, "contacts[0].mu"),
        ({"c0_mu_t": "0.1"}, "contacts[0].mu_t"),
        ({"c0_position": [0, "0", 1]}, "contacts[0].position[1]"),
        ({"c0_normal": [0, 0, True]}, "contacts[0].normal[2]"),
        ({"c0_t1": ["1", 0, 0]}, "contacts[0].t1[0]"),
        ({"wrench": [0, 0, "1", 0, 0, 0]}, "wrench[2]"),
        ({"force_bounds": ["-10", 10]}, "force_bounds[0]"),
        ({"force_bounds": [False, 10]}, "force_bounds[0]"),
        ({"weights": ["1", 1]}, "weights[0]"),
    ],
)
@pytest.mark.parametrize("suffix", [".json", ".yaml"])
def test_plain_file_kinds_exit_2_naming_the_field(capsys, tmp_path, changes, field, suffix):
    import yaml

    doc = _variant(**changes)
    path = tmp_path / f"g{suffix}"
    path.write_text(json.dumps(doc) if suffix == ".json" else yaml.safe_dump(doc))
    code = main(["analyze", str(path), "--json"])
    out, err = capsys.readouterr()
    assert code == 2, err
    assert out == "" and err.count("\n") == 1 and field in err and "internal error" not in err


def test_wrench_shape_message_prints_a_plain_list(capsys, tmp_path):
    path = tmp_path / "w.json"
    path.write_text(json.dumps(_variant(wrench=[1, 2, 3])))
    assert main(["analyze", str(path)]) == 2
    err = capsys.readouterr().err
    assert "array(" not in err and "[1.0, 2.0, 3.0]" in err


def test_error_values_print_numpy_as_plain_lists():
    assert _short(np.array([1.0, 2.0])) == "[1.0, 2.0]"
    assert _short(np.float64(0.5)) == "0.5"
    assert _short({"a": np.arange(2), "b": (np.int64(3),)}) == "{'a': [0, 1], 'b': [3]}"
    err = InvalidInputError("wrench", np.zeros(3), "must be 6 numbers")
    assert "array" not in str(err) and "[0.0, 0.0, 0.0]" in str(err)


def test_api_contacts_check_kinds():
    with pytest.raises(InvalidInputError) as err:
        Contact([0, 0, 1], [0, 0, -1], ["pcwf"])  # type: ignore[arg-type]
    assert err.value.field == "model"
    with pytest.raises(InvalidInputError) as err:
        Contact([0, 0, 1], [0, 0, -1], "pcwf", "0.5")  # type: ignore[arg-type]
    assert err.value.field == "mu"
    # numpy numbers are numbers
    c = Contact(np.array([0, 0, 1]), np.array([0, 0, -1.0]), "sfce", np.float64(0.5), np.float32(0.1))
    assert c.mu == 0.5
    with pytest.raises(InvalidInputError) as err:
        FingerContact("f0", {"m": 1}, 0.5)  # type: ignore[arg-type]
    assert err.value.field == "model"
    with pytest.raises(InvalidInputError) as err:
        FingerContact("f0", "pcwf", 0.5, None, ("1", 0, 0))  # type: ignore[arg-type]
    assert err.value.field == "t1[0]"


def _three_doc(**changes: object) -> dict:
    doc = {
        "hand": "three_finger_hand",
        "posture": [0.0] * 9,
        "object": {"type": "sphere", "radius": 0.03, "position": [0, 0, 0.12], "mass": 0.1},
        "contacts": [{"finger": "f0"}, {"finger": "f1"}, {"finger": "f2"}],
    }
    doc.update(changes)
    return doc


@pytest.mark.parametrize(
    "changes, field",
    [
        ({"contacts": [{"finger": "f0", "mu": "0.5"}, {"finger": "f1"}]}, "contacts[0].mu"),
        ({"contacts": [{"finger": "f0", "model": ["pcwf"]}, {"finger": "f1"}]}, "contacts[0].model"),
        ({"contacts": [{"finger": "f0", "model": "sfce", "mu_t": True}, {"finger": "f1"}]}, "contacts[0].mu_t"),
        ({"posture": [0.0] * 8 + ["0"]}, "posture[8]"),
        ({"gravity": [0, 0, "-9.81"]}, "gravity[2]"),
        ({"effort_limits": "1"}, "effort_limits"),
        ({"effort_limits": {"f0_j1": "1"}}, "effort_limits.f0_j1"),
        ({"contact_tolerance": "0.001"}, "contact_tolerance"),
        ({"contact_tolerance": True}, "contact_tolerance"),
        ({"external_wrench": [0, 0, 0, 0, 0, "0"]}, "external_wrench[5]"),
        ({"object": {"type": "sphere", "radius": "0.03", "position": [0, 0, 0.12]}}, "object.radius"),
        ({"object": {"type": "sphere", "radius": 0.03, "position": [0, 0, 0.12], "mass": "0.1"}}, "object.mass"),
    ],
)
def test_hand_document_kinds(tmp_path: Path, changes, field):
    with pytest.raises(InvalidInputError) as err:
        spec_from_hand_document(_three_doc(**changes), tmp_path)
    assert err.value.field == field


def test_hand_document_kinds_through_the_cli(capsys, tmp_path):
    path = tmp_path / "h.json"
    path.write_text(json.dumps(_three_doc(contacts=[{"finger": "f0", "model": {"a": 1}}, {"finger": "f1"}])))
    assert main(["analyze", str(path)]) == 2
    assert "contacts[0].model" in capsys.readouterr().err
