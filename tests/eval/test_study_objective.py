"""The objective study (Fig. 7): the configurations A–F and the summary at small N."""

from __future__ import annotations

import pytest

from eval.study.objective import CONFIGS, OBJECTIVE_SCHEMA, objective_jobs, run_objective
from solvers import MolEnvError, ObjectiveWeights
from tests.eval.cli_run import assert_one_line_error, run_cli


def test_configurations_are_the_papers() -> None:
    w = {c: weights for c, (_, weights) in CONFIGS.items()}
    assert w["A"] == ObjectiveWeights()  # Q_tau = Q_lin = 1, Q_F = 0, beta = 0.01 (Fig. 5)
    assert (w["B"].torque, w["B"].force, w["B"].linear) == (1.0, 1.0, 1.0)
    assert (w["C"].torque, w["C"].force) == (0.0, 1.0)
    assert w["D"].linear == 0.0 and w["D"].torque == 1.0
    assert w["E"].beta == 0.0 and w["E"].linear == 1.0
    assert w["F"].beta > 5 * w["A"].beta


def test_objective_summary() -> None:
    summary = run_objective(
        ["stairs_walls"], configs=("A", "D", "F"), variants=("II",), trials=4, backend="serial", progress=False
    )
    assert summary["schema"] == OBJECTIVE_SCHEMA
    runs = {r["config"]: r for r in summary["runs"]}
    assert runs["F"]["weights"]["beta"] == CONFIGS["F"][1].beta
    rows = {c: r["tasks"]["stairs_walls"] for c, r in runs.items()}
    assert all(r["trials"] == 4 and r["success_rate"] == 1.0 for r in rows.values())
    # each configuration is judged against its own best objective (the objectives differ)
    assert rows["F"]["best_objective"] < rows["A"]["best_objective"] - 0.1
    assert rows["A"]["unique"] and rows["A"]["best_rate"] == 1.0
    assert not rows["D"]["unique"]  # no linear terms: not globally convergent (paper Fig. 7 D)
    assert rows["F"]["best_base_height_m"] < rows["A"]["best_base_height_m"] - 0.05  # large beta crouches
    assert summary["relative_time"]["A"]["II"]["stairs_walls"] == 1.0


def test_bad_objective_input(tmp_path) -> None:
    with pytest.raises(MolEnvError, match="configs"):
        objective_jobs(["standing"], ["G"], ["II"], 1)
    with pytest.raises(MolEnvError, match="trials"):
        objective_jobs(["standing"], ["A"], ["II"], 0)
    line = assert_one_line_error(run_cli("study", "objective", "--trials", "1", "--config", "Z"))
    assert line == "error: --config must be among A, B, C, D, E, F, got ['Z']"
    out = tmp_path / "o.json"
    r = run_cli(
        "study",
        "objective",
        "--trials",
        "1",
        "--task",
        "standing",
        "--config",
        "C",
        "--variant",
        "II",
        "--backend",
        "serial",
        "--json",
        str(out),
    )
    assert r.returncode == 0, r.stderr
    assert OBJECTIVE_SCHEMA in out.read_text() and "standing" in r.stdout
