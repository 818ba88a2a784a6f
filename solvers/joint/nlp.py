"""The joint-space posture NLP (the paper's baseline, eq. 9-15), built symbolically in CasADi SX.

Same robot, tasks, normalisation (lengths by H, forces by M g, torques by M g H), objective weights, contact
model (`solvers.nlp.contact_model`) and parameter layout as the vector model (`solvers.vector.nlp`); only the
posture is parameterised by generalized coordinates q ∈ R^22 (`solvers.joint.coordinates`) instead of free
unit vectors. Decision variables (blocks of w):

    q (22)                   base position, base orientation, 4 joint angles per limb
    <limb>.F, <limb>.T       contact force and (patch) contact torque, as in the vector model
    <limb>.t1, <limb>.t2     Cartesian joint moments, parent on child (only when the torque weight is > 0)

Constraints: tasks through forward kinematics (eq. 11, nonlinear), static equilibrium (eq. 12), the friction
pyramid (eq. 14), CoP square and twist bound, the limb in front of its surface (eq. 15), and the joint moments
t1, t2 as moment balances of the distal bodies (eq. 13 written per joint as a 3-vector). The objective (eq. 9)
is eq. 8 evaluated at b(q) and x(q), with the torque term on the same Cartesian joint moments as the vector
model, so that both models share one optimum. All of these terms are the formulations' shared base
(`solvers.nlp.base.build_nlp`); this module is only the parameterisation (`JointPosture`). No unit-norm or frame
constraints: q parameterises the posture.

Joint limits (variants I/III) are simple bounds on the 16 joint angles of q: the robot's ranges
(`robot.limbs[n].root_pitch/root_roll/root_yaw/middle`), the same ranges the vector model's variant I encodes as
half-plane constraints on (sin, cos) pairs. The robot's ranges are narrower than π and the roll range lies in
(−π/2, π/2) (`solvers.robots.model.validate_robot`), so both models admit the same set of postures. The base
orientation stays unbounded. Not built yet: the 16 joint-axis torques τ (the projections of t1, t2 on the joint
axes) as variables of their own.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import casadi as ca
import numpy as np

from solvers.joint.coordinates import JOINT_ORDER, N_BASE, N_LIMB, N_Q, limb_vectors, torso_rotation
from solvers.nlp.base import NLPBuilder, TorsoFrame, Variable
from solvers.nlp.layout import BlockLayout
from solvers.nlp.statics_terms import Constraints
from solvers.robots.model import LIMB_NAMES, Limb, RobotModel


def joint_bounds(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) [rad] of q[N_BASE:] (16 angles, `LIMB_NAMES` × `JOINT_ORDER`): the robot's joint ranges."""
    ranges = [robot.limbs[n].ranges[j] for n in LIMB_NAMES for j in JOINT_ORDER]
    return np.array([r.lower for r in ranges]), np.array([r.upper for r in ranges])


class JointPosture:
    """The baseline's parameterisation: q = (base position, base orientation, 4 angles per limb); x1, x2 and the
    torso frame by forward kinematics; joint limits as bounds on the angles."""

    def declare(
        self, V: BlockLayout, robot: RobotModel, joint_limits: bool, add_wrenches: Callable[[str], None]
    ) -> None:
        V.add("q", N_Q)
        for n in LIMB_NAMES:
            add_wrenches(n)

    def torso(self, v: Variable, G: Constraints) -> TorsoFrame:
        q = v("q")
        R = torso_rotation(q[3:N_BASE])
        return TorsoFrame(q[0:3], R[:, 0], R[:, 1], R[:, 2], rotation=R)

    def limb(self, v: Variable, G: Constraints, k: int, limb: Limb, frame: TorsoFrame) -> tuple[ca.SX, ca.SX]:
        angles = v("q")[N_BASE + N_LIMB * k : N_BASE + N_LIMB * (k + 1)]
        x1, x2, _ = limb_vectors(frame.rotation, angles, ca, limb.root)
        return x1, x2

    def limb_frame(
        self, v: Variable, G: Constraints, limb: Limb, frame: TorsoFrame, x1: ca.SX, x2: ca.SX
    ) -> tuple[ca.SX, ca.SX]:
        """y1 and z1 = x1 × y1 by forward kinematics (no constraints)."""
        k = LIMB_NAMES.index(limb.name)
        angles = v("q")[N_BASE + N_LIMB * k : N_BASE + N_LIMB * (k + 1)]
        _, _, y1 = limb_vectors(frame.rotation, angles, ca, limb.root)
        return y1, ca.cross(x1, y1)

    def limb_limits(
        self, v: Variable, G: Constraints, limb: Limb, frame: TorsoFrame, x1: ca.SX, x2: ca.SX, y1: ca.SX, z1: ca.SX
    ) -> None:
        """None: the joint ranges are bounds on q (`bounds`)."""

    def bounds(self, V: BlockLayout, robot: RobotModel, joint_limits: bool) -> tuple[np.ndarray, np.ndarray]:
        """Forces and torques keep the vector model's loose box, b its ±50 H; angles are unbounded in variant II
        and bounded by the joint ranges in variant I."""
        lbx = np.full(V.size, -10.0)
        ubx = np.full(V.size, 10.0)
        lbx[V["q"]], ubx[V["q"]] = -math.inf, math.inf
        lbx[0:3], ubx[0:3] = -50.0, 50.0
        if joint_limits:
            lo, hi = joint_bounds(robot)
            lbx[N_BASE:N_Q], ubx[N_BASE:N_Q] = lo, hi
        return lbx, ubx

    def torso_point(self, frame: TorsoFrame, offset: np.ndarray) -> ca.SX:
        # summed left to right (the vector model sums the offset first): each model keeps its own rounding, so
        # that its solves are bit-identical to those before the shared base
        return frame.b + offset[0] * frame.e1 + offset[1] * frame.e2 + offset[2] * frame.e3


# The joint-space NLP: `build_joint_nlp(robot, task, *, joint_limits, weights, friction, torque_limits)`.
build_joint_nlp = NLPBuilder(JointPosture())
