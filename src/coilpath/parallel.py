"""The one Dask layer: a cluster, an ordered map over it, and lost tasks told apart from failed ones.

In the spirit of pymoo's ``DaskParallelization``: :func:`dask_pool` opens a client
once — on a new :class:`distributed.LocalCluster` sized to the machine, or on an
existing cluster given by its scheduler address — and the :class:`DaskPool` it yields
maps a function over chunks, in order, as many times as needed (a sweep's points,
a GA's generations). :func:`map_chunks` is the one-shot form. The sweep
(:mod:`coilpath.sweep`), the designer (``coilpath design``) and the benchmarks all
use this module; nothing else talks to Dask.

A task whose *function* raises is a failure of the work: :meth:`DaskPool.map`
re-raises its exception, :meth:`DaskPool.run` returns it as a :class:`Failed`. A task
that could not be computed at all because its Dask workers died (or the scheduler
went away) is a failure of the cluster: it is retried (:data:`TASK_RETRIES`), and
those still lost are a :class:`Lost` outcome, or :class:`WorkersLost` from
:meth:`DaskPool.map`. A scheduler address is checked before any work: a bad port,
nothing listening, or a server that is not a Dask scheduler is a
:class:`SchedulerAddressError` within a few seconds.

Every LocalCluster started here listens on 127.0.0.1 and lets the OS choose its
ports (scheduler and HTTP server alike), so it starts whatever else holds the
default ports 8786/8787.

Dask is an optional dependency (``pip install 'coilpath[dask]'``): it is imported
only inside the functions that need a cluster, so ``import coilpath.parallel`` works
without it.

Examples
--------
The outcome types and the one-line error text need no cluster:

>>> error_line(ValueError("math domain\\nerror"))
'unexpected ValueError: math domain error'
>>> str(WorkersLost(1, 4, ["their Dask workers died"]))
'1 of 4 tasks were lost: their Dask workers died'
>>> lost_reasons([1.0, Lost("a"), Failed(ValueError()), Lost("b"), Lost("a")])
['a', 'b']
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

from .budget import check_workers, machine_cores
from .errors import CoilpathError, InputError

__all__ = [
    "CONNECT_TIMEOUT",
    "DASK_HINT",
    "GREETING_WAIT",
    "HEALTH_INTERVAL",
    "HEALTH_TIMEOUT",
    "TASK_RETRIES",
    "WORKER_LOSS_WAIT",
    "WORKER_WAIT",
    "DaskPool",
    "Failed",
    "Lost",
    "SchedulerAddressError",
    "WorkersLost",
    "dask_pool",
    "error_line",
    "local_cluster_options",
    "lost_reasons",
    "map_chunks",
]

#: One-line hint raised (as a CoilpathError) when dask/distributed are not installed.
DASK_HINT = "Dask is not installed: pip install 'coilpath[dask]'"

#: Seconds allowed to connect to an existing scheduler (the whole check takes at most ~1.5× this).
CONNECT_TIMEOUT = 5.0

#: Seconds to wait for at least one worker on an existing cluster before giving up.
WORKER_WAIT = 30.0

#: Seconds a server at a scheduler address has to send its Dask handshake. A Dask
#: scheduler sends it as soon as it accepts the connection (milliseconds); an HTTP
#: server sends nothing until it gets a request.
GREETING_WAIT = 2.0

#: Times a task is resubmitted after it failed because its worker died (Dask's
#: ``retries``; the scheduler also reschedules it up to ``allowed-failures`` times).
TASK_RETRIES = 2

#: Seconds a cluster may have no worker at all (or its scheduler not answer) while
#: tasks are unfinished before those tasks are given up as lost. A nanny restarts a
#: killed worker within a few seconds.
WORKER_LOSS_WAIT = 10.0

#: Seconds between checks of the cluster's workers while waiting for tasks, and the
#: time allowed for each check.
HEALTH_INTERVAL = 1.0
HEALTH_TIMEOUT = 5.0

# Seconds between looks at the completed tasks (keeps the progress display live).
_POLL = 0.02

# Upper bound of a Dask handshake's first frame length (bytes); a real one is a few hundred.
_MAX_HANDSHAKE = 1 << 20

Progress = Callable[[int, int], None]


def error_line(e: BaseException) -> str:
    """One line describing ``e``: a :class:`CoilpathError` as its message, anything else marked unexpected.

    Examples
    --------
    >>> error_line(CoilpathError("no  workers"))
    'no workers'
    """
    text = str(e) if isinstance(e, CoilpathError) else f"unexpected {type(e).__name__}: {e}"
    return " ".join(text.split())


# ---------------------------------------------------------------------------
# Errors and outcomes
# ---------------------------------------------------------------------------


class SchedulerAddressError(CoilpathError):
    """The scheduler address is malformed, nothing listens there, or what answers is not a Dask scheduler."""


class WorkersLost(CoilpathError):
    """Tasks could not be computed because their Dask workers died or the scheduler went away.

    Raised after every task has either finished or been given up; a task whose
    *function* failed is not lost (its exception is re-raised, or for a sweep it
    becomes an error row).

    Attributes
    ----------
    n_lost : int
        Tasks (sweep points, chunks) that were lost.
    n_total : int
        Tasks submitted.
    reasons : tuple of str
        Why, in words (e.g. ``"their Dask workers died"``), one per distinct cause.
    """

    what = "tasks"

    def __init__(self, n_lost: int, n_total: int, reasons: Sequence[str]) -> None:
        self.n_lost = int(n_lost)
        self.n_total = int(n_total)
        self.reasons = tuple(reasons)
        super().__init__(f"{self.n_lost} of {self.n_total} {self.what} were lost: {'; '.join(self.reasons)}")


def _import_distributed():
    try:
        import dask  # noqa: F401
        import distributed
    except ImportError:
        raise CoilpathError(DASK_HINT) from None
    return distributed


def local_cluster_options() -> dict[str, Any]:
    """Keyword arguments of every LocalCluster coilpath starts: loopback only, no fixed port anywhere.

    ``dashboard_address=None`` alone does not do it: the scheduler still starts its
    HTTP server (health and metrics routes) on its default port 8787, and when that
    port is taken it moves elsewhere with a warning (an error under ``-W error``).
    Passing the scheduler an explicit ``127.0.0.1:0`` lets the OS choose a free port;
    ``dashboard=False`` (implied by ``dashboard_address=None``) keeps the Bokeh
    dashboard off. Workers' HTTP servers default to port 0 already.

    Examples
    --------
    >>> opts = local_cluster_options()
    >>> opts["host"], opts["scheduler_port"], opts["dashboard_address"], opts["threads_per_worker"]
    ('127.0.0.1', 0, None, 1)
    """
    return {
        "threads_per_worker": 1,
        "processes": True,
        "host": "127.0.0.1",
        "scheduler_port": 0,
        "dashboard_address": None,
        "scheduler_kwargs": {"dashboard_address": "127.0.0.1:0"},
        "worker_dashboard_address": None,
        "silence_logs": logging.CRITICAL,
    }


def _parse_scheduler(scheduler: Any) -> tuple[str, str, str | None, int | None]:
    """``(address, scheme, host, port)`` of a scheduler address, or SchedulerAddressError/InputError at once."""
    if not isinstance(scheduler, str) or not scheduler.strip():
        raise InputError("scheduler", 'a Dask scheduler address such as "tcp://127.0.0.1:8786"', scheduler)
    address = scheduler.strip()
    bad = f"bad Dask scheduler address {address!r}"
    from distributed.comm import parse_address, parse_host_port
    from distributed.comm.registry import get_backend

    try:
        scheme, loc = parse_address(address)
    except Exception as e:
        raise SchedulerAddressError(f"{bad}: {error_line(e)}") from None
    if scheme in ("http", "https"):
        raise SchedulerAddressError(
            f"{bad}: {scheme}:// is a web address (a dashboard?); a Dask scheduler address looks like tcp://HOST:PORT"
        )
    try:
        get_backend(scheme)
    except Exception:
        raise SchedulerAddressError(f"{bad}: unknown scheme {scheme!r}; use tcp://HOST:PORT") from None
    if scheme not in ("tcp", "tls", "ws", "wss"):
        return address, scheme, None, None
    host, sep, port_text = loc.rpartition(":")
    if not sep or not port_text:
        raise SchedulerAddressError(f"{bad}: no port; use tcp://HOST:PORT, e.g. tcp://127.0.0.1:8786")
    try:
        host, port = parse_host_port(loc)
        port = int(port)
    except Exception:
        raise SchedulerAddressError(f"{bad}: the port {port_text!r} is not a number") from None
    if not 1 <= port <= 65535:
        raise SchedulerAddressError(f"{bad}: bad port {port}, allowed 1–65535")
    if not host or any(c.isspace() for c in host):
        raise SchedulerAddressError(f"{bad}: {'no host' if not host else f'bad host {host!r}'}")
    return address, scheme, host, port


def _resolve(host: str, port: int, timeout: float) -> list[tuple]:
    """``socket.getaddrinfo`` for a TCP connection, in a daemon thread; TimeoutError after ``timeout`` s."""
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["info"] = socket.getaddrinfo(host, port, type=socket.SOCK_STREAM)
        except BaseException as e:
            box["error"] = e

    th = threading.Thread(target=target, name="coilpath-resolve", daemon=True)
    th.start()
    th.join(timeout)
    if th.is_alive():
        raise TimeoutError
    if "error" in box:
        raise box["error"]
    if not box["info"]:  # pragma: no cover - getaddrinfo raises instead
        raise socket.gaierror(socket.EAI_NONAME, "no address")
    return box["info"]


def _greeting(host: str, port: int, timeout: float, address: str) -> None:
    """Check that a Dask server listens at ``host:port`` (plain TCP), or raise SchedulerAddressError.

    A Dask server writes its handshake as soon as it accepts a connection: an
    8-byte frame length (a few hundred bytes), then the frames. Reading those 8
    bytes ourselves, before any Dask code does, tells apart "nothing listens",
    "something listens but says nothing" (an HTTP server waits for a request) and
    "something that greets in another protocol" (an HTTP reply or an SSH banner read
    as a frame length is exabytes: distributed would try to allocate it).
    """
    try:
        # The name lookup has no timeout of its own (a broken resolver can take long): bound it.
        infos = _resolve(host, port, timeout)
    except socket.gaierror as e:
        raise SchedulerAddressError(
            f"cannot find the host {host!r} of the Dask scheduler address {address}: {e.strerror or e}"
        ) from None
    except TimeoutError:
        raise SchedulerAddressError(
            f"cannot find the host {host!r} of the Dask scheduler address {address}: "
            f"no answer from the name service within {timeout:g} s"
        ) from None
    sock, error = None, None
    for family, kind, proto, _, where in infos:  # every address of the name, as socket.create_connection
        s = socket.socket(family, kind, proto)
        s.settimeout(timeout)
        try:
            s.connect(where)
        except OSError as e:
            s.close()
            error = e
        else:
            sock = s
            break
    if sock is None:
        if isinstance(error, ConnectionRefusedError):
            raise SchedulerAddressError(
                f"nothing listens at {address} (connection refused): is the Dask scheduler running there?"
            )
        if isinstance(error, TimeoutError):
            raise SchedulerAddressError(
                f"the Dask scheduler at {address} is unreachable: no connection within {timeout:g} s"
            )
        raise SchedulerAddressError(
            f"the Dask scheduler at {address} is unreachable: {getattr(error, 'strerror', None) or error}"
        )
    with sock:
        head = b""
        deadline = time.monotonic() + GREETING_WAIT
        try:
            while len(head) < 8:
                left = deadline - time.monotonic()
                if left <= 0:
                    raise TimeoutError
                sock.settimeout(left)
                chunk = sock.recv(8 - len(head))
                if not chunk:
                    break
                head += chunk
        except TimeoutError:
            raise SchedulerAddressError(
                f"{address} is not a Dask scheduler: it accepts connections but sent no Dask handshake "
                f"within {GREETING_WAIT:g} s (an HTTP server, or another service?)"
            ) from None
        except OSError as e:
            raise SchedulerAddressError(f"{address} is not a Dask scheduler: {e.strerror or e}") from None
    if len(head) < 8:
        raise SchedulerAddressError(f"{address} is not a Dask scheduler: it closed the connection at once")
    (n,) = struct.unpack("Q", head)  # distributed's frame header: native byte order, as the scheduler wrote it
    if not 0 < n <= _MAX_HANDSHAKE:
        shown = head.decode("ascii", "replace")
        shown = "".join(c if c.isprintable() else "?" for c in shown)
        raise SchedulerAddressError(f"{address} is not a Dask scheduler: it greets in another protocol ({shown!r}…)")


def _probe_scheduler(address: str, timeout: float) -> dict:
    """The scheduler's identity at ``address``, or a CoilpathError within about ``1.5 * timeout`` s.

    ``distributed.Client`` retries the TCP connection only until its timeout, but
    then waits without limit for the handshake, so a port that accepts connections
    and never answers would hang it; a server speaking another protocol can make it
    try to allocate exabytes. The probe first checks the address and, for plain TCP,
    the server's greeting (:func:`_greeting`), then runs the Dask handshake and an
    ``identity`` request on its own event loop (in a thread, so it also works when
    the caller already runs one) under one overall deadline.
    """
    address, scheme, host, port = _parse_scheduler(address)
    if scheme == "tcp":
        _greeting(host, port, timeout, address)
    from distributed.comm import connect

    async def ask() -> dict:
        comm = await connect(address, timeout=timeout)
        try:
            await comm.write({"op": "identity", "reply": True})
            return await comm.read()
        finally:
            comm.abort()

    deadline = 1.5 * timeout
    box: dict[str, Any] = {}

    def target() -> None:
        try:
            box["identity"] = asyncio.run(asyncio.wait_for(ask(), deadline))
        except BaseException as e:
            box["error"] = e

    th = threading.Thread(target=target, name="coilpath-scheduler-probe", daemon=True)
    th.start()
    th.join(deadline + 1.0)
    where = f"cannot reach the Dask scheduler at {address}"
    if th.is_alive():  # pragma: no cover - wait_for always returns first
        raise SchedulerAddressError(f"{where}: no answer within {deadline:g} s")
    err = box.get("error")
    if isinstance(err, asyncio.TimeoutError | TimeoutError):
        raise SchedulerAddressError(f"{where}: no answer within {deadline:g} s (is it a Dask scheduler?)")
    if isinstance(err, MemoryError):  # a frame length that is not one (see _greeting): not Dask's protocol
        raise SchedulerAddressError(f"{address} is not a Dask scheduler: its answer is not Dask's protocol")
    if err is not None:
        raise SchedulerAddressError(f"{where}: {' '.join(str(err).split()) or type(err).__name__}")
    identity = box.get("identity")
    if not isinstance(identity, dict) or identity.get("type") != "Scheduler":
        kind = identity.get("type") if isinstance(identity, dict) else type(identity).__name__
        raise SchedulerAddressError(f"{address} is not a Dask scheduler (it answered as {kind!r})")
    return identity


@contextlib.contextmanager
def _quiet_logs() -> Iterator[None]:
    """Silence the distributed loggers for the duration.

    Dask logs a dying worker or a lost scheduler as ERROR, with tracebacks; coilpath
    reports those failures itself, in one line (:class:`WorkersLost`), so only
    CRITICAL records get through.
    """
    names = (
        "distributed",
        "distributed.client",
        "distributed.scheduler",
        "distributed.worker",
        "distributed.nanny",
        "distributed.core",
        "tornado",
    )
    loggers = [logging.getLogger(n) for n in names]
    levels = [lg.level for lg in loggers]
    for lg in loggers:
        lg.setLevel(logging.CRITICAL)
    try:
        yield
    finally:
        for lg, level in zip(loggers, levels, strict=True):
            lg.setLevel(level)


@contextlib.contextmanager
def _client(scheduler: str | None, n_workers: int | None, n_tasks: int) -> Iterator[Any]:
    """A distributed Client on a new LocalCluster (``scheduler=None``) or an existing cluster."""
    distributed = _import_distributed()
    if n_workers is not None and (isinstance(n_workers, bool) or not isinstance(n_workers, int) or n_workers < 1):
        raise InputError("n_workers", "an integer >= 1", n_workers)
    with _quiet_logs():
        if scheduler is None:
            n = n_workers if n_workers is not None else max(1, min(machine_cores(), n_tasks))
            check_workers(n, "n_workers")  # processes on this machine: a bounded number that fits in memory
            try:
                cluster = distributed.LocalCluster(n_workers=n, **local_cluster_options())
            except Exception as e:
                raise CoilpathError(
                    f"cannot start a local Dask cluster of {n} worker{'s' * (n != 1)}: {error_line(e)} "
                    "(in a script, run the sweep under `if __name__ == '__main__':`)"
                ) from None
            try:
                client = distributed.Client(cluster, set_as_default=False)
                try:
                    yield client
                finally:
                    client.close()
            finally:
                cluster.close()
            return
        if n_workers is not None:
            raise InputError("n_workers", "None with an existing scheduler (it has its own workers)", n_workers)
        address = _parse_scheduler(scheduler)[0]
        identity = _probe_scheduler(address, CONNECT_TIMEOUT)
        try:
            client = distributed.Client(address, timeout=CONNECT_TIMEOUT, set_as_default=False)
        except Exception as e:
            raise SchedulerAddressError(f"cannot connect to the Dask scheduler at {address}: {error_line(e)}") from None
        try:
            if not identity.get("n_workers"):
                try:
                    client.wait_for_workers(1, timeout=WORKER_WAIT)
                except Exception:
                    raise CoilpathError(
                        f"the Dask scheduler at {address} has no workers (waited {WORKER_WAIT:g} s)"
                    ) from None
            yield client
        finally:
            client.close(timeout=CONNECT_TIMEOUT)


# Why a task was lost, as a phrase that completes "N of M tasks were lost: …".
_DIED = "their Dask workers died while computing them (out of memory?)"
_NO_WORKERS = "every Dask worker died and none came back within {wait:g} s"
_NO_SCHEDULER = "the connection to the Dask scheduler was lost"
_CANCELLED = "the Dask scheduler cancelled them"


@dataclass(frozen=True)
class Lost:
    """The outcome of a task that was given up: its workers or the scheduler went away.

    Attributes
    ----------
    reason : str
        Why, as a phrase completing "N of M tasks were lost: …".
    """

    reason: str


@dataclass(frozen=True)
class Failed:
    """The outcome of a task whose function raised ``error`` (a failure of the work, not of the cluster).

    Attributes
    ----------
    error : BaseException
        What the function raised.
    """

    error: BaseException


def _is_infrastructure_error(exc: BaseException) -> bool:
    """True for the errors a task gets from the cluster, not from its function (a worker died, a comm closed)."""
    from distributed.comm.core import CommClosedError
    from distributed.scheduler import KilledWorker

    return isinstance(exc, KilledWorker | CommClosedError)


def _count_workers(client: Any) -> int | None:
    """Workers connected to the scheduler now, or None when the scheduler does not answer."""
    if client.status != "running":
        return None
    try:
        return len(client.sync(client.scheduler.ncores, callback_timeout=HEALTH_TIMEOUT))
    except Exception:
        return None


def _run_tasks(client: Any, fn: Callable[..., Any], args: Sequence[tuple], progress: Progress | None) -> list[Any]:
    """Run ``fn(*a)`` for every ``a``; the outcomes in submission order once every task is done or given up.

    An outcome is the function's value, a :class:`Failed` (the function raised) or
    a :class:`Lost`. Each value is fetched as soon as its task finishes and the
    task then released, so a worker that dies later cannot take finished results
    with it. A task whose worker dies is retried by the scheduler
    (:data:`TASK_RETRIES`, and Dask's own ``allowed-failures`` before it reports
    ``KilledWorker``). When the cluster has had no worker at all for
    :data:`WORKER_LOSS_WAIT` seconds, or the scheduler stops answering for as long,
    the unfinished tasks are cancelled and marked lost: the wait is bounded.
    """
    from distributed import as_completed

    total = len(args)
    if progress is not None:
        progress(0, total)
    if not args:
        return []
    futures = client.map(fn, *zip(*args, strict=True), pure=False, retries=TASK_RETRIES)
    index = {f.key: i for i, f in enumerate(futures)}
    pending = dict(zip(index, futures, strict=True))
    del futures
    outcomes: list[Any] = [None] * total
    done = 0
    try:
        tracker = as_completed(list(pending.values()), loop=client.loop, with_results=True, raise_errors=False)
        alone_since: float | None = None  # since when the cluster has had no worker
        next_check = time.monotonic() + HEALTH_INTERVAL
        while pending:
            batch = tracker.next_batch(block=False)
            for f, value in batch:
                if pending.pop(f.key, None) is None:
                    continue
                outcomes[index[f.key]] = _outcome(client, f, value)
                f.release()
                done += 1
                if progress is not None:
                    progress(done, total)
            if batch:
                continue
            now = time.monotonic()
            if now >= next_check:
                n_workers = _count_workers(client)
                next_check = time.monotonic() + HEALTH_INTERVAL
                if n_workers:
                    alone_since = None
                else:
                    alone_since = now if alone_since is None else alone_since
                    if now - alone_since >= WORKER_LOSS_WAIT:
                        reason = _NO_SCHEDULER if n_workers is None else _NO_WORKERS.format(wait=WORKER_LOSS_WAIT)
                        with contextlib.suppress(Exception):
                            client.cancel(list(pending.values()))
                        for key in pending:
                            outcomes[index[key]] = Lost(reason)
                        done += len(pending)
                        pending.clear()
                        if progress is not None:
                            progress(done, total)
                        break
            time.sleep(_POLL)
    except BaseException:
        with contextlib.suppress(Exception):
            client.cancel(list(pending.values()))
        raise
    return outcomes


def _outcome(client: Any, future: Any, value: Any) -> Any:
    """What a completed future (from ``as_completed(with_results=True, raise_errors=False)``) amounts to."""
    if future.status == "finished":
        return value
    if future.status == "error":
        exc = value[1] if isinstance(value, tuple) and len(value) == 3 else value
        if isinstance(exc, BaseException) and _is_infrastructure_error(exc):
            return Lost(_DIED)
        return Failed(exc if isinstance(exc, BaseException) else RuntimeError(repr(exc)))
    # Cancelled: by the scheduler, or because the client lost its connection to it.
    return Lost(_NO_SCHEDULER if client.status != "running" else _CANCELLED)


def lost_reasons(outcomes: Sequence[Any]) -> list[str]:
    """The distinct reasons of the :class:`Lost` outcomes, in order of first appearance.

    Examples
    --------
    >>> lost_reasons([Lost("worker died"), 2.0, Lost("worker died")])
    ['worker died']
    """
    return list(dict.fromkeys(o.reason for o in outcomes if isinstance(o, Lost)))


# ---------------------------------------------------------------------------
# The pool
# ---------------------------------------------------------------------------


class DaskPool:
    """A client on a Dask cluster that maps functions over chunks, in order; see :func:`dask_pool`.

    Calling the pool is :meth:`map`, so a pool is itself a ``map_fn(func, chunks)``
    (as pymoo's ``DaskParallelization`` is).

    Attributes
    ----------
    address : str
        The scheduler's address.
    client : distributed.Client
        The client the pool submits its tasks through.
    """

    def __init__(self, client: Any) -> None:
        self.client = client
        self.address: str = client.scheduler.address

    @property
    def n_workers(self) -> int:
        """Workers currently connected to the scheduler."""
        return len(self.client.scheduler_info(n_workers=-1).get("workers", {}))

    def run(
        self, fn: Callable[..., Any], args: Sequence[tuple], *, progress: Progress | None = None
    ) -> list[Any | Failed | Lost]:
        """``fn(*a)`` for every tuple ``a`` of ``args``, each a task; every outcome, in order, nothing raised.

        Parameters
        ----------
        fn : callable
            Picklable (module level, or a :func:`functools.partial` of one).
        args : sequence of tuple
            The positional arguments of each task.
        progress : callable, optional
            ``progress(done, total)``, called with 0 first and then as tasks complete.

        Returns
        -------
        list
            Per task, in the order of ``args``: the value of ``fn``, a :class:`Failed`
            holding the exception ``fn`` raised, or a :class:`Lost` saying why the
            cluster could not compute it (after :data:`TASK_RETRIES` retries, or when
            no worker was left for :data:`WORKER_LOSS_WAIT` s). Returns once every
            task is finished or given up.
        """
        return _run_tasks(self.client, fn, args, progress)

    def map(self, fn: Callable[[Any], Any], chunks: Sequence[Any], *, progress: Progress | None = None) -> list:
        """``[fn(c) for c in chunks]``, one task per chunk; see :func:`map_chunks`.

        Raises
        ------
        Exception
            The first exception raised by ``fn`` (in chunk order), unchanged.
        WorkersLost
            Otherwise, when some chunks could not be computed because their workers died.
        """
        outcomes = self.run(fn, [(c,) for c in chunks], progress=progress)
        for o in outcomes:
            if isinstance(o, Failed):
                raise o.error
        lost = sum(isinstance(o, Lost) for o in outcomes)
        if lost:
            raise WorkersLost(lost, len(outcomes), lost_reasons(outcomes))
        return outcomes

    __call__ = map


@contextlib.contextmanager
def dask_pool(
    *, scheduler: str | None = None, n_workers: int | None = None, max_workers: int | None = None
) -> Iterator[DaskPool]:
    """Open a Dask client once for many ordered maps (e.g. one per GA generation).

    Parameters
    ----------
    scheduler : str, optional
        Address of an existing scheduler (``"tcp://HOST:PORT"``); default a new
        LocalCluster on 127.0.0.1 (worker processes with one thread each, no
        dashboard, logs silenced), closed when the block ends.
    n_workers : int, optional
        Workers of the LocalCluster; default the number of usable CPUs (at most
        ``max_workers``). Only with ``scheduler=None``.
    max_workers : int, optional
        Upper bound of the default LocalCluster size, e.g. the number of tasks.

    Yields
    ------
    DaskPool

    Raises
    ------
    CoilpathError
        Dask is not installed; the scheduler cannot be reached (within ~10 s) or has
        no workers; the LocalCluster cannot start.

    Examples
    --------
    A local cluster takes seconds to start, so this one is shown, not run as a doctest
    (tests/test_parallel.py runs it)::

        with dask_pool(n_workers=2) as pool:
            [pool.map(abs, [-1, 2, -3]) for generation in range(2)]  # [[1, 2, 3], [1, 2, 3]]
    """
    cap = machine_cores() if max_workers is None else max(1, int(max_workers))
    with _client(scheduler, n_workers, cap) as client:
        yield DaskPool(client)


def map_chunks(
    fn: Callable[[Any], Any],
    chunks: Sequence[Any],
    *,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: Progress | None = None,
) -> list:
    """``[fn(c) for c in chunks]`` with every call a task on Dask distributed, in order.

    Parameters
    ----------
    fn : callable
        A picklable function of one argument (module level, or a
        :func:`functools.partial` of one), deterministic and without side effects —
        e.g. the fitness of a population chunk. Its results are exactly those of a
        plain loop, whatever the number of workers.
    chunks : sequence
        Picklable arguments, one task each.
    scheduler : str, optional
        Address of an existing scheduler (``"tcp://HOST:PORT"``); default a new
        LocalCluster on this machine.
    n_workers : int, optional
        Worker processes of the LocalCluster (one thread each); default the number
        of usable CPUs, at most the number of chunks. Only with ``scheduler=None``.
    progress : callable, optional
        ``progress(done, total)``, called with 0 first and then as tasks complete.

    Returns
    -------
    list
        ``fn(chunk)`` for each chunk, in the order of ``chunks``.

    Raises
    ------
    CoilpathError
        Dask is not installed; the scheduler address is malformed, nothing listens
        there or it is not a Dask scheduler (:class:`SchedulerAddressError`, within
        ~10 s).
    Exception
        The first exception raised by ``fn``, re-raised unchanged.
    WorkersLost
        Some chunks could not be computed because their Dask workers died (after
        :data:`TASK_RETRIES` retries) or the scheduler went away.

    Notes
    -----
    Each call opens (and closes) its own client, and with ``scheduler=None`` its
    own cluster (a few seconds of start-up); to evaluate many batches (e.g. GA
    generations) open the cluster once with :func:`dask_pool` and call
    :meth:`DaskPool.map`. Large constant inputs bound into ``fn`` with
    :func:`functools.partial` are pickled with every task.
    """
    items = list(chunks)
    if not items:
        _import_distributed()
        if progress is not None:
            progress(0, 0)
        return []
    with dask_pool(scheduler=scheduler, n_workers=n_workers, max_workers=len(items)) as pool:
        return pool.map(fn, items, progress=progress)
