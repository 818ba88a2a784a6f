"""The study report (eval.study.report), its inputs (saved study JSONs, run folders) and the PyBullet hold test
of the reported optima, at small N with the real solver and simulator."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from PIL import Image

from eval.study.convergence import run_convergence, summary_from_chunks
from eval.study.hold import hold_study
from eval.study.objective import run_objective
from eval.study.perturbation import run_perturbation
from eval.study.report import FIGURES, build_report, load_results
from eval.study.sizes import sizes_summary
from solvers.errors import StudyInputError
from tests.eval.cli_run import assert_one_line_error, run_cli


def test_summary_from_a_run_folder_and_an_unfinished_one(tmp_path: Path) -> None:
    kw = {"models": ("vector", "joint"), "variants": ("II",), "trials": 3, "backend": "serial", "progress": False}
    summary = run_convergence(["single_support"], out_dir=tmp_path / "run", **kw)
    again = summary_from_chunks(tmp_path / "run")
    assert again["runs"] == summary["runs"] and again["ratios"] == summary["ratios"]
    assert again["settings"]["trials"] == 3 and again["settings"]["models"] == ["vector", "joint"]
    row = again["runs"][0]["tasks"]["single_support"]
    assert row["best_seed"] in (0, 1, 2) and row["lowest_objective"] == pytest.approx(row["best_objective"])
    (tmp_path / "run" / "chunk-00000.json").unlink()
    with pytest.raises(StudyInputError, match="did not finish"):
        summary_from_chunks(tmp_path / "run")
    with pytest.raises(StudyInputError, match="no manifest"):
        summary_from_chunks(tmp_path)
    line = assert_one_line_error(run_cli("study", "convergence", "--from-chunks", str(tmp_path / "run")))
    assert "did not finish" in line


def test_missing_inputs_name_the_command_that_writes_them(tmp_path: Path) -> None:
    with pytest.raises(StudyInputError, match="not a folder"):
        load_results(tmp_path / "nowhere")
    (tmp_path / "sizes.json").write_text(json.dumps(sizes_summary()))
    (tmp_path / "other.json").write_text('{"schema": "something else"}')
    with pytest.raises(StudyInputError) as exc:
        load_results(tmp_path)
    msg = str(exc.value)
    for kind in ("convergence", "perturbation", "objective"):
        assert f"mol-env study {kind} --json" in msg
    assert "sizes" not in msg.split("Write them with")[0]
    (tmp_path / "sizes2.json").write_text(json.dumps(sizes_summary()))
    with pytest.raises(StudyInputError, match="two sizes results"):
        load_results(tmp_path)
    r = run_cli("study", "report", "--results", str(tmp_path / "nowhere"), "--out", str(tmp_path / "r"))
    assert r.returncode == 2 and "not a folder" in r.stderr


def test_hold_catches_a_local_minimum() -> None:
    """The best optima hold; the joint model's standing seed 2 (variant III) is a local minimum underground
    (tests/eval/test_verify_joint.py), and the hold test of a summary that names it must fail."""
    row = {"best_seed": 2, "lowest_objective": -0.4512}
    summary = {
        "schema": "mol_env.study_convergence/1",
        "runs": [{"model": "joint", "variant": "III", "tasks": {"standing": row}}],
    }
    result = hold_study(summary, "III", backend="serial")
    standing = result["models"]["joint"]["tasks"]["standing"]
    assert not standing["passed"] and "unexpected_contacts" in standing["failed"]
    assert not standing["reproduced"]  # its objective is not the summary's
    assert result["models"]["joint"]["hold_rate"] == 0.0
    with pytest.raises(StudyInputError, match="variant II run"):
        hold_study({**summary, "runs": [{**summary["runs"][0], "variant": "III"}]}, "II")
    with pytest.raises(StudyInputError, match="best_seed"):
        hold_study({**summary, "runs": [{"model": "joint", "variant": "III", "tasks": {"standing": {}}}]}, "III")


def test_report_from_small_studies(tmp_path: Path) -> None:
    results = tmp_path / "results"
    results.mkdir()
    run = {"trials": 2, "backend": "serial", "progress": False}
    studies = {
        "convergence": run_convergence(["quadruped_sym"], variants=("III",), **run),
        "perturbation": run_perturbation(["quadruped_sym"], variants=("III",), **run),
        "objective": run_objective(["quadruped_sym"], configs=("A", "F"), variants=("III",), **run),
        "sizes": sizes_summary(),
    }
    for name, summary in studies.items():
        (results / f"{name}.json").write_text(json.dumps(summary))
    paths = build_report(results, tmp_path / "report", backend="serial")
    assert set(paths) == {"report", "hold", "fig5", "fig6", "fig7"}
    text = paths["report"].read_text()
    for heading in ("The claims, paper vs here", "Fig. 5", "Fig. 6", "Fig. 7", "Table I", "PyBullet", "τ ∈ R^16"):
        assert heading in text
    assert "vector 1 of 1, joint 1 of 1" in text  # both optima hold
    # the ratio claim: the paper's "about 10–20×" next to the ratio measured in this run, joint / vector median
    runs = {(r["model"], r["variant"]): r["tasks"]["quadruped_sym"] for r in studies["convergence"]["runs"]}
    measured = runs[("joint", "III")]["median_time_s"] / runs[("vector", "III")]["median_time_s"]
    claim = next(line for line in text.splitlines() if "joint / vector time, variant III" in line)
    assert "about 10–20×" in claim and f"{measured:.2f}× (per task {measured:.2f}–{measured:.2f}×)" in claim
    for key, name in FIGURES.items():
        assert f"({name})" in text and paths[key].name == name
        with Image.open(paths[key]) as im:
            assert im.format == "PNG" and im.size[0] > 100
    hold = json.loads(paths["hold"].read_text())
    assert all(
        m["hold_rate"] == 1.0 and all(r["reproduced"] for r in m["tasks"].values()) for m in hold["models"].values()
    )
    assert sum(p.stat().st_size for p in paths.values()) < 2_000_000
