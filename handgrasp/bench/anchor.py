"""Generated-code anchors of ``handgrasp bench``: the phase-I margins as C code from CVXPYgen.

Users who need speed would reach for C code generated for the same convex program. This module
builds, for a grasp *shape* (the contact models in order and, for existence, the bound rows),
the parametrized cvxpy problem of

- the force-closure margin, as ``NativeSolver`` and ``CvxpySolver(form="soc")`` define it:
  ``max t`` s.t. ``W G x = 0``, sum of normal components ``= 1``, every arrow piece of every
  cone ``s_j(x_i) - t >= |u_j(x_i)|`` (``handgrasp.core.cones.arrow_pieces``: the smallest
  eigenvalue of ``P_i(x)`` is ``>= t``). No ``t <= 1`` cap: neither backend has one there (the
  normalization bounds ``t`` already: ``t <= 1/sum(1/mu_i)`` for pcwf, ``<= 1/k`` for soft fingers);
- the existence margin: ``max t`` s.t. ``W G x = W F``, the same cone pieces, ``A x + t <= b``
  (every bound slack ``>= t``), ``t <= 1``.

``W = diag(1, 1, 1, 1/L, 1/L, 1/L)`` is the grasp's row balancing (``Grasp.row_weights``): it does
not change the feasible set, it only puts the six rows in one unit, as the native solver's basis
does. Parameters: ``G`` (the balanced ``6 x m`` grasp map), ``F`` (existence, balanced), ``b``
(existence with bounds) and the friction coefficients of the cone pieces (``mu`` for pcwf,
``inv_mu``/``inv_mu_t`` for sfce, ``mu``/``mu_ratio`` for sfcl), so one generated solver serves every
grasp of a shape.

The C code is generated once per (solver, shape) with CVXPYgen into a cache folder outside the
repository, ``~/.cache/handgrasp/cvxpygen/<solver>_<hash>/`` (``HANDGRASP_CVXPYGEN_CACHE`` or the
``cache`` argument moves the root), and reused when present. It needs the ``anchor`` extra
(``pip install handgrasp[anchor]``: cvxpygen, qoco, ecos) and a C compiler; without them
:func:`anchor_unavailable` says why and the bench rows say so instead of failing.
"""

from __future__ import annotations

import hashlib
import importlib
import json
import os
import shutil
import sys
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.cones import arrow_pieces
from ..core.grasp import Grasp

#: The solvers CVXPYgen generates code for here (Clarabel's code generation failed on this machine).
ANCHOR_SOLVERS = ("QOCO", "ECOS")
#: Environment variable that moves the cache root.
CACHE_ENV = "HANDGRASP_CVXPYGEN_CACHE"
#: What a bench row says when the extra is missing.
INSTALL_HINT = "not installed (pip install handgrasp[anchor])"
#: Bumped when the generated problem changes, so that old caches are not reused.
FORMAT_VERSION = 1
#: Success codes of the generated solvers' ``cpg_info.status`` (QOCO_SOLVED = 1, ECOS_OPTIMAL = 0).
SOLVED = {"QOCO": (1,), "ECOS": (0,)}
QUESTIONS = ("force_closure", "existence")


def cache_root(cache: str | os.PathLike[str] | None = None) -> Path:
    """The root of the generated-code cache: ``cache``, else ``$HANDGRASP_CVXPYGEN_CACHE``, else
    ``~/.cache/handgrasp/cvxpygen``."""
    if cache is not None:
        return Path(cache).expanduser()
    env = os.environ.get(CACHE_ENV)
    if env:
        return Path(env).expanduser()
    return Path.home() / ".cache" / "handgrasp" / "cvxpygen"


def anchor_unavailable() -> str | None:
    """Why the generated-code path cannot run here (None when it can): the extra or a C compiler
    is missing."""
    for module in ("cvxpygen", "qoco", "ecos"):
        try:
            importlib.import_module(module)
        except ImportError:
            return f"{INSTALL_HINT}: {module} is missing"
    if not any(shutil.which(cc) for cc in (os.environ.get("CC") or "cc", "gcc", "clang")):
        return f"{INSTALL_HINT}: no C compiler (cc, gcc or clang) on PATH"
    return None


# ---------------------------------------------------------------------- the cvxpy program
def _friction_values(grasp: Grasp) -> dict[str, np.ndarray]:
    """The cone-piece coefficients of the grasp, read off ``arrow_pieces`` (so they are the
    cones' own numbers): one entry per contact of the model that uses it (0 elsewhere)."""
    k = grasp.k
    out = {name: np.zeros(k) for name in ("mu", "inv_mu", "inv_mu_t", "mu_ratio")}
    for i, c in enumerate(grasp.contacts):
        pieces = arrow_pieces(c)
        if c.model == "pcwf":
            out["mu"][i] = pieces[0].c[2]
        elif c.model == "sfce":
            out["inv_mu"][i] = pieces[0].D[0, 0]
            out["inv_mu_t"][i] = pieces[0].D[2, 3]
        else:
            out["mu"][i] = pieces[1].c[2]
            out["mu_ratio"][i] = pieces[1].c[3]
    return out


def shape_of(grasp: Grasp, question: str, A: np.ndarray | None = None) -> dict[str, Any]:
    """What a generated solver is specific to: the question, the contact models in order and the
    bound rows ``A`` (existence)."""
    if question not in QUESTIONS:
        raise ValueError(f"question must be one of {QUESTIONS}, got {question!r}")
    shape: dict[str, Any] = {"question": question, "models": list(grasp.models), "format": FORMAT_VERSION}
    if question == "existence":
        A = np.zeros((0, grasp.m)) if A is None else np.asarray(A, dtype=float)
        shape["A"] = A.tolist()
    return shape


def shape_hash(shape: dict[str, Any]) -> str:
    return hashlib.sha256(json.dumps(shape, sort_keys=True).encode()).hexdigest()[:12]


@dataclass
class MarginProgram:
    """The parametrized cvxpy margin problem of one shape (DPP: re-solvable for new parameters).

    problem: the ``cp.Problem``; x, t: the contact wrench and the margin; params: name -> Parameter.
    """

    question: str
    shape: dict[str, Any]
    problem: Any
    x: Any
    t: Any
    params: dict[str, Any] = field(default_factory=dict)

    def parameter_values(
        self, grasp: Grasp, wrench: np.ndarray | None = None, b: np.ndarray | None = None
    ) -> dict[str, np.ndarray]:
        """The values of every parameter for ``grasp`` (and the wrench and bound right-hand side)."""
        W = grasp.row_weights
        values: dict[str, np.ndarray] = {"G": W[:, None] * grasp.G}
        if self.question == "existence":
            values["F"] = W * np.asarray(wrench, dtype=float)
            if "b" in self.params:
                values["b"] = np.asarray(b, dtype=float)
        friction = _friction_values(grasp)
        values.update({name: friction[name] for name in self.params if name in friction})
        return values

    def bind(self, grasp: Grasp, wrench: np.ndarray | None = None, b: np.ndarray | None = None) -> None:
        for name, value in self.parameter_values(grasp, wrench, b).items():
            self.params[name].value = value

    def solve(self, grasp: Grasp, wrench: np.ndarray | None = None, b: np.ndarray | None = None, **options) -> float:
        """Bind the parameters and solve with cvxpy (``options`` go to ``problem.solve``); the margin."""
        self.bind(grasp, wrench, b)
        self.problem.solve(**options)
        return float(self.t.value) if self.t.value is not None else float("nan")


def margin_program(grasp: Grasp, question: str = "force_closure", A: np.ndarray | None = None) -> MarginProgram:
    """The parametrized margin problem of ``grasp``'s shape (see the module docstring).

    ``A``: the bound rows ``A x <= b`` of an existence problem (``problem.inequalities[0]``);
    ``b`` is then a parameter.
    """
    import cvxpy as cp

    shape = shape_of(grasp, question, A)
    k, m = grasp.k, grasp.m
    models = list(grasp.models)
    params: dict[str, Any] = {"G": cp.Parameter((6, m), name="G")}
    used = {
        "mu": any(mm in ("pcwf", "sfcl") for mm in models),
        "inv_mu": "sfce" in models,
        "inv_mu_t": "sfce" in models,
        "mu_ratio": "sfcl" in models,
    }
    for name, needed in used.items():
        if needed:
            params[name] = cp.Parameter(k, name=name, nonneg=True) if name != "mu_ratio" else cp.Parameter(k, name=name)
    x, t = cp.Variable(m, name="x"), cp.Variable(name="t")
    constraints: list[Any] = []
    if question == "force_closure":
        constraints += [params["G"] @ x == 0, cp.sum(x[grasp.normal_index]) == 1]
    else:
        params["F"] = cp.Parameter(6, name="F")
        constraints += [params["G"] @ x == params["F"], t <= 1]
    for i, (c, start) in enumerate(zip(grasp.contacts, grasp.offsets[:-1])):
        s0 = int(start)
        xi = x[s0 : s0 + c.dim]
        if c.model == "pcwf":
            constraints.append(cp.SOC(params["mu"][i] * xi[2] - t, xi[:2]))
        elif c.model == "sfce":
            u = cp.hstack([params["inv_mu"][i] * xi[0], params["inv_mu"][i] * xi[1], params["inv_mu_t"][i] * xi[3]])
            constraints.append(cp.SOC(xi[2] - t, u))
        else:
            constraints.append(xi[2] - t >= 0)
            for sign in (1.0, -1.0):
                s = params["mu"][i] * xi[2] + sign * (params["mu_ratio"][i] * xi[3]) - t
                constraints.append(cp.SOC(s, xi[:2]))
    if question == "existence" and shape["A"]:
        Aa = np.asarray(shape["A"], dtype=float)
        params["b"] = cp.Parameter(Aa.shape[0], name="b")
        constraints.append(Aa @ x + t <= params["b"])
    problem = cp.Problem(cp.Maximize(t), constraints)
    return MarginProgram(question, shape, problem, x, t, params)


# ---------------------------------------------------------------------- generated code
@contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """CVXPYgen prints, and runs pip and a compiler that print, on file descriptor 1: keep that off
    stdout (``handgrasp bench --json`` prints its JSON there)."""
    sys.stdout.flush()
    saved = os.dup(1)
    try:
        os.dup2(2, 1)
        yield
    finally:
        sys.stdout.flush()
        os.dup2(saved, 1)
        os.close(saved)


@dataclass
class GeneratedSolver:
    """A CVXPYgen solver of one shape, loaded from the cache.

    ``bind(grasp, wrench, b)`` sets every parameter; ``solve(grasp, wrench)`` updates only ``G``
    (and ``F``), as a control loop whose friction and bounds stay put; both return the margin.
    """

    solver: str
    program: MarginProgram
    folder: Path
    built: bool  # True when this call generated and compiled the code
    build_seconds: float
    module: Any = field(repr=False, default=None)
    prefix: str = ""
    _par: Any = field(repr=False, default=None)
    _upd: Any = field(repr=False, default=None)
    last_status: int = -1
    last_iterations: int = 0

    def __post_init__(self) -> None:
        self._par = getattr(self.module, f"{self.prefix}_cpg_params")()
        self._upd = getattr(self.module, f"{self.prefix}_cpg_updated")()
        self.module.set_solver_default_settings()

    def _run(self) -> float:
        res = self.module.solve(self._upd, self._par)
        info = res.cpg_info
        self.last_status, self.last_iterations = int(info.status), int(info.iter)
        if self.last_status not in SOLVED[self.solver]:
            return float("nan")
        return float(res.cpg_prim.t)

    def bind(self, grasp: Grasp, wrench: np.ndarray | None = None, b: np.ndarray | None = None) -> float:
        for name, value in self.program.parameter_values(grasp, wrench, b).items():
            setattr(self._par, name, list(np.asarray(value, dtype=float).flatten(order="F")))
            setattr(self._upd, name, True)
        return self._run()

    def solve(self, grasp: Grasp, wrench: np.ndarray | None = None) -> float:
        """The margin of ``grasp`` with a new ``G`` (and ``F``); friction and ``b`` as last bound."""
        self._par.G = list((grasp.row_weights[:, None] * grasp.G).flatten(order="F"))
        self._upd.G = True
        if wrench is not None:
            self._par.F = list(grasp.row_weights * np.asarray(wrench, dtype=float))
            self._upd.F = True
        return self._run()


def generated_solver(
    grasp: Grasp,
    question: str = "force_closure",
    solver: str = "QOCO",
    A: np.ndarray | None = None,
    cache: str | os.PathLike[str] | None = None,
    say: Any = None,
) -> GeneratedSolver:
    """The generated solver of ``grasp``'s shape: loaded from the cache, or generated (CVXPYgen)
    and compiled there first (``say`` gets a line when it builds). Raises ``RuntimeError`` with the
    reason when the extra or a compiler is missing or the build fails."""
    solver = solver.upper()
    if solver not in ANCHOR_SOLVERS:
        raise ValueError(f"solver must be one of {ANCHOR_SOLVERS}, got {solver!r}")
    why = anchor_unavailable()
    if why:
        raise RuntimeError(why)
    import cvxpygen

    program = margin_program(grasp, question, A)
    shape = dict(program.shape, solver=solver, cvxpygen=getattr(cvxpygen, "__version__", "?"))
    key = shape_hash(shape)
    root = cache_root(cache)
    folder = root / f"{solver}_{key}"
    package = f"code_{solver}_{key}"
    # the prefix names the generated C symbols and the pybind11 types: unique per shape, since
    # pybind11 refuses a second type of one name in a process
    prefix = f"{solver}_{key}"
    built, seconds = False, 0.0
    if not (folder / "shape.json").is_file():
        started = time.perf_counter()
        if say:
            say(f"anchor: generating {solver} code for {question} {'-'.join(shape['models'])} into {folder}")
        _build(program, solver, package, prefix, root, folder, shape)
        built, seconds = True, time.perf_counter() - started
    sys.path.insert(0, str(folder))
    try:
        module = importlib.import_module(f"{package}.cpg_module")
    except ImportError as err:
        raise RuntimeError(
            f"the generated {solver} module in {folder} does not load ({err}); delete the folder"
        ) from err
    finally:
        sys.path.remove(str(folder))
    return GeneratedSolver(solver, program, folder, built, seconds, module, prefix)


def _build(
    program: MarginProgram, solver: str, package: str, prefix: str, root: Path, folder: Path, shape: dict
) -> None:
    """Generate and compile into a private temporary folder, then move it into place (two runs
    building the same shape at once do not see each other's half-built code)."""
    from cvxpygen import cpg

    root.mkdir(parents=True, exist_ok=True)
    tmp = root / f".build-{folder.name}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    tmp.mkdir()
    cwd = os.getcwd()
    try:
        os.chdir(tmp)  # CVXPYgen wants code_dir relative to the working directory
        with _stdout_to_stderr():
            cpg.generate_code(program.problem, code_dir=package, solver=solver, wrapper=True, prefix=prefix)
        os.chdir(cwd)
        if not list((tmp / package).glob("cpg_module*")):
            raise RuntimeError(f"CVXPYgen built no Python module for {solver} in {tmp / package}")
        (tmp / "shape.json").write_text(json.dumps(shape, indent=1))
        try:
            tmp.rename(folder)
        except OSError:  # another run finished first: use its code
            if not (folder / "shape.json").is_file():
                raise
    except Exception as err:
        raise RuntimeError(f"CVXPYgen could not build the {solver} solver: {type(err).__name__}: {err}") from err
    finally:
        os.chdir(cwd)
        shutil.rmtree(tmp, ignore_errors=True)
