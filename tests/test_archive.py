"""coilpath.archive: the ZIP archives it writes read back through Python's zipfile, ZIP64 records included."""

import zipfile
import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

from coilpath import archive
from coilpath.errors import InputError

names = hs.text(hs.characters(blacklist_categories=("Cs", "Cc"), blacklist_characters="/\\"), min_size=1, max_size=12)
members = hs.dictionaries(names, hs.binary(max_size=3000) | hs.text(max_size=2000).map(str.encode), max_size=6)


def _read_back(path):
    with zipfile.ZipFile(path) as z:
        assert z.testzip() is None  # every member's CRC-32 checks
        return {i.filename: z.read(i) for i in z.infolist()}, [(i.compress_type, i.date_time) for i in z.infolist()]


@settings(max_examples=60, deadline=None)
@given(members)
def test_members_read_back_as_written(tmp_path_factory, content):
    path = tmp_path_factory.mktemp("zip") / "a.zip"
    archive.write_zip(path, ((n, archive.deflate(d)) for n, d in content.items()))
    back, meta = _read_back(path)
    assert back == content
    assert all(m == (zipfile.ZIP_DEFLATED, (1980, 1, 1, 0, 0, 0)) for m in meta)


@settings(max_examples=30, deadline=None)
@given(members.filter(len))
def test_zip64_records_read_back(tmp_path_factory, content):
    # Sizes, offsets and the count past (lowered) ZIP64 limits: the markers and the ZIP64 extra fields and
    # end records are written, and zipfile reads the same members through them.
    path = tmp_path_factory.mktemp("zip64") / "a.zip"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(archive, "_ZIP64_SIZE", 40)
        mp.setattr(archive, "_ZIP64_COUNT", 2)
        archive.write_zip(path, ((n, archive.deflate(d)) for n, d in content.items()))
    raw = path.read_bytes()
    assert raw[-42:-38] == b"PK\x06\x07"  # the ZIP64 locator before the end record (the directory is > 40 B)
    assert _read_back(path)[0] == content
    with zipfile.ZipFile(path) as z:
        for i in z.infolist():  # a ZIP64 extra field exactly where a size or the offset passes the limit
            assert i.extra.startswith(b"\x01\x00") == (max(i.file_size, i.compress_size, i.header_offset) >= 40)


def test_zlib_deflates_where_isal_is_missing(tmp_path, monkeypatch):
    monkeypatch.setattr(archive, "_engine", zlib)
    data = b"<row><c><v>1.25</v></c></row>" * 500
    d = archive.deflate(data)
    assert zlib.decompress(d.data, -15) == data and d.crc32 == zlib.crc32(data) and d.size == len(data)
    archive.write_zip(tmp_path / "z.zip", [("s.xml", d)])
    assert _read_back(tmp_path / "z.zip")[0] == {"s.xml": data}


def test_isal_is_the_engine_here():
    # isal is a dependency: the fallback is for platforms without its wheels, not for this install.
    assert archive.ENGINE == "isal"
    data = bytes(range(256)) * 400
    assert zlib.decompress(archive.deflate(data).data, -15) == data


def test_non_ascii_names_are_flagged_utf8(tmp_path):
    archive.write_zip(tmp_path / "u.zip", [("位置.xml", archive.deflate(b"x")), ("a.xml", archive.deflate(b"y"))])
    with zipfile.ZipFile(tmp_path / "u.zip") as z:
        assert [(i.filename, bool(i.flag_bits & 0x800)) for i in z.infolist()] == [("位置.xml", True), ("a.xml", False)]


@pytest.mark.parametrize(
    ("members", "field"),
    [
        ([("", archive.deflate(b"x"))], r"members\[0\] name"),
        ([("a.xml", archive.deflate(b"x")), ("b" * 70_000, archive.deflate(b"y"))], r"members\[1\] name"),
        ([(b"a.xml", archive.deflate(b"x"))], r"members\[0\] name"),
        ([("a.xml", b"not deflated")], r"members\[0\] data"),
    ],
)
def test_a_bad_member_is_refused_naming_it(tmp_path, members, field):
    with pytest.raises(InputError, match=field):
        archive.write_zip(tmp_path / "bad.zip", members)
