r"""Which equilibrium is *the* answer to a load case: the loading-path rule.

Mirrored by: analytic/kernels/_path.py (overdamped_flow, _flow_step, _corrector,
_newton_polish, the continuation's regular case -> flow, _flow_step, _corrector, polish,
rule_path), analytic/kernels/_finish.finish (local_newton) and mbs/path_kernel.py (the
continuation's regular case and its stop's _newton_polish on either engine's tables -> path).

Problem
-------
A perturbed suspension can have several equilibria under one load F, and its load path can fold.
The answer, whatever was solved before, is the equilibrium reached by loading the suspension
quasi-statically from zero load:

1. the zero-load equilibrium z_0: the end of the overdamped flow of the reduced potential under
   zero load, started at the design position,

       dz/dt = Q(z; 0),                                                          (P1)

   where Q = (Q_s, Q_d) are the reduced generalised forces conjugate to z = (Z_Gs, Z_Gd)
   (the virtual-work residuals F1, F2 of eq. 13 in the analytic solver) and the metric is the
   identity;
2. continuation along lambda*F, lambda from 0 to 1, on the branch of stable equilibria

       Q(z(lambda); lambda) = 0,   K = -dQ/dz positive definite;                 (P2)

3. at a fold lambda_f (the branch ends: K stops being positive definite, dz/dlambda grows
   without bound) the suspension snaps: the overdamped flow (P1) at that load, from the fold
   point, to the next stable equilibrium; the continuation goes on from there.  Each fold is
   reported in ``snap_through`` (its lambda, the fold heights and where the snap lands).

If the mechanism does not assemble where (P1) goes under zero load, no load case has an answer:
:class:`~comparison.core.errors.ModelError` naming the height where assembly ends.  If the path
reaches the end of assembly under load, the load is refused with
:class:`~comparison.core.errors.TravelRangeError`.  A solve with an explicit start z0 is a local
Newton from z0 (:func:`local_newton`); it reports the stability of what it finds.

This module is numerics only (like scipy.optimize): every solver hands it its *own* Q and K
through a callback ``reduced(z, lam) -> ReducedState`` (the solver evaluates its own kinematics,
constraints and element laws under lam * F), so the rule is shared while the physics is not.
Its oracle is independent of the cross-check: closed-form folds (tests/test_loading_path.py) and
the answers of the regression pack (tests/test_regressions.py), computed independently.

The flow is integrated by linearly implicit Euler steps, dz = (I/h + K)^{-1} Q, with h the
largest time step that keeps the step within ``FLOW_STEP_MM`` (a trajectory-faithful step where K
is indefinite, near saddles, where the choice of basin is made) and 1/h + min eig K > 0 (a
descent step of the potential).  Once K is positive definite and the Newton step is short, Newton
finishes.  Units: mm, N, N/mm.

Where a solver's reduced problem is separable (no element couples the wheels), a path that leaves
the travel is refused at once when one evaluation at the face it crossed proves it cannot come
back (comparison/core/path_refusal.py), instead of walking to the end of assembly.

The rule in modules of one role each, all re-exported here (the public names of this module):
path_params (parameters), path_newton (counter, 2x2 numerics, Newton, corrector, local Newton),
path_flow (P1), path_branch (tangent and branch tests), path_continuation (P2), path_refusal
(the travel certificate), path_rays (load cases on one ray).
"""

from __future__ import annotations

from .errors import AssemblyError, ConvergenceError, ModelError, TravelRangeError  # noqa: F401
from .path_branch import _kink_fold, _kink_step, _mid_start, _same_branch, _tangent  # noqa: F401
from .path_continuation import _at_stop, _continuation, loading_path, loading_path_stops  # noqa: F401
from .path_flow import _flow_step, overdamped_flow, zero_load_equilibrium  # noqa: F401
from .path_newton import (  # noqa: F401
    PathResult,
    _corrector,
    _Counter,
    _dot,
    _newton_polish,
    _norm,
    _positive_definite,
    _solve,
    _try,
    backtrack,
    eigenvalues,
    local_newton,
)
from .path_params import *  # noqa: F401,F403  (every parameter, under its name)
from .path_params import Reduced  # noqa: F401
from .path_rays import load_rays, paths_on_rays  # noqa: F401
from .path_refusal import MAX_EXIT_CHECKS, ExitCheck, SeparableTravel  # noqa: F401
from .protocol import ReducedState  # noqa: F401
