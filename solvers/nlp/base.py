"""The posture NLP every formulation builds: one builder, with the posture's parameterisation plugged in.

A formulation (`solvers.vector`, `solvers.joint`) says only how the posture is parameterised: which variables
hold it, how the base b, the torso frame (e1, e2, e3) and each limb's unit segment vectors (x1, x2) are
expressed in them, which constraints that parameterisation needs (unit norms, frames, joint limits) and the
variable bounds (`Parameterisation`). Everything else is shared and built here in one place: the contact wrench
variables, the task parameters, the task, contact, joint-moment and equilibrium terms and the objective
(`solvers.nlp.statics_terms`), the CoM, and the inspectable `PostureNLP`.

Normalisation as in the paper: lengths by the body length H, masses by the total mass M, forces by the body
weight M g and torques by M g H.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

import casadi as ca
import numpy as np

from solvers.nlp.ankle_limits import add_ankle_limits
from solvers.nlp.contact_model import FrictionModel, friction_factor
from solvers.nlp.joint_torques import TorqueLimits, add_joint_torque_limits, check_torque_limits
from solvers.nlp.layout import BlockLayout
from solvers.nlp.objective import ObjectiveWeights
from solvers.nlp.sole_polygon import add_sole_polygon
from solvers.nlp.statics_terms import (
    Constraints,
    Sums,
    add_equilibrium,
    add_limb_terms,
    add_wrench_variables,
    limb_mass_moment,
    objective,
    task_parameters,
)
from solvers.robots.model import LIMB_NAMES, Limb, RobotModel
from solvers.tasks.task import Task

Variable = Callable[[str], ca.SX]  # a named block of the decision vector w


@dataclass(frozen=True)
class TorsoFrame:
    """The base b and the torso frame e1, e2, e3 (normalised, world frame) as expressions of the variables;
    `rotation`: the matrix [e1 e2 e3] when the parameterisation builds it as one (the joint model)."""

    b: ca.SX
    e1: ca.SX
    e2: ca.SX
    e3: ca.SX
    rotation: ca.SX | None = None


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


class Parameterisation(Protocol):
    """How a formulation parameterises the posture (normalised units); the rest of the NLP is shared."""

    def declare(
        self, V: BlockLayout, robot: RobotModel, joint_limits: bool, add_wrenches: Callable[[str], None]
    ) -> None:
        """Add the posture's variables to `V`, calling `add_wrenches(limb name)` where each limb's contact and
        joint-moment blocks go (the order of the blocks is the solver vector's)."""
        ...

    def torso(self, v: Variable, G: Constraints) -> TorsoFrame:
        """b, e1, e2, e3 from the variables, adding the constraints they need to `G`."""
        ...

    def limb(self, v: Variable, G: Constraints, k: int, limb: Limb, frame: TorsoFrame) -> tuple[ca.SX, ca.SX]:
        """The unit segment vectors x1, x2 of limb `k`, adding the constraints they need to `G`."""
        ...

    def limb_frame(
        self, v: Variable, G: Constraints, limb: Limb, frame: TorsoFrame, x1: ca.SX, x2: ca.SX
    ) -> tuple[ca.SX, ca.SX]:
        """The middle-joint axis y1 and z1 = x1 × y1 of `limb` (joint limits or per-joint torque limits), adding
        the constraints they need to `G`."""
        ...

    def limb_limits(
        self, v: Variable, G: Constraints, limb: Limb, frame: TorsoFrame, x1: ca.SX, x2: ca.SX, y1: ca.SX, z1: ca.SX
    ) -> None:
        """The joint-limit constraints of `limb` (variants I/III) that are constraints, not bounds."""
        ...

    def bounds(self, V: BlockLayout, robot: RobotModel, joint_limits: bool) -> tuple[np.ndarray, np.ndarray]:
        """(lbx, ubx) of the decision vector."""
        ...

    def torso_point(self, frame: TorsoFrame, offset: np.ndarray) -> ca.SX:
        """The world point b + [e1 e2 e3]·offset of a normalised torso-frame `offset` (a root, the torso CoM)."""
        ...


def build_nlp(
    robot: RobotModel,
    task: Task,
    posture: Parameterisation,
    *,
    joint_limits: bool,
    weights: ObjectiveWeights,
    friction: FrictionModel,
    torque_limits: TorqueLimits,
) -> PostureNLP:
    """The posture NLP of `posture`'s parameterisation for the structure of `task` (its numbers are parameters).
    `torque_limits`: False, True (the limb moments as 3-vectors) or "joints" (`solvers.nlp.joint_torques`)."""
    H, M = robot.height, robot.total_mass
    torque_limits = check_torque_limits(torque_limits)
    has_torques = weights.torque > 0 or torque_limits is not False
    per_joint = torque_limits == "joints"
    frames = joint_limits or per_joint  # the middle-joint axes y1 are needed
    limbs = [robot.limbs[n] for n in LIMB_NAMES]
    V = BlockLayout()
    posture.declare(V, robot, frames, lambda n: add_wrench_variables(V, task, n, has_torques))
    P = task_parameters(task)
    w = ca.SX.sym("w", V.size)
    p = ca.SX.sym("p", P.size)

    def v(name: str) -> ca.SX:
        return w[V[name]]

    def par(name: str) -> ca.SX:
        return p[P[name]]

    G = Constraints()
    frame = posture.torso(v, G)
    com = (robot.torso.mass / M) * posture.torso_point(frame, np.divide(robot.torso.com_offset, H))
    sums = Sums()
    mu_scale = friction_factor(friction)
    for k, limb in enumerate(limbs):
        lt = task.limbs[limb.name]
        flat_sole = lt.mode == "contact" and lt.contact_type == "patch"
        polygon = joint_limits and flat_sole and limb.sole_polygon is not None and limb.ankle is not None
        x1, x2 = posture.limb(v, G, k, limb, frame)
        root = posture.torso_point(frame, np.divide(limb.root_offset, H))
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
            torque_limits=torque_limits is True,
            sums=sums,
            cop_square=not polygon,
        )
        if frames:
            y1, z1 = posture.limb_frame(v, G, limb, frame, x1, x2)
        if per_joint:
            torso = (frame.e1, frame.e2, frame.e3)
            t1, t2 = v(f"{limb.name}.t1"), v(f"{limb.name}.t2")
            add_joint_torque_limits(G, limb, robot.weight * H, torso, x1, y1, z1, t1, t2)
        if joint_limits:
            posture.limb_limits(v, G, limb, frame, x1, x2, y1, z1)
            if flat_sole:
                N = ca.reshape(par(f"{limb.name}.N"), 3, 3).T  # rows Nx, Ny, Nz
                normal = N[2, :].T
                add_ankle_limits(G, limb, normal, x2, y1)
                if polygon:
                    Tl, F = v(f"{limb.name}.T"), v(f"{limb.name}.F")
                    moment = Tl[0] * N[0, :].T + Tl[1] * N[1, :].T + Tl[2] * normal
                    add_sole_polygon(G, limb, H, normal, x2, y1, moment, ca.dot(F, normal))
    add_equilibrium(G, task, com, sums)  # masses are normalised: Σ m̂ = 1, so com_sum is the CoM
    lbx, ubx = posture.bounds(V, robot, joint_limits)
    return PostureNLP(
        w=w,
        p=p,
        f=objective(weights, frame.b, sums),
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


@dataclass(frozen=True)
class NLPBuilder:
    """The NLP builder of one parameterisation: `builder(robot, task, *, joint_limits, weights, friction,
    torque_limits)` → `PostureNLP` for the structure of `task` (its numbers become parameters)."""

    posture: Parameterisation

    def __call__(
        self,
        robot: RobotModel,
        task: Task,
        *,
        joint_limits: bool = False,
        weights: ObjectiveWeights = ObjectiveWeights(),
        friction: FrictionModel = "inscribed",
        torque_limits: TorqueLimits = False,
    ) -> PostureNLP:
        return build_nlp(
            robot,
            task,
            self.posture,
            joint_limits=joint_limits,
            weights=weights,
            friction=friction,
            torque_limits=torque_limits,
        )


def parameter_vector(nlp: PostureNLP, task: Task) -> np.ndarray:
    """Numeric parameter vector of `task` for a problem built for its structure (any formulation)."""
    pv = np.zeros(nlp.parameters.size)
    for n, lt in task.limbs.items():
        if f"{n}.P" in nlp.parameters:
            nlp.parameters.put(pv, f"{n}.P", lt.point)
        if f"{n}.N" in nlp.parameters:
            nlp.parameters.put(pv, f"{n}.N", lt.frame.reshape(-1))
            nlp.parameters.put(pv, f"{n}.mu", np.array([lt.friction]))
    return pv
