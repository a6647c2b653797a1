"""Every tolerance, step fraction and iteration limit of the native backend, in one place.

The NumPy code and the numba kernels (``kernels.py``, ``barrier_kernels.py``,
``linalg_kernels.py``) import them from here; numba freezes module-level numbers into the
compiled code, so both implementations run with the same values.
"""

from __future__ import annotations

from ...core.results import VERIFY_TOL

# ---------------------------------------------------------------- barrier methods (phase I, paths)
#: Relative accuracy of margins and capacities (duality gap / scale).
GAP_TOL = 1e-10
#: Gap (scaled) at which a well-centered point still answers when centering at a larger tau
#: fails for lack of floating-point precision.
GAP_FALLBACK = 1e-8
#: Newton decrement ``lambda^2 / 2`` at which an intermediate centering of a path stops.
LOOSE_NEWTON_TOL = 1e-4
#: Centerings within this factor of the final gap use the tight tolerance.
CENTERING_SLACK = 1e3
#: Newton decrement ``lambda^2 / 2`` at which a centering stops.
NEWTON_TOL = 1e-13
#: Weight of the pull ``sum_j (s_j - t)`` in phase I and the capacity (scaled units). Small:
#: a strong pull bends the central path into a long valley where Newton crawls (seen with
#: existence margins that need large internal forces).
PULL = 1e-3
#: Scaled magnitude past which a problem is declared unbounded.
UNBOUNDED_LIMIT = 1e9
#: Newton steps per centering (``NativeSolver(max_iter=...)``).
NEWTON_MAX_ITER = 100
#: Outer (tau) steps of a path.
PATH_MAX_OUTER = 60
#: Factor by which tau grows between centerings of phase I.
PATH_MU = 10.0
#: Relative diagonal regularization of a centering's Newton matrix.
HESSIAN_REGULARIZATION = 1e-14
#: A centering also stops where the decrease is below this precision of ``f``.
VALUE_PRECISION = 1e-14
#: Fraction of the step to the boundary that a centering's Newton step may take.
BARRIER_STEP_FRACTION = 0.99
#: Newton decrement above which a damped centering takes ``1 / (1 + lambda)``.
DAMPING_THRESHOLD = 0.25
#: Armijo sufficient decrease, its slack relative to ``|f|`` and the number of halvings.
ARMIJO = 0.01
ARMIJO_SLACK = 1e-15
LINE_SEARCH_STEPS = 60
#: A centering stuck at precision counts as converged below this ``lambda^2 / 2``.
STALL_DECREMENT = 1e-6

#: Tolerance (relative) at which the certificate searches stop: a certificate that verifies at it.
CERTIFICATE_TOL = 1e-9
#: Tolerance at which a certificate must verify for the native backend to answer "infeasible":
#: the one of ``Certificate.verify`` (``results.VERIFY_TOL``); a "no" whose certificate does not
#: verify is ``unverified``.
CERTIFICATE_ACCEPT_TOL = VERIFY_TOL

# ---------------------------------------------------------------- primal-dual MAXDET (maxdet.py)
#: Run outcome codes.
CONVERGED, MAX_ITER, DIVERGED, NUMERICAL = 0, 1, 2, 3
#: Relative KKT residual (equilibrium, bounds, stationarity) at which a run stops.
RESIDUAL_TOL = 1e-10
#: Mean complementarity ``s.z / n_rows`` (scaled objective units) at which a run stops.
MU_TOL = 1e-12
#: Iteration limit of one run.
MAX_ITERATIONS = 80
#: Fraction of the step to the boundary that is taken.
STEP_FRACTION = 0.99
#: The primal-dual margin method (``pd_kernels``) gives up below this step length.
PD_MIN_STEP = 1e-12
#: Iterative refinement steps of each primal-dual Newton solve.
PD_REFINEMENT_STEPS = 2
#: ... ending once the residual of the step's dual equation is below this, relative to
#: ``1 + max |c|`` (a thousandth of the stopping tolerance ``PD_FEASIBILITY_TOL``).
PD_REFINEMENT_TOL = 1e-12
#: A primal-dual run that stalls keeps its best iterate when its gap and residuals are within
#: this factor of their tolerances. A margin's answer is not that iterate but the path's central
#: point, which the polish reaches from it by Newton steps and checks (its decrement): the
#: iterate only has to be near enough for a few steps. Near the optimum the normal equations
#: can lose the dual residual to 1e-8 while the gap is 1e-13, and a factor 10 sent such runs
#: to the barrier path (35-40 iterations) for the same answer.
PD_ACCEPT_FACTOR = 1000.0
#: Relative residuals of a converged primal-dual run (ECOS's feastol).
PD_FEASIBILITY_TOL = 1e-9
#: ... and it ends after this many iterations without a better iterate.
PD_STALL = 3
#: Scaled magnitude past which a run is declared diverging (unbounded or infeasible).
DIVERGENCE = 1e9
#: Start modes: on the cones' axes; from a given ``x``; from a whole previous state.
COLD, WARM_X, WARM_STATE = 0, 1, 2
#: Slacks and duals of a whole-state warm start are lifted to at least this (scaled units).
WARM_FLOOR = 1e-8
#: Slacks of a start are at least this (scaled units).
SLACK_FLOOR = 1e-2
#: A warm ``x`` is used only with every cone margin above this times ``|x|``.
INSIDE_RTOL = 1e-9
#: The centering parameter floor ``sigma mu >= CENTERING_FLOOR * MU_TOL``.
CENTERING_FLOOR = 0.1

# ---------------------------------------------------------------- linear algebra
#: First diagonal shift (relative to the mean diagonal) of a failed factorization, its growth
#: factor and the number of tries.
SHIFT = 1e-13
SHIFT_GROWTH = 100.0
SHIFT_TRIES = 8
#: From this many force components on, the force-closure margin is solved on the contact forces
#: by blocks per contact (``block_kernels``: an iteration linear in the contacts) instead of on
#: the null space (``pd_kernels``: cubic). Where the two cost the same on this machine: 10
#: pcwf contacts, 8 soft ones.
BLOCK_MIN_COMPONENTS = 30
#: Below this many problems the batch kernels run serially: waking worker threads costs more
#: than it saves (and on a loaded machine a woken thread may wait a whole time slice).
PARALLEL_MIN = 64


def run_in_parallel(batch_size: int) -> bool:
    """Whether a batch of ``batch_size`` problems runs on numba's parallel kernels: from
    ``PARALLEL_MIN`` problems, and only with more than one numba thread (a sweep's worker has
    one: loading the parallel kernels costs it half a second for nothing)."""
    if batch_size < PARALLEL_MIN:
        return False
    from numba import config

    return int(config.NUMBA_NUM_THREADS) > 1
