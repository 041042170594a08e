"""Reading scenario files, bounded: the file, its TOML, its nesting, then the model.

At most :data:`MAX_FILE_BYTES` are read (so ``/dev/zero`` is refused at once),
nesting and dotted keys are limited before the TOML parser sees the text (so no input
can exhaust the recursion limit or the parser's time), and every problem is reported
as one line naming the file and the field path (or line).

Examples
--------
>>> parse_scenario('name = "short"\\n[turn]\\nradius = 4.0').turn.radius
4.0
>>> load_scenario(None).name
'default'
"""

from __future__ import annotations

import re
import stat
from pathlib import Path
from typing import Any

from .messages import ScenarioError
from .model import MAX_DEPTH, Scenario, default_scenario, validation_problems

__all__ = ["MAX_FILE_BYTES", "load_scenario", "parse_scenario"]

#: Largest scenario file read (bytes). Real scenarios are a few KiB; the cap bounds
#: the parser's time and memory and makes ``validate /dev/zero`` answer at once.
MAX_FILE_BYTES = 1 << 20


# What changes the scanner's state outside strings: string openers, comments, brackets,
# separators of key runs, and dots (parts of dotted keys).
_SPECIAL = re.compile(r"\"\"\"|'''|[\"'#\[\]{}=,\n.]")
_BASIC_REST = re.compile(r'(?:[^"\\\n]|\\.)*"')
_ML_BASIC_REST = re.compile(r'(?:[^"\\]|\\.|"(?!""))*""""{0,2}', re.S)


def _structure_problem(text: str) -> str | None:
    """A nesting or dotted-key problem found by a linear scan, before tomllib sees the text.

    Strings and comments are skipped; outside them, the depth of ``[``/``{`` and the
    number of dots in one key (a run between ``=``, ``,``, brackets and line ends)
    must stay within :data:`MAX_DEPTH`. A number or date has at most one dot and is
    always its own run, so valid scenarios never come near the limit.
    """
    depth = dots = 0
    pos = 0
    n = len(text)
    while pos < n:
        m = _SPECIAL.search(text, pos)
        if m is None:
            return None
        tok, pos = m.group(), m.end()
        if tok == '"""':
            r = _ML_BASIC_REST.match(text, pos)
            pos = r.end() if r else n
        elif tok == "'''":
            end = text.find("'''", pos)
            pos = n if end < 0 else end + 3
            while pos < n and text[pos] == "'" and pos - end < 5:
                pos += 1
        elif tok == '"':
            r = _BASIC_REST.match(text, pos)
            pos = r.end() if r else pos
        elif tok == "'":
            end = text.find("'", pos)
            pos = n if end < 0 else end + 1
        elif tok == "#":
            end = text.find("\n", pos)
            pos = n if end < 0 else end
        elif tok in "[{":
            depth, dots = depth + 1, 0
            if depth > MAX_DEPTH:
                line = text.count("\n", 0, pos) + 1
                return f"nested more than {MAX_DEPTH} levels deep (arrays or inline tables) at line {line}"
        elif tok in "]}":
            depth, dots = max(depth - 1, 0), 0
        elif tok == ".":
            dots += 1
            if dots >= MAX_DEPTH:
                line = text.count("\n", 0, pos) + 1
                return f"a dotted key with more than {MAX_DEPTH} parts at line {line}"
        else:  # = , newline
            dots = 0
    return None


def _depth(data: Any) -> int:
    """Nesting depth of parsed data (dicts and lists), without recursion."""
    deepest, stack = 0, [(data, 1)]
    while stack:
        node, d = stack.pop()
        deepest = max(deepest, d)
        if d > MAX_DEPTH + 1:
            break
        children = node.values() if isinstance(node, dict) else node if isinstance(node, list) else ()
        stack.extend((c, d + 1) for c in children if isinstance(c, dict | list))
    return deepest


def parse_scenario(text: str, source: str = "scenario") -> Scenario:
    """Parse and validate TOML text. Raises :class:`ScenarioError` listing every problem.

    Text longer than :data:`MAX_FILE_BYTES` characters, nesting deeper than
    :data:`~coilpath.scenario.model.MAX_DEPTH` and dotted keys with more parts are
    refused before parsing.

    Examples
    --------
    >>> parse_scenario("[studies.min_pitch]\\nenabled = false").studies.min_pitch.enabled
    False
    >>> parse_scenario("a = " + "[" * 100 + "]" * 100, "deep.toml")
    Traceback (most recent call last):
        ...
    coilpath.scenario.messages.ScenarioError: deep.toml: nested more than 32 levels deep (arrays or inline tables) ...
    """
    if len(text) > MAX_FILE_BYTES:
        raise ScenarioError([f"{source}: larger than {MAX_FILE_BYTES >> 20} MiB: not a scenario file"])
    problem = _structure_problem(text)
    if problem is not None:
        raise ScenarioError([f"{source}: {problem}"])
    import tomllib  # here, not at import: the default scenario (no file) never parses TOML (~8 ms of start-up)

    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        msg = str(e)
        if msg.endswith("(at end of document)"):  # the file stops inside a statement: say where it ends
            msg = msg.removesuffix(" (at end of document)")
            line = text.count("\n") + 1 - text.endswith("\n")
            raise ScenarioError(
                [f"{source}: TOML syntax error at the end of the file (line {line}), truncated?: {msg}"]
            ) from None
        raise ScenarioError([f"{source}: TOML syntax error: {msg}"]) from None
    except RecursionError:  # pragma: no cover - _structure_problem bounds the depth first
        raise ScenarioError([f"{source}: nested too deeply: allowed at most {MAX_DEPTH} levels"]) from None
    except ValueError as e:  # tomllib lets int() errors through: more than 4300 digits
        detail = "an integer with too many digits" if "digits" in str(e) else str(e)
        raise ScenarioError([f"{source}: cannot read a value: {detail}"]) from None
    if _depth(data) > MAX_DEPTH + 1:
        raise ScenarioError([f"{source}: nested more than {MAX_DEPTH} levels deep"])
    problems = validation_problems(data, source)
    if problems:
        raise ScenarioError(problems)
    return Scenario.model_validate(data)


def _shown(p: Path) -> str:
    """``p`` for a message on one short line: control characters escaped, a very long path shortened."""
    text = re.sub(r"[\x00-\x1f\x7f]", lambda m: f"\\x{ord(m.group()):02x}", str(p))
    return text if len(text) <= 160 else f"{text[:100]}…{text[-50:]}"


def _read_bounded(p: Path) -> bytes:
    """At most ``MAX_FILE_BYTES + 1`` bytes of ``p``; :class:`ScenarioError` for what is not a readable file."""
    try:
        st = p.stat()
    except OSError as e:
        raise ScenarioError([f"{_shown(p)}: cannot read the scenario file: {e.strerror or e}"]) from None
    except ValueError as e:  # e.g. an embedded NUL character
        raise ScenarioError([f"{_shown(p)}: cannot read the scenario file: {e}"]) from None
    if stat.S_ISDIR(st.st_mode):
        raise ScenarioError([f"{_shown(p)}: is a folder, not a scenario file"])
    if stat.S_ISREG(st.st_mode) and st.st_size > MAX_FILE_BYTES:
        size = f"{st.st_size:,} bytes"
        raise ScenarioError([f"{_shown(p)}: larger than {MAX_FILE_BYTES >> 20} MiB ({size}): not a scenario file"])
    try:
        # Devices and pipes (/dev/zero, <(…)) have no size: read one byte past the cap, never more.
        with p.open("rb") as f:
            data = f.read(MAX_FILE_BYTES + 1)
    except OSError as e:
        raise ScenarioError([f"{_shown(p)}: cannot read the scenario file: {e.strerror or e}"]) from None
    if len(data) > MAX_FILE_BYTES:
        raise ScenarioError([f"{_shown(p)}: larger than {MAX_FILE_BYTES >> 20} MiB: not a scenario file"])
    return data


def load_scenario(path: Path | str | None) -> Scenario:
    """Load a scenario file; ``None`` gives the default scenario.

    Raises :class:`ScenarioError` for a missing file, a folder, a file larger than
    :data:`MAX_FILE_BYTES`, an empty file, text that is not UTF-8, TOML errors and
    every field that does not validate.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> _ = (tmp / "uav.toml").write_text('name = "uav"\\n[motion]\\nlead_speed = 0.8\\n', encoding="utf-8")
    >>> load_scenario(tmp / "uav.toml").motion.lead_speed
    0.8
    >>> _ = (tmp / "empty.toml").write_text("")
    >>> load_scenario(tmp / "empty.toml")
    Traceback (most recent call last):
        ...
    coilpath.scenario.messages.ScenarioError: .../empty.toml: the file is empty: write at least name = "..." ...
    >>> shutil.rmtree(tmp)
    """
    if path is None:
        return default_scenario()  # valid by construction: no validator is built
    p = Path(path)
    data = _read_bounded(p)
    source = _shown(p)
    if not data.strip():
        raise ScenarioError(
            [f'{source}: the file is empty: write at least name = "..." (or give no file for the default scenario)']
        )
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as e:
        line = data.count(b"\n", 0, e.start) + 1
        at_ = f"byte 0x{data[e.start]:02x} at offset {e.start} (line {line})"
        raise ScenarioError([f"{source}: not UTF-8 text: {at_} cannot be decoded"]) from None
    return parse_scenario(text.removeprefix("\ufeff"), source)  # a byte-order mark is not TOML
