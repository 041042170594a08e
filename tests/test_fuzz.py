"""Fuzz tests: mutated scenario files and CLI flags never crash, hang or touch a results folder.

The property, for every generated input: the command exits 0, or exits 2 with one
line on stderr (``validate`` may list several problems, one line each) — never a
traceback — and a results folder that existed before is unchanged unless the run
succeeded. Runs are bounded by the compute budget (``--max-seconds``), so a
mutation that asks for a huge study is refused by the cost estimate, not run.

The CI profile runs ``FUZZ_FILES`` files and ``FUZZ_CLI`` invocations (about a
minute); ``pytest tests/test_fuzz.py --hypothesis-profile=deep`` runs ten times more.
"""

from __future__ import annotations

import copy
import faulthandler
import hashlib
import math
import shutil
import time
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from coilpath.cli import main

FUZZ_FILES = 300
FUZZ_CLI = 200
#: Bound on one fuzzed command (s): the budget refuses anything estimated over 2 s.
PER_CALL_S = 20.0
BUDGET = ["--max-seconds", "2"]

#: ``--hypothesis-profile=deep`` (releases): ten times the CI counts.
settings.register_profile("deep", max_examples=1000)


def _scale() -> int:
    """1 in CI, 10 under the deep profile."""
    return 10 if settings().max_examples >= 1000 else 1


# A small scenario with every section present, so that mutations reach every field.
BASE: dict = {
    "name": "fuzz",
    "description": "a small echelon",
    "formation": {
        "bodies": [
            {"count": 1, "length": 1.2, "width": 0.25, "hole": 0.1},
            {"count": 19, "length": 0.9, "width": 0.25, "hole": 0.1},
        ]
    },
    "path": {"pitch": 0.4, "start_turns": 8.0, "clockwise": True},
    "motion": {"lead_speed": 1.0},
    "turn": {"pitch": 1.0, "radius": 2.5, "arc_ratio": 2.0},
    "limits": {"speed_limit": 1.5},
    "uncertainty": {"sigma": 0.0, "probability_bound": 0.01, "samples": 1000, "seed": 0},
    "studies": {
        "trajectory": {"enabled": True, "t_start": 0.0, "t_end": 10.0, "dt": 1.0},
        "first_contact": {"enabled": False},
        "min_pitch": {"enabled": False, "pitch_lo": 0.2, "pitch_hi": 0.4},
        "turnaround": {"enabled": True, "t_start": -5.0, "t_end": 5.0, "dt": 1.0},
        "max_speed": {"enabled": True},
        "collision_probability": {"enabled": False},
    },
    "outputs": {"csv": True, "workbooks": "never", "figures": False, "figure_formats": ["png"], "animation": False},
}

BAD_VALUES = [
    0,
    -1,
    -1.0,
    0.0,
    1e-300,
    -1e308,
    1e308,
    1e6,
    2e8,
    -1e7,
    math.nan,
    math.inf,
    -math.inf,
    True,
    False,
    "0.55",
    "",
    "yes",
    [],
    [1.0, 2.0],
    {},
    {"x": 1},
    2**63,
    10_000_000,
]


# --- a TOML writer for the generated documents (numbers, bools, strings, lists, tables) ---------------


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        if math.isnan(v):
            return "nan"
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, list):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{" + ", ".join(f"{_key(k)} = {_toml_value(x)}" for k, x in v.items()) + "}"
    raise TypeError(type(v))


def _key(k: str) -> str:
    return k if k.replace("_", "").replace("-", "").isalnum() and k else '"' + k + '"'


def to_toml(doc: dict, prefix: str = "") -> str:
    """TOML text of ``doc``: scalars and arrays first, then sub-tables as ``[a.b]`` headers."""
    lines = [f"{_key(k)} = {_toml_value(v)}" for k, v in doc.items() if not isinstance(v, dict)]
    for k, v in doc.items():
        if isinstance(v, dict):
            name = f"{prefix}.{_key(k)}" if prefix else _key(k)
            body = to_toml(v, name)
            lines.append(f"\n[{name}]\n{body}" if body.strip() else f"\n[{name}]")
    return "\n".join(lines) + "\n"


# --- mutations ---------------------------------------------------------------------------------


def _paths(doc, prefix=()):
    """Every (path, value) of the document: tables, list items and leaves."""
    for k, v in doc.items() if isinstance(doc, dict) else enumerate(doc):
        p = (*prefix, k)
        yield p, v
        if isinstance(v, dict | list):
            yield from _paths(v, p)


def _parent(doc, path):
    node = doc
    for k in path[:-1]:
        node = node[k]
    return node


@st.composite
def mutated_documents(draw) -> bytes:
    doc = copy.deepcopy(BASE)
    for _ in range(draw(st.integers(1, 3))):
        paths = [p for p, _ in _paths(doc)]
        if not paths:
            break
        path = draw(st.sampled_from(paths))
        parent = _parent(doc, path)
        old = parent[path[-1]]
        kinds = ["plausible"] * 4 + ["value", "value", "delete", "unknown", "nest", "number"]
        kind = draw(st.sampled_from(kinds))
        if kind == "plausible":
            # A value of the right type near the old one: most such files are valid and run.
            if isinstance(old, bool):
                parent[path[-1]] = not old
            elif isinstance(old, int | float):
                parent[path[-1]] = type(old)(old * draw(st.sampled_from([0.5, 0.8, 1.25, 2.0, -1.0])))
            else:
                parent[path[-1]] = old
        elif kind == "value":
            parent[path[-1]] = draw(st.sampled_from(BAD_VALUES))
        elif kind == "number":
            parent[path[-1]] = draw(st.floats(allow_nan=True, allow_infinity=True) | st.integers(-(2**70), 2**70))
        elif kind == "delete":
            del parent[path[-1]]
        elif kind == "unknown" and isinstance(parent, dict):
            parent[draw(st.sampled_from(["bogus", "Pitch", "head-speed", "t_stop"]))] = 1.0
        elif kind == "nest":
            parent[path[-1]] = {"value": parent[path[-1]]}
    text = to_toml(doc).encode()
    damage = draw(st.sampled_from(["none"] * 8 + ["truncate", "bad-utf8", "deep", "junk"]))
    if damage == "truncate":
        text = text[: draw(st.integers(0, len(text)))]
    elif damage == "bad-utf8":
        i = draw(st.integers(0, len(text)))
        text = text[:i] + draw(st.sampled_from([b"\xff", b"\xc3", b"\xed\xa0\x80", b"\x00"])) + text[i:]
    elif damage == "deep":
        depth = draw(st.sampled_from([50, 600, 5000]))
        text += b"deep = " + b"[" * depth + b"]" * depth + b"\n"
    elif damage == "junk":
        text = draw(st.binary(max_size=200))
    return text


# --- the property --------------------------------------------------------------------------------


def _tree_digest(folder: Path) -> str:
    h = hashlib.sha256()
    for p in sorted(folder.rglob("*")):
        h.update(str(p.relative_to(folder)).encode())
        if p.is_file():
            h.update(p.read_bytes())
    return h.hexdigest()


def _call(args: list[str], capsys) -> tuple[int, str, str]:
    t0 = time.perf_counter()
    rc = main(args)
    took = time.perf_counter() - t0
    cap = capsys.readouterr()
    assert took < PER_CALL_S, f"{args} took {took:.1f} s"
    return rc, cap.out, cap.err


def _assert_clean_failure(rc: int, err: str, args, *, many_lines: bool = False) -> None:
    assert rc in (0, 2), f"exit {rc} for {args}: {err}"
    assert "Traceback" not in err, f"traceback for {args}:\n{err}"
    if rc == 2:
        lines = err.strip().splitlines()
        assert lines, f"exit 2 without a message for {args}"
        if not many_lines:
            assert len(lines) == 1, f"{len(lines)} lines for {args}:\n{err}"
        for line in lines:
            assert line.strip(), args


@pytest.fixture(scope="module")
def earlier_result(tmp_path_factory) -> Path:
    """A complete coilpath result, copied before each fuzzed run as the folder it must not damage."""
    base = tmp_path_factory.mktemp("fuzz-base")
    src = base / "base.toml"
    src.write_text(to_toml(BASE), encoding="utf-8")
    out = base / "earlier"
    assert main(["run", str(src), "--out", str(out), "--quiet"]) == 0
    return out


@pytest.fixture(autouse=True)
def _watchdog():
    # A hang fails loudly instead of stalling CI: dump every thread and exit after 10 minutes.
    faulthandler.dump_traceback_later(600, exit=True)
    yield
    faulthandler.cancel_dump_traceback_later()


def test_fuzzed_scenario_files(tmp_path, capsys, earlier_result):
    counts = {"files": 0, "valid": 0, "runs": 0, "runs_ok": 0}
    n = FUZZ_FILES * _scale()

    @settings(
        max_examples=n,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.data_too_large, HealthCheck.function_scoped_fixture],
    )
    @given(text=mutated_documents(), run_valid=st.integers(0, 5))
    def check(text: bytes, run_valid: int) -> None:
        counts["files"] += 1
        f = tmp_path / "fuzz.toml"
        f.write_bytes(text)
        rc, _, err = _call(["validate", str(f), *BUDGET], capsys)
        _assert_clean_failure(rc, err, ["validate", text[:300]], many_lines=True)
        counts["valid"] += rc == 0
        # Every refused file is also run (it must be refused the same way, before any work);
        # one valid file in six is run to the end.
        if rc == 2 or run_valid == 0:
            dest = tmp_path / "out"
            shutil.rmtree(dest, ignore_errors=True)
            shutil.copytree(earlier_result, dest, symlinks=True)
            before = _tree_digest(dest)
            rc_run, _, err_run = _call(["run", str(f), "--out", str(dest), "--quiet", *BUDGET], capsys)
            counts["runs"] += 1
            _assert_clean_failure(rc_run, err_run, ["run", text[:300]])
            if rc == 2:
                assert rc_run == 2, f"validate refused but run accepted:\n{text[:300]!r}"
            if rc_run == 2:
                assert _tree_digest(dest) == before, "a failed run changed the results folder"
            else:
                counts["runs_ok"] += 1
                assert (dest / "summary.json").is_file()

    check()
    assert counts["files"] >= n
    print(f"fuzzed scenario files: {counts}")  # shown with -s / in the CI log with -rA


# --- CLI flags ----------------------------------------------------------------------------------

FLAG_VALUES = [
    "0",
    "-1",
    "1e-9",
    "1e-300",
    "-1e308",
    "1e308",
    "1e6",
    "2e8",
    "nan",
    "inf",
    "-inf",
    "abc",
    "",
    "true",
    "0x10",
    "1,5",
    "99999",
]

#: Values a user might well give: many invocations with them succeed.
PLAUSIBLE = ["0.5", "0.6", "1", "1.5", "2", "3", "4.2", "5", "10", "-5", "20", "60"]

COMMANDS: dict[str, list[str]] = {
    "trajectory": ["--start", "--end", "--step", "--pitch", "--speed", "--theta"],
    "contact": ["--pitch", "--speed", "--theta", "--t-max"],
    "min-pitch": ["--radius", "--pitch-lo", "--pitch-hi", "--theta"],
    "turnaround": ["--pitch", "--radius", "--ratio", "--speed", "--start", "--end", "--step", "--entry-radius"],
    "max-speed": ["--pitch", "--radius", "--ratio", "--limit"],
    "run": ["--max-memory", "--max-seconds"],
    "validate": ["--max-memory", "--max-seconds"],
    "sweep": ["--scheduler", "--workers"],
    "design": ["--population", "--generations", "--seed", "--objective", "--algorithm", "--workers"],
}


@st.composite
def invocations(draw) -> tuple[str, list[str]]:
    cmd = draw(st.sampled_from(sorted(COMMANDS)))
    flags = COMMANDS[cmd]
    args: list[str] = []
    for flag in draw(st.lists(st.sampled_from(flags), min_size=1, max_size=3, unique=True)):
        value = draw(st.sampled_from(PLAUSIBLE) | st.sampled_from(FLAG_VALUES) | st.floats().map(repr))
        args += [flag, value]
    if draw(st.integers(0, 9)) == 0:
        args.append(draw(st.sampled_from(["--bogus", "-x", "--out"])))
    return cmd, args


def test_fuzzed_cli_flags(tmp_path, capsys, earlier_result):
    counts = {"calls": 0, "ok": 0}
    n = FUZZ_CLI * _scale()
    scenario = tmp_path / "s.toml"
    scenario.write_text(to_toml(BASE), encoding="utf-8")

    @settings(
        max_examples=n,
        deadline=None,
        database=None,
        suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
    )
    @given(inv=invocations())
    def check(inv) -> None:
        cmd, flags = inv
        counts["calls"] += 1
        dest = tmp_path / "out"
        shutil.rmtree(dest, ignore_errors=True)
        shutil.copytree(earlier_result, dest, symlinks=True)
        before = _tree_digest(dest)
        args = [cmd]
        if cmd in ("run", "validate", "sweep", "design"):
            args.append(str(scenario))
        if cmd == "design":
            # Bound the GA: flags drawn later override these.
            args += ["--population", "4", "--generations", "1", "--workers", "1"]
        args += flags
        if cmd != "validate":
            args += ["--out", str(dest), "--quiet"]
        if "--max-seconds" not in flags and cmd not in ("sweep", "design"):
            args += BUDGET
        rc, _, err = _call(args, capsys)
        _assert_clean_failure(rc, err, args, many_lines=cmd == "validate")
        counts["ok"] += rc == 0
        if rc != 0:
            assert _tree_digest(dest) == before, f"a failed {args} changed the results folder"

    check()
    assert counts["calls"] >= n
    print(f"fuzzed CLI invocations: {counts}")
