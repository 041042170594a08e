"""The one pipeline of every command: scenario → pre-flight → studies → result files.

Interface layer. :func:`preflight` validates every enabled study's parameters and
preconditions and checks its cost against the budget without computing anything
big (``coilpath validate`` stops there); :func:`run_scenario` then runs the studies
through :func:`run_study` and writes their files with the writers of
:mod:`coilpath.io` and the figures of :mod:`coilpath.plot` into a staging folder
that :func:`coilpath.output.staged_output` publishes only when everything succeeded.
The study commands (``coilpath trajectory``, ``contact``, …) are ``run`` with one
study enabled.
"""

from __future__ import annotations

import copy
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cached_property
from pathlib import Path

import numpy as np

from . import figures, io, output
from .budget import BudgetError, Cost, require
from .errors import CoilpathError, InputError
from .scenario import Scenario

__all__ = [
    "STAGES",
    "STUDY_FIELDS",
    "RunReport",
    "in_scenario_terms",
    "planned_studies",
    "preflight",
    "run_default",
    "run_scenario",
    "run_study",
    "scenario_field",
    "study_arguments",
    "write_design",
    "write_sweep",
]

# Published reference numbers (docs/validation.md#validation) shown beside ours for the contest geometry.
REFERENCES = {
    "lead300": "(4.420274, 2.320429)",
    "v1_300": "0.999709 m/s",
    "contact": "412.473838 s, bodies 0–8",
    "contact_xy": "(1.209931, 1.942784)",
    "min_pitch": "0.450337 m",
    "length": "13.621245 m",
    "radii": "3.005418 / 1.502709 m",
    "max_speed": "1.246266 m/s",
    "peak": "1.604793 at handle 3, t ≈ 14.48 s",
}

#: Stages of a run, for progress displays.
STAGES = (
    "trajectory",
    "collision probability",
    "first contact",
    "minimum pitch",
    "turnaround",
    "maximum lead speed",
    "entry radii",
    "speed profile",
    "animation",
    "viewer",
    "figures",
)


@dataclass
class RunReport:
    """What a run produced: the summary dict, the files written and headline rows for the terminal."""

    summary: dict = field(default_factory=dict)
    files: list[str] = field(default_factory=list)
    headlines: list[tuple[str, str, str]] = field(default_factory=list)  # (quantity, value, reference)


#: For each study, its parameters and the scenario field each one comes from. The one
#: place where scenario fields become study arguments (``run``, ``validate`` and
#: ``sweep`` all go through :func:`study_arguments`), and so also the place that turns
#: an error naming a study parameter back into the scenario field that caused it.
STUDY_FIELDS: dict[str, dict[str, str]] = {
    "trajectory": {
        "pitch": "path.pitch",
        "lead_speed": "motion.lead_speed",
        "theta_lead": "path.start_turns",
        "t_start": "studies.trajectory.t_start",
        "t_end": "studies.trajectory.t_end",
        "dt": "studies.trajectory.dt",
        "clockwise": "path.clockwise",
    },
    "first_contact": {
        "pitch": "path.pitch",
        "lead_speed": "motion.lead_speed",
        "theta_lead": "path.start_turns",
        "t_max": "studies.first_contact.t_max",
        "clockwise": "path.clockwise",
        "margin": "safety.margin",
    },
    "min_pitch": {
        "turn_radius": "turn.radius",
        "pitch_lo": "studies.min_pitch.pitch_lo",
        "pitch_hi": "studies.min_pitch.pitch_hi",
        "lead_speed": "motion.lead_speed",
        "theta_lead": "path.start_turns",
        "margin": "safety.margin",
    },
    "turnaround": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
    },
    "turn_motion": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
        "lead_speed": "motion.lead_speed",
        "t_start": "studies.turnaround.t_start",
        "t_end": "studies.turnaround.t_end",
        "dt": "studies.turnaround.dt",
    },
    "max_speed": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
        "speed_limit": "limits.speed_limit",
    },
    "entry_radius": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radii": "studies.entry_radius.radii",
    },
    # The genetic designer (`coilpath design`): the space's S-curve and the constraints.
    "design": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
        "speed_limit": "limits.speed_limit",
        "lead_speed": "motion.lead_speed",
        **{p: f"design.{p}" for p in ("objective", "algorithm", "population", "generations", "seed")},
    },
    "speed_profile": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
        "speed_limit": "limits.speed_limit",
        "max_accel": "limits.max_accel",
        "max_lateral_accel": "limits.max_lateral_accel",
        **{p: f"studies.speed_profile.{p}" for p in ("s_start", "s_end", "start_speed", "end_speed", "ds", "dt")},
        "method": "studies.speed_profile.method",
    },
    # Over the states of its window's motion (the study's first argument, _probability_motion).
    "collision_probability": {
        "sigma": "uncertainty.sigma",
        "margin": "safety.margin",
        "n_samples": "uncertainty.samples",
        "seed": "uncertainty.seed",
        "p_max": "uncertainty.probability_bound",
    },
}


#: The studies that take the S-curve as one ``turn`` argument, built from these parameters.
_TURN_STUDIES = ("turn_motion", "max_speed", "entry_radius", "design", "speed_profile")
_TURN_FIELDS = ("pitch", "turn_radius", "ratio", "entry_radius")
#: The designer's constraints, one ``constraints`` argument (DesignConstraints) built from these.
_CONSTRAINT_FIELDS = ("speed_limit", "lead_speed")


def study_arguments(sc: Scenario, name: str) -> dict:
    """The keyword arguments of study ``name`` (besides the formation), read from the scenario.

    Every key is a parameter listed in :data:`STUDY_FIELDS` for that study, except that
    the studies of the turn get their S-curve as one ``turn`` argument, built here from
    the turn's fields, and the designer its ``constraints`` (a
    :class:`~coilpath.turn.design.DesignConstraints`); their errors name those fields
    (:func:`in_scenario_terms`).
    """
    if name not in STUDY_FIELDS:
        raise ValueError(f"unknown study {name!r}")
    w = sc.studies
    values = {
        "path.pitch": sc.path.pitch,
        "path.start_turns": sc.theta_lead,  # the studies take the angle in rad
        "path.clockwise": sc.path.clockwise,
        "motion.lead_speed": sc.motion.lead_speed,
        "turn.pitch": sc.turn.pitch,
        "turn.radius": sc.turn.radius,
        "turn.arc_ratio": sc.turn.arc_ratio,
        "turn.entry_radius": sc.turn.entry_radius,
        "limits.speed_limit": sc.limits.speed_limit,
        "limits.max_accel": sc.limits.max_accel,
        "limits.max_lateral_accel": sc.limits.max_lateral_accel,
        **{f"studies.speed_profile.{k}": v for k, v in w.speed_profile.model_dump(exclude={"enabled"}).items()},
        "studies.trajectory.t_start": w.trajectory.t_start,
        "studies.trajectory.t_end": w.trajectory.t_end,
        "studies.trajectory.dt": w.trajectory.dt,
        "studies.first_contact.t_max": w.first_contact.t_max,
        "studies.min_pitch.pitch_lo": w.min_pitch.pitch_lo,
        "studies.min_pitch.pitch_hi": w.min_pitch.pitch_hi,
        "studies.turnaround.t_start": w.turnaround.t_start,
        "studies.turnaround.t_end": w.turnaround.t_end,
        "studies.turnaround.dt": w.turnaround.dt,
        "studies.entry_radius.radii": tuple(w.entry_radius.radii),
        "uncertainty.sigma": sc.uncertainty.sigma,
        "uncertainty.samples": sc.uncertainty.samples,
        "uncertainty.seed": sc.uncertainty.seed,
        "uncertainty.probability_bound": sc.uncertainty.probability_bound,
        "safety.margin": sc.safety.margin,
        **{f"design.{k}": v for k, v in sc.design.model_dump().items()},
    }
    kwargs = {param: values[field] for param, field in STUDY_FIELDS[name].items()}
    if name in _TURN_STUDIES:
        from .studies import turnaround_geometry

        kwargs["turn"] = turnaround_geometry(**{p: kwargs.pop(p) for p in _TURN_FIELDS if p in kwargs})
    if name == "design":
        from .turn.design import DesignConstraints

        kwargs["constraints"] = DesignConstraints(**{p: kwargs.pop(p) for p in _CONSTRAINT_FIELDS})
    if name == "max_speed" and not sc.outputs.figures:
        kwargs["n_profile"] = 0  # the speed-ratio profile is only drawn, never printed
    return kwargs


def scenario_field(name: str, param: str) -> str:
    """The scenario field behind parameter ``param`` of study ``name`` (``param`` itself if none)."""
    if param in ("formation", "n_bodies"):
        return "formation.bodies"
    field = STUDY_FIELDS.get(name, {}).get(param)
    if field == "path.start_turns":
        return "path.start_turns (θ = 2π·turns, rad)"
    return field or param


def in_scenario_terms(err: CoilpathError, name: str) -> CoilpathError:
    """``err`` raised by study ``name``, restated to name the scenario field instead of the parameter.

    An :class:`~coilpath.errors.InputError` or :class:`~coilpath.budget.BudgetError`
    whose field is a study parameter gets the scenario path; any other error is
    prefixed with the study's name so that the user knows which part failed.
    """
    field = getattr(err, "field", None)
    if isinstance(err, InputError) and field is not None:
        new = InputError(scenario_field(name, field), err.allowed, err.value)
    elif isinstance(err, BudgetError):
        new = err.with_field(scenario_field(name, err.field))
    else:
        new = copy.copy(err)
        new.args = (f"studies.{name}: {err}",)
    return new


def run_study(sc: Scenario, formation, name: str, state=None):
    """Run one study with its parameters taken from the scenario; returns the study's result object.

    ``name`` is a key of :data:`STUDY_FIELDS`: ``"trajectory"``, ``"first_contact"``,
    ``"min_pitch"``, ``"turnaround"`` (the S-curve geometry), ``"turn_motion"``,
    ``"max_speed"``, ``"entry_radius"`` or ``"collision_probability"`` (over
    ``state``, a :class:`~coilpath.kinematics.ChainState`: :func:`_probability_motion`). Errors
    name the scenario field that caused them (:func:`in_scenario_terms`).
    """
    from . import studies

    study = {
        "trajectory": studies.trajectory,
        "first_contact": studies.first_contact,
        "min_pitch": studies.min_pitch,
        "turnaround": lambda _formation, **kw: studies.turnaround_geometry(**kw),
        "turn_motion": studies.turn_motion,
        "max_speed": studies.max_lead_speed,
        "entry_radius": studies.entry_radius_study,
        "speed_profile": studies.speed_profile,
        "collision_probability": lambda _formation, **kw: studies.collision_probability_peak(
            state, _formation, kw.pop("sigma"), **kw
        ),
    }
    if name not in study:
        raise ValueError(f"unknown study {name!r}")
    try:
        return study[name](formation, **study_arguments(sc, name))
    except CoilpathError as e:
        raise in_scenario_terms(e, name) from None


def planned_studies(sc: Scenario) -> list[str]:
    """The studies a run of ``sc`` computes, in order (keys of :data:`STUDY_FIELDS`, plus ``"animation"``).

    ``collision_probability`` runs over its own window (:func:`_probability_motion`), only
    with ``uncertainty.sigma > 0``; ``turnaround`` is the S-curve geometry
    and the motion through it (``turn_motion``).
    """
    w = sc.studies
    names = []
    if w.trajectory.enabled:
        names.append("trajectory")
    if w.collision_probability.enabled and sc.uncertainty.sigma > 0:
        names.append("collision_probability")
    if w.first_contact.enabled:
        names.append("first_contact")
    if w.min_pitch.enabled:
        names.append("min_pitch")
    if w.turnaround.enabled:
        names += ["turnaround", "turn_motion"]
    if w.max_speed.enabled:
        names.append("max_speed")
    if w.entry_radius.enabled:
        names.append("entry_radius")
    if w.speed_profile.enabled:
        names.append("speed_profile")
    return names


def _video_studies(sc: Scenario, *, contact_s: float | None = None, pitch: float | None = None) -> list:
    """The studies the videos of ``--animate`` need: ``(result key, scenario study, study, its cost, kwargs)``.

    Each video has :data:`coilpath.figures.VIDEO_FRAMES` samples: the turn over the turnaround
    study's window (at least ±60 s); the approach to first contact (the last
    :data:`coilpath.figures.APPROACH_S` s before ``contact_s``); the coil-in at ``pitch``, the
    minimum pitch, until the lead reaches the turning circle. Before those are known
    (:func:`preflight`) the estimates take the window's end and ``pitch_hi`` (the longest way in).
    """
    from . import studies
    from .studies.approach import approach, approach_cost

    n, w = figures.VIDEO_FRAMES, sc.studies
    span = max(abs(w.turnaround.t_start), abs(w.turnaround.t_end), 60.0)
    turn = {**study_arguments(sc, "turn_motion"), "t_start": -span, "t_end": span, "dt": 2 * span / (n - 1)}
    out = [("animation", "turn_motion", studies.turn_motion, studies.turn_motion_cost, turn)]
    if w.first_contact.enabled:
        run = {k: v for k, v in study_arguments(sc, "first_contact").items() if k not in ("t_max", "margin")}
        t_end = figures.APPROACH_S if contact_s is None else contact_s
        kw = {**run, "t_end": t_end, "window": figures.APPROACH_S, "samples": n}
        out.append(("approach", "first_contact", approach, approach_cost, kw))
    if w.min_pitch.enabled:
        p = w.min_pitch.pitch_hi if pitch is None else pitch
        try:
            t_r = studies.time_to_radius(p, sc.theta_lead, sc.turn.radius, sc.motion.lead_speed)
        except CoilpathError as e:
            raise in_scenario_terms(e, "min_pitch") from None
        kw = {**study_arguments(sc, "trajectory"), "pitch": p, "t_start": 0.0, "t_end": t_r, "dt": t_r / (n - 1)}
        out.append(("min_pitch_coil_in", "trajectory", studies.trajectory, studies.trajectory_cost, kw))
    return out


def preflight(sc: Scenario, formation=None, *, animate: bool | None = None) -> list[tuple[str, Cost]]:
    """Every check of a run that needs no computation: parameters, preconditions and costs.

    Each planned study's cost function (``coilpath.studies.*_cost``) validates its
    parameters exactly as the study will and estimates its memory and time; each
    estimate, and their sum, must fit the budget in force (:mod:`coilpath.budget`).
    ``coilpath validate`` runs this and stops; ``coilpath run`` runs it before it
    writes or computes anything.

    Parameters
    ----------
    sc : Scenario
    formation : Formation, optional
        ``sc.build_formation()`` by default (cheap: built from runs of bodies).
    animate : bool, optional
        Include the animation; default ``sc.outputs.animation``.

    Returns
    -------
    list of (str, Cost)
        The planned studies and their estimates, in run order.

    Raises
    ------
    CoilpathError
        Naming the scenario field at fault (:func:`in_scenario_terms`); a
        :class:`~coilpath.budget.BudgetError` when a study will not fit.
    """
    from . import studies

    formation = sc.build_formation() if formation is None else formation
    cost_of = {
        "trajectory": studies.trajectory_cost,
        "first_contact": studies.first_contact_cost,
        "min_pitch": studies.min_pitch_cost,
        "turnaround": lambda _formation, **kw: Cost(what="the S-curve geometry"),
        "turn_motion": studies.turn_motion_cost,
        "max_speed": studies.max_lead_speed_cost,
        "entry_radius": studies.entry_radius_study_cost,
        "speed_profile": studies.speed_profile_cost,
    }
    plan = []
    names = planned_studies(sc)
    for name in names:
        try:
            if name == "collision_probability":
                kw = study_arguments(sc, name)
                motion, _, motion_cost, mkw = _probability_motion(sc)
                try:
                    cost = motion_cost(formation, **mkw)
                    require(cost, cost.field)
                except CoilpathError as e:
                    raise _in_window_terms(e, motion) from None
                n_times = _window_size(sc.studies.collision_probability)
                try:
                    pc = studies.collision_probability_peak_cost(n_times, formation, kw.pop("sigma"), **kw)
                    require(pc, pc.field)
                except CoilpathError as e:
                    raise _in_window_terms(e, name) from None
                cost = cost + pc
            else:
                cost = cost_of[name](formation, **study_arguments(sc, name))
            require(cost, cost.field)
        except CoilpathError as e:
            raise in_scenario_terms(e, name) from None
        plan.append((name, cost))
    if animate if animate is not None else sc.outputs.animation:
        cost = figures.video_cost(formation)
        for _, name, _, cost_fn, kw in _video_studies(sc):
            try:
                cost = cost + cost_fn(formation, **kw)
            except CoilpathError as e:
                raise in_scenario_terms(e, name) from None
        try:
            require(cost, cost.field)
        except CoilpathError as e:
            raise in_scenario_terms(e, "animation") from None
        plan.append(("animation", cost))
    shown = {"trajectory", "first_contact", "turn_motion", "animation"} & {name for name, _ in plan}
    if sc.outputs.viewer and sc.outputs.figures and shown:
        from .viewer import viewer_cost

        w = sc.studies
        n = _window_size(w.trajectory) * w.trajectory.enabled + _window_size(w.turnaround) * w.turnaround.enabled
        cost = viewer_cost(formation, n + 120, approach={"trajectory", "first_contact"} <= shown)
        require(cost, "formation")
        plan.append(("viewer", cost))
    if plan:
        total = plan[0][1]
        for _, c in plan[1:]:
            total = total + c
        biggest = max(plan, key=lambda nc: nc[1].seconds)
        require(total, scenario_field(biggest[0], biggest[1].field))
    return plan


def _window_size(w) -> int:
    """Number of times of a validated study window (the scenario bounds it)."""
    return int((w.t_end - w.t_start) // w.dt) + 1


def run_default(out_dir: Path | str, *, step: Callable[[str], None] | None = None) -> RunReport:
    """Run the default scenario (the paper's 223-agent echelon) into ``out_dir``."""
    return run_scenario(Scenario(), out_dir, step=step)


def _fmt_xy(p) -> str:
    return f"({p[0]:.6f}, {p[1]:.6f})"


@dataclass
class _Run:
    """What the study stages of one run share: the scenario, the staging folder, the report so far."""

    sc: Scenario
    formation: object
    stage: Path
    report: RunReport
    results: dict = field(default_factory=dict)

    # Computed once per run: every stage asks, and the labels of a large formation are many.
    @cached_property
    def names(self) -> list[str]:
        return self.formation.labels()

    @cached_property
    def contest(self) -> bool:
        return self.sc.is_contest_geometry()

    @property
    def books(self) -> bool:
        wb = self.sc.outputs.workbooks
        return wb == "always" or (wb == "auto" and self.contest)

    def ref(self, key: str) -> str:
        """The published reference for the contest geometry, else nothing."""
        return REFERENCES[key] if self.contest else ""

    def study(self, name: str):
        res = run_study(self.sc, self.formation, name, self.results.get("trajectory_state"))
        self.results[name] = res
        return res

    def headline(self, quantity: str, value: str, reference: str = "") -> None:
        self.report.headlines.append((quantity, value, reference))


def _trajectory(r: _Run) -> None:
    traj = r.study("trajectory")
    r.results["trajectory_state"] = traj.state
    r.report.summary["trajectory"] = traj.summary()
    if r.sc.outputs.csv:
        io.write_state_csv(r.stage / "trajectory.csv", traj.state, r.names)
    if r.books:
        io.write_table_workbook(r.stage / "result1.xlsx", traj.state, r.names)
    w = r.sc.studies.trajectory
    default_window = (w.t_start, w.t_end, w.dt) == (0.0, 300.0, 1.0)
    t_end = traj.t[-1]
    r.headline(f"lead (x, y) at {t_end:g} s", _fmt_xy(traj.state.xy[-1, 0]), r.ref("lead300") * default_window)
    r.headline(
        f"speed of handle 1 at {t_end:g} s", f"{traj.state.speed[-1, 1]:.6f} m/s", r.ref("v1_300") * default_window
    )
    if r.sc.outputs.figures:
        r.results["trajectory_path_xy"] = _spiral_xy(traj.path, traj.state.s[-1, 0])


def _spiral_xy(path, s_end: float):
    """A figure's polyline of the spiral ``path``: 60 m before the lead's start to 5 m past ``s_end`` (m)."""
    return path.point(np.linspace(max(path.s_min, -60.0), min(path.s_max, s_end + 5), 2000))


def _probability_motion(sc: Scenario):
    """The motion of the probability study's window: (study name, study, its cost, keyword arguments)."""
    from . import studies

    w = sc.studies.collision_probability
    name = "turn_motion" if w.window == "turnaround" else "trajectory"
    fn, cost = getattr(studies, name), getattr(studies, f"{name}_cost")
    return name, fn, cost, {**study_arguments(sc, name), "t_start": w.t_start, "t_end": w.t_end, "dt": w.dt}


def _in_window_terms(err: CoilpathError, name: str) -> CoilpathError:
    """An error of the probability study or its motion, naming ``studies.collision_probability.*`` for its window."""
    if getattr(err, "field", None) in ("t_start", "t_end", "dt", "state"):  # state: too many times
        field = f"studies.collision_probability.{'dt' if err.field == 'state' else err.field}"
        return InputError(field, err.allowed, err.value) if isinstance(err, InputError) else err.with_field(field)
    return in_scenario_terms(err, name)


def _collision_probability(r: _Run) -> None:
    name, study, _, kw = _probability_motion(r.sc)
    try:
        state = study(r.formation, **kw).state
    except CoilpathError as e:
        raise _in_window_terms(e, name) from None
    peak = run_study(r.sc, r.formation, "collision_probability", state)
    r.results["collision_probability"] = peak
    r.report.summary["collision_probability"] = peak.summary()
    if r.sc.outputs.csv:
        io.write_probability_csv(r.stage / "collision_probability.csv", peak.rows())
    (i, j), (lo, hi) = peak.bodies, peak.mc_ci95
    r.headline(
        f"peak collision probability bound (σ = {peak.sigma_m:g} m)",
        f"{peak.peak_bound:.3e} at t = {peak.at_time_s:g} s, bodies {i}–{j} "
        f"(Monte Carlo {peak.mc_probability:.3e}, 95 % CI {lo:.1e}–{hi:.1e})",
    )


def _first_contact(r: _Run) -> None:
    fc = r.study("first_contact")
    r.report.summary["first_contact"] = fc.summary()
    if fc.found:
        if r.books:
            io.write_snapshot_workbook(r.stage / "result2.xlsx", fc.state, r.names)
        if r.sc.outputs.csv:
            io.write_state_csv(r.stage / "first_contact.csv", fc.state, r.names)
        i, j = fc.bodies
        r.headline(
            f"first contact (pitch {r.sc.path.pitch:g} m)", f"{fc.time_s:.6f} s, bodies {i}–{j}", r.ref("contact")
        )
        r.headline("lead (x, y) at first contact", _fmt_xy(fc.lead_xy_m), r.ref("contact_xy"))
        if r.sc.outputs.figures:  # the full formation at first contact (the paper's Fig. 9) on its spiral
            from .studies import default_spiral_path

            path = default_spiral_path(r.formation, fc.pitch, fc.theta_lead, clockwise=r.sc.path.clockwise)
            r.results["first_contact_path_xy"] = _spiral_xy(path, fc.state.s[0, 0])
    else:
        lo, hi = fc.t_window_s
        r.headline("first contact", f"none in {lo:g}–{hi:g} s")


def _min_pitch(r: _Run) -> None:
    mp = r.study("min_pitch")
    r.report.summary["min_pitch"] = mp.summary()
    r.headline(f"minimum pitch to reach R = {r.sc.turn.radius:g} m", f"{mp.pitch_m:.6f} m", r.ref("min_pitch"))


def _turnaround(r: _Run) -> None:
    geo = r.study("turnaround")
    tm = r.study("turn_motion")
    r.report.summary["turnaround"] = geo.summary()
    if r.sc.outputs.csv:
        io.write_state_csv(r.stage / "turnaround.csv", tm.state, r.names)
    if r.books:
        io.write_table_workbook(r.stage / "result4.xlsx", tm.state, r.names)
    r.headline("turnaround length", f"{geo.length:.6f} m", r.ref("length"))
    r.headline("turnaround arc radii", f"{geo.radii[0]:.6f} / {geo.radii[1]:.6f} m", r.ref("radii"))
    if r.sc.outputs.figures:
        from .turn import turn_polylines

        r.results["turnaround_polylines"] = turn_polylines(geo, 30.0, 30.0)
        r.results["turn_motion_path_xy"] = tm.path.point(np.linspace(tm.path.s_min, tm.path.s_max, 3000))


def _max_speed(r: _Run) -> None:
    ms = r.study("max_speed")
    r.results["max_lead_speed"] = ms
    r.report.summary["max_lead_speed"] = ms.summary()
    r.headline(
        f"maximum lead speed (limit {r.sc.limits.speed_limit:g} m/s)", f"{ms.speed_mps:.6f} m/s", r.ref("max_speed")
    )
    r.headline(
        "peak speed ratio", f"{ms.peak_ratio:.6f} at handle {ms.handle}, t ≈ {ms.at_time_s:.2f} s", r.ref("peak")
    )
    if r.sc.outputs.figures and "turn_motion" in r.results:  # the formation at the peak (the paper's Fig. 5)
        from .studies import turn_motion

        t = ms.at_lead_s_m / r.sc.motion.lead_speed
        kw = {**study_arguments(r.sc, "turn_motion"), "t_start": t, "t_end": t, "dt": 1.0}
        try:
            r.results["turn_peak"] = turn_motion(r.formation, **kw)
        except CoilpathError as e:
            raise in_scenario_terms(e, "turn_motion") from None


def _entry_radius(r: _Run) -> None:
    study = r.study("entry_radius")
    summary = study.summary()
    r.report.summary["entry_radius_study"] = summary
    if r.sc.outputs.csv:
        io.write_rows_csv(r.stage / "entry_radius.csv", summary["rows"])
    for row in study.rows:
        clear = "—" if not np.isfinite(row.min_clearance) else f"{row.min_clearance:.6f} m"
        verdict = "feasible" if row.feasible else "infeasible"
        r.headline(
            f"turn from R' = {row.entry_radius:.6f} m", f"length {row.length:.6f} m, clearance {clear}, {verdict}"
        )
    if study.shortest is not None:
        r.headline(
            "shortest collision-free turn",
            f"R' = {study.shortest.entry_radius:.6f} m, length {study.shortest.length:.6f} m",
        )


def _speed_profile(r: _Run) -> None:
    sp = r.study("speed_profile")
    r.report.summary["speed_profile"] = sp.summary()
    if r.sc.outputs.csv:
        io.write_rows_csv(r.stage / "speed_profile.csv", sp.rows())
        if sp.state is not None:  # every agent along the schedule, in the trajectory's tidy format
            io.write_state_csv(r.stage / "speed_profile_motion.csv", sp.state, r.names)
    const = f"{sp.constant_speed_time_s:.6f} s at the constant {sp.constant_speed_mps:.6f} m/s"
    r.headline("time-optimal traversal", f"{sp.time_s:.6f} s ({const}: {sp.saving_pct:.2f} % less)")
    top = ", ".join(f"{b['constraint']} of handle {b['agent']}" for b in sp.binding_lengths()[:3])
    r.headline("binding limits (longest first)", top)


def _animation_motion(r: _Run) -> None:
    """The motions the videos show (:func:`_video_studies`, after the studies they start from) and their paths."""
    fc, mp = r.results.get("first_contact"), r.results.get("min_pitch")
    contact = fc.time_s if fc is not None and fc.found else None
    for key, name, study, _, kw in _video_studies(r.sc, contact_s=contact, pitch=None if mp is None else mp.pitch_m):
        if key == "approach" and contact is None:
            continue  # no contact: no approach to show
        try:
            res = study(r.formation, **kw)
        except CoilpathError as e:
            raise in_scenario_terms(e, name) from None
        r.results[key] = res
        path = res.path
        whole = key == "animation"  # the turn's path whole; a spiral's around the lead
        r.results[f"{key}_path_xy"] = (
            path.point(np.linspace(path.s_min, path.s_max, 3000)) if whole else _spiral_xy(path, res.state.s[-1, 0])
        )
    traj = r.results.get("trajectory")
    if traj is not None and "trajectory_path_xy" not in r.results:  # the coil-in video's, also without figures
        r.results["trajectory_path_xy"] = _spiral_xy(traj.path, traj.state.s[-1, 0])


def _viewer(r: _Run) -> None:
    """viewer.html: the coil-in to the first contact and the turn, frame by frame (:mod:`coilpath.viewer`)."""
    from . import viewer

    res, sc, f = r.results, r.sc, r.formation
    kw = {"trajectory": res.get("trajectory"), "first_contact": res.get("first_contact"), "title": sc.name}
    turn = res.get("turn_motion", res.get("animation"))
    data = viewer.viewer_data(f, f.labels("en"), **kw, turn=turn, turn_radius=sc.turn.radius)  # the page's language
    viewer.write_viewer(r.stage / viewer.VIEWER_FILE, data)


#: The study stages of a run, in order: (planned study, progress stage, stage function).
_STUDY_STAGES = (
    ("trajectory", "trajectory", _trajectory),
    ("collision_probability", "collision probability", _collision_probability),
    ("first_contact", "first contact", _first_contact),
    ("min_pitch", "minimum pitch", _min_pitch),
    ("turnaround", "turnaround", _turnaround),
    ("max_speed", "maximum lead speed", _max_speed),
    ("entry_radius", "entry radii", _entry_radius),
    ("speed_profile", "speed profile", _speed_profile),
    ("animation", "animation", _animation_motion),
    ("viewer", "viewer", _viewer),
)


def run_scenario(
    scenario: Scenario,
    out_dir: Path | str,
    *,
    step: Callable[[str], None] | None = None,
    animate: bool | None = None,
    command: str = "run",
) -> RunReport:
    """Run every enabled study of ``scenario`` and publish the outputs into ``out_dir``.

    The scenario's ``[budget]`` table is in force where it sets a value (the CLI's
    ``--max-memory`` / ``--max-seconds`` are overrides of that table); elsewhere the
    budget of the caller. :func:`preflight` runs before anything is computed or written.

    Parameters
    ----------
    scenario : Scenario
    out_dir : path or OutputTarget
        Replaced as a whole once every file has been written; untouched on failure.
    step : callable, optional
        Called with the name of each stage before it runs (progress display).
    animate : bool, optional
        Write the animation; default ``scenario.outputs.animation``.
    command : str, default "run"
        The command named in the output folder's manifest.
    """
    from .budget import limit

    step = step or (lambda _msg: None)
    sc = scenario
    animate = sc.outputs.animation if animate is None else animate
    with limit(**sc.budget_limits()):
        formation = sc.build_formation()
        planned = {name for name, _ in preflight(sc, formation, animate=animate)}
        report = RunReport()
        with output.staged_output(out_dir, command=command) as stage:
            r = _Run(sc, formation, stage, report)
            for name, label, stage_fn in _STUDY_STAGES:
                if name in planned:
                    step(label)
                    stage_fn(r)
            if sc.outputs.figures:
                step("figures")
                figures.run_figures(stage, sc, formation, r.results)
            if animate:
                step("animation")
                figures.run_animation(stage, sc, formation, r.results)
            io.write_summary(stage / "summary.json", report.summary)
            report.files = sorted(str(p.relative_to(stage)) for p in stage.rglob("*") if p.is_file())
    return report


def write_sweep(out_dir: Path | str, sc: Scenario, res) -> None:
    """Publish a sweep result: ``sweep.csv`` (and ``sweep.parquet`` with pyarrow) and its heat map.

    Parameters
    ----------
    out_dir : path or OutputTarget
        Replaced as a whole once every file has been written; untouched on failure.
    sc : Scenario
        The swept scenario (its ``[sweep]`` table and figure formats).
    res : SweepResult
        Of :func:`coilpath.sweep.run_sweep`, complete or with lost points marked.
    """
    import importlib.util

    with output.staged_output(out_dir, command="sweep") as stage:
        res.to_csv(stage / "sweep.csv")
        if importlib.util.find_spec("pyarrow") is not None:  # Parquet is an optional extra
            res.to_parquet(stage / "sweep.parquet")
        figures.sweep_figures(stage, sc, res)


def write_design(out_dir: Path | str, sc: Scenario, formation, res) -> None:
    """Publish a design result: ``design.json`` and its figures, through the same writer as a run.

    Parameters
    ----------
    out_dir : path or OutputTarget
        Replaced as a whole once every file has been written; untouched on failure.
    sc : Scenario
        For the figure formats.
    formation : Formation
    res : DesignResult
        Of :func:`coilpath.turn.design.design_turnaround`.
    """
    with output.staged_output(out_dir, command="design") as stage:
        io.write_summary(stage / "design.json", {"design": res.summary()})
        figures.design_figures(stage, sc, formation, res)
