"""The objective weights (paper eq. 8): the documented defaults and their JSON."""

from __future__ import annotations

from solvers import ObjectiveWeights


def test_default_weights_and_their_json() -> None:
    w = ObjectiveWeights()
    assert w.to_dict() == {"torque": 1.0, "force": 0.0, "linear": 1.0, "beta": 0.01, "alpha": [0.0, 0.0, 1.0]}
    custom = ObjectiveWeights(torque=2.0, force=0.5, linear=0.0, beta=0.1, alpha=(1.0, 0.0, 0.0))
    assert custom.to_dict() == {"torque": 2.0, "force": 0.5, "linear": 0.0, "beta": 0.1, "alpha": [1.0, 0.0, 0.0]}
