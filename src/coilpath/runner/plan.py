"""What a run will do, before it does it: scenario fields → study arguments, the planned studies, the pre-flight.

:data:`STUDY_FIELDS` is the one place where scenario fields become study arguments;
:func:`preflight` validates every enabled study's parameters and preconditions and checks
its cost against the budget without computing anything big (``coilpath validate`` stops there).
"""

from __future__ import annotations

import copy

from .. import figures
from ..budget import BudgetError, Cost, require
from ..errors import CoilpathError, InputError
from ..scenario import Scenario
from .route import ROUTE_PATH_STUDIES, ROUTE_STUDY_FIELDS, check_on_route, route_cost, route_of, route_studies

__all__ = [
    "CHUNKED_STUDIES",
    "STUDY_FIELDS",
    "in_scenario_terms",
    "in_window_terms",
    "planned_studies",
    "preflight",
    "probability_motion",
    "run_study",
    "scenario_field",
    "study_arguments",
    "video_studies",
    "window_size",
]

#: The ``[limits]`` fields, each a study parameter of the same name (max_speed, agility).
_VEHICLE_LIMITS = ("speed_limit", "max_accel", "max_lateral_accel", "max_yaw_rate", "min_turn_radius")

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
        **{k: f"limits.{k}" for k in _VEHICLE_LIMITS},
    },
    # Every agent's peaks over the turnaround window at the constant lead speed, against [limits].
    "agility": {
        "pitch": "turn.pitch",
        "turn_radius": "turn.radius",
        "ratio": "turn.arc_ratio",
        "entry_radius": "turn.entry_radius",
        "lead_speed": "motion.lead_speed",
        **{p: f"studies.agility.{p}" for p in ("t_start", "t_end", "dt")},
        **{k: f"limits.{k}" for k in _VEHICLE_LIMITS},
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
        **{k: f"limits.{k}" for k in _VEHICLE_LIMITS},
        "lead_speed": "motion.lead_speed",
        "clearance_margin": "safety.margin",
        "sigma": "uncertainty.sigma",
        "p_max": "uncertainty.probability_bound",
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
    # Over the states of its window's motion (the study's first argument, probability_motion).
    "collision_probability": {
        "sigma": "uncertainty.sigma",
        "margin": "safety.margin",
        "n_samples": "uncertainty.samples",
        "seed": "uncertainty.seed",
        "p_max": "uncertainty.probability_bound",
    },
    **ROUTE_STUDY_FIELDS,  # with [route]: first contact and the maximum lead speed along it (runner.route)
}


#: The studies that take the S-curve as one ``turn`` argument, built from these parameters.
_TURN_STUDIES = ("turn_motion", "max_speed", "entry_radius", "design", "speed_profile", "agility")
_TURN_FIELDS = ("pitch", "turn_radius", "ratio", "entry_radius")
#: The designer's constraints, one ``constraints`` argument (DesignConstraints) built from these.
_CONSTRAINT_FIELDS = (*_VEHICLE_LIMITS, "lead_speed", "clearance_margin", "sigma", "p_max")


def _fields(section) -> dict:
    """A flat section's fields by name: its ``model_dump()`` without building its serialiser (~5 ms each)."""
    return {k: getattr(section, k) for k in type(section).model_fields}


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
        "limits.max_yaw_rate": sc.limits.max_yaw_rate,
        "limits.min_turn_radius": sc.limits.min_turn_radius,
        **{f"studies.agility.{k}": getattr(w.agility, k) for k in ("t_start", "t_end", "dt")},
        **{f"studies.speed_profile.{k}": v for k, v in _fields(w.speed_profile).items() if k != "enabled"},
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
        **{f"design.{k}": v for k, v in _fields(sc.design).items()},
    }
    kwargs = {param: values[field] for param, field in STUDY_FIELDS[name].items()}
    if name in _TURN_STUDIES:
        from ..studies import turnaround_geometry

        kwargs["turn"] = turnaround_geometry(**{p: kwargs.pop(p) for p in _TURN_FIELDS if p in kwargs})
    if name == "design":
        from ..turn.design import DesignConstraints

        kwargs["constraints"] = DesignConstraints(**{p: kwargs.pop(p) for p in _CONSTRAINT_FIELDS})
    if name in ROUTE_PATH_STUDIES and sc.route is not None:
        kwargs.pop("turn", None)  # agility, speed_profile: the route instead of the S-curve
        kwargs["path"] = route_of(sc)  # the lead follows the route (errors name route.*)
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


#: The studies whose work is chunks of time that may run as tasks (``map_fn``, e.g. on a Dask cluster).
CHUNKED_STUDIES = ("first_contact", "min_pitch")


def run_study(sc: Scenario, formation, name: str, state=None, map_fn=None):
    """Run one study with its parameters taken from the scenario; returns the study's result object.

    ``name`` is a key of :data:`STUDY_FIELDS`: ``"trajectory"``, ``"first_contact"``,
    ``"min_pitch"``, ``"turnaround"`` (the S-curve geometry), ``"turn_motion"``,
    ``"max_speed"``, ``"entry_radius"`` or ``"collision_probability"`` (over
    ``state``, a :class:`~coilpath.kinematics.ChainState`: :func:`probability_motion`). Errors
    name the scenario field that caused them (:func:`in_scenario_terms`). ``map_fn`` (e.g. a
    :class:`coilpath.parallel.DaskPool`) runs the time chunks of :data:`CHUNKED_STUDIES` as tasks,
    with the same result; the other studies ignore it.
    """
    from .. import studies

    # Names, not functions: only the study run is imported (coilpath.studies loads each on first use).
    study = {
        "trajectory": "trajectory",
        "first_contact": "first_contact",
        "min_pitch": "min_pitch",
        "turnaround": lambda _formation, **kw: studies.turnaround_geometry(**kw),
        "turn_motion": "turn_motion",
        "max_speed": "max_lead_speed",
        "entry_radius": "entry_radius_study",
        "speed_profile": "speed_profile",
        "agility": "agility",
        "route_contact": "route_contact",
        "route_max_speed": "route_max_speed",
        "collision_probability": lambda _formation, **kw: studies.collision_probability_peak(
            state, _formation, kw.pop("sigma"), **kw
        ),
    }
    if name not in study:
        raise ValueError(f"unknown study {name!r}")
    check_on_route(sc, name)  # the spiral's and the S-curve's studies are not a route's
    fn = getattr(studies, study[name]) if isinstance(study[name], str) else study[name]
    extra = {"map_fn": map_fn} if map_fn is not None and name in CHUNKED_STUDIES else {}
    try:
        return fn(formation, **study_arguments(sc, name), **extra)
    except CoilpathError as e:
        if extra:
            from ..parallel import WorkersLost

            if isinstance(e, WorkersLost):  # the cluster failed, not the study: as it is, for exit status 3
                raise
        raise in_scenario_terms(e, name) from None


def planned_studies(sc: Scenario) -> list[str]:
    """The studies a run of ``sc`` computes, in order (keys of :data:`STUDY_FIELDS`, plus ``"animation"``).

    ``collision_probability`` runs over its own window (:func:`probability_motion`), only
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
    if w.agility.enabled:
        names.append("agility")
    if sc.space is not None:  # after the motions it checks
        names.append("space_clearance")
    if sc.route is not None:  # the route's studies in place of the spiral's and the turn's
        names = route_studies(sc, names)
    if sc.space is not None and sc.space.motion == "auto" and not {"trajectory", "turn_motion"} & {*names}:
        names.remove("space_clearance")  # "the motion this run computes": none (a study command's run)
    return names


def video_studies(sc: Scenario, *, contact_s: float | None = None, pitch: float | None = None) -> list:
    """The studies the videos of ``--animate`` need: ``(result key, scenario study, study, its cost, kwargs)``.

    Each video has :data:`coilpath.figures.VIDEO_FRAMES` samples: the turn over the turnaround
    study's window (at least ±60 s); the approach to first contact (the last
    :data:`coilpath.figures.APPROACH_S` s before ``contact_s``); the coil-in at ``pitch``, the
    minimum pitch, until the lead reaches the turning circle. Before those are known
    (:func:`preflight`) the estimates take the window's end and ``pitch_hi`` (the longest way in).
    """
    from .. import studies
    from ..studies.approach import approach, approach_cost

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
    from .. import studies

    formation = sc.build_formation() if formation is None else formation
    # Names of the cost functions, imported only for the studies planned (see run_study).
    cost_of = {
        "trajectory": "trajectory_cost",
        "first_contact": "first_contact_cost",
        "min_pitch": "min_pitch_cost",
        "turnaround": lambda _formation, **kw: Cost(what="the S-curve geometry"),
        "turn_motion": "turn_motion_cost",
        "max_speed": "max_lead_speed_cost",
        "entry_radius": "entry_radius_study_cost",
        "speed_profile": "speed_profile_cost",
        "agility": "agility_cost",
        "route_contact": "route_contact_cost",
        "route_max_speed": "route_max_speed_cost",
    }
    plan = []
    names = planned_studies(sc)
    for name in names:
        try:
            if name == "collision_probability":
                kw = study_arguments(sc, name)
                motion, _, motion_cost, mkw = probability_motion(sc)
                try:
                    cost = motion_cost(formation, **mkw)
                    require(cost, cost.field)
                except CoilpathError as e:
                    raise in_window_terms(e, motion) from None
                n_times = window_size(sc.studies.collision_probability)
                try:
                    pc = studies.collision_probability_peak_cost(n_times, formation, kw.pop("sigma"), **kw)
                    require(pc, pc.field)
                except CoilpathError as e:
                    raise in_window_terms(e, name) from None
                cost = cost + pc
            elif name == "route":  # the route's geometry, built: its errors before any work
                cost = route_cost(sc, formation)
            elif name == "space_clearance":  # over a motion's states: no study parameters of its own
                from .space import space_cost

                cost = space_cost(sc, formation, names)
            else:
                fn = getattr(studies, cost_of[name]) if isinstance(cost_of[name], str) else cost_of[name]
                cost = fn(formation, **study_arguments(sc, name))
            require(cost, cost.field)
        except CoilpathError as e:
            raise in_scenario_terms(e, name) from None
        plan.append((name, cost))
    if (animate if animate is not None else sc.outputs.animation) and sc.route is None:  # no videos of a route
        cost = figures.video_cost(formation)
        for _, name, _, cost_fn, kw in video_studies(sc):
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
        from ..viewer import viewer_cost

        w = sc.studies
        n = window_size(w.trajectory) * w.trajectory.enabled + window_size(w.turnaround) * w.turnaround.enabled
        cost = viewer_cost(formation, n + 120, approach={"trajectory", "first_contact"} <= shown)
        require(cost, "formation")
        plan.append(("viewer", cost))
    if sc.outputs.export:  # [outputs] export: the trajectory's and the turnaround's motions (coilpath.export)
        from ..export import export_cost

        w, o = sc.studies, sc.outputs
        n = window_size(w.trajectory) * ("trajectory" in names) + window_size(w.turnaround) * ("turn_motion" in names)
        if n == 0:  # (a route has no turnaround)
            raise InputError("outputs.export", "a run with studies.trajectory or studies.turnaround enabled", o.export)
        n_points = formation.n_bodies + (o.export_of == "handles")
        cost = export_cost(n * n_points, o.export, geodetic=sc.geodetic is not None, n_points=n_points)
        require(cost)
        plan.append(("export", cost))
    if plan:
        total = plan[0][1]
        for _, c in plan[1:]:
            total = total + c
        biggest = max(plan, key=lambda nc: nc[1].seconds)
        require(total, scenario_field(biggest[0], biggest[1].field))
    return plan


def probability_motion(sc: Scenario):
    """The motion of the probability study's window: (study name, study, its cost, keyword arguments)."""
    from .. import studies

    w = sc.studies.collision_probability
    # A route has no turnaround: its motion (the trajectory along it) in the window, either way.
    name = "turn_motion" if w.window == "turnaround" and sc.route is None else "trajectory"
    fn, cost = getattr(studies, name), getattr(studies, f"{name}_cost")
    return name, fn, cost, {**study_arguments(sc, name), "t_start": w.t_start, "t_end": w.t_end, "dt": w.dt}


def in_window_terms(err: CoilpathError, name: str) -> CoilpathError:
    """An error of the probability study or its motion, naming ``studies.collision_probability.*`` for its window."""
    if getattr(err, "field", None) in ("t_start", "t_end", "dt", "state"):  # state: too many times
        field = f"studies.collision_probability.{'dt' if err.field == 'state' else err.field}"
        return InputError(field, err.allowed, err.value) if isinstance(err, InputError) else err.with_field(field)
    return in_scenario_terms(err, name)


def window_size(w) -> int:
    """Number of times of a validated study window (the scenario bounds it)."""
    return int((w.t_end - w.t_start) // w.dt) + 1
