"""The RL warm-start baseline: an SB3 policy (PPO or SAC) on `mol_env/WarmStart-v0`, and its use as a start.

* `training.rl.train`: `train_rl` and its `RLSettings` (behaviour cloning, then RL; curve and policy files);
* `training.rl.guesser`: `PolicyGuesser`, a trained policy as a solver start (`init=guesser`, `init="rl"`);
* `training.rl.env`: the family mixture env and the vector envs it trains on;
* `training.rl.bc`: behaviour cloning from a teacher (the nominal optimum, or the supervised network);
* `training.rl.curve`: the learning curve (a callback on fixed tasks) and its figure;
* `training.rl.io`: the policy file and its checked sidecar (nothing is unpickled);
* `training.rl.compare`: policy starts against random starts on the same fresh tasks.
"""
