"""What a saved artefact (dataset, checkpoint, policy) records about the code that made it."""

from __future__ import annotations

import hashlib
import json
from dataclasses import asdict
from importlib import metadata

from solvers.robot import RobotModel

PACKAGES = ("mol_env", "numpy", "torch", "casadi", "gymnasium", "stable-baselines3")


def package_versions() -> dict[str, str | None]:
    """Installed versions of the packages that decide a result (None when one is not installed)."""
    out: dict[str, str | None] = {}
    for name in PACKAGES:
        try:
            out[name] = metadata.version(name)
        except metadata.PackageNotFoundError:
            out[name] = None
    return out


def encoding_version() -> int:
    """The version of the task encoding (`mol_env.encoding`)."""
    from mol_env import encoding

    return int(getattr(encoding, "ENCODING_VERSION", 1))


def robot_fingerprint(robot: RobotModel) -> str:
    """sha256 of the robot model's parameters (masses, lengths, limits, ...) as canonical JSON, notes excluded."""
    d = asdict(robot)
    d.pop("notes", None)
    return hashlib.sha256(json.dumps(d, sort_keys=True, default=repr).encode()).hexdigest()
