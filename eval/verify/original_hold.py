"""A first hold test on the original URDF: flat ground only, the verifier's PD, the real robot's feed-forward.

The solved posture is mapped onto the robot's own joints and its contacts placed on their targets
(`solvers.robots.posture.real_posture(..., place_contacts=True)`); the feed-forward is the real robot's inverse
statics there with the solved contact wrenches (`real_statics`). PyBullet then runs `duration_s` under torque
control, τ = scale·τ_ff + kp (q* − q) − kd q̇ clipped to each joint's effort limit, with
`eval.verify.hold.HoldSettings`'s gains and time step. Reported: the root link's drift [m] and rotation [rad],
and the PD share Σ|τ_pd| / Σ|τ| over the last `window` seconds. Not yet the verifier's full criteria (open
loop phase, contact forces, slabs for contacts off the ground): a task with a contact off z = 0 is refused.
"""

from __future__ import annotations

import math
import tempfile
from dataclasses import dataclass
from typing import Any

import numpy as np

from eval.verify._pybullet import connect, load_pybullet
from eval.verify.hold import HoldSettings
from eval.verify.original import load_original, place_robot
from solvers.errors import InvalidSolutionError

GROUND_TOL = 1e-6  # [m] a contact this close to z = 0 with normal +z is on the ground


@dataclass(frozen=True)
class OriginalHold:
    """Outcome of `hold_on_original`: root link drift [m] and rotation [rad] over the run, the PD share of the
    applied torque over the final window [-], and the feed-forward scale used."""

    drift_m: float
    rotation_rad: float
    pd_share: float
    scale: float


def hold_on_original(
    lumped: Any, solution: Any, *, scale: float = 1.0, duration_s: float = 2.0, settings: HoldSettings | None = None
) -> OriginalHold:
    """Simulate `solution` on the original URDF of `lumped` (a `solvers.robots.UrdfRobot`) on flat ground."""
    import pinocchio

    from solvers.robots.posture import free_flyer_configuration, free_flyer_model, real_posture, real_statics

    for name, ls in solution.limbs.items():
        if ls.mode == "contact" and (abs(ls.joints[2][2]) > GROUND_TOL or ls.surface_frame[2][2] < 1 - 1e-9):
            raise InvalidSolutionError(f"{name}: only contacts on the ground (z = 0, normal +z) are simulated yet")
    st = settings or HoldSettings()
    posture = real_posture(lumped, solution, place_contacts=True)
    statics = real_statics(lumped, solution, posture)
    model = free_flyer_model(lumped.source)
    data = model.createData()
    pinocchio.forwardKinematics(model, data, free_flyer_configuration(model, lumped, solution, posture.q))
    pb = load_pybullet()
    client = connect()
    try:
        pb.setGravity(*np.asarray(solution.gravity, dtype=float).tolist(), physicsClientId=client)
        pb.setTimeStep(st.dt, physicsClientId=client)
        pb.setPhysicsEngineParameter(numSolverIterations=st.solver_iterations, physicsClientId=client)
        ground = pb.createMultiBody(0, pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=client))
        friction = min(ls.friction for ls in solution.limbs.values() if ls.mode == "contact")
        pb.changeDynamics(ground, -1, lateralFriction=friction, physicsClientId=client)
        with tempfile.TemporaryDirectory() as work:
            robot = load_original(client, lumped, work)
        place_robot(robot, data.oMi[1].translation, data.oMi[1].rotation, posture.q)
        return _run(pb, client, robot, posture.q, statics.torques, scale, duration_s, st)
    finally:
        pb.disconnect(client)


def _run(
    pb: Any,
    client: int,
    robot: Any,
    q_target: dict[str, float],
    feedforward: dict[str, float],
    scale: float,
    duration_s: float,
    st: HoldSettings,
) -> OriginalHold:
    names, idx = list(robot.joints), list(robot.joints.values())
    body = robot.body
    pb.setJointMotorControlArray(body, idx, pb.VELOCITY_CONTROL, forces=[0.0] * len(idx), physicsClientId=client)
    target = np.array([q_target.get(n, 0.0) for n in names])
    ff = scale * np.array([feedforward.get(n, 0.0) for n in names])
    effort = np.array([pb.getJointInfo(body, j, physicsClientId=client)[10] for j in idx])
    effort = np.where(effort > 0, effort, np.inf)
    p0, o0 = pb.getBasePositionAndOrientation(body, physicsClientId=client)
    pd_abs = total_abs = 0.0
    steps = round(duration_s / st.dt)
    for k in range(steps):
        states = pb.getJointStates(body, idx, physicsClientId=client)
        q = np.array([s[0] for s in states])
        v = np.array([s[1] for s in states])
        pd = st.kp * (target - q) - st.kd * v
        tau = np.clip(ff + pd, -effort, effort)
        pb.setJointMotorControlArray(body, idx, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=client)
        pb.stepSimulation(physicsClientId=client)
        if (steps - k) * st.dt <= st.window:
            pd_abs += float(np.abs(pd).sum())
            total_abs += float(np.abs(tau).sum())
    p1, o1 = pb.getBasePositionAndOrientation(body, physicsClientId=client)
    dot = min(1.0, abs(float(np.dot(o0, o1))))
    return OriginalHold(
        drift_m=float(np.linalg.norm(np.subtract(p1, p0))),
        rotation_rad=2.0 * math.acos(dot),
        pd_share=pd_abs / total_abs if total_abs > 0 else 0.0,
        scale=scale,
    )
