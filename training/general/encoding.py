"""The task as the general warm-starter sees it: fixed size for any structure, no family, translation-free.

    code = general_encoding(task)        # (GENERAL_SIZE,) = (56,) float32
    d = reference_n(task)                # the reference point r / H: the origin of the predicted frame

Per limb (rleg, lleg, rarm, larm), 14 numbers, as `mol_env.encoding.encode_task` lays them out: its contact kind
(one-hot free / reach / contact, plus 1 for a surface (patch) contact, so none / point / surface / reach
target), its target relative to r (the mean of the contact targets) / H, the surface normal Nz and sagittal
direction Nx (world frame, so gravity's direction is fixed: −z), and μ. `encode_task`'s last block, the
absolute reference point, is left out: the statics do not change under a translation, and the network predicts
in r's frame (`training.general.limbwise.to_task_frame`).
"""

from __future__ import annotations

import numpy as np

from mol_env.encoding import DEFAULT_HEIGHT, OBSERVATION_LAYOUT, encode_task, reference_point
from solvers.tasks.task import Task

_REFERENCE = dict((name, sl) for name, sl, _ in OBSERVATION_LAYOUT)["reference"]
GENERAL_SIZE: int = _REFERENCE.start  # 56: the per-limb blocks
GENERAL_ENCODING_VERSION = 1


def general_encoding(task: Task, height: float = DEFAULT_HEIGHT) -> np.ndarray:
    """The task's per-limb blocks (module docstring), float32."""
    return encode_task(task, height)[:GENERAL_SIZE]


def reference_n(task: Task, height: float = DEFAULT_HEIGHT) -> np.ndarray:
    """The reference point r / H (normalised, world frame)."""
    return reference_point(task) / height
