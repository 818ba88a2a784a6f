"""URDF joint angles, joint axes and feed-forward torques of a vector `Solution` (no PyBullet here).

For each limb the upper-segment frame is R_upper = [z1 | y1 | -x1] (columns, world), with y1 the solution's
`middle_axis` (variants I/III) or, for variant II, `solvers.robots.kinematics.middle_axis`. The root angles are
`solvers.robots.kinematics.root_and_middle_angles` (R_torso→limb = Ry(pitch)·Rx(roll)·Rz(yaw), or the product in
the limb's `root_order`), the lower segment
frame is R_lower = R_upper·Ry(middle). The two ankle angles of a contact foot turn the foot frame
R_foot = R_lower·Ry(end_pitch)·Rx(end_roll) so that its z axis is the surface normal Nz (the sole is flat on
the surface, its yaw about Nz follows from the leg); a foot without contact keeps zero ankle angles.

Feed-forward torques: a revolute joint with world axis a transmits τ = a·t of the Cartesian torque t that the
parent exerts on the child at that joint (all joints of a root or an ankle share one point, so the projection
is exact). Root joints take t = joint_torques[0], the middle joint joint_torques[1], and the ankle joints of a
contact foot t = -contact_torque (the foot is held between the ground, which exerts `contact_torque` at the end
point, and the shank), minus (end point - ankle) × force for a foot with an ankle height (`LimbSolution.ankle`:
the force acts at the sole, below the ankle joints). The axes are those of the solution's posture.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from eval.verify.urdf import ANKLE_RANGE, HAND_RADIUS, default_hand_offset, root_joints
from solvers.errors import InvalidSolutionError
from solvers.robots.euler import AXIS_INDEX
from solvers.robots.kinematics import range_violations, root_and_middle_angles, solution_middle_axis
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.solution import Solution

LENGTH_TOL = 5e-4  # [m] segment lengths, root positions and contact end points vs the robot / task
FRAME_TOL = 1e-4  # [-] orthonormality of frames and axes
MASS_TOL = 1e-6  # [kg]


def rot_x(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def rot_y(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


def rot_z(a: float) -> np.ndarray:
    c, s = np.cos(a), np.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


ROTATION = {"roll": rot_x, "pitch": rot_y, "yaw": rot_z}


@dataclass
class Posture:
    """A solution expressed for the URDF of `eval.verify.urdf`.

    Attributes:
        base_position: torso link frame origin b [m].
        base_rotation: world←torso rotation (columns e1, e2, e3).
        angles: URDF joint name → angle [rad].
        axes: URDF joint name → world axis at the posture.
        feedforward: URDF joint name → feed-forward torque [N·m].
        hand_offsets: hand limb → sphere centre in its lower-segment frame [m].
        range_violations: "<limb>_<joint>" → excess over the joint range [rad] (only the violated ones).
        end_points: limb → end point of the lower segment [m].
        link_frames: "<limb>_upper" / "<limb>_lower" / "<limb>_foot" → world rotation (origin: the joint).
    """

    base_position: np.ndarray
    base_rotation: np.ndarray
    angles: dict[str, float] = field(default_factory=dict)
    axes: dict[str, np.ndarray] = field(default_factory=dict)
    feedforward: dict[str, float] = field(default_factory=dict)
    hand_offsets: dict[str, tuple[float, float, float]] = field(default_factory=dict)
    range_violations: dict[str, float] = field(default_factory=dict)
    end_points: dict[str, np.ndarray] = field(default_factory=dict)
    link_frames: dict[str, np.ndarray] = field(default_factory=dict)


def _bad(msg: str) -> InvalidSolutionError:
    return InvalidSolutionError(f"solution does not match the robot: {msg}")


def check_solution(sol: Solution, robot: RobotModel) -> None:
    """Raise `InvalidSolutionError` when `sol` is not a posture of `robot` (lengths, masses, frames, contacts)."""
    arrays = {"base": sol.base, "torso_frame": sol.torso_frame, "gravity": sol.gravity}
    for name, ls in sol.limbs.items():
        arrays |= {
            f"{name}.joints": ls.joints,
            f"{name}.force": ls.force,
            f"{name}.contact_torque": ls.contact_torque,
            f"{name}.joint_torques": ls.joint_torques,
        }
    for key, a in arrays.items():
        if a is None or not np.all(np.isfinite(np.asarray(a, dtype=float))):
            raise InvalidSolutionError(f"solution field {key!r} is missing or has NaN/inf")
    if set(sol.limbs) != set(LIMB_NAMES):
        raise InvalidSolutionError(f"solution limbs {sorted(sol.limbs)} are not {list(LIMB_NAMES)}")
    if np.linalg.norm(sol.gravity - np.array([0.0, 0.0, -robot.gravity])) > 1e-6:
        raise _bad(f"gravity {sol.gravity.tolist()} is not (0, 0, -{robot.gravity})")
    E = np.asarray(sol.torso_frame, dtype=float)
    if np.max(np.abs(E @ E.T - np.eye(3))) > FRAME_TOL or np.linalg.det(E) < 0:
        raise _bad("torso_frame rows e1, e2, e3 are not a right-handed orthonormal frame")
    if abs(sol.torso_mass - robot.torso.mass) > MASS_TOL:
        raise _bad(f"torso mass {sol.torso_mass} kg, the robot's is {robot.torso.mass} kg")
    for name in LIMB_NAMES:
        limb, ls = robot.limbs[name], sol.limbs[name]
        root_expected = sol.base + E.T @ np.asarray(limb.root_offset)
        if np.linalg.norm(ls.joints[0] - root_expected) > LENGTH_TOL:
            raise _bad(
                f"{name}: root joint at {ls.joints[0].round(4).tolist()} m, the robot puts it at "
                f"{root_expected.round(4).tolist()} m (base + torso_frame · root_offset)"
            )
        ends = (ls.joints[1], ls.lower_end)  # the lower segment ends at the ankle where the limb has one
        for k, seg in enumerate((limb.upper, limb.lower)):
            length = float(np.linalg.norm(ends[k] - ls.joints[k]))
            which = ("upper", "lower")[k]
            if abs(length - seg.length) > LENGTH_TOL:
                raise _bad(f"{name}.{which} segment is {length:.4f} m long, the robot's is {seg.length:.4f} m")
            if len(ls.segments) != 2 or abs(float(ls.segments[k]["mass"]) - seg.mass) > MASS_TOL:
                raise _bad(f"{name}.{which} segment mass differs from the robot's {seg.mass} kg")
        if ls.mode == "contact":
            if ls.surface_frame is None or ls.target is None or not ls.friction or ls.friction <= 0:
                raise InvalidSolutionError(f"{name}: a contact needs target, surface_frame and friction > 0")
            N = np.asarray(ls.surface_frame, dtype=float)
            if np.max(np.abs(N @ N.T - np.eye(3))) > FRAME_TOL or np.linalg.det(N) < 0:
                raise InvalidSolutionError(f"{name}: surface_frame is not a right-handed orthonormal frame")
            if np.linalg.norm(ls.joints[2] - ls.target) > LENGTH_TOL:
                raise _bad(
                    f"{name}: end point {ls.joints[2].round(4).tolist()} m is not on its contact target "
                    f"{np.round(ls.target, 4).tolist()} m"
                )
            if limb.end_effector != "foot" and ls.contact_type == "patch":
                raise _bad(f"{name}: a patch contact on a limb without a sole")
        if ls.middle_axis is not None:
            y1 = np.asarray(ls.middle_axis, dtype=float)
            x1, x2 = ls.directions
            if abs(np.linalg.norm(y1) - 1) > FRAME_TOL or abs(y1 @ x1) > FRAME_TOL or abs(y1 @ x2) > FRAME_TOL:
                raise _bad(f"{name}: middle_axis is not a unit vector orthogonal to both segments")


def posture_from_solution(sol: Solution, robot: RobotModel) -> Posture:
    """Joint angles, axes and feed-forward torques of `sol` for the URDF (see the module docstring)."""
    check_solution(sol, robot)
    E = np.asarray(sol.torso_frame, dtype=float)
    post = Posture(base_position=np.asarray(sol.base, dtype=float).copy(), base_rotation=E.T.copy())
    for name in LIMB_NAMES:
        limb, ls = robot.limbs[name], sol.limbs[name]
        x1, x2 = ls.directions
        y1 = solution_middle_axis(E, x1, x2, limb, ls.middle_axis)
        ang = root_and_middle_angles(E, x1, y1, x2, limb.root)
        for jname, excess in range_violations(ang, limb).items():
            post.range_violations[f"{name}_{jname}"] = excess
        R_upper = np.column_stack([np.cross(x1, y1), y1, -x1])
        R_lower = R_upper @ rot_y(ang["middle"])
        R_torso = post.base_rotation
        # the root joints' world axes, proximal first: the torso's, then turned by the first joint, the segment's
        # (a proper order's last axis is its first's role again, turned by the reference frame N into the segment)
        k1, k2, k3 = root_joints(limb)
        r1, r2, r3 = limb.root_order
        N = np.eye(3) if limb.root_reference is None else np.asarray(limb.root_reference, dtype=float)
        a_first = R_torso[:, AXIS_INDEX[r1]]
        a_second = (R_torso @ ROTATION[r1](ang[k1]))[:, AXIS_INDEX[r2]]
        a_third = (R_upper @ N.T)[:, AXIS_INDEX[r3]] if limb.root_reference is not None else R_upper[:, AXIS_INDEX[r3]]
        t1, t2 = np.asarray(ls.joint_torques, dtype=float)
        for jname, axis, t in (
            (k1, a_first, t1),
            (k2, a_second, t1),
            (k3, a_third, t1),
            ("middle", y1, t2),
        ):
            key = f"{name}_{jname}"
            post.angles[key] = float(ang[jname])
            post.axes[key] = axis
            post.feedforward[key] = float(axis @ t)
        post.end_points[name] = np.asarray(ls.joints[2], dtype=float).copy()
        post.link_frames[f"{name}_upper"] = R_upper
        post.link_frames[f"{name}_lower"] = R_lower
        contact = ls.mode == "contact"
        if limb.end_effector == "foot":
            if contact:
                nz = R_lower.T @ np.asarray(ls.surface_frame, dtype=float)[2]
                pitch = float(np.arctan2(nz[0], nz[2]))
                roll = float(np.arcsin(np.clip(-nz[1], -1.0, 1.0)))
            else:
                pitch = roll = 0.0
            R_ankle = R_lower @ rot_y(pitch)
            R_foot = R_ankle @ rot_x(roll)
            t_end = -np.asarray(ls.contact_torque, dtype=float) if contact else np.zeros(3)
            if contact and ls.ankle is not None:  # the force acts at the sole, below the ankle joints
                t_end = t_end - np.cross(ls.joints[2] - ls.ankle, ls.force)
            for jname, angle, axis in (
                ("end_pitch", pitch, R_lower[:, 1]),
                ("end_roll", roll, R_ankle[:, 0]),
            ):
                key = f"{name}_{jname}"
                post.angles[key] = angle
                post.axes[key] = axis
                post.feedforward[key] = float(axis @ t_end)
                if abs(angle) > ANKLE_RANGE:
                    post.range_violations[key] = abs(angle) - ANKLE_RANGE
            post.link_frames[f"{name}_foot"] = R_foot
        else:
            if contact:
                centre = ls.joints[2] + HAND_RADIUS * np.asarray(ls.surface_frame, dtype=float)[2]
                off = R_lower.T @ (centre - ls.joints[1])
                post.hand_offsets[name] = (float(off[0]), float(off[1]), float(off[2]))
            else:
                post.hand_offsets[name] = default_hand_offset(limb)
    return post
