"""The hold criteria of a simulated posture: each measured figure against its threshold (`Thresholds`).

`hold_criteria` reads the solution, its URDF posture, the hold simulation's measurements (`simulate_hold`) and the
open-loop phase's (`simulate_open_loop`), and returns one `Criterion` per check, in the report's order: the
solution's own checks (solver success, statics, joint ranges), the motion (base drift and rotation, slip,
contacts kept, unexpected contacts) and the torques and forces (open loop, PD share, total and contact forces).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from eval.verify.angles import Posture
from eval.verify.report import Criterion, Thresholds
from solvers.robots.model import RobotModel
from solvers.solution import Solution


def criterion(
    name: str, value: float, threshold: float, unit: str, detail: str = "", minimum: bool = False
) -> Criterion:
    """A check that passes when `value` ≤ `threshold` (or ≥ with `minimum`)."""
    ok = value >= threshold if minimum else value <= threshold
    return Criterion(name, float(value), float(threshold), bool(ok), unit, detail)


def per_limb(d: dict[str, float], scale: float = 1.0, fmt: str = ".2f") -> str:
    return ", ".join(f"{k} {v * scale:{fmt}}" for k, v in d.items())


def contact_force_errors(solution: Solution, robot: RobotModel, hold: dict[str, Any]) -> dict[str, float]:
    """Per contact limb, |F_pybullet − F_solution| / weight."""
    W = robot.weight
    return {
        n: float(np.linalg.norm(np.asarray(hold["pybullet_forces"][n]) - ls.force) / W)
        for n, ls in solution.limbs.items()
        if ls.mode == "contact"
    }


def total_force_error(robot: RobotModel, hold: dict[str, Any]) -> float:
    """|ΣF_pybullet − (0, 0, weight)| / weight."""
    W = robot.weight
    return float(np.linalg.norm(np.asarray(hold["total_force"]) - np.array([0.0, 0.0, W])) / W)


def hold_criteria(
    solution: Solution,
    robot: RobotModel,
    post: Posture,
    hold: dict[str, Any],
    open_loop: dict[str, Any],
    th: Thresholds,
) -> list[Criterion]:
    """Every criterion of the report, in its order (module docstring)."""
    return [
        *solution_criteria(solution, robot, post, th),
        *motion_criteria(solution, robot, hold, th),
        *torque_and_force_criteria(solution, robot, hold, open_loop, th),
    ]


def solution_criteria(solution: Solution, robot: RobotModel, post: Posture, th: Thresholds) -> list[Criterion]:
    """The solver's success, the solution's own static balance and its joint ranges (no simulation)."""
    net_f, net_m = solution.net_wrench()
    residual = max(float(np.linalg.norm(net_f)), float(np.linalg.norm(net_m))) / robot.weight
    worst_range = max(post.range_violations.values(), default=0.0)
    return [
        criterion("solver_success", float(solution.success), 1.0, "bool", solution.status, minimum=True),
        criterion(
            "solution_statics",
            residual,
            th.statics_residual,
            "fraction of weight",
            f"net force {np.round(net_f, 3).tolist()} N, net moment {np.round(net_m, 3).tolist()} N·m",
        ),
        criterion(
            "joint_ranges",
            worst_range,
            th.range_tol_rad,
            "rad",
            ", ".join(f"{k} +{v:.3f}" for k, v in post.range_violations.items()) or "all angles in range",
        ),
    ]


def motion_criteria(solution: Solution, robot: RobotModel, hold: dict[str, Any], th: Thresholds) -> list[Criterion]:
    """Base drift and rotation, slip, loaded contacts kept, and contacts the solution does not have."""
    m, W = hold, robot.weight
    contacts = [n for n, ls in solution.limbs.items() if ls.mode == "contact"]
    normal = {n: float(solution.limbs[n].force @ np.asarray(solution.limbs[n].surface_frame)[2]) for n in contacts}
    loaded = {n for n in contacts if normal[n] > th.loaded_contact * W}
    kept = min((v for n, v in m["contact_fraction"].items() if n in loaded), default=1.0)
    slip = max(m["slip_m"].values(), default=0.0)
    return [
        criterion("base_drift", m["base_drift_m"], th.base_drift_m, "m"),
        criterion("base_rotation", m["base_rotation_deg"], th.base_rotation_deg, "deg"),
        criterion("slip", slip, th.slip_m, "m", "mm: " + per_limb(m["slip_m"], 1000.0)),
        criterion(
            "contacts_kept",
            kept,
            th.contact_fraction,
            "fraction",
            per_limb({n: v for n, v in m["contact_fraction"].items() if n in loaded})
            + "".join(f"; {n} unloaded in the solution" for n in contacts if n not in loaded)
            + (f"; lost at {per_limb(m['contact_lost_at_s'], fmt='.3f')} s" if m["contact_lost_at_s"] else ""),
            minimum=True,
        ),
        criterion(
            "unexpected_contacts",
            len(m["unexpected_contacts"]),
            0,
            "count",
            "; ".join(
                f"{u['link']}-{u['surface']} from {u['first_time_s']:.3f} s, up to {u['max_normal_force']:.1f} N"
                for u in m["unexpected_contacts"]
            )
            or "none",
        ),
    ]


def torque_and_force_criteria(
    solution: Solution, robot: RobotModel, hold: dict[str, Any], open_loop: dict[str, Any], th: Thresholds
) -> list[Criterion]:
    """The open-loop unbalance, the PD controller's share, and the simulated total and contact forces."""
    m, ol, W = hold, open_loop, robot.weight
    force_err = contact_force_errors(solution, robot, m)
    largest = dict(sorted(ol["unbalanced_torques_nm"].items(), key=lambda kv: -abs(kv[1]))[:3])
    return [
        criterion(
            "open_loop",
            ol["unbalanced_share"],
            th.open_loop_share,
            "fraction of feed-forward",
            f"unbalanced {sum(abs(v) for v in ol['unbalanced_torques_nm'].values()):.3f} N·m of "
            f"{ol['feedforward_abs_sum_nm']:.3f} N·m feed-forward; largest: " + per_limb(largest, fmt=".3f"),
        ),
        criterion("pd_share", m["pd_share"], th.pd_share, "fraction of applied torque"),
        criterion(
            "total_force",
            total_force_error(robot, m),
            th.total_force_error,
            "fraction of weight",
            f"sum {np.round(m['total_force'], 1).tolist()} N vs weight {W:.1f} N",
        ),
        criterion(
            "contact_forces",
            max(force_err.values(), default=0.0),
            th.contact_force_error,
            "fraction of weight",
            per_limb(force_err, 100.0, ".1f") + " (% of weight)",
        ),
    ]
