"""Train SB3's PPO on mol_env/WarmStart-v0 for a short budget; compare the reward and the solver's iterations.

    python examples/train_ppo_warmstart.py --family quadruped_sym --timesteps 3072

Each env step is one posture solve (plus a warm reference solve for the gap term). The policy sees the task
encoding and proposes the solver's initial guess; the evaluation runs the deterministic policy on the same 40
seeded tasks before and after training, next to the solver's own random starts.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
from stable_baselines3 import PPO
from stable_baselines3.common.vec_env import SubprocVecEnv

import mol_env


def evaluate(policy: PPO | None, family: str, n_tasks: int, seed: int) -> dict[str, float]:
    """Mean reward and median iterations over `n_tasks` seeded tasks; policy None = the solver's random start."""
    env = gym.make(mol_env.WARM_START_ID, family=family)
    rewards, iterations = [], []
    for k in range(n_tasks):
        obs, _ = env.reset(seed=seed + k)
        if policy is None:  # the paper's random start, scored with the env's own reward
            inner = env.unwrapped
            sol = inner.problem.solve(task=inner.task, seed=seed + k)
            terms, _, _ = inner.reward_terms(sol)
            reward, info = sum(terms.values()), {"iterations": sol.iterations}
        else:
            action, _ = policy.predict(obs, deterministic=True)
            _, reward, _, _, info = env.step(action)
        rewards.append(float(reward))
        iterations.append(info["iterations"])
    return {"mean_reward": float(np.mean(rewards)), "median_iterations": float(np.median(iterations))}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--family", default="quadruped_sym")
    ap.add_argument("--timesteps", type=int, default=3072)
    ap.add_argument("--eval-tasks", type=int, default=40)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()

    venv = SubprocVecEnv([lambda: gym.make(mol_env.WARM_START_ID, family=args.family)] * 2, start_method="spawn")
    venv.seed(args.seed)
    model = PPO(
        "MlpPolicy",
        venv,
        n_steps=128,
        batch_size=64,
        n_epochs=10,
        learning_rate=3e-4,
        gamma=0.0,
        gae_lambda=0.0,
        ent_coef=0.0,
        seed=args.seed,
        verbose=0,
        device="cpu",
    )
    eval_seed = 10_000 + args.seed  # tasks the policy does not train on
    random_start = evaluate(None, args.family, args.eval_tasks, eval_seed)
    before = evaluate(model, args.family, args.eval_tasks, eval_seed)
    t0 = time.perf_counter()
    model.learn(total_timesteps=args.timesteps)
    minutes = (time.perf_counter() - t0) / 60
    after = evaluate(model, args.family, args.eval_tasks, eval_seed)
    venv.close()
    print(f"PPO on {mol_env.WARM_START_ID} ({args.family}), {args.timesteps} steps in {minutes:.1f} min")
    for label, r in (("random start", random_start), ("PPO before", before), ("PPO after", after)):
        print(f"  {label:13s} mean reward {r['mean_reward']:7.3f}   median iterations {r['median_iterations']:5.1f}")


if __name__ == "__main__":
    main()
