"""The vector-based posture NLP (paper Sec. III), built symbolically in CasADi SX.

The contact model (friction, CoP, twist) is `solvers.contact_model`, the objective weights `solvers.objective`;
the task, contact, joint-moment and equilibrium terms are built by `solvers.statics_terms`, shared with the
joint-space model.

Everything is normalised as in the paper: lengths by the body length H, masses by the total mass M,
forces by the body weight M g and torques by M g H. Decision variables (blocks of the vector w):

    b (3)                    base (pelvis centre) position
    e1, e2, e3 (3 each)      torso frame (rows of R_world←torso transposed: e_i in world coordinates)
    <limb>.x1, <limb>.x2     unit segment vectors
    <limb>.F (3)             contact force of the environment on the robot, contact limbs only
    <limb>.T (3)             contact torque along Nx, Ny, Nz (patch contacts only)
    <limb>.t1, <limb>.t2     Cartesian joint torques, parent on child (only when the torque weight is > 0)
    <limb>.y1, <limb>.z1     middle-joint axis and third axis of the upper-segment frame (joint limits only)

Parameters p (blocks): <limb>.P target, <limb>.N surface frame rows (9), <limb>.mu friction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from solvers.contact_model import FrictionModel, friction_factor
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

UNIT_BLOCKS = ("e1", "e2", "e3", "x1", "x2", "y1", "z1")  # unit-vector blocks, no variable bounds


@dataclass
class PostureNLP:
    """An inspectable NLP: symbols, expressions, bounds and named blocks, before any solver exists."""

    w: ca.SX
    p: ca.SX
    f: ca.SX
    g: ca.SX
    lbg: np.ndarray
    ubg: np.ndarray
    lbx: np.ndarray
    ubx: np.ndarray
    variables: BlockLayout
    parameters: BlockLayout
    constraints: BlockLayout
    joint_limits: bool
    has_torques: bool
    # expressions evaluated on solutions
    extra: dict[str, ca.SX] = field(default_factory=dict)

    @property
    def n_variables(self) -> int:
        return int(self.w.numel())

    @property
    def n_constraints(self) -> int:
        return int(self.g.numel())


def _sector(S: ca.SX, C: ca.SX, lo: float, hi: float) -> ca.SX:
    """Two expressions ≥ 0 that hold iff atan2(S, C) ∈ [lo, hi] (for hi - lo < π, C and S scaled alike)."""
    return ca.vertcat(S * math.cos(lo) - C * math.sin(lo), C * math.sin(hi) - S * math.cos(hi))


def build_posture_nlp(
    robot: RobotModel,
    task: Task,
    *,
    joint_limits: bool,
    weights: ObjectiveWeights = ObjectiveWeights(),
    friction: FrictionModel = "inscribed",
    torque_limits: bool = False,
) -> PostureNLP:
    """Build the paper's vector-based NLP for the structure of `task` (its numbers become parameters)."""
    H, M = robot.height, robot.total_mass
    has_torques = weights.torque > 0 or torque_limits
    V = BlockLayout()
    limbs = [robot.limbs[n] for n in LIMB_NAMES]

    for name in ("b", "e1", "e2", "e3"):
        V.add(name, 3)
    for limb in limbs:
        n = limb.name
        V.add(f"{n}.x1", 3)
        V.add(f"{n}.x2", 3)
        add_wrench_variables(V, task, n, has_torques)
        if joint_limits:
            V.add(f"{n}.y1", 3)
            V.add(f"{n}.z1", 3)
    P = task_parameters(task)

    w = ca.SX.sym("w", V.size)
    p = ca.SX.sym("p", P.size)

    def v(name: str) -> ca.SX:
        return w[V[name]]

    def par(name: str) -> ca.SX:
        return p[P[name]]

    b, e1, e2, e3 = v("b"), v("e1"), v("e2"), v("e3")

    G = Constraints()
    G.eq("torso.unit", ca.vertcat(ca.dot(e1, e1) - 1, ca.dot(e2, e2) - 1, ca.dot(e1, e2)))
    G.eq("torso.handed", e3 - ca.cross(e1, e2))

    com_sum = (robot.torso.mass / M) * (b + _in_frame(np.divide(robot.torso.com_offset, H), e1, e2, e3))
    sums = Sums()
    mu_scale = friction_factor(friction)

    for limb in limbs:
        n = limb.name
        x1, x2 = v(f"{n}.x1"), v(f"{n}.x2")
        root = b + _in_frame(np.divide(limb.root_offset, H), e1, e2, e3)
        com_sum += limb_mass_moment(robot, limb, root, x1, x2)
        G.eq(f"{n}.unit", ca.vertcat(ca.dot(x1, x1) - 1, ca.dot(x2, x2) - 1))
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

        if joint_limits:
            y1, z1 = v(f"{n}.y1"), v(f"{n}.z1")
            G.eq(f"{n}.frame", ca.vertcat(ca.dot(y1, y1) - 1, ca.dot(x1, y1), ca.dot(x2, y1)))
            G.eq(f"{n}.frame_z", z1 - ca.cross(x1, y1))
            G.between(f"{n}.root_roll", ca.dot(e2, x1), math.sin(limb.root_roll.lower), math.sin(limb.root_roll.upper))
            G.geq(
                f"{n}.root_pitch",
                _sector(-ca.dot(e1, x1), -ca.dot(e3, x1), limb.root_pitch.lower, limb.root_pitch.upper),
            )
            G.geq(f"{n}.root_yaw", _sector(ca.dot(e2, z1), ca.dot(e2, y1), limb.root_yaw.lower, limb.root_yaw.upper))
            G.geq(f"{n}.middle", _sector(-ca.dot(x2, z1), ca.dot(x1, x2), limb.middle.lower, limb.middle.upper))

    com = com_sum  # masses are normalised: Σ m̂ = 1
    add_equilibrium(G, task, com, sums)
    f = objective(weights, b, sums)

    # Unit vectors (e1..e3, x1, x2, y1, z1) have no bounds: |v| = 1 already implies |v_i| <= 1, and a
    # redundant bound that becomes active where a vector is axis-aligned (torso e2 = ±y, a hanging arm
    # x = -z) has a gradient parallel to the unit-norm equality's, so LICQ fails and IPOPT crawls
    # (README, "Benchmark"). Forces and torques keep a loose box that is never active.
    lbx = np.full(V.size, -10.0)
    ubx = np.full(V.size, 10.0)
    for name, sl in V.blocks.items():
        short = name.split(".")[-1]
        if short in UNIT_BLOCKS:
            lbx[sl], ubx[sl] = -math.inf, math.inf
        elif short == "b":
            lbx[sl], ubx[sl] = -50.0, 50.0
    g = ca.vertcat(*G.exprs)
    return PostureNLP(
        w=w,
        p=p,
        f=f,
        g=g,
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


def _in_frame(offset: np.ndarray | tuple[float, float, float], e1: ca.SX, e2: ca.SX, e3: ca.SX) -> ca.SX:
    return float(offset[0]) * e1 + float(offset[1]) * e2 + float(offset[2]) * e3


def parameter_vector(nlp: PostureNLP, task: Task) -> np.ndarray:
    """Numeric parameter vector of `task` for a problem built for its structure."""
    pv = np.zeros(nlp.parameters.size)
    for n, lt in task.limbs.items():
        if f"{n}.P" in nlp.parameters:
            nlp.parameters.put(pv, f"{n}.P", lt.point)
        if f"{n}.N" in nlp.parameters:
            nlp.parameters.put(pv, f"{n}.N", lt.frame.reshape(-1))
            nlp.parameters.put(pv, f"{n}.mu", np.array([lt.friction]))
    return pv
