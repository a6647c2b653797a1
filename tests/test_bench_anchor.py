"""The generated-code anchor of ``handgrasp bench`` (``handgrasp/bench/anchor.py``).

The cvxpy margin problems it generates code for must be the native solver's margins (checked
with cvxpy alone, so this runs in CI); the generated C solvers themselves need the ``anchor``
extra and a C compiler, and their test is skipped without them. No timing is asserted."""

from __future__ import annotations

import os

import numpy as np
import pytest

from handgrasp.bench import anchor
from handgrasp.bench.report import _anchor_report
from handgrasp.bench.runner import ANCHOR_METHODS, BenchConfig, _bench_anchor_set, make_problems
from handgrasp.core.problems import ExistenceProblem, ForceClosureProblem
from handgrasp.files.examples import example_grasp_path
from handgrasp.files.grasp_file import load_grasp_file
from handgrasp.solvers.cvxpy_backend import CvxpySolver
from handgrasp.solvers.native import NativeSolver

TIGHT = {"solver": "CLARABEL", "tol_gap_abs": 1e-11, "tol_gap_rel": 1e-11, "tol_feas": 1e-11}


def _cases():
    spec = load_grasp_file(example_grasp_path("four_finger_box"))
    yield "four_finger_box", spec.grasp, np.asarray(spec.wrench, dtype=float), spec.bounds
    for k, model in ((4, "pcwf"), (3, "sfce"), (4, "sfcl"), (8, "pcwf")):
        p = make_problems(k, model, "box", 1, seed=1)[0]
        yield f"{k} {model}", p.grasp, p.wrench, p.bounds


@pytest.mark.parametrize("case", list(_cases()), ids=lambda c: c[0])
def test_program_margins_equal_native_and_cvxpy_backend(case):
    _, grasp, wrench, bounds = case
    native, backend = NativeSolver(), CvxpySolver(form="soc", tol=1e-10)
    fc = anchor.margin_program(grasp, "force_closure")
    assert fc.problem.is_dpp()
    t = fc.solve(grasp, **TIGHT)
    assert t == pytest.approx(native.force_closure(ForceClosureProblem(grasp)).margin, abs=1e-7)
    assert t == pytest.approx(backend.force_closure(ForceClosureProblem(grasp)).margin, abs=1e-7)
    A, b, _ = bounds.inequalities(grasp.m)
    ex = anchor.margin_program(grasp, "existence", A)
    assert ex.problem.is_dpp() and "b" in ex.params
    e = ex.solve(grasp, wrench, b, **TIGHT)
    problem = ExistenceProblem(grasp, bounds, wrench)
    assert e == pytest.approx(native.existence(problem).margin, abs=1e-7)
    assert e == pytest.approx(backend.existence(problem).margin, abs=1e-7)


def test_one_program_serves_every_grasp_of_a_shape():
    """Friction and ``G`` are parameters: a second grasp of the same models re-solves the first
    grasp's program to the second's margin."""
    g1 = make_problems(4, "sfcl", "box", 1, seed=1)[0].grasp
    g2 = make_problems(4, "sfcl", "box", 1, seed=2)[0].grasp
    assert anchor.shape_hash(anchor.shape_of(g1, "force_closure")) == anchor.shape_hash(
        anchor.shape_of(g2, "force_closure")
    )
    program = anchor.margin_program(g1, "force_closure")
    program.solve(g1, **TIGHT)
    t2 = program.solve(g2, **TIGHT)
    assert t2 == pytest.approx(NativeSolver().force_closure(ForceClosureProblem(g2)).margin, abs=1e-7)
    assert anchor.shape_of(g1, "existence", np.eye(g1.m)) != anchor.shape_of(g1, "existence", -np.eye(g1.m))


def test_cache_root_option_env_and_default(monkeypatch, tmp_path):
    monkeypatch.delenv(anchor.CACHE_ENV, raising=False)
    assert anchor.cache_root() == anchor.Path.home() / ".cache" / "handgrasp" / "cvxpygen"
    monkeypatch.setenv(anchor.CACHE_ENV, str(tmp_path / "env"))
    assert anchor.cache_root() == tmp_path / "env"
    assert anchor.cache_root(tmp_path / "opt") == tmp_path / "opt"


def test_rows_say_not_installed_without_the_extra(monkeypatch):
    monkeypatch.setattr(anchor, "anchor_unavailable", lambda: f"{anchor.INSTALL_HINT}: cvxpygen is missing")
    cfg = BenchConfig(sets=(), anchor_sets=((3, "pcwf", "box"),), anchor_calls=2, plot=False)
    row = _bench_anchor_set((3, "pcwf", "box"), cfg, lambda _msg: None)
    for q in ("force_closure", "existence"):
        d = row[q]
        assert "QOCO generated" not in d["times"] and "ECOS generated" not in d["times"]
        assert d["notes"]["QOCO generated"].startswith("not installed (pip install handgrasp[anchor])")
        assert np.isnan(d["native_over_qoco_generated"])
        assert {"native", "one-call", "cvxpy", "linearized"} <= set(d["times"])
        assert d["margin_abs_diff"]["one-call"] < 1e-6 and d["margin_abs_diff"]["cvxpy"] < 1e-6
    text = "\n".join(_anchor_report([row]))
    assert "not installed (pip install handgrasp[anchor])" in text
    assert all(m in text for m in ANCHOR_METHODS)


def _generated_available():
    why = anchor.anchor_unavailable()
    return pytest.mark.skipif(why is not None, reason=f"generated-code anchor: {why}")


@pytest.mark.anchor
@pytest.mark.slow
@_generated_available()
@pytest.mark.parametrize("solver", anchor.ANCHOR_SOLVERS)
def test_generated_solver_margins_equal_native(solver, tmp_path_factory):
    """CVXPYgen code (built into $HANDGRASP_CVXPYGEN_CACHE when set, else a temporary folder):
    its margins equal native's to 1e-6, bound once and with a new ``G`` per call."""
    cache = os.environ.get(anchor.CACHE_ENV) or tmp_path_factory.getbasetemp() / "cvxpygen"
    native = NativeSolver()
    p = make_problems(4, "pcwf", "box", 2, seed=1)
    A, b, _ = p[0].inequalities
    fc = anchor.generated_solver(p[0].grasp, "force_closure", solver, cache=cache)
    ex = anchor.generated_solver(p[0].grasp, "existence", solver, A=A, cache=cache)
    assert fc.folder.parent == anchor.Path(cache) and (fc.folder / "shape.json").is_file()
    assert fc.bind(p[0].grasp) == pytest.approx(native.force_closure(ForceClosureProblem(p[0].grasp)).margin, abs=1e-6)
    assert ex.bind(p[0].grasp, p[0].wrench, b) == pytest.approx(
        native.existence(ExistenceProblem(p[0].grasp, p[0].bounds, p[0].wrench)).margin, abs=1e-6
    )
    # a new grasp of the same shape (friction re-bound), then only G (and F) per call
    g = p[1].grasp
    assert fc.bind(g) == pytest.approx(native.force_closure(ForceClosureProblem(g)).margin, abs=1e-6)
    assert fc.solve(g) == pytest.approx(native.force_closure(ForceClosureProblem(g)).margin, abs=1e-6)
    assert ex.bind(g, p[1].wrench, b) == pytest.approx(
        native.existence(ExistenceProblem(g, p[1].bounds, p[1].wrench)).margin, abs=1e-6
    )
    assert ex.solve(g, p[1].wrench) == pytest.approx(
        native.existence(ExistenceProblem(g, p[1].bounds, p[1].wrench)).margin, abs=1e-6
    )
    again = anchor.generated_solver(p[0].grasp, "force_closure", solver, cache=cache)
    assert not again.built and again.folder == fc.folder  # reused from the cache
