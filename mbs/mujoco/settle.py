"""Settle mode of the MuJoCo solver: MuJoCo's own time stepping, with its soft constraints
(``solref``, ``solimp``), a damper on each spring and light damping on every dof, run from the
exact equilibrium (the loading-path answer of the same solver) until it is at rest.

The settled state is MuJoCo's dynamic model at rest, not the exact static equilibrium: soft
constraints stretch under load (with MuJoCo's default ``solref`` the wheel centre ends ~8 mm off).
So a settle is reported as converged only when it *is* the static equilibrium to the tolerances it
reports in ``extra["settle"]["tolerances"]`` (comparison.core.tolerances SETTLE_*):

* at rest (wheel centres slower than ``rest_velocity_mm_s``) within the duration, no MuJoCo warning;
* its heights within SETTLE_Z_MM of the exact answer;
* the unbalanced reduced force Q at its heights (closures met exactly there) below SETTLE_RESIDUAL_N;
* the soft constraints' violation below SETTLE_CLOSURE_MM.

Otherwise a ConvergenceError carrying the settled result (status NOT_CONVERGED) and the numbers.
The defaults are stiff enough to meet them; MuJoCo's defaults (solref 0.02 1, timestep 2e-3) do not.
Units: mm, N, s (the MJCF's masses are in t, so N*s/mm dampers).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass

import mujoco
import numpy as np

from comparison.core.errors import ConvergenceError
from comparison.core.model import SIDES
from comparison.core.result import EquilibriumResult, Status
from comparison.core.tolerances import SETTLE_CLOSURE_MM, SETTLE_RESIDUAL_N, SETTLE_Z_MM

from .eval import MujocoEngine
from .model import compile_mjcf


@dataclass(frozen=True)
class SettleOptions:
    """Settings of a settle (make_solver / solve options ``settle_*``, CLI ``--settle-*``).

    Defaults: a near-hard constraint (timeconst 5e-5 s = 2 steps, impedance 0.9999, MuJoCo's
    largest) at 2.5e-5 s steps.  The soft violation at rest scales with timeconst^2: measured
    7e-8 mm under the stationary load on the reference model and 2.2e-7 mm under skidding on a
    perturbed variant (1.1e-6 and 4.4e-6 mm at timeconst 2e-4 s), inside SETTLE_Z_MM, in ~0.1-0.3 s."""

    timestep_s: float = 2.5e-5
    solref: tuple[float, float] = (5e-5, 1.0)
    solimp: tuple[float, float, float, float, float] = (0.9999, 0.9999, 0.001, 0.5, 2.0)
    duration_s: float = 2.0                   # the longest simulated time before giving up
    spring_damping_ns_per_mm: float = 2.0     # damper on each spring line (a shock absorber)
    joint_damping_nmm_s_per_rad: float = 1e3  # light damping on every rotational dof, for the inner modes
    # the same light damping on translational dofs (strut slide, free carrier): 1e3 N*mm*s/rad over
    # a lever arm of ~300 mm is ~1e-2 N*s/mm
    translation_damping_ns_per_mm: float = 1e-2
    rest_velocity_mm_s: float = 1e-6          # at rest: wheel centres slower than this

    @staticmethod
    def make(**kw) -> SettleOptions:
        """Options from keyword values (None = default), checked; solimp may be 3 or 5 values."""
        kw = {k: v for k, v in kw.items() if v is not None}
        if "solref" in kw:
            if len(kw["solref"]) != 2:
                raise ValueError(f"settle solref needs 2 values (timeconst s, dampratio), got {list(kw['solref'])}")
            kw["solref"] = tuple(float(v) for v in kw["solref"])
        if "solimp" in kw:
            if len(kw["solimp"]) not in (3, 5):
                raise ValueError(f"settle solimp needs 3 or 5 values, got {list(kw['solimp'])}")
            kw["solimp"] = tuple(float(v) for v in (list(kw["solimp"]) + [0.5, 2.0])[:5])
        for k in ("timestep_s", "duration_s"):
            if k in kw and not float(kw[k]) > 0:
                raise ValueError(f"settle {k} must be > 0, got {kw[k]}")
        return SettleOptions(**kw)


class Settler:
    """Compiles the settle model of one engine per option set and runs it."""

    def __init__(self, eng: MujocoEngine):
        self.eng = eng
        self._models: dict[SettleOptions, mujoco.MjModel] = {}

    def _model(self, o: SettleOptions):
        if o not in self._models:
            eng = self.eng
            m = compile_mjcf(eng.build, eng.model.name)
            m.opt.timestep = o.timestep_s
            m.opt.integrator = mujoco.mjtIntegrator.mjINT_IMPLICITFAST
            m.eq_solref[:] = o.solref
            m.eq_solimp[:] = o.solimp
            m.dof_damping[:] = o.joint_damping_nmm_s_per_rad
            m.dof_damping[_translational_dofs(m)] = o.translation_damping_ns_per_mm
            springs = {e.name for e in eng.model.elements if e.type == "spring"}
            for key, tendons in eng.build.line_tendons.items():
                if key.rsplit("_", 1)[0] in springs:
                    m.tendon_damping[eng.ten[tendons[0]]] = o.spring_damping_ns_per_mm
            self._models[o] = m
        return self._models[o]

    def run(self, o: SettleOptions, exact: EquilibriumResult, q_exact: np.ndarray, loads,
            make_result, residual_at) -> EquilibriumResult:
        """Settle from the exact answer ``exact`` (configuration ``q_exact``).  ``make_result(d,
        lam, residual_n, closure_mm, converged, status, steps, dt, extra)`` builds the result from
        the settled data; ``residual_at(z)`` is the reduced force Q at heights z."""
        t0 = time.perf_counter()
        eng = self.eng
        m = self._model(o)
        d = mujoco.MjData(m)
        d.qpos[:] = q_exact
        d.qvel[:] = 0.0
        max_steps = int(math.ceil(o.duration_s / m.opt.timestep))
        check_every = max(1, int(round(0.01 / m.opt.timestep)))
        jac = np.zeros((3, m.nv))
        at_rest, steps, vz = False, 0, math.inf
        while steps < max_steps:
            mujoco.mj_step1(m, d)
            d.qfrc_applied[:] = eng.load_qfrc(loads, d, m)
            mujoco.mj_step2(m, d)
            steps += 1
            if steps % check_every == 0 or steps == max_steps:
                if not np.all(np.isfinite(d.qpos)) or any(w.number > 0 for w in d.warning):
                    break
                vz = 0.0
                for s in SIDES:
                    mujoco.mj_jacSite(m, d, jac, None, eng.g_site[s])
                    vz = max(vz, float(np.linalg.norm(jac @ d.qvel)))
                if vz < o.rest_velocity_mm_s:
                    at_rest = True
                    break
        warnings = {mujoco.mjtWarning(i).name: int(d.warning[i].number)
                    for i in range(len(d.warning)) if d.warning[i].number > 0}
        # the resting configuration with MuJoCo's soft-constraint forces
        mujoco.mj_forward(m, d)
        z = eng.z_now(d)
        finite = bool(np.all(np.isfinite(z)))
        soft_mm = float(np.max(np.abs(d.efc_pos[: d.nefc]))) if finite else math.inf
        deviation = (z - exact.z) if finite else np.full(2, math.inf)
        try:
            q_res = float(np.max(np.abs(residual_at(z)))) if finite else math.inf
        except Exception as exc:   # noqa: BLE001  (the settled heights may not assemble)
            q_res, q_err = math.inf, f"{type(exc).__name__}: {exc}"
        else:
            q_err = ""
        tol = {"z_mm": SETTLE_Z_MM, "residual_n": SETTLE_RESIDUAL_N, "closure_mm": SETTLE_CLOSURE_MM,
               "rest_velocity_mm_s": o.rest_velocity_mm_s}
        dev = float(np.max(np.abs(deviation)))
        failed = []
        if not at_rest:
            failed.append(f"not at rest after {steps * m.opt.timestep:.4g} s (wheel-centre speed {vz:.3g} mm/s)")
        if warnings:
            failed.append(f"MuJoCo warnings {warnings}")
        if not dev <= SETTLE_Z_MM:
            failed.append(f"rests {dev:.3g} mm from the exact equilibrium (tolerance {SETTLE_Z_MM:g} mm)")
        if not q_res <= SETTLE_RESIDUAL_N:
            failed.append(f"unbalanced force {q_res:.3g} N at the settled heights (tolerance {SETTLE_RESIDUAL_N:g} N)"
                          + (f" ({q_err})" if q_err else ""))
        if not soft_mm <= SETTLE_CLOSURE_MM:
            failed.append(f"soft constraints violated by {soft_mm:.3g} mm (tolerance {SETTLE_CLOSURE_MM:g} mm)")
        converged = not failed
        info = {
            **{k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(o).items()},
            "max_time_s": o.duration_s, "integrator": "implicitfast", "start": "exact equilibrium (loading path)",
            "steps": steps, "simulated_time_s": steps * m.opt.timestep, "at_rest": at_rest,
            "rest_velocity_tol_mm_s": o.rest_velocity_mm_s, "warnings": warnings,
            "newton_z_mm": exact.z.tolist(), "deviation_z_mm": deviation.tolist(), "max_deviation_mm": dev,
            "residual_n": q_res, "soft_constraint_error_mm": soft_mm, "tolerances": tol,
            "converged": converged, "failed": failed,
            "newton_elements": {k: v.force for k, v in exact.elements.items()},
        }
        status = Status.of(True, exact.stable) if converged else Status.NOT_CONVERGED
        res = make_result(d, d.efc_force[: d.nefc].copy(), q_res, soft_mm, converged, status, steps,
                          time.perf_counter() - t0, {"settle": info})
        res.message = ("settled at rest within its tolerances of the exact equilibrium" if converged
                       else "settle is not the static equilibrium: " + "; ".join(failed))
        if not converged:
            raise ConvergenceError(
                f"MuJoCo settle (timestep {o.timestep_s} s, solref {list(o.solref)}, solimp {list(o.solimp)}, "
                f"duration {o.duration_s} s) under loads {res.loads_n}: " + "; ".join(failed), res)
        return res


def _translational_dofs(m) -> np.ndarray:
    """Indices of the dofs that translate: slide joints and the first three of a free joint."""
    out = []
    for j in range(m.njnt):
        t, a = int(m.jnt_type[j]), int(m.jnt_dofadr[j])
        if t == int(mujoco.mjtJoint.mjJNT_SLIDE):
            out.append(a)
        elif t == int(mujoco.mjtJoint.mjJNT_FREE):
            out += [a, a + 1, a + 2]
    return np.array(out, dtype=int)
