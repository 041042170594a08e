"""Kill `coilpath run --out R` with SIGKILL at random moments; R must always be a complete result.

Each trial starts ``coilpath run <tiny scenario> --out R`` in a real process, kills it
with SIGKILL at a seeded random moment, and checks that R is either the earlier
complete result or the new complete one (its manifest lists exactly the files present,
with their sizes, and names a run id). Then a normal run into the same folder must
succeed and leave no staging entry (``.coilpath-*``) beside R.

Run times vary with the load of the machine, so the kill moments are tied to what
each killed run is doing, in turn: a seeded random time after its start (uniform over
the length of an unkilled run); a seeded random delay after its staging lock appears
(uniform over the staging time of an unkilled run); and the moment its staging folder
holds the manifest, i.e. just before or during the swap. Where each kill actually
landed is read from what it left behind.

Usage::

    python benchmarks/kill_trials.py                 # 12 trials, seed 0
    python benchmarks/kill_trials.py --trials 30 --seed 4

Prints one line per trial and a summary line; exit status 1 if any trial failed.
"""

from __future__ import annotations

import argparse
import os
import random
import signal
import subprocess
import sys
import tempfile
import time
from collections import Counter
from pathlib import Path

from coilpath.output import MANIFEST, _why_not_ours, read_manifest

# Two studies, no figures: about 0.3 s of work after the imports.
TINY = """\
name = "tiny"
[formation]
bodies = [{ count = 1, length = 1.2, width = 0.25, hole = 0.1 }, { count = 59, length = 0.9, width = 0.25, hole = 0.1 }]
[path]
pitch = 0.4
start_turns = 15.0
[turn]
pitch = 1.0
radius = 2.5
[studies.trajectory]
t_end = 20.0
dt = 0.5
[studies.first_contact]
enabled = false
[studies.min_pitch]
enabled = false
[studies.turnaround]
t_start = -10.0
t_end = 10.0
[studies.max_speed]
enabled = false
[outputs]
workbooks = "always"
figures = false
"""

#: Where a kill landed, from what it left behind.
PLACES = (
    "before staging",  # nothing left, R is the earlier result
    "staging",  # a lock (and maybe a staging folder without a manifest)
    "staged, before the swap",  # the staging folder is complete and carries this run's manifest
    "after the swap",  # the earlier result sits under the staging name, R is the new one
    "after publishing",  # nothing left, R is the new result, the process had not exited yet
    "after exit",  # the run had finished
)


def run_command(scenario: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "coilpath", "run", str(scenario), "--out", str(out), "--quiet"]


def staging_entries(parent: Path) -> list[str]:
    """Names coilpath uses while staging (locks, staging and old folders) in ``parent``."""
    return sorted(n for n in os.listdir(parent) if n.startswith(".coilpath-"))


def complete_result(out: Path, expected: set[str]) -> tuple[str | None, str]:
    """(run id, "") if ``out`` is a complete coilpath result with the expected files, else (None, why)."""
    if not out.is_dir():
        return None, "missing"
    doc = read_manifest(out)
    if doc is None:
        return None, f"no valid {MANIFEST}"
    why = _why_not_ours(out)
    if why is not None:
        return None, why
    listed = {f["path"]: f["bytes"] for f in doc["files"]}
    if set(listed) != expected:
        return None, f"files {sorted(listed)} != {sorted(expected)}"
    for p, n in listed.items():
        if (out / p).stat().st_size != n:
            return None, f"{p} has the wrong size"
    return doc["id"], ""


def timeline(scenario: Path, out: Path) -> dict[str, float]:
    """Run once, unkilled, polling every ~1 ms: when the staging lock appears and goes, when the process ends."""
    parent = out.parent
    t0 = time.perf_counter()
    p = subprocess.Popen(run_command(scenario, out), stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    first = last = None
    while p.poll() is None:
        locks = [n for n in staging_entries(parent) if n.endswith(".lock")]
        now = time.perf_counter() - t0
        if locks:
            first = now if first is None else first
            last = now
        time.sleep(0.001)
    end = time.perf_counter() - t0
    err = p.stderr.read().decode(errors="replace")
    p.stderr.close()
    if p.returncode != 0:
        raise SystemExit(f"kill_trials: the unkilled run failed ({p.returncode}): {err.strip()}")
    if first is None:  # the staging was too short to be seen: bracket it by the end of the run
        first = last = end
    return {"stage_start": first, "stage_end": last, "exit": end}


def where(parent: Path, returncode: int, before: list[str], replaced: bool) -> str:
    """Where the kill landed, from the staging entries it left in ``parent`` and whether R was replaced."""
    if returncode == 0:
        return "after exit"
    left = [n for n in staging_entries(parent) if n not in before]
    if not left:
        return "after publishing" if replaced else "before staging"
    locks = [n for n in left if n.endswith(".lock")]
    token = locks[0][len(".coilpath-") : -len(".lock")] if locks else None
    stage = parent / f".coilpath-{token}.stage"
    if token is None or not stage.is_dir():
        return "staging"
    doc = read_manifest(stage)
    if doc is None:
        return "staging"
    return "staged, before the swap" if doc.get("id") == token else "after the swap"


def wait_for(parent: Path, before: list[str], proc: subprocess.Popen, manifest: bool) -> None:
    """Poll (busily: the swap takes well under a millisecond) until a new staging lock appears, or,
    with ``manifest``, until its staging folder holds the manifest; or until ``proc`` ends."""
    while proc.poll() is None:
        new = [n for n in staging_entries(parent) if n.endswith(".lock") and n not in before]
        if new and (not manifest or (parent / (new[0][: -len(".lock")] + ".stage") / MANIFEST).exists()):
            return


def trial(
    rng: random.Random,
    scenario: Path,
    out: Path,
    expected: set[str],
    times: dict[str, float],
    mode: int,
    next_run: bool = True,
) -> dict:
    """One killed run (and, with ``next_run``, one normal run after it); returns what was seen.

    ``mode`` 0: kill at a random time after the start; 1: at a random delay after the
    staging lock appears; 2: as soon as the staging folder holds its manifest.
    """
    parent = out.parent
    before_id, why = complete_result(out, expected)
    if before_id is None:
        raise SystemExit(f"kill_trials: the folder is not a complete result before the trial: {why}")
    mode %= 3
    delay = (
        rng.uniform(0.0, times["exit"]),
        rng.uniform(0.0, max(times["stage_end"] - times["stage_start"], 0.001)),
        0.0,
    )[mode]
    before = staging_entries(parent)
    t0 = time.perf_counter()
    p = subprocess.Popen(run_command(scenario, out), stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    if mode == 0:
        time.sleep(delay)
    else:
        wait_for(parent, before, p, manifest=mode == 2)
        time.sleep(delay)
    at = time.perf_counter() - t0
    if p.poll() is None:
        p.send_signal(signal.SIGKILL)
    p.wait()
    after_id, why = complete_result(out, expected)
    problems = [] if after_id is not None else [f"R is not a complete result: {why}"]
    row = {
        "at_s": at,
        "place": where(parent, p.returncode, before, after_id not in (None, before_id)),
        "result": "earlier" if after_id == before_id else "new" if after_id is not None else "broken",
        "left_after_next": None,
        "problems": problems,
    }
    if next_run:
        row.update(next_normal_run(scenario, out, expected, {before_id, after_id}))
    return row


def next_normal_run(scenario: Path, out: Path, expected: set[str], old_ids: set) -> dict:
    """A normal run into ``out`` must succeed, publish a fresh result, and clear every staging entry."""
    nxt = subprocess.run(run_command(scenario, out), capture_output=True, text=True, check=False)
    next_id, why = complete_result(out, expected)
    left = staging_entries(out.parent)
    problems = []
    if nxt.returncode != 0:
        problems.append(f"the next run failed ({nxt.returncode}): {nxt.stderr.strip()}")
    if next_id is None or next_id in old_ids:
        problems.append(f"the next run did not publish a fresh result: {why or 'same id'}")
    if left:
        problems.append(f"staging left after the next run: {left}")
    return {"left_after_next": left, "problems": problems}


def run_trials(
    n: int, seed: int, workdir: Path, *, next_run_each: bool = True, final_run: bool = True, echo=print
) -> dict:
    """``n`` trials in ``workdir``; returns the counts (see :func:`main`).

    With ``next_run_each=False`` (the quick test) one normal run after the last trial
    checks that no staging of any killed run survives; with ``final_run=False`` too,
    that is left to the caller (the result folder is ``workdir/runs/R``).
    """
    rng = random.Random(seed)
    scenario = workdir / "tiny.toml"
    scenario.write_text(TINY, encoding="utf-8")
    parent = workdir / "runs"
    parent.mkdir()
    out = parent / "R"
    times = timeline(scenario, out)
    if next_run_each:  # the first run pays for cold caches: time a second one
        times = timeline(scenario, out)
    expected = {f["path"] for f in read_manifest(out)["files"]}
    echo(
        f"unkilled run: staging seen {times['stage_start']:.3f}–{times['stage_end']:.3f} s, "
        f"exit at {times['exit']:.3f} s"
    )
    rows = []
    for i in range(n):
        r = trial(rng, scenario, out, expected, times, mode=i, next_run=next_run_each)
        rows.append(r)
        nxt = "" if r["left_after_next"] is None else f"; next run leaves {len(r['left_after_next'])} staging entries"
        flag = "" if not r["problems"] else "  <-- " + "; ".join(r["problems"])
        echo(f"trial {i + 1:2d}: kill at {r['at_s']:.3f} s, {r['place']}: R is the {r['result']} result{nxt}{flag}")
    final = None
    if not next_run_each and final_run:
        final = next_normal_run(scenario, out, expected, set())
        echo("after the last trial: next run " + ("ok" if not final["problems"] else "; ".join(final["problems"])))
    places = Counter(r["place"] for r in rows)
    results = Counter(r["result"] for r in rows)
    left = [r["left_after_next"] for r in rows if r["left_after_next"] is not None]
    if final is not None:
        left.append(final["left_after_next"])
    return {
        "trials": n,
        "ok": sum(not r["problems"] for r in rows) if final is None or not final["problems"] else 0,
        "earlier": results["earlier"],
        "new": results["new"],
        "places": {p: places[p] for p in PLACES},
        "staging_left": sum(len(x) for x in left),
        "rows": rows,
        "final": final,
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--trials", type=int, default=12, help="number of killed runs (default 12)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill moments (default 0)")
    args = ap.parse_args(argv)
    if args.trials < 1:
        ap.error("--trials must be >= 1")
    with tempfile.TemporaryDirectory(prefix="coilpath-kill-") as d:
        s = run_trials(args.trials, args.seed, Path(d))
    places = ", ".join(f"{p} {k}" for p, k in s["places"].items())
    print(
        f"kill_trials: {s['ok']}/{s['trials']} ok (R was the earlier result {s['earlier']}×, the new one "
        f"{s['new']}×); kills landed: {places}; staging entries left after the next run: {s['staging_left']}"
    )
    return 0 if s["ok"] == s["trials"] else 1


if __name__ == "__main__":
    sys.exit(main())
