"""The robot's own URDF in PyBullet, at a solved posture (the first half of the verification on the original
file; the hold test is not written yet).

`prepare_urdf` writes a copy that PyBullet can read without changing the robot: `package://` mesh URIs become
absolute paths (PyBullet resolves them only while the file lies inside its package tree), and a link without
`<inertial>` gets an explicit zero one (PyBullet would give it 1 kg, pinocchio and the URDF spec 0; the defect
is reported by `solvers.robots`). Kinematic tree, masses, CoMs and inertias are the file's. It is loaded with
`URDF_USE_INERTIA_FROM_FILE` (without it PyBullet recomputes inertias from the collision shapes, 60-100 % off)
and without `URDF_MERGE_FIXED_LINKS`: merged, PyBullet's gravity torques differ from pinocchio's by 6.4 N·m
(G1 waist roll) and 20 N·m (Talos torso_2) at a random posture; unmerged they agree to 1e-12. PyBullet places
a base by its inertial frame, so `place_robot` converts the root link's pose into it.
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eval.verify._pybullet import _fds_to_devnull, load_pybullet
from solvers.robots.catalog import package_dirs_for

ZERO_INERTIAL = (
    '<inertial><origin xyz="0 0 0" rpy="0 0 0"/><mass value="0"/>'
    '<inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial>'
)


def _resolve_package_uri(uri: str, package_dirs: list[str]) -> str:
    rel = uri.removeprefix("package://")
    for d in package_dirs:
        if (Path(d) / rel).exists():
            return str(Path(d) / rel)
    return uri


@dataclass(frozen=True)
class ContactPad:
    """A box collision shape added to a link of the loaded copy (a contact pad of the scene, not of the robot:
    no mass, no inertia): its centre [m] and orientation (URDF roll, pitch, yaw [rad]) in the link's URDF
    frame, and its full size [m]. The file's own shapes are kept, except those of the links `replaces` names
    (a flat sole in place of a foot's collision mesh)."""

    link: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    size: tuple[float, float, float]
    replaces: tuple[str, ...] = ()

    def element(self) -> ET.Element:
        xyz, rpy, size = (" ".join(f"{v:.9g}" for v in t) for t in (self.xyz, self.rpy, self.size))
        return ET.fromstring(
            f'<collision name="mol_env_contact_pad"><origin xyz="{xyz}" rpy="{rpy}"/>'
            f'<geometry><box size="{size}"/></geometry></collision>'
        )


def prepare_urdf(source: str | Path, out_dir: str | Path, pads: tuple[ContactPad, ...] = ()) -> Path:
    """A copy of the URDF `source` in `out_dir` that PyBullet reads as the file means it (see the module
    docstring), with the collision boxes `pads` added to their links; returns its path. Only the new file is
    written."""
    source = Path(source)
    root = ET.parse(source).getroot()
    dirs = package_dirs_for(source)
    for mesh in root.iter("mesh"):
        name = mesh.get("filename", "")
        if name.startswith("package://"):
            mesh.set("filename", _resolve_package_uri(name, dirs))
        elif name and not Path(name).is_absolute():
            mesh.set("filename", str((source.parent / name).resolve()))
    for link in root.iter("link"):
        if link.find("inertial") is None:
            link.insert(0, ET.fromstring(ZERO_INERTIAL))
    links = {link.get("name"): link for link in root.iter("link")}
    for pad in pads:
        for name in (pad.link, *pad.replaces):
            if name not in links:
                raise ValueError(f"contact pad on {pad.link!r}: the URDF has no such link ({name!r})")
        for name in pad.replaces:
            for collision in links[name].findall("collision"):
                links[name].remove(collision)
    for pad in pads:
        links[pad.link].append(pad.element())
    out = Path(out_dir) / f"{source.stem}.pybullet.urdf"
    tmp = out.with_suffix(".tmp")
    tmp.write_text(ET.tostring(root, encoding="unicode"))
    tmp.replace(out)
    return out


@dataclass(frozen=True)
class OriginalRobot:
    """A loaded original URDF: PyBullet `body` id, movable joint name → PyBullet joint index, the indices of
    the links on fixed joints, and the base's inertial frame in the root link frame (position [m], quaternion
    x, y, z, w)."""

    client: int
    body: int
    joints: dict[str, int]
    fixed_links: tuple[int, ...]
    base_inertial_pos: tuple[float, float, float]
    base_inertial_orn: tuple[float, float, float, float]

    @property
    def total_mass(self) -> float:
        """[kg] as PyBullet has it."""
        pb = load_pybullet()
        links = [-1, *self.joints.values(), *self.fixed_links]
        masses = [pb.getDynamicsInfo(self.body, j, physicsClientId=self.client)[0] for j in links]
        return float(sum(masses))


def load_flags() -> int:
    """PyBullet's loadURDF flags for an original file: its inertias; not URDF_MERGE_FIXED_LINKS, which
    misplaces the merged masses."""
    pb = load_pybullet()
    return pb.URDF_USE_INERTIA_FROM_FILE


def load_original(client: int, lumped: Any, work_dir: str | Path, pads: tuple[ContactPad, ...] = ()) -> OriginalRobot:
    """Load `lumped.source` (a `solvers.robots.UrdfRobot`'s file) into the PyBullet `client`, with the contact
    `pads` (none by default)."""
    pb = load_pybullet()
    path = prepare_urdf(lumped.source, work_dir, pads)
    with _fds_to_devnull(1):
        body = pb.loadURDF(str(path), flags=load_flags(), useFixedBase=False, physicsClientId=client)
    joints, fixed = {}, []
    for j in range(pb.getNumJoints(body, physicsClientId=client)):
        info = pb.getJointInfo(body, j, physicsClientId=client)
        if info[2] == pb.JOINT_FIXED:
            fixed.append(j)
        else:
            joints[info[1].decode()] = j
    dyn = pb.getDynamicsInfo(body, -1, physicsClientId=client)
    return OriginalRobot(client, body, joints, tuple(fixed), tuple(dyn[3]), tuple(dyn[4]))  # type: ignore[arg-type]


def place_robot(
    robot: OriginalRobot, root_position: np.ndarray, root_rotation: np.ndarray, q: dict[str, float]
) -> None:
    """Put the root link frame at (`root_position` [m], `root_rotation`, world) and the joints at `q` [rad]."""
    pb = load_pybullet()
    c = robot.client
    orn = _quaternion(root_rotation)
    pos, orn = pb.multiplyTransforms(
        list(root_position), orn, list(robot.base_inertial_pos), list(robot.base_inertial_orn)
    )
    pb.resetBasePositionAndOrientation(robot.body, pos, orn, physicsClientId=c)
    for name, value in q.items():
        if name in robot.joints:
            pb.resetJointState(robot.body, robot.joints[name], float(value), physicsClientId=c)


def link_frame(robot: OriginalRobot, joint: str) -> tuple[np.ndarray, np.ndarray]:
    """(position [m], rotation) in the world of the URDF frame of the child link of `joint`."""
    pb = load_pybullet()
    state = pb.getLinkState(
        robot.body, robot.joints[joint], computeForwardKinematics=True, physicsClientId=robot.client
    )
    rotation = np.asarray(pb.getMatrixFromQuaternion(state[5])).reshape(3, 3)
    return np.asarray(state[4]), rotation


def _quaternion(rotation: np.ndarray) -> list[float]:
    """x, y, z, w of a rotation matrix (Shepperd's method)."""
    m = np.asarray(rotation, dtype=float)
    t = np.trace(m)
    if t > 0:
        s = 2.0 * np.sqrt(1.0 + t)
        return [(m[2, 1] - m[1, 2]) / s, (m[0, 2] - m[2, 0]) / s, (m[1, 0] - m[0, 1]) / s, 0.25 * s]
    i = int(np.argmax(np.diag(m)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = 2.0 * np.sqrt(1.0 + m[i, i] - m[j, j] - m[k, k])
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (m[j, i] + m[i, j]) / s
    q[k] = (m[k, i] + m[i, k]) / s
    q[3] = (m[k, j] - m[j, k]) / s
    return q
