"""PyBullet verification that a solved posture holds statically.

    from eval.verify import verify_solution, VerifyReport, format_report_table
    report = verify_solution(sol)            # robot defaults to solvers.coman()
    report.passed, report.failed, report.to_json("out/verify_standing.json")

Pipeline: `urdf` (the robot as a URDF generated from the `RobotModel`), `angles` (URDF joint angles, axes and
feed-forward torques of a vector solution), `scene` (ground + one slab per off-ground contact), `hold` (the
torque-controlled simulation), `report` (criteria and the `VerifyReport`). A failed check is a report; only a
solution that is not a posture of the robot raises `solvers.errors.InvalidSolutionError`.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from eval.verify.angles import Posture, check_solution, posture_from_solution
from eval.verify.hold import HoldSettings, pybullet_joint_positions, simulate_hold, simulate_open_loop
from eval.verify.report import Criterion, Thresholds, VerifyReport, format_report_table
from eval.verify.scene import Surface, scene_surfaces
from eval.verify.urdf import build_urdf, write_urdf
from solvers.robots.model import RobotModel, coman
from solvers.solution import Solution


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
    post = posture_from_solution(solution, robot)
    surfaces = scene_surfaces(solution, robot, {k: v for k, v in post.link_frames.items() if k.endswith("_foot")})
    ol = simulate_open_loop(
        solution,
        robot,
        post,
        surfaces,
        feedforward=feedforward,
        friction_scale=friction_scale,
        settings=st,
        ignore_collisions=tuple(ignore_collisions),
    )
    m = simulate_hold(
        solution,
        robot,
        post,
        surfaces,
        duration_s=duration_s,
        feedforward=feedforward,
        friction_scale=friction_scale,
        settings=st,
        image=image,
        gui=gui,
        unexpected_force_n=th.unexpected_force_n,
        ignore_collisions=tuple(ignore_collisions),
    )
    W = robot.weight
    contacts = [n for n, ls in solution.limbs.items() if ls.mode == "contact"]
    sol_forces = {n: solution.limbs[n].force for n in contacts}
    force_err = {n: float(np.linalg.norm(np.asarray(m["pybullet_forces"][n]) - sol_forces[n]) / W) for n in contacts}
    total_err = float(np.linalg.norm(np.asarray(m["total_force"]) - np.array([0.0, 0.0, W])) / W)
    worst_range = max(post.range_violations.values(), default=0.0)
    slip = max(m["slip_m"].values(), default=0.0)
    normal = {n: float(sol_forces[n] @ np.asarray(solution.limbs[n].surface_frame)[2]) for n in contacts}
    loaded = {n for n in contacts if normal[n] > th.loaded_contact * W}
    kept = min((v for n, v in m["contact_fraction"].items() if n in loaded), default=1.0)
    worst_force = max(force_err.values(), default=0.0)
    n_unexp = len(m["unexpected_contacts"])

    def crit(
        name: str, value: float, threshold: float, unit: str, detail: str = "", minimum: bool = False
    ) -> Criterion:
        ok = value >= threshold if minimum else value <= threshold
        return Criterion(name, float(value), float(threshold), bool(ok), unit, detail)

    def per_limb(d: dict[str, float], scale: float = 1.0, fmt: str = ".2f") -> str:
        return ", ".join(f"{k} {v * scale:{fmt}}" for k, v in d.items())

    net_f, net_m = solution.net_wrench()
    residual = max(float(np.linalg.norm(net_f)), float(np.linalg.norm(net_m))) / W
    criteria = [
        crit("solver_success", float(solution.success), 1.0, "bool", solution.status, minimum=True),
        crit(
            "solution_statics",
            residual,
            th.statics_residual,
            "fraction of weight",
            f"net force {np.round(net_f, 3).tolist()} N, net moment {np.round(net_m, 3).tolist()} N·m",
        ),
        crit(
            "joint_ranges",
            worst_range,
            th.range_tol_rad,
            "rad",
            ", ".join(f"{k} +{v:.3f}" for k, v in post.range_violations.items()) or "all angles in range",
        ),
        crit("base_drift", m["base_drift_m"], th.base_drift_m, "m"),
        crit("base_rotation", m["base_rotation_deg"], th.base_rotation_deg, "deg"),
        crit("slip", slip, th.slip_m, "m", "mm: " + per_limb(m["slip_m"], 1000.0)),
        crit(
            "contacts_kept",
            kept,
            th.contact_fraction,
            "fraction",
            per_limb({n: v for n, v in m["contact_fraction"].items() if n in loaded})
            + "".join(f"; {n} unloaded in the solution" for n in contacts if n not in loaded)
            + (f"; lost at {per_limb(m['contact_lost_at_s'], fmt='.3f')} s" if m["contact_lost_at_s"] else ""),
            minimum=True,
        ),
        crit(
            "unexpected_contacts",
            n_unexp,
            0,
            "count",
            "; ".join(
                f"{u['link']}-{u['surface']} from {u['first_time_s']:.3f} s, up to {u['max_normal_force']:.1f} N"
                for u in m["unexpected_contacts"]
            )
            or "none",
        ),
        crit(
            "open_loop",
            ol["unbalanced_share"],
            th.open_loop_share,
            "fraction of feed-forward",
            f"unbalanced {sum(abs(v) for v in ol['unbalanced_torques_nm'].values()):.3f} N·m of "
            f"{ol['feedforward_abs_sum_nm']:.3f} N·m feed-forward; largest: "
            + per_limb(dict(sorted(ol["unbalanced_torques_nm"].items(), key=lambda kv: -abs(kv[1]))[:3]), fmt=".3f"),
        ),
        crit("pd_share", m["pd_share"], th.pd_share, "fraction of applied torque"),
        crit(
            "total_force",
            total_err,
            th.total_force_error,
            "fraction of weight",
            f"sum {np.round(m['total_force'], 1).tolist()} N vs weight {W:.1f} N",
        ),
        crit(
            "contact_forces",
            worst_force,
            th.contact_force_error,
            "fraction of weight",
            per_limb(force_err, 100.0, ".1f") + " (% of weight)",
        ),
    ]
    figures = {
        "base_drift_m": m["base_drift_m"],
        "final_base_drift_m": m["final_base_drift_m"],
        "base_rotation_deg": m["base_rotation_deg"],
        "final_base_rotation_deg": m["final_base_rotation_deg"],
        "slip_m": m["slip_m"],
        "contact_fraction": m["contact_fraction"],
        "contact_lost_at_s": m["contact_lost_at_s"],
        "unexpected_contacts": m["unexpected_contacts"],
        "pd_share": m["pd_share"],
        "open_loop_share": ol["unbalanced_share"],
        "open_loop_unbalanced_torques_nm": ol["unbalanced_torques_nm"],
        "open_loop_max_joint_excursion_rad": ol["max_joint_excursion_rad"],
        "open_loop_max_base_drift_m": ol["max_base_drift_m"],
        "total_force_n": m["total_force"],
        "normal_force_sum_n": m["normal_force_sum"],
        "weight_n": W,
        "total_force_error": total_err,
        "contact_force_error": force_err,
        "pybullet_forces_n": m["pybullet_forces"],
        "solution_forces_n": {n: f.tolist() for n, f in sol_forces.items()},
        "feedforward_torques_nm": post.feedforward,
        "final_angles": m["final_angles"],
        "saturated_joints": m["saturated_joints"],
        "sim_wall_time_s": m["sim_wall_time_s"],
    }
    settings_d = {
        "duration_s": duration_s,
        "feedforward": feedforward,
        "friction_scale": friction_scale,
        "friction_used": m["mu_used"],
        "friction_model": solution.friction_model,
        **st.to_dict(),
        "thresholds": th.to_dict(),
        "ignore_collisions": [list(p) for p in ignore_collisions],
        "urdf": m["urdf"],
        "image": m.get("image"),
    }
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
    return VerifyReport(
        task=solution.task,
        robot=solution.robot,
        passed=all(c.passed for c in criteria),
        criteria=criteria,
        figures=figures,
        settings=settings_d,
        joint_angles=post.angles,
        range_violations=post.range_violations,
        scene=[s.to_dict() for s in surfaces],
        solution_success=bool(solution.success),
        notes=notes,
    )


__all__ = [
    "Criterion",
    "HoldSettings",
    "Posture",
    "Surface",
    "Thresholds",
    "VerifyReport",
    "build_urdf",
    "check_solution",
    "format_report_table",
    "posture_from_solution",
    "pybullet_joint_positions",
    "scene_surfaces",
    "simulate_hold",
    "simulate_open_loop",
    "verify_solution",
    "write_urdf",
]
