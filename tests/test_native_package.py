"""The native package's structure and the policies around it: the fallback of ``auto``, a "no" only
with a verified certificate, one objective convention, one range verdict, keyword-only results."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from handgrasp import check_existence, optimize_forces, wrench_capacity
from handgrasp.bench.runner import make_problems
from handgrasp.cli import main
from handgrasp.core.cones import cone_margin
from handgrasp.core.problems import Bounds, CapacityProblem, ForceClosureProblem
from handgrasp.core.results import Certificate, ExistenceResult
from handgrasp.files.examples import example_grasp_path
from handgrasp.files.grasp_file import load_grasp_file
from handgrasp.solvers import BACKENDS, get_solver
from handgrasp.solvers.fallback import FallbackSolver
from handgrasp.solvers.native import certificates
from tests.problems import single_finger

PACKAGE = Path(__file__).resolve().parent.parent / "handgrasp" / "solvers"
PULL = [0, 0, -1, 0, 0, 0]  # pulling on a single finger: infeasible


def _has(module: str) -> bool:
    try:
        __import__(module)
    except ImportError:
        return False
    return True


needs_cvxpy = pytest.mark.skipif(not _has("cvxpy"), reason="needs cvxpy")


def test_no_solver_module_is_over_800_lines():
    for path in PACKAGE.rglob("*.py"):
        assert len(path.read_text().splitlines()) <= 800, path


def test_the_native_backend_never_imports_another_backend():
    for path in (PACKAGE / "native").glob("*.py"):
        for line in path.read_text().splitlines():
            assert not ("import" in line and ("cvxpy" in line or "linearized" in line)), (path, line)


def test_native_capacity_without_interior_says_so_and_auto_asks_clarabel():
    g = single_finger("pcwf", mu=0.5)
    d = g.G @ np.array([0.5, 0, 1.0])  # every s d is on the cone's boundary: no interior
    native = wrench_capacity(g, d, solver="native")
    assert native.status == "no_interior" and native.solver == "native" and np.isnan(native.capacity)
    auto = wrench_capacity(g, d, solver="auto")
    assert auto.solver == "clarabel" and auto.status == "unbounded" and "answered by Clarabel" in auto.message
    assert auto.to_json()["solver"] == "clarabel"
    if _has("cvxpy"):  # options that only cvxpy serves keep the cvxpy route
        scs = FallbackSolver(cvxpy_options={"solver": "SCS"}).capacity(CapacityProblem(g, direction=d))
        assert scs.solver == "cvxpy" and "answered by cvxpy" in scs.message


def test_clarabel_capacity_agrees_with_the_cvxpy_backend():
    """The direct Clarabel program against the cvxpy backend's (the paper's LMI form, through
    cvxpy): the same statuses, capacities within 1e-6 (both at Clarabel's default 1e-8), on
    grasps with and without an interior, bounds of every kind."""
    if not _has("cvxpy"):
        return
    from handgrasp.solvers.clarabel_direct import capacity
    from handgrasp.solvers.cvxpy_backend import CvxpySolver

    reference = CvxpySolver()
    rng = np.random.default_rng(1)
    statuses = set()
    for model in ("pcwf", "sfce", "sfcl"):
        for k in (2, 3, 4):
            for p in make_problems(k, model, "box", 2, seed=4):
                g = p.grasp
                J = rng.normal(size=(g.m, 5)) * 0.05
                effort = Bounds(-3.0, 3.0, J, np.zeros(5), -np.full(5, 0.3), np.full(5, 0.3))
                for bounds in (p.bounds, Bounds(), effort):
                    for base, d in ((np.zeros(6), np.array([0, 0, -1.0, 0, 0, 0])), (0.5 * p.wrench, p.wrench)):
                        prob = CapacityProblem(g, bounds, d, base)
                        a, b = capacity(prob), reference.capacity(prob)
                        assert a.status == b.status, (model, k, a.status, b.status)
                        statuses.add(a.status)
                        if a.status == "optimal":
                            assert abs(a.capacity - b.capacity) <= 1e-6 * max(1.0, abs(b.capacity))
                            assert np.abs(g.G @ a.force - (base + a.capacity * d)).max() <= 1e-6 * max(1.0, a.capacity)
                        else:
                            assert a.capacity == b.capacity
    assert statuses == {"optimal", "unbounded"}


def test_auto_is_registered_and_the_default():
    assert "auto" in BACKENDS
    assert get_solver().name == "auto"
    r = check_existence(single_finger("pcwf"), [0, 0, 1, 0, 0, 0])
    assert r.feasible and r.solver == "native" and r.to_json()["solver"] == "native"


def _bogus_certificate(opts, prob, run, j, X0, N, A, b):
    return Certificate(y=np.array([0, 0, 1.0, 0, 0, 0]), nu=np.zeros(A.shape[1]))  # y.F < 0: not a proof


def test_an_unverified_no_is_not_infeasible(monkeypatch):
    """Before: native said infeasible (with a message) when its certificate did not verify."""
    monkeypatch.setattr(certificates, "central_path_certificate", _bogus_certificate)
    r = check_existence(single_finger("pcwf"), PULL, solver="native")
    assert not r.feasible
    assert r.status == "unverified" and not r.answered
    assert not r.verify_certificate(1e-7)


@needs_cvxpy
def test_auto_asks_cvxpy_for_an_unverified_no(monkeypatch):
    monkeypatch.setattr(certificates, "central_path_certificate", _bogus_certificate)
    r = check_existence(single_finger("pcwf"), PULL, solver="auto")
    assert r.status == "infeasible" and r.solver == "cvxpy" and r.verify_certificate()


def test_cli_exits_3_for_an_unverified_no(monkeypatch, tmp_path, capsys):
    monkeypatch.setattr(certificates, "central_path_certificate", _bogus_certificate)
    doc = {"contacts": [{"position": [0, 0, -1], "normal": [0, 0, 1]}], "wrench": PULL}
    path = tmp_path / "g.json"
    path.write_text(json.dumps(doc))
    code = main(["analyze", str(path), "--json", "--solver", "native"])
    out = json.loads(capsys.readouterr().out)
    assert out["existence"]["status"] == "unverified" and out["existence"]["solver"] == "native"
    assert code == 3


def test_a_verified_no_stays_infeasible():
    r = check_existence(single_finger("pcwf"), PULL, solver="native")
    assert r.status == "infeasible" and r.verify_certificate(1e-7)


def test_native_capacity_infeasible_for_every_s_is_certified():
    from handgrasp.core.problems import Bounds

    g = single_finger("pcwf")
    # F0 pulls; d is tangential: no s makes F0 + s d pushable
    r = wrench_capacity(g, [1.0, 0, 0, 0, 0, 0], bounds=Bounds(-1, 1), base_wrench=PULL, solver="native")
    assert r.status in ("infeasible", "unverified") and r.capacity == -np.inf


BACKEND_NAMES = ["native"] + [b for b, m in (("cvxpy", "cvxpy"), ("linearized", "proxsuite")) if _has(m)]


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_an_infeasible_optimization_has_objective_inf_in_every_backend(backend):
    g = single_finger("pcwf")
    r = optimize_forces(g, PULL, objective="linear", solver=backend)
    assert r.status == "infeasible" and r.objective == np.inf and r.force is None
    assert r.to_json()["objective"] == "inf" and r.to_json()["solver"] == backend
    outside = optimize_forces(g, [0, 0, 1, 1, 0, 0], objective="linear", solver=backend)  # moment at the origin
    assert outside.status == "infeasible" and outside.objective == np.inf


@pytest.mark.parametrize("backend", BACKEND_NAMES)
def test_every_backend_uses_the_grasps_range_verdict(backend):
    g = single_finger("pcwf")
    tiny = [0, 0, 1, 0, 0, 0.5e-9 * 0.99]  # within RANGE_RTOL of range(G)
    off = [0, 0, 1, 0, 0, 2e-9]
    assert g.in_range(tiny) and not g.in_range(off)
    assert check_existence(g, off, solver=backend).status == "infeasible"
    assert g.range_residual(off) > 1e-9 >= g.range_residual(tiny)


def test_results_are_keyword_only():
    with pytest.raises(TypeError):
        Certificate(np.zeros(6), np.zeros(0))  # type: ignore[misc]
    with pytest.raises(TypeError):
        ExistenceResult("optimal", "native", 0, 0.0, None, True, 1.0, None)  # type: ignore[misc]


def test_kernel_constants_come_from_one_place():
    from handgrasp.solvers.native import constants, maxdet

    for name in ("RESIDUAL_TOL", "MU_TOL", "MAX_ITERATIONS", "STEP_FRACTION", "DIVERGENCE", "WARM_FLOOR"):
        assert getattr(maxdet, name) is getattr(constants, name)
    for path in (PACKAGE / "native").glob("*kernels.py"):
        text = path.read_text()
        for literal in ("1e-14 *", "0.99 *", "1e-13 *", "floor = 1e-2", "0.01 * alpha"):
            assert literal not in text, (path, literal)


def test_cone_margin_is_the_closed_form():
    g = single_finger("pcwf", mu=0.5)
    assert cone_margin(g.contacts[0], np.array([0.3, 0.4, 2.0])) == pytest.approx(0.5 * 2.0 - 0.5)


def test_the_kernels_inlined_cone_margin_agrees_with_the_home():
    from handgrasp.core.cones import arrow_margin
    from handgrasp.solvers.native import maxdet

    rng = np.random.default_rng(3)
    g = single_finger("sfcl", mu=0.5)
    from handgrasp.core.problems import NO_BOUNDS, OptimizationProblem

    batch = maxdet.build_batch([OptimizationProblem(g, NO_BOUNDS, np.array([0, 0, 1.0, 0, 0, 0]))], np.ones(1))
    for _ in range(20):
        x = rng.normal(size=(1, 4))
        y = maxdet._pieces(batch, x)
        home = arrow_margin(y[..., 0], y[..., 1:], batch.shape.q).min()
        closed = cone_margin(g.contacts[0], x[0])
        assert home == pytest.approx(closed, abs=1e-12)
        assert bool(maxdet.strictly_inside(batch, x, rtol=0.0)[0]) == (closed > 0)


def test_kernel_caches_are_dropped_when_a_source_they_compile_from_changes(tmp_path, monkeypatch):
    """numba keys a cache on the kernel's own file: a kernel of setup_kernels.py keeps the old
    pd_kernels.py method after that changes. kernel_cache drops every cache when any source
    changed (and only then)."""
    from handgrasp.solvers.native import kernel_cache

    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    here = Path(kernel_cache.__file__).parent
    for name in kernel_cache.SOURCES:
        (tmp_path / name).write_bytes((here / name).read_bytes())
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    (cache / "setup_kernels.capacity_one-1.py311.nbi").write_bytes(b"index")
    (cache / "setup_kernels.capacity_one-1.py311.1.nbc").write_bytes(b"code")
    (cache / "other.pyc").write_bytes(b"bytecode")
    assert kernel_cache.drop_stale_caches(tmp_path)  # no stamp yet: dropped
    assert sorted(p.name for p in cache.iterdir()) == ["kernel_sources.sha1", "other.pyc"]
    (cache / "pd_kernels.solve_conic-1.py311.nbi").write_bytes(b"index")
    assert not kernel_cache.drop_stale_caches(tmp_path)  # unchanged sources: kept
    assert (cache / "pd_kernels.solve_conic-1.py311.nbi").exists()
    with open(tmp_path / "constants.py", "a") as f:  # a constant the kernels read changes
        f.write("\nSOMETHING = 1\n")
    assert kernel_cache.drop_stale_caches(tmp_path)
    assert not (cache / "pd_kernels.solve_conic-1.py311.nbi").exists()
    stamp = (cache / kernel_cache.STAMP).read_text()
    assert stamp == kernel_cache.sources_digest(tmp_path) != kernel_cache.sources_digest(here)


def test_kernels_load_without_importing_scipy_linalg():
    """numba's BLAS check finds SciPy's two Cython modules loaded by ``numba_blas`` (not the
    whole of ``scipy.linalg``, 0.2 s of every process's start); the kernels answer, and a
    later ``import scipy.linalg`` works and shares those modules."""
    import subprocess
    import sys

    if get_solver("native").kernel != "numba":
        pytest.skip("needs numba")
    code = """
import sys
from handgrasp import check_force_closure
from handgrasp.files.examples import example_grasp_path
from handgrasp.files.grasp_file import load_grasp_file
r = check_force_closure(load_grasp_file(example_grasp_path("four_finger_box")).grasp, solver="native")
print(r.has_force_closure, repr(r.margin), "scipy.linalg" in sys.modules)
import numpy as np
import scipy.linalg
from scipy.linalg import cython_blas, cython_lapack
print(cython_blas is sys.modules["scipy.linalg.cython_blas"], scipy.linalg.solve(2 * np.eye(2), np.ones(2)).tolist())
"""
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout.split("\n")
    closure, margin, imported = out[0].split()
    box = load_grasp_file(example_grasp_path("four_finger_box")).grasp
    here = get_solver("native").force_closure(ForceClosureProblem(box))
    assert (closure, float(margin)) == (str(here.has_force_closure), here.margin)  # the same answer, to the bit
    assert imported == "False"
    assert out[1] == "True [0.5, 0.5]"
