"""`verify_solution`: simulate a solved posture in PyBullet, check the hold criteria, report.

Three steps: simulate (`simulate`: the URDF posture, the scene, the open-loop phase and the torque-controlled
hold), criteria (`eval.verify.criteria.hold_criteria`), report (`build_report`: the figures, settings and notes of
a `VerifyReport`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from eval.verify.angles import Posture, posture_from_solution
from eval.verify.criteria import contact_force_errors, hold_criteria, total_force_error
from eval.verify.hold import HoldSettings, simulate_hold, simulate_open_loop
from eval.verify.report import Criterion, Thresholds, VerifyReport
from eval.verify.scene import Surface, scene_surfaces
from solvers.robots.model import RobotModel, coman
from solvers.solution import Solution


@dataclass(frozen=True)
class Simulation:
    """What the simulation measured: the URDF posture, the scene, the hold run's and the open-loop phase's
    measurements (`simulate_hold`, `simulate_open_loop`)."""

    posture: Posture
    surfaces: list[Surface]
    hold: dict[str, Any]
    open_loop: dict[str, Any]


def verify_solution(
    solution: Solution,
    robot: RobotModel | None = None,
    *,
    duration_s: float = 2.0,
    feedforward: bool = True,
    friction_scale: float = 1.0,
    image: str | Path | None = None,
    gui: bool = False,
    thresholds: Thresholds | None = None,
    settings: HoldSettings | None = None,
    ignore_collisions: tuple[tuple[str, str], ...] = (),
) -> VerifyReport:
    """Simulate `solution` in PyBullet for `duration_s` [s] and check that it holds.

    Args:
        solution: a `Solution` (any variant; variant II middle axes are reconstructed).
        robot: its robot model (default `solvers.coman()`).
        duration_s: simulated time [s] (≥ 2 s recommended).
        feedforward: apply the solution's joint torques (False: PD only, a negative control).
        friction_scale: multiplies every contact's μ in the scene (1: the task's μ, no inflation).
        image: path of an offscreen TinyRenderer PNG of the final state, or None.
        gui: open the PyBullet GUI instead of DIRECT.
        thresholds: pass/fail limits (default `Thresholds()`); settings: simulation settings.
        ignore_collisions: (robot link, surface name) pairs whose collisions are switched off — a diagnostic
            (e.g. ``(("rarm_lower", "rarm_surface"),)``), recorded in the report's settings and notes.
    Raises:
        InvalidSolutionError: the solution is not a posture of `robot` (lengths, masses, frames, contacts).
    """
    robot = robot or coman()
    th = thresholds or Thresholds()
    st = settings or HoldSettings()
    sim = simulate(
        solution,
        robot,
        duration_s=duration_s,
        feedforward=feedforward,
        friction_scale=friction_scale,
        image=image,
        gui=gui,
        unexpected_force_n=th.unexpected_force_n,
        settings=st,
        ignore_collisions=tuple(ignore_collisions),
    )
    criteria = hold_criteria(solution, robot, sim.posture, sim.hold, sim.open_loop, th)
    run = {"duration_s": duration_s, "feedforward": feedforward, "friction_scale": friction_scale}
    return build_report(solution, robot, sim, criteria, run, th, st, tuple(ignore_collisions))


def simulate(
    solution: Solution,
    robot: RobotModel,
    *,
    duration_s: float,
    feedforward: bool,
    friction_scale: float,
    image: str | Path | None,
    gui: bool,
    unexpected_force_n: float,
    settings: HoldSettings,
    ignore_collisions: tuple[tuple[str, str], ...],
) -> Simulation:
    """The posture on the robot's URDF, its scene, then the open-loop phase and the hold run."""
    post = posture_from_solution(solution, robot)
    surfaces = scene_surfaces(solution, robot, {k: v for k, v in post.link_frames.items() if k.endswith("_foot")})
    common = {"feedforward": feedforward, "friction_scale": friction_scale, "settings": settings}
    ol = simulate_open_loop(solution, robot, post, surfaces, **common, ignore_collisions=ignore_collisions)
    hold = simulate_hold(
        solution,
        robot,
        post,
        surfaces,
        duration_s=duration_s,
        **common,
        image=image,
        gui=gui,
        unexpected_force_n=unexpected_force_n,
        ignore_collisions=ignore_collisions,
    )
    return Simulation(post, surfaces, hold, ol)


def build_report(
    solution: Solution,
    robot: RobotModel,
    sim: Simulation,
    criteria: list[Criterion],
    run: dict[str, Any],
    th: Thresholds,
    st: HoldSettings,
    ignore_collisions: tuple[tuple[str, str], ...],
) -> VerifyReport:
    """The `VerifyReport` of `criteria`, with the measured figures, the settings of the run and its notes."""
    m = sim.hold
    settings = {
        **run,
        "friction_used": m["mu_used"],
        "friction_model": solution.friction_model,
        **st.to_dict(),
        "thresholds": th.to_dict(),
        "ignore_collisions": [list(p) for p in ignore_collisions],
        "urdf": m["urdf"],
        "image": m.get("image"),
    }
    return VerifyReport(
        task=solution.task,
        robot=solution.robot,
        passed=all(c.passed for c in criteria),
        criteria=criteria,
        figures=report_figures(solution, robot, sim),
        settings=settings,
        joint_angles=sim.posture.angles,
        range_violations=sim.posture.range_violations,
        scene=[s.to_dict() for s in sim.surfaces],
        solution_success=bool(solution.success),
        notes=report_notes(solution, sim.surfaces, ignore_collisions),
    )


HOLD_FIGURES = ("base_drift_m", "final_base_drift_m", "base_rotation_deg", "final_base_rotation_deg", "slip_m",
                "contact_fraction", "contact_lost_at_s", "unexpected_contacts", "pd_share")  # fmt: skip


def report_figures(solution: Solution, robot: RobotModel, sim: Simulation) -> dict[str, Any]:
    """The measured figures of a report (SI units; errors as fractions of the weight)."""
    m, ol = sim.hold, sim.open_loop
    contacts = [n for n, ls in solution.limbs.items() if ls.mode == "contact"]
    return {
        **{key: m[key] for key in HOLD_FIGURES},
        "open_loop_share": ol["unbalanced_share"],
        "open_loop_unbalanced_torques_nm": ol["unbalanced_torques_nm"],
        "open_loop_max_joint_excursion_rad": ol["max_joint_excursion_rad"],
        "open_loop_max_base_drift_m": ol["max_base_drift_m"],
        "total_force_n": m["total_force"],
        "normal_force_sum_n": m["normal_force_sum"],
        "weight_n": robot.weight,
        "total_force_error": total_force_error(robot, m),
        "contact_force_error": contact_force_errors(solution, robot, m),
        "pybullet_forces_n": m["pybullet_forces"],
        "solution_forces_n": {n: np.asarray(solution.limbs[n].force).tolist() for n in contacts},
        "feedforward_torques_nm": sim.posture.feedforward,
        "final_angles": m["final_angles"],
        "saturated_joints": m["saturated_joints"],
        "sim_wall_time_s": m["sim_wall_time_s"],
    }


def report_notes(
    solution: Solution, surfaces: list[Surface], ignore_collisions: tuple[tuple[str, str], ...]
) -> list[str]:
    """What a reader of the report must know: diagnostics switched on, slabs that dip, the friction model."""
    notes = []
    if ignore_collisions:
        notes.append(f"collisions switched off (diagnostic): {list(ignore_collisions)}")
    for surface in surfaces:
        if surface.clear_of:
            notes.append(
                f"{', '.join(surface.clear_of)}: on a slab that dips into the {surface.name}, their end "
                f"effectors do not collide with the {surface.name}"
            )
    if solution.friction_model != "inscribed":
        notes.append(f"friction model {solution.friction_model!r}: forces may lie outside Coulomb's cone")
    if not solution.success:
        notes.append(f"the solver reported failure: {solution.status}")
    return notes
