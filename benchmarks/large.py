"""Large formations: 10,000 and 100,000 bodies × 1,000 steps, in one process and on a real Dask cluster.

Usage::

    python benchmarks/large.py                  # 10k and 100k in one process, then 100k on dask
    python benchmarks/large.py --bodies 10000   # one size
    python benchmarks/large.py --no-dask
    python benchmarks/large.py --dask-only --bodies 20000
    python benchmarks/large.py --run 10000      # `coilpath run` of a 10,000-body echelon, median of 3

Each one-process case runs in a fresh subprocess (``benchmarks/run.py --large-child``:
path, kinematics and exact collision, :func:`coilpath.collision.clearance_chunked`), so its
peak resident memory (``ru_maxrss``) is its own. The Dask case starts a real
``dask scheduler`` and two ``dask worker`` processes (one thread each, ``NUMBA_NUM_THREADS=1``:
the machine's two cores) on 127.0.0.1 with OS-chosen ports, sends the same run's time chunks
to them as tasks (``map_fn=DaskPool``) and checks that the clearance is the one-process
clearance bit for bit; the scheduler and workers are ended (by their process group) after.
Prints a Markdown table and the machine with its load, for docs/performance.md.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent
SRC = HERE.parent / "src"
sys.path.insert(0, str(SRC))
sys.path.insert(0, str(HERE))
sys.path.insert(0, str(HERE.parent / "tests"))  # dask_processes

#: Targets of issue 16 on the 2-core machine: seconds and GiB, per body count.
TARGETS = {10_000: (10.0, 4.0), 100_000: (150.0, 4.0)}


def _env(**extra: str) -> dict:
    path = os.pathsep.join(filter(None, [str(SRC), os.environ.get("PYTHONPATH")]))
    return {**os.environ, "PYTHONPATH": path, **extra}


def one_process(n_bodies: int, n_times: int, save: Path | None = None) -> dict:
    """The case in a fresh subprocess: its wall time, peak RSS and (optionally) its clearance saved to ``save``."""
    import resource

    args = [sys.executable, str(HERE / "large.py"), "--child", str(n_bodies), str(n_times)]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    out = subprocess.run([*args, str(save or "")], check=True, capture_output=True, text=True, env=_env())
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    r = json.loads(out.stdout.strip().splitlines()[-1])
    # CPU seconds of the whole child (imports and, with ``save``, the untimed second run included).
    r["cpu_s"] = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return r


def _case(n_bodies: int, n_times: int):
    """Path, formation and times of :func:`run.large_case`'s run (same constants)."""
    import run
    from coilpath.formation import Formation
    from coilpath.paths import spiral_arc_length, spiral_arc_length_inverse
    from coilpath.studies.trajectory import default_spiral_path

    formation = Formation.uniform(n_bodies, *run.LARGE_BODY)
    b = run.LARGE_PITCH / (2.0 * math.pi)
    travel = run.LARGE_SPEED * (n_times - 1)
    theta = float(spiral_arc_length_inverse(float(spiral_arc_length(run.LARGE_THETA_END, b)) + travel, b))
    return default_spiral_path(formation, run.LARGE_PITCH, theta), formation, np.arange(n_times, dtype=float)


def child(n_bodies: int, n_times: int, save: str) -> None:
    import run

    r = run.large_case(n_bodies, n_times)
    if save:  # the clearance itself, for the comparison with the cluster's (computed again: not timed)
        from coilpath.collision import clearance_chunked

        path, formation, t = _case(n_bodies, n_times)
        cl = clearance_chunked(path, formation, t, lead_speed=run.LARGE_SPEED)
        np.savez(save, value=cl.value, pair=cl.pair)
    print(json.dumps(r))


def on_dask(n_bodies: int, n_times: int, reference: Path) -> dict:
    """The run's time chunks as tasks on a real scheduler + 2 workers; its wall time and whether it is the same."""
    import run
    from coilpath.collision import clearance_chunked
    from coilpath.parallel import dask_pool

    path, formation, t = _case(n_bodies, n_times)
    from dask_processes import dask_cluster  # the tests' real scheduler + workers (tests/dask_processes.py)

    workers = {"n_workers": 2, "worker_args": ["--memory-limit", "0"], "NUMBA_NUM_THREADS": "1"}
    with (
        tempfile.TemporaryDirectory() as d,
        dask_cluster(Path(d), **workers) as (address, _, _),
        dask_pool(scheduler=address) as pool,
    ):
        deadline = time.monotonic() + 120.0
        while pool.n_workers < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        pool.map(abs, [-1, -2])  # both workers up and importing numpy before the clock starts
        t0 = time.perf_counter()
        cl = clearance_chunked(path, formation, t, lead_speed=run.LARGE_SPEED, map_fn=pool)
        wall = time.perf_counter() - t0
        n_workers = pool.n_workers
    ref = np.load(reference)
    same = bool(np.array_equal(cl.value, ref["value"]) and np.array_equal(cl.pair, ref["pair"]))
    return {"wall_s": wall, "workers": n_workers, "identical": same, "min_clearance_m": float(cl.value.min())}


def run_command(n_bodies: int, repeat: int, scheduler: str | None = None) -> dict:
    """``coilpath run`` of the default scenario with ``n_bodies`` (lead + equal followers), ``repeat`` times.

    Each run is a fresh process (``python -m coilpath run``, every study, CSVs, figures and the
    viewer as the default scenario asks) into a new folder; returns the wall and CPU times (the
    process and its children) and the median wall time.
    """
    toml = (HERE.parent / "scenarios" / "default.toml").read_text(encoding="utf-8")
    toml = toml.replace("{ count = 222, length = 2.20", f"{{ count = {n_bodies - 1}, length = 2.20")
    toml = toml.replace('name = "default"', f'name = "echelon-{n_bodies}"')
    import resource

    walls, cpus = [], []
    with tempfile.TemporaryDirectory() as d:
        sc = Path(d) / "large.toml"
        sc.write_text(toml, encoding="utf-8")
        for k in range(repeat):
            out = str(Path(d) / f"out{k}")
            # The estimates of the other studies at 10,000 bodies exceed the default 5-minute budget.
            args = [sys.executable, "-m", "coilpath", "run", str(sc), "--out", out, "--quiet", "--max-seconds", "3600"]
            args += ["--scheduler", scheduler] if scheduler else []
            before = resource.getrusage(resource.RUSAGE_CHILDREN)
            t0 = time.perf_counter()
            subprocess.run(args, check=True, env=_env())
            walls.append(time.perf_counter() - t0)
            after = resource.getrusage(resource.RUSAGE_CHILDREN)
            cpus.append((after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime))
        summary = json.loads((Path(d) / "out0" / "summary.json").read_text(encoding="utf-8"))
    return {"walls": walls, "cpus": cpus, "median_s": float(np.median(walls)), "summary": summary}


def machine() -> str:
    load = ", ".join(f"{x:.1f}" for x in os.getloadavg())
    return f"{platform.processor() or platform.machine()}, {os.cpu_count()} cores, load average {load}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--bodies", type=int, action="append", help="body counts (default 10,000 and 100,000)")
    ap.add_argument("--steps", type=int, default=1000)
    ap.add_argument("--no-dask", action="store_true", help="skip the run on a real Dask cluster")
    ap.add_argument("--dask-only", action="store_true", help="only the Dask run (and its one-process reference)")
    ap.add_argument("--child", nargs=3, help=argparse.SUPPRESS)
    ap.add_argument("--run", type=int, metavar="BODIES", help="time `coilpath run` of a BODIES-body echelon instead")
    ap.add_argument("--repeat", type=int, default=3, help="runs of --run (median)")
    a = ap.parse_args(argv)
    if a.child:
        child(int(a.child[0]), int(a.child[1]), a.child[2])
        return 0
    if a.run:
        print(f"machine: {machine()}")
        r = run_command(a.run, a.repeat)
        walls = ", ".join(f"{w:.1f} s (CPU {c:.1f} s)" for w, c in zip(r["walls"], r["cpus"], strict=True))
        mp, fc = r["summary"].get("min_pitch", {}), r["summary"].get("first_contact", {})
        print(f"coilpath run, {a.run:,} bodies: median {r['median_s']:.1f} s ({walls}); min pitch {mp}; contact {fc}")
        print(f"machine after: {machine()}")
        return 0 if a.run != 10_000 or r["median_s"] <= 60.0 else 1
    sizes = a.bodies or [10_000, 100_000]
    print(f"machine: {machine()}\n")
    print("| run | wall time | CPU time (process) | µs per body-step | peak RSS | target | |")
    print("|---|---:|---:|---:|---:|---|---|")
    ok = True
    with tempfile.TemporaryDirectory() as d:
        for n in sizes:
            ref = Path(d) / f"clearance_{n}.npz"
            want_dask = not a.no_dask and n == max(sizes)
            if a.dask_only and not want_dask:
                continue
            r = one_process(n, a.steps, ref if want_dask else None)
            gib = r["peak_rss_bytes"] / 2**30
            t_s, t_gib = TARGETS.get(n, (None, None))
            good = t_s is None or (r["wall_s"] <= t_s and gib <= t_gib)
            ok &= good
            tgt = f"≤ {t_s:g} s, ≤ {t_gib:g} GiB" if t_s else ""
            per = r["wall_s"] / (n * a.steps) * 1e6
            print(
                f"| {n:,} × {a.steps:,}, one process | {r['wall_s']:.1f} s | {r['cpu_s']:.1f} s | {per:.2f} |"
                f" {gib:.2f} GiB | {tgt} |"
                f" {'ok' if good else 'MISSED'} |",
                flush=True,
            )
            if want_dask:
                q = on_dask(n, a.steps, ref)
                ok &= q["identical"]
                per = q["wall_s"] / (n * a.steps) * 1e6
                same = "identical to one process" if q["identical"] else "DIFFERENT from one process"
                print(f"| {n:,} × {a.steps:,}, dask scheduler + {q['workers']} workers | {q['wall_s']:.1f} s | |"
                      f" {per:.2f} | | {same} | {'ok' if q['identical'] else 'MISSED'} |", flush=True)  # fmt: skip
    print(f"\nmachine after: {machine()}")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
