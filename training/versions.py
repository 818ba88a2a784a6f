"""What a saved artefact (dataset, checkpoint, memory, policy) records about the code that made it."""

from __future__ import annotations

from importlib import metadata

from solvers.robots.model import robot_fingerprint

__all__ = ["PACKAGES", "encoding_version", "package_versions", "robot_fingerprint"]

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
    """The version of the task encoding (`mol_env.encoding.ENCODING_VERSION`)."""
    from mol_env.encoding import ENCODING_VERSION

    return ENCODING_VERSION
