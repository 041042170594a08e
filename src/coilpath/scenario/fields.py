"""What a field of a scenario model accepts: its annotation and constraints, found by path.

Pure introspection of pydantic model classes, used both for the problem texts
(:mod:`coilpath.scenario.messages`) and for naming fields (the sweep's parameters and
the command line's overrides, :mod:`coilpath.scenario.model`). Every function takes
the root model class, so this module depends on no model.

Examples
--------
>>> from coilpath.scenario import Scenario
>>> resolve(Scenario, ("path", "pitch"))[0]
<class 'float'>
>>> is_number_field(Scenario, "turn.radius"), is_number_field(Scenario, "path.clockwise")
(True, False)
"""

from __future__ import annotations

import types
import typing
from typing import Annotated, Any

from pydantic import BaseModel, Tag
from pydantic.fields import FieldInfo

__all__ = ["is_leaf_path", "is_number_field", "resolve", "tag_of", "unwrap"]


def unwrap(ann: Any, meta: list) -> tuple[Any, list]:
    """Strip ``Annotated`` (collecting its constraints) and ``X | None`` from an annotation.

    Parameters
    ----------
    ann : type or typing form
        An annotation, e.g. ``Annotated[float, Field(gt=0)] | None``.
    meta : list
        Constraints collected so far (``annotated_types`` objects and the like).

    Returns
    -------
    tuple
        The bare annotation and every constraint met on the way.

    Examples
    --------
    >>> from typing import Annotated
    >>> import annotated_types as at
    >>> unwrap(Annotated[float, at.Gt(0)] | None, [])
    (<class 'float'>, [Gt(gt=0)])
    """
    while True:
        origin = typing.get_origin(ann)
        if origin is Annotated:
            base, *extra = typing.get_args(ann)
            for a in extra:
                meta = meta + (list(a.metadata) if isinstance(a, FieldInfo) else [a])
            ann = base
        elif origin in (typing.Union, types.UnionType):
            args = [a for a in typing.get_args(ann) if a is not type(None)]
            if len(args) != 1:
                return ann, meta
            ann = args[0]
        else:
            return ann, meta


def tag_of(ann: Any) -> str | None:
    """The pydantic ``Tag`` of one member of a tagged union, or ``None``.

    Examples
    --------
    >>> from typing import Annotated
    >>> from pydantic import Tag
    >>> tag_of(Annotated[list[float], Tag("list")]), tag_of(float)
    ('list', None)
    """
    if typing.get_origin(ann) is Annotated:
        return next((a.tag for a in typing.get_args(ann)[1:] if isinstance(a, Tag)), None)
    return None


def resolve(root: type[BaseModel], loc: tuple) -> tuple[Any, list]:
    """The annotation and constraints of the field at ``loc`` under ``root``; ``(None, [])`` if none.

    Parameters
    ----------
    root : pydantic model class
        Where the path starts (the whole scenario).
    loc : tuple of str and int
        A pydantic error location: field names, list indices, dict keys and the
        tags of a tagged union (``"list"``, ``"range"``).

    Examples
    --------
    >>> from coilpath.scenario import Scenario
    >>> resolve(Scenario, ("formation", "bodies", 0, "count"))
    (<class 'int'>, [Ge(ge=1), Le(le=1000000)])
    >>> resolve(Scenario, ("path", "nope"))
    (None, [])
    """
    ann: Any = root
    meta: list = []
    for part in loc:
        ann, meta = unwrap(ann, meta)
        origin = typing.get_origin(ann)
        if isinstance(ann, type) and issubclass(ann, BaseModel) and isinstance(part, str):
            fi = ann.model_fields.get(part)
            if fi is None:
                return None, []
            ann, meta = fi.annotation, list(fi.metadata)
        elif origin is list and isinstance(part, int):
            ann, meta = typing.get_args(ann)[0], []
        elif origin is dict and isinstance(part, str):
            ann, meta = typing.get_args(ann)[1], []
        elif part in ("list", "range") and typing.get_origin(ann) in (typing.Union, types.UnionType):
            ann = next((a for a in typing.get_args(ann) if tag_of(a) == part), None)
            meta = []
            if ann is None:
                return None, []
        else:
            return None, []
    return unwrap(ann, meta)


def _section(model: Any, part: str) -> Any:
    """The model class of field ``part`` of ``model``, unwrapped; ``None`` if ``model`` has no such field."""
    fi = model.model_fields.get(part) if isinstance(model, type) and issubclass(model, BaseModel) else None
    return None if fi is None else unwrap(fi.annotation, [])[0]


def is_leaf_path(root: type[BaseModel], parts: tuple[str, ...]) -> bool:
    """Whether ``parts`` walks through sections (models) only, to a field of the last one.

    Examples
    --------
    >>> from coilpath.scenario import Scenario
    >>> is_leaf_path(Scenario, ("sweep", "heatmap", "x")), is_leaf_path(Scenario, ("formation", "bodies", "0"))
    (True, False)
    """
    model: Any = root
    for part in parts[:-1]:
        model = _section(model, part)
        if model is None:
            return False
        if typing.get_origin(model) in (typing.Union, types.UnionType):  # `X | None` sections
            model = next((a for a in typing.get_args(model) if isinstance(a, type) and issubclass(a, BaseModel)), None)
    return isinstance(model, type) and issubclass(model, BaseModel) and bool(parts) and parts[-1] in model.model_fields


def is_number_field(root: type[BaseModel], name: str) -> bool:
    """Whether a dotted name is a numeric leaf field under ``root`` (a sweep parameter).

    Examples
    --------
    >>> from coilpath.scenario import Scenario
    >>> [is_number_field(Scenario, n) for n in ("uncertainty.samples", "turn.entry_radius", "formation.bodies")]
    [True, True, False]
    """
    parts = tuple(name.split("."))
    model: Any = root
    for part in parts[:-1]:  # only sections (models) on the way: no list items or dict keys
        model = _section(model, part)
        if model is None:
            return False
    if not (isinstance(model, type) and issubclass(model, BaseModel)) or parts[-1] not in model.model_fields:
        return False
    ann, _ = resolve(root, parts)
    return ann in (float, int)
