"""Problem sizes (paper Table I): variables N and constraints M per model and variant, with and without torques.

The paper counts a humanoid with four point contacts; so does `table_i` (the quadruped with point feet). Joint
limits are bounds in joint space (not counted), and general constraints in the vector model.
"""

from __future__ import annotations

from typing import Any

from solvers import canonical_task, coman, contact
from solvers.problem import problem_size
from solvers.tasks.task import Task

SIZES_SCHEMA = "mol_env.study_sizes/1"
PAPER_TABLE_I: dict[str, dict[str, tuple[int, int]]] = {
    "joint": {"I": (50, 58), "II": (50, 58), "I w/o torques": (34, 42), "II w/o torques": (34, 42)},
    "vector": {"I": (93, 117), "II": (69, 77), "I w/o torques": (69, 93), "II w/o torques": (45, 53)},
}


def four_point_contacts() -> Task:
    """quadruped_sym with point feet: the contact set the paper's Table I counts."""
    base = canonical_task("quadruped_sym")
    limbs = {
        n: contact(lt.point, lt.frame[2], lt.frame[0], lt.friction, "point") if lt.mode == "contact" else lt
        for n, lt in base.limbs.items()
    }
    return Task("four_point_contacts", limbs, "quadruped_sym with point feet (paper Table I)")


def table_i() -> list[dict[str, Any]]:
    """Rows {model, variant, N, M, paper_N, paper_M} for the four-point-contact task."""
    robot, task = coman(), four_point_contacts()
    ours = {"vector": problem_size(robot, task), "joint": problem_size(robot, task, model="joint")}
    return [
        {"model": m, "variant": v, "N": ours[m][v]["N"], "M": ours[m][v]["M"], "paper_N": pn, "paper_M": pm}
        for m, rows in PAPER_TABLE_I.items()
        for v, (pn, pm) in rows.items()
    ]


def sizes_summary() -> dict[str, Any]:
    """The JSON of `mol-env study sizes --json`: {schema, rows} (rows of `table_i`)."""
    return {"schema": SIZES_SCHEMA, "rows": table_i()}


def format_table_i(rows: list[dict[str, Any]]) -> str:
    head = f"{'model':7s} {'variant':15s} {'N / M here':>12s} {'paper':>10s}"
    lines = [head, "-" * len(head)]
    for r in rows:
        lines.append(
            f"{r['model']:7s} {r['variant']:15s} {r['N']:>5d} / {r['M']:<4d} {r['paper_N']:>4d} / {r['paper_M']}"
        )
    return "\n".join(lines)
