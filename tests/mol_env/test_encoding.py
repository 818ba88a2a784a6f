"""Task encoding (mol_env.encoding): fixed length, round trip, documented layout."""

from __future__ import annotations

import numpy as np
import pytest

import mol_env.encoding as enc
from mol_env.encoding import OBS_SIZE, OBSERVATION_LAYOUT, decode_task, encode_task, layout_table
from solvers import InvalidTaskError, canonical_task, canonical_task_names
from solvers.tasks.sampling import TaskSampler


def _tasks():
    rng = np.random.default_rng(5)
    out = [canonical_task(n) for n in canonical_task_names()]
    out += [TaskSampler(n, r).sample(rng) for n in canonical_task_names() for r in ("default", "held_out")]
    return out


def test_fixed_length_and_round_trip() -> None:
    for task in _tasks():
        v = encode_task(task)
        assert v.dtype == np.float32 and v.shape == (OBS_SIZE,) and np.all(np.isfinite(v))
        back = decode_task(v)
        assert back.structure == task.structure
        for name, lt in task.limbs.items():
            lb = back.limbs[name]
            if lt.mode != "free":
                assert np.allclose(lb.point, lt.point, atol=1e-6)
            if lt.mode == "contact":
                assert np.allclose(lb.frame, lt.frame, atol=1e-6)
                assert lb.friction == pytest.approx(lt.friction, abs=1e-6)
        np.testing.assert_allclose(encode_task(back), v, atol=1e-6)


def test_encoding_is_translation_invariant_but_for_the_reference() -> None:
    task = canonical_task("stairs_walls")
    moved = decode_task(encode_task(task) + np.r_[np.zeros(OBS_SIZE - 3), 0.5, -0.2, 0.1].astype(np.float32))
    a, b = encode_task(task), encode_task(moved)
    np.testing.assert_allclose(a[:-3], b[:-3], atol=1e-6)
    assert not np.allclose(a[-3:], b[-3:])


def test_layout_is_contiguous_and_documented() -> None:
    starts = [sl.start for _, sl, _ in OBSERVATION_LAYOUT]
    stops = [sl.stop for _, sl, _ in OBSERVATION_LAYOUT]
    assert starts[0] == 0 and starts[1:] == stops[:-1] and stops[-1] == OBS_SIZE == 4 * 14 + 3
    assert layout_table() in enc.__doc__


@pytest.mark.parametrize(
    ("vector", "message"),
    [(np.zeros(5), "59 numbers"), (np.full(OBS_SIZE, np.nan), "finite")],
)
def test_bad_vectors_raise(vector, message) -> None:
    with pytest.raises(InvalidTaskError, match=message):
        decode_task(vector)


def test_contact_without_normal_raises() -> None:
    v = encode_task(canonical_task("standing"))
    v[OBSERVATION_LAYOUT[2][1]] = 0.0  # rleg.normal
    with pytest.raises(InvalidTaskError, match="unit normal"):
        decode_task(v)


def test_each_block_holds_what_the_table_says() -> None:
    task = canonical_task("stairs_walls")  # feet patches, hands points on the walls
    v = encode_task(task)
    block = {name: v[sl] for name, sl, _ in OBSERVATION_LAYOUT}
    ref = np.mean([task.limbs[n].point for n in ("rleg", "lleg", "rarm", "larm")], axis=0)
    np.testing.assert_allclose(block["reference"], ref / 0.95, atol=1e-6)
    hand = task.limbs["rarm"]
    np.testing.assert_allclose(block["rarm.mode"], [0, 0, 1])
    np.testing.assert_allclose(block["rarm.target"], (hand.point - ref) / 0.95, atol=1e-6)
    np.testing.assert_allclose(block["rarm.normal"], hand.frame[2], atol=1e-6)
    np.testing.assert_allclose(block["rarm.tangent"], hand.frame[0], atol=1e-6)
    assert block["rarm.friction"][0] == pytest.approx(hand.friction) and block["rarm.patch"][0] == 0.0
    assert block["lleg.patch"][0] == 1.0
    free = encode_task(canonical_task("standing"))
    assert OBSERVATION_LAYOUT[2 * 6][0] == "rarm.mode"
    np.testing.assert_allclose(free[OBSERVATION_LAYOUT[2 * 6][1]], [1, 0, 0])  # free


def test_guess_round_trip_on_the_posture_blocks() -> None:
    from mol_env.guess import action_to_guess, guess_layout, guess_to_action
    from solvers import PostureProblem, coman

    robot, task = coman(), canonical_task("quadruped_asym")
    problem = PostureProblem(robot, task, variant="II")
    sol = problem.solve(seed=0)
    nlp, ref = problem.stages[0].nlp, enc.reference_point(task)
    layout = guess_layout(nlp, forces=True)
    x = action_to_guess(guess_to_action(sol.x, nlp, robot, ref, layout), nlp, robot, ref, layout)
    V = nlp.variables
    for name in ("b", "e1", "e2", "e3", "rleg.x1", "larm.x2", "rarm.F"):
        # the solver's frame is orthonormal to its tolerance; Gram–Schmidt makes it exact
        np.testing.assert_allclose(V.get(x, name), V.get(sol.x, name), atol=1e-6, err_msg=name)
    assert not V.get(x, "rleg.t1").any()  # joint torques start at zero, as random starts do
