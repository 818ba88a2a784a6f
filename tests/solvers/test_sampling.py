"""Task families (solvers.tasks.sampling): reproducible, structure-preserving, disjoint held-out ranges, solvable."""

from __future__ import annotations

import json
from dataclasses import replace

import numpy as np
import pytest

from solvers import MolEnvError, PostureProblem, Task, coman
from solvers.errors import InvalidTaskError
from solvers.tasks.sampling import (
    MIN_CONTACT_GAP,
    NOMINAL_FRICTION,
    NOMINAL_STEP,
    NOMINAL_WALL,
    RANGES,
    TaskSampler,
    family_names,
)

ROBOT = coman()


def _magnitudes(task: Task) -> dict[str, list[float]]:
    """Every drawn magnitude of a sampled task, by band name."""
    out: dict[str, list[float]] = {k: [] for k in RANGES["default"].to_dict()}
    p = task.extra["params"]
    if "step_height" in p:
        out["step"].append(abs(p["step_height"] - NOMINAL_STEP))
        out["wall"].append(abs(p["wall_distance"] - NOMINAL_WALL))
    for name, lp in p.items():
        if not isinstance(lp, dict):
            continue
        if "offset" in lp:
            out["object_offset"].append(float(np.linalg.norm(lp["offset"])))
            continue
        out["jitter"].append(float(np.linalg.norm(lp["jitter"])))
        out["yaw_deg"].append(abs(lp["yaw_deg"]))
        out["friction"].append(abs(lp["friction"] - NOMINAL_FRICTION))
        if task.limbs[name].frame[2][2] > 0.5:
            out["tilt_deg"].append(lp["tilt_deg"])
    return out


@pytest.mark.parametrize("family", family_names())
def test_samples_are_reproducible_and_keep_the_structure(family: str) -> None:
    sampler = TaskSampler(family)
    a = [sampler.sample(np.random.default_rng(7)).to_dict() for _ in range(2)]
    assert a[0] == a[1]
    rng = np.random.default_rng(7)
    b, c = sampler.sample(rng), sampler.sample(rng)
    assert b.to_dict() == a[0] and c.to_dict() != a[0]
    for ranges in ("default", "wide", "held_out"):
        t = TaskSampler(family, ranges).sample(rng)
        assert t.structure == sampler.structure
        json.dumps(t.to_dict())  # the parameters go into task files as plain JSON
        assert Task.from_dict(json.loads(json.dumps(t.to_dict()))).structure == t.structure


@pytest.mark.parametrize("family", family_names())
def test_held_out_ranges_are_disjoint_from_the_default(family: str) -> None:
    rng = np.random.default_rng(0)
    for ranges in ("default", "held_out", "wide"):
        bands = RANGES[ranges].to_dict()
        default = RANGES["default"].to_dict()
        for _ in range(20):
            for key, values in _magnitudes(TaskSampler(family, ranges).sample(rng)).items():
                lo, hi = bands[key]
                assert all(lo - 1e-9 <= v <= hi + 1e-9 for v in values), (ranges, key, values)
                if ranges == "held_out":
                    assert all(v >= default[key][1] - 1e-9 for v in values), (key, values)


def test_wide_covers_default_and_held_out() -> None:
    wide, default, held = (RANGES[r].to_dict() for r in ("wide", "default", "held_out"))
    for key, (lo, hi) in wide.items():
        assert lo <= default[key][0] and hi >= held[key][1] and held[key][0] == default[key][1], key


def test_a_given_episode_task_is_checked() -> None:
    sampler = TaskSampler("standing")
    with pytest.raises(InvalidTaskError, match="apart"):
        far = {**sampler.nominal.limbs, "lleg": replace(sampler.nominal.limbs["lleg"], target=(0.0, 3.0, 0.0))}
        sampler.episode_task(np.random.default_rng(0), Task("far", far))
    assert sampler.episode_task(np.random.default_rng(0), sampler.nominal) is sampler.nominal


def test_stairs_family_moves_the_step_and_the_walls() -> None:
    t = TaskSampler("stairs_walls", "held_out").sample(np.random.default_rng(3))
    p = t.extra["params"]
    assert t.limbs["lleg"].point[2] == pytest.approx(p["step_height"], abs=1e-12)  # tilt keeps the target
    for hand in ("rarm", "larm"):
        assert abs(t.limbs[hand].point[1]) == pytest.approx(p["wall_distance"], abs=1e-12)


@pytest.mark.parametrize("family", family_names())
def test_variant_ii_solves_sampled_tasks_of_every_family(family: str) -> None:
    sampler = TaskSampler(family, "wide")
    problem = PostureProblem(ROBOT, sampler.nominal, variant="II")
    rng = np.random.default_rng(11)
    sols = [problem.solve(task=sampler.sample(rng), seed=k) for k in range(4)]
    # random starts on standing hit IPOPT's iteration cap about 2 % of the time (README, benchmark)
    assert sum(s.success for s in sols) >= 3, [(s.status, s.iterations) for s in sols]
    assert problem.n_builds == 1


def test_bad_arguments_and_unreachable_families() -> None:
    with pytest.raises(InvalidTaskError, match="unknown task family"):
        TaskSampler("cartwheel")
    with pytest.raises(MolEnvError, match="ranges"):
        TaskSampler("standing", "huge")  # type: ignore[arg-type]
    # 4 cm limbs, hips 1 m apart: the family is placed in the robot's dimensions (feet 1.23 hip widths apart,
    # as coman()'s), which 4 cm legs cannot spread to
    short = ROBOT.with_changes(
        limbs={
            n: replace(
                lb,
                upper=replace(lb.upper, length=0.02),
                lower=replace(lb.lower, length=0.02),
                root_offset=(0.0, 0.5 * np.sign(lb.root_offset[1]), 0.0)
                if lb.end_effector == "foot"
                else lb.root_offset,
            )
            for n, lb in ROBOT.limbs.items()
        }
    )
    with pytest.raises(MolEnvError, match="no feasible task in 5 draws"):
        TaskSampler("quadruped_sym", robot=short, max_tries=5).sample(np.random.default_rng(0))


def test_sampled_contacts_keep_their_soles_apart() -> None:
    rng = np.random.default_rng(2)
    sampler = TaskSampler("standing", "held_out")  # feet 14.6 cm apart, jittered by up to 5 cm each
    gaps = [
        float(np.linalg.norm(t.limbs["rleg"].point - t.limbs["lleg"].point))
        for t in (sampler.sample(rng) for _ in range(200))
    ]
    assert min(gaps) >= 0.05 + 0.05 + MIN_CONTACT_GAP
