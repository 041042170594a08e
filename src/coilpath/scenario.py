"""Scenario files: a formation, its paths, limits, the studies to run and the outputs wanted.

A scenario is a TOML file validated with pydantic. Every field has a default, so an
empty file is the default scenario (the paper's 223-agent echelon), identical to
running with no file. See docs/scenarios.md for every field.
"""

from __future__ import annotations

import math
import tomllib
from pathlib import Path
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from .errors import CoilpathError
from .formation import Body, Formation, bench_dragon

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario", "validation_problems"]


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
    model_config = ConfigDict(extra="forbid", frozen=True)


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

    @model_validator(mode="after")
    def _one_source(self) -> FormationSpec:
        if self.preset is not None and self.bodies is not None:
            raise ValueError("give either preset or bodies, not both")
        return self

    def build(self) -> Formation:
        if self.bodies is None:
            return bench_dragon()
        return Formation([Body(r.length, r.width, r.hole) for r in self.bodies for _ in range(r.count)])


class PathSpec(_Model):
    """The inward spiral of the coiling run."""

    pitch: PosFloat = 0.55
    start_turns: PosFloat = Field(16.0, description="the lead's spiral angle at t = 0, in turns (θ = 2π·turns)")
    clockwise: bool = True


class MotionSpec(_Model):
    head_speed: PosFloat = Field(1.0, description="constant lead speed (m/s)")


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


class StudiesSpec(_Model):
    trajectory: TrajectoryStudy = TrajectoryStudy()
    first_contact: FirstContactStudy = FirstContactStudy()
    min_pitch: MinPitchStudy = MinPitchStudy()
    turnaround: TurnMotionStudy = TurnMotionStudy()
    max_speed: Toggle = Toggle()
    collision_probability: Toggle = Toggle(enabled=False)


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

    def values(self) -> list[float]:
        if self.num == 1:
            return [self.start]
        step = (self.stop - self.start) / (self.num - 1)
        # Rounded to 12 decimals so that {start = 1.2, stop = 2.1, num = 10} gives 1.7, not 1.7000000000000002.
        return [round(self.start + i * step, 12) + 0.0 for i in range(self.num)]


SWEEP_STUDIES = ("trajectory", "first_contact", "min_pitch", "turnaround", "max_speed")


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
    grid: dict[str, list[Finite] | GridRange] = Field(default_factory=dict)
    heatmap: HeatmapSpec | None = None

    @model_validator(mode="after")
    def _check_grid(self) -> SweepSpec:
        for name, values in self.grid.items():
            if not _is_scenario_number(name):
                raise ValueError(f"unknown parameter {name!r}: allowed a numeric scenario field such as 'path.pitch'")
            if isinstance(values, list) and not values:
                raise ValueError(f"empty grid for {name!r}: give at least one value")
        if self.heatmap is not None:
            for axis in (self.heatmap.x, self.heatmap.y):
                if axis not in self.grid:
                    names = ", ".join(self.grid) or "none"
                    raise ValueError(f"heatmap axis {axis!r} is not a grid parameter ({names})")
        return self

    def axes(self) -> dict[str, list[float]]:
        """Each grid parameter with its list of values, in file order."""
        return {k: (v.values() if isinstance(v, GridRange) else [float(x) for x in v]) for k, v in self.grid.items()}


class Scenario(_Model):
    """A whole scenario. All sections are optional."""

    name: str = "default"
    description: str = ""
    formation: FormationSpec = FormationSpec()
    path: PathSpec = PathSpec()
    motion: MotionSpec = MotionSpec()
    turn: TurnSpec = TurnSpec()
    limits: LimitsSpec = LimitsSpec()
    uncertainty: UncertaintySpec = UncertaintySpec()
    studies: StudiesSpec = StudiesSpec()
    outputs: OutputsSpec = OutputsSpec()
    sweep: SweepSpec | None = None

    def with_values(self, values: dict[str, float]) -> Scenario:
        """A copy with dotted fields set, e.g. ``{"turn.radius": 4.0}``; validated again.

        Raises :class:`ScenarioError` (listing every problem) if the result is invalid.
        """
        data = self.model_dump()
        for name, value in values.items():
            node = data
            *head, last = name.split(".")
            for part in head:
                node = node[part]
            node[last] = value
        problems = validation_problems(data, "scenario")
        if problems:
            raise ScenarioError(problems)
        return Scenario.model_validate(data)

    @property
    def theta_head(self) -> float:
        """The lead's spiral angle at t = 0 (rad)."""
        return 2.0 * math.pi * self.path.start_turns

    def build_formation(self) -> Formation:
        return self.formation.build()

    def is_contest_geometry(self) -> bool:
        """True when formation and paths are the contest's, so its workbooks make sense."""
        contest = Scenario()
        return (
            self.build_formation() == bench_dragon()
            and self.path == contest.path
            and self.motion == contest.motion
            and self.turn.model_dump(exclude={"entry_radius"}) == contest.turn.model_dump(exclude={"entry_radius"})
            and self.turn.entry_radius in (None, contest.turn.radius)
        )


def _is_scenario_number(name: str) -> bool:
    """Whether a dotted name is a numeric leaf field of :class:`Scenario` (a sweep parameter)."""
    model: type[BaseModel] = Scenario
    parts = name.split(".")
    for i, part in enumerate(parts):
        field = model.model_fields.get(part)
        if field is None:
            return False
        ann = field.annotation
        if i == len(parts) - 1:
            args = getattr(ann, "__args__", ()) or (ann,)
            metadata_types = [getattr(a, "__origin__", a) for a in args]
            return any(a in (float, int) for a in metadata_types) and ann is not bool
        sub = ann if isinstance(ann, type) and issubclass(ann, BaseModel) else None
        if sub is None:
            return False
        model = sub
    return False


def _loc(loc: tuple) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "(top level)"


def validation_problems(data: dict, source: str = "scenario") -> list[str]:
    """Every problem of a parsed scenario, one line each, naming the field path; ``[]`` if valid."""
    try:
        Scenario.model_validate(data)
    except ValidationError as e:
        lines = []
        for err in e.errors(include_url=False):
            msg = err["msg"].removeprefix("Value error, ")
            if err["type"] == "extra_forbidden":
                msg = "unknown key"
            lines.append(f"{source}: {_loc(err['loc'])}: {msg}")
        return lines
    return []


def parse_scenario(text: str, source: str = "scenario") -> Scenario:
    """Parse and validate TOML text. Raises :class:`ScenarioError` listing every problem."""
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        if msg.endswith("(at end of document)"):  # say which line that is
            msg = msg.replace("(at end of document)", f"(at end of document, line {text.count(chr(10)) + 1})")
        raise ScenarioError([f"{source}: TOML syntax error: {msg}"]) from None
    problems = validation_problems(data, source)
    if problems:
        raise ScenarioError(problems)
    return Scenario.model_validate(data)


def load_scenario(path: Path | str | None) -> Scenario:
    """Load a scenario file; ``None`` gives the default scenario."""
    if path is None:
        return Scenario()
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as e:
        raise ScenarioError([f"{p}: cannot read the scenario file: {e.strerror or e}"]) from None
    except UnicodeDecodeError:
        raise ScenarioError([f"{p}: not a UTF-8 text file"]) from None
    return parse_scenario(text, str(p))
