"""Solver failures become statuses (issue 7): iteration limits, solver errors, non-finite input;
the CLI exits 3 when an answer was asked for and none could be given."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from handgrasp import Bounds, ExistenceProblem, ForceClosureProblem, OptimizationProblem, get_solver
from handgrasp.cli import main
from handgrasp.core.analyze import analyze
from handgrasp.files.grasp_file import load_grasp_file
from tests.problems import equator_triangle

EXAMPLE = Path(__file__).resolve().parents[1] / "examples" / "grasps" / "three_finger_antipodal.json"


def test_iteration_limits_are_reported_not_hidden():
    solver = get_solver("native", max_iter=1, maxdet="barrier")
    g = equator_triangle()
    fc = solver.force_closure(ForceClosureProblem(g))
    assert fc.status == "max_iterations"
    # a margin below its cap of 1 (0.667): one Newton step per centering cannot reach it
    # (a margin at the cap is proven by any point with every slack above it, however centered)
    ex = solver.existence(ExistenceProblem(g, Bounds(-10, 10), np.array([0, 0, 12.0, 0, 0, 0])))
    assert ex.status == "max_iterations"
    a = analyze(load_grasp_file(EXAMPLE), solver)
    assert not a.answered
    assert a.to_json()["force_closure"]["status"] == "max_iterations"


def test_a_cvxpy_failure_is_a_status():
    def broken(x):
        raise RuntimeError("user constraint failed")

    solver = get_solver("cvxpy", constraints=broken)
    g = equator_triangle()
    r = solver.optimization(OptimizationProblem(g, Bounds(), np.zeros(6)))
    assert r.status == "solver_error" and "user constraint failed" in r.message
    assert r.force is None


def test_cli_exits_3_with_the_status_when_no_answer_can_be_given(capsys, monkeypatch):
    from handgrasp.solvers.native import solver as native

    original = native.NativeSolver.__init__

    def crippled(self, *args, **kwargs):
        kwargs.update(max_iter=1, maxdet="barrier")
        original(self, *args, **kwargs)

    monkeypatch.setattr(native.NativeSolver, "__init__", crippled)
    code = main(["analyze", str(EXAMPLE), "--json"])
    out, err = capsys.readouterr()
    assert code == 3
    obj = json.loads(out)
    assert obj["force_closure"]["status"] == "max_iterations"


@pytest.mark.parametrize("value", [np.nan, np.inf])
def test_non_finite_wrenches_are_rejected_before_solving(value):
    from handgrasp import InvalidInputError, check_existence

    with pytest.raises(InvalidInputError, match="wrench"):
        check_existence(equator_triangle(), [0, 0, value, 0, 0, 0])


@pytest.mark.parametrize("solver", ["native", "cvxpy", "linearized"])
def test_off_range_certificates_verify_at_any_length_scale(solver):
    """A wrench outside range(G) (torque about the axis of two point contacts 1 cm apart): every
    backend's "no" carries the separating wrench of the grasp, which verifies."""
    from handgrasp import Contact, Grasp

    g = Grasp((Contact([0, 0, 0.01], [0, 0, -1], "pcwf", 0.5), Contact([0.003, 0, -0.01], [0, 0, 1], "pcwf", 0.5)))
    F = np.array([0.2, 0.1, 0.0, 0.001, 0.0, 0.004])
    r = get_solver(solver).existence(ExistenceProblem(g, Bounds(-5, 5), F))
    assert not r.feasible
    assert r.certificate is not None and r.verify_certificate()


def test_a_subnormal_wrench_is_answered_without_overflow():
    """A wrench of 2.2e-309 N m (found by the CLI fuzzer): the scaled problem's unit must not be
    subnormal (1 / scale overflows); the answer is that of a zero wrench: feasible."""
    from handgrasp import Contact, Grasp, check_existence

    g = Grasp((Contact([0.0, 0, 0], [1.0, 0, 0], "sfce", mu=1.0, mu_t=0.5),))
    r = check_existence(g, [0, 0, 0, 2.225073858507203e-309, 0, 0])  # warnings are errors here
    assert r.feasible and abs(r.margin) < 1e-9


def test_a_no_whose_centering_ends_on_the_boundary_is_proven_without_warnings(tmp_path, capsys):
    """One soft contact with mu = 2^52 asked for a pure torsion beyond mu_t (a case the CLI fuzz
    test drew): a certificate's centering can end on the boundary, where the central-path
    duals divide by zero. Those are skipped, not warned about (warnings are errors here), and
    the "no" is proven: exit 0, infeasible, a certificate that verifies."""
    doc = {
        "contacts": [
            {"position": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0], "model": "sfcl", "mu": 2.0**52, "mu_t": 0.5,
             "t1": [0.0, 1.0, 0.0]}
        ],
        "wrench": [0.0, 0.0, 0.0, 0.0, 0.0, 1.0],
    }  # fmt: skip
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc))
    assert main(["analyze", str(path), "--json"]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["existence"]["status"] == "infeasible"
    spec = load_grasp_file(path)
    r = get_solver("native").existence(ExistenceProblem(spec.grasp, spec.bounds, spec.wrench))
    assert r.status == "infeasible" and r.verify_certificate()
