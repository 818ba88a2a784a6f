"""The vector-based posture NLP (paper Sec. III), built symbolically in CasADi SX.

This module is the posture's parameterisation (`VectorPosture`): free unit vectors with their unit-norm, frame
and joint-limit constraints. The rest of the NLP (contact model, task, joint-moment and equilibrium terms,
objective) is the formulations' shared base, `solvers.nlp.base.build_nlp`.

Everything is normalised as in the paper: lengths by the body length H, masses by the total mass M,
forces by the body weight M g and torques by M g H. Decision variables (blocks of the vector w):

    b (3)                    base (pelvis centre) position
    e1, e2, e3 (3 each)      torso frame (rows of R_world←torso transposed: e_i in world coordinates)
    <limb>.x1, <limb>.x2     unit segment vectors
    <limb>.F (3)             contact force of the environment on the robot, contact limbs only
    <limb>.T (3)             contact torque along Nx, Ny, Nz (patch contacts only)
    <limb>.t1, <limb>.t2     Cartesian joint torques, parent on child (only when the torque weight is > 0)
    <limb>.y1, <limb>.z1     middle-joint axis and third axis of the upper-segment frame (joint limits, per-joint
                             torque limits)

Parameters p (blocks): <limb>.P target, <limb>.N surface frame rows (9), <limb>.mu friction.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import casadi as ca
import numpy as np

from solvers.nlp.angles import angle_sector, wide_sector
from solvers.nlp.base import NLPBuilder, TorsoFrame, Variable
from solvers.nlp.layout import BlockLayout
from solvers.nlp.statics_terms import Constraints
from solvers.robots.euler import Entry, order_entries, order_keys, turned_vectors
from solvers.robots.model import LIMB_NAMES, Limb, RobotModel

__all__ = ["UNIT_BLOCKS", "VectorPosture", "build_posture_nlp"]

UNIT_BLOCKS = ("e1", "e2", "e3", "x1", "x2", "y1", "z1")  # unit-vector blocks, no variable bounds


class VectorPosture:
    """The paper's parameterisation: base b, torso frame rows e1..e3 and per limb the unit vectors x1, x2 (and
    for joint limits the middle-joint axis y1 with z1 = x1 × y1), all free variables."""

    def declare(
        self, V: BlockLayout, robot: RobotModel, joint_limits: bool, add_wrenches: Callable[[str], None]
    ) -> None:
        for name in ("b", "e1", "e2", "e3"):
            V.add(name, 3)
        for n in LIMB_NAMES:
            V.add(f"{n}.x1", 3)
            V.add(f"{n}.x2", 3)
            add_wrenches(n)
            if joint_limits:
                V.add(f"{n}.y1", 3)
                V.add(f"{n}.z1", 3)

    def torso(self, v: Variable, G: Constraints) -> TorsoFrame:
        b, e1, e2, e3 = v("b"), v("e1"), v("e2"), v("e3")
        G.eq("torso.unit", ca.vertcat(ca.dot(e1, e1) - 1, ca.dot(e2, e2) - 1, ca.dot(e1, e2)))
        G.eq("torso.handed", e3 - ca.cross(e1, e2))
        return TorsoFrame(b, e1, e2, e3)

    def limb(self, v: Variable, G: Constraints, k: int, limb: Limb, frame: TorsoFrame) -> tuple[ca.SX, ca.SX]:
        n = limb.name
        x1, x2 = v(f"{n}.x1"), v(f"{n}.x2")
        G.eq(f"{n}.unit", ca.vertcat(ca.dot(x1, x1) - 1, ca.dot(x2, x2) - 1))
        return x1, x2

    def limb_frame(
        self, v: Variable, G: Constraints, limb: Limb, frame: TorsoFrame, x1: ca.SX, x2: ca.SX
    ) -> tuple[ca.SX, ca.SX]:
        """The variables y1, z1 with their constraints: y1 a unit vector ⟂ x1, x2 and z1 = x1 × y1."""
        n = limb.name
        y1, z1 = v(f"{n}.y1"), v(f"{n}.z1")
        G.eq(f"{n}.frame", ca.vertcat(ca.dot(y1, y1) - 1, ca.dot(x1, y1), ca.dot(x2, y1)))
        G.eq(f"{n}.frame_z", z1 - ca.cross(x1, y1))
        return y1, z1

    def limb_limits(
        self, v: Variable, G: Constraints, limb: Limb, frame: TorsoFrame, x1: ca.SX, x2: ca.SX, y1: ca.SX, z1: ca.SX
    ) -> None:
        """The joint ranges as constraints on entries of the upper segment's frame B = (z1, y1, -x1) in the
        torso frame, in the limb's root order (`solvers.robots.euler`): the middle angle's sine between the
        sines of its range, the first and last angles as half-plane pairs on their (sin, cos) entries (scaled
        by cos of the middle angle > 0; a proper order: the middle angle's cosine, the pairs scaled by its sine
        times the branch, on the frame's turn from `Limb.root_reference`), the middle joint likewise on
        (-x2·z1, x1·x2). For coman()'s
        pitch-roll-yaw these are the expressions e2·x1, (-e1·x1, -e3·x1) and (e2·z1, e2·y1), in this order."""
        n = limb.name
        conv = limb.root
        torso, vectors = (frame.e1, frame.e2, frame.e3), turned_vectors(conv, z1, y1, x1)

        def entry(e: Entry) -> ca.SX:
            d = ca.dot(torso[e.row], vectors[e.column])
            return d if e.sign > 0 else -d

        ent = order_entries(limb.root_order)
        first, middle, last = order_keys(limb.root_order)
        mid = limb.ranges[middle]
        if ent.proper:  # cos β between the cosines of its range (one side of 0); the pairs scaled by branch · sin β
            lo, hi = sorted((math.cos(mid.lower), math.cos(mid.upper)))
            # a bound at ±1 (a range ending at 0 or ±pi) always holds: left out, it would be active with a
            # vanishing gradient at the singular configuration
            G.between(f"{n}.{middle}", entry(ent.middle), -math.inf if lo <= -1 else lo, math.inf if hi >= 1 else hi)
        else:
            G.between(f"{n}.{middle}", entry(ent.middle), math.sin(mid.lower), math.sin(mid.upper))
        for key, (S, C) in ((first, ent.first), (last, ent.last)):
            rng = limb.ranges[key]
            s, c = entry(S), entry(C)
            if ent.proper and conv.branch < 0:
                s, c = -s, -c
            if rng.upper - rng.lower >= math.pi:  # a proper order's wide range (`wide_sector`)
                G.geq(f"{n}.{key}", wide_sector(s, c, rng.lower, rng.upper))
            else:
                G.geq(f"{n}.{key}", angle_sector(s, c, rng.lower, rng.upper))
        G.geq(f"{n}.middle", angle_sector(-ca.dot(x2, z1), ca.dot(x1, x2), limb.middle.lower, limb.middle.upper))

    def bounds(self, V: BlockLayout, robot: RobotModel, joint_limits: bool) -> tuple[np.ndarray, np.ndarray]:
        """Unit vectors (e1..e3, x1, x2, y1, z1) have no bounds: |v| = 1 already implies |v_i| <= 1, and a
        redundant bound that becomes active where a vector is axis-aligned (torso e2 = ±y, a hanging arm x = -z)
        has a gradient parallel to the unit-norm equality's, so LICQ fails and IPOPT crawls (docs, "Benchmarks").
        Forces and torques keep a loose box that is never active; b is within ±50 H."""
        lbx = np.full(V.size, -10.0)
        ubx = np.full(V.size, 10.0)
        for name, sl in V.blocks.items():
            short = name.split(".")[-1]
            if short in UNIT_BLOCKS:
                lbx[sl], ubx[sl] = -math.inf, math.inf
            elif short == "b":
                lbx[sl], ubx[sl] = -50.0, 50.0
        return lbx, ubx

    def torso_point(self, frame: TorsoFrame, offset: np.ndarray) -> ca.SX:
        return frame.b + (float(offset[0]) * frame.e1 + float(offset[1]) * frame.e2 + float(offset[2]) * frame.e3)


# The paper's vector-based NLP: `build_posture_nlp(robot, task, *, joint_limits, weights, friction, torque_limits)`.
build_posture_nlp = NLPBuilder(VectorPosture())
