"""A study's columns: the outputs per load case, the cross-check's, and the Parquet schema.

A new output is one entry of :data:`OUTPUTS` (its columns of one load case, its values at one
equilibrium) and its name in spec.OUTPUTS.
"""

from __future__ import annotations

import pyarrow as pa

from comparison.core.model import SuspensionModel

from .spec import StudySpec


def element_keys(model: SuspensionModel) -> list[tuple[str, str]]:
    """(result key, unit) of every element, in model order."""
    out = []
    for e in model.elements:
        unit = "nmm" if e.type in ("bushing", "anti_roll_bar") else "n"
        if e.per_side:
            out += [(f"{e.name}_left", unit), (f"{e.name}_right", unit)]
        else:
            out.append((e.name, unit))
    return out


# K&C figures per load case (comparison.kc.rates_at at each fast equilibrium: the solver's own K
# and rates), the scalar ones; camber and toe at the equilibrium come from the result itself.
KC_KEYS = ("camber_deg", "camber_deg_right", "toe_deg", "toe_deg_right", "wheel_rate_n_per_mm",
           "wheel_rate_n_per_mm_right", "single_wheel_rate_n_per_mm", "single_wheel_rate_n_per_mm_right",
           "roll_stiffness_nm_per_deg", "roll_camber_deg_per_deg", "roll_steer_deg_per_deg")


def _z_g_columns(model, case):
    return [f"z_gs_mm:{case}", f"z_gd_mm:{case}"]


def _z_g_values(ctx, solver, name, r):
    return {f"z_gs_mm:{name}": r.z_gs_mm, f"z_gd_mm:{name}": r.z_gd_mm}


def _force_columns(model, case):
    return [f"{'torque_nmm' if unit == 'nmm' else 'force_n'}:{key}:{case}" for key, unit in element_keys(model)]


def _force_values(ctx, solver, name, r):
    return {f"{'torque_nmm' if unit == 'nmm' else 'force_n'}:{key}:{name}": r.elements[key].force
            for key, unit in ctx.elements}


def _kc_columns(model, case):
    return [f"kc:{k}:{case}" for k in KC_KEYS]


def _kc_values(ctx, solver, name, r):
    from comparison import kc

    fig = kc.rates_at(solver, r.z_gs_mm, r.z_gd_mm, r.loads_n["left"], r.loads_n["right"])
    fig |= {"camber_deg": r.left.camber_deg, "camber_deg_right": r.right.camber_deg,
            "toe_deg": r.left.toe_deg, "toe_deg_right": r.right.toe_deg}
    return {f"kc:{k}:{name}": float(fig[k]) for k in KC_KEYS}


# The outputs a study can ask for: name -> (columns of one load case, values at one equilibrium).
# A new output is one entry here (and its name in spec.OUTPUTS).
OUTPUTS = {
    "z_g": (_z_g_columns, _z_g_values),
    "element_forces": (_force_columns, _force_values),
    "kc": (_kc_columns, _kc_values),
}


def output_columns(model: SuspensionModel, spec: StudySpec) -> list[str]:
    """The output columns, in a fixed order: per load case ``z_gs_mm:<case>``, ``z_gd_mm:<case>``,
    ``force_n:<element>:<case>`` (line elements) or ``torque_nmm:<element>:<case>``, ``kc:<figure>:<case>``."""
    return [c for case in spec.load_cases for o in spec.outputs for c in OUTPUTS[o][0](model, case.name)]


XC_COLUMNS = ("xc_max_dz_mm", "xc_max_delement", "xc_fast_vs_exact_mm")


def schema(model: SuspensionModel, spec: StudySpec) -> pa.Schema:
    fields = [pa.field("sample", pa.int64(), nullable=False)]
    fields += [pa.field(f"p:{p.name}", pa.float64(), nullable=False) for p in spec.parameters]
    fields += [pa.field("cross_checked", pa.bool_(), nullable=False),
               pa.field("error_class", pa.string()), pa.field("error_message", pa.string())]
    fields += [pa.field(c, pa.float64()) for c in output_columns(model, spec)]
    fields += [pa.field(c, pa.float64()) for c in XC_COLUMNS]
    return pa.schema(fields)


