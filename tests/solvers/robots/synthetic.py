"""A small synthetic humanoid URDF, written by the tests: pelvis, head on a neck joint, and four limbs with a
3-DOF root, a 1-DOF middle joint and an end (legs: ankle pitch + roll and a box sole; arms: a wrist joint along
the forearm and a fixed hand frame). Options plant the defects and misfits the parser must catch."""

from __future__ import annotations

from dataclasses import dataclass, field

THIGH, SHANK, ANKLE_TO_SOLE = 0.30, 0.40, 0.06  # [m]
UPPER_ARM, FOREARM, WRIST_TO_HAND = 0.25, 0.20, 0.05  # [m]
HIP_Y, SHOULDER_Y, SHOULDER_Z = 0.10, 0.20, 0.40  # [m]
MASSES = {"pelvis": 10.0, "head": 2.0, "hip_a": 0.2, "hip_b": 0.2, "thigh": 3.0, "shank": 2.0, "ankle": 0.1}
MASSES |= {
    "foot": 0.9,
    "shoulder_a": 0.1,
    "shoulder_b": 0.1,
    "upper_arm": 1.5,
    "forearm": 1.0,
    "hand": 0.3,
    "hand_frame": 0.05,
}
COM_Z = {"thigh": -0.15, "shank": -0.20, "upper_arm": -0.10, "forearm": -0.10}  # [m] in the link frames


@dataclass
class Options:
    hip_axes: tuple[str, str, str] = ("y", "x", "z")  # the leg root joints' axes, proximal first
    numbered: bool = False  # joints named j_<side>_<n> instead of hip/knee/ankle...
    extra_knee: bool = False  # a second knee joint halfway down the left shank
    zero_mass: str | None = None  # a link whose <mass> is 0
    copied_thigh_com: bool = False  # the right thigh's CoM copied from the left instead of mirrored
    no_inertial: list[str] = field(default_factory=list)
    flipped: list[str] = field(default_factory=list)  # joints whose axis points the other way (xyz negated)
    sole_pitch: float = 0.0  # [rad] the sole boxes turned about y: their bottom corners at different heights
    sole_frame_z: float | None = None  # [m] a fixed `<side>_sole_link` frame this far below the ankle (the box: 0.06)
    limits: dict[str, tuple[float, float]] = field(default_factory=dict)  # joint name → range [rad] (else -1.2, 0.8)


def _inertial(mass: float, com: tuple[float, float, float] = (0.0, 0.0, 0.0)) -> str:
    return (
        f'<inertial><origin xyz="{com[0]} {com[1]} {com[2]}" rpy="0 0 0"/><mass value="{mass}"/>'
        '<inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial>'
    )


AXES = {"x": "1 0 0", "y": "0 1 0", "z": "0 0 1"}


class _Writer:
    def __init__(self, opt: Options) -> None:
        self.opt, self.parts, self.count = opt, [], {}

    def link(self, name: str, mass: float, com=(0.0, 0.0, 0.0), extra: str = "") -> None:
        if name in self.opt.no_inertial:
            self.parts.append(f'<link name="{name}">{extra}</link>')
            return
        mass = 0.0 if name == self.opt.zero_mass else mass
        self.parts.append(f'<link name="{name}">{_inertial(mass, com)}{extra}</link>')

    def joint(self, name: str, side: str, parent: str, child: str, xyz, axis: str | None) -> None:
        if self.opt.numbered and axis is not None and not name.startswith("neck"):
            self.count[side] = self.count.get(side, 0) + 1
            name = f"j_{side}_{self.count[side]}"
        kind = "fixed" if axis is None else "revolute"
        text = f'<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>'
        text += f'<origin xyz="{xyz[0]} {xyz[1]} {xyz[2]}" rpy="0 0 0"/>'
        if axis is not None:
            xyz_axis = AXES[axis] if name not in self.opt.flipped else AXES[axis].replace("1", "-1")
            lo, hi = self.opt.limits.get(name, (-1.2, 0.8))
            text += f'<axis xyz="{xyz_axis}"/><limit lower="{lo}" upper="{hi}" effort="50" velocity="5"/>'
        self.parts.append(text + "</joint>")


def _leg(w: _Writer, side: str, sign: float) -> None:
    s = "left" if side == "l" else "right"
    names = ("hip_a", "hip_b")
    parent = "pelvis"
    for i, (link, axis) in enumerate(zip((*names, "thigh"), w.opt.hip_axes, strict=True)):
        xyz = (0.0, sign * HIP_Y, 0.0) if i == 0 else (0.0, 0.0, 0.0)
        com = (0.0, 0.0, COM_Z["thigh"]) if link == "thigh" else (0.0, 0.0, 0.0)
        if link == "thigh" and w.opt.copied_thigh_com:
            com = (0.0, 0.01, COM_Z["thigh"])  # the same local CoM on both sides: copied
        elif link == "thigh":
            com = (0.0, sign * 0.01, COM_Z["thigh"])
        w.link(f"{s}_{link}_link", MASSES[link], com)
        w.joint(f"{s}_hip_{'abc'[i]}_joint", side, parent, f"{s}_{link}_link", xyz, axis)
        parent = f"{s}_{link}_link"
    w.link(f"{s}_shank_link", MASSES["shank"], (0.0, 0.0, COM_Z["shank"]))
    w.joint(f"{s}_knee_joint", side, parent, f"{s}_shank_link", (0.0, 0.0, -THIGH), "y")
    parent, ankle_z = f"{s}_shank_link", -SHANK
    if w.opt.extra_knee and side == "l":
        w.link(f"{s}_shank2_link", 0.5, (0.0, 0.0, -0.1))
        w.joint(f"{s}_knee_lower_joint", side, parent, f"{s}_shank2_link", (0.0, 0.0, -SHANK / 2), "y")
        parent, ankle_z = f"{s}_shank2_link", -SHANK / 2
    w.link(f"{s}_ankle_link", MASSES["ankle"])
    w.joint(f"{s}_ankle_pitch_joint", side, parent, f"{s}_ankle_link", (0.0, 0.0, ankle_z), "y")
    sole = (
        f'<collision><origin xyz="0.03 0 -0.05" rpy="0 {w.opt.sole_pitch} 0"/>'
        '<geometry><box size="0.2 0.1 0.02"/></geometry></collision>'
    )
    w.link(f"{s}_foot_link", MASSES["foot"], (0.02, 0.0, -0.03), sole)
    w.joint(f"{s}_ankle_roll_joint", side, f"{s}_ankle_link", f"{s}_foot_link", (0.0, 0.0, 0.0), "x")
    if w.opt.sole_frame_z is not None:
        w.parts.append(f'<link name="{s}_sole_link"/>')
        w.joint(f"{s}_sole_fixed", side, f"{s}_foot_link", f"{s}_sole_link", (0.03, 0.0, -w.opt.sole_frame_z), None)


def _arm(w: _Writer, side: str, sign: float) -> None:
    s = "left" if side == "l" else "right"
    parent = "pelvis"
    for i, (link, axis) in enumerate(zip(("shoulder_a", "shoulder_b", "upper_arm"), "yxz", strict=True)):
        xyz = (0.0, sign * SHOULDER_Y, SHOULDER_Z) if i == 0 else (0.0, 0.0, 0.0)
        com = (0.0, 0.0, COM_Z["upper_arm"]) if link == "upper_arm" else (0.0, 0.0, 0.0)
        w.link(f"{s}_{link}_link", MASSES[link], com)
        w.joint(f"{s}_shoulder_{'abc'[i]}_joint", side + "a", parent, f"{s}_{link}_link", xyz, axis)
        parent = f"{s}_{link}_link"
    w.link(f"{s}_forearm_link", MASSES["forearm"], (0.0, 0.0, COM_Z["forearm"]))
    w.joint(f"{s}_elbow_joint", side + "a", parent, f"{s}_forearm_link", (0.0, 0.0, -UPPER_ARM), "y")
    w.link(f"{s}_wrist_link", MASSES["hand"])
    w.joint(f"{s}_wrist_yaw_joint", side + "a", f"{s}_forearm_link", f"{s}_wrist_link", (0.0, 0.0, -FOREARM), "z")
    w.link(f"{s}_hand", MASSES["hand_frame"])
    w.joint(f"{s}_hand_fixed", side, f"{s}_wrist_link", f"{s}_hand", (0.0, 0.0, -WRIST_TO_HAND), None)


def humanoid_urdf(opt: Options | None = None) -> str:
    """The URDF text of the synthetic humanoid."""
    opt = opt or Options()
    w = _Writer(opt)
    w.link("pelvis", MASSES["pelvis"], (0.0, 0.0, 0.1))
    w.link("head", MASSES["head"], (0.0, 0.0, 0.1))
    w.joint("neck_joint", "", "pelvis", "head", (0.0, 0.0, 0.5), "z")
    for side, sign in (("l", 1.0), ("r", -1.0)):
        _leg(w, side, sign)
        _arm(w, side, sign)
    return '<?xml version="1.0"?>\n<robot name="synthetic">' + "".join(w.parts) + "</robot>\n"


def total_mass(opt: Options | None = None) -> float:
    """[kg] as the writer puts it in the file (the zero-mass link counts 0, a link without inertial too)."""
    opt = opt or Options()
    per_side = ["hip_a", "hip_b", "thigh", "shank", "ankle", "foot", "shoulder_a", "shoulder_b", "upper_arm"]
    per_side += ["forearm", "hand", "hand_frame"]
    total = MASSES["pelvis"] + MASSES["head"] + 2 * sum(MASSES[k] for k in per_side)
    return total + (0.5 if opt.extra_knee else 0.0)
