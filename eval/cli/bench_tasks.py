"""`mol-env bench tasks`: the general task generator's screen rejections, solve rates and speed
(logic in `eval.bench.general_tasks`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import bench_app
from eval.cli.common import check_output, fail
from solvers.atomic import write_text_atomic


@bench_app.command("tasks")
def bench_tasks(
    split: Annotated[str, typer.Option(help="train or held_out")] = "train",
    per_structure: Annotated[int, typer.Option(min=1, help="tasks per structure")] = 20,
    starts: Annotated[int, typer.Option(min=1, help="random starts per task, until one succeeds")] = 4,
    variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
    seed: Annotated[int, typer.Option(min=0)] = 0,
    speed_tasks: Annotated[int, typer.Option(min=1, help="tasks drawn to time the generator")] = 200,
    robot: Annotated[str, typer.Option(help="coman, a catalog name (g1, ...) or a URDF path")] = "coman",
    json_out: Annotated[Path | None, typer.Option("--json", help="write results JSON here")] = None,
) -> None:
    """Per structure of the general generator: draws the reach screen rejected, tasks solved from random starts."""
    check_output(json_out, "--json")
    if split not in ("train", "held_out"):
        fail(f"--split must be train or held_out, got {split!r}")
    if variant not in ("I", "II", "III"):
        fail(f"--variant must be I, II or III, got {variant!r}")
    from eval.bench.general_tasks import bench_general_tasks, format_rows
    from solvers.robots import load_robot

    model = load_robot(robot)
    rows, summary = bench_general_tasks(model, split, per_structure, starts, variant, seed, speed_tasks)
    typer.echo(format_rows(rows, summary))
    if json_out is not None:
        doc = {"schema": "mol_env.bench_tasks/1", "robot": model.name, "summary": summary, "rows": rows}
        write_text_atomic(json_out, json.dumps(doc, indent=2))
