"""Generalized coordinates of the joint-space model: q ∈ R^22, and forward kinematics to the vector model's
segment vectors (paper eq. 11), in CasADi and in numpy.

q = [b (3), ψ, φ, θ (base orientation), then per limb in `LIMB_NAMES` order: pitch, roll, yaw, middle].

* b: the base (pelvis centre) position, normalised by the body length H.
* Base orientation: the torso frame R = [e1 e2 e3] (columns in world coordinates) = Rz(ψ)·Rx(φ)·Ry(θ), i.e.
  yaw ψ about world z, then roll φ about the turned x axis, then pitch θ about the torso's y axis. Its only
  singularity is φ = ±π/2 (the torso lying on its side); a torso pitched forward by 90° (the quadruped tasks)
  is regular, which the more common Rz·Ry·Rx order would not be.
* Limbs: `solvers.robots.model`'s conventions. R_torso→limb = Ry(pitch)·Rx(roll)·Rz(yaw) (the product in the
  limb's `root_order`, e.g. Rz(yaw)·Rx(roll)·Ry(pitch); q keeps the slots pitch, roll, yaw); the upper-segment frame
  (z1, y1, -x1) is the columns of R·R_torso→limb; the middle joint turns about y1 by `middle`, so that
  x2 = cos(middle)·x1 − sin(middle)·z1 (`solvers.robots.kinematics.root_and_middle_angles` inverts this).
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np
from scipy.spatial.transform import Rotation

from solvers.robots.euler import DEFAULT_ORDER, SCIPY_AXES, Convention, convention, is_proper, order_keys, root_angles
from solvers.robots.model import LIMB_NAMES
from solvers.vectors import cross3

N_BASE = 6
N_LIMB = 4
N_Q = N_BASE + N_LIMB * len(LIMB_NAMES)  # 22
BASE_EULER = "ZXY"  # scipy's intrinsic sequence of R = Rz(ψ)·Rx(φ)·Ry(θ)
ROOT_EULER = "YXZ"  # scipy's intrinsic sequence of R_torso→limb = Ry(pitch)·Rx(roll)·Rz(yaw)
JOINT_ORDER = ("root_pitch", "root_roll", "root_yaw", "middle")  # a limb's 4 angles in q (`Limb.ranges` keys)


def _rx(a: Any, m: Any) -> Any:
    c, s = m.cos(a), m.sin(a)
    return _mat(m, [[1, 0, 0], [0, c, -s], [0, s, c]])


def _ry(a: Any, m: Any) -> Any:
    c, s = m.cos(a), m.sin(a)
    return _mat(m, [[c, 0, s], [0, 1, 0], [-s, 0, c]])


def _rz(a: Any, m: Any) -> Any:
    c, s = m.cos(a), m.sin(a)
    return _mat(m, [[c, -s, 0], [s, c, 0], [0, 0, 1]])


def _mat(m: Any, rows: list[list[Any]]) -> Any:
    if m is np:
        return np.array(rows, dtype=float)
    return ca.vertcat(*[ca.horzcat(*r) for r in rows])


def torso_rotation(euler: Any, m: Any = ca) -> Any:
    """R = [e1 e2 e3] of the base orientation (ψ, φ, θ); `m` is `ca` (symbolic) or `np` (numeric)."""
    return _rz(euler[0], m) @ _rx(euler[1], m) @ _ry(euler[2], m)


_AXIS_ROTATION = {"pitch": _ry, "roll": _rx, "yaw": _rz}


def limb_vectors(R: Any, angles: Any, m: Any = ca, order: Convention = DEFAULT_ORDER) -> tuple[Any, Any, Any]:
    """(x1, x2, y1) in world coordinates of a limb with joint angles (pitch, roll, yaw, middle), the root's
    rotations multiplied in `order` (the limb's `root_order`, or its `Limb.root`: a proper order's last angle in
    its slot, times the reference frame N)."""
    conv = convention(order)
    a, b, c = (JOINT_ORDER.index(key) for key in order_keys(conv.order))
    ra, rb, rc = (_AXIS_ROTATION[r] for r in conv.order)
    Rl = R @ ra(angles[a], m) @ rb(angles[b], m) @ rc(angles[c], m)
    if conv.reference is not None:
        Rl = Rl @ _mat(m, [list(row) for row in conv.reference])
    z1, y1, x1 = Rl[:, 0], Rl[:, 1], -Rl[:, 2]
    x2 = m.cos(angles[3]) * x1 - m.sin(angles[3]) * z1
    return x1, x2, y1


def coordinates_from_vectors(
    torso_frame: np.ndarray,
    limbs: dict[str, tuple[np.ndarray, np.ndarray, np.ndarray]],
    orders: dict[str, Convention] | None = None,
) -> np.ndarray:
    """The angles q[3:] of a posture: `torso_frame` has rows e1, e2, e3; `limbs` maps a limb to (x1, y1, x2)
    with y1 a unit vector ⟂ x1 and x2 ⟂ y1 (a 1-DOF middle joint); `orders` a limb to its root order or
    `Limb.root` (default pitch-roll-yaw)."""
    R = np.asarray(torso_frame, dtype=float).T
    q = list(Rotation.from_matrix(R).as_euler(BASE_EULER))
    for n in LIMB_NAMES:
        x1, y1, x2 = limbs[n]
        z1 = cross3(x1, y1)
        Rl = np.column_stack([z1, y1, -x1])
        conv = convention((orders or {}).get(n, DEFAULT_ORDER))  # coman()'s "YXZ" (ROOT_EULER)
        if is_proper(conv.order) or conv.reference is not None:
            by_slot = root_angles(torso_frame, x1, y1, conv)
        else:
            turned = Rotation.from_matrix(R.T @ Rl).as_euler("".join(SCIPY_AXES[r] for r in conv.order))
            by_slot = dict(zip(order_keys(conv.order), turned, strict=True))
        q += [float(by_slot[j]) for j in JOINT_ORDER[:3]]
        q.append(float(np.arctan2(-(x2 @ z1), x1 @ x2)))
    return np.array(q)
