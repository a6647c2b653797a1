"""``handgrasp bench`` machinery on a tiny set: the output is complete and the accuracy columns
are within the issue's tolerances. No timing is asserted (speed is measured, never tested)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from handgrasp.bench.report import format_report, write_outputs
from handgrasp.bench.runner import (
    MARGIN_METHODS,
    MAXDET_METHODS,
    BenchConfig,
    make_problems,
    run_bench,
)
from handgrasp.cli import main as cli_main

TINY = BenchConfig(
    sets=((3, "pcwf", "box"), (2, "sfcl", "none")),
    problems=1,
    repeats=1,
    native_repeats=2,
    batch_sizes=(1, 3),
    margin_problems=1,
    plot=False,
)


@pytest.fixture(scope="module")
def result():
    return run_bench(config=TINY)


def test_problem_sets_are_seeded_and_feasible():
    a = make_problems(4, "sfce", "box", 2, seed=3)
    b = make_problems(4, "sfce", "box", 2, seed=3)
    assert all(np.array_equal(p.wrench, q.wrench) for p, q in zip(a, b))
    assert a[0].grasp.k == 4 and a[0].grasp.models == ("sfce",) * 4
    assert len(a[0].inequalities[1]) == 2 * a[0].grasp.m


def test_result_structure_is_complete(result):
    assert {"machine", "config", "maxdet", "margins", "targets", "seconds"} <= set(result)
    assert result["machine"]["native_kernel"] in ("numba", "numpy")
    assert "blas" in result["machine"]
    assert len(result["maxdet"]) == len(TINY.sets)
    expected = set(MAXDET_METHODS) | {f"native batch {B}" for B in TINY.batch_sizes}
    for r in result["maxdet"]:
        assert set(r["times"]) == expected
        for t in r["times"].values():
            assert {"median_s", "p25_s", "p75_s", "samples"} <= set(t)
            assert t["samples"] >= 1 and t["median_s"] > 0
        assert r["ratio_to_native"]["native"] == pytest.approx(1.0)
        assert r["iterations"] > 0
    for r in result["margins"]:
        for q in ("force_closure", "existence"):
            assert set(r[q]["times"]) == set(MARGIN_METHODS)
            assert r[q]["same_answer"]
            assert r[q]["margin_abs_diff"] < 1e-6
    for key in ("single_4_contact_box_us", "speedup_vs_cvxpy_min", "accuracy_objective_rel_max", "accuracy_force_max"):
        if key in result["targets"]:
            assert isinstance(result["targets"][key]["met"], bool)


def test_accuracy_columns_are_within_tolerance(result):
    for r in result["maxdet"]:
        acc = r["accuracy"]
        assert acc["compared"] == TINY.problems, acc
        assert acc["objective_rel"] <= 1e-6
        assert acc["force"] <= 1e-5
    assert result["targets"]["accuracy_objective_rel_max"]["met"]
    assert result["targets"]["accuracy_force_max"]["met"]


def test_report_and_files(result, tmp_path):
    text = format_report(result)
    assert "## MAXDET" in text and "## Targets" in text and "## Margins" in text
    for r in result["maxdet"]:
        assert f"| {r['contacts']} | {r['model']} | {r['bounds']} |" in text
    paths = write_outputs(result, tmp_path, draw=False)
    assert {p.name for p in paths} == {"bench.md", "bench.json"}
    data = json.loads((tmp_path / "bench.json").read_text())
    assert data["maxdet"][0]["times"]["native"]["median_s"] > 0


def test_cli_has_a_bench_subcommand(capsys):
    with pytest.raises(SystemExit) as info:
        cli_main(["bench", "--help"])
    assert info.value.code == 0
    assert "--quick" in capsys.readouterr().out
