"""Learning warm starts: datasets of solved tasks (`training.dataset`), the warm-start network (`training.model`,
`training.train`, `training.checkpoint`), guess providers (`training.guessers`: learned, nearest neighbour,
combined) and the shipped models (`training.pretrained`), and the SB3 policy baseline (`training.rl`).

Depends on `mol_env` and `solvers`; `eval` builds on it (the `mol-env data`, `train`, `evaluate` and `train-rl`
commands live in `eval.cli`).
"""
