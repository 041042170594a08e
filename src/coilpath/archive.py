"""ZIP archives written from members deflated beforehand: the container of the contest workbooks.

Python's :mod:`zipfile` deflates with zlib, inside its own writer. The workbooks' sheets are
megabytes of XML (result1.xlsx: 6.5 MB), and ISA-L's deflate (python-isal) compresses them
about 3.5 times as fast as zlib's fastest level, into smaller members (1.12 MB instead of
1.25 MB for result1.xlsx's first sheet; zlib's default level gives 1.06 MB at 12 times the
time). So a member is deflated first (:func:`deflate`, in any thread: both libraries release
the GIL) and the archive is laid out here (:func:`write_zip`), after PKWARE's APPNOTE 6.3:
local headers, data, central directory, end record, with the ZIP64 records where a size, an
offset or the number of members needs them, as :mod:`zipfile` writes them. Where isal is not
installed (a platform without its wheels) zlib's level 1 deflates: the same archive layout.

Examples
--------
>>> import pathlib, shutil, tempfile, zipfile
>>> tmp = pathlib.Path(tempfile.mkdtemp())
>>> write_zip(tmp / "a.zip", [("a.txt", deflate(b"hello " * 100)), ("b/c.xml", deflate(b"<c/>"))])
>>> with zipfile.ZipFile(tmp / "a.zip") as z:
...     z.testzip(), z.namelist(), z.read("b/c.xml")
(None, ['a.txt', 'b/c.xml'], b'<c/>')
>>> shutil.rmtree(tmp)
"""

from __future__ import annotations

import struct
import sys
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

__all__ = ["ENGINE", "Deflated", "deflate", "write_zip"]

#: Sizes, offsets and counts at or above these are written in the ZIP64 records (APPNOTE 4.5.3); the
#: 32- and 16-bit fields then hold the markers 0xFFFFFFFF and 0xFFFF. (Tests lower the limits.)
_ZIP64_SIZE = 0xFFFFFFFF
_ZIP64_COUNT = 0xFFFF
_MARK, _MARK16 = 0xFFFFFFFF, 0xFFFF
#: 1980-01-01 00:00:00 in MS-DOS time and date, as XlsxWriter dates its members: the same tables, the same files.
_DOS = (0, (0 << 9) | (1 << 5) | 1)
# The records (APPNOTE 4.3.7, 4.3.12, 4.3.14-16), little-endian.
_LOCAL = struct.Struct("<IHHHHHIIIHH")
_CENTRAL = struct.Struct("<IHHHHHHIIIHHHHHII")
_END64 = struct.Struct("<IQHHIIQQQQ")
_LOCATOR = struct.Struct("<IIQI")
_END = struct.Struct("<IHHHHIIH")
#: Made by: the host system's code (3 Unix, 0 MS-DOS, as zipfile), spec version 2.0 (4.5 with ZIP64).
_SYSTEM = 0 if sys.platform == "win32" else 3


@dataclass(frozen=True, eq=False)
class Deflated:
    """A member's data deflated (raw DEFLATE, RFC 1951): its CRC-32, its size (bytes) and the compressed bytes."""

    crc32: int
    size: int
    data: bytes


def deflate(data: bytes) -> Deflated:
    """``data`` deflated at level 1 by ISA-L where installed, else by zlib's level 1.

    ISA-L's level 1 is its second fastest, about the size of zlib's default level (6) on the
    workbooks' XML; zlib's level 1 its fastest.

    Examples
    --------
    >>> import zlib
    >>> d = deflate(b"abc" * 1000)
    >>> d.size, d.crc32 == zlib.crc32(b"abc" * 1000), zlib.decompress(d.data, -15) == b"abc" * 1000
    (3000, True, True)
    """
    c = _engine.compressobj(1, _engine.DEFLATED, -15)
    return Deflated(zlib.crc32(data), len(data), c.compress(data) + c.flush())


def write_zip(path: Path | str, members: Iterable[tuple[str, Deflated]]) -> None:
    """Write the ZIP archive of ``members`` (name, :class:`Deflated`), in their order, to ``path``.

    ``members`` may be a generator: each member is written as it comes, and only the central
    directory's few bytes a member are kept. Names are stored in UTF-8 (flag bit 11 where a name
    is not ASCII), 1 to 65,535 bytes; anything else raises :class:`~coilpath.errors.InputError`
    naming the member.

    Examples
    --------
    >>> import pathlib, shutil, tempfile, zipfile
    >>> tmp = pathlib.Path(tempfile.mkdtemp())
    >>> write_zip(tmp / "x.zip", (("位置.txt", deflate("龙头".encode())),))
    >>> zipfile.ZipFile(tmp / "x.zip").read("位置.txt").decode()
    '龙头'
    >>> shutil.rmtree(tmp)
    """
    central: list[bytes] = []
    with open(path, "wb") as fh:
        offset = 0
        for k, (name, m) in enumerate(members):
            raw = name.encode("utf-8") if isinstance(name, str) else b""
            if not 0 < len(raw) <= _MARK16:
                raise InputError(f"members[{k}] name", "a str of 1 to 65535 bytes in UTF-8", name)
            if not isinstance(m, Deflated):
                raise InputError(f"members[{k}] data", "a Deflated (coilpath.archive.deflate)", type(m).__name__)
            flags = 0 if raw.isascii() else 0x800
            big = m.size >= _ZIP64_SIZE or len(m.data) >= _ZIP64_SIZE
            version = 45 if big or offset >= _ZIP64_SIZE else 20
            # The local header: both sizes in a ZIP64 extra field when either is too large (APPNOTE 4.5.3).
            extra = struct.pack("<HHQQ", 1, 16, m.size, len(m.data)) if big else b""
            sizes = (_MARK, _MARK) if big else (len(m.data), m.size)
            fh.write(_LOCAL.pack(0x04034B50, version, flags, 8, *_DOS, m.crc32, *sizes, len(raw), len(extra)))
            fh.write(raw + extra)
            fh.write(m.data)
            # The central header: only the fields that overflow are in its ZIP64 extra field, in this order.
            fields = [(v if v < _ZIP64_SIZE else _MARK) for v in (len(m.data), m.size, offset)]
            over = [v for v in (m.size, len(m.data), offset) if v >= _ZIP64_SIZE]
            cextra = struct.pack(f"<HH{len(over)}Q", 1, 8 * len(over), *over) if over else b""
            made = (_SYSTEM << 8) | version
            *sizes, at = fields
            head = _CENTRAL.pack(
                0x02014B50, made, version, flags, 8, *_DOS, m.crc32, *sizes, len(raw), len(cextra), 0, 0, 0, 0, at
            )
            central.append(head + raw + cextra)
            offset += _LOCAL.size + len(raw) + len(extra) + len(m.data)
        directory = b"".join(central)
        count, start, size = len(central), offset, len(directory)
        fh.write(directory)
        wide = count >= _ZIP64_COUNT or start >= _ZIP64_SIZE or size >= _ZIP64_SIZE
        if wide:  # the ZIP64 end of central directory record and its locator (APPNOTE 4.3.14, 4.3.15)
            fh.write(_END64.pack(0x06064B50, 44, (_SYSTEM << 8) | 45, 45, 0, 0, count, count, size, start))
            fh.write(_LOCATOR.pack(0x07064B50, 0, start + size, 1))
        n = _MARK16 if wide else count
        fh.write(_END.pack(0x06054B50, 0, 0, n, n, _MARK if wide else size, _MARK if wide else start, 0))
