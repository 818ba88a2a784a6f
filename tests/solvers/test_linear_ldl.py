"""`solvers.linear.ldl`: the project's sparse LDLᵀ, its four MA27 routines called directly (solves, inertia, the
cache of orders, stale contexts) and behind IPOPT (the optima of MUMPS, the choice of a warm instance)."""

from __future__ import annotations

import ctypes
import os
import platform
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import solvers.linear.ldl as ldl
from solvers.compiler import c_compiler
from solvers.errors import MolEnvError
from solvers.ipopt import WARM_IPOPT, call, nlpsol, warm_solver
from solvers.problem import PostureProblem
from solvers.robots.model import coman
from solvers.starts import InitialGuess
from solvers.tasks.sampling import TaskSampler
from solvers.tasks.task import Task, contact

needs_cc = pytest.mark.skipif(c_compiler() is None, reason="needs a C compiler")
I32 = ctypes.POINTER(ctypes.c_int)
F64 = ctypes.POINTER(ctypes.c_double)


@pytest.fixture(scope="module")
def library(tmp_path_factory):
    """This checkout's `ldl.c`, built once for the module."""
    if c_compiler() is None:
        pytest.skip("needs a C compiler")
    return ldl.build_ldl(tmp_path_factory.mktemp("ldl"))


class MA27:
    """The library's routines called as IPOPT calls them (1-based coordinates of the upper triangle)."""

    def __init__(self, path) -> None:
        self.lib = ctypes.CDLL(str(path))

    @staticmethod
    def _i(a):
        return a.ctypes.data_as(I32)

    def analyse(self, rows, cols, n, check: bool = True) -> tuple[int, int]:
        """INFO(1) and INFO(2) (asserted 0 and 0 when `check`)."""
        self.n, self.rows, self.cols = n, np.asarray(rows, np.int32) + 1, np.asarray(cols, np.int32) + 1
        nz = len(self.rows)
        self.ikeep = np.zeros(3 * n, np.int32)
        self.iw = np.zeros(2 * (2 * nz + 3 * n + 1), np.int32)
        info, nsteps, iflag, ops = np.zeros(20, np.int32), ctypes.c_int(), ctypes.c_int(), ctypes.c_double()
        icntl, cntl = np.zeros(30, np.int32), np.zeros(5)
        self.lib.ma27ad_(
            ctypes.byref(ctypes.c_int(n)), ctypes.byref(ctypes.c_int(nz)), self._i(self.rows), self._i(self.cols),
            self._i(self.iw), ctypes.byref(ctypes.c_int(len(self.iw))), self._i(self.ikeep),
            self._i(np.zeros(2 * n, np.int32)), ctypes.byref(nsteps), ctypes.byref(iflag), self._i(icntl),
            cntl.ctypes.data_as(F64), self._i(info), ctypes.byref(ops),
        )  # fmt: skip
        assert not check or info[0] == 0
        return int(info[0]), int(info[1])

    def factor(self, values):
        """INFO(1) and INFO(15): the flag and the number of negative pivots."""
        self.values = np.asarray(values, float).copy()
        nz, info = len(self.values), np.zeros(20, np.int32)
        self.lib.ma27bd_(
            ctypes.byref(ctypes.c_int(self.n)), ctypes.byref(ctypes.c_int(nz)), self._i(self.rows), self._i(self.cols),
            self.values.ctypes.data_as(F64), ctypes.byref(ctypes.c_int(nz)), self._i(self.iw),
            ctypes.byref(ctypes.c_int(len(self.iw))), self._i(self.ikeep), ctypes.byref(ctypes.c_int(1)),
            ctypes.byref(ctypes.c_int()), self._i(np.zeros(2 * self.n, np.int32)), self._i(np.zeros(30, np.int32)),
            np.zeros(5).ctypes.data_as(F64), self._i(info),
        )  # fmt: skip
        return int(info[0]), int(info[14])

    def solve(self, rhs):
        x = np.asarray(rhs, float).copy()
        self.lib.ma27cd_(
            ctypes.byref(ctypes.c_int(self.n)), self.values.ctypes.data_as(F64), ctypes.byref(ctypes.c_int(0)),
            self._i(self.iw), ctypes.byref(ctypes.c_int(len(self.iw))), np.zeros(self.n).ctypes.data_as(F64),
            ctypes.byref(ctypes.c_int(self.n)), x.ctypes.data_as(F64), self._i(np.zeros(self.n, np.int32)),
            ctypes.byref(ctypes.c_int(1)), self._i(np.zeros(30, np.int32)), np.zeros(5).ctypes.data_as(F64),
        )  # fmt: skip
        return x


def kkt(rng, n_x, n_c, single_entry_rows=0):
    """A KKT matrix [H Aᵀ; A 0] (H positive definite, A of full rank, its first `single_entry_rows` rows with one
    entry: constraint nodes of degree 1, which a plain minimum-degree order eliminates first, on a zero pivot)."""
    h = rng.normal(size=(n_x, n_x))
    h = h @ h.T + n_x * np.eye(n_x)
    a = rng.normal(size=(n_c, n_x)) * (rng.random((n_c, n_x)) < 0.4)
    for r in range(single_entry_rows):
        a[r] = 0.0
        a[r, r] = 1.0 + r
    a[single_entry_rows:, single_entry_rows:] += np.eye(n_c - single_entry_rows, n_x - single_entry_rows)
    k = np.block([[h, a.T], [a, np.zeros((n_c, n_c))]])
    return k


def upper_triangle(k):
    """The coordinates IPOPT passes: every upper-triangle entry, the whole diagonal (zeros too)."""
    rows, cols = np.nonzero(np.triu(k) + np.eye(len(k)))
    return rows, cols, k[rows, cols]


@pytest.mark.parametrize("single", [0, 3])
def test_a_kkt_system_is_solved_to_round_off_with_its_inertia(library, single):
    """The solve matches numpy's and INFO(15) is the number of negative eigenvalues (n_c for a KKT matrix whose
    H is positive definite). With degree-1 constraint rows a plain minimum-degree order takes one first, on an
    exact zero pivot (its static pivot then wrecks the solve); the order waits for a neighbour."""
    rng = np.random.default_rng(3)
    k = kkt(rng, 12, 7, single)
    rows, cols, vals = upper_triangle(k)
    m = MA27(library)
    m.analyse(rows, cols, len(k))
    flag, negative = m.factor(vals)
    b = rng.normal(size=len(k))
    assert flag == 0
    assert negative == int(np.sum(np.linalg.eigvalsh(k) < 0)) == 7
    assert np.linalg.norm(k @ m.solve(b) - b) <= 1e-9 * np.linalg.norm(b)


def test_two_patterns_interleaved_keep_their_own_orders(library):
    """The cache of orders is keyed by the whole pattern and the zero diagonal: two systems of the same size and
    number of entries but other patterns, analysed and factored in turn, each solve their own."""
    rng = np.random.default_rng(5)
    k1, k2 = kkt(rng, 10, 5), kkt(rng, 10, 5, 2)
    b = rng.normal(size=15)
    for _ in range(2):
        for k in (k1, k2):
            rows, cols, vals = upper_triangle(k)
            m = MA27(library)
            m.analyse(rows, cols, len(k))
            assert m.factor(vals) == (0, 5)
            assert np.linalg.norm(k @ m.solve(b) - b) <= 1e-9 * np.linalg.norm(b)


def test_a_zero_diagonal_that_appears_is_ordered_anew(library):
    """One pattern, factored with the constraint rows regularised (-1e-2 on their diagonal: the plain
    minimum-degree order takes the degree-1 constraint rows first, which is fine then), then with those
    diagonals 0 (IPOPT's δ_c back to 0): the zero diagonal is part of the order's key, so the second
    factorisation is ordered anew instead of meeting exact zero pivots."""
    rng = np.random.default_rng(11)
    k = kkt(rng, 12, 7, 3)
    rows, cols, _ = upper_triangle(k)
    regularised = k - 1e-2 * np.diag(np.r_[np.zeros(12), np.ones(7)])
    b = rng.normal(size=len(k))
    m = MA27(library)
    m.analyse(rows, cols, len(k))
    for matrix in (regularised, k, regularised):
        assert m.factor(matrix[rows, cols])[0] == 0
        assert np.linalg.norm(matrix @ m.solve(b) - b) <= 1e-9 * np.linalg.norm(b)


def test_live_contexts_that_share_an_analysis_each_solve_their_own_matrix(library):
    """Contexts of one pattern share its analysis (the order, L's pattern, where each entry of L goes), not the
    factor: two contexts of one pattern (other values: D K D) and one of another, all factored before any is
    solved, their constraint rows' diagonals switched between -1e-2 and 0 out of phase (two analyses of one
    pattern in use at once), each solves its own matrix to round-off with its inertia."""
    rng = np.random.default_rng(29)
    k1 = kkt(rng, 12, 7, 3)
    scale = np.diag(rng.uniform(0.5, 2.0, 19))
    matrices = [k1, scale @ k1 @ scale, kkt(rng, 12, 7, 2)]
    regularised = -1e-2 * np.diag(np.r_[np.zeros(12), np.ones(7)])
    ctxs = []
    for k in matrices:
        ctxs.append(MA27(library))
        ctxs[-1].analyse(*upper_triangle(k)[:2], 19)
    b = rng.normal(size=19)
    for step in range(4):
        systems = [k + regularised * ((step + i) % 2) for i, k in enumerate(matrices)]
        for m, k in zip(ctxs, systems, strict=True):
            assert m.factor(k[m.rows - 1, m.cols - 1]) == (0, int(np.sum(np.linalg.eigvalsh(k) < 0)))
        for m, k in zip(ctxs, systems, strict=True):
            assert np.linalg.norm(k @ m.solve(b) - b) <= 1e-9 * np.linalg.norm(b)


def test_a_context_reused_since_its_analysis_is_refused_not_used(library):
    """After more analyses than the ring holds, the first one's factorisation is an error (IFLAG -1), and a solve
    on a stale factor gives NaN, never another matrix's answer."""
    rng = np.random.default_rng(7)
    k = kkt(rng, 6, 3)
    rows, cols, vals = upper_triangle(k)
    first = MA27(library)
    first.analyse(rows, cols, len(k))
    assert first.factor(vals)[0] == 0
    for _ in range(70):
        other = MA27(library)
        other.analyse(rows, cols, len(k))
        assert other.factor(2.0 * vals)[0] == 0  # the slot's new matrix, factored
    assert np.all(np.isnan(first.solve(np.ones(len(k)))))
    assert first.factor(vals)[0] == -1


def moved(task: Task, distance: float) -> Task:
    """`task` with its first contact moved by `distance` [m] along the surface's first tangent."""
    name = next(n for n, lt in task.limbs.items() if lt.mode == "contact")
    lt = task.limbs[name]
    new = contact(lt.point + distance * lt.frame[0], lt.frame[2], lt.frame[0], lt.friction, lt.contact_type)
    return Task(f"{task.name} moved", {**task.limbs, name: new}, task.description)


@needs_cc
@pytest.mark.parametrize("family", ["quadruped_sym", "standing", "stairs_walls"])
def test_the_ldl_reaches_mumps_optima_from_warm_starts(library, family):
    """Sampled tasks of the family solved from random starts, then a neighbour (a contact moved 2 cm) solved from
    the optimum with its multipliers on variant III's joint-limited stage: IPOPT with the LDLᵀ succeeds at
    MUMPS's objective (a wrong solve, inertia or order does not: IPOPT fails or stops elsewhere)."""
    sampler = TaskSampler(family)
    pb = PostureProblem(coman(), sampler.nominal, "III")
    stage = pb.stages[-1]
    mumps = nlpsol(stage.nlp, {**stage.options, **WARM_IPOPT})
    fast = nlpsol(stage.nlp, {**stage.options, **WARM_IPOPT, **ldl.ldl_options(library)})
    for seed in range(2):
        task = sampler.sample(np.random.default_rng(seed))
        sol = pb.solve(task=task, seed=0)
        assert sol.success
        p = pb.parameters(moved(task, 0.02), checked=True)
        duals = {"lam_g0": sol.lam_g, "lam_x0": sol.lam_x}
        a, b = call(stage.nlp, mumps, sol.x, p, duals), call(stage.nlp, fast, sol.x, p, duals)
        assert a["success"] and b["success"], (a["status"], b["status"])
        assert b["objective"] == pytest.approx(a["objective"], abs=1e-6)


def test_the_choices_of_a_warm_linear_solver(monkeypatch):
    monkeypatch.delenv(ldl.ENV_CHOICE, raising=False)
    assert ldl.check_linear_solver(None) == "auto"
    assert ldl.warm_linear_options("mumps") == {}
    monkeypatch.setenv(ldl.ENV_CHOICE, "mumps")
    assert ldl.check_linear_solver(None) == "mumps"
    assert ldl.check_linear_solver("ldl") == "ldl"  # the argument before the environment
    monkeypatch.setenv(ldl.ENV_CHOICE, "ma57")
    with pytest.raises(MolEnvError, match="MOL_ENV_WARM_LINEAR_SOLVER='ma57'"):
        ldl.check_linear_solver(None)
    with pytest.raises(MolEnvError, match="warm_linear_solver='fast'"):
        PostureProblem(coman(), TaskSampler("standing").nominal, "II", warm_linear_solver="fast")


def test_without_a_compiler_auto_is_mumps_and_ldl_a_typed_error(tmp_path, monkeypatch):
    monkeypatch.setenv(ldl.ENV_CACHE, str(tmp_path))
    monkeypatch.setattr(ldl, "c_compiler", lambda: None)
    monkeypatch.setattr(ldl, "_built", {})
    assert ldl.ldl_library() is None and "C compiler" in (ldl.ldl_unavailable() or "")
    assert ldl.warm_linear_options("auto") == {}
    with pytest.raises(ldl.LinearSolverBuildError, match=r"not available: .*C compiler"):
        ldl.warm_linear_options("ldl")
    assert not any(tmp_path.iterdir())


@needs_cc
def test_the_library_is_built_once_into_its_cache_folder_and_found_there(tmp_path, monkeypatch):
    monkeypatch.setenv(ldl.ENV_CACHE, str(tmp_path))
    monkeypatch.setattr(ldl, "_built", {})
    path = ldl.ldl_library()
    assert path is not None and path.parent.parent == tmp_path and path.parent.name.startswith("ldl-")
    assert [p.name for p in path.parent.iterdir()] == [ldl.LIBRARY]  # no temporary file left
    stamp = path.stat().st_mtime_ns
    monkeypatch.setattr(ldl, "_built", {})  # another process: found, not built again
    assert ldl.ldl_library() == path and path.stat().st_mtime_ns == stamp
    assert ldl.warm_linear_options("ldl") == {"linear_solver": "ma27", "hsllib": str(path)}


def test_a_source_that_does_not_compile_is_a_typed_error_with_the_message(tmp_path):
    if c_compiler() is None:
        pytest.skip("needs a C compiler")
    bad = tmp_path / "bad.c"
    bad.write_text("this is not C\n")
    with pytest.raises(ldl.LinearSolverBuildError) as err:
        ldl.build_ldl(tmp_path / "out", source=bad)
    assert err.value.stderr and not any((tmp_path / "out").iterdir())


@needs_cc
def test_a_warm_solve_says_which_linear_solver_ran(monkeypatch):
    """The stage entries name the linear solver. Under "auto": the LDLᵀ for a predicted start (an
    `InitialGuess`, as a provider gives), MUMPS for a `Solution`'s multipliers (a neighbour's re-plan), MUMPS on the
    cold instance; "ldl" takes the LDLᵀ for both; the caller's own `linear_solver` is kept everywhere."""
    monkeypatch.delenv(ldl.ENV_CHOICE, raising=False)
    robot, task = coman(), TaskSampler("standing").nominal
    pb = PostureProblem(robot, task, "II")
    cold = pb.solve(task=task, seed=0)
    guess = InitialGuess(cold.x, cold.lam_g, cold.lam_x, "test")
    predicted, again = pb.solve(task=task, init=guess), pb.solve(task=task, init=cold)
    assert cold.stages[-1]["linear_solver"] == "mumps"
    assert predicted.stages[-1]["start"] == "warm" and predicted.stages[-1]["linear_solver"] == "ldl"
    assert again.stages[-1]["start"] == "warm" and again.stages[-1]["linear_solver"] == "mumps"
    assert predicted.objective == pytest.approx(cold.objective, abs=1e-7)
    every = PostureProblem(robot, task, "II", warm_linear_solver="ldl")
    assert every.solve(task=task, init=cold).stages[-1]["linear_solver"] == "ldl"
    own = PostureProblem(robot, task, "II", ipopt_options={"linear_solver": "mumps"})
    assert own.solve(task=task, init=guess).stages[-1]["linear_solver"] == "mumps"
    assert warm_solver(own.stages[-1]) is own.stages[-1].warm_solver and own.stages[-1].warm_linear == "mumps"
    assert os.environ.get(ldl.ENV_CACHE)  # the suite's own cache folder (tests/conftest.py)
    # IPOPT trusts MUMPS's solves on its warm instances (no full-system residual), never the LDLᵀ's (their static
    # pivots need the refinement) nor a caller's own linear solver
    fast = ("fast_step_computation", "yes")
    stage = pb.stages[-1]
    assert fast not in stage.warm_options.items() and fast in stage.mumps_warm_options.items()
    assert fast not in own.stages[-1].warm_options.items()
    assert (
        fast in PostureProblem(robot, task, "II", warm_linear_solver="mumps").warm_up().stages[-1].warm_options.items()
    )


@needs_cc
@pytest.mark.parametrize("failing", [("ldl",), ("ldl", "mumps")])
def test_a_failed_ldl_warm_solve_retries_mumps_warm_then_cold(monkeypatch, failing):
    """The fallback chain of `run_stage`: a failed warm solve with the LDLᵀ (its result marked failed here) is
    retried on MUMPS's warm instance, the path before it, and only when that fails too on the cold one; every
    attempt's iterations and times are summed, the first failure is kept as "warm_attempt"."""
    import solvers.ipopt as ipopt

    monkeypatch.delenv(ldl.ENV_CHOICE, raising=False)
    task = TaskSampler("standing").nominal
    pb = PostureProblem(coman(), task, "II")
    cold = pb.solve(task=task, seed=0)
    stage = pb.stages[-1]
    real, seen = ipopt.call, []

    def marked(nlp, solver, x0, p, duals):
        out = real(nlp, solver, x0, p, duals)
        which = {id(stage.warm_solver): "ldl", id(stage.mumps_warm_solver): "mumps"}.get(id(solver), "cold")
        seen.append((which, out["iterations"]))
        return out | {"success": False} if which in failing else out

    monkeypatch.setattr(ipopt, "call", marked)
    x0 = cold.x + 1e-3
    lam = {"lam_g": cold.lam_g, "lam_x": cold.lam_x}
    result = ipopt.run_stage(stage, x0, pb.parameters(task, checked=True), lam, "x", predicted=True)
    assert [w for w, _ in seen] == ["ldl", "mumps"] + (["cold"] if "mumps" in failing else [])
    assert result["success"] and result["warm_attempt"]["linear_solver"] == "ldl"
    assert result["start"] == ("warm_fallback" if "mumps" in failing else "warm")
    assert result["linear_solver"] == "mumps"
    assert result["iterations"] == sum(i for _, i in seen)


def test_a_failed_mumps_warm_solve_goes_straight_to_the_cold_one(monkeypatch):
    import solvers.ipopt as ipopt

    task = TaskSampler("standing").nominal
    pb = PostureProblem(coman(), task, "II", warm_linear_solver="mumps")
    cold = pb.solve(task=task, seed=0)
    stage, real, seen = pb.stages[-1], ipopt.call, []

    def marked(nlp, solver, x0, p, duals):
        out = real(nlp, solver, x0, p, duals)
        seen.append("warm" if solver is stage.warm_solver else "cold")
        return out | {"success": False} if seen[-1] == "warm" else out

    monkeypatch.setattr(ipopt, "call", marked)
    lam = {"lam_g": cold.lam_g, "lam_x": cold.lam_x}
    result = ipopt.run_stage(stage, cold.x, pb.parameters(task, checked=True), lam, "x")
    assert seen == ["warm", "cold"] and result["start"] == "warm_fallback" and stage.mumps_warm_solver is None


def moved_entry(k, n_x):
    """`k` with one constraint row's entry moved to another column of that row: the same size, number of
    entries and zero diagonal, another pattern."""
    k = k.copy()
    r = n_x + int(np.flatnonzero(np.count_nonzero(k[n_x:, :n_x], axis=1) < n_x)[0])
    j, j_new = int(np.flatnonzero(k[r, :n_x])[0]), int(np.flatnonzero(k[r, :n_x] == 0)[0])
    k[r, j_new] = k[j_new, r] = k[r, j]
    k[r, j] = k[j, r] = 0.0
    return k


def test_a_refactorisation_with_another_pattern_is_ordered_anew_and_a_changed_nz_refused(library):
    """ma27bd_ given another pattern (same size, number of entries and zero diagonal) than its last
    factorisation factors that pattern, not the old one's slots; another NZ than the analysis' is an error."""
    rng = np.random.default_rng(13)
    k1 = kkt(rng, 10, 5)
    k2 = moved_entry(k1, 10)
    r1, c1, v1 = upper_triangle(k1)
    r2, c2, v2 = upper_triangle(k2)
    assert len(r1) == len(r2) and not (np.array_equal(r1, r2) and np.array_equal(c1, c2))
    b = rng.normal(size=15)
    m = MA27(library)
    m.analyse(r1, c1, 15)
    assert m.factor(v1) == (0, 5)
    m.rows, m.cols = r2.astype(np.int32) + 1, c2.astype(np.int32) + 1
    assert m.factor(v2) == (0, 5)
    assert np.linalg.norm(k2 @ m.solve(b) - b) <= 1e-9 * np.linalg.norm(b)
    m.rows, m.cols = m.rows[:-1].copy(), m.cols[:-1].copy()
    assert m.factor(v2[:-1])[0] < 0


def test_a_context_of_another_thread_is_refused_not_used(library):
    """A context analysed on one thread is not found on another (each thread has its own ring): even where the
    other thread's ring holds a factor in the same slot, its factorisation is an error and its solve NaN."""
    rng = np.random.default_rng(17)
    k1, k2 = kkt(rng, 8, 4), kkt(rng, 8, 4)
    b = rng.normal(size=12)
    made: dict[str, MA27] = {}
    seen: dict[str, object] = {}

    def first() -> None:
        made["first"] = m = MA27(library)
        m.analyse(*upper_triangle(k1)[:2], 12)
        assert m.factor(upper_triangle(k1)[2]) == (0, 4)

    def second() -> None:
        m = MA27(library)
        m.analyse(*upper_triangle(k2)[:2], 12)
        assert m.factor(upper_triangle(k2)[2]) == (0, 4)
        seen["solve"] = made["first"].solve(b)
        seen["factor"] = made["first"].factor(upper_triangle(k1)[2])[0]

    for target in (first, second):
        t = threading.Thread(target=target)
        t.start()
        t.join()
    assert np.all(np.isnan(seen["solve"])) and seen["factor"] == -1


def test_a_thread_that_ends_leaves_no_contexts_behind(library):
    """The contexts and cached orders of a thread are freed when it ends: threads that each factor a large
    system, one after the other, do not add up in the heap (glibc's mallinfo2: bytes in use)."""
    libc = ctypes.CDLL(None)
    if not hasattr(libc, "mallinfo2"):
        pytest.skip("needs glibc's mallinfo2")

    class MallInfo2(ctypes.Structure):
        _fields_ = [(name, ctypes.c_size_t) for name in ("arena", "ordblks", "smblks", "hblks", "hblkhd",
                    "usmblks", "fsmblks", "uordblks", "fordblks", "keepcost")]  # fmt: skip

    libc.mallinfo2.restype = MallInfo2

    def in_use() -> int:
        info = libc.mallinfo2()
        return int(info.uordblks + info.hblkhd)

    n = 500
    a = np.random.default_rng(19).normal(size=(n, n))
    k = a @ a.T + n * np.eye(n)
    rows, cols, vals = upper_triangle(k)

    def work() -> None:
        m = MA27(library)
        m.analyse(rows, cols, n)
        assert m.factor(vals) == (0, 0)

    def run_threads(count: int) -> None:
        for _ in range(count):
            t = threading.Thread(target=work)
            t.start()
            t.join()

    before = in_use()
    run_threads(8)
    # Python's join returns before the ending thread's destructors have run: wait for them (a few ms)
    deadline = time.monotonic() + 10.0
    while in_use() - before >= 4e6 and time.monotonic() < deadline:
        time.sleep(0.02)
    assert in_use() - before < 4e6  # each thread's context and order: about 4.5 MB


BAD_INPUT = """
import sys
import numpy as np
from tests.solvers.test_linear_ldl import MA27, kkt, upper_triangle
m = MA27(sys.argv[1])
k = kkt(np.random.default_rng(23), 10, 5)
rows, cols, vals = upper_triangle(k)
print(m.analyse([], [], 0, check=False), m.analyse([0], [0], 1, check=False)[0])
m.analyse(np.r_[rows, 15, 3, 99], np.r_[cols, 2, 15, 0], 15, check=False)
m.analyse(np.r_[rows, 15, 3, 99], np.r_[cols, 2, 15, 0], 15, check=False)  # a reused context
out = m.analyse(np.r_[rows, 15, 3, 99], np.r_[cols, 2, 15, 0], 15, check=False)
flag, negative = m.factor(np.r_[vals, 7.0, 7.0, 7.0])
b = np.random.default_rng(1).normal(size=15)
print(out, flag, negative, np.linalg.norm(k @ m.solve(b) - b) / np.linalg.norm(b))
"""


def test_an_index_out_of_range_is_ignored_and_n_below_one_refused(library):
    """As MA27's: N < 1 is INFO(1) = -1 (nothing written to IKEEP, which then has no entries); entries with an
    index outside 1..N are ignored, INFO(1) = 1 and INFO(2) their number, and the rest factored and solved (run
    in a child process: an entry out of range must not write out of bounds)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([os.getcwd(), os.environ.get("PYTHONPATH", "")])}
    run = subprocess.run(
        [sys.executable, "-c", BAD_INPUT, str(library)], capture_output=True, text=True, env=env, timeout=120
    )
    assert run.returncode == 0, run.stderr
    first, second = run.stdout.splitlines()
    assert first == "(-1, 0) 0"
    out, flag, negative, residual = second.rsplit(" ", 3)[0], *second.rsplit(" ", 3)[1:]
    assert out == "(1, 3)" and (int(flag), int(negative)) == (0, 5) and float(residual) <= 1e-9


@needs_cc
def test_a_cached_library_that_does_not_load_is_built_anew(tmp_path, monkeypatch):
    """A file in the cache folder that is no library of this machine (cut short, another machine's on a shared
    home) is not handed to IPOPT (its every warm solve would fail on the option and fall back): built anew; a build
    that does not load either is None, with the reason, and "auto" is MUMPS."""
    monkeypatch.setenv(ldl.ENV_CACHE, str(tmp_path))
    monkeypatch.setattr(ldl, "_built", {})
    folder = ldl.library_folder()
    folder.mkdir(parents=True)
    (folder / ldl.LIBRARY).write_bytes(b"\x7fELF cut short")
    path = ldl.ldl_library()
    assert path == folder / ldl.LIBRARY
    ctypes.CDLL(str(path)).ma27bd_  # noqa: B018  (loads, and has the routines)

    def garbage(out_folder, *args, **kwargs):
        out_folder.mkdir(parents=True, exist_ok=True)
        (out_folder / ldl.LIBRARY).write_bytes(b"not a library")
        return out_folder / ldl.LIBRARY

    monkeypatch.setenv(ldl.ENV_CACHE, str(tmp_path / "other"))  # a path this process has not loaded
    monkeypatch.setattr(ldl, "_built", {})
    monkeypatch.setattr(ldl, "build_ldl", garbage)
    assert ldl.ldl_library() is None and "does not load" in (ldl.ldl_unavailable() or "")
    assert ldl.warm_linear_options("auto") == {}


def test_the_cache_folder_is_per_machine_architecture(tmp_path, monkeypatch):
    """A cache folder shared by machines of two architectures (one home) keeps one library for each."""
    monkeypatch.setenv(ldl.ENV_CACHE, str(tmp_path))
    here = ldl.library_folder()
    monkeypatch.setattr(platform, "machine", lambda: "some_other_arch")
    assert ldl.library_folder() != here


def test_a_small_negative_pivot_beside_a_large_entry_counts_as_negative(library):
    """INFO(15) counts a negative curvature pivot as negative even where it is below the static pivot's threshold
    (STATIC_EPS times the largest entry: here a barrier term 1e10 on another variable): counted positive, IPOPT
    would take the matrix for one of the right inertia and skip its regularisation."""
    for h in (-1e-3, -1e-6):
        k = np.diag([1e10, h, 1.0, 0.0])
        k[2, 3] = k[3, 2] = 1.0  # a constraint on the third variable
        rows, cols, vals = upper_triangle(k)
        m = MA27(library)
        m.analyse(rows, cols, 4)
        assert m.factor(vals) == (0, int(np.sum(np.linalg.eigvalsh(k) < 0))) == (0, 2)


def test_a_folder_that_cannot_be_made_is_a_typed_error(tmp_path):
    """`build_ldl` into a folder that cannot be made (here: under a file) is a `LinearSolverBuildError`, as its
    docstring says of every failure, not the bare OSError."""
    (tmp_path / "file").write_text("")
    with pytest.raises(ldl.LinearSolverBuildError, match="could not"):
        ldl.build_ldl(tmp_path / "file" / "ldl")


def test_a_missing_source_is_mumps_with_the_reason(tmp_path, monkeypatch):
    """A broken install without ldl.c: "auto" is MUMPS, "ldl" a typed error that says why."""
    monkeypatch.setattr(ldl, "SOURCE", tmp_path / "ldl.c")
    monkeypatch.setattr(ldl, "_built", {})
    monkeypatch.setattr(ldl, "_why", {})
    assert ldl.ldl_library() is None and "cannot be read" in (ldl.ldl_unavailable() or "")
    assert ldl.warm_linear_options("auto") == {}
    with pytest.raises(ldl.LinearSolverBuildError, match="cannot be read"):
        ldl.warm_linear_options("ldl")


def test_two_linear_solver_choices_are_refused():
    with pytest.raises(MolEnvError, match="not both"):
        PostureProblem(
            coman(),
            TaskSampler("standing").nominal,
            "II",
            warm_linear_solver="ldl",
            ipopt_options={"linear_solver": "mumps"},
        )
