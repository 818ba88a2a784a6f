"""The joint-space posture NLP (the paper's baseline, eq. 9-15), built symbolically in CasADi SX.

Same robot, tasks, normalisation (lengths by H, forces by M g, torques by M g H), objective weights, contact
model (`solvers.contact_model`) and parameter layout as the vector model (`solvers.vector.nlp`); only the
posture is parameterised by generalized coordinates q ∈ R^22 (`solvers.joint.coordinates`) instead of free
unit vectors. Decision variables (blocks of w):

    q (22)                   base position, base orientation, 4 joint angles per limb
    <limb>.F, <limb>.T       contact force and (patch) contact torque, as in the vector model
    <limb>.t1, <limb>.t2     Cartesian joint moments, parent on child (only when the torque weight is > 0)

Constraints: tasks through forward kinematics (eq. 11, nonlinear), static equilibrium (eq. 12), the friction
pyramid (eq. 14), CoP square and twist bound, the limb in front of its surface (eq. 15), and the joint moments
t1, t2 as moment balances of the distal bodies (eq. 13 written per joint as a 3-vector). The objective (eq. 9)
is eq. 8 evaluated at b(q) and x(q), with the torque term on the same Cartesian joint moments as the vector
model, so that both models share one optimum. All of these terms are `solvers.statics_terms`, shared with the
vector model. No unit-norm or frame constraints: q parameterises the posture.

Joint limits (variants I/III) are simple bounds on the 16 joint angles of q: the robot's ranges
(`robot.limbs[n].root_pitch/root_roll/root_yaw/middle`), the same ranges the vector model's variant I encodes as
half-plane constraints on (sin, cos) pairs. The robot's ranges are narrower than π and the roll range lies in
(−π/2, π/2) (`solvers.robot.validate_robot`), so both models admit the same set of postures. The base
orientation stays unbounded. Not built yet: the 16 joint-axis torques τ (the projections of t1, t2 on the joint
axes) as variables of their own.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from solvers.contact_model import FrictionModel, friction_factor
from solvers.joint.coordinates import JOINT_ORDER, N_BASE, N_LIMB, N_Q, limb_vectors, torso_rotation
from solvers.layout import BlockLayout
from solvers.objective import ObjectiveWeights
from solvers.robot import LIMB_NAMES, RobotModel
from solvers.statics_terms import (
    Constraints,
    Sums,
    add_equilibrium,
    add_limb_terms,
    add_wrench_variables,
    limb_mass_moment,
    objective,
    task_parameters,
)
from solvers.tasks import Task
from solvers.vector.nlp import PostureNLP


def joint_bounds(robot: RobotModel) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) [rad] of q[N_BASE:] (16 angles, `LIMB_NAMES` × `JOINT_ORDER`): the robot's joint ranges."""
    ranges = [robot.limbs[n].ranges[j] for n in LIMB_NAMES for j in JOINT_ORDER]
    return np.array([r.lower for r in ranges]), np.array([r.upper for r in ranges])


def build_joint_nlp(
    robot: RobotModel,
    task: Task,
    *,
    joint_limits: bool = False,
    weights: ObjectiveWeights = ObjectiveWeights(),
    friction: FrictionModel = "inscribed",
    torque_limits: bool = False,
) -> PostureNLP:
    """Build the joint-space NLP for the structure of `task` (its numbers become parameters)."""
    H, M = robot.height, robot.total_mass
    has_torques = weights.torque > 0 or torque_limits
    V = BlockLayout()
    limbs = [robot.limbs[n] for n in LIMB_NAMES]

    V.add("q", N_Q)
    for limb in limbs:
        n = limb.name
        add_wrench_variables(V, task, n, has_torques)
    P = task_parameters(task)

    w = ca.SX.sym("w", V.size)
    p = ca.SX.sym("p", P.size)

    def v(name: str) -> ca.SX:
        return w[V[name]]

    def par(name: str) -> ca.SX:
        return p[P[name]]

    q = v("q")
    b = q[0:3]
    R = torso_rotation(q[3:N_BASE])
    e1, e2, e3 = R[:, 0], R[:, 1], R[:, 2]

    G = Constraints()
    torso_com = np.divide(robot.torso.com_offset, H)
    com = (robot.torso.mass / M) * (b + torso_com[0] * e1 + torso_com[1] * e2 + torso_com[2] * e3)
    sums = Sums()
    mu_scale = friction_factor(friction)

    for k, limb in enumerate(limbs):
        angles = q[N_BASE + N_LIMB * k : N_BASE + N_LIMB * (k + 1)]
        x1, x2, _ = limb_vectors(R, angles)
        off = np.divide(limb.root_offset, H)
        root = b + off[0] * e1 + off[1] * e2 + off[2] * e3
        com += limb_mass_moment(robot, limb, root, x1, x2)
        add_limb_terms(
            G,
            v,
            par,
            robot,
            limb,
            task,
            root,
            x1,
            x2,
            mu_scale=mu_scale,
            has_torques=has_torques,
            torque_limits=torque_limits,
            sums=sums,
        )

    add_equilibrium(G, task, com, sums)
    f = objective(weights, b, sums)
    # Forces and torques keep the vector model's loose box, b its ±50 H; angles are unbounded in variant II and
    # bounded by the joint ranges in variant I.
    lbx = np.full(V.size, -10.0)
    ubx = np.full(V.size, 10.0)
    lbx[V["q"]], ubx[V["q"]] = -math.inf, math.inf
    lbx[0:3], ubx[0:3] = -50.0, 50.0
    if joint_limits:
        lo, hi = joint_bounds(robot)
        lbx[N_BASE:N_Q], ubx[N_BASE:N_Q] = lo, hi
    return PostureNLP(
        w=w,
        p=p,
        f=f,
        g=ca.vertcat(*G.exprs),
        lbg=np.array(G.lb),
        ubg=np.array(G.ub),
        lbx=lbx,
        ubx=ubx,
        variables=V,
        parameters=P,
        constraints=G.layout,
        joint_limits=joint_limits,
        has_torques=has_torques,
        extra={"com": com},
    )
