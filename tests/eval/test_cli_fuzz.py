"""Property: whatever a task or solution file holds, `mol-env` exits 2 with one line `error: ...`, or does the
work (exit 0 or 1), and never shows a traceback or a numpy warning.

Valid files are mutated at random (keys dropped, values replaced by other types, NaN, inf, huge numbers,
numbers as strings, booleans, wrong shapes; the whole file replaced by random bytes or cut short) and given to
the real CLI in-process (`tests/eval/cli_run.py`). A mutated task that is still valid is solved (variant II,
about 70 ms); a solution that is still valid is plotted or verified for 0.01 s.
"""

from __future__ import annotations

import copy
import json
import os
from typing import Any

import pytest
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from solvers import PostureProblem, canonical_task, canonical_task_names, coman
from tests.eval.cli_run import assert_one_line_error, run_cli

SETTINGS = settings(
    max_examples=int(os.environ.get("FUZZ_EXAMPLES", "120")),
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large],
)

WEIRD_NUMBERS = [
    0.0,
    -0.0,
    1.0,
    -1.0,
    1e-320,
    1e6 + 1,
    1e308,
    -1e308,
    10**400,
    float("nan"),
    float("inf"),
    -float("inf"),
    2**63,
]
weird = st.deferred(
    lambda: st.one_of(
        st.none(),
        st.booleans(),
        st.sampled_from(WEIRD_NUMBERS),
        st.integers(-(10**6), 10**6),
        st.floats(allow_nan=True, allow_infinity=True),
        st.floats(-2, 2).map(str),  # a number as a string
        st.text(max_size=6),
        st.sampled_from(["free", "reach", "contact", "point", "patch", "mol_env.task/1", "mol_env.solution/1"]),
        st.lists(st.floats(-2, 2), max_size=4),
        st.lists(st.lists(st.floats(-2, 2), min_size=3, max_size=3), min_size=2, max_size=4),
        st.dictionaries(st.sampled_from(["mode", "mass", "com", "x", ""]), st.integers(-3, 3), max_size=2),
    )
)


def paths(doc: Any, prefix: tuple = ()) -> list[tuple]:
    """Every key/index path inside `doc`, parents before children."""
    out = []
    items = doc.items() if isinstance(doc, dict) else enumerate(doc) if isinstance(doc, list) else []
    for key, value in items:
        out.append((*prefix, key))
        out += paths(value, (*prefix, key))
    return out


def mutate(draw: st.DrawFn, base: Any, one_in: int = 10, shallow: int = 0) -> bytes:
    """`base` as a file after 1 to 3 random changes (a key dropped, a value replaced by a `weird` one or wrapped
    in a list), cut short one time in `one_in`, or random bytes one time in `one_in`; with `shallow` > 0 a
    change goes to a field at most `shallow` keys deep four times in five."""
    if draw(st.integers(0, one_in - 1)) == 0:
        return draw(st.binary(max_size=64))
    doc = copy.deepcopy(base)
    for _ in range(draw(st.integers(1, 3))):
        every = paths(doc)
        near = [p for p in every if len(p) <= shallow]
        pool = near if near and draw(st.integers(0, 4)) else every
        if not pool:
            break
        path = draw(st.sampled_from(pool))
        parent = doc
        for key in path[:-1]:
            parent = parent[key]
        op = draw(st.sampled_from(["drop", "replace", "replace", "wrap"]))
        if op == "drop":
            del parent[path[-1]]
        elif op == "replace":
            parent[path[-1]] = draw(weird)
        else:
            parent[path[-1]] = [parent[path[-1]]]
    text = json.dumps(doc)
    if draw(st.integers(0, one_in - 1)) == 0:
        text = text[: draw(st.integers(0, len(text)))]
    return text.encode()


@st.composite
def mutated(draw: st.DrawFn, base: Any) -> bytes:
    """`base` as a file after 1 to 3 random changes, or random bytes (`mutate`)."""
    return mutate(draw, base)


@pytest.fixture(scope="module")
def bases(tmp_path_factory):
    sol = PostureProblem(coman(), canonical_task("standing"), variant="II").solve(seed=0)
    assert sol.success
    return tmp_path_factory.mktemp("fuzz"), json.loads(sol.to_json())


def check(res) -> None:
    event(f"exit {res.returncode}")
    if res.returncode == 2:
        assert_one_line_error(res)
    else:
        assert res.returncode in (0, 1), (res.returncode, res.stderr)
        assert len(res.stderr.strip().splitlines()) <= 1, res.stderr
        assert res.warnings == [], res.warnings


@SETTINGS
@given(data=st.data(), name=st.sampled_from(canonical_task_names()))
def test_any_task_file_gives_exit_2_or_a_solve(bases, data, name):
    folder, _ = bases
    path = folder / "task.json"
    path.write_bytes(data.draw(mutated(canonical_task(name).to_dict())))
    check(run_cli("solve", "--task-file", str(path), "--variant", "II"))


@SETTINGS
@given(data=st.data(), command=st.sampled_from(["plot", "verify"]))
def test_any_solution_file_gives_exit_2_or_a_plot_or_a_verdict(bases, data, command):
    folder, sol = bases
    path, out = folder / "sol.json", folder / "out.png"
    path.write_bytes(data.draw(mutated(sol)))
    args = (
        ["plot", str(path), str(out)]
        if command == "plot"
        else ["verify", "--solution", str(path), "--duration", "0.01"]
    )
    res = run_cli(*args)
    check(res)
    if command == "plot":
        assert (res.returncode == 0) == out.exists()
        out.unlink(missing_ok=True)


def test_the_mutations_reach_every_field(bases):
    """The strategy can touch every key of both files (a guard against a strategy that silently shrank)."""
    _, sol = bases
    assert ("limbs", "rleg", "force", 2) in paths(sol)
    assert ("limbs", "lleg", "surface_frame", 2, 2) in paths(canonical_task("standing").to_dict())
