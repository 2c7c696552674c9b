"""The loading-path rule's parameters (comparison/core/loading_path.py): step lengths, test thresholds
and bounds, each with why it has its value.  Units mm, N, N/mm.  The compiled mirror
(analytic/kernels/_path.py) reads the same names."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from .protocol import ReducedState

Reduced = Callable[[np.ndarray, float], ReducedState]

# Flow (P1): the longest step where K is indefinite and where it is positive definite (mm).
FLOW_STEP_MM = 0.25
FLOW_STEP_CONVEX_MM = 2.0
# Newton takes over from the flow once K is positive definite and its step is this short (mm).
NEWTON_HANDOVER_MM = 1.0
MAX_FLOW_STEPS = 5000
# Continuation (P2): the longest change of z per accepted step (mm): resolves the branch's shape,
# so a fold is not stepped over onto another stable branch.
MAX_PATH_STEP_MM = 10.0
MIN_LAMBDA_STEP = 1e-9
MAX_CORRECTOR_ITERATIONS = 12
# Residual of intermediate points on the path (N): the path only has to stay on its branch.
PATH_RESIDUAL_N = 1e-6
# ... or, on a stiff stretch (K positive definite), the point's Newton step is this short (mm):
# the point is then that close to the branch, far below every branch test (PREDICTOR_SLACK_MM,
# SNAP_MIN_MM), and the answer itself is polished to ``tol_n`` at lam = 1.  Measured in z, not
# in Q, so that near a fold (K -> 0) the test tightens by itself.  Saves the third evaluation of
# most load steps (after one Newton step |Q| ~ 1e-5 N, 1e-6 mm at 18 N/mm).
PATH_STEP_TOL_MM = 1e-5
# A fold: the continuation cannot advance and the smallest eigenvalue of K at the last point is
# below this fraction of the largest eigenvalue met on the path (at a fold it tends to 0 like
# sqrt(lambda_f - lambda): ~1e-4 of the path's stiffness once the step is down to MIN_LAMBDA_STEP).
FOLD_EIGENVALUE_RATIO = 1e-3
# Folds that turn out not to be (the flow settles within SNAP_MIN_MM) before the path gives up.
MAX_FALSE_FOLDS = 3
# A corrector landing this far (mm) from its prediction, beyond half the predicted step, is on
# another branch; below it the predictor's own error at a stop's kink is tolerated.
PREDICTOR_SLACK_MM = 0.05
# A snap shorter than this (mm) is the flow settling on the branch it left, not a snap-through.
SNAP_MIN_MM = 1e-2
# Assembly edges are located to this resolution (mm).
EDGE_RESOLUTION_MM = 1e-6
# The load step after an accepted step, from the corrector's work (standard continuation practice):
# the predictor's error |z - z_predicted| relative to the predicted step |z_predicted - z_last|.
# Below STEP_GROW_BELOW the predictor is good far beyond this step: grow it by STEP_GROW (the cap
# MAX_PATH_STEP_MM still bounds the change of z); above STEP_SHRINK_ABOVE the corrector had to
# travel a large part of the step: shrink it by STEP_SHRINK; in between keep it.
STEP_GROW_BELOW = 0.1
STEP_GROW = 2.0
STEP_GROW_FAST_BELOW = 0.01     # ... and below this (a near-straight stretch) by STEP_GROW_FAST
STEP_GROW_FAST = 4.0
STEP_SHRINK_ABOVE = 0.5
STEP_SHRINK = 0.5
# A refused step (the corrector failed or landed off the branch) is retried with the load step
# times this.  Halving saved a few more evaluations on the assets but walks onto a kink fold's far
# side (a point within PATH_STEP_TOL_MM of the stable piece extrapolated past the kink), moving
# the snap's lambda by ~4e-6 in the closed-form kink test: a quarter, as before.
REFUSED_STEP = 0.25
# ... unless the refused step crossed a stop's kink that the tangents locate (_kink_step): the next
# step then ends this fraction of the rest of the refused step past the kink (just past it: the
# chord then stays close to the branch, and the step after starts on the new piece).
KINK_PAST = 0.05
KINK_RETRIES = 3                # ... at most this many times from one point (then REFUSED_STEP only)
# Every solve ends, converged or refused, within this many evaluations of the reduced problem per
# path (one counter: the zero-load flow, or one continuation with its snaps; each stop's polish has
# its own).  Measured (tests/test_loading_path.py::test_every_regression_solve_stays_under_the_bound):
# the regression pack's costliest solve takes 2442 (a refusal: its snap flows ~300 mm at FLOW_STEP_MM
# towards the end of assembly, 1-2 evaluations a step), its answers <= 1015, a 101-point ray sweep of
# the reference ~220.  A flow over a whole travel S costs ~2 S / FLOW_STEP_MM (1600 for S = 200 mm),
# the continuation a few evaluations per accepted step of <= MAX_PATH_STEP_MM.  8x the pack's worst,
# 20000, leaves room for a flow over 2500 mm of heights, while a path that loops (a snap landing back
# on its branch before the fold, again and again) ends in seconds instead of never.
MAX_RULE_EVALUATIONS = 20_000

# Backtracking halvings of the Newton step: the polish (and local_newton) takes up to 40 (a stop's
# kink may need a short step); the corrector 8 (a predictor that needs more is off its branch).
POLISH_HALVINGS = 40
CORRECTOR_HALVINGS = 8

# A branch that ends stiffer than this many times the zero-load state's largest stiffness ends at a
# dead point of the linkage (the reduced speeds vanish: Z_G cannot move further, K -> infinity),
# which is where the mechanism stops assembling, whatever a solver's assembly tolerance still
# accepts there.  Real suspensions' rates vary by < 1e3 over the travel (stops included: from
# ~10 to ~2100 N/mm on the reference), so 1e6 is far from any branch that still moves.
LOCK_STIFFNESS_RATIO = 1e6

# How far past a stiff branch's end the driver looks for a kink fold (mm): a stop or a table knot
# where the branch's stiffness jumps from positive to indefinite, so that the eigenvalue never
# passes through zero smoothly (a fold at a kink).  Of the order of the continuation's resolution.
KINK_PROBE_MM = (1e-3, 1e-2)

# Loads whose unit directions differ by no more than this are one ray (round-off of exact multiples).
RAY_DIRECTION_TOL = 1e-13
