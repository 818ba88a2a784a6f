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
as moment balances of the distal bodies (eq. 13: h(q) = τ + Σ Jᵀ F, with τ the joint moments t projected on
each joint's axes). The objective (eq. 9) is eq. 8 evaluated at b(q) and x(q), with the torque term on the same
Cartesian joint moments as the vector model, so that both models share one optimum. No unit-norm or frame
constraints: q parameterises the posture. Joint limits (variants I/III) are not built yet.
"""

from __future__ import annotations

import math

import casadi as ca
import numpy as np

from solvers.contact_model import FrictionModel, cop_half_width, friction_factor, torsion_coefficient
from solvers.errors import MolEnvError
from solvers.joint.coordinates import N_BASE, N_LIMB, N_Q, limb_vectors, torso_rotation
from solvers.layout import BlockLayout
from solvers.objective import ObjectiveWeights
from solvers.robot import LIMB_NAMES, UP, RobotModel
from solvers.tasks import Task
from solvers.vector.nlp import _G, PostureNLP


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
    if joint_limits:
        raise MolEnvError("the joint-space model has variant II only so far (no joint limits)")
    H, M = robot.height, robot.total_mass
    has_torques = weights.torque > 0 or torque_limits
    V, P = BlockLayout(), BlockLayout()
    limbs = [robot.limbs[n] for n in LIMB_NAMES]
    modes = {n: task.limbs[n].mode for n in LIMB_NAMES}
    ctype = {n: task.limbs[n].contact_type for n in LIMB_NAMES}

    V.add("q", N_Q)
    for limb in limbs:
        n = limb.name
        if modes[n] == "contact":
            V.add(f"{n}.F", 3)
            if ctype[n] == "patch":
                V.add(f"{n}.T", 3)
        if has_torques:
            V.add(f"{n}.t1", 3)
            V.add(f"{n}.t2", 3)
    for limb in limbs:
        n = limb.name
        if modes[n] != "free":
            P.add(f"{n}.P", 3)
        if modes[n] == "contact":
            P.add(f"{n}.N", 9)
            P.add(f"{n}.mu", 1)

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
    up = ca.DM(UP)
    grav = -up

    G = _G()
    torso_com = np.divide(robot.torso.com_offset, H)
    com_sum = (robot.torso.mass / M) * (b + torso_com[0] * e1 + torso_com[1] * e2 + torso_com[2] * e3)
    force_sum = ca.SX.zeros(3)
    moment_sum = ca.SX.zeros(3)
    f_tau = ca.SX(0)
    f_force = ca.SX(0)
    f_beta = ca.SX(0)
    mu_scale = friction_factor(friction)

    for k, limb in enumerate(limbs):
        n = limb.name
        angles = q[N_BASE + N_LIMB * k : N_BASE + N_LIMB * (k + 1)]
        x1, x2, _ = limb_vectors(R, angles)
        L1, L2 = limb.upper.length / H, limb.lower.length / H
        m1, m2 = limb.upper.mass / M, limb.lower.mass / M
        u1, u2 = limb.upper.com_ratio, limb.lower.com_ratio
        off = np.divide(limb.root_offset, H)
        root = b + off[0] * e1 + off[1] * e2 + off[2] * e3
        com_sum += m1 * (root + u1 * L1 * x1) + m2 * (root + L1 * x1 + u2 * L2 * x2)

        F = ca.SX.zeros(3)
        T = ca.SX.zeros(3)
        if modes[n] != "free":
            target = par(f"{n}.P") / H
            G.eq(f"{n}.task", root + L1 * x1 + L2 * x2 - target)  # eq. 11, forward kinematics
        if modes[n] == "contact":
            N = ca.reshape(par(f"{n}.N"), 3, 3).T  # rows Nx, Ny, Nz
            nx, ny, nz = N[0, :].T, N[1, :].T, N[2, :].T
            F = v(f"{n}.F")
            fn = ca.dot(F, nz)
            mu = par(f"{n}.mu") * mu_scale
            G.geq(
                f"{n}.friction",
                ca.vertcat(
                    fn,
                    mu * fn - ca.dot(F, nx),
                    mu * fn + ca.dot(F, nx),
                    mu * fn - ca.dot(F, ny),
                    mu * fn + ca.dot(F, ny),
                ),
            )  # eq. 14
            if ctype[n] == "patch":
                Tl = v(f"{n}.T")
                T = Tl[0] * nx + Tl[1] * ny + Tl[2] * nz
                half = cop_half_width(limb) / H
                twist = torsion_coefficient(limb, 1.0) / H * mu
                G.geq(
                    f"{n}.cop", ca.vertcat(half * fn - Tl[0], half * fn + Tl[0], half * fn - Tl[1], half * fn + Tl[1])
                )
                G.geq(f"{n}.torsion", ca.vertcat(twist * fn - Tl[2], twist * fn + Tl[2]))
            G.geq(f"{n}.in_front", -ca.dot(x2, nz), math.sin(limb.min_surface_angle))  # eq. 15 with a margin
            force_sum += F
            moment_sum += ca.cross(target, F) + T
            sigma = 1.0 if limb.middle_joint_points == "backward" else -1.0
            f_beta += sigma * ca.dot(x1 - x2, nx)
        f_force += ca.sumsqr(F)

        if has_torques:
            t1, t2 = v(f"{n}.t1"), v(f"{n}.t2")
            g1, g2 = m1 * grav, m2 * grav
            G.eq(f"{n}.t2", t2 + ca.cross(u2 * L2 * x2, g2) + ca.cross(L2 * x2, F) + T)  # eq. 13
            G.eq(
                f"{n}.t1",
                t1
                + ca.cross(u1 * L1 * x1, g1)
                + ca.cross(L1 * x1 + u2 * L2 * x2, g2)
                + ca.cross(L1 * x1 + L2 * x2, F)
                + T,
            )
            f_tau += ca.sumsqr(t1) + ca.sumsqr(t2)
            if torque_limits:
                lim2 = (limb.torque_limit / (robot.weight * H)) ** 2
                G.between(f"{n}.torque_limit", ca.vertcat(ca.sumsqr(t1), ca.sumsqr(t2)) / lim2, -math.inf, 1.0)

    com = com_sum
    G.eq("static.force", force_sum - up)  # eq. 12
    moment = moment_sum - ca.cross(com, up)
    if len(task.contacts()) == 1 and ctype[task.contacts()[0]] == "point":
        moment = moment[:2]  # as in the vector model: the vertical row is 0 = 0 for one point contact
    G.eq("static.moment", moment)

    f = (
        weights.torque * f_tau
        + weights.force * f_force
        + weights.linear * (-ca.dot(ca.DM(weights.alpha), b) + weights.beta * f_beta)
    )
    # Angles are unbounded (variant II); forces and torques keep the vector model's loose box, b its ±50 H.
    lbx = np.full(V.size, -10.0)
    ubx = np.full(V.size, 10.0)
    lbx[V["q"]], ubx[V["q"]] = -math.inf, math.inf
    lbx[0:3], ubx[0:3] = -50.0, 50.0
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
