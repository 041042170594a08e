"""Benchmarks: each study in-process (median of repeats after a warm-up) and the CLI wall time.

Usage::

    python benchmarks/run.py            # all entries
    python benchmarks/run.py -k contact # entries whose name contains "contact"
    python benchmarks/run.py --repeats 7 --no-cli

Prints a Markdown table (median, min, target) and the machine it ran on, for
docs/performance.md. Timings are wall-clock ``time.perf_counter`` around one call.
"""

from __future__ import annotations

import argparse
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
        ("maximum lead speed through the turn", "max_head_speed", 1.0, None),
    ):
        fn = getattr(studies, attr, None)
        if fn is not None:
            out.append(Entry(name, fn, target, repeats))
    return out


def time_call(fn: Callable[[], object], repeats: int) -> list[float]:
    fn()  # warm-up (imports, caches)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return times


def time_cli(args: list[str], repeats: int) -> list[float]:
    times = []
    with tempfile.TemporaryDirectory() as d:
        for _ in range(repeats):
            t0 = time.perf_counter()
            subprocess.run(
                ["coilpath", *args, "--out", os.path.join(d, "results"), "--quiet"],
                check=True,
                stdout=subprocess.DEVNULL,
            )
            times.append(time.perf_counter() - t0)
    return times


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
        f" ({blas}); {platform.system()} {platform.release()}"
    )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("-k", default="", help="only entries whose name contains this")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--no-cli", action="store_true", help="skip the `coilpath run` wall time")
    a = ap.parse_args()
    print(f"machine: {machine()}\n")
    print("| benchmark | median | min | target | |")
    print("|---|---:|---:|---:|---|")
    ok = True
    rows = [e for e in _entries() if a.k in e.name]
    for e in rows:
        ts = time_call(e.fn, e.repeats or a.repeats)
        med = statistics.median(ts)
        good = e.target_s is None or med <= e.target_s
        ok &= good
        tgt = f"≤ {e.target_s:g} s" if e.target_s else ""
        print(f"| {e.name} | {med * 1e3:.1f} ms | {min(ts) * 1e3:.1f} ms | {tgt} | {'ok' if good else 'MISSED'} |")
        sys.stdout.flush()
    if not a.no_cli and "cli" in ("cli " + a.k if a.k else "cli"):
        ts = time_cli(["run"], 3)
        med = statistics.median(ts)
        good = med <= 20.0
        ok &= good
        status = "ok" if good else "MISSED"
        print(f"| `coilpath run` wall time (subprocess, 3 runs) | {med:.2f} s | {min(ts):.2f} s | ≤ 20 s | {status} |")
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
