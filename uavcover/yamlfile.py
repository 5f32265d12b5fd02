"""YAML files read with line numbers, so that a bad value is one line: `FILE:LINE field: problem`.

ruamel.yaml (round-trip mode) keeps the line of every key and list item; a pydantic
model validates the plain data once, and its error location is walked back through that
tree to the line that holds it. Mission files (`uavcover.mission.load`) and sweep files
(`uavcover.learn.sweep`) read through here, which is why it sits beside `errors.py`,
importable from every layer: it knows no layer, only ruamel.yaml and pydantic.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

from pydantic import BaseModel, ValidationError
from ruamel.yaml import YAML
from ruamel.yaml.comments import CommentedMap, CommentedSeq
from ruamel.yaml.error import MarkedYAMLError
from ruamel.yaml.scalarbool import ScalarBoolean

from uavcover.errors import InputError

Model = TypeVar("Model", bound=BaseModel)


def read_text(path: Path, error: type[InputError], what: str, expected: str) -> str:
    """The UTF-8 text of `path`; `error` of one line if it cannot be read or is not text.

    what: the file's role in the message ("the mission file"); expected: what to give
    instead of a binary file ("a mission.yaml").
    """
    try:
        return path.read_text(encoding="utf-8")
    except OSError as err:
        raise error(f"{path}: cannot read {what} ({err.strerror})") from None
    except UnicodeDecodeError as err:
        raise error(
            f"{path}: not a text file (byte {err.start} is not UTF-8); give {expected}"
        ) from None


class Located:
    """A parsed YAML mapping that can name the file line of any field path in it."""

    def __init__(self, tree: CommentedMap, label: str, error: type[InputError]) -> None:
        self.tree = tree
        self.label = label
        self.error_type = error

    def line(self, loc: tuple[Any, ...]) -> int:
        """1-based line of the deepest node of loc present in the file."""
        node: Any = self.tree
        line = 0
        for part in loc:
            if isinstance(node, CommentedMap) and part in node:
                line = node.lc.key(part)[0]
                node = node[part]
            elif isinstance(node, CommentedSeq) and isinstance(part, int) and part < len(node):
                line = node.lc.item(part)[0]
                node = node[part]
            else:
                if isinstance(node, (CommentedMap, CommentedSeq)) and line == 0:
                    line = node.lc.line
                break
        return line + 1

    def message(self, loc: tuple[Any, ...], problem: str) -> str:
        """`LABEL:LINE field.path: problem`."""
        return f"{self.label}:{self.line(loc)} {field_path(loc)}: {problem}"

    def error(self, loc: tuple[Any, ...], problem: str) -> InputError:
        """The error to raise for `problem` at field path `loc`."""
        return self.error_type(self.message(loc, problem))

    def validate(self, model: type[Model], unknown_key: str) -> Model:
        """The tree validated against `model`; the first problem raised at its line.

        unknown_key: the message for a key the model forbids (names the schema to check).
        """
        try:
            return model.model_validate(plain(self.tree))
        except ValidationError as err:
            first = err.errors(include_url=False)[0]
            raise self.error(tuple(first["loc"]), problem(first, unknown_key)) from None


def parse_mapping(text: str, label: str, error: type[InputError], keys_hint: str) -> Located:
    """Parse YAML text whose top level must be a mapping; `error` at the line if it is not.

    keys_hint: the keys the file should hold, for the message when it is no mapping
    ("name:, area:, ...").
    """
    try:
        tree = YAML().load(text)
    except MarkedYAMLError as err:
        mark = err.problem_mark or err.context_mark
        line = mark.line + 1 if mark is not None else 1
        raise error(f"{label}:{line} {err.problem or 'invalid YAML'}") from None
    except Exception as err:  # ruamel raises several unrelated types for odd input
        raise error(f"{label}:1 invalid YAML ({err})") from None
    if not isinstance(tree, CommentedMap):
        raise error(f"{label}:1 the file must be a mapping of keys ({keys_hint})")
    return Located(tree, label, error)


def field_path(loc: tuple[Any, ...]) -> str:
    """('team', 0, 'id') -> 'team[0].id'."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "(file)"


def problem(err: dict[str, Any], unknown_key: str) -> str:
    """One pydantic error in words a user can act on."""
    kind = err["type"]
    if kind == "missing":
        return "required field is missing"
    if kind == "extra_forbidden":
        return unknown_key
    if kind == "value_error":
        return str(err["msg"]).removeprefix("Value error, ")
    if kind == "string_pattern_mismatch":
        return "use 1-64 letters, digits, '.', '_' or '-'"
    if kind == "too_short":
        return f"must have at least {err['ctx']['min_length']} item(s)"
    if kind == "too_long":
        return f"must have at most {err['ctx']['max_length']} item(s)"
    if kind.endswith("_type") or kind.endswith("_parsing"):
        value = err.get("input")
        return f"{str(err['msg']).replace('Input should be', 'must be')}, got {value!r}"
    return str(err["msg"])


def plain(node: Any) -> Any:
    """ruamel's nodes as plain dicts, lists, str, int, float and bool (keys as text).

    ruamel keeps scalars as subclasses (ScalarFloat, ScalarInt, ...) that remember their
    formatting; a value kept whole (a sweep's settings end up in checkpoints, which
    `torch.load(weights_only=True)` reads) must be the builtin type.
    """
    if isinstance(node, dict):
        return {str(k): plain(v) for k, v in node.items()}
    if isinstance(node, list):
        return [plain(v) for v in node]
    if isinstance(node, (bool, ScalarBoolean)):  # before int: both are ints
        return bool(node)
    for kind in (int, float, str):
        if isinstance(node, kind):
            return kind(node)
    return node
