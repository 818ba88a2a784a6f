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
    model: Annotated[Path | None, typer.Option(help="model folder of `mol-env train` (default: shipped)")] = None,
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
    verify: Annotated[int, typer.Option(min=0, help="tasks per method and range verified in PyBullet")] = 20,
    workers: Annotated[int | None, typer.Option(min=1, help="worker processes (default: all cores)")] = None,
    backend: Annotated[str, typer.Option(help="process, serial or ray")] = "process",
    out: Annotated[Path | None, typer.Option(help="folder for resumable per-chunk results")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the summary JSON here")] = None,
    plots: Annotated[Path | None, typer.Option(help="folder for the figures (CDFs, per-family bars)")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bars")] = False,
    wall: Annotated[
        int | None, typer.Option(min=0, help="tasks per range timed around the public solve call (default all)")
    ] = None,
) -> None:
    """Random vs learned vs kNN (vs RL) starts, variant III: success, best-optimum rate, iterations, time."""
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
    import torch

    from eval.evaluate.run import evaluate_methods, format_evaluation
    from training.pretrained import knn_provider, learned_provider

    torch.set_num_threads(1)
    learned = learned_provider(model_dir=model)
    methods: dict[str, object] = {"random": None, "learned": learned, "knn": knn_provider(model_dir=model)}
    if primal:
        methods["learned_primal"] = learned_provider(model_dir=model, primal_only=True)
        methods["knn_primal"] = knn_provider(model_dir=model, primal_only=True)
    from training.pretrained import PRETRAINED_DIR, RL_DIR

    rl_dir = rl_model or (PRETRAINED_DIR if model is None else model) / RL_DIR
    if rl and (rl_model is not None or (rl_dir / "policy.zip").is_file()):
        from training.rl.guesser import PolicyGuesser

        methods["rl"] = PolicyGuesser.load(rl_dir)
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
        verify=verify,
        workers=workers,
        backend=backend,
        out_dir=out,
        progress=not quiet,  # a size estimate before the solves, then progress bars
        on_estimate=None if quiet else lambda size: typer.echo(size.format("on disk with --out"), err=True),
        wall=wall,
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
