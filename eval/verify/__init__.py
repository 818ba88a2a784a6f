"""PyBullet verification that a solved posture holds statically.

    from eval.verify import verify_solution, VerifyReport, format_report_table
    report = verify_solution(sol)            # robot defaults to solvers.coman()
    report.passed, report.failed, report.to_json("out/verify_standing.json")

Pipeline (`pipeline.verify_solution`): simulate, then criteria, then report. `urdf` (the robot as a URDF
generated from the `RobotModel`), `angles` (URDF joint angles, axes and feed-forward torques of a vector
solution), `scene` (ground + one slab per off-ground contact), `hold` (the torque-controlled simulation),
`criteria` (each measured figure against its threshold), `report` (the `VerifyReport`); `original_verify`
(`verify_on_original`: the same test on a URDF robot's own file) with `original_sim` (its PyBullet half),
`original` (that file loaded as it is). A failed check is a
report; only a solution that is not a posture of the robot raises `solvers.errors.InvalidSolutionError`.
"""

from eval.verify.angles import Posture, check_solution, posture_from_solution
from eval.verify.hold import HoldSettings, pybullet_joint_positions, simulate_hold, simulate_open_loop
from eval.verify.pipeline import verify_solution
from eval.verify.report import Criterion, Thresholds, VerifyReport, format_report_table
from eval.verify.scene import Surface, scene_surfaces
from eval.verify.urdf import build_urdf, write_urdf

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
