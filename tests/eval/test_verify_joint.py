"""PyBullet hold test (eval.verify, unchanged) of the joint-space model's variant-III solutions."""

from __future__ import annotations

import json

import pytest

from eval.verify import verify_solution
from solvers import canonical_task_names
from tests.solvers.joint_cache import best, iii_solutions
from tests.solvers.statics_check import statics_failures


@pytest.mark.parametrize("name", canonical_task_names())
def test_best_joint_space_optimum_holds(name: str) -> None:
    sol = best("joint", name)
    assert sol.model == "joint"
    assert statics_failures(json.loads(sol.to_json())) == []  # an equilibrium on paper, checked independently
    rep = verify_solution(sol)
    assert rep.passed, rep.summary() + "\n" + "\n".join(f"{c.name}: {c.value} ({c.detail})" for c in rep.criteria)


def test_a_joint_space_local_minimum_of_standing_is_underground_and_falls() -> None:
    """Seed 2 of standing ends in a local minimum far above the best objective: the torso upside down and the
    pelvis and arms below the ground. It is an equilibrium on paper (the NLP has no ground-penetration
    constraint for bodies other than the contact limbs' lower segments), and PyBullet rejects it."""
    sols = iii_solutions("joint", "standing")
    local = sols[2]
    assert local.success and local.objective > best("joint", "standing").objective + 0.1
    assert statics_failures(json.loads(local.to_json())) == []
    assert local.base[2] < 0 and local.torso_frame[2][2] < 0  # pelvis below the ground, e3 pointing down
    rep = verify_solution(local)
    assert not rep.passed
    assert "unexpected_contacts" in {c.name for c in rep.criteria if not c.passed}
