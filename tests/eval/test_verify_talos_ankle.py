"""The Talos pick_object on its original URDF with the ankle model (`Limb.sole_height`): on flat soles it holds,
and with 0.9 of its feed-forward it fails (the negative control); folded into the shank it fell (drift 1.0 m on
flat soles, docs/robots-verify.md)."""

from __future__ import annotations

import pytest

from eval.verify.original_verify import verify_on_original
from solvers import PostureProblem
from solvers.robots import load_urdf_robot
from solvers.tasks import canonical_task

pytest.importorskip("pinocchio")


def test_talos_pick_object_holds_on_flat_soles_and_0_9_fails():
    talos = load_urdf_robot("talos")
    sol = PostureProblem(talos.model, canonical_task("pick_object", talos.model), variant="III").solve(seed=0)
    assert sol.success, sol.status
    report = verify_on_original(talos, sol, flat_soles=True)
    assert report.passed, report.failed
    assert report.criterion("open_loop").value < 0.005
    assert max(report.figures["model_to_robot"]["placement_error_m"].values()) < 1e-4
    scaled = verify_on_original(talos, sol, flat_soles=True, feedforward_scale=0.9, duration_s=0.3)
    assert "open_loop" in scaled.failed
