"""A limb's URDF joints in the model's conventions (solvers.robots.model): roles, signs and ranges.

The limb's root order (`Limb.root_order`) is the URDF's own axis order when its three root joints turn about
the three torso axes at the reference (the Talos hips: yaw-roll-pitch) or about a, b, a (a proper Euler order:
the Talos shoulder, yaw-roll-yaw), else pitch-roll-yaw. A proper order reads its angles from the upper
segment's turn from its frame at the reference (`Limb.root_reference`): each angle is then its joint's turn
times the axis's sign, exactly, and its range the joint's URDF range (the middle one must keep one sign). A model angle
(root pitch, roll, yaw in that order; middle) is the geometric angle at the reference configuration plus the
angle of the URDF joint whose axis is that one at the reference, times the sign of that axis against the
model's: with the URDF's order, axes along the torso's and the limb straight at the reference, the model's
ranges are then exactly the URDF's reach. A root axis that no joint has at the reference takes the bounding
box of the model angles over the URDF's root ranges, sampled in the URDF's own axis order. Angles [rad].
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from solvers.errors import InvalidRobotError
from solvers.robots.euler import DEFAULT_ORDER, RootConvention, batch_root_angles, is_proper, is_tait_bryan, order_keys
from solvers.robots.geometry import axis_role, rotations, wrap
from solvers.robots.kinematics import root_and_middle_angles
from solvers.robots.limbs import LimbChain
from solvers.robots.model import RobotModel

ROOT_SAMPLES = 9  # grid points per root joint when mapping its ranges into the model's angles


@dataclass(frozen=True)
class UrdfJoint:
    """One limb joint as the URDF has it: role in the model ("pitch", "roll", "yaw" for root joints by the
    torso axis nearest to theirs at the reference, "middle", "end"), axis in the torso frame at the reference,
    sign against the model's axis, URDF range [rad], effort limit [N·m], tilt of the axis from the torso axis
    [deg], and its angle in the reference configuration [rad] (a model angle changes with q - reference)."""

    name: str
    role: str
    axis: tuple[float, float, float]
    sign: int
    urdf_range: tuple[float, float]
    effort: float
    tilt_deg: float
    reference: float = 0.0


@dataclass(frozen=True)
class UrdfLimb:
    """A limb's URDF facts: its chain, joints, root axis order (proximal first, e.g. ("yaw", "roll", "pitch")),
    the model's ranges before fitting to the NLP and how each was found (`range_method`: "role:<joint>", the
    model angle is that joint's angle plus the reference angle, exact with the other root joints at the
    reference; "bounding_box": no root joint has that role at the reference, `box_ranges` is used; "mapping":
    given by the mapping file), the bounding
    box of the model angles over the URDF's root ranges, the model angles at the reference [rad], and the sole
    rectangle (x_min, x_max, y_min, y_max) [m] around the end point in the torso frame (None: unknown) and the
    half-width of the largest square around the end point inside its support polygon (`sole_half_width`; the
    polygon: `sole_polygon`, counter-clockwise, around the end point in the sole's x, y [m]), the
    z axis of the end link (legs: the sole's normal) in the torso frame at the reference, the root, middle
    and end points there [m] (torso frame, origin at the root link's), and the model's root order
    (`root_order`: `root_axes` when they are a permutation of pitch, roll, yaw or a proper Euler order, else
    pitch-roll-yaw; the model angles, their ranges and `reference_angles` are in it) with its reference frame
    (`root_reference`, a proper order's: `Limb.root_reference`)."""

    chain: LimbChain
    joints: tuple[UrdfJoint, ...]
    root_axes: tuple[str, str, str]
    raw_ranges: dict[str, tuple[float, float]]
    range_method: dict[str, str]
    box_ranges: dict[str, tuple[float, float]]
    reference_angles: dict[str, float]
    end_link: str
    sole: tuple[float, float, float, float] | None
    sole_normal: tuple[float, float, float] = (0.0, 0.0, 1.0)
    points: tuple[tuple[float, float, float], ...] = ()
    sole_half_width: float | None = None
    sole_polygon: tuple[tuple[float, float], ...] | None = None
    root_order: tuple[str, str, str] = DEFAULT_ORDER
    root_reference: tuple[tuple[float, float, float], ...] | None = None

    @property
    def root(self) -> RootConvention:
        """The convention the model angles are read in (`Limb.root`)."""
        branch = 1
        if is_proper(self.root_order) and self.raw_ranges[order_keys(self.root_order)[1]][1] <= 0:
            branch = -1
        return RootConvention(self.root_order, branch, self.root_reference)


def urdf_limb(
    model: Any,
    chain: LimbChain,
    g: dict[str, Any],
    overrides: dict[str, tuple[float, float]],
    reference: dict[str, float],
) -> UrdfLimb:
    x1 = (g["middle"] - g["root"]) / np.linalg.norm(g["middle"] - g["root"])
    lower = g.get("lower_end", g["end"]) - g["middle"]  # to the ankle in the ankle model, else to the end point
    x2 = lower / np.linalg.norm(lower)
    y1 = g["y1"] - x1 * float(g["y1"] @ x1)
    y1 /= np.linalg.norm(y1)
    joints = []
    for i, name in enumerate(chain.joints):
        j = model.getJointId(name)
        axis = g["lines"][name][1]
        role, sign, tilt = axis_role(axis)
        if name == chain.middle:
            role, sign = "middle", (1 if axis @ g["y1"] > 0 else -1)
        elif i > 3:
            role = "end"
        lo, hi = urdf_range(model, j)
        effort = float(model.effortLimit[model.joints[j].idx_v])
        ref_q = reference.get(name, 0.0)
        joints.append(UrdfJoint(name, role, tuple(float(a) for a in axis), sign, (lo, hi), effort, tilt, ref_q))
    root_axes = (joints[0].role, joints[1].role, joints[2].role)
    order = root_axes if is_tait_bryan(root_axes) or is_proper(root_axes) else DEFAULT_ORDER
    reference = None
    if is_proper(order):  # the angles of the turn from the reference frame: zero there
        frame = np.column_stack([np.cross(x1, y1), y1, -x1])
        reference = tuple(tuple(float(v) for v in row) for row in frame)
    conv = RootConvention(order, 1, reference)
    ref = root_and_middle_angles(np.eye(3), x1, y1, x2, conv)
    offsets = [(j.urdf_range[0] - j.reference, j.urdf_range[1] - j.reference) for j in joints[:3]]
    if reference is not None:
        ref |= dict.fromkeys(order_keys(order), 0.0)  # exactly (the numeric angles of the singular identity)
        _check_proper_middle(joints[1], offsets[1])
        conv = RootConvention(order, 1 if joints[1].sign * (offsets[1][0] + offsets[1][1]) > 0 else -1, reference)
    box = _root_ranges(chain, g, x1, y1, ref, offsets, conv)
    raw, method = {}, {}
    if reference is not None:  # each angle is its joint's turn times the axis's sign
        for key, j, (lo, hi) in zip(order_keys(order), joints[:3], offsets, strict=True):
            raw[key], method[key] = tuple(sorted((j.sign * lo, j.sign * hi))), f"joint:{j.name}"
    for key in ("root_pitch", "root_roll", "root_yaw"):
        if key in raw:
            continue
        same = [j for j in joints[:3] if j.role == key.removeprefix("root_")]
        if same:  # the distal joint of that role: with the others at the reference, exactly the model's angle
            j = same[-1]
            raw[key] = tuple(sorted(ref[key] + j.sign * (a - j.reference) for a in j.urdf_range))
            method[key] = f"role:{j.name}"
        else:
            raw[key], method[key] = box[key], "bounding_box"
    mid = joints[3]
    lo, hi = sorted(ref["middle"] + mid.sign * (a - mid.reference) for a in mid.urdf_range)
    raw["middle"], method["middle"] = (lo, hi), f"role:{mid.name}"
    for key, pair in overrides.items():
        raw[key], method[key] = pair, "mapping"
    normal = tuple(float(v) for v in g["end_z"])
    points = tuple(tuple(float(v) for v in g[k]) for k in ("root", "middle", "end"))
    return UrdfLimb(
        chain, tuple(joints), root_axes, raw, method, box, ref, g["end_link"], g["sole"], normal, points,  # type: ignore[arg-type]
        *g.get("sole_support", (None, None)), order, reference,
    )  # fmt: skip


def _check_proper_middle(joint: UrdfJoint, turns: tuple[float, float]) -> None:
    """A proper Euler root's middle joint keeps one sign of its turn from the reference (where the first and last
    axes coincide): else `InvalidRobotError` naming it."""
    lo, hi = turns
    if lo < 0 < hi:
        raise InvalidRobotError(
            f"root joint {joint.name}: its range [{joint.urdf_range[0]:.3f}, {joint.urdf_range[1]:.3f}] rad "
            "crosses its reference angle, where the first and last root axes coincide (a proper Euler order's "
            "singular configuration): the middle angle must keep one sign; give the limb's ranges in a mapping "
            "file or a reference configuration off that range's interior"
        )


def urdf_range(model: Any, j: int) -> tuple[float, float]:
    joint = model.joints[j]
    if joint.nq != 1:  # continuous joint
        return (-math.pi, math.pi)
    lo, hi = float(model.lowerPositionLimit[joint.idx_q]), float(model.upperPositionLimit[joint.idx_q])
    return (max(lo, -math.pi), min(hi, math.pi))


def _root_ranges(
    chain: LimbChain,
    g: dict[str, Any],
    x1: np.ndarray,
    y1: np.ndarray,
    ref: dict[str, float],
    ranges: list[tuple[float, float]],
    order: RootConvention,
) -> dict[str, tuple[float, float]]:
    """Bounding box [rad] of the model's root angles (in the convention `order`) over the URDF's root ranges (a grid of
    ROOT_SAMPLES per joint, product of exponentials about the reference axes)."""
    grids = [np.linspace(lo, hi, ROOT_SAMPLES) for lo, hi in ranges]
    mats = [rotations(g["lines"][name][1], grid) for name, grid in zip(chain.root, grids, strict=True)]
    R = np.einsum("aij,bjk,ckl->abcil", *mats).reshape(-1, 3, 3)
    angles = batch_root_angles(R @ x1, R @ y1, order)
    out = {}
    for key in ("root_pitch", "root_roll", "root_yaw"):
        values = angles[key]
        unwrapped = ref[key] + wrap(values - ref[key])
        out[key] = (float(unwrapped.min()), float(unwrapped.max()))
    return out


def limb_efforts(info: UrdfLimb) -> tuple[float, float, float, float]:
    """The per-joint torque limits [N·m] of a limb (`Limb.joint_efforts`: root pitch, roll, yaw, middle): each
    model axis takes the effort of the URDF root joint of that role (the distal one when two share it, as for
    the ranges), an axis no root joint has at the reference the smallest root effort; a proper Euler order
    (the Talos shoulder) each slot its joint's (`solvers.robots.euler.order_keys`: arm_3's in root_pitch);
    the middle joint its own."""
    root = info.joints[:3]
    if is_proper(info.root_order):  # each slot is one joint's turn (`order_keys`)
        by_slot = dict(zip(order_keys(info.root_order), (j.effort for j in root), strict=True))
        return (by_slot["root_pitch"], by_slot["root_roll"], by_slot["root_yaw"], info.joints[3].effort)
    smallest = min(j.effort for j in root)
    efforts = []
    for role in ("pitch", "roll", "yaw"):
        same = [j for j in root if j.role == role]
        efforts.append(same[-1].effort if same else smallest)
    return (efforts[0], efforts[1], efforts[2], info.joints[3].effort)


def with_joint_efforts(model: RobotModel, limbs: Mapping[str, UrdfLimb], scale: float = 1.0) -> RobotModel:
    """`model` with each limb's `joint_efforts` from its URDF joints (`limb_efforts`), times `scale` (a margin
    for what the model does not carry, e.g. 0.97). A new fingerprint: the per-joint limits are part of the
    model (`load_robot(..., joint_efforts=True)`)."""
    if not 0.0 < scale <= 1.0:
        raise InvalidRobotError(f"the effort scale must lie in (0, 1], got {scale!r}")
    new = {
        n: replace(limb, joint_efforts=tuple(scale * e for e in limb_efforts(limbs[n])))  # type: ignore[arg-type]
        for n, limb in model.limbs.items()
    }
    return model.with_changes(limbs=new)
