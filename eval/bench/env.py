"""Benchmarks of the RL layer: environment steps per second, and the share of family tasks the solver solves.

Measured here (`mol-env bench env`, `mol-env bench families`), never in unit tests.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np
from tqdm import tqdm

from solvers import PostureProblem, coman
from solvers.tasks.sampling import TaskSampler, family_names


def env_steps_per_second(
    env_id: str,
    *,
    steps: int,
    workers: int = 1,
    family: str = "quadruped_sym",
    seed: int = 0,
    env_kwargs: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """Environment steps per second [1/s] with random actions, one env (workers=1) or an async vector env of
    `workers` spawned processes (steps counted per env). Resets are included; start-up and the first step (which
    builds the solvers and, for WarmStart-v0, the family's reference optimum; 40 steps for family "all") are
    not. `env_kwargs`: more arguments of the env (e.g. `{"action": "residual"}`)."""
    kwargs = {"family": family, **(env_kwargs or {})}
    warmup = 40 if family == "all" else 1  # every family seen before the clock starts (6 of them)
    import gymnasium as gym

    import mol_env  # noqa: F401  (registers the ids)

    if workers == 1:
        env = gym.make(env_id, **kwargs)
        env.reset(seed=seed)
        env.action_space.seed(seed)
        for _ in range(warmup):  # first use builds what the env builds lazily (per family), as in the workers
            env.step(env.action_space.sample())
            env.reset()
        t0 = time.perf_counter()
        for _ in range(steps):
            _, _, terminated, truncated, _ = env.step(env.action_space.sample())
            if terminated or truncated:
                env.reset()
        dt = time.perf_counter() - t0
        env.close()
        n = steps
    else:
        # same-step autoreset: with Gymnasium's default (next-step), every other step of a one-step episode
        # would be a reset that ignores its action, and WarmStart-v0 would count twice the solves it makes
        envs = gym.make_vec(
            env_id,
            num_envs=workers,
            vectorization_mode="async",
            vector_kwargs={"context": "spawn", "autoreset_mode": gym.vector.AutoresetMode.SAME_STEP},
            **kwargs,
        )
        envs.reset(seed=seed)
        envs.action_space.seed(seed)
        for _ in range(warmup):  # the workers build their solvers on first use (per family)
            envs.step(envs.action_space.sample())
        rounds = max(1, steps // workers)
        t0 = time.perf_counter()
        for _ in range(rounds):
            envs.step(envs.action_space.sample())  # autoreset: the vector env resets finished episodes itself
        dt = time.perf_counter() - t0
        envs.close()
        n = rounds * workers
    return {"env": env_id, **kwargs, "workers": workers, "steps": n, "seconds": dt, "steps_per_second": n / dt}


def family_solve_rates(
    *,
    n_tasks: int,
    ranges: str,
    variant: str = "II",
    seed: int = 0,
    families: list[str] | None = None,
    progress: bool = True,
) -> list[dict[str, Any]]:
    """Per family: the share of `n_tasks` sampled tasks that `variant` solves from one random start each."""
    robot = coman()
    rows = []
    for family in families or family_names():
        sampler = TaskSampler(family, ranges, robot)  # type: ignore[arg-type]
        problem = PostureProblem(robot, sampler.nominal, variant=variant)  # type: ignore[arg-type]
        rng = np.random.default_rng(seed)
        ok, iters, statuses = 0, [], {}
        for k in tqdm(range(n_tasks), desc=f"{family} {ranges}", disable=not progress, leave=False):
            sol = problem.solve(task=sampler.sample(rng), seed=seed + k)
            ok += sol.success
            iters.append(sol.iterations)
            if not sol.success:
                statuses[sol.status] = statuses.get(sol.status, 0) + 1
        rows.append(
            {
                "family": family,
                "ranges": ranges,
                "variant": variant,
                "tasks": n_tasks,
                "solved": ok,
                "solve_rate": ok / n_tasks,
                "median_iterations": float(np.median(iters)),
                "failures": statuses,
            }
        )
    return rows
