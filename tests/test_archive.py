"""coilpath.archive: the ZIP archives it writes read back through Python's zipfile, ZIP64 records included."""

import threading
import zipfile
import zlib

import pytest
from hypothesis import given, settings
from hypothesis import strategies as hs

from coilpath import archive
from coilpath.archive import Member
from coilpath.errors import InputError

names = hs.text(hs.characters(blacklist_categories=("Cs", "Cc"), blacklist_characters="/\\"), min_size=1, max_size=12)
# Each member's data as chunks (empty ones among them): the member is their concatenation.
chunked = hs.lists(hs.binary(max_size=1500) | hs.text(max_size=800).map(str.encode), max_size=5)
members = hs.dictionaries(names, chunked, max_size=6)


def _read_back(path):
    with zipfile.ZipFile(path) as z:
        assert z.testzip() is None  # every member's CRC-32 checks
        return {i.filename: z.read(i) for i in z.infolist()}, [(i.compress_type, i.date_time) for i in z.infolist()]


def _written(content: dict[str, list[bytes]]) -> dict[str, bytes]:
    return {n: b"".join(c) for n, c in content.items()}


@settings(max_examples=60, deadline=None)
@given(members, hs.booleans())
def test_members_read_back_as_written(tmp_path_factory, content, large):
    # Small members and members marked large (a ZIP64 extra field in the local header, filled in at the end).
    path = tmp_path_factory.mktemp("zip") / "a.zip"
    archive.write_zip(path, (Member(n, iter(c), large=large) for n, c in content.items()))
    back, meta = _read_back(path)
    assert back == _written(content)
    assert all(m == (zipfile.ZIP_DEFLATED, (1980, 1, 1, 0, 0, 0)) for m in meta)


@settings(max_examples=30, deadline=None)
@given(members.filter(len))
def test_zip64_records_read_back(tmp_path_factory, content):
    # Sizes, offsets and the count past (lowered) ZIP64 limits, the members marked large: the markers, the
    # ZIP64 extra fields and end records are written, and zipfile reads the same members through them.
    path = tmp_path_factory.mktemp("zip64") / "a.zip"
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(archive, "ZIP64_SIZE", 40)
        mp.setattr(archive, "_ZIP64_COUNT", 2)
        archive.write_zip(path, (Member(n, c, large=True) for n, c in content.items()))
    raw = path.read_bytes()
    assert raw[-42:-38] == b"PK\x06\x07"  # the ZIP64 locator before the end record (the directory is > 40 B)
    assert _read_back(path)[0] == _written(content)
    with zipfile.ZipFile(path) as z:
        for i in z.infolist():  # a central ZIP64 extra field exactly where a size or the offset passes the limit
            assert i.extra.startswith(b"\x01\x00") == (max(i.file_size, i.compress_size, i.header_offset) >= 40)


def test_a_small_member_that_reaches_the_zip64_limit_is_refused(tmp_path, monkeypatch):
    monkeypatch.setattr(archive, "ZIP64_SIZE", 1000)
    with pytest.raises(InputError, match=r"members\[1\] \(b\.xml\).*under 4 GiB, or a Member marked large"):
        archive.write_zip(tmp_path / "x.zip", [Member("a.xml", [b"x"]), Member("b.xml", [bytes(range(256)) * 8])])


def test_zlib_deflates_where_isal_is_missing(tmp_path, monkeypatch):
    monkeypatch.setattr(archive, "_engine", zlib)
    data = b"<row><c><v>1.25</v></c></row>" * 500
    archive.write_zip(tmp_path / "z.zip", [Member("s.xml", [data[:7000], data[7000:]])])
    assert _read_back(tmp_path / "z.zip")[0] == {"s.xml": data}


def test_isal_is_the_engine_here(tmp_path):
    # isal is a dependency: the fallback is for platforms without its wheels, not for this install.
    assert archive.ENGINE == "isal"
    data = bytes(range(256)) * 400
    archive.write_zip(tmp_path / "i.zip", [Member("d", [data])])
    assert _read_back(tmp_path / "i.zip")[0] == {"d": data}


def test_non_ascii_names_are_flagged_utf8(tmp_path):
    archive.write_zip(tmp_path / "u.zip", [Member("位置.xml", [b"x"]), Member("a.xml", [b"y"])])
    with zipfile.ZipFile(tmp_path / "u.zip") as z:
        assert [(i.filename, bool(i.flag_bits & 0x800)) for i in z.infolist()] == [("位置.xml", True), ("a.xml", False)]


def test_an_error_of_a_members_chunks_is_raised_here_after_the_chunk_deflating(tmp_path):
    def chunks():
        yield b"x" * 100_000
        raise ValueError("a NaN in the table")

    before = set(threading.enumerate())
    with pytest.raises(ValueError, match="a NaN"):
        archive.write_zip(tmp_path / "e.zip", [Member("a.xml", chunks())])
    assert set(threading.enumerate()) <= before


@pytest.mark.parametrize(
    ("members", "field"),
    [
        ([Member("", [b"x"])], r"members\[0\]\.name"),
        ([Member("a.xml", [b"x"]), Member("b" * 70_000, [b"y"])], r"members\[1\]\.name"),
        ([Member(b"a.xml", [b"x"])], r"members\[0\]\.name"),
        ([("a.xml", [b"x"])], r"members\[0\] = 'tuple'"),
        ([Member("a.xml", ["not bytes"])], r"members\[0\] \(a\.xml\) chunk"),
    ],
)
def test_a_bad_member_is_refused_naming_it(tmp_path, members, field):
    with pytest.raises(InputError, match=field):
        archive.write_zip(tmp_path / "bad.zip", members)
