"""Sweep specs: paths into a hand grasp document, value ranges, sampling, analyses, and the
errors a user meets (before any work starts)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from handgrasp.files.grasp_file import read_document
from handgrasp.sweep.paths import SweepSpecError, assign, resolve_path
from handgrasp.sweep.spec import load_sweep_spec, parse_sweep_spec

ROOT = Path(__file__).resolve().parents[1]
BASE_PATH = ROOT / "examples" / "allegro_sphere.yaml"
BASE = read_document(BASE_PATH)


def spec(**fields):
    doc = {"base": str(BASE_PATH), "analyses": {"force_closure": True}}
    doc.update(fields)
    return parse_sweep_spec(doc, ROOT)


@pytest.mark.parametrize(
    "path, expected",
    [
        ("object.radius", [("object",), ("radius",)]),
        ("object.position[0]", [("object",), ("position",), 0]),
        ("posture.joint_1.0", [("posture",), ("joint_1.0",)]),  # a key with a dot
        ("contacts[*].mu", [("contacts",), "*", ("mu",)]),
        ("contacts[-1].mu", [("contacts",), 3, ("mu",)]),
        ("object.mass", [("object",), ("mass",)]),
        ("effort_limits", [("effort_limits",)]),  # not in the base: added
        ("gravity", [("gravity",)]),
    ],
)
def test_paths_resolve_against_the_base(path, expected):
    steps = resolve_path(BASE, path)
    got = [(s.key,) if s.key is not None else ("*" if s.every else s.index) for s in steps]
    assert got == expected


@pytest.mark.parametrize(
    "path, words",
    [
        ("hand", "fixed"),
        ("ik", "fixed"),
        ("contacts[0].finger", "fingers in contact are fixed"),
        ("contacts", "fingers in contact are fixed"),
        ("contacts[4].mu", "out of range"),
        ("object.position.x", "not a mapping"),
        ("object[0]", "not a list"),
        ("objekt.radius", "unknown key"),
        ("object..radius", "empty key"),
        ("object.center_of_mass[0]", "not in the base document"),
        ("object.radius]", "cannot read"),
    ],
)
def test_bad_paths_are_named(path, words):
    with pytest.raises(SweepSpecError) as err:
        resolve_path(BASE, path)
    assert err.value.field == f"parameters.{path}"
    assert words in str(err.value)


def test_assign_copies_only_along_the_path():
    steps = resolve_path(BASE, "contacts[*].mu")
    doc = assign(BASE, steps, 0.9)
    assert [c["mu"] for c in doc["contacts"]] == [0.9] * 4
    assert [c["mu"] for c in BASE["contacts"]] == [0.5] * 4  # the base is untouched
    assert doc["object"] is BASE["object"]  # shared, not copied
    one = assign(BASE, resolve_path(BASE, "contacts[1].mu"), 0.2)
    assert [c["mu"] for c in one["contacts"]] == [0.5, 0.2, 0.5, 0.5]


def test_ranges_and_grid_order():
    s = spec(
        parameters={
            "object.radius": [0.035, 0.04],
            "object.position[0]": {"from": 0.07, "to": 0.09, "num": 3},
            "contacts[*].mu": {"from": 0.25, "to": 1.0, "num": 3, "log": True},
            "object.position[2]": {"from": 0.05, "to": 0.07, "step": 0.01},
        }
    )
    p = {q.path: q for q in s.parameters}
    assert np.allclose(p["object.position[0]"].values, [0.07, 0.08, 0.09])
    assert np.allclose(p["contacts[*].mu"].values, [0.25, 0.5, 1.0])
    assert np.allclose(p["object.position[2]"].values, [0.05, 0.06, 0.07])  # both ends, no float drift
    assert s.n_samples == 2 * 3 * 3 * 3 == len(s.samples)
    values = s.samples.values
    assert values[0] == (0.035, 0.07, 0.25, 0.05)
    assert values[1][:3] == values[0][:3] and values[1][3] != values[0][3]  # the last varies fastest
    assert values[-1] == (0.04, 0.09, 1.0, 0.07)
    c = s.samples.coords
    assert c.shape == (54, 4) and c.min() == 0.0 and c.max() == 1.0
    doc = s.sample_document(values[5])  # grid index (0, 0, 1, 2)
    assert doc["object"]["radius"] == 0.035 and doc["contacts"][2]["mu"] == 0.5
    assert doc["object"]["position"] == [0.07, 0.0, 0.07]


def test_random_sampling_is_seeded():
    params = {
        "object.radius": {"from": 0.03, "to": 0.05},
        "contacts[*].model": ["sfce", "sfcl"],
        "object.mass": {"from": 0.01, "to": 1.0, "log": True},
    }
    a = spec(parameters=params, sampling={"random": 50, "seed": 3})
    b = spec(parameters=params, sampling={"random": 50, "seed": 3})
    c = spec(parameters=params, sampling={"random": 50, "seed": 4})
    assert a.samples.values == b.samples.values != c.samples.values
    radii = np.array([v[0] for v in a.samples.values])
    masses = np.array([v[2] for v in a.samples.values])
    assert 0.03 <= radii.min() and radii.max() <= 0.05 and 0.01 <= masses.min() and masses.max() <= 1.0
    assert {v[1] for v in a.samples.values} == {"sfce", "sfcl"}
    assert a.spec_hash() == b.spec_hash() != c.spec_hash()


def test_hash_covers_what_fixes_results_only():
    base = spec(parameters={"object.radius": [0.03, 0.04]})
    named = spec(parameters={"object.radius": [0.03, 0.04]}, name="other", description="words")
    assert base.spec_hash() == named.spec_hash()
    assert base.spec_hash() != spec(parameters={"object.radius": [0.03, 0.04]}, chunk_size=7).spec_hash()
    assert base.spec_hash() != spec(parameters={"object.radius": [0.03, 0.041]}).spec_hash()
    assert base.spec_hash() != base.spec_hash({"urdf": "another"})


@pytest.mark.parametrize(
    "fields, where, words",
    [
        ({"parameters": {"object.radius": []}}, "parameters.object.radius", "empty list"),
        (
            {"parameters": {"object.radius": {"from": 0.03, "to": 0.05, "num": 0}}},
            "parameters.object.radius.num",
            "empty range",
        ),
        (
            {"parameters": {"object.radius": {"from": 0.03, "to": 0.05, "step": -0.01}}},
            "parameters.object.radius.step",
            "empty range",
        ),
        (
            {"parameters": {"object.radius": {"from": 0.03, "to": 0.05}}},
            "parameters.object.radius",
            "a grid needs num or step",
        ),
        ({"parameters": {"object.radius": {"form": 0.03}}}, "parameters.object.radius.form", "unknown key"),
        ({"sampling": {"random": 0}}, "sampling.random", "empty sample"),
        ({"sampling": "latin"}, "sampling", "grid"),
        ({"analyses": {"force_closur": True}}, "analyses.force_closur", "unknown analysis"),
        ({"analyses": {"existence": {"hold": [0, 0, 1]}}}, "analyses.existence.hold", "6 numbers"),
        ({"analyses": {"capacity": {"up": {"direction": [0] * 6}}}}, "analyses.capacity.up.direction", "non-zero"),
        ({"analyses": {"min_friction": {"lower": 1.0, "upper": 0.5}}}, "analyses.min_friction", "lower < upper"),
        ({"chunk_size": 0}, "chunk_size", ">= 1"),
        ({"colour": "red"}, "colour", "unknown key"),
        ({"base": {"hand": "allegro_right_hand"}}, "base.posture", "required"),
    ],
)
def test_bad_specs_name_the_field(fields, where, words):
    with pytest.raises(SweepSpecError) as err:
        spec(**fields)
    assert err.value.field == where
    assert words in str(err.value)


def test_payload_round_trip_and_example_spec():
    s = load_sweep_spec(ROOT / "examples" / "sweeps" / "allegro_spheres.yaml")
    again = type(s).from_payload(s.to_payload())
    assert again.spec_hash() == s.spec_hash()
    assert again.samples.values == s.samples.values
    assert s.ik.fingers == ("index", "middle", "ring", "thumb") and s.ik.warm_start
    assert s.n_chunks == -(-s.n_samples // s.chunk_size)
    assert load_sweep_spec(ROOT / "examples" / "sweeps" / "allegro_spheres.yaml", chunk_size=4).chunk_size == 4


def test_fingers_is_an_alias_of_contacts():
    base = dict(BASE)
    base["fingers"] = base.pop("contacts")
    s = parse_sweep_spec(
        {"base": base, "parameters": {"fingers[*].mu": [0.3, 0.6]}, "analyses": {"force_closure": True}}, ROOT
    )
    assert s.contact_fingers == ("index", "middle", "ring", "thumb")
    assert s.sample_document(s.samples.values[1])["fingers"][2]["mu"] == 0.6
    with pytest.raises(SweepSpecError, match="fingers in contact are fixed"):
        resolve_path(base, "fingers[0].finger")


def test_ik_settings_follow_the_base_document():
    assert spec().ik.fingers == ("index", "middle", "ring", "thumb")
    assert spec(contact_ik=False).ik.fingers is None
    assert spec(contact_ik={"warm_start": False}).ik.warm_start is False
    no_ik = dict(BASE, ik=False)
    assert parse_sweep_spec({"base": no_ik, "analyses": {"force_closure": True}}, ROOT).ik.fingers is None
    on = parse_sweep_spec({"base": no_ik, "contact_ik": True, "analyses": {"force_closure": True}}, ROOT)
    assert on.ik.fingers == ("index", "middle", "ring", "thumb")
    some = dict(BASE, ik={"fingers": ["index", "thumb"], "tolerance": 1e-7})
    s = parse_sweep_spec({"base": some, "analyses": {"force_closure": True}}, ROOT)
    assert s.ik.fingers == ("index", "thumb") and s.ik.tolerance == 1e-7


def test_example_specs_validate():
    from handgrasp.sweep.driver import prepare

    for path in sorted((ROOT / "examples" / "sweeps").glob("*.yaml")):
        prepared = prepare(path)
        assert prepared.spec.n_samples > 0 and len(prepared.spec_hash) == 64
    random = load_sweep_spec(ROOT / "examples" / "sweeps" / "allegro_friction_random.yaml")
    assert random.sampling.mode == "random" and len(random.samples) == 400


@pytest.mark.parametrize(("name", "text"), [("empty.yaml", ""), ("braces.yaml", "{}"), ("list.json", "[]")])
def test_an_empty_spec_says_what_a_sweep_spec_needs(tmp_path, capsys, name, text):
    """Not the grasp file's message ("an object with 'contacts' or 'hand'"): the sweep spec's keys."""
    from handgrasp.cli import main

    path = tmp_path / name
    path.write_text(text)
    assert main(["sweep", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert "'contacts' or 'hand'" not in err
    assert "sweep spec" in err and "base" in err and "analyses" in err
    assert not (tmp_path / "out").exists()
    with pytest.raises(SweepSpecError, match="base.*analyses"):
        load_sweep_spec(path)
