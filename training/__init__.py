"""Learning warm starts: datasets of solved tasks (`training.dataset`), later the networks and SB3 policies.

Depends on `mol_env` and `solvers`; `eval` builds on it (the `mol-env data` commands live in `eval.cli.data`).
"""
