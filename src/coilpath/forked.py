"""Work done in a forked copy of this process: whether forking is safe, the child's frame, its errors sent back.

A fork shares everything this process has computed so far without pickling it, and starts in
milliseconds, where a spawned worker would import and rebuild it all. It is safe only on Linux
with no other thread running (a fork copies the calling thread alone) and before an OpenMP
runtime has started its threads in this process (numba's ``omp`` layer ends a forked child that
uses it: "fork() called from a process already using GNU OpenMP"). :func:`may_fork` and
:func:`may_fork_compiled` say so; :func:`child_main` runs a child's work and sends its error back,
:func:`sent_error` rebuilds it here; :class:`ForkedCall` is one function computed in a child;
:class:`Standby` a child that waits for a signal to start its work.

Examples
--------
>>> call = ForkedCall(lambda: sum(range(10))) if may_fork() else None
>>> call is None or call.result(30.0) == 45
True
"""

from __future__ import annotations

import os
import sys
import threading
from collections.abc import Callable
from os import _exit as _os_exit  # os._exit: documented, the underscore only marks it "no clean-up"
from typing import NoReturn

from .errors import CoilpathError

__all__ = [
    "ForkedCall",
    "Standby",
    "child_main",
    "collect",
    "end_process",
    "exit_now",
    "may_fork",
    "may_fork_compiled",
    "read_pipes",
    "sent_error",
]


def may_fork() -> bool:
    """Whether to fork: on Linux, with no other thread (a fork copies only the calling one), not from a daemon."""
    import multiprocessing

    alone = threading.active_count() == 1
    return sys.platform.startswith("linux") and alone and not multiprocessing.current_process().daemon


def may_fork_compiled() -> bool:
    """Whether a forked child may run numba's parallel kernels: :func:`may_fork`, and numba's threads not started here.

    Numba starts its threading layer on the first parallel kernel; once started (OpenMP's
    threads) a forked child that runs one is ended by the runtime.
    """
    if not may_fork():
        return False
    if "numba" not in sys.modules:
        return True
    import numba

    try:
        numba.threading_layer()  # raises while no parallel kernel has run in this process
    except ValueError:
        return True
    return False


def child_main(work: Callable[[], None], err_r: int, err_w: int) -> None:
    """A forked child's frame: run ``work``; on an error, send it (:func:`sent_error`) through ``err_w`` and exit 1.

    ``err_r`` is the parent's end of the error pipe (closed here). The parent's signal handlers
    are not this process's: ^C, TERM and HUP end it.
    """
    import pickle
    import signal

    os.close(err_r)
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):
        signal.signal(sig, signal.SIG_DFL)
    try:
        work()
    except BaseException as e:  # everything goes back to the parent
        try:  # its class, arguments and attributes: rebuilt there without calling its __init__
            sent = pickle.dumps((f"{type(e).__name__}: {e}", type(e), e.args, vars(e)))
        except Exception:
            sent = pickle.dumps((f"{type(e).__name__}: {e}", RuntimeError, (), {}))
        os.write(err_w, sent)
        sys.exit(1)  # quietly: the parent raises it
    finally:
        os.close(err_w)


def sent_error(sent: bytes, status: int) -> BaseException:
    """The exception a child sent (:func:`child_main`), or a CoilpathError telling how it ended.

    It is rebuilt from its class, ``args`` and attributes, as it was raised there: an InputError
    keeps its field (the CLI's one line), whatever its ``__init__`` takes.
    """
    import pickle

    if not sent:
        return CoilpathError(f"a worker process ended with status {status} before its work was done")
    text, cls, args, attributes = pickle.loads(sent)  # written by child_main in a fork of this process
    try:
        e = cls.__new__(cls)
        e.args = args
        e.__dict__.update(attributes)
    except Exception:  # an exception type that cannot be rebuilt so: its text
        return RuntimeError(text)
    return e


def read_pipes(fds: list[int], timeout_s: float, what: str) -> dict[int, bytes]:
    """Everything written to the pipes ``fds`` until each is closed; at most ``timeout_s`` s without a byte.

    Read as it comes, so a writer never blocks on a full pipe; a CoilpathError naming ``what``
    when nothing comes for ``timeout_s`` seconds (the caller ends the writer).
    """
    import select

    got = {fd: bytearray() for fd in fds}
    open_ = list(fds)
    while open_:
        ready, _, _ = select.select(open_, [], [], timeout_s)
        if not ready:
            raise CoilpathError(f"{what} sent nothing for {timeout_s:g} s")
        for fd in ready:
            data = os.read(fd, 1 << 16)
            if data:
                got[fd] += data
            else:
                open_.remove(fd)
    return {fd: bytes(b) for fd, b in got.items()}


def collect(child, fds: list[int], err_fd: int, timeout_s: float, what: str) -> dict[int, bytes]:
    """What ``child`` (a forked Process running :func:`child_main`) wrote to ``fds``, once it has ended.

    The pipes are read until closed (:func:`read_pipes`, ``timeout_s`` at most without a byte),
    then the child is waited for (``timeout_s`` at most); its error (``err_fd``, one of ``fds``)
    is raised here (:func:`sent_error`), as is an exit status other than 0.
    """
    got = read_pipes(fds, timeout_s, what)
    child.join(timeout_s)
    status = child.exitcode
    if got[err_fd] or status != 0:
        raise sent_error(got[err_fd], -1 if status is None else status)
    return got


def end_process(child) -> None:
    """End a forked Process still running: terminate, then kill if it has not ended within 5 s (bounded waits)."""
    if child.exitcode is None:
        child.terminate()
        child.join(5.0)
        if child.exitcode is None:
            child.kill()
            child.join(5.0)


class ForkedCall:
    """``fn()`` computed in a forked copy of this process; :meth:`result` returns it here (pickled back).

    The child starts with everything this process holds (no pickling of the arguments) and
    computes exactly what this process would: the same code on the same data. Use it only where
    :func:`may_fork` (or, for numba's parallel kernels, :func:`may_fork_compiled`) allows.

    Parameters
    ----------
    fn : callable
        Takes nothing; its result must pickle.
    what : str, default "a worker process"
        Named in the errors.

    Examples
    --------
    >>> if may_fork():
    ...     call = ForkedCall(lambda: [k * k for k in range(4)])
    ...     print(call.result(30.0))
    ... else:
    ...     print([0, 1, 4, 9])
    [0, 1, 4, 9]
    """

    def __init__(self, fn: Callable[[], object], what: str = "a worker process"):
        import multiprocessing

        self.what = what
        self._out_r, out_w = os.pipe()
        self._err_r, err_w = os.pipe()
        out_r = self._out_r

        def work() -> None:
            import pickle

            os.close(out_r)
            blob = pickle.dumps(fn(), protocol=pickle.HIGHEST_PROTOCOL)
            with os.fdopen(out_w, "wb") as fh:
                fh.write(blob)

        self._child = multiprocessing.get_context("fork").Process(
            target=child_main, args=(work, self._err_r, err_w), daemon=True
        )
        try:
            self._child.start()
        finally:
            os.close(out_w)
            os.close(err_w)

    @property
    def pid(self) -> int | None:
        """The child's process id; None once its result is taken or it is cancelled."""
        return None if self._child is None else self._child.pid

    def result(self, timeout_s: float) -> object:
        """The result, or the child's error raised here; ``timeout_s``: the longest wait for its next byte (s)."""
        import pickle

        try:
            got = collect(self._child, [self._out_r, self._err_r], self._err_r, timeout_s, self.what)
        finally:
            out_r = self._out_r
            self.cancel()
        return pickle.loads(got[out_r])  # written by this object's child

    def cancel(self) -> None:
        """End the child if it still runs and close the pipes (idempotent)."""
        child, self._child = self._child, None
        if child is None:
            return
        end_process(child)
        os.close(self._out_r)
        os.close(self._err_r)


class Standby:
    """A forked copy of this process that waits for a byte on ``go_fd``, then runs ``work()``.

    Forked now, it sleeps in a read of ``go_fd`` (costing nothing) and shares what this process has
    loaded (its pages are copied only where written). A byte there starts ``work()``; the pipe closed
    with no byte ends it without running it. It dies with this process (Linux's parent-death signal,
    SIGKILL), so it never outlives the one that waits for it; :meth:`end` kills it and waits.
    Made with :func:`os.fork`, not multiprocessing, so that a forked (daemon) process may have one.

    Parameters
    ----------
    work : callable
        Takes nothing; its error is sent back (:func:`child_main`) and raised by :meth:`wait`.
    go_fd : int
        The read end of a pipe whose write end another process holds (e.g. the run's process).
    close_fds : tuple of int, optional
        Descriptors of this process the standby closes first: the write end of ``go_fd``'s pipe if
        this process holds it (open in the standby too, the pipe would never close for it).

    Examples
    --------
    >>> if may_fork():
    ...     (go_r, go_w), (out_r, out_w) = os.pipe(), os.pipe()
    ...     standby = Standby(lambda: os.write(out_w, b"done"), go_r, (go_w,))  # waits ...
    ...     _ = os.write(go_w, b".")  # ... until told
    ...     standby.wait(30.0)
    ...     print(os.read(out_r, 4))
    ...     for fd in (go_r, go_w, out_r, out_w):
    ...         os.close(fd)
    ... else:
    ...     print(b"done")
    b'done'
    """

    def __init__(self, work: Callable[[], object], go_fd: int, close_fds: tuple[int, ...] = ()):
        parent = os.getpid()
        self._err_r, err_w = os.pipe()
        self.pid: int | None = os.fork()
        if self.pid == 0:  # the standby: never returns into the caller's stack
            status = 1
            try:
                _die_with(parent)
                for fd in close_fds:
                    os.close(fd)
                if os.read(go_fd, 1):
                    child_main(work, self._err_r, err_w)
                else:
                    os.close(self._err_r)
                status = 0
            except SystemExit as e:  # child_main's exit on an error (sent already)
                status = e.code if isinstance(e.code, int) else 1
            finally:
                exit_now(status)
        os.close(err_w)

    def wait(self, timeout_s: float) -> None:
        """Wait for it to end (``timeout_s`` at most without a byte from it); raise its error, or how it ended."""
        if self.pid is None:
            return
        try:
            sent = read_pipes([self._err_r], timeout_s, "a standby process")[self._err_r]
            _, status = os.waitpid(self.pid, 0)
            self.pid = None
            code = os.waitstatus_to_exitcode(status)
            if sent or code != 0:
                raise sent_error(sent, code)
        finally:
            self.end()

    def end(self) -> None:
        """Kill it if it still runs and wait for it (idempotent)."""
        pid, self.pid = self.pid, None
        if pid is not None:
            import signal

            try:
                os.kill(pid, signal.SIGKILL)
                os.waitpid(pid, 0)
            except (ProcessLookupError, ChildProcessError):  # already ended and waited for
                pass
        if self._err_r is not None:
            os.close(self._err_r)
            self._err_r = None


def _die_with(parent: int) -> None:
    """This process is killed when ``parent`` (its parent) ends; it ends now if that has happened already."""
    import ctypes
    import signal

    libc = ctypes.CDLL(None, use_errno=True)
    if libc.prctl(1, signal.SIGKILL, 0, 0, 0) != 0:  # PR_SET_PDEATHSIG = 1
        exit_now(1)
    if os.getppid() != parent:  # ended before the signal was set
        exit_now(1)


def exit_now(status: int) -> NoReturn:
    """End this process at once with ``status``: what a forked child does instead of returning.

    No ``finally`` block, atexit handler or buffer flush of the process it was forked from runs
    (:func:`os._exit`), so a child never repeats its parent's clean-up (or removes its files).
    """
    _os_exit(status)
