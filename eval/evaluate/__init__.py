"""`mol-env evaluate`: learned, kNN and RL starts against random starts on unseen tasks.

* `eval.evaluate.run`: the evaluation (tasks, methods, metrics, the JSON and its table);
* `eval.evaluate.verify`: the PyBullet hold rate of each method's optima;
* `eval.evaluate.plots`: its figures.
"""
