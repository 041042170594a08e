"""Tests for coilpath.scenario.fields: what a field path accepts, and docs/scenarios.md listing exactly the fields."""

import re
import typing
from pathlib import Path

import annotated_types as at
from pydantic import BaseModel

from coilpath.scenario import GridRange, Scenario
from coilpath.scenario.fields import is_leaf_path, is_number_field, resolve, unwrap

DOCS = Path(__file__).resolve().parents[1] / "docs" / "scenarios.md"


def _leaves(model: type[BaseModel], prefix: str = "") -> dict[str, tuple]:
    """Every field of ``model`` that is not a section, by its documented name, with its location."""
    out: dict[str, tuple] = {}
    for name, fi in model.model_fields.items():
        dotted, loc = f"{prefix}{name}", (*_loc(prefix), name)
        ann, _ = unwrap(fi.annotation, [])
        if isinstance(ann, type) and issubclass(ann, BaseModel):
            out |= _leaves(ann, dotted + ".")
            continue
        out[dotted] = loc
        item = typing.get_args(ann)[0] if typing.get_origin(ann) is list else None
        if isinstance(item, type) and issubclass(item, BaseModel):  # a list of tables: its items' fields too
            out |= _leaves(item, dotted + "[i].")
    return out


def _loc(dotted: str) -> tuple:
    """``"formation.bodies[i].count"`` → ``("formation", "bodies", 0, "count")``."""
    loc: list = []
    for part in filter(None, dotted.split(".")):
        name, index = part.removesuffix("[i]"), part.endswith("[i]")
        loc += [name, 0] if index else [name]
    return tuple(loc)


def _documented() -> set[str]:
    """The field names of the table under "## Fields" in docs/scenarios.md, each with its section."""
    names, section = set(), ""
    text = DOCS.read_text(encoding="utf-8").split("\n## Fields\n", 1)[1].split("\n## ", 1)[0]
    for line in text.splitlines():
        cell = line.split("|")[1].strip() if line.startswith("| `") or line.startswith("| **`[") else None
        if cell is None:
            continue
        header = re.fullmatch(r"\*\*`\[([\w.]+)\]`\*\*", cell)
        if header:
            section = header.group(1)
            continue
        for name in re.findall(r"`([^`]+)`", cell):
            name = name.replace('."<field>"', "")  # sweep.grid."<field>": the grid table itself
            full = name if not section or name.startswith(section + ".") else f"{section}.{name}"
            names.add(full)
            ann, _ = resolve(Scenario, _loc(full))
            if isinstance(ann, type) and issubclass(ann, BaseModel):  # a small table in one row: `{x, y, value}`
                names |= set(_leaves(ann, full + "."))
    return names


def test_docs_list_every_field_and_only_fields():
    fields = _leaves(Scenario)
    documented = _documented()
    assert len(fields) > 40
    assert {name for name in documented if resolve(Scenario, _loc(name))[0] is None} == set(), "not a field"
    assert set(fields) - documented == set(), "a field docs/scenarios.md does not describe"


def test_number_fields_are_exactly_the_numeric_leaves():
    numeric = {name for name, loc in _leaves(Scenario).items() if resolve(Scenario, loc)[0] in (float, int)}
    assert {"path.pitch", "turn.entry_radius", "uncertainty.samples", "studies.trajectory.dt"} <= numeric
    for name in _leaves(Scenario):
        assert is_number_field(Scenario, name) is (name in numeric and "[i]" not in name), name
    # Only sections on the way: no list items, no grid keys, no unknown names.
    for name in ("formation.bodies.0.count", "sweep.grid.x", "path.nope", "nope.pitch", "path", ""):
        assert not is_number_field(Scenario, name), name


def test_resolve_follows_list_items_grid_keys_and_the_grid_forms():
    ann, meta = resolve(Scenario, ("studies", "entry_radius", "radii", 3))
    assert ann is float and at.Gt(gt=0) in meta and any(getattr(m, "allow_inf_nan", None) is False for m in meta)
    ann, meta = resolve(Scenario, ("sweep", "grid", "turn.radius", "range", "num"))
    assert ann is int and meta == [at.Ge(ge=1), at.Le(le=100_000)]
    assert resolve(Scenario, ("sweep", "grid", "turn.radius", "range"))[0] is GridRange
    assert resolve(Scenario, ("sweep", "grid", "turn.radius", "list", 0))[0] is float
    assert resolve(Scenario, ("sweep", "grid", "turn.radius", "table")) == (None, [])
    assert resolve(Scenario, ("path", 0)) == (None, [])
    assert resolve(Scenario, ()) == (Scenario, [])


def test_leaf_paths_go_through_sections_only():
    assert is_leaf_path(Scenario, ("sweep", "heatmap", "value"))  # through two optional sections
    assert is_leaf_path(Scenario, ("formation", "bodies"))
    assert not is_leaf_path(Scenario, ("formation", "bodies", "count"))
    assert is_leaf_path(Scenario, ("path",))  # a whole section is a field of the scenario too
    assert not is_leaf_path(Scenario, ("nope",))
    assert not is_leaf_path(Scenario, ("path", "pitch", "x"))
    assert not is_leaf_path(Scenario, ())
