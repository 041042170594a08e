"""The texts of scenario problems: one line each, naming the file, the field path and what is allowed.

:class:`ScenarioError` carries the lines; :func:`problem_lines` turns a pydantic
``ValidationError`` into them. What a field accepts is read from the model itself
(:mod:`coilpath.scenario.fields`), so a message never disagrees with the check.

Examples
--------
>>> from coilpath.scenario import parse_scenario
>>> try:
...     parse_scenario("[path]\\npitch = true", "s.toml")
... except ScenarioError as e:
...     print(e.problems)
['s.toml: path.pitch: expected a finite number > 0, got true (a boolean)']
"""

from __future__ import annotations

import datetime
import json
import re
import typing
from typing import Any, Literal

import annotated_types as at
from pydantic import BaseModel, ValidationError

from ..errors import CoilpathError
from .fields import resolve

__all__ = ["MAX_PROBLEMS", "ScenarioError", "problem_lines", "quoted_key"]

#: Most problems listed for one file; the rest are counted.
MAX_PROBLEMS = 50


class ScenarioError(CoilpathError):
    """A scenario file cannot be read or does not validate.

    Attributes
    ----------
    problems : list of str
        One line per problem, each naming the file (and line) or the field path.

    Examples
    --------
    >>> str(ScenarioError(["a.toml: path.pitch: bad", "a.toml: turn.radius: bad", "a.toml: x: unknown key"]))
    'a.toml: path.pitch: bad (and 2 more problems)'
    """

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        head = problems[0] if problems else "invalid scenario"
        more = f" (and {len(problems) - 1} more problem{'s' * (len(problems) > 2)})" if len(problems) > 1 else ""
        super().__init__(head + more)


def quoted_key(name: str) -> str:
    """A user's key for a message: quoted, escaped, at most about 60 characters.

    Examples
    --------
    >>> quoted_key("turn.radiu")
    "'turn.radiu'"
    >>> len(quoted_key("k" * 5000))
    53
    """
    return repr(name) if len(name) <= 60 else repr(f"{name[:40]}…{name[-10:]}")


def _num(x: float) -> str:
    if isinstance(x, float) and x.is_integer() and abs(x) < 1e15:
        return str(int(x))  # 1048576, not 1.04858e+06
    return f"{x:.12g}" if isinstance(x, float) else str(x)


def _allowed(meta: list) -> str:
    """The range constraints in words: ``"> 0"``, ``"from 1 to 1000000"``, ``""``."""
    bounds = {
        op: getattr(m, attr)
        for m in meta
        for op, attr, cls in ((">", "gt", at.Gt), (">=", "ge", at.Ge), ("<", "lt", at.Lt), ("<=", "le", at.Le))
        if isinstance(m, cls)
    }
    if ">=" in bounds and "<=" in bounds:
        return f"from {_num(bounds['>='])} to {_num(bounds['<='])}"
    return " and ".join(f"{op} {_num(v)}" for op, v in bounds.items())


def _expected(root: type[BaseModel], loc: tuple) -> str:
    """What the field at ``loc`` accepts, in words, e.g. ``"a finite number > 0"``; ``""`` if unknown."""
    ann, meta = resolve(root, loc)
    if ann is None:
        return ""
    finite = any(getattr(m, "allow_inf_nan", None) is False for m in meta)
    if ann is bool:
        return "true or false"
    if ann is float:
        kind = "a finite number" if finite else "a number"
    elif ann is int:
        kind = "an integer"
    elif ann is str:
        kind = "a string"
    elif typing.get_origin(ann) is Literal:
        return "one of " + ", ".join(json.dumps(a) for a in typing.get_args(ann))
    elif typing.get_origin(ann) is list:
        kind = "a list"
    elif typing.get_origin(ann) is dict or (isinstance(ann, type) and issubclass(ann, BaseModel)):
        kind = "a table"
    else:
        return ""
    rng = _allowed(meta)
    return f"{kind} {rng}" if rng else kind


def _show(value: Any) -> str:
    """A value as it looks in TOML, with its TOML type, briefly."""
    if isinstance(value, bool):
        return f"{str(value).lower()} (a boolean)"
    if isinstance(value, str):
        text = json.dumps(value, ensure_ascii=False)
        return f"{text[:40] + '…' if len(text) > 40 else text} (a string)"
    if isinstance(value, int):
        digits = len(str(abs(value))) if abs(value) < 10**60 else None
        return f"{value} (an integer)" if digits is not None else "an integer of more than 60 digits"
    if isinstance(value, float):
        return f"{value!r} (a float)"
    if isinstance(value, datetime.datetime | datetime.date | datetime.time):
        return f"{value.isoformat()} (a date or time)"
    if isinstance(value, list):
        return f"a list of {len(value)} item{'s' * (len(value) != 1)}"
    if isinstance(value, dict):
        return "a table"
    return type(value).__name__


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
            continue
        if len(part) > 60:  # a key of any length stays a short line
            part = f"{part[:40]}…{part[-10:]}"
        if not re.fullmatch(r"[A-Za-z0-9_-]+", part):
            part = json.dumps(part, ensure_ascii=False)  # a key with dots is quoted, as in TOML
        out += f".{part}" if out else part
    return out or "(top level)"


_TYPE_ERRORS = {
    "float_type",
    "int_type",
    "bool_type",
    "string_type",
    "list_type",
    "dict_type",
    "model_type",
    "finite_number",
    "float_parsing",
    "int_parsing",
    "bool_parsing",
}


def _message(root: type[BaseModel], err: dict) -> str:
    """One pydantic error as text: what is wrong and what is allowed."""
    kind, loc = err["type"], tuple(err["loc"])
    msg = err["msg"].removeprefix("Value error, ")
    if kind == "extra_forbidden":
        parent, _ = resolve(root, loc[:-1])
        if isinstance(parent, type) and issubclass(parent, BaseModel):
            return f"unknown key: allowed {', '.join(parent.model_fields)}"
        return "unknown key"
    if kind == "missing":
        want = _expected(root, loc)
        return f"missing: required{', ' + want if want else ''}"
    if kind in _TYPE_ERRORS:
        want = _expected(root, loc) or msg.removeprefix("Input should be ")
        return f"expected {want}, got {_show(err.get('input'))}"
    if kind == "literal_error":
        return f"{msg}, got {_show(err.get('input'))}"
    return msg


def _tag_free(loc: tuple) -> tuple:
    """``loc`` without the tag pydantic adds for the form of a grid axis (list or range)."""
    if loc[:2] == ("sweep", "grid") and len(loc) > 3 and loc[3] in ("list", "range"):
        return loc[:3] + loc[4:]
    # A route segment's kind (route.segments[3].arc.radius is route.segments[3].radius).
    if loc[:2] == ("route", "segments") and len(loc) > 3 and loc[3] in ("line", "arc", "clothoid", "spiral"):
        return loc[:3] + loc[4:]
    return loc


def problem_lines(error: ValidationError, source: str, root: type[BaseModel]) -> list[str]:
    """Every problem of a failed validation against ``root``, one line each, naming the field path.

    Parameters
    ----------
    error : pydantic.ValidationError
        What ``root.model_validate`` raised.
    source : str
        The file name (or ``"scenario"``) each line starts with.
    root : pydantic model class
        The model that was validated, for what each field accepts.

    Returns
    -------
    list of str
        At most :data:`MAX_PROBLEMS` lines; a last line counts the others.

    Examples
    --------
    >>> from pydantic import ValidationError
    >>> from coilpath.scenario import Scenario
    >>> try:
    ...     Scenario.model_validate({"turn": {"radius": -1, "ratio": 2}})
    ... except ValidationError as e:
    ...     print("\\n".join(problem_lines(e, "s.toml", Scenario)))
    s.toml: turn.radius: Input should be greater than 0
    s.toml: turn.ratio: unknown key: allowed pitch, radius, arc_ratio, entry_radius
    """
    lines = []
    errors = error.errors(include_url=False, include_context=False)
    for err in errors[:MAX_PROBLEMS]:
        lines.append(f"{source}: {_loc(_tag_free(tuple(err['loc'])))}: {_message(root, err)}")
    if len(errors) > MAX_PROBLEMS:
        lines.append(f"{source}: … and {len(errors) - MAX_PROBLEMS} more problems not listed")
    return lines
