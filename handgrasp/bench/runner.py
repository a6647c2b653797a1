"""``handgrasp bench``: the native solver side by side with cvxpy + Clarabel and ProxSuite.

Problem sets: random but seeded grasps of 2, 3, 4, 5, 8, 12 and 20 contacts on the unit
sphere, one contact model each (pcwf, sfce, sfcl), without bounds and with a contact-force box;
the wrench is made by forces strictly inside the cones, so every problem is feasible. On every
set, in one run:

MAXDET (``min w.x - ln det P(x)`` s.t. ``G x = F``, bounds):
- ``native``: ``MaxdetSolver`` (the model built once, each call a cold start), single solves;
- ``native warm``: the same model in a control loop, the wrench moving by about 1 % per call,
  each solve warm-started from the last;
- ``native API``: ``NativeSolver().optimization(problem)``, problem preparation included;
- ``native batch B``: ``MaxdetBatchSolver`` over B problems (the set's problems repeated),
  one kernel call, time per problem;
- ``cvxpy``: ``CvxpySolver(form="soc").optimization``, cvxpy + Clarabel, built and solved each
  time as a user writes it (the SOC form, cvxpy's faster one);
- ``cvxpy DPP``: ``ParametrizedMaxdet`` built once and re-solved for the wrench;
- ``Clarabel solve``: Clarabel's own reported solve time of those re-solves;
- ``linearized``: the inscribed-pyramid baseline on ProxSuite (``LinearizedSolver``; a linear
  objective over pyramids, so no accuracy column).

Margins (phase I): force closure and existence margins by ``native`` (single and batched API),
``cvxpy`` and ``linearized``.

Anchors (``anchor.py``): the same margins by C code that CVXPYgen generates (QOCO, ECOS), the
``qoco`` package through cvxpy, ``native`` (API and one-call), ``cvxpy`` and ``linearized``, a
slightly moved grasp each call (``ANCHOR_METHODS``); without the ``anchor`` extra the generated
rows say "not installed".

Accuracy is measured against cvxpy + Clarabel at tolerance 1e-10 (SOC form): the relative
objective difference and the largest force difference relative to ``max(1, |x|_inf)``.
Timings are medians over repeats with the 25th-75th percentiles; the machine is reported
(BLAS, threads). Speed is measured here, never asserted in tests.
"""

from __future__ import annotations

import json
import os
import platform
import time
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from ..core.contacts import Contact
from ..core.grasp import Grasp
from ..core.problems import Bounds, ExistenceProblem, ForceClosureProblem, OptimizationProblem

CONTACTS = (2, 3, 4, 5, 8, 12, 20)
MODELS = ("pcwf", "sfce", "sfcl")
BOUNDS = ("none", "box")
#: Contact-force box of the bounded sets [N].
BOX = 4.0
#: Tolerance of the cvxpy reference used for the accuracy columns.
REFERENCE_TOL = 1e-10

MAXDET_METHODS = (
    "native",
    "native warm",
    "native API",
    "cvxpy",
    "cvxpy DPP",
    "Clarabel solve",
    "linearized",
)
MARGIN_METHODS = ("native", "native batch", "cvxpy", "linearized")
#: The anchor rows (``anchor.py``): one solve per call, a slightly moved grasp each call.
#: ``one-call``: ``check_force_closure`` / ``check_existence`` (the ``auto`` backend);
#: ``qoco Python``: the same parametrized cvxpy problem re-solved by cvxpy with ``solver="QOCO"``
#: (the qoco package), ``qoco solve``: qoco's own solve time in those calls.
ANCHOR_METHODS = (
    "native",
    "one-call",
    "QOCO generated",
    "ECOS generated",
    "qoco Python",
    "qoco solve",
    "cvxpy",
    "linearized",
)
#: Relative size of the per-call grasp perturbation (positions by this times the grasp's length
#: scale, normals by this) of the anchor rows.
ANCHOR_PERTURBATION = 1e-3


@dataclass(frozen=True)
class BenchConfig:
    """What a bench run covers; ``sets`` are ``(contacts, model, bounds)`` triples."""

    sets: tuple[tuple[int, str, str], ...]
    problems: int = 5  # distinct problems per set
    repeats: int = 3  # timed calls per problem for the reference backends
    native_repeats: int = 30  # timed calls per problem for the native single solve
    batch_sizes: tuple[int, ...] = (1, 100, 10_000)
    margin_problems: int = 3
    margins: bool = True
    margin_sets: tuple[tuple[int, str, str], ...] | None = None  # None: the MAXDET sets
    plot: bool = True
    seed: int = 0
    # generated-code anchor rows: example grasp names or (contacts, model, bounds) margin sets
    anchor_sets: tuple[str | tuple[int, str, str], ...] = ()
    anchor_calls: int = 100  # solves per method, a new G each call
    anchor_cache: str | None = None  # None: $HANDGRASP_CVXPYGEN_CACHE or ~/.cache/handgrasp/cvxpygen

    @staticmethod
    def full() -> BenchConfig:
        sets = tuple((k, m, b) for k in CONTACTS for m in MODELS for b in BOUNDS)
        margin_sets = tuple((k, "pcwf", b) for k in CONTACTS for b in BOUNDS) + tuple(
            (4, m, b) for m in ("sfce", "sfcl") for b in BOUNDS
        )
        return BenchConfig(
            sets,
            problems=3,
            repeats=3,
            native_repeats=30,
            batch_sizes=(1, 100, 10_000),
            margin_problems=2,
            margin_sets=margin_sets,
            anchor_sets=(
                "four_finger_box",
                *((k, "pcwf", "box") for k in CONTACTS),
                (4, "sfce", "box"),
                (4, "sfcl", "box"),
            ),
            anchor_calls=200,
        )

    @staticmethod
    def quick() -> BenchConfig:
        sets = tuple((k, "pcwf", b) for k in CONTACTS for b in BOUNDS) + tuple(
            (4, m, b) for m in ("sfce", "sfcl") for b in BOUNDS
        )
        return BenchConfig(
            sets,
            problems=1,
            repeats=2,
            native_repeats=20,
            batch_sizes=(1, 100, 1000),
            margin_problems=1,
            margin_sets=((2, "pcwf", "box"), (4, "pcwf", "box"), (8, "pcwf", "box"), (12, "pcwf", "box")),
            anchor_sets=("four_finger_box", (4, "pcwf", "box")),
            anchor_calls=100,
        )


# ---------------------------------------------------------------------- problem sets
def random_grasp(rng: np.random.Generator, k: int, model: str) -> Grasp:
    """``k`` contacts on the unit sphere, inward normals, ``mu`` in [0.3, 1], ``mu_t`` in
    [0.01, 0.2] [m], random first tangents."""
    contacts = []
    for _ in range(k):
        p = rng.normal(size=3)
        p /= np.linalg.norm(p)
        mu, mu_t = rng.uniform(0.3, 1.0), rng.uniform(0.01, 0.2)
        contacts.append(Contact(p, -p, model, mu, None if model == "pcwf" else mu_t, rng.normal(size=3)))
    return Grasp(tuple(contacts))


def interior_force(rng: np.random.Generator, grasp: Grasp, fill: float = 0.3) -> np.ndarray:
    """A contact wrench strictly inside every cone (``fill`` of the allowed radius), normal
    components in [0.2, 0.6] [N]."""
    parts = []
    for c in grasp.contacts:
        x3 = rng.uniform(0.2, 0.6)
        r = fill * rng.uniform(0.0, 1.0)
        angle = rng.uniform(0, 2 * np.pi)
        if c.model == "pcwf":
            parts.append([c.mu * r * x3 * np.cos(angle), c.mu * r * x3 * np.sin(angle), x3])
        elif c.model == "sfce":
            v = rng.normal(size=3)
            v *= r / np.linalg.norm(v)
            parts.append([c.mu * x3 * v[0], c.mu * x3 * v[1], x3, c.mu_t * x3 * v[2]])  # type: ignore[operator]
        else:
            share = rng.uniform(0, 1)
            xt = c.mu * share * r * x3
            x4 = c.mu_t * (1 - share) * r * x3 * rng.choice([-1.0, 1.0])  # type: ignore[operator]
            parts.append([xt * np.cos(angle), xt * np.sin(angle), x3, x4])
    return np.concatenate(parts)


def make_problems(k: int, model: str, bounds: str, count: int, seed: int = 0) -> list[OptimizationProblem]:
    """``count`` seeded MAXDET problems of one set (feasible by construction)."""
    rng = np.random.default_rng([seed, k, MODELS.index(model), BOUNDS.index(bounds)])
    out = []
    for _ in range(count):
        g = random_grasp(rng, k, model)
        F = g.G @ interior_force(rng, g)
        box = Bounds(-BOX, BOX) if bounds == "box" else Bounds()
        out.append(OptimizationProblem(g, box, F, rng.uniform(0.5, 2.0, k)))
    return out


# ---------------------------------------------------------------------- timing helpers
def _time_calls(fn: Callable[[], Any], repeats: int) -> list[float]:
    out = []
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        out.append(time.perf_counter() - t)
    return out


def _summary(samples: Sequence[float]) -> dict[str, float | int]:
    a = np.asarray(samples, dtype=float)
    a = a[np.isfinite(a)]
    if a.size == 0:
        return {"median_s": float("nan"), "p25_s": float("nan"), "p75_s": float("nan"), "samples": 0}
    return {
        "median_s": float(np.median(a)),
        "p25_s": float(np.percentile(a, 25)),
        "p75_s": float(np.percentile(a, 75)),
        "samples": int(a.size),
    }


def machine_info() -> dict[str, Any]:
    """Python, NumPy, BLAS (threadpoolctl if installed, else numpy's config), numba, threads."""
    info: dict[str, Any] = {
        "python": platform.python_version(),
        "platform": platform.platform(),
        "processor": platform.processor() or platform.machine(),
        "cpu_count": os.cpu_count(),
        "numpy": np.__version__,
        "env_threads": {
            k: os.environ.get(k)
            for k in ("OMP_NUM_THREADS", "OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "NUMBA_NUM_THREADS")
        },
    }
    try:
        from threadpoolctl import threadpool_info

        info["blas"] = [
            {k: p.get(k) for k in ("internal_api", "version", "num_threads", "threading_layer", "architecture")}
            for p in threadpool_info()
        ]
    except ImportError:
        try:
            cfg = np.show_config(mode="dicts")  # type: ignore[call-arg]
            deps = cfg.get("Build Dependencies", {}) if isinstance(cfg, dict) else {}
            info["blas"] = [{"internal_api": v.get("name"), "version": v.get("version")} for v in deps.values()]
        except Exception:  # an older NumPy: no dict form
            info["blas"] = "unknown (install threadpoolctl)"
    from ..solvers.native import maxdet as _maxdet

    info["native_kernel"] = _maxdet.resolve_kernel("auto")
    try:
        import numba

        info["numba"] = numba.__version__
        info["numba_threads"] = numba.get_num_threads()
    except ImportError:
        info["numba"] = None
    for name in ("cvxpy", "clarabel", "proxsuite", "cvxpygen", "qoco", "ecos"):
        try:
            module = __import__(name)
            info[name] = getattr(module, "__version__", "installed")
        except ImportError:
            info[name] = None
    return info


# ---------------------------------------------------------------------- the run
@dataclass
class _SetResult:
    contacts: int
    model: str
    bounds: str
    m: int
    rows: int
    times: dict[str, dict[str, float | int]] = field(default_factory=dict)
    iterations: float = float("nan")
    accuracy: dict[str, Any] = field(default_factory=dict)


def _accuracy(
    native: list[tuple[np.ndarray | None, float]], reference: list[Any], second: list[Any | None]
) -> dict[str, Any]:
    """Worst differences to the Clarabel reference; ``force_best`` takes, per problem, the closer
    of Clarabel and SCS (at 1e-9; asked only where Clarabel's forces differ by more than 1e-6):
    docs/solvers.md notes that Clarabel's forces are good to about 1e-5 only, SCS's to about 1e-8."""
    obj, force, best, statuses = [], [], [], []
    for (x, f), ref, ref2 in zip(native, reference, second):
        statuses.append(ref.status)
        if ref.status != "optimal" or ref.force is None or x is None:
            continue
        obj.append(abs(f - ref.objective) / max(1.0, abs(ref.objective)))
        scale = max(1.0, float(np.abs(ref.force).max()))
        d = float(np.abs(x - ref.force).max()) / scale
        force.append(d)
        if ref2 is not None and ref2.status == "optimal" and ref2.force is not None:
            d = min(d, float(np.abs(x - ref2.force).max()) / scale)
        best.append(d)
    return {
        "objective_rel": max(obj) if obj else float("nan"),
        "force": max(force) if force else float("nan"),
        "force_best": max(best) if best else float("nan"),
        "compared": len(obj),
        "reference_status": sorted(set(statuses)),
    }


def _bench_maxdet_set(k: int, model: str, bounds: str, cfg: BenchConfig, say: Callable[[str], None]) -> _SetResult:
    from ..solvers.cvxpy_backend import CvxpySolver, ParametrizedMaxdet
    from ..solvers.linearized import LinearizedSolver
    from ..solvers.native import MaxdetBatchSolver, MaxdetSolver, NativeSolver

    problems = make_problems(k, model, bounds, cfg.problems, cfg.seed)
    out = _SetResult(k, model, bounds, problems[0].grasp.m, len(problems[0].inequalities[1]))
    native = NativeSolver()
    reference = CvxpySolver(form="soc", tol=REFERENCE_TOL)
    cvx = CvxpySolver(form="soc")
    lin = LinearizedSolver()
    samples: dict[str, list[float]] = {name: [] for name in MAXDET_METHODS}
    answers, refs, iterations = [], [], []
    for p in problems:
        model_ = MaxdetSolver(p, warm_start=False, solver=native)
        status, x, f, it = model_.solve_arrays(p.wrench)  # warm-up (and the compile, once)
        answers.append((x if status == "optimal" else None, f))
        iterations.append(it)
        samples["native"] += _time_calls(lambda m=model_, F=p.wrench: m.solve_arrays(F), cfg.native_repeats)
        loop = MaxdetSolver(p, warm_start=True, solver=native)
        rng = np.random.default_rng(1)
        wrenches = [
            p.wrench * (1.0 + 0.01 * np.sin(0.1 * i) + 0.001 * rng.normal(size=6))
            for i in range(cfg.native_repeats + 1)
        ]
        loop.solve_arrays(wrenches[0])
        for F in wrenches[1:]:
            t = time.perf_counter()
            loop.solve_arrays(F)
            samples["native warm"].append(time.perf_counter() - t)
        native.optimization(p)
        samples["native API"] += _time_calls(lambda p=p: native.optimization(p), max(3, cfg.native_repeats // 3))
        refs.append(reference.optimization(p))
        samples["cvxpy"] += _time_calls(lambda p=p: cvx.optimization(p), cfg.repeats)
        dpp = ParametrizedMaxdet(p, form="soc")
        dpp.solve_arrays(p.wrench)
        for _ in range(cfg.repeats):
            t = time.perf_counter()
            dpp.solve_arrays(p.wrench)
            samples["cvxpy DPP"].append(time.perf_counter() - t)
            stats = dpp.problem.solver_stats
            samples["Clarabel solve"].append(
                float(stats.solve_time) if stats is not None and stats.solve_time is not None else float("nan")
            )
        lin.optimization(p)
        samples["linearized"] += _time_calls(lambda p=p: lin.optimization(p), cfg.repeats)
    for B in cfg.batch_sizes:
        templates = [problems[i % len(problems)] for i in range(B)]
        batch = MaxdetBatchSolver(templates, solver=native)
        F = np.array([t.wrench for t in templates])
        batch.solve_arrays(F)
        reps = max(3, min(20, int(2e4 // max(B, 1))))
        samples[f"native batch {B}"] = [t / B for t in _time_calls(lambda: batch.solve_arrays(F), reps)]
    out.times = {name: _summary(v) for name, v in samples.items()}
    out.iterations = float(np.mean(iterations))
    second = []
    for (x, _), ref, p in zip(answers, refs, problems):
        close = (
            ref.force is not None
            and x is not None
            and np.abs(x - ref.force).max() <= 1e-6 * max(1.0, np.abs(ref.force).max())
        )
        second.append(None if close else _scs_reference(p))
    out.accuracy = _accuracy(answers, refs, second)
    say(
        f"maxdet k={k:2d} {model} {bounds:4s}: native {out.times['native']['median_s'] * 1e6:8.1f} us, "
        f"cvxpy {out.times['cvxpy']['median_s'] * 1e3:7.2f} ms, obj {out.accuracy['objective_rel']:.1e}, "
        f"force {out.accuracy['force']:.1e}"
    )
    return out


def _scs_reference(problem: OptimizationProblem) -> Any | None:
    try:
        from ..solvers.cvxpy_backend import CvxpySolver

        return CvxpySolver(solver="SCS", form="soc", tol=1e-9).optimization(problem)
    except Exception:  # SCS not installed, or it failed: Clarabel alone then
        return None


def _bench_margin_set(k: int, model: str, bounds: str, cfg: BenchConfig, say: Callable[[str], None]) -> dict[str, Any]:
    from ..solvers.cvxpy_backend import CvxpySolver
    from ..solvers.linearized import LinearizedSolver
    from ..solvers.native.solver import NativeSolver

    problems = make_problems(k, model, bounds, cfg.margin_problems, cfg.seed + 1)
    native = NativeSolver()
    reference = CvxpySolver(form="soc", tol=REFERENCE_TOL)
    cvx = CvxpySolver(form="soc")
    lin = LinearizedSolver()
    out: dict[str, Any] = {"contacts": k, "model": model, "bounds": bounds}
    for question in ("force_closure", "existence"):
        if question == "force_closure":
            qs = [ForceClosureProblem(p.grasp) for p in problems]
            call = "force_closure"
        else:
            qs = [ExistenceProblem(p.grasp, p.bounds, p.wrench) for p in problems]
            call = "existence"
        samples: dict[str, list[float]] = {name: [] for name in MARGIN_METHODS}
        diffs, agree = [], []
        for q in qs:
            a = getattr(native, call)(q)
            samples["native"] += _time_calls(lambda q=q: getattr(native, call)(q), cfg.repeats)
            b = getattr(reference, call)(q)
            samples["cvxpy"] += _time_calls(lambda q=q: getattr(cvx, call)(q), cfg.repeats)
            getattr(lin, call)(q)
            samples["linearized"] += _time_calls(lambda q=q: getattr(lin, call)(q), cfg.repeats)
            if np.isfinite(a.margin) and np.isfinite(b.margin):
                diffs.append(abs(a.margin - b.margin))
            yes = (lambda r: r.has_force_closure) if question == "force_closure" else (lambda r: r.feasible)
            agree.append(bool(yes(a) == yes(b)))
        batch = getattr(native, f"{call}_batch")
        B = 100
        tiled = [qs[i % len(qs)] for i in range(B)]
        batch(tiled[:2])
        samples["native batch"] = [t / B for t in _time_calls(lambda: batch(tiled), 2)]
        out[question] = {
            "times": {name: _summary(v) for name, v in samples.items()},
            "margin_abs_diff": max(diffs) if diffs else float("nan"),
            "same_answer": all(agree),
        }
    say(
        f"margins k={k:2d} {model} {bounds:4s}: closure native "
        f"{out['force_closure']['times']['native']['median_s'] * 1e3:.2f} ms, existence native "
        f"{out['existence']['times']['native']['median_s'] * 1e3:.2f} ms"
    )
    return out


# ---------------------------------------------------------------------- generated-code anchors
def _anchor_case(item: str | tuple[int, str, str], seed: int) -> tuple[str, Grasp, np.ndarray, Bounds]:
    """The grasp, wrench and bounds of an anchor set: a packaged example grasp by name, or the
    first problem of a margin set ``(contacts, model, bounds)``."""
    if isinstance(item, str):
        from ..files.examples import example_grasp_path
        from ..files.grasp_file import load_grasp_file

        spec = load_grasp_file(example_grasp_path(item))
        wrench = spec.wrench if spec.wrench is not None else np.zeros(6)
        return item, spec.grasp, np.asarray(wrench, dtype=float), spec.bounds
    k, model, bounds = item
    p = make_problems(k, model, bounds, 1, seed + 1)[0]
    return f"k={k} {model} {bounds}", p.grasp, p.wrench, p.bounds


def perturbed_geometry(grasp: Grasp, calls: int, seed: int = 0) -> list[tuple[np.ndarray, np.ndarray]]:
    """``calls`` slightly moved copies of the contact positions and normals, as a control loop
    sees them: positions by about ``ANCHOR_PERTURBATION`` times the length scale, normals by about
    ``ANCHOR_PERTURBATION`` [rad], seeded."""
    rng = np.random.default_rng([seed, 7])
    P = np.array([c.position for c in grasp.contacts])
    N = np.array([c.normal for c in grasp.contacts])
    out = []
    for _ in range(calls):
        dp = ANCHOR_PERTURBATION * grasp.length_scale * rng.normal(size=P.shape)
        dn = ANCHOR_PERTURBATION * rng.normal(size=N.shape)
        out.append((P + dp, N + dn))
    return out


def _grasps_of(template: Grasp, geometry: list[tuple[np.ndarray, np.ndarray]]) -> list[Grasp]:
    """Fresh ``Grasp`` objects of the moved geometry (nothing cached on them yet): one list per
    method, so that no method reuses another's factorizations."""
    cs = template.contacts
    models, mu, mu_t = [c.model for c in cs], [c.mu for c in cs], [c.mu_t for c in cs]
    t1 = [c.t1 for c in cs]
    return [Grasp.from_arrays(P, N, models, mu, mu_t, t1) for P, N in geometry]


def _bench_anchor_set(item: str | tuple[int, str, str], cfg: BenchConfig, say: Callable[[str], None]) -> dict[str, Any]:
    """Force closure and existence margins of one grasp, a new ``G`` each call, by every method
    of ``ANCHOR_METHODS`` side by side; the generated solvers say why when they cannot run."""
    from ..core.solve import check_existence, check_force_closure
    from ..solvers.cvxpy_backend import CvxpySolver
    from ..solvers.linearized import LinearizedSolver
    from ..solvers.native import NativeSolver
    from . import anchor

    label, grasp, wrench, bounds = _anchor_case(item, cfg.seed)
    geometry = perturbed_geometry(grasp, cfg.anchor_calls + 1, cfg.seed)
    A, b, _ = bounds.inequalities(grasp.m)
    native, cvx, lin = NativeSolver(), CvxpySolver(form="soc"), LinearizedSolver()
    unavailable = anchor.anchor_unavailable()
    out: dict[str, Any] = {"grasp": label, "contacts": grasp.k, "models": sorted(set(grasp.models)), "m": grasp.m}
    for question in anchor.QUESTIONS:
        fc = question == "force_closure"
        calls: dict[str, Callable[[Grasp], float]] = {
            "native": (
                (lambda g: native.force_closure(ForceClosureProblem(g)).margin)
                if fc
                else (lambda g: native.existence(ExistenceProblem(g, bounds, wrench)).margin)
            ),
            "one-call": (
                (lambda g: check_force_closure(g).margin)
                if fc
                else (lambda g: check_existence(g, wrench, bounds).margin)
            ),
            "cvxpy": (
                (lambda g: cvx.force_closure(ForceClosureProblem(g)).margin)
                if fc
                else (lambda g: cvx.existence(ExistenceProblem(g, bounds, wrench)).margin)
            ),
            "linearized": (
                (lambda g: lin.force_closure(ForceClosureProblem(g)).margin)
                if fc
                else (lambda g: lin.existence(ExistenceProblem(g, bounds, wrench)).margin)
            ),
        }
        notes: dict[str, str] = {}
        builds: dict[str, Any] = {}
        F = None if fc else wrench
        for solver in anchor.ANCHOR_SOLVERS:
            name = f"{solver} generated"
            if unavailable:
                notes[name] = unavailable
                continue
            try:
                gen = anchor.generated_solver(grasp, question, solver, A=A, cache=cfg.anchor_cache, say=say)
                gen.bind(grasp, F, b)
            except Exception as err:  # no compiler, a failed build: the row says so
                notes[name] = f"not available: {err}"
                continue
            builds[solver] = {"folder": str(gen.folder), "built": gen.built, "build_s": gen.build_seconds}
            calls[name] = lambda g, gen=gen: gen.solve(g, F)
        solve_stats: list[float] = []
        try:
            import qoco  # noqa: F401

            program = anchor.margin_program(grasp, question, A)

            def qoco_python(g: Grasp, program=program) -> float:
                value = program.solve(g, F, b, solver="QOCO")
                stats = program.problem.solver_stats
                solve_stats.append(float(stats.solve_time) if stats and stats.solve_time is not None else np.nan)
                return value

            calls["qoco Python"] = qoco_python
        except ImportError:
            notes["qoco Python"] = notes["qoco solve"] = f"{anchor.INSTALL_HINT}: qoco is missing"
        samples: dict[str, list[float]] = {}
        margins: dict[str, list[float]] = {}
        for name, fn in calls.items():
            grasps = _grasps_of(grasp, geometry)
            fn(grasps[0])  # warm-up: numba, cvxpy's DPP compile, the first load
            solve_stats.clear()
            values, times = [], []
            for g in grasps[1:]:
                t0 = time.perf_counter()
                values.append(fn(g))
                times.append(time.perf_counter() - t0)
            samples[name], margins[name] = times, values
            if name == "qoco Python":
                samples["qoco solve"] = list(solve_stats)
        base = np.asarray(margins["native"], dtype=float)
        times = {name: _summary(samples[name]) for name in ANCHOR_METHODS if name in samples}
        diffs = {}
        for name, vals in margins.items():
            d = np.abs(np.asarray(vals, dtype=float) - base)
            diffs[name] = float(d.max()) if np.all(np.isfinite(d)) else float("nan")
        native_t = times["native"]["median_s"]
        ratio = {name: t["median_s"] / native_t for name, t in times.items()}
        q = times.get("QOCO generated", {}).get("median_s", float("nan"))
        out[question] = {
            "times": times,
            "ratio_to_native": ratio,
            "native_over_qoco_generated": native_t / q if np.isfinite(q) else float("nan"),
            "one_call_over_qoco_generated": times["one-call"]["median_s"] / q if np.isfinite(q) else float("nan"),
            "margin_abs_diff": diffs,
            "margin_median": float(np.median(base)),
            "notes": notes,
            "generated": builds,
        }
        gen_text = (
            f"QOCO generated {fmt_time(q)}, native/QOCO x{native_t / q:.3g}"
            if np.isfinite(q)
            else notes.get("QOCO generated", "")
        )
        say(f"anchor {label} {question}: native {fmt_time(native_t)}, {gen_text}")
    return out


def fmt_time(t: float) -> str:
    if not np.isfinite(t):
        return "n/a"
    if t < 1e-3:
        return f"{t * 1e6:.1f} us"
    if t < 1.0:
        return f"{t * 1e3:.2f} ms"
    return f"{t:.2f} s"


def run_bench(
    quick: bool = False, config: BenchConfig | None = None, progress: Callable[[str], None] | None = None
) -> dict:
    """Run the benchmark (``quick``: the short set of ``BenchConfig.quick``) and return the
    results as a JSON-ready dict: machine, settings, per-set times and accuracies, targets."""
    cfg = config or (BenchConfig.quick() if quick else BenchConfig.full())
    say = progress or (lambda _msg: None)
    started = time.perf_counter()
    result: dict[str, Any] = {"machine": machine_info(), "config": asdict(cfg), "quick": bool(quick)}
    maxdet = [_bench_maxdet_set(k, m, b, cfg, say) for k, m, b in cfg.sets]
    result["maxdet"] = [asdict(r) for r in maxdet]
    for r in result["maxdet"]:
        base = r["times"]["native"]["median_s"]
        r["ratio_to_native"] = {name: t["median_s"] / base for name, t in r["times"].items()}
    if cfg.margins:
        margin_sets = cfg.margin_sets if cfg.margin_sets is not None else cfg.sets
        result["margins"] = [_bench_margin_set(k, m, b, cfg, say) for k, m, b in margin_sets]
    else:
        result["margins"] = []
    result["anchor"] = [_bench_anchor_set(item, cfg, say) for item in cfg.anchor_sets]
    from .report import evaluate_targets

    result["targets"] = evaluate_targets(result)
    result["seconds"] = time.perf_counter() - started
    return result



def default_output_folder() -> Path:
    """``out/bench`` under the current folder (``--update-results``: ``analysis/results``)."""
    from ..files.outputs import default_output_folder as default

    return default("bench")


def main(
    quick: bool = False,
    as_json: bool = False,
    out: str | None = None,
    update_results: bool = False,
    anchor_cache: str | None = None,
    anchor: bool = True,
) -> int:
    """The ``handgrasp bench`` command: check the output folder, run, write the files, print
    the table (or JSON). ``out``: the folder (default ``out/bench``); ``update_results``: the
    committed ``analysis/results`` of the checkout; ``anchor_cache``: the root of the generated-code
    cache (``anchor.py``); ``anchor=False`` leaves the anchor rows out."""
    import sys
    from dataclasses import replace

    from ..files.outputs import output_folder

    folder = output_folder(out, "bench", update_results)
    say = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
    if anchor_cache is None and anchor:
        result = run_bench(quick, progress=say)
    else:
        cfg = BenchConfig.quick() if quick else BenchConfig.full()
        cfg = replace(cfg, anchor_cache=anchor_cache, anchor_sets=cfg.anchor_sets if anchor else ())
        result = run_bench(quick, config=cfg, progress=say)
    from .report import format_report, jsonable, write_outputs

    paths = write_outputs(result, folder, draw=result["config"]["plot"])
    if as_json:
        print(json.dumps(jsonable(result)))
    else:
        print(format_report(result))
    print("wrote " + ", ".join(str(p) for p in paths), file=sys.stderr)
    return 0
