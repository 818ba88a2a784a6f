"""The PyBullet hold test: place the robot at a solution and check that it stays there under its own torques.

Two phases, each from rest at the solution's posture in a fresh simulation:

1. **Open loop** (`simulate_open_loop`, `HoldSettings.open_loop_s` = 30 ms): the joints get the feed-forward
   τ_ff alone, PD off. A true static equilibrium does not accelerate; a torque error does, at once. The
   generalized accelerations, fitted from 10 ms on (the contacts engage in the first milliseconds), times the
   floating-base mass matrix give the unbalanced joint torques ê [N·m]: the part of the feed-forward that
   neither gravity nor a change of the contact forces balances. Their share Σ|ê| / Σ|τ_ff| is a criterion.
   Over ten seeds of the six canonical tasks and a ramp it reads 0.01-0.63 % (a posture with no friction
   margin slips and reads more); a feed-forward scaled by 0.9 or 1.1 reads 1.3-12 % (README, "PyBullet
   verification").
2. **Hold** (`simulate_hold`, 2 s): torque control on every joint (PyBullet's default velocity motors are
   disabled), τ = τ_ff + kp·(q* − q) − kd·q̇, clipped to the joint's torque limit, with q* the solution's
   angles and τ_ff its joint torques projected on the joint axes (`eval.verify.angles`). The ankle joints of
   a contact foot get the feed-forward of the solution's contact torque (−T projected on their axes) plus the
   PD; a foot in the air gets the PD only (its CoM lies on the ankle axes, so it needs no feed-forward).

Gains (`HoldSettings`): kp = 600 N·m/rad on every joint, kd = 0.3 N·m·s/rad (3 on the ankles of contact feet),
at 2 kHz. The PD must be stiffer than the posture's gravitational (negative) stiffness, or an exact static
equilibrium is still an unstable one: standing on one foot is an inverted pendulum of M·g·h ≈ 150 N·m/rad about
the ankle, and the ankle-knee-hip chain in series needs several times that per joint. Measured on the six
canonical tasks: with kp = 30 the quadrupeds hold (drift ≤ 1.1 mm, 0.3°, PD share 3-4 %), but standing tips
over with a time constant of ≈ 0.3 s and single_support / pick_object fall within 1 s although the feed-forward
is right (PD share 1-2 % at t = 0.1 s); kp = 300 still lets single_support sway by 1.5°. So a stiff PD holds
a posture whatever a 10-20 % feed-forward error; the open-loop phase is what judges the feed-forward. The PD
share of the applied torque, Σ|τ_pd| / Σ|τ_ff + τ_pd| over the final window, is a criterion too: where the
contacts cannot redistribute the error it is symmetric (a feed-forward scaled by 1 ± δ leaves the PD about δ of
the applied torque either way; standing ×0.8 / ×1.2: 14.1 % / 13.6 %); on friction-limited multi-contact
postures it is not (stairs_walls: 34.9 % / 7.1 %: more torque presses the hands harder on their walls, less
torque needs friction they do not have). It reads 100 % without feed-forward. kd stays small because the
damping is explicit: kd·dt/I must stay well below 2 for the lightest joint inertia (an arm's axial inertia
≈ 4e-4 kg·m²).
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy.spatial.transform import Rotation

from eval.verify._pybullet import connect, load_pybullet
from eval.verify.angles import Posture
from eval.verify.scene import Surface, create_scene
from eval.verify.urdf import end_link_name, joint_names, root_joints, write_urdf
from solvers.atomic import atomic_path
from solvers.robots.model import LIMB_NAMES, RobotModel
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
        open_loop_s: length of the open-loop phase (feed-forward only, PD off) [s].
        open_loop_fit_from_s: the open-loop accelerations are fitted from this time on [s]; the first
            milliseconds, in which the contacts engage, are left out.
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
    open_loop_s: float = 0.03
    open_loop_fit_from_s: float = 0.01

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)


def _load_robot(pb: Any, client: int, robot: RobotModel, post: Posture) -> tuple[Path, int, np.ndarray]:
    """Load the robot's URDF with its base link frame at the posture's base pose.

    Returns (URDF path, body id, the base link's CoM in its own frame [m]). PyBullet places a body by its base
    *inertial* frame, so the pose is corrected by the base CoM offset after loading.
    """
    urdf = write_urdf(robot, post.hand_offsets)
    quat = Rotation.from_matrix(post.base_rotation).as_quat().tolist()
    body = pb.loadURDF(
        str(urdf),
        post.base_position.tolist(),
        quat,
        useFixedBase=False,
        flags=pb.URDF_USE_INERTIA_FROM_FILE,
        physicsClientId=client,
    )
    local_com = np.asarray(pb.getDynamicsInfo(body, -1, physicsClientId=client)[3])
    com0 = post.base_position + post.base_rotation @ local_com
    pb.resetBasePositionAndOrientation(body, com0.tolist(), quat, physicsClientId=client)
    return urdf, body, local_com


def in_plane_displacement(d: np.ndarray, normal: np.ndarray) -> float:
    """|d − n (d·n)| [m]: the part of a contact point's displacement d [m] in the surface plane of unit normal n
    (the slip; sinking into or lifting off the surface is not slip)."""
    return float(np.linalg.norm(d - normal * float(d @ normal)))


def _angle_between(Ra: np.ndarray, Rb: np.ndarray) -> float:
    """Rotation angle [rad] of Ra⁻¹·Rb."""
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return float(math.acos(max(-1.0, min(1.0, c))))


@dataclass
class _Sim:
    """A PyBullet client with the scene and the robot placed at the posture, at rest, motors off."""

    pb: Any
    client: int
    body: int
    urdf: Path
    local_com: np.ndarray
    names: list[str]  # URDF joint names, in `joint_names(robot)` order
    jidx: list[int]
    q_ref: np.ndarray  # [rad]
    tau_ff: np.ndarray  # [N·m]
    limits: np.ndarray  # [N·m]
    contact_ankle: np.ndarray  # bool per joint: an ankle joint of a contact foot
    link_index: dict[str, int]
    link_name: dict[int, str]
    expected: dict[str, tuple[int, int]]  # contact limb → (link index, surface body)
    mu_used: dict[str, float]
    end_links: dict[str, int]
    surface_name: dict[int, str]

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        """Base point b [m] and world←torso rotation of the torso link."""
        pos, orn = self.pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        R = Rotation.from_quat(orn).as_matrix()
        return np.asarray(pos) - R @ self.local_com, R

    def end_positions(self) -> dict[str, np.ndarray]:
        states = self.pb.getLinkStates(
            self.body, [self.end_links[n] for n in LIMB_NAMES], computeForwardKinematics=1, physicsClientId=self.client
        )
        return {n: np.asarray(st[4]) for n, st in zip(LIMB_NAMES, states, strict=True)}

    def joint_states(self) -> tuple[np.ndarray, np.ndarray]:
        states = self.pb.getJointStates(self.body, self.jidx, physicsClientId=self.client)
        return np.array([s[0] for s in states]), np.array([s[1] for s in states])

    def owner(self, link: int, other: int) -> str | None:
        """The contact limb whose expected contact is (robot link `link`, body `other`), or None."""
        return next((n for n, (li, sb) in self.expected.items() if li == link and sb == other), None)

    def apply(self, tau: np.ndarray) -> None:
        self.pb.setJointMotorControlArray(
            self.body, self.jidx, self.pb.TORQUE_CONTROL, forces=tau.tolist(), physicsClientId=self.client
        )
        self.pb.stepSimulation(physicsClientId=self.client)


def reset_world(
    pb: Any, client: int, gravity: float, settings: HoldSettings, surfaces: list[Surface]
) -> dict[str, int]:
    """An empty world in `client`: gravity [m/s²] along −z, `settings`' time step and solver iterations, cone
    friction, deterministic contact pairs, then the scene's `surfaces`; returns their body ids by name."""
    pb.resetSimulation(physicsClientId=client)
    pb.setGravity(0.0, 0.0, -gravity, physicsClientId=client)
    pb.setPhysicsEngineParameter(
        fixedTimeStep=settings.dt,
        numSubSteps=0,
        enableConeFriction=1,
        numSolverIterations=settings.solver_iterations,
        deterministicOverlappingPairs=1,
        physicsClientId=client,
    )
    return create_scene(pb, client, surfaces)


@contextlib.contextmanager
def _simulation(
    sol: Solution,
    robot: RobotModel,
    post: Posture,
    surfaces: list[Surface],
    *,
    feedforward: bool,
    friction_scale: float,
    settings: HoldSettings,
    gui: bool = False,
    ignore_collisions: tuple[tuple[str, str], ...] = (),
) -> Iterator[_Sim]:
    """Connect, build the scene, place the robot at `post` at rest (velocity motors off); disconnect on exit."""
    pb = load_pybullet()
    client = connect(gui)
    if client < 0:
        raise RuntimeError("cannot connect to PyBullet")
    try:
        scene_ids = reset_world(pb, client, robot.gravity, settings, surfaces)
        urdf, body, local_com = _load_robot(pb, client, robot, post)
        n_joints = pb.getNumJoints(body, physicsClientId=client)
        info = [pb.getJointInfo(body, j, physicsClientId=client) for j in range(n_joints)]
        index = {i[1].decode(): i[0] for i in info}
        link_index = {i[12].decode(): i[0] for i in info}
        names = joint_names(robot)
        jidx = [index[n] for n in names]
        q_ref = np.array([post.angles[n] for n in names])
        tau_ff = np.array([post.feedforward[n] for n in names]) if feedforward else np.zeros(len(names))
        contact_ankle = np.array(["_end_" in n and sol.limbs[n.split("_")[0]].mode == "contact" for n in names])
        limits = np.array([robot.limbs[n.split("_")[0]].torque_limit for n in names])
        if not settings.joint_limits:
            for j in jidx:
                pb.changeDynamics(body, j, jointLowerLimit=-10.0, jointUpperLimit=10.0, physicsClientId=client)
        for j, q in zip(jidx, q_ref, strict=True):
            pb.resetJointState(body, j, float(q), 0.0, physicsClientId=client)
        pb.setJointMotorControlArray(body, jidx, pb.VELOCITY_CONTROL, forces=[0.0] * len(jidx), physicsClientId=client)
        for link in [-1, *range(len(info))]:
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
        expected: dict[str, tuple[int, int]] = {}
        mu_used: dict[str, float] = {}
        for s in surfaces:
            for n in s.limbs:
                li = link_index[end_link_name(robot.limbs[n])]
                expected[n] = (li, scene_ids[s.name])
                mu_used[n] = float(sol.limbs[n].friction) * friction_scale
                pb.changeDynamics(body, li, lateralFriction=mu_used[n], physicsClientId=client)
        for s in surfaces:  # a foot on a stone that dips into the ground does not collide with the ground
            for n in s.clear_of:
                pb.setCollisionFilterPair(
                    body, scene_ids[s.name], link_index[end_link_name(robot.limbs[n])], -1, 0, physicsClientId=client
                )
        for link, surf in ignore_collisions:  # diagnostic only: (robot link, surface name) pairs
            pb.setCollisionFilterPair(body, scene_ids[surf], link_index.get(link, -1), -1, 0, physicsClientId=client)
        yield _Sim(
            pb=pb,
            client=client,
            body=body,
            urdf=urdf,
            local_com=local_com,
            names=names,
            jidx=jidx,
            q_ref=q_ref,
            tau_ff=tau_ff,
            limits=limits,
            contact_ankle=contact_ankle,
            link_index=link_index,
            link_name={v: k for k, v in link_index.items()} | {-1: "torso"},
            expected=expected,
            mu_used=mu_used,
            end_links={n: link_index[end_link_name(robot.limbs[n])] for n in LIMB_NAMES},
            surface_name={v: k for k, v in scene_ids.items()},
        )
    finally:
        pb.disconnect(physicsClientId=client)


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
    t_wall = time.perf_counter()
    with _simulation(
        sol,
        robot,
        post,
        surfaces,
        feedforward=feedforward,
        friction_scale=friction_scale,
        settings=settings,
        gui=gui,
        ignore_collisions=ignore_collisions,
    ) as sim:
        return run_hold(sim, sol, duration_s, settings, image, unexpected_force_n, t_wall)


def run_hold(
    sim: _Sim,
    sol: Solution,
    duration_s: float,
    settings: HoldSettings,
    image: str | Path | None,
    unexpected_force_n: float,
    t_wall: float,
) -> dict[str, Any]:
    """The hold run in a prepared simulation `sim` (`simulate_hold`; also the original URDF's verifier)."""
    pb, client, body, names = sim.pb, sim.client, sim.body, sim.names
    q_ref, tau_ff, limits = sim.q_ref, sim.tau_ff, sim.limits
    kp = np.where(sim.contact_ankle, settings.ankle_kp, settings.kp)
    kd = np.where(sim.contact_ankle, settings.ankle_kd, settings.kd)
    kd_cap = getattr(sim, "kd_cap", None)  # per joint, where a simulation bounds the explicit damping
    if kd_cap is not None:
        kd = np.minimum(kd, kd_cap)
    contact_limbs = [n for n in LIMB_NAMES if sol.limbs[n].mode == "contact"]
    link_name, surface_name = sim.link_name, sim.surface_name
    b0, R0 = sim.base_pose()
    p0 = sim.end_positions()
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
    pd_abs = applied_abs = 0.0
    saturated: set[str] = set()
    for step in range(n_steps):
        q, qd = sim.joint_states()
        tau_pd = kp * (q_ref - q) - kd * qd
        tau = np.clip(tau_ff + tau_pd, -limits, limits)
        for k in np.flatnonzero(np.abs(tau_ff + tau_pd) > limits):
            saturated.add(names[k])
        sim.apply(tau)
        in_window = step >= window_start
        if in_window:
            pd_abs += float(np.abs(tau_pd).sum())
            applied_abs += float(np.abs(tau_ff + tau_pd).sum())
        if step % settings.sample_every and step != n_steps - 1:
            continue
        t = (step + 1) * settings.dt
        b, R = sim.base_pose()
        max_drift = max(max_drift, float(np.linalg.norm(b - b0)))
        max_rot = max(max_rot, _angle_between(R0, R))
        ends = sim.end_positions()
        for n in contact_limbs:
            nz = np.asarray(sol.limbs[n].surface_frame)[2]
            max_slip[n] = max(max_slip[n], in_plane_displacement(ends[n] - p0[n], nz))
        seen = dict.fromkeys(contact_limbs, False)
        per_limb = {n: np.zeros(3) for n in contact_limbs}
        total = np.zeros(3)
        normal_sum = 0.0
        for c in pb.getContactPoints(bodyA=body, physicsClientId=client):
            link, other, fn = c[3], c[2], c[9]
            f = fn * np.asarray(c[7]) + c[10] * np.asarray(c[11]) + c[12] * np.asarray(c[13])
            total += f
            normal_sum += fn
            owner = sim.owner(link, other)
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
    b, R = sim.base_pose()
    out: dict[str, Any] = {
        "urdf": str(sim.urdf),
        "n_steps": n_steps,
        "mu_used": sim.mu_used,
        "base_drift_m": max_drift,
        "final_base_drift_m": float(np.linalg.norm(b - b0)),
        "base_rotation_deg": math.degrees(max_rot),
        "final_base_rotation_deg": math.degrees(_angle_between(R0, R)),
        "slip_m": max_slip,
        "contact_fraction": {n: present[n] / max(n_samples, 1) for n in contact_limbs},
        "contact_lost_at_s": lost_at,
        "unexpected_contacts": [{"link": k[0], "surface": k[1], **v} for k, v in sorted(unexpected.items())],
        "pd_share": pd_abs / max(applied_abs, 1e-12),
        "pybullet_forces": {n: (force_acc[n] / max(n_samples, 1)).tolist() for n in contact_limbs},
        "total_force": (total_acc / max(n_samples, 1)).tolist(),
        "normal_force_sum": normal_acc / max(n_samples, 1),
        "saturated_joints": sorted(saturated),
        "final_pd_torques": dict(zip(names, map(float, tau_pd), strict=True)),
        "final_angles": dict(zip(names, map(float, sim.joint_states()[0]), strict=True)),
    }
    if image is not None:
        _render(pb, client, sol, Path(image))
        out["image"] = str(image)
    out["sim_wall_time_s"] = time.perf_counter() - t_wall
    return out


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
                    frame_origin(f"{n}_{root_joints(robot.limbs[n])[0]}_link"),
                    frame_origin(f"{n}_lower"),
                    frame_origin(end_link_name(robot.limbs[n])),
                ]
            )
            for n in LIMB_NAMES
        }
    finally:
        pb.disconnect(physicsClientId=client)


def simulate_open_loop(
    sol: Solution,
    robot: RobotModel,
    post: Posture,
    surfaces: list[Surface],
    *,
    feedforward: bool = True,
    friction_scale: float,
    settings: HoldSettings,
    ignore_collisions: tuple[tuple[str, str], ...] = (),
) -> dict[str, Any]:
    """The open-loop phase: the posture from rest under its feed-forward alone (PD off).

    For `settings.open_loop_s` the joints get τ_ff only. The generalized velocities v(t) (torso angular and
    linear velocity in the torso frame, then the joint rates) are fitted by a line over
    [`settings.open_loop_fit_from_s`, `settings.open_loop_s`], which leaves out the first milliseconds in
    which the contacts engage; its slope is the generalized acceleration a. The unbalanced generalized force
    is ê = M(q*)·a, M the floating-base mass matrix at the posture, and its joint rows [N·m] are the part of
    the joint torques that neither gravity nor a change of the contact forces balances. An exact static
    equilibrium gives ê ≈ 0; a feed-forward error e gives the share of e that the contacts cannot absorb.

    Returns the raw measurements: "unbalanced_torques_nm" per joint, "unbalanced_share" = Σ|ê_j| / Σ|τ_ff,j|,
    the largest joint excursion [rad] and base drift [m] over the window, and the feed-forward it used.
    """
    with _simulation(
        sol,
        robot,
        post,
        surfaces,
        feedforward=feedforward,
        friction_scale=friction_scale,
        settings=settings,
        ignore_collisions=ignore_collisions,
    ) as sim:
        return run_open_loop(sim, settings)


def run_open_loop(sim: _Sim, settings: HoldSettings) -> dict[str, Any]:
    """The open-loop phase in a prepared simulation `sim` (`simulate_open_loop`)."""
    pb, client, body = sim.pb, sim.client, sim.body
    M = np.asarray(pb.calculateMassMatrix(body, sim.q_ref.tolist(), physicsClientId=client))
    n_steps = max(2, round(settings.open_loop_s / settings.dt))
    b0, _ = sim.base_pose()
    tau = np.clip(sim.tau_ff, -sim.limits, sim.limits)
    t, v = [], []
    max_dq = max_db = 0.0
    for step in range(n_steps):
        sim.apply(tau)
        q, qd = sim.joint_states()
        b, R = sim.base_pose()
        lin, ang = pb.getBaseVelocity(body, physicsClientId=client)
        t.append((step + 1) * settings.dt)
        v.append(np.concatenate([R.T @ np.asarray(ang), R.T @ np.asarray(lin), qd]))
        max_dq = max(max_dq, float(np.abs(q - sim.q_ref).max()))
        max_db = max(max_db, float(np.linalg.norm(b - b0)))
    t_arr, v_arr = np.asarray(t), np.asarray(v)
    fit = t_arr >= min(settings.open_loop_fit_from_s, t_arr[-2])
    design = np.column_stack([np.ones(int(fit.sum())), t_arr[fit]])
    accel = np.linalg.lstsq(design, v_arr[fit], rcond=None)[0][1]
    unbalanced = (M @ accel)[6:]
    ff_abs = float(np.abs(tau).sum())
    share = float(np.abs(unbalanced).sum()) / ff_abs if ff_abs > 0 else math.inf
    return {
        "unbalanced_torques_nm": dict(zip(sim.names, map(float, unbalanced), strict=True)),
        "unbalanced_share": share,
        "max_joint_excursion_rad": max_dq,
        "max_base_drift_m": max_db,
        "feedforward_abs_sum_nm": ff_abs,
    }
