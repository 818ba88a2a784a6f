"""The PyBullet hold test: place the robot at a solution and check that it stays there under its own torques.

Control: torque control on every joint (PyBullet's default velocity motors are disabled),
τ = τ_ff + kp·(q* − q) − kd·q̇, clipped to the joint's torque limit, with q* the solution's angles and τ_ff its
joint torques projected on the joint axes (`eval.verify.angles`). The ankle joints of a contact foot get the
feed-forward of the solution's contact torque (−T projected on their axes) plus the PD; a foot in the air gets
the PD only (its CoM lies on the ankle axes, so it needs no feed-forward).

Gains (`HoldSettings`): kp = 600 N·m/rad on every joint, kd = 0.3 N·m·s/rad (3 on the ankles of contact feet),
at 2 kHz. The PD must be stiffer than the posture's gravitational (negative) stiffness, or an exact static
equilibrium is still an unstable one: standing on one foot is an inverted pendulum of M·g·h ≈ 150 N·m/rad about
the ankle, and the ankle-knee-hip chain in series needs several times that per joint. Measured on the six
canonical tasks: with kp = 30 the quadrupeds hold (drift ≤ 1.1 mm, 0.3°, PD share 3-4 %), but standing tips
over with a time constant of ≈ 0.3 s and single_support / pick_object fall within 1 s although the feed-forward
is right (PD share 1-2 % at t = 0.1 s); kp = 300 still lets single_support sway by 1.5°. A stiff PD does not
hide a wrong feed-forward: the PD share of the effort (Σ|τ_pd| / Σ(|τ_pd| + |τ_ff|) over the final window) is
a criterion, and without feed-forward it is 100 %. kd stays small because the damping is explicit: kd·dt/I must
stay well below 2 for the lightest joint inertia (an arm's axial inertia ≈ 4e-4 kg·m²).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from eval.verify._pybullet import connect, load_pybullet
from eval.verify.angles import Posture
from eval.verify.scene import Surface, create_scene
from eval.verify.urdf import end_link_name, joint_names, write_urdf
from solvers.atomic import atomic_path
from solvers.robot import LIMB_NAMES, RobotModel
from solvers.solution import Solution


@dataclass(frozen=True)
class HoldSettings:
    """Simulation settings (see the module docstring for the choice of gains).

    Attributes:
        dt: time step [s].
        kp, kd: PD gains of every joint [N·m/rad], [N·m·s/rad].
        ankle_kp, ankle_kd: PD gains of the ankle joints of contact feet.
        window: final interval [s] over which forces and the PD share are averaged.
        sample_every: contacts and poses are read every n steps.
        solver_iterations: PyBullet constraint-solver iterations.
        joint_limits: keep the URDF joint limits active (False: a diagnostic).
        settle_s: contacts may still be engaging before this time [s] (not counted as "lost").
    """

    dt: float = 1.0 / 2000.0
    kp: float = 600.0
    kd: float = 0.3
    ankle_kp: float = 600.0
    ankle_kd: float = 3.0
    window: float = 0.25
    sample_every: int = 4
    solver_iterations: int = 100
    joint_limits: bool = True
    settle_s: float = 0.01

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _load_robot(pb: Any, client: int, robot: RobotModel, post: Posture) -> tuple[Path, int, np.ndarray]:
    """Load the robot's URDF with its base link frame at the posture's base pose.

    Returns (URDF path, body id, the base link's CoM in its own frame [m]). PyBullet places a body by its base
    *inertial* frame, so the pose is corrected by the base CoM offset after loading.
    """
    urdf = write_urdf(robot, post.hand_offsets)
    quat = Rotation.from_matrix(post.base_rotation).as_quat().tolist()
    body = pb.loadURDF(str(urdf), post.base_position.tolist(), quat, useFixedBase=False,
                       flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=client)
    local_com = np.asarray(pb.getDynamicsInfo(body, -1, physicsClientId=client)[3])
    com0 = post.base_position + post.base_rotation @ local_com
    pb.resetBasePositionAndOrientation(body, com0.tolist(), quat, physicsClientId=client)
    return urdf, body, local_com


def _angle_between(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Rotation angle [rad] of Ra⁻¹·Rb."""
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(math.acos(max(-1.0, min(1.0, c))))


def simulate_hold(
    sol: Solution,
    robot: RobotModel,
    post: Posture,
    surfaces: list[Surface],
    *,
    duration_s: float,
    feedforward: bool,
    friction_scale: float,
    settings: HoldSettings,
    image: str | Path | None = None,
    gui: bool = False,
    unexpected_force_n: float = 0.1,
    ignore_collisions: tuple[tuple[str, str], ...] = (),
) -> dict[str, Any]:
    """Run the hold test; returns the raw measurements (see `eval.verify.report` for the criteria)."""
    pb = load_pybullet()

    client = connect(gui)
    if client < 0:
        raise RuntimeError("cannot connect to PyBullet")
    t_wall = time.perf_counter()
    try:
        pb.resetSimulation(physicsClientId=client)
        pb.setGravity(0.0, 0.0, -robot.gravity, physicsClientId=client)
        pb.setPhysicsEngineParameter(
            fixedTimeStep=settings.dt,
            numSubSteps=0,
            enableConeFriction=1,
            numSolverIterations=settings.solver_iterations,
            deterministicOverlappingPairs=1,
            physicsClientId=client,
        )
        scene_ids = create_scene(pb, client, surfaces)
        urdf, body, local_com = _load_robot(pb, client, robot, post)
        index = {
            pb.getJointInfo(body, j, physicsClientId=client)[1].decode(): j
            for j in range(pb.getNumJoints(body, physicsClientId=client))
        }
        link_index = {
            pb.getJointInfo(body, j, physicsClientId=client)[12].decode(): j
            for j in range(pb.getNumJoints(body, physicsClientId=client))
        }
        link_name = {v: k for k, v in link_index.items()} | {-1: "torso"}
        names = joint_names(robot)
        jidx = [index[n] for n in names]
        q_ref = np.array([post.angles[n] for n in names])
        tau_ff = np.array([post.feedforward[n] for n in names]) if feedforward else np.zeros(len(names))
        contact_ankle = np.array(
            ["_end_" in n and sol.limbs[n.split("_")[0]].mode == "contact" for n in names]
        )
        kp = np.where(contact_ankle, settings.ankle_kp, settings.kp)
        kd = np.where(contact_ankle, settings.ankle_kd, settings.kd)
        limits = np.array([robot.limbs[n.split("_")[0]].torque_limit for n in names])
        if not settings.joint_limits:
            for j in jidx:
                pb.changeDynamics(
                    body, j, jointLowerLimit=-10.0, jointUpperLimit=10.0, physicsClientId=client
                )
        for j, q in zip(jidx, q_ref, strict=True):
            pb.resetJointState(body, j, float(q), 0.0, physicsClientId=client)
        pb.setJointMotorControlArray(
            body, jidx, pb.VELOCITY_CONTROL, forces=[0.0] * len(jidx), physicsClientId=client
        )
        for link in [-1, *range(pb.getNumJoints(body, physicsClientId=client))]:
            pb.changeDynamics(
                body,
                link,
                linearDamping=0.0,
                angularDamping=0.0,
                lateralFriction=1.0,
                restitution=0.0,
                rollingFriction=0.0,
                spinningFriction=0.0,
                physicsClientId=client,
            )
        contact_limbs = [n for n in LIMB_NAMES if sol.limbs[n].mode == "contact"]
        expected: dict[str, tuple[int, int]] = {}  # limb → (link index, surface body)
        mu_used: dict[str, float] = {}
        for s in surfaces:
            for n in s.limbs:
                li = link_index[end_link_name(robot.limbs[n])]
                expected[n] = (li, scene_ids[s.name])
                mu_used[n] = float(sol.limbs[n].friction) * friction_scale
                pb.changeDynamics(body, li, lateralFriction=mu_used[n], physicsClientId=client)
        for link, surf in ignore_collisions:  # diagnostic only: (robot link, surface name) pairs
            pb.setCollisionFilterPair(
                body, scene_ids[surf], link_index.get(link, -1), -1, 0, physicsClientId=client
            )
        end_links = {n: link_index[end_link_name(robot.limbs[n])] for n in LIMB_NAMES}
        surface_name = {v: k for k, v in scene_ids.items()}

        def base_pose() -> tuple[np.ndarray, np.ndarray]:
            pos, orn = pb.getBasePositionAndOrientation(body, physicsClientId=client)
            R = Rotation.from_quat(orn).as_matrix()
            return np.asarray(pos) - R @ local_com, R

        def end_positions() -> dict[str, np.ndarray]:
            states = pb.getLinkStates(
                body, [end_links[n] for n in LIMB_NAMES], computeForwardKinematics=1, physicsClientId=client
            )
            return {n: np.asarray(st[4]) for n, st in zip(LIMB_NAMES, states, strict=True)}

        b0, R0 = base_pose()
        p0 = end_positions()
        n_steps = max(1, round(duration_s / settings.dt))
        window_start = n_steps - max(1, round(settings.window / settings.dt))
        max_drift = max_rot = 0.0
        max_slip = dict.fromkeys(contact_limbs, 0.0)
        force_acc = {n: np.zeros(3) for n in contact_limbs}
        total_acc = np.zeros(3)
        normal_acc = 0.0
        present = dict.fromkeys(contact_limbs, 0)
        lost_at: dict[str, float] = {}
        unexpected: dict[tuple[str, str], dict[str, float]] = {}
        n_samples = 0
        pd_abs = ff_abs = 0.0
        saturated: set[str] = set()
        for step in range(n_steps):
            states = pb.getJointStates(body, jidx, physicsClientId=client)
            q = np.array([s[0] for s in states])
            qd = np.array([s[1] for s in states])
            tau_pd = kp * (q_ref - q) - kd * qd
            tau = np.clip(tau_ff + tau_pd, -limits, limits)
            for k in np.flatnonzero(np.abs(tau_ff + tau_pd) > limits):
                saturated.add(names[k])
            pb.setJointMotorControlArray(
                body, jidx, pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=client
            )
            pb.stepSimulation(physicsClientId=client)
            in_window = step >= window_start
            if in_window:
                pd_abs += float(np.abs(tau_pd).sum())
                ff_abs += float(np.abs(tau_ff).sum())
            if step % settings.sample_every and step != n_steps - 1:
                continue
            t = (step + 1) * settings.dt
            b, R = base_pose()
            max_drift = max(max_drift, float(np.linalg.norm(b - b0)))
            max_rot = max(max_rot, _angle_between(R0, R))
            ends = end_positions()
            for n in contact_limbs:
                nz = np.asarray(sol.limbs[n].surface_frame)[2]
                d = ends[n] - p0[n]
                max_slip[n] = max(max_slip[n], float(np.linalg.norm(d - nz * float(d @ nz))))
            seen = dict.fromkeys(contact_limbs, False)
            per_limb = {n: np.zeros(3) for n in contact_limbs}
            total = np.zeros(3)
            normal_sum = 0.0
            for c in pb.getContactPoints(bodyA=body, physicsClientId=client):
                link, other, fn = c[3], c[2], c[9]
                f = fn * np.asarray(c[7]) + c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
                total += f
                normal_sum += fn
                owner = next((n for n, (li, sb) in expected.items() if li == link and sb == other), None)
                if owner is not None:
                    per_limb[owner] += f
                    seen[owner] = seen[owner] or fn > 0
                elif fn > unexpected_force_n or c[8] < -1e-3:
                    key = (link_name.get(link, str(link)), surface_name.get(other, str(other)))
                    rec = unexpected.setdefault(key, {"first_time_s": t, "max_normal_force": 0.0})
                    rec["max_normal_force"] = max(rec["max_normal_force"], float(fn))
            for n in contact_limbs:
                if not seen[n] and n not in lost_at and t > settings.settle_s:
                    lost_at[n] = t
            if in_window:
                n_samples += 1
                total_acc += total
                normal_acc += normal_sum
                for n in contact_limbs:
                    force_acc[n] += per_limb[n]
                    present[n] += int(seen[n])
        b, R = base_pose()
        out: dict[str, Any] = {
            "urdf": str(urdf),
            "n_steps": n_steps,
            "mu_used": mu_used,
            "base_drift_m": max_drift,
            "final_base_drift_m": float(np.linalg.norm(b - b0)),
            "base_rotation_deg": math.degrees(max_rot),
            "final_base_rotation_deg": math.degrees(_angle_between(R0, R)),
            "slip_m": max_slip,
            "contact_fraction": {n: present[n] / max(n_samples, 1) for n in contact_limbs},
            "contact_lost_at_s": lost_at,
            "unexpected_contacts": [
                {"link": k[0], "surface": k[1], **v} for k, v in sorted(unexpected.items())
            ],
            "pd_share": pd_abs / max(pd_abs + ff_abs, 1e-12),
            "pybullet_forces": {n: (force_acc[n] / max(n_samples, 1)).tolist() for n in contact_limbs},
            "total_force": (total_acc / max(n_samples, 1)).tolist(),
            "normal_force_sum": normal_acc / max(n_samples, 1),
            "saturated_joints": sorted(saturated),
            "final_pd_torques": dict(zip(names, map(float, tau_pd), strict=True)),
            "final_angles": dict(
                zip(names, [s[0] for s in pb.getJointStates(body, jidx, physicsClientId=client)], strict=True)
            ),
        }
        if image is not None:
            _render(pb, client, sol, Path(image))
            out["image"] = str(image)
        out["sim_wall_time_s"] = time.perf_counter() - t_wall
        return out
    finally:
        pb.disconnect(physicsClientId=client)


def _render(pb: Any, client: int, sol: Solution, path: Path, size: tuple[int, int] = (640, 480)) -> None:
    """Offscreen TinyRenderer picture of the current state, written as PNG (atomically)."""
    from matplotlib import image as mpimg

    target = sol.com.tolist()
    target[2] = max(target[2] * 0.8, 0.2)
    view = pb.computeViewMatrixFromYawPitchRoll(target, 1.5, 140.0, -20.0, 0.0, 2, physicsClientId=client)
    proj = pb.computeProjectionMatrixFOV(45.0, size[0] / size[1], 0.05, 10.0, physicsClientId=client)
    _, _, rgba, _, _ = pb.getCameraImage(
        size[0], size[1], view, proj, renderer=pb.ER_TINY_RENDERER, physicsClientId=client
    )
    rgb = np.asarray(rgba, dtype=np.uint8).reshape(size[1], size[0], 4)[:, :, :3]
    with atomic_path(path) as tmp:
        mpimg.imsave(tmp, rgb, format="png")


def pybullet_joint_positions(post: Posture, robot: RobotModel) -> dict[str, np.ndarray]:
    """Place the URDF at `post` in a fresh DIRECT client (no simulation step) and read back, per limb, the
    world positions [m] of the root, middle and end joints from PyBullet's forward kinematics."""
    pb = load_pybullet()

    client = connect()
    try:
        _, body, _ = _load_robot(pb, client, robot, post)
        n_joints = pb.getNumJoints(body, physicsClientId=client)
        info = [pb.getJointInfo(body, j, physicsClientId=client) for j in range(n_joints)]
        index = {i[1].decode(): i[0] for i in info}
        link_index = {i[12].decode(): i[0] for i in info}
        for name, q in post.angles.items():
            pb.resetJointState(body, index[name], q, 0.0, physicsClientId=client)

        def frame_origin(link: str) -> np.ndarray:
            st = pb.getLinkState(body, link_index[link], computeForwardKinematics=1, physicsClientId=client)
            return np.asarray(st[4])

        return {
            n: np.stack(
                [
                    frame_origin(f"{n}_root_pitch_link"),
                    frame_origin(f"{n}_lower"),
                    frame_origin(end_link_name(robot.limbs[n])),
                ]
            )
            for n in LIMB_NAMES
        }
    finally:
        pb.disconnect(physicsClientId=client)
