"""Safe publishing of result folders: coilpath never destroys a file it did not write.

Every command that writes uses the same two steps:

1. :func:`check_output` runs at the start of the command, before any computation. It
   accepts a folder that does not exist, an empty folder, or a folder coilpath wrote
   earlier, and refuses anything else with an :class:`OutputError` naming the folder
   and the reason.
2. :func:`staged_output` yields a staging folder beside the target. When the block
   succeeds, a manifest (:data:`MANIFEST`) listing every file written is added, and the
   staging folder replaces the target as a whole in one atomic exchange.

Rules
-----
* A folder is *coilpath's* when it holds a valid :data:`MANIFEST` and every entry in it
  is listed there with the size coilpath wrote (a file a user added, a file whose size
  changed, a symbolic link inside, or an unreadable manifest make it *not ours*).
* Refused outright: the current folder (``.``, ``''``) and its ancestors, the home
  folder, the root of a file system, a mount point, a file, and a symbolic link (even
  to a folder coilpath wrote): coilpath replaces its output folder as a whole and will
  not replace a link nor follow it to replace what it points to. Links in the *parent*
  path are fine.
* Staging happens in the target's parent: a lock file ``.coilpath-<id>.lock`` (JSON
  naming the pid, its start time, the host and the target) is created first, then the
  folder ``.coilpath-<id>.stage``. On Linux the swap is one
  ``renameat2(RENAME_EXCHANGE)``, so the target is at every instant either the earlier
  complete result or the new one. Elsewhere (or on file systems without the exchange)
  the old result is renamed to ``.coilpath-<id>.old`` and the staged folder into place;
  a kill between the two renames is repaired on the next run into the same parent,
  which renames the old result back.
* Stale staging of a killed run (a lock whose process is gone) is removed by the next
  :func:`check_output` into the same parent. Only names that match a coilpath lock are
  ever touched.

Signal handlers may call :func:`interrupt`: it raises :class:`KeyboardInterrupt` at
once, or, during the few file-system calls of the swap and the clean-up, when they end,
so that an interrupt never leaves a half-done swap behind.

Examples
--------
>>> import pathlib, shutil, tempfile
>>> tmp = pathlib.Path(tempfile.mkdtemp())
>>> target = check_output(tmp / "results")  # 1. before any work: a new folder is fine
>>> with staged_output(target, command="demo") as stage:  # 2. write, then publish as a whole
...     _ = (stage / "table.csv").write_text("x\\n1\\n")
>>> sorted(p.name for p in (tmp / "results").iterdir())
['.coilpath-manifest.json', 'table.csv']
>>> sorted(p.name for p in tmp.iterdir())  # no staging or lock left beside it
['results']
>>> shutil.rmtree(tmp)
"""

from __future__ import annotations

import contextlib
import datetime as _dt
import errno
import json
import os
import re
import shutil
import socket
import stat
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path

from .errors import CoilpathError

__all__ = [
    "MANIFEST",
    "OutputError",
    "OutputTarget",
    "check_output",
    "interrupt",
    "read_manifest",
    "staged_output",
]

#: Name of the manifest that marks a folder as written by coilpath.
MANIFEST = ".coilpath-manifest.json"

# A manifest or lock larger than this is not one of ours (and is not read into memory).
_MANIFEST_MAX_BYTES = 16 * 2**20
_LOCK_MAX_BYTES = 4096
# A lock that cannot be parsed is only trusted to be stale after this long (s): the
# process that creates one writes it in a single call right after creating it.
_GARBLED_LOCK_AGE_S = 600.0
# Room the staging paths need beyond the target's parent: "/.coilpath-<16 hex>.stage"
# plus the deepest file coilpath writes inside ("figures/speed_heatmap.png", ...).
_STAGING_PATH_ROOM = 96

_LOCK_RE = re.compile(r"\.coilpath-([0-9a-f]{16})\.lock")


class OutputError(CoilpathError):
    """The output folder cannot be written, or is not coilpath's to replace."""


def _show(given: str) -> str:
    """The folder as the user gave it, quoted, shortened if very long."""
    s = given if len(given) <= 80 else given[:60] + "…" + given[-12:]
    return repr(s)


@dataclass(frozen=True)
class OutputTarget:
    """An output folder that passed :func:`check_output` (path-like).

    Attributes
    ----------
    path : Path
        Absolute path of the folder (links in the parent path are not resolved).
    given : str
        The folder as the caller gave it, for messages.

    Examples
    --------
    >>> import os, tempfile
    >>> given = os.path.join(tempfile.gettempdir(), "coilpath-example-results")
    >>> t = check_output(given)
    >>> t.path.is_absolute(), str(t) == given, os.fspath(t) == str(t.path)
    (True, True, True)
    """

    path: Path
    given: str

    def __fspath__(self) -> str:
        return str(self.path)

    def __str__(self) -> str:
        return self.given


# ----------------------------------------------------------------------------- signals


class _Deferral:
    depth = 0
    pending = False


def interrupt() -> None:
    """Raise :class:`KeyboardInterrupt` now, or at the end of a swap in progress.

    Meant for signal handlers (``coilpath.cli.main`` installs them for SIGINT,
    SIGTERM and SIGHUP): a swap or clean-up that has started finishes first.
    """
    if _Deferral.depth:
        _Deferral.pending = True
        return
    raise KeyboardInterrupt


@contextlib.contextmanager
def _uninterrupted() -> Iterator[None]:
    _Deferral.depth += 1
    try:
        yield
    finally:
        _Deferral.depth -= 1
        if _Deferral.depth == 0 and _Deferral.pending:
            _Deferral.pending = False
            raise KeyboardInterrupt


# ------------------------------------------------------------------- atomic renames


_AT_FDCWD = -100
_RENAME_NOREPLACE = 1
_RENAME_EXCHANGE = 2
_UNSUPPORTED = {errno.ENOSYS, errno.EINVAL, errno.EOPNOTSUPP, getattr(errno, "ENOTSUP", errno.EOPNOTSUPP)}


def _token() -> str:
    """16 random hex digits naming a run's private files: ``secrets.token_hex(8)``'s ``os.urandom``
    without importing :mod:`secrets` (hashlib and OpenSSL, ~3 ms of every command's start-up)."""
    return os.urandom(8).hex()


def _load_renameat2():
    """libc's ``renameat2`` through ctypes, or ``None`` where it does not exist."""
    if not sys.platform.startswith("linux"):
        return None
    try:
        import ctypes

        libc = ctypes.CDLL(None, use_errno=True)
        fn = libc.renameat2
    except (OSError, AttributeError, ImportError):  # pragma: no cover - old glibc, musl without it
        return None
    fn.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_uint]
    fn.restype = ctypes.c_int

    def call(src: Path, dst: Path, flags: int) -> int:
        """0 on success, else the errno."""
        rc = fn(_AT_FDCWD, os.fsencode(src), _AT_FDCWD, os.fsencode(dst), flags)
        return 0 if rc == 0 else ctypes.get_errno()

    return call


# Tests set this to None to exercise the two-rename scheme used where the exchange is missing.
_RENAMEAT2 = _load_renameat2()


def _exchange(a: Path, b: Path) -> bool:
    """Swap the folders ``a`` and ``b`` atomically; ``False`` where the platform cannot."""
    if _RENAMEAT2 is None:
        return False
    e = _RENAMEAT2(a, b, _RENAME_EXCHANGE)
    if e == 0:
        return True
    if e in _UNSUPPORTED:
        return False
    raise OSError(e, os.strerror(e), str(b))


def _rename_noreplace(src: Path, dst: Path) -> None:
    """Rename ``src`` to ``dst``; :class:`FileExistsError` if ``dst`` exists (atomic on Linux)."""
    if _RENAMEAT2 is not None:
        e = _RENAMEAT2(src, dst, _RENAME_NOREPLACE)
        if e == 0:
            return
        if e not in _UNSUPPORTED:
            raise OSError(e, os.strerror(e), str(dst))
    if os.path.lexists(dst):
        raise FileExistsError(errno.EEXIST, os.strerror(errno.EEXIST), str(dst))
    os.rename(src, dst)


# ----------------------------------------------------------------------- manifests


def _tree(folder: Path) -> tuple[dict[str, int], list[str]]:
    """Regular files (relative POSIX path -> size) and sub-folders under ``folder``, without the manifest."""
    files: dict[str, int] = {}
    dirs: list[str] = []
    stack = [(folder, "")]
    while stack:
        d, rel = stack.pop()
        with os.scandir(d) as it:
            for e in it:
                r = f"{rel}{e.name}"
                if r == MANIFEST:
                    continue
                st = e.stat(follow_symlinks=False)
                if stat.S_ISDIR(st.st_mode):
                    dirs.append(r)
                    stack.append((Path(e.path), r + "/"))
                else:
                    files[r] = st.st_size
    return dict(sorted(files.items())), sorted(dirs)


def _write_manifest(stage: Path, command: str | None, run_id: str) -> None:
    from . import __version__

    files, dirs = _tree(stage)
    doc = {
        "tool": "coilpath",
        "version": __version__,
        "command": command,
        "id": run_id,
        "written": _dt.datetime.now(_dt.UTC).isoformat(timespec="seconds"),
        "files": [{"path": p, "bytes": n} for p, n in files.items()],
        "dirs": dirs,
    }
    with open(stage / MANIFEST, "w", encoding="utf-8") as fh:
        json.dump(doc, fh, ensure_ascii=False, indent=1)
        fh.write("\n")


def _valid_rel(p: object) -> bool:
    if not isinstance(p, str) or not p or p.startswith("/") or "\\" in p or "\0" in p:
        return False
    return all(part not in ("", ".", "..") for part in p.split("/"))


def read_manifest(folder: Path | str) -> dict | None:
    """The manifest of a folder coilpath wrote, or ``None`` if it has no valid one.

    Returns
    -------
    dict or None
        ``{"tool", "version", "command", "id", "written", "files": [{"path", "bytes"}], "dirs"}``.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> with staged_output(tmp / "r", command="demo") as stage:
    ...     _ = (stage / "a.csv").write_text("1\\n")
    >>> m = read_manifest(tmp / "r")
    >>> m["tool"], m["command"], m["files"]
    ('coilpath', 'demo', [{'path': 'a.csv', 'bytes': 2}])
    >>> read_manifest(tmp) is None  # a folder coilpath did not write
    True
    >>> shutil.rmtree(tmp)
    """
    doc = _read_coilpath_json(Path(folder) / MANIFEST, _MANIFEST_MAX_BYTES)
    if doc is None:
        return None
    files, dirs = doc.get("files"), doc.get("dirs", [])
    if not isinstance(files, list) or not isinstance(dirs, list):
        return None
    for f in files:
        if not (isinstance(f, dict) and _valid_rel(f.get("path"))):
            return None
        n = f.get("bytes")
        if not isinstance(n, int) or isinstance(n, bool) or n < 0:
            return None
    if not all(_valid_rel(d) for d in dirs):
        return None
    return doc


def _why_not_ours(folder: Path) -> str | None:
    """``None`` if ``folder`` (an existing real folder) is empty or entirely coilpath's, else why not."""
    try:
        with os.scandir(folder) as it:
            first = next(it, None)
    except OSError as e:
        return f"it cannot be read ({e.strerror or e})"
    if first is None:
        return None
    doc = read_manifest(folder)
    if doc is None:
        if os.path.lexists(folder / MANIFEST):
            return f"its {MANIFEST} is not a valid coilpath manifest"
        name = first.name if first.name != MANIFEST else "files"
        return f"it holds {name!r} and no {MANIFEST}, so coilpath did not write it"
    files = {f["path"]: f["bytes"] for f in doc["files"]}
    dirs = set(doc.get("dirs", []))
    for p in files:
        parts = p.split("/")
        dirs.update("/".join(parts[:i]) for i in range(1, len(parts)))
    # Depth-first, stopping at the first foreign entry: a big foreign folder costs little.
    stack = [(folder, "")]
    while stack:
        d, rel = stack.pop()
        try:
            with os.scandir(d) as it:
                entries = list(it)
        except OSError as e:
            return f"{rel or '.'!r} cannot be read ({e.strerror or e})"
        for e in entries:
            r = f"{rel}{e.name}"
            if r == MANIFEST:
                continue
            try:
                st = e.stat(follow_symlinks=False)
            except OSError as err:
                return f"{r!r} cannot be read ({err.strerror or err})"
            if stat.S_ISDIR(st.st_mode):
                if r not in dirs:
                    return f"it holds the folder {r!r}, which coilpath did not write"
                stack.append((Path(e.path), r + "/"))
            elif stat.S_ISREG(st.st_mode):
                if r not in files:
                    return f"it holds {r!r}, which coilpath did not write"
                if st.st_size != files[r]:
                    return f"{r!r} has changed since coilpath wrote it"
            else:
                return f"it holds {r!r}, which is not a file coilpath wrote"
    return None


# ----------------------------------------------------------------- locks and staging


def _boot_id() -> str | None:
    try:
        with open("/proc/sys/kernel/random/boot_id", encoding="ascii") as fh:
            return fh.read().strip()
    except OSError:
        return None


def _proc_stat(pid: int) -> tuple[str, int] | None:
    """(state, start time in clock ticks since boot) of a Linux process, or ``None``."""
    try:
        with open(f"/proc/{pid}/stat", encoding="ascii", errors="replace") as fh:
            text = fh.read()
    except OSError:
        return None
    fields = text[text.rfind(")") + 2 :].split()
    try:
        return fields[0], int(fields[19])
    except (IndexError, ValueError):
        return None


def _identity() -> dict:
    pid = os.getpid()
    ps = _proc_stat(pid)
    return {
        "tool": "coilpath",
        "pid": pid,
        "start": None if ps is None else ps[1],
        "boot": _boot_id(),
        "host": socket.gethostname(),
    }


def _alive(info: dict) -> bool:
    """Whether the process that wrote a lock may still be running (``True`` when it cannot be told)."""
    pid = info.get("pid")
    if not isinstance(pid, int) or isinstance(pid, bool) or pid <= 0:
        return False
    if info.get("host") != socket.gethostname():
        return True  # another machine sharing this folder: its processes cannot be seen from here
    boot = _boot_id()
    if boot is not None and info.get("boot") not in (None, boot):
        return False  # written before the last reboot
    if os.name == "nt":  # pragma: no cover - os.kill(pid, 0) would terminate the process there
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # exists, belongs to another user
    except OSError:
        return True
    ps = _proc_stat(pid)
    if ps is None:
        return True
    state, start = ps
    if state == "Z":
        return False  # killed, not yet reaped
    return info.get("start") is None or info["start"] == start  # a different start: the pid was reused


def _read_coilpath_json(path: Path, max_bytes: int) -> dict | None:
    """A small JSON object that coilpath wrote (``"tool": "coilpath"``) at ``path``, else ``None``.

    A link, a non-file, a file over ``max_bytes`` or anything unreadable is not ours.
    """
    try:
        st = os.lstat(path)
        if not stat.S_ISREG(st.st_mode) or st.st_size > max_bytes:
            return None
        with open(path, encoding="utf-8") as fh:
            doc = json.load(fh)
    except (OSError, ValueError, RecursionError):
        return None
    return doc if isinstance(doc, dict) and doc.get("tool") == "coilpath" else None


def _read_lock(path: Path) -> dict | None:
    return _read_coilpath_json(path, _LOCK_MAX_BYTES)


def _remove_tree(p: Path) -> None:
    if os.path.islink(p) or os.path.isfile(p):
        with contextlib.suppress(OSError):
            os.unlink(p)
    elif os.path.isdir(p):
        shutil.rmtree(p, ignore_errors=True)


def _clean_stale(parent: Path) -> None:
    """Remove the staging of killed runs in ``parent``; put back a result a kill left aside.

    Only entries named after a coilpath lock whose process is gone are touched.
    """
    try:
        with os.scandir(parent) as it:
            locks = [(e.name, Path(e.path)) for e in it if _LOCK_RE.fullmatch(e.name)]
    except OSError:
        return
    for name, lock in locks:
        info = _read_lock(lock)
        if info is None:
            try:
                if time.time() - os.lstat(lock).st_mtime < _GARBLED_LOCK_AGE_S:
                    continue  # may be a lock being written right now
            except OSError:
                continue
            info = {}
        elif _alive(info):
            continue
        token = _LOCK_RE.fullmatch(name).group(1)
        stage, old = parent / f".coilpath-{token}.stage", parent / f".coilpath-{token}.old"
        target = info.get("target")
        if isinstance(target, str) and _valid_rel(target) and "/" not in target:
            dest = parent / target
            # Killed between the two renames of the fallback swap: the earlier result is intact.
            if os.path.isdir(old) and not os.path.islink(old) and not os.path.lexists(dest):
                with contextlib.suppress(OSError):
                    os.rename(old, dest)
        _remove_tree(stage)
        _remove_tree(old)
        if not os.path.lexists(stage) and not os.path.lexists(old):
            with contextlib.suppress(OSError):
                os.unlink(lock)


def _probe_writable(folder: Path) -> str | None:
    """``None`` if a file can be created in ``folder`` (tried, then removed), else the reason."""
    if not os.access(folder, os.W_OK | os.X_OK):
        return "permission denied"
    probe = folder / f".coilpath-probe-{_token()}"
    try:
        fd = os.open(probe, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except OSError as e:
        return e.strerror or str(e)
    os.close(fd)
    with contextlib.suppress(OSError):
        os.unlink(probe)
    return None


def _name_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_NAME_MAX"))
    except (OSError, ValueError, AttributeError):  # pragma: no cover - platforms without pathconf
        return 255


def _path_max(folder: Path) -> int:
    try:
        return int(os.pathconf(folder, "PC_PATH_MAX"))
    except (OSError, ValueError, AttributeError):  # pragma: no cover
        return 4096


def check_output(out_dir: Path | str | OutputTarget) -> OutputTarget:
    """Check that ``out_dir`` may be replaced by a coilpath result, before any work.

    Also removes the staging of earlier killed runs in the same parent folder.

    Parameters
    ----------
    out_dir : path or OutputTarget
        The folder. ``~`` is expanded. Accepted when it does not exist (its parents are
        created when the result is published), is an empty folder, or is a folder
        coilpath wrote (every entry listed in its :data:`MANIFEST`).

    Returns
    -------
    OutputTarget

    Raises
    ------
    OutputError
        For the current folder or an ancestor of it, the home folder, a file-system
        root or mount point, a symbolic link, a file, a folder holding anything
        coilpath did not write, a name longer than the file system allows, or a parent
        that cannot be written. The message names the folder and the reason.

    Examples
    --------
    >>> import pathlib, shutil, tempfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> (tmp / "mine").mkdir()
    >>> _ = (tmp / "mine" / "notes.txt").write_text("a user's file")
    >>> check_output(tmp / "mine")
    Traceback (most recent call last):
        ...
    coilpath.output.OutputError: output folder '.../mine' is not coilpath's: it holds 'notes.txt' and no ...
    >>> check_output(".")
    Traceback (most recent call last):
        ...
    coilpath.output.OutputError: output folder '.' is the current folder; coilpath replaces its output folder ...
    >>> check_output(tmp / "new").path == tmp / "new"  # a folder that does not exist yet
    True
    >>> shutil.rmtree(tmp)
    """
    given = out_dir.given if isinstance(out_dir, OutputTarget) else os.fspath(out_dir)
    if isinstance(given, bytes):
        given = os.fsdecode(given)
    shown = _show(given)

    def refuse(why: str) -> OutputError:
        return OutputError(
            f"output folder {shown} {why}; coilpath replaces its output folder as a whole, so give a new or "
            "empty folder, or one coilpath wrote"
        )

    def cannot(why: str) -> OutputError:
        return OutputError(f"output folder {shown} cannot be written: {why}")

    if given.strip() == "":
        raise refuse("is empty, which means the current folder")
    if "\0" in given:
        raise cannot("the name contains a NUL character")
    # A target checked earlier keeps its absolute path, whatever the current folder is now.
    path = out_dir.path if isinstance(out_dir, OutputTarget) else Path(os.path.abspath(os.path.expanduser(given)))
    if path.parent == path:
        raise refuse("is the root of the file system")
    try:
        cwd = Path(os.getcwd())
    except OSError:  # the current folder was removed
        cwd = None
    # Compared both as given and with links resolved: the current folder is reported without links.
    forms = {path, Path(os.path.realpath(path))}
    if cwd is not None and cwd in forms:
        raise refuse("is the current folder")
    if cwd is not None and forms & set(cwd.parents):
        raise refuse("contains the current folder")
    home = os.path.expanduser("~")
    if os.path.isabs(home) and forms & {Path(home), Path(os.path.realpath(home))}:
        raise refuse("is the home folder")

    if os.path.isdir(path.parent):
        # Before judging the target: a run killed in the middle of the fallback swap is put back.
        _clean_stale(path.parent)
    # The nearest existing ancestor: names below it will be created, so they must fit.
    anc = path
    missing: list[str] = []
    while not os.path.lexists(anc):
        missing.append(anc.name)
        anc = anc.parent
    if missing:
        if not os.path.isdir(anc):
            raise cannot(f"{str(anc)!r} is not a folder")
        limit = _name_max(anc)
        for name in reversed(missing):
            n = len(os.fsencode(name))
            if n > limit:
                what = "its name" if name == path.name else f"the folder name {_show(name)}"
                raise cannot(f"{what} is {n} bytes, longer than the {limit} this file system allows")
    if len(os.fsencode(str(path))) + _STAGING_PATH_ROOM > _path_max(anc if missing else path.parent):
        raise cannot("the path is longer than this file system allows")

    if not missing:
        if os.path.islink(path):
            raise refuse("is a symbolic link")
        if os.path.lexists(path) and not os.path.isdir(path):
            raise cannot("it exists and is not a folder")
        if os.path.isdir(path):
            if os.path.ismount(path):
                raise refuse("is a mount point")
            why = _why_not_ours(path)
            if why is not None:
                raise refuse(f"is not coilpath's: {why}")
    why = _probe_writable(anc if missing else path.parent)
    if why is not None:
        raise cannot(f"{str(anc if missing else path.parent)!r} is not writable ({why})")
    return OutputTarget(path=path, given=given)


def _make_parents(folder: Path) -> list[Path]:
    """``mkdir -p folder``; returns the folders created, deepest last."""
    created: list[Path] = []
    todo = []
    p = folder
    while not os.path.lexists(p):
        todo.append(p)
        p = p.parent
    for d in reversed(todo):
        try:
            os.mkdir(d)
        except FileExistsError:
            continue
        created.append(d)
    return created


@contextlib.contextmanager
def staged_output(out_dir: Path | str | OutputTarget, *, command: str | None = None) -> Iterator[Path]:
    """Stage files beside ``out_dir`` and let them replace it, as a whole, only if the block succeeds.

    Parameters
    ----------
    out_dir : path or OutputTarget
        Destination folder, checked again by :func:`check_output` (it may have changed
        since the command's first check).
    command : str, optional
        The command that writes, recorded in the manifest.

    Yields
    ------
    Path
        The staging folder to write into. If the block raises, it is removed and
        ``out_dir`` is untouched. Otherwise the manifest is added and the staging
        folder takes the place of ``out_dir`` in one atomic exchange (Linux), the
        earlier result is removed.

    Raises
    ------
    OutputError
        The folder is refused (see :func:`check_output`), cannot be written, or has
        become not coilpath's while the block ran (the new result is then discarded).

    Examples
    --------
    A block that fails leaves the earlier result as it was:

    >>> import pathlib, shutil, tempfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> with staged_output(tmp / "r") as stage:
    ...     _ = (stage / "old.csv").write_text("1\\n")
    >>> with staged_output(tmp / "r") as stage:
    ...     _ = (stage / "new.csv").write_text("2\\n")
    ...     raise RuntimeError("the study failed")
    Traceback (most recent call last):
        ...
    RuntimeError: the study failed
    >>> sorted(p.name for p in (tmp / "r").iterdir()), sorted(p.name for p in tmp.iterdir())
    (['.coilpath-manifest.json', 'old.csv'], ['r'])
    >>> shutil.rmtree(tmp)
    """
    target = check_output(out_dir)
    out, parent = target.path, target.path.parent
    shown = _show(target.given)
    token = _token()
    lock = parent / f".coilpath-{token}.lock"
    stage = parent / f".coilpath-{token}.stage"
    old = parent / f".coilpath-{token}.old"
    created: list[Path] = []
    published = False
    try:
        try:
            with _uninterrupted():
                created = _make_parents(parent)
                info = {**_identity(), "target": out.name, "created": time.time()}
                fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o644)
                try:
                    os.write(fd, json.dumps(info).encode("utf-8"))  # one call: never half a lock
                finally:
                    os.close(fd)
                os.mkdir(stage, 0o777)  # the usual mode (umask applies), not a private temp folder
        except OSError as e:
            raise OutputError(f"output folder {shown} cannot be written: {e.strerror or e}") from None
        yield stage
        try:
            with _uninterrupted():
                _write_manifest(stage, command, token)
                _publish(stage, old, target)
                published = True
        except OSError as e:
            raise OutputError(f"output folder {shown} cannot be written: {e.strerror or e}") from None
    finally:
        # Remove what is left under the staging names: the unpublished result, or the
        # earlier one after the exchange. The lock goes last, so a kill in between leaves
        # something the next run recognises and removes.
        with _uninterrupted():
            _remove_tree(stage)
            _remove_tree(old)
            if not os.path.lexists(stage) and not os.path.lexists(old):
                with contextlib.suppress(OSError):
                    os.unlink(lock)
            if not published:
                for d in reversed(created):
                    with contextlib.suppress(OSError):
                        os.rmdir(d)


def _publish(stage: Path, old: Path, target: OutputTarget) -> None:
    """Put ``stage`` in the place of ``target``; the earlier result ends up under a staging name."""
    out = target.path
    shown = _show(target.given)
    if not os.path.lexists(out):
        try:
            _rename_noreplace(stage, out)
            return
        except FileExistsError:
            pass  # created while the block ran: judge it like any existing folder
    if os.path.islink(out) or not os.path.isdir(out):
        raise OutputError(
            f"output folder {shown} was replaced by a file or link while coilpath ran; the new result is discarded"
        )
    why = _why_not_ours(out)
    if why is not None:
        raise OutputError(f"output folder {shown} is not coilpath's any more ({why}); the new result is discarded")
    if _exchange(stage, out):
        # ``stage`` now holds the earlier result. A file added to it between the check
        # above and the exchange must survive: swap back.
        why = _why_not_ours(stage)
        if why is not None:
            _exchange(stage, out)
            raise OutputError(f"output folder {shown} is not coilpath's any more ({why}); the new result is discarded")
        return
    # No atomic exchange here: two renames. A kill between them leaves the earlier result
    # at ``old`` and the lock, and the next check_output in this parent renames it back.
    os.rename(out, old)
    try:
        os.rename(stage, out)
    except OSError:
        os.rename(old, out)
        raise
