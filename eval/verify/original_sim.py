"""The original URDF in a PyBullet simulation at a real posture (`eval.verify.original_verify`'s half that
touches PyBullet): the scene, the robot's own file placed at rest with its motors off, what counts as a limb's
contact (any link of its end body's subtree), and each contact's collision geometry against its surface.

`_OriginalSim` is the `eval.verify.hold._Sim` that `run_hold` and `run_open_loop` drive: the same hold run and
open-loop phase as for `coman()`'s generated URDF. Units: [m], [N], [N·m], [rad].
"""

from __future__ import annotations

import contextlib
import math
import tempfile
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from eval.verify._pybullet import connect, load_pybullet
from eval.verify.hold import HoldSettings, _Sim, reset_world
from eval.verify.original import ContactPad, OriginalRobot, load_original, place_robot
from eval.verify.scene import Surface

KD_STABILITY = 0.5  # explicit damping: each joint's kd·dt / (its mass-matrix diagonal) stays below this (< 2)
PROBE_DISTANCE = 0.3  # [m] PyBullet's closest-point search radius
# every link, as in the generated URDF's verifier: no damping, no restitution, no rolling or spinning friction
CONTACT_DYNAMICS = {"linearDamping": 0.0, "angularDamping": 0.0, "lateralFriction": 1.0, "restitution": 0.0,
                    "rollingFriction": 0.0, "spinningFriction": 0.0}  # fmt: skip


@dataclass
class OriginalPosture:
    """The verified posture on the original URDF, in the shape `hold_criteria` and `build_report` read:
    `angles` every movable joint [rad], `feedforward` [N·m], `range_violations` the excess over the URDF's
    ranges [rad], and the real posture and statics behind them (`solvers.robots.posture`)."""

    angles: dict[str, float]
    feedforward: dict[str, float]
    range_violations: dict[str, float]
    real: Any
    statics: Any
    solution: Any
    root_position: np.ndarray
    root_rotation: np.ndarray
    sole_frames: dict[str, np.ndarray]


@dataclass
class _OriginalSim(_Sim):
    """A `_Sim` of the original file: contacts of any link of a limb's end subtree count as the limb's, the base
    point is the model's b on the root link, end positions are the contact points."""

    robot: OriginalRobot
    contact_links: dict[str, tuple[int, ...]]
    contact_points: dict[str, tuple[int, np.ndarray]]
    base_point_in_root: np.ndarray
    kd_cap: np.ndarray | None = None
    file_damping: dict[str, float] = field(default_factory=dict)

    def owner(self, link: int, other: int) -> str | None:
        for n, (_, surface) in self.expected.items():
            if surface == other and link in self.contact_links[n]:
                return n
        return None

    def base_pose(self) -> tuple[np.ndarray, np.ndarray]:
        pos, orn = self.pb.getBasePositionAndOrientation(self.body, physicsClientId=self.client)
        R = np.asarray(self.pb.getMatrixFromQuaternion(orn)).reshape(3, 3)  # the base's inertial frame
        R_in = np.asarray(self.pb.getMatrixFromQuaternion(self.robot.base_inertial_orn)).reshape(3, 3)
        R_root = R @ R_in.T
        root = np.asarray(pos) - R_root @ np.asarray(self.robot.base_inertial_pos)
        return root + R_root @ self.base_point_in_root, R

    def end_positions(self) -> dict[str, np.ndarray]:
        out = {}
        for n, (link, local) in self.contact_points.items():
            st = self.pb.getLinkState(self.body, link, computeForwardKinematics=1, physicsClientId=self.client)
            R = np.asarray(self.pb.getMatrixFromQuaternion(st[5])).reshape(3, 3)
            out[n] = np.asarray(st[4]) + R @ local
        return out


def _subtree_links(pb: Any, robot: OriginalRobot, joint: str) -> tuple[int, ...]:
    """PyBullet link indices of the child link of `joint` and every link below it."""
    n = pb.getNumJoints(robot.body, physicsClientId=robot.client)
    parent = {j: pb.getJointInfo(robot.body, j, physicsClientId=robot.client)[16] for j in range(n)}
    top = robot.joints[joint]
    out = []
    for j in range(n):
        k = j
        while k not in (-1, top):
            k = parent[k]
        if k == top:
            out.append(j)
    return tuple(out)


@contextlib.contextmanager
def original_simulation(
    lumped: Any,
    solution: Any,
    post: OriginalPosture,
    surfaces: list[Surface],
    *,
    feedforward_scale: float,
    friction_scale: float,
    settings: HoldSettings,
    pads: tuple[ContactPad, ...] = (),
) -> Iterator[_OriginalSim]:
    """A PyBullet client with the scene and the original URDF placed at `post`, at rest, motors off; `pads`:
    contact pads added to the loaded copy (`eval.verify.original.ContactPad`)."""
    pb = load_pybullet()
    client = connect()
    if client < 0:
        raise RuntimeError("cannot connect to PyBullet")
    work = tempfile.TemporaryDirectory()
    try:
        scene_ids = reset_world(pb, client, lumped.model.gravity, settings, surfaces)
        robot = load_original(client, lumped, work.name, pads)
        body = robot.body
        place_robot(robot, post.root_position, post.root_rotation, post.angles)
        names = sorted(robot.joints, key=robot.joints.__getitem__)  # PyBullet's order (its mass matrix's)
        jidx = [robot.joints[n] for n in names]
        if not settings.joint_limits:
            for j in jidx:
                pb.changeDynamics(body, j, jointLowerLimit=-10.0, jointUpperLimit=10.0, physicsClientId=client)
        pb.setJointMotorControlArray(body, jidx, pb.VELOCITY_CONTROL, forces=[0.0] * len(jidx), physicsClientId=client)
        n_links = pb.getNumJoints(body, physicsClientId=client)
        for link in range(-1, n_links):
            pb.changeDynamics(body, link, physicsClientId=client, **CONTACT_DYNAMICS)
        info = [pb.getJointInfo(body, j, physicsClientId=client) for j in range(n_links)]
        link_index = {i[12].decode(): i[0] for i in info}
        effort = np.array([info[j][10] for j in jidx])
        contact_links, end_links, points = {}, {}, {}
        for name, limb in lumped.limbs.items():
            last = limb.chain.joints[-1]
            end_links[name] = robot.joints[last]
            contact_links[name] = _subtree_links(pb, robot, last)
            points[name] = (robot.joints[last], np.asarray(post.real.contact_points[name]))
        expected, mu_used = {}, {}
        for s in surfaces:
            for n in s.limbs:
                expected[n] = (end_links[n], scene_ids[s.name])
                mu_used[n] = float(solution.limbs[n].friction) * friction_scale
                for li in contact_links[n]:
                    pb.changeDynamics(body, li, lateralFriction=mu_used[n], physicsClientId=client)
            for n in s.clear_of:
                for li in contact_links[n]:
                    pb.setCollisionFilterPair(body, scene_ids[s.name], li, -1, 0, physicsClientId=client)
        q_all = np.array([post.angles.get(n, 0.0) for n in names])
        inertia = np.diag(np.asarray(pb.calculateMassMatrix(body, q_all.tolist(), physicsClientId=client)))[6:]
        file_damping = remove_file_damping(pb, client, body, names, jidx)
        feet = {
            j.name
            for n, limb in lumped.limbs.items()
            if n.endswith("leg") and solution.limbs[n].mode == "contact"
            for j in limb.joints[4:]
        }
        yield _OriginalSim(
            pb=pb,
            client=client,
            body=body,
            urdf=Path(lumped.source),
            local_com=np.asarray(robot.base_inertial_pos),
            names=names,
            jidx=jidx,
            q_ref=q_all,
            tau_ff=feedforward_scale * np.array([post.feedforward.get(n, 0.0) for n in names]),
            limits=np.where(effort > 0, effort, np.inf),
            contact_ankle=np.array([n in feet for n in names]),
            link_index=link_index,
            link_name={v: k for k, v in link_index.items()} | {-1: "root"},
            expected=expected,
            mu_used=mu_used,
            end_links=end_links,
            surface_name={v: k for k, v in scene_ids.items()},
            robot=robot,
            contact_links=contact_links,
            contact_points=points,
            base_point_in_root=np.asarray(lumped.torso_axes).T @ np.asarray(lumped.base_point),
            kd_cap=KD_STABILITY * inertia / settings.dt,
            file_damping=file_damping,
        )
    finally:
        pb.disconnect(physicsClientId=client)
        work.cleanup()


def remove_file_damping(pb: Any, client: int, body: int, names: list[str], jidx: list[int]) -> dict[str, float]:
    """Set each joint's URDF damping (`<dynamics damping>`, PyBullet's `jointDamping` [N·m·s/rad]) to 0, as the
    links' damping (`CONTACT_DYNAMICS`) and the generated URDF's verifier: a velocity term, 0 in statics, that
    PyBullet integrates explicitly on top of the PD's own kd (bounded by `KD_STABILITY`). {joint: the file's
    damping} for the joints that had one. Measured on the iCub (1 N·m·s/rad on every joint): with its own gravity
    torques on a fixed base its wrists drift 0.03 rad in 40 ms at dt 0.5 ms (none at 0.1 ms, none without the
    damping), and standing fell (drift 641 mm) while it holds at dt 0.1 ms."""
    removed = {}
    for name, j in zip(names, jidx, strict=True):
        damping = float(pb.getJointInfo(body, j, physicsClientId=client)[6])
        if damping > 0.0:
            pb.changeDynamics(body, j, jointDamping=0.0, physicsClientId=client)
            removed[name] = damping
    return removed


def contact_geometry(sim: _OriginalSim, solution: Any, surfaces: list[Surface]) -> dict[str, dict[str, Any]]:
    """Per contact limb, at the placed posture: the signed distance [m] of its collision shapes to its surface
    (negative: through it) and the point of its shapes nearest to it, in the end body's frame [m].

    A slab is probed by the plane of its top face (a `GEOM_PLANE` added for the query, then removed): a slab is
    `SLAB_THICKNESS` thin and a few centimetres wide, and shapes that reach more than half its thickness
    through it, or past its edges, read the distance to its other faces (a Talos fingertip 113 mm through the
    wall read 63 mm outside it). Against the plane a convex shape gives its support point along the normal at
    any depth; at the placement the contact point is the slab's target, on its top face."""
    from scipy.spatial.transform import Rotation

    pb, c = sim.pb, sim.client
    ids = {v: k for k, v in sim.surface_name.items()}
    out = {}
    for s in surfaces:
        probe = ids[s.name]
        if s.kind != "ground":
            quat = Rotation.from_matrix(np.asarray(s.frame, dtype=float).T).as_quat().tolist()
            shape = pb.createCollisionShape(pb.GEOM_PLANE, physicsClientId=c)
            probe = pb.createMultiBody(0.0, shape, -1, list(s.point), quat, physicsClientId=c)
        for n in s.limbs:
            best = None
            for li in sim.contact_links[n]:
                for p in pb.getClosestPoints(sim.body, probe, PROBE_DISTANCE, li, -1, physicsClientId=c):
                    if best is None or p[8] < best[8]:
                        best = p
            if best is None:
                out[n] = {"distance_m": math.inf, "point": None}
                continue
            link, _ = sim.contact_points[n]
            st = pb.getLinkState(sim.body, link, computeForwardKinematics=1, physicsClientId=c)
            R = np.asarray(pb.getMatrixFromQuaternion(st[5])).reshape(3, 3)
            local = R.T @ (np.asarray(best[5]) - np.asarray(st[4]))
            out[n] = {"distance_m": float(best[8]), "point": local, "normal_in_body": R.T @ np.asarray(s.frame[2])}
        if probe != ids[s.name]:
            pb.removeBody(probe, physicsClientId=c)
    return out
