"""The training curve of the RL warm-start baseline: an SB3 callback, its JSON file and its figure.

    cb = CurveCallback(curve_path, every=256, evaluator=FixedTaskEvaluator(families, kwargs, n_tasks=4))
    model.learn(total_timesteps, callback=cb)
    cb.points, cb.evaluations                      # also in curve_path (JSON, schema "mol_env.rl_curve/1")
    plot_curve(curve_path_json_dict, "curve.png")

Two series:

* **train**: every `every` environment steps, the mean reward, success rate and mean IPOPT iterations of the
  episodes just collected (one episode = one step of WarmStart-v0), by the exploring (stochastic) policy, on
  fresh tasks; also per family, and the steps per second since the last point (wall time, training included);
* **eval** (optional): the deterministic policy on the same fixed tasks (seeded, never trained on) at the start
  and every `eval_every` steps, solved in the main process.
"""

from __future__ import annotations

import time
from collections import defaultdict
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
from stable_baselines3.common.callbacks import BaseCallback

from solvers.atomic import atomic_path, write_text_atomic
from solvers.jsonio import dumps_strict

CURVE_SCHEMA = "mol_env.rl_curve/1"
EVAL_SEED = 1_000_003  # tasks of the fixed evaluation set: seeds EVAL_SEED + k, apart from training draws


class FixedTaskEvaluator:
    """The deterministic policy on `n_tasks` fixed tasks per family (WarmStart-v0's reward and info).

    Args:
        families: family names.
        env_kwargs: keyword arguments of `WarmStartEnv` (as in training).
        n_tasks: tasks per family (>= 1); task k of a family is `reset(seed=EVAL_SEED + k)`.
    """

    def __init__(self, families: Sequence[str], env_kwargs: dict[str, Any], n_tasks: int = 4) -> None:
        from mol_env.warm_start import WarmStartEnv

        self.families, self.n_tasks = list(families), n_tasks
        self.envs = {f: WarmStartEnv(f, **env_kwargs) for f in self.families}

    def __call__(self, predict: Any) -> dict[str, Any]:
        """Mean reward, success rate and mean iterations of `predict(obs) -> action`, overall and per family."""
        per_family: dict[str, dict[str, float]] = {}
        rows: list[tuple[float, bool, int]] = []
        for fam, env in self.envs.items():
            fam_rows = []
            for k in range(self.n_tasks):
                obs, _ = env.reset(seed=EVAL_SEED + k)
                action = np.asarray(predict(obs)).reshape(-1)[: env.action_space.shape[0]]  # a padded full action
                _, reward, _, _, info = env.step(action)
                fam_rows.append((float(reward), bool(info["success"]), int(info["iterations"])))
            per_family[fam] = _summary(fam_rows)
            rows += fam_rows
        return {**_summary(rows), "families": per_family}

    def baselines(self) -> dict[str, dict[str, Any]]:
        """Fixed starts on the same tasks, scored with the env's reward: "random" (the solver's random start of
        seed k), "random_action" (a uniform action, seeded), "zero" (the zero action: for the residual action the
        learned start), "nominal" (the family's nominal optimum, multipliers included, as the start) and "learned"
        (`init="learned"` on the env's variant)."""
        methods: dict[str, Any] = {
            "random": lambda env, k: env.problem.solve(task=env.task, init="random", seed=k),
            "random_action": lambda env, k: env.solve_action(_uniform(env, k)),
            "zero": lambda env, k: env.solve_action(np.zeros(env.action_space.shape)),
            "nominal": lambda env, k: env.problem.solve(task=env.task, init=env.reference.nominal),
            "learned": lambda env, k: env.problem.solve(task=env.task, init="learned", seed=env.solve_seed or k),
        }
        out = {}
        for name, solve in methods.items():
            per_family: dict[str, dict[str, float]] = {}
            rows: list[tuple[float, bool, int]] = []
            for fam, env in self.envs.items():
                fam_rows = []
                for k in range(self.n_tasks):
                    env.reset(seed=EVAL_SEED + k)
                    sol = solve(env, k)
                    terms, _, _ = env.reward_terms(sol)
                    fam_rows.append((float(sum(terms.values())), bool(sol.success), int(sol.iterations)))
                per_family[fam] = _summary(fam_rows)
                rows += fam_rows
            out[name] = {**_summary(rows), "families": per_family}
        return out


def _uniform(env: Any, k: int) -> np.ndarray:
    return np.random.default_rng([EVAL_SEED, k]).uniform(-1.0, 1.0, env.action_space.shape)


def _summary(rows: Sequence[tuple[float, bool, int]]) -> dict[str, float]:
    r, s, it = (np.array(c, dtype=float) for c in zip(*rows, strict=True))
    return {
        "mean_reward": float(r.mean()),
        "success_rate": float(s.mean()),
        "mean_iterations": float(it.mean()),
        "median_iterations": float(np.median(it)),
    }


class CurveCallback(BaseCallback):
    """Records the training curve (module docstring) and rewrites `path` (JSON, atomically) at every point.

    Args:
        path: the curve's JSON file.
        every: environment steps (summed over the vector env) per training point (>= 1).
        evaluator: a `FixedTaskEvaluator`, or None for the train series only.
        eval_every: environment steps between evaluations (at the start, then at each multiple, then at the end).
        meta: extra keys of the JSON document (config, families, ...).
        time_limit_s: stop training after this wall time [s] from the start of learning (0 = no limit); the
            curve's "stopped_early" then says so.
    """

    def __init__(
        self,
        path: str | Path,
        every: int,
        evaluator: FixedTaskEvaluator | None = None,
        eval_every: int = 2048,
        meta: dict[str, Any] | None = None,
        time_limit_s: float = 0.0,
    ) -> None:
        super().__init__(verbose=0)
        self.time_limit_s, self.stopped_early = float(time_limit_s), False
        self.path, self.every = Path(path), max(1, int(every))
        self.evaluator, self.eval_every = evaluator, max(1, int(eval_every))
        self.meta = dict(meta or {})
        self.points: list[dict[str, Any]] = []
        self.evaluations: list[dict[str, Any]] = []
        self._rows: list[tuple[float, bool, int]] = []
        self._by_family: dict[str, list[float]] = defaultdict(list)
        self._last_point_steps = 0
        self._next_eval = 0
        self._t_start = self._t_last = time.perf_counter()

    def _predict(self, obs: np.ndarray) -> np.ndarray:
        action, _ = self.model.predict(obs, deterministic=True)
        return action

    def _evaluate(self) -> None:
        if self.evaluator is None:
            return
        t0 = time.perf_counter()
        result = self.evaluator(self._predict)
        self.evaluations.append(
            {"timesteps": int(self.num_timesteps), "eval_time_s": time.perf_counter() - t0, **result}
        )
        self._next_eval = self.num_timesteps + self.eval_every
        self._t_last += time.perf_counter() - t0  # the steps/s of the train series exclude evaluations

    def _on_training_start(self) -> None:
        self._t_start = self._t_last = time.perf_counter()
        self._last_point_steps = self.num_timesteps
        self._evaluate()
        self._write()

    def _on_step(self) -> bool:
        for reward, info in zip(self.locals["rewards"], self.locals["infos"], strict=True):
            if "iterations" not in info:  # not a WarmStart-v0 step
                continue
            self._rows.append((float(reward), bool(info["success"]), int(info["iterations"])))
            self._by_family[str(info.get("family", info.get("task", "?")))].append(float(reward))
        if self.num_timesteps - self._last_point_steps >= self.every:
            self._flush()
        if self.evaluator is not None and self.num_timesteps >= self._next_eval:
            self._evaluate()
            self._write()
        if self.time_limit_s > 0 and time.perf_counter() - self._t_start > self.time_limit_s:
            self.stopped_early = True
            return False
        return True

    def _flush(self, final: bool = False) -> None:
        """Close the current window as a train point (a last window of under a quarter of `every` steps, the
        tail of a run stopped mid-rollout, is dropped)."""
        if not self._rows or (final and self.num_timesteps - self._last_point_steps < self.every / 4):
            return
        now = time.perf_counter()
        steps = self.num_timesteps - self._last_point_steps
        point = {
            "timesteps": int(self.num_timesteps),
            "episodes": len(self._rows),
            **_summary(self._rows),
            "family_mean_reward": {f: float(np.mean(v)) for f, v in sorted(self._by_family.items())},
            "steps_per_s": steps / max(now - self._t_last, 1e-9),
            "wall_time_s": now - self._t_start,
        }
        self.points.append(point)
        self._rows, self._by_family = [], defaultdict(list)
        self._last_point_steps, self._t_last = self.num_timesteps, now
        self._write()

    def _on_training_end(self) -> None:
        self._flush(final=True)
        if self.evaluator is not None and (
            not self.evaluations or self.evaluations[-1]["timesteps"] < self.num_timesteps
        ):
            self._evaluate()
        self._write()

    def document(self) -> dict[str, Any]:
        """The curve as a JSON-able dict (schema `CURVE_SCHEMA`)."""
        return {
            "schema": CURVE_SCHEMA,
            **self.meta,
            "stopped_early": self.stopped_early,
            "train": self.points,
            "eval": self.evaluations,
        }

    def _write(self) -> None:
        write_text_atomic(self.path, dumps_strict(self.document(), indent=2))


def plot_curve(curve: dict[str, Any], path: str | Path) -> None:
    """The training curve as a figure (PNG, matplotlib Agg): reward, success rate and mean iterations against
    environment steps, train series (stochastic policy, fresh tasks) and eval series (deterministic, fixed), with
    the fixed starts of `FixedTaskEvaluator.baselines` as dashed lines (the random start, far below, as a note)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(1, 3, figsize=(13, 3.9))
    colours = {"random": "tab:red", "random_action": "tab:pink", "zero": "tab:gray", "nominal": "tab:olive",
               "learned": "tab:green"}  # fmt: skip
    keys = (("mean_reward", "mean reward"), ("success_rate", "success rate"), ("mean_iterations", "mean iterations"))
    for ax, (key, label) in zip(axes, keys, strict=True):
        for series, style, name in ((curve["train"], "-", "train (stochastic)"), (curve["eval"], "o-", "eval")):
            if series:
                ax.plot([p["timesteps"] for p in series], [p[key] for p in series], style, label=name, ms=4)
        bases = {n: b[key] for n, b in (curve.get("baselines") or {}).items() if n != "random"}
        for name, value in bases.items():
            ax.axhline(value, ls="--", lw=1, color=colours.get(name, "k"), label=f"{name} (fixed)")
        random = (curve.get("baselines") or {}).get("random")
        if random is not None and key != "success_rate":  # far off the curves: stated, not drawn to scale
            ax.text(0.02, 0.97, f"random start: {random[key]:.3g}", transform=ax.transAxes, va="top", fontsize=7)
        if key == "success_rate":
            ax.set_ylim(0.0, 1.02)
        ax.set_xlabel("environment steps")
        ax.set_ylabel(label)
        ax.grid(alpha=0.3)
    if curve["train"] or curve["eval"]:
        axes[0].legend(fontsize=7)
    title = f"{curve.get('algo', '').upper()} on WarmStart-v0 (action {curve.get('action', 'posture')}): "
    title += ", ".join(curve.get("families", []))
    if curve.get("bc"):
        title += " (behaviour-cloned start)"
    fig.suptitle(title, fontsize=10)
    fig.tight_layout()
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format="png")
    plt.close(fig)
