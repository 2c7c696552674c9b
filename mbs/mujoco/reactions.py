"""Joint reactions of the MuJoCo half-car from its constraint multipliers.

MuJoCo's convention: the constraint force on the joints is qfrc = J^T lambda.  connect (site1 on
the carrier): efc_pos = p1 - p2, so lambda is the force on the carrier.  Tendon equality:
efc_pos = L - L0, lambda > 0 pushes the ends apart (compression), so axial (tension +) = -lambda.
The tree's carrier joint (ball of the root SR arm, or the strut's ball + slide) gives no
multiplier: its reaction is what balances the carrier's other forces (reactions, line elements,
the load).  Units: N.
"""

from __future__ import annotations

import numpy as np

from comparison.core.model import SIDES

from .eval import MujocoEngine

REACTIONS_NOTE = {
    "SR": "'{}_carrier_<side>' is the tree's ball joint: no multiplier, its reaction balances the "
          "carrier's other forces",
    "strut": "'{}_carrier_<side>' is the tree's strut (ball at the top mount + slide along the damper "
             "axis): no multiplier, its reaction is the force at the top mount, normal to the damper axis, "
             "that balances the carrier's other forces",
    "free": "the carrier is a free body{}: every reaction is a multiplier",
    "carrier_revolute": "'{}_carrier_<side>' is the carrier's own hinge to the body: no multiplier, its reaction "
                        "balances the carrier's other forces",
    "carrier_spherical": "'{}_carrier_<side>' is the carrier's own ball joint to the body: no multiplier, its "
                         "reaction balances the carrier's other forces",
}


class Reactions:
    """What the reactions are read from (fixed by the model): built once per engine."""

    def __init__(self, eng: MujocoEngine):
        self.eng = eng
        m, b, model = eng.m, eng.build, eng.model
        eng.eval(eng.qpos0)
        ids = eng.d.efc_id[: eng.d.nefc].copy()
        self.eq_rows = [(m.eq(i).name, np.flatnonzero(ids == i), b.closures[m.eq(i).name]) for i in range(m.neq)]
        id_list = ids.tolist()
        self.row_labels = []
        for r, i in enumerate(id_list):
            n = m.eq(i).name
            k = id_list[:r].count(i)
            self.row_labels.append(f"{n}[{'xyz'[k]}]" if id_list.count(i) == 3 else n)
        self.ss_chains = {c.name for c in model.chains if c.type == "SS"}
        self.rack_axis = list(model.steering.axis) if model.steering is not None else None
        # passive line elements between the carrier and another body: (side, tendons, sites, +1
        # if end 1 is on the carrier)
        self.carrier_lines = []
        for key, tendons in b.line_tendons.items():
            name, side = key.rsplit("_", 1)
            p0, p1 = model.element(name).between
            ends = [model.body_of(p) for p in (p0, p1)]
            if "carrier" in ends and ends[0] != ends[1]:
                self.carrier_lines.append((side, [eng.ten[t] for t in tendons], f"{p0}_{side}", f"{p1}_{side}",
                                           1.0 if ends[1] == "carrier" else -1.0))
        pairs = [(f"{meta['ends'][0]}_{meta['side']}", f"{meta['ends'][1]}_{meta['side']}")
                 for _, _, meta in self.eq_rows if meta["kind"] not in ("connect", "weld", "rack", "bushing_weld")]
        pairs += [(s0, s1) for _, _, s0, s1, _ in self.carrier_lines]
        self.pairs = pairs
        self.i0 = np.array([eng.site[a] for a, _ in pairs], dtype=int)
        self.i1 = np.array([eng.site[c] for _, c in pairs], dtype=int)

    @property
    def note(self) -> str:
        b = self.eng.build
        return REACTIONS_NOTE[b.root_kind].format(b.ball_chain)

    def _units(self, d) -> dict[tuple[str, str], list[float]]:
        """Unit vectors site0 -> site1 of every two-point closure and carrier line element."""
        x = d.site_xpos[self.i1] - d.site_xpos[self.i0]
        x /= np.sqrt(np.einsum("ij,ij->i", x, x))[:, None]
        return dict(zip(self.pairs, x.tolist()))

    def __call__(self, lam: np.ndarray, loads, d=None, springs=None) -> dict[str, dict]:
        """Reactions (N) at the configuration evaluated in ``d`` from multipliers ``lam``."""
        eng = self.eng
        d, b = d or eng.d, eng.build
        out: dict[str, dict] = {}
        carrier_force = {s: [float(v) for v in loads[s]] for s in SIDES}
        ten_f = (springs or eng.tendon_springs(d))[0].tolist()
        unit = self._units(d)
        lam_l = lam.tolist()

        def add(acc, f, sign=1.0):
            acc[0], acc[1], acc[2] = acc[0] + sign * f[0], acc[1] + sign * f[1], acc[2] + sign * f[2]

        for name, rows, meta in self.eq_rows:
            side = meta["side"]
            if meta["kind"] == "rack":   # the rack's holding equality (mbs/mujoco/rack.py): on no carrier
                lam_i = lam_l[rows[0]]    # along the slide: the force that holds the half rack
                out[name] = {"force_n": [lam_i * c for c in self.rack_axis], "force_along_axis_n": lam_i}
            elif meta["kind"] == "bushing_weld":   # a further bushing's ghost welded to its chain's body
                # (mbs/mujoco/bushing6.py): on no carrier; its rows' multipliers as they come
                out[name] = {"force_n": [lam_l[i] for i in rows[:3]], "torque_rows": [lam_l[i] for i in rows[3:]]}
            elif meta["kind"] in ("connect", "weld"):
                # body1/site1 on the carrier: the first three multipliers are the force on it
                # (a weld's last three are its torque rows, reported as they come)
                f = [lam_l[i] for i in rows[:3]]
                out[name] = {"force_n": f}
                if meta["kind"] == "weld":
                    out[name]["torque_rows"] = [lam_l[i] for i in rows[3:]]
                add(carrier_force[side], f)
            else:
                p0, p1 = meta["ends"]
                lam_i = lam_l[rows[0]]
                f1 = [lam_i * c for c in unit[f"{p0}_{side}", f"{p1}_{side}"]]   # on the second end's body
                on_carrier = meta["bodies"][1] == b.carrier_body[side]
                key = "force_on_carrier_n" if on_carrier else "force_on_arm_n"
                out[name] = {"axial_n": -lam_i, key: f1, "force_n": list(f1)}
                chain = name[: -len(side) - 1]
                if on_carrier and chain in self.ss_chains:
                    # the same reaction under the key every solver uses for a chain's carrier joint
                    out[f"{chain}_carrier_{side}"] = {"force_n": list(f1), "axial_n": -lam_i}
                if on_carrier:
                    add(carrier_force[side], f1)
                elif meta["bodies"][0] == b.carrier_body[side]:
                    add(carrier_force[side], f1, -1.0)
        for side, ids, s0, s1, sign in self.carrier_lines:
            f = sign * sum(ten_f[i] for i in ids)
            add(carrier_force[side], [f * c for c in unit[s0, s1]])
        if b.ball_chain:   # the tree's carrier joint: what balances the carrier's other forces
            for s in SIDES:
                out[f"{b.ball_chain}_carrier_{s}"] = {"force_n": [-c for c in carrier_force[s]]}
        return dict(sorted(out.items()))
