"""The general task generator (solvers.tasks.general) and its feasibility checks (solvers.tasks.feasibility):
reproducible, every structure and kind drawn, within reach, held-out disjoint from training, solvable."""

from __future__ import annotations

import json
from collections import Counter
from dataclasses import replace

import numpy as np
import pytest

from solvers import MolEnvError, Task, canonical_task, canonical_task_names, coman, contact, reach, validate_task
from solvers.robots.model import LIMB_NAMES, Limb, Segment
from solvers.tasks.feasibility import prove_feasible, reach_screen, screen_reason, structure_key
from solvers.tasks.general import (
    HELD_OUT_STRUCTURES,
    KINDS,
    TRAIN,
    GeneralTaskSampler,
    RobotScale,
    all_structures,
    sample_general_task,
    split_structures,
    task_geometry,
    task_split,
)

ROBOT = coman()
N_DRAWS = 200  # enough that every structure appears (the rarest of the 23 train structures: 1 draw in ~25)


@pytest.fixture(scope="module")
def samples() -> dict[str, list[Task]]:
    return {
        split: [GeneralTaskSampler(ROBOT, split).sample(np.random.default_rng([1, i])) for i in range(N_DRAWS)]
        for split in ("train", "held_out")
    }


def test_reproducible_by_seed_and_json_round_trip() -> None:
    for split in ("train", "held_out"):
        a = sample_general_task(np.random.default_rng(3), ROBOT, split).to_dict()
        b = sample_general_task(np.random.default_rng(3), ROBOT, split).to_dict()
        c = sample_general_task(np.random.default_rng(4), ROBOT, split).to_dict()
        assert a == b and a != c
        again = Task.from_dict(json.loads(json.dumps(a)))  # the parameters are plain JSON
        assert again.to_dict() == a


def test_structure_keys_of_the_canonical_tasks_and_the_counts() -> None:
    keys = {n: structure_key(canonical_task(n)) for n in canonical_task_names()}
    assert keys == {
        "quadruped_sym": "pp_cc",
        "quadruped_asym": "pp_cc",
        "standing": "pp_ff",
        "single_support": "fp_ff",
        "pick_object": "pp_rf",
        "stairs_walls": "pp_cc",
    }
    assert len(all_structures()) == 27 and len(split_structures("train")) == 23
    assert set(split_structures("held_out")) == set(all_structures())
    for name in canonical_task_names():  # the screen does not refuse the paper's tasks
        assert reach_screen(canonical_task(name), ROBOT), name


def test_every_structure_kind_and_support_appears(samples: dict[str, list[Task]]) -> None:
    train, held = samples["train"], samples["held_out"]
    assert {t.extra["structure"] for t in train} == set(split_structures("train"))
    assert {t.extra["structure"] for t in held} >= HELD_OUT_STRUCTURES
    assert {t.extra["kind"] for t in train} == set(KINDS)
    supports = Counter(
        v.get("support", v.get("target")) for t in train for k, v in t.extra["params"].items() if k.endswith("arm")
    )
    assert set(supports) == {"wall", "table", "handle", "ground", "reach"}
    for t in train:
        assert structure_key(t) == t.extra["structure"]  # the key is the task's own, not only a label


def test_fixed_structure_and_kind_and_bad_requests() -> None:
    rng = np.random.default_rng(0)
    gen = GeneralTaskSampler(ROBOT, "held_out")
    assert structure_key(gen.sample(rng, structure="fp_cc")) == "fp_cc"
    assert gen.sample(rng, structure="pp_cc", kind="quadruped").extra["params"]["stance"] == "bent"
    with pytest.raises(MolEnvError, match="not drawn by the 'train' split"):
        GeneralTaskSampler(ROBOT, "train").sample(rng, structure="pp_cr")
    with pytest.raises(MolEnvError, match="unknown kind"):
        gen.sample(rng, kind="handstand")
    with pytest.raises(MolEnvError, match="is not of kind"):
        gen.sample(rng, structure="pp_ff", kind="quadruped")
    with pytest.raises(MolEnvError, match="split must be"):
        GeneralTaskSampler(ROBOT, "test")  # type: ignore[arg-type]


def test_contacts_within_reach(samples: dict[str, list[Task]]) -> None:
    """Every placed end point passes the screen and, independently, lies within the robot's reach of every other
    placed end point (`validate_task`), and a hand within leg + arm + trunk of the nearest foot."""
    for t in samples["train"] + samples["held_out"]:
        assert screen_reason(t, ROBOT) is None
        validate_task(t, ROBOT)
        feet = [t.limbs[n].point for n in ("rleg", "lleg") if t.limbs[n].mode == "contact"]
        for arm in ("rarm", "larm"):
            if t.limbs[arm].mode != "free":
                near = min(float(np.linalg.norm(t.limbs[arm].point - f)) for f in feet)
                limb = ROBOT.limbs[arm]
                assert near <= ROBOT.limbs["rleg"].reach + limb.reach + np.linalg.norm(limb.root_offset) + 0.08


def test_held_out_is_disjoint_from_train_by_the_declared_criterion(samples: dict[str, list[Task]]) -> None:
    assert all(task_split(t, ROBOT) == "train" for t in samples["train"])
    assert all(task_split(t, ROBOT) == "held_out" for t in samples["held_out"])
    assert not {t.extra["structure"] for t in samples["train"]} & HELD_OUT_STRUCTURES
    leg = RobotScale.of(ROBOT).leg
    geo = [task_geometry(t) for t in samples["train"]]
    assert max(g["slope_deg"] for g in geo) <= TRAIN.slope_deg + 1e-9
    assert max(g.get("step", 0.0) for g in geo) <= TRAIN.step * leg + 1e-9
    novelties = Counter(t.extra["novelty"] for t in samples["held_out"])
    assert set(novelties) == {"structure", "slope", "step"}
    # the criterion itself, on hand-made tasks: 12° of slope, a half-leg step, a held-out structure
    tilted = contact((0, 0.07, 0), normal=(np.sin(0.21), 0, np.cos(0.21)), contact_type="patch")
    assert task_split(Task("t", {"lleg": tilted}), ROBOT) == "held_out"
    assert task_split(canonical_task("single_support"), ROBOT) == "train"
    high = contact((0.2, 0.09, 0.5 * leg), contact_type="patch")
    assert task_split(Task("t", {"rleg": canonical_task("standing").limbs["rleg"], "lleg": high}), ROBOT) == "held_out"
    stand = canonical_task("standing").limbs
    hand = contact((0.3, -0.3, 0.6), normal=(0, 1, 0), contact_type="point")
    assert task_split(Task("t", {**stand, "rarm": hand, "larm": reach((0.3, 0.2, 0.5))}), ROBOT) == "held_out"


def test_scaled_robot_scales_the_tasks() -> None:
    """A robot 1.5 times larger (every length) gets the same draws 1.5 times larger."""

    def bigger(limb: Limb) -> Limb:
        def seg(s: Segment) -> Segment:
            return replace(s, length=1.5 * s.length)

        offset = tuple(1.5 * v for v in limb.root_offset)
        return replace(
            limb,
            upper=seg(limb.upper),
            lower=seg(limb.lower),
            root_offset=offset,
            patch_half_width=1.5 * limb.patch_half_width,
        )

    big = replace(ROBOT, limbs={n: bigger(limb) for n, limb in ROBOT.limbs.items()}, height=1.5 * ROBOT.height)
    assert RobotScale.of(big).leg == pytest.approx(1.5 * RobotScale.of(ROBOT).leg)
    same = 0
    for i in range(10):
        a = GeneralTaskSampler(ROBOT).sample(np.random.default_rng([2, i]), structure="pp_cf")
        b = GeneralTaskSampler(big).sample(np.random.default_rng([2, i]), structure="pp_cf")
        if a.extra["tries"] == b.extra["tries"] == 1:
            for n in ("rleg", "lleg", "rarm"):
                np.testing.assert_allclose(b.limbs[n].point, 1.5 * a.limbs[n].point, atol=1e-9)
            same += 1
    assert same >= 5


def test_an_out_of_reach_request_is_screened_out_and_fails_to_solve() -> None:
    """A hand reach 1 m to the side of a standing robot: `validate_task`'s pairwise bound lets it through, the
    screen refuses it, and real solves confirm it is infeasible."""
    stand = canonical_task("standing").limbs
    far = Task("far", {**stand, "rarm": reach((0.0, -1.0, 0.3))})
    validate_task(far, ROBOT)
    assert "no torso pose" in str(screen_reason(far, ROBOT))
    report = prove_feasible([far], ROBOT, starts=2)
    assert report.rejection_rate == 1.0 and report.rejected == [far]


def test_a_small_sample_solves() -> None:
    """Real solves (variant III, up to 2 random starts): 12 training tasks, 12 held-out."""
    for split in ("train", "held_out"):
        gen = GeneralTaskSampler(ROBOT, split)
        tasks = [gen.sample(np.random.default_rng([11, i])) for i in range(12)]
        report = prove_feasible(tasks, ROBOT, starts=2)
        assert report.rejection_rate <= 2 / 12, (split, report.to_dict())
        assert sum(e["n"] for e in report.per_structure.values()) == 12


def test_a_urdf_robot_gets_tasks_of_its_size_that_solve() -> None:
    """The G1 (leg reach 0.66 m against coman's 0.43 m): its tasks are screened with its own limbs and solve."""
    pytest.importorskip("pinocchio")
    from solvers.robots import load_robot

    g1 = load_robot("g1")
    tasks = [GeneralTaskSampler(g1).sample(np.random.default_rng([5, i])) for i in range(6)]
    assert all(reach_screen(t, g1) for t in tasks)
    small = [GeneralTaskSampler(ROBOT).sample(np.random.default_rng([5, i])) for i in range(6)]
    spread = [max(np.ptp([t.limbs[n].point for n in LIMB_NAMES if t.limbs[n].mode != "free"], axis=0)) for t in tasks]
    spread_small = [
        max(np.ptp([t.limbs[n].point for n in LIMB_NAMES if t.limbs[n].mode != "free"], axis=0)) for t in small
    ]
    assert np.mean(spread) > 1.2 * np.mean(spread_small)
    report = prove_feasible(tasks, g1, starts=2)
    assert report.rejection_rate <= 1 / 6, report.to_dict()
