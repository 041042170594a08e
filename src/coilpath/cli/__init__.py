"""The ``coilpath`` command.

Bad input never produces a traceback: a :class:`~coilpath.errors.CoilpathError` or
a usage error prints one line on stderr and exits with status 2. The commands live in
:mod:`.studies` (run, validate and the study commands), :mod:`.design` and :mod:`.tools`
(sweep, view); what they share in :mod:`.common`.
"""

from __future__ import annotations

import contextlib
import copy
import signal
import sys

from ..errors import CoilpathError
from . import agility, design, export, studies, tools  # noqa: F401  (each registers its commands on the app)
from .common import app

try:  # recent typer ships its own copy of click
    from typer._click.exceptions import ClickException
except ImportError:  # pragma: no cover - older typer on the real click
    from click.exceptions import ClickException
from typer import Abort, Exit

__all__ = ["BLAS_THREAD_VARIABLES", "GC_ALLOCATIONS", "app", "main"]

#: The variables by which a user sets OpenBLAS's thread count (its own first, then OpenMP's): the console script
#: sets ``OPENBLAS_NUM_THREADS=1`` when none is set.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "GOTO_NUM_THREADS", "OMP_NUM_THREADS")

#: The console script's young-generation threshold of the cycle collector (:func:`gc.set_threshold`).
GC_ALLOCATIONS = 50_000


def main(argv: list[str] | None = None) -> int:
    """Entry point of the console script; returns the exit status.

    SIGINT, SIGTERM and SIGHUP stop a command the same way (:func:`_interruptible`):
    staging folders are removed, the output folder is left as it was, ``coilpath:
    interrupted`` is printed and the status is 128 + the signal number (130, 143, 129).
    """
    import warnings

    if argv is None:  # the console script's own process (not a library caller's main([...]))
        # No pydantic plugin scan: the scenario models are the command's private input check, not
        # a validation a plugin (tracing, metrics) is meant to observe, and the scan reads every
        # installed distribution's entry points (~15 ms of each command). An explicit value (e.g.
        # empty: scan) is kept; child processes (Dask workers) inherit the choice.
        import gc
        import os

        os.environ.setdefault("PYDANTIC_DISABLE_PLUGINS", "__all__")
        # One OpenBLAS thread unless the user chose a number: coilpath's matrix products are of 2-vectors
        # and narrow stacks (its parallelism is its own processes and numba's kernels), while OpenBLAS's
        # threads, started at numpy's import, spin waiting for work: ~0.07 s of CPU at each command's
        # start, and in `coilpath run` 0.4-1.3 s of ~5 s taken from its figure and study processes on
        # 2 cores. numpy is not imported yet here (`import coilpath.cli` loads none); Dask workers
        # started from here inherit the choice.
        if not any(os.environ.get(k) for k in BLAS_THREAD_VARIABLES):
            os.environ["OPENBLAS_NUM_THREADS"] = "1"
        # Reference cycles collected every GC_ALLOCATIONS container allocations, not Python's 700: a
        # command's imports allocate ~70,000 containers that live to its end, and ~100 young-generation
        # passes over them cost ~15 ms of every command while finding a few hundred cycles. Cycles are
        # still collected (the older generations' thresholds are Python's); only this process's setting.
        gc.set_threshold(GC_ALLOCATIONS, *gc.get_threshold()[1:])
    received: list[int] = []
    try:
        with warnings.catch_warnings(), _interruptible(received):  # both restore the caller's settings
            warnings.showwarning = _show_warning
            rv = _invoked(sys.argv[1:] if argv is None else argv)(
                args=argv, prog_name="coilpath", standalone_mode=False
            )
    except KeyboardInterrupt:  # typer turns one into Exit(130); this is one raised outside its reach
        rv = 130
    except CoilpathError as e:
        print(f"coilpath: error: {e}", file=sys.stderr)
        return _exit(2, argv)
    except (RecursionError, MemoryError, OverflowError) as e:
        # Defence in depth: the readers and the budget refuse such input first; if one still
        # escapes, it is reported like any bad input, not as a traceback.
        what = (
            "the input is nested too deeply to process"
            if isinstance(e, RecursionError)
            else "out of memory: the input asks for more than this machine has"
            if isinstance(e, MemoryError)
            else "a number in the input is too large"
        )
        print(f"coilpath: error: {what}{f' ({e})' if str(e) else ''}", file=sys.stderr)
        return _exit(2, argv)
    except Exit as e:
        return _exit(e.exit_code, argv)
    except Abort:
        print("coilpath: aborted", file=sys.stderr)
        return _exit(130, argv)
    except ClickException as e:  # usage errors: bad option values, unknown options
        if type(e).__name__ == "NoArgsIsHelpError":  # the help has been shown
            return _exit(0, argv)
        print(f"coilpath: error: {e.format_message()}", file=sys.stderr)
        return _exit(2, argv)
    code = rv if isinstance(rv, int) else 0
    if received or code == 130:
        with contextlib.suppress(OSError):  # after SIGHUP the terminal may be gone
            print("coilpath: interrupted", file=sys.stderr)
        code = 128 + received[0] if received else 130
    return _exit(code, argv)


def _invoked(args: list[str]):
    """The app with only the command that ``args`` name: typer builds the click command of every
    registered one on each run (~1 ms each); the whole app when ``args`` name none exactly
    (the top-level help, ``--version``, a misspelt command and its suggestions)."""
    from typer.main import get_command_name

    name = args[0] if args and not args[0].startswith("-") else None
    infos = [c for c in app.registered_commands if (c.name or get_command_name(c.callback.__name__)) == name]
    if name is None or len(infos) != 1:
        return app
    only = copy.copy(app)  # the same callback (--version), options and settings
    only.registered_commands = infos
    return only


_SIGNALS = tuple(getattr(signal, n) for n in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, n))


@contextlib.contextmanager
def _interruptible(received: list[int]):
    """SIGINT, SIGTERM and SIGHUP raise KeyboardInterrupt inside the block (numbers appended to ``received``).

    A KeyboardInterrupt runs every context manager's clean-up, as Ctrl-C does; a swap
    of an output folder already under way finishes first (:func:`coilpath.output.interrupt`).
    """
    from ..output import interrupt

    def handler(signum, frame) -> None:
        received.append(signum)
        interrupt()

    previous = {}
    for sig in _SIGNALS:
        try:
            previous[sig] = signal.signal(sig, handler)
        except (ValueError, OSError):  # not the main thread: leave the handlers alone
            break
    try:
        yield
    finally:
        for sig, h in previous.items():
            signal.signal(sig, h)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A Python warning as one line on stderr (not the two-line file/source form that reads like a traceback)."""
    print(f"coilpath: warning: {message} ({category.__name__})", file=sys.stderr if file is None else file)


def _exit(code: int, argv: list[str] | None) -> int:
    if argv is None:  # called as the console script
        import gc

        # Interpreter shutdown's cycle collections walk every object the command made, ~50 ms of a
        # study command; frozen, those objects are left for the process's end to free. Nothing is
        # pending by now (the results are published or left as they were, every file closed), and
        # Python still runs the atexit handlers and flushes stdout and stderr.
        gc.freeze()
        sys.exit(code)
    return code


if __name__ == "__main__":  # pragma: no cover
    main()
