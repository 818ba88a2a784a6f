"""`mol-env general ...`: the general warm-starter for every contact structure (logic in `training.general` and
`eval.evaluate.general`): data, train, evaluate."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import app
from eval.cli.common import check_output, fail

general_app = typer.Typer(no_args_is_help=True, help="The general warm-starter (any contact structure).")
app.add_typer(general_app, name="general")


@general_app.command("data")
def data(
    out: Annotated[Path, typer.Option(help="data folder (general.npz; a rerun of the same command resumes it)")],
    per_family: Annotated[int, typer.Option(min=0, help="tasks per family (default ranges)")] = 200,
    per_structure: Annotated[int, typer.Option(min=0, help="tasks per hand-made training structure")] = 150,
    general: Annotated[
        int, typer.Option(min=0, help="tasks of the general generator's training split (solvers.tasks.general)")
    ] = 0,
    starts: Annotated[int, typer.Option(min=1, help="random starts per task (the best is kept)")] = 2,
    seed: Annotated[int, typer.Option(min=0, help="task seed")] = 0,
    workers: Annotated[int | None, typer.Option(min=1, help="worker processes (default: all cores)")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar")] = False,
    force: Annotated[bool, typer.Option("--force", help="write into a non-empty folder mol-env did not write")] = False,
) -> None:
    """Solve tasks of the six families, of the hand-made structures and of the general generator; keep each best
    optimum in limbwise form."""
    if out.exists() and not out.is_dir():
        fail(f"--out {out} is a file; give a folder")
    from training.general.data import general_tasks, generate_general, generator_tasks

    tasks = general_tasks(seed, per_family, per_structure) + generator_tasks(seed, general, "train")
    if not tasks:
        fail("give --per-family, --per-structure or --general > 0")
    config = {"per_family": per_family, "per_structure": per_structure, "ranges": "default"}
    if general:
        config["general"] = general
    path = generate_general(out, tasks, starts, seed, config, workers, not quiet, force)
    typer.echo(f"wrote {path}")


@general_app.command("train")
def train(
    data: Annotated[list[Path], typer.Option(help="folder (or general.npz) of `mol-env general data`; repeat to join")],
    out: Annotated[Path, typer.Option(help="model folder to write (general.pt, train.json)")],
    hidden: Annotated[str, typer.Option(help="hidden layer widths, comma-separated")] = "256,256",
    architecture: Annotated[str, typer.Option(help="limbs (per-limb encoder and decoders) or mlp")] = "limbs",
    epochs: Annotated[int, typer.Option(min=1)] = 1500,
    patience: Annotated[int, typer.Option(min=1)] = 150,
    lr: Annotated[float, typer.Option(min=1e-8, help="AdamW learning rate")] = 1e-3,
    fraction: Annotated[float, typer.Option(min=0.01, max=1.0, help="train on this share of the tasks")] = 1.0,
    seed: Annotated[int, typer.Option(min=0)] = 0,
    loss: Annotated[str, typer.Option(help="per-entry loss on standardised targets: huber or mse")] = "huber",
    huber_delta: Annotated[float, typer.Option(min=1e-6, help="[standard deviations] where Huber turns linear")] = 0.5,
    validation: Annotated[str, typer.Option(help="early stopping on the validation rows' trimmed or mean loss")] = (
        "trimmed"
    ),
    val_trim: Annotated[
        float, typer.Option(min=0.0, max=0.5, help="share of worst validation rows the trimmed mean drops")
    ] = 0.02,
    balance: Annotated[
        str, typer.Option(help="none, or structures: each structure's rows weighted by 1 / its mean loss")
    ] = "none",
    structure_heads: Annotated[
        bool,
        typer.Option(
            "--structure-heads",
            help="then fit each training structure its own last decoder layers, kept where they help on validation",
        ),
    ] = False,
    structure_updates: Annotated[
        int,
        typer.Option(
            min=0,
            help="then fit each training structure a rank-R update of every layer, kept where it helps on validation "
            "(R: this rank; 0: none)",
        ),
    ] = 0,
    base: Annotated[
        Path | None,
        typer.Option(
            help="take the shared network from this model folder instead of training it (trained on the same --data "
            "and --fraction; its own settings replace the network and optimiser options)"
        ),
    ] = None,
    force: Annotated[bool, typer.Option("--force", help="write into a non-empty folder mol-env did not write")] = False,
) -> None:
    """Train the one network that predicts a limbwise start for any contact structure."""
    try:
        widths = tuple(int(w) for w in hidden.split(","))
    except ValueError:
        widths = ()
    if not widths or min(widths) < 1:
        fail(f"--hidden must be comma-separated positive widths such as 256,256, got {hidden!r}")
    import torch

    from training.general.model import GeneralConfig
    from training.general.pipeline import train_general_model
    from training.train import TrainConfig

    torch.set_num_threads(1)
    cfg = TrainConfig(epochs=epochs, patience=patience, lr=lr, seed=seed)
    if architecture not in ("limbs", "mlp"):
        fail(f"--architecture must be limbs or mlp, got {architecture!r}")
    if balance not in ("none", "structures"):
        fail(f"--balance must be none or structures, got {balance!r}")
    if loss not in ("huber", "mse") or validation not in ("trimmed", "mean"):
        fail(f"--loss must be huber or mse and --validation trimmed or mean, got {loss!r}, {validation!r}")
    net_config = GeneralConfig(
        hidden=widths,
        architecture=architecture,
        loss=loss,
        huber_delta=huber_delta,
        validation=validation,
        val_trim=val_trim,
        balance=balance,
    )
    from training.general.heads import HeadsConfig
    from training.general.updates import UpdatesConfig

    if structure_heads and structure_updates:
        fail("give --structure-heads or --structure-updates, not both")
    if base is not None and not (base / "general.pt").is_file():
        fail(f"--base {base} holds no general.pt; give a folder of `mol-env general train`")
    heads = HeadsConfig(seed=seed) if structure_heads else None
    updates = UpdatesConfig(rank=structure_updates, seed=seed) if structure_updates else None
    s = train_general_model(
        data, out, net_config, cfg, force=force, fraction=fraction, heads=heads, updates=updates, base=base
    )
    for key, what in (("structure_heads", "a head"), ("structure_updates", "an update")):
        if key in s:
            kept = sum(r["kept"] for r in s[key]["structures"].values())
            typer.echo(f"{key.replace('_', ' ')}: {kept} of {len(s[key]['structures'])} structures kept {what}")
    typer.echo(
        f"trained on {s['n_train']} tasks ({s['n_val']} validation): best epoch {s['best_epoch']}, "
        f"val loss {s['best_val_loss']:.4f}, {s['wall_time_s']:.0f} s; wrote {out}"
    )


@general_app.command("evaluate")
def evaluate(
    model: Annotated[Path | None, typer.Option(help="general model folder (default: shipped)")] = None,
    compare: Annotated[
        list[str] | None,
        typer.Option(help="NAME=FOLDER: another general model, run as method NAME on the same tasks; repeat"),
    ] = None,
    per_family_model: Annotated[
        Path | None,
        typer.Option(help="model folder of `mol-env train` for the learned/knn baselines (default: shipped)"),
    ] = None,
    data: Annotated[
        list[Path] | None,
        typer.Option(help="data of `mol-env general data`: adds knn_general (kNN in the same form); repeat to join"),
    ] = None,
    data_fraction: Annotated[
        float, typer.Option(min=0.01, max=1.0, help="knn_general remembers this share of --data (seed 0)")
    ] = 1.0,
    split: Annotated[list[str] | None, typer.Option(help="splits (default: all)")] = None,
    baselines: Annotated[bool, typer.Option(help="include the per-family learned and knn models")] = True,
    n_per: Annotated[int, typer.Option(min=1, help="tasks per family and per structure in each split")] = 20,
    n_general: Annotated[
        int, typer.Option(min=1, help="tasks in each general_* split (the general generator's train / held_out)")
    ] = 100,
    seed: Annotated[int, typer.Option(min=1, help="task seed (the training data's is 0)")] = 7,
    reference_starts: Annotated[int, typer.Option(min=0, help="random starts per task for the best known")] = 4,
    workers: Annotated[int | None, typer.Option(min=1, help="worker processes for the reference solves")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the summary JSON here")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bars")] = False,
) -> None:
    """Random vs per-family learned vs kNN vs general starts on unseen tasks of known and new structures."""
    check_output(json_out, "--json")
    from eval.evaluate.general import SPLITS

    others = dict(c.split("=", 1) for c in compare or () if "=" in c)
    taken = {"random", "learned", "knn", "knn_general", "general"}
    if len(others) != len(compare or ()) or taken & set(others) or not all(others) or not all(others.values()):
        fail(f"--compare takes NAME=FOLDER, NAME none of {sorted(taken)} and each once, got {compare}")
    for name, folder in others.items():
        if not (Path(folder) / "general.pt").is_file():
            fail(f"--compare {name}={folder}: no general.pt there; give a folder of `mol-env general train`")

    splits = split or list(SPLITS)
    if bad := [s for s in splits if s not in SPLITS]:
        fail(f"--split must be among {', '.join(SPLITS)}, got {bad}")
    import json

    import torch

    from eval.evaluate.general import evaluate_general, format_general
    from solvers.atomic import write_text_atomic
    from training.general.data import load_joined
    from training.general.guesser import LimbwiseNearestGuesser
    from training.pretrained import general_provider, knn_provider, learned_provider

    torch.set_num_threads(1)
    methods: dict[str, object] = {"random": None}
    if baselines:
        methods["learned"] = learned_provider(model_dir=per_family_model, general=False)  # the heads alone
        methods["knn"] = knn_provider(model_dir=per_family_model)
    if data:  # the rows the network trains on with the same --data and --fraction (`train_general_model`)
        methods["knn_general"] = LimbwiseNearestGuesser(load_joined(data).fraction(data_fraction))
    methods["general"] = general_provider(model_dir=model)
    methods |= {name: general_provider(model_dir=Path(folder)) for name, folder in others.items()}
    summary = evaluate_general(
        methods,
        n_per,
        seed,
        splits,
        reference_starts=reference_starts,
        workers=workers,
        progress=not quiet,
        n_general=n_general,
    )
    typer.echo(format_general(summary))
    if json_out is not None:
        write_text_atomic(json_out, json.dumps(summary, indent=1))
