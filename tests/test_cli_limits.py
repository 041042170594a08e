"""Runaway and malformed input, as a user would type it: one line, exit 2, within 5 s and under 1 GiB.

Each case runs ``python -m coilpath`` as a real process (its start-up included in
the 5 s) and measures the child's peak resident memory with ``os.wait4``.
"""

from __future__ import annotations

import http.server
import os
import subprocess
import sys
import threading
import time
from pathlib import Path

import pytest

LIMIT_S = 5.0
LIMIT_BYTES = 2**30

pytestmark = pytest.mark.skipif(not hasattr(os, "wait4"), reason="os.wait4 measures the child's memory (POSIX only)")


def run_process(args: list[str], cwd: Path) -> tuple[int, str, float, int]:
    """Exit status, stderr, wall time (s) and peak resident memory (bytes) of ``coilpath ARGS``."""
    t0 = time.perf_counter()
    p = subprocess.Popen(
        [sys.executable, "-m", "coilpath", *args],
        cwd=cwd,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        stdin=subprocess.DEVNULL,
    )
    try:
        err = p.stderr.read().decode("utf-8", "replace")
        _, status, usage = os.wait4(p.pid, 0)
    finally:
        p.stderr.close()
    took = time.perf_counter() - t0
    p.returncode = os.waitstatus_to_exitcode(status)
    return p.returncode, err, took, usage.ru_maxrss * 1024  # ru_maxrss is in KiB on Linux


def assert_refused(args: list[str], cwd: Path, needle: str) -> str:
    rc, err, took, peak = run_process(args, cwd)
    lines = err.strip().splitlines()
    assert rc == 2, f"exit {rc}: {err}"
    assert len(lines) == 1, err
    assert lines[0].startswith("coilpath: error:") or ": " in lines[0], err
    assert needle in lines[0], lines[0]
    assert "Traceback" not in err
    assert took < LIMIT_S, f"{args}: {took:.2f} s"
    assert peak < LIMIT_BYTES, f"{args}: {peak / 2**20:.0f} MiB"
    return lines[0]


SCENARIOS = {
    # huge and tiny steps and windows
    "tiny_dt": ("[studies.trajectory]\ndt = 1e-6\n", "studies.trajectory.dt"),
    "tinier_dt": ("[studies.trajectory]\ndt = 1e-300\n", "studies.trajectory.dt"),
    "long_turn_window": ("[studies.turnaround]\nt_start = -1e7\n", "studies.turnaround.t_start"),
    "huge_window": ("[studies.turnaround]\nt_start = -1e308\n", "studies.turnaround"),
    # huge start angles and pitches (the follower solve cannot resolve a link)
    "huge_start": ("[path]\nstart_turns = 2e8\n", "path.start_turns"),
    # a spiral so wide that the contact scan to its centre would take days: refused by its cost
    "huge_pitch": ("[path]\npitch = 1e6\n", "studies.first_contact.t_max: 1 contact scan(s) of 402,354,780 samples"),
    # huge body counts
    "million_bodies": (
        "[formation]\nbodies = [{ count = 1000000, length = 2.2, width = 0.3, hole = 0.275 }]\n",
        "formation.bodies",
    ),
    # loose types
    "bool_pitch": ("[path]\npitch = true\n", "path.pitch"),
    "string_pitch": ('[path]\npitch = "0.55"\n', "path.pitch"),
    "string_bool": ('[path]\nclockwise = "yes"\n', "path.clockwise"),
    "bool_count": (
        "[formation]\nbodies = [{ count = true, length = 2.2, width = 0.3, hole = 0.275 }]\n",
        "formation.bodies[0].count",
    ),
    # deep nesting
    "deep_arrays": ("x = " + "[" * 600 + "]" * 600 + "\n", "nest"),
    "deep_tables": ("x = " + "{ a = " * 600 + "1" + " }" * 600 + "\n", "nest"),
}


@pytest.mark.parametrize("case", sorted(SCENARIOS))
@pytest.mark.parametrize("command", ["run", "validate"])
def test_runaway_scenario_files_are_refused_fast(tmp_path, case, command):
    text, needle = SCENARIOS[case]
    f = tmp_path / f"{case}.toml"
    f.write_text(text, encoding="utf-8")
    args = [command, str(f)] + (["--out", str(tmp_path / "out"), "--quiet"] if command == "run" else [])
    assert_refused(args, tmp_path, needle)
    assert not (tmp_path / "out").exists()


def test_ten_million_bodies_are_counted_not_built(tmp_path):
    f = tmp_path / "big.toml"
    f.write_text("[formation]\nbodies = [{ count = 10000000, length = 2.2, width = 0.3, hole = 0.275 }]\n")
    assert_refused(["validate", str(f)], tmp_path, "formation")


@pytest.mark.parametrize(
    ("args", "needle"),
    [
        (["trajectory", "--step", "1e-9"], "--step (studies.trajectory.dt)"),
        (["trajectory", "--theta", "2e8"], "--theta (path.start_turns"),
        (["contact", "--pitch", "1e6"], "studies.first_contact.t_max"),
        (["trajectory", "--start", "-1e308"], "--start (studies.trajectory.t_start)"),
        (["turnaround", "--start", "-1e7"], "--start (studies.turnaround.t_start)"),
        (
            ["design", "--population", "10000000", "--workers", "1"],
            "--population (design.population): a GA of 10,000,000",
        ),
        (["design", "--population", "100000000", "--workers", "1"], "--population (design.population): "),
        (
            ["design", "--generations", "10000000", "--workers", "1"],
            "--generations (design.generations): a GA of 1,000",
        ),
        (["design", "--workers", "99999"], "--workers = 99999 is out of range: allowed an integer from 1 to"),
    ],
)
def test_runaway_flags_are_refused_fast(tmp_path, args, needle):
    assert_refused([*args, "--out", str(tmp_path / "out")], tmp_path, needle)
    assert not (tmp_path / "out").exists()


@pytest.mark.skipif(not Path("/dev/zero").exists(), reason="no /dev/zero on this system")
def test_validate_dev_zero(tmp_path):
    assert_refused(["validate", "/dev/zero"], tmp_path, "/dev/zero")


def test_an_output_name_longer_than_the_file_system_allows(tmp_path):
    assert_refused(
        ["trajectory", "--end", "1", "--out", str(tmp_path / ("x" * 300))], tmp_path, "its name is 300 bytes"
    )


def test_an_http_port_as_scheduler(tmp_path):
    sweep = tmp_path / "s.toml"
    sweep.write_text('[sweep]\ngrid."turn.radius" = [4.5, 5.0]\n', encoding="utf-8")
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.SimpleHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        port = server.server_address[1]
        line = assert_refused(
            ["sweep", str(sweep), "--scheduler", f"tcp://127.0.0.1:{port}", "--out", str(tmp_path / "o")],
            tmp_path,
            "not a Dask scheduler",
        )
        assert "EiB" not in line
    finally:
        server.shutdown()
        server.server_close()
    assert_refused(["sweep", str(sweep), "--scheduler", "tcp://127.0.0.1:99999"], tmp_path, "port")
