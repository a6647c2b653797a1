"""Fuzzing grasp files: the CLI ends with 0, 2 (bad input, one line naming the field) or 3 (no
answer could be given, with the status in the output), never with a traceback or a hang."""

from __future__ import annotations

import json
import math
import signal
from contextlib import contextmanager

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from handgrasp.cli import main

PER_CASE_SECONDS = 20

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True, width=64),
    st.floats(min_value=-10, max_value=10),
    st.integers(min_value=-(10**6), max_value=10**6),
)
junk = st.one_of(st.none(), st.booleans(), st.text(max_size=5), numbers, st.lists(numbers, max_size=4))
finite = st.floats(min_value=-2, max_value=2)
good_vec3 = st.lists(finite, min_size=3, max_size=3)
vec3 = st.one_of(good_vec3, junk)
model = st.one_of(st.sampled_from(["pcwf", "sfce", "sfcl"]), junk)
good_contact = st.fixed_dictionaries(
    {
        "position": good_vec3,
        "normal": good_vec3,
        "model": st.sampled_from(["pcwf", "sfce", "sfcl"]),
        "mu": st.floats(min_value=0.01, max_value=2),
        "mu_t": st.floats(min_value=1e-4, max_value=0.5),
    },
    optional={"t1": good_vec3},
)
good_document = st.fixed_dictionaries(
    {
        "contacts": st.lists(good_contact, min_size=1, max_size=5),
        "wrench": st.lists(st.floats(min_value=-5, max_value=5), min_size=6, max_size=6),
    },
    optional={
        "force_bounds": st.tuples(st.floats(-20, 0), st.floats(0, 20)).map(list),
        "weights": st.lists(st.floats(0, 3), max_size=5),
    },
)
FIELDS = ["contacts", "wrench", "force_bounds", "weights", "jacobian", "gravity", "effort_bounds", "unknown"]
CONTACT_FIELDS = ["position", "normal", "model", "mu", "mu_t", "t1", "extra"]


def _mutate(args):
    doc, top, sub, index, value = args
    doc = json.loads(json.dumps(doc))
    if top == "contacts" and doc["contacts"]:
        doc["contacts"][index % len(doc["contacts"])][sub] = value
    else:
        doc[top] = value
    return doc


#: half valid documents (the solvers run), half with one field replaced by junk
document = st.one_of(
    good_document,
    st.tuples(good_document, st.sampled_from(FIELDS), st.sampled_from(CONTACT_FIELDS), st.integers(0, 4), junk).map(
        _mutate
    ),
)


@contextmanager
def time_limit(seconds: int):
    def _raise(signum, frame):
        raise TimeoutError(f"case took more than {seconds} s")

    old = signal.signal(signal.SIGALRM, _raise)
    signal.alarm(seconds)
    try:
        yield
    finally:
        signal.alarm(0)
        signal.signal(signal.SIGALRM, old)


def check_run(capsys, path):
    with time_limit(PER_CASE_SECONDS):
        code = main(["analyze", str(path), "--json"])
    out, err = capsys.readouterr()
    assert "Traceback" not in err and "internal error" not in err, err
    assert code in (0, 2, 3), (code, err)
    if code == 2:
        assert out == "" and err.count("\n") == 1 and err.startswith("handgrasp: error:")
    else:
        obj = json.loads(out)
        assert "force_closure" in obj
        if code == 3:
            statuses = [obj[k]["status"] for k in ("force_closure", "existence", "optimization") if k in obj]
            assert any(s not in ("optimal", "infeasible", "unbounded") for s in statuses)


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=document)
def test_fuzzed_json_grasp_files(capsys, tmp_path_factory, doc):
    path = tmp_path_factory.mktemp("fuzz") / "g.json"
    path.write_text(json.dumps(doc, allow_nan=True))
    check_run(capsys, path)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(text=st.text(max_size=200))
def test_fuzzed_yaml_text(capsys, tmp_path_factory, text):
    path = tmp_path_factory.mktemp("fuzz") / "g.yaml"
    path.write_text(text)
    check_run(capsys, path)


hand_doc = st.fixed_dictionaries(
    {
        "hand": st.one_of(st.just("three_finger_hand"), st.just("allegro_right_hand"), junk),
        "object": st.one_of(
            st.fixed_dictionaries(
                {"type": st.sampled_from(["sphere", "box", "cylinder", "cone"]), "radius": numbers, "position": vec3}
            ),
            junk,
        ),
        "contacts": st.one_of(
            st.lists(
                st.fixed_dictionaries({"finger": st.sampled_from(["f0", "f1", "index", "nope"]), "model": model}),
                max_size=3,
            ),
            junk,
        ),
    },
    optional={
        "posture": st.one_of(st.dictionaries(st.sampled_from(["f0_j1", "joint_1.0", "x"]), numbers, max_size=3), junk),
        "ik": st.one_of(st.booleans(), junk),
        "gravity": vec3,
    },
)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(doc=hand_doc)
def test_fuzzed_hand_grasp_files(capsys, tmp_path_factory, doc):
    path = tmp_path_factory.mktemp("fuzz") / "h.json"
    path.write_text(json.dumps(doc, allow_nan=True))
    check_run(capsys, path)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf, 1e308])
def test_non_finite_numbers_in_contacts(capsys, tmp_path, value):
    doc = {"contacts": [{"position": [0, 0, value], "normal": [0, 0, 1]}], "wrench": [0, 0, 1, 0, 0, 0]}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc, allow_nan=True))
    check_run(capsys, path)
