"""A task shared by the verifier's tests: both feet on a ramp tilted about y."""

from __future__ import annotations

import math

from solvers import Task, contact


def feet_on_a_ramp(degrees: float = 10.0) -> Task:
    """Both feet (patch contacts, μ 0.8) at the hip spacing on a ramp of `degrees` [°] through the origin."""
    a = math.radians(degrees)
    normal = (math.sin(a), 0.0, math.cos(a))
    return Task(
        "ramp",
        {
            "rleg": contact((0.0, -0.073, 0.0), normal=normal, contact_type="patch"),
            "lleg": contact((0.0, 0.073, 0.0), normal=normal, contact_type="patch"),
        },
    )
