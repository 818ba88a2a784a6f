"""`mol-env train-rl`: the RL warm-start baseline, an SB3 policy on WarmStart-v0 (logic in `training.rl`)."""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import app
from eval.cli.common import fail
from solvers.atomic import check_output_path, write_text_atomic
from solvers.jsonio import dumps_strict

ALGOS = ("ppo", "sac")


@app.command("train-rl")
def train_rl(
    out: Annotated[Path, typer.Option(help="output folder: policy.zip, policy.json, curve.json, curve.png")],
    timesteps: Annotated[int, typer.Option(min=1, help="environment steps (one solve each)")] = 4096,
    algo: Annotated[str, typer.Option(help="ppo or sac")] = "ppo",
    n_envs: Annotated[int, typer.Option(min=1, help="env worker processes (spawned when > 1)")] = 2,
    seed: Annotated[int, typer.Option(min=0, help="seed of the policy, the envs and the BC tasks")] = 0,
    bc: Annotated[bool, typer.Option(help="behaviour-clone a teacher first (--bc-teacher)")] = False,
    bc_teacher: Annotated[
        str, typer.Option(help="nominal (each family's nominal optimum) or learned (the shipped network)")
    ] = "nominal",
    family: Annotated[list[str] | None, typer.Option(help="task families (default: all six)")] = None,
    eval_tasks: Annotated[int, typer.Option(min=0, help="fixed eval tasks per family on the curve")] = 4,
    compare: Annotated[
        int, typer.Option(min=0, help="after training: fresh tasks per family, policy vs random (variant III)")
    ] = 0,
    max_minutes: Annotated[float, typer.Option(min=0, help="stop the RL loop after this wall time (0 = none)")] = 0,
    tensorboard: Annotated[Path | None, typer.Option(help="TensorBoard log folder (needs tensorboard)")] = None,
    action: Annotated[str, typer.Option(help="WarmStart-v0's action: posture, residual (on the network) or full")] = (
        "posture"
    ),
    ranges: Annotated[str, typer.Option(help="task ranges: default, wide or held_out")] = "default",
    variant: Annotated[str, typer.Option(help="I, II or III (default: II for posture, III otherwise)")] = "",
    residual_scale: Annotated[float, typer.Option(min=0, help="residual action: x += scale · a · target std")] = 1.0,
    full_bound: Annotated[float, typer.Option(min=0, help="full action: value = mean + bound · a · std")] = 3.0,
    success_reward: Annotated[float, typer.Option(min=0, help="reward weight of success")] = 1.0,
    failure_penalty: Annotated[float, typer.Option(min=0, help="reward weight of failure")] = 1.0,
    iteration_cost: Annotated[float, typer.Option(min=0, help="reward per IPOPT iteration")] = 0.01,
    time_cost: Annotated[float, typer.Option(min=0, help="reward per ms of solve time (noisy)")] = 0.0,
    gap_cost: Annotated[float, typer.Option(min=0, help="reward per unit of gap to the best-known optimum")] = 10.0,
    learning_rate: Annotated[float, typer.Option(min=0, help="learning rate (PPO and SAC)")] = 3e-4,
    n_steps: Annotated[int, typer.Option(min=1, help="PPO rollout steps per env")] = 128,
    batch_size: Annotated[int, typer.Option(min=1, help="minibatch size")] = 64,
    n_epochs: Annotated[int, typer.Option(min=1, help="PPO epochs per rollout")] = 10,
    net_arch: Annotated[str, typer.Option(help="hidden widths of the policy and value nets, e.g. 64,64")] = "64,64",
    log_std_init: Annotated[float, typer.Option(help="log σ of the initial Gaussian policy")] = -1.0,
    ent_coef: Annotated[float, typer.Option(min=0, help="PPO entropy coefficient")] = 0.0,
    zero_init: Annotated[
        bool | None, typer.Option(help="zero the policy's mean layer (default: on for residual and full)")
    ] = None,
    baselines: Annotated[bool, typer.Option(help="score random/zero/nominal/learned starts for the curve")] = True,
    progress: Annotated[bool, typer.Option(help="show a progress bar")] = True,
    force: Annotated[
        bool, typer.Option("--force", help="write into a non-empty folder mol-env did not write (deletes none of it)")
    ] = False,
) -> None:
    """Train a PPO or SAC warm-start policy on mol_env/WarmStart-v0 (one policy for the chosen families).

    --out is a folder mol-env owns: new, empty, or one train-rl wrote (its policy files are replaced)."""
    from solvers.tasks.sampling import family_names

    if algo not in ALGOS:
        fail(f"--algo must be ppo or sac, got {algo!r}")
    if bc_teacher not in ("nominal", "learned"):
        fail(f"--bc-teacher must be nominal or learned, got {bc_teacher!r}")
    if bc and action != "posture":
        fail("--bc teaches posture actions; the residual action starts at the network with --zero-init")
    settings = _settings(
        action=action, ranges=ranges, variant=variant, residual_scale=residual_scale, full_bound=full_bound,
        success_reward=success_reward, failure_penalty=failure_penalty, iteration_cost=iteration_cost,
        time_cost=time_cost, gap_cost=gap_cost, learning_rate=learning_rate, n_steps=n_steps, batch_size=batch_size,
        n_epochs=n_epochs, net_arch=net_arch, log_std_init=log_std_init, ent_coef=ent_coef,
        zero_init=action != "posture" if zero_init is None else zero_init, baselines=baselines,
        eval_tasks=eval_tasks, time_limit_s=60 * max_minutes,
    )  # fmt: skip
    names = family or family_names()
    if bad := [f for f in names if f not in (*family_names(), "all")]:
        fail(f"--family {bad[0]!r} is not a task family; choose from {', '.join(family_names())} or all")
    if "all" in names:
        names = family_names()
    if out.exists() and not out.is_dir():
        fail(f"--out {out} is a file; give a folder")
    check_output_path(out / "policy.zip", "--out")
    if tensorboard is not None:
        import importlib.util

        if importlib.util.find_spec("tensorboard") is None:
            fail("--tensorboard needs the tensorboard package (pip install tensorboard)")

    from training.rl.io import POLICY_FOLDER_FILES, policy_folder

    folder = policy_folder(out)
    folder.check(force)
    with folder.locked():  # the whole run: another train-rl into this folder is refused
        folder.claim()
        for name in POLICY_FOLDER_FILES:
            folder.will_write(name)
        _train_and_report(out, names, timesteps, algo, seed, n_envs, bc, bc_teacher, eval_tasks, compare, max_minutes,
                          tensorboard, progress, settings)  # fmt: skip


def _settings(net_arch: str, **values: object) -> object:
    """The `RLSettings` of the command's options (a bad value: exit 2 with one line)."""
    from training.errors import RLConfigError
    from training.rl.train import RLSettings

    try:
        widths = tuple(int(w) for w in net_arch.split(",") if w.strip())
    except ValueError:
        fail(f"--net-arch must be comma-separated widths such as 64,64, got {net_arch!r}")
    if not widths or min(widths) < 1:
        fail(f"--net-arch must be comma-separated positive widths such as 64,64, got {net_arch!r}")
    settings = RLSettings(net_arch=widths, **values)  # type: ignore[arg-type]
    try:
        settings.check()
    except RLConfigError as e:
        fail(str(e))
    return settings


def _train_and_report(
    out: Path,
    names: list[str],
    timesteps: int,
    algo: str,
    seed: int,
    n_envs: int,
    bc: bool,
    bc_teacher: str,
    eval_tasks: int,
    compare: int,
    max_minutes: float,
    tensorboard: Path | None,
    progress: bool,
    settings: object,
) -> None:
    from training.rl.train import train_rl as run

    result = run(
        out,
        families=names,
        total_timesteps=timesteps,
        algo=algo,
        seed=seed,
        n_envs=n_envs,
        bc_init=bc_teacher if bc else None,
        progress=progress,
        tensorboard=tensorboard,
        settings=settings,  # type: ignore[arg-type]
    )
    ev = result.evaluations
    if result.stopped_early:
        typer.echo(f"stopped after {max_minutes:g} min (--max-minutes), the policy so far is saved")
    typer.echo(
        f"{algo.upper()} on {', '.join(result.families)}: {result.total_timesteps} steps in "
        f"{result.learn_time_s:.0f} s ({result.steps_per_s:.1f} steps/s, setup {result.setup_time_s:.0f} s)"
    )
    if result.bc is not None:
        typer.echo(f"behaviour cloning: MSE {result.bc.loss_before:.4f} -> {result.bc.loss_after:.4f}")
    if result.curve:
        first, last = result.curve[0], result.curve[-1]
        typer.echo(f"train mean reward {first['mean_reward']:.3f} -> {last['mean_reward']:.3f}")
    if len(ev) >= 2:
        typer.echo(
            f"eval (deterministic, {eval_tasks} fixed tasks per family): mean reward {ev[0]['mean_reward']:.3f} -> "
            f"{ev[-1]['mean_reward']:.3f}, mean iterations {ev[0]['mean_iterations']:.1f} -> "
            f"{ev[-1]['mean_iterations']:.1f}"
        )
    for name, b in (result.baselines or {}).items():
        typer.echo(
            f"baseline {name}: mean reward {b['mean_reward']:.3f}, success {b['success_rate']:.0%}, "
            f"mean iterations {b['mean_iterations']:.1f}"
        )
    typer.echo(f"wrote {result.model_path}, {result.sidecar_path}, {result.curve_path}, {result.figure_path}")
    if compare:
        from training.rl.compare import compare_starts, format_comparison
        from training.rl.guesser import PolicyGuesser

        guesser = PolicyGuesser.load(out)
        methods = {"random": "random", "learned": "learned", "rl": guesser}
        summary = compare_starts(methods, result.families, n_tasks=compare, seed=seed)
        typer.echo(format_comparison(summary))
        write_text_atomic(out / "compare.json", dumps_strict(summary, indent=2))
        typer.echo(f"wrote {out / 'compare.json'}")
