"""ZIP archives of members deflated as they stream in: the container of the contest workbooks.

Python's :mod:`zipfile` deflates with zlib only, inside its own writer. The workbooks' sheets are
megabytes of XML (result1.xlsx: 6.5 MB; a 10,000-body formation's: 0.5 GB), and ISA-L's deflate
(python-isal) compresses them about 3.5 times as fast as zlib's fastest level, into smaller
members (1.12 MB instead of 1.25 MB for result1.xlsx's first sheet; zlib's default level gives
1.06 MB at 12 times the time). So the archive is laid out here (:func:`write_zip`), after
PKWARE's APPNOTE 6.3: local headers, data, central directory, end record, with the ZIP64
records where a size, an offset or the number of members needs them, as :mod:`zipfile` writes
them. A member's data comes as chunks (:class:`Member`), each deflated in a thread while the next
is made (both libraries release the GIL), so a member of any size is written with two chunks in
memory; its CRC-32 and sizes are written into its local header once it has ended. Where isal is
not installed (a platform without its wheels) zlib's level 1 deflates: the same archive layout.

Examples
--------
>>> import pathlib, shutil, tempfile, zipfile
>>> tmp = pathlib.Path(tempfile.mkdtemp())
>>> write_zip(tmp / "a.zip", [Member("a.txt", [b"hello " * 50, b"world"]), Member("b/c.xml", [b"<c/>"])])
>>> with zipfile.ZipFile(tmp / "a.zip") as z:
...     z.testzip(), z.namelist(), z.read("b/c.xml")
(None, ['a.txt', 'b/c.xml'], b'<c/>')
>>> shutil.rmtree(tmp)
"""

from __future__ import annotations

import struct
import sys
import threading
import zlib
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from .errors import InputError

try:  # ISA-L's deflate: 3.5x zlib's level 1 on the workbooks' XML, smaller output
    from isal import isal_zlib as _engine

    ENGINE = "isal"
except ImportError:  # pragma: no cover - a platform without isal's wheels
    _engine = zlib
    ENGINE = "zlib"

__all__ = ["ENGINE", "ZIP64_SIZE", "Member", "write_zip"]

#: Sizes and offsets at or above this (bytes), and counts at or above _ZIP64_COUNT, are written in the ZIP64
#: records (APPNOTE 4.5.3); the 32- and 16-bit fields then hold the markers 0xFFFFFFFF and 0xFFFF.
ZIP64_SIZE = 0xFFFFFFFF
_ZIP64_COUNT = 0xFFFF
_MARK, _MARK16 = 0xFFFFFFFF, 0xFFFF
#: 1980-01-01 00:00:00 in MS-DOS time and date, as XlsxWriter dates its members: the same tables, the same files.
_DOS = (0, (0 << 9) | (1 << 5) | 1)
#: Made by: the host system's code (3 Unix, 0 MS-DOS, as zipfile), spec version 2.0 (4.5 with ZIP64).
_SYSTEM = 0 if sys.platform == "win32" else 3
# The records (APPNOTE 4.3.7, 4.3.12, 4.3.14-16), little-endian.
_LOCAL = struct.Struct("<IHHHHHIIIHH")
_CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")
_END64 = struct.Struct("<IQHHIIQQQQ")
_LOCATOR = struct.Struct("<IIQI")
_END = struct.Struct("<IHHHHIIH")
_SIZES_AT = 14  # the CRC-32 and the two sizes in a local header, filled in once the member has ended


@dataclass(frozen=True, eq=False)
class Member:
    """A member of an archive: its name, its data as chunks of bytes (any iterable, read once) and its size class.

    Attributes
    ----------
    name : str
        Its path in the archive, 1 to 65,535 bytes in UTF-8.
    chunks : iterable of bytes
        Its data, in order; a generator is made chunk by chunk while the previous one deflates.
    large : bool
        Whether its data or its deflated data may reach :data:`ZIP64_SIZE` (4 GiB): its local header
        then holds a ZIP64 extra field (filled in at its end). A small member that reaches it is refused.
    """

    name: str
    chunks: Iterable[bytes]
    large: bool = False


def write_zip(path: Path | str, members: Iterable[Member]) -> None:
    """Write the ZIP archive of ``members``, in their order, to ``path`` (deflated at level 1).

    Each member is written as its chunks come; only the central directory's few bytes a member
    are kept. Names are stored in UTF-8 (flag bit 11 where a name is not ASCII). A member that is
    not a :class:`Member`, a name that is not 1 to 65,535 bytes, a chunk that is not bytes or a
    member not marked ``large`` that reaches 4 GiB raises :class:`~coilpath.errors.InputError`
    naming the member; an error raised by a member's chunks is raised here, after the chunk being
    deflated is done (no thread is left behind), the file left as far as it got.

    Examples
    --------
    >>> import pathlib, shutil, tempfile, zipfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> write_zip(tmp / "x.zip", [Member("位置.txt", ["龙头".encode()])])
    >>> zipfile.ZipFile(tmp / "x.zip").read("位置.txt").decode()
    '龙头'
    >>> shutil.rmtree(tmp)
    """
    central: list[bytes] = []
    with open(path, "wb") as fh:
        offset = 0
        for k, m in enumerate(members):
            if not isinstance(m, Member):
                raise InputError(f"members[{k}]", "a coilpath.archive.Member", type(m).__name__)
            raw = m.name.encode("utf-8") if isinstance(m.name, str) else b""
            if not 0 < len(raw) <= _MARK16:
                raise InputError(f"members[{k}].name", "a str of 1 to 65535 bytes in UTF-8", m.name)
            flags = 0 if raw.isascii() else 0x800
            version = 45 if m.large or offset >= ZIP64_SIZE else 20
            # The local header, its CRC-32 and sizes filled in once the data has been written (the sizes as
            # markers and both in a ZIP64 extra field for a large member, APPNOTE 4.5.3).
            extra = struct.pack("<HHQQ", 1, 16, 0, 0) if m.large else b""
            fh.write(_LOCAL.pack(0x04034B50, version, flags, 8, *_DOS, 0, 0, 0, len(raw), len(extra)))
            fh.write(raw + extra)
            crc, size, packed = _deflated_into(fh, m.chunks, f"members[{k}] ({m.name})")
            over = size >= ZIP64_SIZE or packed >= ZIP64_SIZE
            if over and not m.large:
                raise InputError(f"members[{k}] ({m.name})", "under 4 GiB, or a Member marked large", size)
            end = fh.tell()
            fh.seek(offset + _SIZES_AT)
            fh.write(struct.pack("<III", crc, *((_MARK, _MARK) if m.large else (packed, size))))
            if m.large:
                fh.seek(offset + _LOCAL.size + len(raw) + 4)
                fh.write(struct.pack("<QQ", size, packed))
            fh.seek(end)
            # The central header: only the fields that overflow are in its ZIP64 extra field, in this order.
            wide = [v for v in (size, packed, offset) if v >= ZIP64_SIZE]
            cextra = struct.pack(f"<HH{len(wide)}Q", 1, 8 * len(wide), *wide) if wide else b""
            sizes_at = [(v if v < ZIP64_SIZE else _MARK) for v in (packed, size, offset)]
            head = _CENTRAL.pack(
                0x02014B50, (_SYSTEM << 8) | version, version, flags, 8, *_DOS, crc, *sizes_at[:2],
                len(raw), len(cextra), 0, 0, 0, 0, sizes_at[2],
            )  # fmt: skip
            central.append(head + raw + cextra)
            offset = end
        directory = b"".join(central)
        count, start, size = len(central), offset, len(directory)
        fh.write(directory)
        wide = count >= _ZIP64_COUNT or start >= ZIP64_SIZE or size >= ZIP64_SIZE
        if wide:  # the ZIP64 end of central directory record and its locator (APPNOTE 4.3.14, 4.3.15)
            fh.write(_END64.pack(0x06064B50, 44, (_SYSTEM << 8) | 45, 45, 0, 0, count, count, size, start))
            fh.write(_LOCATOR.pack(0x07064B50, 0, start + size, 1))
        n = _MARK16 if wide else count
        fh.write(_END.pack(0x06054B50, 0, 0, n, n, _MARK if wide else size, _MARK if wide else start, 0))


def _deflated_into(fh, chunks: Iterable[bytes], what: str) -> tuple[int, int, int]:
    """Deflate ``chunks`` into ``fh`` as they come, each in a thread while the next is made: (CRC-32, size, packed)."""
    c = _engine.compressobj(1, _engine.DEFLATED, -15)
    crc = size = packed = 0
    pending: _Deflating | None = None
    try:
        for chunk in chunks:
            if not isinstance(chunk, bytes | bytearray | memoryview):
                raise InputError(f"{what} chunk", "bytes", type(chunk).__name__)
            crc, size = zlib.crc32(chunk, crc), size + len(chunk)
            if pending is not None:
                packed += fh.write(pending.result())
            pending = _Deflating(c.compress, chunk)
            pending.start()
        if pending is not None:
            packed += fh.write(pending.result())
            pending = None
    finally:
        if pending is not None:  # a chunk that failed to be made, or to be written: the one deflating ends first
            pending.join()
    packed += fh.write(c.flush())
    return crc, size, packed


class _Deflating(threading.Thread):
    """``compress(chunk)`` in a thread; :meth:`result` waits for it and raises its error in the caller's."""

    def __init__(self, compress, chunk: bytes) -> None:
        super().__init__(name="coilpath-deflate", daemon=True)
        self.compress, self.chunk, self.out, self.error = compress, chunk, b"", None

    def run(self) -> None:
        try:
            self.out = self.compress(self.chunk)
        except BaseException as e:  # raised in the writer's thread (result)
            self.error = e
        finally:
            self.chunk = None  # not kept past its deflating

    def result(self) -> bytes:
        self.join()
        if self.error is not None:
            raise self.error
        return self.out
