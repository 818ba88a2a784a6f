"""Strict reading of the project's JSON files (task files, solution files).

Files come from users, so nothing in them is converted on the quiet:

* a file must be UTF-8 text holding one JSON document;
* a number must be a JSON number: a string ("0.8") or a boolean (true) is refused, not converted;
* an array must have exactly the expected shape, every element a JSON number.

Every problem raises the caller's error class (`InvalidTaskError`, `InvalidSolutionError`) with a one-line
message that names the file or the field.
"""

from __future__ import annotations

import json
import math
import os
from pathlib import Path
from typing import Any

from solvers.errors import MolEnvError

SHORT = 60  # characters of an offending value quoted in a message


def short(value: Any) -> str:
    """`repr(value)` on one line, cut to `SHORT` characters."""
    text = repr(value)
    return text if len(text) <= SHORT else text[: SHORT - 1] + "…"


def read_json(path: str | os.PathLike[str], what: str, error: type[MolEnvError]) -> Any:
    """The JSON document in the file `path`; `what` names the file in messages (e.g. "task file")."""
    path = Path(path)
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise error(f"cannot read {what} {path}: {exc.strerror or exc}") from None
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError as exc:
        raise error(
            f"{what} {path} is not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}); give a JSON file"
        ) from None
    return parse_json(text, f"{what} {path}", error)


def parse_json(text: str, what: str, error: type[MolEnvError]) -> Any:
    """The JSON document in `text`; `what` names it in messages."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise error(f"{what} is not valid JSON: {exc}") from None
    except ValueError:  # an integer literal longer than Python's int_max_str_digits
        raise error(f"{what} is not valid JSON here: an integer has too many digits") from None
    except RecursionError:
        raise error(f"{what} is not valid JSON here: arrays or objects are nested too deeply") from None


def is_number(value: Any) -> bool:
    """A JSON number: int or float, and not a boolean."""
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def number(value: Any, what: str, error: type[MolEnvError], finite: bool = True, max_abs: float = math.inf) -> float:
    """`value` as a float; it must be a JSON number (and finite, and |value| <= max_abs, when asked)."""
    if not is_number(value):
        raise error(f"{what} must be a JSON number, got {short(value)}")
    try:
        x = float(value)
    except OverflowError:
        raise error(f"{what} is too large to be a number ({len(str(abs(value)))} digits)") from None
    if finite and not math.isfinite(x):
        raise error(f"{what} is not finite (got {x}); give a finite number")
    if abs(x) > max_abs:
        raise error(f"{what} = {x:g} is out of range: its magnitude must be <= {max_abs:g}")
    return x


def integer(value: Any, what: str, error: type[MolEnvError]) -> int:
    """`value` as an int; it must be a JSON integer (not a float, not a boolean)."""
    if isinstance(value, bool) or not isinstance(value, int):
        raise error(f"{what} must be a JSON integer, got {short(value)}")
    return value


def string(value: Any, what: str, error: type[MolEnvError]) -> str:
    if not isinstance(value, str):
        raise error(f"{what} must be a JSON string, got {short(value)}")
    return value


def shape_text(shape: tuple[int, ...]) -> str:
    """(3,) → "a list of 3 numbers", (2, 3) → "2 rows of 3 numbers"."""
    if len(shape) == 1:
        return f"a list of {shape[0]} numbers"
    return f"{shape[0]} rows of " + shape_text(shape[1:]).removeprefix("a list of ")


def nested(
    value: Any,
    shape: tuple[int, ...],
    what: str,
    error: type[MolEnvError],
    finite: bool = True,
    max_abs: float = math.inf,
) -> list[Any]:
    """`value` checked to be nested JSON lists of exactly `shape`, every element a JSON number (see `number`);
    returned as nested lists of floats."""

    def walk(v: Any, dims: tuple[int, ...], where: str) -> Any:
        if not dims:
            return number(v, where, error, finite=finite, max_abs=max_abs)
        if not isinstance(v, list) or len(v) != dims[0]:
            raise error(f"{what} must be {shape_text(shape)}, got {short(value)}")
        return [walk(x, dims[1:], f"{where}[{i}]") for i, x in enumerate(v)]

    return walk(value, shape, what)


def null_non_finite(value: Any) -> Any:
    """`value` with every NaN or ±inf float (also numpy's) replaced by None, in nested dicts, lists and tuples."""
    if isinstance(value, dict):
        return {k: null_non_finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [null_non_finite(v) for v in value]
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def dumps_strict(value: Any, **kwargs: Any) -> str:
    """Standard JSON (no NaN or Infinity tokens, which other parsers refuse): non-finite numbers become null."""
    return json.dumps(null_non_finite(value), allow_nan=False, **kwargs)
