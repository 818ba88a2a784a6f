"""A fixed-length float32 encoding of any task, and its inverse.

    vec = encode_task(task)                 # shape (OBS_SIZE,) = (59,), float32
    task2 = decode_task(vec)                # the same limbs (frames re-orthonormalised), name "decoded"

Layout (`OBSERVATION_LAYOUT`, tested against the table in the env docstrings): per limb, in the order rleg, lleg,
rarm, larm, 14 numbers, then the reference point. Lengths are divided by the robot's height H; targets are
relative to the reference point, the mean of the contact targets (every task has one). Entries a limb does
not use (the target of a free limb, the frame and μ of a reach) are 0.

| block | size | content |
|---|---|---|
| `<limb>.mode` | 3 | one-hot: free, reach, contact |
| `<limb>.target` | 3 | (P − reference) / H |
| `<limb>.normal` | 3 | Nz, the outward surface normal (world) |
| `<limb>.tangent` | 3 | Nx, the sagittal ("toe") direction on the surface (world) |
| `<limb>.friction` | 1 | μ |
| `<limb>.patch` | 1 | 1 for a patch contact (a sole), else 0 |
| `reference` | 3 | reference point / H (world) |
"""

from __future__ import annotations

from typing import Any

import numpy as np

from solvers.errors import InvalidTaskError
from solvers.robots.model import LIMB_NAMES, coman
from solvers.tasks.task import FREE, LimbTask, Task, contact, reach

ENCODING_VERSION = 1  # bumped whenever the layout or the meaning of an entry changes (datasets, checkpoints)
MODES: tuple[str, ...] = ("free", "reach", "contact")
LIMB_BLOCKS: tuple[tuple[str, int, str], ...] = (
    ("mode", 3, "one-hot: free, reach, contact"),
    ("target", 3, "(P − reference) / H"),
    ("normal", 3, "Nz, the outward surface normal (world)"),
    ("tangent", 3, 'Nx, the sagittal ("toe") direction on the surface (world)'),
    ("friction", 1, "μ"),
    ("patch", 1, "1 for a patch contact (a sole), else 0"),
)


def _layout() -> list[tuple[str, slice, str]]:
    out, start = [], 0
    for limb in LIMB_NAMES:
        for block, size, text in LIMB_BLOCKS:
            out.append((f"{limb}.{block}", slice(start, start + size), text))
            start += size
    out.append(("reference", slice(start, start + 3), "reference point / H (world)"))
    return out


OBSERVATION_LAYOUT: list[tuple[str, slice, str]] = _layout()
OBS_SIZE: int = OBSERVATION_LAYOUT[-1][1].stop
_SLICES: dict[str, slice] = {name: sl for name, sl, _ in OBSERVATION_LAYOUT}
DEFAULT_HEIGHT: float = coman().height  # [m]


def reference_point(task: Task) -> np.ndarray:
    """The mean of the task's contact targets [m]: the origin of the encoded targets."""
    return np.mean([task.limbs[n].point for n in task.contacts()], axis=0)


def encode_task(task: Task, height: float = DEFAULT_HEIGHT) -> np.ndarray:
    """The task as a float32 vector of `OBS_SIZE` numbers (layout in the module docstring); `height` is H [m]."""
    if not isinstance(task, Task):
        raise InvalidTaskError(f"encode_task needs a solvers.Task, got {type(task).__name__}")
    out = np.zeros(OBS_SIZE, dtype=np.float64)
    ref = reference_point(task)
    for name in LIMB_NAMES:
        lt = task.limbs[name]
        out[_SLICES[f"{name}.mode"]][MODES.index(lt.mode)] = 1.0
        if lt.mode == "free":
            continue
        out[_SLICES[f"{name}.target"]] = (lt.point - ref) / height
        if lt.mode == "contact":
            out[_SLICES[f"{name}.normal"]] = lt.frame[2]
            out[_SLICES[f"{name}.tangent"]] = lt.frame[0]
            out[_SLICES[f"{name}.friction"]] = float(lt.friction or 0.0)
            out[_SLICES[f"{name}.patch"]] = 1.0 if lt.contact_type == "patch" else 0.0
    out[_SLICES["reference"]] = ref / height
    return out.astype(np.float32)


def bounded_encoding(task: Task, bound: float, height: float = DEFAULT_HEIGHT) -> np.ndarray:
    """`encode_task`, refused with `InvalidTaskError` when an entry leaves [-bound, bound] (a task whose contacts
    lie farther than bound·H from the world origin, or μ > bound): an observation is never clipped silently."""
    code = encode_task(task, height)
    if np.max(np.abs(code)) > bound:
        raise InvalidTaskError(
            f"task {task.name!r} encodes outside ±{bound} (contacts more than {bound * height:.1f} m from the "
            "world origin, or friction above it); translate the task towards the origin"
        )
    return code


def decode_task(vector: Any, height: float = DEFAULT_HEIGHT, name: str = "decoded") -> Task:
    """The task of an encoded vector (frames re-orthonormalised from Nz and Nx); raises `InvalidTaskError`."""
    v = np.asarray(vector, dtype=np.float64).reshape(-1)
    if v.shape != (OBS_SIZE,):
        raise InvalidTaskError(f"an encoded task has {OBS_SIZE} numbers, got shape {np.shape(vector)}")
    if not np.all(np.isfinite(v)):
        raise InvalidTaskError("an encoded task must be finite (it has NaN or inf)")
    ref = v[_SLICES["reference"]] * height
    limbs: dict[str, LimbTask] = {}
    for limb in LIMB_NAMES:
        mode = MODES[int(np.argmax(v[_SLICES[f"{limb}.mode"]]))]
        point = ref + v[_SLICES[f"{limb}.target"]] * height
        if mode == "free":
            limbs[limb] = FREE
        elif mode == "reach":
            limbs[limb] = reach(point)
        else:
            if np.linalg.norm(v[_SLICES[f"{limb}.normal"]]) < 0.5:
                raise InvalidTaskError(f"limb {limb!r}: an encoded contact needs a unit normal", limb=limb)
            kind = "patch" if v[_SLICES[f"{limb}.patch"]][0] > 0.5 else "point"
            limbs[limb] = contact(
                point,
                normal=v[_SLICES[f"{limb}.normal"]],
                sagittal=v[_SLICES[f"{limb}.tangent"]],
                friction=float(v[_SLICES[f"{limb}.friction"]][0]),
                contact_type=kind,
            )
    return Task(name, limbs)


def layout_table() -> str:
    """The layout as a Markdown table (one row per block kind), as the env docstrings show it."""
    rows = ["| block | size | content |", "|---|---|---|"]
    rows += [f"| `<limb>.{block}` | {size} | {text} |" for block, size, text in LIMB_BLOCKS]
    rows.append("| `reference` | 3 | reference point / H (world) |")
    return "\n".join(rows)
