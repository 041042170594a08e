"""A run's files written in threads while it goes on: each table beside the next studies and the other tables.

The writers of :mod:`coilpath.io` spend most of their time where Python lets other threads run:
numpy's loops over whole columns, the deflating of the workbooks' sheets and the file system.
On two cores, ``coilpath trajectory`` writes trajectory.csv while result1.xlsx is laid out
(0.44 → 0.40 s for the whole command), and ``coilpath run`` computes its next study meanwhile.
The files are the same: each is written by one writer from data no stage changes afterwards.

Examples
--------
>>> import pathlib, shutil, tempfile
>>> tmp = pathlib.Path(tempfile.mkdtemp())
>>> w = Writes()
>>> w.submit(pathlib.Path.write_text, tmp / "a.csv", "x\\n1\\n")
>>> w.submit(pathlib.Path.write_text, tmp / "b.csv", "y\\n2\\n")
>>> w.wait()  # both written, or the first failure raised here
>>> sorted(p.name for p in tmp.iterdir())
['a.csv', 'b.csv']
>>> shutil.rmtree(tmp)
"""

from __future__ import annotations

import threading
from collections.abc import Callable

__all__ = ["WRITE_THREADS", "Writes"]

#: Files written at once: the cores of the machine this was measured on (a third writer only queues
#: for the GIL, and each holds its file's chunks in memory).
WRITE_THREADS = 2


class Writes:
    """Files written in threads, at most ``threads`` at once; :meth:`wait` for them and their errors.

    :meth:`submit` waits while ``threads`` writes are under way, so at most that many files'
    buffers are held. A write's error is raised by :meth:`wait` (the first in submission
    order); :meth:`close` waits for every write and drops their errors (the run failed
    already, and its staging folder is about to be removed: nothing is written into it after).
    Fork only after :meth:`wait`: a forked child must not copy a process whose threads are
    in the middle of writes (Python 3.12 warns of it). Plain threads and a semaphore rather than
    :mod:`concurrent.futures`, whose import alone (~5 ms) is a tenth of what the writes save a
    study command.
    """

    def __init__(self, threads: int = WRITE_THREADS) -> None:
        self._slots = threading.BoundedSemaphore(threads)
        self._running: list[_Writing] = []

    def submit(self, fn: Callable[..., object], *args: object) -> None:
        """Start ``fn(*args)`` in a thread (after a running write ends if ``threads`` are under way)."""
        self._slots.acquire()
        try:
            w = _Writing(fn, args, self._slots.release)
            w.start()
        except BaseException:
            self._slots.release()
            raise
        self._running.append(w)

    @property
    def pending(self) -> int:
        """Writes submitted and not yet waited for."""
        return len(self._running)

    def wait(self) -> None:
        """Every submitted write ended; the first failed one's error raised here."""
        for w in self._running:  # interrupted here, the writes are still listed for close()
            w.join()
        done, self._running = self._running, []
        for w in done:
            if w.error is not None:
                raise w.error

    def close(self) -> None:
        """Every submitted write ended; their errors dropped."""
        for w in self._running:
            w.join()
        self._running = []


class _Writing(threading.Thread):
    """``fn(*args)`` in a daemon thread; its error kept for :meth:`Writes.wait`, its slot freed at its end."""

    def __init__(self, fn: Callable[..., object], args: tuple, done: Callable[[], None]) -> None:
        super().__init__(name="coilpath-write", daemon=True)
        self.fn, self.args, self.done, self.error = fn, args, done, None

    def run(self) -> None:
        try:
            self.fn(*self.args)
        except BaseException as e:  # raised by Writes.wait in the run's thread
            self.error = e
        finally:
            self.fn = self.args = None  # the data written is not kept by the finished thread
            self.done()
