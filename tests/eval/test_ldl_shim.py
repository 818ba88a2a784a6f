"""`eval.bench.ldl_shim`: the project's sparse LDLᵀ behind IPOPT's HSL loader reaches MUMPS's optima."""

from __future__ import annotations

import pytest

import eval.bench.ldl_shim as shim
from eval.evaluate.run import evaluation_tasks
from solvers.ipopt import WARM_IPOPT, c_compiler, call, nlpsol
from solvers.problem import PostureProblem
from solvers.robots.model import coman
from solvers.tasks.sampling import TaskSampler
from training.pretrained import learned_provider

pytestmark = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler")


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """The shim built once for the module."""
    return shim.build_shim(tmp_path_factory.mktemp("ldl"))


@pytest.mark.parametrize("family", ["quadruped_sym", "standing"])
def test_the_shim_reaches_mumps_optima_from_learned_guesses(library, family):
    """Three unseen tasks, the learned guess with its multipliers, the joint-limited stage: IPOPT with the shim
    succeeds at MUMPS's objective (a wrong factorisation, solve or inertia does not: IPOPT then fails or stops
    elsewhere)."""
    robot = coman()
    pb = PostureProblem(robot, TaskSampler(family).nominal, "III")
    stage, provider = pb.stages[-1], learned_provider(robot)
    mumps = nlpsol(stage.nlp, {**stage.options, **WARM_IPOPT})
    ldl = nlpsol(stage.nlp, {**stage.options, **WARM_IPOPT, **shim.shim_options(library)})
    for _, _, task in evaluation_tasks(3, 7, "default", [family]):
        guess, p = provider.guesses(pb, task)[0], pb.parameters(task, checked=True)
        duals = {"lam_g0": guess.multipliers["lam_g"], "lam_x0": guess.multipliers["lam_x"]}
        a, b = call(stage.nlp, mumps, guess.x, p, duals), call(stage.nlp, ldl, guess.x, p, duals)
        assert a["success"] and b["success"], (a["status"], b["status"])
        assert b["objective"] == pytest.approx(a["objective"], abs=1e-6)


def test_a_shim_without_a_compiler_is_a_typed_error(tmp_path, monkeypatch):
    monkeypatch.setattr(shim, "c_compiler", lambda: None)
    with pytest.raises(shim.ShimBuildError, match="C compiler"):
        shim.build_shim(tmp_path)
    assert not any(tmp_path.iterdir())


def test_a_source_that_does_not_compile_is_a_typed_error_with_the_message(tmp_path, monkeypatch):
    bad = tmp_path / "bad.c"
    bad.write_text("this is not C\n")
    monkeypatch.setattr(shim, "SOURCE", bad)
    with pytest.raises(shim.ShimBuildError) as err:
        shim.build_shim(tmp_path / "out")
    assert err.value.stderr and not (tmp_path / "out" / shim.LIBRARY).exists()
