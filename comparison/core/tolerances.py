"""Every tolerance of the project, in one place, each with its derivation.

Never loosen one to make a test pass: a failing comparison is a finding.
Units: mm, N, N*mm, rad.
"""

# --- Solver convergence (what each solver promises about its own answer) ---------------

# Closure of the position equations (eq. 19, the engines' loop constraints), relative to the size
# of the coordinates: double precision resolves ~2e-16 relative, Newton ends within a few ulp, so
# 1e-14 of the largest coordinate is a closure every solver reaches in one extra iteration, and the
# same for a model written in whole-vehicle coordinates (X ~ -1400 mm) as for one at the axle.
CLOSURE_REL = 1e-14
COORDINATE_SCALE_FLOOR_MM = 1e3   # models are O(1e3) mm even when written around the origin
# The closure at the reference models' scale (1e3 mm): 1e-11 mm.
CLOSURE_MM = CLOSURE_REL * COORDINATE_SCALE_FLOOR_MM


def closure_mm(scale_mm: float) -> float:
    """Closure tolerance (mm) for coordinates of size ``scale_mm`` (the largest |coordinate|)."""
    return CLOSURE_REL * max(COORDINATE_SCALE_FLOOR_MM, float(scale_mm))


# The round-off floor of an engine's closure rows, in ulps of the largest coordinate: a closure row
# is a difference of point positions of O(scale) computed through a chain of a few bodies, so a
# configuration at round-off closes to a few ulps of the scale (MuJoCo's efc_pos measured <= 9 ulps
# on the assets, e.g. 6e-13 mm at 700 mm).  An assembly already there skips its last Newton step:
# it cannot improve on it (Q moved by such a step by ~1e-9 N, as between two assembled starts).
# 16 ulps = 2.3e-12 mm at 1e3 mm, below CLOSURE_MM.
CLOSURE_ROUNDOFF_ULPS = 16


# Unbalanced generalised force conjugate to Z_G.  Each solver's own error in Z_G is
# RESIDUAL_N / K_min, K_min the softest reduced stiffness at an answer (~14 N/mm on the perturbed
# variants of the regression pack, 17 N/mm on the reference): 1e-9 N gives < 7.2e-11 mm, inside
# Z_AGREEMENT_MM below.  It sits 1e3 above the round-off of Q (terms of O(5e3) N at 2e-16, and the
# reduced speeds' O(1e-13) relative error times O(5e3) N).
RESIDUAL_N = 1e-9

# --- Cross-solver agreement (the cross-check) ------------------------------------------

# Z_G between any two solvers: the accuracy floor of double precision on this problem.  Each
# solver's own error is < RESIDUAL_N / K_min (7.2e-11 mm) plus its closure's effect on G
# (CLOSURE_MM = 1e-11 mm), so two solvers differ by < 1.7e-10 mm in the worst case and by ~1e-11 mm
# in practice (quadratic convergence overshoots RESIDUAL_N by decades); a 1 % change of the spring
# rate moves Z_G by ~1 mm, a 0.1 mm hardpoint shift by ~1e-2 mm.
Z_AGREEMENT_MM = 1e-10

# Element forces (N) and torques (N*mm) between any two solvers.  The stiffest element slope is
# the rebound stop beyond d_III, (22000 - 4900)/8 ~ 2100 N/mm, times the solvers' typical Z_G
# agreement (~1e-11 mm) and its motion ratio (~1): ~2e-8 N, inside 1e-7 N.
ELEMENT_FORCE_AGREEMENT_N = 1e-7

# A 6-component bushing's torque components (N*mm) between any two solvers: torques balance
# forces of ELEMENT_FORCE_AGREEMENT_N times lever arms of O(1e3) mm (as BODY_EQUILIBRIUM_NMM).
BUSHING_TORQUE_AGREEMENT_NMM = ELEMENT_FORCE_AGREEMENT_N * COORDINATE_SCALE_FLOOR_MM

# Joint reactions between Pinocchio and MuJoCo multipliers: reactions are O(1e4) N and
# are lever-arm amplified element forces (lever ratios up to ~10), so 1e-3 N.
REACTION_AGREEMENT_N = 1e-3

# Rack force (N) between any two solvers (the force along the rack that holds a steered axle).
# The engines read it off their own reactions (exact at the equilibrium: they agree to ~2e-11 N);
# the analytic solver by virtual work along the rack, a five-point difference over s of its
# position analysis (analytic/steering.py): each of the four solves closes eq. (19) to ~1e-12 mm,
# divided by 12 h = 0.6 mm and weighted by forces of O(5e3) N and coefficients up to 8: ~1e-8 N
# (measured 0.4-4e-9 N on tests/data/steered_2sr1ss for h = 0.02-0.4 mm).  10x that.
RACK_FORCE_AGREEMENT_N = 1e-7

# Equilibrium of each body under reactions, element forces and load (Pinocchio check):
# sums of O(1e4) N terms at ~1e-14 relative round-off -> 1e-10 N; 1e-6 N leaves room for
# the multipliers' own accuracy (KKT residual RESIDUAL_N-scaled).
BODY_EQUILIBRIUM_N = 1e-6
BODY_EQUILIBRIUM_NMM = 1e-6 * 1e3  # moments: forces times lever arms of O(1e3) mm

# --- Paper reproduction --------------------------------------------------------------

# The paper prints Table 2 to 0.1 mm (0.01 mm for the traction case); the reference
# stiffnesses reproduce it within 0.017 mm, so 0.05 mm is the paper's own resolution.
TABLE2_MM = 0.05

# --- Internal consistency checks -------------------------------------------------------

# Reduced speeds (eq. 39) vs. central finite differences with h = 1e-3 mm: truncation
# error ~ h^2 * v''' ~ 1e-6 * O(1e-3 1/mm^2) relative, round-off ~ 1e-13 mm / 1e-3 mm
# = 1e-10: 1e-6 relative is met with margin.
REDUCED_SPEED_FD_REL = 1e-6
FD_STEP_MM = 1e-3

# Virtual-work residual vs. -dPotential/dZ by fourth-order central differences, h = 1e-2 mm.
# Round-off: the potential sums O(1e6) N*mm terms and the positions sit at their round-off floor
# (~1e-13 mm x 4e3 N), so it is noisy at ~1e-9 N*mm; /12h with the stencil's weights -> ~1e-7 N.
# Truncation: h^4 V^(5)/30 ~ 3e-10 N for V^(5) = O(1) N/mm^4 between the stops' breakpoints (the
# 4h window must not straddle one).  Measured at Table 2's braking point: 2e-8 N.
ENERGY_FD_STEP_MM = 1e-2
ENERGY_FD_N = 1e-6

# --- The fast analytic path (analytic/fast.py) -------------------------------------------

# Largest interpolation error of the tabulated position analysis, checked half-way between
# the Chebyshev nodes against the exact analysis: positions in mm and reduced speeds (O(1))
# alike.  Through the stiffest element (~2e3 N/mm) over the softest wheel rate (~17 N/mm),
# i.e. a factor ~1e2, it moves Z_G by < 1e-8 mm: the ``fast`` method's own bound against the exact
# finish (tests/test_fast.py), 100 times above Z_AGREEMENT_MM, which the cross-check applies to the
# exact finishes only (an earlier text said "inside", from when Z_AGREEMENT_MM was looser).
KINEMATIC_TABLE_TOL = 1e-10
FAST_VS_EXACT_MM = 1e2 * KINEMATIC_TABLE_TOL

# Geometric vs carrier load point (tests/test_equilibrium.py) under a vertical load whose
# equilibrium lies delta = 2.8e-3 mm from design (stationary empty, reference model): the two
# points coincide at design and the vertical components of their reduced speeds differ by c*delta,
# c ~ 4.4e-8 per mm (position analysis: 4.8e-7 at delta = 11 mm), so the equilibria differ by
# Fz*c*delta/k = 2620 * 1.2e-10 / 17.9 ~ 1.8e-8 mm.  5x that, rounded up, leaves room for the
# second-order terms.
LOAD_MODES_AT_DESIGN_MM = 1e-7

# --- K&C figures (comparison/kc.py, issue 14) ---------------------------------------------

# Heave figures between two solvers, each in its own unit (deg, deg/mm, mm, unitless rates):
# the bound.  Each solver's points close to CLOSURE_MM and its rates come from its own
# exact velocity analysis, so two correct solvers differ by round-off (~1e-12 in the rates).
KC_HEAVE_AGREEMENT = 1e-9

# The same on a compliant model (bushing6): its kinematics' rates are taken along the balanced
# heave, dp/dz + dp/du du*/dz with du*/dz = -K_uu^-1 K_uz (docs/compliance.md, section 4), so they
# carry the tangent's relative error times |du*/dz|: the analytic solver's tangent is a central
# difference of its exact Q, ~1e-8 relative (docs/analytic-compliance.md, eq. C13), |du*/dz| is
# at most 1.6e-2 on the compliant reference (at full rebound, measured; 2e-2 with margin), and a
# figure can weigh a rate by the coordinate scale (the roll centre: K_z + K_y dK_y/dK_z, K_y ~ 660
# mm): 2 solvers x 1e-8 x 2e-2 x 1e3 mm, beside the rigid bound.
KC_COMPLIANT_TANGENT_REL = 1e-8
KC_COMPLIANT_DU_DZ = 2e-2
KC_HEAVE_AGREEMENT_COMPLIANT = (KC_HEAVE_AGREEMENT
                                + 2.0 * KC_COMPLIANT_TANGENT_REL * KC_COMPLIANT_DU_DZ * COORDINATE_SCALE_FLOOR_MM)

# Rates and compliance between two solvers, relative: the bound.  K is exact in each
# solver (its own equations); the equilibria agree to Z_AGREEMENT_MM, which moves K by
# dK/dz * 1e-6 mm: < 1e-7 relative in the free zone, and the stops' slopes are continuous.
KC_RATE_AGREEMENT_REL = 1e-6

# Heave figures vs. central differences of re-run kinematics with step h.  Truncation
# h^2 f'''/6 ~ 1e-6 * 1e-5 / 6 ~ 2e-12 (f''' ~ 1/L_arm^2); round-off: positions at ~1e-11 mm
# (Newton's last quadratic step takes them to round-off, ~1e-13 x |coordinate|), divided by
# 2h -> 1e-8 per mm.  Measured on the four assets: <= 4e-10.  The roll centre multiplies a
# rate by |Y_K| / (dZ_K/dZ_G) ~ 1e3 mm: 1e-5 mm (measured <= 3.2e-7 mm).
KC_KINEMATIC_FD_STEP_MM = 1e-3
KC_KINEMATIC_FD = 1e-8
KC_ROLL_CENTRE_FD_MM = 1e3 * KC_KINEMATIC_FD

# Rates vs. central differences of re-solved equilibria with a force step dF.  Truncation
# ~ (dF / F_scale)^2, measured <= 8e-8 at dF = 1 N (x100 at 10 N, as dF^2); round-off: each
# equilibrium is within RESIDUAL_N / K_min (< 1e-7 N / 17 N/mm ~ 6e-9 mm even at the older,
# looser RESIDUAL_N), over a difference of 2 dF / 18 N/mm ~ 0.11 mm -> < 1e-7.  1e-6 relative
# leaves a factor 5 over their sum.
KC_FORCE_FD_STEP_N = 1.0
KC_RATE_FD_REL = 1e-6

# Compliance figures (comparison/kc_compliance.py: d toe, d camber, dK, dG per N of a force at K)
# by central differences of re-solved equilibria with a force step h (N) on one component of one
# wheel.  Truncation c h^2 relative (the derivative's curvature in F, the same for every solver),
# measured on seven assets at three loads: c <= 8e-8 / N^2 (reference model: 8e-8 at 1 N, x4 per
# doubling of h), the largest c = 5e-7 / N^2 for three_link_irs' camber at 3524 N (1.25e-7 at
# 0.5 N, 2.1e-6 at 2 N: the h^2 law).  Round-off: each re-solve's Z_G is within RESIDUAL_N / K_min
# ~ 6e-11 mm of its root, over a difference 2 h |dZ_G/dF| (~5e-3 mm at 0.5 N for the lateral force,
# |dZ_G/dF_y| ~ 5e-3 mm/N on the reference) -> ~1e-8; measured 3e-9 at 0.25 N.  h = 0.5 N: <= 1.3e-7
# + 1e-8, 7x inside KC_RATE_FD_REL, which the differences are held to against the implicit form
# (rigid models, each derivative relative to its wheel's largest response).
KC_COMPLIANCE_FD_STEP_N = 0.5
# The couple's step (N*mm) of the same differences (d state / dM, a couple on the carrier): a couple
# M does the work M . w per mm of Z_G, |w| <= ~1e-3 rad/mm on the assets (a wheel turning ~1e-3 rad
# per mm of travel), so 500 N*mm moves Z_G about as much as 0.5 N at K: the same truncation and
# round-off budget as KC_COMPLIANCE_FD_STEP_N, in the same KC_RATE_FD_REL.
KC_COMPLIANCE_FD_STEP_NMM = 500.0

# --- MuJoCo settle mode (time stepping with soft constraints until at rest) ---------------

# A settled state is reported as the static equilibrium only when it is one to the resolution
# the regression pack asks of every answer (its checks' default tol_mm, 1e-6 mm): its wheel-centre
# heights within SETTLE_Z_MM of the same solver's exact (loading-path Newton) answer, and the soft
# constraints' violation within SETTLE_CLOSURE_MM (a closure error moves G by O(1) times itself).
SETTLE_Z_MM = 1e-6
SETTLE_CLOSURE_MM = 1e-6
# The unbalanced reduced force Q at the settled heights (closures met exactly there): SETTLE_Z_MM
# times the stiffest reduced stiffness met on the regression pack (~6e3 N/mm, a stop in contact)
# is 6e-3 N, so 1e-2 N.
SETTLE_RESIDUAL_N = 1e-2

# --- Local sensitivities (comparison/sensitivity.py) ---------------------------------------------

# Implicit derivatives dy/dp against fourth-order central differences of re-solved equilibria, both
# with h = 0.5 mm (hardpoints) or 1e-3 relative (element parameters).  Each side's truncation is
# h^4 f^(5)/30: measured <= 8e-8 relative on the reference model (16x per halving of h, the h^4 law),
# so 1e-6 relative leaves a factor >10.  Entries at the noise level (zero by symmetry, or a torque
# whose arm sits at its design angle) are compared against the differences' noise instead:
# (18 / 12h) x (each re-solve's Z_G error RESIDUAL_N / K_min times |dy/dz|, plus round-off of y).
SENSITIVITY_REL = 1e-6
SENSITIVITY_ROUNDOFF_REL = 1e-12   # round-off of an output evaluated at a given position, relative

# --- External results (comparison/compare.py, parameter_ranking.py, issue 15) -------------------

# The bound: a curve made by moving one hardpoint must be explained by that coordinate to
# at least 95 % (explained share = 1 - ||dZ - alpha S||^2 / ||dZ||^2).
COMPARE_EXPLAINED_MIN_PERCENT = 95.0

# The implied change alpha against the true change a of one hardpoint coordinate.  The ranking is
# linear in p, the equilibrium is not: Z(p + a) - Z(p) = a S + a^2 S'/2 + ..., so the least-squares
# alpha = a (1 + a (S.S')/(2 S.S)), a relative bias of order a / L for kinematic functions that vary
# on the arms' scale L ~ 250 mm: 0.8 % at a = 2 mm.  Measured (M1 z +-2 mm, reference model,
# 15 points 0-5000 N): +0.13 % and -0.11 %, antisymmetric in a as the a^2 term says.  The
# sensitivities' own error (central differences at h = 0.05 mm, ~1e-7 relative) is negligible.
COMPARE_HARDPOINT_ALPHA_REL = 1e-2

# The same for a stiffness changed by the fraction r = dk/k: Z_G depends on k through the spring's
# share of the wheel rate, Z(k + dk) - Z(k) = dZ/dk dk (1 - r + r^2 ...) (a 1/k law), so the bias is
# about r relative.  Measured at r = +-2 %: -1.9 % and +2.0 %.  Twice r.
COMPARE_STIFFNESS_ALPHA_PER_REL_CHANGE = 2.0

# After one Gauss-Newton step on the re-solved variant (comparison.parameter_ranking.refine_ranking) the
# bias of alpha is squared: (1e-2)^2 relative.  Measured (M1 z +2 mm): 1.99999 mm, 5e-6 relative.
COMPARE_REFINED_ALPHA_REL = COMPARE_HARDPOINT_ALPHA_REL ** 2

# --- Compiled kernels against the reference implementation (tests/test_kernels.py) --------------

# The numba kernels (analytic/kernels) solve the same equations as the readable reference with other
# operation orders, and numba compiles them for the host CPU (vector width, FMA, libm), while the
# reference runs through numpy's BLAS for that CPU.  Neither answer is "the" root: each implementation
# stops where its own rows of eq. (19) are at round-off, i.e. somewhere in a ball of radius
# r = |C J^-1| * gamma_n * sum|terms| about the exact root (J the Jacobian of eq. 19, C the map onto the
# reported columns, gamma_n ~ n u the worst-case rounding of an n-term row in ANY order, with or without
# FMA: FMA and reordering only move the answer inside that ball).  So two implementations differ by at
# most the ball's diameter 2r, on every CPU.
#
# r is estimated where it is measured best, by the reference itself: its round-off spread, how far
# SPREAD_STEPS further Newton steps of its own eq. (19) at round-off move any column (a sample of the
# ball, so an underestimate of r).  Measured 2026-12-22 on all 7 assets + the spherical-carrier SR-arm
# variant, 41 heights per side, on the host (AMD EPYC, FMA + AVX2) and with NUMBA_CPU_NAME=generic
# (identical to the last bit): kernel-vs-reference |diff| / spread <= 1.5 (three_link_irs at 15 heights,
# 1.364e-12 / 9.09e-13 mm; the SR-arm variant 1.30e-11 / 1.22e-11, its Jacobian near a dead point).
# The factor: 2 (the diameter) x 5 (the spread of three samples against the ball's radius, and CPUs
# with AVX-512 or another libm) = 10, which is also ~7x the worst ratio seen.
KERNEL_SPREAD_FACTOR = 10.0

# Where the spread is at its floor (well-conditioned chains: every step lands on the same float) the
# floor is the columns' own ulp: coordinates up to 2048 mm (whole-vehicle frames included) have
# ulp = 2**-42 mm = 2.3e-13 mm; measured worst on both CPUs: 3.52e-13 mm = 1.5 ulp (multilink_rear;
# 2.27e-13 = 1 ulp on the reference model, fivelink_rear, mcpherson_rear, semi_trailing_arm).  Two
# answers 1 ulp each side of the root differ by 2 ulp; x KERNEL_SPREAD_FACTOR: 20 ulp = 4.5e-12 mm,
# still 20x inside Z_AGREEMENT_MM (the cross-check), so a real kernel fault (>= 1e-9 mm) is caught.
KERNEL_FLOOR_ULPS = 2.0
KERNEL_AGREEMENT_MM = KERNEL_SPREAD_FACTOR * KERNEL_FLOOR_ULPS * 2.0 ** -42


def kernel_agreement_mm(spread_mm: float = 0.0) -> float:
    """The kernel-vs-reference bound (mm): the floor KERNEL_AGREEMENT_MM, or KERNEL_SPREAD_FACTOR
    times the reference's own measured round-off spread ``spread_mm`` where that is larger."""
    return max(KERNEL_AGREEMENT_MM, KERNEL_SPREAD_FACTOR * float(spread_mm))

# eq. (13) itself, relative to the largest term: terms of O(5e3) N summed in another order differ by
# a few ulp (2e-16 relative each).
KERNEL_RESIDUAL_REL = 1e-13

# --- Compliant chains: the bushings' internal balance (issue 22) ----------------------------
# The MuJoCo solver's Newton on the bushings' deflections u at a fixed Z_G stops once a step is
# below INTERNAL_STEP_MM (mm for translations, rad for rotations), that step taken: the error left
# is the next step, contracted from it (measured <= 2.6e-14 on the compliant reference's loading
# paths), so a 7e4 N/mm bushing carries < 7e-8 N of error even uncontracted (inside
# ELEMENT_FORCE_AGREEMENT_N), and Q_z, corrected by that next step to first order, O(K du^2).
# Exact Newton steps that stop contracting below INTERNAL_ROUNDOFF_MM are at the round-off floor
# of the configuration (1e-14 relative of O(1e3) mm coordinates over O(1e2) mm levers, ~1e-13 rad)
# and end the iteration too.
INTERNAL_STEP_MM = 1e-12
INTERNAL_ROUNDOFF_MM = 1e-10
