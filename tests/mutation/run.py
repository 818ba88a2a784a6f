"""Mutation testing of the core modules with mutmut, one target at a time, each with its own tests.

    make mutation                                   # every target of tests/mutation/targets.toml
    python tests/mutation/run.py encoding checkpoint    # some targets, by name
    python tests/mutation/run.py --report               # the scores of the last runs, without running
    python tests/mutation/run.py --survivors hold       # re-test what the last run of a target left, new tests

The targets (modules and the tests aimed at them) and the surviving mutants judged equivalent are listed in
tests/mutation/targets.toml, the one place to edit when a module moves. Each target runs in its own scratch copy of the
repository, out/mutation/<name>/ (mutmut writes its mutated copy and its results there, never into the source
tree), with one worker. The score of a module is (killed + timeout) / (mutants − equivalent − skipped).
Results go to out/mutation/summary.json; the diffs of the survivors to out/mutation/<name>/survivors.diff.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
from collections import Counter
from pathlib import Path
from typing import Any

import tomllib

from solvers.atomic import write_text_atomic

ROOT = Path(__file__).resolve().parents[2]
TARGETS_FILE = Path(__file__).resolve().parent / "targets.toml"
OUT = ROOT / "out" / "mutation"
SOURCE_PACKAGES = ("solvers", "mol_env", "training", "eval")
COPIED = (*SOURCE_PACKAGES, "tests", "pyproject.toml", "README.md")
DETECTED = ("killed", "timeout", "segfault", "caught by type check")
# one thread per process: the machine is shared, and mutmut runs one worker
THREAD_ENV = {k: "1" for k in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS")}


def load_targets(path: Path = TARGETS_FILE) -> tuple[list[dict[str, Any]], dict[str, str]]:
    data = tomllib.loads(path.read_text())
    return data.get("target", []), dict(data.get("equivalent", {}))


def check_paths(target: dict[str, Any]) -> None:
    missing = [p for p in [*target["modules"], *target["tests"]] if not (ROOT / p.split("::")[0]).is_file()]
    if missing:
        raise SystemExit(f"error: target {target['name']!r} names files that do not exist: {missing} ({TARGETS_FILE})")


def _tracked_files() -> list[str]:
    try:
        out = subprocess.run(["git", "ls-files", "-z", *COPIED], cwd=ROOT, capture_output=True, check=True)
        files = [f for f in out.stdout.decode().split("\0") if f]
    except (OSError, subprocess.CalledProcessError):
        files = []
    untracked = []  # new files not yet committed still count (a developer's working tree)
    try:
        out = subprocess.run(
            ["git", "ls-files", "-z", "--others", "--exclude-standard", *COPIED], cwd=ROOT, capture_output=True
        )
        untracked = [f for f in out.stdout.decode().split("\0") if f]
    except OSError:
        pass
    if not files:  # not a git checkout: every file of the copied folders
        files = [str(p.relative_to(ROOT)) for c in COPIED for p in (ROOT / c).rglob("*") if p.is_file()]
        files = [f for f in files if "__pycache__" not in f]
    return sorted({*files, *untracked})


def prepare(target: dict[str, Any], work: Path) -> None:
    """A fresh copy of the repository in `work`, with mutmut's configuration for `target` in its setup.cfg."""
    if work.exists():
        shutil.rmtree(work)
    for rel in _tracked_files():
        src, dst = ROOT / rel, work / rel
        if src.is_file():
            dst.parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst)
    pyproject = work / "pyproject.toml"  # mutmut reads [tool.mutmut] first; ours lives in setup.cfg
    assert "[tool.mutmut]" not in pyproject.read_text()
    lines = ["[mutmut]", "source_paths =", *(f"    {p}" for p in SOURCE_PACKAGES)]
    lines += ["only_mutate =", *(f"    {m}" for m in target["modules"])]
    lines += ["pytest_add_cli_args_test_selection =", *(f"    {t}" for t in target["tests"])]
    lines += ["pytest_add_cli_args =", "    -p", "    no:cacheprovider", "    -x"]
    lines += [f"process_isolation = {target.get('isolation', 'fork')}", "use_git_change_detection = false"]
    lines += [f"forkserver_warmup = {target.get('warmup', 'collect')}", ""]
    (work / "setup.cfg").write_text("\n".join(lines))


def _mutmut(work: Path, *args: str, **kwargs: Any) -> subprocess.CompletedProcess:
    env = {**os.environ, **THREAD_ENV, "PYTHONPATH": str(work)}
    return subprocess.run([sys.executable, "-m", "mutmut", *args], cwd=work, env=env, text=True, **kwargs)


def run_target(target: dict[str, Any]) -> None:
    work = OUT / target["name"]
    prepare(target, work)
    print(f"== {target['name']}: mutmut on {', '.join(target['modules'])} with {', '.join(target['tests'])}")
    with open(work / "mutmut.log", "w") as log:
        # first the coverage statistics alone (a mutant name that matches none), then every mutant
        _mutmut(work, "run", "--max-children", "1", "no_mutant_has_this_name", stdout=log, stderr=subprocess.STDOUT)
        if (work / "mutants" / "mutmut-stats.json").is_file():
            widen_test_selection(work)
        r = _mutmut(work, "run", "--max-children", "1", stdout=log, stderr=subprocess.STDOUT)
    if r.returncode != 0:
        print(f"   mutmut exited {r.returncode}; see {work / 'mutmut.log'}")


def widen_test_selection(work: Path) -> None:
    """Give every mutated function all the tests of each test file that reaches it. mutmut maps a function to the
    tests during which it ran, and a module-scoped fixture runs during its module's first test only: a later test
    that checks the fixture's result would never be run on a mutant."""
    path = work / "mutants" / "mutmut-stats.json"
    stats = json.loads(path.read_text())
    by_file: dict[str, set[str]] = {}
    for test in stats["duration_by_test"]:
        by_file.setdefault(test.split("::")[0], set()).add(test)
    for function, tests in stats["tests_by_mangled_function_name"].items():
        files = {t.split("::")[0] for t in tests}
        stats["tests_by_mangled_function_name"][function] = sorted(set().union(*(by_file.get(f, set()) for f in files)))
    path.write_text(json.dumps(stats))


def rerun_survivors(target: dict[str, Any], equivalent: dict[str, str]) -> None:
    """Re-test only the mutants not killed in the target's last run, with the current tests (new test functions
    get their coverage collected; the mutated modules must not have changed since that run)."""
    work = OUT / target["name"]
    left = [m for m, s in results(work).items() if s not in DETECTED and m not in equivalent]
    if not left:
        return
    for module in target["modules"]:
        if (ROOT / module).read_bytes() != (work / module).read_bytes():
            raise SystemExit(f"error: {module} changed since the last run of {target['name']!r}; run it in full")
    shutil.rmtree(work / "tests")
    shutil.copytree(ROOT / "tests", work / "tests", ignore=shutil.ignore_patterns("__pycache__"))
    print(f"== {target['name']}: {len(left)} mutants not killed, tested again with the current tests")
    widen_test_selection(work)
    with open(work / "mutmut.log", "a") as log:
        _mutmut(work, "run", "--max-children", "1", *left, stdout=log, stderr=subprocess.STDOUT)


def results(work: Path) -> dict[str, str]:
    """mutant name → status, from mutmut's records in `work` (empty when it has not run there)."""
    if not (work / "mutants").is_dir():
        return {}
    r = _mutmut(work, "results", "--all", "true", capture_output=True)
    out = {}
    for line in r.stdout.splitlines():
        name, sep, status = line.strip().rpartition(": ")
        if sep and "__mutmut_" in name:
            out[name] = status
    return out


def module_of(mutant: str) -> str:
    """'solvers.nlp.contact_model.x_friction_factor__mutmut_3' → 'solvers/nlp/contact_model.py' (methods are named
    'module.xǁClassǁmethod__mutmut_n')."""
    match = re.match(r"^(.*?)\.x[_ǁ]", mutant)
    return (match.group(1) if match else mutant.rsplit(".", 1)[0]).replace(".", "/") + ".py"


def _in(mutant: str, functions: list[str] | None) -> bool:
    """Whether `mutant` mutates one of `functions` (all when None); names as in the source (`read_shard`)."""
    if functions is None:
        return True
    name = re.sub(r"__mutmut_\d+$", "", mutant).rsplit(".", 1)[-1]
    return name.removeprefix("x_").split("ǁ")[-1] in functions


def score_table(targets: list[dict[str, Any]], equivalent: dict[str, str], diffs: bool = True) -> dict[str, Any]:
    """Scores per module of `targets` from their last runs; with `diffs`, the survivors' diffs are written to
    out/mutation/<target>/survivors.diff (one `mutmut show` each: slow)."""
    summary: dict[str, Any] = {"modules": {}, "stale_equivalent": []}
    seen: set[str] = set()
    ran: set[str] = set()  # modules of the targets that have results here (only their equivalents can be judged)
    for t in targets:
        work = OUT / t["name"]
        status = results(work)
        seen |= set(status)
        if status:
            ran |= set(t["modules"])
        for module in t["modules"]:
            functions = t.get("functions")  # only these functions of the module count (the others: elsewhere)
            mine = {m: s for m, s in status.items() if module_of(m) == module and _in(m, functions)}
            counts = Counter(mine.values())
            eq = sorted(m for m, s in mine.items() if m in equivalent and s not in DETECTED)
            survivors = {m: s for m, s in sorted(mine.items()) if s not in DETECTED and m not in equivalent}
            detected = sum(counts[s] for s in DETECTED)
            denominator = len(mine) - len(eq) - counts["skipped"]
            summary["modules"][module] = {
                "target": t["name"],
                "mutants": len(mine),
                "killed": detected,
                "equivalent": len(eq),
                "not_killed": survivors,
                "counts": dict(counts),
                "score": detected / denominator if denominator > 0 else None,
            }
            if survivors and diffs:
                with open(work / "survivors.diff", "a" if module != t["modules"][0] else "w") as f:
                    for m in survivors:
                        f.write(_mutmut(work, "show", m, capture_output=True).stdout + "\n")
    summary["stale_equivalent"] = sorted(m for m in set(equivalent) - seen if module_of(m) in ran)
    return summary


def print_summary(summary: dict[str, Any]) -> None:
    print(f"{'module':34} {'mutants':>7} {'killed':>7} {'equiv.':>6} {'left':>5} {'score':>7}")
    for module, row in summary["modules"].items():
        score = "-" if row["score"] is None else f"{100 * row['score']:.1f}%"
        print(
            f"{module:34} {row['mutants']:>7} {row['killed']:>7} {row['equivalent']:>6} "
            f"{len(row['not_killed']):>5} {score:>7}"
        )
    for row in summary["modules"].values():
        for m, status in row["not_killed"].items():
            print(f"   not killed: {m} ({status})")
    if summary["stale_equivalent"]:
        print("equivalent mutants listed in tests/mutation/targets.toml that no longer exist (update the list):")
        for m in summary["stale_equivalent"]:
            print(f"   {m}")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("names", nargs="*", help="targets to run (default: all)")
    parser.add_argument("--report", action="store_true", help="only print the scores of the last runs")
    parser.add_argument("--survivors", action="store_true", help="re-test only the mutants the last run left")
    args = parser.parse_args(argv)
    targets, equivalent = load_targets()
    unknown = set(args.names) - {t["name"] for t in targets}
    if unknown:
        print(f"error: unknown targets {sorted(unknown)}; known: {[t['name'] for t in targets]}", file=sys.stderr)
        return 2
    chosen = [t for t in targets if not args.names or t["name"] in args.names]
    for t in chosen:
        check_paths(t)
    if args.survivors:
        for t in chosen:
            rerun_survivors(t, equivalent)
    elif not args.report:
        for t in chosen:
            run_target(t)
    summary = score_table(chosen, equivalent, diffs=not args.report)
    OUT.mkdir(parents=True, exist_ok=True)
    write_text_atomic(OUT / "summary.json", json.dumps(summary, indent=2))
    print_summary(summary)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
