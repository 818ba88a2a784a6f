"""What a URDF file says about its links, read from the XML itself: inertials as written, collision primitives,
and the defects of published files (missing `<inertial>`, zero masses or inertias, left/right CoMs copied
instead of mirrored).

Pinocchio turns a missing `<inertial>` into a massless body and merges links of fixed joints, so these facts are
read here from the file, independently of it. Units: [m], [kg], [kg·m²].
"""

from __future__ import annotations

import functools
import math
import re
import xml.etree.ElementTree as ET
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from solvers.errors import InvalidRobotError

COM_MIRROR_TOL = 2e-3  # [m] world CoMs of a left/right pair further apart than this (after mirroring) are reported
MASS_PAIR_TOL = 0.01  # relative mass difference of a left/right pair above which it is reported


@dataclass(frozen=True)
class LinkInertial:
    """A link's `<inertial>` as written: mass [kg], CoM `xyz` and `rpy` in the link frame, inertia
    (ixx, ixy, ixz, iyy, iyz, izz) [kg·m²] about the CoM in the rotated frame."""

    mass: float
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    inertia: tuple[float, float, float, float, float, float]


@dataclass(frozen=True)
class CollisionPrimitive:
    """A box (`size` = 3 edge lengths), sphere (`size` = radius), cylinder (`size` = radius, length) or STL
    mesh (`size` = its scale, `mesh` its file, read on first use) in its link's frame. Other mesh formats
    give no points."""

    link: str
    kind: str
    xyz: tuple[float, float, float]
    rpy: tuple[float, float, float]
    size: tuple[float, ...]
    mesh: str = ""


@dataclass(frozen=True)
class UrdfLinks:
    """Per link: its inertial (None when the file has no `<inertial>`) and its collision primitives."""

    inertials: dict[str, LinkInertial | None]
    collisions: dict[str, list[CollisionPrimitive]]

    @property
    def total_mass(self) -> float:
        """Sum of the `<mass>` of every link [kg]."""
        return sum(i.mass for i in self.inertials.values() if i is not None)


@dataclass(frozen=True)
class Defect:
    """One defect of the file: `kind` (missing_inertial, zero_mass, zero_inertia, non_physical_inertia,
    com_not_mirrored, mass_asymmetric; sole_not_flat from `solvers.robots.soles`), the links concerned, a number
    (its unit in `detail`) and a sentence."""

    kind: str
    links: tuple[str, ...]
    value: float
    detail: str


def _floats(text: str | None, n: int, what: str) -> tuple[float, ...]:
    parts = (text or " ".join(["0"] * n)).split()
    try:
        values = tuple(float(p) for p in parts)
    except ValueError:
        raise InvalidRobotError(f"{what}: {text!r} is not {n} numbers") from None
    if len(values) != n:
        raise InvalidRobotError(f"{what}: {text!r} is not {n} numbers")
    return values


def _origin(elem: ET.Element | None, what: str) -> tuple[tuple[float, ...], tuple[float, ...]]:
    if elem is None:
        return (0.0, 0.0, 0.0), (0.0, 0.0, 0.0)
    return _floats(elem.get("xyz"), 3, f"{what} xyz"), _floats(elem.get("rpy"), 3, f"{what} rpy")


def read_links(path: Path) -> UrdfLinks:
    """Inertials and collision primitives of every link of the URDF at `path`."""
    try:
        root = ET.parse(path).getroot()
    except (ET.ParseError, OSError) as exc:
        raise InvalidRobotError(f"cannot read URDF {path}: {exc}") from None
    inertials: dict[str, LinkInertial | None] = {}
    collisions: dict[str, list[CollisionPrimitive]] = {}
    for link in root.iter("link"):
        name = link.get("name", "")
        inertial = link.find("inertial")
        if inertial is None:
            inertials[name] = None
        else:
            mass_elem, inertia_elem = inertial.find("mass"), inertial.find("inertia")
            mass = float(mass_elem.get("value", "0")) if mass_elem is not None else 0.0
            keys = ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")
            tensor = tuple(float(inertia_elem.get(k, "0")) if inertia_elem is not None else 0.0 for k in keys)
            xyz, rpy = _origin(inertial.find("origin"), f"link {name} inertial origin")
            inertials[name] = LinkInertial(mass, xyz, rpy, tensor)  # type: ignore[arg-type]
        collisions[name] = []
        for col in link.findall("collision"):
            geometry = col.find("geometry")
            if geometry is None:
                continue
            xyz, rpy = _origin(col.find("origin"), f"link {name} collision origin")
            for shape in geometry:
                if shape.tag == "box":
                    size = _floats(shape.get("size"), 3, f"link {name} box size")
                elif shape.tag == "sphere":
                    size = (float(shape.get("radius", "0")),)
                elif shape.tag == "cylinder":
                    size = (float(shape.get("radius", "0")), float(shape.get("length", "0")))
                elif shape.tag == "mesh":
                    mesh = _mesh_path(shape.get("filename", ""), path)
                    if mesh is None or mesh.suffix.lower() != ".stl":
                        continue
                    scale = _floats(shape.get("scale", "1 1 1"), 3, f"link {name} mesh scale")
                    prim = CollisionPrimitive(name, "mesh", xyz, rpy, scale, str(mesh))  # type: ignore[arg-type]
                    collisions[name].append(prim)
                    continue
                else:
                    continue
                collisions[name].append(CollisionPrimitive(name, shape.tag, xyz, rpy, size))  # type: ignore[arg-type]
    return UrdfLinks(inertials, collisions)


def _mesh_path(filename: str, urdf: Path) -> Path | None:
    """The file a URDF mesh URI names (`package://` against the URDF's ancestors), None if there is none."""
    if filename.startswith("package://"):
        rel = filename.removeprefix("package://")
        return next((Path(d) / rel for d in _package_dirs(str(urdf)) if (Path(d) / rel).is_file()), None)
    if filename.startswith("file://"):
        filename = filename.removeprefix("file://")
    path = Path(filename) if Path(filename).is_absolute() else urdf.parent / filename
    return path if path.is_file() else None


def _package_dirs(urdf: str) -> tuple[str, ...]:
    """Folders a `package://NAME/...` URI of `urdf` may resolve against: its ancestors (a package lies above
    its files; example-robot-data's `share` folder does). Not the catalog's search, which imports this."""
    return tuple(str(p) for p in Path(urdf).resolve().parents)


@functools.lru_cache(maxsize=64)
def stl_vertices(path: str) -> np.ndarray:
    """The distinct vertices [file units] of an STL file, binary or ASCII (rows; empty when it cannot be
    read). Cached: treat as read-only."""
    try:
        data = Path(path).read_bytes()
    except OSError:
        return np.zeros((0, 3))
    count = int.from_bytes(data[80:84], "little") if len(data) >= 84 else -1
    if count >= 0 and len(data) == 84 + 50 * count:  # binary: 80-byte header, count, 50 bytes per triangle
        record = np.dtype([("normal", "<f4", 3), ("v", "<f4", 9), ("attr", "<u2")])
        v = np.frombuffer(data, dtype=record, count=count, offset=84)["v"].reshape(-1, 3)
    else:
        found = re.findall(rb"vertex\s+(\S+)\s+(\S+)\s+(\S+)", data)
        v = np.asarray(found, dtype=float).reshape(-1, 3)
    return np.unique(np.asarray(v, dtype=float), axis=0)


def rpy_matrix(rpy: tuple[float, ...]) -> np.ndarray:
    """URDF's fixed-axis roll-pitch-yaw: R = Rz(yaw) Ry(pitch) Rx(roll)."""
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def primitive_points(prim: CollisionPrimitive) -> np.ndarray:
    """Points (rows, in the link frame [m]) bounding the primitive from below: box corners, the sphere's
    bottom-most candidates (centre ± r on each axis), the cylinder's rim at 8 angles on both caps."""
    R, c = rpy_matrix(prim.rpy), np.asarray(prim.xyz)
    if prim.kind == "box":
        half = np.asarray(prim.size) / 2
        local = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * half
        return c + local @ R.T
    if prim.kind == "sphere":
        r = prim.size[0]
        return c + np.vstack([np.eye(3) * r, -np.eye(3) * r])
    if prim.kind == "mesh":
        return c + (stl_vertices(prim.mesh) * np.asarray(prim.size)) @ R.T
    r, length = prim.size
    ang = np.linspace(0, 2 * math.pi, 8, endpoint=False)
    rim = np.array([[r * math.cos(a), r * math.sin(a), z] for z in (-length / 2, length / 2) for a in ang])
    return c + rim @ R.T


def _inertia_matrix(t: tuple[float, ...]) -> np.ndarray:
    ixx, ixy, ixz, iyy, iyz, izz = t
    return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


_SIDE_SWAPS = [
    (re.compile(r"left"), "right"),
    (re.compile(r"right"), "left"),
    (re.compile(r"Left"), "Right"),
    (re.compile(r"Right"), "Left"),
    (re.compile(r"(^|_)l(?=_)"), r"\1r"),
    (re.compile(r"(^|_)r(?=_)"), r"\1l"),
    (re.compile(r"^L(?=[A-Z])"), "R"),
    (re.compile(r"^R(?=[A-Z])"), "L"),
]


def mirror_name(name: str) -> str | None:
    """The name of the other side's link ("left_knee_link" ↔ "right_knee_link", "l_hip" ↔ "r_hip",
    "LHipPitch" ↔ "RHipPitch"), or None if the name carries no side."""
    for pattern, repl in _SIDE_SWAPS:
        if pattern.search(name):
            return pattern.sub(repl, name, count=1)
    return None


def find_defects(
    links: UrdfLinks, world_placement: Callable[[str], tuple[np.ndarray, np.ndarray] | None]
) -> list[Defect]:
    """The file's defects. `world_placement(link)` gives (R, p) of the link frame in the torso frame at the
    reference configuration (None if unknown); a left/right pair is compared after mirroring y → -y."""
    out: list[Defect] = []
    for name, inertial in links.inertials.items():
        if inertial is None:
            out.append(Defect("missing_inertial", (name,), 0.0, "no <inertial>: pinocchio gives 0 kg, PyBullet 1 kg"))
        elif inertial.mass <= 0:
            out.append(Defect("zero_mass", (name,), inertial.mass, "<mass> is not positive [kg]"))
        else:
            eig = np.linalg.eigvalsh(_inertia_matrix(inertial.inertia))
            if np.all(np.abs(eig) < 1e-12):
                out.append(Defect("zero_inertia", (name,), inertial.mass, f"{inertial.mass} kg with a zero tensor"))
            elif eig[0] <= 0 or eig[0] + eig[1] < eig[2] * (1 - 1e-6):
                out.append(Defect("non_physical_inertia", (name,), float(eig[0]), f"principal moments {eig}"))
    done: set[str] = set()
    for name, inertial in links.inertials.items():
        other = mirror_name(name)
        if other is None or other not in links.inertials or name in done or inertial is None:
            continue
        done |= {name, other}
        twin = links.inertials[other]
        if twin is None or inertial.mass <= 0 or twin.mass <= 0:
            continue
        rel = abs(inertial.mass - twin.mass) / max(inertial.mass, twin.mass)
        if rel > MASS_PAIR_TOL:
            out.append(Defect("mass_asymmetric", (name, other), rel, f"masses {inertial.mass} / {twin.mass} kg"))
        a, b = world_placement(name), world_placement(other)
        if a is None or b is None:
            continue
        com_a = a[1] + a[0] @ np.asarray(inertial.xyz)
        com_b = b[1] + b[0] @ np.asarray(twin.xyz)
        gap = float(np.linalg.norm(com_a - com_b * np.array([1.0, -1.0, 1.0])))
        if gap > COM_MIRROR_TOL:
            copied = np.allclose(inertial.xyz, twin.xyz, atol=1e-9) and abs(inertial.xyz[1]) > 1e-4
            how = "; equal local CoMs, copied rather than mirrored?" if copied else ""
            detail = f"CoMs {gap * 1000:.1f} mm apart after mirroring y [m]{how}"
            out.append(Defect("com_not_mirrored", (name, other), gap, detail))
    return out
