"""`mol-env data ...`: datasets of solved tasks for the learned warm-starter (logic in `training.dataset`)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated, Any

import typer

from eval.cli.app import app
from eval.cli.common import check_output, fail
from solvers.atomic import write_text_atomic

data_app = typer.Typer(no_args_is_help=True, help="Datasets of solved tasks: generate (resumable), info.")
app.add_typer(data_app, name="data")

BACKENDS = ("process", "serial", "ray")
RANGES = ("default", "wide", "held_out")


@data_app.command("generate")
def generate(
    out: Annotated[Path, typer.Option(help="dataset folder (a rerun of the same command resumes it)")],
    family: Annotated[
        list[str] | None, typer.Option(help="'all', family names (repeat, or a,b), or 'general' (every structure)")
    ] = None,
    n_tasks: Annotated[int, typer.Option(help="tasks per family")] = 10,
    starts: Annotated[int, typer.Option(help="random starts per task (the best is kept)")] = 4,
    ranges: Annotated[
        str, typer.Option(help="family ranges: default, wide or held_out; general: train (= default) or held_out")
    ] = "default",
    seed: Annotated[int, typer.Option(help="dataset seed (>= 0)")] = 0,
    workers: Annotated[int | None, typer.Option(help="worker processes (default: all cores)")] = None,
    backend: Annotated[str, typer.Option(help="process, serial or ray")] = "process",
    chunk_size: Annotated[int, typer.Option(help="tasks per chunk (the unit of resumption)")] = 4,
    block_tasks: Annotated[int, typer.Option(help="general: tasks per block (solved, written, forgotten)")] = 512,
    keep_runs: Annotated[bool, typer.Option("--keep-runs", help="keep out/runs (every start) afterwards")] = False,
    json_out: Annotated[Path | None, typer.Option("--json", help="write the summary JSON here")] = None,
    quiet: Annotated[bool, typer.Option("--quiet", help="no progress bar and no estimate")] = False,
    force: Annotated[
        bool, typer.Option("--force", help="write into a non-empty folder mol-env did not write (deletes none of it)")
    ] = False,
    robot: Annotated[
        str, typer.Option(help="coman (embedded), a catalog name (g1, talos, ...) or a URDF path (docs/robots.md)")
    ] = "coman",
) -> None:
    """Sample tasks per family, solve each from K random starts (variant III), keep the best; resumable.

    --out is a folder mol-env owns: a new or empty one, or one it wrote (its .mol_env-dataset.json lists what). A
    size estimate (solves, minutes, disk) is printed before the solves, and a progress bar during them."""
    for name, value, low in (("--n-tasks", n_tasks, 1), ("--starts", starts, 1), ("--seed", seed, 0)):
        if value < low:
            fail(f"{name} must be >= {low}, got {value}")
    if chunk_size < 1:
        fail(f"--chunk-size must be >= 1, got {chunk_size}")
    if workers is not None and workers < 1:
        fail(f"--workers must be >= 1, got {workers}")
    if backend not in BACKENDS:
        fail(f"--backend must be process, serial or ray, got {backend!r}")
    general = family is not None and [f.strip() for f in ",".join(family).split(",")] == ["general"]
    if general and ranges not in ("default", "train", "held_out"):
        fail(f"--family general takes --ranges train (= default) or held_out, got {ranges!r}")
    if not general and ranges not in RANGES:
        fail(f"--ranges must be default, wide or held_out, got {ranges!r}")
    if block_tasks < 1:
        fail(f"--block-tasks must be >= 1, got {block_tasks}")
    if out.exists() and not out.is_dir():
        fail(f"--out {out} is a file; give a folder (it is created when missing)")
    check_output(out / "metadata.json", "--out")
    check_output(json_out, "--json")
    estimate = None if quiet else lambda e: typer.echo(e.format(), err=True)
    if general and robot != "coman":
        fail(f"--family general is for coman only, got --robot {robot!r}; give families (e.g. --family all)")
    if robot != "coman":
        from solvers.robots import load_robot

        load_robot(robot)  # an unknown name or an unreadable URDF: exit 2 here, before any work
    if general:
        from training.general_dataset import generate_general_dataset

        summary = generate_general_dataset(
            out,
            split="held_out" if ranges == "held_out" else "train",
            n_tasks=n_tasks,
            starts=starts,
            seed=seed,
            workers=workers,
            backend=backend,
            chunk_size=chunk_size,
            block_tasks=block_tasks,
            progress=not quiet,
            keep_runs=keep_runs,
            force=force,
            on_estimate=estimate,
        )
        _report(summary, json_out)
        return
    from training.dataset import generate_dataset
    from training.dataset_store import resolve_families

    families = resolve_families(family or ["all"])  # an unknown family: exit 2 here, before any work
    summary = generate_dataset(
        out,
        families=families,
        n_tasks=n_tasks,
        starts=starts,
        ranges=ranges,
        seed=seed,
        workers=workers,
        backend=backend,
        chunk_size=chunk_size,
        progress=not quiet,
        keep_runs=keep_runs,
        force=force,
        on_estimate=estimate,
        robot=robot,
    )
    _report(summary, json_out)


def _report(summary: Any, json_out: Path | None) -> None:
    """Print a generation's summary, with the peak memory of this process, and write its JSON."""
    import resource

    typer.echo(summary.format())
    peak_mb = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024  # Linux: kB
    typer.echo(f"peak memory (RSS) of this process: {peak_mb:.0f} MB")
    if json_out is not None:
        doc = {**summary.to_dict(), "peak_rss_mb": peak_mb}
        write_text_atomic(json_out, json.dumps(doc, indent=2, allow_nan=False))


@data_app.command("info")
def info(
    path: Annotated[Path, typer.Argument(help="a dataset folder")],
    json_out: Annotated[Path | None, typer.Option("--json", help="write the per-family stats JSON here")] = None,
) -> None:
    """Validate a dataset (checksums, shapes, robot, encoding, NLP layouts) and print its per-family stats."""
    check_output(json_out, "--json")
    if not path.is_dir():
        fail(f"{path} is not a folder; give the --out folder of `mol-env data generate`")
    from training.general_store import is_general_folder

    if is_general_folder(path):
        _general_info(path, json_out)
        return
    from solvers.robots import load_robot
    from training.dataset import load_dataset
    from training.dataset_store import read_metadata

    spec = (read_metadata(path).get("config") or {}).get("robot", "coman")  # the robot it was generated for
    ds = load_dataset(path, robot=load_robot(str(spec)))
    from training.dataset_summary import format_stats

    meta = ds.metadata
    c = meta["config"]
    typer.echo(
        f"dataset {path}: {meta['schema']}, robot {meta['robot']['name']} ({meta['robot']['fingerprint'][:12]}…), "
        f"encoding v{meta['encoding']['version']}, mol_env {meta['versions'].get('mol_env')}"
    )
    typer.echo(
        f"variant {c['variant']}, {c['n_tasks']} tasks × {c['starts']} starts per family, ranges {c['ranges']}, "
        f"seed {c['seed']}; all shards verified"
    )
    stats = ds.stats()
    typer.echo(format_stats(stats))
    counts = meta["counts"]
    typer.echo(f"{counts['n_success']} of {counts['n_tasks']} tasks solved ({counts['n_solves']} solves)")
    if json_out is not None:
        doc = {"schema": "mol_env.dataset_info/1", "config": c, "counts": counts, "families": stats}
        write_text_atomic(json_out, json.dumps(doc, indent=2, allow_nan=False))


def _general_info(path: Path, json_out: Path | None) -> None:
    """`data info` of a general dataset: per-structure stats."""
    from training.dataset_summary import format_stats
    from training.general_store import load_general_dataset

    ds = load_general_dataset(path)
    meta, c = ds.metadata, ds.metadata["config"]
    typer.echo(
        f"general dataset {path}: {meta['schema']}, robot {meta['robot']['name']} "
        f"({meta['robot']['fingerprint'][:12]}…), "
        f"encoding v{meta['encoding']['version']}, mol_env {meta['versions'].get('mol_env')}"
    )
    typer.echo(
        f"variant {c['variant']}, split {c['split']}, {c['n_tasks']} tasks × {c['starts']} starts, seed {c['seed']}, "
        f"{len(meta['shards'])} shards of up to {c['block_tasks']} tasks; all shards verified"
    )
    stats = ds.stats()
    typer.echo(format_stats(stats, "structure"))
    counts = meta["counts"]
    typer.echo(f"{counts['n_success']} of {counts['n_tasks']} tasks solved ({counts['n_solves']} solves)")
    if json_out is not None:
        doc = {"schema": "mol_env.dataset_info/1", "config": c, "counts": counts, "structures": stats}
        write_text_atomic(json_out, json.dumps(doc, indent=2, allow_nan=False))
