"""Safe publishing (coilpath.output): never replace a folder coilpath did not write, never leave a half swap.

CLI-level tests run ``coilpath.cli.main`` in this process on a tiny scenario (two
studies, no figures); a few use real processes to kill a run for real.
"""

import importlib.util
import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from coilpath import io, output, runner
from coilpath.cli import main
from coilpath.output import MANIFEST, OutputError, check_output, read_manifest, staged_output

ROOT = Path(__file__).resolve().parents[1]


def _load_kill_trials():
    spec = importlib.util.spec_from_file_location("kill_trials", ROOT / "benchmarks" / "kill_trials.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


kill_trials = _load_kill_trials()


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    p = tmp_path_factory.mktemp("scenario") / "tiny.toml"
    p.write_text(kill_trials.TINY, encoding="utf-8")
    return p


def staging(parent):
    return kill_trials.staging_entries(Path(parent))


def earlier_result(out):
    """A folder coilpath wrote, with a file in a sub-folder."""
    with staged_output(out, command="test") as st:
        (st / "old.txt").write_text("earlier")
        (st / "figures").mkdir()
        (st / "figures" / "a.png").write_bytes(b"\x89PNG")
    return read_manifest(out)


def user_file(path, text="my notes"):
    """A file a user wrote, with an old mtime so that any rewrite shows."""
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    os.utime(path, ns=(1_000_000_000_000_000_000, 1_000_000_000_000_000_000))
    return path, path.stat().st_mtime_ns


def untouched(path, mtime_ns, text="my notes"):
    return path.read_text() == text and path.stat().st_mtime_ns == mtime_ns


def must_not_run(*args, **kwargs):
    raise AssertionError("the work started although the output folder is refused")


def one_error_line(capsys):
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert "Traceback" not in cap.err
    assert len(lines) == 1 and lines[0].startswith("coilpath: error: output folder"), cap.err
    return lines[0]


# ------------------------------------------------------------------ refusals, CLI


@pytest.mark.parametrize("kind", ["dot", "empty string", "relative", "absolute", "symlink"])
def test_run_refuses_a_folder_holding_a_user_file_before_any_work(tmp_path, monkeypatch, capsys, tiny, kind):
    work = tmp_path / "work"
    work.mkdir()
    monkeypatch.chdir(work)
    here = kind in ("dot", "empty string")
    mine, mtime = user_file(work / "notes.txt" if here else work / "mine" / "notes.txt")
    arg = {"dot": ".", "empty string": "", "relative": "mine", "absolute": str(work / "mine"), "symlink": "link"}[kind]
    if kind == "symlink":
        (work / "link").symlink_to(work / "mine", target_is_directory=True)
    listing = sorted(os.listdir(work))
    monkeypatch.setattr(runner, "run_scenario", must_not_run)
    t0 = time.monotonic()
    assert main(["run", str(tiny), "--out", arg, "--quiet"]) == 2
    assert time.monotonic() - t0 < 5
    line = one_error_line(capsys)
    why = {"dot": "current folder", "empty string": "current folder", "symlink": "symbolic link"}
    assert why.get(kind, "notes.txt") in line
    assert untouched(mine, mtime)
    assert sorted(os.listdir(work)) == listing  # nothing staged, nothing created


@pytest.mark.parametrize(
    ("args", "study"),
    [
        (["trajectory", "--end", "1"], "coilpath.studies.trajectory"),
        (["contact"], "coilpath.studies.first_contact"),
        (["turnaround", "--start", "-1", "--end", "1"], "coilpath.studies.turn_motion"),
        (
            ["design", "--population", "4", "--generations", "1", "--workers", "1"],
            "coilpath.turn.design.design_turnaround",
        ),
    ],
)
def test_every_writing_command_refuses_before_any_work(tmp_path, monkeypatch, capsys, args, study):
    mine, mtime = user_file(tmp_path / "r" / "notes.txt")
    monkeypatch.setattr(study, must_not_run)
    assert main([*args, "--out", str(tmp_path / "r"), "--quiet"]) == 2
    assert "notes.txt" in one_error_line(capsys)
    assert untouched(mine, mtime) and sorted(os.listdir(tmp_path)) == ["r"]


def test_sweep_refuses_before_any_work(tmp_path, monkeypatch, capsys):
    sc = tmp_path / "s.toml"
    sc.write_text('[sweep]\nstudies = ["turnaround"]\ngrid."turn.radius" = [4.5, 5.0]\n', encoding="utf-8")
    mine, mtime = user_file(tmp_path / "o" / "notes.txt")
    monkeypatch.setattr("coilpath.sweep.run_sweep", must_not_run)
    assert main(["sweep", str(sc), "--workers", "1", "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "notes.txt" in one_error_line(capsys)
    assert untouched(mine, mtime)


def test_commands_replace_an_earlier_result_as_a_whole(tmp_path, capsys, tiny):
    out = tmp_path / "R"
    assert main(["trajectory", "--end", "1", "--out", str(out), "--quiet"]) == 0
    first = read_manifest(out)
    assert first["command"] == "trajectory"
    assert sorted(os.listdir(out)) == sorted([MANIFEST, "result1.xlsx", "summary.json", "trajectory.csv"])
    assert main(["run", str(tiny), "--out", str(out), "--quiet"]) == 0
    second = read_manifest(out)
    assert second["command"] == "run" and second["id"] != first["id"]
    listed = {f["path"]: f["bytes"] for f in second["files"]}
    assert set(listed) == {"summary.json", "trajectory.csv", "turnaround.csv", "result1.xlsx", "result4.xlsx"}
    assert sorted(os.listdir(out)) == sorted([MANIFEST, *listed])
    assert all((out / p).stat().st_size == n for p, n in listed.items())
    # No merging: the turnaround command's folder holds its own files only.
    assert main(["turnaround", "--start", "-1", "--end", "1", "--out", str(out), "--quiet"]) == 0
    assert sorted(os.listdir(out)) == sorted([MANIFEST, "result4.xlsx", "summary.json", "turnaround.csv"])
    assert staging(tmp_path) == []
    assert capsys.readouterr().err == ""


# --------------------------------------------------------------- refusals, library


@pytest.mark.parametrize(
    "spoil",
    [
        "user file",
        "user file in a sub-folder",
        "user folder",
        "size changed",
        "link inside",
        "bad manifest",
        "other tool",
    ],
)
def test_a_folder_is_coilpaths_only_if_its_manifest_lists_everything(tmp_path, spoil):
    out = tmp_path / "R"
    earlier_result(out)
    touched, text = None, "my notes"
    if spoil == "user file":
        touched = user_file(out / "notes.txt")
    elif spoil == "user file in a sub-folder":
        touched = user_file(out / "figures" / "notes.txt")
    elif spoil == "user folder":
        touched = user_file(out / "drafts" / "notes.txt")
    elif spoil == "size changed":
        text = "edited by hand"
        touched = user_file(out / "old.txt", text)
    elif spoil == "link inside":
        (out / "link").symlink_to(tmp_path)
    elif spoil == "bad manifest":
        (out / MANIFEST).write_text("{not json")
    else:
        (out / MANIFEST).write_text(json.dumps({"tool": "other", "files": []}))
    before = sorted(str(p.relative_to(out)) for p in out.rglob("*"))
    with pytest.raises(OutputError, match="is not coilpath's"):
        check_output(out)
    with pytest.raises(OutputError, match="is not coilpath's"), staged_output(out):
        raise AssertionError("staged although refused")
    assert sorted(str(p.relative_to(out)) for p in out.rglob("*")) == before
    if touched is not None:
        assert untouched(*touched, text)
    assert staging(tmp_path) == []


def test_accepted_folders(tmp_path):
    assert check_output(tmp_path / "new" / "deeper").path == tmp_path / "new" / "deeper"
    assert not (tmp_path / "new").exists()  # the check creates nothing
    (tmp_path / "empty").mkdir()
    check_output(tmp_path / "empty")
    earlier_result(tmp_path / "ours")
    (tmp_path / "ours" / "old.txt").unlink()  # a user may delete coilpath's files
    check_output(tmp_path / "ours")
    assert os.fspath(check_output(tmp_path / "ours")) == str(tmp_path / "ours")


def test_current_folder_its_ancestors_home_and_root_are_refused(tmp_path, monkeypatch):
    work = tmp_path / "a" / "b"
    work.mkdir(parents=True)
    monkeypatch.chdir(work)  # empty, and still refused: replacing it would pull the folder from under the shell
    for given, why in [
        (".", "current folder"),
        ("", "current folder"),
        (str(work), "current folder"),
        ("..", "contains"),
    ]:
        with pytest.raises(OutputError, match=why):
            check_output(given)
    (tmp_path / "link").symlink_to(tmp_path / "a", target_is_directory=True)
    with pytest.raises(OutputError, match="is the current folder"):
        check_output(tmp_path / "link" / "b")  # the same folder, reached through a link
    with pytest.raises(OutputError, match="contains the current folder"):
        check_output(tmp_path / "link" / "b" / "..")
    home = tmp_path / "home"
    home.mkdir()
    monkeypatch.setenv("HOME", str(home))
    with pytest.raises(OutputError, match="home folder"):
        check_output("~")
    with pytest.raises(OutputError, match="root of the file system"):
        check_output("/")


def test_symbolic_links_are_refused_even_to_a_coilpath_folder(tmp_path):
    earlier_result(tmp_path / "ours")
    (tmp_path / "link").symlink_to(tmp_path / "ours", target_is_directory=True)
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    for name in ("link", "dangling"):
        with pytest.raises(OutputError, match="symbolic link"):
            check_output(tmp_path / name)
    # A link in the parent path is fine.
    (tmp_path / "parent-link").symlink_to(tmp_path, target_is_directory=True)
    check_output(tmp_path / "parent-link" / "ours")


def _unwritable_folder(tmp_path):
    d = tmp_path / "read-only"
    d.mkdir()
    d.chmod(0o555)
    try:
        (d / "probe").touch()
    except PermissionError:
        return d
    (d / "probe").unlink()  # root ignores permission bits; /proc refuses new entries even to root
    return Path("/proc")


def test_files_long_names_and_unwritable_parents_are_one_line_errors(tmp_path, capsys, tiny):
    f, _ = user_file(tmp_path / "file")
    cases = [
        (f, "exists and is not a folder"),
        (f / "sub", "is not a folder"),
        (tmp_path / ("n" * 300), "300 bytes, longer than the"),
        (tmp_path / "/".join(["d" * 200] * 25), "longer than this file system allows"),
        (_unwritable_folder(tmp_path) / "coilpath-out", "is not writable"),
    ]
    for out, why in cases:
        with pytest.raises(OutputError, match=why):
            check_output(out)
        assert main(["run", str(tiny), "--out", str(out), "--quiet"]) == 2
        assert why in one_error_line(capsys)
    assert f.read_text() == "my notes"


# ---------------------------------------------------------------- staging and swap


def test_parents_created_for_a_failed_run_are_removed(tmp_path):
    with pytest.raises(RuntimeError), staged_output(tmp_path / "a" / "b" / "R") as st:
        (st / "x").write_text("1")
        raise RuntimeError("boom")
    assert os.listdir(tmp_path) == []


def test_a_file_added_while_the_block_runs_is_kept_and_the_new_result_discarded(tmp_path):
    out = tmp_path / "R"
    earlier_result(out)
    with pytest.raises(OutputError, match="not coilpath's any more"), staged_output(out) as st:
        (st / "new.txt").write_text("new")
        user_file(out / "notes.txt")
    assert (out / "notes.txt").read_text() == "my notes" and (out / "old.txt").read_text() == "earlier"
    assert staging(tmp_path) == []


def test_a_file_added_just_before_the_exchange_is_swapped_back(tmp_path, monkeypatch):
    if output._RENAMEAT2 is None:
        pytest.skip("no renameat2 on this platform: the two-rename scheme has no exchange to undo")
    out = tmp_path / "R"
    earlier_result(out)
    real = output._exchange
    calls = []

    def exchange(a, b):
        if not calls:  # the user writes between the last check and the exchange
            (out / "notes.txt").write_text("just in time")
        calls.append((a, b))
        return real(a, b)

    monkeypatch.setattr(output, "_exchange", exchange)
    with pytest.raises(OutputError, match="not coilpath's any more"), staged_output(out) as st:
        (st / "new.txt").write_text("new")
    assert len(calls) == 2  # exchanged, then back
    assert (out / "notes.txt").read_text() == "just in time" and (out / "old.txt").read_text() == "earlier"
    assert not (out / "new.txt").exists() and staging(tmp_path) == []


def test_without_an_atomic_exchange_two_renames_do_the_same(tmp_path, monkeypatch):
    monkeypatch.setattr(output, "_RENAMEAT2", None)
    out = tmp_path / "R"
    earlier_result(out)
    with staged_output(out) as st:
        (st / "new.txt").write_text("new")
    assert sorted(os.listdir(out)) == [MANIFEST, "new.txt"] and staging(tmp_path) == []
    with staged_output(tmp_path / "fresh") as st:
        (st / "x").write_text("1")
    assert (tmp_path / "fresh" / "x").read_text() == "1"


INJECT = """
import os, sys
from coilpath import output
out, mode = sys.argv[1], sys.argv[2]
if mode == "after the exchange":
    real = output._exchange
    def exchange(a, b):
        real(a, b)
        os._exit(9)
    output._exchange = exchange
else:  # between the two renames of the fallback scheme
    output._RENAMEAT2 = None
    real = os.rename
    def rename(a, b):
        real(a, b)
        if str(b).endswith(".old"):
            os._exit(9)
    os.rename = rename
with output.staged_output(out, command="test") as st:
    (st / "new.txt").write_text("new")
"""


@pytest.mark.parametrize("mode", ["after the exchange", "between the fallback renames"])
def test_a_kill_in_the_middle_of_the_swap_is_repaired_by_the_next_run(tmp_path, mode):
    if mode == "after the exchange" and output._RENAMEAT2 is None:
        pytest.skip("no renameat2 on this platform")
    out = tmp_path / "R"
    earlier = earlier_result(out)
    p = subprocess.run([sys.executable, "-c", INJECT, str(out), mode], capture_output=True, text=True, check=False)
    assert p.returncode == 9, p.stderr
    assert any(n.endswith(".lock") for n in staging(tmp_path))
    if mode == "after the exchange":
        assert read_manifest(out)["command"] == "test"  # the new, complete result is already in place
    else:
        assert not out.exists()  # the one moment this scheme leaves no folder: repaired below
    check_output(out)  # what the next run does first
    assert staging(tmp_path) == []
    now = read_manifest(out)
    assert now["id"] != earlier["id"] if mode == "after the exchange" else now == earlier
    assert output._why_not_ours(out) is None


def _dead_pid():
    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()
    return p.pid


def _lock(parent, token, **info):
    doc = {**output._identity(), "target": "R", **info}
    (parent / f".coilpath-{token}.lock").write_text(json.dumps(doc))
    (parent / f".coilpath-{token}.stage").mkdir()
    (parent / f".coilpath-{token}.stage" / "big.csv").write_text("x" * 1000)


def test_only_stale_staging_of_dead_coilpath_processes_is_removed(tmp_path):
    dead = "0" * 16
    _lock(tmp_path, dead, pid=_dead_pid())
    _lock(tmp_path, "1" * 16)  # this very process: alive
    _lock(tmp_path, "2" * 16, pid=_dead_pid(), host=socket.gethostname() + "-elsewhere")  # cannot tell: kept
    (tmp_path / f".coilpath-{'3' * 16}.stage").mkdir()  # looks like staging but has no lock: not ours
    (tmp_path / f".coilpath-{'4' * 16}.lock").write_text("")  # garbled and young: may be being written
    old_garbled = tmp_path / f".coilpath-{'5' * 16}.lock"
    old_garbled.write_text("{")
    os.utime(old_garbled, (time.time() - 3600, time.time() - 3600))
    check_output(tmp_path / "R")
    left = staging(tmp_path)
    assert not any(n.startswith(f".coilpath-{dead}") or n.startswith(f".coilpath-{'5' * 16}") for n in left)
    for t in ("1", "2"):
        assert {f".coilpath-{t * 16}.lock", f".coilpath-{t * 16}.stage"} <= set(left)
    assert f".coilpath-{'3' * 16}.stage" in left and f".coilpath-{'4' * 16}.lock" in left


def test_interrupt_waits_for_the_swap_in_progress():
    reached = False
    with pytest.raises(KeyboardInterrupt), output._uninterrupted():
        output.interrupt()  # deferred: the block goes on
        reached = True
    assert reached
    with pytest.raises(KeyboardInterrupt):
        output.interrupt()


# ------------------------------------------------------------------------- signals


@pytest.mark.parametrize(("sig", "code"), [("SIGINT", 130), ("SIGTERM", 143), ("SIGHUP", 129)])
def test_a_signal_during_a_run_removes_the_staging(tmp_path, monkeypatch, capsys, tiny, sig, code):
    if not hasattr(signal, sig):
        pytest.skip(f"no {sig} on this platform")
    signum = getattr(signal, sig)
    out = tmp_path / "R"
    earlier = earlier_result(out)
    real = io.write_summary

    def write_then_signal(path, summary):  # the last file of the run, inside the staging folder
        real(path, summary)
        os.kill(os.getpid(), signum)
        for _ in range(2000):  # the handler raises at the next bytecode
            time.sleep(0.001)
        raise AssertionError(f"{sig} did not interrupt the run")

    monkeypatch.setattr(io, "write_summary", write_then_signal)
    before = signal.getsignal(signum)
    assert main(["run", str(tiny), "--out", str(out), "--quiet"]) == code
    assert capsys.readouterr().err.strip().splitlines() == ["coilpath: interrupted"]
    assert read_manifest(out) == earlier and staging(tmp_path) == []
    assert signal.getsignal(signum) is before  # main restores the caller's handlers


def test_a_signal_during_the_swap_lets_the_swap_finish(tmp_path, monkeypatch, capsys):
    out = tmp_path / "R"
    earlier = earlier_result(out)
    real = output._exchange

    def exchange(a, b):
        os.kill(os.getpid(), signal.SIGTERM)
        time.sleep(0.05)  # the handler runs here, and must wait
        return real(a, b)

    monkeypatch.setattr(output, "_exchange", exchange)
    assert main(["trajectory", "--end", "1", "--out", str(out), "--quiet"]) == 143
    assert capsys.readouterr().err.strip().splitlines() == ["coilpath: interrupted"]
    now = read_manifest(out)
    assert now["command"] == "trajectory" and now["id"] != earlier["id"]
    assert output._why_not_ours(out) is None and staging(tmp_path) == []


def _wait_for_staging(parent, proc, timeout=60.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and proc.poll() is None:
        if any(n.endswith(".stage") for n in staging(parent)):
            return True
        time.sleep(0.002)
    return False


def test_sigterm_to_a_real_run_exits_143_and_removes_the_staging(tmp_path, tiny):
    out = tmp_path / "R"
    earlier = earlier_result(out)
    p = subprocess.Popen(
        [sys.executable, "-m", "coilpath", "run", str(tiny), "--out", str(out), "--quiet"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    assert _wait_for_staging(tmp_path, p), "the run ended before its staging folder was seen"
    p.send_signal(signal.SIGTERM)
    stdout, stderr = p.communicate(timeout=60)
    assert p.returncode == 143, stderr
    assert stderr.strip().splitlines() == ["coilpath: interrupted"] and stdout == ""
    assert read_manifest(out) == earlier and staging(tmp_path) == []


def test_stale_staging_of_a_killed_run_is_removed_by_the_next_run(tmp_path, tiny, capsys):
    out = tmp_path / "R"
    p = subprocess.Popen(
        [sys.executable, "-m", "coilpath", "run", str(tiny), "--out", str(out), "--quiet"],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.DEVNULL,
    )
    assert _wait_for_staging(tmp_path, p), "the run ended before its staging folder was seen"
    p.kill()
    p.wait()
    left = staging(tmp_path)
    assert any(n.endswith(".lock") for n in left) and any(n.endswith(".stage") for n in left)
    assert not out.exists()
    assert main(["run", str(tiny), "--out", str(out), "--quiet"]) == 0
    assert staging(tmp_path) == [] and output._why_not_ours(out) is None


def test_kill_trials_quick(tmp_path, tiny):
    """Three seeded SIGKILLs at random moments (benchmarks/kill_trials.py runs more), then one normal run."""
    s = kill_trials.run_trials(3, seed=1, workdir=tmp_path, next_run_each=False, final_run=False, echo=lambda *a: None)
    assert s["ok"] == 3, [r["problems"] for r in s["rows"]]
    assert s["earlier"] + s["new"] == 3
    out = tmp_path / "runs" / "R"
    before = read_manifest(out)["id"]
    assert main(["run", str(tiny), "--out", str(out), "--quiet"]) == 0
    assert staging(out.parent) == [] and read_manifest(out)["id"] != before
    assert output._why_not_ours(out) is None
