"""The shipped model of the G1 (training/pretrained/g1/): found for the G1 by default, refused for coman."""

from __future__ import annotations

import pytest

from solvers import coman
from training.errors import CheckpointMismatchError
from training.pretrained import PRETRAINED_DIR, default_model_dir, knn_provider, learned_provider

pytest.importorskip("pinocchio")


def test_the_default_model_folder_is_the_robots_own():
    from solvers.robots import load_robot

    g1 = load_robot("g1")
    assert default_model_dir(g1) == PRETRAINED_DIR / "g1"
    assert default_model_dir(coman()) == PRETRAINED_DIR and default_model_dir(None) == PRETRAINED_DIR
    assert default_model_dir(load_robot("talos")) == PRETRAINED_DIR  # none shipped: coman's, refused on load
    assert learned_provider(g1).meta["robot"] == "g1"
    assert knn_provider(g1).meta["robot"] == "g1"


@pytest.mark.parametrize("provider", [learned_provider, knn_provider])
def test_the_g1_model_refuses_coman(provider):
    with pytest.raises(CheckpointMismatchError, match="'g1'"):
        provider(coman(), model_dir=PRETRAINED_DIR / "g1")
