"""URDF of a `RobotModel`, generated (never hand-written) for the PyBullet hold test.

Link frames follow `solvers.robots.model`: the torso link frame is the torso frame (e1, e2, e3) at the base point b;
every limb link frame is the limb frame (z1, y1, -x1), so a segment runs along its link's -z axis from the
link origin (proximal joint) to (0, 0, -L) (distal joint).

Chain of one limb (joint names ``<limb>_<joint>``)::

    torso --root_pitch (y)--> <limb>_root_pitch_link --root_roll (x)--> <limb>_root_roll_link
          --root_yaw (z)--> <limb>_upper --middle (y, at -L1)--> <limb>_lower
    feet:  <limb>_lower --end_pitch (y, at -L2)--> <limb>_ankle_link --end_roll (x)--> <limb>_foot
    hands: <limb>_lower --hand (fixed, at -L2)--> <limb>_hand

The three root joints compose as R_torso→limb = Ry(pitch)·Rx(roll)·Rz(yaw) (intrinsic, pitch first), which is
exactly the convention of `solvers.robots.model` (a limb of another `root_order` has its root joints and links
in that order, e.g. root_yaw, root_roll, root_pitch); the middle joint turns about the limb's y axis (y1) with the
robot's sign; the ankle gives R_lower→foot = Ry(end_pitch)·Rx(end_roll).

Mass distribution. Each segment has the model's mass, CoM at u·L along the segment and inertia I about the
axes orthogonal to it (a small axial inertia: half of m·r² for the capsule radius r, at least 1e-4 kg·m²).
The intermediate links of the 3-DOF root and 2-DOF ankle joints and the foot/hand links are near-massless
(`DUMMY_MASS` with `DUMMY_INERTIA`, large enough to keep the PD stable). Their CoMs sit on the joint point
(root, ankle/end point), and their masses are taken from the torso (root links) or from the lower segment
(ankle, foot, hand links) with the CoM of the donor shifted, so that the total mass and the CoM of every
rigid group are exactly the model's: the statics of the URDF and of the model are the same.
(The donors' inertia tensors are not corrected for that shift; it changes the dynamics by < 1e-3.)

End effectors. In the model the end point of the lower segment is the contact point, or for a foot with an
ankle height (`Limb.sole_height`) the ankle, the sole that height below it. A foot is a thin box
of the patch size (2·patch_half_width square, `FOOT_THICKNESS` thick) whose bottom face passes through the
sole point, (0, 0, -sole_height) in the foot frame (the box lies on +z of that point, i.e. on the robot's side
of the surface once the foot is flat). A hand is a sphere of radius `HAND_RADIUS` whose centre is offset from
the end point by `hand_offsets[limb]` (in the lower-segment frame): for a contact the verifier puts it at
P + r·Nz, so the sphere touches the surface exactly at P. Without an offset the sphere sits at +r along the forearm (its
distal surface passes through the end point).

Collision shapes are coarse: capsules of the limb's `segment_radius` around the segments, with no collision shape on
the distal `DISTAL_CLEARANCE` of every lower segment (the foot box / hand sphere stands for the end of the
limb there), and a box inside the torso. Self-collision is not used.
"""

from __future__ import annotations

import hashlib
import math
import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
from scipy.spatial.transform import Rotation

from solvers.atomic import write_text_atomic
from solvers.robots.euler import order_keys
from solvers.robots.model import LIMB_NAMES, Limb, RobotModel

DUMMY_MASS = 0.01  # [kg] mass of each intermediate / end-effector link
DUMMY_INERTIA = 1e-4  # [kg·m²] isotropic inertia of the root intermediate links and the hand links
ANKLE_INERTIA = 2e-3  # [kg·m²] isotropic inertia of the ankle and foot links: a free foot is moved by its ankle
# joints alone, and the explicit PD damping kd·dt/I must stay well below 2 for the ankle gains of `HoldSettings`
FOOT_THICKNESS = 0.01  # [m]
HAND_RADIUS = 0.01  # [m]
DISTAL_CLEARANCE = 0.04  # [m] distal length of a lower segment without collision shape, when the limb sets no
# min_surface_angle; otherwise the length that keeps the capsule off the surface at that angle (`distal_clearance`)
ANKLE_RANGE = 1.5  # [rad] |end_pitch|, |end_roll| bound; the model has no ankle (the foot is flat on its surface)
TORSO_COLLISION_HALF = (0.08, 0.11, 0.19)  # [m] half extents of the torso's collision box, centred on its CoM
MAX_JOINT_VELOCITY = 10.0  # [rad/s] URDF velocity attribute (unused in torque control)

ROOT_JOINTS = ("root_pitch", "root_roll", "root_yaw")
ROOT_AXES = ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0), (0.0, 0.0, 1.0))


def root_joints(limb: Limb) -> tuple[str, str, str]:
    """The root joints in the limb's `root_order`, proximal first (coman()'s `ROOT_JOINTS`), named by their angle's
    slot (`solvers.robots.euler.order_keys`: a proper order's last joint by the axis it leaves out)."""
    return order_keys(limb.root_order)


def root_joint_axes(limb: Limb) -> tuple[tuple[float, float, float], ...]:
    """The root joints' axes in their links, proximal first: the torso axes of the order's roles."""
    return tuple(ROOT_AXES[ROOT_JOINTS.index(f"root_{r}")] for r in limb.root_order)  # type: ignore[misc]


def reference_rpy(limb: Limb) -> tuple[float, float, float] | None:
    """URDF roll-pitch-yaw [rad] of the limb's root reference frame N (`Limb.root_reference`; None: none): a fixed
    joint turns the upper segment's link by it after the root joints."""
    if limb.root_reference is None:
        return None
    rpy = Rotation.from_matrix(np.asarray(limb.root_reference, dtype=float)).as_euler("xyz")
    return (float(rpy[0]), float(rpy[1]), float(rpy[2]))


def joint_names(robot: RobotModel) -> list[str]:
    """The movable joints, in URDF order: per limb the root joints in its order (root_pitch, root_roll,
    root_yaw for pitch-roll-yaw), middle[, end_pitch, end_roll]."""
    out = []
    for name in LIMB_NAMES:
        out += [f"{name}_{j}" for j in (*root_joints(robot.limbs[name]), "middle")]
        if robot.limbs[name].end_effector == "foot":
            out += [f"{name}_end_pitch", f"{name}_end_roll"]
    return out


def end_link_name(limb: Limb) -> str:
    """Name of the link that touches the surface: ``<limb>_foot`` or ``<limb>_hand``."""
    return f"{limb.name}_{limb.end_effector}"


def default_hand_offset(limb: Limb) -> tuple[float, float, float]:
    """Hand-sphere centre in the lower-segment frame [m] when no contact normal is known."""
    return (0.0, 0.0, -limb.lower.length + HAND_RADIUS)


def _f(x: float) -> str:
    v = float(x)
    if v == 0.0:
        return "0"
    return f"{v:.10g}"


def _v(xs: tuple[float, ...] | np.ndarray) -> str:
    return " ".join(_f(x) for x in xs)


def _inertial(mass: float, com: tuple[float, float, float], inertia: tuple[float, float, float]) -> str:
    ixx, iyy, izz = inertia
    return (
        f'    <inertial>\n      <origin xyz="{_v(com)}" rpy="0 0 0"/>\n      <mass value="{_f(mass)}"/>\n'
        f'      <inertia ixx="{_f(ixx)}" ixy="0" ixz="0" iyy="{_f(iyy)}" iyz="0" izz="{_f(izz)}"/>\n'
        "    </inertial>\n"
    )


def _shape(kind: str, geometry: str, xyz: tuple[float, ...], material: str | None = None) -> str:
    mat = f'      <material name="{material}"/>\n' if material else ""
    return (
        f'    <{kind}>\n      <origin xyz="{_v(xyz)}" rpy="0 0 0"/>\n'
        f"      <geometry>{geometry}</geometry>\n{mat}    </{kind}>\n"
    )


def _link(name: str, body: str) -> str:
    return f'  <link name="{name}">\n{body}  </link>\n'


def _dummy_link(name: str, inertia: float = DUMMY_INERTIA) -> str:
    return _link(name, _inertial(DUMMY_MASS, (0.0, 0.0, 0.0), (inertia,) * 3))


def _joint(
    name: str,
    kind: str,
    parent: str,
    child: str,
    xyz: tuple[float, ...],
    axis: tuple[float, ...] | None = None,
    lower: float = 0.0,
    upper: float = 0.0,
    effort: float = 0.0,
    rpy: tuple[float, float, float] = (0.0, 0.0, 0.0),
) -> str:
    out = (
        f'  <joint name="{name}" type="{kind}">\n    <parent link="{parent}"/>\n    <child link="{child}"/>\n'
        f'    <origin xyz="{_v(xyz)}" rpy="{_v(rpy) if any(rpy) else "0 0 0"}"/>\n'
    )
    if kind == "revolute":
        out += (
            f'    <axis xyz="{_v(axis or (0, 0, 1))}"/>\n'
            f'    <limit lower="{_f(lower)}" upper="{_f(upper)}" effort="{_f(effort)}" '
            f'velocity="{_f(MAX_JOINT_VELOCITY)}"/>\n'
        )
    return out + "  </joint>\n"


def distal_clearance(limb: Limb) -> float:
    """Distal length [m] of the lower segment left without collision shape.

    A capsule of radius r whose last cap centre sits d + r from the end point clears a surface that the segment
    leaves at angle φ when (d + r)·sin φ ≥ r; the solver keeps φ ≥ `limb.min_surface_angle`, so d = r/sin φ − r.
    """
    if limb.min_surface_angle <= 0:
        return DISTAL_CLEARANCE
    return limb.segment_radius / math.sin(limb.min_surface_angle) - limb.segment_radius


def _segment_link(
    name: str,
    length: float,
    mass: float,
    com_z: float,
    inertia: float,
    radius: float,
    distal_clear: float,
    material: str,
) -> str:
    axial = max(DUMMY_INERTIA, 0.5 * mass * radius**2)
    body = _inertial(mass, (0.0, 0.0, -com_z), (inertia, inertia, axial))
    body += _shape(
        "visual",
        f'<capsule radius="{_f(radius)}" length="{_f(max(length - 2 * radius, 1e-3))}"/>',
        (0.0, 0.0, -length / 2),
        material,
    )
    top, bottom = radius, length - distal_clear - radius  # capsule cap centres along -z
    if bottom > top:
        body += _shape(
            "collision",
            f'<capsule radius="{_f(radius)}" length="{_f(bottom - top)}"/>',
            (0.0, 0.0, -(top + bottom) / 2),
        )
    return _link(name, body)


def build_urdf(robot: RobotModel, hand_offsets: Mapping[str, tuple[float, float, float]] | None = None) -> str:
    """URDF text of `robot` (deterministic: the same inputs give the same bytes).

    Args:
        robot: the model.
        hand_offsets: limb → hand-sphere centre in that limb's lower-segment frame [m]; default
            `default_hand_offset`.
    """
    hand_offsets = dict(hand_offsets or {})
    torso = robot.torso
    root_mass = 2 * DUMMY_MASS  # pitch and roll links of each root
    donated = root_mass * len(LIMB_NAMES)
    t_mass = torso.mass - donated
    roots = np.array([robot.limbs[n].root_offset for n in LIMB_NAMES])
    t_com = (torso.mass * np.asarray(torso.com_offset) - root_mass * roots.sum(axis=0)) / t_mass
    parts = [
        f'<?xml version="1.0"?>\n<robot name="{robot.name}">\n',
        '  <material name="torso"><color rgba="0.55 0.6 0.7 1"/></material>\n',
        '  <material name="leg"><color rgba="0.3 0.45 0.8 1"/></material>\n',
        '  <material name="arm"><color rgba="0.85 0.5 0.25 1"/></material>\n',
        '  <material name="end"><color rgba="0.15 0.15 0.15 1"/></material>\n',
    ]
    half = TORSO_COLLISION_HALF
    box = f'<box size="{_v(tuple(2 * h for h in half))}"/>'
    parts.append(
        _link(
            "torso",
            _inertial(t_mass, tuple(t_com), torso.inertia)
            + _shape("visual", box, torso.com_offset, "torso")
            + _shape("collision", box, torso.com_offset),
        )
    )
    for name in LIMB_NAMES:
        limb = robot.limbs[name]
        foot = limb.end_effector == "foot"
        material = "leg" if foot else "arm"
        radius = limb.segment_radius
        rng = limb.ranges
        parent = "torso"
        chain, rpy = root_joints(limb), reference_rpy(limb)
        for jname, axis in zip(chain, root_joint_axes(limb), strict=True):
            last = jname == chain[-1] and rpy is None
            child = f"{name}_upper" if last else f"{name}_{jname}_link"
            xyz = limb.root_offset if jname == chain[0] else (0.0, 0.0, 0.0)
            parts.append(
                _joint(
                    f"{name}_{jname}",
                    "revolute",
                    parent,
                    child,
                    xyz,
                    axis,
                    rng[jname].lower,
                    rng[jname].upper,
                    limb.torque_limit,
                )
            )
            if child != f"{name}_upper":
                parts.append(_dummy_link(child))
            parent = child
        if rpy is not None:  # the upper segment's link turned by the reference frame N after the root joints
            parts.append(_joint(f"{name}_root_reference", "fixed", parent, f"{name}_upper", (0.0, 0.0, 0.0), rpy=rpy))
            parent = f"{name}_upper"
        up, lo = limb.upper, limb.lower
        parts.append(
            _segment_link(
                f"{name}_upper",
                up.length,
                up.mass,
                up.com_ratio * up.length,
                up.inertia,
                radius,
                0.0,
                material,
            )
        )
        parts.append(
            _joint(
                f"{name}_middle",
                "revolute",
                f"{name}_upper",
                f"{name}_lower",
                (0.0, 0.0, -up.length),
                (0.0, 1.0, 0.0),
                limb.middle.lower,
                limb.middle.upper,
                limb.torque_limit,
            )
        )
        n_end = 2 if foot else 1  # dummy links hanging at the end point
        lo_mass = lo.mass - n_end * DUMMY_MASS
        lo_com = (lo.mass * lo.com_ratio * lo.length - n_end * DUMMY_MASS * lo.length) / lo_mass
        parts.append(
            _segment_link(
                f"{name}_lower", lo.length, lo_mass, lo_com, lo.inertia, radius, distal_clearance(limb), material
            )
        )
        end = (0.0, 0.0, -lo.length)
        if foot:
            hw = limb.patch_half_width
            parts.append(
                _joint(
                    f"{name}_end_pitch",
                    "revolute",
                    f"{name}_lower",
                    f"{name}_ankle_link",
                    end,
                    (0.0, 1.0, 0.0),
                    -ANKLE_RANGE,
                    ANKLE_RANGE,
                    limb.torque_limit,
                )
            )
            parts.append(_dummy_link(f"{name}_ankle_link", ANKLE_INERTIA))
            parts.append(
                _joint(
                    f"{name}_end_roll",
                    "revolute",
                    f"{name}_ankle_link",
                    f"{name}_foot",
                    (0.0, 0.0, 0.0),
                    (1.0, 0.0, 0.0),
                    -ANKLE_RANGE,
                    ANKLE_RANGE,
                    limb.torque_limit,
                )
            )
            sole = f'<box size="{_v((2 * hw, 2 * hw, FOOT_THICKNESS))}"/>'
            centre = (0.0, 0.0, -limb.sole_height + FOOT_THICKNESS / 2)  # the sole `sole_height` below the ankle
            parts.append(
                _link(
                    f"{name}_foot",
                    _inertial(DUMMY_MASS, (0.0, 0.0, 0.0), (ANKLE_INERTIA,) * 3)
                    + _shape("visual", sole, centre, "end")
                    + _shape("collision", sole, centre),
                )
            )
        else:
            off = np.asarray(hand_offsets.get(name, default_hand_offset(limb)), dtype=float) - np.asarray(end)
            parts.append(_joint(f"{name}_hand", "fixed", f"{name}_lower", f"{name}_hand", end))
            sphere = f'<sphere radius="{_f(HAND_RADIUS)}"/>'
            parts.append(
                _link(
                    f"{name}_hand",
                    _inertial(DUMMY_MASS, (0.0, 0.0, 0.0), (DUMMY_INERTIA,) * 3)
                    + _shape("visual", sphere, tuple(off), "end")
                    + _shape("collision", sphere, tuple(off)),
                )
            )
    parts.append("</robot>\n")
    return "".join(parts)


def write_urdf(
    robot: RobotModel,
    hand_offsets: Mapping[str, tuple[float, float, float]] | None = None,
    directory: str | Path | None = None,
) -> Path:
    """Write `build_urdf(robot, hand_offsets)` to ``<directory>/<name>-<sha1[:12]>.urdf`` (atomically; a file with
    the same content is reused). Default directory: ``<tmp>/mol_env_urdf``."""
    text = build_urdf(robot, hand_offsets)
    digest = hashlib.sha1(text.encode()).hexdigest()[:12]
    folder = Path(directory) if directory is not None else Path(tempfile.gettempdir()) / "mol_env_urdf"
    path = folder / f"{robot.name}-{digest}.urdf"
    if not (path.exists() and path.read_text() == text):
        write_text_atomic(path, text)
    return path


__all__ = [
    "ANKLE_RANGE",
    "DUMMY_INERTIA",
    "DUMMY_MASS",
    "FOOT_THICKNESS",
    "HAND_RADIUS",
    "build_urdf",
    "default_hand_offset",
    "end_link_name",
    "joint_names",
    "root_joints",
    "write_urdf",
]
