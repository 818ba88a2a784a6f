"""Robots by name or by path, loaded the same way everywhere.

A robot is either the embedded `coman()` (name "coman"), a name of the catalog below (a humanoid shipped by the
`example-robot-data` package, extra `robots`), or the path of a URDF file. `load_robot` turns any of them into a
`RobotModel`; `load_urdf_robot` also keeps what the lumping lost (the fidelity table) and the file's defects.

`example-robot-data` (6.x) installs files only, no Python module: they lie in
`<prefix>/share/example-robot-data/robots`, where `<prefix>` is `site-packages/cmeel.prefix` for the PyPI wheel
(or a ROS/conda prefix). The URDFs name their meshes `package://example-robot-data/robots/...`, so the package
directory for them is `<prefix>/share`.
"""

from __future__ import annotations

import contextlib
import functools
import os
import site
import sys
import sysconfig
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING

from solvers.errors import InvalidRobotError

if TYPE_CHECKING:
    from solvers.robots.model import RobotModel
    from solvers.robots.urdf import UrdfRobot

ERD_DIR_ENV = "EXAMPLE_ROBOT_DATA_DIR"  # overrides the search: the folder `.../share/example-robot-data`
MAPPINGS_DIR = Path(__file__).resolve().parent / "mappings"
EMBEDDED = ("coman",)


@dataclass(frozen=True)
class CatalogEntry:
    """A named robot: its URDF relative to example-robot-data's `robots` folder and its limb mapping file (in
    `solvers/robots/mappings/`) when its joint names do not make the limbs plain."""

    urdf: str
    mapping: str | None = None
    description: str = ""


CATALOG: dict[str, CatalogEntry] = {
    "g1": CatalogEntry("g1_description/urdf/g1_29dof_rev_1_0.urdf", None, "Unitree G1, 29 DOF, 1.3 m, 33 kg"),
    "talos": CatalogEntry("talos_data/robots/talos_reduced.urdf", "talos.json", "PAL Talos with grippers, 90 kg"),
    "talos_box": CatalogEntry(
        "talos_data/robots/talos_reduced_box.urdf", "talos.json", "PAL Talos with grippers, its authors' box soles"
    ),
    "talos_full": CatalogEntry("talos_data/robots/talos_full_v2.urdf", "talos.json", "PAL Talos, full hands"),
    "icub": CatalogEntry("icub_description/robots/icub_reduced.urdf", None, "iCub, reduced"),
    "romeo": CatalogEntry("romeo_description/urdf/romeo_small.urdf", None, "Aldebaran Romeo, small"),
}


def robot_names() -> list[str]:
    """Every name `load_robot` accepts: the embedded robots, then the catalog."""
    return [*EMBEDDED, *CATALOG]


def _prefix_candidates() -> list[Path]:
    roots = [sysconfig.get_paths()["purelib"], sysconfig.get_paths()["platlib"], *sys.path]
    with contextlib.suppress(AttributeError):  # virtualenvs of old Pythons have no getsitepackages
        roots += site.getsitepackages()
    out = [Path(r) / "cmeel.prefix" for r in roots if r]
    out += [Path(sys.prefix), *(Path(p) for p in os.environ.get("AMENT_PREFIX_PATH", "").split(os.pathsep) if p)]
    return out


def example_robot_data_dir() -> Path:
    """The folder `.../share/example-robot-data` (holding `robots/`); `InvalidRobotError` with the install
    command when the package is missing. `$EXAMPLE_ROBOT_DATA_DIR` overrides the search."""
    override = os.environ.get(ERD_DIR_ENV)
    if override:
        path = Path(override)
        if not (path / "robots").is_dir():
            raise InvalidRobotError(f"${ERD_DIR_ENV}={override} holds no robots/ folder")
        return path
    for prefix in _prefix_candidates():
        path = prefix / "share" / "example-robot-data"
        if (path / "robots").is_dir():
            return path
    raise InvalidRobotError(
        "the robot catalog needs the package example-robot-data: pip install -e '.[robots]' "
        f"(or set ${ERD_DIR_ENV} to its share/example-robot-data folder)"
    )


def package_dirs_for(urdf: Path) -> list[str]:
    """Folders against which `package://` URIs of `urdf` resolve: example-robot-data's `share` folder when the
    file lies in it, and the file's own ancestors (a package folder usually sits two levels up)."""
    urdf = urdf.resolve()
    dirs = [str(p) for p in urdf.parents[:3]]
    with contextlib.suppress(InvalidRobotError):
        dirs.insert(0, str(example_robot_data_dir().parent))
    return dirs


@dataclass(frozen=True)
class RobotSource:
    """Where a robot comes from: `name` ("coman", a catalog name or the file's stem), the URDF path (None for
    an embedded robot) and the mapping file (None: find the limbs from the joint names)."""

    name: str
    urdf: Path | None
    mapping: Path | None


def resolve_robot(robot: str | os.PathLike[str], mapping: str | os.PathLike[str] | None = None) -> RobotSource:
    """A name or a path → `RobotSource`. An explicit `mapping` overrides the catalog's."""
    mapping_path = Path(mapping) if mapping is not None else None
    if mapping_path is not None and not mapping_path.is_file():
        raise InvalidRobotError(f"mapping file {mapping_path} does not exist")
    text = os.fspath(robot)
    if text in EMBEDDED:
        if mapping_path is not None:
            raise InvalidRobotError(f"{text!r} is an embedded robot; a mapping file applies to URDF robots only")
        return RobotSource(text, None, None)
    if text in CATALOG:
        entry = CATALOG[text]
        urdf = example_robot_data_dir() / "robots" / entry.urdf
        if not urdf.is_file():
            raise InvalidRobotError(f"robot {text!r}: {urdf} is missing from example-robot-data")
        if mapping_path is None and entry.mapping is not None:
            mapping_path = MAPPINGS_DIR / entry.mapping
        return RobotSource(text, urdf, mapping_path)
    path = Path(text)
    if path.suffix.lower() == ".urdf" or os.sep in text or path.exists():
        if not path.is_file():
            raise InvalidRobotError(f"URDF file {path} does not exist")
        return RobotSource(path.stem, path, mapping_path)
    raise InvalidRobotError(f"unknown robot {text!r}: give a URDF path or one of {robot_names()}")


def load_urdf_robot(
    robot: str | os.PathLike[str], mapping: str | os.PathLike[str] | None = None, *, ankle: bool | None = None
) -> UrdfRobot:
    """A catalog name or URDF path → `UrdfRobot` (the lumped model, its fidelity table and the file's
    defects), read once per file version. `InvalidRobotError` for an embedded robot, which has no URDF.
    `ankle`: the legs' lower segments end at the ankles (`solvers.robots.urdf.robot_from_urdf`; None, the
    default, too); False: they run to the soles (the folded model)."""
    source = resolve_robot(robot, mapping)
    if source.urdf is None:
        raise InvalidRobotError(f"{source.name!r} is embedded, not read from a URDF")
    files = [source.urdf.resolve(), *([source.mapping.resolve()] if source.mapping else [])]
    stamps = tuple((str(f), f.stat().st_mtime_ns, f.stat().st_size) for f in files)
    return _read_cached(stamps, source.name, source.mapping is not None, ankle is None or bool(ankle))


@functools.lru_cache(maxsize=16)
def _read_cached(stamps: tuple[tuple[str, int, int], ...], name: str, has_mapping: bool, ankle: bool) -> UrdfRobot:
    """One read per file version (path, mtime, size) and ankle model: envs and batch workers load the same
    robot often. The result is shared: treat it as read-only."""
    from solvers.robots.urdf import robot_from_urdf

    mapping = Path(stamps[1][0]) if has_mapping else None
    return robot_from_urdf(Path(stamps[0][0]), mapping=mapping, name=name, ankle=ankle)


def load_robot(
    robot: str | os.PathLike[str] = "coman",
    mapping: str | os.PathLike[str] | None = None,
    *,
    joint_efforts: bool = False,
    effort_scale: float = 1.0,
    ankle: bool | None = None,
) -> RobotModel:
    """A name ("coman", "g1", "talos", ...) or a URDF path → `RobotModel`, e.g. `load_robot("g1")`,
    `load_robot("/path/to/robot.urdf", mapping="map.json")`. `joint_efforts`: a URDF robot's limbs carry their
    joints' own effort limits (`Limb.joint_efforts`, for `torque_limits="joints"`; another fingerprint, so a
    warm-start model of the plain robot does not take it), times `effort_scale` in (0, 1] (a margin); coman()
    has none (each joint takes its 40 N·m). `ankle`: a URDF robot's legs end at their ankles, the sole's height
    below them a field of the model (`Limb.sole_height`); None: the robot's default (a URDF robot's legs end at
    their ankles, the embedded coman()'s at its soles); False: a URDF robot's legs folded to the soles (another
    fingerprint)."""
    if effort_scale != 1.0 and not joint_efforts:
        raise InvalidRobotError("effort_scale scales the joints' own efforts: pass joint_efforts=True with it")
    source = resolve_robot(robot, mapping)
    if source.urdf is None:
        if ankle:
            raise InvalidRobotError(f"{source.name!r} is embedded: its legs end at the soles (ankle: URDF robots)")
        from solvers.robots.model import coman

        return coman()
    lumped = load_urdf_robot(robot, mapping, ankle=ankle)
    if not joint_efforts:
        return lumped.model
    from solvers.robots.joints import with_joint_efforts

    return with_joint_efforts(lumped.model, lumped.limbs, effort_scale)
