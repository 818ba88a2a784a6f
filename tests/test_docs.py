"""The documentation tells the truth about the command line and itself: every `mol-env ...` command shown in the
README, `docs/*.md` and `report/README.md` names a command that exists (`--help` exits 0) with options it has; every
`make TARGET` is a Makefile target; every `python -m MODULE` is importable and every `python FILE` exists; every
relative link (and its `#anchor`) points to a file (and a heading) that exists; the README stays a front door of at
most 250 lines.

Commands are read from shell code blocks (fences without a language, or `sh`, `bash`, `shell`, `console`), with
line continuations joined and `#` comments dropped, and from inline code spans that start with the program's
name. The checks run in-process through the real entry point (`tests/eval/cli_run.py`), and one as a subprocess.
"""

from __future__ import annotations

import importlib.util
import re
import shlex
import subprocess
import sys
from dataclasses import dataclass
from functools import cache
from pathlib import Path
from typing import Any

import pytest
import typer.main

from eval.cli import app
from tests.eval.cli_run import run_cli

ROOT = Path(__file__).resolve().parents[1]
README = ROOT / "README.md"
README_MAX_LINES = 250
SHELL_FENCES = {"", "sh", "bash", "shell", "console"}
SEPARATORS = {"|", "||", "&", "&&", ";"}
REDIRECTIONS = {">", ">>", "<", "2>", "&>"}  # each takes the next word (a file)
FENCE = re.compile(r"^\s*(```|~~~)\s*([\w+-]*)")
INLINE_CODE = re.compile(r"`([^`\n]+)`")
LINK = re.compile(r"!?\[[^\]\n]*\]\(\s*<?([^)\s>]+)>?(?:\s+\"[^\"]*\")?\s*\)")
HEADING = re.compile(r"^(#{1,6})\s+(.*?)\s*#*\s*$")


def doc_files() -> list[Path]:
    """The hand-written documentation: README.md, docs/*.md and report/README.md (report/report.md is generated)."""
    files = [README, *sorted((ROOT / "docs").glob("*.md"))]
    report_readme = ROOT / "report" / "README.md"
    return [*files, report_readme] if report_readme.exists() else files


@dataclass(frozen=True)
class Shown:
    """One command shown in a document: its tokens (the program first) and where it is."""

    tokens: tuple[str, ...]
    where: str

    def __str__(self) -> str:
        return f"{self.where}: {shlex.join(self.tokens)}"


def shell_lines(text: str) -> list[tuple[int, str]]:
    """The logical lines of the shell code blocks, continuations (`\\` at the end) joined, with their first line's
    number (1-based)."""
    lines: list[tuple[int, str]] = []
    fence: str | None = None
    shell = False
    pending: tuple[int, str] | None = None
    for number, line in enumerate(text.splitlines(), start=1):
        match = FENCE.match(line)
        if fence is None:
            if match:
                fence, shell = match.group(1), match.group(2).lower() in SHELL_FENCES
            continue
        if match and match.group(1) == fence and not match.group(2):
            fence, pending = None, None
            continue
        if not shell:
            continue
        start, head = pending if pending else (number, "")
        body = _without_comment(line)
        if body.rstrip().endswith("\\"):
            pending = (start, head + body.rstrip()[:-1] + " ")
            continue
        pending = None
        lines.append((start, head + body))
    return lines


def _without_comment(line: str) -> str:
    """The line up to its `#` comment (a `#` that starts a word outside quotes)."""
    quote: str | None = None
    for i, char in enumerate(line):
        if quote:
            quote = None if char == quote else quote
        elif char in "'\"":
            quote = char
        elif char == "#" and (i == 0 or line[i - 1].isspace()):
            return line[:i]
    return line


def commands_in(text: str, where: str) -> list[Shown]:
    """Every command of a document: the shell lines of its code blocks, split at shell operators, and its inline
    code spans that start with `mol-env`, `make` or `python`."""
    found: list[Shown] = []
    for number, line in shell_lines(text):
        found += _split(line, f"{where}:{number}")
    prose = _outside_code_blocks(text)
    for number, line in enumerate(prose.splitlines(), start=1):
        for span in INLINE_CODE.findall(line):
            if re.match(r"(mol-env|make|python3?)\s", span.strip()):
                found += _split(span, f"{where}:{number}")
    return found


def _split(line: str, where: str) -> list[Shown]:
    try:
        tokens = shlex.split(line, comments=True)
    except ValueError as exc:
        raise AssertionError(f"{where}: cannot parse {line!r} as a shell command ({exc})") from exc
    commands, current, skip = [], [], False
    for token in [*tokens, ";"]:
        if skip:
            skip = False
        elif token in REDIRECTIONS:
            skip = True
        elif token in SEPARATORS:
            if current:
                commands.append(current)
            current = []
        elif token != "2>&1":
            current.append(token)
    shown = []
    for words in commands:
        while words and ("=" in words[0] and not words[0].startswith("-")):  # `VAR=1 make ...`
            words = words[1:]
        if words:
            shown.append(Shown(tuple(words), where))
    return shown


def _outside_code_blocks(text: str) -> str:
    """The text with the lines of fenced code blocks blanked (line numbers kept)."""
    out, fence = [], None
    for line in text.splitlines():
        match = FENCE.match(line)
        if fence is None and match:
            fence = match.group(1)
            out.append("")
        elif fence is not None:
            if match and match.group(1) == fence and not match.group(2):
                fence = None
            out.append("")
        else:
            out.append(line)
    return "\n".join(out)


# ---- the checks: each returns the problems it found, as lines


@cache
def _cli() -> Any:
    """The click command tree behind `mol-env` (Typer's own copy of click, hence duck-typed below)."""
    return typer.main.get_command(app)


def _is_group(command: Any) -> bool:
    return hasattr(command, "list_commands") and hasattr(command, "get_command")


def resolve_cli(shown: Shown) -> tuple[list[str], list[str]]:
    """The command path of a `mol-env` command (`["bench", "solve"]`) and its problems: an unknown command, or an
    option the command does not have."""
    command, path, problems = _cli(), [], []
    args = list(shown.tokens[1:])
    while _is_group(command) and args and not args[0].startswith("-"):
        name = args.pop(0)
        sub = command.get_command(command.context_class(command), name)
        if sub is None:
            return path, [f"{shown}: no command `mol-env {' '.join([*path, name])}`"]
        path.append(name)
        command = sub
    options = {"--help"} | {opt for p in command.params for opt in (*p.opts, *p.secondary_opts)}
    for arg in args:
        word = arg.lstrip("[").rstrip("]").split("=")[0]
        if word.startswith("--") and word not in options:
            problems.append(f"{shown}: `mol-env {' '.join(path)}` has no option {word}")
    return path, problems


@cache
def _help_exit_code(path: tuple[str, ...]) -> int:
    return run_cli(*path, "--help").returncode


@cache
def make_targets() -> frozenset[str]:
    text = (ROOT / "Makefile").read_text()
    return frozenset(re.findall(r"^([A-Za-z0-9_][\w.-]*)\s*:(?!=)", text, flags=re.M))


def check_command(shown: Shown) -> list[str]:
    """The problems of one shown command; commands of other programs are not checked."""
    program = Path(shown.tokens[0]).name
    if program == "mol-env":
        path, problems = resolve_cli(shown)
        if not problems and _help_exit_code(tuple(path)) != 0:
            problems.append(f"{shown}: `mol-env {' '.join(path)} --help` does not exit 0")
        return problems
    if program == "make":
        targets = [t for t in shown.tokens[1:] if not t.startswith("-") and "=" not in t]
        return [f"{shown}: no Makefile target {t!r}" for t in targets if t not in make_targets()]
    if program in ("python", "python3") and len(shown.tokens) > 1:
        if shown.tokens[1] == "-m" and len(shown.tokens) > 2:
            module = shown.tokens[2]
            return [] if importlib.util.find_spec(module) else [f"{shown}: no module {module}"]
        script = shown.tokens[1]
        if script.endswith(".py") and not (ROOT / script).is_file():
            return [f"{shown}: no file {script}"]
    return []


def slug(heading: str) -> str:
    """GitHub's anchor of a heading: lower case, punctuation dropped, spaces to hyphens."""
    text = re.sub(r"[`*_]|\[([^\]]*)\]\([^)]*\)", r"\1", heading).strip().lower()
    return re.sub(r"[^\w\- ]", "", text).replace(" ", "-")


def anchors(text: str) -> set[str]:
    seen: dict[str, int] = {}
    for line in _outside_code_blocks(text).splitlines():
        match = HEADING.match(line)
        if match:
            base = slug(match.group(2))
            count = seen.get(base, 0)
            seen[base] = count + 1
            seen.setdefault(f"{base}-{count}" if count else base, 1)
    return set(seen)


def check_links(text: str, source: Path) -> list[str]:
    """The broken relative links of a document: a missing file, or an anchor that no heading has."""
    problems = []
    prose = INLINE_CODE.sub("", _outside_code_blocks(text))
    for number, line in enumerate(prose.splitlines(), start=1):
        for target in LINK.findall(line):
            if re.match(r"[a-z][a-z0-9+.-]*:", target):  # https:, mailto:, ...
                continue
            file_part, _, anchor = target.partition("#")
            path = (source.parent / file_part).resolve() if file_part else source
            where = f"{source.name}:{number}: ({target})"
            if not path.exists():
                problems.append(f"{where} no such file")
            elif anchor and path.suffix == ".md" and anchor not in anchors(path.read_text()):
                problems.append(f"{where} no heading with anchor #{anchor}")
    return problems


def check_length(text: str, limit: int = README_MAX_LINES) -> list[str]:
    n = len(text.splitlines())
    return [] if n <= limit else [f"README.md has {n} lines, more than {limit}: move the detail into docs/"]


def all_shown() -> list[Shown]:
    return [s for f in doc_files() for s in commands_in(f.read_text(), str(f.relative_to(ROOT)))]


# ---- the tests


def test_every_command_shown_exists():
    shown = all_shown()
    assert sum(Path(s.tokens[0]).name == "mol-env" for s in shown) >= 20, "the extractor found too few commands"
    problems = [p for s in shown for p in check_command(s)]
    assert problems == [], "\n".join(problems)


def test_every_relative_link_resolves():
    problems = [p for f in doc_files() for p in check_links(f.read_text(), f)]
    assert problems == [], "\n".join(problems)


def test_readme_is_a_front_door():
    text = README.read_text()
    assert check_length(text) == [], check_length(text)
    first_screen = "\n".join(text.splitlines()[:40])
    assert "make demo" in first_screen and "make test" in first_screen


def test_the_first_readme_command_runs_as_a_subprocess():
    first = next(s for s in commands_in(README.read_text(), "README.md") if s.tokens[0] == "mol-env")
    path, problems = resolve_cli(first)
    assert problems == []
    out = subprocess.run(
        [sys.executable, "-m", "eval.cli", *path, "--help"], capture_output=True, text=True, timeout=120, cwd=ROOT
    )
    assert out.returncode == 0, out.stderr
    assert "Usage: mol-env" in out.stdout


FAKE = """\
Some prose with `mol-env tasks` and `mol-env nosuch-inline`, and `make demo`.

```sh
mol-env bench solve --variant II \\
    --trials 5          # a comment that shows mol-env bogus-in-comment
mol-env bench nosuch --trials 3
mol-env solve --task standing --no-such-flag > out.json
mol-env data generate [--workers N] [--bogus-bracket X]
make demo && make nosuch-target
VAR=1 make test
python -m eval.no_such_module
python examples/no_such_script.py
```

```python
gym.make("mol_env/WarmStart-v0")  # mol-env in a python block is not a shell command
```
"""


def test_the_extractor_joins_continuations_and_drops_comments():
    shown = commands_in(FAKE, "fake.md")
    first = next(s for s in shown if s.tokens[:3] == ("mol-env", "bench", "solve"))
    assert first.tokens == ("mol-env", "bench", "solve", "--variant", "II", "--trials", "5")
    assert first.where == "fake.md:4"
    words = {w for s in shown for w in s.tokens}
    assert "bogus-in-comment" not in words and "out.json" not in words  # a comment, a redirection
    assert not any("gym.make" in w for w in words)  # python blocks are not shell
    assert ("make", "test") in {s.tokens for s in shown}  # the variable assignment dropped


def test_the_checker_fails_made_up_commands_options_targets_and_modules():
    problems = [p for s in commands_in(FAKE, "fake.md") for p in check_command(s)]
    text = "\n".join(problems)
    for wrong in (
        "mol-env nosuch-inline",
        "mol-env bench nosuch",
        "no option --no-such-flag",
        "no option --bogus-bracket",
        "no Makefile target 'nosuch-target'",
        "no module eval.no_such_module",
        "no file examples/no_such_script.py",
    ):
        assert wrong in text, (wrong, text)
    assert len(problems) == 7, text  # the real commands of FAKE pass


def test_the_checker_fails_a_help_that_does_not_exit_0(monkeypatch):
    """A command path that resolves but whose --help fails is reported (the in-process run is the judge)."""
    _help_exit_code.cache_clear()
    monkeypatch.setattr(sys.modules[__name__], "run_cli", lambda *args: type("R", (), {"returncode": 1})())
    try:
        assert check_command(Shown(("mol-env", "tasks"), "fake.md:1")) != []
    finally:
        _help_exit_code.cache_clear()


def test_broken_links_and_a_long_readme_are_reported(tmp_path):
    (tmp_path / "there.md").write_text("# A heading, with `code`\n")
    doc = tmp_path / "doc.md"
    text = (
        "[ok](there.md) [ok](there.md#a-heading-with-code) [web](https://example.org/x.md) [self](#title)\n"
        "[gone](missing.md) [bad anchor](there.md#no-such-heading) `[in code](nope.md)`\n"
        "# Title\n"
    )
    doc.write_text(text)
    problems = check_links(text, doc)
    assert len(problems) == 2 and "missing.md" in problems[0] and "#no-such-heading" in problems[1], problems
    assert check_length("x\n" * 250) == []
    assert check_length("x\n" * 251) != []


def recipe_syntax_errors(makefile: Path, target: str) -> list[str]:
    """The lines of `target`'s recipe, and of every prerequisite's (`make -n -B`: printed, not run), that bash
    cannot parse (`bash -n`); e.g. a comma inside `$(call ...)` that splits an argument in two."""
    shown = subprocess.run(
        ["make", "-n", "-B", "-f", str(makefile), target], cwd=makefile.parent, capture_output=True, text=True
    )
    if shown.returncode != 0:
        return [f"make -n {target}: {shown.stderr.strip()}"]
    bad = []
    for line in shown.stdout.splitlines():
        r = subprocess.run(["bash", "-n", "-o", "pipefail", "-c", line], capture_output=True, text=True)
        if r.returncode != 0:
            bad.append(f"{target}: {line[:80]}… ({r.stderr.strip()})")
    return bad


@pytest.mark.parametrize("target", sorted(make_targets() - {".PHONY"}))
def test_every_make_recipe_is_valid_shell(target):
    assert recipe_syntax_errors(ROOT / "Makefile", target) == []


def test_a_comma_split_recipe_is_reported(tmp_path):
    makefile = tmp_path / "Makefile"
    makefile.write_text("say = echo $(1)\nok:\n\t$(call say,'a b')\nbroken:\n\t$(call say,'a,b')\n")
    assert recipe_syntax_errors(makefile, "ok") == []
    assert len(recipe_syntax_errors(makefile, "broken")) == 1
