"""The table of docs/robots-verify.md from the reports of `mol-env verify --robot NAME --task all --json FILE`.

mol-env verify --robot g1 --task all --json g1.json; mol-env verify --robot talos --task all --json talos.json
python examples/robots_verify_table.py g1.json talos.json
"""

from __future__ import annotations

import json
import sys
from pathlib import Path


def row(robot: str, task: str, rep: dict) -> str:
    c = {x["name"]: x for x in rep["criteria"]}
    f, g = rep["figures"], rep["figures"]["model_to_robot"]
    top = g["highest_torque_over_limit"]
    gap = g["largest_torque_gap"]
    margins = g.get("cop_margin_m") or {}
    cop = min(margins.values()) * 1e3 if margins else float("nan")
    verdict = "holds" if rep["passed"] else "fails: " + ", ".join(x["name"] for x in rep["criteria"] if not x["passed"])
    return (
        f"| {robot} | {task} | {verdict} | {f['base_drift_m'] * 1e3:.2f} | {f['base_rotation_deg']:.2f} | "
        f"{c['open_loop']['value'] * 100:.2f} | {f['pd_share'] * 100:.1f} | {c['contact_forces']['value'] * 100:.1f} | "
        f"{g['com_shift_m'] * 1e3:.1f} | {g['base_moment_as_com_offset_m'] * 1e3:.1f} | "
        f"{gap['joint']} {gap['real_nm']:.1f} vs {gap['model_nm']:.1f} | {top['joint']} {top['ratio']:.2f} | "
        f"{'yes' if g['balance_feasible'] else 'no'}, {cop:.1f} |"
    )


def main(paths: list[str]) -> None:
    print(
        "| robot | task | result | drift [mm] | rotation [deg] | open loop [%] | PD share [%] | contact force error "
        "[% of weight] | CoM shift [mm] | base moment left, as a CoM offset [mm] | largest torque gap: real vs model "
        "[N·m] | highest real torque / its limit | balanced within the soles, smallest CoP margin [mm] |"
    )
    print("|" + "---|" * 13)
    for path in paths:
        data = json.loads(Path(path).read_text())
        for task, rep in data.items():
            print(row(rep["robot"], task, rep))


if __name__ == "__main__":
    main(sys.argv[1:])
