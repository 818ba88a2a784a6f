"""`mol-env train`: the warm-start network and nearest-neighbour memory from a dataset (logic in
`training.pipeline`)."""

from __future__ import annotations

import math
from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import app
from eval.cli.common import fail


def _widths(text: str) -> tuple[int, ...]:
    try:
        widths = tuple(int(w) for w in text.split(","))
    except ValueError:
        widths = ()
    if not widths or min(widths) < 1:
        fail(f"--hidden must be comma-separated positive widths such as 256,256, got {text!r}")
    return widths


@app.command()
def train(
    data: Annotated[Path, typer.Option(help="dataset folder of `mol-env data generate`")],
    out: Annotated[Path, typer.Option(help="model folder to write (warmstart.pt, knn.npz, train.json, loss.png)")],
    hidden: Annotated[str, typer.Option(help="hidden layer widths, comma-separated")] = "256,256",
    candidates: Annotated[int, typer.Option(min=1, help="K candidates per task (winner-takes-all if > 1)")] = 1,
    multipliers: Annotated[bool, typer.Option(help="also predict IPOPT's multipliers (a warm start)")] = True,
    epochs: Annotated[int, typer.Option(min=1, help="at most this many epochs")] = 3000,
    patience: Annotated[int, typer.Option(min=1, help="stop after this many epochs without a better val loss")] = 300,
    batch_size: Annotated[int, typer.Option(min=1)] = 128,
    lr: Annotated[float, typer.Option(help="Adam learning rate")] = 1e-3,
    weight_decay: Annotated[float, typer.Option(min=0.0)] = 1e-5,
    val_fraction: Annotated[float, typer.Option(min=0.0, max=0.9, help="share of tasks held out per family")] = 0.1,
    seed: Annotated[int, typer.Option(min=0)] = 0,
    tensorboard: Annotated[Path | None, typer.Option(help="also log the losses to this TensorBoard folder")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False,
    force: Annotated[
        bool, typer.Option("--force", help="write into a non-empty folder mol-env did not write (deletes none of it)")
    ] = False,
    robot: Annotated[
        str, typer.Option(help="the dataset's robot: coman (embedded), a catalog name (g1, ...) or a URDF path")
    ] = "coman",
) -> None:
    """Train the network that predicts initial guesses (and multipliers) from the task encoding.

    --out is a folder mol-env owns: new, empty, or a model folder it wrote; only warmstart.pt, knn.npz, train.json
    and loss.png are written there. A dataset of another robot than --robot is refused; the model records the
    robot's fingerprint and serves only that robot."""
    widths = _widths(hidden)
    for name, value in (("--lr", lr), ("--weight-decay", weight_decay)):
        if not math.isfinite(value):
            fail(f"{name} must be a finite number, got {value}")
    if not (lr > 0):
        fail(f"--lr must be > 0, got {lr}")
    if out.exists() and not out.is_dir():
        fail(f"--out {out} is a file; give a folder (it is created when missing)")
    import torch

    from solvers.robots import load_robot
    from training.dataset_store import load_dataset
    from training.model import NetConfig
    from training.pipeline import arrays_from_dataset, dataset_summary, model_folder, train_model_folder
    from training.train import TrainConfig

    # every setting is checked before the dataset is read
    net_config = NetConfig(hidden=widths, candidates=candidates, multipliers=multipliers)
    train_config = TrainConfig(epochs, batch_size, lr, weight_decay, val_fraction, patience, seed)
    model_folder(out).check(force)
    robot_model = load_robot(robot)  # an unknown robot: exit 2 before the dataset is read
    torch.set_num_threads(1)  # small networks: one thread is as fast here, and leaves the other cores free
    dataset = load_dataset(data, robot=robot_model)
    summary = train_model_folder(
        arrays_from_dataset(dataset),
        out,
        net_config,
        train_config,
        dataset_meta=dataset_summary(dataset),
        progress=not quiet,
        tensorboard=None if tensorboard is None else str(tensorboard),
        force=force,
        robot=robot_model,
    )
    loss = (
        f"best validation loss {summary['best_val_loss']:.4f}"
        if summary["selected_on"] == "validation"
        else f"no validation tasks (--val-fraction {val_fraction:g}): best training loss {summary['best_loss']:.4f}"
    )
    typer.echo(
        f"trained on {summary['n_train']} tasks ({summary['n_val']} for validation) in {summary['wall_time_s']:.0f} s: "
        f"{loss} at epoch {summary['best_epoch']} of {summary['epochs_run']}; wrote {out}/warmstart.pt, knn.npz, "
        "train.json, loss.png"
    )
