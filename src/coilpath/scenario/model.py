"""The scenario model: every section and field of a scenario file, with its default and its limits.

The models are pydantic in strict mode: a number field takes a TOML integer or float
(never a boolean or a string), a boolean takes ``true`` or ``false``, every float is
finite. Every field has a default, so ``Scenario()`` is the default scenario (the
paper's 223-agent echelon). The defaults of every study command live here, once.

Examples
--------
>>> sc = Scenario()
>>> sc.path.pitch, sc.turn.pitch, sc.turn.radius, sc.motion.lead_speed
(0.55, 1.7, 4.5, 1.0)
>>> sc.formation.n_bodies
223
"""

from __future__ import annotations

import itertools
import math
import operator
import re
import warnings
from collections.abc import Iterable
from typing import Annotated, Any, Literal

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

from ..formation import Formation, bench_dragon
from .fields import is_leaf_path, is_number_field, resolve
from .geodetic import ExportFormat, GeodeticSpec
from .messages import ScenarioError, problem_lines, quoted_key
from .route import RouteSpec
from .space import SpaceSpec

__all__ = [
    "MAX_BODIES",
    "MAX_BUDGET_GIB",
    "MAX_DEPTH",
    "MAX_SWEEP_POINTS",
    "RENAMED_FIELDS",
    "SWEEP_STUDIES",
    "AgilityStudy",
    "BodyRun",
    "BudgetSpec",
    "EntryRadiusStudy",
    "FirstContactStudy",
    "FormationSpec",
    "GridRange",
    "HeatmapSpec",
    "LimitsSpec",
    "MinPitchStudy",
    "MotionSpec",
    "OutputsSpec",
    "PathSpec",
    "ProbabilityStudy",
    "SafetySpec",
    "Scenario",
    "SpeedProfileStudy",
    "StudiesSpec",
    "SweepSpec",
    "Toggle",
    "TrajectoryStudy",
    "TurnMotionStudy",
    "TurnSpec",
    "UncertaintySpec",
    "default_scenario",
    "validation_problems",
]

#: Deepest nesting of arrays and inline tables, and most parts of one dotted key.
#: Scenarios need 3; tomllib recurses once per level (about 500 exhaust Python's
#: recursion limit) and handles a dotted key in time quadratic in its parts.
MAX_DEPTH = 32

#: Most bodies in a formation (all runs together).
MAX_BODIES = 10_000_000

#: Most points of a sweep grid (the product of the axis lengths).
MAX_SWEEP_POINTS = 1_000_000


PosFloat = Annotated[float, Field(gt=0, allow_inf_nan=False)]
NonNegFloat = Annotated[float, Field(ge=0, allow_inf_nan=False)]
Finite = Annotated[float, Field(allow_inf_nan=False)]


class _Model(BaseModel):
    # strict: `pitch = true` or `pitch = "0.55"` is an error, not 1.0 or 0.55 (an int
    # for a float field is still fine: `pitch = 1`). defer_build: a model's validator is built
    # when it first validates, not at import; the default scenario (default_scenario) never
    # validates, so a study command on it never builds the ~40 schemas (~30 ms of its start-up).
    model_config = ConfigDict(extra="forbid", frozen=True, strict=True, defer_build=True)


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
        """The formation as ``(count, length, width, hole)`` runs, front first, equal neighbours merged.

        Examples
        --------
        >>> spec = FormationSpec(bodies=[BodyRun(length=1.2, width=0.25, hole=0.1)] + 2 * [
        ...     BodyRun(count=19, length=0.9, width=0.25, hole=0.1)])
        >>> spec.runs(), spec.n_bodies
        (((1, 1.2, 0.25, 0.1), (38, 0.9, 0.25, 0.1)), 39)
        >>> FormationSpec().runs()  # the preset: the paper's 223 bodies
        ((1, 3.41, 0.3, 0.275), (222, 2.2, 0.3, 0.275))
        """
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
        """The :class:`~coilpath.formation.Formation` of these runs (the preset when none are given)."""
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
    max_accel: PosFloat | None = Field(None, description="longitudinal acceleration limit of every agent (m/s²)")
    max_lateral_accel: PosFloat | None = Field(None, description="lateral acceleration limit of every agent (m/s²)")
    max_yaw_rate: PosFloat | None = Field(None, description="yaw-rate limit of every body (rad/s)")
    min_turn_radius: PosFloat | None = Field(None, description="smallest radius of curvature the path may have (m)")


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
    probability_bound: Annotated[float, Field(gt=0, lt=1)] = Field(
        0.01, description="p_max: the limit the collision-probability study compares its peak bound with"
    )
    samples: Annotated[int, Field(ge=100, le=10_000_000)] = 20_000
    seed: Annotated[int, Field(ge=0)] = 0


class DesignSpec(_Model):
    """The genetic turn designer (`coilpath design`): its objective, operators and size."""

    objective: Literal["length", "speed", "pareto"] = Field(
        "length", description="minimise the turn length, maximise the admissible lead speed, or both"
    )
    algorithm: Literal["paper", "default"] = Field(
        "paper", description="the paper's GA (roulette wheel, elitism) or pymoo's (GA / NSGA-II)"
    )
    population: Annotated[int, Field(ge=2, le=10_000_000)] = 1000
    generations: Annotated[int, Field(ge=1, le=10_000_000)] = 50
    seed: Annotated[int, Field(ge=0)] = 0


class SafetySpec(_Model):
    margin: NonNegFloat = Field(0.0, description="smallest clearance between bodies that counts as safe (m)")


class _Window(_Model):
    enabled: bool = True
    t_start: Finite = 0.0
    t_end: Finite = 300.0
    dt: PosFloat = 1.0

    @model_validator(mode="after")
    def _ordered(self):
        _require_order(self, "t_end", ">=", "t_start", "s")
        if not math.isfinite(self.t_end - self.t_start):  # e.g. -1e308 … 1e308: no float can hold the length
            raise ValueError(f"the window t_end - t_start = {self.t_end:g} - ({self.t_start:g}) s overflows a float")
        return self


_ORDER = {"<": operator.lt, ">": operator.gt, ">=": operator.ge}


def _require_order(model: BaseModel, first: str, op: str, second: str, unit: str) -> None:
    """Raise the one-line problem ``"<first> must be <op> <second> = …, got …"`` unless the two fields are in order."""
    a, b = getattr(model, first), getattr(model, second)
    if not _ORDER[op](a, b):
        raise ValueError(f"{first} must be {op} {second} = {b:g} {unit}, got {a:g} {unit}")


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
        _require_order(self, "pitch_lo", "<", "pitch_hi", "m")
        return self


class Toggle(_Model):
    enabled: bool = True


class ProbabilityStudy(_Window):
    """The collision-probability bound over a window of the turn's motion or of the spiral trajectory."""

    enabled: bool = False
    window: Literal["turnaround", "trajectory"] = Field(
        "turnaround",
        description="the motion: coil-in, turn and coil-out (t = 0 at the entry), or the spiral; a [route]: its motion",
    )
    t_start: Finite = -100.0
    t_end: Finite = 100.0
    dt: PosFloat = 0.1


class AgilityStudy(_Window):
    """Every agent's peak speed, accelerations and yaw rate over the turnaround window, against ``[limits]``."""

    enabled: bool = False
    t_start: Finite = -100.0
    t_end: Finite = 100.0
    dt: PosFloat = 0.1


class EntryRadiusStudy(_Model):
    """Shorter turns: the S-curve started at entry radii ``R' <= turn.radius``, with their clearance."""

    enabled: bool = False
    # `lambda: []`, not `list`: pydantic asks each factory's signature, and a builtin's costs a
    # tokenize regex compile (~10 ms of every command's start-up); the same empty list per instance.
    radii: list[PosFloat] = Field(
        default_factory=lambda: [], max_length=1000, description="entry radii R' to compare (m), each <= turn.radius"
    )

    @model_validator(mode="after")
    def _some_radii(self) -> EntryRadiusStudy:
        if self.enabled and not self.radii:
            raise ValueError("radii: give at least one entry radius (m) when the study is enabled")
        return self


class SpeedProfileStudy(_Model):
    """The time-optimal lead speed through a window of the turn, under every agent's limits."""

    enabled: bool = False
    s_start: Finite = Field(-100.0, description="window start: lead arc position (m), 0 at the turn's entry")
    s_end: Finite = Field(100.0, description="window end: lead arc position (m)")
    start_speed: NonNegFloat | None = Field(None, description="lead speed at the window's start (m/s); default free")
    end_speed: NonNegFloat | None = Field(None, description="lead speed at the window's end (m/s); default free")
    ds: PosFloat = Field(0.1, description="knot spacing of the profile (m)")
    dt: PosFloat = Field(1.0, description="time step of the agents' motion table (s)")
    method: Literal["passes", "toppra"] = Field("passes", description="the solver (coilpath.topp)")

    @model_validator(mode="after")
    def _ordered(self) -> SpeedProfileStudy:
        _require_order(self, "s_end", ">", "s_start", "m")
        return self


# The sections' defaults are made by model_construct, not validated: every default is valid
# (tests/test_scenario_model.py checks each against its validated twin), and validating one at
# import would build its schema before anything asks for it (see _Model).
class StudiesSpec(_Model):
    trajectory: TrajectoryStudy = Field(default_factory=TrajectoryStudy.model_construct)
    first_contact: FirstContactStudy = Field(default_factory=FirstContactStudy.model_construct)
    min_pitch: MinPitchStudy = Field(default_factory=MinPitchStudy.model_construct)
    turnaround: TurnMotionStudy = Field(default_factory=TurnMotionStudy.model_construct)
    max_speed: Toggle = Field(default_factory=Toggle.model_construct)
    collision_probability: ProbabilityStudy = Field(default_factory=ProbabilityStudy.model_construct)
    entry_radius: EntryRadiusStudy = Field(default_factory=EntryRadiusStudy.model_construct)
    speed_profile: SpeedProfileStudy = Field(default_factory=SpeedProfileStudy.model_construct)
    agility: AgilityStudy = Field(default_factory=AgilityStudy.model_construct)


class OutputsSpec(_Model):
    csv: bool = True
    workbooks: Literal["auto", "always", "never"] = Field(
        "auto", description="contest workbooks: auto = only for the contest geometry"
    )
    figures: bool = True
    figure_formats: list[Literal["png", "svg", "pdf"]] = Field(default_factory=lambda: ["png"], min_length=1)
    animation: bool = False
    viewer: bool = Field(True, description="viewer.html, the interactive page (written with the figures)")
    export: list[ExportFormat] = Field(default_factory=lambda: [], description="export formats (docs/exports.md)")
    export_of: Literal["agents", "handles"] = Field("agents", description="export every agent's centre or every handle")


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
        """The ``num`` values from ``start`` to ``stop``, rounded to 12 decimals.

        Examples
        --------
        >>> GridRange(start=1.2, stop=2.1, num=10).values()[5]  # not 1.7000000000000002
        1.7
        >>> GridRange(start=4.0, stop=5.0, num=1).values()
        [4.0]
        """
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
    grid: dict[str, GridValues] = Field(default_factory=lambda: {})  # not `dict`: see EntryRadiusStudy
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
            if not is_number_field(Scenario, name):
                allowed = "allowed a numeric scenario field such as 'path.pitch'"
                raise ValueError(f"unknown parameter {quoted_key(name)}: {allowed}")
            if isinstance(values, list) and not values:
                raise ValueError(f"empty grid for {quoted_key(name)}: give at least one value")
        if self.heatmap is not None:
            for axis in (self.heatmap.x, self.heatmap.y):
                if axis not in self.grid:
                    names = ", ".join(quoted_key(k) for k in itertools.islice(self.grid, 10)) or "none"
                    raise ValueError(f"heatmap axis {quoted_key(axis)} is not a grid parameter ({names})")
        return self

    @property
    def n_points(self) -> int:
        """Number of grid points (the product of the axis lengths), without listing them."""
        return _n_points(self.grid)

    def axes(self) -> dict[str, list[float]]:
        """Each grid parameter with its list of values, in file order.

        Examples
        --------
        >>> sweep = SweepSpec(grid={"turn.radius": GridRange(start=4, stop=5, num=3), "path.pitch": [0.5, 0.55]})
        >>> sweep.axes(), sweep.n_points
        ({'turn.radius': [4.0, 4.5, 5.0], 'path.pitch': [0.5, 0.55]}, 6)
        """
        return {k: (v.values() if isinstance(v, GridRange) else [float(x) for x in v]) for k, v in self.grid.items()}


_NAME_BAD = re.compile(r"[/\\\x00-\x1f\x7f]")


class Scenario(_Model):
    """A whole scenario. All sections are optional."""

    name: Annotated[str, Field(min_length=1, max_length=100)] = "default"
    description: str = ""
    formation: FormationSpec = Field(default_factory=FormationSpec.model_construct)
    path: PathSpec = Field(default_factory=PathSpec.model_construct)
    motion: MotionSpec = Field(default_factory=MotionSpec.model_construct)
    turn: TurnSpec = Field(default_factory=TurnSpec.model_construct)
    limits: LimitsSpec = Field(default_factory=LimitsSpec.model_construct)
    uncertainty: UncertaintySpec = Field(default_factory=UncertaintySpec.model_construct)
    safety: SafetySpec = Field(default_factory=SafetySpec.model_construct)
    design: DesignSpec = Field(default_factory=DesignSpec.model_construct)
    studies: StudiesSpec = Field(default_factory=StudiesSpec.model_construct)
    outputs: OutputsSpec = Field(default_factory=OutputsSpec.model_construct)
    budget: BudgetSpec = Field(default_factory=BudgetSpec.model_construct)
    sweep: SweepSpec | None = None
    route: RouteSpec | None = None  # [route]: the formation's own path (coilpath.scenario.route)
    space: SpaceSpec | None = None  # [space]: the site's boundary and obstacles (coilpath.scenario.space)
    geodetic: GeodeticSpec | None = None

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

        Examples
        --------
        >>> Scenario().with_values({"uncertainty.samples": 1000.0}).uncertainty.samples
        1000
        >>> Scenario().with_values({"path.clockwise": 0.0})
        Traceback (most recent call last):
            ...
        coilpath.scenario.messages.ScenarioError: scenario: 'path.clockwise': unknown parameter: allowed a numeric ...
        """
        for name in values:
            if not isinstance(name, str) or not is_number_field(Scenario, name):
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
            ann, _ = resolve(Scenario, parts)
            if ann is None or not is_leaf_path(Scenario, parts):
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

    def with_switches_off(self, names: Iterable[str]) -> Scenario:
        """A copy with the boolean fields ``names`` (dotted: ``"outputs.figures"``) set to False, not validated again.

        No check of the scenario model depends on a switch being off (a disabled study is
        never checked; ``path.clockwise = false`` is a valid spiral), so a valid scenario stays
        valid: the study commands turn the other studies and the figures off this way without
        building the validators (about 30 ms of their start-up). ``tests/test_scenario_model.py``
        checks every boolean field of the model against :meth:`with_overrides`.

        Raises :class:`ScenarioError` if a name is not a boolean field of a section present.

        Examples
        --------
        >>> sc = default_scenario().with_switches_off(["studies.min_pitch.enabled", "outputs.figures"])
        >>> sc.studies.min_pitch.enabled, sc.outputs.figures, sc.studies.trajectory.enabled
        (False, False, True)
        >>> sc == default_scenario().with_overrides({"studies.min_pitch.enabled": False, "outputs.figures": False})
        True
        """
        out = self
        for name in names:
            parts = tuple(name.split(".")) if isinstance(name, str) else ()
            ann, _ = resolve(Scenario, parts)
            section = out
            for part in parts[:-1]:  # an optional section left out (no [route]) has no field to turn off
                section = getattr(section, part, None) if section is not None else None
            if ann is not bool or not is_leaf_path(Scenario, parts) or section is None:
                raise ScenarioError([f"scenario: {name!r}: not a boolean field"])
            out = _replaced(out, parts, False)
        return out

    @property
    def theta_lead(self) -> float:
        """The lead's spiral angle at t = 0 (rad)."""
        return 2.0 * math.pi * self.path.start_turns

    def build_formation(self) -> Formation:
        """The formation of ``[formation]``, built (see :meth:`FormationSpec.build`)."""
        return self.formation.build()

    def budget_limits(self) -> dict[str, float | None]:
        """Keyword arguments of :func:`coilpath.budget.limit` from the ``[budget]`` table.

        Returns
        -------
        dict
            ``max_bytes`` (bytes) and ``max_seconds`` (s); ``None`` keeps the default.

        Examples
        --------
        >>> Scenario(budget=BudgetSpec(max_memory_gib=2, max_seconds=60)).budget_limits()
        {'max_bytes': 2147483648.0, 'max_seconds': 60.0}
        """
        gib = self.budget.max_memory_gib
        return {
            "max_bytes": None if gib is None else float(gib) * 2.0**30,
            "max_seconds": None if self.budget.max_seconds is None else float(self.budget.max_seconds),
        }

    def is_contest_geometry(self) -> bool:
        """True when formation and paths are the contest's, so its workbooks make sense.

        Compares the body runs, so a formation is never built for it.

        Examples
        --------
        >>> Scenario().is_contest_geometry(), Scenario(path=PathSpec(pitch=0.5)).is_contest_geometry()
        (True, False)
        """
        contest = default_scenario()
        # Field by field, not model_dump: a dump would build the serialisers (see _Model).
        turn = [k for k in TurnSpec.model_fields if k != "entry_radius"]
        return (
            self.formation.runs() == contest.formation.runs()
            and self.path == contest.path
            and self.motion == contest.motion
            and all(getattr(self.turn, k) == getattr(contest.turn, k) for k in turn)
            and self.turn.entry_radius in (None, contest.turn.radius)
            and self.route is None
        )


def _replaced(model: BaseModel, parts: tuple[str, ...], value: object) -> Any:
    """A copy of ``model`` with the field at the dotted path ``parts`` set to ``value`` (copies, no validation)."""
    head, *rest = parts
    new = value if not rest else _replaced(getattr(model, head), tuple(rest), value)
    return model.model_copy(update={head: new})


def default_scenario() -> Scenario:
    """The default scenario (the paper's 223-agent echelon), equal to ``Scenario()``, built without validating.

    Every default is valid (the tests check ``default_scenario() == Scenario()`` section by
    section), so nothing is validated again and no validator is built: a study command on
    the default scenario never pays for the scenario schemas.

    Examples
    --------
    >>> default_scenario() == Scenario(), default_scenario().formation.n_bodies
    (True, 223)
    """
    return Scenario.model_construct()


def validation_problems(data: dict, source: str = "scenario") -> list[str]:
    """Every problem of a parsed scenario, one line each, naming the field path; ``[]`` if valid.

    At most :data:`coilpath.scenario.messages.MAX_PROBLEMS` are listed; a last line
    counts the others.

    Examples
    --------
    >>> validation_problems({"path": {"pitch": 0.5}})
    []
    >>> validation_problems({"path": {"pich": 0.5}}, "s.toml")
    ['s.toml: path.pich: unknown key: allowed pitch, start_turns, clockwise']
    """
    try:
        Scenario.model_validate(data)
    except ValidationError as e:
        return problem_lines(e, source, Scenario)
    except RecursionError:  # pragma: no cover - parse_scenario bounds the depth first
        return [f"{source}: nested too deeply: allowed at most {MAX_DEPTH} levels"]
    return []
