"""A negative control for every hold criterion: a case in which that criterion alone fails, and it is the one
reported.

The traces are real: standing is simulated once (`simulate_open_loop`, `simulate_hold`, as `verify_solution`
runs them) and recorded. Each control replays that trace through `verify_solution` with one measurement moved
just past its threshold (and, as a positive control, just inside it), so every other criterion sees the real,
passing figures. The slip *measurement* is also checked on a real slide: both feet on a 10° ramp with 10 % of
their friction, which slide along the slope.
"""

from __future__ import annotations

import copy
import math
from collections.abc import Callable
from typing import Any

import numpy as np
import pytest

import eval.verify.pipeline as verify_module  # where verify_solution looks the simulations up
from eval.verify import Thresholds, format_report_table, verify_solution
from eval.verify.hold import in_plane_displacement
from solvers import PostureProblem, Solution, canonical_task, coman
from tests.eval.ramp import feet_on_a_ramp

ROBOT = coman()
TH = Thresholds()
W = ROBOT.weight  # [N]
EPS = 1e-3  # relative step past (or inside) a threshold


@pytest.fixture(scope="module")
def recorded() -> tuple[Solution, dict[str, Any], dict[str, Any]]:
    """Standing (variant III, seed 0) and its real open-loop and hold traces; the unperturbed replay passes."""
    sol = PostureProblem(ROBOT, canonical_task("standing"), variant="III").solve(seed=0)
    assert sol.success, sol.status
    traces: dict[str, Any] = {}
    real_hold, real_open_loop = verify_module.simulate_hold, verify_module.simulate_open_loop

    def hold(*args: Any, **kwargs: Any) -> dict[str, Any]:
        traces["hold"] = real_hold(*args, **kwargs)
        return traces["hold"]

    def open_loop(*args: Any, **kwargs: Any) -> dict[str, Any]:
        traces["open_loop"] = real_open_loop(*args, **kwargs)
        return traces["open_loop"]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(verify_module, "simulate_hold", hold)
        mp.setattr(verify_module, "simulate_open_loop", open_loop)
        rep = verify_solution(sol, duration_s=1.0)
    assert rep.passed, rep.summary()
    return sol, traces["hold"], traces["open_loop"]


def _replay(sol: Solution, hold: dict[str, Any], open_loop: dict[str, Any]) -> verify_module.VerifyReport:
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(verify_module, "simulate_hold", lambda *a, **k: copy.deepcopy(hold))
        mp.setattr(verify_module, "simulate_open_loop", lambda *a, **k: copy.deepcopy(open_loop))
        return verify_solution(sol, duration_s=1.0)


def _forces_off_by(error: float) -> Callable[[dict, dict, Solution], None]:
    """Each foot's PyBullet force = the solution's ± error·W along x: the sum stays the weight."""

    def change(hold: dict, _ol: dict, sol: Solution) -> None:
        offset = np.array([error * W, 0.0, 0.0])
        hold["pybullet_forces"]["rleg"] = (sol.limbs["rleg"].force + offset).tolist()
        hold["pybullet_forces"]["lleg"] = (sol.limbs["lleg"].force - offset).tolist()

    return change


def _unexpected(_count: float) -> Callable[[dict, dict, Solution], None]:
    def change(hold: dict, _ol: dict, _sol: Solution) -> None:
        hold["unexpected_contacts"] = [
            {"link": "rarm_lower", "surface": "ground", "first_time_s": 0.5, "max_normal_force": 0.2}
        ] * int(_count)

    return change


def _set(key: str, sub: str | None = None, trace: str = "hold") -> Callable[[float], Callable]:
    def at(value: float) -> Callable[[dict, dict, Solution], None]:
        def change(hold: dict, ol: dict, _sol: Solution) -> None:
            d = hold if trace == "hold" else ol
            if sub is None:
                d[key] = value
            else:
                d[key][sub] = value

        return change

    return at


def _total_force_off_by(error: float) -> Callable[[dict, dict, Solution], None]:
    def change(hold: dict, _ol: dict, _sol: Solution) -> None:
        hold["total_force"] = [0.0, error * W, W]  # |ΣF − W ẑ| / W = error, the per-foot forces unchanged

    return change


# criterion: (how to set its measurement to a value, its threshold, "max" or "min" criterion)
CONTROLS: dict[str, tuple[Callable[[float], Callable], float, str]] = {
    "base_drift": (_set("base_drift_m"), TH.base_drift_m, "max"),
    "base_rotation": (_set("base_rotation_deg"), TH.base_rotation_deg, "max"),
    "slip": (_set("slip_m", "lleg"), TH.slip_m, "max"),
    "contacts_kept": (_set("contact_fraction", "rleg"), TH.contact_fraction, "min"),
    "unexpected_contacts": (_unexpected, 0.0, "count"),
    "open_loop": (_set("unbalanced_share", trace="open_loop"), TH.open_loop_share, "max"),
    "pd_share": (_set("pd_share"), TH.pd_share, "max"),
    "total_force": (_total_force_off_by, TH.total_force_error, "max"),
    "contact_forces": (_forces_off_by, TH.contact_force_error, "max"),
}


def _values(threshold: float, kind: str) -> tuple[float, float]:
    """(a value just inside the threshold, one just past it)."""
    if kind == "count":
        return 0.0, 1.0
    if kind == "min":
        return threshold * (1 + EPS) if threshold < 1 else threshold, threshold * (1 - EPS)
    return threshold * (1 - EPS), threshold * (1 + EPS)


@pytest.mark.parametrize("name", list(CONTROLS))
def test_only_the_perturbed_criterion_fails(recorded, name: str) -> None:
    sol, hold, open_loop = recorded
    at, threshold, kind = CONTROLS[name]
    inside, past = _values(threshold, kind)
    for value, should_fail in ((inside, False), (past, True)):
        h, o = copy.deepcopy(hold), copy.deepcopy(open_loop)
        at(value)(h, o, sol)
        rep = _replay(sol, h, o)
        assert rep.failed == ([name] if should_fail else []), (value, rep.failed)
        assert rep.passed is not should_fail
        c = rep.criterion(name)
        assert c.value == pytest.approx(value, rel=1e-9, abs=1e-12) and c.threshold == pytest.approx(threshold)
        if should_fail:
            assert f"FAIL: {name}" in format_report_table({"standing": rep})
            assert rep.to_dict()["failed"] == [name]


def test_every_hold_criterion_has_a_negative_control(recorded) -> None:
    sol, hold, open_loop = recorded
    rep = _replay(sol, hold, open_loop)
    hold_criteria = {c.name for c in rep.criteria} - {"solver_success", "solution_statics", "joint_ranges"}
    assert hold_criteria == set(CONTROLS)


def test_in_plane_displacement_ignores_motion_along_the_normal() -> None:
    """A contact point that sinks 3 mm into a 30° slope and slides 4 mm along it has slipped 4 mm."""
    a = math.radians(30.0)
    normal = np.array([math.sin(a), 0.0, math.cos(a)])
    along = np.array([math.cos(a), 0.0, -math.sin(a)])
    assert in_plane_displacement(-0.003 * normal, normal) == pytest.approx(0.0, abs=1e-15)
    assert in_plane_displacement(0.004 * along, normal) == pytest.approx(0.004, rel=1e-12)
    assert in_plane_displacement(0.004 * along - 0.003 * normal, normal) == pytest.approx(0.004, rel=1e-12)
    assert in_plane_displacement(np.array([0.0, 0.002, 0.0]), normal) == pytest.approx(0.002, rel=1e-12)


def test_feet_sliding_down_a_ramp_fail_the_slip_criterion() -> None:
    """Both feet on a 10° ramp need friction tan 10° = 0.176 of their normal force; at 20 % of μ = 0.8 they have
    0.16, and the robot slides down the slope on its soles, which stay on the surface (no motion along the
    normal, measured: < 0.1 mm): the slip, measured in the surface plane, reads about 2 cm in 0.5 s, four times
    the 5 mm threshold. (At 10 % of μ it falls off the ramp instead.)"""
    sol = PostureProblem(ROBOT, feet_on_a_ramp(10.0), variant="III").solve(seed=0)
    assert sol.success, sol.status
    rep = verify_solution(sol, friction_scale=0.2, duration_s=0.5)
    assert "slip" in rep.failed and "contacts_kept" not in rep.failed  # sliding, not lifting off
    slips = rep.figures["slip_m"]
    assert min(slips.values()) > 0.01, slips  # both feet slide by centimetres
