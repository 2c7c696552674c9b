"""The 6-component bushing's reader and its checks (docs/compliance.md, sections 1-2).

Reads a ``bushing6`` entry into its record (:class:`comparison.core.records.Bushing6`), taking the
default frame from the joint it replaces, and checks what spans elements and chains: every
compliant chain has bushings, they hold its body in every direction the removed joint held
(eq. C5), and no torsional ``bushing`` doubles one.  Also the one place that mirrors a bushing's
data to the right side (:func:`bushing6_frame`).  Data only: no solver's law.

Units: mm, N, N*mm, rad.  Axes: ISO 8855, left side.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .errors import ModelError
from .records import MIRROR, Bushing, Bushing6, Bushing6Frame, Chain
from .validate import MAX_FORCE_N, REVOLUTE_CHAIN_TYPES, finite_list, kind_of, require

# A frame's rows are orthonormal to this (they are written with ~7 digits: renormalise, do not refuse).
AXES_ORTHONORMAL_TOL = 1e-6
# The bushing's centre lies on the joint axis to this (mm).
ON_AXIS_TOL_MM = 1e-6
# eq. C5's 5x5 block is positive definite if its smallest eigenvalue exceeds this times its largest.
RESTRAINT_RATIO = 1e-9
MAX_STIFFNESS = 1e15   # N/mm or N*mm/rad: beyond, a typo (1e6 x a rubber bushing is ~1e10)
RIGHT_FORCE_SIGNS = np.array([1.0, -1.0, 1.0])   # a force's components in the mirrored frame (x, -My, z)
RIGHT_TORQUE_SIGNS = np.array([-1.0, 1.0, -1.0])  # a torque's (a pseudo-vector: -M tau)


def _vector(p: dict, key: str, what: str, *, nonneg: bool, limit: float, unit: str,
            default: tuple | None = None) -> tuple[float, float, float]:
    if key not in p:
        if default is None:
            raise ModelError(f"{what} is missing '{key}' (3 numbers, {unit})")
        return default
    v = p[key]
    if not (isinstance(v, list) and len(v) == 3):
        raise ModelError(f"{what} '{key}' must be a list of 3 numbers ({unit}), got {kind_of(v)}")
    out = finite_list(v, key, what, limit, unit)
    for i, x in enumerate(out):
        if nonneg and x < 0:
            raise ModelError(f"{what} '{key}' value {i} is {x}, expected >= 0 ({unit})")
    return tuple(out)


def joint_axis(chain: Chain, hardpoints: dict[str, np.ndarray]) -> tuple[np.ndarray, np.ndarray]:
    """The chain's revolute axis: its first chassis point c and the unit direction to the second."""
    a, b = (np.asarray(hardpoints[p], dtype=float) for p in chain.chassis_points[:2])
    return a, (b - a) / np.linalg.norm(b - a)


def default_axes(chain: Chain, point: np.ndarray, hardpoints: dict[str, np.ndarray]) -> np.ndarray:
    """z along the joint axis, y normal to the plane of the axis and the chain's carrier point,
    x = y x z (docs/compliance.md, section 2)."""
    _, z = joint_axis(chain, hardpoints)
    y = np.cross(z, np.asarray(hardpoints[chain.carrier_point], dtype=float) - point)
    return np.array([np.cross(y, z) / np.linalg.norm(y), y / np.linalg.norm(y), z])


def _axes(p: dict, what: str, chain: Chain, point: np.ndarray, hardpoints: dict) -> np.ndarray:
    if "axes" not in p:
        return default_axes(chain, point, hardpoints)
    rows = p["axes"]
    if not (isinstance(rows, list) and len(rows) == 3):
        raise ModelError(f"{what} 'axes' must be 3 rows x, y, z of 3 numbers each, got {kind_of(rows)}")
    e = np.array([_vector({"r": r}, "r", f"{what} 'axes' row {i}", nonneg=False, limit=1e3, unit="direction")
                  for i, r in enumerate(rows)])
    err = float(np.max(np.abs(e @ e.T - np.eye(3))))
    if err > AXES_ORTHONORMAL_TOL:
        raise ModelError(f"{what} 'axes' are not orthonormal unit rows (max |E E^T - I| = {err:.3g}, expected "
                         f"<= {AXES_ORTHONORMAL_TOL:g})")
    if np.linalg.det(e) < 0:
        raise ModelError(f"{what} 'axes' form a left-handed frame (det < 0); expected x, y, z right-handed")
    if err <= 1e-14:                       # orthonormal as written (a frame the loader wrote): kept
        return e
    u, _, vt = np.linalg.svd(e)            # the nearest rotation: rows orthonormal to round-off
    return u @ vt


def read_bushing6(name: str, p: dict[str, Any], what: str, chains: dict[str, Chain],
                  hardpoints: dict[str, np.ndarray]) -> Bushing6:
    """A ``bushing6`` entry as its record (keys of docs/compliance.md, section 2)."""
    ch = require(p, "chain", what)
    if not isinstance(ch, str) or ch not in chains:
        raise ModelError(f"{what} 'chain' is {ch!r}, expected the name of a compliant chain ({sorted(chains)})")
    chain = chains[ch]
    if chain.type not in REVOLUTE_CHAIN_TYPES:
        raise ModelError(f"{what}: chain '{ch}' is an {chain.type} chain; a bushing6 replaces the revolute joint of an "
                         "SR or carrier_revolute chain (bushings at spherical or universal joints, or between two "
                         "moving bodies, are not supported yet)")
    if not chain.compliant:
        raise ModelError(f"{what}: chain '{ch}' is rigid; declare it 'compliant = true' so that its bushings "
                         "replace its revolute joint")
    pt = require(p, "point", what)
    if not isinstance(pt, str) or pt not in hardpoints:
        raise ModelError(f"{what} 'point' is {pt!r}, expected a hardpoint on chain '{ch}''s joint axis")
    c, z = joint_axis(chain, hardpoints)
    x = np.asarray(hardpoints[pt], dtype=float)
    off = float(np.linalg.norm(np.cross(x - c, z)))
    if off > ON_AXIS_TOL_MM:
        raise ModelError(f"{what}: point '{pt}' is {off:.6g} mm off chain '{ch}''s joint axis "
                         f"{chain.chassis_points[0]}-{chain.chassis_points[1]}; a bushing sits on the joint it "
                         "replaces (on both the chassis and the arm)")
    axes = _axes(p, what, chain, x, hardpoints)
    k = _vector(p, "stiffness_n_per_mm", what, nonneg=True, limit=MAX_STIFFNESS, unit="N/mm")
    kr = _vector(p, "stiffness_nmm_per_rad", what, nonneg=True, limit=MAX_STIFFNESS, unit="N*mm/rad")
    f0 = _vector(p, "preload_n", what, nonneg=False, limit=MAX_FORCE_N, unit="N", default=(0.0, 0.0, 0.0))
    t0 = _vector(p, "preload_nmm", what, nonneg=False, limit=MAX_FORCE_N * 1e4, unit="N*mm", default=(0.0, 0.0, 0.0))
    return Bushing6(name=name, chain=ch, point=pt, axes=tuple(tuple(float(v) for v in r) for r in axes),
                    stiffness_n_per_mm=k, stiffness_nmm_per_rad=kr, preload_n=f0, preload_nmm=t0)


def design_stiffness(bushings: list[Bushing6], centre: np.ndarray, hardpoints: dict[str, np.ndarray]) -> np.ndarray:
    """eq. C5: the 6x6 stiffness of the bushings for a small rigid motion (t, phi) of their body
    about ``centre`` (global components)."""
    out = np.zeros((6, 6))
    for b in bushings:
        e = np.array(b.axes)
        r = np.asarray(hardpoints[b.point], dtype=float) - centre
        g = np.eye(6)
        g[:3, 3:] = -np.array([[0.0, -r[2], r[1]], [r[2], 0.0, -r[0]], [-r[1], r[0], 0.0]])
        block = np.zeros((6, 6))
        block[:3, :3] = e.T @ np.diag(b.stiffness_n_per_mm) @ e
        block[3:, 3:] = e.T @ np.diag(b.stiffness_nmm_per_rad) @ e
        out += g.T @ block @ g
    return out


def check_compliant_chains(elements, chains: dict[str, Chain], hardpoints: dict[str, np.ndarray]) -> None:
    """Every compliant chain has bushing6 elements that hold its body in the five directions its
    revolute held (eq. C5's block off the axis rotation positive definite), and no torsional
    ``bushing`` on it (its torsion is the bushings' stiffness about the axis)."""
    for ch in chains.values():
        if not ch.compliant:
            continue
        if any(isinstance(e, Bushing) and e.chain == ch.name for e in elements):
            raise ModelError(f"chain '{ch.name}' is compliant: a torsional 'bushing' element on it would double its "
                             "bushing6 elements' stiffness about the axis; give that as their stiffness_nmm_per_rad")
        mine = [e for e in elements if isinstance(e, Bushing6) and e.chain == ch.name]
        if not mine:
            raise ModelError(f"chain '{ch.name}' is compliant but no bushing6 element holds it (its body would be free)")
        c, z = joint_axis(ch, hardpoints)
        k6 = design_stiffness(mine, c, hardpoints)
        basis = np.linalg.svd(np.concatenate([np.zeros(3), z])[None, :])[2][1:]   # the 5 held directions
        block = basis @ (0.5 * (k6 + k6.T)) @ basis.T
        w, v = np.linalg.eigh(block)
        if w[0] <= RESTRAINT_RATIO * max(w[-1], 1e-300):
            free = basis.T @ v[:, 0]
            kind = "translation along" if np.linalg.norm(free[:3]) >= np.linalg.norm(free[3:]) else "rotation about"
            vec = free[:3] if kind.startswith("translation") else free[3:]
            raise ModelError(f"chain '{ch.name}' is compliant but its bushings "
                             f"{[e.name for e in mine]} leave its body free in a direction the revolute held "
                             f"({kind} {np.round(vec / np.linalg.norm(vec), 3).tolist()}): give a stiffness > 0 there")


def bushing6_frame(b: Bushing6, side: str, points: dict[str, np.ndarray]) -> Bushing6Frame:
    """The bushing's data on ``side`` (docs/compliance.md, section 2): the centre from that side's
    points, the frame mirrored to a right-handed one, the preloads' components in it."""
    e = np.array(b.axes, dtype=float)
    f0, t0 = np.array(b.preload_n, dtype=float), np.array(b.preload_nmm, dtype=float)
    if side == "right":
        e = np.array([MIRROR @ e[0], -(MIRROR @ e[1]), MIRROR @ e[2]])
        f0, t0 = f0 * RIGHT_FORCE_SIGNS, t0 * RIGHT_TORQUE_SIGNS
    return Bushing6Frame(name=b.name, side=side, origin_mm=np.array(points[b.point], dtype=float), axes=e,
                         k_n_per_mm=np.array(b.stiffness_n_per_mm, dtype=float),
                         k_nmm_per_rad=np.array(b.stiffness_nmm_per_rad, dtype=float), preload_n=f0, preload_nmm=t0)
