"""A leg's ankle reach for a flat sole, read from the robot's own URDF (`Limb.ankle_pitch`, `Limb.ankle_roll`).

The model's ankle angles are those of the surface normal n in the ankle's frame (u', y', w'), a fixed rotation of
the shank's (x2 × y1, y1, −x2) (`solvers.robots.model.AnkleReach`, `solvers.nlp.ankle_limits`): y' is the first
end joint's axis (the ankle pitch), u' the second's (the roll) made orthogonal to it, both at the reference.
pitch = atan2(n·u', n·w'), roll = asin(−n·y'); for an ankle that pitches and then rolls, each is its joint's
angle times ±1 plus the angle at the reference, exactly. This module does not assume it: it moves the two end
joints of the file over a grid of their URDF ranges with pinocchio, reads the sole's normal (the end link's z
axis) at each point, and fits that line; a fit that misses by more than `FIT_TOL` (an ankle of another kind)
gives no ankle reach, with the miss reported. The ranges are the URDF joints' ranges through that line. Angles
[rad].
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from solvers.robots.model import AnkleReach, JointRange

FIT_TOL = 1e-4  # [rad] largest miss of the fitted line over the grid
GRID = 5  # samples per joint over its URDF range
ROLL_MARGIN = 1e-3  # [rad] the roll's range is kept inside (-pi/2, pi/2) by this much


@dataclass(frozen=True)
class AnkleFit:
    """The ankle reach of one leg (None where it could not be read: `reason` says why), the fit's largest miss
    [rad], and the two URDF joints (pitch first) with the sign of each against its model angle."""

    pitch: JointRange | None
    roll: JointRange | None
    miss_rad: float
    joints: tuple[str, ...]
    signs: tuple[int, ...]
    reason: str = ""
    axes: np.ndarray | None = None

    def reach(self) -> AnkleReach | None:
        """The `Limb.ankle` of this fit (None where it found none)."""
        if self.pitch is None or self.roll is None or self.axes is None:
            return None
        rows = tuple(tuple(float(v) for v in row) for row in self.axes)
        return AnkleReach(self.pitch, self.roll, rows)  # type: ignore[arg-type]


def shank_frame(x2: np.ndarray, y1: np.ndarray) -> np.ndarray:
    """The shank's frame (u, y1, w) = (x2 × y1, y1, −x2) as the columns of a 3 × 3 array (x2 along the lower
    segment, y1 the knee axis)."""
    return np.column_stack([np.cross(x2, y1), y1, -np.asarray(x2, dtype=float)])


def sole_axes(axes: Any, normal: np.ndarray, x2: np.ndarray, y1: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forward, left) unit axes of a flat sole on the surface of unit `normal`, the ankle's frame `axes` (rows u',
    y', w' in the shank's frame): forward across the ankle's pitch axis y' and in the surface, left = n × forward
    (`solvers.nlp.sole_polygon`, in plain numbers)."""
    pitch_axis = shank_frame(x2, y1) @ np.asarray(axes, dtype=float)[1]
    forward = np.cross(pitch_axis, normal)
    forward /= np.linalg.norm(forward)
    return forward, np.cross(normal, forward)


def model_ankle_angles(
    normal: np.ndarray, x2: np.ndarray, y1: np.ndarray, axes: np.ndarray | None = None
) -> tuple[float, float]:
    """(pitch, roll) [rad] of a flat sole of unit `normal` below a shank of direction `x2` and knee axis `y1`,
    the ankle's frame `axes` (rows u', y', w' in the shank's frame): the definitions of
    `solvers.nlp.ankle_limits`, in plain numbers."""
    shank = shank_frame(x2, y1)
    u, y, w = (shank @ row for row in (np.eye(3) if axes is None else np.asarray(axes, dtype=float)))
    return math.atan2(float(normal @ u), float(normal @ w)), math.asin(float(np.clip(-normal @ y, -1.0, 1.0)))


def ankle_axes(x2: np.ndarray, y1: np.ndarray, pitch_axis: np.ndarray, roll_axis: np.ndarray) -> np.ndarray:
    """The ankle's frame (rows u', y', w' in the shank's frame (x2 × y1, y1, −x2)) from the ankle joints' axes at
    the reference (torso frame): y' along the pitch axis (towards y1), u' the roll axis made orthogonal to it
    (forwards), w' = u' × y'."""
    shank = shank_frame(x2, y1)
    y = shank.T @ pitch_axis
    y = y / np.linalg.norm(y) * (1.0 if y[1] >= 0 else -1.0)
    u = shank.T @ roll_axis
    u = u - y * float(u @ y)
    u = u / np.linalg.norm(u) * (1.0 if u[0] >= 0 else -1.0)
    return np.vstack([u, y, np.cross(u, y)])


def _normals(pin: Any, model: Any, q_ref: np.ndarray, frame: int, to_torso: np.ndarray, joints: list[int]) -> Any:
    """A function of the two end joints' angles to the sole's normal in the torso frame (others at q_ref)."""
    data = model.createData()

    def normal(angles: tuple[float, float]) -> np.ndarray:
        q = q_ref.copy()
        for j, a in zip(joints, angles, strict=True):
            q[model.joints[j].idx_q] = a
        pin.forwardKinematics(model, data, q)
        pin.updateFramePlacements(model, data)
        return to_torso @ data.oMf[frame].rotation[:, 2]

    return normal


def fit_ankle(
    pin: Any,
    model: Any,
    q_ref: np.ndarray,
    to_torso: np.ndarray,
    end_joints: tuple[str, ...],
    sole_frame: str,
    x2: np.ndarray,
    y1: np.ndarray,
    end_axes: tuple[np.ndarray, ...],
) -> AnkleFit:
    """The `AnkleFit` of a leg whose end joints are `end_joints` (proximal first), its sole the z axis of the frame
    `sole_frame`, with the model's shank direction `x2` and knee axis `y1` at the reference (torso frame, the
    rotation `to_torso` from pinocchio's world) and the end joints' axes `end_axes` there. Needs two end joints,
    each with one angle and a finite range."""
    if len(end_joints) != 2:
        return AnkleFit(None, None, math.nan, end_joints, (), f"{len(end_joints)} end joints, not an ankle's two")
    ids = [model.getJointId(j) for j in end_joints]
    if any(model.joints[j].nq != 1 for j in ids):
        return AnkleFit(None, None, math.nan, end_joints, (), "an end joint without a range")
    ranges = [
        (float(model.lowerPositionLimit[model.joints[j].idx_q]), float(model.upperPositionLimit[model.joints[j].idx_q]))
        for j in ids
    ]
    if not all(math.isfinite(a) and math.isfinite(b) and a < b for a, b in ranges):
        return AnkleFit(None, None, math.nan, end_joints, (), "an end joint without a finite range")
    ref = [float(q_ref[model.joints[j].idx_q]) for j in ids]
    axes = ankle_axes(x2, y1, end_axes[0], end_axes[1])
    normal = _normals(pin, model, q_ref, model.getFrameId(sole_frame), to_torso, ids)
    grid = [np.linspace(lo, hi, GRID) for lo, hi in ranges]
    samples = [(a, b, *model_ankle_angles(normal((a, b)), x2, y1, axes)) for a in grid[0] for b in grid[1]]
    at_ref = model_ankle_angles(normal((ref[0], ref[1])), x2, y1, axes)
    signs, miss = [], 0.0
    for k in range(2):  # model angle k (pitch, roll) against joint k
        slope = [(s[2 + k] - at_ref[k]) / (s[k] - ref[k]) for s in samples if abs(s[k] - ref[k]) > 1e-3]
        sign = 1 if np.median(slope) > 0 else -1
        signs.append(sign)
        miss = max(miss, max(abs(s[2 + k] - (at_ref[k] + sign * (s[k] - ref[k]))) for s in samples))
    if miss > FIT_TOL:
        return AnkleFit(
            None,
            None,
            miss,
            end_joints,
            tuple(signs),
            f"the ankle axes are not a pitch about the knee axis, then "
            f"a roll: the fitted line misses by {miss:.2e} rad",
        )
    out = []
    for k in range(2):
        lo, hi = sorted(at_ref[k] + signs[k] * (a - ref[k]) for a in ranges[k])
        out.append((lo, hi))
    (p_lo, p_hi), (r_lo, r_hi) = out
    edge = math.pi / 2 - ROLL_MARGIN
    roll = JointRange(max(r_lo, -edge), min(r_hi, edge))
    if p_hi - p_lo >= math.pi:
        return AnkleFit(None, None, miss, end_joints, tuple(signs), "the ankle pitch's range is pi wide or more")
    return AnkleFit(JointRange(p_lo, p_hi), roll, miss, end_joints, tuple(signs), axes=axes)
