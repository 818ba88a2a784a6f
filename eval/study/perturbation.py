"""The paper's perturbation study (Sec. IV-B, Fig. 6): one nominal start, perturbed randomly by 10 %, N trials.

    summary = run_perturbation(["standing"], models=("vector", "joint"), variants=("III",), trials=100, workers=2)
    summary["runs"][0]["tasks"]["standing"]["unique"]

**Nominal start.** The paper takes "a single normal starting point". Here it is one deterministic posture per
task: the vector model's random start of seed `nominal_seed` (default 0, `solvers.vector.initial`), i.e. a
base b in the random-start box, a torso rotation R = [e1 e2 e3] and two unit segment vectors x1, x2 per limb.
Both models start from the *same* postures: the vector model takes b/H, e1..e3, x1, x2 directly (and for a
joint-limited first stage, variant I, the knee/elbow axis y1 = x1 × x2 / |x1 × x2| and z1 = x1 × y1); the joint
model maps them to q with the same y1 (`solvers.joint.coordinates.coordinates_from_vectors`; put into the ranges
by `into_bounds` when its first stage has joint limits). Forces and torques start at zero, as random starts do.

**10 %.** Trial k draws U(−1, 1) numbers from `numpy.random.default_rng([nominal_seed, k])` and sets, with
s = `scale` (0.1):

* b' = b + s · (hi − lo) ⊙ U(−1, 1)³, where hi − lo [m] is the size of the random-start box on each axis
  (`solvers.vector.initial.base_box`): 10 % of the range random starts draw the base from;
* R' = the rotation nearest to R + s · U(−1, 1)^{3×3} (polar decomposition): each entry of the frame moves by up
  to 10 % of a unit vector's length, then the frame is made orthonormal and right-handed again;
* x' = (x + s · U(−1, 1)³) / |x + s · U(−1, 1)³| for every segment vector: each component moves by up to 10 %
  of the vector's unit length, then the vector is re-normalised.

Trial k is the same perturbed posture for every model and variant. The jobs run through `solvers.batch.solve_many`
with `SolveJob.init` vectors (ids "model/variant/task/k", seed k recorded), and the summary is the convergence
study's (`eval.study.convergence.summarise`: success, best rate against the best objective either model found
here, uniqueness on the SI joint positions, IPOPT time, iterations, distinct optima), with the schema
`PERTURBATION_SCHEMA`.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eval.study.convergence import run_study_jobs, summarise
from solvers import canonical_task, coman
from solvers.batch import SolveJob
from solvers.errors import MolEnvError
from solvers.joint.coordinates import coordinates_from_vectors
from solvers.joint.initial import into_bounds
from solvers.joint.nlp import build_joint_nlp
from solvers.nlp.base import PostureNLP
from solvers.nlp.initial import base_box
from solvers.robots.model import LIMB_NAMES, RobotModel
from solvers.tasks.task import Task
from solvers.vector.initial import random_initial_guess
from solvers.vector.nlp import build_posture_nlp
from solvers.vectors import unit

PERTURBATION_SCHEMA = "mol_env.study_perturbation/1"
DEFAULT_SCALE = 0.1  # the paper's 10 %


@dataclass(frozen=True)
class StartPosture:
    """A start posture independent of the formulation.

    Attributes:
        base: the base position, normalised by the body length H.
        frame: the torso rotation, columns e1, e2, e3 (world frame).
        limbs: per limb, the unit segment vectors (x1, x2) (world frame).
    """

    base: np.ndarray
    frame: np.ndarray
    limbs: dict[str, tuple[np.ndarray, np.ndarray]]


def nominal_posture(robot: RobotModel, task: Task, seed: int = 0) -> StartPosture:
    """The vector model's random start of `seed` (its variant-II layout) as a `StartPosture`."""
    nlp = build_posture_nlp(robot, task, joint_limits=False)
    x = random_initial_guess(nlp, robot, task, np.random.default_rng(seed))
    V = nlp.variables
    frame = np.column_stack([V.get(x, f"e{i}") for i in (1, 2, 3)])
    limbs = {n: (V.get(x, f"{n}.x1"), V.get(x, f"{n}.x2")) for n in LIMB_NAMES}
    return StartPosture(V.get(x, "b"), frame, limbs)


def _nearest_rotation(m: np.ndarray) -> np.ndarray:
    u, _, vt = np.linalg.svd(m)
    d = np.sign(np.linalg.det(u @ vt))
    return u @ np.diag([1.0, 1.0, d]) @ vt


def perturbed(
    posture: StartPosture, box_size: np.ndarray, rng: np.random.Generator, scale: float = DEFAULT_SCALE
) -> StartPosture:
    """`posture` perturbed as in the module docstring; `box_size` [normalised by H] is hi − lo of the base box."""

    def u(*shape: int) -> np.ndarray:
        return rng.uniform(-1.0, 1.0, size=shape)

    base = posture.base + scale * np.asarray(box_size, dtype=float) * u(3)
    frame = _nearest_rotation(posture.frame + scale * u(3, 3))
    limbs = {n: (unit(x1 + scale * u(3)), unit(x2 + scale * u(3))) for n, (x1, x2) in posture.limbs.items()}
    return StartPosture(base, frame, limbs)


def _middle_axis(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """y1 = x1 × x2 normalised (any axis ⟂ x1 when they are parallel): ⟂ x1 and ⟂ x2, a 1-DOF middle joint."""
    y = np.cross(x1, x2)
    if np.linalg.norm(y) < 1e-9:
        y = np.cross(x1, [0.0, 0.0, 1.0] if abs(x1[2]) < 0.9 else [1.0, 0.0, 0.0])
    return unit(y)


def start_vector(posture: StartPosture, nlp: PostureNLP, model: str) -> np.ndarray:
    """The normalised solver vector of `nlp` (of `model`, "vector" or "joint") holding `posture`, forces and
    torques zero."""
    V = nlp.variables
    x = np.zeros(V.size)
    if model == "vector":
        V.put(x, "b", posture.base)
        for i in range(3):
            V.put(x, f"e{i + 1}", posture.frame[:, i])
        for n, (x1, x2) in posture.limbs.items():
            V.put(x, f"{n}.x1", x1)
            V.put(x, f"{n}.x2", x2)
            if f"{n}.y1" in V:
                y1 = _middle_axis(x1, x2)
                V.put(x, f"{n}.y1", y1)
                V.put(x, f"{n}.z1", np.cross(x1, y1))
        return x
    if model == "joint":
        limbs = {n: (x1, _middle_axis(x1, x2), x2) for n, (x1, x2) in posture.limbs.items()}
        V.put(x, "q", np.concatenate([posture.base, coordinates_from_vectors(posture.frame.T, limbs)]))
        return into_bounds(nlp, x)
    raise MolEnvError(f"model must be 'vector' or 'joint', got {model!r}")


def perturbation_jobs(
    tasks: Sequence[str],
    models: Sequence[str],
    variants: Sequence[str],
    trials: int,
    *,
    nominal_seed: int = 0,
    scale: float = DEFAULT_SCALE,
) -> list[SolveJob]:
    """One job per task, trial, variant and model (interleaved as in `convergence_jobs`), ids
    "model/variant/task/k", each with the init vector of perturbed trial k of the task's nominal start."""
    if trials < 1:
        raise MolEnvError(f"trials must be >= 1, got {trials}")
    if not (np.isfinite(scale) and 0.0 <= scale <= 1.0):
        raise MolEnvError(f"scale must be in [0, 1], got {scale}")
    if bad := [m for m in models if m not in ("vector", "joint")]:
        raise MolEnvError(f"models must be 'vector' or 'joint', got {bad}")
    robot = coman()
    jobs = []
    for t in tasks:
        task = canonical_task(t)
        d = task.to_dict()
        lo, hi = base_box(robot, task)
        nominal = nominal_posture(robot, task, nominal_seed)
        builders = {"vector": build_posture_nlp, "joint": build_joint_nlp}
        first = {  # the first stage's NLP of each model and variant: I has joint limits, II and III start without
            (m, v): builders[m](robot, task, joint_limits=v == "I") for m in models for v in variants
        }
        for k in range(trials):
            start = perturbed(nominal, (hi - lo) / robot.height, np.random.default_rng([nominal_seed, k]), scale)
            for v in variants:
                for m in models:
                    x0 = start_vector(start, first[(m, v)], m)
                    jobs.append(SolveJob.make(f"{m}/{v}/{t}/{k}", d, v, k, init=x0, model=m))
    return jobs


def run_perturbation(
    tasks: Sequence[str],
    *,
    models: Sequence[str] = ("vector", "joint"),
    variants: Sequence[str] = ("II", "III"),
    trials: int = 1000,
    nominal_seed: int = 0,
    scale: float = DEFAULT_SCALE,
    workers: int | None = None,
    backend: str = "process",
    out_dir: str | Path | None = None,
    progress: bool = True,
) -> dict[str, Any]:
    """Run the study (resumable with `out_dir`, see `solvers.batch`) and return its summary: the convergence
    study's keys (`eval.study.convergence`) with schema `PERTURBATION_SCHEMA` and the settings."""
    jobs = perturbation_jobs(tasks, models, variants, trials, nominal_seed=nominal_seed, scale=scale)
    records, run = run_study_jobs(jobs, workers, backend, out_dir, progress)
    out = summarise(records, models, variants, tasks)
    out["schema"] = PERTURBATION_SCHEMA
    out["settings"] = {
        "trials": trials,
        "nominal_seed": nominal_seed,
        "scale": scale,
        "nominal": "the vector model's random start of nominal_seed (variant-II layout), the same posture for both "
        "models",
        "perturbation": "base + scale·(random-start box size)·U(-1,1); torso frame: nearest rotation of "
        "R + scale·U(-1,1)^(3×3); segment vectors: normalise(x + scale·U(-1,1)^3); rng default_rng([nominal_seed, k])",
        "models": list(models),
        "variants": list(variants),
        "tasks": list(tasks),
        **run,
    }
    return out
