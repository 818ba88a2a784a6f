"""The four limb chains of a humanoid's kinematic tree: from the joint names, or from a mapping file.

A limb of the molecule model is a 3-DOF root joint (hip, shoulder), a 1-DOF middle joint (knee, elbow) and an
end (ankle and sole, wrist and hand). In the URDF that is three consecutive revolute joints, then one more, then
any number of end joints below it (ankle or wrist, their axes cross or run along the lower segment). A limb
that does not fit is refused with `InvalidRobotError` naming its joints.

Mapping file (JSON), for robots whose names do not make the limbs plain; any limb may be left out and is then
found by name:

    {"schema": "mol_env.robot_mapping/1",
     "limbs": {"lleg": {"root": ["leg_left_1_joint", "leg_left_2_joint", "leg_left_3_joint"],
                        "middle": "leg_left_4_joint", "end": ["leg_left_5_joint", "leg_left_6_joint"],
                        "end_link": "left_sole_link"}, ...},
     "reference": {"arm_left_4_joint": -0.3},
     "ranges": {"lleg": {"root_pitch": [-2.0, 0.5]}}}

`reference` sets joints [rad] of the reference configuration (default: every joint at 0), at which masses are
lumped and the joints outside the limbs are locked. `ranges` replaces joint ranges of the model [rad], in the
model's conventions (solvers.robots.model), before they are fitted to the NLP: a URDF range wider than the NLP can
hold is otherwise cut by `solvers.robots.geometry.fit_range`.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from solvers.errors import InvalidRobotError
from solvers.jsonio import read_json
from solvers.robots.model import LIMB_NAMES

MAPPING_SCHEMA = "mol_env.robot_mapping/1"
LIMB_WORDS: dict[str, tuple[str, str, str]] = {  # root, middle, end word of each limb kind
    "leg": ("hip", "knee", "ankle"),
    "arm": ("shoulder", "elbow", "wrist"),
}
END_LINK_WORDS: dict[str, tuple[str, ...]] = {"leg": ("sole",), "arm": ("hand", "palm", "gripper", "tool")}


@dataclass(frozen=True)
class LimbChain:
    """One limb's joints in the URDF: the root joints from the torso outwards, the middle joint, the end joints
    and the link (or frame) whose origin is the end point: the sole or the hand ("" = choose by name)."""

    limb: str
    root: tuple[str, str, str]
    middle: str
    end: tuple[str, ...]
    end_link: str = ""

    @property
    def joints(self) -> tuple[str, ...]:
        return (*self.root, self.middle, *self.end)


@dataclass(frozen=True)
class RobotMapping:
    """A parsed mapping file: explicit chains per limb and reference joint positions [rad]."""

    chains: dict[str, LimbChain] = field(default_factory=dict)
    reference: dict[str, float] = field(default_factory=dict)
    ranges: dict[str, dict[str, tuple[float, float]]] = field(default_factory=dict)


def _tokens(name: str) -> list[str]:
    """ "left_hip_pitch_joint" → [left, hip, pitch, joint]; "LHipPitch" → [l, hip, pitch]."""
    spaced = re.sub(r"([a-z0-9])([A-Z])", r"\1 \2", name)
    spaced = re.sub(r"^([LR])([A-Z])", r"\1 \2", spaced)
    return [t.lower() for t in re.split(r"[^A-Za-z0-9]+", spaced) if t]


def side_of(name: str) -> str | None:
    """ "l", "r" or None: the body side a joint or link name says."""
    tokens = _tokens(name)
    left = any(t in ("left", "l") for t in tokens)
    right = any(t in ("right", "r") for t in tokens)
    return "l" if left and not right else "r" if right and not left else None


def limb_kind(limb: str) -> str:
    return "leg" if limb.endswith("leg") else "arm"


def chains_from_names(limb: str, joints: list[str]) -> LimbChain:
    """The chain of `limb` ("rleg", ...) among the movable `joints` (tree order), by their names: the joints
    of its side whose names hold "hip"/"knee"/"ankle" (legs) or "shoulder"/"elbow"/"wrist" (arms)."""
    kind, side = limb_kind(limb), limb[0]
    root_word, middle_word, end_word = LIMB_WORDS[kind]
    mine = [j for j in joints if side_of(j) == side]
    root = [j for j in mine if root_word in j.lower()]
    middle = [j for j in mine if middle_word in j.lower()]
    end = [j for j in mine if end_word in j.lower()]
    if not root and not middle:
        raise InvalidRobotError(
            f"{limb}: no joint of side {side!r} is named like a {root_word} or {middle_word}; give a mapping file "
            "(--mapping) that names the root, middle and end joints of each limb"
        )
    if len(root) != 3 or len(middle) != 1:
        raise InvalidRobotError(
            f"{limb} does not fit a 3-DOF {root_word} + 1-DOF {middle_word}: {root_word} joints {root}, "
            f"{middle_word} joints {middle}, {end_word} joints {end}"
        )
    return LimbChain(limb, (root[0], root[1], root[2]), middle[0], tuple(end))


def read_mapping(path: Path | None) -> RobotMapping:
    """Parse a mapping file (see the module docstring); None → an empty mapping."""
    if path is None:
        return RobotMapping()
    data = read_json(path, "robot mapping file", InvalidRobotError)
    if not isinstance(data, dict) or data.get("schema", MAPPING_SCHEMA) != MAPPING_SCHEMA:
        raise InvalidRobotError(f"robot mapping file {path}: expected a JSON object of schema {MAPPING_SCHEMA!r}")
    unknown = set(data) - {"schema", "limbs", "reference", "ranges", "notes"}
    if unknown:
        raise InvalidRobotError(f"robot mapping file {path}: unknown fields {sorted(unknown)}")
    chains = {}
    for limb, spec in (data.get("limbs") or {}).items():
        chains[limb] = _chain_from_spec(path, limb, spec)
    reference = {}
    for joint, value in (data.get("reference") or {}).items():
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InvalidRobotError(f"robot mapping file {path}: reference.{joint} must be a number [rad]")
        reference[str(joint)] = float(value)
    return RobotMapping(chains, reference, _ranges(path, data.get("ranges") or {}))


RANGE_KEYS = ("root_pitch", "root_roll", "root_yaw", "middle")


def _ranges(path: Path, spec: Any) -> dict[str, dict[str, tuple[float, float]]]:
    out: dict[str, dict[str, tuple[float, float]]] = {}
    if not isinstance(spec, dict):
        raise InvalidRobotError(f"robot mapping file {path}: ranges must be an object of limbs")
    for limb, per in spec.items():
        if limb not in LIMB_NAMES or not isinstance(per, dict) or set(per) - set(RANGE_KEYS):
            raise InvalidRobotError(f"robot mapping file {path}: ranges.{limb} must map {list(RANGE_KEYS)} of a limb")
        for key, pair in per.items():
            ok = isinstance(pair, list) and len(pair) == 2
            ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in pair)
            if not ok or not pair[0] < pair[1]:
                raise InvalidRobotError(f"robot mapping file {path}: ranges.{limb}.{key} must be [lower, upper] [rad]")
            out.setdefault(limb, {})[key] = (float(pair[0]), float(pair[1]))
    return out


def _chain_from_spec(path: Path, limb: str, spec: Any) -> LimbChain:
    where = f"robot mapping file {path}: limbs.{limb}"
    if limb not in LIMB_NAMES:
        raise InvalidRobotError(f"{where}: unknown limb; the limbs are {list(LIMB_NAMES)}")
    if not isinstance(spec, dict) or set(spec) - {"root", "middle", "end", "end_link"}:
        raise InvalidRobotError(f"{where}: expected an object with root, middle, end, end_link")
    root, middle, end = spec.get("root"), spec.get("middle"), spec.get("end", [])
    if not (isinstance(root, list) and len(root) == 3 and all(isinstance(j, str) for j in root)):
        raise InvalidRobotError(f"{where}.root must list exactly 3 joint names, got {root!r}")
    if not isinstance(middle, str):
        raise InvalidRobotError(f"{where}.middle must be one joint name, got {middle!r}")
    if not (isinstance(end, list) and all(isinstance(j, str) for j in end)):
        raise InvalidRobotError(f"{where}.end must list joint names, got {end!r}")
    end_link = spec.get("end_link", "")
    if not isinstance(end_link, str):
        raise InvalidRobotError(f"{where}.end_link must be a link name")
    return LimbChain(limb, (root[0], root[1], root[2]), middle, tuple(end), end_link)


def check_chain(chain: LimbChain, parent_of: dict[str, str | None], movable: set[str]) -> None:
    """Refuse a chain whose joints are not movable 1-DOF joints in one serial line: root[0] → root[1] →
    root[2] → middle, and the end joints below the middle joint in order, with no other movable joint between
    (`parent_of[j]`: the nearest movable ancestor joint of j, None at the torso)."""
    names = chain.joints
    missing = [j for j in names if j not in parent_of]
    if missing:
        raise InvalidRobotError(f"{chain.limb}: joints {missing} are not in the URDF")
    rigid = [j for j in names if j not in movable]
    if rigid:
        raise InvalidRobotError(f"{chain.limb}: joints {rigid} are not 1-DOF revolute joints")
    if len(set(names)) != len(names):
        raise InvalidRobotError(f"{chain.limb}: a joint appears twice in {list(names)}")
    for child, parent in zip(names[1:], names[:-1], strict=True):
        if parent_of[child] != parent:
            raise InvalidRobotError(
                f"{chain.limb} does not fit a 3-DOF root + 1-DOF middle joint: {child} follows "
                f"{parent_of[child]}, not {parent} (the chain {list(names)} must be one serial line)"
            )
