"""Benchmarks: each study in-process (median of repeats after a warm-up) and the CLI wall time.

Usage::

    python benchmarks/run.py            # all entries
    python benchmarks/run.py -k contact # entries whose name contains "contact"
    python benchmarks/run.py --repeats 7 --no-cli
    python benchmarks/run.py --large    # large formations only (224, 1,000, 10,000, 100,000 bodies)
    python benchmarks/run.py --large -k 1,000
    python benchmarks/run.py --cli-only --cli-repeats 7   # whole-process command times only
    python benchmarks/run.py --design 1000 50              # the whole `coilpath design` command

Prints a Markdown table (median, min, target) and the machine it ran on, for
docs/performance.md. Timings are wall-clock ``time.perf_counter`` around one call.

The CLI table (:data:`CLI_ENTRIES`) times each command as a user runs it: a fresh
``python -m coilpath`` process each time, start-up, imports, work and files included, after
one untimed warm-up run of every command (disk cache, numba's cache); the commands take
turns, round after round, so a burst of load on a shared machine spreads over all of them.
Both the in-process and the CLI tables import this checkout's ``src/`` (not another
installed copy). The load average is printed with the machine: the figures of a loaded
machine are not a quiet one's.

``--large`` runs each entry of :func:`_large_entries` once, in a fresh subprocess
(so its peak resident memory, ``ru_maxrss``, is that run's own): kinematics and
exact collision (:func:`coilpath.collision.clearance_chunked`) of a uniform
formation on an inward spiral, then the scaling exponent between the 1,000- and
10,000-body runs.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

# This checkout's package, in process and in the timed subprocesses (PYTHONPATH), whatever else is installed.
SRC = os.path.join(os.path.dirname(os.path.dirname(os.path.abspath(__file__))), "src")
sys.path.insert(0, SRC)


@dataclass
class Entry:
    name: str
    fn: Callable[[], object]
    target_s: float | None
    repeats: int | None = None


def _entries() -> list[Entry]:
    from coilpath import studies

    out = [Entry("trajectory table 301 t × 224 handles (positions + speeds)", lambda: studies.trajectory(), 0.040)]
    # Later studies register here when they exist.
    for name, attr, target, repeats in (
        ("first contact (pitch 0.55 m)", "first_contact", 0.2, None),
        ("minimum pitch to reach R = 4.5 m", "min_pitch", 3.0, 5),
        ("turn table −100…100 s × 224 handles", "turn_motion", 0.060, None),
        ("maximum lead speed through the turn", "max_lead_speed", 1.0, None),
        ("time-optimal lead speed, contest window −100…100 m × 224 handles", "speed_profile", 2.0, 5),
    ):
        fn = getattr(studies, attr, None)
        if fn is not None:
            out.append(Entry(name, fn, target, repeats))
    out += _probability_entries()
    out += _space_entries()
    out += _export_entries()
    out += _agility_entries()
    out += _route_entries()
    return out


def _route_waypoints(n: int = 20, leg: float = 40.0) -> list[list[float]]:
    """``n`` waypoints of a meander: legs of ``leg`` m, turns drawn uniformly in ±1.2 rad (seed 1)."""
    heading = np.cumsum(np.random.default_rng(1).uniform(-1.2, 1.2, n - 1))
    heading[0] = 0.0
    steps = leg * np.stack((np.cos(heading), np.sin(heading)), axis=1)
    return np.vstack(([0.0, 0.0], np.cumsum(steps, axis=0))).tolist()


def _route_entries() -> list[Entry]:
    """A 20-waypoint route and the 223-body formation: smoothing + 1,000-step trajectory; contact and speed on it."""
    from coilpath import studies
    from coilpath.formation import bench_dragon
    from coilpath.studies.route import route_with_lead_in

    f = bench_dragon()
    routes = {
        "biarc (G1)": {"waypoints": _route_waypoints(), "method": "biarc"},
        "clothoid fillets (G2, R = 8 m)": {
            "waypoints": _route_waypoints(),
            "method": "clothoid",
            "min_turn_radius": 8.0,
        },
    }

    def smooth_and_fly(route):
        def run():
            path = route_with_lead_in(route, f)
            dt = path.s_max / 1000.0  # 1,000 steps from the route's start to (just before) its end
            return studies.trajectory(f, path=path, t_start=0.0, t_end=999 * dt, dt=dt)

        return run

    out = [
        Entry(f"route of 20 waypoints, {name}: smoothing + trajectory 1,000 t × 224 handles", smooth_and_fly(r), 1.0)
        for name, r in routes.items()
    ]
    path = route_with_lead_in(routes["clothoid fillets (G2, R = 8 m)"], f)

    def contact():
        return studies.route_contact(f, path=path)

    def speed():
        return studies.route_max_speed(f, path=path)

    def agility():
        return studies.agility(f, path=path, t_start=0.0, t_end=200.0, dt=0.5, max_lateral_accel=0.5)

    def profile():
        return studies.speed_profile(f, path=path, s_start=0.0, s_end=200.0, ds=0.5, max_lateral_accel=0.5, dt=None)

    out.append(Entry("first contact and clearance along that clothoid route", contact, 5.0, 3))
    out.append(Entry("maximum lead speed along that clothoid route", speed, 10.0, 3))
    out.append(Entry("agility along that clothoid route, 0-200 s at 0.5 s", agility, 5.0, 3))
    out.append(Entry("time-optimal speed profile along that clothoid route, 0-200 m at 0.5 m", profile, 10.0, 3))
    return out


def _agility_entries() -> list[Entry]:
    """The agility study over the default turn (−100…100 s at 0.1 s) and the maximum lead speed under every limit."""
    from coilpath import studies

    limits = {"max_accel": 1.0, "max_lateral_accel": 1.0, "max_yaw_rate": 0.5}
    return [
        Entry("agility, turn −100…100 s at 0.1 s × 224 handles (peaks refined)", lambda: studies.agility(), 2.0, 5),
        Entry(
            "maximum lead speed under the speed, accel, lateral and yaw-rate limits",
            lambda: studies.max_lead_speed(n_profile=0, **limits),
            3.0,
            5,
        ),
    ]


def _export_entries() -> list[Entry]:
    """Each export format for the 223 agents of the default trajectory at 1,000 times (0…300 s), into a temp folder."""
    import atexit
    import pathlib
    import shutil

    from coilpath import export
    from coilpath.studies import trajectory

    tr = trajectory(t_end=300.0, dt=0.3)  # 1,001 times; the state outside the timed calls
    handles = export.handle_motion("trajectory", tr.path, tr.state, tr.formation.labels("en"))
    agents = export.agent_motion(handles)
    frame = export.GeoFrame(47.3977, 8.5456, 488.0, 30.0)
    folder = pathlib.Path(tempfile.mkdtemp(prefix="coilpath-bench-export-"))

    def write(fmt):
        return lambda: export.write_exports(folder, [agents], [fmt], frame)

    atexit.register(shutil.rmtree, folder, True)
    out = [Entry("export: agents from the handles, 1,001 t × 223 agents", lambda: export.agent_motion(handles), 0.1)]
    for fmt, target in (("csv", 3.0), ("parquet", 0.5), ("geojson", 5.0), ("kml", 5.0), ("mission", 3.0)):
        out.append(Entry(f"export {fmt}, 1,001 t × 223 agents", write(fmt), target, 3))
    return out


def _space_entries() -> list[Entry]:
    """The space clearance over the default trajectory (301 t × 223 bodies, states given as in a run)."""
    from coilpath.collision import make_space
    from coilpath.studies import space_clearance, trajectory

    tr = trajectory()  # the states, outside the timed calls
    a = np.linspace(0.0, 2.0 * np.pi, 41)[:-1]
    r = 12.0 * (1.0 + 0.2 * np.cos(5.0 * a))  # a five-lobed, non-convex site of 40 edges about the coil
    site = make_space(
        boundary=np.stack((r * np.cos(a), r * np.sin(a)), axis=1),
        obstacles=[[[3, 3], [4, 3], [4, 4], [3, 4]], [[-6, -1], [-5, -1], [-5.5, 1]]],
    )
    circle = make_space(circle=12.0)

    def run(space):
        return lambda: space_clearance(tr.formation, space, tr.path, tr.state.t, state=tr.state, lead_speed=1.0)

    return [
        Entry("space clearance, trajectory 301 t × 223 bodies, 40-edge site + 2 obstacles", run(site), 0.5),
        Entry("space clearance, trajectory 301 t × 223 bodies, circle R = 12 m", run(circle), 0.1),
    ]


def _probability_entries() -> list[Entry]:
    """The collision-probability bound over the default turn (−100…100 s at 0.1 s, σ = 0.05 m) and its Monte Carlo."""
    from coilpath.collision.bound import collision_probability_bound
    from coilpath.collision.probability import collision_probability_mc
    from coilpath.studies import turn_motion

    tm = turn_motion(t_start=-100.0, t_end=100.0, dt=0.1)  # the state, outside the timed calls
    peak = int(np.argmax(collision_probability_bound(tm.state, tm.formation, 0.05).bound))
    at_peak = tm.state.at(peak)
    return [
        Entry(
            "collision-probability bound, turn −100…100 s at 0.1 s × 223 bodies, σ = 0.05 m",
            lambda: collision_probability_bound(tm.state, tm.formation, 0.05),
            2.0,
            3,
        ),
        Entry(
            "Monte Carlo 10⁴ samples at the bound's peak instant, σ = 0.05 m (pairs within 12σ, as the study)",
            lambda: collision_probability_mc(at_peak, tm.formation, 0.05, n_samples=10_000, z_max=4.0),
            1.0,
            5,
        ),
    ]


@dataclass
class LargeEntry:
    """Kinematics + exact collision of ``n_bodies`` uniform bodies over ``n_times`` steps of 1 s."""

    name: str
    n_bodies: int
    n_times: int
    target_s: float | None
    target_rss_gib: float | None


#: Large-formation spiral: pitch, body length, width, hole (m); the lead speed (m/s) and
#: where the lead ends after the last step (spiral angle, rad: the 16th turn, r = 8.8 m).
LARGE_PITCH, LARGE_BODY, LARGE_SPEED, LARGE_THETA_END = 0.55, (2.2, 0.3, 0.275), 1.0, 32.0 * math.pi


def _large_entries() -> list[LargeEntry]:
    return [
        LargeEntry("kinematics + exact collision, 224 bodies × 1,000 steps", 224, 1000, None, None),
        LargeEntry("kinematics + exact collision, 1,000 bodies × 1,000 steps", 1000, 1000, None, None),
        LargeEntry("kinematics + exact collision, 10,000 bodies × 1,000 steps", 10000, 1000, 10.0, 4.0),
        LargeEntry("kinematics + exact collision, 100,000 bodies × 1,000 steps", 100000, 1000, 150.0, 4.0),
    ]


def large_case(n_bodies: int, n_times: int) -> dict:
    """Run one large case in this process; the time covers the path, the kinematics and the collision."""
    import resource

    from coilpath.collision import clearance_chunked
    from coilpath.formation import Formation
    from coilpath.paths import spiral_arc_length, spiral_arc_length_inverse
    from coilpath.studies.trajectory import default_spiral_path

    t0 = time.perf_counter()
    formation = Formation.uniform(n_bodies, *LARGE_BODY)
    b = LARGE_PITCH / (2.0 * math.pi)
    travel = LARGE_SPEED * (n_times - 1)
    theta_lead = float(spiral_arc_length_inverse(float(spiral_arc_length(LARGE_THETA_END, b)) + travel, b))
    path = default_spiral_path(formation, LARGE_PITCH, theta_lead)
    t = np.arange(n_times, dtype=float)
    cl = clearance_chunked(path, formation, t, lead_speed=LARGE_SPEED)
    wall = time.perf_counter() - t0
    rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024  # KiB on Linux
    return {
        "n_bodies": n_bodies,
        "n_times": n_times,
        "wall_s": wall,
        "peak_rss_bytes": rss,
        "lead_start_radius_m": b * theta_lead,
        "tail_start_radius_m": float(np.hypot(*path.point(np.array([path.s_min]))[0])),
        "min_clearance_m": float(cl.value.min()),
        "contact_steps": int(np.count_nonzero(cl.contact)),
    }


def run_large(k: str) -> bool:
    """Each large entry in a fresh subprocess; print the table and the scaling exponent."""
    print("| benchmark | wall time | µs per body-step | peak RSS | target | |")
    print("|---|---:|---:|---:|---:|---|")
    ok = True
    walls: dict[int, float] = {}
    notes: list[str] = []
    for e in _large_entries():
        if k not in e.name:
            continue
        out = subprocess.run(
            [sys.executable, __file__, "--large-child", str(e.n_bodies), str(e.n_times)],
            check=True,
            capture_output=True,
            text=True,
        )
        r = json.loads(out.stdout.strip().splitlines()[-1])
        wall, gib = r["wall_s"], r["peak_rss_bytes"] / 2**30
        walls[e.n_bodies] = wall
        good = (e.target_s is None or wall <= e.target_s) and (e.target_rss_gib is None or gib <= e.target_rss_gib)
        ok &= good
        tgt = f"≤ {e.target_s:g} s, ≤ {e.target_rss_gib:g} GiB" if e.target_s else ""
        per = wall / (e.n_bodies * e.n_times) * 1e6
        print(f"| {e.name} | {wall:.2f} s | {per:.2f} | {gib:.2f} GiB | {tgt} | {'ok' if good else 'MISSED'} |")
        notes.append(
            f"- {e.n_bodies} bodies: lead from r = {r['lead_start_radius_m']:.1f} m, tail from r ="
            f" {r['tail_start_radius_m']:.1f} m; min clearance {r['min_clearance_m']:.4f} m,"
            f" {r['contact_steps']} steps in contact"
        )
        sys.stdout.flush()
    print("\n" + "\n".join(notes))
    if 1000 in walls and 10000 in walls:
        expo = math.log(walls[10000] / walls[1000]) / math.log(10.0)
        good = expo <= 1.2
        ok &= good
        status = "ok" if good else "MISSED"
        print(f"\nscaling exponent log(t_10k / t_1k) / log 10 = {expo:.3f} (target ≤ 1.2: {status})")
    return ok


def time_call(fn: Callable[[], object], repeats: int) -> list[float]:
    fn()  # warm-up (imports, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


@dataclass
class CliEntry:
    """A command timed as a whole process, as a user types it: ``coilpath ARGS`` (with ``--out`` where ``out``).

    Not ``--quiet``: the results table is printed (to a discarded stdout) and the progress bar drawn where
    the run lasts long enough for one (to a pipe), as at a terminal.
    """

    name: str
    args: list[str]
    target_s: float | None
    out: bool = True


#: The commands of docs/performance.md's whole-process table, with issue 16's targets (warm, median).
CLI_ENTRIES = [
    CliEntry("`coilpath --help`", ["--help"], 0.3, out=False),
    CliEntry("`coilpath trajectory` (trajectory.csv, result1.xlsx)", ["trajectory"], 0.6),
    CliEntry("`coilpath contact` (result2.xlsx)", ["contact"], 0.5),
    CliEntry("`coilpath turnaround` (turnaround.csv, result4.xlsx)", ["turnaround"], 0.6),
    CliEntry("`coilpath max-speed`", ["max-speed"], 0.4),
    CliEntry("`coilpath run` (all studies, workbooks, CSVs, figures, viewer.html)", ["run"], 4.0),
]


def time_commands(entries: list[CliEntry], repeats: int) -> dict[str, list[tuple[float, float]]]:
    """(wall, CPU) seconds of each command as a fresh process, ``repeats`` rounds after one warm-up round.

    CPU is the user + system time of the process and its children: on a machine loaded by other
    jobs the wall time stretches, the CPU time much less (a forked figure process's time is in it).
    """
    import resource

    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    # A user's Python caches bytecode; a sandbox that sets PYTHONDONTWRITEBYTECODE would have every timed
    # process recompile each module edited since its last cached run. The warm-up round writes the caches.
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    times: dict[str, list[tuple[float, float]]] = {e.name: [] for e in entries}
    with tempfile.TemporaryDirectory() as d:
        for r in range(repeats + 1):
            for e in entries:
                extra = ["--out", os.path.join(d, "results")] if e.out else []
                before = resource.getrusage(resource.RUSAGE_CHILDREN)
                t0 = time.perf_counter()
                subprocess.run(
                    [sys.executable, "-m", "coilpath", *e.args, *extra],
                    check=True,
                    stdout=subprocess.DEVNULL,
                    stderr=subprocess.PIPE,
                    env=env,
                )
                wall = time.perf_counter() - t0
                after = resource.getrusage(resource.RUSAGE_CHILDREN)
                cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
                if r:  # round 0 warms the caches
                    times[e.name].append((wall, cpu))
    return times


def run_cli(k: str, repeats: int) -> bool:
    """The whole-process table: median and min of each command, against its target."""
    rows = [e for e in CLI_ENTRIES if k in e.name]
    if not rows:
        return True
    before = python_start_s()
    print(f"\n| command (whole process, {repeats} warm runs) | wall median | wall min | CPU median | target | |")
    print("|---|---:|---:|---:|---:|---|")
    ok = True
    times = time_commands(rows, repeats)
    for e in rows:
        walls, cpus = [w for w, _ in times[e.name]], [c for _, c in times[e.name]]
        med = statistics.median(walls)
        good = e.target_s is None or med <= e.target_s
        ok &= good
        tgt = f"≤ {e.target_s:g} s" if e.target_s else ""
        row = f"| {e.name} | {med:.2f} s | {min(walls):.2f} s | {statistics.median(cpus):.2f} s | {tgt} |"
        print(f"{row} {'ok' if good else 'MISSED'} |")
    print(f"\nload average after: {_load()}")
    print(f"the host's gauge, `python -c pass` (median of 9): {before:.3f} s before, {python_start_s():.3f} s after")
    return ok


def python_start_s(n: int = 9) -> float:
    """Median wall time (s) of ``python -c pass``: how fast the host runs now (a shared machine's speed drifts).

    Every command's time includes this start-up; beside the table it tells a slow minute of the host
    (0.05–0.06 s on the machine of docs/performance.md) from a slow command.
    """
    times = []
    for _ in range(n):
        t0 = time.perf_counter()
        subprocess.run([sys.executable, "-c", "pass"], check=True)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def _load() -> str:
    try:
        return " / ".join(f"{x:.2f}" for x in os.getloadavg()) + " (1, 5, 15 min)"
    except OSError:  # pragma: no cover - not Unix
        return "?"


def machine() -> str:
    try:
        from threadpoolctl import threadpool_info

        blas = ", ".join(sorted({i.get("internal_api", "?") for i in threadpool_info()}))
    except ImportError:
        blas = "?"
    cpu = platform.processor() or "?"
    try:
        with open("/proc/cpuinfo") as fh:
            for line in fh:
                if line.startswith("model name"):
                    cpu = line.split(":", 1)[1].strip()
                    break
    except OSError:
        pass
    return (
        f"{cpu}, {os.cpu_count()} cores; Python {platform.python_version()}, numpy {np.__version__}"
        f" ({blas}); {platform.system()} {platform.release()}; load average {_load()}"
    )


def run_design(population: int, generations: int) -> bool:
    """``coilpath design`` as a user runs it (whole processes), in process and on a 2-worker LocalCluster.

    The acceptance line of issue 16 is the whole command: ``coilpath design --population 1000
    --generations 50`` on the default scenario (the population evaluated by one compiled batch on
    this process's cores, the exact verifications in forked copies of it). Each run is timed as a
    fresh process, wall and CPU (its children included), after one untimed warm-up run at a small
    budget (numba's cache); both runs' ``design.json`` must be the same bytes. Before
    them, the fitness of one design in process: 1,000 random designs through the batch.
    """
    import resource

    from coilpath.turn.design import evaluate_chunk, initial_population, make_context

    ctx = make_context()
    genes = initial_population(1000, seed=0)
    evaluate_chunk(genes[:50], ctx)  # compiles or loads the kernels
    t0, c0 = time.perf_counter(), time.process_time()
    evaluate_chunk(genes, ctx)
    per_wall, per_cpu = (time.perf_counter() - t0) / len(genes), (time.process_time() - c0) / len(genes)

    env = {**os.environ, "PYTHONPATH": SRC + os.pathsep + os.environ.get("PYTHONPATH", "")}
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    budget = ["--population", str(population), "--generations", str(generations), "--seed", "0", "-q"]
    runs = {"in process (the default)": [], "Dask LocalCluster, 2 workers (`--workers 2`)": ["--workers", "2"]}
    out: dict[str, tuple[float, float, bytes]] = {}
    with tempfile.TemporaryDirectory() as d:
        # The warm-up loads numba's cache at a small budget; the timed runs are the asked one.
        warm = ["--population", "20", "--generations", "2"]
        for i, (name, extra) in enumerate([("warm-up", warm), *runs.items()]):
            folder = os.path.join(d, f"design{i}")
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            args = [*budget, *extra] if name != "warm-up" else [*warm, "--seed", "0", "-q"]
            cmd = [sys.executable, "-m", "coilpath", "design", *args, "--out", folder]
            subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL, env=env)
            wall = time.perf_counter() - t0
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
            with open(os.path.join(folder, "design.json"), "rb") as fh:
                out[name] = (wall, cpu, fh.read())
    same = len({v[2] for k, v in out.items() if k != "warm-up"}) == 1
    target = " (≤ 60 s)" if (population, generations) == (1000, 50) else ""
    print("| benchmark | wall | CPU |")
    print("|---|---:|---:|")
    print(
        f"| fitness of one design (1,000 random designs, one batch in process) | {per_wall * 1e3:.2f} ms | "
        f"{per_cpu * 1e3:.2f} ms |"
    )
    for name in runs:
        wall, cpu, _ = out[name]
        print(f"| `coilpath design` {population} × {generations}, {name}{target} | {wall:.1f} s | {cpu:.1f} s |")
    print(f"| the same design.json, byte for byte | {same} | |")
    print(f"\nload average after: {_load()}")
    return same


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-k", default="", help="only entries whose name contains this")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--no-cli", action="store_true", help="skip the whole-process command times")
    ap.add_argument("--cli-only", action="store_true", help="only the whole-process command times")
    ap.add_argument("--cli-repeats", type=int, default=5, help="timed runs of each command (after one warm-up)")
    ap.add_argument("--large", action="store_true", help="only the large-formation runs (one subprocess each)")
    ap.add_argument("--large-child", nargs=2, type=int, metavar=("N", "T"), help=argparse.SUPPRESS)
    ap.add_argument(
        "--design",
        nargs=2,
        type=int,
        metavar=("POP", "GEN"),
        help="the whole coilpath design command, in process vs a LocalCluster",
    )
    a = ap.parse_args()
    if a.large_child:
        print(json.dumps(large_case(*a.large_child)))
        return 0
    print(f"machine: {machine()}\n")
    if a.large:
        return 0 if run_large(a.k) else 1
    if a.design:
        return 0 if run_design(*a.design) else 1
    ok = True
    if not a.cli_only:
        print("| benchmark (in process) | median | min | target | |")
        print("|---|---:|---:|---:|---|")
        for e in [e for e in _entries() if a.k in e.name]:
            ts = time_call(e.fn, e.repeats or a.repeats)
            med = statistics.median(ts)
            good = e.target_s is None or med <= e.target_s
            ok &= good
            tgt = f"≤ {e.target_s:g} s" if e.target_s else ""
            print(f"| {e.name} | {med * 1e3:.1f} ms | {min(ts) * 1e3:.1f} ms | {tgt} | {'ok' if good else 'MISSED'} |")
            sys.stdout.flush()
    if not a.no_cli:
        ok &= run_cli(a.k, a.cli_repeats)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
