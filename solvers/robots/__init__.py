"""Robots by name or URDF path: the catalog (`load_robot`, `robot_names`) and the URDF lumping
(`robot_from_urdf`, `UrdfRobot`). Reading a URDF needs the `robots` extra (pinocchio, example-robot-data);
importing this package does not."""

from __future__ import annotations

from typing import Any

from solvers.robots.catalog import (
    example_robot_data_dir,
    load_robot,
    load_urdf_robot,
    resolve_robot,
    robot_names,
)

__all__ = [
    "UrdfRobot",
    "example_robot_data_dir",
    "load_robot",
    "load_urdf_robot",
    "resolve_robot",
    "robot_from_urdf",
    "robot_names",
]


def __getattr__(name: str) -> Any:
    """`robot_from_urdf` and `UrdfRobot` (solvers.robots.urdf) are imported on first use."""
    if name in ("robot_from_urdf", "UrdfRobot"):
        from solvers.robots import urdf

        return getattr(urdf, name)
    raise AttributeError(f"module 'solvers.robots' has no attribute {name!r}")
