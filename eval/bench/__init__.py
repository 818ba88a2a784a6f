"""Benchmarks: solver speed, warm starts, the batch runner, the envs, and model or checkout comparisons.

* `eval.bench.solve`: `mol-env bench solve` and `bench warm` (random starts, re-solves, neighbours);
* `eval.bench.batch`: `solve_many` speed-up by workers and backend (`python -m eval.bench.batch`);
* `eval.bench.env`: steps per second of the envs, solve rates of sampled family tasks;
* `eval.bench.before_after`: another checkout's solver against this one, interleaved in one process;
* `eval.bench.compare_models`: the vector model against the joint-space baseline.
"""
