"""`mol-env evaluate`: learned, retrieved and policy starts against random starts on unseen tasks (logic in
`eval.evaluate`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import app
from eval.cli.common import check_output, fail
from solvers.atomic import write_text_atomic
from solvers.jsonio import dumps_strict

BACKENDS = ("process", "serial", "ray")
RANGES = ("default", "wide", "held_out")


@app.command()
def evaluate(
    model: Annotated[
        Path | None, typer.Option(help="model folder of `mol-env train` (default: the one shipped for --robot)")
    ] = None,
    rl_model: Annotated[
        Path | None, typer.Option(help="policy folder of `mol-env train-rl` (default: MODEL/rl when it exists)")
    ] = None,
    rl: Annotated[bool, typer.Option(help="include the RL policy baseline")] = True,
    n_tasks: Annotated[int, typer.Option(min=1, help="tasks per range setting, spread over the six families")] = 500,
    seed: Annotated[int, typer.Option(min=0, help="task seed; must differ from the training dataset's")] = 7,
    ranges: Annotated[list[str] | None, typer.Option(help="range settings (default: default and held_out)")] = None,
    family: Annotated[list[str] | None, typer.Option(help="families (default: those the model knows)")] = None,
    primal: Annotated[bool, typer.Option(help="also the primal-only variants (learned_primal, knn_primal)")] = False,
    reference_starts: Annotated[int, typer.Option(min=0, help="random starts per task for the best known")] = 20,
    verify: Annotated[
        int | None, typer.Option(min=0, help="tasks per method and range verified in PyBullet (default 20; coman only)")
    ] = None,
    workers: Annotated[int | None, typer.Option(min=1, help="worker processes (default: all cores)")] = None,
    backend: Annotated[str, typer.Option(help="process, serial or ray")] = "process",
    out: Annotated[Path | None, typer.Option(help="folder for resumable per-chunk results")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the summary JSON here")] = None,
    plots: Annotated[Path | None, typer.Option(help="folder for the figures (CDFs, per-family bars)")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bars")] = False,
    wall: Annotated[
        int | None, typer.Option(min=0, help="tasks per range timed around the public solve call (default all)")
    ] = None,
    robot: Annotated[
        str, typer.Option(help="coman (embedded), a catalog name (g1, ...) or a URDF path; the model must be its")
    ] = "coman",
) -> None:
    """Random vs learned vs kNN (vs RL) starts, variant III: success, best-optimum rate, iterations, time.

    With --robot other than coman, the tasks are placed for that robot and solved on its model; --model must be
    a model trained on that robot (default: training/pretrained/<robot>/ when shipped), another robot's is
    refused; the PyBullet hold rates are not computed (coman's verifier)."""
    check_output(json_out, "--json")
    settings = ranges or ["default", "held_out"]
    if bad := [r for r in settings if r not in RANGES]:
        fail(f"--ranges must be among {', '.join(RANGES)}, got {bad}")
    if backend not in BACKENDS:
        fail(f"--backend must be one of {', '.join(BACKENDS)}, got {backend!r}")
    for path, what in ((model, "--model"), (rl_model, "--rl-model")):
        if path is not None and not path.is_dir():
            fail(f"{what} {path} is not a folder")
    if plots is not None and plots.exists() and not plots.is_dir():
        fail(f"--plots {plots} is a file; give a folder")
    if robot != "coman" and verify:
        fail(f"--verify is for coman only (its PyBullet verifier); give --verify 0 for --robot {robot!r}")
    import torch

    from eval.evaluate.run import evaluate_methods, format_evaluation
    from solvers.robots import load_robot
    from training.pretrained import RL_DIR, default_model_dir, knn_provider, learned_provider

    robot_model = load_robot(robot)  # an unknown robot: exit 2 here
    torch.set_num_threads(1)
    learned = learned_provider(robot_model, model_dir=model)  # a model of another robot: CheckpointMismatchError
    methods: dict[str, object] = {
        "random": None,
        "learned": learned,
        "knn": knn_provider(robot_model, model_dir=model),
    }
    if primal:
        methods["learned_primal"] = learned_provider(robot_model, model_dir=model, primal_only=True)
        methods["knn_primal"] = knn_provider(robot_model, model_dir=model, primal_only=True)
    rl_dir = rl_model or (default_model_dir(robot_model) if model is None else model) / RL_DIR
    if rl and (rl_model is not None or (rl_dir / "policy.zip").is_file()):
        from training.rl.guesser import PolicyGuesser

        methods["rl"] = PolicyGuesser.load(rl_dir, robot_model)
    families = family or learned.families
    if bad := [f for f in families if f not in learned.families]:
        fail(f"--family {bad}: the model knows only {learned.families}")
    summary = evaluate_methods(
        methods,  # type: ignore[arg-type]
        n_tasks=n_tasks,
        seed=seed,
        ranges=settings,
        families=families,
        reference_starts=reference_starts,
        verify=(20 if robot == "coman" else 0) if verify is None else verify,
        workers=workers,
        backend=backend,
        out_dir=out,
        progress=not quiet,  # a size estimate before the solves, then progress bars
        on_estimate=None if quiet else lambda size: typer.echo(size.format("on disk with --out"), err=True),
        wall=wall,
        robot=robot,
    )
    summary["model"] = str(model) if model is not None else "shipped"
    typer.echo(format_evaluation(summary))
    if plots is not None:
        from eval.evaluate.plots import plot_evaluation

        for path in plot_evaluation(summary, plots):
            typer.echo(f"wrote {path}")
    if json_out is not None:
        write_text_atomic(json_out, dumps_strict(summary, indent=1))
        typer.echo(f"wrote {json_out}")
