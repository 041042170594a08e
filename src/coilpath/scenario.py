"""Scenario files: a formation, its paths, limits, the studies to run and the outputs wanted.

A scenario is a TOML file validated with pydantic in strict mode: a number field takes
a TOML integer or float (never a boolean or a string), a boolean takes ``true`` or
``false``, every float is finite. Every field has a default, so a file with only a
``name`` is the default scenario (the paper's 223-agent echelon), identical to running
with no file. See docs/scenarios.md for every field.

Reading a file is bounded: at most :data:`MAX_FILE_BYTES` are read (so ``/dev/zero``
is refused at once), nesting and dotted keys are limited before the TOML parser sees
the text (so no input can exhaust the recursion limit or the parser's time), and
every problem is reported as one line naming the file and the field path (or line).
"""

from __future__ import annotations

import datetime
import itertools
import json
import math
import re
import stat
import tomllib
import types
import typing
import warnings
from pathlib import Path
from typing import Annotated, Any, Literal

import annotated_types as at
from pydantic import (
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    Tag,
    ValidationError,
    field_validator,
    model_validator,
)
from pydantic.fields import FieldInfo

from .errors import CoilpathError
from .formation import Formation, bench_dragon

__all__ = [
    "MAX_BODIES",
    "MAX_DEPTH",
    "MAX_FILE_BYTES",
    "MAX_SWEEP_POINTS",
    "Scenario",
    "ScenarioError",
    "load_scenario",
    "parse_scenario",
    "validation_problems",
]

#: Largest scenario file read (bytes). Real scenarios are a few KiB; the cap bounds
#: the parser's time and memory and makes ``validate /dev/zero`` answer at once.
MAX_FILE_BYTES = 1 << 20

#: Deepest nesting of arrays and inline tables, and most parts of one dotted key.
#: Scenarios need 3; tomllib recurses once per level (about 500 exhaust Python's
#: recursion limit) and handles a dotted key in time quadratic in its parts.
MAX_DEPTH = 32

#: Most bodies in a formation (all runs together).
MAX_BODIES = 10_000_000

#: Most points of a sweep grid (the product of the axis lengths).
MAX_SWEEP_POINTS = 1_000_000

#: Most problems listed for one file; the rest are counted.
MAX_PROBLEMS = 50


class ScenarioError(CoilpathError):
    """A scenario file cannot be read or does not validate.

    Attributes
    ----------
    problems : list of str
        One line per problem, each naming the file (and line) or the field path.
    """

    def __init__(self, problems: list[str]) -> None:
        self.problems = problems
        head = problems[0] if problems else "invalid scenario"
        more = f" (and {len(problems) - 1} more problem{'s' * (len(problems) > 2)})" if len(problems) > 1 else ""
        super().__init__(head + more)


PosFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Model(BaseModel):
    # strict: `pitch = true` or `pitch = "0.55"` is an error, not 1.0 or 0.55 (an int
    # for a float field is still fine: `pitch = 1`).
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True)


class BodyRun(_Model):
    """``count`` identical bodies in a row."""

    count: Annotated[int, Field(ge=1, le=1_000_000)] = 1
    length: PosFloat = Field(description="overall length (m)")
    width: PosFloat = Field(description="overall width (m)")
    hole: NonNegFloat = Field(description="distance of each handle from its end of the body (m), < length/2")

    @model_validator(mode="after")
    def _hole_inside(self) -> BodyRun:
        if not self.hole < self.length / 2:
            raise ValueError(f"hole must be < length/2 = {self.length / 2:g} m, got {self.hole:g} m")
        return self


class FormationSpec(_Model):
    """Either a preset or a list of body runs (front first)."""

    preset: Literal["bench-dragon"] | None = None
    bodies: list[BodyRun] | None = Field(default=None, min_length=1)

    @field_validator("bodies")
    @classmethod
    def _not_too_many(cls, v: list[BodyRun] | None) -> list[BodyRun] | None:
        if v is not None:
            n = sum(r.count for r in v)
            if n > MAX_BODIES:
                raise ValueError(f"{n:,} bodies in all; allowed at most {MAX_BODIES:,}")
        return v

    @model_validator(mode="after")
    def _one_source(self) -> FormationSpec:
        if self.preset is not None and self.bodies is not None:
            raise ValueError("give either preset or bodies, not both")
        return self

    @property
    def n_bodies(self) -> int:
        """Number of bodies, counted from the runs without building anything."""
        if self.bodies is None:
            return bench_dragon().n_bodies
        return sum(r.count for r in self.bodies)

    def runs(self) -> tuple[tuple[int, float, float, float], ...]:
        """The formation as ``(count, length, width, hole)`` runs, front first, equal neighbours merged."""
        if self.bodies is None:
            return bench_dragon().runs
        merged: list[list] = []
        for r in self.bodies:
            if merged and merged[-1][1:] == [r.length, r.width, r.hole]:
                merged[-1][0] += r.count
            else:
                merged.append([r.count, r.length, r.width, r.hole])
        return tuple((int(c), float(l_), float(w), float(h)) for c, l_, w, h in merged)

    def build(self) -> Formation:
        if self.bodies is None:
            return bench_dragon()
        # O(number of runs): ten million equal bodies are one run, not ten million objects.
        return Formation.from_runs([(r.count, r.length, r.width, r.hole) for r in self.bodies])


class PathSpec(_Model):
    """The inward spiral of the coiling run."""

    pitch: PosFloat = 0.55
    start_turns: PosFloat = Field(16.0, description="the lead's spiral angle at t = 0, in turns (θ = 2π·turns)")
    clockwise: bool = True


#: Fields that were renamed: old dotted name → new. The old names are still read, with a
#: FutureWarning (``coilpath: warning: …`` on the command line).
RENAMED_FIELDS = {"motion.head_speed": "motion.lead_speed"}


def _renamed(old: str) -> str:
    new = RENAMED_FIELDS[old]
    warnings.warn(f"{old} is the old name of {new}: please rename it", FutureWarning, stacklevel=2)
    return new


class MotionSpec(_Model):
    lead_speed: PosFloat = Field(1.0, description="constant lead speed (m/s)")

    @model_validator(mode="before")
    @classmethod
    def _old_names(cls, data: Any) -> Any:
        if isinstance(data, dict) and "head_speed" in data:
            if "lead_speed" in data:
                raise ValueError("give lead_speed only: head_speed is its old name")
            data = dict(data)
            data[_renamed("motion.head_speed").rsplit(".", 1)[1]] = data.pop("head_speed")
        return data


class TurnSpec(_Model):
    """The turning area and the S-curve turnaround."""

    pitch: PosFloat = Field(1.7, description="pitch of the in- and out-spirals of the turnaround (m)")
    radius: PosFloat = Field(4.5, description="radius of the circular turning area (m)")
    arc_ratio: PosFloat = Field(2.0, description="radius of the first arc over the second")
    entry_radius: PosFloat | None = Field(None, description="where the turn starts (m), <= radius; default radius")

    @model_validator(mode="after")
    def _entry_inside(self) -> TurnSpec:
        if self.entry_radius is not None and self.entry_radius > self.radius:
            raise ValueError(f"entry_radius must be in (0, radius = {self.radius:g}] m, got {self.entry_radius:g} m")
        return self


class LimitsSpec(_Model):
    speed_limit: PosFloat = Field(2.0, description="no handle may exceed this speed (m/s)")


#: Largest ``budget.max_memory_gib`` (1 PiB): keeps the byte count a finite float.
MAX_BUDGET_GIB = float(1 << 20)


class BudgetSpec(_Model):
    """The compute budget of the run (see :mod:`coilpath.budget`); ``None`` keeps its default."""

    max_memory_gib: Annotated[float, Field(gt=0, le=MAX_BUDGET_GIB, allow_inf_nan=False)] | None = Field(
        None, description="peak memory of one study (GiB); default half of this machine's memory"
    )
    max_seconds: PosFloat | None = Field(None, description="estimated run time of one study (s); default 300 s")


class UncertaintySpec(_Model):
    sigma: NonNegFloat = Field(0.0, description="std of the Gaussian position error of every handle (m)")
    probability_bound: Annotated[float, Field(gt=0, lt=1)] = 0.01
    samples: Annotated[int, Field(ge=100, le=10_000_000)] = 20_000
    seed: Annotated[int, Field(ge=0)] = 0


class _Window(_Model):
    enabled: bool = True
    t_start: Finite = 0.0
    t_end: Finite = 300.0
    dt: PosFloat = 1.0

    @model_validator(mode="after")
    def _ordered(self):
        if self.t_end < self.t_start:
            raise ValueError(f"t_end must be >= t_start = {self.t_start:g} s, got {self.t_end:g} s")
        if not math.isfinite(self.t_end - self.t_start):  # e.g. -1e308 … 1e308: no float can hold the length
            raise ValueError(f"the window t_end - t_start = {self.t_end:g} - ({self.t_start:g}) s overflows a float")
        return self


class TrajectoryStudy(_Window):
    pass


class TurnMotionStudy(_Window):
    t_start: Finite = -100.0
    t_end: Finite = 100.0


class FirstContactStudy(_Model):
    enabled: bool = True
    t_max: PosFloat | None = Field(
        None, description="end of the scanned window (s); default: until the lead nears the centre"
    )


class MinPitchStudy(_Model):
    enabled: bool = True
    pitch_lo: PosFloat = 0.3
    pitch_hi: PosFloat = 0.6

    @model_validator(mode="after")
    def _range(self) -> MinPitchStudy:
        if not self.pitch_lo < self.pitch_hi:
            raise ValueError(f"pitch_lo must be < pitch_hi = {self.pitch_hi:g} m, got {self.pitch_lo:g} m")
        return self


class Toggle(_Model):
    enabled: bool = True


class EntryRadiusStudy(_Model):
    """Shorter turns: the S-curve started at entry radii ``R' <= turn.radius``, with their clearance."""

    enabled: bool = False
    radii: list[PosFloat] = Field(
        default_factory=list, max_length=1000, description="entry radii R' to compare (m), each <= turn.radius"
    )

    @model_validator(mode="after")
    def _some_radii(self) -> EntryRadiusStudy:
        if self.enabled and not self.radii:
            raise ValueError("radii: give at least one entry radius (m) when the study is enabled")
        return self


class StudiesSpec(_Model):
    trajectory: TrajectoryStudy = TrajectoryStudy()
    first_contact: FirstContactStudy = FirstContactStudy()
    min_pitch: MinPitchStudy = MinPitchStudy()
    turnaround: TurnMotionStudy = TurnMotionStudy()
    max_speed: Toggle = Toggle()
    collision_probability: Toggle = Toggle(enabled=False)
    entry_radius: EntryRadiusStudy = EntryRadiusStudy()


class OutputsSpec(_Model):
    csv: bool = True
    workbooks: Literal["auto", "always", "never"] = Field(
        "auto", description="contest workbooks: auto = only for the contest geometry"
    )
    figures: bool = True
    figure_formats: list[Literal["png", "svg", "pdf"]] = Field(default_factory=lambda: ["png", "svg"], min_length=1)
    animation: bool = False


class GridRange(_Model):
    """An evenly spaced range: ``num`` values from ``start`` to ``stop`` inclusive."""

    start: Finite
    stop: Finite
    num: Annotated[int, Field(ge=1, le=100_000)]

    @model_validator(mode="after")
    def _finite_step(self) -> GridRange:
        if not math.isfinite(self.stop - self.start):
            raise ValueError(f"stop - start = {self.stop:g} - ({self.start:g}) overflows a float")
        return self

    def values(self) -> list[float]:
        if self.num == 1:
            return [self.start]
        step = (self.stop - self.start) / (self.num - 1)
        # Rounded to 12 decimals so that {start = 1.2, stop = 2.1, num = 10} gives 1.7, not 1.7000000000000002.
        return [round(self.start + i * step, 12) + 0.0 for i in range(self.num)]


SWEEP_STUDIES = ("trajectory", "first_contact", "min_pitch", "turnaround", "max_speed")


def _grid_kind(v: Any) -> str | None:
    if isinstance(v, dict | GridRange):
        return "range"
    if isinstance(v, list | tuple):
        return "list"
    return None  # neither: one error naming both forms, not one per form


GridValues = Annotated[
    Annotated[list[Finite], Tag("list")] | Annotated[GridRange, Tag("range")],
    Discriminator(
        _grid_kind,
        custom_error_type="grid_values",
        custom_error_message="expected a list of numbers or a table {start, stop, num}",
    ),
]


def _key(name: str) -> str:
    """A user's key for a message: quoted, escaped, at most about 60 characters."""
    return repr(name) if len(name) <= 60 else repr(f"{name[:40]}…{name[-10:]}")


def _n_points(grid: dict) -> int:
    return math.prod(v.num if isinstance(v, GridRange) else len(v) for v in grid.values())


class HeatmapSpec(_Model):
    x: str
    y: str
    value: str


class SweepSpec(_Model):
    """A parameter sweep: a grid over dotted scenario fields and the studies to run at each point.

    ``grid`` maps a field path such as ``"turn.radius"`` or ``"path.pitch"`` to a
    list of values or a :class:`GridRange`; the points are the Cartesian product.
    """

    studies: list[Literal["trajectory", "first_contact", "min_pitch", "turnaround", "max_speed"]] = Field(
        default_factory=lambda: ["turnaround", "max_speed"], min_length=1
    )
    grid: dict[str, GridValues] = Field(default_factory=dict)
    heatmap: HeatmapSpec | None = None

    @field_validator("grid")
    @classmethod
    def _not_too_many(cls, v: dict) -> dict:
        n = _n_points(v)
        if n > MAX_SWEEP_POINTS:
            raise ValueError(f"the grid has {n:,} points; allowed at most {MAX_SWEEP_POINTS:,}")
        return v

    @model_validator(mode="before")
    @classmethod
    def _old_names(cls, data: Any) -> Any:
        grid = data.get("grid") if isinstance(data, dict) else None
        if isinstance(grid, dict) and any(k in RENAMED_FIELDS for k in grid):
            data = {**data, "grid": {(_renamed(k) if k in RENAMED_FIELDS else k): v for k, v in grid.items()}}
        return data

    @model_validator(mode="after")
    def _check_grid(self) -> SweepSpec:
        for name, values in self.grid.items():
            if not _is_scenario_number(name):
                allowed = "allowed a numeric scenario field such as 'path.pitch'"
                raise ValueError(f"unknown parameter {_key(name)}: {allowed}")
            if isinstance(values, list) and not values:
                raise ValueError(f"empty grid for {_key(name)}: give at least one value")
        if self.heatmap is not None:
            for axis in (self.heatmap.x, self.heatmap.y):
                if axis not in self.grid:
                    names = ", ".join(_key(k) for k in itertools.islice(self.grid, 10)) or "none"
                    raise ValueError(f"heatmap axis {_key(axis)} is not a grid parameter ({names})")
        return self

    @property
    def n_points(self) -> int:
        """Number of grid points (the product of the axis lengths), without listing them."""
        return _n_points(self.grid)

    def axes(self) -> dict[str, list[float]]:
        """Each grid parameter with its list of values, in file order."""
        return {k: (v.values() if isinstance(v, GridRange) else [float(x) for x in v]) for k, v in self.grid.items()}


_NAME_BAD = re.compile(r"[/\\\x00-\x1f\x7f]")


class Scenario(_Model):
    """A whole scenario. All sections are optional."""

    name: Annotated[str, Field(min_length=1, max_length=100)] = "default"
    description: str = ""
    formation: FormationSpec = FormationSpec()
    path: PathSpec = PathSpec()
    motion: MotionSpec = MotionSpec()
    turn: TurnSpec = TurnSpec()
    limits: LimitsSpec = LimitsSpec()
    uncertainty: UncertaintySpec = UncertaintySpec()
    studies: StudiesSpec = StudiesSpec()
    outputs: OutputsSpec = OutputsSpec()
    budget: BudgetSpec = BudgetSpec()
    sweep: SweepSpec | None = None

    @field_validator("name")
    @classmethod
    def _plain_name(cls, v: str) -> str:
        # The name becomes a folder name (sweep-<name>): no separators, no control characters.
        if _NAME_BAD.search(v):
            raise ValueError("name must not contain '/', '\\' or control characters (it names the sweep folder)")
        return v

    def with_values(self, values: dict[str, float]) -> Scenario:
        """A copy with numeric dotted fields set, e.g. ``{"turn.radius": 4.0}``; validated again.

        The sweep's form of :meth:`with_overrides`: only numeric fields (sweep
        parameters) may be named. An integral float for an integer field (a sweep's
        ``uncertainty.samples = 1000.0``) is taken as that integer.

        Raises :class:`ScenarioError` (listing every problem) if the result is invalid.
        """
        for name in values:
            if not isinstance(name, str) or not _is_scenario_number(name):
                raise ScenarioError([f"scenario: {name!r}: unknown parameter: allowed a numeric scenario field"])
        return self.with_overrides(values)

    def with_overrides(self, values: dict[str, object]) -> Scenario:
        """A copy with dotted fields set to any value, e.g. ``{"studies.min_pitch.enabled": False}``.

        The command line's flags are overrides of scenario fields made this way; the
        copy is validated again as a whole.

        Raises :class:`ScenarioError` (listing every problem, each naming the field)
        if a name is not a field or the result is invalid.

        Examples
        --------
        >>> Scenario().with_overrides({"path.pitch": 0.6, "studies.min_pitch.enabled": False}).path.pitch
        0.6
        """
        data = self.model_dump()
        for name, value in values.items():
            parts = tuple(name.split(".")) if isinstance(name, str) else ()
            ann, _ = _resolve(parts)
            if ann is None or not _is_leaf_path(parts):
                raise ScenarioError([f"scenario: {name!r}: unknown field"])
            if type(value).__module__ == "numpy" and hasattr(value, "item"):
                value = value.item()  # a numpy scalar: strict validation wants Python numbers
            if ann is int and isinstance(value, float) and value.is_integer():
                value = int(value)
            node = data
            *head, last = parts
            for part in head:
                if node.get(part) is None:  # an optional section left out (e.g. no [sweep])
                    node[part] = {}
                node = node[part]
            node[last] = value
        problems = validation_problems(data, "scenario")
        if problems:
            raise ScenarioError(problems)
        return Scenario.model_validate(data)

    @property
    def theta_lead(self) -> float:
        """The lead's spiral angle at t = 0 (rad)."""
        return 2.0 * math.pi * self.path.start_turns

    def build_formation(self) -> Formation:
        return self.formation.build()

    def budget_limits(self) -> dict[str, float | None]:
        """Keyword arguments of :func:`coilpath.budget.limit` from the ``[budget]`` table.

        Returns
        -------
        dict
            ``max_bytes`` (bytes) and ``max_seconds`` (s); ``None`` keeps the default.
        """
        gib = self.budget.max_memory_gib
        return {
            "max_bytes": None if gib is None else float(gib) * 2.0**30,
            "max_seconds": None if self.budget.max_seconds is None else float(self.budget.max_seconds),
        }

    def is_contest_geometry(self) -> bool:
        """True when formation and paths are the contest's, so its workbooks make sense.

        Compares the body runs, so a formation is never built for it.
        """
        contest = Scenario()
        return (
            self.formation.runs() == contest.formation.runs()
            and self.path == contest.path
            and self.motion == contest.motion
            and self.turn.model_dump(exclude={"entry_radius"}) == contest.turn.model_dump(exclude={"entry_radius"})
            and self.turn.entry_radius in (None, contest.turn.radius)
        )


# ----------------------------------------------------------------------------------------------
# Field introspection: what a field path accepts, for messages and sweep parameters.


def _unwrap(ann: Any, meta: list) -> tuple[Any, list]:
    """Strip ``Annotated`` (collecting its constraints) and ``X | None`` from an annotation."""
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


def _resolve(loc: tuple) -> tuple[Any, list]:
    """The annotation and constraints of the field at ``loc`` (a pydantic error location); ``(None, [])``."""
    ann: Any = Scenario
    meta: list = []
    for part in loc:
        ann, meta = _unwrap(ann, meta)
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
            ann = next((a for a in typing.get_args(ann) if _tag_of(a) == part), None)
            meta = []
            if ann is None:
                return None, []
        else:
            return None, []
    return _unwrap(ann, meta)


def _tag_of(ann: Any) -> str | None:
    if typing.get_origin(ann) is Annotated:
        return next((a.tag for a in typing.get_args(ann)[1:] if isinstance(a, Tag)), None)
    return None


def _is_leaf_path(parts: tuple[str, ...]) -> bool:
    """Whether ``parts`` walks through sections (models) only, to a field of the last one."""
    model: Any = Scenario
    for part in parts[:-1]:
        fi = model.model_fields.get(part) if isinstance(model, type) and issubclass(model, BaseModel) else None
        if fi is None:
            return False
        model, _ = _unwrap(fi.annotation, [])
        if typing.get_origin(model) in (typing.Union, types.UnionType):  # `X | None` sections
            model = next((a for a in typing.get_args(model) if isinstance(a, type) and issubclass(a, BaseModel)), None)
    return isinstance(model, type) and issubclass(model, BaseModel) and bool(parts) and parts[-1] in model.model_fields


def _is_scenario_number(name: str) -> bool:
    """Whether a dotted name is a numeric leaf field of :class:`Scenario` (a sweep parameter)."""
    parts = tuple(name.split("."))
    model: Any = Scenario
    for part in parts[:-1]:  # only sections (models) on the way: no list items or dict keys
        fi = model.model_fields.get(part) if isinstance(model, type) and issubclass(model, BaseModel) else None
        if fi is None:
            return False
        model, _ = _unwrap(fi.annotation, [])
    if not (isinstance(model, type) and issubclass(model, BaseModel)) or parts[-1] not in model.model_fields:
        return False
    ann, _ = _resolve(parts)
    return ann in (float, int)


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


def _expected(loc: tuple) -> str:
    """What the field at ``loc`` accepts, in words, e.g. ``"a finite number > 0"``; ``""`` if unknown."""
    ann, meta = _resolve(loc)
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


def _message(err: dict) -> str:
    """One pydantic error as text: what is wrong and what is allowed."""
    kind, loc = err["type"], tuple(err["loc"])
    msg = err["msg"].removeprefix("Value error, ")
    if kind == "extra_forbidden":
        parent, _ = _resolve(loc[:-1])
        if isinstance(parent, type) and issubclass(parent, BaseModel):
            return f"unknown key: allowed {', '.join(parent.model_fields)}"
        return "unknown key"
    if kind == "missing":
        want = _expected(loc)
        return f"missing: required{', ' + want if want else ''}"
    if kind in _TYPE_ERRORS:
        want = _expected(loc) or msg.removeprefix("Input should be ")
        return f"expected {want}, got {_show(err.get('input'))}"
    if kind == "literal_error":
        return f"{msg}, got {_show(err.get('input'))}"
    return msg


def _tag_free(loc: tuple) -> tuple:
    """``loc`` without the tag pydantic adds for the form of a grid axis (list or range)."""
    if loc[:2] == ("sweep", "grid") and len(loc) > 3 and loc[3] in ("list", "range"):
        return loc[:3] + loc[4:]
    return loc


def validation_problems(data: dict, source: str = "scenario") -> list[str]:
    """Every problem of a parsed scenario, one line each, naming the field path; ``[]`` if valid.

    At most :data:`MAX_PROBLEMS` are listed; a last line counts the others.
    """
    try:
        Scenario.model_validate(data)
    except ValidationError as e:
        lines = []
        errors = e.errors(include_url=False, include_context=False)
        for err in errors[:MAX_PROBLEMS]:
            lines.append(f"{source}: {_loc(_tag_free(tuple(err['loc'])))}: {_message(err)}")
        if len(errors) > MAX_PROBLEMS:
            lines.append(f"{source}: … and {len(errors) - MAX_PROBLEMS} more problems not listed")
        return lines
    except RecursionError:  # pragma: no cover - parse_scenario bounds the depth first
        return [f"{source}: nested too deeply: allowed at most {MAX_DEPTH} levels"]
    return []


# ----------------------------------------------------------------------------------------------
# Reading and parsing files.

# What changes the scanner's state outside strings: string openers, comments, brackets,
# separators of key runs, and dots (parts of dotted keys).
_SPECIAL = re.compile(r"\"\"\"|'''|[\"'#\[\]{}=,\n.]")
_BASIC_REST = re.compile(r'(?:[^"\\\n]|\\.)*"')
_ML_BASIC_REST = re.compile(r'(?:[^"\\]|\\.|"(?!""))*""""{0,2}', re.S)


def _structure_problem(text: str) -> str | None:
    """A nesting or dotted-key problem found by a linear scan, before tomllib sees the text.

    Strings and comments are skipped; outside them, the depth of ``[``/``{`` and the
    number of dots in one key (a run between ``=``, ``,``, brackets and line ends)
    must stay within :data:`MAX_DEPTH`. A number or date has at most one dot and is
    always its own run, so valid scenarios never come near the limit.
    """
    depth = dots = 0
    pos = 0
    n = len(text)
    while pos < n:
        m = _SPECIAL.search(text, pos)
        if m is None:
            return None
        tok, pos = m.group(), m.end()
        if tok == '"""':
            r = _ML_BASIC_REST.match(text, pos)
            pos = r.end() if r else n
        elif tok == "'''":
            end = text.find("'''", pos)
            pos = n if end < 0 else end + 3
            while pos < n and text[pos] == "'" and pos - end < 5:
                pos += 1
        elif tok == '"':
            r = _BASIC_REST.match(text, pos)
            pos = r.end() if r else pos
        elif tok == "'":
            end = text.find("'", pos)
            pos = n if end < 0 else end + 1
        elif tok == "#":
            end = text.find("\n", pos)
            pos = n if end < 0 else end
        elif tok in "[{":
            depth, dots = depth + 1, 0
            if depth > MAX_DEPTH:
                line = text.count("\n", 0, pos) + 1
                return f"nested more than {MAX_DEPTH} levels deep (arrays or inline tables) at line {line}"
        elif tok in "]}":
            depth, dots = max(depth - 1, 0), 0
        elif tok == ".":
            dots += 1
            if dots >= MAX_DEPTH:
                line = text.count("\n", 0, pos) + 1
                return f"a dotted key with more than {MAX_DEPTH} parts at line {line}"
        else:  # = , newline
            dots = 0
    return None


def _depth(data: Any) -> int:
    """Nesting depth of parsed data (dicts and lists), without recursion."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        if d > MAX_DEPTH + 1:
            break
        children = node.values() if isinstance(node, dict) else node if isinstance(node, list) else ()
        stack.extend((c, d + 1) for c in children if isinstance(c, dict | list))
    return deepest


def parse_scenario(text: str, source: str = "scenario") -> Scenario:
    """Parse and validate TOML text. Raises :class:`ScenarioError` listing every problem.

    Text longer than :data:`MAX_FILE_BYTES` characters, nesting deeper than
    :data:`MAX_DEPTH` and dotted keys with more parts are refused before parsing.
    """
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError([f"{source}: larger than {MAX_FILE_BYTES >> 20} MiB: not a scenario file"])
    problem = _structure_problem(text)
    if problem is not None:
        raise ScenarioError([f"{source}: {problem}"])
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        if msg.endswith("(at end of document)"):  # the file stops inside a statement: say where it ends
            msg = msg.removesuffix(" (at end of document)")
            line = text.count("\n") + 1 - text.endswith("\n")
            raise ScenarioError(
                [f"{source}: TOML syntax error at the end of the file (line {line}), truncated?: {msg}"]
            ) from None
        raise ScenarioError([f"{source}: TOML syntax error: {msg}"]) from None
    except RecursionError:  # pragma: no cover - _structure_problem bounds the depth first
        raise ScenarioError([f"{source}: nested too deeply: allowed at most {MAX_DEPTH} levels"]) from None
    except ValueError as e:  # tomllib lets int() errors through: more than 4300 digits
        detail = "an integer with too many digits" if "digits" in str(e) else str(e)
        raise ScenarioError([f"{source}: cannot read a value: {detail}"]) from None
    if _depth(data) > MAX_DEPTH + 1:
        raise ScenarioError([f"{source}: nested more than {MAX_DEPTH} levels deep"])
    problems = validation_problems(data, source)
    if problems:
        raise ScenarioError(problems)
    return Scenario.model_validate(data)


def _shown(p: Path) -> str:
    """``p`` for a message on one short line: control characters escaped, a very long path shortened."""
    text = re.sub(r"[\x00-\x1f\x7f]", lambda m: f"\\x{ord(m.group()):02x}", str(p))
    return text if len(text) <= 160 else f"{text[:100]}…{text[-50:]}"


def _read_bounded(p: Path) -> bytes:
    """At most ``MAX_FILE_BYTES + 1`` bytes of ``p``; :class:`ScenarioError` for what is not a readable file."""
    try:
        st = p.stat()
    except OSError as e:
        raise ScenarioError([f"{_shown(p)}: cannot read the scenario file: {e.strerror or e}"]) from None
    except ValueError as e:  # e.g. an embedded NUL character
        raise ScenarioError([f"{_shown(p)}: cannot read the scenario file: {e}"]) from None
    if stat.S_ISDIR(st.st_mode):
        raise ScenarioError([f"{_shown(p)}: is a folder, not a scenario file"])
    if stat.S_ISREG(st.st_mode) and st.st_size > MAX_FILE_BYTES:
        size = f"{st.st_size:,} bytes"
        raise ScenarioError([f"{_shown(p)}: larger than {MAX_FILE_BYTES >> 20} MiB ({size}): not a scenario file"])
    try:
        # Devices and pipes (/dev/zero, <(…)) have no size: read one byte past the cap, never more.
        with p.open("rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise ScenarioError([f"{_shown(p)}: cannot read the scenario file: {e.strerror or e}"]) from None
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError([f"{_shown(p)}: larger than {MAX_FILE_BYTES >> 20} MiB: not a scenario file"])
    return data


def load_scenario(path: Path | str | None) -> Scenario:
    """Load a scenario file; ``None`` gives the default scenario.

    Raises :class:`ScenarioError` for a missing file, a folder, a file larger than
    :data:`MAX_FILE_BYTES`, an empty file, text that is not UTF-8, TOML errors and
    every field that does not validate.
    """
    if path is None:
        return Scenario()
    p = Path(path)
    data = _read_bounded(p)
    source = _shown(p)
    if not data.strip():
        raise ScenarioError(
            [f'{source}: the file is empty: write at least name = "..." (or give no file for the default scenario)']
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        at_ = f"byte 0x{data[e.start]:02x} at offset {e.start} (line {line})"
        raise ScenarioError([f"{source}: not UTF-8 text: {at_} cannot be decoded"]) from None
    return parse_scenario(text.removeprefix("\ufeff"), source)  # a byte-order mark is not TOML
