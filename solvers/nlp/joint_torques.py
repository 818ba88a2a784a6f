"""Per-joint torques of a limb in its own axes, and their limits (`torque_limits="joints"`).

The root is three revolute joints whose axes meet at the root point, in the limb's `root_order` (a, b, c)
(`solvers.robots.euler`: the upper segment's frame B = (z1, y1, -x1) is R_a(α) R_b(β) R_c(γ) in the torso
frame). Every joint of the root transmits the same moment t1 (parent on child, about the root point), and
joint i carries its component along its axis, τ_i = a_i · t1:

* the first axis is fixed in the torso: a1 = e_i (the torso axis of a);
* the last is fixed in the upper segment: a3 = B e_k, the segment frame's vector of c (z1, y1 or -x1);
* the middle one is R_a(α) e_j, orthogonal to both: a2 = -ε (a1 × a3) / |a1 × a3|, with |a1 × a3| = cos β > 0
  (β inside ±π/2, `validate_robot`) and ε the order's parity (+1 cyclic). Derivation: R_b e_k = cos β e_k +
  ε sin β e_i, so e_i × R_b e_k = -ε cos β e_j, and a1 × a3 = R_a (e_i × R_b e_k) = -ε cos β a2.

The middle joint (knee, elbow) turns about y1 and carries τ_m = y1 · t2. Signs follow the model's angles
(positive about the axis a positive angle turns about).

Constraints (scale-free: each torque divided by its limit, `Limb.joint_effort`): the three axes fixed in a frame
are two-sided bounds -1 ≤ τ/τ_max ≤ 1 (bilinear in the vector NLP's variables); the middle root axis, whose
unit vector needs the division by cos β, is the polynomial ((a1 × a3)·t1 / τ_max)² − |a1 × a3|² ≤ 0, the same
bound multiplied by cos² β. One block per joint, `<limb>.torque_<role>` and `<limb>.torque_middle`.
"""

from __future__ import annotations

import math
from typing import Any, Literal

import casadi as ca
import numpy as np

from solvers.errors import MolEnvError
from solvers.robots.euler import AXIS_INDEX, SINGULAR_SIN, is_proper, order_keys, parity, turned_vectors
from solvers.robots.model import Limb

TorqueLimits = bool | Literal["joints"]
TORQUE_LIMIT_CHOICES = (False, True, "joints")


def check_torque_limits(value: Any) -> TorqueLimits:
    """`value` as a `torque_limits` option: False (none), True (|t1|, |t2| ≤ each limb's `torque_limit`, the
    moments as 3-vectors) or "joints" (each joint's torque about its own axis ≤ its effort); else `MolEnvError`."""
    if value is True or value is False or value == "joints":
        return value  # type: ignore[no-any-return]
    if isinstance(value, np.bool_):
        return bool(value)
    raise MolEnvError(f"torque_limits must be False, True or 'joints', got {value!r}")


def stage_torque_limits(value: TorqueLimits, variant: str, joint_limits: bool) -> TorqueLimits:
    """The `torque_limits` one stage of `variant` is built with: "joints" comes with the joint-limited stage of
    variant III (its knee and elbow axes, as the ranges do); stage II stays the unlimited one, so that its start
    and result are those without limits."""
    if value == "joints" and variant == "III" and not joint_limits:
        return False
    return value


def _vec(m: Any, v: Any) -> Any:
    return v if m is ca else np.asarray(v, dtype=float)


def root_axes(limb: Limb, torso: tuple[Any, Any, Any], z1: Any, y1: Any, x1: Any, m: Any = np) -> tuple[Any, Any, Any]:
    """(a1, a1 × a3, a3) of the limb's root in world coordinates (`m`: numpy or casadi); `torso` = (e1, e2, e3)."""
    i, _, k = (AXIS_INDEX[r] for r in limb.root_order)
    a1 = _vec(m, torso[i])
    z, y, x = turned_vectors(limb.root, _vec(m, z1), _vec(m, y1), _vec(m, x1))  # the reference frame's turn
    a3 = (z, y, -x)[k]
    return a1, m.cross(a1, a3), a3


def _middle_sign(limb: Limb) -> int:
    """a2 = this · (a1 × a3) / |a1 × a3|: −ε for a Tait–Bryan order; a proper order's a1 × a3 = sin β a2, so
    its branch (the sign of sin β)."""
    return limb.root.branch if is_proper(limb.root_order) else -parity(limb.root_order)


def joint_torques(limb: Limb, torso: tuple[Any, Any, Any], x1: Any, y1: Any, t1: Any, t2: Any) -> dict[str, float]:
    """{"root_<role>": τ, "middle": τ} of the limb (numpy; the units of t1, t2, e.g. [N·m]): the root moment `t1`
    and the middle joint's moment `t2` (parent on child) along each joint's axis (module docstring)."""
    x1, y1, t1, t2 = (np.asarray(v, dtype=float) for v in (x1, y1, t1, t2))
    z1 = np.cross(x1, y1)
    a1, c13, a3 = root_axes(limb, torso, z1, y1, x1)
    first, middle, last = order_keys(limb.root_order)
    norm = float(np.linalg.norm(c13))
    if norm < SINGULAR_SIN:  # a proper order at β = 0 or ±π: the middle axis at α = 0 (`euler.root_angles`)
        a2 = np.asarray(torso[AXIS_INDEX[limb.root_order[1]]], dtype=float)
    else:
        a2 = _middle_sign(limb) * c13 / norm
    return {
        first: float(a1 @ t1),
        middle: float(a2 @ t1),
        last: float(a3 @ t1),
        "middle": float(y1 @ t2),
    }


def add_joint_torque_limits(
    G: Any, limb: Limb, scale: float, torso: tuple[ca.SX, ca.SX, ca.SX], x1: ca.SX, y1: ca.SX, z1: ca.SX,
    t1: ca.SX, t2: ca.SX,
) -> None:  # fmt: skip
    """Add one limb's four per-joint torque limits to the `Constraints` `G`; `scale` is the torque unit of t1, t2
    (M g H [N·m] in the NLP)."""
    n = limb.name
    a1, c13, a3 = root_axes(limb, torso, z1, y1, x1, ca)
    first, middle, last = order_keys(limb.root_order)

    def unit(joint: str) -> float:
        return scale / limb.joint_effort(joint)  # t · this = τ / τ_max

    G.between(f"{n}.torque_{first.removeprefix('root_')}", ca.dot(a1, t1) * unit(first), -1.0, 1.0)
    s = ca.dot(c13, t1) * unit(middle)
    G.between(f"{n}.torque_{middle.removeprefix('root_')}", s * s - ca.dot(c13, c13), -math.inf, 0.0)
    G.between(f"{n}.torque_{last.removeprefix('root_')}", ca.dot(a3, t1) * unit(last), -1.0, 1.0)
    G.between(f"{n}.torque_middle", ca.dot(y1, t2) * unit("middle"), -1.0, 1.0)
