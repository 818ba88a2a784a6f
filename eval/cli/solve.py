"""`mol-env solve`, `plot` and `demo`: solve tasks, draw solutions, the six canonical tasks end to end."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from eval.cli.app import app
from eval.cli.common import PLOT_FORMATS, QF, Beta, QLin, QTau, check_output, fail, load_task, objective_weights
from solvers.atomic import write_text_atomic


@app.command()
def solve(
    task: Annotated[str | None, typer.Option(help="canonical task name (see `mol-env tasks`)")] = None,
    task_file: Annotated[Path | None, typer.Option(help="task JSON file")] = None,
    variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
    seed: Annotated[int, typer.Option(min=0, help="seed of the random start (and of the fallback start)")] = 0,
    init: Annotated[
        str,
        typer.Option(
            help="random (the paper's), learned (the network), knn (nearest neighbour), rl (policy), general (any)"
        ),
    ] = "random",
    model: Annotated[
        Path | None, typer.Option(help="model folder of `mol-env train` for --init learned/knn (default: shipped)")
    ] = None,
    friction: Annotated[str, typer.Option(help="inscribed (physical) or paper (eq. 14)")] = "inscribed",
    json_out: Annotated[Path | None, typer.Option("--json", help="write the solution JSON here")] = None,
    plot: Annotated[Path | None, typer.Option(help="write a figure of the posture here (.png, .pdf or .svg)")] = None,
    strict: Annotated[
        bool, typer.Option("--strict", help="exit 2 when the model cannot serve the task (default: random start)")
    ] = False,
    q_tau: QTau = 1.0,
    q_f: QF = 0.0,
    q_lin: QLin = 1.0,
    beta: Beta = 0.01,
    robot: Annotated[
        str, typer.Option(help="coman (embedded), a catalog name (g1, talos, ...) or a URDF path (docs/robots.md)")
    ] = "coman",
) -> None:
    """Solve one task from a random start, or from a learned or retrieved one (which falls back on the random
    start if it fails, or if the model cannot serve the task or robot: the status says why)."""
    from solvers import PostureProblem
    from solvers.robots import load_robot

    if init not in INITS:
        fail(f"--init must be one of {', '.join(INITS)}, got {init!r}")
    if model is not None and init == "random":
        fail("--model is for --init learned, knn or rl")
    if model is not None and not model.is_dir():
        fail(f"--model {model} is not a folder; give the --out folder of `mol-env train`")
    check_output(json_out, "--json")
    check_output(plot, "--plot", PLOT_FORMATS)
    robot_model = load_robot(robot)
    t = load_task(task, task_file, robot_model)  # a canonical task placed in the robot's dimensions
    problem = PostureProblem(
        robot_model,
        t,
        variant=variant,
        friction=friction,  # type: ignore[arg-type]
        weights=objective_weights(q_tau, q_f, q_lin, beta),
    )
    sol = problem.solve(seed=seed, init=_provider(init, model), strict=strict)
    if json_out is not None:
        sol.to_json(json_out)
    if plot is not None:
        from eval.plot import plot_posture

        plot_posture(sol, plot)
    typer.echo(
        f"{t.name}: {sol.status}, objective {sol.objective:.6f}, {sol.iterations} iterations, "
        f"{sol.solve_time_s * 1e3:.1f} ms, max residual {sol.max_residual:.1e}, {sol.start} start"
    )
    if not sol.success:
        fail(f"solver failed on {t.name}: {sol.status}", code=1)


INITS = ("random", "learned", "knn", "rl", "general")


def _provider(init: str, model: Path | None) -> object:
    """The `init` of `PostureProblem.solve`: "random", or the provider of a model folder (shipped by default),
    loaded inside the solve (`_Deferred`) for the problem's robot."""
    if init == "random" or model is None:
        return init  # "learned" and "knn" name the shipped models (solvers.starts entry points)
    return _Deferred(init, model)


class _Deferred:
    """A model folder's provider, loaded on first use inside the solve: a model made for another robot or
    encoding is then an unavailable start (the default start runs, the status says why) like any other."""

    def __init__(self, init: str, model: Path) -> None:
        self.source, self.model = init, model
        self._loaded: object | None = None

    def guesses(self, problem: object, task: object) -> object:
        if self._loaded is None:
            from training.pretrained import general_provider, knn_provider, learned_provider, rl_provider

            loaders = {"learned": learned_provider, "knn": knn_provider, "rl": rl_provider, "general": general_provider}
            load = loaders[self.source]
            self._loaded = load(robot=problem.robot, model_dir=self.model)  # type: ignore[attr-defined]
        return self._loaded.guesses(problem, task)  # type: ignore[attr-defined]


@app.command()
def plot(
    files: Annotated[
        list[Path], typer.Argument(help="solution JSON file(s), then the figure to write (.png, .pdf or .svg)")
    ],
) -> None:
    """Draw solution files as 3D stick figures: one file gives one figure, several give a grid."""
    from solvers import Solution

    if len(files) < 2:
        fail("usage: mol-env plot SOLUTION.json [MORE.json ...] OUT.png")
    *inputs, out = files
    if out.suffix.lower() == ".json":
        fail(f"the last argument is the image to write, got {out}")
    check_output(out, "the figure", PLOT_FORMATS)
    sols = [Solution.from_json(f) for f in inputs]
    from eval.plot import plot_posture, plot_postures

    if len(sols) == 1:
        plot_posture(sols[0], out)
    else:
        plot_postures({f"{f.stem}: {s.task}": s for f, s in zip(inputs, sols, strict=True)}, out)
    typer.echo(f"wrote {out}")


@app.command()
def demo(
    out: Annotated[Path, typer.Option(help="output folder")] = Path("out"),
    variant: Annotated[str, typer.Option(help="I, II or III")] = "III",
    seed: Annotated[int, typer.Option(min=0)] = 0,
    verify: Annotated[bool, typer.Option(help="also run the PyBullet hold test")] = True,
    learned: Annotated[
        bool, typer.Option(help="also solve from the shipped learned start, side by side with the random one")
    ] = True,
) -> None:
    """Solve the six canonical tasks from random (and learned) starts and check them in PyBullet.

    Writes OUT/postures.png, OUT/solutions/<task>.json (the learned start's with --learned),
    OUT/learned_vs_random.png and OUT/demo.json (with --learned) and OUT/verify.json (with --verify).
    """
    from solvers import PostureProblem, canonical_task, canonical_task_names, coman

    if out.exists() and not out.is_dir():
        fail(f"--out {out} is a file; give a folder (it is created when missing)")
    targets = [out / "solutions" / f"{n}.json" for n in canonical_task_names()] + [out / "postures.png"]
    if learned:
        targets += [out / "demo.json", out / "learned_vs_random.png"]
    for path in targets + ([out / "verify.json"] if verify else []):
        if path.is_dir():
            fail(f"--out {out}: demo writes the file {path}, which is a folder; remove it or choose another --out")
        check_output(path, "--out")
    from eval.plot import plot_postures

    sols = {}
    r = coman()
    if learned:
        from eval.demo import solve_learned_vs_random

        sols = solve_learned_vs_random(r, canonical_task_names(), variant, seed, out)
    else:
        for name in canonical_task_names():
            sol = PostureProblem(r, canonical_task(name), variant=variant).solve(seed=seed)  # type: ignore[arg-type]
            sols[name] = sol
            typer.echo(
                f"{name:16s} {sol.status:24s} objective {sol.objective:9.5f} {sol.iterations:4d} it "
                f"{sol.solve_time_s * 1e3:7.1f} ms"
            )
    for name, sol in sols.items():
        sol.to_json(out / "solutions" / f"{name}.json")
    path = plot_postures(sols, out / "postures.png")
    typer.echo(f"wrote {path}")
    failed = [n for n, s in sols.items() if not s.success]
    if failed:
        fail(f"solver failed on {failed}", code=1)
    if verify:
        from eval.verify import format_report_table, verify_solution

        reports = {n: verify_solution(s, r) for n, s in sols.items()}
        typer.echo(format_report_table(reports))
        write_text_atomic(out / "verify.json", json.dumps({n: rep.to_dict() for n, rep in reports.items()}, indent=2))
        typer.echo(f"wrote {out / 'verify.json'}")
        if not all(rep.passed for rep in reports.values()):
            fail("some postures do not hold: " + ", ".join(n for n, rep in reports.items() if not rep.passed), 1)
