"""Parameter sweeps on Dask distributed, and a generic ordered map over chunks.

A scenario's ``[sweep]`` table names parameter grids over dotted numeric scenario
fields (``"turn.pitch"``, ``"turn.radius"``, …) and the studies to run at each
point. :func:`run_sweep` makes every point of the Cartesian product a task on a
Dask cluster — a :class:`distributed.LocalCluster` sized to the machine by default,
or an existing cluster given by its scheduler address — and gathers one row per
point into a :class:`SweepResult`, in point order.

A point that fails (a :class:`~coilpath.errors.CoilpathError` such as a turning
radius too small for the longest link, or an invalid value for the scenario) gives
a row whose ``error`` column holds the one-line message and whose results of the
failed study are NaN; it never stops the sweep. The table holds no timings, so
re-running a sweep gives the same table.

A point that could not be computed at all because its Dask workers died (or the
scheduler went away) is a different matter: the cluster failed, not the study.
Such tasks are retried; those still lost are marked ``"lost: …"`` and
:func:`run_sweep` raises :class:`SweepIncomplete` carrying the table (the command
line writes it and exits with status 3). :meth:`DaskPool.map` raises
:class:`WorkersLost`. A scheduler address is checked before any work: a bad port,
nothing listening, or a server that is not a Dask scheduler is a
:class:`SchedulerAddressError` within a few seconds.

Every LocalCluster started here listens on 127.0.0.1 and lets the OS choose its
ports (scheduler and HTTP server alike), so it starts whatever else holds the
default ports 8786/8787.

Dask is an optional dependency (``pip install 'coilpath[dask]'``): it is imported
only inside the functions that need a cluster, so ``import coilpath.sweep`` works
without it; pyarrow is needed only by :meth:`SweepResult.to_parquet`.
"""

from __future__ import annotations

import asyncio
import contextlib
import csv
import itertools
import logging
import math
import os
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from pydantic import ValidationError

from .errors import CoilpathError, InputError
from .scenario import Scenario, ScenarioError

if TYPE_CHECKING:  # pragma: no cover
    from matplotlib.figure import Figure

__all__ = [
    "CONNECT_TIMEOUT",
    "DASK_HINT",
    "GREETING_WAIT",
    "STUDY_COLUMNS",
    "TASK_RETRIES",
    "WORKER_LOSS_WAIT",
    "WORKER_WAIT",
    "DaskPool",
    "SchedulerAddressError",
    "SweepIncomplete",
    "SweepResult",
    "WorkersLost",
    "dask_pool",
    "evaluate_point",
    "map_chunks",
    "result_columns",
    "run_sweep",
    "sweep_points",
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

#: Result columns of each study, without the ``"<study>."`` prefix: the flattened
#: ``summary()`` of its result (lists flattened as ``.0``, ``.1``; ``None`` → NaN).
STUDY_COLUMNS: dict[str, tuple[str, ...]] = {
    "trajectory": ("t_start_s", "t_end_s", "dt_s", "handles"),
    "first_contact": (
        "time_s",
        "bodies.0",
        "bodies.1",
        "lead_polar_angle_rad",
        "lead_xy_m.0",
        "lead_xy_m.1",
    ),
    "min_pitch": ("pitch_m", "turn_radius_m"),
    "turnaround": (
        "length_m",
        "radii_m.0",
        "radii_m.1",
        "entry_m.0",
        "entry_m.1",
        "exit_m.0",
        "exit_m.1",
        "join_m.0",
        "join_m.1",
        "centres_m.0.0",
        "centres_m.0.1",
        "centres_m.1.0",
        "centres_m.1.1",
        "sweeps_rad.0",
        "sweeps_rad.1",
        "entry_radius_m",
        "max_radius_m",
    ),
    "max_speed": ("speed_mps", "peak_ratio", "at_time_s", "handle"),
}

#: Units of the scenario fields most often swept (for axis labels).
_FIELD_UNITS = {
    "path.pitch": "m",
    "path.start_turns": "turns",
    "motion.lead_speed": "m/s",
    "turn.pitch": "m",
    "turn.radius": "m",
    "turn.arc_ratio": "",
    "turn.entry_radius": "m",
    "limits.speed_limit": "m/s",
    "uncertainty.sigma": "m",
}
_SUFFIX_UNITS = (("_mps", "m/s"), ("_rad", "rad"), ("_m", "m"), ("_s", "s"))

Row = dict[str, float | str]
Progress = Callable[[int, int], None]


# ---------------------------------------------------------------------------
# Points and their evaluation (pure, picklable, no Dask)
# ---------------------------------------------------------------------------


def sweep_points(scenario: Scenario) -> list[dict[str, float]]:
    """Every point of the scenario's sweep grid, in a stable order.

    Parameters
    ----------
    scenario : Scenario
        Must have a ``[sweep]`` table.

    Returns
    -------
    list of dict
        ``{parameter: value}`` for each point of the Cartesian product of
        ``scenario.sweep.axes()``; the last parameter varies fastest (row-major, as
        :func:`itertools.product`), parameters in file order.

    Raises
    ------
    CoilpathError
        The scenario has no ``[sweep]`` table, or its grid is empty.
    """
    spec = _sweep_spec(scenario)
    axes = spec.axes()
    names = list(axes)
    return [dict(zip(names, combo, strict=True)) for combo in itertools.product(*(axes[n] for n in names))]


def result_columns(parameters: Sequence[str], studies: Sequence[str]) -> tuple[str, ...]:
    """The columns of a sweep table: the parameters, each study's results, then ``"error"``."""
    cols = list(parameters)
    for s in _unique_studies(studies):
        cols.extend(f"{s}.{c}" for c in STUDY_COLUMNS[s])
    cols.append("error")
    return tuple(cols)


def evaluate_point(
    scenario: Scenario | Mapping[str, Any] | str,
    values: Mapping[str, float],
    studies: Sequence[str],
) -> Row:
    """Run the chosen studies at one sweep point and return one flat table row.

    A pure module-level function (picklable, no Dask): the same arguments give the
    same row in any process.

    Parameters
    ----------
    scenario : Scenario, dict or str
        The base scenario, as a model, its ``model_dump()`` or its JSON.
    values : mapping of str to float
        Dotted scenario fields and their values at this point, e.g.
        ``{"turn.pitch": 1.7, "turn.radius": 4.5}``.
    studies : sequence of str
        Any of ``"trajectory"``, ``"first_contact"``, ``"min_pitch"``,
        ``"turnaround"``, ``"max_speed"``.

    Returns
    -------
    dict
        The parameter values, then ``"<study>.<result>"`` floats for each study
        (:data:`STUDY_COLUMNS`; integers and booleans as floats, ``None`` as NaN),
        then ``"error"``: ``""`` when every study succeeded, otherwise
        ``"<study>: <message>"`` per failed study joined by ``"; "`` (``"scenario: …"``
        when the values do not make a valid scenario). A failed study's columns are
        NaN; the other studies' results are kept. Exceptions that are not a
        :class:`CoilpathError` (bugs) are caught as well and marked
        ``"unexpected <ExceptionType>: …"``.

    Raises
    ------
    CoilpathError
        An unknown study name (a programming error, not a point failure).
    """
    names = _unique_studies(studies)
    row: Row = {k: float(v) for k, v in values.items()}
    errors: list[str] = []
    try:
        base = _as_scenario(scenario)
        point = base.with_values(dict(values))
        formation = point.build_formation()
    except Exception as e:  # every study fails at an invalid point
        msg = _message(e)
        for s in names:
            row.update(_nan_columns(s))
        row["error"] = f"scenario: {msg}"
        return row
    for s in names:
        try:
            flat = _flatten(_STUDIES[s](point, formation))
            row.update({f"{s}.{c}": _as_float(flat.get(c)) for c in STUDY_COLUMNS[s]})
        except Exception as e:
            row.update(_nan_columns(s))
            errors.append(f"{s}: {_message(e)}")
    row["error"] = "; ".join(errors)
    return row


def _sweep_spec(scenario: Scenario):
    if not isinstance(scenario, Scenario):
        raise InputError("scenario", "a coilpath.scenario.Scenario", type(scenario).__name__)
    if scenario.sweep is None:
        raise CoilpathError(f"scenario {scenario.name!r} has no [sweep] table: nothing to sweep")
    if not scenario.sweep.grid:
        raise CoilpathError('[sweep] grid is empty: give at least one parameter, e.g. grid."turn.radius" = [4.5, 5.0]')
    return scenario.sweep


def _unique_studies(studies: Sequence[str]) -> list[str]:
    if isinstance(studies, str):
        studies = [studies]
    out: list[str] = []
    for s in studies:
        if s not in STUDY_COLUMNS:
            raise InputError("studies", f"any of {', '.join(STUDY_COLUMNS)}", s)
        if s not in out:
            out.append(s)
    return out


def _as_scenario(scenario: Scenario | Mapping[str, Any] | str) -> Scenario:
    if isinstance(scenario, Scenario):
        return scenario
    if isinstance(scenario, str | bytes):
        return Scenario.model_validate_json(scenario)
    return Scenario.model_validate(dict(scenario))


def _message(e: BaseException) -> str:
    """One line describing ``e``; non-coilpath exceptions are marked as unexpected."""
    if isinstance(e, ValidationError):
        parts = []
        for err in e.errors(include_url=False):
            loc = ".".join(str(p) for p in err["loc"]) or "(top level)"
            parts.append(f"{loc}: {err['msg'].removeprefix('Value error, ')}")
        text = "; ".join(parts)
    elif isinstance(e, ScenarioError):
        text = "; ".join(p.removeprefix("scenario: ") for p in e.problems)
    elif isinstance(e, CoilpathError):
        text = str(e)
    else:
        text = f"unexpected {type(e).__name__}: {e}"
    return " ".join(text.split())  # one line


def _nan_columns(study: str) -> dict[str, float]:
    return {f"{study}.{c}": math.nan for c in STUDY_COLUMNS[study]}


def _as_float(v: Any) -> float:
    if v is None:
        return math.nan
    return float(v)


def _flatten(obj: Any, prefix: str = "") -> dict[str, Any]:
    """Nested dicts/lists as one level: ``{"a": [1, 2]}`` → ``{"a.0": 1, "a.1": 2}``."""
    out: dict[str, Any] = {}
    if isinstance(obj, Mapping):
        items: Any = obj.items()
    elif isinstance(obj, list | tuple):
        items = enumerate(obj)
    else:
        return {prefix: obj}
    for k, v in items:
        key = f"{prefix}.{k}" if prefix else str(k)
        out.update(_flatten(v, key))
    return out


def _summary_of(name: str) -> Callable[[Scenario, Any], dict]:
    def run(sc: Scenario, formation) -> dict:
        from .runner import run_study

        return run_study(sc, formation, name).summary()

    return run


_STUDIES: dict[str, Callable[[Scenario, Any], dict]] = {
    name: _summary_of(name) for name in ("trajectory", "first_contact", "min_pitch", "turnaround", "max_speed")
}


# ---------------------------------------------------------------------------
# Dask clients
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


class SweepIncomplete(WorkersLost):
    """A sweep in which some points were lost (see :class:`WorkersLost`); ``result`` holds the rows it has.

    Attributes
    ----------
    result : SweepResult
        The whole table, in point order: computed rows as usual (error rows for
        points whose study failed) and, for each lost point, NaN results and an
        ``error`` starting with ``"lost: "``.
    """

    what = "sweep points"

    def __init__(self, result: SweepResult, reasons: Sequence[str]) -> None:
        self.result = result
        super().__init__(result.n_lost, result.n_points, reasons)


def _import_distributed():
    try:
        import dask  # noqa: F401
        import distributed
    except ImportError:
        raise CoilpathError(DASK_HINT) from None
    return distributed


def _default_workers() -> int:
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _local_cluster_options() -> dict[str, Any]:
    """Keyword arguments of every LocalCluster coilpath starts: loopback only, no fixed port anywhere.

    ``dashboard_address=None`` alone does not do it: the scheduler still starts its
    HTTP server (health and metrics routes) on its default port 8787, and when that
    port is taken it moves elsewhere with a warning (an error under ``-W error``).
    Passing the scheduler an explicit ``127.0.0.1:0`` lets the OS choose a free port;
    ``dashboard=False`` (implied by ``dashboard_address=None``) keeps the Bokeh
    dashboard off. Workers' HTTP servers default to port 0 already.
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
        raise SchedulerAddressError(f"{bad}: {_message(e)}") from None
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
            n = n_workers if n_workers is not None else max(1, min(_default_workers(), n_tasks))
            try:
                cluster = distributed.LocalCluster(n_workers=n, **_local_cluster_options())
            except Exception as e:
                raise CoilpathError(
                    f"cannot start a local Dask cluster of {n} worker{'s' * (n != 1)}: {_message(e)} "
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
            raise SchedulerAddressError(f"cannot connect to the Dask scheduler at {address}: {_message(e)}") from None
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
class _Lost:
    """The outcome of a task that was given up: its workers or the scheduler went away."""

    reason: str


@dataclass(frozen=True)
class _Failed:
    """The outcome of a task whose function raised ``error``."""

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

    An outcome is the function's value, a :class:`_Failed` (the function raised) or
    a :class:`_Lost`. Each value is fetched as soon as its task finishes and the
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
                            outcomes[index[key]] = _Lost(reason)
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
            return _Lost(_DIED)
        return _Failed(exc if isinstance(exc, BaseException) else RuntimeError(repr(exc)))
    # Cancelled: by the scheduler, or because the client lost its connection to it.
    return _Lost(_NO_SCHEDULER if client.status != "running" else _CANCELLED)


def _reasons(outcomes: Sequence[Any]) -> list[str]:
    """The distinct reasons of the lost outcomes, in order of first appearance."""
    return list(dict.fromkeys(o.reason for o in outcomes if isinstance(o, _Lost)))


# ---------------------------------------------------------------------------
# Public runners
# ---------------------------------------------------------------------------


class DaskPool:
    """A client on a Dask cluster that maps functions over chunks, in order; see :func:`dask_pool`.

    Attributes
    ----------
    address : str
        The scheduler's address.
    """

    def __init__(self, client: Any) -> None:
        self._client = client
        self.address: str = client.scheduler.address

    @property
    def n_workers(self) -> int:
        """Workers currently connected to the scheduler."""
        return len(self._client.scheduler_info(n_workers=-1).get("workers", {}))

    def map(self, fn: Callable[[Any], Any], chunks: Sequence[Any], *, progress: Progress | None = None) -> list:
        """``[fn(c) for c in chunks]``, one task per chunk; see :func:`map_chunks`.

        Raises
        ------
        Exception
            The first exception raised by ``fn`` (in chunk order), unchanged.
        WorkersLost
            Otherwise, when some chunks could not be computed because their workers died.
        """
        outcomes = _run_tasks(self._client, fn, [(c,) for c in chunks], progress)
        for o in outcomes:
            if isinstance(o, _Failed):
                raise o.error
        lost = sum(isinstance(o, _Lost) for o in outcomes)
        if lost:
            raise WorkersLost(lost, len(outcomes), _reasons(outcomes))
        return outcomes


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
    """
    cap = _default_workers() if max_workers is None else max(1, int(max_workers))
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


def run_sweep(
    scenario: Scenario,
    *,
    scheduler: str | None = None,
    n_workers: int | None = None,
    progress: Progress | None = None,
) -> SweepResult:
    """Run the scenario's sweep: every grid point is a task on Dask distributed.

    Parameters
    ----------
    scenario : Scenario
        With a ``[sweep]`` table (studies, grid and optionally the heat-map axes).
    scheduler : str, optional
        Address of an existing scheduler, e.g. ``"tcp://127.0.0.1:8786"``; default
        a new LocalCluster (worker processes with one thread each, no dashboard,
        logs silenced), closed at the end.
    n_workers : int, optional
        Workers of the LocalCluster; default the number of usable CPUs, at most the
        number of points. Only with ``scheduler=None``.
    progress : callable, optional
        ``progress(done, total)``: called with 0 first, then as each point completes.

    Returns
    -------
    SweepResult
        One row per point, in the order of :func:`sweep_points`.

    Raises
    ------
    CoilpathError
        No ``[sweep]`` table; a heat-map value that is not a result of the chosen
        studies; Dask not installed; a bad scheduler address, an unreachable
        scheduler or one that is not a Dask scheduler (:class:`SchedulerAddressError`,
        within ~10 s), or one without workers. Points whose study fails do not
        raise: they become error rows.
    SweepIncomplete
        Some points could not be computed because their Dask workers died (after
        :data:`TASK_RETRIES` retries, or when no worker was left for
        :data:`WORKER_LOSS_WAIT` s) or the scheduler went away. Raised once every
        other point is done; ``.result`` holds the whole table with those points
        marked ``"lost: …"``, ``.n_lost`` and ``.n_total`` count them.
    """
    spec = _sweep_spec(scenario)
    points = sweep_points(scenario)
    studies = _unique_studies(spec.studies)
    params = tuple(spec.axes())
    columns = result_columns(params, studies)
    if spec.heatmap is not None:
        _check_value_column(spec.heatmap.value, columns, params)
    payload = scenario.model_dump_json(exclude={"sweep"})
    with _client(scheduler, n_workers, len(points)) as client:
        # The scenario is passed with every task (a few kB as JSON): a scattered copy
        # would live on one worker only, and die with it.
        outcomes = _run_tasks(client, evaluate_point, [(payload, p, tuple(studies)) for p in points], progress)
    rows = []
    for o, p in zip(outcomes, points, strict=True):
        if isinstance(o, _Lost):
            rows.append(_failed_row(p, studies, f"lost: {o.reason}"))
        elif isinstance(o, _Failed):  # evaluate_point catches study errors: this is a bug or a transport error
            rows.append(_failed_row(p, studies, f"task: {_message(o.error)}"))
        else:
            rows.append(o)
    result = _assemble(scenario, rows)
    if result.n_lost:
        raise SweepIncomplete(result, _reasons(outcomes))
    return result


def _assemble(scenario: Scenario, rows: Sequence[Mapping[str, float | str]]) -> SweepResult:
    """The :class:`SweepResult` of ``scenario`` from its rows (dicts, in point order)."""
    spec = _sweep_spec(scenario)
    axes = spec.axes()
    columns = result_columns(tuple(axes), spec.studies)
    hm = spec.heatmap
    return SweepResult(
        columns=columns,
        rows=tuple(tuple(r.get(c, math.nan) for c in columns) for r in rows),
        parameters=tuple(axes),
        axes={k: tuple(v) for k, v in axes.items()},
        studies=tuple(_unique_studies(spec.studies)),
        heatmap=None if hm is None else (hm.x, hm.y, hm.value),
        name=scenario.name,
    )


def _failed_row(values: Mapping[str, float], studies: Sequence[str], error: str) -> Row:
    """The row of a point without results: its values, NaN for every study, and ``error``."""
    row: Row = {k: float(v) for k, v in values.items()}
    for s in studies:
        row.update(_nan_columns(s))
    row["error"] = error
    return row


def _check_value_column(value: str, columns: Sequence[str], params: Sequence[str]) -> None:
    results = [c for c in columns if c not in params and c != "error"]
    if value not in results:
        shown = ", ".join(results[:8]) + (", …" if len(results) > 8 else "")
        raise CoilpathError(
            f"[sweep] heatmap value {value!r} is not a result of the chosen studies; try one of: {shown}"
        )


# ---------------------------------------------------------------------------
# The table
# ---------------------------------------------------------------------------


def _same(a: Any, b: Any) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return type(a) is type(b) and a == b


@dataclass(frozen=True, eq=False)
class SweepResult:
    """The table of a sweep: one row per point, one column per parameter and result.

    Attributes
    ----------
    columns : tuple of str
        The parameters (dotted scenario fields, in file order), then
        ``"<study>.<result>"`` for each study (:data:`STUDY_COLUMNS`), then ``"error"``.
    rows : tuple of tuples
        One per point, in the order of :func:`sweep_points`; floats (NaN where a
        study failed) and the ``error`` string (``""`` when fine).
    parameters : tuple of str
    axes : dict of str to tuple of float
        The grid values of each parameter.
    studies : tuple of str
    heatmap : tuple of 3 str or None
        ``(x, y, value)`` column names from the scenario's ``[sweep.heatmap]``.
    name : str
        Scenario name.

    Notes
    -----
    ``==`` compares the tables cell by cell with NaN equal to NaN.
    """

    columns: tuple[str, ...]
    rows: tuple[tuple[float | str, ...], ...]
    parameters: tuple[str, ...]
    axes: dict[str, tuple[float, ...]]
    studies: tuple[str, ...]
    heatmap: tuple[str, str, str] | None = None
    name: str = "sweep"

    def __eq__(self, other: object) -> bool:
        if not isinstance(other, SweepResult):
            return NotImplemented
        return (
            self.columns == other.columns
            and len(self.rows) == len(other.rows)
            and all(
                len(r) == len(s) and all(_same(a, b) for a, b in zip(r, s, strict=True))
                for r, s in zip(self.rows, other.rows, strict=True)
            )
        )

    __hash__ = None  # type: ignore[assignment]

    @property
    def n_points(self) -> int:
        return len(self.rows)

    @property
    def n_errors(self) -> int:
        """Rows with a non-empty ``error`` (lost points included)."""
        i = self.columns.index("error")
        return sum(1 for r in self.rows if r[i])

    @property
    def n_lost(self) -> int:
        """Rows of points that were not computed because their Dask workers died (``error`` ``"lost: …"``)."""
        i = self.columns.index("error")
        return sum(1 for r in self.rows if str(r[i]).startswith("lost: "))

    def column(self, name: str) -> np.ndarray:
        """One column: float64 for parameters and results, an object array for ``error``."""
        try:
            i = self.columns.index(name)
        except ValueError:
            raise InputError("column", f"one of {', '.join(self.columns)}", name) from None
        values = [r[i] for r in self.rows]
        return np.array(values, dtype=object if name == "error" else float)

    def records(self) -> list[dict[str, float | str]]:
        """The rows as dicts ``{column: value}``."""
        return [dict(zip(self.columns, r, strict=True)) for r in self.rows]

    def to_csv(self, path: Path | str) -> Path:
        """Write the table as CSV (UTF-8, a header row, floats exact as ``repr``, NaN as an empty field).

        Returns
        -------
        Path
        """
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        with path.open("w", newline="", encoding="utf-8") as fh:
            w = csv.writer(fh, lineterminator="\n")
            w.writerow(self.columns)
            for r in self.rows:
                w.writerow(
                    [
                        "" if isinstance(v, float) and math.isnan(v) else repr(v) if isinstance(v, float) else v
                        for v in r
                    ]
                )
        return path

    def to_parquet(self, path: Path | str) -> Path:
        """Write the table as Parquet (float64 columns, ``error`` as string); needs pyarrow.

        Raises
        ------
        CoilpathError
            pyarrow is not installed.
        """
        try:
            import pyarrow as pa
            import pyarrow.parquet as pq
        except ImportError:
            raise CoilpathError("Parquet output needs pyarrow: pip install pyarrow") from None
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        data = {}
        for i, c in enumerate(self.columns):
            values = [r[i] for r in self.rows]
            data[c] = pa.array(values, type=pa.string() if c == "error" else pa.float64())
        pq.write_table(pa.table(data), path)
        return path

    def heatmap_figure(
        self,
        x: str | None = None,
        y: str | None = None,
        value: str | None = None,
        *,
        at: Mapping[str, float] | None = None,
        cmap: str = "viridis",
        title: str | None = None,
    ) -> Figure:
        """Heat map of one result over two parameters (no pyplot; draw with :func:`coilpath.plot.save_figure`).

        Parameters
        ----------
        x, y, value : str, optional
            Column names; default the scenario's ``[sweep.heatmap]``.
        at : mapping, optional
            Values of the other parameters (default: the first value of each).
        cmap : str, default "viridis"
        title : str, optional

        Returns
        -------
        matplotlib.figure.Figure
            Cells centred on the grid values; points without a value (errors) are
            left grey.

        Raises
        ------
        CoilpathError
            No heat-map axes given or set, or a name that is not a column.
        """
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        spec = self.heatmap or (None, None, None)
        x, y, value = x or spec[0], y or spec[1], value or spec[2]
        if x is None or y is None or value is None:
            raise CoilpathError("no heat-map axes: set [sweep.heatmap] x, y, value or pass them")
        for name, axis in (("x", x), ("y", y)):
            if axis not in self.parameters:
                raise InputError(f"heatmap {name}", f"one of the parameters {', '.join(self.parameters)}", axis)
        if x == y:
            raise InputError("heatmap y", f"a parameter other than x = {x!r}", y)
        if value not in self.columns or value in self.parameters or value == "error":
            _check_value_column(value, self.columns, self.parameters)
        fixed = {p: (at or {}).get(p, self.axes[p][0]) for p in self.parameters if p not in (x, y)}
        xs = sorted(set(self.axes[x]))
        ys = sorted(set(self.axes[y]))
        z = np.full((len(ys), len(xs)), np.nan)
        ix, iy, iv = (self.columns.index(c) for c in (x, y, value))
        others = [(self.columns.index(p), v) for p, v in fixed.items()]
        seen = np.zeros(z.shape, dtype=bool)
        for r in self.rows:
            if any(r[i] != v for i, v in others):
                continue
            j, k = ys.index(r[iy]), xs.index(r[ix])
            if not seen[j, k]:  # the first of duplicate grid values
                z[j, k] = r[iv]
                seen[j, k] = True

        fig = Figure(figsize=(6.4, 4.8), dpi=100, layout="constrained")
        FigureCanvasAgg(fig)
        ax = fig.add_subplot()
        ax.set_facecolor("0.85")
        finite = np.isfinite(z)
        vmin, vmax = (float(z[finite].min()), float(z[finite].max())) if finite.any() else (0.0, 1.0)
        if vmin == vmax:
            vmin, vmax = vmin - 0.5, vmax + 0.5
        mesh = ax.pcolormesh(
            _edges(xs), _edges(ys), np.ma.masked_invalid(z), cmap=cmap, vmin=vmin, vmax=vmax, shading="flat"
        )
        cb = fig.colorbar(mesh, ax=ax, pad=0.02)
        cb.set_label(_label(value))
        ax.set_xlabel(_label(x))
        ax.set_ylabel(_label(y))
        if len(xs) <= 12:
            ax.set_xticks(xs)
        if len(ys) <= 12:
            ax.set_yticks(ys)
        n_bad = int((~finite).sum())
        parts = [title or f"{self.name}: {value}"]
        if fixed:
            parts.append(", ".join(f"{p} = {v:g}" for p, v in fixed.items()))
        if n_bad:
            parts.append(f"grey: no value ({n_bad} point{'s' * (n_bad != 1)})")
        ax.set_title("\n".join(parts), fontsize=10)
        return fig


def _edges(v: Sequence[float]) -> np.ndarray:
    """Cell edges around sorted centres ``v`` (midpoints; half a step beyond the ends)."""
    a = np.asarray(v, dtype=float)
    if a.size == 1:
        return np.array([a[0] - 0.5, a[0] + 0.5])
    mid = 0.5 * (a[1:] + a[:-1])
    return np.concatenate(([a[0] - (mid[0] - a[0])], mid, [a[-1] + (a[-1] - mid[-1])]))


def _unit(name: str) -> str:
    if name in _FIELD_UNITS:
        return _FIELD_UNITS[name]
    leaf = name.split(".")
    while leaf and leaf[-1].isdigit():
        leaf.pop()
    tail = leaf[-1] if leaf else ""
    for suffix, unit in _SUFFIX_UNITS:
        if tail.endswith(suffix):
            return unit
    return ""


def _label(name: str) -> str:
    unit = _unit(name)
    return f"{name} ({unit})" if unit else name
